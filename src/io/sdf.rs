//! ISO 25178-71 SDF (Surface Data File), ASCII (`aISO-1.0`) and binary
//! (`bISO-1.0`).
//!
//! The header record gives `ManufacID`, `CreateDate`, `ModDate`,
//! `NumPoints` (points of a profile, x), `NumProfiles` (y), `Xscale`,
//! `Yscale`, `Zscale` (metres per unit), `Zresolution`, `Compression`,
//! `DataType` (0 uint8, 1 uint16, 2 uint32, 3 float32, 4 int8, 5 int16,
//! 6 int32, 7 float64) and `CheckType`. In ASCII files these are
//! `Key = Value` lines ending with a line `*`; the data follow as numbers
//! (`BAD` for an undefined point) up to a further `*`, then an optional
//! trailer of `<Name> value </Name>` items ending with `*`. In binary files
//! the header is a fixed 81-byte record (8-byte magic, 10 + 12 + 12 bytes of
//! text, two u16, four float64, three bytes) and the data follow,
//! little-endian, profile after profile. Heights are `value x Zscale`
//! metres; integer types mark undefined points with their extreme value
//! (65535, 4294967295, -32768, -2147483648), floats with NaN.

use ndarray::Array2;

use super::binary::{Cursor, Endian, Invalid, MAX_POINTS, Sample, grid_size, latin1_or_utf8};
use super::{Channel, Format, ReadProblem, Scan};

const ASCII_MAGIC: &[u8] = b"aISO-1.0";
const BINARY_MAGIC: &[u8] = b"bISO-1.0";
/// Bytes of the binary header record.
const BINARY_HEADER: usize = 81;

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Sdf, message: message.into() }
}

/// True for an SDF file, ASCII or binary.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    bytes.starts_with(ASCII_MAGIC) || bytes.starts_with(BINARY_MAGIC)
}

/// The sample type of a `DataType` code.
fn sample_type(code: i64) -> Option<Sample> {
    Some(match code {
        0 => Sample::U8,
        1 => Sample::U16,
        2 => Sample::U32,
        3 => Sample::F32,
        4 => Sample::I8,
        5 => Sample::I16,
        6 => Sample::I32,
        7 => Sample::F64,
        _ => return None,
    })
}

/// The stored value that marks an undefined point for a sample type.
fn invalid_marker(sample: Sample) -> Invalid {
    match sample {
        Sample::U16 => Invalid::Equal(f64::from(u16::MAX)),
        Sample::U32 => Invalid::Equal(f64::from(u32::MAX)),
        Sample::I16 => Invalid::Equal(f64::from(i16::MIN)),
        Sample::I32 => Invalid::Equal(f64::from(i32::MIN)),
        _ => Invalid::NonFinite,
    }
}

/// What the header says, in either variant.
struct Header {
    nx: usize,
    ny: usize,
    xscale: f64,
    yscale: f64,
    zscale: f64,
    sample: Sample,
    metadata: Vec<(String, String)>,
}

/// The numeric header fields, as read in either variant.
struct Fields {
    points: i64,
    profiles: i64,
    xscale: f64,
    yscale: f64,
    zscale: f64,
    compression: i64,
    data_type: i64,
}

/// Checks the header fields common to both variants; `where_` names where
/// a field is (`byte 79`, `header`).
fn header(f: Fields, where_: &dyn Fn(&str) -> String, metadata: Vec<(String, String)>) -> Result<Header, ReadProblem> {
    let what = format!("NumPoints x NumProfiles ({})", where_("NumPoints"));
    let (nx, ny) = grid_size(Format::Sdf, f.points, f.profiles, MAX_POINTS, &what)?;
    if f.compression != 0 {
        return Err(ReadProblem::Unsupported(format!(
            "SDF with Compression = {} ({}): only uncompressed data are read",
            f.compression,
            where_("Compression")
        )));
    }
    let sample = sample_type(f.data_type).ok_or_else(|| {
        ReadProblem::Unsupported(format!(
            "SDF with DataType = {} ({}): types 0 to 7 of ISO 25178-71 are read",
            f.data_type,
            where_("DataType")
        ))
    })?;
    if !(f.zscale.is_finite() && f.zscale != 0.0) {
        return Err(bad(format!("Zscale = {} ({}) gives no height scale", f.zscale, where_("Zscale"))));
    }
    Ok(Header { nx, ny, xscale: f.xscale, yscale: f.yscale, zscale: f.zscale, sample, metadata })
}

/// Reads an SDF file.
pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    let (head, values, trailer) = if bytes.starts_with(BINARY_MAGIC) {
        read_binary(bytes)?
    } else if bytes.starts_with(ASCII_MAGIC) {
        read_ascii(bytes)?
    } else {
        return Err(bad("the file starts neither with aISO-1.0 nor with bISO-1.0"));
    };
    let mut scan = Scan { metadata: head.metadata, ..Scan::new(Format::Sdf) };
    let profile = head.ny == 1;
    let usable = |v: f64| v.is_finite() && v > 0.0;
    let pixel_size = if usable(head.xscale) && (profile || usable(head.yscale)) {
        Some((head.xscale, if profile { head.xscale } else { head.yscale }))
    } else {
        scan.warnings
            .push(format!("Xscale = {}, Yscale = {}: no pixel size taken from the file", head.xscale, head.yscale));
        None
    };
    scan.notes.push(format!(
        "SDF ({}), {} x {} points of {:?}, heights = value x Zscale {:e} m",
        if bytes.starts_with(BINARY_MAGIC) { "binary" } else { "ASCII" },
        head.nx,
        head.ny,
        head.sample,
        head.zscale
    ));
    for (k, v) in trailer.into_iter().take(100) {
        scan.metadata.push((k, v));
    }
    scan.channels.push(Channel {
        value_scale: Some(1.0),
        pixel_size,
        integer: head.sample.is_integer(),
        unit: Some("m".into()),
        ..values
    });
    Ok(scan)
}

type Parts = (Header, Channel, Vec<(String, String)>);

fn read_binary(bytes: &[u8]) -> Result<Parts, ReadProblem> {
    let mut c = Cursor::new(bytes, Format::Sdf);
    if bytes.len() < BINARY_HEADER {
        return Err(c.problem(format!(
            "the file has {} bytes, fewer than the {BINARY_HEADER} of a binary SDF header: truncated?",
            bytes.len()
        )));
    }
    c.skip(8)?;
    let manufacturer = c.text(10)?;
    let created = c.text(12)?;
    let modified = c.text(12)?;
    let points = c.u16(Endian::Little)?;
    let profiles = c.u16(Endian::Little)?;
    let xscale = c.f64(Endian::Little)?;
    let yscale = c.f64(Endian::Little)?;
    let zscale = c.f64(Endian::Little)?;
    let zresolution = c.f64(Endian::Little)?;
    let compression = c.u8()?;
    let data_type = c.u8()?;
    let check_type = c.u8()?;
    let at = |key: &str| -> String {
        match key {
            "NumPoints" => "bytes 42-45",
            "Zscale" => "byte 62",
            "Compression" => "byte 78",
            "DataType" => "byte 79",
            _ => "header",
        }
        .to_string()
    };
    let metadata = text_metadata(&manufacturer, &created, &modified, zresolution, check_type);
    let fields = Fields {
        points: i64::from(points),
        profiles: i64::from(profiles),
        xscale,
        yscale,
        zscale,
        compression: i64::from(compression),
        data_type: i64::from(data_type),
    };
    let head = header(fields, &at, metadata)?;
    let raw = c
        .raw_samples(head.nx, head.ny, head.sample, Endian::Little, "heights")?
        .scaled(head.zscale, 0.0)
        .invalid(invalid_marker(head.sample));
    let trailer = trailer_items(&latin1_or_utf8(&bytes[c.pos()..]));
    Ok((head, Channel::raw("Default", raw), trailer))
}

fn text_metadata(
    manufacturer: &str,
    created: &str,
    modified: &str,
    zresolution: f64,
    check_type: impl std::fmt::Display,
) -> Vec<(String, String)> {
    let mut m = Vec::new();
    for (k, v) in [("instrument", manufacturer), ("date", created), ("modified", modified)] {
        if !v.trim().is_empty() {
            m.push((k.to_string(), v.trim().to_string()));
        }
    }
    if zresolution.is_finite() {
        m.push(("Zresolution".into(), format!("{zresolution:e} m")));
    }
    m.push(("CheckType".into(), check_type.to_string()));
    m
}

fn read_ascii(bytes: &[u8]) -> Result<Parts, ReadProblem> {
    let text = latin1_or_utf8(bytes);
    let mut lines = text.split_inclusive('\n');
    let mut consumed = lines.next().map_or(0, str::len); // the magic
    let mut fields: Vec<(String, String)> = Vec::new();
    let mut ended = false;
    for (index, line) in lines.by_ref().enumerate() {
        let line_no = index + 2;
        consumed += line.len();
        let l = line.trim();
        if l == "*" {
            ended = true;
            break;
        }
        if l.is_empty() || l.starts_with(';') {
            continue;
        }
        let (key, value) = match l.split_once('=') {
            Some((k, v)) => (k.trim(), v.trim()),
            None => match l.split_once(char::is_whitespace) {
                Some((k, v)) => (k.trim(), v.trim()),
                None => {
                    return Err(ReadProblem::Line {
                        line: line_no,
                        message: format!("SDF header line '{l}' is not 'Key = Value'"),
                    });
                }
            },
        };
        fields.push((key.to_string(), value.to_string()));
    }
    if !ended {
        return Err(bad("the header does not end with a line '*' before the end of the file: truncated?"));
    }
    let get = |key: &str| fields.iter().find(|(k, _)| k.eq_ignore_ascii_case(key)).map(|(_, v)| v.as_str());
    let need = |key: &str| get(key).ok_or_else(|| bad(format!("the header has no {key}")));
    let int = |key: &str, default: Option<i64>| -> Result<i64, ReadProblem> {
        match get(key) {
            Some(v) => v.parse::<i64>().map_err(|_| bad(format!("{key} = '{v}' is not an integer"))),
            None => default.ok_or_else(|| bad(format!("the header has no {key}"))),
        }
    };
    let real = |key: &str| -> Result<f64, ReadProblem> {
        let v = need(key)?;
        v.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| bad(format!("{key} = '{v}' is not a number")))
    };
    let numbers = Fields {
        points: int("NumPoints", None)?,
        profiles: int("NumProfiles", None)?,
        xscale: real("Xscale")?,
        yscale: real("Yscale")?,
        zscale: real("Zscale")?,
        compression: int("Compression", Some(0))?,
        data_type: int("DataType", None)?,
    };
    let known = [
        "ManufacID",
        "CreateDate",
        "ModDate",
        "NumPoints",
        "NumProfiles",
        "Xscale",
        "Yscale",
        "Zscale",
        "Zresolution",
        "Compression",
        "DataType",
        "CheckType",
    ];
    let mut metadata = text_metadata(
        get("ManufacID").unwrap_or(""),
        get("CreateDate").unwrap_or(""),
        get("ModDate").unwrap_or(""),
        get("Zresolution").and_then(|v| v.parse().ok()).unwrap_or(f64::NAN),
        get("CheckType").unwrap_or("0"),
    );
    for (k, v) in &fields {
        if !known.iter().any(|n| n.eq_ignore_ascii_case(k)) {
            metadata.push((k.clone(), v.clone()));
        }
    }
    let head = header(numbers, &|_: &str| "header".to_string(), metadata)?;
    let (nx, ny) = (head.nx, head.ny);
    let marker = match invalid_marker(head.sample) {
        Invalid::Equal(x) => Some(x),
        _ => None,
    };
    let n = nx * ny;
    let mut values = Vec::with_capacity(n.min(text.len() / 2 + 1));
    let body = &text[consumed..];
    let mut rest = body;
    let mut closed = false;
    while let Some(start) = rest.find(|c: char| !c.is_whitespace()) {
        let token_rest = &rest[start..];
        let end = token_rest.find(char::is_whitespace).unwrap_or(token_rest.len());
        let token = &token_rest[..end];
        rest = &token_rest[end..];
        if token == "*" {
            closed = true;
            break;
        }
        if values.len() == n {
            return Err(bad(format!(
                "more than NumPoints x NumProfiles = {nx} x {ny} values before the '*' that ends the data"
            )));
        }
        let v = if token.eq_ignore_ascii_case("BAD") {
            f64::NAN
        } else {
            let v: f64 = token
                .parse()
                .map_err(|_| bad(format!("value {} of the data, '{token}', is not a number", values.len() + 1)))?;
            if marker == Some(v) || !v.is_finite() { f64::NAN } else { v * head.zscale }
        };
        values.push(v);
    }
    if values.len() < n {
        return Err(bad(format!(
            "the data hold {} values, NumPoints x NumProfiles = {nx} x {ny} need {n}: truncated?",
            values.len()
        )));
    }
    let trailer = if closed { trailer_items(rest) } else { Vec::new() };
    let values = Array2::from_shape_vec((ny, nx), values).expect("nx * ny values");
    Ok((head, Channel::heights("Default", values), trailer))
}

/// The `<Name> value </Name>` items of a trailer record (spaces inside the
/// brackets allowed), at most 100.
fn trailer_items(text: &str) -> Vec<(String, String)> {
    let mut items = Vec::new();
    let mut rest = text;
    while items.len() < 100 {
        let Some(open) = rest.find('<') else { break };
        let Some(close) = rest[open..].find('>') else { break };
        let name = rest[open + 1..open + close].trim();
        rest = &rest[open + close + 1..];
        if name.starts_with('/') || name.is_empty() {
            continue;
        }
        let Some(next) = rest.find('<') else { break };
        let value = rest[..next].trim();
        let after = &rest[next + 1..];
        let is_closing = after.trim_start().strip_prefix('/').is_some_and(|t| t.trim_start().starts_with(name));
        if is_closing && !value.is_empty() {
            items.push((name.to_string(), value.chars().take(200).collect()));
        }
        rest = &rest[next..];
    }
    items
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{Damage, damaged_copies, read_every_channel};

    const ASCII: &str = "aISO-1.0\nManufacID = ISOTC213\nCreateDate = 040120100853\nModDate = 050320101353\n\
        NumPoints = 3\nNumProfiles = 2\nXscale = 1.0E-6\nYscale = 2.0E-6\nZscale = 1.0E-6\nZresolution = 1.0E-9\n\
        Compression = 0\nDataType = 7\nCheckType = 0\n*\n1.5 2 BAD\n4 5 6\n*\n\
        < OperatorName > Tom Jones < / OperatorName >\n< PartName > S2 Example < /PartName >\n*\n";

    #[test]
    fn ascii_files_read_in_metres_with_bad_points_and_the_trailer() {
        let bytes = ASCII.as_bytes();
        assert!(sniff(bytes));
        let scan = read(bytes).unwrap();
        let meta = |k: &str| scan.metadata.iter().find(|(key, _)| key == k).map(|(_, v)| v.clone());
        assert_eq!(meta("OperatorName").as_deref(), Some("Tom Jones"));
        assert_eq!(meta("PartName").as_deref(), Some("S2 Example"));
        assert_eq!(meta("instrument").as_deref(), Some("ISOTC213"));
        let map = scan.into_map(None, SampleSource::Bytes(bytes)).unwrap();
        assert_eq!(map.values.dim(), (2, 3));
        assert_eq!((map.height_scale, map.unit.as_deref(), map.pixel_size), (Some(1.0), Some("m"), Some((1e-6, 2e-6))));
        assert_eq!((map.values[[0, 0]], map.values[[1, 2]]), (1.5e-6, 6e-6));
        assert!(map.values[[0, 2]].is_nan());
    }

    #[test]
    fn ascii_integer_data_mark_holes_with_their_extreme_value() {
        let text = ASCII.replace("DataType = 7", "DataType = 5").replace("1.5 2 BAD", "1 -32768 3");
        let scan = read(text.as_bytes()).unwrap();
        assert!(scan.channels[0].integer);
        let map = scan.into_map(None, SampleSource::Bytes(text.as_bytes())).unwrap();
        assert!(map.values[[0, 1]].is_nan());
        assert_eq!(map.values[[1, 0]], 4e-6);
        // A profile, and data without a closing '*'.
        let text = ASCII.replace("NumProfiles = 2", "NumProfiles = 1").replace("1.5 2 BAD\n4 5 6\n*", "1 2 3\n");
        let text = &text[..text.find("\n<").unwrap()];
        let scan = read(text.as_bytes()).unwrap();
        assert!(scan.channels[0].is_profile());
        assert_eq!(scan.channels[0].pixel_size, Some((1e-6, 1e-6)));
    }

    /// A binary SDF file of `values` stored as `data_type`.
    fn binary(data_type: u8, nx: u16, ny: u16, values: &[f64]) -> Vec<u8> {
        let mut b = BINARY_MAGIC.to_vec();
        b.extend_from_slice(b"MANUF\0\0\0\0\0");
        b.extend_from_slice(b"010120200000");
        b.extend_from_slice(b"020120200000");
        b.extend_from_slice(&nx.to_le_bytes());
        b.extend_from_slice(&ny.to_le_bytes());
        for v in [0.5e-6f64, 0.25e-6, 1e-9, 1e-10] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&[0, data_type, 0]);
        assert_eq!(b.len(), BINARY_HEADER);
        for &v in values {
            match data_type {
                0 => b.push(v as u8),
                1 => b.extend_from_slice(&(v as u16).to_le_bytes()),
                2 => b.extend_from_slice(&(v as u32).to_le_bytes()),
                3 => b.extend_from_slice(&(v as f32).to_le_bytes()),
                4 => b.push(v as i8 as u8),
                5 => b.extend_from_slice(&(v as i16).to_le_bytes()),
                6 => b.extend_from_slice(&(v as i32).to_le_bytes()),
                _ => b.extend_from_slice(&v.to_le_bytes()),
            }
        }
        b
    }

    #[test]
    fn binary_files_of_every_data_type_read_with_zscale_and_markers() {
        for data_type in 0..8u8 {
            let values = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
            let bytes = binary(data_type, 3, 2, &values);
            assert!(sniff(&bytes));
            let scan = read(&bytes).unwrap();
            assert_eq!(scan.channels[0].integer, !matches!(data_type, 3 | 7));
            let map = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
            assert_eq!(map.values.dim(), (2, 3));
            assert_eq!(map.pixel_size, Some((0.5e-6, 0.25e-6)));
            for (k, v) in map.values.iter().enumerate() {
                assert_eq!(*v, values[k] * 1e-9, "type {data_type}");
            }
        }
        for (data_type, marker) in [(1, 65535.0), (2, 4294967295.0), (5, -32768.0), (6, -2147483648.0), (7, f64::NAN)] {
            let bytes = binary(data_type, 2, 1, &[marker, 7.0]);
            let map = read(&bytes).unwrap().into_map(None, SampleSource::Bytes(&bytes)).unwrap();
            assert!(map.values[[0, 0]].is_nan() && map.values[[0, 1]] == 7.0 * 1e-9, "type {data_type}");
        }
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = binary(5, 3, 2, &[1.0; 6]);
        for n in 0..bytes.len() {
            assert!(read(&bytes[..n]).is_err(), "binary prefix of {n} bytes");
        }
        let data_end = ASCII.find("\n*\n<").unwrap();
        for n in 0..data_end {
            assert!(read(&ASCII.as_bytes()[..n]).is_err(), "ASCII prefix of {n} bytes");
        }
        let e = read(&bytes[..90]).unwrap_err().to_string();
        assert!(e.contains("heights") && e.contains("truncated"), "{e}");
    }

    #[test]
    fn damaged_or_unsupported_headers_are_named() {
        let e = read(ASCII.replace("NumPoints = 3", "NumPoints = three").as_bytes()).unwrap_err().to_string();
        assert!(e.contains("NumPoints = 'three'"), "{e}");
        let e = read(ASCII.replace("Zscale = 1.0E-6\n", "").as_bytes()).unwrap_err().to_string();
        assert!(e.contains("no Zscale"), "{e}");
        let e = read(ASCII.replace("NumProfiles = 2", "NumProfiles = 0").as_bytes()).unwrap_err().to_string();
        assert!(e.contains("NumPoints") && e.contains("3 x 0"), "{e}");
        let e = read(ASCII.replace("Compression = 0", "Compression = 1").as_bytes()).unwrap_err();
        assert!(matches!(e, ReadProblem::Unsupported(_)) && e.to_string().contains("Compression = 1"), "{e}");
        let e = read(ASCII.replace("1.5 2 BAD", "1.5 x BAD").as_bytes()).unwrap_err().to_string();
        assert!(e.contains("value 2 of the data, 'x'"), "{e}");
        let e = read(ASCII.replace("4 5 6", "4 5 6 7").as_bytes()).unwrap_err().to_string();
        assert!(e.contains("more than NumPoints x NumProfiles"), "{e}");
        let mut bytes = binary(5, 3, 2, &[1.0; 6]);
        bytes[79] = 9;
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("DataType = 9 (byte 79)"), "{e}");
        let mut bytes = binary(5, 3, 2, &[1.0; 6]);
        bytes[62..70].copy_from_slice(&0f64.to_le_bytes());
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("Zscale = 0 (byte 62)"), "{e}");
    }

    #[test]
    fn detection_is_by_the_magic() {
        assert!(sniff(b"aISO-1.0\r\n") && sniff(b"bISO-1.0"));
        for other in [&b"aBCR-1.0\n"[..], b"II*\0", b"CDF\x01", b"Fri Mar 10 16:35:59 2023", b"aISO"] {
            assert!(!sniff(other));
        }
    }

    #[test]
    fn trailer_items_are_name_value_pairs() {
        let items = trailer_items("< A > 1 < / A >\n<B>two words</B><C></C><D>x<E>y</E>");
        assert_eq!(
            items,
            [("A".to_string(), "1".to_string()), ("B".into(), "two words".into()), ("E".into(), "y".into())]
        );
    }

    #[test]
    fn damaged_bytes_never_panic() {
        let bytes = binary(5, 3, 2, &[1.0; 6]);
        assert!(read(&bytes).is_ok() && read(ASCII.as_bytes()).is_ok());
        damaged_copies(&bytes, 3000, |b| read_every_channel(b, read));
        Damage::TEXT_HEADER.copies(ASCII.as_bytes(), 3000, |b| read_every_channel(b, read));
    }
}
