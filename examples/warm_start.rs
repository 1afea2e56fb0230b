//! Iterations of a 10-load curve (10 MPa to 1 GPa, log-spaced) solved cold
//! (uniform start) and warm (from the previous load's solution), elastic and
//! capped at 3 GPa, both boundaries, on the 256^2 reference surface.
//!
//! `cargo run --release --example warm_start` (needs ../shared/reference)

use asperity::contact::Contact;
use asperity::elastic::Boundary;
use asperity::io::{ReadOptions, read_height_map};
use asperity::material::Yield;
use asperity::surface::Surface;

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/reference/rough-256-h08-s1.tiff");
    let map = read_height_map(&path, &ReadOptions::default()).expect("reference surface");
    let surface = Surface::new(map.values, 1e-4 / 256.0, 1e-4 / 256.0).expect("surface");
    let loads: Vec<f64> = (0..10).map(|i| 1e7 * 100f64.powf(i as f64 / 9.0)).collect();
    for yielding in [Yield::Elastic, Yield::Pmax(3e9)] {
        for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
            let contact = |warm| {
                Contact::new(&surface).modulus(1e11).yielding(yielding).boundary(boundary).warm_start(warm).build()
            };
            let cold = contact(false).expect("contact").curve(&loads).expect("cold");
            let warm = contact(true).expect("contact").curve(&loads).expect("warm");
            for (c, w) in cold.iter().zip(&warm) {
                assert_eq!(c.contact_nodes, w.contact_nodes, "cold and warm disagree at {}", c.mean_pressure);
            }
            let iterations = |s: &[asperity::solver::ContactSolution]| s.iter().map(|r| r.iterations).sum::<usize>();
            println!(
                "{yielding:?} {boundary:?}: cold {} iterations, warm {} iterations",
                iterations(&cold),
                iterations(&warm)
            );
        }
    }
}
