//! The settings of a case as a person types them: the flags of
//! `asperity solve`, the `[solver]`, `[loads]` and `[[surface]]` tables of a
//! batch manifest, the keywords of the Python `Contact`. Each is read and
//! checked here once, so that the clients accept and refuse the same things.
//!
//! The material is checked by [`crate::material::Material::new`]; the
//! levelling, hole policy and restart are parsed by their types' `FromStr`
//! ([`Level`], [`HolePolicy`], [`Restart`]). What this module adds are the
//! checks of plausibility: a tolerance of 10 % or more stops before the
//! contact is found, a mean pressure above `p_max` cannot be carried even in
//! full contact. The solver itself ([`crate::contact::Contact`]) takes
//! numbers as given and refuses only what it cannot solve.
//!
//! Errors name the setting by its canonical name ([`Setting::name`]); each
//! client words it as its flag (`--tol`) or manifest key (`[solver] tol`).

use std::fmt;

use crate::elastic::Boundary;
use crate::solver::{Restart, SolverOptions};
use crate::surface::Level;
use crate::units::{format_length, format_pressure};

/// A setting a person gives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Setting {
    /// The accuracy goal on the relative pressure change per iteration.
    Tol,
    /// The iteration limit per load.
    MaxIter,
    /// A mean nominal pressure.
    Pressure,
    /// A rigid approach.
    Approach,
    /// The threads a batch or a contact solves on.
    Threads,
    /// The composite contact modulus E*.
    Modulus,
    /// Young's modulus of body 1.
    E1,
    /// Poisson's ratio of body 1.
    Nu1,
    /// Young's modulus of body 2.
    E2,
    /// Poisson's ratio of body 2.
    Nu2,
    /// The yield pressure p_max.
    Pmax,
    /// The yield strength of the softer body.
    YieldStrength,
    /// The depths of the stresses below the surface.
    Stress,
    /// The Poisson's ratio of the body of the stresses, with E*.
    Nu,
    /// The body of the stresses, 1 or 2.
    StressBody,
}

impl Setting {
    /// The canonical name: the manifest's key and Python's keyword (`tol`,
    /// `max_iter`, `pressure`, `yield_strength`, `stress_body`...).
    pub fn name(self) -> &'static str {
        match self {
            Setting::Tol => "tol",
            Setting::MaxIter => "max_iter",
            Setting::Pressure => "pressure",
            Setting::Approach => "approach",
            Setting::Threads => "threads",
            Setting::Modulus => "modulus",
            Setting::E1 => "e1",
            Setting::Nu1 => "nu1",
            Setting::E2 => "e2",
            Setting::Nu2 => "nu2",
            Setting::Pmax => "pmax",
            Setting::YieldStrength => "yield_strength",
            Setting::Stress => "stress",
            Setting::Nu => "nu",
            Setting::StressBody => "stress_body",
        }
    }
}

/// A setting that is refused, and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{} {problem}", setting.name())]
pub struct SettingError {
    /// Which setting.
    pub setting: Setting,
    /// What is wrong, worded to follow the setting's name or flag:
    /// "must be positive, got 0".
    pub problem: String,
}

impl SettingError {
    /// The refusal of `setting`, for `problem` (worded to follow its name).
    pub fn new(setting: Setting, problem: String) -> Self {
        SettingError { setting, problem }
    }

    /// The message with the setting named as `name` (a flag such as
    /// `--tol`, or a manifest key such as `[solver] tol`).
    pub fn named(&self, name: impl fmt::Display) -> String {
        format!("{name} {}", self.problem)
    }
}

/// The solver options from a tolerance, an iteration limit and a restart
/// rule (each the default of [`SolverOptions`] when not given), checked:
/// `tol` positive and below 0.1, `max_iter` at least 1.
pub fn solver_options(
    tol: Option<f64>,
    max_iter: Option<usize>,
    restart: Option<Restart>,
) -> Result<SolverOptions, SettingError> {
    let defaults = SolverOptions::default();
    let tol = tol.unwrap_or(defaults.tol);
    if !(tol.is_finite() && tol > 0.0) {
        return Err(SettingError::new(Setting::Tol, format!("must be positive, got {tol}")));
    }
    if tol >= 0.1 {
        return Err(SettingError::new(
            Setting::Tol,
            format!(
                "{tol}: a relative change of 10 % or more per iteration stops before the contact is found; the \
                 default is {:e}",
                defaults.tol
            ),
        ));
    }
    let max_iter = max_iter.unwrap_or(defaults.max_iter);
    if max_iter == 0 {
        return Err(SettingError::new(Setting::MaxIter, "must be at least 1".into()));
    }
    Ok(SolverOptions { tol, max_iter, restart: restart.unwrap_or(defaults.restart) })
}

/// Checks mean nominal pressures (Pa): positive and finite, and at most
/// `p_max`, since a mean pressure above it cannot be carried even in full
/// contact.
pub fn check_pressures(pressures: &[f64], pmax: Option<f64>) -> Result<(), SettingError> {
    for &p in pressures {
        if !(p.is_finite() && p > 0.0) {
            return Err(SettingError::new(Setting::Pressure, format!("must be positive, got {p} Pa")));
        }
        if let Some(c) = pmax.filter(|&c| p > c) {
            return Err(SettingError::new(
                Setting::Pressure,
                format!(
                    "{} exceeds p_max {}: the load cannot be carried even in full contact",
                    format_pressure(p),
                    format_pressure(c)
                ),
            ));
        }
    }
    Ok(())
}

/// Refuses rigid approaches (m) that are not positive: the distance the
/// flat moves in past first touching the highest point. (The solver takes
/// zero or less as no contact; given by a user it is a mistake.)
pub fn check_approaches(approaches: &[f64]) -> Result<(), SettingError> {
    match approaches.iter().find(|w| !(w.is_finite() && **w > 0.0)) {
        Some(w) => Err(SettingError::new(
            Setting::Approach,
            format!(
                "must be positive (the distance the flat moves in past first touching the highest point), got {}",
                format_length(*w)
            ),
        )),
        None => Ok(()),
    }
}

/// The most threads a batch or a contact may be given on this machine, and
/// its cores: 64, and at most four a core (more only slows the solves down
/// and costs memory).
pub fn most_threads() -> (usize, usize) {
    let cores = std::thread::available_parallelism().map_or(1, |c| c.get());
    (64.min(4 * cores), cores)
}

/// Refuses more threads than [`most_threads`] (0, every core, is allowed);
/// the problem is worded to follow the number given (`100 threads: at most
/// 8 on this machine ...`).
pub fn check_threads(threads: usize) -> Result<(), SettingError> {
    let (most, cores) = most_threads();
    if threads > most {
        return Err(SettingError::new(
            Setting::Threads,
            format!("at most {most} on this machine ({cores} cores; 0 uses every core)"),
        ));
    }
    Ok(())
}

/// The levelling of a measured scan when none is asked for: the
/// least-squares plane for the non-periodic half-space, the mean alone for
/// the periodic one (removing a tilt would break the periodicity).
pub fn default_level(boundary: Boundary) -> Level {
    match boundary {
        Boundary::Periodic => Level::Mean,
        Boundary::NonPeriodic => Level::Plane,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solver_options_default_what_is_not_given_and_refuse_implausible_values() {
        assert_eq!(solver_options(None, None, None).unwrap(), SolverOptions::default());
        let o = solver_options(Some(1e-6), Some(20), Some(Restart::OnEntry)).unwrap();
        assert_eq!((o.tol, o.max_iter, o.restart), (1e-6, 20, Restart::OnEntry));
        for bad in [0.0, -1e-8, f64::NAN, f64::INFINITY] {
            let e = solver_options(Some(bad), None, None).unwrap_err();
            assert_eq!(e.setting, Setting::Tol);
            assert!(e.named("--tol").starts_with("--tol must be positive"), "{e}");
        }
        let e = solver_options(Some(0.5), None, None).unwrap_err();
        assert_eq!(e.named("--tol"), format!("--tol {}", e.problem));
        assert!(e.problem.starts_with("0.5: a relative change of 10 % or more"), "{e}");
        assert!(solver_options(Some(0.09), None, None).is_ok());
        let e = solver_options(None, Some(0), None).unwrap_err();
        assert_eq!(e.named("[solver] max_iter"), "[solver] max_iter must be at least 1");
    }

    #[test]
    fn pressures_must_be_positive_and_at_most_pmax() {
        assert!(check_pressures(&[1e6, 3e9], Some(3e9)).is_ok());
        assert!(check_pressures(&[1e12], None).is_ok());
        let e = check_pressures(&[1e6, 0.0], None).unwrap_err();
        assert_eq!(e.to_string(), "pressure must be positive, got 0 Pa");
        let e = check_pressures(&[1e7], Some(1e6)).unwrap_err();
        assert!(e.problem.starts_with("10.000 MPa exceeds p_max 1.000 MPa"), "{e}");
    }

    #[test]
    fn periodic_surfaces_keep_their_tilt() {
        assert_eq!(default_level(Boundary::Periodic), Level::Mean);
        assert_eq!(default_level(Boundary::NonPeriodic), Level::Plane);
    }
}
