//! What is reported of one solved case: [`CaseSummary`], the scalars of a
//! [`ContactSolution`] with their units in their names.
//!
//! One struct serves every writer: the table and the `cases` of
//! `asperity solve --json`, the rows of a batch's `results.jsonl` and
//! `results.csv` (whose header is derived from its serde form, see
//! [`crate::batch`]), and `Solution.to_dict()` in Python. A field added here
//! appears in all of them.
//!
//! ```
//! use asperity::summary::CaseSummary;
//! use asperity::{contact::Contact, surface::Surface};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let heights = ndarray::Array2::from_shape_fn((32, 32), |(y, x)| {
//!     1e-7 * ((x as f64 * 0.7).sin() + (y as f64 * 0.4).cos())
//! });
//! let surface = Surface::new(heights, 1e-6, 1e-6)?;
//! let mut contact = Contact::new(&surface).modulus(1e11).periodic(true).build()?;
//! let solution = contact.solve(1e7)?;
//! let case = CaseSummary::new(&solution, surface.grid());
//! assert_eq!(case.area_fraction, solution.area_fraction());
//! assert!((case.load_n - 1e7 * 32e-6 * 32e-6).abs() < 1e-12);
//! println!("{}", serde_json::to_string_pretty(&case)?);
//! # Ok(())
//! # }
//! ```

use serde::{Deserialize, Deserializer, Serialize};

use ndarray::{Array2, Zip};

use crate::elastic::Grid;
use crate::solver::{ContactSolution, Termination};
use crate::stress::StressSummary;
use crate::surface::{HolePolicy, Surface};

/// The scalars of one solved case.
///
/// Quantities that a record may lack (rows written by earlier versions of
/// asperity, before they were kept) read back as NaN or `None` and are
/// written as `null` in JSON and an empty field in CSV, never as a made-up
/// number.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CaseSummary {
    /// Mean nominal pressure `W / (Lx Ly)` (Pa).
    pub mean_pressure_pa: f64,
    /// Load `W = p Lx Ly` (N); for a profile, on a strip one pixel wide
    /// (see `load_n_per_m`).
    pub load_n: f64,
    /// Real contact area fraction `|A| / |D|`.
    pub area_fraction: f64,
    /// Plastic fraction `|P| / |A|`.
    pub plastic_fraction: f64,
    /// Nodes in contact (`p > 0`).
    pub contact_nodes: usize,
    /// Nodes at the cap (`p = p_max`).
    pub plastic_nodes: usize,
    /// Rigid approach `w` (m).
    pub approach_m: f64,
    /// Mean gap over the surface, contact counting as 0 (m).
    pub mean_gap_m: f64,
    /// Iterations done.
    pub iterations: usize,
    /// The relative error reached the tolerance and the load is carried.
    pub converged: bool,
    /// Wall time of the solve (s).
    pub seconds: f64,
    /// Largest nodal pressure (Pa).
    pub max_pressure_pa: f64,
    /// Last relative error (paper eq. 17).
    #[serde(deserialize_with = "number_or_nan")]
    pub error: f64,
    /// Largest complementarity residual, relative to the height range.
    #[serde(deserialize_with = "number_or_nan")]
    pub residual: f64,
    /// Contact nodes on the border of a non-periodic scan (a non-zero count
    /// means the scan is too small for the load).
    pub edge_contact_nodes: usize,
    /// Why the iterations stopped: `converged`, `iteration_limit`,
    /// `load_not_met` or `interrupted`.
    #[serde(default)]
    pub termination: Option<Termination>,
    /// Relative load error `Delta sum(p) / W - 1`.
    #[serde(default = "not_recorded", deserialize_with = "number_or_nan")]
    pub load_error: f64,
    /// Wall time of the iterations alone (s).
    #[serde(default = "not_recorded", deserialize_with = "number_or_nan")]
    pub iteration_seconds: f64,
    /// Convolutions `K p`, `K d` done by the iterations.
    #[serde(default)]
    pub convolutions: Option<usize>,
    /// Wall time inside those convolutions (s).
    #[serde(default = "not_recorded", deserialize_with = "number_or_nan")]
    pub convolution_seconds: f64,
    /// The three complementarity residuals.
    #[serde(default = "Residuals::not_recorded")]
    pub residuals: Residuals,
    /// Real contact area `|A| / |D| Lx Ly` (m^2).
    #[serde(default = "not_recorded", deserialize_with = "number_or_nan")]
    pub contact_area_m2: f64,
    /// Root-mean-square height Sq of the surface solved (m): the levelled
    /// (composite) surface over its defined points, as `asperity stats` gives it.
    #[serde(default = "not_recorded", deserialize_with = "number_or_nan")]
    pub sq_m: f64,
    /// Root-mean-square gradient Sdq of the same points (dimensionless).
    #[serde(default = "not_recorded", deserialize_with = "number_or_nan")]
    pub sdq: f64,
    /// Reduced pressure `p / (E* Sdq)`: at small loads the area fraction of
    /// an elastic contact is about `kappa` times it.
    #[serde(default = "not_recorded", deserialize_with = "number_or_nan")]
    pub reduced_pressure: f64,
    /// `kappa = (|A| / |D|) / (p / (E* Sdq))`; near 2 at small elastic loads
    /// (docs/reading-results.md).
    #[serde(default = "not_recorded", deserialize_with = "number_or_nan")]
    pub kappa: f64,
    /// Contact nodes on points whose heights were filled (holes of the scan
    /// interpolated by `holes = fill`; 0 without holes or with `low`).
    #[serde(default)]
    pub contact_on_filled_nodes: Option<usize>,
    /// Elastic energy stored in the bodies, `1/2 sum p u dx dy` (J), with
    /// `u = K p` the deflection (zero-mean for a periodic surface, whose
    /// rigid mode stores nothing).
    #[serde(default = "not_recorded", deserialize_with = "number_or_nan")]
    pub elastic_energy_j: f64,
    /// With a resolution check: the area fraction of the same case solved
    /// on every second point of the surface (null without the check, or
    /// when that solve did not converge).
    #[serde(default)]
    pub area_fraction_half: Option<f64>,
    /// With a resolution check: the plastic fraction at half the
    /// resolution.
    #[serde(default)]
    pub plastic_fraction_half: Option<f64>,
    /// `area_fraction_half / area_fraction - 1`: how much the area moves
    /// when the resolution is halved (null without the check or without
    /// contact).
    #[serde(default)]
    pub area_fraction_half_change: Option<f64>,
    /// `plastic_fraction_half / plastic_fraction - 1` (null without the
    /// check or without plastic nodes).
    #[serde(default)]
    pub plastic_fraction_half_change: Option<f64>,
    /// For a profile (a line contact): the load per unit length along the
    /// surface's uniform direction, the mean pressure times the profile's
    /// length (N/m; null for a map, whose `load_n` is the load).
    #[serde(default)]
    pub load_n_per_m: Option<f64>,
    /// With stresses below the surface, their largest values (null
    /// without them); the columns stand beside the others.
    #[serde(flatten)]
    pub stress: StressFields,
}

/// The summary of the stresses below the surface of a case
/// ([`StressSummary`]) as the fields of a result (null without them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StressFields {
    /// The largest von Mises stress on the sampled planes (Pa).
    #[serde(default)]
    pub max_von_mises_pa: Option<f64>,
    /// Its depth below the surface (m).
    #[serde(default)]
    pub max_von_mises_depth_m: Option<f64>,
    /// Its position along x from the centre of the first node (m).
    #[serde(default)]
    pub max_von_mises_x_m: Option<f64>,
    /// Its position along y (m).
    #[serde(default)]
    pub max_von_mises_y_m: Option<f64>,
    /// The largest shear stress `(s1 - s3) / 2` on the sampled planes (Pa).
    #[serde(default)]
    pub max_shear_pa: Option<f64>,
    /// The share of the sampled points (every node of every plane) whose
    /// von Mises stress exceeds the yield strength (null without a yield
    /// strength).
    #[serde(default)]
    pub yielded_volume_fraction: Option<f64>,
}

impl StressFields {
    /// The fields of `stress` (all null before a plane).
    pub fn of(stress: &StressSummary) -> Self {
        if stress.points == 0 {
            return StressFields::default();
        }
        StressFields {
            max_von_mises_pa: Some(stress.max_von_mises),
            max_von_mises_depth_m: Some(stress.max_depth),
            max_von_mises_x_m: Some(stress.max_at.0),
            max_von_mises_y_m: Some(stress.max_at.1),
            max_shear_pa: Some(stress.max_shear),
            yielded_volume_fraction: stress.yielded_fraction(),
        }
    }
}

/// What a case's numbers are read against: the surface solved, its
/// material and which of its points were filled. [`crate::contact::Contact`]
/// keeps one for its surface.
#[derive(Clone, Debug)]
pub struct SurfaceContext {
    /// The grid.
    pub grid: Grid,
    /// Sq of the defined points of the surface (m).
    pub sq_m: f64,
    /// Sdq of the defined points of the surface.
    pub sdq: f64,
    /// Composite contact modulus E* (Pa).
    pub contact_modulus_pa: f64,
    /// The points whose heights were filled; `None` when none were.
    pub filled: Option<Array2<bool>>,
}

impl SurfaceContext {
    /// The context of a contact of `surface` (m, undefined points NaN) with
    /// modulus E* (Pa), its holes handled by `holes`.
    pub fn new(surface: &Surface, contact_modulus_pa: f64, holes: HolePolicy) -> Self {
        let stats = surface.stats();
        let filled =
            (holes == HolePolicy::Fill && surface.undefined_points() > 0).then(|| surface.heights().mapv(f64::is_nan));
        SurfaceContext {
            grid: surface.grid(),
            sq_m: stats.moments.sq,
            sdq: stats.slopes.sdq,
            contact_modulus_pa,
            filled,
        }
    }
}

/// Complementarity residuals of a solution, relative to the height range
/// (dimensionless; all zero for an exact solution).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Residuals {
    /// Largest `|g|` on the free contact nodes (`0 < p < p_max`).
    #[serde(deserialize_with = "number_or_nan")]
    pub gap_on_contact: f64,
    /// Largest penetration `-g` out of contact (`p = 0`).
    #[serde(deserialize_with = "number_or_nan")]
    pub penetration_outside: f64,
    /// Largest opening `g > 0` on capped nodes (`p = p_max`).
    #[serde(deserialize_with = "number_or_nan")]
    pub opening_on_capped: f64,
}

impl Default for Residuals {
    fn default() -> Self {
        Residuals::not_recorded()
    }
}

impl Residuals {
    fn not_recorded() -> Self {
        Residuals { gap_on_contact: f64::NAN, penetration_outside: f64::NAN, opening_on_capped: f64::NAN }
    }
}

fn not_recorded() -> f64 {
    f64::NAN
}

/// A number, or NaN where the record holds `null` (JSON has no NaN: serde
/// writes a non-finite float as `null`).
fn number_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

impl CaseSummary {
    /// The fields that are wall-clock times (s): they differ between any two
    /// runs of the same case, every other field is reproduced exactly.
    pub const WALL_TIMES: [&'static str; 3] = ["seconds", "iteration_seconds", "convolution_seconds"];

    /// The summary of `solution`, solved on `grid` (whose area turns the
    /// mean pressure into the load).
    pub fn new(solution: &ContactSolution, grid: Grid) -> Self {
        let (lx, ly) = grid.size();
        let r = &solution.residuals;
        // A coarse solve that did not converge checks nothing: its
        // fractions are left out (null) rather than reported as the check's.
        let half = solution.half_resolution.filter(|h| h.converged);
        // The relative change from `full` to `coarse`; none from zero.
        let change = |coarse: f64, full: f64| (full > 0.0).then(|| coarse / full - 1.0);
        CaseSummary {
            mean_pressure_pa: solution.mean_pressure,
            load_n: solution.mean_pressure * lx * ly,
            area_fraction: solution.area_fraction(),
            plastic_fraction: solution.plastic_fraction(),
            contact_nodes: solution.contact_nodes,
            plastic_nodes: solution.plastic_nodes,
            approach_m: solution.approach,
            mean_gap_m: solution.mean_gap(),
            iterations: solution.iterations,
            converged: solution.converged,
            seconds: solution.timings.total_seconds,
            max_pressure_pa: solution.max_pressure(),
            error: solution.error,
            residual: r.max(),
            edge_contact_nodes: solution.edge_contact_nodes,
            termination: Some(solution.termination),
            load_error: solution.load_error,
            iteration_seconds: solution.timings.iteration_seconds,
            convolutions: Some(solution.timings.convolutions),
            convolution_seconds: solution.timings.convolution_seconds,
            residuals: Residuals {
                gap_on_contact: r.gap_on_contact,
                penetration_outside: r.penetration_outside,
                opening_on_capped: r.opening_on_capped,
            },
            contact_area_m2: solution.area_fraction() * lx * ly,
            sq_m: f64::NAN,
            sdq: f64::NAN,
            reduced_pressure: f64::NAN,
            kappa: f64::NAN,
            contact_on_filled_nodes: None,
            elastic_energy_j: 0.5
                * Zip::from(&solution.pressure).and(&solution.deflection).fold(0.0, |e, &p, &u| e + p * u)
                * grid.dx
                * grid.dy,
            area_fraction_half: half.map(|h| h.area_fraction),
            plastic_fraction_half: half.map(|h| h.plastic_fraction),
            area_fraction_half_change: half.and_then(|h| change(h.area_fraction, solution.area_fraction())),
            plastic_fraction_half_change: half.and_then(|h| change(h.plastic_fraction, solution.plastic_fraction())),
            load_n_per_m: grid.is_profile().then_some(solution.mean_pressure * lx),
            stress: StressFields::default(),
        }
    }

    /// Adds the summary of the stresses below the surface.
    pub fn with_stress(mut self, stress: &StressSummary) -> Self {
        self.stress = StressFields::of(stress);
        self
    }

    /// The summary of `solution` with the surface's context: its Sq and Sdq,
    /// the reduced pressure `p / (E* Sdq)`, `kappa` and the contact nodes on
    /// filled points.
    pub fn in_context(solution: &ContactSolution, context: &SurfaceContext) -> Self {
        let reduced_pressure = solution.mean_pressure / (context.contact_modulus_pa * context.sdq);
        let contact_on_filled_nodes = match &context.filled {
            Some(filled) => {
                Zip::from(&solution.pressure).and(filled).fold(0, |n, &p, &f| n + usize::from(f && p > 0.0))
            }
            None => 0,
        };
        CaseSummary {
            sq_m: context.sq_m,
            sdq: context.sdq,
            reduced_pressure,
            kappa: solution.area_fraction() / reduced_pressure,
            contact_on_filled_nodes: Some(contact_on_filled_nodes),
            ..CaseSummary::new(solution, context.grid)
        }
    }

    /// A warning when the contact reaches the edge of a non-periodic scan,
    /// else `None`. Beyond the scan the half-space carries no load, so the
    /// contact near the edge is less certain than inside; `--periodic` is
    /// no remedy for a scan whose opposite edges do not match (it would
    /// solve a surface with a step along its boundary), so the advice is
    /// what does help.
    pub fn edge_warning(&self) -> Option<String> {
        let n = self.edge_contact_nodes;
        (n > 0).then(|| {
            format!(
                "the contact reaches the edge of the scan ({n} {}): beyond the scan the non-periodic half-space \
                 carries no load, so the contact near the edge is less certain than inside; a larger scan helps, or \
                 one cropped of a raised edge (a periodic solve helps only a scan that is one period)",
                if n == 1 { "node" } else { "nodes" }
            )
        })
    }

    /// A warning when more than 1 % of the contact nodes sit on filled
    /// points (heights the scan did not measure), else `None`.
    pub fn filled_contact_warning(&self) -> Option<String> {
        let on_filled = self.contact_on_filled_nodes?;
        let share = on_filled as f64 / self.contact_nodes.max(1) as f64;
        (share > 0.01).then(|| {
            format!(
                "{on_filled} of the {} contact nodes ({:.1} %) sit on filled holes, heights the scan did not \
                 measure; the contact there is the interpolation's",
                self.contact_nodes,
                100.0 * share
            )
        })
    }

    /// Why the case did not converge, as words to follow "the solve"
    /// (`None` when it converged): the iteration limit with the error
    /// reached, the load not carried, or the caller's interruption.
    pub fn shortfall(&self) -> Option<String> {
        let n = self.iterations;
        match self.termination {
            Some(Termination::Converged) => None,
            Some(Termination::LoadNotMet) => Some(format!(
                "reached the tolerance in {n} iterations but carries the load only to a relative error of {:.1e}",
                self.load_error
            )),
            Some(Termination::Interrupted) => Some(format!("was interrupted after {n} iterations")),
            Some(Termination::IterationLimit) | None if !self.converged => {
                Some(format!("did not converge in {n} iterations (error {:.2e})", self.error))
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::Contact;

    #[test]
    fn a_half_resolution_solve_that_did_not_converge_checks_nothing() {
        let dx = 1e-6;
        let z = crate::surface::synthetic::paraboloid(32, 32, dx, dx, 1e-3);
        let surface = Surface::new(z, dx, dx).unwrap();
        let mut c = Contact::new(&surface).modulus(1e11).check_resolution(true).build().unwrap();
        let mut s = c.solve(1e7).unwrap();
        let grid = surface.grid();
        let checked = CaseSummary::new(&s, grid);
        assert!(checked.area_fraction_half.is_some() && checked.area_fraction_half_change.is_some());
        s.half_resolution = s.half_resolution.map(|h| crate::solver::HalfResolution { converged: false, ..h });
        let unchecked = CaseSummary::new(&s, grid);
        assert_eq!((unchecked.area_fraction_half, unchecked.plastic_fraction_half), (None, None));
        assert_eq!((unchecked.area_fraction_half_change, unchecked.plastic_fraction_half_change), (None, None));
    }

    #[test]
    fn a_case_in_context_reports_the_surface_its_kappa_and_the_contact_on_filled_points() {
        // A bump whose top was not measured: the contact covers filled points.
        let n = 32;
        let mut heights = Array2::from_shape_fn((n, n), |(y, x)| {
            let (dx, dy) = (x as f64 - 15.5, y as f64 - 15.5);
            -1e-9 * (dx * dx + dy * dy)
        });
        for y in 14..18 {
            for x in 14..18 {
                heights[[y, x]] = f64::NAN;
            }
        }
        let surface = Surface::new(heights, 1e-6, 1e-6).unwrap();
        let mut contact = Contact::new(&surface).modulus(1e11).build().unwrap();
        let solution = contact.solve(3e7).unwrap();
        assert!(solution.area_fraction() < 0.5, "{}", solution.area_fraction());
        let case = contact.summary(&solution);
        let stats = surface.stats();
        assert_eq!((case.sq_m, case.sdq), (stats.moments.sq, stats.slopes.sdq));
        assert_eq!(case.reduced_pressure, 3e7 / (1e11 * stats.slopes.sdq));
        assert_eq!(case.kappa, case.area_fraction / case.reduced_pressure);
        assert_eq!(case.contact_area_m2, case.area_fraction * 32e-6 * 32e-6);
        let on_filled = solution
            .pressure
            .indexed_iter()
            .filter(|&((y, x), &p)| p > 0.0 && (14..18).contains(&y) && (14..18).contains(&x))
            .count();
        assert!(on_filled > 0);
        assert_eq!(case.contact_on_filled_nodes, Some(on_filled));
        assert!(case.filled_contact_warning().unwrap().contains("sit on filled holes"));
        // Kept out of contact instead (`low`), no contact is on a filled point.
        let mut low = Contact::new(&surface).modulus(1e11).holes(HolePolicy::Low).build().unwrap();
        let kept_out = low.solve(3e7).unwrap();
        let case = low.summary(&kept_out);
        assert_eq!(case.contact_on_filled_nodes, Some(0));
        assert_eq!(case.filled_contact_warning(), None);
        // Without a context the surface's numbers are not made up.
        let bare = CaseSummary::new(&solution, surface.grid());
        assert!(bare.kappa.is_nan() && bare.sq_m.is_nan() && bare.contact_on_filled_nodes.is_none());
    }

    #[test]
    fn a_record_without_the_later_fields_reads_them_as_not_recorded() {
        let old = r#"{"mean_pressure_pa":1e6,"load_n":1e-4,"area_fraction":0.1,"plastic_fraction":0.0,
            "contact_nodes":10,"plastic_nodes":0,"approach_m":1e-7,"mean_gap_m":2e-7,"iterations":12,
            "converged":true,"seconds":0.1,"max_pressure_pa":3e8,"error":null,"residual":1e-10,
            "edge_contact_nodes":0}"#;
        let case: CaseSummary = serde_json::from_str(old).unwrap();
        assert_eq!(case.termination, None);
        assert_eq!(case.convolutions, None);
        assert!(case.error.is_nan() && case.load_error.is_nan() && case.residuals.gap_on_contact.is_nan());
        // Written back, what was not recorded stays null.
        let text = serde_json::to_string(&case).unwrap();
        assert!(text.contains(r#""termination":null"#) && text.contains(r#""load_error":null"#), "{text}");
        let again: CaseSummary = serde_json::from_str(&text).unwrap();
        assert_eq!(again.contact_nodes, 10);
        assert!(again.load_error.is_nan());
    }
}
