//! Displacement control: the contact at a given rigid approach, the load
//! free, against Hertz's F(delta), the flat punch's F = 2 a E* delta and the
//! load-controlled solves it must agree with (Westergaard's wavy surface,
//! capped Hertz).

use crate::common;

use std::f64::consts::PI;

use asperity::elastic::{Boundary, Grid};
use asperity::solver::{ContactSolution, Control, InitialPressure, Solver, SolverError, SolverOptions};
use asperity::surface::synthetic::paraboloid;
use ndarray::Array2;

const MODULUS: f64 = 100e9;
const RADIUS: f64 = 10e-3;
const DX: f64 = 1e-6;
const N: usize = 129;

fn options() -> SolverOptions {
    SolverOptions { tol: 1e-12, max_iter: 3000, ..Default::default() }
}

fn sphere() -> Solver {
    let grid = Grid { nx: N, ny: N, dx: DX, dy: DX };
    Solver::new(paraboloid(N, N, DX, DX, RADIUS).view(), grid, MODULUS, Boundary::NonPeriodic).unwrap()
}

/// The total load of a solution (N).
fn load(s: &ContactSolution) -> f64 {
    s.mean_pressure * (N * N) as f64 * DX * DX
}

#[test]
fn hertz_force_at_a_given_approach_within_one_percent() {
    // delta = a^2 / R with a contact 60 cells across.
    let a = 30.0 * DX;
    let delta = a * a / RADIUS;
    let s = sphere().solve_approach(delta, None, &options(), InitialPressure::Uniform).unwrap();
    assert!(s.converged, "{:?} after {} iterations", s.termination, s.iterations);
    assert_eq!(s.control, Control::Approach);
    assert_eq!(s.approach, delta);
    let hertz = 4.0 / 3.0 * MODULUS * RADIUS.sqrt() * delta.powf(1.5);
    let rf = common::rel(load(&s), hertz);
    assert!(rf.abs() < 0.01, "force {} N, Hertz {hertz} N: off by {rf}", load(&s));
    assert!(s.residuals.max() < 1e-9, "{:?}", s.residuals);
}

#[test]
fn displacement_and_load_control_give_the_same_contact() {
    // Elastic and capped: the load found at an approach, imposed, gives the
    // approach back and the same sets node for node.
    for pmax in [None, Some(1.3e8)] {
        let mut solver = sphere();
        let at_approach = solver.solve_approach(0.09e-6, pmax, &options(), InitialPressure::Uniform).unwrap();
        assert!(at_approach.converged && at_approach.residuals.max() < 1e-9, "{pmax:?}: {:?}", at_approach.residuals);
        let at_load = solver.solve(at_approach.mean_pressure, pmax, &options(), InitialPressure::Uniform).unwrap();
        assert_eq!(at_load.control, Control::Load);
        assert_eq!(at_load.contact_nodes, at_approach.contact_nodes, "{pmax:?}");
        assert_eq!(at_load.plastic_nodes, at_approach.plastic_nodes, "{pmax:?}");
        let rw = common::rel(at_load.approach, at_approach.approach);
        assert!(rw.abs() < 1e-8, "{pmax:?}: approach {} against {}", at_load.approach, at_approach.approach);
        if pmax.is_some() {
            assert!(at_approach.plastic_nodes > 0);
        }
    }
}

#[test]
fn flat_punch_force_is_twice_radius_modulus_and_approach_within_one_percent() {
    // A flat-ended cylinder of radius a (30 cells) pressed by delta: the whole
    // face in contact, F = 2 a E* delta (Johnson, Contact Mechanics, 3.8).
    let a = 30.0 * DX;
    let c = (N / 2) as f64;
    let z = Array2::from_shape_fn((N, N), |(i, j)| {
        let r = ((i as f64 - c).powi(2) + (j as f64 - c).powi(2)).sqrt() * DX;
        if r <= a { 0.0 } else { -1e-3 }
    });
    let face = z.iter().filter(|&&h| h == 0.0).count();
    // The radius of the disc of the face's nodes.
    let a_face = (face as f64 * DX * DX / PI).sqrt();
    let grid = Grid { nx: N, ny: N, dx: DX, dy: DX };
    let mut solver = Solver::new(z.view(), grid, MODULUS, Boundary::NonPeriodic).unwrap();
    let delta = 0.05e-6;
    let s = solver.solve_approach(delta, None, &options(), InitialPressure::Uniform).unwrap();
    assert!(s.converged, "{:?}", s.termination);
    assert_eq!(s.contact_nodes, face);
    let punch = 2.0 * a_face * MODULUS * delta;
    let rf = common::rel(load(&s), punch);
    assert!(rf.abs() < 0.01, "force {} N, punch {punch} N: off by {rf}", load(&s));
    // Capped: the face's edge yields first, and the load is what the
    // load-controlled solve needs for the same approach.
    let capped = solver.solve_approach(delta, Some(1.0e8), &options(), InitialPressure::Uniform).unwrap();
    assert!(
        capped.converged && capped.plastic_nodes > 0 && load(&capped) < load(&s),
        "{:?} {} {}",
        capped.termination,
        capped.plastic_nodes,
        capped.iterations
    );
    let back = solver.solve(capped.mean_pressure, Some(1.0e8), &options(), InitialPressure::Uniform).unwrap();
    assert!(common::rel(back.approach, delta).abs() < 1e-8, "approach {}", back.approach);
}

/// Westergaard's wavy surface `h cos(2 pi x / lambda)` on the periodic
/// kernel.
fn wavy() -> (Solver, f64) {
    const NX: usize = 1024;
    let (h, modulus) = (0.1e-6, 50e9);
    let grid = Grid { nx: NX, ny: 2, dx: 50e-9, dy: 50e-9 };
    let z = Array2::from_shape_fn((2, NX), |(_, j)| h * (2.0 * PI * j as f64 / NX as f64).cos());
    let p_star = PI * modulus * h / (NX as f64 * 50e-9);
    (Solver::new(z.view(), grid, modulus, Boundary::Periodic).unwrap(), p_star)
}

#[test]
fn westergaard_contact_width_at_the_approach_of_each_load() {
    let (mut solver, p_star) = wavy();
    for ratio in [0.1, 0.4, 0.8] {
        let by_load = solver.solve(ratio * p_star, None, &options(), InitialPressure::Uniform).unwrap();
        let s = solver.solve_approach(by_load.approach, None, &options(), InitialPressure::Uniform).unwrap();
        assert!(s.converged, "{ratio}: {:?}", s.termination);
        let rp = common::rel(s.mean_pressure, ratio * p_star);
        assert!(rp.abs() < 1e-8, "{ratio}: mean pressure off by {rp}");
        // pbar / p* = sin^2(pi a / lambda), contact width 2a.
        let fraction = 2.0 / PI * (s.mean_pressure / p_star).sqrt().asin();
        let ra = common::rel(s.area_fraction(), fraction);
        assert!(ra.abs() < 0.01, "{ratio}: area fraction {} against {fraction}", s.area_fraction());
    }
}

#[test]
fn a_periodic_elastic_approach_at_the_mean_separation_is_refused_and_none_touches_nowhere() {
    // The mean separation of h cos is h: full contact under any load beyond p*.
    let (mut solver, _) = wavy();
    let e = solver.solve_approach(0.1e-6, None, &options(), InitialPressure::Uniform).unwrap_err();
    assert!(matches!(e, SolverError::ApproachBeyondFullContact { .. }), "{e}");
    assert!(e.to_string().contains("mean separation"), "{e}");
    // Capped, the same approach has an answer, and it is the contact of the
    // load it carries: that load, imposed, gives the approach back.
    let capped = solver.solve_approach(0.1e-6, Some(1e8), &options(), InitialPressure::Uniform).unwrap();
    assert!(capped.converged && capped.residuals.max() < 1e-9, "{:?}", capped.residuals);
    let back = solver.solve(capped.mean_pressure, Some(1e8), &options(), InitialPressure::Uniform).unwrap();
    assert!(common::rel(back.approach, 0.1e-6).abs() < 1e-8, "approach {}", back.approach);
    assert_eq!((back.contact_nodes, back.plastic_nodes), (capped.contact_nodes, capped.plastic_nodes));
    // No approach, no contact, no iterations, whatever the start.
    for initial in [InitialPressure::Uniform, InitialPressure::Given(capped.pressure.view()), InitialPressure::Last] {
        let none = solver.solve_approach(0.0, None, &options(), initial).unwrap();
        assert!(none.converged && none.contact_nodes == 0 && none.iterations == 0 && none.mean_pressure == 0.0);
    }
    assert!(matches!(
        solver.solve_approach(f64::NAN, None, &options(), InitialPressure::Uniform),
        Err(SolverError::NonFinite { .. })
    ));
}
