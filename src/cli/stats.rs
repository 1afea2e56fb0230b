//! `asperity stats`: ISO 25178-2 parameters of a surface, and its PSD.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;

use asperity::batch::write_atomically;
use asperity::io::Quantity;
use asperity::prepare::{LoadedAny, LoadedProfile, not_heights};
use asperity::surface::Level;
use asperity::surface::stats::SurfaceReport;
use asperity::units::format_length;

use super::input::{InputArgs, load};
use super::{Outcome, count};

#[derive(Args, Debug)]
pub struct StatsArgs {
    /// Height map or profile in any format asperity reads (detected from the content).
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
    #[arg(long, value_name = "FILE", value_parser = super::output_file)]
    pub psd: Option<PathBuf>,
    /// Treat the surface as periodic for the PSD (no window).
    #[arg(long)]
    pub periodic: bool,
}

/// The JSON document of `asperity stats --json`: the file, then the
/// library's report of the map (`SurfaceReport`) or profile (`ProfileReport`).
#[derive(Serialize)]
struct Report<T: Serialize> {
    version: &'static str,
    surface: String,
    format: String,
    channel: String,
    pixel_size_source: String,
    height_scale_source: String,
    levelling: String,
    #[serde(flatten)]
    stats: T,
}

pub fn run(args: StatsArgs) -> Result<Outcome> {
    let loaded = match load(&args.surface, &args.input, args.level)? {
        // A gap map is a length field too: its statistics (Sq of the gap,
        // its spectrum) are what flow and sealing studies read.
        LoadedAny::Map(map) if matches!(map.quantity, Quantity::Gap | Quantity::Displacement) => map,
        LoadedAny::Map(map) => map.heights(&args.surface)?,
        LoadedAny::Profile(profile) => return run_profile(&args, profile),
    };
    let surface = &loaded.surface;
    let report = Report {
        version: asperity::VERSION,
        surface: args.surface.display().to_string(),
        format: loaded.format.to_string(),
        channel: loaded.channel.clone(),
        pixel_size_source: loaded.pixel_source.to_string(),
        height_scale_source: loaded.height_source.to_string(),
        levelling: args.level.to_string(),
        stats: surface.report(),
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

fn run_profile(args: &StatsArgs, loaded: LoadedProfile) -> Result<Outcome> {
    if loaded.quantity != Quantity::Length {
        return Err(
            not_heights(&args.surface, loaded.channel, loaded.quantity, loaded.unit, "see asperity info").into()
        );
    }
    if args.psd.is_some() {
        anyhow::bail!("{}: --psd is written for maps; this file holds a profile", args.surface.display());
    }
    // "plane" levels a profile by its least-squares line.
    let levelling = if args.level == Level::Plane { "line".to_string() } else { args.level.to_string() };
    let report = Report {
        version: asperity::VERSION,
        surface: args.surface.display().to_string(),
        format: loaded.format.to_string(),
        channel: loaded.channel.clone(),
        pixel_size_source: loaded.pixel_source.to_string(),
        height_scale_source: loaded.height_source.to_string(),
        levelling,
        stats: loaded.profile.report(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(Outcome::Success);
    }
    println!(
        "profile   {} ({}, channel '{}', {} points, spacing {}, length {})",
        report.surface,
        report.format,
        report.channel,
        report.stats.nx,
        format_length(report.stats.pixel_size_m[0]),
        format_length(report.stats.size_m[0])
    );
    println!(
        "          levelling {}, {}",
        report.levelling,
        count(report.stats.undefined_points, "undefined point", "undefined points")
    );
    println!();
    for (name, value) in [
        ("Ra", report.stats.ra_m),
        ("Rq", report.stats.rq_m),
        ("Rp", report.stats.rp_m),
        ("Rv", report.stats.rv_m),
        ("Rz", report.stats.rz_m),
    ] {
        println!("{name:>4}  {}", format_length(value));
    }
    println!("{:>4}  {:.4}", "Rsk", report.stats.rsk);
    println!("{:>4}  {:.4}", "Rku", report.stats.rku);
    println!("{:>4}  {:.5}", "Rdq", report.stats.rdq);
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
    // The error names the file.
    Ok(write_atomically(path, text.as_bytes())?)
}

fn print_table(r: &Report<SurfaceReport>) {
    let t = &r.stats;
    println!(
        "surface   {} ({}, channel '{}', {} x {} points, pixel {} x {}, size {} x {})",
        r.surface,
        r.format,
        r.channel,
        t.nx,
        t.ny,
        format_length(t.pixel_size_m[0]),
        format_length(t.pixel_size_m[1]),
        format_length(t.size_m[0]),
        format_length(t.size_m[1])
    );
    println!("          levelling {}, {} undefined points", r.levelling, t.undefined_points);
    println!();
    for (name, value) in [("Sa", t.sa_m), ("Sq", t.sq_m), ("Sp", t.sp_m), ("Sv", t.sv_m), ("Sz", t.sz_m)] {
        println!("{name:>4}  {}", format_length(value));
    }
    println!("{:>4}  {:.4}", "Ssk", t.ssk);
    println!("{:>4}  {:.4}", "Sku", t.sku);
    println!("{:>4}  {:.5}", "Sdq", t.sdq);
    println!("{:>4}  {:.5} ({:.3} %)", "Sdr", t.sdr, 100.0 * t.sdr);
}
