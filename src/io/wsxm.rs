//! WSxM images (`.top`, `.stp`, `.fw.top`...): the lines `WSxM file
//! copyright ...`, `SxM Image file` and `Image header size: N`, then `[Title]`
//! sections of `Label: Value` lines up to `[Header end]`, N bytes in all; the
//! samples follow, little-endian.
//!
//! Read: `[General Info]` `Number of columns` (x) and `Number of rows`,
//! `Image Data Type` (`short`, the default: int16; `integer`: int32, or
//! int16 where the file's size says so; `float`; `double`), `Z Amplitude`
//! (the height range, `59.74 nm`) and `Acquisition channel` (the channel's
//! name); `[Control]` `X Amplitude` and `Y Amplitude` (the scan size; a
//! missing `Y Amplitude` is taken equal to `X Amplitude`, with a warning).
//! Floating-point samples are heights in the unit of `Z Amplitude`; integer
//! samples are counts, scaled so that their range (`[Miscellaneous]`
//! `Maximum` - `Minimum` in counts, else, or where those disagree with the
//! samples, the range of the samples) spans `Z Amplitude`. WSxM stores the image turned by 180 degrees (the first sample
//! is the bottom right corner): rows and columns are put back in the order
//! Gwyddion shows them, so the samples are decoded when the file is read. A
//! `Z Amplitude` in `a.u.` states no unit.
//!
//! WSxM's text files (`WSxM ASCII Matrix file`, `WSxM ASCII XYZ file`) are
//! left to the text readers; other binary kinds (curves, 3D data) are
//! refused.

use ndarray::Array2;

use super::binary::{Cursor, Endian, MAX_POINTS, Sample, grid_size, latin1_or_utf8};
use super::{Channel, ChannelData, Format, Quantity, ReadProblem, Scan};
use crate::units::length_unit_factor;

/// The start of the first line of every WSxM file.
const MAGIC: &[u8] = b"WSxM file copyright ";

/// True for a binary WSxM file (not WSxM's text exports).
pub(super) fn sniff(bytes: &[u8]) -> bool {
    if !bytes.starts_with(MAGIC) {
        return false;
    }
    let head = &bytes[..bytes.len().min(256)];
    let second = head.split(|&b| b == b'\n').nth(1).unwrap_or(&[]);
    !second.starts_with(b"WSxM ASCII")
}

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Wsxm, message: message.into() }
}

/// The header: `(section, label, value)` in file order.
struct Header(Vec<(String, String, String)>);

impl Header {
    fn get(&self, section: &str, label: &str) -> Option<&str> {
        self.0.iter().rev().find(|(s, l, _)| s == section && l == label).map(|(_, _, v)| v.as_str())
    }

    /// A whole number that must be there.
    fn count(&self, section: &str, label: &str) -> Result<i64, ReadProblem> {
        let v = self.get(section, label).ok_or_else(|| bad(format!("the header has no [{section}] {label}")))?;
        v.parse().map_err(|_| bad(format!("[{section}] {label}: '{v}' is not a whole number")))
    }

    /// `600 nm` as (600, "nm"); `None` when the label is missing.
    fn amount(&self, section: &str, label: &str) -> Result<Option<(f64, String)>, ReadProblem> {
        let Some(v) = self.get(section, label) else { return Ok(None) };
        let (number, unit) = v.split_once(char::is_whitespace).unwrap_or((v, ""));
        let x = number
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(format!("[{section}] {label}: '{v}' is not an amount")))?;
        Ok(Some((x, unit.trim().to_string())))
    }

    /// A number that may be there.
    fn number(&self, section: &str, label: &str) -> Option<f64> {
        self.get(section, label)?.parse::<f64>().ok().filter(|x| x.is_finite())
    }
}

fn parse_header(text: &str) -> Result<Header, ReadProblem> {
    let mut entries = Vec::new();
    let mut section: Option<String> = None;
    for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            if name == "Header end" {
                return Ok(Header(entries));
            }
            section = Some(name.to_string());
        } else if let (Some(s), Some((label, value))) = (&section, line.split_once(':')) {
            entries.push((s.clone(), label.trim().to_string(), value.trim().to_string()));
        }
    }
    Err(bad("the header has no [Header end] line before the size its third line states: truncated or damaged"))
}

/// What values in `unit` are, and metres per unit; `current` when the
/// channel is a current (so that `A` is ampere, not ångström).
fn value_unit(unit: &str, current: bool, warnings: &mut Vec<String>) -> (Quantity, Option<f64>, Option<String>) {
    match unit {
        "" | "a.u." => (Quantity::Length, None, None),
        "A" if current => (Quantity::Other, None, Some(unit.into())),
        u => match length_unit_factor(u) {
            Some(f) => {
                if u == "A" {
                    warnings.push("the Z Amplitude unit 'A' is read as ångström".into());
                }
                (Quantity::Length, Some(f), Some(u.into()))
            }
            None => (Quantity::Other, None, Some(u.into())),
        },
    }
}

pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    if !bytes.starts_with(MAGIC) {
        return Err(bad("the first line does not start with 'WSxM file copyright'"));
    }
    let mut lines = bytes.splitn(4, |&b| b == b'\n');
    let _copyright = lines.next();
    let kind = lines.next().map(|l| latin1_or_utf8(l).trim().to_string()).unwrap_or_default();
    if kind != "SxM Image file" {
        return Err(ReadProblem::Unsupported(format!(
            "WSxM file of kind '{kind}': only images ('SxM Image file') are read"
        )));
    }
    let size_line = lines.next().map(latin1_or_utf8).unwrap_or_default();
    let header_size = size_line
        .trim()
        .strip_prefix("Image header size:")
        .and_then(|s| s.trim().parse::<usize>().ok())
        .ok_or_else(|| bad(format!("the third line '{}' is not 'Image header size: N'", size_line.trim())))?;
    if header_size > bytes.len() {
        return Err(bad(format!(
            "Image header size: {header_size}, but the file has {} bytes: truncated?",
            bytes.len()
        )));
    }
    let header = parse_header(&latin1_or_utf8(&bytes[..header_size]))?;
    const INFO: &str = "General Info";
    let (nx, ny) = grid_size(
        Format::Wsxm,
        header.count(INFO, "Number of columns")?,
        header.count(INFO, "Number of rows")?,
        MAX_POINTS,
        "[General Info] Number of columns, Number of rows",
    )?;
    let mut warnings = Vec::new();
    let mut notes = Vec::new();
    let n = nx * ny;
    let available = bytes.len() - header_size;
    let kind = header.get(INFO, "Image Data Type").unwrap_or("short");
    let sample = match kind {
        "short" => Sample::I16,
        // 4-byte integers, but files whose size fits 2-byte ones hold those.
        "integer" if available < n.saturating_mul(4) && available >= n.saturating_mul(2) => {
            notes.push("Image Data Type 'integer' read as 2-byte integers, as the file's size says".into());
            Sample::I16
        }
        "integer" => Sample::I32,
        "float" => Sample::F32,
        "double" => Sample::F64,
        other => {
            return Err(ReadProblem::Unsupported(format!("WSxM image of Image Data Type '{other}'")));
        }
    };
    let mut cursor = Cursor::new(bytes, Format::Wsxm);
    cursor.seek(header_size)?;
    let stored = cursor.samples(n, sample, Endian::Little, "the image")?;
    let name = header.get(INFO, "Acquisition channel").filter(|s| !s.is_empty()).unwrap_or("Default").to_string();
    let current = name.to_ascii_lowercase().contains("current");
    let z = header.amount(INFO, "Z Amplitude")?;
    let (mut quantity, mut value_scale, mut unit) = match &z {
        Some((_, u)) => value_unit(u, current, &mut warnings),
        None => (Quantity::Length, None, None),
    };
    if z.as_ref().is_some_and(|(_, u)| u == "a.u.") {
        warnings.push("the Z Amplitude is in arbitrary units (a.u.): the file states no height unit".into());
    }
    let mut integer = false;
    let gain = if sample.is_integer() {
        match &z {
            // A Z Amplitude of 0 would make every height 0: it states no scale.
            Some((amplitude, _)) if *amplitude != 0.0 => {
                let (lo, hi) =
                    stored.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
                let samples_range = (hi > lo).then_some(hi - lo);
                let header_range =
                    match (header.number("Miscellaneous", "Maximum"), header.number("Miscellaneous", "Minimum")) {
                        (Some(max), Some(min)) if max > min => Some(max - min),
                        _ => None,
                    };
                // The header's range in counts, where it is that of the
                // samples (some writers give it in the Z Amplitude unit).
                let range = match (header_range, samples_range) {
                    (Some(h), Some(d)) if (h - d).abs() <= 1.0 + 1e-3 * d => Some(h),
                    (Some(h), Some(d)) => {
                        warnings.push(format!(
                            "[Miscellaneous] Maximum - Minimum is {h}, the samples span {d} counts: \
                             the Z Amplitude is taken to span the samples"
                        ));
                        Some(d)
                    }
                    (h, d) => {
                        if h.is_none() && d.is_some() {
                            notes.push(
                                "no [Miscellaneous] Maximum and Minimum: the counts' range is that of the samples"
                                    .into(),
                            );
                        }
                        h.or(d)
                    }
                };
                match range {
                    Some(r) => amplitude / r,
                    None => {
                        warnings.push("all samples are equal (a flat image): the counts are not scaled".into());
                        1.0
                    }
                }
            }
            _ => {
                warnings.push(match &z {
                    Some(_) => "the header's Z Amplitude is 0: heights are the stored counts".into(),
                    None => "the header has no Z Amplitude: heights are the stored counts".into(),
                });
                (quantity, value_scale, unit, integer) = (Quantity::Length, None, None, true);
                1.0
            }
        }
    } else {
        if z.is_none() {
            warnings.push("the header has no Z Amplitude: the file states no height unit".into());
        }
        1.0
    };
    // Stored from the bottom right corner: reverse both axes.
    let values: Vec<f64> = stored.iter().rev().map(|&v| v * gain).collect();
    let values = Array2::from_shape_vec((ny, nx), values).expect("nx * ny samples");
    let pixel_size = pixel_size(&header, nx, ny, &mut warnings)?;
    notes.insert(0, format!("WSxM image, {nx} x {ny} samples of type {kind}, data from byte {header_size}"));
    let channel = Channel { name, data: ChannelData::Values(values), value_scale, pixel_size, integer, quantity, unit };
    let mut metadata = Vec::new();
    for (section, label) in [
        (INFO, "Head type"),
        (INFO, "Acquisition time"),
        (INFO, "Acquisition primary channel"),
        ("Head Settings", "Head Name"),
        ("Control", "X-Frequency"),
        ("Control", "Set Point"),
        ("Miscellaneous", "Acquired with version"),
        ("Miscellaneous", "Saved with version"),
        ("Miscellaneous", "Dulcinea serial number"),
        ("Miscellaneous", "Comments"),
    ] {
        if let Some(v) = header.get(section, label).filter(|v| !v.is_empty()) {
            metadata.push((label.to_string(), v.to_string()));
        }
    }
    Ok(Scan { format: Format::Wsxm, channels: vec![channel], metadata, notes, warnings })
}

/// The pixel size from `X Amplitude` and `Y Amplitude`, when they are
/// lengths.
fn pixel_size(
    header: &Header,
    nx: usize,
    ny: usize,
    warnings: &mut Vec<String>,
) -> Result<Option<(f64, f64)>, ReadProblem> {
    let length = |a: Option<(f64, String)>, label: &str, warnings: &mut Vec<String>| match a {
        Some((x, u)) => match length_unit_factor(&u) {
            Some(f) if x > 0.0 => Some(x * f),
            _ => {
                warnings.push(format!("[Control] {label}: '{x} {u}' is not a positive length: no pixel size"));
                None
            }
        },
        None => None,
    };
    let lx = length(header.amount("Control", "X Amplitude")?, "X Amplitude", warnings);
    let ly = match header.amount("Control", "Y Amplitude")? {
        Some(a) => length(Some(a), "Y Amplitude", warnings),
        None => {
            if lx.is_some() {
                warnings.push("the header has no Y Amplitude: the scan is taken as square".into());
            }
            lx
        }
    };
    Ok(match (lx, ly) {
        (Some(lx), Some(ly)) => Some((lx / nx as f64, ly / ny as f64)),
        _ => None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{Damage, read_every_channel};

    /// The header of a WSxM image after its three first lines, with `extra`
    /// lines in [General Info] and `misc` in [Miscellaneous].
    fn header(kind: Option<&str>, nx: usize, ny: usize, extra: &str, misc: &str) -> String {
        let type_line = kind.map(|k| format!("    Image Data Type: {k}\r\n")).unwrap_or_default();
        format!(
            "\r\n[Control]\r\n\r\n    X Amplitude: 300 nm\r\n    Y Amplitude: 0.2 \u{b5}m\r\n\r\n\
             [General Info]\r\n\r\n    Acquisition channel: Topography\r\n    Head type: AFM\r\n{type_line}\
             \x20   Number of columns: {nx}\r\n    Number of rows: {ny}\r\n{extra}\r\n\
             [Miscellaneous]\r\n\r\n{misc}    Saved with version: 5.0\r\n\r\n[Header end]\r\n"
        )
    }

    /// A WSxM file of `header` (written in Latin-1) and the samples `data`.
    fn assemble(header: &str, data: &[u8]) -> Vec<u8> {
        let body: Vec<u8> = header.chars().map(|c| u8::try_from(u32::from(c)).expect("Latin-1")).collect();
        // The size counts the three first lines, whose length depends on it.
        let pre = |size: usize| format!("WSxM file copyright UAM\r\nSxM Image file\r\nImage header size: {size}\r\n");
        let mut size = 0;
        while pre(size).len() + body.len() != size {
            size = pre(size).len() + body.len();
        }
        let mut out = pre(size).into_bytes();
        out.extend_from_slice(&body);
        out.extend_from_slice(data);
        out
    }

    /// `stored` as samples of `kind`.
    fn samples(kind: Option<&str>, stored: &[f64]) -> Vec<u8> {
        let mut out = Vec::new();
        for &v in stored {
            match kind.unwrap_or("short") {
                "short" => out.extend_from_slice(&(v as i16).to_le_bytes()),
                "integer" => out.extend_from_slice(&(v as i32).to_le_bytes()),
                "float" => out.extend_from_slice(&(v as f32).to_le_bytes()),
                _ => out.extend_from_slice(&v.to_le_bytes()),
            }
        }
        out
    }

    fn wsxm(kind: Option<&str>, nx: usize, ny: usize, stored: &[f64], extra: &str, misc: &str) -> Vec<u8> {
        assemble(&header(kind, nx, ny, extra, misc), &samples(kind, stored))
    }

    fn map(bytes: &[u8]) -> crate::io::HeightMap {
        read(bytes).unwrap().into_map(None, SampleSource::Bytes(bytes)).unwrap()
    }

    const ZNM: &str = "    Z Amplitude: 1 nm\r\n";

    #[test]
    fn double_samples_are_heights_in_the_z_amplitude_unit_turned_by_180_degrees() {
        let bytes = wsxm(Some("double"), 3, 2, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.5], "    Z Amplitude: 5.5 nm\r\n", "");
        let m = map(&bytes);
        assert_eq!(m.values.dim(), (2, 3));
        // Stored 1 2 3 / 4 5 6.5 from the bottom right: top row 6.5 5 4.
        assert_eq!(m.values.row(0).to_vec(), [6.5, 5.0, 4.0]);
        assert_eq!(m.values.row(1).to_vec(), [3.0, 2.0, 1.0]);
        assert_eq!((m.height_scale, m.unit.as_deref(), m.channel.as_str()), (Some(1e-9), Some("nm"), "Topography"));
        let (dx, dy) = m.pixel_size.unwrap();
        assert!((dx - 1e-7).abs() < 1e-20 && (dy - 1e-7).abs() < 1e-20, "{dx} {dy}");
    }

    #[test]
    fn float_samples_are_read() {
        let bytes = wsxm(Some("float"), 2, 1, &[0.5, -1.25], "    Z Amplitude: 1.75 \u{c5}\r\n", "");
        let m = map(&bytes);
        assert_eq!(m.values.row(0).to_vec(), [-1.25, 0.5]);
        assert_eq!(m.height_scale, Some(1e-10));
        assert!(m.is_profile());
    }

    #[test]
    fn integer_counts_without_a_z_amplitude_or_of_a_zero_one_are_the_stored_counts() {
        let misc = "    Maximum: 300\r\n    Minimum: -100\r\n";
        for (extra, says) in [("", "no Z Amplitude"), ("    Z Amplitude: 0 nm\r\n", "Z Amplitude is 0")] {
            let bytes = wsxm(Some("short"), 2, 2, &[-100.0, 0.0, 100.0, 300.0], extra, misc);
            let m = map(&bytes);
            assert!(m.warnings.iter().any(|w| w.contains(says) && w.contains("stored counts")), "{:?}", m.warnings);
            assert_eq!((m.height_scale, m.integer, m.unit.as_deref()), (None, true, None));
            assert_eq!(m.values.row(0).to_vec(), [300.0, 100.0]);
        }
    }

    #[test]
    fn integer_counts_span_the_z_amplitude_over_the_header_range() {
        for kind in [None, Some("short"), Some("integer")] {
            let misc = "    Maximum: 300\r\n    Minimum: -100\r\n";
            let bytes = wsxm(kind, 2, 2, &[-100.0, 0.0, 100.0, 300.0], "    Z Amplitude: 8 nm\r\n", misc);
            let m = map(&bytes);
            // 8 nm over 400 counts.
            assert_eq!(m.values.row(0).to_vec(), [6.0, 2.0], "{kind:?}");
            assert_eq!(m.values.row(1).to_vec(), [0.0, -2.0], "{kind:?}");
            assert_eq!((m.height_scale, m.integer), (Some(1e-9), false));
        }
        // Without Maximum and Minimum, the range of the samples.
        let bytes = wsxm(Some("short"), 2, 1, &[10.0, 30.0], ZNM, "");
        let scan = read(&bytes).unwrap();
        assert!(scan.notes.iter().any(|n| n.contains("range is that of the samples")));
        let m = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(m.values.row(0).to_vec(), [1.5, 0.5]);
    }

    #[test]
    fn a_header_range_that_is_not_the_samples_range_in_counts_is_not_used() {
        // Maximum and Minimum in nm, not counts: the samples' 400 counts span 8 nm.
        let misc = "    Maximum: 6.5\r\n    Minimum: -1.5\r\n";
        let scan = read(&wsxm(Some("short"), 2, 1, &[-100.0, 300.0], "    Z Amplitude: 8 nm\r\n", misc)).unwrap();
        assert!(scan.warnings.iter().any(|w| w.contains("span the samples")), "{:?}", scan.warnings);
        let ChannelData::Values(v) = &scan.channels[0].data else { panic!("decoded when read") };
        assert_eq!(v.row(0).to_vec(), [6.0, -2.0]);
    }

    #[test]
    fn two_byte_integer_files_are_told_by_their_size() {
        let bytes =
            assemble(&header(Some("integer"), 2, 1, "    Z Amplitude: 2 nm\r\n", ""), &samples(None, &[1.0, 3.0]));
        let scan = read(&bytes).unwrap();
        assert!(scan.notes.iter().any(|n| n.contains("2-byte")), "{:?}", scan.notes);
        assert_eq!(scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap().values.row(0).to_vec(), [3.0, 1.0]);
    }

    #[test]
    fn units_that_are_not_lengths_are_other_values() {
        let m = map(&wsxm(Some("double"), 1, 1, &[1.0], "    Z Amplitude: 3 V\r\n", ""));
        assert_eq!((m.quantity, m.height_scale, m.unit.as_deref()), (Quantity::Other, None, Some("V")));
        let m = map(&wsxm(Some("double"), 1, 1, &[1.0], "    Z Amplitude: 3 a.u.\r\n", ""));
        assert_eq!((m.quantity, m.height_scale, m.unit), (Quantity::Length, None, None));
        let current = header(Some("double"), 1, 1, "    Z Amplitude: 3 A\r\n", "").replace("Topography", "Current");
        let m = map(&assemble(&current, &samples(Some("double"), &[1.0])));
        assert_eq!((m.quantity, m.unit.as_deref()), (Quantity::Other, Some("A")));
        // Elsewhere A is the ångström, said so.
        let scan = read(&wsxm(Some("double"), 1, 1, &[1.0], "    Z Amplitude: 3 A\r\n", "")).unwrap();
        assert_eq!(scan.channels[0].value_scale, Some(1e-10));
        assert!(scan.warnings.iter().any(|w| w.contains("ångström")));
    }

    #[test]
    fn a_missing_y_amplitude_means_a_square_scan() {
        // 300 nm over 3 columns and, as Gwyddion takes it, over 2 rows.
        let text = header(Some("double"), 3, 2, ZNM, "").replace("    Y Amplitude: 0.2 \u{b5}m\r\n", "");
        let scan = read(&assemble(&text, &samples(Some("double"), &[0.0; 6]))).unwrap();
        assert!(scan.warnings.iter().any(|w| w.contains("square")), "{:?}", scan.warnings);
        let (dx, dy) = scan.channels[0].pixel_size.unwrap();
        assert!((dx - 1e-7).abs() < 1e-20 && (dy - 1.5e-7).abs() < 1e-20, "{dx} {dy}");
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = wsxm(Some("short"), 3, 2, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], ZNM, "");
        assert!(read(&bytes).is_ok());
        for n in 0..bytes.len() {
            assert!(read(&bytes[..n]).is_err(), "a prefix of {n} bytes was read");
        }
    }

    #[test]
    fn damaged_fields_are_named() {
        let data = samples(Some("double"), &[1.0, 2.0]);
        let good = header(Some("double"), 2, 1, ZNM, "");
        for (from, to, says) in [
            ("Number of rows: 1", "Number of rows: x", "Number of rows: 'x'"),
            ("Number of columns: 2", "Number of columns: 0", "grid of 0 x 1"),
            ("Z Amplitude: 1 nm", "Z Amplitude: ? nm", "Z Amplitude: '? nm'"),
            ("[Header end]", "[Header and]", "[Header end]"),
            ("Data Type: double", "Data Type: 6bytes", "6bytes"),
        ] {
            let e = read(&assemble(&good.replace(from, to), &data)).unwrap_err().to_string();
            assert!(e.contains(says), "{to}: {e}");
        }
        let bytes = assemble(&good, &data);
        let relabel = |from: &str, to: &str| -> Vec<u8> {
            let text = String::from_utf8_lossy(&bytes[..60]).replace(from, to);
            [text.as_bytes(), &bytes[60..]].concat()
        };
        let e = read(&relabel("Image header size: ", "Image header sizes:")).unwrap_err().to_string();
        assert!(e.contains("third line"), "{e}");
        let e = read(&relabel("SxM Image file", "IV curve file")).unwrap_err();
        assert!(matches!(&e, ReadProblem::Unsupported(m) if m.contains("IV curve file")), "{e}");
        // A header size past the end of the file.
        let e = read(&relabel("Image header size: ", "Image header size: 9")).unwrap_err().to_string();
        assert!(e.contains("truncated"), "{e}");
    }

    #[test]
    fn damaged_bytes_never_panic() {
        let good =
            wsxm(Some("short"), 3, 2, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], ZNM, "    Maximum: 6\r\n    Minimum: 1\r\n");
        // Damage where the text header is read: its numbers and separators.
        Damage::TEXT_HEADER.copies(&good, 3000, |b| read_every_channel(b, read));
    }

    #[test]
    fn wsxm_files_are_told_from_others() {
        assert!(sniff(b"WSxM file copyright UAM\r\nSxM Image file\r\n"));
        assert!(sniff(b"WSxM file copyright Nanotec Electronica\r\nSxM Image file\r\n"));
        for other in [
            &b"WSxM file copyright UAM\r\nWSxM ASCII Matrix file\r\n"[..],
            b"WSxM file copyright UAM\nWSxM ASCII XYZ file\n",
            b"[DataSet]\r\n",
            b"II*\0\x08\0\0\0",
            b"fileType      Image\n",
            b"1 2 3\n4 5 6\n",
        ] {
            assert!(!sniff(other), "{:?}", String::from_utf8_lossy(other));
        }
    }
}
