//! The time of a long profile's line contact: a self-affine profile of `N`
//! points (Hurst 0.8, random phases from a fixed seed, rms slope 0.1, 1 um
//! pixels), E* = 100 GPa, 100 MPa, capped at 3 GPa, periodic and not, cold
//! starts; the best of `rounds` runs. Beside it, the FFT floor: the time of
//! one bare convolution of the profile (`ElasticOperator::apply`, the best
//! of 20), and what the solve's iterations would cost at one such
//! convolution each, the least a CG iteration can cost.
//!
//! `cargo run --release --example profile_cost -- [N] [rounds]` (default 1000000 3)

use std::f64::consts::PI;
use std::time::Instant;

use asperity::elastic::{Boundary, ElasticOperator, Grid};
use asperity::solver::{InitialPressure, Solver, SolverOptions};
use ndarray::Array2;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex64;

/// A self-affine profile of `n` points: amplitudes `q^-(1/2 + H)` with
/// phases of a linear congruential sequence, scaled to rms slope 0.1.
fn profile(n: usize, dx: f64) -> Vec<f64> {
    let mut state = 42u64;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut spectrum = vec![Complex64::default(); n];
    for k in 1..n / 2 {
        let amplitude = (k as f64).powf(-(0.5 + 0.8));
        let v = Complex64::from_polar(amplitude, 2.0 * PI * next());
        spectrum[k] = v;
        spectrum[n - k] = v.conj();
    }
    FftPlanner::new().plan_fft_inverse(n).process(&mut spectrum);
    let z: Vec<f64> = spectrum.iter().map(|c| c.re).collect();
    let slope = (z.windows(2).map(|w| ((w[1] - w[0]) / dx).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    z.iter().map(|v| v * 0.1 / slope).collect()
}

/// The best time of 20 bare convolutions of `p` on `grid` (s), planned once.
fn convolution_seconds(grid: Grid, boundary: Boundary, p: &Array2<f64>) -> f64 {
    let mut op = ElasticOperator::new(grid, 1e11, boundary).expect("operator");
    let mut u = Array2::zeros(p.dim());
    (0..20)
        .map(|_| {
            let t = Instant::now();
            op.apply(p.view(), u.view_mut());
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(1_000_000, |s| s.parse().expect("N"));
    let rounds: usize = args.next().map_or(3, |s| s.parse().expect("rounds"));
    let dx = 1e-6;
    let z = Array2::from_shape_vec((1, n), profile(n, dx)).expect("one row");
    let grid = Grid { nx: n, ny: 1, dx, dy: dx };
    println!(
        "        n     boundary   iterations   solve (s)   contact fraction   plastic fraction   convolution (ms)   iterations x convolution (s)"
    );
    for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
        let mut best = f64::INFINITY;
        let mut last = None;
        for _ in 0..rounds {
            let t = Instant::now();
            let mut solver = Solver::new(z.view(), grid, 1e11, boundary).expect("solver");
            let s = solver.solve(1e8, Some(3e9), &SolverOptions::default(), InitialPressure::Uniform).expect("solve");
            best = best.min(t.elapsed().as_secs_f64());
            assert!(s.converged, "{:?}", s.termination);
            last = Some(s);
        }
        let s = last.expect("a round");
        let floor = convolution_seconds(grid, boundary, &z);
        println!(
            "{n:>9} {:>12} {:>12} {:>11.3} {:>18.5} {:>18.5} {:>18.2} {:>30.3}",
            format!("{boundary:?}"),
            s.iterations,
            best,
            s.area_fraction(),
            s.plastic_fraction(),
            1e3 * floor,
            s.iterations as f64 * floor
        );
    }
}
