//! Writes the example surfaces bundled in `data/` (all generated here, no
//! third-party data): `cargo run --release --example make_data`.
//!
//! * `data/rough-256.tiff`: 256 x 256 self-affine surface, Hurst 0.8, roll-off at
//!   2 waves per width, cut-off at 64 waves, rms slope 0.1 with 0.4 um pixels
//!   (102.4 um wide), float32 heights in metres, seed 2024; the pixel size
//!   and the height unit are stored in the file.
//! * `data/rough-64.txt`: a 64 x 64 surface of the same kind (seed 7, 1 um pixels),
//!   as an ASCII matrix in metres, rows = y, with a Gwyddion-style header
//!   giving its size and height unit.

use asperity::io::write_float_tiff;
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};
use std::io::Write;

fn surface(n: usize, seed: u64, pixel: f64) -> ndarray::Array2<f64> {
    let z = self_affine(&SelfAffine {
        nx: n,
        ny: n,
        hurst: 0.8,
        rolloff_waves: 2.0,
        cutoff_waves: n as f64 / 4.0,
        seed,
    });
    with_rms_slope(z, pixel, pixel, 0.1).mapv(|v| v as f32 as f64)
}

fn main() -> std::io::Result<()> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data");
    std::fs::create_dir_all(&dir)?;
    let z = surface(256, 2024, 0.4e-6);
    write_float_tiff(
        std::fs::File::create(dir.join("rough-256.tiff"))?,
        &z,
        Some((0.4e-6, 0.4e-6)),
    )
    .map_err(std::io::Error::other)?;
    let z = surface(64, 7, 1e-6);
    let mut f = std::io::BufWriter::new(std::fs::File::create(dir.join("rough-64.txt"))?);
    writeln!(f, "# asperity example surface: 64 x 64 points, rows = y")?;
    writeln!(f, "# Width: 64 um")?;
    writeln!(f, "# Height: 64 um")?;
    writeln!(f, "# Value units: m")?;
    for row in z.rows() {
        let line: Vec<String> = row.iter().map(|v| format!("{v:e}")).collect();
        writeln!(f, "{}", line.join(" "))?;
    }
    f.flush()
}
