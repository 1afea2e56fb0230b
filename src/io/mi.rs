//! Molecular Imaging / Agilent PicoView images (`.mi`): a text header of
//! lines whose first 14 characters are the key and the rest the value, then
//! the samples of every buffer, one buffer after the other.
//!
//! Read: `fileType Image` (spectroscopy files are refused), `xPixels` (x,
//! the fast index) and `yPixels`, `xLength` and `yLength` (the scan size in
//! metres). Each `bufferLabel` line starts a buffer, a channel named by its
//! label, with its `bufferRange` and `bufferUnit`. The line `data` ends the
//! header and says how the samples follow it: `BINARY` (or nothing) for
//! little-endian int16, `BINARY_32` for int32, `ASCII` for integers as text,
//! `ASCII_ABSOLUTE` for values as text. Integers are fractions of the full
//! scale: the value is `bufferRange * n / 2^15` (int16, ASCII) or
//! `bufferRange * n / 2^31` (int32), in `bufferUnit`. The last stored line of
//! a buffer is the top row of the image, whatever the scan direction
//! (`scanUp`). An optional RGB `thumbnail` after the buffers is ignored.
//! Lines that start with a space continue the previous value and are
//! skipped.

use ndarray::Array2;

use super::binary::{Cursor, Endian, MAX_POINTS, Sample, grid_size, latin1_or_utf8};
use super::{Channel, ChannelData, Format, Quantity, ReadProblem, Scan};
use crate::units::length_unit_factor;

/// Width of the key column of every header line.
const KEY_WIDTH: usize = 14;

/// True for a Molecular Imaging file: the first key is `fileType`.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    bytes.len() > KEY_WIDTH && bytes.starts_with(b"fileType") && bytes[8..KEY_WIDTH].iter().all(|&b| b == b' ')
}

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Mi, message: message.into() }
}

/// `key value` pairs of one part of the header (the file, or a buffer).
#[derive(Default)]
struct Fields {
    entries: Vec<(String, String)>,
}

impl Fields {
    fn get(&self, key: &str) -> Option<&str> {
        self.entries.iter().rev().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }
}

/// The header: the file's fields, each buffer's fields, the value of the
/// `data` line and where the samples start.
struct Header {
    file: Fields,
    buffers: Vec<Fields>,
    data: String,
    start: usize,
}

fn parse_header(bytes: &[u8]) -> Result<Header, ReadProblem> {
    let mut file = Fields::default();
    let mut buffers: Vec<Fields> = Vec::new();
    let mut pos = 0;
    while pos < bytes.len() {
        let end = bytes[pos..].iter().position(|&b| b == b'\n').map(|n| pos + n);
        let raw = &bytes[pos..end.unwrap_or(bytes.len())];
        let next = end.map_or(bytes.len(), |e| e + 1);
        let line = latin1_or_utf8(raw);
        let line = line.trim_end_matches('\r');
        if !line.starts_with(' ') && !line.is_empty() {
            let split = line.char_indices().nth(KEY_WIDTH).map_or(line.len(), |(i, _)| i);
            let (key, value) = (line[..split].trim(), line[split..].trim());
            if key == "data" {
                if end.is_none() {
                    return Err(bad("the file ends in the 'data' line, before any sample"));
                }
                return Ok(Header { file, buffers, data: value.to_string(), start: next });
            }
            if key == "bufferLabel" {
                buffers.push(Fields::default());
            }
            let fields = buffers.last_mut().unwrap_or(&mut file);
            fields.entries.push((key.to_string(), value.to_string()));
        }
        pos = next;
    }
    Err(bad("no 'data' line ends the text header: the file is truncated, or not a PicoView image"))
}

/// How the samples are stored.
#[derive(Clone, Copy, PartialEq)]
enum Encoding {
    Binary(Sample),
    /// Integers as text, fractions of 2^15.
    Text,
    /// Values as text.
    TextAbsolute,
}

/// What values in `unit` are, and metres per unit; `A` is ampere unless
/// the buffer holds heights.
fn value_unit(unit: &str, label: &str) -> (Quantity, Option<f64>) {
    let heights = ["topograph", "height", "z"].iter().any(|w| label.to_ascii_lowercase().starts_with(w));
    match unit {
        "" => (Quantity::Length, None),
        "A" if !heights => (Quantity::Other, None),
        u => match length_unit_factor(u) {
            Some(f) => (Quantity::Length, Some(f)),
            None => (Quantity::Other, None),
        },
    }
}

/// Global header keys worth keeping.
const META_KEYS: &[&str] = &[
    "version",
    "dateAcquired",
    "mode",
    "scanSpeed",
    "scanAngle",
    "scanUp",
    "servoSetpoint",
    "bias",
    "xOffset",
    "yOffset",
];

pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    if !sniff(bytes) {
        return Err(bad("the first line is not 'fileType'"));
    }
    let header = parse_header(bytes)?;
    match header.file.get("fileType") {
        Some("Image") => {}
        Some(t) => {
            return Err(ReadProblem::Unsupported(format!(
                "Molecular Imaging file of fileType {t}: only images are read"
            )));
        }
        None => return Err(bad("the header has no fileType")),
    }
    let count = |key: &str| -> Result<i64, ReadProblem> {
        let v = header.file.get(key).ok_or_else(|| bad(format!("the header has no {key}")))?;
        v.parse().map_err(|_| bad(format!("{key} '{v}' is not a whole number")))
    };
    let (nx, ny) = grid_size(Format::Mi, count("xPixels")?, count("yPixels")?, MAX_POINTS, "xPixels, yPixels")?;
    let encoding = match header.data.as_str() {
        "" | "BINARY" => Encoding::Binary(Sample::I16),
        "BINARY_32" => Encoding::Binary(Sample::I32),
        "ASCII" => Encoding::Text,
        "ASCII_ABSOLUTE" => Encoding::TextAbsolute,
        other => {
            return Err(ReadProblem::Unsupported(format!("Molecular Imaging image with data {other}")));
        }
    };
    if header.buffers.is_empty() {
        return Err(ReadProblem::NoData("the MI header has no bufferLabel: no image buffer".into()));
    }
    let mut warnings = Vec::new();
    let pixel_size = pixel_size(&header.file, nx, ny, &mut warnings);
    let mut text_values = match encoding {
        Encoding::Text | Encoding::TextAbsolute => {
            Some(text_samples(&bytes[header.start..], nx * ny, header.buffers.len())?.into_iter())
        }
        Encoding::Binary(_) => None,
    };
    let mut cursor = Cursor::new(bytes, Format::Mi);
    cursor.seek(header.start)?;
    let mut channels = Vec::new();
    for (i, buffer) in header.buffers.iter().enumerate() {
        let label =
            buffer.get("bufferLabel").filter(|l| !l.is_empty()).map_or_else(|| format!("Buffer {i}"), String::from);
        let unit = buffer.get("bufferUnit").unwrap_or("");
        let range = match (encoding, buffer.get("bufferRange")) {
            (Encoding::TextAbsolute, _) => 1.0,
            (_, Some(r)) => r
                .parse::<f64>()
                .ok()
                .filter(|r| r.is_finite())
                .ok_or_else(|| bad(format!("buffer {i} '{label}': bufferRange '{r}' is not a number")))?,
            (_, None) => return Err(bad(format!("buffer {i} '{label}' has no bufferRange"))),
        };
        // A range of 0 would make every value 0: it states no scale.
        let counts = range == 0.0;
        if counts {
            warnings.push(format!("buffer {i} '{label}': bufferRange 0 states no scale: it holds the stored counts"));
        }
        let data = match (encoding, text_values.as_mut()) {
            (Encoding::Binary(sample), _) => {
                let full = if sample == Sample::I16 { 32768.0 } else { 2147483648.0 };
                let what = format!("buffer {i} '{label}'");
                ChannelData::Raw(
                    cursor
                        .raw_samples(nx, ny, sample, Endian::Little, &what)?
                        .scaled(if counts { 1.0 } else { range / full }, 0.0)
                        .bottom_up(),
                )
            }
            (_, Some(values)) => {
                let gain = if encoding == Encoding::Text && !counts { range / 32768.0 } else { 1.0 };
                let stored: Vec<f64> = values.by_ref().take(nx * ny).map(|v| v * gain).collect();
                let mut map = Array2::from_shape_vec((ny, nx), stored).expect("counted samples");
                map.invert_axis(ndarray::Axis(0));
                ChannelData::Values(map.as_standard_layout().into_owned())
            }
            (_, None) => unreachable!("text samples are read for text encodings"),
        };
        let (quantity, value_scale) = value_unit(unit, &label);
        channels.push(Channel {
            name: label,
            data,
            value_scale: value_scale.filter(|_| !counts),
            pixel_size,
            integer: counts,
            quantity,
            unit: (!unit.is_empty()).then(|| unit.to_string()),
        });
    }
    let mut notes = vec![format!(
        "Molecular Imaging image: {} buffers of {nx} x {ny}, data {}, from byte {}",
        channels.len(),
        if header.data.is_empty() { "BINARY" } else { &header.data },
        header.start
    )];
    if let Some(t) = header.file.get("thumbnail") {
        notes.push(format!("the {t} thumbnail after the buffers is not read"));
    } else if matches!(encoding, Encoding::Binary(_)) && cursor.remaining() > 0 {
        notes.push(format!("{} bytes after the last buffer are not read", cursor.remaining()));
    }
    let mut metadata = vec![("vendor".to_string(), "Molecular Imaging / Agilent".to_string())];
    for key in META_KEYS {
        if let Some(v) = header.file.get(key).filter(|v| !v.is_empty()) {
            metadata.push((key.to_string(), v.to_string()));
        }
    }
    Ok(Scan { format: Format::Mi, channels, metadata, notes, warnings })
}

/// The `count` values of each of `buffers` buffers written as text.
fn text_samples(text: &[u8], count: usize, buffers: usize) -> Result<Vec<f64>, ReadProblem> {
    let want = count.checked_mul(buffers).filter(|&n| n <= MAX_POINTS).ok_or_else(|| {
        bad(format!("{buffers} buffers of {count} points are more than a file can hold (a damaged header?)"))
    })?;
    let mut out = Vec::with_capacity(want.min(text.len() / 2 + 1));
    for (k, word) in text.split(|b| b.is_ascii_whitespace()).filter(|w| !w.is_empty()).enumerate() {
        if k >= want {
            return Err(bad(format!("the text data hold more than the {want} values the header states")));
        }
        let v = std::str::from_utf8(word)
            .ok()
            .and_then(|w| w.parse::<f64>().ok())
            .ok_or_else(|| bad(format!("text value {} '{}' is not a number", k + 1, String::from_utf8_lossy(word))))?;
        out.push(if v.is_finite() { v } else { f64::NAN });
    }
    if out.len() < want {
        return Err(bad(format!(
            "the text data hold {} values, {buffers} buffers of {count} points need {want}: truncated?",
            out.len()
        )));
    }
    Ok(out)
}

/// The pixel size from `xLength` and `yLength` (metres).
fn pixel_size(file: &Fields, nx: usize, ny: usize, warnings: &mut Vec<String>) -> Option<(f64, f64)> {
    let length = |key: &str| file.get(key).and_then(|v| v.parse::<f64>().ok()).filter(|v| v.is_finite() && *v > 0.0);
    match (length("xLength"), length("yLength")) {
        (Some(lx), Some(ly)) => Some((lx / nx as f64, ly / ny as f64)),
        _ => {
            warnings.push("the header has no positive xLength and yLength: no pixel size".into());
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{Damage, read_every_channel};

    /// An MI image header of `buffers` (label, unit, range) and `data`.
    fn header(nx: usize, ny: usize, buffers: &[(&str, &str, &str)], data: &str) -> String {
        let line = |k: &str, v: &str| format!("{k:<14}{v}\n");
        let mut h = line("fileType", "Image")
            + &line("version", "PicoView 0x10c04")
            + &line("dateAcquired", "Tue Feb 18 15:00:51 2014")
            + &line("mode", "Contact AFM")
            + "  a continued value\n"
            + &line("xPixels", &nx.to_string())
            + &line("yPixels", &ny.to_string())
            + &line("xLength", "3.0e-006")
            + &line("yLength", "1.0e-006");
        for (label, unit, range) in buffers {
            h += &(line("bufferLabel", label) + &line("bufferRange", range) + &line("bufferUnit", unit));
            h += &line("direction", "Trace");
        }
        h + &line("data", data)
    }

    fn binary(header: &str, stored: &[i64], sample: Sample) -> Vec<u8> {
        let mut out = header.as_bytes().to_vec();
        for &v in stored {
            match sample {
                Sample::I16 => out.extend_from_slice(&(v as i16).to_le_bytes()),
                _ => out.extend_from_slice(&(v as i32).to_le_bytes()),
            }
        }
        out
    }

    fn map(bytes: &[u8], channel: Option<&str>) -> crate::io::HeightMap {
        read(bytes).unwrap().into_map(channel, SampleSource::Bytes(bytes)).unwrap()
    }

    const TWO: &[(&str, &str, &str)] = &[("Topography", "um", "2.0"), ("Deflection", "V", "10")];

    #[test]
    fn every_buffer_is_a_channel_of_bottom_up_rows() {
        for (data, sample, full) in
            [("BINARY", Sample::I16, 32768.0), ("", Sample::I16, 32768.0), ("BINARY_32", Sample::I32, 2147483648.0)]
        {
            let f = full as i64;
            let bytes = binary(&header(2, 2, TWO, data), &[0, f / 2, -f / 4, f / 8, 1, 2, 3, 4], sample);
            let scan = read(&bytes).unwrap();
            assert_eq!(scan.channels.len(), 2);
            assert_eq!((scan.channels[1].quantity, scan.channels[1].unit.as_deref()), (Quantity::Other, Some("V")));
            let m = map(&bytes, None);
            assert_eq!(m.channel, "Topography");
            // The second stored line is the top row; 2 um full scale.
            assert_eq!(m.values.row(0).to_vec(), [-0.5, 0.25], "{data}");
            assert_eq!(m.values.row(1).to_vec(), [0.0, 1.0], "{data}");
            assert_eq!(m.height_scale, Some(1e-6));
            assert_eq!(m.pixel_size, Some((1.5e-6, 0.5e-6)));
            let m = map(&bytes, Some("Deflection"));
            assert!((m.values[[0, 0]] - 3.0 * 10.0 / full).abs() < 1e-15);
        }
    }

    #[test]
    fn a_buffer_range_of_zero_leaves_the_stored_counts() {
        let buffers = [("Topography", "um", "0"), ("Deflection", "V", "10")];
        for (bytes, sample) in [
            (binary(&header(2, 1, &buffers, "BINARY"), &[3, -4, 5, 6], Sample::I16), "BINARY"),
            (format!("{}3 -4\n5 6\n", header(2, 1, &buffers, "ASCII")).into_bytes(), "ASCII"),
        ] {
            let scan = read(&bytes).unwrap();
            assert!(scan.warnings.iter().any(|w| w.contains("bufferRange 0")), "{sample}: {:?}", scan.warnings);
            let c = &scan.channels[0];
            assert!(c.integer && c.value_scale.is_none(), "{sample}: {c:?}");
            assert_eq!(map(&bytes, None).values.row(0).to_vec(), [3.0, -4.0], "{sample}");
            // The other buffer keeps its scale.
            assert!(!scan.channels[1].integer);
            assert_eq!(map(&bytes, Some("Deflection")).values[[0, 0]], 5.0 * 10.0 / 32768.0, "{sample}");
        }
    }

    #[test]
    fn text_samples_are_read() {
        let bytes = format!("{}0 16384\r\n-8192 4096\n1 2 3 4\n", header(2, 2, TWO, "ASCII")).into_bytes();
        let m = map(&bytes, None);
        assert_eq!(m.values.row(0).to_vec(), [-0.5, 0.25]);
        assert_eq!(m.values.row(1).to_vec(), [0.0, 1.0]);
        let bytes = format!("{}0.5 1.5\n", header(2, 1, &TWO[..1], "ASCII_ABSOLUTE")).into_bytes();
        assert_eq!(map(&bytes, None).values.row(0).to_vec(), [0.5, 1.5]);
        let short = format!("{}0.5 1.5 2.5\n", header(2, 2, &TWO[..1], "ASCII_ABSOLUTE"));
        assert!(read(short.as_bytes()).unwrap_err().to_string().contains("truncated"));
        let long = format!("{}1 2 3 4 5\n", header(2, 2, &TWO[..1], "ASCII"));
        assert!(read(long.as_bytes()).unwrap_err().to_string().contains("more than"));
    }

    #[test]
    fn current_in_ampere_is_not_a_height() {
        let buffers = [("Current", "A", "1e-9"), ("Height", "A", "100")];
        let bytes = binary(&header(1, 1, &buffers, "BINARY"), &[1, 1], Sample::I16);
        let scan = read(&bytes).unwrap();
        assert_eq!((scan.channels[0].quantity, scan.channels[0].value_scale), (Quantity::Other, None));
        assert_eq!((scan.channels[1].quantity, scan.channels[1].value_scale), (Quantity::Length, Some(1e-10)));
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = binary(&header(2, 2, TWO, "BINARY"), &[1, 2, 3, 4, 5, 6, 7, 8], Sample::I16);
        assert!(read(&bytes).is_ok());
        for n in 0..bytes.len() {
            assert!(read(&bytes[..n]).is_err(), "a prefix of {n} bytes was read");
        }
        let text = format!("{}1 2 3 4\n5 6 7 8", header(2, 2, TWO, "ASCII"));
        for n in 0..text.len() - 1 {
            assert!(read(&text.as_bytes()[..n]).is_err(), "a prefix of {n} bytes was read");
        }
    }

    #[test]
    fn damaged_fields_are_named() {
        let good = header(2, 1, TWO, "BINARY");
        let data = [1i64, 2, 3, 4];
        for (from, to, says) in [
            ("xPixels       2", "xPixels       two", "xPixels 'two'"),
            ("yPixels       1", "yPixels       0", "grid of 2 x 0"),
            ("bufferRange   10", "bufferRange   ten", "bufferRange 'ten'"),
            ("bufferRange   2.0\n", "", "'Topography' has no bufferRange"),
        ] {
            let e = read(&binary(&good.replace(from, to), &data, Sample::I16)).unwrap_err().to_string();
            assert!(e.contains(says) && e.contains("Molecular Imaging"), "{to}: {e}");
        }
        let e = read(&binary(&good.replace("Image", "Spectroscopy"), &data, Sample::I16)).unwrap_err();
        assert!(matches!(&e, ReadProblem::Unsupported(m) if m.contains("Spectroscopy")), "{e}");
        let e = read(&binary(&good.replace("BINARY", "ASCII_MULTICOLUMN"), &data, Sample::I16)).unwrap_err();
        assert!(matches!(&e, ReadProblem::Unsupported(m) if m.contains("ASCII_MULTICOLUMN")), "{e}");
        let e = read(good.replace("data          BINARY\n", "").as_bytes()).unwrap_err().to_string();
        assert!(e.contains("'data' line"), "{e}");
    }

    #[test]
    fn damaged_bytes_never_panic() {
        let good = binary(&header(2, 2, TWO, "BINARY"), &[1, 2, 3, 4, 5, 6, 7, 8], Sample::I16);
        // Damage where the text header is read: its numbers and separators.
        Damage::TEXT_HEADER.copies(&good, 3000, |b| read_every_channel(b, read));
    }

    #[test]
    fn mi_files_are_told_from_others() {
        assert!(sniff(b"fileType      Image\nversion"));
        assert!(sniff(b"fileType      Spectroscopy\n"));
        for other in [
            &b"fileTypeXXXXXXImage\n"[..],
            b"fileType",
            b"[DataSet]\r\n",
            b"II*\0\x08\0\0\0",
            b"WSxM file copyright UAM\r\n",
            b"fileformat = bcrstm\n",
        ] {
            assert!(!sniff(other), "{:?}", String::from_utf8_lossy(other));
        }
    }
}
