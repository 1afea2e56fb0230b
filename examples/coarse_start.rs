//! A coarse-to-fine start against the uniform one: the case solved first on
//! every second point of the surface (half the resolution, from a uniform
//! start), its pressure spread over the fine nodes (each coarse node to the
//! 2 x 2 nodes it stands for) and handed to the fine solve as its initial
//! pressure. Fine-grid iterations and wall times, and the coarse solve's own,
//! on `asperity generate`'s surface (Hurst 0.8, rms slope 0.1, cut-off at N/8
//! waves, 100 um wide), E* = 100 GPa, 100 MPa, elastic and capped at 3 GPa,
//! both boundaries.
//!
//! `cargo run --release --example coarse_start -- [N...]` (default 512 1024)

use std::time::Instant;

use asperity::elastic::Boundary;
use asperity::solver::{InitialPressure, Solver, SolverOptions};
use asperity::surface::Surface;
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};
use ndarray::Array2;

fn main() {
    let sizes: Vec<usize> = std::env::args().skip(1).map(|s| s.parse().expect("N")).collect();
    let sizes = if sizes.is_empty() { vec![512, 1024] } else { sizes };
    let options = SolverOptions::default();
    println!("     n     boundary     case   uniform: it      s   coarse: it      s   fine from coarse: it      s");
    for n in sizes {
        let dx = 1e-4 / n as f64;
        let params = SelfAffine { nx: n, ny: n, hurst: 0.8, rolloff_waves: 2.0, cutoff_waves: n as f64 / 8.0, seed: 1 };
        let fine = Surface::new(with_rms_slope(self_affine(&params), dx, dx, 0.1), dx, dx).expect("surface");
        let coarse = fine.every_second_point().expect("coarse surface");
        for boundary in [Boundary::Periodic, Boundary::NonPeriodic] {
            for pmax in [None, Some(3e9)] {
                let mut solver = Solver::new(fine.heights().view(), fine.grid(), 1e11, boundary).expect("solver");
                let t = Instant::now();
                let uniform = solver.solve(1e8, pmax, &options, InitialPressure::Uniform).expect("uniform");
                let uniform_s = t.elapsed().as_secs_f64();
                let t = Instant::now();
                let mut coarse_solver =
                    Solver::new(coarse.heights().view(), coarse.grid(), 1e11, boundary).expect("coarse solver");
                let c = coarse_solver.solve(1e8, pmax, &options, InitialPressure::Uniform).expect("coarse");
                let coarse_s = t.elapsed().as_secs_f64();
                let start = Array2::from_shape_fn((n, n), |(i, j)| c.pressure[[i / 2, j / 2]]);
                let t = Instant::now();
                let from_coarse =
                    solver.solve(1e8, pmax, &options, InitialPressure::Given(start.view())).expect("fine");
                let fine_s = t.elapsed().as_secs_f64();
                assert_eq!(from_coarse.contact_nodes, uniform.contact_nodes, "the two starts reach one solution");
                println!(
                    "{n:>6} {:>12} {:>8} {:>13} {:>6.3} {:>12} {:>6.3} {:>22} {:>6.3}",
                    format!("{boundary:?}"),
                    if pmax.is_some() { "capped" } else { "elastic" },
                    uniform.iterations,
                    uniform_s,
                    c.iterations,
                    coarse_s,
                    from_coarse.iterations,
                    fine_s
                );
            }
        }
    }
}
