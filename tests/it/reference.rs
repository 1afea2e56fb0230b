//! Every row of `tests/data/reference/reference.json` (copied from `../shared/reference`): rough surfaces whose
//! discrete contact problem was solved by certified quadratic programming
//! (complementarity residuals < 1e-9) and by ContactMechanics / Tamaas.
//! Tolerances from the reference README: area fraction within 0.5 %
//! relative + 2 nodes, plastic fraction within 0.002, complementarity
//! residuals below 1e-6 of the height range.

use crate::common;

use std::path::Path;

use asperity::elastic::{Boundary, Grid};
use asperity::io::{ReadOptions, read_height_map};
use asperity::solver::{InitialPressure, Solver, SolverOptions};
use serde_json::Value;

fn check_surface(data: &Path, name: &str) {
    let refs: Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("reference/reference.json")).unwrap()).unwrap();
    let rows: Vec<&Value> = refs["results"].as_array().unwrap().iter().filter(|r| r["surface"] == name).collect();
    assert!(!rows.is_empty(), "no rows for {name}");
    let map = read_height_map(&data.join(format!("reference/{name}.tiff")), &ReadOptions::default()).unwrap();
    let (ny, nx) = map.values.dim();
    let size = &rows[0]["size_m"];
    let grid = Grid { nx, ny, dx: size[0].as_f64().unwrap() / nx as f64, dy: size[1].as_f64().unwrap() / ny as f64 };
    let modulus = refs["estar_pa"].as_f64().unwrap();
    let mut failures = Vec::new();
    for (boundary, key) in [(Boundary::Periodic, "periodic"), (Boundary::NonPeriodic, "free")] {
        let mut solver = Solver::new(map.values.view(), grid, modulus, boundary).unwrap();
        for row in &rows {
            let expected = &row["expected"][key];
            assert_eq!(expected["certified"], Value::Bool(true));
            let mean_pressure = row["mean_pressure_pa"].as_f64().unwrap();
            let pmax = row["pmax_pa"].as_f64();
            let s = solver.solve(mean_pressure, pmax, &SolverOptions::default(), InitialPressure::Uniform).unwrap();
            let area = expected["area_fraction"].as_f64().unwrap();
            let area_tol = 0.005 * area + 2.0 / (nx * ny) as f64;
            let plastic = expected["plastic_fraction"].as_f64().unwrap_or(0.0);
            let case = format!("{name} {key} p={mean_pressure:e} pmax={pmax:?}");
            if !s.converged {
                failures.push(format!("{case}: not converged after {} iterations", s.iterations));
            }
            if (s.area_fraction() - area).abs() > area_tol {
                failures.push(format!("{case}: area fraction {} vs {area}", s.area_fraction()));
            }
            if (s.plastic_fraction() - plastic).abs() > 0.002 {
                failures.push(format!("{case}: plastic fraction {} vs {plastic}", s.plastic_fraction()));
            }
            if s.residuals.max() > 1e-6 {
                failures.push(format!("{case}: residuals {:?}", s.residuals));
            }
            if let Some(cap) = pmax.filter(|&c| s.max_pressure() > c * (1.0 + 1e-9)) {
                failures.push(format!("{case}: max pressure {} above the cap {cap}", s.max_pressure()));
            }
            if s.load_error.abs() > 1e-10 {
                failures.push(format!("{case}: load error {}", s.load_error));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn reference_rows_of_256_surface_match_certified_solutions() {
    check_surface(&common::data_dir(), "rough-256-h08-s1");
}

#[test]
fn reference_rows_of_512_surface_match_certified_solutions() {
    check_surface(&common::data_dir(), "rough-512-h08-s2");
}

#[test]
fn rows_where_contact_mechanics_does_not_converge_converge_here() {
    let data = common::data_dir();
    let refs: Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("reference/reference.json")).unwrap()).unwrap();
    let stuck: Vec<&Value> = refs["results"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["cm_free"]["converged"] == Value::Bool(false))
        .collect();
    assert!(!stuck.is_empty(), "the reference lists rows on which ContactMechanics does not converge");
    for row in stuck {
        let name = row["surface"].as_str().unwrap();
        let map = read_height_map(&data.join(format!("reference/{name}.tiff")), &ReadOptions::default()).unwrap();
        let (ny, nx) = map.values.dim();
        let dx = row["size_m"][0].as_f64().unwrap() / nx as f64;
        let grid = Grid { nx, ny, dx, dy: dx };
        let mut solver =
            Solver::new(map.values.view(), grid, refs["estar_pa"].as_f64().unwrap(), Boundary::NonPeriodic).unwrap();
        let p = row["mean_pressure_pa"].as_f64().unwrap();
        let s = solver.solve(p, row["pmax_pa"].as_f64(), &SolverOptions::default(), InitialPressure::Uniform).unwrap();
        assert!(s.converged && s.iterations < 3000, "{name} at {p}: {} iterations", s.iterations);
        assert!(s.residuals.max() < 1e-6, "{:?}", s.residuals);
        let area = row["expected"]["free"]["area_fraction"].as_f64().unwrap();
        assert!((s.area_fraction() - area).abs() < 0.005 * area + 2.0 / (nx * ny) as f64);
        let plastic = row["expected"]["free"]["plastic_fraction"].as_f64().unwrap();
        assert!((s.plastic_fraction() - plastic).abs() < 0.002);
    }
}
