//! Iterations of a 10-load curve (10 MPa to 1 GPa, log-spaced) solved cold
//! (uniform start) and warm (from the previous load's solution), elastic and
//! capped at 3 GPa, both boundaries, on the 256^2 reference surface.
//!
//! `cargo run --release --example warm_start` (needs ../shared/reference)

use asperity::elastic::{Boundary, Grid};
use asperity::io::{ReadOptions, read_height_map};
use asperity::solver::{ContactSolution, InitialPressure, Solver, SolverOptions};

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/reference/rough-256-h08-s1.tiff");
    let map = read_height_map(&path, &ReadOptions::default()).expect("reference surface");
    let grid = Grid { nx: 256, ny: 256, dx: 1e-4 / 256.0, dy: 1e-4 / 256.0 };
    let loads: Vec<f64> = (0..10).map(|i| 1e7 * 100f64.powf(i as f64 / 9.0)).collect();
    let options = SolverOptions::default();
    for pmax in [None, Some(3e9)] {
        for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
            let mut solver = Solver::new(map.values.view(), grid, 1e11, boundary).expect("solver");
            let (mut cold, mut warm) = (0, 0);
            let mut previous: Option<ContactSolution> = None;
            for &load in &loads {
                let c = solver.solve(load, pmax, &options, InitialPressure::Uniform).expect("cold");
                let init =
                    previous.as_ref().map_or(InitialPressure::Uniform, |p| InitialPressure::Given(p.pressure.view()));
                let w = solver.solve(load, pmax, &options, init).expect("warm");
                assert_eq!(c.contact_nodes, w.contact_nodes, "cold and warm disagree at {load}");
                cold += c.iterations;
                warm += w.iterations;
                previous = Some(w);
            }
            println!("pmax {pmax:?} {boundary:?}: cold {cold} iterations, warm {warm} iterations");
        }
    }
}
