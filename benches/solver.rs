//! `cargo bench`: one convolution alone and one cold solve, at 256^2, 512^2
//! and 1024^2, periodic and non-periodic, elastic and capped. The surface is
//! a seeded self-affine surface (H = 0.8, rms slope 0.1, 100 um wide),
//! E* = 100 GPa, mean pressure E*/1000, p_max = 3 GPa when capped.

use asperity::elastic::{Boundary, ElasticOperator, Grid};
use asperity::solver::{InitialPressure, Solver, SolverOptions};
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};
use divan::Bencher;
use ndarray::Array2;

const MODULUS: f64 = 100e9;

fn main() {
    divan::main();
}

fn surface(n: usize) -> (Array2<f64>, Grid) {
    let dx = 1e-4 / n as f64;
    let z = self_affine(&SelfAffine::square(n, 0.8, 1));
    (with_rms_slope(z, dx, dx, 0.1), Grid { nx: n, ny: n, dx, dy: dx })
}

fn boundary(periodic: bool) -> Boundary {
    if periodic { Boundary::Periodic } else { Boundary::NonPeriodic }
}

fn convolution(bencher: Bencher, n: usize, periodic: bool) {
    let (z, grid) = surface(n);
    let mut op = ElasticOperator::new(grid, MODULUS, boundary(periodic)).unwrap();
    let p = z.mapv(f64::abs);
    let mut u = Array2::zeros((n, n));
    bencher.bench_local(|| op.apply(p.view(), u.view_mut()));
}

fn solve(bencher: Bencher, n: usize, periodic: bool, pmax: Option<f64>) {
    let (z, grid) = surface(n);
    let mut solver = Solver::new(z.view(), grid, MODULUS, boundary(periodic)).unwrap();
    let options = SolverOptions::default();
    bencher.bench_local(|| {
        let s = solver.solve(MODULUS / 1000.0, pmax, &options, InitialPressure::Uniform).unwrap();
        assert!(s.converged);
        s.iterations
    });
}

#[divan::bench(args = [256, 512, 1024], sample_count = 20)]
fn convolution_periodic(bencher: Bencher, n: usize) {
    convolution(bencher, n, true);
}

#[divan::bench(args = [256, 512, 1024], sample_count = 20)]
fn convolution_free(bencher: Bencher, n: usize) {
    convolution(bencher, n, false);
}

#[divan::bench(args = [256, 512, 1024], sample_count = 3, sample_size = 1)]
fn solve_periodic_elastic(bencher: Bencher, n: usize) {
    solve(bencher, n, true, None);
}

#[divan::bench(args = [256, 512, 1024], sample_count = 3, sample_size = 1)]
fn solve_periodic_capped(bencher: Bencher, n: usize) {
    solve(bencher, n, true, Some(3e9));
}

#[divan::bench(args = [256, 512, 1024], sample_count = 3, sample_size = 1)]
fn solve_free_elastic(bencher: Bencher, n: usize) {
    solve(bencher, n, false, None);
}

#[divan::bench(args = [256, 512, 1024], sample_count = 3, sample_size = 1)]
fn solve_free_capped(bencher: Bencher, n: usize) {
    solve(bencher, n, false, Some(3e9));
}
