//! The `asperity solve` command-line contract: flags, JSON fields, exit codes
//! and one-line errors for bad input.

use std::path::{Path, PathBuf};
use std::process::Output;

use asperity::elastic::{Boundary, Grid};
use asperity::io::write_float_tiff;
use asperity::solver::{InitialPressure, Solver, SolverOptions};
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};
use ndarray::Array2;
use serde_json::Value;

const PIXEL: f64 = 0.5e-6;

fn asperity(args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_asperity"))
        .args(args)
        .output()
        .expect("run asperity")
}

/// A 48 x 40 rough surface with rms slope 0.1, heights rounded to f32.
fn rough() -> Array2<f64> {
    let z = self_affine(&SelfAffine {
        nx: 48,
        ny: 40,
        hurst: 0.8,
        rolloff_waves: 2.0,
        cutoff_waves: 12.0,
        seed: 9,
    });
    with_rms_slope(z, PIXEL, PIXEL, 0.1).mapv(|v| v as f32 as f64)
}

fn write_tiff(dir: &Path, name: &str, z: &Array2<f64>) -> PathBuf {
    let path = dir.join(name);
    write_float_tiff(std::fs::File::create(&path).unwrap(), z).unwrap();
    path
}

fn write_text(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn ascii_of(z: &Array2<f64>) -> String {
    let mut s = String::from("# heights in m\n");
    for row in z.rows() {
        let line: Vec<String> = row.iter().map(|v| format!("{v}")).collect();
        s.push_str(&line.join(" "));
        s.push('\n');
    }
    s
}

fn json(out: &Output) -> Value {
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON document")
}

fn solve_json(path: &Path, extra: &[&str]) -> Value {
    let p = path.to_str().unwrap();
    let mut args = vec!["solve", p, "--pixel-size", "0.5um", "--modulus", "100GPa", "--json"];
    args.extend_from_slice(extra);
    json(&asperity(&args))
}

#[test]
fn json_document_has_every_contract_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let v = solve_json(&path, &["--pmax", "3GPa", "--pressure", "100MPa"]);
    for key in [
        "surface",
        "nx",
        "ny",
        "pixel_size_m",
        "periodic",
        "modulus_pa",
        "pmax_pa",
        "cases",
    ] {
        assert!(v.get(key).is_some(), "missing top-level {key}");
    }
    assert_eq!(v["nx"], 48);
    assert_eq!(v["ny"], 40);
    assert_eq!(v["pixel_size_m"][0].as_f64(), Some(0.5e-6));
    assert_eq!(v["pixel_size_m"][1].as_f64(), Some(0.5e-6));
    assert_eq!(v["periodic"], false);
    assert_eq!(v["modulus_pa"].as_f64(), Some(100e9));
    assert_eq!(v["pmax_pa"].as_f64(), Some(3e9));
    let case = &v["cases"][0];
    for key in [
        "mean_pressure_pa",
        "area_fraction",
        "plastic_fraction",
        "contact_nodes",
        "plastic_nodes",
        "approach_m",
        "mean_gap_m",
        "max_pressure_pa",
        "iterations",
        "converged",
        "error",
        "seconds",
    ] {
        assert!(case.get(key).is_some(), "missing case field {key}");
    }
    assert_eq!(case["converged"], true);
    let nodes = (48 * 40) as f64;
    assert_eq!(
        case["area_fraction"].as_f64().unwrap(),
        case["contact_nodes"].as_f64().unwrap() / nodes
    );
    assert!(case["max_pressure_pa"].as_f64().unwrap() <= 3e9);
}

#[test]
fn elastic_solve_reports_null_pmax_and_zero_plastic_fraction() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let v = solve_json(&path, &["--pressure", "50MPa", "--periodic"]);
    assert!(v["pmax_pa"].is_null());
    assert_eq!(v["periodic"], true);
    assert_eq!(v["cases"][0]["plastic_fraction"].as_f64(), Some(0.0));
    assert_eq!(v["cases"][0]["plastic_nodes"], 0);
}

#[test]
fn cases_are_reported_in_the_order_given_and_match_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let z = rough();
    let path = write_tiff(dir.path(), "s.tiff", &z);
    let v = solve_json(
        &path,
        &[
            "--pmax",
            "2GPa",
            "--pressure",
            "100MPa",
            "--pressure",
            "10MPa",
            "--pressure",
            "1GPa",
        ],
    );
    let cases = v["cases"].as_array().unwrap();
    let order: Vec<f64> = cases.iter().map(|c| c["mean_pressure_pa"].as_f64().unwrap()).collect();
    assert_eq!(order, vec![100e6, 10e6, 1e9]);
    let grid = Grid {
        nx: 48,
        ny: 40,
        dx: PIXEL,
        dy: PIXEL,
    };
    let mut solver = Solver::new(z.view(), grid, 100e9, Boundary::NonPeriodic).unwrap();
    for c in cases {
        let s = solver
            .solve(
                c["mean_pressure_pa"].as_f64().unwrap(),
                Some(2e9),
                &SolverOptions::default(),
                InitialPressure::Uniform,
            )
            .unwrap();
        assert_eq!(c["contact_nodes"].as_u64().unwrap() as usize, s.contact_nodes);
        assert_eq!(c["plastic_nodes"].as_u64().unwrap() as usize, s.plastic_nodes);
    }
}

#[test]
fn ascii_matrix_and_float_tiff_of_the_same_heights_agree() {
    let dir = tempfile::tempdir().unwrap();
    let z = rough();
    let tiff = write_tiff(dir.path(), "s.tiff", &z);
    let text = write_text(dir.path(), "s.txt", &ascii_of(&z));
    let a = solve_json(&tiff, &["--pressure", "30MPa"]);
    let b = solve_json(&text, &["--pressure", "30MPa"]);
    assert_eq!(a["cases"][0]["contact_nodes"], b["cases"][0]["contact_nodes"]);
    assert_eq!(a["cases"][0]["approach_m"], b["cases"][0]["approach_m"]);
    assert_eq!(b["format"], "ascii-matrix");
}

#[test]
fn table_output_is_readable() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let p = path.to_str().unwrap();
    let out = asperity(&solve_args(p, &["--pressure", "10MPa"]));
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("area fraction") && text.contains("plastic fraction") && text.contains("10.000 MPa"),
        "{text}"
    );
}

#[test]
fn nonconverged_case_is_reported_and_exits_with_code_3() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let p = path.to_str().unwrap();
    let out = asperity(&solve_args(p, &["--pressure", "10MPa", "--max-iter", "1", "--json"]));
    assert_eq!(out.status.code(), Some(3));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["cases"][0]["converged"], false);
    assert_eq!(v["cases"][0]["iterations"], 1);
    assert!(String::from_utf8_lossy(&out.stderr).contains("did not converge"));
}

#[test]
fn help_documents_exit_code_3() {
    let out = asperity(&["--help"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("3 a case did not"));
}

/// Runs `solve` and expects exit code 1 with one line on stderr containing
/// every `needle`.
fn expect_error(args: &[&str], needles: &[&str]) {
    let out = asperity(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "args {args:?}: stderr {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line expected: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "'{n}' not in: {stderr}");
    }
}

fn solve_args<'a>(path: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["solve", path, "--pixel-size", "1um", "--modulus", "100GPa"];
    args.extend_from_slice(extra);
    if !extra.contains(&"--pressure") {
        args.extend_from_slice(&["--pressure", "10MPa"]);
    }
    args
}

#[test]
fn unreadable_inputs_give_one_line_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.tiff");
    let m = missing.to_str().unwrap();
    expect_error(&solve_args(m, &[]), &["nope.tiff", "No such file"]);
    let empty = write_text(dir.path(), "empty.txt", "");
    expect_error(&solve_args(empty.to_str().unwrap(), &[]), &["empty.txt", "empty"]);
    let d = dir.path().to_str().unwrap();
    expect_error(&solve_args(d, &[]), &[d]);
    let binary = dir.path().join("noise.bin");
    std::fs::write(&binary, [0u8, 159, 146, 150, 255, 1, 2]).unwrap();
    expect_error(
        &solve_args(binary.to_str().unwrap(), &[]),
        &["noise.bin", "unsupported format"],
    );
}

#[test]
fn malformed_ascii_names_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let ragged = write_text(dir.path(), "ragged.txt", "0 1e-7 0\n0 0 0\n0 0\n");
    expect_error(
        &solve_args(ragged.to_str().unwrap(), &[]),
        &["ragged.txt", "line 3", "ragged"],
    );
    let token = write_text(dir.path(), "token.txt", "# c\n0 1e-7\n0 x1\n");
    expect_error(
        &solve_args(token.to_str().unwrap(), &[]),
        &["token.txt", "line 3", "'x1'"],
    );
    let nan = write_text(dir.path(), "nan.txt", "0 1e-7\nNaN 0\n");
    expect_error(
        &solve_args(nan.to_str().unwrap(), &[]),
        &["nan.txt", "line 2", "not finite"],
    );
    let inf = write_text(dir.path(), "inf.txt", "0 1e-7\n0 inf\n");
    expect_error(&solve_args(inf.to_str().unwrap(), &[]), &["inf.txt", "not finite"]);
    let line = write_text(dir.path(), "line.txt", "0 1e-7 0 0\n");
    expect_error(
        &solve_args(line.to_str().unwrap(), &[]),
        &["line.txt", "at least 2 x 2"],
    );
}

#[test]
fn nan_in_tiff_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut z = rough();
    z[[3, 4]] = f64::NAN;
    let path = write_tiff(dir.path(), "hole.tiff", &z);
    expect_error(
        &solve_args(path.to_str().unwrap(), &[]),
        &["hole.tiff", "row 3, column 4", "not finite"],
    );
}

#[test]
fn non_positive_parameters_are_refused_before_solving() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let p = path.to_str().unwrap();
    let base = |px: &'static str, e: &'static str| vec!["solve", p, "--pixel-size", px, "--modulus", e];
    let mut a = base("0", "100GPa");
    a.extend(["--pressure", "1MPa"]);
    expect_error(&a, &["--pixel-size must be positive"]);
    let mut a = base("-1um", "100GPa");
    a.extend(["--pressure", "1MPa"]);
    expect_error(&a, &["--pixel-size must be positive"]);
    let mut a = base("1um", "0GPa");
    a.extend(["--pressure", "1MPa"]);
    expect_error(&a, &["--modulus must be positive"]);
    let mut a = base("1um", "100GPa");
    a.extend(["--pressure", "1MPa", "--pmax", "-3GPa"]);
    expect_error(&a, &["--pmax must be positive"]);
    let mut a = base("1um", "100GPa");
    a.extend(["--pressure", "0MPa"]);
    expect_error(&a, &["--pressure must be positive"]);
    let mut a = base("1um", "100GPa");
    a.extend(["--pressure", "1MPa", "--pressure", "4GPa", "--pmax", "3GPa"]);
    expect_error(&a, &["exceeds --pmax", "full contact"]);
}

#[test]
fn unknown_units_are_usage_errors() {
    let out = asperity(&[
        "solve",
        "x.tiff",
        "--pixel-size",
        "1um",
        "--modulus",
        "100GPa",
        "--pressure",
        "10psi",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("unknown pressure unit 'psi'"), "{stderr}");
}

#[test]
fn integer_tiff_without_height_scale_is_refused() {
    use tiff::encoder::{TiffEncoder, colortype};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("int.tiff");
    let mut f = std::fs::File::create(&path).unwrap();
    TiffEncoder::new(&mut f)
        .unwrap()
        .write_image::<colortype::Gray16>(4, 4, &[7u16; 16])
        .unwrap();
    drop(f);
    expect_error(
        &solve_args(path.to_str().unwrap(), &[]),
        &["int.tiff", "16-bit unsigned", "height scale"],
    );
}
