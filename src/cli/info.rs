//! `asperity info`: what a file holds: its format, its channels (name, unit,
//! grid, size) and the instrument metadata the reader found.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde::Serialize;

use asperity::io::{Quantity, ReadOptions, SampleSource, read_scan};
use asperity::units::format_length;

use super::Outcome;

#[derive(Args, Debug)]
pub struct InfoArgs {
    /// A file in any format asperity reads (detected from the content).
    pub file: PathBuf,
    /// Page of a multi-page TIFF, from 0.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub page: usize,
    /// Print one JSON document on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The JSON document of `asperity info --json`.
#[derive(Serialize)]
struct Report {
    version: &'static str,
    file: String,
    format: String,
    format_name: String,
    channels: Vec<ChannelReport>,
    metadata: Vec<Entry>,
    notes: Vec<String>,
    warnings: Vec<String>,
}

#[derive(Serialize)]
struct ChannelReport {
    index: usize,
    name: String,
    /// `length`, `pressure` or `other`.
    quantity: &'static str,
    unit: Option<String>,
    /// Metres (pascals) per stored value, where the file states the unit.
    value_scale: Option<f64>,
    nx: usize,
    ny: usize,
    profile: bool,
    pixel_size_m: Option<[f64; 2]>,
    size_m: Option<[f64; 2]>,
    undefined_points: usize,
    /// The channel commands use without `--channel`.
    default: bool,
}

#[derive(Serialize)]
struct Entry {
    key: String,
    value: String,
}

pub fn run(args: InfoArgs) -> Result<Outcome> {
    let scan = read_scan(&args.file, &ReadOptions { page: args.page, channel: None })?;
    let default = scan.default_channel();
    let mut channels = Vec::new();
    for (index, c) in scan.channels.iter().enumerate() {
        let (nx, ny) = c.points();
        // Decoded one at a time, only to count the undefined points.
        let values = c
            .clone()
            .values(SampleSource::File(&args.file))
            .map_err(|problem| asperity::io::ReadError { path: args.file.clone(), problem })?;
        let size =
            c.pixel_size.map(|(dx, dy)| if ny == 1 { [nx as f64 * dx, 0.0] } else { [nx as f64 * dx, ny as f64 * dy] });
        channels.push(ChannelReport {
            index,
            name: c.name.clone(),
            quantity: match c.quantity {
                Quantity::Length => "length",
                Quantity::Pressure => "pressure",
                Quantity::Gap => "gap",
                Quantity::Displacement => "displacement",
                Quantity::Other => "other",
            },
            unit: c.unit.clone(),
            value_scale: c.value_scale,
            nx,
            ny,
            profile: c.is_profile(),
            pixel_size_m: c.pixel_size.map(|(dx, dy)| [dx, if ny == 1 { 0.0 } else { dy }]),
            size_m: size,
            undefined_points: values.iter().filter(|v| v.is_nan()).count(),
            default: index == default,
        });
    }
    let report = Report {
        version: asperity::VERSION,
        file: args.file.display().to_string(),
        format: scan.format.to_string(),
        format_name: scan.format.name().to_string(),
        channels,
        metadata: scan.metadata.iter().map(|(k, v)| Entry { key: k.clone(), value: v.clone() }).collect(),
        notes: scan.notes.clone(),
        warnings: scan.warnings.clone(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
    }
    Ok(Outcome::Success)
}

fn print_table(r: &Report) {
    println!("file      {}", r.file);
    println!("format    {} ({})", r.format_name, r.format);
    println!();
    println!(
        "{:>3}  {:<32} {:<8} {:>11}  {:<26} {:<26} {:>9}",
        "#", "channel", "unit", "points", "pixel", "size", "undefined"
    );
    for c in &r.channels {
        let points = if c.profile { format!("{}", c.nx) } else { format!("{} x {}", c.nx, c.ny) };
        let pixel = match c.pixel_size_m {
            Some([dx, _]) if c.profile => format_length(dx),
            Some([dx, dy]) => format!("{} x {}", format_length(dx), format_length(dy)),
            None => "not stated".into(),
        };
        let size = match c.size_m {
            Some([lx, _]) if c.profile => format_length(lx),
            Some([lx, ly]) => format!("{} x {}", format_length(lx), format_length(ly)),
            None => "not stated".into(),
        };
        let unit = c.unit.clone().unwrap_or_else(|| "not stated".into());
        let mark = if c.default { "*" } else { " " };
        println!(
            "{:>2}{mark}  {:<32} {:<8} {:>11}  {:<26} {:<26} {:>9}",
            c.index, c.name, unit, points, pixel, size, c.undefined_points
        );
    }
    println!("(* the channel used without --channel)");
    if !r.metadata.is_empty() {
        println!();
        for e in &r.metadata {
            println!("{:<32} {}", e.key, e.value);
        }
    }
    for n in &r.notes {
        println!("note: {n}");
    }
    for w in &r.warnings {
        println!("warning: {w}");
    }
}
