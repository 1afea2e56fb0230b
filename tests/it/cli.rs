//! The command-line contract of `asperity solve` and `asperity stats`: flags,
//! JSON fields, exit codes and one-line errors for bad input.

use crate::common::{ok, run};

use std::path::{Path, PathBuf};
use std::process::Output;

use asperity::elastic::{Boundary, Grid};
use asperity::io::{write_float_tiff, write_gsf};
use asperity::solver::{InitialPressure, Solver, SolverOptions};
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};
use ndarray::Array2;
use serde_json::Value;

const PIXEL: f64 = 0.5e-6;

/// A 48 x 40 rough surface with rms slope 0.1, heights rounded to f32.
fn rough() -> Array2<f64> {
    let z = self_affine(&SelfAffine { nx: 48, ny: 40, hurst: 0.8, rolloff_waves: 2.0, cutoff_waves: 12.0, seed: 9 });
    with_rms_slope(z, PIXEL, PIXEL, 0.1).mapv(|v| v as f32 as f64)
}

/// A float TIFF without a stated scale.
fn write_tiff(dir: &Path, name: &str, z: &Array2<f64>) -> PathBuf {
    let path = dir.join(name);
    write_float_tiff(std::fs::File::create(&path).unwrap(), z, None).unwrap();
    path
}

fn write_text(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn ascii_of(z: &Array2<f64>) -> String {
    let mut s = String::from("# Value units: m\n");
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

/// `solve PATH --pixel-size 0.5um --height-unit m --modulus 100GPa --json EXTRA...`
fn solve_json(path: &Path, extra: &[&str]) -> Value {
    let p = path.to_str().unwrap();
    let mut args = vec!["solve", p, "--pixel-size", "0.5um", "--height-unit", "m", "--modulus", "100GPa", "--json"];
    args.extend_from_slice(extra);
    json(&run(&args))
}

/// `solve PATH --pixel-size 1um --modulus 100GPa EXTRA... [--pressure 10MPa]`
fn solve_args<'a>(path: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["solve", path, "--pixel-size", "1um", "--modulus", "100GPa"];
    args.extend_from_slice(extra);
    if !extra.contains(&"--pressure") {
        args.extend_from_slice(&["--pressure", "10MPa"]);
    }
    args
}

/// Runs asperity and expects exit code 1 (files and data) with exactly one
/// error line, the last line of stderr, containing every `needle`.
fn expect_error(args: &[&str], needles: &[&str]) {
    expect_exit(args, 1, needles);
}

/// As [`expect_error`], for a wrong flag value: exit code 2.
fn expect_usage_error(args: &[&str], needles: &[&str]) {
    expect_exit(args, 2, needles);
}

fn expect_exit(args: &[&str], code: i32, needles: &[&str]) {
    let out = run(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "args {args:?}: stderr {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("asperity: error:")).collect();
    assert_eq!(errors.len(), 1, "one error line expected: {stderr}");
    assert_eq!(stderr.trim_end().lines().last(), Some(errors[0]), "the error comes last: {stderr}");
    for n in needles {
        assert!(errors[0].contains(n), "'{n}' not in: {stderr}");
    }
}

#[test]
fn json_document_has_every_contract_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let v = solve_json(&path, &["--pmax", "3GPa", "--pressure", "100MPa"]);
    for key in ["surface", "nx", "ny", "pixel_size_m", "periodic", "modulus_pa", "pmax_pa", "cases"] {
        assert!(v.get(key).is_some(), "missing top-level {key}");
    }
    for key in ["second", "levelling", "holes", "undefined_points", "format"] {
        assert!(v.get(key).is_some(), "missing input field {key}");
    }
    assert_eq!(v["nx"], 48);
    assert_eq!(v["ny"], 40);
    assert_eq!(v["pixel_size_m"][0].as_f64(), Some(0.5e-6));
    assert_eq!(v["pixel_size_m"][1].as_f64(), Some(0.5e-6));
    assert_eq!(v["periodic"], false);
    assert_eq!(v["modulus_pa"].as_f64(), Some(100e9));
    assert_eq!(v["pmax_pa"].as_f64(), Some(3e9));
    assert!(v["second"].is_null());
    assert_eq!(v["levelling"], "plane");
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
    assert_eq!(case["area_fraction"].as_f64().unwrap(), case["contact_nodes"].as_f64().unwrap() / nodes);
    assert!(case["max_pressure_pa"].as_f64().unwrap() <= 3e9);
    // The context of the numbers: the version, the surface solved, kappa.
    assert_eq!(v["version"], env!("CARGO_PKG_VERSION"));
    let af = case["area_fraction"].as_f64().unwrap();
    let (lx, ly) = (48.0 * 0.5e-6, 40.0 * 0.5e-6);
    assert!((case["contact_area_m2"].as_f64().unwrap() / (af * lx * ly) - 1.0).abs() < 1e-12);
    // The levelled surface is the generated one less its plane: Sdq about its 0.1.
    let sdq = case["sdq"].as_f64().unwrap();
    assert!((sdq - 0.1).abs() < 0.01, "sdq {sdq}");
    assert!(case["sq_m"].as_f64().unwrap() > 0.0);
    let reduced = case["reduced_pressure"].as_f64().unwrap();
    assert!((reduced / (100e6 / (100e9 * sdq)) - 1.0).abs() < 1e-12);
    assert!((case["kappa"].as_f64().unwrap() / (af / reduced) - 1.0).abs() < 1e-12);
    assert_eq!(case["contact_on_filled_nodes"], 0);
}

#[test]
fn solve_csv_has_a_header_and_one_row_per_load_with_the_json_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let p = path.to_str().unwrap();
    let loads = ["--pressure", "100MPa", "--pressure", "10MPa", "--pmax", "3GPa", "--height-unit", "m"];
    let csv = ok(&run(&[solve_args(p, &loads), vec!["--csv"]].concat()));
    let json: Value = serde_json::from_str(&ok(&run(&[solve_args(p, &loads), vec!["--json"]].concat()))).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3, "{csv}");
    let header: Vec<&str> = lines[0].split(',').collect();
    for name in ["version", "surface", "mean_pressure_pa", "area_fraction", "plastic_fraction", "kappa", "sdq"] {
        assert!(header.contains(&name), "{name} in {}", lines[0]);
    }
    let column = |row: usize, name: &str| -> f64 {
        let k = header.iter().position(|h| *h == name).unwrap();
        lines[row + 1].split(',').nth(k).unwrap().parse().unwrap()
    };
    // In the order solved (each row as soon as its case is), the same
    // numbers as the JSON's, which lists the cases in the order given.
    assert_eq!(column(0, "mean_pressure_pa"), 10e6);
    assert_eq!(column(1, "mean_pressure_pa"), 100e6);
    for (row, case) in json["cases"].as_array().unwrap().iter().rev().enumerate() {
        assert_eq!(column(row, "mean_pressure_pa"), case["mean_pressure_pa"].as_f64().unwrap());
        assert_eq!(column(row, "area_fraction"), case["area_fraction"].as_f64().unwrap());
        assert_eq!(column(row, "kappa"), case["kappa"].as_f64().unwrap());
    }
}

#[test]
fn bare_numbers_that_are_implausible_as_si_are_refused_with_both_readings() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let p = path.to_str().unwrap();
    let cases: [(&[&str], &str); 4] = [
        (
            &["--modulus", "100"],
            "'--modulus <PA>': 100 Pa is not a plausible contact modulus; write 100GPa, or 100Pa if you mean it",
        ),
        (&["--pressure", "10"], "10 Pa is not a plausible mean pressure; write 10MPa, or 10Pa if you mean it"),
        (&["--pixel-size", "39"], "39 m is not a plausible pixel size; write 39um, or 39m if you mean it"),
        (&["--pmax", "3"], "3 Pa is not a plausible yield pressure; write 3GPa"),
    ];
    for (flags, message) in cases {
        let mut args = vec!["solve", p, "--height-unit", "m"];
        for f in ["--modulus", "--pressure", "--pixel-size"] {
            if !flags.contains(&f) {
                args.extend([
                    f,
                    if f == "--modulus" {
                        "100GPa"
                    } else if f == "--pressure" {
                        "10MPa"
                    } else {
                        "1um"
                    },
                ]);
            }
        }
        args.extend_from_slice(flags);
        let out = run(&args);
        assert_eq!(out.status.code(), Some(2), "{flags:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(message), "{err}");
    }
    // Written with a unit, the same numbers are taken as written.
    let v = solve_json(&path, &["--pressure", "10000000Pa"]);
    assert_eq!(v["cases"][0]["mean_pressure_pa"].as_f64(), Some(1e7));
}

#[test]
fn heights_without_a_stated_unit_are_an_error_for_solve_and_a_warning_for_stats() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_text(dir.path(), "m.txt", "1 2 3\n4 5 6\n7 8 10\n");
    let p = path.to_str().unwrap();
    let out = run(&["solve", p, "--pixel-size", "1um", "--modulus", "100GPa", "--pressure", "10MPa"]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("m.txt: the file does not state the unit of its heights") && err.contains("--height-unit"),
        "{err}"
    );
    let out = run(&["stats", p, "--pixel-size", "1um"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("heights taken as metres"));
    // Given, the unit is used.
    ok(&run(&["solve", p, "--pixel-size", "1um", "--height-unit", "nm", "--modulus", "100GPa", "--pressure", "10MPa"]));
}

#[test]
fn wrong_flag_values_exit_with_2_and_blame_the_flag_given() {
    let dir = tempfile::tempdir().unwrap();
    let out = run(&["generate", "-o", dir.path().join("g.tiff").to_str().unwrap(), "--grid", "3"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--grid 3x3 is too small") && err.contains("--cutoff (default 4 pixels)"), "{err}");
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let p = path.to_str().unwrap();
    for flags in [
        &["--pressure=-10MPa"][..],
        &["--tol", "0.5"],
        &["--pixel-size=0um"],
        &["--pressure", "10GPa", "--pmax", "3GPa"],
    ] {
        let out = run(&[solve_args(p, &["--height-unit", "m"]), flags.to_vec()].concat());
        assert_eq!(out.status.code(), Some(2), "{flags:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
}

#[test]
fn elastic_solve_reports_null_pmax_and_zero_plastic_fraction() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let v = solve_json(&path, &["--pressure", "50MPa", "--periodic"]);
    assert!(v["pmax_pa"].is_null());
    assert_eq!(v["periodic"], true);
    assert_eq!(v["levelling"], "mean");
    assert_eq!(v["cases"][0]["plastic_fraction"].as_f64(), Some(0.0));
    assert_eq!(v["cases"][0]["plastic_nodes"], 0);
}

#[test]
fn cases_are_reported_in_the_order_given_and_match_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let z = rough();
    let path = write_tiff(dir.path(), "s.tiff", &z);
    let loads = ["--pressure", "100MPa", "--pressure", "10MPa", "--pressure", "1GPa"];
    let mut extra = vec!["--level", "none", "--pmax", "2GPa"];
    extra.extend(loads);
    let v = solve_json(&path, &extra);
    let cases = v["cases"].as_array().unwrap();
    let order: Vec<f64> = cases.iter().map(|c| c["mean_pressure_pa"].as_f64().unwrap()).collect();
    assert_eq!(order, vec![100e6, 10e6, 1e9]);
    let grid = Grid { nx: 48, ny: 40, dx: PIXEL, dy: PIXEL };
    let mut solver = Solver::new(z.view(), grid, 100e9, Boundary::NonPeriodic).unwrap();
    for c in cases {
        let p = c["mean_pressure_pa"].as_f64().unwrap();
        let s = solver.solve(p, Some(2e9), &SolverOptions::default(), InitialPressure::Uniform).unwrap();
        assert_eq!(c["contact_nodes"].as_u64().unwrap() as usize, s.contact_nodes);
        assert_eq!(c["plastic_nodes"].as_u64().unwrap() as usize, s.plastic_nodes);
    }
}

#[test]
fn plane_levelling_removes_an_added_tilt() {
    let dir = tempfile::tempdir().unwrap();
    let z = rough();
    let tilted = Array2::from_shape_fn(z.dim(), |(i, j)| z[[i, j]] + 0.05 * PIXEL * (3.0 * j as f64 - 2.0 * i as f64));
    let a = write_tiff(dir.path(), "a.tiff", &z);
    let b = write_tiff(dir.path(), "b.tiff", &tilted);
    let va = solve_json(&a, &["--pressure", "30MPa"]);
    let vb = solve_json(&b, &["--pressure", "30MPa"]);
    let na = va["cases"][0]["contact_nodes"].as_i64().unwrap();
    let nb = vb["cases"][0]["contact_nodes"].as_i64().unwrap();
    // f32 rounding of the tilted heights may move a node or two.
    assert!((na - nb).abs() <= 2, "{na} vs {nb}");
    let raw = solve_json(&b, &["--pressure", "30MPa", "--level", "none"]);
    assert_ne!(raw["cases"][0]["contact_nodes"], vb["cases"][0]["contact_nodes"]);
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
fn composite_of_two_surfaces_sums_heights_and_records_the_second() {
    let dir = tempfile::tempdir().unwrap();
    let z = rough();
    let half = z.mapv(|v| (v * 0.5) as f32 as f64);
    let a = write_tiff(dir.path(), "a.tiff", &half);
    let b = write_tiff(dir.path(), "b.tiff", &half);
    let whole = write_tiff(dir.path(), "whole.tiff", &half.mapv(|v| v * 2.0));
    let c = solve_json(&a, &["--second", b.to_str().unwrap(), "--pressure", "30MPa"]);
    let w = solve_json(&whole, &["--pressure", "30MPa"]);
    assert_eq!(c["second"], b.to_str().unwrap());
    assert_eq!(c["cases"][0]["contact_nodes"], w["cases"][0]["contact_nodes"]);
    // Grids must match.
    let small = write_tiff(dir.path(), "small.tiff", &Array2::zeros((10, 10)));
    let a_str = a.to_str().unwrap();
    let mut args = solve_args(a_str, &["--second", small.to_str().unwrap(), "--height-unit", "m"]);
    args[3] = "0.5um";
    expect_error(&args, &["do not share a grid", "48 x 40 points against 10 x 10"]);
}

#[test]
fn materials_and_yield_strength_give_modulus_and_pmax() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let p = path.to_str().unwrap();
    let args = [
        "solve",
        p,
        "--pixel-size",
        "0.5um",
        "--height-unit",
        "m",
        "--e1",
        "210GPa",
        "--nu1",
        "0.3",
        "--e2",
        "70GPa",
        "--nu2",
        "0.33",
        "--yield-strength",
        "1GPa",
        "--pressure",
        "100MPa",
        "--json",
    ];
    let v = json(&run(&args));
    let expect = 1.0 / ((1.0 - 0.09) / 210e9 + (1.0 - 0.33f64 * 0.33) / 70e9);
    assert!((v["modulus_pa"].as_f64().unwrap() / expect - 1.0).abs() < 1e-15);
    assert_eq!(v["pmax_pa"].as_f64(), Some(3e9));
    assert_eq!(v["yield_strength_pa"].as_f64(), Some(1e9));
    assert_eq!(v["materials"]["e1_pa"].as_f64(), Some(210e9));
    // --modulus and --e1 together are a usage error.
    let out = run(&["solve", p, "--pixel-size", "1um", "--modulus", "1GPa", "--e1", "1GPa", "--pressure", "1MPa"]);
    assert_eq!(out.status.code(), Some(2));
    // A Poisson's ratio out of range.
    let mut bad = args.to_vec();
    bad[9] = "0.7";
    expect_usage_error(&bad, &["nu1 must lie in [-1, 0.5]"]);
}

#[test]
fn file_scale_is_used_and_a_contradicting_override_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scaled.gsf");
    write_gsf(std::fs::File::create(&path).unwrap(), &rough(), 0.5e-6, 0.5e-6).unwrap();
    let p = path.to_str().unwrap();
    let v = json(&run(&["solve", p, "--modulus", "100GPa", "--pressure", "10MPa", "--json"]));
    assert_eq!(v["format"], "gsf");
    assert_eq!(v["pixel_size_source"], "file");
    assert!((v["pixel_size_m"][0].as_f64().unwrap() / 0.5e-6 - 1.0).abs() < 1e-12);
    let out = run(&["solve", p, "--pixel-size", "1um", "--modulus", "100GPa", "--pressure", "10MPa", "--json"]);
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("the file states a pixel size of 500.000 nm x 500.000 nm; using 1.000 um"), "{stderr}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["pixel_size_source"], "user");
    assert_eq!(v["pixel_size_m"][0].as_f64(), Some(1e-6));
}

#[test]
fn size_and_height_unit_flags_scale_the_surface() {
    let dir = tempfile::tempdir().unwrap();
    let z_nm = rough().mapv(|v| v * 1e9);
    let path = write_text(dir.path(), "nm.txt", &ascii_of(&z_nm));
    let p = path.to_str().unwrap();
    let out = run(&["stats", p, "--size", "24umx20um", "--height-unit", "nm", "--json"]);
    let v = json(&out);
    assert_eq!(v["pixel_size_m"][0].as_f64(), Some(0.5e-6));
    assert_eq!(v["height_scale_source"], "user");
    let sq = v["sq_m"].as_f64().unwrap();
    let reference = json(&run(&[
        "stats",
        write_tiff(dir.path(), "m.tiff", &rough()).to_str().unwrap(),
        "--pixel-size",
        "0.5um",
        "--json",
    ]));
    assert!((sq / reference["sq_m"].as_f64().unwrap() - 1.0).abs() < 1e-6);
}

#[test]
fn stats_json_has_every_contract_field_and_writes_a_psd() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let psd = dir.path().join("psd.csv");
    let p = path.to_str().unwrap();
    let v = json(&run(&["stats", p, "--pixel-size", "0.5um", "--json", "--psd", psd.to_str().unwrap()]));
    for key in [
        "surface",
        "format",
        "nx",
        "ny",
        "pixel_size_m",
        "size_m",
        "undefined_points",
        "levelling",
        "sa_m",
        "sq_m",
        "sp_m",
        "sv_m",
        "sz_m",
        "ssk",
        "sku",
        "sdq",
        "sdr",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["levelling"], "plane");
    assert_eq!(v["size_m"][0].as_f64(), Some(48.0 * 0.5e-6));
    let csv = std::fs::read_to_string(&psd).unwrap();
    assert!(csv.contains("q_per_m,c2d_m4,modes,c1d_x_m3"), "{csv}");
    assert!(csv.contains("(m^4)") && csv.contains("(m^3)") && csv.contains("(1/m)"));
    let rows = csv.lines().filter(|l| !l.starts_with('#') && !l.starts_with('q')).count();
    assert_eq!(rows, 24);
    // No temporary file is left beside it.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn table_output_is_readable() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let p = path.to_str().unwrap();
    let out = run(&solve_args(p, &["--pressure", "10MPa", "--height-unit", "m"]));
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("area fraction") && text.contains("plastic fraction") && text.contains("10.000 MPa"),
        "{text}"
    );
    let out = run(&["stats", p, "--pixel-size", "1um"]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("Sq") && text.contains("Sdq") && text.contains("levelling plane"), "{text}");
}

#[test]
fn nonconverged_case_is_reported_and_exits_with_code_3() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let p = path.to_str().unwrap();
    let out = run(&solve_args(p, &["--pressure", "10MPa", "--max-iter", "1", "--json", "--height-unit", "m"]));
    assert_eq!(out.status.code(), Some(3));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["cases"][0]["converged"], false);
    assert_eq!(v["cases"][0]["iterations"], 1);
    assert!(String::from_utf8_lossy(&out.stderr).contains("did not converge"));
}

#[test]
fn help_documents_exit_code_3() {
    let out = run(&["--help"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("3 a case did not"));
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
    expect_error(&solve_args(binary.to_str().unwrap(), &[]), &["noise.bin", "unsupported format: binary data"]);
    let vk4 = dir.path().join("scan.vk4");
    std::fs::write(&vk4, b"VK4_\0\0\0\0").unwrap();
    expect_error(
        &solve_args(vk4.to_str().unwrap(), &[]),
        &["scan.vk4", "unsupported format: Keyence VK3/VK4 file: not supported", "export it as GSF or X3P"],
    );
}

#[test]
fn malformed_ascii_names_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let ragged = write_text(dir.path(), "ragged.txt", "0 1e-7 0\n0 0 0\n0 0\n");
    expect_error(&solve_args(ragged.to_str().unwrap(), &[]), &["ragged.txt", "line 3", "ragged"]);
    let token = write_text(dir.path(), "token.txt", "# c\n0 1e-7\n0 x1\n");
    expect_error(&solve_args(token.to_str().unwrap(), &[]), &["token.txt", "line 3", "'x1'"]);
    let nan = write_text(dir.path(), "nan.txt", "0 1e-7 0\nNaN 0 0\n0 0 0\n");
    expect_error(
        &solve_args(nan.to_str().unwrap(), &["--holes", "error", "--height-unit", "m"]),
        &["nan.txt", "1 undefined point (first at row 1, column 0)"],
    );
    let all = write_text(dir.path(), "all.txt", "nan NaN\nbad inf\n");
    expect_error(&solve_args(all.to_str().unwrap(), &[]), &["all.txt", "no point of the surface is defined"]);
    // One row of heights is a profile, whose heights need their unit as a
    // map's do.
    let line = write_text(dir.path(), "line.txt", "0 1e-7 0 0\n");
    expect_error(&solve_args(line.to_str().unwrap(), &[]), &["line.txt", "--height-unit"]);
    let header = write_text(dir.path(), "header.txt", "# Width: 10 um\n# Height: 10 um\n");
    expect_error(&solve_args(header.to_str().unwrap(), &[]), &["header.txt", "no data"]);
}

#[test]
fn holes_are_refused_with_holes_error_and_filled_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let mut z = rough();
    z[[3, 4]] = f64::NAN;
    let path = write_tiff(dir.path(), "hole.tiff", &z);
    let p = path.to_str().unwrap();
    expect_error(
        &solve_args(p, &["--holes", "error", "--height-unit", "m"]),
        &["hole.tiff", "1 undefined point (first at row 3, column 4)"],
    );
    let v = json(&run(&solve_args(p, &["--json", "--height-unit", "m"])));
    assert_eq!(v["undefined_points"], 1);
    assert_eq!(v["holes"], "fill");
    let v = json(&run(&solve_args(p, &["--json", "--holes", "low", "--height-unit", "m"])));
    assert_eq!(v["holes"], "low");
    assert_eq!(v["cases"][0]["converged"], true);
}

#[test]
fn non_positive_parameters_are_refused_before_solving() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let p = path.to_str().unwrap();
    let run = |px: &str, e: &str, more: &[&str], needles: &[&str]| {
        let mut a = vec!["solve", p, "--pixel-size", px, "--height-unit", "m", "--modulus", e];
        a.extend_from_slice(more);
        expect_usage_error(&a, needles);
    };
    run("0", "100GPa", &["--pressure", "1MPa"], &["the pixel size must be positive", "(--pixel-size)"]);
    run("-1um", "100GPa", &["--pressure", "1MPa"], &["the pixel size must be positive", "(--pixel-size)"]);
    run("1um", "0GPa", &["--pressure", "1MPa"], &["--modulus must be positive"]);
    run("1um", "100GPa", &["--pressure", "1MPa", "--pmax", "-3GPa"], &["--pmax must be positive"]);
    run("1um", "100GPa", &["--pressure", "0MPa"], &["--pressure must be positive"]);
    run(
        "1um",
        "100GPa",
        &["--pressure", "1MPa", "--yield-strength", "0"],
        &["--yield-strength must be positive, got 0 Pa"],
    );
    run(
        "1um",
        "100GPa",
        &["--pressure", "1MPa", "--pressure", "4GPa", "--pmax", "3GPa"],
        &["exceeds p_max", "full contact"],
    );
}

#[test]
fn unknown_units_are_usage_errors() {
    let out = run(&["solve", "x.tiff", "--pixel-size", "1um", "--modulus", "100GPa", "--pressure", "10psi"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("unknown pressure unit 'psi'"), "{stderr}");
}

#[test]
fn integer_tiff_needs_a_height_scale() {
    use tiff::encoder::{TiffEncoder, colortype};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("int.tiff");
    let mut f = std::fs::File::create(&path).unwrap();
    let counts: Vec<u16> = (0..64).map(|k| (k * 37 % 101) as u16).collect();
    TiffEncoder::new(&mut f).unwrap().write_image::<colortype::Gray16>(8, 8, &counts).unwrap();
    drop(f);
    let p = path.to_str().unwrap();
    expect_error(&solve_args(p, &[]), &["int.tiff", "integer heights need a height scale"]);
    let v = json(&run(&solve_args(p, &["--height-scale", "1nm", "--json"])));
    assert_eq!(v["height_scale_source"], "user");
}

/// A profile `x (um), height (nm)` of a sine, 2 periods over 200 points.
fn profile_text() -> String {
    let mut s = String::from("x [um],z [nm]\n");
    for i in 0..200 {
        let x = i as f64 * 0.05;
        s.push_str(&format!("{x:.2},{:.6}\n", 10.0 * (2.0 * std::f64::consts::PI * x / 5.0).sin()));
    }
    s
}

#[test]
fn stats_of_a_profile_gives_the_iso_4287_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_text(dir.path(), "profile.csv", &profile_text());
    assert_eq!(json(&run(&["stats", path.to_str().unwrap(), "--json"]))["levelling"], "line");
    // Two whole periods: about their mean the closed forms hold (a line fit would tilt them).
    let v = json(&run(&["stats", path.to_str().unwrap(), "--level", "mean", "--json"]));
    assert_eq!((v["nx"].as_u64(), v["ny"].as_u64()), (Some(200), Some(1)));
    assert_eq!(v["format"], "text-profile");
    let size = v["size_m"].as_array().unwrap();
    assert!((size[0].as_f64().unwrap() / 10e-6 - 1.0).abs() < 1e-9 && size[1] == 0.0, "{size:?}");
    // A sine of amplitude 10 nm: Rq = A / sqrt 2, Rp = Rv = A, Rz = 2 A, Rku = 3/2.
    let rq = v["rq_m"].as_f64().unwrap();
    assert!((rq / (10e-9 / 2f64.sqrt()) - 1.0).abs() < 1e-3, "{rq}");
    for key in ["ra_m", "rp_m", "rv_m", "rz_m", "rsk", "rku", "rdq"] {
        assert!(v[key].is_number(), "{key} missing: {v}");
    }
    assert!((v["rku"].as_f64().unwrap() - 1.5).abs() < 1e-2);
    let table = run(&["stats", path.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(text.contains("Rq") && text.contains("Rdq") && text.contains("200 points"), "{text}");
}

#[test]
fn solve_takes_a_profile_as_a_line_contact() {
    // Units from the column headers: x in um, z in nm.
    let dir = tempfile::tempdir().unwrap();
    let path = write_text(dir.path(), "profile.csv", &profile_text());
    let out = run(&["solve", path.to_str().unwrap(), "--modulus", "100GPa", "--pressure", "10MPa", "--json"]);
    let d: Value = serde_json::from_str(&crate::common::ok(&out)).unwrap();
    assert_eq!((d["nx"].as_u64(), d["ny"].as_u64()), (Some(200), Some(1)));
    assert_eq!(d["pixel_size_m"][0].as_f64(), Some(0.05e-6));
    let c = &d["cases"][0];
    assert_eq!(c["converged"], true);
    assert!((c["load_n_per_m"].as_f64().unwrap() - 10e6 * 200.0 * 0.05e-6).abs() < 1e-9);
}

#[test]
fn render_draws_a_profile_as_a_line_plot() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_text(dir.path(), "profile.csv", &profile_text());
    for name in ["p.png", "p.svg"] {
        let out = dir.path().join(name);
        let o = run(&["render", path.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let bytes = std::fs::read(&out).unwrap();
        if name.ends_with(".png") {
            assert!(bytes.starts_with(b"\x89PNG"));
        } else {
            assert!(String::from_utf8_lossy(&bytes).contains("<svg"));
        }
    }
}

#[test]
fn info_lists_the_channels_and_channel_selects_one() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_text(
        dir.path(),
        "m.txt",
        "# Channel: ZSensor\n# Width: 4 um\n# Height: 2 um\n# Value units: nm\n1 2\n3 4\n",
    );
    let p = path.to_str().unwrap();
    let v = json(&run(&["info", p, "--json"]));
    assert_eq!(v["format"], "ascii-matrix");
    let c = &v["channels"][0];
    assert_eq!(
        (c["name"].as_str(), c["unit"].as_str(), c["nx"].as_u64(), c["ny"].as_u64()),
        (Some("ZSensor"), Some("nm"), Some(2), Some(2))
    );
    assert_eq!(c["default"], true);
    assert_eq!(c["size_m"][0].as_f64(), Some(4e-6));
    let s = json(&run(&["stats", p, "--channel", "ZSensor", "--json"]));
    assert_eq!(s["channel"], "ZSensor");
    assert_eq!(json(&run(&["stats", p, "--channel", "0", "--json"]))["channel"], "ZSensor");
    expect_error(&["stats", p, "--channel", "Phase"], &["m.txt", "no channel 'Phase'", "0 'ZSensor' (nm)"]);
}

#[test]
fn generate_writes_netcdf_that_reads_back_with_its_size_and_heights() {
    let dir = tempfile::tempdir().unwrap();
    let (nc, gsf) = (dir.path().join("s.nc"), dir.path().join("s.gsf"));
    for path in [&nc, &gsf] {
        let o =
            run(&["generate", "-o", path.to_str().unwrap(), "--grid", "32x24", "--pixel-size", "0.5um", "--seed", "4"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let a = json(&run(&["stats", nc.to_str().unwrap(), "--json"]));
    let b = json(&run(&["stats", gsf.to_str().unwrap(), "--json"]));
    assert_eq!(a["format"], "netcdf");
    assert_eq!((a["nx"].as_u64(), a["ny"].as_u64()), (Some(32), Some(24)));
    assert_eq!(a["size_m"], b["size_m"]);
    // GSF stores float32, NetCDF float64.
    let (sa, sb) = (a["sq_m"].as_f64().unwrap(), b["sq_m"].as_f64().unwrap());
    assert!((sa / sb - 1.0).abs() < 1e-6, "{sa} {sb}");
}

#[cfg(unix)]
#[test]
fn a_reader_that_closes_the_pipe_early_ends_the_command_without_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "rough.tiff", &rough());
    let args = solve_args(path.to_str().unwrap(), &["--height-unit", "m", "--json"]);
    let mut child =
        crate::common::asperity().args(&args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    // Closed before the solve can have written a byte: the write fails.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(out.status.success() || out.status.signal() == Some(libc::SIGPIPE), "{:?}: {stderr}", out.status);
}

#[test]
fn approach_replaces_pressure_and_reports_the_load_it_takes() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let maps = dir.path().join("maps");
    let m = maps.to_str().unwrap();
    let v = solve_json(&path, &["--approach", "40nm", "--approach", "20nm", "--pmax", "3GPa", "--maps", m]);
    assert_eq!(v["control"], "approach");
    let cases = v["cases"].as_array().unwrap();
    let approaches: Vec<f64> = cases.iter().map(|c| c["approach_m"].as_f64().unwrap()).collect();
    assert_eq!(approaches, [40e-9, 20e-9], "reported in the order given");
    let w0 = cases[0]["mean_pressure_pa"].as_f64().unwrap();
    let w1 = cases[1]["mean_pressure_pa"].as_f64().unwrap();
    assert!(w0 > w1 && w1 > 0.0, "{w0} {w1}");
    assert!(cases.iter().all(|c| c["converged"] == true && c["load_error"] == 0.0));
    assert!(maps.join("approach-40nm").join("pressure.tiff").is_file());
    // The load found, imposed, gives the approach back.
    let load = format!("{w0}Pa");
    let back = solve_json(&path, &["--pressure", &load, "--pmax", "3GPa"]);
    assert_eq!(back["control"], "load");
    let w = back["cases"][0]["approach_m"].as_f64().unwrap();
    assert!((w / 40e-9 - 1.0).abs() < 1e-6, "approach {w}");
    assert_eq!(back["cases"][0]["contact_nodes"], cases[0]["contact_nodes"]);
}

#[test]
fn wrong_approaches_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let p = path.to_str().unwrap();
    let base = ["solve", p, "--pixel-size", "0.5um", "--height-unit", "m", "--modulus", "100GPa"];
    let cases: [(&[&str], &str); 4] = [
        (&["--approach", "0.1"], "0.1 m is not a plausible approach; write 0.1um"),
        (&["--approach=-2nm"], "--approach must be positive"),
        (&["--approach", "1um", "--pressure", "1MPa"], "cannot be used with"),
        (&[], "--pressure <PA>|--approach <LEN>"),
    ];
    for (flags, message) in cases {
        let mut args = base.to_vec();
        args.extend_from_slice(flags);
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flags:?}: {err}");
        assert!(err.contains(message), "{flags:?}: {err}");
    }
}

#[test]
fn check_resolution_adds_the_half_resolution_fractions_and_null_without() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiff(dir.path(), "s.tiff", &rough());
    let v = solve_json(&path, &["--pressure", "100MPa", "--pmax", "3GPa", "--check-resolution"]);
    let c = &v["cases"][0];
    let (full, half) = (c["area_fraction"].as_f64().unwrap(), c["area_fraction_half"].as_f64().unwrap());
    assert!(half > 0.0, "{c}");
    assert_eq!(c["area_fraction_half_change"].as_f64().unwrap(), half / full - 1.0);
    assert!(c["plastic_fraction_half"].as_f64().is_some());
    let plain = solve_json(&path, &["--pressure", "100MPa", "--pmax", "3GPa"]);
    assert!(plain["cases"][0]["area_fraction_half"].is_null());
    assert_eq!(plain["cases"][0]["area_fraction"], c["area_fraction"], "the check changes nothing else");
    let p = path.to_str().unwrap();
    let table = crate::common::ok(&run(&solve_args(p, &["--height-unit", "m", "--check-resolution"])));
    assert!(table.contains("at half the resolution (every second point, pixel 2.000 um)"), "{table}");
}

#[test]
fn the_memory_guard_counts_the_resolution_check() {
    // A limit halfway between the guard's estimates of the 256^2
    // non-periodic solve and of the same with its quarter-sized check.
    let grid = Grid { nx: 256, ny: 256, dx: 0.4e-6, dy: 0.4e-6 };
    use asperity::memory::{Extras, contact_bytes};
    let plain_bytes = contact_bytes(grid, Boundary::NonPeriodic, Extras::default());
    let checked_bytes = contact_bytes(grid, Boundary::NonPeriodic, Extras { check_resolution: true, stresses: false });
    let limit = ((plain_bytes + checked_bytes) / 2).to_string();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.tiff");
    let p = path.to_str().unwrap();
    crate::common::ok(&run(&["generate", "-o", p, "--grid", "256", "--pixel-size", "0.4um"]));
    let solve = |extra: &[&str]| {
        let mut args = vec!["solve", p, "--modulus", "100GPa", "--pressure", "100MPa"];
        args.extend_from_slice(extra);
        crate::common::asperity().args(&args).env("ASPERITY_MEMORY_LIMIT", &limit).output().unwrap()
    };
    let plain = solve(&[]);
    assert!(plain.status.success(), "{}", String::from_utf8_lossy(&plain.stderr));
    let checked = solve(&["--check-resolution"]);
    let err = String::from_utf8_lossy(&checked.stderr);
    assert_eq!(checked.status.code(), Some(1), "{err}");
    assert!(err.contains("with its resolution check needs about"), "{err}");
}

/// Starts `solve` of a 256^2 rough surface at eight loads with `extra`,
/// its standard output piped, its maps in `maps`.
fn slow_solve(dir: &Path, maps: &Path, extra: &[&str]) -> std::process::Child {
    let s = dir.join("s.tiff");
    ok(&run(&["generate", "-o", s.to_str().unwrap(), "--grid", "256", "--pixel-size", "0.5um", "--seed", "4"]));
    let mut args = vec!["solve", s.to_str().unwrap(), "--modulus", "100GPa", "--pmax", "3GPa", "--quiet"];
    args.extend(["--maps", maps.to_str().unwrap()]);
    for p in ["1GPa", "5MPa", "10MPa", "20MPa", "50MPa", "100MPa", "200MPa", "500MPa"] {
        args.extend(["--pressure", p]);
    }
    args.extend_from_slice(extra);
    crate::common::asperity()
        .args(&args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits until `path` exists (at most two minutes).
fn wait_for(path: &Path) {
    let start = std::time::Instant::now();
    while !path.exists() {
        assert!(start.elapsed().as_secs() < 120, "{} never appeared", path.display());
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

fn interrupt(child: &std::process::Child) {
    let pid = child.id().to_string();
    assert!(std::process::Command::new("kill").args(["-INT", &pid]).status().unwrap().success());
}

#[test]
fn solve_prints_each_case_as_it_is_solved_and_ctrl_c_keeps_the_printed_rows() {
    use std::io::BufRead;
    let dir = tempfile::tempdir().unwrap();
    let maps = dir.path().join("maps");
    let mut child = slow_solve(dir.path(), &maps, &[]);
    // The first row is on standard output while the other loads are solved:
    // the maps of the next load are not written yet.
    let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
    let row = lines.by_ref().map(|l| l.unwrap()).find(|l| l.trim_start().starts_with("5.000 MPa")).unwrap();
    assert!(row.contains("yes"), "{row}");
    assert!(!maps.join("10MPa").exists() || !maps.join("1GPa").exists(), "every case was solved before the first row");
    interrupt(&child);
    let rest: Vec<String> = lines.map(|l| l.unwrap()).collect();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    assert!(rest.iter().any(|l| l.starts_with("(stopped by SIGINT: ")), "{rest:?}");
}

#[test]
fn solve_json_stopped_by_a_signal_is_one_document_of_the_finished_cases() {
    for (signal, code) in [("-INT", 130), ("-TERM", 143)] {
        let dir = tempfile::tempdir().unwrap();
        let maps = dir.path().join("maps");
        let child = slow_solve(dir.path(), &maps, &["--json"]);
        // The second load's maps are written: the first load is finished.
        wait_for(&maps.join("10MPa").join("displacement.tiff"));
        let pid = child.id().to_string();
        assert!(std::process::Command::new("kill").args([signal, &pid]).status().unwrap().success());
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(code), "{}", String::from_utf8_lossy(&o.stderr));
        let v: Value = serde_json::from_slice(&o.stdout).expect("one JSON document");
        assert_eq!(v["stopped_by"], if code == 130 { "SIGINT" } else { "SIGTERM" });
        let cases = v["cases"].as_array().unwrap();
        assert!(!cases.is_empty() && cases.len() < 8, "{}", cases.len());
        assert!(cases.iter().any(|c| c["mean_pressure_pa"] == 5e6), "{v}");
    }
    // Run to its end, the document says it was not stopped.
    let dir = tempfile::tempdir().unwrap();
    let o = slow_solve(dir.path(), &dir.path().join("maps"), &["--json"]).wait_with_output().unwrap();
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["stopped_by"].is_null() && v["cases"].as_array().unwrap().len() == 8);
    assert_eq!(v["cases"][0]["mean_pressure_pa"], 1e9, "in the order given");
}

#[test]
fn the_edge_warning_advises_what_helps_and_a_periodic_solve_of_mismatched_edges_is_warned() {
    let dir = tempfile::tempdir().unwrap();
    let z = self_affine(&SelfAffine::square(64, 0.8, 5));
    let z = with_rms_slope(z, PIXEL, PIXEL, 0.1);
    let periodic = write_tiff(dir.path(), "periodic.tiff", &z);
    let tilt = z.std(0.0) * 0.2;
    let tilted = z.clone() + Array2::from_shape_fn(z.dim(), |(i, j)| tilt * (i + j) as f64);
    let tilted = write_tiff(dir.path(), "tilted.tiff", &tilted);
    let stderr = |path: &Path, extra: &[&str]| {
        let p = path.to_str().unwrap();
        let mut args = solve_args(p, &["--height-unit", "m", "--pressure", "300MPa"]);
        args.extend_from_slice(extra);
        let o = run(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    // Non-periodic, the contact reaches the edge: no advice to go periodic.
    let w = stderr(&tilted, &[]);
    assert!(w.contains("reaches the edge of the scan") && w.contains("a larger scan"), "{w}");
    assert!(!w.contains("or --periodic"), "{w}");
    // Periodic, levelled by the mean: the tilt stands as a step along the
    // boundary, and the solve says so; a surface that is one period does not.
    let w = stderr(&tilted, &["--periodic"]);
    assert!(w.contains("opposite edges do not match") && w.contains("the last column and the first"), "{w}");
    assert!(w.contains("the last row and the first"), "{w}");
    let w = stderr(&periodic, &["--periodic"]);
    assert!(!w.contains("opposite edges"), "{w}");
}
