//! How the start of each load changes the iterations of a curve: a 10-load
//! curve (1 MPa to 1 GPa, log-spaced, the loads of the 4096^2 curve in
//! docs/benchmarks.md) on a self-affine N^2 surface (Hurst 0.8, rms slope
//! 0.1, 100 um wide), E* = 100 GPa, capped at 3 GPa, each load started
//! cold (uniform), from the last load's solution (warm), or from the
//! linear extrapolation in the load of the last two solutions
//! `p1 + (W - W1) / (W1 - W0) (p1 - p0)`, clipped to `[0, p_max]` (the
//! solver then scales it to the load). Prints the iterations per load and
//! the contact fractions, which must agree between the starts.
//!
//! `cargo run --release --example curve_starts -- [N] [periodic]` (default 512, non-periodic)
use asperity::elastic::{Boundary, Grid};
use asperity::solver::{InitialPressure, Solver, SolverOptions};
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};
use ndarray::Array2;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = args.first().map_or(512, |s| s.parse().unwrap());
    let boundary = if args.iter().any(|a| a == "periodic") { Boundary::Periodic } else { Boundary::NonPeriodic };
    let dx = 1e-4 / n as f64;
    let z = with_rms_slope(self_affine(&SelfAffine::square(n, 0.8, 1)), dx, dx, 0.1);
    let grid = Grid { nx: n, ny: n, dx, dy: dx };
    let loads: Vec<f64> = (0..10).map(|i| 1e6 * 1000f64.powf(i as f64 / 9.0)).collect();
    let cap = 3e9;
    let options = SolverOptions::default();
    let mut solver = Solver::new(z.view(), grid, 1e11, boundary).unwrap();
    let mut reference: Option<Vec<usize>> = None;
    for mode in ["cold", "warm", "extrapolated"] {
        // The solutions of the two loads before this one, the last second.
        let (mut before_last, mut last): (Option<Array2<f64>>, Option<Array2<f64>>) = (None, None);
        let (mut its, mut areas, mut nodes) = (vec![], vec![], vec![]);
        for (k, &w) in loads.iter().enumerate() {
            let start = match (mode, &before_last, &last) {
                ("cold", ..) | (_, _, None) => None,
                ("warm", _, Some(p1)) | (_, None, Some(p1)) => Some(p1.clone()),
                (_, Some(p0), Some(p1)) => {
                    let r = (w - loads[k - 1]) / (loads[k - 1] - loads[k - 2]);
                    Some(Array2::from_shape_fn(p1.dim(), |i| (p1[i] + r * (p1[i] - p0[i])).clamp(0.0, cap)))
                }
            };
            let init = match &start {
                None => InitialPressure::Uniform,
                Some(p) => InitialPressure::Given(p.view()),
            };
            let s = solver.solve(w, Some(cap), &options, init).unwrap();
            assert!(s.converged, "{mode} start at {w} Pa did not converge");
            its.push(s.iterations);
            areas.push(s.area_fraction());
            nodes.push(s.contact_nodes);
            before_last = last.replace(s.pressure);
        }
        match &reference {
            None => reference = Some(nodes),
            Some(cold) => assert_eq!(cold, &nodes, "the {mode} start reached other contact sets than the cold one"),
        }
        println!(
            "{n} {boundary:?} {mode:>12}: {} iterations {:?} areas {:?}",
            its.iter().sum::<usize>(),
            its,
            areas.iter().map(|a| format!("{a:.6}")).collect::<Vec<_>>()
        );
    }
}
