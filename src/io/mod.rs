//! Reading and writing height maps. Importers know nothing of contact.
//!
//! The format is detected from the content (magic bytes and layout), never
//! from the extension: each reader in [`READERS`] says whether the bytes are
//! its format, in turn, and text that no reader claims is read as a matrix,
//! an XYZ list or a profile. Files of formats asperity knows by their bytes
//! but does not read are refused with what they are and how to get them in.
//!
//! A reader returns a [`Scan`]: every channel of the file (maps and
//! profiles), with the values as stored and the scale the file states;
//! [`Scan::into_map`] picks one channel as a [`HeightMap`], and
//! [`scale::to_surface`] turns that into a [`crate::surface::Surface`] in
//! metres with what the user gives.

mod al3d;
mod archive;
mod ascii;
mod bcr;
mod binary;
mod dates;
mod frt;
mod gsf;
mod gwy;
mod ibw;
mod metropro;
mod mi;
mod nanoscope;
mod netcdf;
mod nid;
mod opd;
mod opdx;
mod plu;
mod plux;
pub mod scale;
mod scan;
mod sdf;
mod sur;
#[cfg(test)]
mod testing;
mod tiff;
mod tmd;
mod wsxm;
mod x3p;
mod xyz;

use std::fmt;
use std::path::{Path, PathBuf};

use ndarray::Array2;

pub use self::binary::{Invalid, RawSamples};
pub use self::gsf::write_gsf;
pub use self::netcdf::write_netcdf;
pub use self::scale::{Overrides, ScaleError, Scaled, ScaledProfile, Setting, Source, to_profile, to_surface};
pub use self::scan::{Channel, ChannelData, SampleSource, Scan};
pub use self::tiff::{write_float_tiff, write_float_tiff_annotated, write_float_tiff_with_unit};
pub use crate::files::write_atomically;

/// Formats asperity reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    /// TIFF (classic or BigTIFF).
    Tiff,
    /// Park Systems / PSIA TIFF: heights from private tag 50434.
    ParkTiff,
    /// Text matrix, rows = y.
    AsciiMatrix,
    /// Text `x y z` list on a regular grid.
    Xyz,
    /// Text profile: `x height` columns, or one column of heights.
    TextProfile,
    /// Gwyddion Simple Field.
    Gsf,
    /// ISO 5436-2 X3P.
    X3p,
    /// Digital Surf SUR.
    Sur,
    /// Bruker / Veeco / Digital Instruments Nanoscope.
    Nanoscope,
    /// Gwyddion native GWY.
    Gwy,
    /// Wyko / Veeco / Bruker OPD.
    Opd,
    /// Bruker Dektak OPDx.
    Opdx,
    /// Igor Binary Wave (Asylum Research).
    Ibw,
    /// Nanosurf NID / EZD.
    Nid,
    /// WSxM `.top`, `.stp`.
    Wsxm,
    /// FRT MicroProf `.frt`.
    Frt,
    /// Sensofar PLU.
    Plu,
    /// Sensofar PLUx (zip archive).
    Plux,
    /// Zygo MetroPro `.dat`.
    MetroPro,
    /// ISO 25178-71 SDF (ASCII or binary).
    Sdf,
    /// Alicona AL3D.
    Al3d,
    /// Molecular Imaging / Agilent `.mi`.
    Mi,
    /// Image Metrology BCR / BCRF.
    Bcr,
    /// TrueMap / TMD.
    Tmd,
    /// NetCDF, as SurfaceTopography and contact.engineering write it.
    NetCdf,
}

impl Format {
    /// The format's name for people: `Digital Surf SUR`.
    pub fn name(&self) -> &'static str {
        match self {
            Format::Tiff => "TIFF",
            Format::ParkTiff => "Park Systems TIFF",
            Format::AsciiMatrix => "text matrix",
            Format::Xyz => "XYZ list",
            Format::TextProfile => "text profile",
            Format::Gsf => "Gwyddion GSF",
            Format::X3p => "X3P",
            Format::Sur => "Digital Surf SUR",
            Format::Nanoscope => "Bruker Nanoscope",
            Format::Gwy => "Gwyddion GWY",
            Format::Opd => "Wyko OPD",
            Format::Opdx => "Dektak OPDx",
            Format::Ibw => "Igor Binary Wave",
            Format::Nid => "Nanosurf NID",
            Format::Wsxm => "WSxM",
            Format::Frt => "FRT MicroProf",
            Format::Plu => "Sensofar PLU",
            Format::Plux => "Sensofar PLUx",
            Format::MetroPro => "Zygo MetroPro",
            Format::Sdf => "SDF",
            Format::Al3d => "Alicona AL3D",
            Format::Mi => "Molecular Imaging MI",
            Format::Bcr => "Image Metrology BCR",
            Format::Tmd => "TrueMap TMD",
            Format::NetCdf => "NetCDF",
        }
    }
}

impl fmt::Display for Format {
    /// The short name used in reports and JSON: `sur`, `nanoscope`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::Tiff => "tiff",
            Format::ParkTiff => "park-tiff",
            Format::AsciiMatrix => "ascii-matrix",
            Format::Xyz => "xyz",
            Format::TextProfile => "text-profile",
            Format::Gsf => "gsf",
            Format::X3p => "x3p",
            Format::Sur => "sur",
            Format::Nanoscope => "nanoscope",
            Format::Gwy => "gwy",
            Format::Opd => "opd",
            Format::Opdx => "opdx",
            Format::Ibw => "ibw",
            Format::Nid => "nid",
            Format::Wsxm => "wsxm",
            Format::Frt => "frt",
            Format::Plu => "plu",
            Format::Plux => "plux",
            Format::MetroPro => "metropro",
            Format::Sdf => "sdf",
            Format::Al3d => "al3d",
            Format::Mi => "mi",
            Format::Bcr => "bcr",
            Format::Tmd => "tmd",
            Format::NetCdf => "netcdf",
        })
    }
}

/// What went wrong in reading a file (without the path).
#[derive(Debug, thiserror::Error)]
pub enum ReadProblem {
    /// The file could not be opened or read (the message is the cause's,
    /// which is therefore not also its `source()`).
    #[error("{0}")]
    Io(std::io::Error),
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
    /// A file of a known format whose content is damaged or inconsistent.
    #[error("{}: {message}", format.name())]
    Malformed {
        /// The format the file was detected as.
        format: Format,
        /// What is wrong, with the offset or field where it is.
        message: String,
    },
    /// The channel asked for is not in the file.
    #[error("{0}")]
    NoChannel(String),
    /// Decoding the map would need more memory than this process may take.
    #[error(transparent)]
    TooLarge(#[from] crate::memory::TooLarge),
    /// A format or variant that asperity does not read.
    #[error("unsupported format: {0}")]
    Unsupported(String),
}

impl ReadProblem {
    /// The problem with the file's text it quotes made printable
    /// ([`crate::printable::escaped`]).
    pub fn printable(mut self) -> Self {
        match &mut self {
            ReadProblem::Io(e) => {
                if let std::borrow::Cow::Owned(safe) = crate::printable::escaped(&e.to_string()) {
                    *e = std::io::Error::new(e.kind(), safe);
                }
            }
            ReadProblem::Line { message: text, .. }
            | ReadProblem::Malformed { message: text, .. }
            | ReadProblem::NoData(text)
            | ReadProblem::Tiff(text)
            | ReadProblem::Gsf(text)
            | ReadProblem::X3p(text)
            | ReadProblem::NoChannel(text)
            | ReadProblem::Unsupported(text) => crate::printable::escape_in_place(text),
            ReadProblem::Empty | ReadProblem::TooLarge(_) => {}
        }
        self
    }
}

impl From<std::io::Error> for ReadProblem {
    fn from(e: std::io::Error) -> Self {
        ReadProblem::Io(e)
    }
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

/// One channel read from a file, with the scale the file states.
#[derive(Clone, Debug, PartialEq)]
pub struct HeightMap {
    /// Values as stored (times a vendor gain where the format defines one),
    /// shape `(ny, nx)`, rows = y; a profile has one row. NaN at undefined
    /// points.
    pub values: Array2<f64>,
    /// SI units (metres for heights) per value, when the file says.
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
    /// What the values are: heights, pressures (for maps asperity wrote), or
    /// something else (`unit` says what).
    pub quantity: Quantity,
    /// The channel's name.
    pub channel: String,
    /// The unit of the values as the file names it, where it names one.
    pub unit: Option<String>,
    /// Every channel of the file, `0 'Height' (nm), 1 'Phase' (deg)`, for
    /// messages that ask the user to choose one.
    pub channel_list: String,
}

impl HeightMap {
    /// True for a line scan (one row of values).
    pub fn is_profile(&self) -> bool {
        self.values.nrows() == 1
    }
}

/// What the values of a map are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Quantity {
    /// Heights or gaps (m).
    #[default]
    Length,
    /// Pressures (Pa).
    Pressure,
    /// Gaps between two bodies (m): the gap map of a solution asperity
    /// wrote. A length, but not the heights of a surface.
    Gap,
    /// The elastic deflection `u = K p` of a contact solution asperity wrote
    /// (m): a length, but not the heights of a surface.
    Displacement,
    /// Anything else (a phase, a voltage, a force): not heights.
    Other,
}

impl Quantity {
    /// The SI unit (empty for other quantities).
    pub fn unit(&self) -> &'static str {
        match self {
            Quantity::Length | Quantity::Gap | Quantity::Displacement => "m",
            Quantity::Pressure => "Pa",
            Quantity::Other => "",
        }
    }
}

/// Options of the readers.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Page of a multi-page TIFF, from 0.
    pub page: usize,
    /// The channel to use, by name or index (from 0); `None` for the
    /// default, the first channel of heights.
    pub channel: Option<String>,
}

/// One reader: how it knows its format from the bytes, and how it reads it.
struct Reader {
    format: Format,
    sniff: fn(&[u8]) -> bool,
    read: fn(&[u8], &ReadOptions) -> Result<Scan, ReadProblem>,
}

/// The readers, asked in this order whether the bytes are theirs: formats
/// with magic bytes first, text last.
const READERS: &[Reader] = &[
    Reader { format: Format::Tiff, sniff: tiff::sniff, read: |b, o| tiff::read_tiff(b, o.page) },
    Reader { format: Format::Gsf, sniff: gsf::sniff, read: |b, _| gsf::read_gsf(b) },
    Reader { format: Format::X3p, sniff: x3p::sniff, read: |b, _| x3p::read_x3p(b) },
    Reader { format: Format::Sur, sniff: sur::sniff, read: |b, _| sur::read(b) },
    Reader { format: Format::Opd, sniff: opd::sniff, read: |b, _| opd::read(b) },
    Reader { format: Format::Opdx, sniff: opdx::sniff, read: |b, _| opdx::read(b) },
    Reader { format: Format::Frt, sniff: frt::sniff, read: |b, _| frt::read(b) },
    Reader { format: Format::Nid, sniff: nid::sniff, read: |b, _| nid::read(b) },
    Reader { format: Format::Wsxm, sniff: wsxm::sniff, read: |b, _| wsxm::read(b) },
    Reader { format: Format::Mi, sniff: mi::sniff, read: |b, _| mi::read(b) },
    Reader { format: Format::Bcr, sniff: bcr::sniff, read: |b, _| bcr::read(b) },
    Reader { format: Format::Al3d, sniff: al3d::sniff, read: |b, _| al3d::read(b) },
    Reader { format: Format::Nanoscope, sniff: nanoscope::sniff, read: |b, _| nanoscope::read(b) },
    Reader { format: Format::Gwy, sniff: gwy::sniff, read: |b, _| gwy::read(b) },
    Reader { format: Format::Ibw, sniff: ibw::sniff, read: |b, _| ibw::read(b) },
    Reader { format: Format::Plux, sniff: plux::sniff, read: |b, _| plux::read(b) },
    Reader { format: Format::MetroPro, sniff: metropro::sniff, read: |b, _| metropro::read(b) },
    Reader { format: Format::Sdf, sniff: sdf::sniff, read: |b, _| sdf::read(b) },
    Reader { format: Format::Tmd, sniff: tmd::sniff, read: |b, _| tmd::read(b) },
    Reader { format: Format::NetCdf, sniff: netcdf::sniff, read: |b, _| netcdf::read(b) },
    Reader { format: Format::Plu, sniff: plu::sniff, read: |b, _| plu::read(b) },
];

/// Formats known by their first bytes that asperity does not read, with
/// what the user can do.
fn known_unsupported(bytes: &[u8]) -> Option<String> {
    const EXPORT: &str = "open it in Gwyddion (or the instrument's software) and export it as GSF or X3P";
    let starts = |m: &[u8]| bytes.starts_with(m);
    let what = if starts(b"VK3_") || starts(b"VK4_") {
        "Keyence VK3/VK4 file"
    } else if starts(b"VK6") || starts(b"VK7") {
        "Keyence VK6/VK7 file"
    } else if starts(b"KPK0") || starts(b"KPK1") {
        "Keyence ZON file"
    } else if starts(b"\x89HDF\r\n\x1a\n") {
        "HDF5 file (Zygo DATX, NetCDF 4 or another HDF5 layout)"
    } else if starts(b"\xd0\xcf\x11\xe0\xa1\xb1\x1a\xe1") {
        "OLE compound file (Digital Surf MountainsMap .mnt, or an Office document)"
    } else if starts(b"\x01\xb0\x93\xff") {
        "NT-MDT MDT file"
    } else if starts(b"OLYMPUSRAWFORMAT") {
        "Olympus OIR file"
    } else if starts(b"OmniSurf3D") {
        "OmniSurf3D file"
    } else if starts(b"Zeta-Instruments") {
        "Zeta Instruments ZMG file"
    } else if starts(b"\x93NUMPY") {
        "NumPy array file"
    } else if starts(b"MATLAB ") {
        "MATLAB MAT-file"
    } else if starts(b"PK\x03\x04") {
        "zip archive that is neither X3P (main.xml) nor Sensofar PLUx (index.xml)"
    } else if starts(b"\x89PNG") || starts(b"\xff\xd8\xff") {
        "picture (PNG or JPEG) without height values"
    } else {
        return None;
    };
    Some(format!("{what}: not supported; {EXPORT}"))
}

/// Reads every channel of the file in `path`, detecting its format from the
/// content.
pub fn read_scan(path: &Path, options: &ReadOptions) -> Result<Scan, ReadError> {
    let wrap = |problem| ReadError { path: path.to_path_buf(), problem };
    // A FIFO would block and a device never end: only regular files are read.
    crate::files::regular_file(path).map_err(|e| wrap(ReadProblem::Io(e)))?;
    let bytes = std::fs::read(path).map_err(|e| wrap(ReadProblem::Io(e)))?;
    scan_bytes(&bytes, options).map_err(wrap)
}

/// Reads the channel `options.channel` (or the default channel) of the file
/// in `path`.
pub fn read_height_map(path: &Path, options: &ReadOptions) -> Result<HeightMap, ReadError> {
    let scan = read_scan(path, options)?;
    // The file's bytes are gone by now: raw samples are read again from the
    // file, for the one channel used.
    scan.into_map(options.channel.as_deref(), SampleSource::File(path))
        .map_err(|problem| ReadError { path: path.to_path_buf(), problem })
}

/// Reads one channel of a file held in memory.
pub fn read_bytes(bytes: &[u8], options: &ReadOptions) -> Result<HeightMap, ReadProblem> {
    scan_bytes(bytes, options)?.into_map(options.channel.as_deref(), SampleSource::Bytes(bytes))
}

/// The format of `bytes`, as the readers tell it (`None` for text that no
/// reader claims, and for bytes of no known format).
pub fn detect_format(bytes: &[u8]) -> Option<Format> {
    READERS.iter().find(|r| (r.sniff)(bytes)).map(|r| r.format)
}

/// Reads every channel of a file held in memory. Every text taken from the
/// file (channel names, units, metadata, notes, warnings, and the file's
/// text quoted in an error) comes back printable: its control characters
/// escaped ([`crate::printable`]), whatever the reader.
pub fn scan_bytes(bytes: &[u8], options: &ReadOptions) -> Result<Scan, ReadProblem> {
    read_any(bytes, options).map(Scan::printable).map_err(ReadProblem::printable)
}

/// [`scan_bytes`] before its text is made printable.
fn read_any(bytes: &[u8], options: &ReadOptions) -> Result<Scan, ReadProblem> {
    if bytes.is_empty() {
        return Err(ReadProblem::Empty);
    }
    let reader = READERS.iter().find(|r| (r.sniff)(bytes));
    if options.page > 0 && reader.is_none_or(|r| r.format != Format::Tiff) {
        return Err(ReadProblem::Unsupported("pages other than the first exist only in TIFF files".into()));
    }
    if let Some(reader) = reader {
        let scan = (reader.read)(bytes, options)?;
        if scan.channels.is_empty() {
            return Err(ReadProblem::NoData(format!("the {} file holds no data channel", reader.format.name())));
        }
        return Ok(scan);
    }
    if let Some(what) = known_unsupported(bytes) {
        return Err(ReadProblem::Unsupported(what));
    }
    match as_text(bytes) {
        Some(text) => ascii::parse_text(&text),
        None => {
            let shown: Vec<String> = bytes.iter().take(8).map(|b| format!("{b:02x}")).collect();
            Err(ReadProblem::Unsupported(format!(
                "binary data of unknown type (first bytes {}); if it is a height map, open it in Gwyddion \
                 and export it as GSF or X3P",
                shown.join(" ")
            )))
        }
    }
}

/// The bytes as text, if they are: UTF-8, or (for instrument exports that
/// write `µ` as one byte) Latin-1 without control characters; never with NUL.
fn as_text(bytes: &[u8]) -> Option<std::borrow::Cow<'_, str>> {
    let head = &bytes[..bytes.len().min(4096)];
    let control = |b: &u8| *b < 0x20 && !matches!(b, b'\n' | b'\r' | b'\t' | 0x0c);
    if head.iter().any(control) {
        return None;
    }
    match std::str::from_utf8(bytes) {
        Ok(s) => Some(std::borrow::Cow::Borrowed(s)),
        Err(_) if !bytes.iter().any(control) => Some(std::borrow::Cow::Owned(binary::latin1_or_utf8(bytes))),
        Err(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_are_told_by_their_first_bytes() {
        assert_eq!(detect_format(b"II*\0rest"), Some(Format::Tiff));
        assert_eq!(detect_format(b"MM\0*rest"), Some(Format::Tiff));
        assert_eq!(detect_format(b"II+\0rest"), Some(Format::Tiff));
        assert_eq!(detect_format(b"Gwyddion Simple Field 1.0\nXRes"), Some(Format::Gsf));
        assert_eq!(detect_format(b"1 2 3\n4 5 6\n"), None);
    }

    /// A zip archive of the named entries (stored).
    fn zip_of(entries: &[(&str, &[u8])]) -> Vec<u8> {
        use std::io::Write;
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut zip = zip::ZipWriter::new(&mut buf);
        let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
        for (name, data) in entries {
            zip.start_file(*name, options).unwrap();
            zip.write_all(data).unwrap();
        }
        zip.finish().unwrap();
        buf.into_inner()
    }

    /// The first bytes of a file of every format a reader claims (padded with
    /// zeros to 4 KiB, as a file would go on), with its format.
    fn heads() -> Vec<(Vec<u8>, Format)> {
        // An Igor binary wave, version 5: the headers' 16-bit sum is 0.
        let mut ibw = vec![0u8; 384];
        ibw[0] = 5;
        ibw[2..4].copy_from_slice(&(-5i16).to_le_bytes());
        // A PLU header: a date, a topography, format 2000, a 1 x 1 layer.
        let mut plu = vec![0u8; 512];
        plu[..24].copy_from_slice(b"Fri Mar 10 16:35:59 2023");
        plu[428] = 3;
        plu[500] = 1;
        plu[504] = 1;
        let mut out: Vec<(Vec<u8>, Format)> = vec![
            (b"II*\0\x08\0\0\0".to_vec(), Format::Tiff),
            (b"MM\0+\0\x08\0\0".to_vec(), Format::Tiff),
            (b"Gwyddion Simple Field 1.0\nXRes = 2\n".to_vec(), Format::Gsf),
            (zip_of(&[("main.xml", b"<x/>")]), Format::X3p),
            (b"DIGITAL SURF".to_vec(), Format::Sur),
            (b"DSCOMPRESSED".to_vec(), Format::Sur),
            (b"\x01\x00Directory".to_vec(), Format::Opd),
            (b"VCA DATA\x01\x00\x00\x55".to_vec(), Format::Opdx),
            (b"FRTM_GLIDERV1.00".to_vec(), Format::Frt),
            (b"[DataSet]\r\nVersion=2\r\n".to_vec(), Format::Nid),
            (b"WSxM file copyright UAM\r\nSxM Image file\r\n".to_vec(), Format::Wsxm),
            (b"fileType      Image\n".to_vec(), Format::Mi),
            (b"fileformat = bcrstm\n".to_vec(), Format::Bcr),
            (b"AliconaImaging\0\r\nVersion".to_vec(), Format::Al3d),
            (b"\\*File list\r\n\\Version: 0x09300201\r\n".to_vec(), Format::Nanoscope),
            (b"GWYPGwyContainer\0".to_vec(), Format::Gwy),
            (ibw, Format::Ibw),
            (zip_of(&[("index.xml", b"<xml><GENERAL><IMAGE_SIZE_X>2</IMAGE_SIZE_X></GENERAL></xml>")]), Format::Plux),
            (vec![0x88, 0x1b, 0x03, 0x70], Format::MetroPro),
            (b"aISO-1.0\n".to_vec(), Format::Sdf),
            (b"bISO-1.0".to_vec(), Format::Sdf),
            (b"Binary TrueMap Data File v2.0\r\n\0".to_vec(), Format::Tmd),
            (b"CDF\x01\0\0\0\0".to_vec(), Format::NetCdf),
            (b"CDF\x02\0\0\0\0".to_vec(), Format::NetCdf),
            (plu, Format::Plu),
        ];
        for (head, format) in &mut out {
            if !matches!(format, Format::X3p | Format::Plux) {
                head.resize(head.len().max(4096), 0);
            }
        }
        out
    }

    #[test]
    fn no_reader_claims_the_first_bytes_of_another_format() {
        let heads = heads();
        // Every reader is covered, and every head is claimed by its own reader alone.
        for r in READERS {
            assert!(heads.iter().any(|(_, f)| *f == r.format), "no head of {}", r.format);
        }
        for (head, format) in &heads {
            assert_eq!(detect_format(head), Some(*format), "{format}");
            for r in READERS.iter().filter(|r| r.format != *format) {
                assert!(!(r.sniff)(head), "the {} reader claims a {format} file", r.format);
            }
        }
        // Text, pictures and formats that are not read are claimed by none.
        for other in [
            &b"1 2 3\n4 5 6\n"[..],
            b"WSxM file copyright UAM\r\nWSxM ASCII Matrix file\r\n1 2\r\n",
            b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR",
            b"\x89HDF\r\n\x1a\n\0\0\0\0",
            b"\x01\xb0\x93\xff\0\0\0\0",
            b"\x00\x05\0\0\0\0\0\0",
            b"\x05\x00\0\0\0\0\0\0",
            b"VK4_\0\0\0\0",
        ] {
            let mut head = other.to_vec();
            head.resize(4096, 0);
            for bytes in [other, &head[..]] {
                assert_eq!(detect_format(bytes), None, "{:?}", String::from_utf8_lossy(&bytes[..8]));
            }
        }
        assert_eq!(detect_format(&zip_of(&[("other.xml", b"<x/>")])), None);
    }

    #[test]
    fn known_formats_that_are_not_read_say_what_they_are_and_what_to_do() {
        for (bytes, what) in [(&b"VK4_\0\0\0\0"[..], "Keyence VK3/VK4"), (b"\x89HDF\r\n\x1a\n\0", "HDF5")] {
            let e = scan_bytes(bytes, &ReadOptions::default()).unwrap_err().to_string();
            assert!(e.contains(what) && e.contains("not supported") && e.contains("export it as GSF"), "{e}");
        }
        let e = scan_bytes(b"\x00\x9f\x92\x96\xff", &ReadOptions::default()).unwrap_err().to_string();
        assert!(e.contains("unknown type (first bytes 00 9f 92 96 ff)") && e.contains("Gwyddion"), "{e}");
    }

    #[test]
    fn latin1_text_is_read_as_text() {
        let scan = scan_bytes(b"# Value units: \xb5m\n1 2\n3 4\n", &ReadOptions::default()).unwrap();
        assert_eq!(scan.channels[0].value_scale, Some(1e-6));
    }

    #[test]
    fn empty_input_is_refused() {
        assert!(matches!(read_bytes(b"", &ReadOptions::default()), Err(ReadProblem::Empty)));
    }

    /// Every text of a scan, or the message of the error.
    fn texts(result: &Result<Scan, ReadProblem>) -> Vec<String> {
        match result {
            Err(e) => vec![e.to_string()],
            Ok(scan) => {
                let mut all: Vec<String> = scan.notes.iter().chain(&scan.warnings).cloned().collect();
                for c in &scan.channels {
                    all.push(c.name.clone());
                    all.extend(c.unit.clone());
                }
                for (k, v) in &scan.metadata {
                    all.extend([k.clone(), v.clone()]);
                }
                all
            }
        }
    }

    #[test]
    fn text_quoted_from_a_file_comes_back_printable_whatever_the_reader() {
        let safe = |r: &Result<Scan, ReadProblem>| texts(r).iter().all(|t| !t.chars().any(crate::printable::is_unsafe));
        // A GSF whose title and unit hold escape sequences.
        let gsf = |title: &str, unit: &str| {
            let mut b = format!("Gwyddion Simple Field 1.0\nXRes = 2\nYRes = 1\nTitle = {title}\nZUnits = {unit}\n")
                .into_bytes();
            b.push(0);
            while b.len() % 4 != 0 {
                b.push(0);
            }
            b.extend_from_slice(&[0u8; 8]);
            b
        };
        let scan = scan_bytes(&gsf("\x1b[31mred\x1b]0;pwned\x07", "m"), &ReadOptions::default()).unwrap();
        assert_eq!(scan.channels[0].name, "\\x1b[31mred\\x1b]0;pwned\\x07");
        let e = scan_bytes(&gsf("t", "\x1b[2J"), &ReadOptions::default()).unwrap_err().to_string();
        assert!(e.contains("ZUnits = \\x1b[2J is not a length unit"), "{e}");
        // Latin-1 text with the 8-bit CSI (0x9b) and a bidirectional override
        // in UTF-8, in a channel name and in a token that is not a number.
        let text = b"# Channel: a\x9b2Jb\n# Value units: nm\n1 2\n3 4\n";
        assert_eq!(scan_bytes(text, &ReadOptions::default()).unwrap().channels[0].name, "a\\u{9b}2Jb");
        let text = "1 2\n3 x\u{202e}y\n".as_bytes();
        let e = scan_bytes(text, &ReadOptions::default()).unwrap_err().to_string();
        assert!(e.contains("x\\u{202e}y") && safe(&Err(ReadProblem::NoData(e.clone()))), "{e}");
        // Every reader, on damaged copies of its format's first bytes with
        // control characters written in: whatever it says is printable.
        const CONTROLS: &[u8] = b"\x1b\x9b\x07\x08\r\n\x00=:[ ";
        for (head, format) in heads() {
            testing::Damage { palette: CONTROLS, cut_every: 5 }.copies(&head, 400, |bytes| {
                let result = scan_bytes(bytes, &ReadOptions::default());
                assert!(safe(&result), "{format:?}: {:?}", texts(&result));
            });
        }
    }
}

/// Entry points for the fuzz targets (`fuzz/`): each reader on raw input.
#[doc(hidden)]
pub mod fuzzing {
    use super::{Format, READERS, ReadOptions, SampleSource, Scan};
    use crate::surface::{HolePolicy, Level};

    /// What the commands do with a file that was read: every channel
    /// decoded, scaled (a pixel size and height scale given where the file
    /// has none), levelled, its holes filled and its statistics taken.
    fn downstream(bytes: &[u8], scan: Result<Scan, super::ReadProblem>) {
        let Ok(scan) = scan else { return };
        let _ = scan.default_channel();
        for index in 0..scan.channels.len() {
            let Ok(map) = scan.clone().into_channel(index, SampleSource::Bytes(bytes)) else {
                continue;
            };
            let overrides = super::Overrides {
                pixel_size: map.pixel_size.is_none().then_some(1e-6),
                height_scale: map.height_scale.is_none().then_some(1e-9),
                ..Default::default()
            };
            if map.is_profile() {
                if let Ok(p) = super::to_profile(map, &overrides) {
                    let _ = p.profile.level(Level::Plane).map(|l| l.stats());
                }
                continue;
            }
            let Ok(scaled) = super::to_surface(map, &overrides) else { continue };
            let _ = scaled.surface.stats();
            if let Ok(levelled) = scaled.surface.level(Level::Plane) {
                let _ = levelled.surface.for_contact(HolePolicy::Fill);
            }
        }
    }

    /// The reader of `format` on `bytes`, whatever its detection says, then
    /// what the commands do with the result.
    pub fn read_as(format: Format, bytes: &[u8]) {
        let reader = READERS.iter().find(|r| r.format == format).expect("every fuzzed format has a reader");
        let _ = (reader.sniff)(bytes);
        downstream(bytes, (reader.read)(bytes, &ReadOptions::default()));
    }
    /// The TIFF reader (first page).
    pub fn tiff(bytes: &[u8]) {
        read_as(Format::Tiff, bytes);
    }
    /// The text readers (matrix, XYZ, profiles).
    pub fn text(bytes: &[u8]) {
        if let Ok(s) = std::str::from_utf8(bytes) {
            downstream(bytes, super::ascii::parse_text(s));
        }
    }
    /// The GSF reader.
    pub fn gsf(bytes: &[u8]) {
        read_as(Format::Gsf, bytes);
    }
    /// The X3P reader.
    pub fn x3p(bytes: &[u8]) {
        read_as(Format::X3p, bytes);
    }
    /// Detection and dispatch, as for a file.
    pub fn any(bytes: &[u8]) {
        downstream(bytes, super::scan_bytes(bytes, &ReadOptions::default()));
    }
}
