//! A sweep of the capped solver over seeded self-affine surfaces, loads and
//! yield pressures, both boundaries: counts the cases that fail to converge
//! or end with complementarity residuals above 1e-8, and the iterations.
//!
//! `cargo run --release --example robustness_sweep -- [N] [SEEDS] [RESTART]`
//! (defaults 128, 6 and `never`: 624 cases; `entry` restarts the conjugate
//! direction as the paper does).

use asperity::elastic::Boundary;
use asperity::solver::{InitialPressure, Restart, Solver, SolverOptions};
use asperity::surface::Surface;
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(128, |s| s.parse().expect("N"));
    let seeds: u64 = args.get(2).map_or(6, |s| s.parse().expect("SEEDS"));
    let dx = 1e-4 / n as f64;
    let restart = args.get(3).map_or(Restart::Never, |s| s.parse::<Restart>().expect("RESTART: never or entry"));
    let options = SolverOptions { tol: 1e-10, max_iter: 5000, restart };
    let (mut total, mut failures, mut worst) = (0, 0, 0.0f64);
    let (mut iterations_elastic, mut iterations_capped) = (0, 0);
    for seed in 0..seeds {
        for hurst in [0.3, 0.8] {
            let params = SelfAffine { nx: n, ny: n, hurst, rolloff_waves: 2.0, cutoff_waves: n as f64 / 4.0, seed };
            let z = self_affine(&params);
            let slope = if seed % 2 == 0 { 0.1 } else { 0.3 };
            let z = with_rms_slope(z, dx, dx, slope);
            let surface = Surface::new(z, dx, dx).expect("valid surface");
            for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
                let mut solver = Solver::new(surface.heights().view(), surface.grid(), 1e11, boundary).expect("solver");
                for mean in [1e6, 1e7, 1e8, 1e9, 5e9] {
                    for pmax in [None, Some(0.3e9), Some(1e9), Some(3e9), Some(10e9), Some(30e9)] {
                        if pmax.is_some_and(|c| mean > c) {
                            continue;
                        }
                        let s = solver.solve(mean, pmax, &options, InitialPressure::Uniform).expect("solve");
                        total += 1;
                        worst = worst.max(s.residuals.max());
                        if pmax.is_some() {
                            iterations_capped += s.iterations;
                        } else {
                            iterations_elastic += s.iterations;
                        }
                        if !s.converged || s.residuals.max() > 1e-8 {
                            failures += 1;
                            println!(
                                "FAIL seed {seed} H {hurst} slope {slope} {boundary:?} p {mean:e} pmax {pmax:?}: \
                                 {} iterations, residuals {:?}",
                                s.iterations, s.residuals
                            );
                        }
                    }
                }
            }
        }
    }
    println!(
        "{total} cases, {failures} failures, worst residual {worst:.2e}, \
         iterations: elastic {iterations_elastic}, capped {iterations_capped}"
    );
}
