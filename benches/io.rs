//! `cargo bench --bench io`: reading a 10 MB ASCII matrix (the aim: well
//! under 2 s) and a float TIFF of the same heights, and every reader on a
//! shared sample of its format (`../shared/samples`, or
//! `$ASPERITY_SHARED/samples`; skipped without them): detection, the header
//! and the channel decoded, as `io::read_height_map` does for a command.
//! `examples/read_cost` measures 100 MB scans and their peak memory.

use asperity::io::{ReadOptions, read_bytes, read_height_map, write_float_tiff};
use asperity::surface::synthetic::{SelfAffine, self_affine};
use divan::Bencher;

fn main() {
    divan::main();
}

/// About 10 MB of text: 900 x 900 heights of 13 characters each.
fn ascii_10mb() -> Vec<u8> {
    let z = self_affine(&SelfAffine::square(900, 0.8, 3)) * 1e-7;
    let mut s = String::from("# Width: 90 um\n# Height: 90 um\n# Value units: m\n");
    for row in z.rows() {
        let line: Vec<String> = row.iter().map(|v| format!("{v:.6e}")).collect();
        s.push_str(&line.join("\t"));
        s.push('\n');
    }
    s.into_bytes()
}

#[divan::bench(sample_count = 10)]
fn ascii_matrix_10mb(bencher: Bencher) {
    let bytes = ascii_10mb();
    assert!(bytes.len() > 10_000_000, "{} bytes", bytes.len());
    bencher.bench_local(|| read_bytes(&bytes, &ReadOptions::default()).unwrap());
}

#[divan::bench(sample_count = 10)]
fn float_tiff_800(bencher: Bencher) {
    let z = self_affine(&SelfAffine::square(800, 0.8, 3)) * 1e-7;
    let mut buf = std::io::Cursor::new(Vec::new());
    write_float_tiff(&mut buf, &z, Some((1e-7, 1e-7))).unwrap();
    let bytes = buf.into_inner();
    bencher.bench_local(|| read_bytes(&bytes, &ReadOptions::default()).unwrap());
}

/// One sample file of each format, read from the shared folder.
const SAMPLES: &[&str] = &[
    "ST__sur-2.sur",
    "ST__di-5.di",
    "gwyfile__test.gwy",
    "ST__opd-1.opd",
    "ST__spot_1-1000nm.ibw",
    "ST__nid-1.nid",
    "ST__stp-1.stp",
    "ST__frt-1.frt",
    "ST__plu-1.plu",
    "ST__metropro-1.dat",
    "ST__sdf-1.sdf",
    "ST__al3d-1.al3d",
    "ST__mi-1.mi",
    "ST__bcrf-1.bcrf",
    "ST__tmd-1.tmd",
    "ST__nc-1.nc",
    "ST__example_ps.tiff",
    "x3ptools__sample-land_6ef46c1.x3p",
    "ST__matrix-2.txt",
    "ST__xy-4.txt",
];

fn samples_dir() -> std::path::PathBuf {
    std::env::var_os("ASPERITY_SHARED")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared"))
        .join("samples")
}

#[divan::bench(args = SAMPLES, sample_count = 10)]
fn shared_sample(bencher: Bencher, file: &str) {
    let path = samples_dir().join(file);
    if !path.is_file() {
        eprintln!("skipping {file}: not found at {}", path.display());
        bencher.bench_local(|| ());
        return;
    }
    bencher.bench_local(|| read_height_map(&path, &ReadOptions::default()).unwrap());
}
