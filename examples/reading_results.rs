//! The measured tables of docs/reading-results.md: how the contact area of
//! one rough surface depends on the resolution and the size of the scan, and
//! the small-load law `A/A0 = kappa p / (E* Sdq)`.
//!
//! One self-affine surface as `asperity generate --grid 512 --pixel-size
//! 0.2um --hurst 0.8 --rms-slope 0.1 --seed 3` makes it (heights rounded to
//! float32 as the TIFF stores them), then:
//! - resolution: every point, every second and every fourth (same scan size),
//!   non-periodic, E* = 100 GPa, p_max = 3 GPa, 10 and 100 MPa;
//! - scan size: the central half and quarter (same pixel size), same loads;
//! - the kappa law: the whole surface, periodic and elastic, 1 MPa to 300 MPa.
//!
//! `cargo run --release --example reading_results`

use asperity::contact::Contact;
use asperity::summary::CaseSummary;
use asperity::surface::synthetic::{SelfAffine, self_affine, with_rms_slope};
use asperity::surface::{Level, Surface};
use ndarray::{Array2, s};

const N: usize = 512;
const DX: f64 = 0.2e-6;
const MODULUS: f64 = 100e9;
const PMAX: f64 = 3e9;

fn heights() -> Array2<f64> {
    let params = SelfAffine { nx: N, ny: N, hurst: 0.8, rolloff_waves: 2.0, cutoff_waves: N as f64 / 4.0, seed: 3 };
    with_rms_slope(self_affine(&params), DX, DX, 0.1).mapv(|v| v as f32 as f64)
}

/// The capped, non-periodic cases of `z` (pixel `dx`) at 10 and 100 MPa,
/// plane levelled as `asperity solve` does by default.
fn capped(z: Array2<f64>, dx: f64) -> Vec<CaseSummary> {
    let surface = Surface::new(z, dx, dx).unwrap().level(Level::Plane).unwrap().surface;
    let mut contact = Contact::new(&surface).modulus(MODULUS).pmax(PMAX).build().unwrap();
    contact.curve(&[10e6, 100e6]).unwrap().iter().map(|s| contact.summary(s)).collect()
}

fn row(what: &str, points: usize, dx: f64, cases: &[CaseSummary]) {
    for c in cases {
        println!(
            "| {what} | {points}^2 | {:.1} um | {:.1} um | {:.4} | {:.0} MPa | {:.5} | {:.3} | {:.2} | {} |",
            dx * 1e6,
            points as f64 * dx * 1e6,
            c.sdq,
            c.mean_pressure_pa / 1e6,
            c.area_fraction,
            c.plastic_fraction,
            c.kappa,
            c.edge_contact_nodes
        );
    }
}

fn main() {
    let z = heights();
    println!("Resolution and scan size (non-periodic, E* = 100 GPa, p_max = 3 GPa):\n");
    println!("| surface | points | pixel | scan | Sdq | p | A/A0 | plastic | kappa | edge nodes |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for step in [1, 2, 4] {
        let coarse = z.slice(s![..;step, ..;step]).to_owned();
        let what = if step == 1 { "every point".to_string() } else { format!("every {step}th point") };
        row(&what, N / step, DX * step as f64, &capped(coarse, DX * step as f64));
    }
    for part in [2, 4] {
        let (a, b) = (N / 2 - N / (2 * part), N / 2 + N / (2 * part));
        let crop = z.slice(s![a..b, a..b]).to_owned();
        row(&format!("central 1/{part} of the side"), N / part, DX, &capped(crop, DX));
    }

    println!("\nThe small-load law (periodic, elastic, mean levelling):\n");
    println!("| p | contact nodes | A/A0 | p / (E* Sdq) | kappa |");
    println!("|---|---|---|---|---|");
    let surface = Surface::new(z, DX, DX).unwrap().level(Level::Mean).unwrap().surface;
    let mut contact = Contact::new(&surface).modulus(MODULUS).periodic(true).build().unwrap();
    for s in contact.curve(&[1e6, 3e6, 10e6, 30e6, 100e6, 300e6]).unwrap() {
        let c = contact.summary(&s);
        println!(
            "| {:.0} MPa | {} | {:.5} | {:.1e} | {:.2} |",
            c.mean_pressure_pa / 1e6,
            c.contact_nodes,
            c.area_fraction,
            c.reduced_pressure,
            c.kappa
        );
    }
}
