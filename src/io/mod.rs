//! Reading height maps from files. Importers know nothing of contact.
//!
//! The format is detected from the content (magic bytes), not from the
//! extension: a file that starts with a TIFF header is read as TIFF, anything
//! else that is text as an ASCII matrix.

mod ascii;
mod tiff;

use std::fmt;
use std::path::{Path, PathBuf};

use ndarray::Array2;

pub use self::ascii::parse_ascii_matrix;
pub use self::tiff::write_float_tiff;

/// Formats asperity reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// TIFF (classic or BigTIFF).
    Tiff,
    /// Whitespace-separated ASCII matrix, rows = y.
    AsciiMatrix,
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Tiff => "tiff",
            Format::AsciiMatrix => "ascii-matrix",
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
    /// The file holds no data rows.
    #[error("no data: {0}")]
    NoData(String),
    /// The TIFF decoder refused the file.
    #[error("TIFF: {0}")]
    Tiff(String),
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

/// Heights read from a file, in the file's height unit (metres for the
/// formats read so far), with the format detected.
#[derive(Clone, Debug)]
pub struct HeightMap {
    /// Heights, shape `(ny, nx)`, rows = y.
    pub heights: Array2<f64>,
    /// The detected format.
    pub format: Format,
}

/// Detects the format of `bytes` from its first bytes.
pub fn detect_format(bytes: &[u8]) -> Format {
    match bytes {
        [b'I', b'I', 42 | 43, 0, ..] | [b'M', b'M', 0, 42 | 43, ..] => Format::Tiff,
        _ => Format::AsciiMatrix,
    }
}

/// Reads the height map in `path`, detecting its format from the content.
pub fn read_height_map(path: &Path) -> Result<HeightMap, ReadError> {
    let wrap = |problem| ReadError {
        path: path.to_path_buf(),
        problem,
    };
    let bytes = std::fs::read(path).map_err(|e| wrap(ReadProblem::Io(e)))?;
    if bytes.is_empty() {
        return Err(wrap(ReadProblem::Empty));
    }
    let format = detect_format(&bytes);
    let heights = match format {
        Format::Tiff => tiff::read_tiff(&bytes),
        Format::AsciiMatrix => {
            let text = std::str::from_utf8(&bytes)
                .map_err(|e| ReadProblem::Unsupported(format!("binary data that is not TIFF (not UTF-8 text: {e})")));
            text.and_then(parse_ascii_matrix)
        }
    }
    .map_err(wrap)?;
    Ok(HeightMap { heights, format })
}
