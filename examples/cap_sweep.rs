//! A sweep of the capped solver across the whole range of yield pressures,
//! down to nearly fully plastic contact: caps `p_max` from 1e-6 to 1e-1 of
//! E*, mean pressures from 0.003 to 0.9 of `p_max`, seeded self-affine
//! surfaces of three Hurst exponents, both boundaries, tolerance 1e-10 (as
//! `robustness_sweep`). A case fails when it does not converge (iteration
//! limit, or the load not carried to 1e-9) or ends with a complementarity
//! residual above 1e-8; the failures are listed with what reproduces them,
//! then the counts per cap.
//!
//! `cargo run --release --example cap_sweep -- [N] [SEEDS] [RESTART]`
//! (defaults 256, 2 and `never`: 864 cases; `entry` restarts the conjugate
//! direction as the paper does).

use asperity::elastic::Boundary;
use asperity::solver::{InitialPressure, Restart, Solver, SolverOptions};
use asperity::surface::Surface;
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};

/// Contact modulus E* (Pa); only the ratios to it matter.
const MODULUS: f64 = 1e9;
/// Scan width (m).
const WIDTH: f64 = 1e-4;
const CAPS: [f64; 6] = [1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1];
const LOADS: [f64; 6] = [0.003, 0.01, 0.03, 0.1, 0.3, 0.9];
const HURSTS: [f64; 3] = [0.3, 0.5, 0.8];

/// Counts of one cap.
#[derive(Default)]
struct Tally {
    cases: usize,
    failures: usize,
    iterations: usize,
    most_iterations: usize,
    worst_residual: f64,
    worst_load_error: f64,
}

impl Tally {
    /// Counts `other` in too.
    fn absorb(&mut self, other: &Tally) {
        self.cases += other.cases;
        self.failures += other.failures;
        self.iterations += other.iterations;
        self.most_iterations = self.most_iterations.max(other.most_iterations);
        self.worst_residual = self.worst_residual.max(other.worst_residual);
        self.worst_load_error = self.worst_load_error.max(other.worst_load_error);
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(256, |s| s.parse().expect("N"));
    let seeds: u64 = args.get(2).map_or(2, |s| s.parse().expect("SEEDS"));
    let restart = args.get(3).map_or(Restart::Never, |s| s.parse::<Restart>().expect("RESTART: never or entry"));
    let dx = WIDTH / n as f64;
    let options = SolverOptions { tol: 1e-10, restart, ..SolverOptions::default() };
    let mut tallies: Vec<Tally> = CAPS.iter().map(|_| Tally::default()).collect();
    for seed in 0..seeds {
        for hurst in HURSTS {
            let params = SelfAffine { nx: n, ny: n, hurst, rolloff_waves: 2.0, cutoff_waves: n as f64 / 4.0, seed };
            let z = with_rms_slope(self_affine(&params), dx, dx, 0.1);
            let surface = Surface::new(z, dx, dx).expect("valid surface");
            for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
                let mut solver =
                    Solver::new(surface.heights().view(), surface.grid(), MODULUS, boundary).expect("solver");
                for (cap, tally) in CAPS.iter().zip(&mut tallies) {
                    let pmax = cap * MODULUS;
                    for share in LOADS {
                        let mean = share * pmax;
                        let s = solver.solve(mean, Some(pmax), &options, InitialPressure::Uniform).expect("solve");
                        tally.cases += 1;
                        tally.iterations += s.iterations;
                        tally.most_iterations = tally.most_iterations.max(s.iterations);
                        tally.worst_residual = tally.worst_residual.max(s.residuals.max());
                        tally.worst_load_error = tally.worst_load_error.max(s.load_error.abs());
                        if !s.converged || s.residuals.max() > 1e-8 {
                            tally.failures += 1;
                            println!(
                                "FAIL seed {seed} H {hurst} {boundary:?} p_max {cap:e} E* p {share} p_max: {} \
                                 after {} iterations, error {:.2e}, load error {:.2e}, residuals {:?}",
                                s.termination.name(),
                                s.iterations,
                                s.error,
                                s.load_error,
                                s.residuals
                            );
                        }
                    }
                }
            }
        }
    }
    println!("{n}^2, seeds {seeds}, Hurst {HURSTS:?}, both boundaries, restart {}", restart.name());
    println!("p_max / E*   cases  failures  iterations (mean, most)  worst residual  worst load error");
    let mut all = Tally::default();
    for (cap, t) in CAPS.iter().zip(&tallies) {
        println!(
            "{cap:>10.0e} {:>7} {:>9} {:>12.1} {:>6} {:>17.2e} {:>17.2e}",
            t.cases,
            t.failures,
            t.iterations as f64 / t.cases as f64,
            t.most_iterations,
            t.worst_residual,
            t.worst_load_error
        );
        all.absorb(t);
    }
    println!(
        "{} cases, {} failures, {} iterations (most {}), worst residual {:.2e}, worst load error {:.2e}",
        all.cases, all.failures, all.iterations, all.most_iterations, all.worst_residual, all.worst_load_error
    );
}
