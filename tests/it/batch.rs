//! `asperity batch`, `merge` and `generate`: the batch gives what `solve`
//! gives, survives SIGKILL, and shards merge into the unsharded results.

use crate::common::{asperity, ok, run};

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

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

/// `results.csv` without the wall-time columns (they differ between any two
/// runs).
fn without_seconds(csv: &str) -> String {
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let timed: Vec<usize> = asperity::summary::CaseSummary::WALL_TIMES
        .iter()
        .map(|name| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}")))
        .collect();
    csv.lines()
        .map(|l| {
            l.split(',').enumerate().filter(|(i, _)| !timed.contains(i)).map(|(_, f)| f).collect::<Vec<_>>().join(",")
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
fn merging_a_shard_into_a_folder_that_holds_the_other_keeps_both() {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 3, 32);
    let m = manifest(dir.path(), "[\"10MPa\", \"100MPa\"]", "");
    let ms = m.to_str().unwrap();
    let d = |n: &str| dir.path().join(n);
    ok(&run(&["batch", ms, "-o", d("all").to_str().unwrap(), "--quiet"]));
    ok(&run(&["batch", ms, "-o", d("s0").to_str().unwrap(), "--quiet", "--shard", "0/2"]));
    ok(&run(&["batch", ms, "-o", d("s1").to_str().unwrap(), "--quiet", "--shard", "1/2"]));
    let out = ok(&run(&["merge", d("s1").to_str().unwrap(), "-o", d("s0").to_str().unwrap()]));
    assert!(out.contains("6 cases"), "{out}");
    let read = |p: PathBuf| std::fs::read_to_string(p).unwrap();
    assert_eq!(without_seconds(&read(d("all/results.csv"))), without_seconds(&read(d("s0/results.csv"))));
    for k in 0..3 {
        assert!(d("s0").join(format!("curves/s{k}.tiff.csv")).is_file(), "curve of s{k}");
    }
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
    assert_eq!(o.status.code(), Some(2));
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
    assert_eq!(o.status.code(), Some(2));
}

/// Runs a batch expecting exit code `code`; its stdout and stderr.
fn batch(args: &[&str], code: i32) -> (String, String) {
    let out = run(args);
    let (stdout, stderr) =
        (String::from_utf8_lossy(&out.stdout).to_string(), String::from_utf8_lossy(&out.stderr).to_string());
    assert_eq!(out.status.code(), Some(code), "{args:?}\nstdout {stdout}\nstderr {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    (stdout, stderr)
}

/// A manifest of the surfaces `s*.tiff` with `top` at its top (top-level
/// keys such as `maps = true`).
fn manifest_with(dir: &Path, top: &str, loads: &str) -> PathBuf {
    let path = dir.join("batch.toml");
    let text = format!(
        "{top}[material]\nmodulus = \"100GPa\"\npmax = \"2GPa\"\n[loads]\npressures = {loads}\n[[surface]]\npath = \"s*.tiff\"\n"
    );
    std::fs::write(&path, text).unwrap();
    path
}

/// Two surfaces of 32^2 and two loads in a fresh folder: the folder, the
/// manifest (with `top` at its top) and the results folder.
fn small_batch(top: &str) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 2, 32);
    let m = manifest_with(dir.path(), top, "[\"10MPa\", \"100MPa\"]");
    let out = dir.path().join("out");
    (dir, m, out)
}

#[test]
fn a_second_run_on_a_folder_in_use_is_refused_naming_the_holder() {
    let (_dir, m, out) = small_batch("");
    std::fs::create_dir_all(&out).unwrap();
    // This test process holds the folder's lock as a running batch would.
    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .open(out.join(".asperity-lock"))
        .unwrap();
    lock.lock().unwrap();
    std::fs::write(out.join(".asperity-lock"), std::process::id().to_string()).unwrap();
    let (_, err) = batch(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"], 1);
    assert!(
        err.contains("in use by another asperity run") && err.contains(&format!("PID {}", std::process::id())),
        "{err}"
    );
    assert!(err.contains("docs/cluster.md"), "{err}");
    assert!(!out.join("results.jsonl").exists(), "nothing written while refused");
    drop(lock);
    batch(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"], 0);
}

#[test]
fn links_planted_in_the_results_folder_are_never_written_through() {
    let (dir, m, out) = small_batch("");
    let precious = dir.path().join("precious.txt");
    std::fs::write(&precious, "keep me").unwrap();
    std::fs::create_dir_all(&out).unwrap();
    std::os::unix::fs::symlink(&precious, out.join("results.jsonl")).unwrap();
    let (_, err) = batch(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"], 1);
    assert!(err.contains("symbolic link"), "{err}");
    std::fs::remove_file(out.join("results.jsonl")).unwrap();
    // A linked curves folder is refused too; the rows are kept.
    let elsewhere = dir.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    std::os::unix::fs::symlink(&elsewhere, out.join("curves")).unwrap();
    let (_, err) = batch(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"], 1);
    assert!(err.contains("symbolic link"), "{err}");
    assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0);
    assert_eq!(std::fs::read_to_string(&precious).unwrap(), "keep me");
    assert_eq!(jsonl(&out).len(), 4, "the rows solved are kept");
}

#[test]
fn the_same_bytes_under_two_names_are_two_surfaces() {
    let (dir, m, out) = small_batch("");
    std::fs::copy(dir.path().join("s0.tiff"), dir.path().join("s0_copy.tiff")).unwrap();
    let (stdout, _) = batch(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"], 0);
    let rows = jsonl(&out);
    let surfaces: HashSet<&str> = rows.iter().map(|r| r["surface"].as_str().unwrap()).collect();
    assert_eq!(surfaces, HashSet::from(["s0.tiff", "s0_copy.tiff", "s1.tiff"]));
    assert!(stdout.contains("6 solved, 0 already done"), "{stdout}");
}

#[test]
fn an_edited_material_never_joins_the_earlier_curve() {
    let (dir, m, out) = small_batch("");
    let args = ["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"];
    batch(&args, 0);
    let text = std::fs::read_to_string(&m).unwrap().replace("100GPa", "200GPa");
    std::fs::write(&m, text).unwrap();
    let (stdout, _) = batch(&args, 0);
    assert!(stdout.contains("4 rows of earlier runs"), "{stdout}");
    assert_eq!(jsonl(&out).len(), 8, "the earlier rows stay in the results");
    let curve = std::fs::read_to_string(out.join("curves/s0.tiff.csv")).unwrap();
    assert_eq!(curve.lines().count(), 4, "one point per load: {curve}");
    assert!(curve.contains("E* = 200.000 GPa") && curve.contains(",200000000000.0,"), "{curve}");
    // Merged without the manifest, the two moduli are two curves.
    let merged = dir.path().join("merged");
    ok(&run(&["merge", out.to_str().unwrap(), "-o", merged.to_str().unwrap()]));
    let curves: Vec<String> = std::fs::read_dir(merged.join("curves"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with("s0.tiff"))
        .collect();
    assert_eq!(curves.len(), 2, "{curves:?}");
}

#[test]
fn a_case_without_its_maps_is_not_done() {
    let (_dir, m, out) = small_batch("maps = true\n");
    let args = ["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"];
    // `maps` blocked by a file: the rows are written, the exit code says the maps are missing.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("maps"), "in the way").unwrap();
    let (stdout, err) = batch(&args, 1);
    assert!(err.contains("not written") && stdout.contains("4 cases solved without their maps"), "{stdout}\n{err}");
    assert_eq!(jsonl(&out).len(), 4);
    std::fs::remove_file(out.join("maps")).unwrap();
    let (stdout, _) = batch(&args, 0);
    assert!(stdout.contains("4 solved"), "{stdout}");
    let case = out.join("maps/s0.tiff/10MPa");
    for f in ["pressure.png", "contact.png", "gap.png", "pressure.tiff", "gap.tiff"] {
        assert!(case.join(f).is_file(), "{f}");
    }
    // A map removed later is drawn again; the cases with all their maps are done.
    std::fs::remove_file(case.join("gap.png")).unwrap();
    let (stdout, _) = batch(&args, 0);
    assert!(stdout.contains("1 solved, 3 already done"), "{stdout}");
    assert!(case.join("gap.png").is_file());
    assert_eq!(jsonl(&out).len(), 4, "no row twice");
}

#[test]
fn names_and_loads_that_round_alike_get_folders_of_their_own() {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 2, 32);
    let m = dir.path().join("batch.toml");
    std::fs::write(
        &m,
        "maps = true\n[material]\nmodulus = \"100GPa\"\n[loads]\npressures = [\"10MPa\", \"10.0001MPa\"]\n\
         [[surface]]\npath = \"s0.tiff\"\nname = \"a b\"\n[[surface]]\npath = \"s1.tiff\"\nname = \"a_b\"\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    let (stdout, _) = batch(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"], 0);
    let folders: Vec<PathBuf> = std::fs::read_dir(out.join("maps")).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(folders.len(), 2, "{folders:?}");
    // The summary says where the files of the renamed surface went.
    let stem = asperity::batch::surface_folder("a b");
    assert!(stem.starts_with("a_b~") && out.join("maps").join(&stem).is_dir(), "{stem}");
    assert!(stdout.contains(&format!("files of surface 'a b' are named '{stem}'")), "{stdout}");
    assert!(!stdout.contains("files of surface 'a_b'"), "{stdout}");
    for f in &folders {
        let loads: Vec<String> =
            std::fs::read_dir(f).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().to_string()).collect();
        assert_eq!(loads.len(), 2, "{loads:?}");
    }
}

#[test]
fn a_pattern_never_picks_up_the_batchs_own_maps() {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 1, 32);
    let m = dir.path().join("batch.toml");
    std::fs::write(&m, "maps = true\n[material]\nmodulus = \"100GPa\"\n[loads]\npressures = [\"10MPa\"]\n[[surface]]\npath = \"**/*.tiff\"\n").unwrap();
    // The default results folder sits beside the manifest.
    for _ in 0..3 {
        let (stdout, _) = batch(&["batch", m.to_str().unwrap(), "--quiet"], 0);
        assert!(stdout.contains("1 case in this run"), "{stdout}");
    }
    // Read as heights, a map asperity wrote is refused with the reason.
    let pressure = dir.path().join("batch-results/maps/s0.tiff/10MPa/pressure.tiff");
    let out = run(&["solve", pressure.to_str().unwrap(), "--modulus", "100GPa", "--pressure", "10MPa"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("pressures (Pa) of a contact solution") && err.contains("not heights"), "{err}");
    let gap = dir.path().join("batch-results/maps/s0.tiff/10MPa/gap.tiff");
    let out = run(&["solve", gap.to_str().unwrap(), "--modulus", "100GPa", "--pressure", "10MPa"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("gaps (m) of a contact solution"));
    // `stats` reads a gap map as the length field it is.
    ok(&run(&["stats", gap.to_str().unwrap()]));
}

#[test]
fn absurd_counts_are_refused_and_a_missing_surface_fails_alone() {
    let (dir, _, out) = small_batch("");
    let m = dir.path().join("absurd.toml");
    std::fs::write(&m, "[material]\nmodulus = \"100GPa\"\n[loads]\nfrom = \"1MPa\"\nto = \"1GPa\"\ncount = 18446744073709551615\n[[surface]]\npath = \"s0.tiff\"\n").unwrap();
    let (_, err) = batch(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap()], 1);
    assert!(err.contains("at most 100000 loads"), "{err}");
    let (_, err) = batch(&["batch", m.to_str().unwrap(), "--jobs", "100000"], 2);
    assert!(err.contains("100000 threads"), "{err}");
    let m = dir.path().join("missing.toml");
    std::fs::write(
        &m,
        "[material]\nmodulus = \"100GPa\"\n[loads]\npressures = [\"10MPa\"]\n[[surface]]\npath = \"nope.tiff\"\n\
         [[surface]]\npath = \"none*.tiff\"\n[[surface]]\npath = \"s0.tiff\"\n",
    )
    .unwrap();
    let (stdout, _) = batch(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"], 1);
    assert!(stdout.contains("1 solved") && stdout.contains("2 failed surfaces"), "{stdout}");
    let failed = std::fs::read_to_string(out.join("failed.csv")).unwrap();
    assert!(
        failed.starts_with("surface,reason\n") && failed.contains("nope.tiff") && failed.contains("matches no file"),
        "{failed}"
    );
}

#[test]
fn a_surface_too_large_for_the_memory_fails_alone() {
    let (dir, m, out) = small_batch("");
    ok(&run(&[
        "generate",
        "-o",
        dir.path().join("s9.tiff").to_str().unwrap(),
        "--grid",
        "512",
        "--pixel-size",
        "0.5um",
    ]));
    // 512^2 needs about 12 MiB to prepare and 50 MiB to solve; 32^2 needs far less.
    let out_run = asperity()
        .args(["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"])
        .env("ASPERITY_MEMORY_LIMIT", "8MiB")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out_run.stdout);
    assert_eq!(out_run.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("4 solved") && stdout.contains("1 failed surface"), "{stdout}");
    let failed = std::fs::read_to_string(out.join("failed.csv")).unwrap();
    assert!(failed.contains("s9.tiff") && failed.contains("needs about"), "{failed}");
}

#[test]
fn a_fifo_or_a_device_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("scan.tiff");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    for path in [fifo.to_str().unwrap(), "/dev/zero"] {
        let start = Instant::now();
        let out = run(&["stats", path, "--pixel-size", "1um"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(err.contains("not a file asperity can read"), "{err}");
        assert!(start.elapsed() < Duration::from_secs(10));
    }
}

#[test]
fn sigterm_leaves_no_temporary_and_keeps_the_finished_rows() {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 3, 160);
    let m = manifest_with(dir.path(), "maps = true\n", "{ from = \"5MPa\", to = \"1GPa\", count = 10 }");
    let out = dir.path().join("out");
    let args = ["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet", "--jobs", "1"];
    let mut child = asperity().args(args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let start = Instant::now();
    while std::fs::read_to_string(out.join("results.jsonl")).map(|t| t.lines().count()).unwrap_or(0) < 2 {
        assert!(child.try_wait().unwrap().is_none(), "the batch ended before it could be stopped");
        assert!(start.elapsed() < Duration::from_secs(120), "no results after 2 minutes");
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143));
    let mut temporaries = Vec::new();
    let mut stack = vec![out.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if e.path().is_dir() {
                stack.push(e.path());
            } else if name.ends_with(".tmp") {
                temporaries.push(e.path());
            }
        }
    }
    assert!(temporaries.is_empty(), "{temporaries:?}");
    let done = jsonl(&out).len();
    assert!(done >= 2, "finished rows kept");
    let (stdout, _) = batch(&args, 0);
    assert!(stdout.contains(&format!("{} solved", 30 - done)), "{stdout}");
}

#[test]
fn a_batch_of_approaches_gives_the_rows_of_solve_approach_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 2, 48);
    let m = dir.path().join("approaches.toml");
    let text = "[material]\nmodulus = \"100GPa\"\npmax = \"2GPa\"\n[loads]\napproaches = [\"60nm\", \"20nm\"]\n\
                [[surface]]\npath = \"s*.tiff\"\n";
    std::fs::write(&m, text).unwrap();
    let out = dir.path().join("out");
    let (m, o) = (m.to_str().unwrap(), out.to_str().unwrap());
    ok(&run(&["batch", m, "-o", o, "--quiet"]));
    let rows = jsonl(&out);
    assert_eq!(rows.len(), 4);
    for row in &rows {
        assert_eq!(row["control"], "approach");
        let surface = dir.path().join(row["surface"].as_str().unwrap());
        let w = format!("{}m", row["approach_m"].as_f64().unwrap());
        let solved = ok(&run(&[
            "solve",
            surface.to_str().unwrap(),
            "--modulus",
            "100GPa",
            "--pmax",
            "2GPa",
            "--approach",
            &w,
            "--json",
        ]));
        let solved: Value = serde_json::from_str(&solved).unwrap();
        let case = &solved["cases"][0];
        // The batch warm-starts the larger approach from the smaller: the
        // same answer to the tolerance.
        let (a, b) = (case["mean_pressure_pa"].as_f64().unwrap(), row["mean_pressure_pa"].as_f64().unwrap());
        assert!((a / b - 1.0).abs() < 1e-6, "{a} against {b}");
        assert_eq!(case["contact_nodes"], row["contact_nodes"]);
    }
    // A second run finds every case done; a manifest with both kinds is refused.
    let again = ok(&run(&["batch", m, "-o", o]));
    assert!(again.contains("0 solved, 4 already done"), "{again}");
    let both = dir.path().join("both.toml");
    std::fs::write(&both, text.replace("approaches", "pressures = [\"1MPa\"]\napproaches")).unwrap();
    let out = run(&["batch", both.to_str().unwrap(), "-o", o]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "a manifest is a file: {err}");
    assert!(err.contains("approaches = [...]: one of them"), "{err}");
}

#[test]
fn a_batch_with_stress_reports_them_per_case_and_draws_their_maps() {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 1, 32);
    let m = dir.path().join("batch.toml");
    std::fs::write(
        &m,
        "maps = true\nstress = [\"1um\", \"3um\"]\n[material]\nmodulus = \"100GPa\"\nnu = 0.3\npmax = \"2GPa\"\n\
         [loads]\npressures = [\"100MPa\"]\n[[surface]]\npath = \"s*.tiff\"\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    batch(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"], 0);
    let rows = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    let row: serde_json::Value = serde_json::from_str(rows.lines().next().unwrap()).unwrap();
    // The row's stresses are those of `solve --stress` of the same case.
    let surface = dir.path().join("s0.tiff");
    let solved: Value = serde_json::from_str(&ok(&run(&[
        "solve",
        surface.to_str().unwrap(),
        "--modulus",
        "100GPa",
        "--nu",
        "0.3",
        "--pmax",
        "2GPa",
        "--pressure",
        "100MPa",
        "--stress",
        "1um,3um",
        "--json",
    ])))
    .unwrap();
    let case = &solved["cases"][0];
    for key in [
        "max_von_mises_pa",
        "max_von_mises_depth_m",
        "max_von_mises_x_m",
        "max_von_mises_y_m",
        "max_shear_pa",
        "yielded_volume_fraction",
    ] {
        assert!(row[key].is_number(), "{key}: {row}");
        assert_eq!(row[key], case[key], "{key}");
    }
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert!(csv.lines().next().unwrap().contains("max_von_mises_pa"));
    let maps: Vec<_> =
        walk(&out.join("maps")).into_iter().filter(|p| p.to_string_lossy().contains("von-mises")).collect();
    assert_eq!(maps.len(), 5, "{maps:?}");
    // Stress maps lost since (or never written) are drawn on the next run.
    let section = maps.iter().find(|p| p.ends_with("von-mises-section.png")).unwrap().clone();
    std::fs::remove_file(&section).unwrap();
    let (said, _) = batch(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap()], 0);
    assert!(section.is_file(), "{said}");
    let (again, _) = batch(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap()], 0);
    assert!(again.contains("0 solved, 1 already done"), "{again}");
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let p = entry.path();
        if p.is_dir() { found.extend(walk(&p)) } else { found.push(p) }
    }
    found
}

#[test]
fn a_pattern_finds_names_that_are_not_utf8_and_results_beside_the_scans_skip_nothing() {
    use std::os::unix::ffi::OsStrExt;
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 2, 24);
    let odd = dir.path().join(std::ffi::OsStr::from_bytes(b"s\xff.tiff"));
    std::fs::copy(dir.path().join("s1.tiff"), &odd).unwrap();
    std::fs::rename(dir.path().join("s1.tiff"), dir.path().join("t1.tiff")).unwrap();
    let m = manifest(dir.path(), "[\"10MPa\"]", "");
    // The results in the manifest's own folder, twice: the second run
    // finds the same surfaces and solves nothing again.
    for run_number in 0..2 {
        let out = ok(&crate::common::asperity()
            .current_dir(dir.path())
            .args(["batch", m.to_str().unwrap(), "-o", ".", "--quiet"])
            .output()
            .unwrap());
        let done = if run_number == 0 { "2 solved, 0 already done" } else { "0 solved, 2 already done" };
        assert!(out.contains("2 cases in this run") && out.contains(done), "{out}");
        assert!(out.contains("s\\xff.tiff"), "{out}");
    }
    let rows = jsonl(dir.path());
    let names: HashSet<&str> = rows.iter().map(|r| r["surface"].as_str().unwrap()).collect();
    assert_eq!(names, HashSet::from(["s0.tiff", "s\\xff.tiff"]));
    // The manifest named without its folder, from the folder: the same.
    let out = ok(&crate::common::asperity()
        .current_dir(dir.path())
        .args(["batch", "batch.toml", "-o", "again", "--quiet"])
        .output()
        .unwrap());
    assert!(out.contains("2 solved, 0 already done"), "{out}");
    assert_eq!(jsonl(&dir.path().join("again")).len(), 2);
}

/// The mean pressure recorded in a float TIFF map (Pa): the mean of its values.
fn map_mean(path: &Path) -> f64 {
    let map = asperity::io::read_height_map(path, &Default::default()).unwrap();
    map.values.mean().unwrap()
}

#[test]
fn maps_are_tied_to_their_case_by_its_key() {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 1, 32);
    let write = |modulus: &str, stress: bool| {
        let stress = if stress { "stress = [\"0.5um\", \"1um\"]\n" } else { "" };
        let text = format!(
            "maps = true\n{stress}[material]\nmodulus = \"{modulus}\"\nnu = 0.3\n[loads]\npressures = [\"10MPa\"]\n[[surface]]\npath = \"s0.tiff\"\n"
        );
        let text = if stress.is_empty() { text.replace("nu = 0.3\n", "") } else { text };
        std::fs::write(dir.path().join("batch.toml"), text).unwrap();
    };
    let m = dir.path().join("batch.toml");
    let out = dir.path().join("out");
    let args = ["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"];
    let case = out.join("maps/s0.tiff/10MPa");
    // 100 -> 200 -> 100 GPa: the last run draws the 100 GPa maps again.
    for (modulus, solved) in [("100GPa", "1 solved"), ("200GPa", "1 solved"), ("100GPa", "1 solved")] {
        write(modulus, false);
        let (stdout, _) = batch(&args, 0);
        assert!(stdout.contains(solved), "{modulus}: {stdout}");
    }
    let (stdout, _) = batch(&args, 0);
    assert!(stdout.contains("0 solved, 1 already done"), "{stdout}");
    let record: Value = serde_json::from_slice(&std::fs::read(case.join("case.json")).unwrap()).unwrap();
    let key = jsonl(&out).iter().find(|r| r["modulus_pa"] == 1e11).unwrap()["key"].clone();
    assert_eq!(record["key"], key);
    assert_eq!(record["maps"].as_array().unwrap().len(), 6, "{record}");
    // Every map is the 100 GPa case's, and so is what it holds: the mean
    // of the pressure map is the load.
    for name in record["maps"].as_array().unwrap() {
        let path = case.join(name.as_str().unwrap());
        assert_eq!(asperity::export::map_key(&path).as_deref(), key.as_str(), "{}", path.display());
    }
    assert!((map_mean(&case.join("pressure.tiff")) / 1e7 - 1.0).abs() < 1e-6);
    // A map replaced by a link, or by another case's map, is not the case's.
    std::fs::remove_file(case.join("gap.tiff")).unwrap();
    std::os::unix::fs::symlink(case.join("pressure.tiff"), case.join("gap.tiff")).unwrap();
    let (stdout, _) = batch(&args, 0);
    assert!(stdout.contains("1 solved"), "{stdout}");
    assert!(!std::fs::symlink_metadata(case.join("gap.tiff")).unwrap().file_type().is_symlink());
    // With stresses, every plane is part of done, not only the section.
    write("100GPa", true);
    let (stdout, _) = batch(&args, 0);
    assert!(stdout.contains("1 solved"), "{stdout}");
    let planes: Vec<String> = std::fs::read_dir(&case)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with("von-mises-") && n.ends_with(".tiff"))
        .collect();
    assert_eq!(planes.len(), 2, "{planes:?}");
    std::fs::remove_file(case.join(&planes[0])).unwrap();
    let (stdout, _) = batch(&args, 0);
    assert!(stdout.contains("1 solved"), "a plane removed: {stdout}");
    assert!(case.join(&planes[0]).is_file());
    let (stdout, _) = batch(&args, 0);
    assert!(stdout.contains("0 solved, 1 already done"), "{stdout}");
}

#[test]
fn solve_records_a_case_as_a_batch_records_it() {
    let dir = tempfile::tempdir().unwrap();
    surfaces(dir.path(), 1, 32);
    let m = dir.path().join("batch.toml");
    let text = "stress = [\"1um\"]\ncheck_resolution = true\n[material]\nmodulus = \"100GPa\"\npmax = \"2GPa\"\nnu = 0.3\n\
                [loads]\npressures = [\"10MPa\", \"100MPa\"]\n[[surface]]\npath = \"s0.tiff\"\n";
    std::fs::write(&m, text).unwrap();
    let out = dir.path().join("out");
    ok(&run(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]));
    let flags = [
        "s0.tiff",
        "--modulus",
        "100GPa",
        "--pmax",
        "2GPa",
        "--stress",
        "1um",
        "--nu",
        "0.3",
        "--check-resolution",
        "--pressure",
        "10MPa",
        "--pressure",
        "100MPa",
    ];
    let solve = |format: &str| {
        let mut args = vec!["solve"];
        args.extend(flags);
        args.push(format);
        ok(&crate::common::asperity().current_dir(dir.path()).args(&args).output().unwrap())
    };
    // The same header as results.csv, column for column.
    let csv = solve("--csv");
    let results = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(csv.lines().next(), results.lines().next());
    assert_eq!(csv.lines().next().unwrap(), asperity::batch::ResultRow::csv_header());
    // The same rows, but for the wall times: the key names the same case.
    let json: Value = serde_json::from_str(&solve("--json")).unwrap();
    let timed = |v: &Value| {
        let mut v = v.clone();
        v.as_object_mut().unwrap().retain(|k, _| !k.contains("seconds"));
        v
    };
    let rows = jsonl(&out);
    for case in json["cases"].as_array().unwrap() {
        let row = rows.iter().find(|r| r["key"] == case["key"]).expect("the batch's row of the same key");
        assert_eq!(timed(case), timed(row));
    }
    assert_eq!(csv.lines().count(), 3);
}
