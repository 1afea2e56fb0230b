//! Nearly fully plastic contact (p_max <= 1e-4 E*: almost every contact
//! node capped, a handful free), where a Newton step of the load shift that
//! kept its slope once stopped with the load off by up to 9 %: the cases
//! that then stalled at the iteration limit or ended with the load not met
//! converge, with complementarity residuals of round-off.

use crate::common::{asperity, data_dir, ok, run};

use serde_json::Value;

fn solve(args: &[&str]) -> Value {
    let mut all = vec!["solve"];
    all.extend_from_slice(args);
    all.extend_from_slice(&[
        "--modulus",
        "1GPa",
        "--height-unit",
        "m",
        "--level",
        "none",
        "--max-iter",
        "3000",
        "--json",
    ]);
    let out = run(&all);
    let doc: Value = serde_json::from_str(&ok(&out)).expect("one JSON document");
    doc["cases"][0].clone()
}

fn assert_converged(case: &Value, what: &str) {
    assert_eq!(case["termination"], "converged", "{what}: {case}");
    assert!(case["residual"].as_f64().unwrap() < 1e-10, "{what}: {case}");
    assert!(case["load_error"].as_f64().unwrap().abs() < 1e-12, "{what}: {case}");
}

#[test]
fn the_nearly_plastic_scan_converges_to_its_certified_plastic_set() {
    let path = data_dir().join("hard-cases").join("nearly-plastic-free-512.tiff");
    let case = solve(&[path.to_str().unwrap(), "--pmax", "100kPa", "--pressure", "1kPa", "--pixel-size", "195.3125nm"]);
    assert_converged(&case, "nearly-plastic-free-512");
    assert_eq!(case["plastic_nodes"], 2619, "{case}");
    assert!(case["iterations"].as_u64().unwrap() < 50, "{case}");
}

#[test]
fn generated_nearly_plastic_surfaces_converge_periodic() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("256", "390.625nm", "4", "0.5", "100kPa", "1kPa"),
        ("512", "195.3125nm", "1", "0.8", "100kPa", "300Pa"),
        ("512", "195.3125nm", "2", "0.5", "10kPa", "5kPa"),
    ];
    for (grid, pixel, seed, hurst, pmax, pressure) in cases {
        let path = dir.path().join(format!("s{seed}.tiff"));
        let p = path.to_str().unwrap();
        let out = asperity()
            .args(["generate", "-o", p, "--grid", grid, "--pixel-size", pixel, "--seed", seed, "--hurst", hurst])
            .output()
            .unwrap();
        ok(&out);
        let case = solve(&[p, "--pmax", pmax, "--pressure", pressure, "--periodic"]);
        assert_converged(&case, &format!("seed {seed}"));
        assert!(case["iterations"].as_u64().unwrap() < 50, "seed {seed}: {case}");
    }
}
