//! The cost of the stresses below the surface against the solve that gives
//! their pressure: a rough case solved (cold start), then its stresses on
//! three planes, 0.25, 0.5 and 1 um deep (`stress::below_surface`, the
//! pressure's transform included). `asperity generate`'s surface (Hurst
//! 0.8, rms slope 0.1, cut-off at N/8 waves, 100 um wide), E* = 100 GPa,
//! 100 MPa, capped at 3 GPa, nu = 0.3, both boundaries; the best of
//! `rounds` runs of each.
//!
//! `cargo run --release --example stress_cost -- [N] [rounds]` (default 1024 3)

use std::time::Instant;

use asperity::elastic::Boundary;
use asperity::solver::{InitialPressure, Solver, SolverOptions};
use asperity::stress::{self, StressError, StressSummary};
use asperity::surface::Surface;
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(1024, |s| s.parse().expect("N"));
    let rounds: usize = args.next().map_or(3, |s| s.parse().expect("rounds"));
    let dx = 1e-4 / n as f64;
    let params = SelfAffine { nx: n, ny: n, hurst: 0.8, rolloff_waves: 2.0, cutoff_waves: n as f64 / 8.0, seed: 1 };
    let surface = Surface::new(with_rms_slope(self_affine(&params), dx, dx, 0.1), dx, dx).expect("surface");
    let depths = [0.25e-6, 0.5e-6, 1e-6];
    println!(
        "     n     boundary  solve: it      s   stresses at 3 depths: s   ratio   max von Mises (GPa) at depth (um)"
    );
    for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
        let (mut best_solve, mut best_stress) = (f64::INFINITY, f64::INFINITY);
        let mut report = (0, StressSummary::new(Some(1e9)));
        for _ in 0..rounds {
            let t = Instant::now();
            let mut solver = Solver::new(surface.heights().view(), surface.grid(), 1e11, boundary).expect("solver");
            let solution =
                solver.solve(1e8, Some(3e9), &SolverOptions::default(), InitialPressure::Uniform).expect("solve");
            best_solve = best_solve.min(t.elapsed().as_secs_f64());
            drop(solver);
            let t = Instant::now();
            let grid = surface.grid();
            let summary = stress::below_surface(&solution.pressure, grid, boundary, 0.3, &depths, Some(1e9), |_, _| {
                Ok::<(), StressError>(())
            })
            .expect("stresses");
            best_stress = best_stress.min(t.elapsed().as_secs_f64());
            report = (solution.iterations, summary);
        }
        println!(
            "{n:>6} {:>12} {:>10} {:>6.3} {:>25.3} {:>7.2} {:>12.3} {:>12.2}",
            format!("{boundary:?}"),
            report.0,
            best_solve,
            best_stress,
            best_stress / best_solve,
            report.1.max_von_mises / 1e9,
            report.1.max_depth * 1e6
        );
    }
}
