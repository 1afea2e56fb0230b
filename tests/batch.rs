//! `asperity batch`, `merge` and `generate`: the batch gives what `solve`
//! gives, survives SIGKILL, and shards merge into the unsharded results.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

fn asperity() -> Command {
    Command::new(env!("CARGO_BIN_EXE_asperity"))
}

fn run(args: &[&str]) -> Output {
    asperity().args(args).output().expect("run asperity")
}

fn ok(out: &Output) -> String {
    assert!(out.status.success(), "exit {:?}: {}", out.status.code(), String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// Writes `count` generated surfaces `s0.tiff`... of `n x n` points into `dir`.
fn surfaces(dir: &Path, count: usize, n: usize) {
    for k in 0..count {
        let path = dir.join(format!("s{k}.tiff"));
        let grid = n.to_string();
        let seed = (k + 3).to_string();
        ok(&run(&[
            "generate",
            "-o",
            path.to_str().unwrap(),
            "--grid",
            &grid,
            "--pixel-size",
            "0.5um",
            "--seed",
            &seed,
            "--hurst",
            if k % 2 == 0 { "0.8" } else { "0.5" },
        ]));
    }
}

fn manifest(dir: &Path, loads: &str, extra: &str) -> PathBuf {
    let path = dir.join("batch.toml");
    let text = format!(
        "[material]\nmodulus = \"100GPa\"\npmax = \"2GPa\"\n[loads]\npressures = {loads}\n{extra}[[surface]]\npath = \"s*.tiff\"\n"
    );
    std::fs::write(&path, text).unwrap();
    path
}

fn jsonl(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn batch_rows_equal_solve_case_by_case() {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 3, 48);
    let loads = ["5MPa", "20MPa", "80MPa", "300MPa", "1GPa"];
    let list = format!("[{}]", loads.iter().map(|l| format!("\"{l}\"")).collect::<Vec<_>>().join(", "));
    let m = manifest(dir.path(), &list, "");
    let out = dir.path().join("out");
    ok(&run(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]));
    let rows = jsonl(&out);
    assert_eq!(rows.len(), 15);
    for k in 0..3 {
        let name = format!("s{k}.tiff");
        let path = dir.path().join(&name);
        let mut args = vec!["solve", path.to_str().unwrap(), "--modulus", "100GPa", "--pmax", "2GPa", "--json"];
        for l in &loads {
            args.extend(["--pressure", l]);
        }
        let v: Value = serde_json::from_str(&ok(&run(&args))).unwrap();
        let from_batch: Vec<&Value> = rows.iter().filter(|r| r["surface"] == name.as_str()).collect();
        assert_eq!(from_batch.len(), 5);
        for (case, row) in v["cases"].as_array().unwrap().iter().zip(from_batch) {
            assert_eq!(case["mean_pressure_pa"], row["mean_pressure_pa"]);
            for key in ["area_fraction", "plastic_fraction", "contact_nodes", "plastic_nodes", "iterations"] {
                assert_eq!(case[key], row[key], "{name} {key} at {}", row["mean_pressure_pa"]);
            }
        }
    }
    // Curves: one file per surface, one line per load.
    let curve = std::fs::read_to_string(out.join("curves/s1.tiff.csv")).unwrap();
    assert_eq!(curve.lines().count(), 2 + 5);
    // A second run finds everything done.
    let again = ok(&run(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]));
    assert!(again.contains("0 solved, 15 already done"), "{again}");
}

#[test]
fn a_batch_killed_with_sigkill_resumes_without_losing_or_repeating_a_row() {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 4, 160);
    let m = manifest(dir.path(), "{ from = \"5MPa\", to = \"1GPa\", count = 10 }", "");
    let out = dir.path().join("out");
    let args = ["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet", "--jobs", "1"];
    let mut child = asperity().args(args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let start = Instant::now();
    let results = out.join("results.jsonl");
    loop {
        let lines = std::fs::read_to_string(&results).map(|t| t.lines().count()).unwrap_or(0);
        if lines >= 3 {
            break;
        }
        assert!(child.try_wait().unwrap().is_none(), "the batch ended before it could be killed");
        assert!(start.elapsed() < Duration::from_secs(120), "no results after 2 minutes");
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(child.try_wait().unwrap().is_none(), "the batch ended before it could be killed");
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let before = std::fs::read_to_string(&results).unwrap();
    let finished_before = before.lines().filter(|l| serde_json::from_str::<Value>(l).is_ok()).count();
    assert!(finished_before < 40, "killed after the end");

    let summary = ok(&run(&args));
    let rows = jsonl(&out);
    assert_eq!(rows.len(), 40);
    let keys: HashSet<&str> = rows.iter().map(|r| r["key"].as_str().unwrap()).collect();
    assert_eq!(keys.len(), 40, "a case appears twice");
    assert!(summary.contains(&format!("{} solved", 40 - finished_before)), "{summary}");
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 41);
    // Rows are sorted by surface, then pressure.
    let order: Vec<(String, f64)> = rows
        .iter()
        .map(|r| (r["surface"].as_str().unwrap().to_string(), r["mean_pressure_pa"].as_f64().unwrap()))
        .collect();
    let mut sorted = order.clone();
    sorted.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    assert_eq!(order, sorted);
}

/// `results.csv` without the `seconds` column (wall time differs between any
/// two runs).
fn without_seconds(csv: &str) -> String {
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "seconds").unwrap();
    csv.lines()
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            f.remove(col);
            f.join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn two_shards_merged_equal_the_unsharded_run() {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 3, 40);
    let m = manifest(dir.path(), "[\"10MPa\", \"100MPa\", \"1GPa\"]", "");
    let ms = m.to_str().unwrap();
    let d = |n: &str| dir.path().join(n);
    ok(&run(&["batch", ms, "-o", d("all").to_str().unwrap(), "--quiet"]));
    let s0 = ok(&run(&["batch", ms, "-o", d("s0").to_str().unwrap(), "--quiet", "--shard", "0/2"]));
    let s1 = ok(&run(&["batch", ms, "-o", d("s1").to_str().unwrap(), "--quiet", "--shard", "1/2"]));
    assert!(
        s0.contains("6 cases in this run (shard 0/2)") && s1.contains("3 cases in this run (shard 1/2)"),
        "{s0}{s1}"
    );
    ok(&run(&["merge", d("s0").to_str().unwrap(), d("s1").to_str().unwrap(), "-o", d("merged").to_str().unwrap()]));
    let read = |p: PathBuf| std::fs::read_to_string(p).unwrap();
    assert_eq!(without_seconds(&read(d("all/results.csv"))), without_seconds(&read(d("merged/results.csv"))));
    for k in 0..3 {
        let f = format!("curves/s{k}.tiff.csv");
        assert_eq!(std::fs::read(d("all").join(&f)).unwrap(), std::fs::read(d("merged").join(&f)).unwrap(), "{f}");
    }
    // Merging is idempotent: merging the merged folder again changes nothing.
    ok(&run(&["merge", d("merged").to_str().unwrap(), "-o", d("again").to_str().unwrap()]));
    assert_eq!(read(d("merged/results.csv")), read(d("again/results.csv")));
}

#[test]
fn shard_auto_reads_the_slurm_array_variables() {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 3, 32);
    let m = manifest(dir.path(), "[\"50MPa\"]", "");
    let out = dir.path().join("out");
    let o = asperity()
        .args(["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet", "--shard", "auto"])
        .env("SLURM_ARRAY_TASK_ID", "2")
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "2")
        .output()
        .unwrap();
    let text = ok(&o);
    assert!(text.contains("(shard 1/2)"), "{text}");
    let rows = jsonl(&out);
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0]["surface"], "s1.tiff");
    let o = asperity()
        .args(["batch", m.to_str().unwrap(), "--shard", "auto"])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("SLURM_ARRAY_TASK_ID"));
}

#[test]
fn manifest_errors_name_the_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 1, 16);
    let m = manifest(dir.path(), "[\"1MPa\"]", "[solver]\nperiodc = true\n");
    let o = run(&["batch", m.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("periodc") && e.contains("line 7") && e.contains("batch.toml"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
}

#[test]
fn generated_surfaces_read_back_with_their_scale_in_every_format() {
    let dir = tempfile::tempdir().unwrap();
    for ext in ["tiff", "gsf", "txt"] {
        let path = dir.path().join(format!("g.{ext}"));
        let p = path.to_str().unwrap();
        ok(&run(&[
            "generate",
            "-o",
            p,
            "--grid",
            "64x48",
            "--pixel-size",
            "0.25um",
            "--rms-height",
            "50nm",
            "--seed",
            "4",
        ]));
        let v: Value = serde_json::from_str(&ok(&run(&["stats", p, "--level", "none", "--json"]))).unwrap();
        assert_eq!((v["nx"].as_u64(), v["ny"].as_u64()), (Some(64), Some(48)), "{ext}");
        assert!((v["pixel_size_m"][0].as_f64().unwrap() / 0.25e-6 - 1.0).abs() < 1e-12, "{ext}");
        assert_eq!(v["height_scale_source"], "file", "{ext}");
        assert!((v["sq_m"].as_f64().unwrap() / 50e-9 - 1.0).abs() < 1e-6, "{ext}: {}", v["sq_m"]);
    }
    let o = run(&["generate", "-o", dir.path().join("g.png").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
}
