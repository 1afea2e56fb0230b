//! Profiles: the plane-strain line contact of a surface that does not vary
//! along y, solved on a grid of one row, against Westergaard's wavy surface
//! (periodic) and Hertz's cylinder (non-periodic), elastic and capped.

use asperity::elastic::{Boundary, ElasticOperator, Grid, strip};
use asperity::solver::{ContactSolution, InitialPressure, Solver, SolverOptions};
use ndarray::Array2;
use std::f64::consts::PI;

const E: f64 = 1e11;

fn profile(heights: Vec<f64>, dx: f64) -> (Array2<f64>, Grid) {
    let nx = heights.len();
    (Array2::from_shape_vec((1, nx), heights).unwrap(), Grid { nx, ny: 1, dx, dy: dx })
}

fn solve(h: &Array2<f64>, g: Grid, boundary: Boundary, p: f64, pmax: Option<f64>) -> ContactSolution {
    let mut solver = Solver::new(h.view(), g, E, boundary).unwrap();
    let options = SolverOptions { tol: 1e-10, ..Default::default() };
    let s = solver.solve(p, pmax, &options, InitialPressure::Uniform).unwrap();
    assert!(s.converged, "{:?} after {}", s.termination, s.iterations);
    s
}

/// Half-width (m) of a symmetric contact centred at node `centre`: where
/// `p^2`, linear in `x^2` for Hertz and nearly so at any edge, reaches zero,
/// extrapolated from the two outermost contact nodes on the right.
fn half_width(s: &ContactSolution, centre: usize, dx: f64) -> f64 {
    let row = s.pressure.row(0);
    let last = (centre..row.len()).take_while(|&j| row[j] > 0.0).last().unwrap();
    let (x1, x2) = (((last - 1 - centre) as f64 * dx), ((last - centre) as f64 * dx));
    let (q1, q2) = (row[last - 1].powi(2), row[last].powi(2));
    (x2 * x2 + (x2 * x2 - x1 * x1) * q2 / (q1 - q2)).sqrt()
}

#[test]
fn one_loaded_node_deflects_the_profile_as_a_strip_does() {
    let (nx, dx) = (40, 1e-6);
    let g = Grid { nx, ny: 1, dx, dy: dx };
    let mut op = ElasticOperator::new(g, E, Boundary::NonPeriodic).unwrap();
    let mut p = Array2::zeros((1, nx));
    p[[0, 13]] = 1.0;
    let mut u = Array2::zeros((1, nx));
    op.apply(p.view(), u.view_mut());
    for j in 0..nx {
        let want = strip((j as f64 - 13.0) * dx, dx, E, nx as f64 * dx);
        assert!((u[[0, j]] - want).abs() < 1e-12 * want.abs().max(1e-20), "{j}: {} against {want}", u[[0, j]]);
    }
}

#[test]
fn a_periodic_profile_is_the_map_of_a_surface_that_does_not_vary_along_y() {
    let (nx, dx) = (128, 0.5e-6);
    let z: Vec<f64> =
        (0..nx).map(|j| 2e-7 * (2.0 * PI * 3.0 * j as f64 / nx as f64).sin() + 1e-7 * (j as f64 * 0.7).cos()).collect();
    let (h, g) = profile(z.clone(), dx);
    let line = solve(&h, g, Boundary::Periodic, 5e8, Some(2e9));
    let map = Array2::from_shape_fn((4, nx), |(_, j)| z[j]);
    let plane = solve(&map, Grid { nx, ny: 4, dx, dy: dx }, Boundary::Periodic, 5e8, Some(2e9));
    for j in 0..nx {
        assert!((line.pressure[[0, j]] - plane.pressure[[2, j]]).abs() < 1e-6 * 2e9, "{j}");
    }
    assert_eq!(line.contact_nodes * 4, plane.contact_nodes);
    assert!((line.approach - plane.approach).abs() < 1e-9 * 2e-7);
}

/// Hertz's cylinder `z = -x^2 / (2R)` of radius `radius` (m) on `nx` nodes
/// of `dx` (m), its axis on node `nx / 2`.
fn cylinder(nx: usize, dx: f64, radius: f64) -> Vec<f64> {
    let c = nx / 2;
    (0..nx).map(|j| -((j as f64 - c as f64) * dx).powi(2) / (2.0 * radius)).collect()
}

/// Westergaard's surface `h cos(2 pi x / lambda)` on `nx` nodes of one
/// wavelength, its crest at node 0.
fn westergaard(nx: usize, lambda: f64, amplitude: f64) -> (Array2<f64>, Grid) {
    let dx = lambda / nx as f64;
    profile((0..nx).map(|j| amplitude * (2.0 * PI * j as f64 / nx as f64).cos()).collect(), dx)
}

#[test]
fn westergaard_s_contact_width_and_peak_follow_the_closed_form() {
    // p = p* sin^2(pi a / lambda), p* = pi E* h / lambda; the peak
    // 2 p / sin(pi a / lambda). a = lambda / 8: 256 nodes across the contact.
    let (nx, lambda, h) = (1024, 100e-6, 1e-6);
    let full = PI * E * h / lambda;
    let (z, g) = westergaard(nx, lambda, h);
    // Shift the crest to the middle so that the contact is one run.
    let z = Array2::from_shape_fn((1, nx), |(_, j)| z[[0, (j + nx / 2) % nx]]);
    for fraction in [1.0 / 8.0, 0.3] {
        let p = full * (PI * fraction).sin().powi(2);
        let s = solve(&z, g, Boundary::Periodic, p, None);
        let a = half_width(&s, nx / 2, g.dx);
        assert!((a / (fraction * lambda) - 1.0).abs() < 0.01, "a/lambda = {} against {fraction}", a / lambda);
        let peak = 2.0 * p / (PI * fraction).sin();
        assert!((s.max_pressure() / peak - 1.0).abs() < 0.01, "{} against {peak}", s.max_pressure());
    }
    // Full contact at p*: just above it every node touches, below it not.
    assert_eq!(solve(&z, g, Boundary::Periodic, 1.01 * full, None).contact_nodes, nx);
    assert!(solve(&z, g, Boundary::Periodic, 0.97 * full, None).contact_nodes < nx);
}

#[test]
fn hertz_s_cylinder_has_its_half_width_and_peak_at_sixty_nodes_across() {
    // z = -x^2 / (2R); W per unit length: a = sqrt(4 W R / (pi E*)),
    // p0 = 2 W / (pi a) (Johnson 4.2). a = 30 nodes, the profile 8 a long.
    let (radius, dx, a_nodes) = (5e-3, 0.1e-6, 30.0);
    let a = a_nodes * dx;
    let w = PI * E * a * a / (4.0 * radius);
    let nx = (8.0 * a_nodes) as usize + 1;
    let c = nx / 2;
    let (h, g) = profile(cylinder(nx, dx, radius), dx);
    let s = solve(&h, g, Boundary::NonPeriodic, w / (nx as f64 * dx), None);
    let p0 = 2.0 * w / (PI * a);
    assert!((half_width(&s, c, dx) / a - 1.0).abs() < 0.01, "{}", half_width(&s, c, dx) / a);
    assert!((s.max_pressure() / p0 - 1.0).abs() < 0.01, "{} against {p0}", s.max_pressure());
    assert_eq!(s.edge_contact_nodes, 0);
}

#[test]
fn capped_line_contacts_keep_the_cap_the_load_and_complementarity() {
    // Hertz's cylinder capped at 0.7 p0 and Westergaard's surface capped
    // below its full-contact pressure: the load is carried, no node is above
    // the cap, a plastic core forms, and the complementarity residuals are
    // round-off.
    let (radius, dx, nx) = (5e-3, 0.1e-6, 241);
    let a = 30.0 * dx;
    let w = PI * E * a * a / (4.0 * radius);
    let p0 = 2.0 * w / (PI * a);
    let (h, g) = profile(cylinder(nx, dx, radius), dx);
    let (z, gw) = westergaard(512, 100e-6, 1e-6);
    let full = PI * E * 1e-6 / 100e-6;
    for (h, g, boundary, p, cap) in [
        (&h, g, Boundary::NonPeriodic, w / (nx as f64 * dx), 0.7 * p0),
        (&z, gw, Boundary::Periodic, 0.3 * full, 0.5 * full),
    ] {
        let s = solve(h, g, boundary, p, Some(cap));
        assert!(s.load_error.abs() < 1e-12, "{}", s.load_error);
        assert!(s.max_pressure() <= cap && s.plastic_nodes > 0);
        assert!(s.residuals.max() < 1e-8, "{:?}", s.residuals);
        // Wider than the elastic contact at the same load.
        let elastic = solve(h, g, boundary, p, None);
        assert!(s.contact_nodes > elastic.contact_nodes);
    }
}

/// Hertz's cylinder as a one-column text profile (heights in m, 0.1 um
/// pixels), 241 points, `R` = 5 mm.
fn cylinder_file(dir: &std::path::Path) -> String {
    let text: String = cylinder(241, 0.1e-6, 5e-3).iter().map(|z| format!("{z:.15e}\n")).collect();
    let path = dir.join("cylinder.txt");
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn solve_takes_a_profile_file_and_reports_the_load_per_unit_length() {
    // W per unit length for a = 95 nodes: a = sqrt(4 W R / (pi E*)).
    let dir = tempfile::tempdir().unwrap();
    let p = cylinder_file(dir.path());
    let (radius, dx) = (5e-3, 0.1e-6);
    let a = 95.0 * dx;
    let w = PI * E * a * a / (4.0 * radius);
    let mean = w / (241.0 * dx);
    let maps = dir.path().join("maps");
    let out = crate::common::ok(&crate::common::run(&[
        "solve",
        &p,
        "--pixel-size",
        "0.1um",
        "--height-unit",
        "m",
        "--level",
        "none",
        "--modulus",
        "100GPa",
        "--pressure",
        &format!("{mean}Pa"),
        "--maps",
        maps.to_str().unwrap(),
        "--json",
    ]));
    let d: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!((d["nx"].as_u64(), d["ny"].as_u64()), (Some(241), Some(1)));
    let c = &d["cases"][0];
    assert!((c["load_n_per_m"].as_f64().unwrap() / w - 1.0).abs() < 1e-12);
    // The contact fraction is of the length: 2a over the profile, to a node.
    let contact = c["contact_nodes"].as_f64().unwrap();
    assert!((contact - 2.0 * 95.0).abs() <= 2.0, "{contact}");
    assert!((c["area_fraction"].as_f64().unwrap() - contact / 241.0).abs() < 1e-15);
    let p0 = 2.0 * w / (PI * a);
    assert!((c["max_pressure_pa"].as_f64().unwrap() / p0 - 1.0).abs() < 0.01);
    // Its Rdq: the rms of the forward differences along x alone, here
    // the slope x / R at the middle of each step.
    let slopes: Vec<f64> = (0..240).map(|j| (j as f64 + 0.5 - 120.0) * dx / radius).collect();
    let rdq = (slopes.iter().map(|s| s * s).sum::<f64>() / 240.0).sqrt();
    assert!((c["sdq"].as_f64().unwrap() / rdq - 1.0).abs() < 1e-9, "{} against {rdq}", c["sdq"]);
    let folder = std::fs::read_dir(&maps).unwrap().next().unwrap().unwrap().path();
    for f in ["profile.png", "profile.svg", "pressure.tiff", "gap.tiff"] {
        assert!(folder.join(f).is_file(), "{f}");
    }
    // Stresses below a line contact are refused, not computed as a map's.
    let refused = crate::common::run(&[
        "solve",
        &p,
        "--pixel-size",
        "0.1um",
        "--height-unit",
        "m",
        "--modulus",
        "100GPa",
        "--nu",
        "0.3",
        "--pressure",
        "10MPa",
        "--stress",
        "1um",
    ]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("the grid is a profile (one row)"));
}

#[test]
#[ignore = "needs ../shared/samples; run with --include-ignored"]
fn a_measured_profile_is_solved_periodic_and_not() {
    // SurfaceTopography's xy-4.txt: x and heights in mm, no unit stated. At
    // 10 MPa, non-periodic, the few free nodes of the capped contact used to
    // cycle with the capped ones for 5000 iterations at an error of 6e-8;
    // the restart after 100 iterations without progress ends the cycle.
    let path = crate::common::samples_dir().join("ST__xy-4.txt").to_string_lossy().into_owned();
    for boundary in [&[][..], &["--periodic"][..]] {
        let mut args = vec![
            "solve",
            &path,
            "--height-unit",
            "mm",
            "--pixel-size",
            "99.56131nm",
            "--modulus",
            "100GPa",
            "--pmax",
            "3GPa",
            "--pressure",
            "10MPa",
            "--pressure",
            "100MPa",
            "--json",
        ];
        args.extend_from_slice(boundary);
        let d: serde_json::Value = serde_json::from_str(&crate::common::ok(&crate::common::run(&args))).unwrap();
        for c in d["cases"].as_array().unwrap() {
            assert_eq!(c["converged"], true, "{boundary:?} at {}", c["mean_pressure_pa"]);
            assert!(c["iterations"].as_u64().unwrap() < 1000);
            let fraction = c["area_fraction"].as_f64().unwrap();
            assert!(fraction > 0.001 && fraction < 0.1, "{boundary:?}: {fraction}");
            assert!(c["plastic_fraction"].as_f64().unwrap() > 0.0);
            assert!(c["residual"].as_f64().unwrap() < 1e-6);
        }
    }
}

/// A batch manifest over the cylinder profile of [`cylinder_file`], written
/// into `dir`: `head` is the manifest up to its `[[surface]]`.
fn cylinder_batch(dir: &std::path::Path, head: &str) -> std::path::PathBuf {
    cylinder_file(dir);
    let m = dir.join("batch.toml");
    let surface =
        "[[surface]]\npath = \"cylinder.txt\"\npixel_size = \"0.1um\"\nheight_unit = \"m\"\nlevel = \"none\"\n";
    std::fs::write(&m, format!("{head}{surface}")).unwrap();
    m
}

#[test]
fn a_batch_solves_profiles_and_draws_them_along_their_length() {
    let dir = tempfile::tempdir().unwrap();
    let m = cylinder_batch(
        dir.path(),
        "maps = true\n[material]\nmodulus = \"100GPa\"\npmax = \"80MPa\"\n[loads]\npressures = [\"20MPa\", \"60MPa\"]\n",
    );
    let out = dir.path().join("out");
    crate::common::ok(&crate::common::run(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]));
    let rows = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    let rows: Vec<serde_json::Value> = rows.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(rows.len(), 2);
    for r in &rows {
        assert_eq!(
            (r["nx"].as_u64(), r["ny"].as_u64(), &r["converged"]),
            (Some(241), Some(1), &serde_json::json!(true))
        );
        let w = r["mean_pressure_pa"].as_f64().unwrap() * 241.0 * 0.1e-6;
        assert!((r["load_n_per_m"].as_f64().unwrap() / w - 1.0).abs() < 1e-12);
    }
    assert!(rows.iter().any(|r| r["plastic_nodes"].as_u64().unwrap() > 0));
    let drawn = std::fs::read_dir(out.join("maps").join("cylinder.txt")).unwrap().count();
    assert_eq!(drawn, 2);
    for load in std::fs::read_dir(out.join("maps").join("cylinder.txt")).unwrap() {
        assert!(load.unwrap().path().join("profile.png").is_file());
    }
    // A second run finds the cases and their pictures done.
    let again = crate::common::run(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    let said = String::from_utf8_lossy(&again.stderr).to_string() + &String::from_utf8_lossy(&again.stdout);
    assert!(said.contains("0 solved, 2 already done"), "{said}");
}

#[test]
fn a_batch_asking_for_the_stresses_of_a_profile_refuses_it_before_solving() {
    let dir = tempfile::tempdir().unwrap();
    let m = cylinder_batch(
        dir.path(),
        "stress = [\"1um\"]\n[material]\nmodulus = \"100GPa\"\nnu = 0.3\n[loads]\npressures = [\"20MPa\"]\n",
    );
    let out = dir.path().join("out");
    let run = crate::common::run(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]);
    let said = String::from_utf8_lossy(&run.stderr).to_string() + &String::from_utf8_lossy(&run.stdout);
    assert!(!run.status.success(), "{said}");
    assert!(said.contains("cylinder.txt: stress: the grid is a profile (one row)"), "{said}");
    // Nothing was solved: no row, and no iteration spent on it.
    let rows = std::fs::read_to_string(out.join("results.jsonl")).unwrap_or_default();
    assert_eq!(rows.lines().count(), 0, "{rows}");
    assert!(said.contains("0 solved"), "{said}");
}
