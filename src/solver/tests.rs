//! The fused solver against a plain one, and the solver's own behaviour.
//!
//! The plain solver is the iteration of docs/algorithm.md (the paper's
//! eqs. (7)-(17) with changes 1-4) written out with one loop per step, a
//! convolution given from outside (the influence coefficients summed
//! directly on small grids) and the load shift found by bisection. The
//! fused one reaches the same iterates by other arithmetic: sums taken
//! inside the transforms, `R` from a sum about the previous mean, `<d, K d>`
//! from the spectrum, the gap updated linearly, the load shift from a window
//! of prepared sums. So the two agree to round-off, iteration by iteration.

use ndarray::{Array2, Zip};

use super::iteration::CgState;
use super::*;
use crate::elastic::{love_rectangle, periodic_fourier};

/// Deterministic pseudo-random numbers in [0, 1) (a 64-bit LCG).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

/// A contact problem with random heights.
pub(super) struct Problem {
    pub(super) heights: Array2<f64>,
    pub(super) excluded: Option<Array2<bool>>,
    pub(super) grid: Grid,
    pub(super) boundary: Boundary,
    pub(super) modulus: f64,
    pub(super) mean_pressure: f64,
    pub(super) pmax: Option<f64>,
}

/// Random heights on `ny` x `nx` nodes: a few long waves of random
/// amplitude, direction and phase, and white noise of a tenth of their
/// height; with `holes`, one node in ten excluded.
pub(super) fn random_problem(
    ny: usize,
    nx: usize,
    seed: u64,
    boundary: Boundary,
    pmax: Option<f64>,
    holes: bool,
) -> Problem {
    let mut s = seed;
    let waves: Vec<[f64; 4]> = (0..6)
        .map(|_| [lcg(&mut s), (1.0 + 3.0 * lcg(&mut s)).floor(), (3.0 * lcg(&mut s)).floor(), lcg(&mut s)])
        .collect();
    let tau = std::f64::consts::TAU;
    let heights = Array2::from_shape_fn((ny, nx), |(i, j)| {
        let (x, y) = (j as f64 / nx as f64, i as f64 / ny as f64);
        waves.iter().map(|[a, k, l, phase]| a * (tau * (k * x + l * y + phase)).cos()).sum::<f64>() * 1e-7
    }) + Array2::from_shape_fn((ny, nx), |_| 1e-8 * lcg(&mut s));
    let excluded = holes.then(|| Array2::from_shape_fn((ny, nx), |_| lcg(&mut s) < 0.1));
    let grid = Grid { nx, ny, dx: 1e-6, dy: 1.3e-6 };
    Problem { heights, excluded, grid, boundary, modulus: 1e11, mean_pressure: 5e8, pmax }
}

/// The deflection `u = K p` summed directly from the influence coefficients
/// of the problem's boundary: Love's rectangles on the open half-space, the
/// periodic kernel's Fourier series summed in real space otherwise.
struct DirectSum {
    /// `K` at each offset between two nodes, `[dy, dx]`, from `-(n - 1)`
    /// to `n - 1` (stored at `n - 1 + offset`).
    table: Array2<f64>,
}

impl DirectSum {
    fn new(problem: &Problem) -> Self {
        let Grid { nx, ny, dx, dy } = problem.grid;
        let e = problem.modulus;
        let (lx, ly) = problem.grid.size();
        let table = Array2::from_shape_fn((2 * ny - 1, 2 * nx - 1), |(a, b)| {
            let (oy, ox) = (a as f64 - (ny - 1) as f64, b as f64 - (nx - 1) as f64);
            match problem.boundary {
                Boundary::NonPeriodic => love_rectangle(ox * dx, oy * dy, dx, dy, e),
                Boundary::Periodic => {
                    let mut sum = 0.0;
                    for l in 0..ny {
                        for k in 0..nx {
                            let phase = std::f64::consts::TAU * (k as f64 * ox / nx as f64 + l as f64 * oy / ny as f64);
                            sum += periodic_fourier(k, l, nx, ny, lx, ly, e) * phase.cos();
                        }
                    }
                    sum / (nx * ny) as f64
                }
            }
        });
        DirectSum { table }
    }

    fn apply(&self, p: &Array2<f64>) -> Array2<f64> {
        let (ny, nx) = p.dim();
        let (table, width) = (self.table.as_slice().expect("standard layout"), 2 * nx - 1);
        let p = p.as_slice().expect("standard layout");
        Array2::from_shape_fn((ny, nx), |(i, j)| {
            // Row k of p meets the offsets (i - k, j - l), l = 0..nx: a
            // reversed run of one row of the table.
            let mut u = 0.0;
            for k in 0..ny {
                let offsets = &table[(ny - 1 + i - k) * width + j..][..nx];
                u += offsets.iter().rev().zip(&p[k * nx..(k + 1) * nx]).map(|(k, p)| k * p).sum::<f64>();
            }
            u
        })
    }
}

/// The error (17) and the pressure after each of `iterations` plain
/// iterations of docs/algorithm.md from the uniform pressure, with the
/// convolution `k`.
fn plain_iterations(
    k: &mut dyn FnMut(&Array2<f64>) -> Array2<f64>,
    problem: &Problem,
    restart: Restart,
    iterations: usize,
) -> Vec<(f64, Array2<f64>)> {
    let dim = problem.heights.dim();
    let out = problem.excluded.clone().unwrap_or_else(|| Array2::from_elem(dim, false));
    let top = Zip::from(&problem.heights).and(&out).fold(f64::MIN, |m, &z, &o| if o { m } else { m.max(z) });
    let hi = Zip::from(&problem.heights).and(&out).map_collect(|&z, &o| if o { 0.0 } else { top - z });
    let cap = problem.pmax.unwrap_or(f64::INFINITY);
    let pressure_sum = problem.mean_pressure * hi.len() as f64;
    let touching = out.iter().filter(|&&o| !o).count() as f64;
    let mut p = out.mapv(|o| if o { 0.0 } else { pressure_sum / touching });
    let mut delta = Array2::zeros(dim);
    delta[[0, 0]] = 1.0;
    let mut reentry = 1.0 / k(&delta)[[0, 0]];
    let (mut d, mut r_old, mut conjugate) = (Array2::zeros(dim), 0.0, false);
    let mut history = Vec::new();
    for _ in 0..iterations {
        let free = p.mapv(|p| p > 0.0 && p < cap);
        let n_free = free.iter().filter(|&&f| f).count();
        // (7), (8): the gap and its mean over A - P (or the largest on P).
        let g = k(&p) + &hi;
        let on = |set: &Array2<bool>| g.iter().zip(set).filter(|&(_, &s)| s).map(|(&g, _)| g).collect::<Vec<_>>();
        let capped = p.mapv(|p| p >= cap);
        let mean = if n_free > 0 {
            on(&free).iter().sum::<f64>() / n_free as f64
        } else if capped.iter().any(|&c| c) {
            on(&capped).into_iter().fold(f64::NEG_INFINITY, f64::max)
        } else {
            0.0
        };
        // (9), (10) with change 1, (11).
        let r: f64 = on(&free).iter().map(|g| (g - mean) * (g - mean)).sum();
        let beta = if conjugate && r_old > 0.0 { r / r_old } else { 0.0 };
        r_old = r;
        let d_sum = d.iter().zip(&free).filter(|&(_, &f)| f).map(|(&d, _)| d).sum::<f64>();
        let shift = if n_free > 0 { beta * d_sum / n_free as f64 } else { 0.0 };
        d = Zip::from(&g)
            .and(&d)
            .and(&free)
            .map_collect(|&g, &d, &f| if f { g - mean + beta * d - shift } else { 0.0 });
        // (12).
        let t = k(&d);
        let gd: f64 =
            Zip::from(&g).and(&d).and(&free).fold(0.0, |s, &g, &d, &f| if f { s + (g - mean) * d } else { s });
        let td: f64 = Zip::from(&t).and(&d).and(&free).fold(0.0, |s, &t, &d, &f| if f { s + t * d } else { s });
        let alpha = if n_free > 0 && r > 0.0 && td > 0.0 && (gd / td).is_finite() { gd / td } else { 0.0 };
        if alpha > 0.0 {
            reentry = alpha;
        }
        // (13) with change 2: the trial pressure.
        let mut trial = Zip::from(&p).and(&d).and(&g).map_collect(|&p, &d, &g| {
            if p > 0.0 && p < cap {
                p - alpha * d
            } else if p <= 0.0 {
                -reentry * (g - mean)
            } else {
                cap - reentry * (g - mean)
            }
        });
        Zip::from(&mut trial).and(&out).for_each(|t, &o| {
            if o {
                *t = f64::NEG_INFINITY;
            }
        });
        // (14)-(16), change 3: the load shift by bisection.
        let load = |x: f64| trial.iter().map(|&t| (t + x).clamp(0.0, cap)).sum::<f64>();
        let finite = || trial.iter().copied().filter(|t| t.is_finite());
        let (mut lo, mut hi_x) = (-finite().fold(f64::MIN, f64::max), pressure_sum - finite().fold(f64::MAX, f64::min));
        loop {
            let mid = 0.5 * (lo + hi_x);
            if mid <= lo || mid >= hi_x {
                break;
            }
            if load(mid) < pressure_sum {
                lo = mid;
            } else {
                hi_x = mid;
            }
        }
        let x = if (load(lo) - pressure_sum).abs() <= (load(hi_x) - pressure_sum).abs() { lo } else { hi_x };
        let new = trial.mapv(|t| (t + x).clamp(0.0, cap));
        // (17), and change 4: the restart rule.
        let error = Zip::from(&new).and(&p).fold(0.0, |s, &a, &b| s + (a - b).abs()) / pressure_sum;
        let entries = Zip::from(&p)
            .and(&new)
            .fold(0, |n, &a, &b| n + usize::from((a <= 0.0 && b > 0.0) || (a >= cap && b < cap)));
        conjugate = match restart {
            Restart::Never => true,
            Restart::OnEntry => entries == 0,
        };
        p = new;
        history.push((error, p.clone()));
    }
    history
}

/// The fused solver's error (17) and pressure after each of `iterations`
/// iterations from the uniform pressure.
fn fused_iterations(problem: &Problem, restart: Restart, iterations: usize) -> Vec<(f64, Array2<f64>)> {
    let mut solver = problem.solver();
    let cap = problem.pmax.unwrap_or(f64::INFINITY);
    let pressure_sum = problem.mean_pressure * problem.heights.len() as f64;
    solver
        .initialise(InitialPressure::Uniform, Imposed::Load { mean_pressure: problem.mean_pressure, pressure_sum }, cap)
        .unwrap();
    let mut cg = CgState::new(1.0 / solver.self_compliance, restart);
    let mut history = Vec::new();
    for _ in 0..iterations {
        let error = solver.work.iterate(
            &mut solver.op,
            &solver.separation,
            cap,
            Imposed::Load { mean_pressure: problem.mean_pressure, pressure_sum },
            &mut cg,
        );
        history.push((error, solver.work.pressure(cap)));
    }
    history
}

impl Problem {
    pub(super) fn solver(&self) -> Solver {
        Solver::with_excluded(self.heights.view(), self.excluded.as_ref(), self.grid, self.modulus, self.boundary)
            .unwrap()
    }
}

/// Largest difference of two pressures (Pa) over the largest of the second.
fn pressure_difference(a: &Array2<f64>, b: &Array2<f64>) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, &p| m.max(p));
    Zip::from(a).and(b).fold(0.0f64, |m, &a, &b| m.max((a - b).abs())) / scale
}

/// Round-off, for the pressures (relative to the largest) and the errors
/// (17) of two iterations that differ only in the order of their
/// additions; measured: up to 6e-14 and 4e-15 on the problems below.
const ROUND_OFF: f64 = 1e-12;

/// Checks that the fused iterates are the plain ones to round-off.
fn assert_same_iterates(fused: &[(f64, Array2<f64>)], plain: &[(f64, Array2<f64>)], what: &str) {
    assert_eq!(fused.len(), plain.len());
    for (i, ((error, p), (plain_error, plain_p))) in fused.iter().zip(plain).enumerate() {
        let dp = pressure_difference(p, plain_p);
        assert!(dp <= ROUND_OFF, "{what}, iteration {}: the pressures differ by {dp:.1e} of the largest", i + 1);
        assert!(
            (error - plain_error).abs() <= ROUND_OFF,
            "{what}, iteration {}: error {error:e} against {plain_error:e}",
            i + 1
        );
    }
}

/// The fused and the plain iterations from the same start, 40 of them:
/// the sets settle within 20 (the error is below 1e-12 after 10-32), then
/// linear steps, whose gap is updated rather than convolved, take over.
/// p_max over the mean pressure is not a whole fraction of the nodes: a
/// load the cap alone carries would leave the load shift a flat piece of
/// roots, any of which is right.
fn check_against_the_plain_iteration(boundary: Boundary) {
    for (ny, nx) in [(12, 16), (24, 24)] {
        for pmax in [None, Some(1.3e9)] {
            for holes in [false, true] {
                let problem = random_problem(ny, nx, 7 + nx as u64, boundary, pmax, holes);
                let direct = DirectSum::new(&problem);
                let plain = plain_iterations(&mut |p| direct.apply(p), &problem, Restart::Never, 40);
                let fused = fused_iterations(&problem, Restart::Never, 40);
                let what = format!("{ny}x{nx} {boundary:?}, p_max {pmax:?}, holes {holes}");
                assert_same_iterates(&fused, &plain, &what);
                let (first, last) = (plain[0].0, plain[39].0);
                assert!(first > 0.1 && last < 1e-12, "{what}: errors {first:e} to {last:e}");
            }
        }
    }
}

#[test]
fn fused_iterations_are_the_plain_iterations_to_round_off_periodic() {
    check_against_the_plain_iteration(Boundary::Periodic);
}

#[test]
fn fused_iterations_are_the_plain_iterations_to_round_off_non_periodic() {
    check_against_the_plain_iteration(Boundary::NonPeriodic);
}

#[test]
fn fused_iterations_are_the_plain_ones_with_the_paper_restart_rule() {
    for (boundary, pmax) in [(Boundary::Periodic, Some(1.3e9)), (Boundary::NonPeriodic, None)] {
        let problem = random_problem(24, 24, 11, boundary, pmax, false);
        let direct = DirectSum::new(&problem);
        let plain = plain_iterations(&mut |p| direct.apply(p), &problem, Restart::OnEntry, 30);
        let fused = fused_iterations(&problem, Restart::OnEntry, 30);
        assert_same_iterates(&fused, &plain, &format!("{boundary:?}, p_max {pmax:?}, restart on entry"));
    }
}

#[test]
fn fused_iterations_are_the_plain_ones_on_a_grid_of_several_row_blocks_and_chunks() {
    // 160 x 130 nodes: the operator splits the rows into blocks (more than
    // 128^2 nodes) and the chunked passes have two chunks of 16384 nodes.
    // The direct sum is too slow here; the plain iteration convolves by
    // the operator's own unfused `apply`, which the elastic module's tests
    // check against the direct sums.
    for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
        let problem = random_problem(130, 160, 3, boundary, Some(1.3e9), true);
        let mut op = ElasticOperator::new(problem.grid, problem.modulus, boundary).unwrap();
        assert!(op.row_blocks().count() > 1);
        let mut convolve = |p: &Array2<f64>| {
            let mut u = Array2::zeros(p.dim());
            op.apply(p.view(), u.view_mut());
            u
        };
        let plain = plain_iterations(&mut convolve, &problem, Restart::Never, 12);
        let fused = fused_iterations(&problem, Restart::Never, 12);
        assert_same_iterates(&fused, &plain, &format!("160x130 {boundary:?}"));
    }
}

#[test]
fn a_solve_stops_at_the_plain_iteration_that_meets_the_tolerance() {
    let problem = random_problem(24, 24, 5, Boundary::NonPeriodic, Some(1.3e9), true);
    let direct = DirectSum::new(&problem);
    let plain = plain_iterations(&mut |p| direct.apply(p), &problem, Restart::Never, 40);
    let tol = 1e-9;
    let stop = plain.iter().position(|(error, _)| *error <= tol).expect("the plain iteration converges") + 1;
    let options = SolverOptions { tol, ..SolverOptions::default() };
    let s = problem.solver().solve(problem.mean_pressure, problem.pmax, &options, InitialPressure::Uniform).unwrap();
    assert_eq!((s.iterations, s.termination), (stop, Termination::Converged));
    let dp = pressure_difference(&s.pressure, &plain[stop - 1].1);
    assert!(dp <= ROUND_OFF, "pressures differ by {dp:.1e}");
    assert!(
        s.load_error.abs() < 1e-12
            && s.pressure.iter().zip(problem.excluded.as_ref().unwrap()).all(|(&p, &o)| !o || p == 0.0)
    );
}

#[test]
fn a_solver_used_for_another_load_answers_as_a_fresh_one() {
    // Nothing of the first solve (the operator's stage, the lists, the
    // direction) may leak into the next.
    for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
        let problem = random_problem(24, 24, 9, boundary, Some(1.3e9), true);
        let options = SolverOptions::default();
        let mut used = problem.solver();
        used.solve(2e8, problem.pmax, &options, InitialPressure::Uniform).unwrap();
        let again = used.solve(problem.mean_pressure, problem.pmax, &options, InitialPressure::Uniform).unwrap();
        let fresh =
            problem.solver().solve(problem.mean_pressure, problem.pmax, &options, InitialPressure::Uniform).unwrap();
        assert_eq!(again.iterations, fresh.iterations, "{boundary:?}");
        assert_eq!(again.pressure, fresh.pressure, "{boundary:?}");
        assert_eq!(again.error_history, fresh.error_history, "{boundary:?}");
    }
}

#[test]
fn a_warm_start_from_no_pressure_is_the_uniform_start() {
    let problem = random_problem(12, 16, 4, Boundary::Periodic, None, false);
    let options = SolverOptions::default();
    let zero = Array2::zeros(problem.heights.dim());
    let warm =
        problem.solver().solve(problem.mean_pressure, None, &options, InitialPressure::Given(zero.view())).unwrap();
    let cold = problem.solver().solve(problem.mean_pressure, None, &options, InitialPressure::Uniform).unwrap();
    assert_eq!((warm.iterations, &warm.pressure), (cold.iterations, &cold.pressure));
}

#[test]
fn restart_rules_parse_from_their_names_and_nothing_else() {
    for rule in [Restart::Never, Restart::OnEntry] {
        assert_eq!(rule.name().parse::<Restart>(), Ok(rule));
    }
    assert!("always".parse::<Restart>().unwrap_err().contains("never or entry"));
}

#[test]
fn a_stall_restarts_the_direction_after_its_iterations_without_progress_and_only_then() {
    let mut stall = super::Stall::default();
    // Progress every few iterations never restarts.
    for k in 0..1000 {
        let error = 1.0 / (1.0 + (k / 3) as f64);
        assert!(!stall.after(error), "{k}");
    }
    // No progress: a restart at the 100th iteration, then again 100 later.
    let restarts: Vec<usize> = (0..250).filter(|_| stall.after(1.0)).collect();
    assert_eq!(restarts.len(), 2);
    assert!(!stall.after(1e-9), "a new smallest error starts the count again");
}

#[test]
fn loads_and_approaches_whose_solve_would_overflow_are_refused_and_large_ones_answered_finitely() {
    let problem = random_problem(12, 16, 5, Boundary::NonPeriodic, None, false);
    let options = SolverOptions::default();
    let mut solver = problem.solver();
    for (control, value) in [(Control::Approach, 1e300), (Control::Load, 1e300)] {
        assert!(matches!(solver.check_scale(control, value), Err(SolverError::BeyondDouble { .. })), "{control:?}");
    }
    let e = solver.solve_approach(1e300, None, &options, InitialPressure::Uniform).unwrap_err();
    assert!(matches!(e, SolverError::BeyondDouble { what: "approach", .. }), "{e}");
    let e = solver.solve(1e300, None, &options, InitialPressure::Uniform).unwrap_err();
    assert!(matches!(e, SolverError::BeyondDouble { what: "mean pressure", .. }), "{e}");
    let s = solver.solve_approach(1e100, None, &options, InitialPressure::Uniform).unwrap();
    assert!(s.mean_pressure.is_finite() && s.approach == 1e100 && s.error.is_finite(), "{}", s.mean_pressure);
    assert!(s.pressure.iter().chain(&s.gap).chain(&s.deflection).all(|v| v.is_finite()));
}
