//! `asperity stats`: ISO 25178-2 parameters of a surface, and its PSD.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;

use asperity::batch::write_atomically;
use asperity::surface::Level;
use asperity::units::format_length;

use super::Outcome;
use super::input::{InputArgs, load};

#[derive(Args, Debug)]
pub struct StatsArgs {
    /// Height map: TIFF, ASCII matrix, XYZ list, GSF or X3P (format detected from the content).
    pub surface: PathBuf,
    #[command(flatten)]
    pub input: InputArgs,
    /// Levelling before the statistics: none, mean, plane or quadratic.
    #[arg(long, value_name = "MODE", default_value = "plane")]
    pub level: Level,
    /// Print one JSON document on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write the power spectral densities (radial 2-D and 1-D along x) to this CSV file.
    #[arg(long, value_name = "FILE")]
    pub psd: Option<PathBuf>,
    /// Treat the surface as periodic for the PSD (no window).
    #[arg(long)]
    pub periodic: bool,
}

/// The JSON document of `asperity stats --json`.
#[derive(Serialize)]
struct Report {
    surface: String,
    format: String,
    nx: usize,
    ny: usize,
    pixel_size_m: [f64; 2],
    size_m: [f64; 2],
    pixel_size_source: String,
    height_scale_source: String,
    undefined_points: usize,
    levelling: String,
    sa_m: f64,
    sq_m: f64,
    sp_m: f64,
    sv_m: f64,
    sz_m: f64,
    ssk: f64,
    sku: f64,
    sdq: f64,
    sdr: f64,
}

pub fn run(args: StatsArgs) -> Result<Outcome> {
    let loaded = load(&args.surface, &args.input, args.level)?;
    let surface = &loaded.surface;
    let grid = surface.grid();
    let st = surface.stats();
    let m = st.moments;
    let report = Report {
        surface: args.surface.display().to_string(),
        format: loaded.format.to_string(),
        nx: grid.nx,
        ny: grid.ny,
        pixel_size_m: [grid.dx, grid.dy],
        size_m: [grid.size().0, grid.size().1],
        pixel_size_source: loaded.pixel_source.to_string(),
        height_scale_source: loaded.height_source.to_string(),
        undefined_points: surface.undefined_points(),
        levelling: args.level.to_string(),
        sa_m: m.sa,
        sq_m: m.sq,
        sp_m: m.sp,
        sv_m: m.sv,
        sz_m: m.sz,
        ssk: m.ssk,
        sku: m.sku,
        sdq: st.slopes.sdq,
        sdr: st.slopes.sdr,
    };
    if let Some(path) = &args.psd {
        write_psd(path, &args.surface, surface, args.periodic)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
    }
    Ok(Outcome::Success)
}

fn write_psd(path: &Path, source: &Path, surface: &asperity::surface::Surface, periodic: bool) -> Result<()> {
    let holes = surface.undefined_points();
    let filled = if holes > 0 { surface.filled().context("filling holes for the PSD")? } else { surface.clone() };
    let s = filled.spectrum(periodic);
    let mut text = String::new();
    text.push_str(&format!("# power spectral density of {}\n", source.display()));
    text.push_str(
        "# q: wavevector (1/m); c2d: radial average of the 2-D PSD |h_hat|^2/(Lx Ly) (m^4), modes: Fourier modes in its ring; \
         c1d_x: 1-D PSD along x |dx sum h exp(-iqx)|^2/Lx averaged over rows (m^3)\n",
    );
    text.push_str(&format!(
        "# {}; {}\n",
        if s.windowed { "Hann window (non-periodic surface)" } else { "no window (periodic surface)" },
        if holes > 0 {
            format!("{holes} undefined points filled by Laplace interpolation")
        } else {
            "no undefined points".into()
        }
    ));
    text.push_str("q_per_m,c2d_m4,modes,c1d_x_m3\n");
    for k in 0..s.q.len() {
        let c2d = if s.c2d[k].is_finite() { format!("{:e}", s.c2d[k]) } else { String::new() };
        text.push_str(&format!("{:e},{c2d},{},{:e}\n", s.q[k], s.modes[k], s.c1d_x[k]));
    }
    write_atomically(path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))
}

fn print_table(r: &Report) {
    println!(
        "surface   {} ({}, {} x {} points, pixel {} x {}, size {} x {})",
        r.surface,
        r.format,
        r.nx,
        r.ny,
        format_length(r.pixel_size_m[0]),
        format_length(r.pixel_size_m[1]),
        format_length(r.size_m[0]),
        format_length(r.size_m[1])
    );
    println!("          levelling {}, {} undefined points", r.levelling, r.undefined_points);
    println!();
    for (name, value) in [("Sa", r.sa_m), ("Sq", r.sq_m), ("Sp", r.sp_m), ("Sv", r.sv_m), ("Sz", r.sz_m)] {
        println!("{name:>4}  {}", format_length(value));
    }
    println!("{:>4}  {:.4}", "Ssk", r.ssk);
    println!("{:>4}  {:.4}", "Sku", r.sku);
    println!("{:>4}  {:.5}", "Sdq", r.sdq);
    println!("{:>4}  {:.5} ({:.3} %)", "Sdr", r.sdr, 100.0 * r.sdr);
}
