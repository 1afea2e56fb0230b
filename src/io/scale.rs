//! From what a file says to a surface in metres: the file's scale, the
//! user's overrides, and nothing guessed silently.
//!
//! Lateral scale: `--pixel-size` or `--size`, else the file's pixel size,
//! else an error. Height scale: `--height-scale` (metres per stored value) or
//! `--height-unit`, else the file's, else for floating-point values metres
//! (reported as assumed), and for integer values an error. An override that
//! contradicts the file is applied and reported.

use std::fmt;

use super::{HeightMap, Quantity};
use crate::surface::{Profile, Surface, SurfaceError};
use crate::units::format_length;

/// What the user gives on top of (or instead of) the file's scale.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Square pixel size (m).
    pub pixel_size: Option<f64>,
    /// Physical size `(Lx, Ly)` of the scan (m).
    pub size: Option<(f64, f64)>,
    /// Metres per stored value.
    pub height_scale: Option<f64>,
    /// Metres per stored value, given as the unit of the values.
    pub height_unit: Option<f64>,
}

/// Where a scale came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// Stated by the file.
    File,
    /// Given by the user.
    User,
    /// Neither: floating-point heights taken as metres.
    Assumed,
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Source::File => "file",
            Source::User => "user",
            Source::Assumed => "assumed",
        })
    }
}

/// A surface in metres, with where its scales came from.
#[derive(Clone, Debug)]
pub struct Scaled {
    /// Heights (m) and pixel sizes (m).
    pub surface: Surface,
    /// Origin of the pixel size.
    pub pixel_source: Source,
    /// Origin of the height scale.
    pub height_source: Source,
    /// Metres per stored value.
    pub height_scale: f64,
    /// Overrides that contradict the file, and assumptions made.
    pub warnings: Vec<String>,
    /// What the values are.
    pub quantity: super::Quantity,
}

/// A scale the user gives (a flag on the command line, a key in a manifest,
/// an argument in Python).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Setting {
    /// The (square) pixel size.
    PixelSize,
    /// The scan's size `Lx x Ly`.
    Size,
    /// Metres per stored value.
    HeightScale,
    /// The unit of the stored values.
    HeightUnit,
}

impl fmt::Display for Setting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Setting::PixelSize => "pixel size",
            Setting::Size => "scan size",
            Setting::HeightScale => "height scale",
            Setting::HeightUnit => "height unit",
        })
    }
}

/// Why a height map cannot become a surface.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ScaleError {
    /// Neither the file nor the user gives a pixel size.
    #[error("the file states no pixel size{0}: give the pixel size or the scan's size")]
    NoPixelSize(String),
    /// Integer values without a height scale.
    #[error("integer heights need a height scale, and the file states none: give the height scale (metres per count)")]
    IntegerNeedsScale,
    /// Floating-point heights whose unit neither the file nor the user gives
    /// (statistics take them as metres with a warning; a contact needs the
    /// unit, since it scales every length the solve reports).
    #[error("the file does not state the unit of its heights: give the height unit or the height scale")]
    NoHeightUnit,
    /// Two settings that set the same thing.
    #[error("the {0} and the {1} both set the {2}: give one")]
    Conflict(Setting, Setting, &'static str),
    /// A scale that is zero, negative or not finite.
    #[error("the {0} must be positive, got {1} m")]
    NotPositive(Setting, f64),
    /// A profile where a map is needed, or a map where a profile is.
    #[error("{0}")]
    Shape(String),
    /// The surface itself is invalid.
    #[error(transparent)]
    Surface(#[from] SurfaceError),
}

fn differs(a: f64, b: f64) -> bool {
    (a - b).abs() > 1e-6 * a.abs().max(b.abs())
}

fn check_overrides(o: &Overrides) -> Result<(), ScaleError> {
    for (name, v) in [
        (Setting::PixelSize, o.pixel_size),
        (Setting::HeightScale, o.height_scale),
        (Setting::HeightUnit, o.height_unit),
    ] {
        if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(ScaleError::NotPositive(name, v));
        }
    }
    if let Some((w, h)) = o.size {
        for v in [w, h] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ScaleError::NotPositive(Setting::Size, v));
            }
        }
    }
    Ok(())
}

/// The pixel size `(dx, dy)` from the overrides or the file, for `nx x ny`
/// points (a profile: `ny = 1`, and `--size` gives its length).
fn pixel_size(map: &HeightMap, o: &Overrides, warnings: &mut Vec<String>) -> Result<((f64, f64), Source), ScaleError> {
    let (ny, nx) = map.values.dim();
    let user = match (o.pixel_size, o.size) {
        (Some(_), Some(_)) => return Err(ScaleError::Conflict(Setting::PixelSize, Setting::Size, "pixel size")),
        (Some(p), None) => Some((p, p)),
        (None, Some((w, _))) if ny == 1 => Some((w / nx as f64, w / nx as f64)),
        (None, Some((w, h))) => Some((w / nx as f64, h / ny as f64)),
        (None, None) => None,
    };
    match (user, map.pixel_size) {
        (Some(u), file) => {
            if let Some(f) = file.filter(|f| differs(f.0, u.0) || differs(f.1, u.1)) {
                warnings.push(format!(
                    "the file states a pixel size of {} x {}; using {} x {} as given",
                    format_length(f.0),
                    format_length(f.1),
                    format_length(u.0),
                    format_length(u.1)
                ));
            }
            Ok((u, Source::User))
        }
        (None, Some(f)) => Ok((f, Source::File)),
        (None, None) => {
            let hint = map
                .notes
                .iter()
                .find(|n| n.starts_with("XYZ") || n.starts_with("profile of"))
                .map(|n| format!(" ({n})"))
                .unwrap_or_default();
            Err(ScaleError::NoPixelSize(hint))
        }
    }
}

/// Units per stored value, where that came from, and what the values are
/// (a height scale given for values the file calls something else makes
/// them heights, with a warning).
fn value_scale(
    map: &HeightMap,
    o: &Overrides,
    warnings: &mut Vec<String>,
) -> Result<(f64, Source, Quantity), ScaleError> {
    let user = match (o.height_scale, o.height_unit) {
        (Some(_), Some(_)) => {
            return Err(ScaleError::Conflict(Setting::HeightScale, Setting::HeightUnit, "height scale"));
        }
        (a, b) => a.or(b),
    };
    match (user, map.quantity) {
        (Some(u), Quantity::Other) => {
            warnings.push(format!(
                "the file says channel '{}' holds {}; taken as heights of {} per value as given",
                map.channel,
                map.unit.as_deref().unwrap_or("values that are not heights"),
                format_length(u)
            ));
            return Ok((u, Source::User, Quantity::Length));
        }
        (None, Quantity::Other) => return Ok((1.0, Source::File, Quantity::Other)),
        _ => {}
    }
    match (user, map.height_scale) {
        (Some(u), file) => {
            if let Some(f) = file.filter(|&f| differs(f, u)) {
                warnings.push(format!(
                    "the file states {} per stored value; using {} as given",
                    format_length(f),
                    format_length(u)
                ));
            }
            Ok((u, Source::User, map.quantity))
        }
        (None, Some(f)) => Ok((f, Source::File, map.quantity)),
        (None, None) if map.integer => Err(ScaleError::IntegerNeedsScale),
        (None, None) => {
            warnings.push(
                "heights taken as metres: the file does not state their unit (giving the height unit sets it)".into(),
            );
            Ok((1.0, Source::Assumed, map.quantity))
        }
    }
}

/// Applies the file's scale and the user's overrides to `map`, a map (not a
/// profile).
pub fn to_surface(map: HeightMap, o: &Overrides) -> Result<Scaled, ScaleError> {
    check_overrides(o)?;
    if map.is_profile() {
        return Err(ScaleError::Shape(format!(
            "channel '{}' is a profile (a line scan of {} points), not a map",
            map.channel,
            map.values.ncols()
        )));
    }
    let mut warnings = map.warnings.clone();
    let ((dx, dy), pixel_source) = pixel_size(&map, o, &mut warnings)?;
    let (scale, height_source, quantity) = value_scale(&map, o, &mut warnings)?;
    let heights = if scale == 1.0 { map.values } else { map.values.mapv(|v| v * scale) };
    Ok(Scaled {
        surface: Surface::new(heights, dx, dy)?,
        pixel_source,
        height_source,
        height_scale: scale,
        warnings,
        quantity,
    })
}

/// A profile in metres, with where its scales came from.
#[derive(Clone, Debug)]
pub struct ScaledProfile {
    /// Heights (m) and spacing (m).
    pub profile: Profile,
    /// Origin of the spacing.
    pub pixel_source: Source,
    /// Origin of the height scale.
    pub height_source: Source,
    /// Overrides that contradict the file, and assumptions made.
    pub warnings: Vec<String>,
    /// What the values are.
    pub quantity: Quantity,
}

/// Applies the file's scale and the user's overrides to `map`, a profile.
pub fn to_profile(map: HeightMap, o: &Overrides) -> Result<ScaledProfile, ScaleError> {
    check_overrides(o)?;
    if !map.is_profile() {
        let (ny, nx) = map.values.dim();
        return Err(ScaleError::Shape(format!(
            "channel '{}' is a map of {nx} x {ny} points, not a profile",
            map.channel
        )));
    }
    let mut warnings = map.warnings.clone();
    let ((dx, _), pixel_source) = pixel_size(&map, o, &mut warnings)?;
    let (scale, height_source, quantity) = value_scale(&map, o, &mut warnings)?;
    let heights = map.values.row(0).mapv(|v| v * scale);
    Ok(ScaledProfile { profile: Profile::new(heights, dx)?, pixel_source, height_source, warnings, quantity })
}

#[cfg(test)]
mod tests {
    use super::super::Format;
    use super::*;
    use ndarray::Array2;

    fn map(pixel: Option<(f64, f64)>, height: Option<f64>, integer: bool) -> HeightMap {
        HeightMap {
            values: Array2::from_elem((4, 5), 3.0),
            height_scale: height,
            pixel_size: pixel,
            integer,
            format: Format::Tiff,
            notes: vec![],
            warnings: Vec::new(),
            quantity: Default::default(),
            channel: "Default".into(),
            unit: None,
            channel_list: String::new(),
        }
    }

    #[test]
    fn file_scale_is_used_when_nothing_is_given() {
        let s = to_surface(map(Some((1e-6, 2e-6)), Some(1e-9), false), &Overrides::default()).unwrap();
        assert_eq!((s.pixel_source, s.height_source), (Source::File, Source::File));
        assert_eq!(s.surface.grid().dx, 1e-6);
        assert!((s.surface.heights()[[0, 0]] / 3e-9 - 1.0).abs() < 1e-15);
        assert!(s.warnings.is_empty());
    }

    #[test]
    fn overrides_that_contradict_the_file_are_applied_and_reported() {
        let o = Overrides { pixel_size: Some(5e-7), height_unit: Some(1e-6), ..Default::default() };
        let s = to_surface(map(Some((1e-6, 1e-6)), Some(1e-9), false), &o).unwrap();
        assert_eq!((s.pixel_source, s.height_source), (Source::User, Source::User));
        assert_eq!(s.surface.grid().dx, 5e-7);
        assert_eq!(s.surface.heights()[[0, 0]], 3e-6);
        assert_eq!(s.warnings.len(), 2, "{:?}", s.warnings);
        // An override equal to the file says nothing.
        let o = Overrides { pixel_size: Some(1e-6), ..Default::default() };
        assert!(to_surface(map(Some((1e-6, 1e-6)), Some(1.0), false), &o).unwrap().warnings.is_empty());
    }

    #[test]
    fn size_gives_pixel_size_per_axis() {
        let o = Overrides { size: Some((10e-6, 8e-6)), ..Default::default() };
        let s = to_surface(map(None, Some(1.0), false), &o).unwrap();
        let g = s.surface.grid();
        assert!((g.dx / 2e-6 - 1.0).abs() < 1e-15 && (g.dy / 2e-6 - 1.0).abs() < 1e-15);
    }

    #[test]
    fn nothing_is_guessed_silently() {
        assert!(matches!(
            to_surface(map(None, Some(1.0), false), &Overrides::default()),
            Err(ScaleError::NoPixelSize(_))
        ));
        let px = Overrides { pixel_size: Some(1e-6), ..Default::default() };
        assert_eq!(to_surface(map(None, None, true), &px).unwrap_err(), ScaleError::IntegerNeedsScale);
        let s = to_surface(map(None, None, false), &px).unwrap();
        assert_eq!(s.height_source, Source::Assumed);
        assert!(s.warnings[0].contains("taken as metres"));
    }

    #[test]
    fn conflicting_and_bad_overrides_are_refused() {
        let o = Overrides { pixel_size: Some(1e-6), size: Some((1e-5, 1e-5)), ..Default::default() };
        assert!(matches!(to_surface(map(None, None, false), &o), Err(ScaleError::Conflict(..))));
        let o = Overrides { pixel_size: Some(-1e-6), ..Default::default() };
        assert!(matches!(to_surface(map(None, None, false), &o), Err(ScaleError::NotPositive(Setting::PixelSize, _))));
        let o = Overrides {
            pixel_size: Some(1e-6),
            height_scale: Some(1e-9),
            height_unit: Some(1e-9),
            ..Default::default()
        };
        assert!(matches!(to_surface(map(None, None, true), &o), Err(ScaleError::Conflict(..))));
    }
}
