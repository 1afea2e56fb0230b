//! Hertz contact of a sphere on the non-periodic half-space (DC-FFT),
//! elastic and capped, against the closed-form solution.

use crate::common;

use std::f64::consts::PI;

use asperity::elastic::{Boundary, Grid};
use asperity::solver::{ContactSolution, InitialPressure, Solver, SolverOptions};
use asperity::surface::synthetic::paraboloid;

const MODULUS: f64 = 100e9;
const RADIUS: f64 = 10e-3;
const DX: f64 = 1e-6;
const N: usize = 129;

/// Load giving a Hertz contact radius of `a` (m).
fn hertz_load(a: f64) -> f64 {
    4.0 * MODULUS * a.powi(3) / (3.0 * RADIUS)
}

fn solve(load: f64, pmax: Option<f64>) -> ContactSolution {
    let grid = Grid { nx: N, ny: N, dx: DX, dy: DX };
    let z = paraboloid(N, N, DX, DX, RADIUS);
    let mut solver = Solver::new(z.view(), grid, MODULUS, Boundary::NonPeriodic).unwrap();
    let (lx, ly) = grid.size();
    let options = SolverOptions { tol: 1e-12, max_iter: 2000, ..Default::default() };
    solver.solve(load / (lx * ly), pmax, &options, InitialPressure::Uniform).unwrap()
}

/// Contact radius from the counted contact area, `sqrt(|A| dx^2 / pi)`.
fn contact_radius(s: &ContactSolution) -> f64 {
    (s.contact_nodes as f64 * DX * DX / PI).sqrt()
}

#[test]
fn hertz_contact_radius_and_peak_pressure_within_two_percent() {
    // Contact about 60 cells across.
    let a = 30.0 * DX;
    let load = hertz_load(a);
    let p0 = 3.0 * load / (2.0 * PI * a * a);
    let s = solve(load, None);
    assert!(s.converged);
    let ra = common::rel(contact_radius(&s), a);
    let rp = common::rel(s.max_pressure(), p0);
    assert!(ra.abs() < 0.02, "contact radius off by {ra}");
    assert!(rp.abs() < 0.02, "peak pressure off by {rp}");
    // Hertz approach d = a^2 / R.
    let rd = common::rel(s.approach, a * a / RADIUS);
    assert!(rd.abs() < 0.02, "approach off by {rd}");
    assert_eq!(s.edge_contact_nodes, 0);
}

#[test]
fn hertz_load_is_carried_to_1e_10() {
    let load = hertz_load(30.0 * DX);
    let s = solve(load, None);
    let carried = s.pressure.sum() * DX * DX;
    assert!(common::rel(carried, load).abs() < 1e-10, "carried {carried} of {load}");
}

#[test]
fn pmax_above_peak_pressure_leaves_solution_unchanged() {
    let a = 30.0 * DX;
    let load = hertz_load(a);
    let elastic = solve(load, None);
    let capped = solve(load, Some(1.5 * elastic.max_pressure()));
    assert_eq!(capped.plastic_nodes, 0);
    assert_eq!(capped.contact_nodes, elastic.contact_nodes);
    let dp = (&capped.pressure - &elastic.pressure).iter().fold(0.0f64, |m, d| m.max(d.abs()));
    assert!(dp < 1e-8 * elastic.max_pressure(), "pressures differ by {dp} Pa");
}

#[test]
fn capped_hertz_respects_pmax_and_complementarity() {
    let a = 30.0 * DX;
    let load = hertz_load(a);
    let elastic = solve(load, None);
    let pmax = 0.7 * elastic.max_pressure();
    let s = solve(load, Some(pmax));
    assert!(s.converged);
    assert!(s.max_pressure() <= pmax * (1.0 + 1e-9), "max {} > cap {pmax}", s.max_pressure());
    assert!(s.plastic_nodes > 0);
    assert!(s.residuals.max() < 1e-9, "{:?}", s.residuals);
    assert!(common::rel(s.pressure.sum() * DX * DX, load).abs() < 1e-10);
    // The capped contact spreads wider than the elastic one.
    assert!(s.contact_nodes > elastic.contact_nodes);
    // Every capped node sits at the cap, and is flagged plastic.
    let at_cap = s.pressure.iter().filter(|&&p| p >= pmax * (1.0 - 1e-9)).count();
    assert_eq!(at_cap, s.plastic_nodes);
    // Plastic nodes form the centre of the contact: the centre node is capped.
    assert_eq!(s.pressure[[N / 2, N / 2]], pmax);
}

#[test]
fn capped_hertz_contact_grows_with_load() {
    let pmax = 1.0e9;
    let mut last = (0usize, 0usize);
    for a_cells in [20.0, 25.0, 30.0] {
        let s = solve(hertz_load(a_cells * DX), Some(pmax));
        assert!(s.converged && s.residuals.max() < 1e-9);
        assert!(s.contact_nodes > last.0 && s.plastic_nodes >= last.1, "{a_cells}");
        last = (s.contact_nodes, s.plastic_nodes);
    }
}

#[test]
fn elastic_energy_is_two_fifths_of_load_times_approach() {
    // U = integral of F d(delta) = (8/15) E* R^(1/2) delta^(5/2) = (2/5) F delta, delta = a^2 / R.
    let a = 30.0 * DX;
    let load = hertz_load(a);
    let s = solve(load, None);
    let grid = Grid { nx: N, ny: N, dx: DX, dy: DX };
    let energy = asperity::summary::CaseSummary::new(&s, grid).elastic_energy_j;
    let exact = 0.4 * load * a * a / RADIUS;
    assert!(common::rel(energy, exact).abs() < 0.02, "energy {energy} J, Hertz {exact} J");
    // And the same energy as the load times the solved approach would give.
    assert!(common::rel(energy, 0.4 * load * s.approach).abs() < 0.02, "approach {}", s.approach);
}

#[test]
fn a_resolved_hertz_contact_moves_little_at_half_the_resolution() {
    // 60 cells across the contact, 30 at half the resolution: the area
    // fraction moves by a few per cent, within what the counted area's
    // staircase gives (its edge is one cell wide).
    use asperity::contact::Contact;
    use asperity::surface::Surface;
    let a = 30.0 * DX;
    let surface = Surface::new(paraboloid(N + 1, N + 1, DX, DX, RADIUS), DX, DX).unwrap();
    let mut c = Contact::new(&surface).modulus(MODULUS).check_resolution(true).build().unwrap();
    let (lx, ly) = surface.size();
    let s = c.solve(hertz_load(a) / (lx * ly)).unwrap();
    let summary = c.summary(&s);
    let change = summary.area_fraction_half_change.unwrap();
    assert!(change.abs() < 0.05, "area moves by {change} at half the resolution");
    assert_eq!(summary.plastic_fraction_half, Some(0.0));
    assert_eq!(summary.plastic_fraction_half_change, None, "no plastic nodes: no relative change");
}
