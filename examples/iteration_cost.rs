//! Cost of the CG iterations against the FFT convolutions they perform.
//!
//! The floor is the time of bare convolutions (`ElasticOperator::apply` on
//! the same grid, planned once). Each round times a solve that performs `c`
//! convolutions in `T` seconds between two runs of `c` bare convolutions
//! (`F1` and `F2` seconds), so that the three measurements cover the same
//! stretch of time on a shared machine; the round's cost is
//! `T / ((F1 + F2) / 2)`: 1.0 would be the FFTs alone. `solve / floor`
//! takes `T` as the whole solve, with the initial pressure and the
//! diagnostics of the solution (one more convolution and a few passes);
//! `iter / floor` takes the iterations alone (`Timings::iteration_seconds`),
//! which is what the aim "one CG iteration <= 1.3x its FFT convolutions"
//! reads. The table shows medians over the rounds, with the smallest and
//! largest round of `iter / floor`. The solver's own timing of its
//! convolution stages, which include the passes fused into them, is shown
//! as the share of the solve spent there.
//!
//! `cargo run --release --example iteration_cost -- [SIZES...] [entry] [rounds=N] [periodic|non-periodic]`
//! (default 256 512 1024, 5 rounds, both boundaries; `entry` restarts the
//! conjugate direction as the paper does)

use std::time::Instant;

use asperity::elastic::{Boundary, ElasticOperator, Grid};
use asperity::solver::{InitialPressure, Restart, Solver, SolverOptions};
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};
use ndarray::Array2;

/// Time of `count` bare convolutions of `p` (s).
fn floor_seconds(op: &mut ElasticOperator, p: &Array2<f64>, u: &mut Array2<f64>, count: usize) -> f64 {
    let clock = Instant::now();
    for _ in 0..count {
        op.apply(p.view(), u.view_mut());
    }
    clock.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let restart = if args.iter().any(|a| a == "entry") { Restart::OnEntry } else { Restart::Never };
    let rounds: usize =
        args.iter().find_map(|a| a.strip_prefix("rounds=")).map(|r| r.parse().expect("rounds=N")).unwrap_or(5).max(1);
    let sizes: Vec<usize> = {
        let a: Vec<usize> = args
            .iter()
            .filter(|a| !["entry", "periodic", "non-periodic"].contains(&a.as_str()) && !a.starts_with("rounds="))
            .map(|s| s.parse().expect("size"))
            .collect();
        if a.is_empty() { vec![256, 512, 1024] } else { a }
    };
    let options = SolverOptions { restart, ..Default::default() };
    let modulus = 100e9;
    println!(
        "threads {}; surface H 0.8, rms slope 0.1, E* 100 GPa, mean pressure E*/1000, p_max 3 GPa; restart {}; {rounds} rounds",
        rayon::current_num_threads(),
        restart.name()
    );
    println!(
        "{:>6} {:>12} {:>8} {:>10} {:>6} {:>6} {:>9} {:>10} {:>11} {:>14} {:>13} {:>12}",
        "n",
        "boundary",
        "case",
        "floor ms",
        "iter",
        "convs",
        "solve s",
        "ms / iter",
        "conv share",
        "solve / floor",
        "iter / floor",
        "min..max"
    );
    for &n in &sizes {
        let dx = 1e-4 / n as f64;
        let params = SelfAffine::square(n, 0.8, 1);
        let z = self_affine(&params);
        let z = with_rms_slope(z, dx, dx, 0.1);
        let grid = Grid { nx: n, ny: n, dx, dy: dx };
        let boundaries = [Boundary::Periodic, Boundary::NonPeriodic].into_iter().filter(|b| match b {
            Boundary::Periodic => !args.iter().any(|a| a == "non-periodic"),
            Boundary::NonPeriodic => !args.iter().any(|a| a == "periodic"),
        });
        for boundary in boundaries {
            let mut op = ElasticOperator::new(grid, modulus, boundary).unwrap();
            let mut u = Array2::zeros(z.dim());
            floor_seconds(&mut op, &z, &mut u, 3);
            let mut solver = Solver::new(z.view(), grid, modulus, boundary).unwrap();
            for (label, pmax) in [("elastic", None), ("capped", Some(3e9))] {
                let (mut ratios, mut floors, mut solves, mut shares) = (vec![], vec![], vec![], vec![]);
                let mut iteration_ratios = vec![];
                // A first solve gives the count of convolutions (the same in
                // every round: the solve is deterministic) and warms up.
                let first = solver.solve(modulus / 1000.0, pmax, &options, InitialPressure::Uniform).unwrap();
                let (iterations, convolutions) = (first.iterations, first.timings.convolutions.max(1));
                for _ in 0..rounds {
                    let before = floor_seconds(&mut op, &z, &mut u, convolutions);
                    let s = solver.solve(modulus / 1000.0, pmax, &options, InitialPressure::Uniform).unwrap();
                    let t = s.timings;
                    let after = floor_seconds(&mut op, &z, &mut u, convolutions);
                    let floor = 0.5 * (before + after) / convolutions as f64;
                    ratios.push(t.total_seconds / (t.convolutions as f64 * floor));
                    iteration_ratios.push(t.iteration_seconds / (t.convolutions as f64 * floor));
                    floors.push(floor);
                    solves.push(t.total_seconds);
                    shares.push(t.convolution_seconds / t.total_seconds);
                }
                let lo = iteration_ratios.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = iteration_ratios.iter().copied().fold(0.0, f64::max);
                let solve = median(solves);
                println!(
                    "{n:>6} {:>12} {label:>8} {:>10.3} {:>6} {:>6} {:>9.3} {:>10.3} {:>10.0}% {:>14.2} {:>13.2} {:>5.2}..{:<5.2}",
                    format!("{boundary:?}"),
                    median(floors) * 1e3,
                    iterations,
                    convolutions,
                    solve,
                    solve / iterations as f64 * 1e3,
                    100.0 * median(shares),
                    median(ratios),
                    median(iteration_ratios),
                    lo,
                    hi
                );
            }
        }
    }
}
