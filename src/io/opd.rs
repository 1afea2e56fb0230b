//! Wyko / Veeco / Bruker OPD (Vision software of the white-light
//! interferometers): two bytes `01 00`, then a directory of 24-byte block
//! entries (16-byte name, type u16, length i32, attribute u16, little-endian)
//! whose first entry is the `Directory` itself; the blocks' contents follow
//! the directory in its order, each taking its stated length.
//!
//! Block types: 3 array (width u16, height u16, bytes per element u16:
//! 1 unsigned byte, 2 int16, 4 float32; then the elements, column after
//! column from the bottom row up), 5 text, 6 short, 7 float, 8 double,
//! 12 long; others are skipped. Height arrays (`RAW_DATA`, `RAW DATA`,
//! `Raw`, `OPD`, `SAMPLE_DATA`) are in units of `Wavelength` (nm) divided by
//! `Mult` (default 1); their pixels are `Pixel_size` (mm) wide and
//! `Aspect` (default 1) times as high. Elements at or above 1e38 (float) or
//! 32766 (int16) are undefined. Other arrays (`Image`, `Intensity`,
//! `SecArr_0`...) are channels of intensities.

use super::binary::{Cursor, Endian, Invalid, Sample};
use super::{Channel, Format, Quantity, ReadProblem, Scan};

const MAGIC: &[u8] = b"\x01\x00Directory";
const ENTRY: usize = 24;
const TYPE_DIRECTORY: u16 = 1;
const TYPE_ARRAY: u16 = 3;
const TYPE_TEXT: u16 = 5;
const TYPE_SHORT: u16 = 6;
const TYPE_FLOAT: u16 = 7;
const TYPE_DOUBLE: u16 = 8;
const TYPE_LONG: u16 = 12;

/// Arrays that hold heights.
const HEIGHT_ARRAYS: [&str; 5] = ["RAW_DATA", "RAW DATA", "Raw", "OPD", "SAMPLE_DATA"];
/// Float elements at or above 1e38 (as a float32) are undefined; files
/// write 1.7e38.
const BAD_FLOAT: f64 = 1e38_f32 as f64;
/// Int16 elements at or above this are undefined.
const BAD_INT16: f64 = 32766.0;

/// True for a Wyko OPD file.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Opd, message: message.into() }
}

/// One directory entry and where its contents are.
struct Block {
    name: String,
    kind: u16,
    offset: usize,
    len: usize,
}

/// A number held by a block of a scalar type (its length decides the width,
/// as some writers give a type that does not match).
fn number(bytes: &[u8], b: &Block) -> Option<f64> {
    let mut c = Cursor::new(bytes, Format::Opd).at(b.offset).ok()?;
    let e = Endian::Little;
    let v = match (b.kind, b.len) {
        (TYPE_SHORT | TYPE_FLOAT, 2) => f64::from(c.i16(e).ok()?),
        (TYPE_SHORT | TYPE_LONG, 4..) => f64::from(c.i32(e).ok()?),
        (TYPE_FLOAT, 4..) => f64::from(c.f32(e).ok()?),
        (TYPE_DOUBLE, 8..) => c.f64(e).ok()?,
        _ => return None,
    };
    v.is_finite().then_some(v)
}

fn text(bytes: &[u8], b: &Block) -> Option<String> {
    if b.kind != TYPE_TEXT {
        return None;
    }
    let mut c = Cursor::new(bytes, Format::Opd).at(b.offset).ok()?;
    let s = c.text(b.len.min(4096)).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

/// Reads the directory: every entry with its contents inside the file.
fn directory(bytes: &[u8]) -> Result<Vec<Block>, ReadProblem> {
    let mut c = Cursor::new(bytes, Format::Opd);
    c.seek(2)?;
    if c.remaining() < ENTRY {
        return Err(bad("the file ends inside the directory entry at byte 2: truncated?"));
    }
    let name = c.text(16)?;
    let kind = c.u16(Endian::Little)?;
    let len = c.i32(Endian::Little)?;
    let _attribute = c.u16(Endian::Little)?;
    if name.trim() != "Directory" || kind != TYPE_DIRECTORY {
        return Err(bad(format!("the first block (byte 2) is '{name}' of type {kind}, not the Directory (type 1)")));
    }
    let len = usize::try_from(len).ok().filter(|&l| l >= ENTRY && l % ENTRY == 0).ok_or_else(|| {
        bad(format!("the Directory length (byte 20) is {len}, not a positive multiple of the {ENTRY}-byte entry"))
    })?;
    let entries_end = 2usize.checked_add(len).filter(|&e| e <= bytes.len()).ok_or_else(|| {
        bad(format!(
            "the Directory of {} entries (bytes 2 to {}) runs past the end of the file ({} bytes): truncated?",
            len / ENTRY,
            2 + len,
            bytes.len()
        ))
    })?;
    let mut blocks = Vec::new();
    let mut offset = entries_end;
    while c.pos() < entries_end {
        let at = c.pos();
        let name = c.text(16)?.trim().to_string();
        let kind = c.u16(Endian::Little)?;
        let len = c.i32(Endian::Little)?;
        let _attribute = c.u16(Endian::Little)?;
        // Entries of no length have no contents.
        let len = usize::try_from(len).unwrap_or(0);
        if len == 0 {
            continue;
        }
        let end = offset.checked_add(len).filter(|&e| e <= bytes.len()).ok_or_else(|| {
            bad(format!(
                "block '{name}' (entry at byte {at}) of {len} bytes from byte {offset} runs past the end of the file \
                 ({} bytes): truncated?",
                bytes.len()
            ))
        })?;
        if kind == TYPE_DIRECTORY {
            return Err(bad(format!("block '{name}' (entry at byte {at}) is a second directory")));
        }
        blocks.push(Block { name, kind, offset, len });
        offset = end;
    }
    Ok(blocks)
}

/// Reads an OPD file: every array a channel.
pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    let blocks = directory(bytes)?;
    let find = |name: &str| blocks.iter().find(|b| b.name == name);
    let value = |name: &str| find(name).and_then(|b| number(bytes, b));
    let mut scan = Scan::new(Format::Opd);
    let wavelength = value("Wavelength").filter(|w| *w > 0.0);
    // A factor the file may give, 1 where it does not or gives no positive one.
    let mut factor = |name: &str| match value(name) {
        Some(v) if v > 0.0 => v,
        Some(v) => {
            scan.warnings.push(format!("{name} is {v}; taken as 1"));
            1.0
        }
        None => 1.0,
    };
    let mult = factor("Mult");
    let aspect = factor("Aspect");
    let pixel = value("Pixel_size").filter(|p| *p > 0.0).map(|p| (p * 1e-3, p * 1e-3 * aspect));
    for b in &blocks {
        if b.kind == TYPE_ARRAY {
            continue;
        }
        let v = text(bytes, b).or_else(|| number(bytes, b).map(|v| format!("{v}")));
        if let Some(v) = v {
            scan.metadata.push((b.name.clone(), v));
        }
    }
    for b in blocks.iter().filter(|b| b.kind == TYPE_ARRAY) {
        let mut c = Cursor::new(bytes, Format::Opd);
        c.seek(b.offset)?;
        let what = format!("array '{}' (byte {})", b.name, b.offset);
        if b.len < 6 {
            return Err(bad(format!("{what}: {} bytes, too short for its size fields", b.len)));
        }
        let nx = usize::from(c.u16(Endian::Little)?);
        let ny = usize::from(c.u16(Endian::Little)?);
        let width = c.u16(Endian::Little)?;
        let (sample, invalid) = match width {
            1 => (Sample::U8, Invalid::NonFinite),
            2 => (Sample::I16, Invalid::AtLeast(BAD_INT16)),
            4 => (Sample::F32, Invalid::AtLeast(BAD_FLOAT)),
            w => {
                let m = format!("{what} of {w}-byte elements (1, 2 and 4 are read)");
                if HEIGHT_ARRAYS.contains(&b.name.as_str()) {
                    return Err(ReadProblem::Unsupported(format!("Wyko OPD {m}")));
                }
                scan.warnings.push(format!("{m} not read"));
                continue;
            }
        };
        if nx == 0 || ny == 0 || 6 + nx * ny * sample.size() > b.len {
            return Err(bad(format!(
                "{what}: {nx} x {ny} elements of {width} bytes do not fit in the block's {} bytes",
                b.len
            )));
        }
        let raw = c.raw_samples(nx, ny, sample, Endian::Little, &what)?.column_major().bottom_up().invalid(invalid);
        let heights = HEIGHT_ARRAYS.contains(&b.name.as_str());
        let kind = match sample {
            Sample::U8 => "8-bit",
            Sample::I16 => "int16",
            _ => "float32",
        };
        let channel = if heights {
            match wavelength {
                Some(w) => {
                    scan.notes.push(format!(
                        "{}: {nx} x {ny} {kind}, heights in wavelengths of {w} nm / Mult {mult}",
                        b.name
                    ));
                    Channel {
                        value_scale: Some(1e-9),
                        unit: Some("nm".into()),
                        ..Channel::raw(b.name.clone(), raw.scaled(w / mult, 0.0))
                    }
                }
                None => {
                    scan.warnings.push(format!(
                        "{}: the file has no Wavelength block, so the heights are in unknown units",
                        b.name
                    ));
                    Channel::raw(b.name.clone(), raw)
                }
            }
        } else {
            scan.notes.push(format!("{}: {nx} x {ny} {kind} intensities", b.name));
            Channel { quantity: Quantity::Other, ..Channel::raw(b.name.clone(), raw) }
        };
        scan.channels.push(Channel { pixel_size: pixel, integer: sample != Sample::F32, ..channel });
    }
    if pixel.is_none() {
        scan.warnings.push("the file has no Pixel_size block: the pixel size is not known".into());
    }
    if scan.channels.is_empty() {
        return Err(ReadProblem::NoData("the Wyko OPD file holds no array".into()));
    }
    Ok(scan)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{damaged_copies, read_every_channel};

    enum Content {
        Array(u16, u16, u16, Vec<u8>),
        Text(&'static str, usize),
        Float(f32),
        Short(i16),
        Double(f64),
        Long(i32),
        Empty,
    }

    fn opd(blocks: &[(&str, Content)]) -> Vec<u8> {
        let mut entries = Vec::new();
        let mut payload = Vec::new();
        let entry = |name: &str, kind: u16, len: i32, attr: u16| {
            let mut e = vec![0u8; 16];
            e[..name.len()].copy_from_slice(name.as_bytes());
            e.extend(kind.to_le_bytes());
            e.extend(len.to_le_bytes());
            e.extend(attr.to_le_bytes());
            e
        };
        entries.extend(entry("Directory", 1, ((blocks.len() + 1) * ENTRY) as i32, 0xffff));
        for (name, content) in blocks {
            let (kind, bytes): (u16, Vec<u8>) = match content {
                Content::Array(nx, ny, w, data) => {
                    let mut b = Vec::new();
                    b.extend(nx.to_le_bytes());
                    b.extend(ny.to_le_bytes());
                    b.extend(w.to_le_bytes());
                    b.extend(data);
                    (3, b)
                }
                Content::Text(s, n) => {
                    let mut b = s.as_bytes().to_vec();
                    b.resize(*n, 0);
                    (5, b)
                }
                Content::Float(v) => (7, v.to_le_bytes().to_vec()),
                Content::Short(v) => (6, v.to_le_bytes().to_vec()),
                Content::Double(v) => (8, v.to_le_bytes().to_vec()),
                Content::Long(v) => (12, v.to_le_bytes().to_vec()),
                Content::Empty => (7, Vec::new()),
            };
            entries.extend(entry(name, kind, bytes.len() as i32, 8));
            payload.extend(bytes);
        }
        let mut out = vec![1u8, 0];
        out.extend(entries);
        out.extend(payload);
        out
    }

    /// `f(x, y)` stored column after column, bottom row first.
    fn columns<T>(nx: usize, ny: usize, f: impl Fn(usize, usize) -> T, bytes: impl Fn(T) -> Vec<u8>) -> Vec<u8> {
        let mut out = Vec::new();
        for x in 0..nx {
            for y in (0..ny).rev() {
                out.extend(bytes(f(x, y)));
            }
        }
        out
    }

    fn sample_file(width: u16) -> Vec<u8> {
        let f = |x: usize, y: usize| (10 * y + x) as f64;
        let data = match width {
            1 => columns(3, 2, f, |v| vec![v as u8]),
            2 => columns(
                3,
                2,
                |x, y| if (x, y) == (1, 1) { 32767.0 } else { f(x, y) },
                |v| (v as i16).to_le_bytes().to_vec(),
            ),
            _ => columns(
                3,
                2,
                |x, y| if (x, y) == (2, 0) { 1e38 } else { f(x, y) },
                |v| (v as f32).to_le_bytes().to_vec(),
            ),
        };
        opd(&[
            ("Mult", Content::Short(4)),
            ("Empty", Content::Empty),
            ("RAW_DATA", Content::Array(3, 2, width, data)),
            ("Image", Content::Array(3, 2, 1, columns(3, 2, |x, _| x as u8, |v| vec![v]))),
            ("Date", Content::Text("10/26/2009", 10)),
            ("Wavelength", Content::Float(600.0)),
            ("Aspect", Content::Float(1.5)),
            ("Pixel_size", Content::Float(0.002)),
            ("Magnification", Content::Double(5.0)),
            ("ScannerStartPos", Content::Long(13107)),
            ("Title", Content::Text("", 20)),
        ])
    }

    #[test]
    fn arrays_of_every_element_size_read_with_the_wavelength_scale() {
        for width in [1u16, 2, 4] {
            let bytes = sample_file(width);
            let scan = read(&bytes).unwrap();
            assert_eq!(scan.channels.len(), 2);
            assert_eq!(scan.channels[1].quantity, Quantity::Other);
            let m = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
            assert_eq!(m.channel, "RAW_DATA");
            assert_eq!(m.values.dim(), (2, 3));
            // Row 0 is the top row, y = 0 in the function above.
            assert_eq!(m.values[[1, 2]], 12.0 * 150.0);
            assert_eq!(m.values[[0, 1]], 150.0);
            assert_eq!((m.height_scale, m.unit.as_deref()), (Some(1e-9), Some("nm")));
            let (dx, dy) = m.pixel_size.unwrap();
            assert!((dx / 2e-6 - 1.0).abs() < 1e-7 && (dy / 3e-6 - 1.0).abs() < 1e-7, "{dx} {dy}");
            assert_eq!(m.integer, width != 4);
            let holes = m.values.iter().filter(|v| v.is_nan()).count();
            assert_eq!(holes, if width == 1 { 0 } else { 1 });
        }
        assert!(
            read(&sample_file(2)).unwrap().into_map(None, SampleSource::Bytes(&sample_file(2))).unwrap().values[[1, 1]]
                .is_nan()
        );
    }

    #[test]
    fn scalar_and_text_blocks_are_metadata() {
        let scan = read(&sample_file(4)).unwrap();
        let get = |k: &str| scan.metadata.iter().find(|(n, _)| n == k).map(|(_, v)| v.as_str());
        assert_eq!(get("Date"), Some("10/26/2009"));
        assert_eq!(get("Magnification"), Some("5"));
        assert_eq!(get("ScannerStartPos"), Some("13107"));
        assert_eq!(get("Title"), None);
    }

    #[test]
    fn a_file_without_wavelength_or_pixel_size_states_no_scale() {
        let bytes =
            opd(&[("Raw", Content::Array(2, 1, 4, columns(2, 1, |x, _| x as f32, |v| v.to_le_bytes().to_vec())))]);
        let scan = read(&bytes).unwrap();
        assert!(scan.warnings.iter().any(|w| w.contains("Wavelength")), "{:?}", scan.warnings);
        let m = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!((m.height_scale, m.pixel_size, m.unit), (None, None, None));
        assert_eq!(m.values.dim(), (1, 2));
    }

    #[test]
    fn every_prefix_of_a_file_is_an_error() {
        let bytes = sample_file(2);
        assert!(read(&bytes).is_ok());
        for n in 0..bytes.len() {
            assert!(read(&bytes[..n]).is_err(), "a prefix of {n} bytes read");
        }
    }

    #[test]
    fn damaged_fields_are_named() {
        let mut bytes = sample_file(2);
        bytes[20..24].copy_from_slice(&25i32.to_le_bytes());
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("Directory length (byte 20) is 25"), "{e}");
        let bytes = opd(&[("Raw", Content::Array(3, 3, 4, vec![0; 8]))]);
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("array 'Raw'") && e.contains("3 x 3 elements of 4 bytes"), "{e}");
        let bytes = opd(&[("Raw", Content::Array(1, 1, 8, vec![0; 8]))]);
        assert!(matches!(read(&bytes), Err(ReadProblem::Unsupported(_))));
        let mut bytes = sample_file(1);
        bytes[2..11].copy_from_slice(b"Directorx");
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("not the Directory"), "{e}");
    }

    #[test]
    fn opd_files_are_told_from_other_formats() {
        assert!(sniff(&sample_file(1)));
        for other in
            [&b"DIGITAL SURF"[..], b"\x00\x01Directory", b"VCA DATA\x01\x00\x00U", b"FRTM_GLIDERV1.00", b"\x01\x00"]
        {
            assert!(!sniff(other));
        }
    }

    #[test]
    fn damaged_bytes_never_panic() {
        let bytes = sample_file(4);
        damaged_copies(&bytes, 3000, |b| read_every_channel(b, read));
    }
}
