//! What reading a large scan costs: wall time and peak memory against the
//! decoded map, for files of about 100 MB in each format asperity can write.
//!
//! `cargo run --release --example read_cost [MB]` writes the files to a
//! temporary folder, then reads each one in a child process of its own (so
//! that each peak is its own) with `io::read_height_map`, the path every
//! command takes, and prints one row per format: file size, decoded map
//! (8 bytes a point), seconds, and the peak resident memory the read added
//! over the process before it, as a multiple of the decoded map. The aims:
//! under a second, and a peak below twice the decoded map.

use std::path::Path;
use std::time::Instant;

use asperity::io::{ReadOptions, read_height_map, write_float_tiff, write_gsf, write_netcdf};
use ndarray::Array2;

/// Resident memory now and at its peak (kB), from /proc/self/status.
fn memory_kb() -> (u64, u64) {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |key: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(key))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            .unwrap_or(0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

/// The child: reads one file, prints `seconds peak_added_kb points`.
fn read_one(path: &Path) {
    let (before, _) = memory_kb();
    let start = Instant::now();
    let map = read_height_map(path, &ReadOptions::default()).expect("the file reads");
    let seconds = start.elapsed().as_secs_f64();
    let (_, peak) = memory_kb();
    println!("{seconds} {} {}", peak.saturating_sub(before), map.values.len());
}

/// A binary SDF file of `nx x ny` int16 counts (ISO 25178-71: the 81-byte
/// header, then the points x fastest).
fn sdf_int16(nx: usize, ny: usize) -> Vec<u8> {
    let mut b = b"bISO-1.0".to_vec();
    b.extend_from_slice(&[b' '; 10]); // manufacturer
    b.extend_from_slice(b"151220261200"); // created
    b.extend_from_slice(b"151220261200"); // modified
    b.extend_from_slice(&(nx as u16).to_le_bytes());
    b.extend_from_slice(&(ny as u16).to_le_bytes());
    for scale in [1e-7f64, 1e-7, 1e-10, 1e-10] {
        b.extend_from_slice(&scale.to_le_bytes()); // x, y, z scale, z resolution
    }
    b.extend_from_slice(&[0, 5, 0]); // no compression, int16, no check
    b.reserve(nx * ny * 2);
    for k in 0..nx * ny {
        b.extend_from_slice(&(((k % 1999) as i16) - 999).to_le_bytes());
    }
    b
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() == 3 && args[1] == "--read" {
        read_one(Path::new(&args[2]));
        return;
    }
    let megabytes: f64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(100.0);
    let dir = tempfile::tempdir().expect("a temporary folder");
    // float32 files: 4 bytes a point.
    let n = ((megabytes * 1e6 / 4.0).sqrt()) as usize;
    let z = Array2::from_shape_fn((n, n), |(i, j)| 1e-7 * ((i as f64 * 0.013).sin() + (j as f64 * 0.007).cos()));
    let mut files = Vec::new();
    let gsf = dir.path().join("scan.gsf");
    write_gsf(std::io::BufWriter::new(std::fs::File::create(&gsf).unwrap()), &z, 1e-7, 1e-7).unwrap();
    files.push(("GSF (float32)", gsf));
    let tiff = dir.path().join("scan.tiff");
    write_float_tiff(std::io::BufWriter::new(std::fs::File::create(&tiff).unwrap()), &z, Some((1e-7, 1e-7))).unwrap();
    files.push(("TIFF (float32)", tiff));
    drop(z);
    // float64, stored x-major (column after column of the map).
    let n = ((megabytes * 1e6 / 8.0).sqrt()) as usize;
    let z = Array2::from_shape_fn((n, n), |(i, j)| 1e-7 * ((i as f64 * 0.013).sin() + (j as f64 * 0.007).cos()));
    let nc = dir.path().join("scan.nc");
    write_netcdf(std::io::BufWriter::new(std::fs::File::create(&nc).unwrap()), &z, 1e-7, 1e-7).unwrap();
    files.push(("NetCDF (float64)", nc));
    drop(z);
    // int16 counts in a binary ISO 25178-71 SDF file.
    let n = ((megabytes * 1e6 / 2.0).sqrt()) as usize;
    let sdf = dir.path().join("scan.sdf");
    std::fs::write(&sdf, sdf_int16(n, n)).unwrap();
    files.push(("SDF (int16)", sdf));

    println!("{:<18} {:>10} {:>12} {:>9} {:>14}", "format", "file (MB)", "decoded (MB)", "seconds", "peak / decoded");
    let me = std::env::current_exe().expect("this program");
    for (name, path) in files {
        let size = std::fs::metadata(&path).unwrap().len() as f64 / 1e6;
        let out = std::process::Command::new(&me).arg("--read").arg(&path).output().expect("the child runs");
        let text = String::from_utf8_lossy(&out.stdout);
        let v: Vec<f64> = text.split_whitespace().filter_map(|t| t.parse().ok()).collect();
        if v.len() != 3 {
            println!("{name:<18} failed: {}", String::from_utf8_lossy(&out.stderr));
            continue;
        }
        let decoded = v[2] * 8.0 / 1e6;
        println!("{name:<18} {size:>10.1} {decoded:>12.1} {:>9.3} {:>14.2}", v[0], v[1] * 1e3 / 1e6 / decoded);
    }
}
