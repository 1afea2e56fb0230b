//! The capped solver converges, with small complementarity residuals, across
//! seeded rough surfaces, loads and yield pressures, including the low
//! plastic fractions on which the paper's rescale (16) with a simple release
//! of capped nodes cycles.

use asperity::elastic::Boundary;
use asperity::solver::{ContactSolution, InitialPressure, Solver, SolverOptions};
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};
use ndarray::Array2;

fn surface(n: usize, seed: u64, hurst: f64, slope: f64) -> (Array2<f64>, f64) {
    let dx = 1e-4 / n as f64;
    let z = self_affine(&SelfAffine { nx: n, ny: n, hurst, rolloff_waves: 2.0, cutoff_waves: n as f64 / 4.0, seed });
    (with_rms_slope(z, dx, dx, slope), dx)
}

fn check(s: &ContactSolution, pmax: Option<f64>, what: &str) {
    assert!(s.converged, "{what}: not converged in {} iterations", s.iterations);
    assert!(s.residuals.max() < 1e-8, "{what}: residuals {:?}", s.residuals);
    assert!(s.load_error.abs() < 1e-12, "{what}: load error {}", s.load_error);
    if let Some(cap) = pmax {
        assert!(s.max_pressure() <= cap, "{what}: pressure above the cap");
    }
}

#[test]
fn capped_solver_converges_on_cases_where_the_rescale_cycles() {
    // 128^2 cases that cycled for 5000 iterations with the paper's rescale
    // and the release of capped nodes (docs/algorithm.md).
    for (seed, hurst, slope, mean, pmax) in [(4, 0.8, 0.1, 1e7, 1e9), (5, 0.3, 0.3, 1e8, 1e9), (5, 0.8, 0.3, 1e6, 3e9)]
    {
        let (z, dx) = surface(128, seed, hurst, slope);
        for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
            let grid = asperity::elastic::Grid { nx: 128, ny: 128, dx, dy: dx };
            let mut solver = Solver::new(z.view(), grid, 1e11, boundary).unwrap();
            let options = SolverOptions { tol: 1e-10, max_iter: 1000, ..Default::default() };
            let s = solver.solve(mean, Some(pmax), &options, InitialPressure::Uniform).unwrap();
            check(&s, Some(pmax), &format!("seed {seed} {boundary:?}"));
        }
    }
}

#[test]
fn capped_solver_converges_across_surfaces_loads_and_caps() {
    let options = SolverOptions { tol: 1e-10, max_iter: 2000, ..Default::default() };
    for seed in 0..3 {
        for (hurst, slope) in [(0.3, 0.3), (0.8, 0.1)] {
            let (z, dx) = surface(64, seed, hurst, slope);
            for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
                let grid = asperity::elastic::Grid { nx: 64, ny: 64, dx, dy: dx };
                let mut solver = Solver::new(z.view(), grid, 1e11, boundary).unwrap();
                for mean in [1e6, 1e7, 1e8, 1e9] {
                    for pmax in [None, Some(0.3e9), Some(1e9), Some(3e9), Some(10e9)] {
                        if pmax.is_some_and(|c| mean > c) {
                            continue;
                        }
                        let s = solver.solve(mean, pmax, &options, InitialPressure::Uniform).unwrap();
                        check(&s, pmax, &format!("seed {seed} H {hurst} {boundary:?} p {mean:e} pmax {pmax:?}"));
                    }
                }
            }
        }
    }
}

#[test]
fn mean_pressure_equal_to_pmax_gives_full_plastic_contact() {
    let (z, dx) = surface(32, 1, 0.8, 0.2);
    for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
        let grid = asperity::elastic::Grid { nx: 32, ny: 32, dx, dy: dx };
        let mut solver = Solver::new(z.view(), grid, 1e11, boundary).unwrap();
        let s = solver.solve(2e9, Some(2e9), &SolverOptions::default(), InitialPressure::Uniform).unwrap();
        assert!(s.converged);
        assert_eq!(s.contact_nodes, 32 * 32);
        assert_eq!(s.plastic_nodes, 32 * 32);
        assert_eq!(s.residuals.opening_on_capped, 0.0);
    }
}

#[test]
fn flat_surface_periodic_gives_uniform_pressure() {
    let grid = asperity::elastic::Grid { nx: 16, ny: 8, dx: 1e-6, dy: 1e-6 };
    let z = Array2::zeros((8, 16));
    let mut solver = Solver::new(z.view(), grid, 1e11, Boundary::Periodic).unwrap();
    let s = solver.solve(5e6, None, &SolverOptions::default(), InitialPressure::Uniform).unwrap();
    assert!(s.converged);
    assert!(s.pressure.iter().all(|&p| (p - 5e6).abs() < 1e-6));
}

#[test]
fn warm_start_reaches_the_same_solution_as_a_cold_start() {
    let (z, dx) = surface(64, 2, 0.8, 0.1);
    let grid = asperity::elastic::Grid { nx: 64, ny: 64, dx, dy: dx };
    let mut solver = Solver::new(z.view(), grid, 1e11, Boundary::NonPeriodic).unwrap();
    let o = SolverOptions::default();
    let low = solver.solve(1e7, Some(1e9), &o, InitialPressure::Uniform).unwrap();
    let cold = solver.solve(1e8, Some(1e9), &o, InitialPressure::Uniform).unwrap();
    let warm = solver.solve(1e8, Some(1e9), &o, InitialPressure::Given(low.pressure.view())).unwrap();
    assert_eq!(cold.contact_nodes, warm.contact_nodes);
    assert_eq!(cold.plastic_nodes, warm.plastic_nodes);
    let dp = (&cold.pressure - &warm.pressure).iter().fold(0.0f64, |m, d| m.max(d.abs()));
    assert!(dp < 1e-6 * 1e9, "max pressure difference {dp}");
}

#[test]
fn both_restart_rules_reach_the_same_solution() {
    use asperity::solver::Restart;
    for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
        for pmax in [None, Some(1e9)] {
            let (z, dx) = surface(64, 3, 0.8, 0.1);
            let grid = asperity::elastic::Grid { nx: 64, ny: 64, dx, dy: dx };
            let mut solver = Solver::new(z.view(), grid, 1e11, boundary).unwrap();
            let solve = |solver: &mut Solver, restart| {
                let o = SolverOptions { tol: 1e-10, restart, ..Default::default() };
                solver.solve(1e8, pmax, &o, InitialPressure::Uniform).unwrap()
            };
            let never = solve(&mut solver, Restart::Never);
            let entry = solve(&mut solver, Restart::OnEntry);
            check(&never, pmax, "never");
            check(&entry, pmax, "entry");
            assert_eq!(never.contact_nodes, entry.contact_nodes, "{boundary:?} {pmax:?}");
            assert_eq!(never.plastic_nodes, entry.plastic_nodes, "{boundary:?} {pmax:?}");
            let dp = (&never.pressure - &entry.pressure).iter().fold(0.0f64, |m, d| m.max(d.abs()));
            assert!(dp < 1e-6 * never.max_pressure(), "{boundary:?} {pmax:?}: max pressure difference {dp}");
        }
    }
}

#[test]
fn invalid_parameters_are_errors_not_panics() {
    use asperity::solver::SolverError;
    let grid = asperity::elastic::Grid { nx: 8, ny: 8, dx: 1e-6, dy: 1e-6 };
    let z = Array2::zeros((8, 8));
    let mut solver = Solver::new(z.view(), grid, 1e11, Boundary::NonPeriodic).unwrap();
    let o = SolverOptions::default();
    let u = InitialPressure::Uniform;
    assert!(matches!(solver.solve(0.0, None, &o, u), Err(SolverError::NonPositive { .. })));
    assert!(matches!(solver.solve(f64::NAN, None, &o, u), Err(SolverError::NonPositive { .. })));
    assert!(matches!(solver.solve(1e6, Some(-1.0), &o, u), Err(SolverError::NonPositive { .. })));
    assert!(matches!(solver.solve(2e9, Some(1e9), &o, u), Err(SolverError::InfeasibleLoad { .. })));
    let bad = Array2::from_elem((8, 8), -1.0);
    assert!(matches!(
        solver.solve(1e6, None, &o, InitialPressure::Given(bad.view())),
        Err(SolverError::InvalidInitialPressure(_))
    ));
    // One row is a profile; one column is nothing to solve.
    let small = Array2::zeros((8, 1));
    let g1 = asperity::elastic::Grid { nx: 1, ny: 8, dx: 1e-6, dy: 1e-6 };
    assert!(matches!(Solver::new(small.view(), g1, 1e11, Boundary::Periodic), Err(SolverError::GridTooSmall { .. })));
}

#[test]
fn excluded_nodes_carry_no_pressure_and_the_rest_carries_the_load() {
    let (z, dx) = surface(48, 3, 0.8, 0.2);
    let grid = asperity::elastic::Grid { nx: 48, ny: 48, dx, dy: dx };
    // Exclude a block around the highest point: it would touch first.
    let (imax, _) = z.indexed_iter().fold(((0, 0), f64::NEG_INFINITY), |b, (ij, &v)| if v > b.1 { (ij, v) } else { b });
    let excluded = Array2::from_shape_fn((48, 48), |(i, j)| i.abs_diff(imax.0) <= 3 && j.abs_diff(imax.1) <= 3);
    for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
        let mut solver = Solver::with_excluded(z.view(), Some(&excluded), grid, 1e11, boundary).unwrap();
        for pmax in [None, Some(2e9)] {
            let s = solver.solve(3e8, pmax, &SolverOptions::default(), InitialPressure::Uniform).unwrap();
            check(&s, pmax, &format!("{boundary:?} {pmax:?}"));
            assert!(s.pressure.iter().zip(excluded.iter()).all(|(&p, &out)| !out || p == 0.0));
            assert!(s.gap.iter().zip(excluded.iter()).all(|(g, &out)| out == g.is_nan()));
            assert!(s.contact_nodes > 0);
        }
    }
    // The load must fit on the nodes left.
    let mut solver = Solver::with_excluded(z.view(), Some(&excluded), grid, 1e11, Boundary::Periodic).unwrap();
    let e = solver.solve(1.99e9, Some(2e9), &SolverOptions::default(), InitialPressure::Uniform);
    assert!(matches!(e, Err(asperity::solver::SolverError::InfeasibleOnContactable { .. })), "{e:?}");
}

#[test]
fn pressures_are_zero_out_of_contact_and_exactly_the_cap_on_the_plastic_zone() {
    // The last iterations of these solves are linear steps, after which the
    // solver skips the projection and settles the pressure from the states.
    let options = SolverOptions { tol: 1e-10, max_iter: 2000, ..Default::default() };
    let (z, dx) = surface(128, 2, 0.8, 0.1);
    let grid = asperity::elastic::Grid { nx: 128, ny: 128, dx, dy: dx };
    for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
        let mut solver = Solver::new(z.view(), grid, 1e11, boundary).unwrap();
        for pmax in [None, Some(1e9)] {
            let s = solver.solve(1e8, pmax, &options, InitialPressure::Uniform).unwrap();
            let what = format!("{boundary:?} pmax {pmax:?}");
            check(&s, pmax, &what);
            let cap = pmax.unwrap_or(f64::INFINITY);
            assert!(s.pressure.iter().all(|&p| (0.0..=cap).contains(&p)), "{what}: pressure out of [0, cap]");
            let touching = s.pressure.iter().filter(|&&p| p > 0.0).count();
            let capped = s.pressure.iter().filter(|&&p| p == cap).count();
            assert_eq!((touching, capped), (s.contact_nodes, s.plastic_nodes), "{what}");
            assert!(pmax.is_none() || capped > 0, "{what}: the case should reach the cap");
            let sum: f64 = s.pressure.sum();
            assert!((sum / (1e8 * grid.len() as f64) - 1.0).abs() < 1e-12, "{what}: load {sum}");
            let t = s.timings;
            assert!(0.0 < t.iteration_seconds && t.iteration_seconds <= t.total_seconds, "{what}: {t:?}");
        }
    }
}

#[test]
fn the_answer_does_not_depend_on_the_number_of_threads() {
    // 256^2 is split into 2 x threads row and column tasks; the partial sums
    // and the load shift's lists of near nodes must not follow that split.
    let (z, dx) = surface(256, 3, 0.8, 0.1);
    let grid = asperity::elastic::Grid { nx: 256, ny: 256, dx, dy: dx };
    let options = SolverOptions::default();
    for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
        for pmax in [None, Some(1e9)] {
            let solve = |threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| {
                    let mut solver = Solver::new(z.view(), grid, 1e11, boundary).unwrap();
                    solver.solve(1e8, pmax, &options, InitialPressure::Uniform).unwrap()
                })
            };
            let one = solve(1);
            for threads in [2, 3] {
                let s = solve(threads);
                let what = format!("{boundary:?} pmax {pmax:?}, {threads} threads");
                assert_eq!(s.iterations, one.iterations, "{what}");
                assert_eq!(s.timings.convolutions, one.timings.convolutions, "{what}");
                assert!(s.pressure == one.pressure, "{what}: pressures differ");
            }
        }
    }
}
