//! Periodic wavy surface `z = h cos(2 pi x / lambda)` (Westergaard; Johnson,
//! Contact Mechanics, section 13.2) on the periodic kernel.

use crate::common;

use std::f64::consts::PI;

use asperity::elastic::{Boundary, Grid};
use asperity::solver::{ContactSolution, InitialPressure, Solver, SolverOptions};
use ndarray::Array2;

const MODULUS: f64 = 50e9;
const AMPLITUDE: f64 = 0.1e-6;
const NX: usize = 2048;
const NY: usize = 2;
const DX: f64 = 50e-9;

fn wavelength() -> f64 {
    NX as f64 * DX
}

/// Full-contact pressure `p* = pi E* h / lambda`.
fn p_star() -> f64 {
    PI * MODULUS * AMPLITUDE / wavelength()
}

fn solve(mean_pressure: f64) -> ContactSolution {
    let grid = Grid { nx: NX, ny: NY, dx: DX, dy: DX };
    let z = Array2::from_shape_fn((NY, NX), |(_, j)| AMPLITUDE * (2.0 * PI * j as f64 / NX as f64).cos());
    let mut solver = Solver::new(z.view(), grid, MODULUS, Boundary::Periodic).unwrap();
    let options = SolverOptions { tol: 1e-12, max_iter: 5000, ..Default::default() };
    let s = solver.solve(mean_pressure, None, &options, InitialPressure::Uniform).unwrap();
    assert!(s.converged, "not converged at {mean_pressure}");
    s
}

#[test]
fn full_contact_pressure_is_pi_estar_h_over_lambda() {
    let ps = p_star();
    // Just above p*: full contact with p = pbar + p* cos(2 pi x / lambda).
    let s = solve(1.01 * ps);
    assert_eq!(s.contact_nodes, NX * NY);
    for (j, &p) in s.pressure.row(0).iter().enumerate() {
        let expect = 1.01 * ps + ps * (2.0 * PI * j as f64 / NX as f64).cos();
        assert!((p - expect).abs() < 0.01 * ps, "node {j}: {p} vs {expect}");
    }
    // Just below p*: the contact is not complete.
    let s = solve(0.99 * ps);
    assert!(s.contact_nodes < NX * NY);
}

#[test]
fn partial_contact_width_follows_westergaard_within_one_percent() {
    let ps = p_star();
    for ratio in [0.1, 0.3, 0.6, 0.9] {
        let s = solve(ratio * ps);
        // pbar / p* = sin^2(pi a / lambda), contact width 2a.
        let fraction = 2.0 / PI * ratio.sqrt().asin();
        let rel = common::rel(s.area_fraction(), fraction);
        assert!(rel.abs() < 0.01, "pbar/p* = {ratio}: area fraction {} vs {fraction}", s.area_fraction());
        // p(x) = 2 pbar cos(pi x/lambda) sqrt(sin^2(psi) - sin^2(pi x/lambda)) / sin^2(psi),
        // psi = pi a / lambda: the peak p(0) = 2 pbar / sin(psi).
        let peak = 2.0 * ratio * ps / ratio.sqrt();
        let rp = common::rel(s.max_pressure(), peak);
        assert!(rp.abs() < 0.01, "pbar/p* = {ratio}: peak {} vs {peak}", s.max_pressure());
    }
}
