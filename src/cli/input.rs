//! Flags that say how to read a height map, shared by every command.

use std::path::Path;

use anyhow::Result;
use clap::Args;

use asperity::io::{Overrides, ReadOptions};
use asperity::prepare::{LoadedAny, load_any};
use asperity::surface::Level;
use asperity::units::{Meaning, length_unit_factor};

use super::plausible;

#[derive(Args, Debug, Clone, Default)]
pub struct InputArgs {
    /// Pixel size (square pixels), e.g. 0.39um; overrides the file's.
    #[arg(long, value_name = "LEN", value_parser = plausible(Meaning::PIXEL_SIZE), allow_hyphen_values = true)]
    pub pixel_size: Option<f64>,
    /// Physical size of the scan, width x height, e.g. 100umx80um; overrides the file's.
    #[arg(long, value_name = "WxH", value_parser = size)]
    pub size: Option<(f64, f64)>,
    /// Height per stored value, e.g. 0.1nm for integer data in tenths of nanometres.
    #[arg(long, value_name = "LEN", value_parser = plausible(Meaning::HEIGHT_SCALE), allow_hyphen_values = true)]
    pub height_scale: Option<f64>,
    /// Unit of the stored heights: m, mm, um, nm, A (instead of --height-scale).
    #[arg(long, value_name = "UNIT", value_parser = unit)]
    pub height_unit: Option<f64>,
    /// Page of a multi-page TIFF, from 0.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub page: usize,
    /// Channel of a multi-channel file, by name (ZSensor) or index from 0 [default: the first
    /// channel of heights]; `asperity info FILE` lists them.
    #[arg(long, value_name = "NAME|INDEX")]
    pub channel: Option<String>,
}

/// `WxH` with lengths, e.g. `100umx80um` or `1e-4x8e-5`.
fn size(text: &str) -> Result<(f64, f64), String> {
    let (w, h) =
        text.split_once(['x', 'X', '×']).ok_or_else(|| format!("'{text}' is not WIDTHxHEIGHT (e.g. 100umx80um)"))?;
    let side = plausible(Meaning::SCAN_SIZE);
    Ok((side(w)?, side(h)?))
}

fn unit(text: &str) -> Result<f64, String> {
    length_unit_factor(text).ok_or_else(|| format!("'{text}' is not a length unit (m, mm, um, nm, A)"))
}

impl InputArgs {
    /// The scale overrides these flags give.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            pixel_size: self.pixel_size,
            size: self.size,
            height_scale: self.height_scale,
            height_unit: self.height_unit,
        }
    }

    /// Which page and channel to read.
    pub fn read_options(&self) -> ReadOptions {
        ReadOptions { page: self.page, channel: self.channel.clone() }
    }
}

/// Prints warnings about a surface on stderr.
pub fn warn(warnings: &[String]) {
    for w in warnings {
        eprintln!("asperity: warning: {}", asperity::printable::escaped(w));
    }
}

/// Reads `path` (a map or a profile) with the scale flags, reports warnings
/// on stderr, levels it.
pub fn load(path: &Path, input: &InputArgs, level: Level) -> Result<LoadedAny> {
    let loaded = load_any(path, &input.overrides(), &input.read_options(), level)?;
    match &loaded {
        LoadedAny::Map(m) => warn(&m.warnings),
        LoadedAny::Profile(p) => warn(&p.warnings),
    }
    Ok(loaded)
}
