//! Bad inputs and faults: each refused with a clear one-line error (or, for
//! faults, nothing the user had is lost). `docs/reliability.md` lists every
//! case and the test that shows it.

use crate::common::{asperity, ok, run};

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use md5::{Digest, Md5};
use serde_json::Value;

/// Exit code `code`, one error line (the last line of stderr) with every needle.
fn refused(out: &Output, code: i32, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "stderr: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    // Errors of ours end with one line naming the problem; clap's usage errors (exit code 2)
    // put the problem first and follow it with usage lines.
    let last = stderr.trim_end().lines().last().unwrap_or("");
    let hay = if code == 2 { stderr.as_ref() } else { last };
    for n in needles {
        assert!(hay.contains(n), "'{n}' not in: {stderr}");
    }
}

fn solve(path: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["solve", path.to_str().unwrap()];
    let given = |flag: &str| extra.iter().any(|a| a.split('=').next() == Some(flag));
    if !given("--pixel-size") {
        args.extend(["--pixel-size", "1um"]);
    }
    if !given("--modulus") && !given("--e1") {
        args.extend(["--modulus", "100GPa"]);
    }
    if !given("--pressure") {
        args.extend(["--pressure", "10MPa"]);
    }
    args.extend_from_slice(extra);
    run(&args)
}

fn generate(path: &Path, n: usize, seed: u64) {
    let (grid, seed) = (n.to_string(), seed.to_string());
    ok(&run(&["generate", "-o", path.to_str().unwrap(), "--grid", &grid, "--pixel-size", "1um", "--seed", &seed]));
}

#[test]
fn truncated_and_absurd_tiffs_are_refused_before_any_large_allocation() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.tiff");
    generate(&good, 64, 1);
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.path().join("cut.tiff");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    refused(
        &solve(&cut, &[]),
        1,
        &["cut.tiff", "TIFF: the file ends before the data its header points to (truncated?)"],
    );
    // A header claiming 15000 x 15000 floats (0.9 GB) in a file of 150 bytes.
    let mut b = b"II*\0".to_vec();
    b.extend_from_slice(&8u32.to_le_bytes());
    let entries: [(u16, u16, u32, u32); 8] = [
        (256, 4, 1, 15000),
        (257, 4, 1, 15000),
        (258, 3, 1, 32),
        (259, 3, 1, 1),
        (262, 3, 1, 1),
        (273, 4, 1, 122),
        (279, 4, 1, 8),
        (339, 3, 1, 3),
    ];
    b.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    for (tag, typ, count, v) in entries {
        for part in [&tag.to_le_bytes()[..], &typ.to_le_bytes(), &count.to_le_bytes(), &v.to_le_bytes()] {
            b.extend_from_slice(part);
        }
    }
    b.extend_from_slice(&[0u8; 12]);
    let huge = dir.path().join("huge.tiff");
    std::fs::write(&huge, &b).unwrap();
    let start = std::time::Instant::now();
    refused(&solve(&huge, &[]), 1, &["huge.tiff", "15000 x 15000", "far more than a file"]);
    assert!(start.elapsed().as_secs() < 10);
}

#[test]
fn unsupported_tiff_sample_formats_are_refused() {
    use tiff::encoder::{TiffEncoder, colortype};
    let dir = tempfile::tempdir().unwrap();
    let rgb = dir.path().join("rgb.tiff");
    TiffEncoder::new(std::fs::File::create(&rgb).unwrap())
        .unwrap()
        .write_image::<colortype::RGB8>(4, 4, &[9u8; 48])
        .unwrap();
    refused(&solve(&rgb, &[]), 1, &["rgb.tiff", "unsupported format: TIFF with colour type", "one channel"]);
    let rgba = dir.path().join("rgba16.tiff");
    TiffEncoder::new(std::fs::File::create(&rgba).unwrap())
        .unwrap()
        .write_image::<colortype::RGBA16>(2, 2, &[9u16; 16])
        .unwrap();
    refused(&solve(&rgba, &[]), 1, &["rgba16.tiff", "unsupported format"]);
}

/// An X3P archive with `entries`; `main.xml` links `bindata/data.bin` (2 x 2
/// int16) with the MD5 `sum`.
fn x3p(path: &Path, sum: &str, entries: &[(&str, &[u8])]) {
    let xml = format!(
        "<?xml version=\"1.0\"?><p:ISO5436_2 xmlns:p=\"http://www.opengps.eu/2008/ISO5436_2\"><Record1><Axes>\
         <CX><AxisType>I</AxisType><DataType>D</DataType><Increment>1e-6</Increment><Offset>0</Offset></CX>\
         <CY><AxisType>I</AxisType><DataType>D</DataType><Increment>1e-6</Increment><Offset>0</Offset></CY>\
         <CZ><AxisType>A</AxisType><DataType>I</DataType><Increment>1e-9</Increment><Offset/></CZ></Axes></Record1>\
         <Record3><MatrixDimension><SizeX>2</SizeX><SizeY>2</SizeY><SizeZ>1</SizeZ></MatrixDimension>\
         <DataLink><PointDataLink>bindata/data.bin</PointDataLink><MD5ChecksumPointData>{sum}</MD5ChecksumPointData></DataLink>\
         </Record3></p:ISO5436_2>"
    );
    let mut zip = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    let o = zip::write::SimpleFileOptions::default();
    zip.start_file("main.xml", o).unwrap();
    zip.write_all(xml.as_bytes()).unwrap();
    for (name, bytes) in entries {
        zip.start_file(*name, o).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap();
}

#[test]
fn x3p_without_its_data_or_with_a_wrong_checksum_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let data: Vec<u8> = [1i16, 2, 3, 4].iter().flat_map(|v| v.to_le_bytes()).collect();
    let sum: String = Md5::digest(&data).iter().map(|b| format!("{b:02x}")).collect();
    let missing = dir.path().join("missing.x3p");
    x3p(&missing, &sum, &[]);
    refused(&solve(&missing, &[]), 1, &["missing.x3p", "X3P", "bindata/data.bin"]);
    let wrong = dir.path().join("wrong.x3p");
    x3p(&wrong, "0123456789abcdef0123456789abcdef", &[("bindata/data.bin", &data)]);
    refused(&solve(&wrong, &[]), 1, &["wrong.x3p", "MD5 checksum", "damaged"]);
    let fine = dir.path().join("fine.x3p");
    x3p(&fine, &sum, &[("bindata/data.bin", &data)]);
    ok(&solve(&fine, &["--json"]));
    let zip_only = dir.path().join("other.zip");
    let mut z = zip::ZipWriter::new(std::fs::File::create(&zip_only).unwrap());
    z.start_file("readme.txt", zip::write::SimpleFileOptions::default()).unwrap();
    z.finish().unwrap();
    refused(
        &solve(&zip_only, &[]),
        1,
        &["other.zip", "unsupported format: zip archive that is neither X3P (main.xml) nor Sensofar PLUx"],
    );
}

#[test]
fn an_irregular_point_cloud_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = dir.path().join("cloud.xyz");
    let text: String =
        (0..30).map(|k| format!("{} {} {}\n", (k * 7 % 11) as f64 * 0.37, (k * 5 % 13) as f64 * 0.29, k)).collect();
    std::fs::write(&cloud, text).unwrap();
    refused(&solve(&cloud, &[]), 1, &["cloud.xyz", "irregular XYZ point cloud"]);
}

#[test]
fn all_heights_equal_is_a_flat_punch_not_a_failure() {
    let dir = tempfile::tempdir().unwrap();
    let flat = dir.path().join("flat.txt");
    std::fs::write(&flat, "1e-6 1e-6 1e-6 1e-6\n".repeat(4)).unwrap();
    for periodic in [false, true] {
        let mut extra = vec!["--json", "--pressure", "50MPa", "--height-unit", "m"];
        if periodic {
            extra.push("--periodic");
        }
        let v: Value = serde_json::from_str(&ok(&solve(&flat, &extra))).unwrap();
        let case = &v["cases"][0];
        assert_eq!(case["converged"], true, "periodic {periodic}");
        assert_eq!(case["area_fraction"].as_f64(), Some(1.0), "periodic {periodic}");
    }
}

#[test]
fn zero_negative_nan_and_out_of_range_parameters_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("s.tiff");
    generate(&s, 16, 2);
    refused(&solve(&s, &["--pressure", "nan"]), 2, &["'nan' does not start with a number"]);
    refused(&solve(&s, &["--pressure", "1e400GPa"]), 2, &["out of range"]);
    refused(&solve(&s, &["--pressure=0Pa"]), 2, &["--pressure must be positive, got 0 Pa"]);
    refused(&solve(&s, &["--pressure=-1MPa"]), 2, &["--pressure must be positive, got -1000000 Pa"]);
    refused(&solve(&s, &["--modulus=0GPa"]), 2, &["--modulus must be positive, got 0 Pa"]);
    refused(&solve(&s, &["--pmax=-1GPa"]), 2, &["--pmax must be positive"]);
    refused(&solve(&s, &["--yield-strength=0MPa"]), 2, &["--yield-strength", "must be positive"]);
    refused(
        &solve(&s, &["--pixel-size=0um"]),
        2,
        &["s.tiff", "the pixel size must be positive, got 0 m (--pixel-size)"],
    );
    refused(
        &solve(&s, &["--pixel-size=-1um"]),
        2,
        &["s.tiff", "the pixel size must be positive, got -0.000001 m (--pixel-size)"],
    );
    refused(&solve(&s, &["--tol", "nan"]), 2, &["--tol must be positive"]);
    refused(&solve(&s, &["--tol", "0"]), 2, &["--tol must be positive, got 0"]);
    refused(&solve(&s, &["--tol", "0.5"]), 2, &["--tol 0.5: a relative change of 10 % or more"]);
    refused(&solve(&s, &["--max-iter", "0"]), 2, &["--max-iter must be at least 1"]);
    let pair = ["--e1", "1GPa", "--nu1", "0.3", "--e2=-5GPa", "--nu2", "0.3"];
    refused(&solve(&s, &pair), 2, &["--e2 must be positive, got -5000000000 Pa"]);
    let pair = ["--e1", "1GPa", "--nu1", "0.6", "--e2", "1GPa", "--nu2", "0.3"];
    refused(&solve(&s, &pair), 2, &["nu1 must lie in [-1, 0.5], got 0.6"]);
    let pair = ["--e1", "1GPa", "--nu1", "0.3", "--e2", "1GPa", "--nu2", "NaN"];
    refused(&solve(&s, &pair), 2, &["nu2 must lie in [-1, 0.5], got NaN"]);
}

#[test]
fn a_load_the_yield_pressure_cannot_carry_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("s.tiff");
    generate(&s, 16, 2);
    refused(&solve(&s, &["--pmax", "1MPa"]), 2, &["--pressure 10.000 MPa exceeds p_max 1.000 MPa"]);
    // Holes excluded from contact shrink what can carry the load.
    let holes = dir.path().join("holes.txt");
    let row = |k: usize| {
        (0..8).map(move |i| if (i + k).is_multiple_of(2) { "NaN".to_string() } else { format!("{}", i + k) })
    };
    let text: String = (0..8).map(|k| row(k).collect::<Vec<_>>().join(" ") + "\n").collect();
    std::fs::write(&holes, text).unwrap();
    let out = solve(&holes, &["--height-unit", "nm", "--holes", "low", "--pmax", "15MPa"]);
    refused(&out, 1, &["holes.txt", "p_max"]);
}

#[test]
fn ascii_grids_that_are_empty_ragged_textual_or_all_missing_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &str, &[&str]); 5] = [
        ("empty.txt", "", &["empty.txt", "the file is empty"]),
        ("empty.tiff", "", &["empty.tiff", "the file is empty"]),
        ("ragged.txt", "1 2 3\n4 5\n", &["ragged.txt", "line 2: 2 values, but line 1 has 3 (ragged rows)"]),
        ("text.txt", "1 2 3\n4 x 6\n", &["text.txt", "line 2: column 2: 'x' is not a number"]),
        (
            "nan.txt",
            "NaN NaN\nNaN NaN\n",
            &["nan.txt", "no point of the surface is defined (all 4 points are missing)"],
        ),
    ];
    for (name, text, needles) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let out = solve(&path, &["--height-unit", "um"]);
        refused(&out, 1, needles);
        let stderr = String::from_utf8_lossy(&out.stderr);
        let last = stderr.trim_end().lines().last().unwrap();
        let problem = needles[needles.len() - 1];
        assert_eq!(last.matches(problem).count(), 1, "said twice: {last}");
    }
}

#[test]
fn one_row_or_one_column_of_heights_is_a_profile_solved_as_a_line_contact() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, points) in [("row.txt", "1 2 3 4 5 6 7 8\n", 8), ("column.txt", "1\n2\n3\n4\n5\n", 5)] {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let o = solve(&path, &["--height-unit", "um", "--json"]);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let d: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!((d["nx"].as_u64(), d["ny"].as_u64()), (Some(points), Some(1)), "{name}");
    }
}

fn manifest(dir: &Path, surfaces: &str) -> PathBuf {
    let m = dir.join("m.toml");
    std::fs::write(&m, format!("[material]\nmodulus = \"100GPa\"\n[loads]\npressures = [\"10MPa\"]\n{surfaces}"))
        .unwrap();
    m
}

#[test]
fn manifests_with_unknown_keys_missing_files_or_duplicate_surfaces_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    generate(&dir.path().join("a.tiff"), 16, 3);
    let m = manifest(dir.path(), "[[surface]]\npath = \"a.tiff\"\n[[surface]]\npath = \"b.tiff\"\n");
    // A missing file fails alone: the others are solved.
    let o = run(&["batch", m.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("b.tiff") && err.contains("No such file") && err.contains("going on with the other"), "{err}");
    let m = manifest(dir.path(), "[[surface]]\npath = \"a.tiff\"\n[[surface]]\npath = \"a.tiff\"\n");
    refused(&run(&["batch", m.to_str().unwrap()]), 1, &["duplicate surface 'a.tiff'"]);
    let m = manifest(dir.path(), "[[surface]]\npath = \"a.tiff\"\npixelsize = \"1um\"\n");
    refused(&run(&["batch", m.to_str().unwrap()]), 1, &["m.toml", "line 7, column 1: unknown field `pixelsize`"]);
    std::fs::write(dir.path().join("bad.toml"), "[material\nmodulus = 1\n").unwrap();
    refused(
        &run(&["batch", dir.path().join("bad.toml").to_str().unwrap()]),
        1,
        &["bad.toml", "line 1, column 10: unclosed table"],
    );
}

#[test]
fn an_output_folder_that_cannot_be_written_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("s.tiff");
    generate(&s, 16, 4);
    let m = manifest(dir.path(), "[[surface]]\npath = \"s.tiff\"\n");
    // A folder under a device file cannot be made, not even by root: a
    // usage error naming the path, before anything is read or solved.
    let why = "/dev/null is not a folder";
    refused(&run(&["batch", m.to_str().unwrap(), "-o", "/dev/null/results"]), 2, &["/dev/null/results", why]);
    refused(&solve(&s, &["--maps", "/dev/null/maps"]), 2, &["--maps", "/dev/null/maps", why]);
    refused(&run(&["stats", s.to_str().unwrap(), "--psd", "/dev/null/psd.csv"]), 2, &["/dev/null/psd.csv", why]);
    refused(&run(&["generate", "-o", "/dev/null/x.tiff"]), 2, &["/dev/null/x.tiff", why]);
    refused(&run(&["render", s.to_str().unwrap(), "-o", "/dev/null/x.png"]), 2, &["/dev/null/x.png", why]);
    refused(&run(&["merge", dir.path().to_str().unwrap(), "-o", "/dev/null/m"]), 2, &["/dev/null/m", why]);
    // A file where the maps' folder would be, or a folder where a file
    // would be: the same, and nothing is solved (a slow solve would show).
    let file = dir.path().join("taken");
    std::fs::write(&file, "mine").unwrap();
    let o = solve(&s, &["--maps", file.to_str().unwrap(), "--pressure", "1MPa", "--pressure", "2MPa"]);
    refused(&o, 2, &["--maps", "taken", "a file is there"]);
    assert!(o.stdout.is_empty());
    refused(&run(&["stats", s.to_str().unwrap(), "--psd", dir.path().to_str().unwrap()]), 2, &["a folder is there"]);
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
}

#[test]
fn a_torn_last_line_of_the_results_is_dropped_and_its_case_solved_again() {
    let dir = tempfile::tempdir().unwrap();
    generate(&dir.path().join("s.tiff"), 24, 5);
    let m = dir.path().join("m.toml");
    std::fs::write(&m, "[material]\nmodulus = \"100GPa\"\n[loads]\npressures = [\"10MPa\", \"20MPa\"]\n[[surface]]\npath = \"s.tiff\"\n").unwrap();
    let out = dir.path().join("out");
    let args = ["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"];
    ok(&run(&args));
    let path = out.join("results.jsonl");
    let text = std::fs::read_to_string(&path).unwrap();
    let first = text.lines().next().unwrap();
    // Keep the first row, and half of the second, as a kill mid-write leaves it.
    let second = text.lines().nth(1).unwrap();
    std::fs::write(&path, format!("{first}\n{}", &second[..second.len() / 2])).unwrap();
    let o = run(&args);
    let summary = ok(&o);
    assert!(String::from_utf8_lossy(&o.stderr).contains("torn last line"));
    assert!(summary.contains("1 solved, 1 already done"), "{summary}");
    assert_eq!(std::fs::read_to_string(&path).unwrap().lines().count(), 2);
}

/// A tmpfs of `size` mounted on a fresh folder, unmounted on drop; `None`
/// (with a message) where mounting is not allowed.
struct SmallDisk {
    dir: tempfile::TempDir,
}

impl SmallDisk {
    fn mount(size: &str) -> Option<SmallDisk> {
        let dir = tempfile::tempdir().unwrap();
        let status = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs", dir.path().to_str().unwrap()])
            .stderr(std::process::Stdio::null())
            .status();
        if status.is_ok_and(|s| s.success()) {
            Some(SmallDisk { dir })
        } else {
            eprintln!("skipping the full-disk test: cannot mount a tmpfs here (needs root)");
            None
        }
    }

    fn resize(&self, size: &str) {
        let s = Command::new("mount")
            .args(["-o", &format!("remount,size={size}"), self.dir.path().to_str().unwrap()])
            .status()
            .unwrap();
        assert!(s.success());
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(self.dir.path()).status();
    }
}

#[test]
fn a_full_disk_loses_nothing_already_written_and_the_batch_resumes() {
    let Some(disk) = SmallDisk::mount("48k") else { return };
    let work = tempfile::tempdir().unwrap();
    for k in 0..3 {
        generate(&work.path().join(format!("s{k}.tiff")), 48, k + 10);
    }
    // An output replaced on a full disk stays as it was, with no temporary file beside it.
    let psd = disk.dir.path().join("psd.csv");
    std::fs::write(&psd, "old contents\n").unwrap();
    let filler = disk.dir.path().join("filler");
    let mut f = std::fs::File::create(&filler).unwrap();
    while f.write_all(&[0u8; 4096]).is_ok() {}
    drop(f);
    let s0 = work.path().join("s0.tiff");
    refused(&run(&["stats", s0.to_str().unwrap(), "--psd", psd.to_str().unwrap()]), 1, &["psd.csv", "No space left"]);
    assert_eq!(std::fs::read_to_string(&psd).unwrap(), "old contents\n");
    assert_eq!(std::fs::read_dir(disk.dir.path()).unwrap().count(), 2);
    std::fs::remove_file(&filler).unwrap();
    std::fs::remove_file(&psd).unwrap();

    // A batch whose results fill the disk stops with an error; what it wrote is intact.
    let m = work.path().join("m.toml");
    std::fs::write(
        &m,
        "[material]\nmodulus = \"100GPa\"\n[loads]\npressures = { from = \"10MPa\", to = \"1GPa\", count = 8 }\n[[surface]]\npath = \"s*.tiff\"\n",
    )
    .unwrap();
    let out = disk.dir.path().join("out");
    let args = ["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet", "--jobs", "1"];
    disk.resize("12k");
    let o = run(&args);
    refused(&o, 1, &["No space left"]);
    let text = std::fs::read_to_string(out.join("results.jsonl")).unwrap_or_default();
    let complete: Vec<&str> = text.lines().filter(|l| serde_json::from_str::<Value>(l).is_ok()).collect();
    assert!(complete.len() < 24, "the disk did not fill");
    // With room again, the same command completes: every case exactly once.
    disk.resize("4m");
    ok(&run(&args));
    let rows: Vec<Value> = std::fs::read_to_string(out.join("results.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 24);
    let keys: std::collections::HashSet<&str> = rows.iter().map(|r| r["key"].as_str().unwrap()).collect();
    assert_eq!(keys.len(), 24);
}

/// `count` generated surfaces `s0.tiff`... of `n x n` points (seeds from
/// `seed`) in `dir`, and a manifest `m.toml` over `s*.tiff` of E* = 100 GPa
/// with `top` above its tables, `solver` in its `[solver]` table and `loads`
/// as its `[loads] pressures`.
fn surfaces_and_manifest(dir: &Path, count: u64, n: usize, seed: u64, top: &str, solver: &str, loads: &str) -> PathBuf {
    for k in 0..count {
        generate(&dir.join(format!("s{k}.tiff")), n, seed + k);
    }
    let m = dir.join("m.toml");
    std::fs::write(
        &m,
        format!(
            "{top}[material]\nmodulus = \"100GPa\"\n[solver]\n{solver}[loads]\npressures = {loads}\n[[surface]]\npath = \"s*.tiff\"\n"
        ),
    )
    .unwrap();
    m
}

/// The complete rows of a `results.jsonl`, after checking that every line
/// of it is one: no torn or damaged line anywhere.
fn complete_rows(path: &Path) -> Vec<Value> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    assert!(text.is_empty() || text.ends_with('\n'), "a torn last line: {text}");
    text.lines().map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("a damaged line ({e}): {l}"))).collect()
}

#[test]
fn a_disk_full_for_a_moment_under_two_workers_stops_the_batch_with_complete_rows_and_it_resumes() {
    let Some(disk) = SmallDisk::mount("256k") else { return };
    let work = tempfile::tempdir().unwrap();
    let loads = "{ from = \"10MPa\", to = \"1GPa\", count = 12 }";
    let m = surfaces_and_manifest(work.path(), 4, 40, 20, "", "", loads);
    let out = disk.dir.path().join("out");
    let args = ["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet", "--jobs", "2"];
    // Room for the folder and a few rows.
    let filler = disk.dir.path().join("filler");
    let mut f = std::fs::File::create(&filler).unwrap();
    while f.write_all(&[0u8; 4096]).is_ok() {}
    f.set_len(f.metadata().unwrap().len() - 20 * 1024).unwrap();
    drop(f);
    // The disk gets room again as soon as a write has failed in the middle
    // of a line: a worker that appended after it would bury the torn line.
    let mut child = asperity().args(args).stderr(std::process::Stdio::piped()).spawn().unwrap();
    let jsonl = out.join("results.jsonl");
    while child.try_wait().unwrap().is_none() {
        let torn = std::fs::read(&jsonl).is_ok_and(|b| !b.is_empty() && !b.ends_with(b"\n"));
        if torn && filler.exists() {
            std::fs::remove_file(&filler).unwrap();
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let o = child.wait_with_output().unwrap();
    refused(&o, 1, &["No space left"]);
    let stopped = complete_rows(&jsonl);
    assert!(stopped.len() < 48, "the disk did not fill");
    let _ = std::fs::remove_file(&filler);
    disk.resize("4m");
    let o = run(&args);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!stderr.contains("damaged"), "{stderr}");
    let text = ok(&o);
    assert!(text.contains(&format!("{} already done", stopped.len())), "{text}");
    let rows = complete_rows(&jsonl);
    let keys: std::collections::HashSet<&str> = rows.iter().map(|r| r["key"].as_str().unwrap()).collect();
    assert_eq!((rows.len(), keys.len()), (48, 48));
}

#[test]
fn a_batch_past_the_file_size_limit_stops_with_a_message_leaves_no_temporary_and_resumes() {
    let work = tempfile::tempdir().unwrap();
    let loads = "{ from = \"10MPa\", to = \"1GPa\", count = 6 }";
    let m = surfaces_and_manifest(work.path(), 2, 48, 30, "maps = true\n", "", loads);
    let out = work.path().join("out");
    let batch = format!(
        "{} batch {} -o {} --quiet --jobs 2",
        crate::common::bin().to_str().unwrap(),
        m.to_str().unwrap(),
        out.to_str().unwrap()
    );
    // 16 KiB a file: the maps and, after a few rows, the record go past it.
    let o = Command::new("bash").args(["-c", &format!("ulimit -f 16; exec {batch}")]).output().unwrap();
    refused(&o, 1, &["File too large"]);
    let stopped = complete_rows(&out.join("results.jsonl"));
    assert!(stopped.len() < 12, "the limit was not reached");
    let temporaries: Vec<PathBuf> = walk(&out).into_iter().filter(|p| p.to_string_lossy().ends_with(".tmp")).collect();
    assert!(temporaries.is_empty(), "{temporaries:?}");
    let text = ok(&Command::new("bash").args(["-c", &batch]).output().unwrap());
    assert!(text.contains("12 cases in this run"), "{text}");
    let rows = complete_rows(&out.join("results.jsonl"));
    assert_eq!(rows.len(), 12);
    assert!(out.join("maps/s1.tiff").read_dir().unwrap().count() == 6, "every case has its maps");
}

/// Every file under `dir`.
fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() { files.extend(walk(&path)) } else { files.push(path) }
    }
    files
}

#[test]
fn a_solve_larger_than_the_memory_is_refused_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("s.tiff");
    generate(&s, 64, 6);
    let o = asperity()
        .args(["solve", s.to_str().unwrap(), "--modulus", "100GPa", "--pressure", "10MPa"])
        .env("ASPERITY_MEMORY_LIMIT", "64KiB")
        .output()
        .unwrap();
    refused(&o, 1, &["a map of 64 x 64 points needs about", "64.00 KiB is available", "--force"]);
    let o = asperity()
        .args(["solve", s.to_str().unwrap(), "--modulus", "100GPa", "--pressure", "10MPa", "--force"])
        .env("ASPERITY_MEMORY_LIMIT", "64KiB")
        .output()
        .unwrap();
    ok(&o);
    let m = manifest(dir.path(), "[[surface]]\npath = \"s.tiff\"\n");
    let o = asperity()
        .args(["batch", m.to_str().unwrap(), "--quiet", "-o", dir.path().join("out").to_str().unwrap()])
        .env("ASPERITY_MEMORY_LIMIT", "64KiB")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("needs about"));
    let o = asperity()
        .args(["batch", m.to_str().unwrap(), "--quiet", "--force", "-o", dir.path().join("out").to_str().unwrap()])
        .env("ASPERITY_MEMORY_LIMIT", "64KiB")
        .output()
        .unwrap();
    ok(&o);
}

#[test]
fn a_case_that_does_not_converge_is_flagged_everywhere_and_the_batch_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let m = surfaces_and_manifest(dir.path(), 2, 32, 20, "maps = true\n", "max_iter = 2\n", "[\"10MPa\", \"100MPa\"]");
    let out = dir.path().join("out");
    let o = run(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("did not converge"));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("4 solved") && String::from_utf8_lossy(&o.stdout).contains("NO")
    );
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| l.contains(",false,")).count(), 4, "{csv}");
    let curve = std::fs::read_to_string(out.join("curves/s0.tiff.csv")).unwrap();
    // The `converged` column of every point of the curve says false.
    let header: Vec<&str> = curve.lines().nth(1).unwrap().split(',').collect();
    let column = header.iter().position(|c| *c == "converged").unwrap();
    assert!(curve.lines().skip(2).all(|l| l.split(',').nth(column) == Some("false")), "{curve}");
    let svg = std::fs::read_to_string(out.join("plots/area.svg")).unwrap();
    assert!(svg.contains("not converged"));
    for row in std::fs::read_to_string(out.join("results.jsonl")).unwrap().lines() {
        let v: Value = serde_json::from_str(row).unwrap();
        assert_eq!(v["converged"], false);
        assert!(v["residual"].as_f64().unwrap() > 0.0 && v["error"].as_f64().unwrap() > 0.0);
    }
    assert!(out.join("maps/s1.tiff/100MPa/contact.png").is_file());
    let described = std::fs::read(out.join("maps/s1.tiff/100MPa/pressure.tiff")).unwrap();
    assert!(described.windows(24).any(|w| w == b"asperity_converged=false"));
    // Reading such a map back warns that it holds an unconverged solution.
    let o = run(&["stats", out.join("maps/s1.tiff/100MPa/gap.tiff").to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("did not converge"), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn output_files_honour_the_umask_and_a_replaced_file_keeps_its_mode() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("s.tiff");
    generate(&s, 16, 8);
    let m = dir.path().join("m.toml");
    let text = "maps = true\n[material]\nmodulus = \"100GPa\"\n[loads]\npressures = [\"10MPa\"]\n[[surface]]\npath = \"s.tiff\"\n";
    std::fs::write(&m, text).unwrap();
    let out = dir.path().join("out");
    let psd = dir.path().join("psd.csv");
    std::fs::write(&psd, "old").unwrap();
    std::fs::set_permissions(&psd, std::fs::Permissions::from_mode(0o664)).unwrap();
    let bin = crate::common::bin();
    let bin = bin.to_str().unwrap();
    let (m, o, s, p) = (m.to_str().unwrap(), out.to_str().unwrap(), s.to_str().unwrap(), psd.to_str().unwrap());
    let script = format!("umask 022 && {bin} batch {m} -o {o} --quiet && {bin} stats {s} --psd {p}");
    let done = Command::new("bash").args(["-c", &script]).output().unwrap();
    assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    let written: Vec<PathBuf> = walk(&out).into_iter().filter(|p| !p.ends_with(".asperity-lock")).collect();
    assert!(written.iter().any(|p| p.ends_with("pressure.png")) && written.len() > 8, "{written:?}");
    for path in &written {
        assert_eq!(mode(path), 0o644, "{}", path.display());
    }
    assert_eq!(mode(&psd), 0o664, "a file replaced keeps its mode");
}

/// A GSF file of 2 x 2 heights (m) with `title` and the unit `unit`.
fn gsf_with(path: &Path, title: &str, unit: &str) {
    let mut b = format!(
        "Gwyddion Simple Field 1.0\nXRes = 2\nYRes = 2\nXReal = 2e-6\nYReal = 2e-6\nXYUnits = m\nTitle = {title}\nZUnits = {unit}\n"
    )
    .into_bytes();
    b.push(0);
    while b.len() % 4 != 0 {
        b.push(0);
    }
    for v in [0f32, 1e-7, 2e-7, 0.0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(path, b).unwrap();
}

#[test]
fn no_byte_of_an_input_file_reaches_the_terminal_raw() {
    let dir = tempfile::tempdir().unwrap();
    let raw = |o: &Output| o.stdout.iter().chain(&o.stderr).any(|&b| b == 0x1b || b == 0x07);
    let named = dir.path().join("named.gsf");
    gsf_with(&named, "\x1b]0;pwned\x07\x1b[2J", "m");
    for args in [vec!["info"], vec!["info", "--json"], vec!["stats"]] {
        let mut args = args.clone();
        args.push(named.to_str().unwrap());
        let o = run(&args);
        assert!(o.status.success() && !raw(&o), "{args:?}: {}", String::from_utf8_lossy(&o.stdout));
    }
    let o = run(&["info", named.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("\\x1b]0;pwned\\x07\\x1b[2J"));
    // A unit the reader quotes in its error; a channel asked for that is not
    // there (the error lists the file's names).
    let unit = dir.path().join("unit.gsf");
    gsf_with(&unit, "t", "\x1b[2J\x1b[31m");
    let o = solve(&unit, &[]);
    refused(&o, 1, &["unit.gsf", "\\x1b[2J\\x1b[31m"]);
    assert!(!raw(&o));
    let o = solve(&named, &["--channel", "none"]);
    assert!(!raw(&o), "{}", String::from_utf8_lossy(&o.stderr));
    // A surface name in a manifest, in the table and messages of a batch.
    let m = dir.path().join("m.toml");
    let text = "[material]\nmodulus = \"100GPa\"\n[loads]\npressures = [\"1MPa\"]\n[[surface]]\npath = \"named.gsf\"\nname = \"\\u001b[31mred\"\n[[surface]]\npath = \"unit.gsf\"\nname = \"u\\u0007\"\n";
    std::fs::write(&m, text).unwrap();
    let o = run(&["batch", m.to_str().unwrap(), "--quiet", "-o", dir.path().join("out").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!raw(&o), "{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("\\x1b[31mred"));
}

#[test]
fn grids_whose_number_of_points_overflows_are_refused_never_an_abort() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("g.tiff");
    for grid in ["4294967296", "3074457345618258603x6", "18446744073709551615", "65536x65536"] {
        let o = run(&["generate", "-o", out.to_str().unwrap(), "--grid", grid]);
        refused(&o, 2, &["--grid", "at most 2^28 points"]);
    }
    for shape in [["--shape", "sphere", "--radius", "1mm"], ["--shape", "punch", "--flat-radius", "10um"]] {
        let mut args = vec!["generate", "-o", out.to_str().unwrap(), "--grid", "4294967296x4294967297"];
        args.extend(shape);
        refused(&run(&args), 2, &["at most 2^28 points"]);
    }
    assert!(!out.exists());
}

#[test]
fn absurd_numbers_are_refused_or_answered_finitely_never_converged_on_nan() {
    let dir = tempfile::tempdir().unwrap();
    for (name, value) in [("lowest", "-1.797e308"), ("huge", "1e200"), ("minus", "-1e200")] {
        let path = dir.path().join(format!("{name}.txt"));
        std::fs::write(&path, format!("# Value units: m\n0 1e-7 2e-7\n1e-7 {value} 0\n0 1e-7 3e-8\n")).unwrap();
        refused(&solve(&path, &[]), 1, &[&format!("{name}.txt"), "row 1, column 1", "overflow"]);
        refused(&run(&["stats", path.to_str().unwrap(), "--pixel-size", "1um"]), 1, &["overflow"]);
    }
    let s = dir.path().join("s.tiff");
    generate(&s, 32, 9);
    let approach = |w: &str, extra: &[&str]| {
        let mut args =
            vec!["solve", s.to_str().unwrap(), "--pixel-size", "1um", "--modulus", "100GPa", "--approach", w];
        args.extend_from_slice(extra);
        run(&args)
    };
    refused(&approach("1e300m", &[]), 2, &["--approach", "overflow a double"]);
    refused(&solve(&s, &["--pressure", "1e300Pa"]), 2, &["--pressure", "overflow a double"]);
    refused(&solve(&s, &["--stress", "1e300m", "--nu", "0.3"]), 2, &["--stress", "1000 times the larger side"]);
    // Large but within a double: an answer whose every number is finite.
    for extra in [vec!["--approach", "1e100m"], vec!["--stress", "10mm", "--nu", "0.3", "--periodic"]] {
        let mut args = extra.clone();
        args.push("--json");
        let o = if extra[0] == "--approach" { approach(extra[1], &["--json"]) } else { solve(&s, &args) };
        assert!(o.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&o.stderr));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        let case = &v["cases"][0];
        for field in ["mean_pressure_pa", "load_n", "approach_m", "area_fraction", "error", "residual", "mean_gap_m"] {
            assert!(case[field].as_f64().is_some_and(f64::is_finite), "{extra:?}: {field} = {}", case[field]);
        }
        if extra[0] == "--stress" {
            assert!(case["max_von_mises_pa"].as_f64().is_some_and(f64::is_finite), "{case}");
        }
    }
}

#[test]
fn messages_say_what_is_wrong_once_and_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    // A zero width is said, not taken for a missing pixel size.
    let zero = dir.path().join("zero.txt");
    std::fs::write(&zero, "# Width: 0 um\n# Height: 5 um\n# Value units: nm\n1 2 3\n4 5 6\n").unwrap();
    refused(
        &run(&["stats", zero.to_str().unwrap()]),
        1,
        &["zero.txt: line 1: header Width: '0 um': the width is zero"],
    );
    // Every wrong --range is a wrong flag value: one exit code.
    let s = dir.path().join("s.tiff");
    generate(&s, 16, 2);
    let out = dir.path().join("r.png");
    for range in ["nan:1", "5:1", "1:inf", "x", "1um:5Pa", "a:b"] {
        let o = run(&["render", s.to_str().unwrap(), "-o", out.to_str().unwrap(), "--range", range]);
        assert_eq!(o.status.code(), Some(2), "--range {range}: {}", String::from_utf8_lossy(&o.stderr));
    }
    // Bodies without compliance: no unit of Pa on 1/E*.
    let o = run(&[
        "solve",
        s.to_str().unwrap(),
        "--e1",
        "100GPa",
        "--nu1",
        "-1",
        "--e2",
        "inf",
        "--nu2",
        "0.3",
        "--pressure",
        "1MPa",
    ]);
    refused(&o, 2, &["1/E*", "1/Pa", "infinitely stiff"]);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("got 0 Pa"));
    // A batch names a failed surface's path once; a newline in a surface's
    // name keeps the comment of its curve on one line.
    let m = dir.path().join("m.toml");
    let text = "[material]\nmodulus = \"100GPa\"\n[loads]\npressures = [\"10MPa\"]\n[[surface]]\npath = \"nope.tiff\"\n\
                [[surface]]\npath = \"s.tiff\"\nname = \"two\\nlines\"\n";
    std::fs::write(&m, text).unwrap();
    let results = dir.path().join("out");
    let o = run(&["batch", m.to_str().unwrap(), "-o", results.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(1));
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    for line in stdout.lines().chain(stderr.lines()).filter(|l| l.contains("No such file")) {
        assert_eq!(line.matches("nope.tiff").count(), 1, "{line}");
    }
    let curve = std::fs::read_dir(results.join("curves")).unwrap().next().unwrap().unwrap().path();
    let text = std::fs::read_to_string(curve).unwrap();
    assert!(text.starts_with("# load-area curve of two\\x0alines: E* = "), "{text}");
    assert!(text.lines().nth(1).unwrap().starts_with("mean_pressure_pa,"), "{text}");
}
