//! Image Metrology BCR-STM / BCRF (`.bcr`, `.bcrf`, written by SPIP and many
//! SPM programs): a text header of `key = value` lines, padded to
//! `headersize` characters (2048 by default), then the samples.
//!
//! `fileformat` says what follows: `bcrstm` int16, `bcrf` float32, and with
//! `_unicode` (`bcrstm_unicode`, `bcrf_unicode`) the header is UTF-16 (2
//! bytes a character: 4096 bytes for 2048 characters). Read: `xpixels` (x,
//! the fast index) and `ypixels`; `xlength` and `ylength` in `xunit` and
//! `yunit` (nm when not given); `zunit` (nm when not given); `bit2nm`, the
//! height per count of int16 samples, in `zunit` (floats are heights in
//! `zunit`); `intelmode` (1 or missing: little-endian; 0: big-endian). Void
//! pixels are 32767 in int16 files and above 1.7e38 (or not finite) in
//! float32 files; `voidpixels` is not trusted (files put a count there, or
//! the marker). Rows are stored top first. Lines starting with `%` or `#`
//! are comments.

use super::binary::{Cursor, Endian, Invalid, MAX_POINTS, Sample, grid_size, latin1_or_utf8};
use super::{Channel, Format, Quantity, ReadProblem, Scan};
use crate::units::length_unit_factor;

const MAGIC: &str = "fileformat = bcr";

/// Characters in the header of files that do not state `headersize`.
const DEFAULT_HEADER_CHARS: usize = 2048;

/// How the header text is encoded.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Text {
    Latin1,
    Utf16(Endian),
}

/// The header encoding of a BCR file, from its first bytes.
fn encoding(bytes: &[u8]) -> Option<Text> {
    let utf16 = |endian: Endian| -> Vec<u8> {
        MAGIC
            .encode_utf16()
            .flat_map(|u| if endian == Endian::Little { u.to_le_bytes() } else { u.to_be_bytes() })
            .collect()
    };
    let after_bom = |bom: &[u8]| bytes.strip_prefix(bom).unwrap_or(bytes);
    if bytes.starts_with(MAGIC.as_bytes()) {
        Some(Text::Latin1)
    } else if after_bom(b"\xff\xfe").starts_with(&utf16(Endian::Little)) {
        Some(Text::Utf16(Endian::Little))
    } else if after_bom(b"\xfe\xff").starts_with(&utf16(Endian::Big)) {
        Some(Text::Utf16(Endian::Big))
    } else {
        None
    }
}

/// True for a BCR-STM or BCRF file.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    encoding(bytes).is_some()
}

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Bcr, message: message.into() }
}

/// The text of header bytes.
fn decode(raw: &[u8], text: Text) -> String {
    match text {
        Text::Latin1 => latin1_or_utf8(raw),
        Text::Utf16(endian) => {
            let units = raw.chunks_exact(2).map(|c| {
                let a = [c[0], c[1]];
                if endian == Endian::Little { u16::from_le_bytes(a) } else { u16::from_be_bytes(a) }
            });
            char::decode_utf16(units).map(|c| c.unwrap_or('\u{fffd}')).collect()
        }
    }
}

/// The `key = value` pairs of the header text.
fn parse(text: &str) -> Vec<(String, String)> {
    text.lines()
        .map(|l| l.trim_matches(|c: char| c.is_whitespace() || c == '\u{feff}' || c == '\0'))
        .filter(|l| !l.starts_with('%') && !l.starts_with('#'))
        .filter_map(|l| l.split_once('='))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .filter(|(k, v)| !k.is_empty() && !v.is_empty())
        .collect()
}

struct Header(Vec<(String, String)>);

impl Header {
    fn get(&self, key: &str) -> Option<&str> {
        self.0.iter().rev().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    fn number(&self, key: &str) -> Result<Option<f64>, ReadProblem> {
        self.get(key)
            .map(|v| {
                v.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| bad(format!("{key} = {v} is not a number")))
            })
            .transpose()
    }

    fn count(&self, key: &str) -> Result<i64, ReadProblem> {
        let v = self.get(key).ok_or_else(|| bad(format!("the header has no {key}")))?;
        v.parse().map_err(|_| bad(format!("{key} = {v} is not a whole number")))
    }

    /// The unit of `key`, nm where it is not given.
    fn unit(&self, key: &str) -> &str {
        self.get(key).unwrap_or("nm")
    }
}

pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    let text = encoding(bytes).ok_or_else(|| bad("the file does not start with 'fileformat = bcr'"))?;
    let width = if text == Text::Latin1 { 1 } else { 2 };
    // `headersize` (in characters) sits near the start; look in the first 2048.
    let probe = &bytes[..bytes.len().min(DEFAULT_HEADER_CHARS * width)];
    let chars = match Header(parse(&decode(probe, text))).get("headersize") {
        Some(v) => v.parse::<usize>().ok().filter(|&n| n > 0).ok_or_else(|| bad(format!("headersize = {v}")))?,
        None => DEFAULT_HEADER_CHARS,
    };
    let header_bytes = chars.checked_mul(width).filter(|&n| n <= bytes.len()).ok_or_else(|| {
        bad(format!(
            "the header of {chars} characters ({} bytes a character) is longer than the file ({} bytes): truncated?",
            width,
            bytes.len()
        ))
    })?;
    let header = Header(parse(&decode(&bytes[..header_bytes], text)));
    let format = header.get("fileformat").unwrap_or("");
    let sample = match format {
        "bcrstm" | "bcrstm_unicode" => Sample::I16,
        "bcrf" | "bcrf_unicode" => Sample::F32,
        f => return Err(ReadProblem::Unsupported(format!("BCR file of fileformat {f}"))),
    };
    let (nx, ny) =
        grid_size(Format::Bcr, header.count("xpixels")?, header.count("ypixels")?, MAX_POINTS, "xpixels, ypixels")?;
    let endian = match header.get("intelmode") {
        None | Some("1") => Endian::Little,
        Some("0") => Endian::Big,
        Some(v) => return Err(bad(format!("intelmode = {v} is neither 0 nor 1"))),
    };
    let mut warnings = Vec::new();
    let mut notes = vec![format!(
        "BCR {format}: {nx} x {ny} {} samples, {}, from byte {header_bytes}",
        if sample == Sample::I16 { "int16" } else { "float32" },
        if endian == Endian::Little { "little-endian" } else { "big-endian" }
    )];
    let mut cursor = Cursor::new(bytes, Format::Bcr);
    cursor.seek(header_bytes)?;
    let raw = cursor.raw_samples(nx, ny, sample, endian, "the image")?;
    let raw = if sample == Sample::I16 {
        // A bit2nm of 0 would make every height 0: it states no scale.
        let bit2nm = match header.number("bit2nm")? {
            Some(q) if q != 0.0 => q,
            Some(_) => {
                warnings.push("the header gives bit2nm = 0: one count is taken as one z unit".into());
                1.0
            }
            None => {
                warnings.push("the header has no bit2nm: one count is taken as one z unit".into());
                1.0
            }
        };
        raw.scaled(bit2nm, 0.0).invalid(Invalid::Equal(32767.0))
    } else {
        raw.invalid(Invalid::AtLeast(1.7e38))
    };
    if cursor.remaining() > 0 {
        notes.push(format!("{} bytes after the image are not read", cursor.remaining()));
    }
    if header.get("forcecurve").is_some_and(|v| v != "0") {
        warnings.push("the header says forcecurve: the samples are read as an image".into());
    }
    let zunit = header.unit("zunit");
    let (quantity, value_scale) = match (zunit, length_unit_factor(zunit)) {
        (_, Some(f)) => {
            if zunit == "A" {
                notes.push("zunit A is read as ångström".into());
            }
            (Quantity::Length, Some(f))
        }
        ("", None) => (Quantity::Length, None),
        _ => (Quantity::Other, None),
    };
    let pixel_size = pixel_size(&header, nx, ny, &mut warnings)?;
    let channel =
        Channel { value_scale, pixel_size, quantity, unit: Some(zunit.to_string()), ..Channel::raw("Default", raw) };
    let mut metadata = Vec::new();
    for key in ["scanspeed", "xoffset", "yoffset", "zmin", "bias", "current", "starttime", "date", "time", "comment"] {
        if let Some(v) = header.get(key) {
            metadata.push((key.to_string(), v.to_string()));
        }
    }
    Ok(Scan { format: Format::Bcr, channels: vec![channel], metadata, notes, warnings })
}

/// The pixel size from `xlength` and `ylength` in `xunit` and `yunit`.
fn pixel_size(
    header: &Header,
    nx: usize,
    ny: usize,
    warnings: &mut Vec<String>,
) -> Result<Option<(f64, f64)>, ReadProblem> {
    let mut axis = |length: &str, unit: &str, n: usize| -> Result<Option<f64>, ReadProblem> {
        let Some(l) = header.number(length)? else { return Ok(None) };
        let u = header.unit(unit);
        match length_unit_factor(u) {
            Some(f) if l > 0.0 => Ok(Some(l * f / n as f64)),
            _ => {
                warnings.push(format!("{length} = {l} {unit} = {u} is not a positive length: no pixel size"));
                Ok(None)
            }
        }
    };
    let dx = axis("xlength", "xunit", nx)?;
    let dy = axis("ylength", "yunit", ny)?;
    Ok(match (dx, dy) {
        (Some(dx), Some(dy)) => Some((dx, dy)),
        (None, None) => {
            warnings.push("the header has no xlength and ylength: no pixel size".into());
            None
        }
        _ => None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{Damage, read_every_channel};

    /// A BCR file: `lines` padded to `chars` characters in `text`, then the
    /// samples.
    fn bcr(lines: &str, chars: usize, text: Text, data: &[u8]) -> Vec<u8> {
        let padded = format!("{lines:<chars$}");
        assert_eq!(padded.chars().count(), chars);
        let mut out: Vec<u8> = match text {
            Text::Latin1 => padded.chars().map(|c| c as u8).collect(),
            Text::Utf16(Endian::Little) => padded.encode_utf16().flat_map(u16::to_le_bytes).collect(),
            Text::Utf16(Endian::Big) => padded.encode_utf16().flat_map(u16::to_be_bytes).collect(),
        };
        out.extend_from_slice(data);
        out
    }

    fn int16(values: &[i16], endian: Endian) -> Vec<u8> {
        values.iter().flat_map(|v| if endian == Endian::Little { v.to_le_bytes() } else { v.to_be_bytes() }).collect()
    }

    fn float32(values: &[f32], endian: Endian) -> Vec<u8> {
        values.iter().flat_map(|v| if endian == Endian::Little { v.to_le_bytes() } else { v.to_be_bytes() }).collect()
    }

    fn near(a: Option<(f64, f64)>, b: (f64, f64)) -> bool {
        a.is_some_and(|a| (a.0 / b.0 - 1.0).abs() < 1e-12 && (a.1 / b.1 - 1.0).abs() < 1e-12)
    }

    fn map(bytes: &[u8]) -> crate::io::HeightMap {
        read(bytes).unwrap().into_map(None, SampleSource::Bytes(bytes)).unwrap()
    }

    const SIZES: &str = "xpixels = 3\nypixels = 2\nxlength = 300\nylength = 1.0\nyunit = um\n";

    #[test]
    fn a_bit2nm_that_is_missing_or_zero_takes_a_count_as_one_z_unit() {
        for (line, says) in [("", "has no bit2nm"), ("bit2nm = 0\n", "bit2nm = 0")] {
            let lines = format!("fileformat = bcrstm\n{SIZES}{line}zunit = nm\n");
            let bytes = bcr(&lines, 2048, Text::Latin1, &int16(&[1, 2, 3, 4, 5, -6], Endian::Little));
            let m = map(&bytes);
            assert!(m.warnings.iter().any(|w| w.contains(says) && w.contains("one z unit")), "{:?}", m.warnings);
            assert_eq!(m.values.row(0).to_vec(), [1.0, 2.0, 3.0]);
        }
    }

    #[test]
    fn int16_counts_times_bit2nm_in_zunit_with_void_pixels() {
        for (intel, endian) in [("1", Endian::Little), ("0", Endian::Big)] {
            let lines =
                format!("fileformat = bcrstm\n% comment = 7\n{SIZES}bit2nm = 0.5\nzunit = nm\nintelmode = {intel}\n");
            let bytes = bcr(&lines, 2048, Text::Latin1, &int16(&[1, 2, 3, 4, 32767, -6], endian));
            let m = map(&bytes);
            assert_eq!(m.values.row(0).to_vec(), [0.5, 1.0, 1.5]);
            assert_eq!(m.values[[1, 0]], 2.0);
            assert!(m.values[[1, 1]].is_nan());
            assert_eq!(m.values[[1, 2]], -3.0);
            assert_eq!((m.height_scale, m.unit.as_deref(), m.integer), (Some(1e-9), Some("nm"), false));
            assert!(near(m.pixel_size, (1e-7, 0.5e-6)), "{:?}", m.pixel_size);
        }
    }

    #[test]
    fn float32_heights_in_zunit_with_void_pixels() {
        let lines = format!("fileformat = bcrf\nheadersize = 1024\n{SIZES}zunit = um\n");
        let bytes =
            bcr(&lines, 1024, Text::Latin1, &float32(&[1.5, f32::MAX, f32::NAN, 0.0, -2.0, 3.0], Endian::Little));
        let m = map(&bytes);
        assert_eq!(m.values[[0, 0]], 1.5);
        assert!(m.values[[0, 1]].is_nan() && m.values[[0, 2]].is_nan());
        assert_eq!(m.values.row(1).to_vec(), [0.0, -2.0, 3.0]);
        assert_eq!(m.height_scale, Some(1e-6));
    }

    #[test]
    fn unicode_headers_are_two_bytes_a_character() {
        for (name, text) in [
            ("bcrf_unicode", Text::Utf16(Endian::Little)),
            ("\u{feff}fileformat = bcrf_unicode", Text::Utf16(Endian::Little)),
            ("\u{feff}fileformat = bcrf_unicode", Text::Utf16(Endian::Big)),
        ] {
            let first = if name.starts_with('\u{feff}') { name.to_string() } else { format!("fileformat = {name}") };
            let lines = format!("{first}\n%\nheadersize = 2048\n{SIZES}  xunit = nm\n  zunit = nm\nintelmode = 1\n");
            let bytes = bcr(&lines, 2048, text, &float32(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], Endian::Little));
            assert_eq!(bytes.len(), 4096 + 24);
            assert!(sniff(&bytes), "{name} {text:?}");
            let m = map(&bytes);
            assert_eq!(m.values.row(1).to_vec(), [4.0, 5.0, 6.0], "{name} {text:?}");
            assert!(near(m.pixel_size, (1e-7, 0.5e-6)), "{:?}", m.pixel_size);
        }
    }

    #[test]
    fn units_default_to_nanometres_and_others_are_not_heights() {
        let lines = "fileformat = bcrf\nxpixels = 1\nypixels = 1\nxlength = 2\nylength = 2\n";
        let m = map(&bcr(lines, 2048, Text::Latin1, &float32(&[1.0], Endian::Little)));
        assert!(m.height_scale == Some(1e-9) && near(m.pixel_size, (2e-9, 2e-9)), "{:?}", m.pixel_size);
        let lines = format!("{lines}zunit = V\n");
        let m = map(&bcr(&lines, 2048, Text::Latin1, &float32(&[1.0], Endian::Little)));
        assert_eq!((m.quantity, m.height_scale, m.unit.as_deref()), (Quantity::Other, None, Some("V")));
    }

    #[test]
    fn every_truncation_is_an_error() {
        let lines = format!("fileformat = bcrstm\nheadersize = 128\n{SIZES}bit2nm = 1\n");
        let bytes = bcr(&lines, 128, Text::Latin1, &int16(&[1, 2, 3, 4, 5, 6], Endian::Little));
        assert!(read(&bytes).is_ok());
        for n in 0..bytes.len() {
            assert!(read(&bytes[..n]).is_err(), "a prefix of {n} bytes was read");
        }
    }

    #[test]
    fn damaged_fields_are_named() {
        let lines = format!("fileformat = bcrstm\n{SIZES}bit2nm = 1\n");
        let data = int16(&[1, 2, 3, 4, 5, 6], Endian::Little);
        for (from, to, says) in [
            ("xpixels = 3", "xpixels = 3.5", "xpixels = 3.5 is not a whole number"),
            ("ypixels = 2", "ypixels = 0", "grid of 3 x 0"),
            ("bit2nm = 1", "bit2nm = one", "bit2nm = one"),
            ("xlength = 300", "xlength = far", "xlength = far"),
            ("bit2nm = 1", "intelmode = 2", "intelmode = 2"),
            ("bcrstm", "bcrxyz", "fileformat bcrxyz"),
        ] {
            let e = read(&bcr(&lines.replace(from, to), 2048, Text::Latin1, &data)).unwrap_err().to_string();
            assert!(e.contains(says), "{to}: {e}");
        }
        let e = read(&bcr(&lines, 2048, Text::Latin1, &data[..10])).unwrap_err().to_string();
        assert!(e.contains("need 12 bytes"), "{e}");
        let e = read(&bcr(&format!("{lines}headersize = 4000\n"), 2048, Text::Latin1, &data)).unwrap_err().to_string();
        assert!(e.contains("4000 characters"), "{e}");
    }

    #[test]
    fn damaged_bytes_never_panic() {
        let good = bcr(
            &format!("fileformat = bcrstm\nheadersize = 128\n{SIZES}bit2nm = 1\n"),
            128,
            Text::Latin1,
            &int16(&[1, 2, 3, 4, 5, 6], Endian::Little),
        );
        // Damage where the text header is read: its numbers and separators.
        Damage::TEXT_HEADER.copies(&good, 3000, |b| read_every_channel(b, read));
    }

    #[test]
    fn bcr_files_are_told_from_others() {
        assert!(sniff(b"fileformat = bcrstm\n"));
        assert!(sniff(b"fileformat = bcrf\n"));
        let utf16: Vec<u8> = "fileformat = bcrf_unicode".encode_utf16().flat_map(u16::to_le_bytes).collect();
        assert!(sniff(&utf16));
        for other in [
            &b"fileformat = xyz\n"[..],
            b"fileformat",
            b"[DataSet]\r\n",
            b"II*\0\x08\0\0\0",
            b"fileType      Image\n",
            b"\xff\xfe\0\0",
        ] {
            assert!(!sniff(other), "{:?}", String::from_utf8_lossy(other));
        }
    }
}
