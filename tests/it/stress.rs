//! `solve --stress`: the stresses below the surface from the command line.

use crate::common::{ok, run};
use asperity::io::{ReadOptions, read_height_map};
use serde_json::Value;

fn sphere(dir: &std::path::Path) -> String {
    let path = dir.join("sphere.tiff");
    let p = path.to_str().unwrap().to_string();
    ok(&run(&["generate", "--shape", "sphere", "--radius", "1mm", "--grid", "128", "--pixel-size", "0.5um", "-o", &p]));
    p
}

fn json(out: &std::process::Output) -> Value {
    serde_json::from_str(&ok(out)).unwrap()
}

#[test]
fn a_sphere_has_hertz_s_largest_von_mises_stress_at_half_the_contact_radius() {
    // Hertz, nu = 0.3: von Mises peaks at 0.62 p0 near 0.48 a on the axis;
    // `auto` samples 0.5 a, a being the radius of the contact patch.
    let dir = tempfile::tempdir().unwrap();
    let p = sphere(dir.path());
    let d = json(&run(&[
        "solve",
        &p,
        "--modulus",
        "100GPa",
        "--nu",
        "0.3",
        "--pressure",
        "50MPa",
        "--stress",
        "auto",
        "--json",
    ]));
    let c = &d["cases"][0];
    let (p0, vm) = (c["max_pressure_pa"].as_f64().unwrap(), c["max_von_mises_pa"].as_f64().unwrap());
    assert!((vm / p0 - 0.62).abs() < 0.02 * 0.62, "{}", vm / p0);
    let a = (c["contact_nodes"].as_f64().unwrap() * 0.25e-12 / std::f64::consts::PI).sqrt();
    assert!((c["max_von_mises_depth_m"].as_f64().unwrap() / a - 0.5).abs() < 1e-9);
    // On the axis: within a pixel of the sphere's centre, midway between
    // the middle nodes of the 128^2 grid.
    for key in ["max_von_mises_x_m", "max_von_mises_y_m"] {
        assert!((c[key].as_f64().unwrap() - 31.75e-6).abs() <= 0.5e-6, "{key}: {}", c[key]);
    }
    assert_eq!(d["stress"]["depths"], "auto");
    assert_eq!(d["stress"]["depths_m"][0].as_array().unwrap().len(), 5);
    // Elastic, no yield strength: no share of yielded points.
    assert!(c["yielded_volume_fraction"].is_null());
}

#[test]
fn given_depths_are_sampled_and_the_yield_strength_is_a_third_of_p_max() {
    let dir = tempfile::tempdir().unwrap();
    let p = sphere(dir.path());
    let maps = dir.path().join("maps");
    let d = json(&run(&[
        "solve",
        &p,
        "--modulus",
        "100GPa",
        "--nu",
        "0.3",
        "--pmax",
        "900MPa",
        "--pressure",
        "50MPa",
        "--stress",
        "2um,6um",
        "--maps",
        maps.to_str().unwrap(),
        "--json",
    ]));
    assert_eq!(d["stress"]["yield_strength_pa"].as_f64(), Some(3e8));
    assert_eq!(d["stress"]["depths_m"][0], serde_json::json!([2e-6, 6e-6]));
    let c = &d["cases"][0];
    let depth = c["max_von_mises_depth_m"].as_f64().unwrap();
    assert!(depth == 2e-6 || depth == 6e-6);
    let share = c["yielded_volume_fraction"].as_f64().unwrap();
    for f in
        ["von-mises-2um.png", "von-mises-2um.tiff", "von-mises-6um.png", "von-mises-6um.tiff", "von-mises-section.png"]
    {
        assert!(maps.join("50MPa").join(f).is_file(), "{f}");
    }
    // The map reads back as a field in Pa on the scan's grid.
    let info = json(&run(&["info", maps.join("50MPa/von-mises-6um.tiff").to_str().unwrap(), "--json"]));
    let channel = &info["channels"][0];
    assert_eq!(channel["quantity"], "pressure");
    assert_eq!((channel["nx"].as_u64(), channel["pixel_size_m"][0].as_f64()), (Some(128), Some(0.5e-6)));
    // The yielded share is the share of the two planes' points above the
    // yield strength in the maps written (float32: a point within its
    // rounding of the strength may fall either way), and the largest von
    // Mises stress is the maps' largest value.
    let (mut above, mut points, mut largest) = (0usize, 0usize, 0.0f64);
    for f in ["von-mises-2um.tiff", "von-mises-6um.tiff"] {
        let map = read_height_map(&maps.join("50MPa").join(f), &ReadOptions::default()).unwrap();
        above += map.values.iter().filter(|&&v| v > 3e8).count();
        points += map.values.len();
        largest = map.values.iter().fold(largest, |m, &v| m.max(v));
    }
    assert!(above > 0);
    assert!((share * points as f64 - above as f64).abs() <= 2.0, "{share} against {above} of {points}");
    let vm = c["max_von_mises_pa"].as_f64().unwrap();
    assert!((largest / vm - 1.0).abs() < 1e-7, "{largest} against {vm}");
}

#[test]
fn without_stress_the_fields_are_null() {
    let dir = tempfile::tempdir().unwrap();
    let p = sphere(dir.path());
    let d = json(&run(&["solve", &p, "--modulus", "100GPa", "--pressure", "50MPa", "--json"]));
    assert!(d["stress"].is_null());
    for f in ["max_von_mises_pa", "max_von_mises_depth_m", "max_shear_pa", "yielded_volume_fraction"] {
        assert!(d["cases"][0][f].is_null(), "{f}");
    }
}

#[test]
fn the_body_s_poisson_ratio_is_needed_and_taken_from_the_body_named() {
    let dir = tempfile::tempdir().unwrap();
    let p = sphere(dir.path());
    let out = run(&["solve", &p, "--modulus", "100GPa", "--pressure", "50MPa", "--stress", "1um"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("--stress needs the Poisson's ratio of the body: --nu with --modulus")
    );
    let bodies = |body: &str| {
        json(&run(&[
            "solve",
            &p,
            "--e1",
            "200GPa",
            "--nu1",
            "0.3",
            "--e2",
            "70GPa",
            "--nu2",
            "0.2",
            "--pressure",
            "50MPa",
            "--stress",
            "1um",
            "--stress-body",
            body,
            "--json",
        ]))
    };
    assert_eq!(bodies("1")["stress"]["poisson_ratio"].as_f64(), Some(0.3));
    let two = bodies("2");
    assert_eq!(two["stress"]["poisson_ratio"].as_f64(), Some(0.2));
    assert_eq!(two["stress"]["body"].as_u64(), Some(2));
    for bad in [["--stress", "0um"], ["--stress", "-1um"]] {
        let mut args = vec!["solve", &p, "--modulus", "100GPa", "--nu", "0.3", "--pressure", "50MPa"];
        args.extend_from_slice(&bad);
        let out = run(&args);
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("not below the surface"), "{bad:?}");
    }
    let out = run(&["solve", &p, "--modulus", "100GPa", "--nu", "0.7", "--pressure", "50MPa", "--stress", "1um"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("(-1, 0.5]"));
}

#[test]
fn the_memory_guard_counts_the_stresses() {
    // A limit between the guard's estimates of the solve alone and of the
    // solve with its stresses.
    use asperity::elastic::{Boundary, Grid};
    let grid = Grid { nx: 128, ny: 128, dx: 0.5e-6, dy: 0.5e-6 };
    use asperity::memory::{Extras, contact_bytes};
    let plain = contact_bytes(grid, Boundary::NonPeriodic, Extras::default());
    let with = contact_bytes(grid, Boundary::NonPeriodic, Extras { stresses: true, ..Extras::default() });
    let limit = ((plain + with) / 2).to_string();
    let dir = tempfile::tempdir().unwrap();
    let p = sphere(dir.path());
    let solve = |extra: &[&str]| {
        let mut args = vec!["solve", &p, "--modulus", "100GPa", "--pressure", "50MPa"];
        args.extend_from_slice(extra);
        crate::common::asperity().args(&args).env("ASPERITY_MEMORY_LIMIT", &limit).output().unwrap()
    };
    ok(&solve(&[]));
    let refused = solve(&["--nu", "0.3", "--stress", "1um"]);
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(1), "{err}");
    assert!(err.contains("with its stresses needs about") && err.contains("--force"), "{err}");
}
