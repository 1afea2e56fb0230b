//! `asperity render`: a picture of any surface or map asperity reads.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

use asperity::export::maps::{FieldStyle, field_map};
use asperity::export::scale::Colormap;
use asperity::io::{Quantity, write_atomically};
use asperity::prepare::load_levelled;
use asperity::surface::Level;
use asperity::units::{Dimension, parse_quantity};

use super::Outcome;
use super::input::{InputArgs, warn};

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// A surface or a map (pressure.tiff, gap.tiff) in any format asperity reads.
    pub file: PathBuf,
    #[command(flatten)]
    pub input: InputArgs,
    /// The PNG to write.
    #[arg(short = 'o', long = "out", value_name = "OUT.png")]
    pub out: PathBuf,
    /// Colour map: viridis, inferno, magma, plasma, cividis, greys [default: inferno for
    /// pressures, viridis otherwise].
    #[arg(long, value_name = "NAME")]
    pub colormap: Option<Colormap>,
    /// Range of the colour scale, MIN:MAX, with units (0:3GPa, -1um:1um) [default: the data's].
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    pub range: Option<String>,
    /// Logarithmic colour scale (positive values only; others are drawn grey).
    #[arg(long)]
    pub log: bool,
    /// Levelling before rendering.
    #[arg(long, value_name = "MODE", default_value = "none")]
    pub level: Level,
}

pub fn run(args: RenderArgs) -> Result<Outcome> {
    let loaded = load_levelled(&args.file, &args.input.overrides(), args.input.page, args.level)?;
    warn(&loaded.warnings);
    let dimension = match loaded.quantity {
        Quantity::Length => Some(Dimension::Length),
        Quantity::Pressure => Some(Dimension::Pressure),
        Quantity::Other => None,
    };
    let parse = |text: &str| -> Result<f64> {
        match dimension {
            Some(d) => Ok(parse_quantity(text, d)?),
            None => text.trim().parse::<f64>().with_context(|| format!("'{text}' is not a number")),
        }
    };
    let range = match &args.range {
        None => None,
        Some(text) => {
            let (lo, hi) = text.split_once(':').with_context(|| format!("--range '{text}' is not MIN:MAX"))?;
            let lo = parse(lo).with_context(|| format!("--range minimum '{lo}'"))?;
            let hi = parse(hi).with_context(|| format!("--range maximum '{hi}'"))?;
            if hi <= lo || (args.log && lo <= 0.0) {
                bail!("--range {text}: need MIN < MAX{}", if args.log { ", and MIN > 0 with --log" } else { "" });
            }
            Some((lo, hi))
        }
    };
    let surface = &loaded.surface;
    let g = surface.grid();
    let what = match loaded.quantity {
        Quantity::Length => "heights",
        Quantity::Pressure => "pressure",
        Quantity::Other => "values",
    };
    let name =
        args.file.file_name().map_or_else(|| args.file.display().to_string(), |n| n.to_string_lossy().to_string());
    let style = FieldStyle {
        colormap: args.colormap.unwrap_or(if loaded.quantity == Quantity::Pressure {
            Colormap::Inferno
        } else {
            Colormap::Viridis
        }),
        range,
        log: args.log,
        unit: loaded.quantity.unit().to_string(),
        title: vec![
            format!("{name}: {what}"),
            format!("{} x {} points, levelling {}, {} undefined", g.nx, g.ny, args.level, surface.undefined_points()),
        ],
    };
    let picture = field_map(surface.heights(), g.dx, &style);
    write_atomically(&args.out, &picture.canvas.png()).with_context(|| format!("writing {}", args.out.display()))?;
    println!("{}: {} x {} px", args.out.display(), picture.canvas.image.width(), picture.canvas.image.height());
    Ok(Outcome::Success)
}
