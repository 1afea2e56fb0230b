//! `asperity render`: a picture of any surface or map asperity reads.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use asperity::export::PictureFormat;
use asperity::export::maps::{FieldStyle, field_map};
use asperity::export::plots::{Axis, Plot, Series, Unit, palette, to_canvas, to_svg};
use asperity::export::scale::Colormap;
use asperity::io::{Quantity, write_atomically};
use asperity::prepare::{LoadedAny, LoadedProfile, load_any};
use asperity::surface::Level;
use asperity::units::{Dimension, parse_quantity};

use super::input::{InputArgs, warn};
use super::{Outcome, usage};

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// A surface, a map (pressure.tiff, gap.tiff, displacement.tiff) or a profile in any format asperity reads;
    /// a profile is drawn as a line plot.
    pub file: PathBuf,
    #[command(flatten)]
    pub input: InputArgs,
    /// The picture to write, in the format its extension names: .png (PNG) or .svg (SVG; a map
    /// is embedded in it as PNG, the colour bar, scale bar and text drawn as vectors).
    #[arg(short = 'o', long = "out", value_name = "OUT.png|OUT.svg", value_parser = picture_file)]
    pub out: PathBuf,
    /// Longer side of the drawn map in pixels, 16 to 8192 [default: the grid scaled by a whole
    /// factor: enlarged within 400 pixels, or reduced to within 1024].
    #[arg(long, value_name = "PIXELS", value_parser = super::map_size)]
    pub map_size: Option<u32>,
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

/// clap value parser for `--out`: a file whose extension names a format
/// asperity draws, checked before anything is read or written.
fn picture_file(text: &str) -> Result<PathBuf, String> {
    let path = super::output_file(text)?;
    PictureFormat::of(&path)?;
    Ok(path)
}

/// `--range MIN:MAX` read by `parse` (each end): finite, MIN below MAX, and
/// MIN above 0 with `--log`. Every way it can be wrong is a wrong flag
/// value, one exit code (2): a text that is not MIN:MAX, an end that does
/// not parse or is not finite (`nan:1`), ends in the wrong order (`5:1`).
fn colour_range(text: &str, log: bool, parse: impl Fn(&str) -> Result<f64>) -> Result<(f64, f64)> {
    let (lo, hi) = text.split_once(':').ok_or_else(|| usage(format!("--range '{text}' is not MIN:MAX")))?;
    let end = |which: &str, t: &str| -> Result<f64> {
        match parse(t) {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(v) => Err(usage(format!("--range {which} '{t}' is {v}, not a finite number"))),
            Err(e) => Err(usage(format!("--range {which} '{t}': {e:#}"))),
        }
    };
    let (lo, hi) = (end("minimum", lo)?, end("maximum", hi)?);
    if hi <= lo || (log && lo <= 0.0) {
        return Err(usage(format!(
            "--range {text}: need MIN < MAX{}",
            if log { ", and MIN > 0 with --log" } else { "" }
        )));
    }
    Ok((lo, hi))
}

/// The format of `--out`, which its parser checked.
fn format_of(args: &RenderArgs) -> PictureFormat {
    PictureFormat::of(&args.out).expect("--out is checked by its parser")
}

pub fn run(args: RenderArgs) -> Result<Outcome> {
    let loaded = match load_any(&args.file, &args.input.overrides(), &args.input.read_options(), args.level)? {
        LoadedAny::Map(map) => map,
        LoadedAny::Profile(profile) => return render_profile(&args, profile),
    };
    warn(&loaded.warnings);
    let dimension = match loaded.quantity {
        Quantity::Length | Quantity::Gap | Quantity::Displacement => Some(Dimension::Length),
        Quantity::Pressure => Some(Dimension::Pressure),
        Quantity::Other => None,
    };
    let parse = |text: &str| -> Result<f64> {
        match dimension {
            Some(d) => Ok(parse_quantity(text, d)?),
            None => text.trim().parse::<f64>().with_context(|| format!("'{text}' is not a number")),
        }
    };
    let range = args.range.as_deref().map(|text| colour_range(text, args.log, parse)).transpose()?;
    let surface = &loaded.surface;
    let g = surface.grid();
    let what = match loaded.quantity {
        Quantity::Length => "heights",
        Quantity::Gap => "gap",
        Quantity::Displacement => "elastic deflection",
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
        unit: match loaded.quantity {
            Quantity::Other => loaded.unit.clone().unwrap_or_default(),
            q => q.unit().to_string(),
        },
        title: vec![
            format!("{name}: {what}"),
            format!("{} x {} points, levelling {}, {} undefined", g.nx, g.ny, args.level, surface.undefined_points()),
        ],
        map_size: args.map_size,
    };
    let picture = field_map(surface.heights(), g.dx, &style);
    let bytes = match format_of(&args) {
        PictureFormat::Png => picture.png(),
        PictureFormat::Svg => picture.svg().into_bytes(),
    };
    write_atomically(&args.out, &bytes).with_context(|| format!("writing {}", args.out.display()))?;
    println!("{}: {} x {} px", args.out.display(), picture.canvas.image.width(), picture.canvas.image.height());
    Ok(Outcome::Success)
}

/// A profile as a line plot of its heights along x.
fn render_profile(args: &RenderArgs, loaded: LoadedProfile) -> Result<Outcome> {
    warn(&loaded.warnings);
    if args.colormap.is_some() || args.log || args.map_size.is_some() {
        return Err(usage(format!(
            "--colormap, --log and --map-size draw maps; {} holds a profile, drawn as a line",
            args.file.display()
        )));
    }
    let p = &loaded.profile;
    let heights = loaded.quantity == Quantity::Length;
    // Heights carry SI prefixes on their ticks; another channel's values are
    // plain numbers in the unit the file states.
    let y_axis = |range| match (heights, loaded.unit.clone()) {
        (true, _) => Axis { quantity: "height".into(), unit: Unit::Prefixed("m".into()), log: false, range },
        (false, Some(u)) if !u.is_empty() => {
            Axis { quantity: loaded.channel.clone(), unit: Unit::Stated(u), log: false, range }
        }
        (false, _) => Axis { quantity: loaded.channel.clone(), unit: Unit::None, log: false, range },
    };
    let parse = |t: &str| -> Result<f64> {
        if heights {
            Ok(parse_quantity(t, Dimension::Length)?)
        } else {
            t.trim().parse::<f64>().with_context(|| format!("'{t}' is not a number"))
        }
    };
    let range = args.range.as_deref().map(|text| colour_range(text, false, parse)).transpose()?;
    let name =
        args.file.file_name().map_or_else(|| args.file.display().to_string(), |n| n.to_string_lossy().to_string());
    let plot = Plot::single(
        format!("{name}: profile '{}', {} points, levelling {}", loaded.channel, p.heights().len(), args.level),
        Axis { quantity: "x".into(), unit: Unit::Prefixed("m".into()), log: false, range: None },
        y_axis(range),
        vec![Series {
            label: loaded.channel.clone(),
            points: p.heights().iter().enumerate().map(|(i, &h)| (i as f64 * p.dx(), h)).collect(),
            colour: palette(0),
            dashed: false,
            markers: false,
        }],
    );
    let bytes = match format_of(args) {
        PictureFormat::Png => to_canvas(&plot).png(),
        PictureFormat::Svg => to_svg(&plot).into_bytes(),
    };
    write_atomically(&args.out, &bytes).with_context(|| format!("writing {}", args.out.display()))?;
    println!("{}: profile of {} points", args.out.display(), p.heights().len());
    Ok(Outcome::Success)
}
