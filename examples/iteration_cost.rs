//! Cost of one CG iteration against the FFT convolutions it performs,
//! measured in one run: for each grid, the median time of one convolution
//! `K * p`, and a cold solve (elastic and capped) whose time per iteration is
//! divided by the time of the two convolutions an iteration does.
//!
//! `cargo run --release --example iteration_cost -- [SIZES...]` (default 256 512 1024)

use std::time::Instant;

use asperity::elastic::{Boundary, ElasticOperator, Grid};
use asperity::solver::{InitialPressure, Solver, SolverOptions};
use asperity::surface::synthetic::{SelfAffine, rms_slope_periodic, self_affine};
use ndarray::Array2;

fn main() {
    let sizes: Vec<usize> = {
        let a: Vec<usize> = std::env::args().skip(1).map(|s| s.parse().expect("size")).collect();
        if a.is_empty() { vec![256, 512, 1024] } else { a }
    };
    let modulus = 100e9;
    println!(
        "threads {}; surface H 0.8, rms slope 0.1, E* 100 GPa, mean pressure E*/1000, p_max 3 GPa",
        rayon::current_num_threads()
    );
    println!(
        "{:>6} {:>13} {:>10} {:>8} {:>6} {:>9} {:>12} {:>16}",
        "n", "boundary", "conv ms", "case", "iter", "solve s", "ms / iter", "iter / (2 conv)"
    );
    for &n in &sizes {
        let dx = 1e-4 / n as f64;
        let z = self_affine(&SelfAffine {
            nx: n,
            ny: n,
            hurst: 0.8,
            rolloff_waves: 2.0,
            cutoff_waves: n as f64 / 8.0,
            seed: 1,
        });
        let scale = 0.1 / rms_slope_periodic(&z, dx, dx);
        let z = z.mapv(|v| v * scale);
        let grid = Grid {
            nx: n,
            ny: n,
            dx,
            dy: dx,
        };
        for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
            let mut op = ElasticOperator::new(grid, modulus, boundary).unwrap();
            let p = z.mapv(f64::abs);
            let mut u = Array2::zeros((n, n));
            let reps = (2_000_000 / (n * n)).clamp(5, 200);
            let mut times: Vec<f64> = (0..reps)
                .map(|_| {
                    let t = Instant::now();
                    op.apply(p.view(), u.view_mut());
                    t.elapsed().as_secs_f64()
                })
                .collect();
            times.sort_by(f64::total_cmp);
            let conv = times[times.len() / 2];
            let mut solver = Solver::new(z.view(), grid, modulus, boundary).unwrap();
            for (label, pmax) in [("elastic", None), ("capped", Some(3e9))] {
                let t = Instant::now();
                let s = solver
                    .solve(
                        modulus / 1000.0,
                        pmax,
                        &SolverOptions::default(),
                        InitialPressure::Uniform,
                    )
                    .unwrap();
                let secs = t.elapsed().as_secs_f64();
                // The solve does 2 convolutions per iteration plus one at the end.
                let per_iter = secs / s.iterations as f64;
                println!(
                    "{n:>6} {:>13} {:>10.3} {label:>8} {:>6} {secs:>9.3} {:>12.3} {:>16.2}",
                    format!("{boundary:?}"),
                    conv * 1e3,
                    s.iterations,
                    per_iter * 1e3,
                    per_iter / (2.0 * conv)
                );
            }
        }
    }
}
