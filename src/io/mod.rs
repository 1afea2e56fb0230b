//! Reading and writing height maps. Importers know nothing of contact.
//!
//! The format is detected from the content (magic bytes), never from the
//! extension: TIFF (`II*\0`, `MM\0*`, BigTIFF), Gwyddion Simple Field
//! (`Gwyddion Simple Field`), X3P (a zip archive holding `main.xml`), and text
//! (a matrix of heights or an XYZ list). Formats recognised but not read yet
//! (Digital Surf SUR, Bruker/DI Nanoscope, Wyko OPD, Gwyddion GWY, line
//! scans) are refused with `unsupported format: <what was detected>`.
//!
//! A reader returns a [`HeightMap`]: the values as stored, with the scale
//! the file states (if any); [`scale::to_surface`] turns it into a
//! [`crate::surface::Surface`] in metres with what the user gives.

mod ascii;
mod gsf;
pub mod scale;
mod tiff;
mod x3p;
mod xyz;

use std::fmt;
use std::path::{Path, PathBuf};

use ndarray::Array2;

pub use self::gsf::write_gsf;
pub use self::scale::{Overrides, ScaleError, Scaled, Source, to_surface};
pub use self::tiff::{write_float_tiff, write_float_tiff_annotated, write_float_tiff_with_unit};

/// Formats asperity reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// TIFF (classic or BigTIFF).
    Tiff,
    /// Park Systems / PSIA TIFF: heights from private tag 50434.
    ParkTiff,
    /// Text matrix, rows = y.
    AsciiMatrix,
    /// Text `x y z` list on a regular grid.
    Xyz,
    /// Gwyddion Simple Field.
    Gsf,
    /// ISO 5436-2 X3P.
    X3p,
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Tiff => "tiff",
            Format::ParkTiff => "park-tiff",
            Format::AsciiMatrix => "ascii-matrix",
            Format::Xyz => "xyz",
            Format::Gsf => "gsf",
            Format::X3p => "x3p",
        })
    }
}

/// What went wrong in reading a file (without the path).
#[derive(Debug, thiserror::Error)]
pub enum ReadProblem {
    /// The file could not be opened or read.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The file has no bytes.
    #[error("the file is empty")]
    Empty,
    /// A parse error at a line of a text file.
    #[error("line {line}: {message}")]
    Line {
        /// Line number, from 1.
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// The file holds no usable data.
    #[error("no data: {0}")]
    NoData(String),
    /// The TIFF decoder or the TIFF metadata refused the file.
    #[error("TIFF: {0}")]
    Tiff(String),
    /// A malformed GSF file.
    #[error("GSF: {0}")]
    Gsf(String),
    /// A malformed X3P archive.
    #[error("X3P: {0}")]
    X3p(String),
    /// A format or variant that asperity does not read.
    #[error("unsupported format: {0}")]
    Unsupported(String),
}

/// An error reading a height map, naming the file.
#[derive(Debug, thiserror::Error)]
#[error("{}: {problem}", path.display())]
pub struct ReadError {
    /// The file.
    pub path: PathBuf,
    /// What went wrong.
    pub problem: ReadProblem,
}

/// Values read from a file, with the scale the file states.
#[derive(Clone, Debug, PartialEq)]
pub struct HeightMap {
    /// Values as stored (times a vendor gain where the format defines one),
    /// shape `(ny, nx)`, rows = y; NaN at undefined points.
    pub values: Array2<f64>,
    /// Metres per value, when the file says (its height unit or scale).
    pub height_scale: Option<f64>,
    /// Pixel size `(dx, dy)` in metres, when the file says.
    pub pixel_size: Option<(f64, f64)>,
    /// True for integer samples, whose unit can never be assumed.
    pub integer: bool,
    /// The format detected.
    pub format: Format,
    /// What the reader found worth saying (channel, header fields).
    pub notes: Vec<String>,
    /// What the reader had to assume; shown to the user.
    pub warnings: Vec<String>,
    /// What the values are: heights, or (for maps asperity wrote) pressures.
    pub quantity: Quantity,
}

/// What the values of a map are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Quantity {
    /// Heights or gaps (m).
    #[default]
    Length,
    /// Pressures (Pa).
    Pressure,
}

impl Quantity {
    /// The SI unit.
    pub fn unit(&self) -> &'static str {
        match self {
            Quantity::Length => "m",
            Quantity::Pressure => "Pa",
        }
    }
}

/// Options of the readers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Page of a multi-page TIFF, from 0.
    pub page: usize,
}

/// What the first bytes of a file say it is.
#[derive(Debug, PartialEq, Eq)]
enum Detected {
    Tiff,
    Gsf,
    Zip,
    Text,
    Unsupported(String),
}

fn detect(bytes: &[u8]) -> Detected {
    match bytes {
        [b'I', b'I', 42 | 43, 0, ..] | [b'M', b'M', 0, 42 | 43, ..] => Detected::Tiff,
        _ if bytes.starts_with(gsf::MAGIC) => Detected::Gsf,
        [b'P', b'K', 3, 4, ..] => Detected::Zip,
        _ if bytes.starts_with(b"GWYP") || bytes.starts_with(b"GWYO") => {
            Detected::Unsupported("Gwyddion native GWY file".into())
        }
        _ if bytes.starts_with(b"DIGITAL SURF") || bytes.starts_with(b"DSCOMPRESSED") => {
            Detected::Unsupported("Digital Surf SUR file".into())
        }
        _ if bytes.starts_with(b"\\*File list") || bytes.starts_with(b"?*File list") => {
            Detected::Unsupported("Bruker / Digital Instruments Nanoscope file".into())
        }
        [1, 0, b'D', b'i', b'r', b'e', b'c', b't', b'o', b'r', b'y', ..] => {
            Detected::Unsupported("Wyko OPD file (Bruker / Veeco)".into())
        }
        _ => {
            let head = &bytes[..bytes.len().min(4096)];
            // Text: UTF-8 (a cut multi-byte character at the end is fine), no NUL.
            let text = match std::str::from_utf8(head) {
                Ok(_) => true,
                Err(e) => e.error_len().is_none(),
            };
            if text && !head.contains(&0) {
                Detected::Text
            } else {
                let shown: Vec<String> = bytes.iter().take(8).map(|b| format!("{b:02x}")).collect();
                Detected::Unsupported(format!("binary data of unknown type (first bytes {})", shown.join(" ")))
            }
        }
    }
}

/// Writes `bytes` to a temporary file beside `path`, syncs it, and renames
/// it into place: a reader sees the old file or the new one, never half of
/// one, and a failed write leaves no temporary file behind.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| "out".into());
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Reads the height map in `path`, detecting its format from the content.
pub fn read_height_map(path: &Path, options: &ReadOptions) -> Result<HeightMap, ReadError> {
    let wrap = |problem| ReadError { path: path.to_path_buf(), problem };
    let bytes = std::fs::read(path).map_err(|e| wrap(ReadProblem::Io(e)))?;
    read_bytes(&bytes, options).map_err(wrap)
}

/// Reads a height map held in memory.
pub fn read_bytes(bytes: &[u8], options: &ReadOptions) -> Result<HeightMap, ReadProblem> {
    if bytes.is_empty() {
        return Err(ReadProblem::Empty);
    }
    if options.page > 0 && detect(bytes) != Detected::Tiff {
        return Err(ReadProblem::Unsupported("pages other than the first exist only in TIFF files".into()));
    }
    match detect(bytes) {
        Detected::Tiff => tiff::read_tiff(bytes, options.page),
        Detected::Gsf => gsf::read_gsf(bytes),
        Detected::Zip => x3p::read_x3p(bytes),
        Detected::Text => {
            let text = std::str::from_utf8(bytes)
                .map_err(|e| ReadProblem::Unsupported(format!("text that is not UTF-8 ({e})")))?;
            ascii::parse_text(text)
        }
        Detected::Unsupported(what) => Err(ReadProblem::Unsupported(what)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_are_told_by_their_first_bytes() {
        assert_eq!(detect(b"II*\0rest"), Detected::Tiff);
        assert_eq!(detect(b"MM\0*rest"), Detected::Tiff);
        assert_eq!(detect(b"II+\0rest"), Detected::Tiff);
        assert_eq!(detect(b"Gwyddion Simple Field 1.0\nXRes"), Detected::Gsf);
        assert_eq!(detect(b"PK\x03\x04..."), Detected::Zip);
        assert_eq!(detect(b"1 2 3\n4 5 6\n"), Detected::Text);
        for (bytes, what) in [
            (&b"GWYPGwyContainer"[..], "GWY"),
            (b"DIGITAL SURF\0\0", "SUR"),
            (b"\\*File list\r\n", "Nanoscope"),
            (b"\x01\x00Directory\0\0", "OPD"),
            (b"\x00\x9f\x92\x96\xff", "unknown"),
        ] {
            match detect(bytes) {
                Detected::Unsupported(s) => assert!(s.contains(what), "{s}"),
                d => panic!("{what}: {d:?}"),
            }
        }
    }

    #[test]
    fn empty_input_is_refused() {
        assert!(matches!(read_bytes(b"", &ReadOptions::default()), Err(ReadProblem::Empty)));
    }
}

/// Entry points for the fuzz targets (`fuzz/`): each reader on raw input.
#[doc(hidden)]
pub mod fuzzing {
    use crate::surface::{HolePolicy, Level};

    /// What a command does with a map that was read: scale it (a pixel size
    /// and height scale given where the file has none), level it, fill its
    /// holes and take its statistics.
    fn downstream(map: Result<super::HeightMap, super::ReadProblem>) {
        let Ok(map) = map else { return };
        let overrides = super::Overrides {
            pixel_size: map.pixel_size.is_none().then_some(1e-6),
            height_scale: map.height_scale.is_none().then_some(1e-9),
            ..Default::default()
        };
        let Ok(scaled) = super::to_surface(map, &overrides) else { return };
        let _ = scaled.surface.stats();
        if let Ok(levelled) = scaled.surface.level(Level::Plane) {
            let _ = levelled.surface.for_contact(HolePolicy::Fill);
        }
    }
    /// The TIFF reader (first page).
    pub fn tiff(bytes: &[u8]) {
        downstream(super::tiff::read_tiff(bytes, 0));
    }
    /// The text readers (matrix, XYZ, line-scan detection).
    pub fn text(bytes: &[u8]) {
        if let Ok(s) = std::str::from_utf8(bytes) {
            downstream(super::ascii::parse_text(s));
        }
    }
    /// The GSF reader.
    pub fn gsf(bytes: &[u8]) {
        downstream(super::gsf::read_gsf(bytes));
    }
    /// The X3P reader.
    pub fn x3p(bytes: &[u8]) {
        downstream(super::x3p::read_x3p(bytes));
    }
    /// Detection and dispatch, as for a file.
    pub fn any(bytes: &[u8]) {
        downstream(super::read_bytes(bytes, &super::ReadOptions::default()));
    }
}
