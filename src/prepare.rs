//! From files to a surface ready for contact: read, scale, level, compose
//! the two bodies, apply the hole policy. Shared by `solve` and `batch`.

use std::path::{Path, PathBuf};

use crate::elastic::Grid;
use crate::io::{
    Format, HeightMap, Overrides, Quantity, ReadError, ReadOptions, SampleSource, ScaleError, Source, read_scan,
    to_profile, to_surface,
};
use crate::surface::{HolePolicy, Level, Profile, Surface, SurfaceError};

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
    /// The channel of a multi-channel file, by name or index; `None` for the
    /// first channel of heights.
    pub channel: Option<String>,
    /// Levelling of each map before they are summed.
    pub level: Level,
    /// What to do with undefined points.
    pub holes: HolePolicy,
    /// Read even when the preparation's estimated memory exceeds what is
    /// available (the decoding itself is still checked).
    pub force: bool,
}

/// A surface ready for a contact: the composite of the levelled maps, its
/// undefined points still NaN (the contact handles them by `holes`).
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The composite surface (m; NaN at undefined points).
    pub surface: Surface,
    /// What to do with its undefined points.
    pub holes: HolePolicy,
    /// The grid.
    pub grid: Grid,
    /// Format of the first map, and of the second.
    pub format: Format,
    /// Format of the second map.
    pub second_format: Option<Format>,
    /// The channel of the first map that was used.
    pub channel: String,
    /// Undefined points of the composite before the hole policy.
    pub undefined_points: usize,
    /// Where the pixel size and the height scale of the first map came from.
    pub pixel_source: Source,
    /// Origin of the first map's height scale.
    pub height_source: Source,
    /// Contradicting overrides and assumptions, each naming its file.
    pub warnings: Vec<String>,
}

impl PrepareError {
    /// True when the surface needs more memory than is available.
    pub fn is_too_large(&self) -> bool {
        matches!(self, PrepareError::Read(ReadError { problem: crate::io::ReadProblem::TooLarge(_), .. }))
    }
}

/// Why a surface could not be prepared; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum PrepareError {
    /// The file could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The file's scale and the overrides do not give a surface.
    #[error("{}: {problem}", path.display())]
    Scale {
        /// The file.
        path: PathBuf,
        /// Why (in the message, not a `source()`: printed once).
        problem: ScaleError,
    },
    /// Levelling, composite or hole policy failed.
    #[error("{}: {problem}", path.display())]
    Surface {
        /// The file (or the pair, `a with b`).
        path: PathBuf,
        /// Why (in the message, not a `source()`: printed once).
        problem: SurfaceError,
    },
    /// The channel read does not hold heights.
    #[error("{}: channel '{channel}' holds {what}, not heights: {hint}", path.display())]
    NotHeights {
        /// The file.
        path: PathBuf,
        /// The channel read.
        channel: String,
        /// What it holds: `values in deg`, `the pressures (Pa) of a contact solution`.
        what: String,
        /// What to do instead.
        hint: String,
    },
    /// A profile where a map is needed.
    #[error("{}: channel '{channel}' is a profile (a line scan of {points} points): {what}", path.display())]
    Profile {
        /// The file.
        path: PathBuf,
        /// The channel read.
        channel: String,
        /// Its points.
        points: usize,
        /// What cannot be done with a profile.
        what: &'static str,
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
    /// What the values are (heights, pressures of a map, or another quantity).
    pub quantity: Quantity,
    /// The channel read.
    pub channel: String,
    /// Its unit, as the file names it.
    pub unit: Option<String>,
    /// The file's channels, for messages.
    pub channel_list: String,
}

impl Loaded {
    /// This map, if it holds heights; else an error naming the channels.
    pub fn heights(self, path: &Path) -> Result<Loaded, PrepareError> {
        if self.quantity == Quantity::Length {
            return Ok(self);
        }
        Err(not_heights(path, self.channel, self.quantity, self.unit, &self.channel_list))
    }

    /// This map, if the unit of its heights was stated (by the file or the
    /// user) rather than assumed.
    pub fn with_stated_unit(self, path: &Path) -> Result<Loaded, PrepareError> {
        if self.height_source == Source::Assumed {
            return Err(PrepareError::Scale { path: path.to_path_buf(), problem: ScaleError::NoHeightUnit });
        }
        Ok(self)
    }
}

/// The error for a channel of `quantity` read where heights are needed.
pub fn not_heights(
    path: &Path,
    channel: String,
    quantity: Quantity,
    unit: Option<String>,
    channels: &str,
) -> PrepareError {
    let solution = "give the scan it was solved on (asperity does not read its own maps as heights)".to_string();
    let (what, hint) = match quantity {
        Quantity::Pressure => ("the pressures (Pa) of a contact solution asperity wrote".to_string(), solution),
        Quantity::Gap => ("the gaps (m) of a contact solution asperity wrote".to_string(), solution),
        Quantity::Displacement => {
            ("the elastic deflection (m) of a contact solution asperity wrote".to_string(), solution)
        }
        _ => (
            unit.map_or("values that are not lengths".to_string(), |u| format!("values in {u}")),
            format!("choose a channel of heights (channels: {channels})"),
        ),
    };
    PrepareError::NotHeights { path: path.to_path_buf(), channel, what, hint }
}

/// One profile read, scaled and levelled.
#[derive(Clone, Debug)]
pub struct LoadedProfile {
    /// The levelled profile (m; NaN at undefined points).
    pub profile: Profile,
    /// The format detected.
    pub format: Format,
    /// Origin of the spacing.
    pub pixel_source: Source,
    /// Origin of the height scale.
    pub height_source: Source,
    /// Contradicting overrides and assumptions, each naming the file.
    pub warnings: Vec<String>,
    /// What the values are.
    pub quantity: Quantity,
    /// The channel read.
    pub channel: String,
    /// Its unit, as the file names it.
    pub unit: Option<String>,
}

/// A map or a profile, as the file holds it.
#[derive(Clone, Debug)]
pub enum LoadedAny {
    /// A height map (or another map).
    Map(Loaded),
    /// A line scan.
    Profile(LoadedProfile),
}

/// Reads the channel `read` names in `path`, once the memory its decoding
/// and preparation take (`memory::map_bytes`) is known to be there: the file's
/// header is read first, the samples only then.
fn read_checked(path: &Path, read: &ReadOptions, force: bool) -> Result<HeightMap, PrepareError> {
    let wrap = |problem| ReadError { path: path.to_path_buf(), problem };
    let scan = read_scan(path, read)?;
    let index = match read.channel.as_deref() {
        Some(name) => scan.find_channel(name).map_err(wrap)?,
        None => scan.default_channel(),
    };
    if let Some(channel) = scan.channels.get(index).filter(|_| !force) {
        let (nx, ny) = channel.points();
        crate::memory::check(crate::memory::map_bytes(nx * ny), || format!("preparing a map of {nx} x {ny} points"))
            .map_err(|e| wrap(e.into()))?;
    }
    scan.into_channel(index, SampleSource::File(path))
        .map_err(|problem| ReadError { path: path.to_path_buf(), problem }.into())
}

/// Reads the channel `read` names in `path`, applies the overrides and
/// levels it (a profile by its line), whether it is a map or a profile.
pub fn load_any(
    path: &Path,
    overrides: &Overrides,
    read: &ReadOptions,
    level: Level,
) -> Result<LoadedAny, PrepareError> {
    load(path, overrides, read, level, false)
}

/// [`load_any`], the preparation's memory estimate skipped when `force`.
fn load(
    path: &Path,
    overrides: &Overrides,
    read: &ReadOptions,
    level: Level,
    force: bool,
) -> Result<LoadedAny, PrepareError> {
    let map = read_checked(path, read, force)?;
    let scale_error = |problem| PrepareError::Scale { path: path.to_path_buf(), problem };
    let surface_error = |problem| PrepareError::Surface { path: path.to_path_buf(), problem };
    let named = |w: &Vec<String>| w.iter().map(|w| format!("{}: {w}", path.display())).collect();
    let HeightMap { format, ref channel, ref unit, ref channel_list, .. } = map;
    let (channel, unit, channel_list) = (channel.clone(), unit.clone(), channel_list.clone());
    if map.is_profile() {
        let scaled = to_profile(map, overrides).map_err(scale_error)?;
        return Ok(LoadedAny::Profile(LoadedProfile {
            profile: scaled.profile.level(level).map_err(surface_error)?,
            format,
            pixel_source: scaled.pixel_source,
            height_source: scaled.height_source,
            warnings: named(&scaled.warnings),
            quantity: scaled.quantity,
            channel,
            unit,
        }));
    }
    let scaled = to_surface(map, overrides).map_err(scale_error)?;
    let levelled = scaled.surface.level(level).map_err(surface_error)?;
    Ok(LoadedAny::Map(Loaded {
        surface: levelled.surface,
        format,
        pixel_source: scaled.pixel_source,
        height_source: scaled.height_source,
        warnings: named(&scaled.warnings),
        quantity: scaled.quantity,
        channel,
        unit,
        channel_list,
    }))
}

/// Reads the map `read` names in `path`, applies the overrides and levels
/// it; a profile is refused, saying that `what` needs a map.
pub fn load_levelled(
    path: &Path,
    overrides: &Overrides,
    read: &ReadOptions,
    level: Level,
    what: &'static str,
    force: bool,
) -> Result<Loaded, PrepareError> {
    match load(path, overrides, read, level, force)? {
        LoadedAny::Map(map) => Ok(map),
        LoadedAny::Profile(p) => Err(PrepareError::Profile {
            path: path.to_path_buf(),
            channel: p.channel,
            points: p.profile.heights().len(),
            what,
        }),
    }
}

/// Reads a map, or a profile as a surface of one row (pixel `dy = dx`,
/// which its line contact does not use), levelled as `level` says.
fn load_surface(path: &Path, spec: &SurfaceSpec, read: &ReadOptions) -> Result<Loaded, PrepareError> {
    match load(path, &spec.overrides, read, spec.level, spec.force)? {
        LoadedAny::Map(map) => Ok(map),
        LoadedAny::Profile(p) => {
            let dx = p.profile.dx();
            let heights = p.profile.heights().clone().insert_axis(ndarray::Axis(0));
            let surface = Surface::new(heights, dx, dx)
                .map_err(|problem| PrepareError::Surface { path: path.to_path_buf(), problem })?;
            Ok(Loaded {
                surface,
                format: p.format,
                pixel_source: p.pixel_source,
                height_source: p.height_source,
                warnings: p.warnings,
                quantity: p.quantity,
                channel: p.channel,
                unit: p.unit,
                channel_list: String::new(),
            })
        }
    }
}

/// Reads and prepares the surface of `spec`: a map, or a profile as a
/// surface of one row (solved as a plane-strain line contact).
pub fn prepare(spec: &SurfaceSpec) -> Result<Prepared, PrepareError> {
    let read = ReadOptions { page: spec.page, channel: spec.channel.clone() };
    let first = load_surface(&spec.path, spec, &read)?.heights(&spec.path)?.with_stated_unit(&spec.path)?;
    let channel = first.channel.clone();
    let mut warnings = first.warnings;
    let mut surface = first.surface;
    let mut second_format = None;
    if let Some(second) = &spec.second {
        let other = load_surface(second, spec, &read)?.heights(second)?.with_stated_unit(second)?;
        warnings.extend(other.warnings);
        second_format = Some(other.format);
        surface = surface.composite(&other.surface).map_err(|problem| PrepareError::Surface {
            path: PathBuf::from(format!("{} with {}", spec.path.display(), second.display())),
            problem,
        })?;
    }
    let undefined_points = surface.undefined_points();
    Ok(Prepared {
        grid: surface.grid(),
        surface,
        holes: spec.holes,
        format: first.format,
        second_format,
        channel,
        undefined_points,
        pixel_source: first.pixel_source,
        height_source: first.height_source,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use std::error::Error;

    use super::*;
    use crate::batch::{ManifestError, SinkError};
    use crate::export::ExportError;
    use crate::io::ReadProblem;

    /// The error and its causes joined by `: `, as a printer of the chain
    /// (`anyhow`'s `{:#}`) writes them.
    fn chain(e: &dyn Error) -> String {
        let mut text = e.to_string();
        let mut cause = e.source();
        while let Some(c) = cause {
            text = format!("{text}: {c}");
            cause = c.source();
        }
        text
    }

    #[test]
    fn errors_that_wrap_a_cause_give_it_once() {
        let io = || std::io::Error::other("the disk is full");
        let errors: Vec<(Box<dyn Error>, String)> = vec![
            (
                Box::new(PrepareError::Scale { path: "a.txt".into(), problem: ScaleError::IntegerNeedsScale }),
                ScaleError::IntegerNeedsScale.to_string(),
            ),
            (
                Box::new(PrepareError::Surface { path: "a.txt".into(), problem: SurfaceError::NoData(4) }),
                SurfaceError::NoData(4).to_string(),
            ),
            (Box::new(ExportError { path: "maps".into(), problem: io() }), io().to_string()),
            (Box::new(SinkError::Io { path: "out".into(), problem: io() }), io().to_string()),
            (Box::new(ManifestError::Io { path: "m.toml".into(), problem: io() }), io().to_string()),
            (Box::new(ReadProblem::Io(io())), io().to_string()),
            (
                Box::new(PrepareError::Read(ReadError { path: "a.txt".into(), problem: ReadProblem::Io(io()) })),
                io().to_string(),
            ),
        ];
        for (e, cause) in errors {
            let text = chain(e.as_ref());
            assert_eq!(text.matches(&cause).count(), 1, "{text}");
        }
    }
}
