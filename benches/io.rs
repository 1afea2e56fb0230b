//! `cargo bench --bench io`: reading a 10 MB ASCII matrix (the aim: well
//! under 2 s) and a float TIFF of the same heights.

use asperity::io::{ReadOptions, read_bytes, write_float_tiff};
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
