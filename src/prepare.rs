//! From files to a surface ready for contact: read, scale, level, compose
//! the two bodies, apply the hole policy. Shared by `solve` and `batch`.

use std::path::{Path, PathBuf};

use ndarray::Array2;

use crate::elastic::Grid;
use crate::io::{Format, Overrides, ReadError, ReadOptions, ScaleError, Source, read_height_map, to_surface};
use crate::surface::{HolePolicy, Level, Surface, SurfaceError};

/// What to read and how to prepare it.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceSpec {
    /// The first body's height map.
    pub path: PathBuf,
    /// The second body's, if the contact is between two rough bodies.
    pub second: Option<PathBuf>,
    /// Scale overrides, applied to both maps.
    pub overrides: Overrides,
    /// TIFF page.
    pub page: usize,
    /// Levelling of each map before they are summed.
    pub level: Level,
    /// What to do with undefined points.
    pub holes: HolePolicy,
}

/// A surface ready for the solver.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// Composite heights (m), all finite.
    pub heights: Array2<f64>,
    /// Nodes that may not touch (`--holes low`), if any.
    pub excluded: Option<Array2<bool>>,
    /// The grid.
    pub grid: Grid,
    /// Format of the first map, and of the second.
    pub format: Format,
    /// Format of the second map.
    pub second_format: Option<Format>,
    /// Undefined points of the composite before the hole policy.
    pub undefined_points: usize,
    /// Where the pixel size and the height scale of the first map came from.
    pub pixel_source: Source,
    /// Origin of the first map's height scale.
    pub height_source: Source,
    /// Contradicting overrides and assumptions, each naming its file.
    pub warnings: Vec<String>,
}

/// Why a surface could not be prepared; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum PrepareError {
    /// The file could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The file's scale and the overrides do not give a surface.
    #[error("{}: {source}", path.display())]
    Scale {
        /// The file.
        path: PathBuf,
        /// Why.
        source: ScaleError,
    },
    /// Levelling, composite or hole policy failed.
    #[error("{}: {source}", path.display())]
    Surface {
        /// The file (or the pair, `a with b`).
        path: PathBuf,
        /// Why.
        source: SurfaceError,
    },
}

/// One map read, scaled and levelled.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The levelled surface (m; NaN at undefined points).
    pub surface: Surface,
    /// The format detected.
    pub format: Format,
    /// Origin of the pixel size.
    pub pixel_source: Source,
    /// Origin of the height scale.
    pub height_source: Source,
    /// Contradicting overrides and assumptions, each naming the file.
    pub warnings: Vec<String>,
    /// What the values are (heights, or the pressures of a map).
    pub quantity: crate::io::Quantity,
}

/// Reads `path`, applies the overrides and levels it.
pub fn load_levelled(path: &Path, overrides: &Overrides, page: usize, level: Level) -> Result<Loaded, PrepareError> {
    let map = read_height_map(path, &ReadOptions { page, channel: None })?;
    let format = map.format;
    let scaled =
        to_surface(map, overrides).map_err(|source| PrepareError::Scale { path: path.to_path_buf(), source })?;
    let warnings = scaled.warnings.iter().map(|w| format!("{}: {w}", path.display())).collect();
    let levelled =
        scaled.surface.level(level).map_err(|source| PrepareError::Surface { path: path.to_path_buf(), source })?;
    Ok(Loaded {
        surface: levelled.surface,
        format,
        pixel_source: scaled.pixel_source,
        height_source: scaled.height_source,
        warnings,
        quantity: scaled.quantity,
    })
}

/// Reads and prepares the surface of `spec`.
pub fn prepare(spec: &SurfaceSpec) -> Result<Prepared, PrepareError> {
    let first = load_levelled(&spec.path, &spec.overrides, spec.page, spec.level)?;
    let mut warnings = first.warnings;
    let mut surface = first.surface;
    let mut second_format = None;
    if let Some(second) = &spec.second {
        let other = load_levelled(second, &spec.overrides, spec.page, spec.level)?;
        warnings.extend(other.warnings);
        second_format = Some(other.format);
        surface = surface.composite(&other.surface).map_err(|source| PrepareError::Surface {
            path: PathBuf::from(format!("{} with {}", spec.path.display(), second.display())),
            source,
        })?;
    }
    let undefined_points = surface.undefined_points();
    let (heights, excluded) =
        surface.for_contact(spec.holes).map_err(|source| PrepareError::Surface { path: spec.path.clone(), source })?;
    Ok(Prepared {
        heights,
        excluded,
        grid: surface.grid(),
        format: first.format,
        second_format,
        undefined_points,
        pixel_source: first.pixel_source,
        height_source: first.height_source,
        warnings,
    })
}
