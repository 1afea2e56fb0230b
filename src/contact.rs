//! The contact of a surface against a flat, load after load: the library's
//! main entry point.
//!
//! ```
//! use asperity::contact::Contact;
//! use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};
//! use asperity::surface::Surface;
//!
//! // A 64 x 64 rough surface, 0.5 um pixels, rms slope 0.1.
//! let dx = 0.5e-6;
//! let heights = with_rms_slope(self_affine(&SelfAffine::square(64, 0.8, 1)), dx, dx, 0.1);
//! let surface = Surface::new(heights, dx, dx).unwrap();
//! let mut contact = Contact::new(&surface).modulus(100e9).pmax(3e9).build().unwrap();
//! // Loads in any order: solved increasing, each warm-started from the
//! // previous one, returned in the order given.
//! let curve = contact.curve(&[100e6, 10e6]).unwrap();
//! assert!(curve[0].area_fraction() > curve[1].area_fraction());
//! // The pressure carries the load: its mean is the mean pressure.
//! let mean = curve[1].pressure.mean().unwrap();
//! assert!((mean / 10e6 - 1.0).abs() < 1e-9);
//! ```

use std::ops::ControlFlow;

use crate::elastic::Boundary;
use crate::material::{Material, MaterialError, Stiffness, Yield};
use crate::setup::CaseSetup;
use crate::solver::{
    ContactSolution, Control, HalfResolution, InitialPressure, Restart, Solver, SolverError, SolverOptions, Termination,
};
use crate::summary::{CaseSummary, SurfaceContext};
use crate::surface::{HolePolicy, Surface, SurfaceError};

/// Why a contact could not be set up or solved.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ContactError {
    /// No modulus was given.
    #[error("the contact modulus is not given: give E* or the two bodies' moduli and Poisson's ratios")]
    NoModulus,
    /// The material's numbers are not valid.
    #[error(transparent)]
    Material(#[from] MaterialError),
    /// The surface's holes could not be handled as asked.
    #[error(transparent)]
    Surface(#[from] SurfaceError),
    /// The solver refused the problem.
    #[error(transparent)]
    Solver(#[from] SolverError),
}

/// The settings of a [`Contact`], made by [`Contact::new`].
#[derive(Clone, Debug)]
pub struct ContactBuilder<'s> {
    surface: &'s Surface,
    stiffness: Option<Stiffness>,
    yield_: Yield,
    boundary: Boundary,
    options: SolverOptions,
    holes: HolePolicy,
    warm_start: bool,
    check_resolution: bool,
}

impl<'s> ContactBuilder<'s> {
    /// Everything a case set-up gives ([`CaseSetup`]): the material, the
    /// half-space, the solver options, the warm start and the resolution
    /// check.
    pub fn setup(self, setup: &CaseSetup) -> Self {
        self.stiffness(setup.material.stiffness)
            .yielding(setup.material.yield_)
            .boundary(setup.boundary)
            .options(setup.options)
            .warm_start(setup.warm_start)
            .check_resolution(setup.check_resolution)
    }

    /// The composite contact modulus `E*` (Pa).
    pub fn modulus(mut self, modulus: f64) -> Self {
        self.stiffness = Some(Stiffness::Modulus(modulus));
        self
    }

    /// The two bodies' Young's moduli (Pa) and Poisson's ratios, instead of
    /// `E*` (`e2 = f64::INFINITY` for a rigid counter-body).
    pub fn bodies(mut self, e1: f64, nu1: f64, e2: f64, nu2: f64) -> Self {
        self.stiffness = Some(Stiffness::Bodies { e1, nu1, e2, nu2 });
        self
    }

    /// The material's stiffness, however given.
    pub fn stiffness(mut self, stiffness: Stiffness) -> Self {
        self.stiffness = Some(stiffness);
        self
    }

    /// The yield pressure `p_max` (Pa): nodal pressures are capped there.
    pub fn pmax(mut self, pmax: f64) -> Self {
        self.yield_ = Yield::Pmax(pmax);
        self
    }

    /// Where the contact yields, however given (the default: elastic).
    pub fn yielding(mut self, yield_: Yield) -> Self {
        self.yield_ = yield_;
        self
    }

    /// The half-space: [`Boundary::NonPeriodic`] (the default, DC-FFT) or
    /// [`Boundary::Periodic`].
    pub fn boundary(mut self, boundary: Boundary) -> Self {
        self.boundary = boundary;
        self
    }

    /// Periodic (`true`) or non-periodic half-space.
    pub fn periodic(self, periodic: bool) -> Self {
        self.boundary(if periodic { Boundary::Periodic } else { Boundary::NonPeriodic })
    }

    /// The accuracy goal: the relative change of the pressure per iteration
    /// (the paper's eq. 17; default 1e-8).
    pub fn tol(mut self, tol: f64) -> Self {
        self.options.tol = tol;
        self
    }

    /// The most iterations of one solve (default 5000).
    pub fn max_iter(mut self, max_iter: usize) -> Self {
        self.options.max_iter = max_iter;
        self
    }

    /// When the conjugate direction restarts (default never).
    pub fn restart(mut self, restart: Restart) -> Self {
        self.options.restart = restart;
        self
    }

    /// All solver options at once.
    pub fn options(mut self, options: SolverOptions) -> Self {
        self.options = options;
        self
    }

    /// What to do with the surface's undefined points (default: fill them).
    pub fn holes(mut self, holes: HolePolicy) -> Self {
        self.holes = holes;
        self
    }

    /// Start each solve from the previous solution (the default) or afresh.
    pub fn warm_start(mut self, warm_start: bool) -> Self {
        self.warm_start = warm_start;
        self
    }

    /// Solves every case a second time on every second point of the
    /// surface (same size, half the resolution: a quarter of the nodes) and
    /// reports its area and plastic fractions with the case
    /// (`ContactSolution::half_resolution`), so that the caller sees whether
    /// the scan resolves the contact. Off by default.
    pub fn check_resolution(mut self, check: bool) -> Self {
        self.check_resolution = check;
        self
    }

    /// Checks the settings, handles the surface's holes and plans the
    /// elastic operator: the contact is ready to solve loads.
    pub fn build(self) -> Result<Contact, ContactError> {
        let half = if self.check_resolution {
            let coarse = self.surface.every_second_point()?;
            Some(Box::new(ContactBuilder { surface: &coarse, check_resolution: false, ..self.clone() }.build()?))
        } else {
            None
        };
        let material = Material::new(self.stiffness.ok_or(ContactError::NoModulus)?, self.yield_)?;
        self.options.check()?;
        let (heights, excluded) = self.surface.for_contact(self.holes)?;
        let solver = Solver::with_excluded(
            heights.view(),
            excluded.as_ref(),
            self.surface.grid(),
            material.modulus,
            self.boundary,
        )?;
        let context = SurfaceContext::new(self.surface, material.modulus, self.holes);
        let warnings = match self.boundary {
            Boundary::Periodic => self.surface.periodic_edge_warning().into_iter().collect(),
            Boundary::NonPeriodic => Vec::new(),
        };
        Ok(Contact {
            warnings,
            solver,
            material,
            options: self.options,
            warm_start: self.warm_start,
            solved_before: false,
            context,
            half,
        })
    }
}

/// The contact of one surface against a flat, ready to solve loads one after
/// another: the elastic operator is planned once, and each solve starts from
/// the previous solution.
pub struct Contact {
    solver: Solver,
    material: Material,
    options: SolverOptions,
    warm_start: bool,
    /// Whether the solver holds a solution, the next solve's start (the
    /// solver keeps the last pressure: no copy of it here).
    solved_before: bool,
    /// The surface's Sq, Sdq and filled points, for the summaries.
    context: SurfaceContext,
    /// The same contact on every second point, for the resolution check.
    half: Option<Box<Contact>>,
    /// What the user should know of the contact as set up.
    warnings: Vec<String>,
}

impl Contact {
    /// The settings of the contact of `surface` (m, undefined points NaN):
    /// give at least the modulus, then [`ContactBuilder::build`].
    // `Contact::new(&surface)...build()` reads as the contact it makes.
    #[allow(clippy::new_ret_no_self)]
    pub fn new(surface: &Surface) -> ContactBuilder<'_> {
        ContactBuilder {
            surface,
            stiffness: None,
            yield_: Yield::Elastic,
            boundary: Boundary::NonPeriodic,
            options: SolverOptions::default(),
            holes: HolePolicy::Fill,
            warm_start: true,
            check_resolution: false,
        }
    }

    /// The material, checked.
    pub fn material(&self) -> &Material {
        &self.material
    }

    /// What the user should know of the contact as it is set up, such as a
    /// periodic half-space over a scan whose opposite edges do not match
    /// ([`Surface::periodic_edge_warning`]).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The solver options.
    pub fn options(&self) -> &SolverOptions {
        &self.options
    }

    /// What the summaries read the solutions against: the surface's Sq and
    /// Sdq, E* and the points whose heights were filled.
    pub fn context(&self) -> &SurfaceContext {
        &self.context
    }

    /// The summary of `solution`, a solution of this contact, in its context
    /// (`CaseSummary::in_context`).
    pub fn summary(&self, solution: &ContactSolution) -> CaseSummary {
        CaseSummary::in_context(solution, &self.context)
    }

    /// The underlying solver (its grid and boundary).
    pub fn solver(&self) -> &Solver {
        &self.solver
    }

    /// Solves the contact at the mean nominal pressure `mean_pressure` (Pa),
    /// starting from the previous solution (scaled to the new load).
    pub fn solve(&mut self, mean_pressure: f64) -> Result<ContactSolution, ContactError> {
        self.solve_observed(mean_pressure, &mut |_, _| ControlFlow::Continue(()))
    }

    /// As [`Contact::solve`], calling `observer(iteration, error)` after
    /// every iteration; `ControlFlow::Break` stops the solve there (its
    /// solution then says `Termination::Interrupted`).
    pub fn solve_observed(
        &mut self,
        mean_pressure: f64,
        observer: &mut dyn FnMut(usize, f64) -> ControlFlow<()>,
    ) -> Result<ContactSolution, ContactError> {
        self.solve_controlled(Control::Load, mean_pressure, observer)
    }

    /// Solves the contact at the rigid approach `approach` (m; from the
    /// highest point of the surface as solved, levelled and filled, and for
    /// a periodic surface with a deflection of zero mean): displacement
    /// control, the load free (the solution's `mean_pressure`). Starts
    /// from the previous solution as it is.
    pub fn solve_approach(&mut self, approach: f64) -> Result<ContactSolution, ContactError> {
        self.solve_approach_observed(approach, &mut |_, _| ControlFlow::Continue(()))
    }

    /// As [`Contact::solve_approach`], with an observer as in
    /// [`Contact::solve_observed`].
    pub fn solve_approach_observed(
        &mut self,
        approach: f64,
        observer: &mut dyn FnMut(usize, f64) -> ControlFlow<()>,
    ) -> Result<ContactSolution, ContactError> {
        self.solve_controlled(Control::Approach, approach, observer)
    }

    /// One solve at `value`, the mean pressure (Pa) or the approach (m) as
    /// `control` says, from the previous solution; then, with the
    /// resolution check, the same on every second point.
    fn solve_controlled(
        &mut self,
        control: Control,
        value: f64,
        observer: &mut dyn FnMut(usize, f64) -> ControlFlow<()>,
    ) -> Result<ContactSolution, ContactError> {
        let initial =
            if self.solved_before && self.warm_start { InitialPressure::Last } else { InitialPressure::Uniform };
        let (pmax, options) = (self.material.pmax, &self.options);
        let mut solution = match control {
            Control::Load => self.solver.solve_observed(value, pmax, options, initial, observer)?,
            Control::Approach => self.solver.solve_approach_observed(value, pmax, options, initial, observer)?,
        };
        self.solved_before = true;
        if let Some(half) = self.half.as_deref_mut().filter(|_| solution.termination != Termination::Interrupted) {
            solution.half_resolution = Some(HalfResolution::of(&half.solve_controlled(control, value, observer)?));
        }
        Ok(solution)
    }

    /// Refuses, before any solve, loads or approaches (`values`, as
    /// `control` says) so far beyond the scale of this surface and modulus
    /// that their solves would overflow a double
    /// ([`crate::solver::SolverError::BeyondDouble`]).
    pub fn check_scale(&self, control: Control, values: &[f64]) -> Result<(), ContactError> {
        for &v in values {
            self.solver.check_scale(control, v)?;
        }
        Ok(())
    }

    /// Forgets the previous solution: the next solve starts afresh.
    pub fn forget(&mut self) {
        self.solved_before = false;
        if let Some(half) = self.half.as_deref_mut() {
            half.forget();
        }
    }

    /// Solves every load of `pressures` (Pa), in increasing order (each from
    /// the previous, lower one), and returns the solutions in the order given.
    pub fn curve(&mut self, pressures: &[f64]) -> Result<Vec<ContactSolution>, ContactError> {
        self.curve_observed(pressures, &mut |_, _, _| ControlFlow::Continue(()))
    }

    /// As [`Contact::curve`], calling `observer(load index, iteration,
    /// error)` after every iteration; `ControlFlow::Break` stops the solve at
    /// hand and the curve with it: the solutions returned are those solved,
    /// in the order given, the stopped one with `Termination::Interrupted`.
    pub fn curve_observed(
        &mut self,
        pressures: &[f64],
        observer: &mut dyn FnMut(usize, usize, f64) -> ControlFlow<()>,
    ) -> Result<Vec<ContactSolution>, ContactError> {
        self.in_increasing_order(Control::Load, pressures, observer)
    }

    /// As [`Contact::curve`] for the rigid approaches `approaches` (m).
    pub fn approach_curve(&mut self, approaches: &[f64]) -> Result<Vec<ContactSolution>, ContactError> {
        self.approach_curve_observed(approaches, &mut |_, _, _| ControlFlow::Continue(()))
    }

    /// As [`Contact::curve_observed`] for the rigid approaches `approaches`
    /// (m).
    pub fn approach_curve_observed(
        &mut self,
        approaches: &[f64],
        observer: &mut dyn FnMut(usize, usize, f64) -> ControlFlow<()>,
    ) -> Result<Vec<ContactSolution>, ContactError> {
        self.in_increasing_order(Control::Approach, approaches, observer)
    }

    /// Solves `values` (mean pressures or approaches, as `control` says)
    /// in increasing order, each from the previous, and returns the
    /// solutions in the order given (those solved, when the observer stops
    /// one).
    fn in_increasing_order(
        &mut self,
        control: Control,
        values: &[f64],
        observer: &mut dyn FnMut(usize, usize, f64) -> ControlFlow<()>,
    ) -> Result<Vec<ContactSolution>, ContactError> {
        let mut solved: Vec<Option<ContactSolution>> = (0..values.len()).map(|_| None).collect();
        self.solve_each(control, values, observer, |_, k, solution| {
            solved[k] = Some(solution);
            Ok::<(), ContactError>(())
        })?;
        Ok(solved.into_iter().flatten().collect())
    }

    /// Solves `values` (mean pressures in Pa or approaches in m, as
    /// `control` says) in increasing order, each from the previous, and hands
    /// each solution to `visit(contact, index in values, solution)` as soon
    /// as it is solved (the contact for what needs it beside the solution,
    /// such as [`Contact::summary`]). Nothing is kept between the calls, so a curve of large maps
    /// holds one solution at a time. `observer` is as for
    /// [`Contact::curve_observed`]; after an interrupted solve (handed to
    /// `visit` too) the rest is not solved. The first error, of a solve or of
    /// `visit`, ends the curve.
    pub fn solve_each<E: From<ContactError>>(
        &mut self,
        control: Control,
        values: &[f64],
        observer: &mut dyn FnMut(usize, usize, f64) -> ControlFlow<()>,
        mut visit: impl FnMut(&Self, usize, ContactSolution) -> Result<(), E>,
    ) -> Result<(), E> {
        let mut order: Vec<usize> = (0..values.len()).collect();
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
        for k in order {
            let solution = self.solve_controlled(control, values[k], &mut |it, e| observer(k, it, e))?;
            let stop = solution.termination == Termination::Interrupted;
            visit(self, k, solution)?;
            if stop {
                break;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::{Control, Termination};
    use crate::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};

    fn rough(n: usize) -> Surface {
        let dx = 1e-6;
        Surface::new(with_rms_slope(self_affine(&SelfAffine::square(n, 0.8, 3)), dx, dx, 0.1), dx, dx).unwrap()
    }

    #[test]
    fn solve_each_hands_over_every_solution_in_increasing_order_with_its_index() {
        let s = rough(32);
        let loads = [1e9, 1e7, 1e8];
        let mut c = Contact::new(&s).modulus(100e9).pmax(3e9).build().unwrap();
        let mut seen = Vec::new();
        c.solve_each(Control::Load, &loads, &mut |_, _, _| ControlFlow::Continue(()), |_, k, solution| {
            seen.push((k, solution.mean_pressure));
            Ok::<(), ContactError>(())
        })
        .unwrap();
        assert_eq!(seen, [(1, 1e7), (2, 1e8), (0, 1e9)]);
        // The same solutions as the curve that keeps them.
        let mut kept = Contact::new(&s).modulus(100e9).pmax(3e9).build().unwrap();
        let curve = kept.curve(&loads).unwrap();
        let mut again = Contact::new(&s).modulus(100e9).pmax(3e9).build().unwrap();
        again
            .solve_each(Control::Load, &loads, &mut |_, _, _| ControlFlow::Continue(()), |_, k, solution| {
                assert_eq!(solution.pressure, curve[k].pressure);
                assert_eq!(solution.gap, curve[k].gap);
                Ok::<(), ContactError>(())
            })
            .unwrap();
    }

    #[test]
    fn a_visit_that_fails_ends_the_curve_with_its_error() {
        let s = rough(32);
        let mut c = Contact::new(&s).modulus(100e9).pmax(3e9).build().unwrap();
        let mut calls = 0;
        let result = c.solve_each(Control::Load, &[1e7, 1e8], &mut |_, _, _| ControlFlow::Continue(()), |_, _, _| {
            calls += 1;
            // Any error will do; this one no solve of this contact gives.
            Err(ContactError::NoModulus)
        });
        assert!(matches!(result, Err(ContactError::NoModulus)), "{result:?}");
        assert_eq!(calls, 1);
    }

    #[test]
    fn a_curve_is_solved_increasing_and_returned_in_the_order_given() {
        let s = rough(32);
        let mut c = Contact::new(&s).modulus(100e9).pmax(3e9).build().unwrap();
        let curve = c.curve(&[1e9, 1e7, 1e8]).unwrap();
        let loads: Vec<f64> = curve.iter().map(|r| r.mean_pressure).collect();
        assert_eq!(loads, [1e9, 1e7, 1e8]);
        assert!(curve.iter().all(|r| r.termination == Termination::Converged));
        // The same answers as cold solves, to the tolerance.
        for r in &curve {
            let mut cold = Contact::new(&s).modulus(100e9).pmax(3e9).warm_start(false).build().unwrap();
            let again = cold.solve(r.mean_pressure).unwrap();
            let diff = (&again.pressure - &r.pressure).mapv(f64::abs).sum() / r.pressure.sum();
            assert!(diff < 1e-5, "{diff}");
        }
    }

    #[test]
    fn an_approach_curve_is_solved_increasing_and_warm_starts_reach_the_cold_answer() {
        let s = rough(32);
        let mut c = Contact::new(&s).modulus(100e9).pmax(3e9).build().unwrap();
        let curve = c.approach_curve(&[0.3e-6, 0.1e-6, 0.2e-6]).unwrap();
        let approaches: Vec<f64> = curve.iter().map(|r| r.approach).collect();
        assert_eq!(approaches, [0.3e-6, 0.1e-6, 0.2e-6]);
        assert!(curve.iter().all(|r| r.termination == Termination::Converged && r.control == Control::Approach));
        assert!(curve[1].mean_pressure < curve[2].mean_pressure && curve[2].mean_pressure < curve[0].mean_pressure);
        for r in &curve {
            let mut cold = Contact::new(&s).modulus(100e9).pmax(3e9).warm_start(false).build().unwrap();
            let again = cold.solve_approach(r.approach).unwrap();
            assert_eq!(again.contact_nodes, r.contact_nodes);
            assert!((again.mean_pressure / r.mean_pressure - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn the_resolution_check_is_the_same_case_solved_on_every_second_point() {
        let s = rough(64);
        let mut c = Contact::new(&s).modulus(100e9).pmax(3e9).check_resolution(true).build().unwrap();
        let coarse = s.every_second_point().unwrap();
        assert_eq!((coarse.grid().nx, coarse.grid().dx), (32, 2e-6));
        let mut direct = Contact::new(&coarse).modulus(100e9).pmax(3e9).build().unwrap();
        for (r, d) in c.curve(&[1e8, 3e8]).unwrap().iter().zip(direct.curve(&[1e8, 3e8]).unwrap()) {
            let half = r.half_resolution.expect("checked");
            assert_eq!((half.area_fraction, half.plastic_fraction), (d.area_fraction(), d.plastic_fraction()));
            assert!(half.converged);
            let summary = c.summary(r);
            assert_eq!(summary.area_fraction_half, Some(d.area_fraction()));
            let change = summary.area_fraction_half_change.unwrap();
            assert_eq!(change, d.area_fraction() / r.area_fraction() - 1.0);
        }
        // Without the check: nothing.
        let mut plain = Contact::new(&s).modulus(100e9).build().unwrap();
        let r = plain.solve(1e8).unwrap();
        assert!(r.half_resolution.is_none() && plain.summary(&r).area_fraction_half.is_none());
    }

    #[test]
    fn an_observer_can_stop_a_solve() {
        let s = rough(32);
        let mut c = Contact::new(&s).modulus(100e9).build().unwrap();
        let r = c
            .solve_observed(1e8, &mut |it, _| if it >= 2 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) });
        let r = r.unwrap();
        assert_eq!((r.termination, r.iterations, r.converged), (Termination::Interrupted, 2, false));
        let curve = c.curve_observed(&[1e7, 1e8], &mut |k, _, _| {
            if k == 1 { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
        });
        let curve = curve.unwrap();
        assert_eq!(curve.len(), 2);
        assert_eq!(curve[1].termination, Termination::Interrupted);
    }

    #[test]
    fn settings_are_checked_when_built() {
        let s = rough(8);
        assert_eq!(Contact::new(&s).build().err(), Some(ContactError::NoModulus));
        assert!(matches!(Contact::new(&s).modulus(-1.0).build(), Err(ContactError::Material(_))));
        assert!(matches!(Contact::new(&s).modulus(1e9).pmax(0.0).build(), Err(ContactError::Material(_))));
        assert!(matches!(Contact::new(&s).modulus(1e9).tol(0.0).build(), Err(ContactError::Solver(_))));
        let mut h = s.heights().clone();
        h[[2, 2]] = f64::NAN;
        let holed = Surface::new(h, 1e-6, 1e-6).unwrap();
        assert!(matches!(
            Contact::new(&holed).modulus(1e9).holes(HolePolicy::Error).build(),
            Err(ContactError::Surface(SurfaceError::Holes { .. }))
        ));
        assert!(Contact::new(&holed).modulus(1e9).holes(HolePolicy::Low).build().is_ok());
    }
}
