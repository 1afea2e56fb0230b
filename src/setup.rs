//! How the cases of a study are solved, from what a person gives: the one
//! place where the material, the stresses below the surface (their body,
//! its Poisson's ratio, the yield strength they are read against), the
//! solver options, the half-space and the loads are checked and derived.
//!
//! The command line's flags, a manifest's tables and Python's keywords each
//! fill one [`Given`] (numbers in SI units, parsed by the client with its own
//! rule for bare numbers) and call [`CaseSetup::new`]. Its errors
//! ([`SetupError`]) name the settings they concern; [`SetupError::words`]
//! writes one with the client's name of each setting (`--yield-strength`,
//! `[material] yield_strength`, `yield_strength`), so that the three clients
//! accept and refuse the same things, and say so alike.

use crate::elastic::Boundary;
use crate::material::{Material, MaterialError, Stiffness, Yield};
use crate::memory::Extras;
use crate::settings::{self, Setting, SettingError};
use crate::solver::{Control, Restart, SolverOptions};
use crate::stress::{Depths, StressRequest};

/// What a person gives for the solves, before it is checked; `None` where
/// it is not given. Pressures and moduli in Pa, lengths in m.
#[derive(Clone, Debug, PartialEq)]
pub struct Given {
    /// The composite contact modulus E* (Pa).
    pub modulus: Option<f64>,
    /// Young's modulus of body 1 (Pa).
    pub e1: Option<f64>,
    /// Poisson's ratio of body 1.
    pub nu1: Option<f64>,
    /// Young's modulus of body 2 (Pa; infinite for a rigid body).
    pub e2: Option<f64>,
    /// Poisson's ratio of body 2.
    pub nu2: Option<f64>,
    /// The yield pressure p_max (Pa).
    pub pmax: Option<f64>,
    /// The yield strength S of the softer body (Pa): p_max = 3 S.
    pub yield_strength: Option<f64>,
    /// The depths of the stresses below the surface, if asked for.
    pub stress: Option<Depths>,
    /// The Poisson's ratio of the body whose stresses are asked for, with
    /// `modulus` (with the two bodies it is theirs).
    pub nu: Option<f64>,
    /// The body whose stresses are asked for, 1 or 2, with the two bodies.
    pub stress_body: Option<u8>,
    /// The periodic half-space (else DC-FFT, non-periodic).
    pub periodic: bool,
    /// The tolerance on the relative change of the pressure per iteration.
    pub tol: Option<f64>,
    /// The most iterations of one solve.
    pub max_iter: Option<usize>,
    /// When the conjugate direction restarts.
    pub restart: Option<Restart>,
    /// What the cases impose.
    pub control: Control,
    /// The mean pressures (Pa) or approaches (m) of the cases.
    pub values: Vec<f64>,
    /// Each case starts from the previous one's solution.
    pub warm_start: bool,
    /// Every case is solved again on every second point.
    pub check_resolution: bool,
}

impl Default for Given {
    fn default() -> Self {
        Given {
            modulus: None,
            e1: None,
            nu1: None,
            e2: None,
            nu2: None,
            pmax: None,
            yield_strength: None,
            stress: None,
            nu: None,
            stress_body: None,
            periodic: false,
            tol: None,
            max_iter: None,
            restart: None,
            control: Control::Load,
            values: Vec::new(),
            warm_start: true,
            check_resolution: false,
        }
    }
}

/// How every case of a study is solved, checked: what the contact is built
/// from ([`crate::contact::ContactBuilder::setup`]) and what the solves,
/// the stresses and the memory guard need.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseSetup {
    /// The material, checked.
    pub material: Material,
    /// The half-space.
    pub boundary: Boundary,
    /// Tolerance, iteration limit, restart rule.
    pub options: SolverOptions,
    /// The stresses below the surface, if asked for: the depths, the
    /// Poisson's ratio of the body they are in, and the yield strength they
    /// are read against (the material's: given, or p_max / 3).
    pub stress: Option<StressRequest>,
    /// The body of the stresses, 1 or 2 (1 with a contact modulus).
    pub stress_body: u8,
    /// What the cases impose.
    pub control: Control,
    /// The mean pressures (Pa) or approaches (m), as given.
    pub values: Vec<f64>,
    /// Each case starts from the previous one's solution.
    pub warm_start: bool,
    /// Every case is solved again on every second point.
    pub check_resolution: bool,
}

/// Why what was given cannot set up the solves. Each names the settings it
/// concerns; [`SetupError::words`] says it with the client's names of them,
/// `Display` with their canonical names ([`Setting::name`]).
#[derive(Clone, Debug, PartialEq)]
pub enum SetupError {
    /// One setting's value is refused ("must be positive, got 0 Pa").
    Value(SettingError),
    /// Neither the contact modulus nor all four numbers of the two bodies,
    /// or both.
    Stiffness,
    /// Both the yield pressure and the yield strength.
    BothYields,
    /// The bodies' own numbers cannot make a contact modulus.
    Material(MaterialError),
    /// Stresses asked for without the body's Poisson's ratio.
    NoPoissonRatio,
    /// A Poisson's ratio for the stresses given with the two bodies, whose
    /// own ratios are the stresses'.
    NuWithBodies,
    /// The stresses' body or Poisson's ratio without the stresses.
    WithoutStress,
    /// A body that is neither 1 nor 2.
    StressBody(u8),
    /// The stresses' Poisson's ratio outside (-1, 0.5].
    StressPoissonRatio {
        /// The body (1 or 2).
        body: u8,
        /// The setting it came from.
        from: Setting,
        /// The ratio.
        nu: f64,
    },
}

impl From<SettingError> for SetupError {
    fn from(e: SettingError) -> Self {
        SetupError::Value(e)
    }
}

impl std::fmt::Display for SetupError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.words(&|s| s.name().to_string()))
    }
}

impl std::error::Error for SetupError {}

impl SetupError {
    /// The message with each setting named by `name` (a client's flag, key
    /// or keyword).
    pub fn words(&self, name: &dyn Fn(Setting) -> String) -> String {
        let n = |s: Setting| name(s);
        let bodies = || format!("{}, {}, {} and {}", n(Setting::E1), n(Setting::Nu1), n(Setting::E2), n(Setting::Nu2));
        match self {
            SetupError::Value(e) => e.named(n(e.setting)),
            SetupError::Stiffness => format!("give {}, or all of {} (one of the two)", n(Setting::Modulus), bodies()),
            SetupError::BothYields => {
                format!("give {} or {}, not both", n(Setting::Pmax), n(Setting::YieldStrength))
            }
            SetupError::Material(e) => e.to_string(),
            SetupError::NoPoissonRatio => format!(
                "{} needs the Poisson's ratio of the body: {} with {}, or {} (and {} 1 or 2)",
                n(Setting::Stress),
                n(Setting::Nu),
                n(Setting::Modulus),
                bodies(),
                n(Setting::StressBody)
            ),
            SetupError::NuWithBodies => format!(
                "{} goes with {}; with {}, {} picks the body",
                n(Setting::Nu),
                n(Setting::Modulus),
                bodies(),
                n(Setting::StressBody)
            ),
            SetupError::WithoutStress => {
                format!("{} and {} go with {}", n(Setting::StressBody), n(Setting::Nu), n(Setting::Stress))
            }
            SetupError::StressBody(b) => format!("{} {b}: the bodies are 1 and 2", n(Setting::StressBody)),
            SetupError::StressPoissonRatio { body, from, nu } => format!(
                "{}: the Poisson's ratio of body {body} for the stresses must lie in (-1, 0.5], got {nu}",
                n(*from)
            ),
        }
    }
}

/// A material's error as the setting it concerns.
fn material_error(e: MaterialError) -> SetupError {
    let setting = |name: &str| match name {
        "modulus" => Some(Setting::Modulus),
        "p_max" => Some(Setting::Pmax),
        "yield strength" => Some(Setting::YieldStrength),
        "E1" => Some(Setting::E1),
        "E2" => Some(Setting::E2),
        "nu1" => Some(Setting::Nu1),
        "nu2" => Some(Setting::Nu2),
        _ => None,
    };
    match e {
        MaterialError::NotPositive(name, v) => match setting(name) {
            Some(s) => SettingError::new(s, format!("must be positive, got {v} Pa")).into(),
            None => SetupError::Material(e),
        },
        MaterialError::Poisson(name, v) => match setting(name) {
            Some(s) => SettingError::new(s, format!("must lie in [-1, 0.5], got {v}")).into(),
            None => SetupError::Material(e),
        },
        other => SetupError::Material(other),
    }
}

impl CaseSetup {
    /// Checks what was given and derives the set-up: the material
    /// (`Material::new`), the options (`settings::solver_options`), the
    /// loads (`settings::check_pressures` against p_max) or approaches
    /// (`settings::check_approaches`), and the stresses' body and Poisson's
    /// ratio: `nu` with the modulus (body 1), else the ratio of
    /// `stress_body` (1 by default) among the two bodies'.
    pub fn new(given: Given) -> Result<CaseSetup, SetupError> {
        let stiffness = match (given.modulus, given.e1, given.nu1, given.e2, given.nu2) {
            (Some(m), None, None, None, None) => Stiffness::Modulus(m),
            (None, Some(e1), Some(nu1), Some(e2), Some(nu2)) => Stiffness::Bodies { e1, nu1, e2, nu2 },
            _ => return Err(SetupError::Stiffness),
        };
        let yielding = match (given.pmax, given.yield_strength) {
            (Some(p), None) => Yield::Pmax(p),
            (None, Some(s)) => Yield::Strength(s),
            (None, None) => Yield::Elastic,
            (Some(_), Some(_)) => return Err(SetupError::BothYields),
        };
        let material = Material::new(stiffness, yielding).map_err(material_error)?;
        let options = settings::solver_options(given.tol, given.max_iter, given.restart)?;
        match given.control {
            Control::Load => settings::check_pressures(&given.values, material.pmax)?,
            Control::Approach => settings::check_approaches(&given.values)?,
        }
        let (stress, stress_body) = match given.stress {
            None if given.nu.is_some() || given.stress_body.is_some() => return Err(SetupError::WithoutStress),
            None => (None, 1),
            Some(depths) => {
                let (body, from, nu) = match (given.nu, stiffness, given.stress_body.unwrap_or(1)) {
                    (_, _, b) if b != 1 && b != 2 => return Err(SetupError::StressBody(b)),
                    (Some(nu), Stiffness::Modulus(_), 1) => (1, Setting::Nu, nu),
                    (Some(_), Stiffness::Bodies { .. }, _) => return Err(SetupError::NuWithBodies),
                    (None, Stiffness::Bodies { nu1, .. }, 1) => (1, Setting::Nu1, nu1),
                    (None, Stiffness::Bodies { nu2, .. }, _) => (2, Setting::Nu2, nu2),
                    (Some(_), Stiffness::Modulus(_), _) => return Err(SetupError::NuWithBodies),
                    (None, Stiffness::Modulus(_), _) => return Err(SetupError::NoPoissonRatio),
                };
                if !(nu > -1.0 && nu <= 0.5) {
                    return Err(SetupError::StressPoissonRatio { body, from, nu });
                }
                (Some(StressRequest { depths, nu, yield_strength: material.yield_strength() }), body)
            }
        };
        Ok(CaseSetup {
            material,
            boundary: if given.periodic { Boundary::Periodic } else { Boundary::NonPeriodic },
            options,
            stress,
            stress_body,
            control: given.control,
            values: given.values,
            warm_start: given.warm_start,
            check_resolution: given.check_resolution,
        })
    }

    /// Periodic half-space.
    pub fn periodic(&self) -> bool {
        self.boundary == Boundary::Periodic
    }

    /// What the contacts do beside their solves, for the memory guard.
    pub fn extras(&self) -> Extras {
        Extras { check_resolution: self.check_resolution, stresses: self.stress.is_some() }
    }

    /// The levelling of a measured scan: `given`, else the one that suits
    /// the half-space ([`settings::default_level`]).
    pub fn level(&self, given: Option<crate::surface::Level>) -> crate::surface::Level {
        given.unwrap_or(settings::default_level(self.boundary))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flag(s: Setting) -> String {
        format!("--{}", s.name().replace('_', "-"))
    }

    fn given() -> Given {
        Given { modulus: Some(1e11), values: vec![1e7], ..Given::default() }
    }

    #[test]
    fn the_material_options_and_loads_are_checked_once_and_named_by_each_client() {
        let s = CaseSetup::new(Given { pmax: Some(3e9), periodic: true, ..given() }).unwrap();
        assert_eq!((s.material.modulus, s.material.pmax, s.boundary), (1e11, Some(3e9), Boundary::Periodic));
        assert_eq!(s.level(None), crate::surface::Level::Mean);
        let e = CaseSetup::new(Given { modulus: Some(0.0), ..given() }).unwrap_err();
        assert_eq!(e.words(&flag), "--modulus must be positive, got 0 Pa");
        assert_eq!(e.to_string(), "modulus must be positive, got 0 Pa");
        let e = CaseSetup::new(Given { yield_strength: Some(-1.0), ..given() }).unwrap_err();
        assert_eq!(
            e.words(&|s| format!("[material] {}", s.name())),
            "[material] yield_strength must be positive, got -1 Pa"
        );
        let e = CaseSetup::new(Given { e1: Some(1e11), ..given() }).unwrap_err();
        assert_eq!(e.words(&flag), "give --modulus, or all of --e1, --nu1, --e2 and --nu2 (one of the two)");
        let e = CaseSetup::new(Given { pmax: Some(1e9), yield_strength: Some(1e8), ..given() }).unwrap_err();
        assert_eq!(e, SetupError::BothYields);
        let e = CaseSetup::new(Given { tol: Some(0.5), ..given() }).unwrap_err();
        assert!(e.words(&flag).starts_with("--tol 0.5: a relative change of 10 %"), "{e}");
        let e = CaseSetup::new(Given { pmax: Some(1e6), ..given() }).unwrap_err();
        assert!(e.words(&flag).contains("--pressure 10.000 MPa exceeds p_max 1.000 MPa"), "{e}");
        let bodies = Given { modulus: None, e1: Some(1e11), nu1: Some(0.7), e2: Some(1e11), nu2: Some(0.3), ..given() };
        assert_eq!(CaseSetup::new(bodies).unwrap_err().words(&flag), "--nu1 must lie in [-1, 0.5], got 0.7");
    }

    #[test]
    fn the_stresses_take_the_body_and_its_ratio_and_the_materials_yield_strength() {
        let depths = || Some(Depths::Given(vec![1e-6]));
        let s = CaseSetup::new(Given { stress: depths(), nu: Some(0.3), pmax: Some(3e9), ..given() }).unwrap();
        let r = s.stress.clone().unwrap();
        assert_eq!((r.nu, r.yield_strength, s.stress_body), (0.3, Some(1e9), 1));
        assert_eq!(s.extras(), Extras { check_resolution: false, stresses: true });
        let bodies = Given {
            modulus: None,
            e1: Some(1e11),
            nu1: Some(0.3),
            e2: Some(2e11),
            nu2: Some(0.25),
            stress: depths(),
            ..given()
        };
        let first = CaseSetup::new(bodies.clone()).unwrap();
        assert_eq!((first.stress.unwrap().nu, first.stress_body), (0.3, 1));
        let second = CaseSetup::new(Given { stress_body: Some(2), ..bodies.clone() }).unwrap();
        assert_eq!((second.stress.unwrap().nu, second.stress_body), (0.25, 2));
        let errors = [
            (Given { stress: depths(), ..given() }, SetupError::NoPoissonRatio),
            (Given { nu: Some(0.3), ..bodies.clone() }, SetupError::NuWithBodies),
            (Given { stress_body: Some(3), ..bodies.clone() }, SetupError::StressBody(3)),
            (Given { nu: Some(0.3), ..given() }, SetupError::WithoutStress),
            (
                Given { stress: depths(), nu: Some(-1.0), ..given() },
                SetupError::StressPoissonRatio { body: 1, from: Setting::Nu, nu: -1.0 },
            ),
        ];
        for (g, e) in errors {
            assert_eq!(CaseSetup::new(g).unwrap_err(), e);
        }
        assert_eq!(
            SetupError::NoPoissonRatio.words(&flag),
            "--stress needs the Poisson's ratio of the body: --nu with --modulus, or --e1, --nu1, --e2 and --nu2 \
             (and --stress-body 1 or 2)"
        );
    }
}
