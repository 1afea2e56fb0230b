//! ISO 5436-2 X3P: a zip archive with `main.xml` (possibly inside a folder)
//! and the binary point data it links to.
//!
//! Read: x and y axes incremental (`AxisType I`, lengths in metres, the
//! increments are the pixel sizes); z of type `I` (int16), `L` (int32), `F`
//! (float32) or `D` (float64), little-endian, x fastest; integer z values
//! are `Offset + Increment x value` (an empty `<Offset/>` is 0). The MD5
//! checksum of the point data is verified when main.xml gives one. The
//! optional valid-points file (`ValidPointsLink`, one bit per point, least
//! significant bit first) and NaN values mark undefined points.

use md5::{Digest, Md5};
use ndarray::Array2;

use super::archive::find_entry;
use super::{Channel, Format, ReadProblem, Scan};

fn bad(m: impl Into<String>) -> ReadProblem {
    ReadProblem::X3p(m.into())
}

/// The text of the first descendant of `node` with the local name `name`.
fn child_text<'a>(node: roxmltree::Node<'a, 'a>, path: &[&str]) -> Option<&'a str> {
    let mut n = node;
    for name in path {
        n = n.children().find(|c| c.is_element() && c.tag_name().name() == *name)?;
    }
    Some(n.text().unwrap_or("").trim())
}

/// Reads at most `limit` bytes of the entry `name`.
fn read_entry(archive: &mut super::archive::Archive<'_>, name: &str, limit: u64) -> Result<Vec<u8>, ReadProblem> {
    super::archive::read_entry(archive, name, limit).map_err(bad)
}

/// True for a zip archive holding `main.xml`.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    super::archive::entry_names(bytes).is_some_and(|names| find_entry(&names, "main.xml").is_some())
}

/// More points than this in one map are refused before anything is allocated.
const MAX_POINTS: usize = 1 << 28;

fn md5_hex(data: &[u8]) -> String {
    Md5::digest(data).iter().map(|b| format!("{b:02x}")).collect()
}

pub(super) fn read_x3p(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    let (mut archive, names) = super::archive::open(bytes).map_err(bad)?;
    let main = find_entry(&names, "main.xml")
        .ok_or_else(|| ReadProblem::Unsupported("zip archive without main.xml (not an X3P file)".into()))?;
    let folder = main.rsplit_once('/').map_or(String::new(), |(d, _)| format!("{d}/"));
    let xml_bytes = read_entry(&mut archive, &main, 64 << 20)?;
    let xml = String::from_utf8(xml_bytes).map_err(|_| bad("main.xml is not UTF-8"))?;
    let doc = roxmltree::Document::parse(&xml).map_err(|e| bad(format!("main.xml: {e}")))?;
    let root = doc.root_element();
    let axes = root
        .descendants()
        .find(|n| n.is_element() && n.tag_name().name() == "Axes")
        .ok_or_else(|| bad("main.xml has no Record1/Axes"))?;
    let axis = |name: &str, field: &str| child_text(axes, &[name, field]);
    for a in ["CX", "CY"] {
        match axis(a, "AxisType") {
            Some("I") => {}
            Some(t) => {
                return Err(ReadProblem::Unsupported(format!(
                    "X3P with {a} axis type '{t}' (only incremental axes, a grid)"
                )));
            }
            None => return Err(bad(format!("main.xml has no {a}/AxisType"))),
        }
    }
    let number = |a: &str, f: &str, default: Option<f64>| -> Result<f64, ReadProblem> {
        match axis(a, f) {
            Some(t) if !t.is_empty() => {
                t.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| bad(format!("{a}/{f} = '{t}'")))
            }
            _ => default.ok_or_else(|| bad(format!("main.xml has no {a}/{f}"))),
        }
    };
    let (dx, dy) = (number("CX", "Increment", None)?, number("CY", "Increment", None)?);
    if !(dx > 0.0 && dy > 0.0) {
        return Err(bad(format!("increments {dx} x {dy} m are not positive")));
    }
    let z_type = axis("CZ", "DataType").ok_or_else(|| bad("main.xml has no CZ/DataType"))?.to_string();
    let z_increment = number("CZ", "Increment", Some(1.0))?;
    // Integers are heights through the increment: 0 would make them all the offset.
    if z_increment == 0.0 && matches!(z_type.as_str(), "I" | "L") {
        return Err(bad(format!("CZ/Increment is 0 for integer heights of type {z_type}: it gives no heights")));
    }
    let z_offset = number("CZ", "Offset", Some(0.0))?;
    let record3 = root
        .descendants()
        .find(|n| n.is_element() && n.tag_name().name() == "Record3")
        .ok_or_else(|| bad("main.xml has no Record3"))?;
    let size = |f: &str| -> Result<usize, ReadProblem> {
        let t = child_text(record3, &["MatrixDimension", f])
            .ok_or_else(|| bad(format!("main.xml has no MatrixDimension/{f}")))?;
        t.parse::<usize>()
            .ok()
            .filter(|&n| n > 0 && n < 1 << 20)
            .ok_or_else(|| bad(format!("MatrixDimension/{f} = '{t}'")))
    };
    let (nx, ny, nz) = (size("SizeX")?, size("SizeY")?, size("SizeZ")?);
    if nx * ny > MAX_POINTS {
        return Err(ReadProblem::Unsupported(format!("X3P of {nx} x {ny} points (more than {MAX_POINTS})")));
    }
    if nz != 1 {
        return Err(ReadProblem::Unsupported(format!("X3P with SizeZ = {nz} layers")));
    }
    let link = child_text(record3, &["DataLink", "PointDataLink"])
        .ok_or_else(|| bad("main.xml has no DataLink/PointDataLink"))?;
    let width = match z_type.as_str() {
        "I" => 2,
        "L" | "F" => 4,
        "D" => 8,
        t => return Err(ReadProblem::Unsupported(format!("X3P z data type '{t}'"))),
    };
    let n = nx * ny;
    // The zip entry is inflated before its size is known for sure: check the
    // memory its header asks for first.
    crate::memory::check((n * (width + 8)) as u64, || format!("decoding the X3P map of {nx} x {ny} points"))?;
    let data = read_entry(&mut archive, &format!("{folder}{link}"), (n * width) as u64)?;
    if data.len() != n * width {
        return Err(bad(format!(
            "{link} holds {} bytes, {nx} x {ny} values of type {z_type} need {}",
            data.len(),
            n * width
        )));
    }
    if let Some(sum) = child_text(record3, &["DataLink", "MD5ChecksumPointData"]).filter(|s| !s.is_empty()) {
        let digest = md5_hex(&data);
        if !digest.eq_ignore_ascii_case(sum) {
            return Err(bad(format!("MD5 checksum of {link} is {digest}, main.xml says {sum}: the data are damaged")));
        }
    }
    let mut values: Vec<f64> = match z_type.as_str() {
        "I" => {
            data.chunks_exact(2).map(|c| z_offset + z_increment * f64::from(i16::from_le_bytes([c[0], c[1]]))).collect()
        }
        "L" => data
            .chunks_exact(4)
            .map(|c| z_offset + z_increment * f64::from(i32::from_le_bytes([c[0], c[1], c[2], c[3]])))
            .collect(),
        "F" => data.chunks_exact(4).map(|c| f64::from(f32::from_le_bytes([c[0], c[1], c[2], c[3]]))).collect(),
        _ => data.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect(),
    };
    values.iter_mut().for_each(|v| {
        if !v.is_finite() {
            *v = f64::NAN
        }
    });
    let mut notes = vec![format!("X3P, z type {z_type}, {nx} x {ny} points")];
    // The valid-points file sits in DataLink (ISO 5436-2); also looked for
    // directly in Record3, where some writers put it.
    let valid = child_text(record3, &["DataLink", "ValidPointsLink"])
        .or_else(|| child_text(record3, &["ValidPointsLink"]))
        .filter(|s| !s.is_empty());
    if let Some(valid) = valid {
        let need = n.div_ceil(8);
        let bits = read_entry(&mut archive, &format!("{folder}{valid}"), need as u64)?;
        if bits.len() != need {
            return Err(bad(format!("{valid} holds {} bytes, {n} points need {need}", bits.len())));
        }
        if let Some(sum) = child_text(record3, &["DataLink", "MD5ChecksumValidPoints"]).filter(|s| !s.is_empty()) {
            let digest = md5_hex(&bits);
            if !digest.eq_ignore_ascii_case(sum) {
                return Err(bad(format!(
                    "MD5 checksum of {valid} is {digest}, main.xml says {sum}: the mask is damaged"
                )));
            }
        }
        for (k, v) in values.iter_mut().enumerate() {
            if bits[k / 8] & (1 << (k % 8)) == 0 {
                *v = f64::NAN;
            }
        }
        notes.push(format!("valid points from {valid}"));
    }
    let channel = Channel {
        value_scale: Some(1.0),
        pixel_size: Some((dx, dy)),
        unit: Some("m".into()),
        ..Channel::heights("Default", Array2::from_shape_vec((ny, nx), values).expect("length checked"))
    };
    let mut scan = Scan::single(Format::X3p, channel);
    scan.notes = notes;
    Ok(scan)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::{Cursor, Write};
    use zip::write::SimpleFileOptions;

    /// An X3P archive for tests.
    struct Spec<'a> {
        nx: usize,
        ny: usize,
        z_type: &'a str,
        data: &'a [u8],
        offset: &'a str,
        folder: &'a str,
        checksum: Option<&'a str>,
        valid: Option<&'a [u8]>,
        z_increment: &'a str,
    }

    fn spec<'a>(nx: usize, ny: usize, z_type: &'a str, data: &'a [u8]) -> Spec<'a> {
        Spec { nx, ny, z_type, data, offset: "", folder: "", checksum: None, valid: None, z_increment: "1e-9" }
    }

    fn x3p_bytes(s: &Spec) -> Vec<u8> {
        let Spec { nx, ny, z_type, data, offset, folder, checksum, valid, z_increment } = *s;
        let digest: String = checksum
            .map(str::to_string)
            .unwrap_or_else(|| Md5::digest(data).iter().map(|b| format!("{b:02x}")).collect());
        let valid_link = match valid {
            Some(v) => format!(
                "<ValidPointsLink>bindata/valid.bin</ValidPointsLink><MD5ChecksumValidPoints>{}</MD5ChecksumValidPoints>",
                md5_hex(v)
            ),
            None => String::new(),
        };
        let xml = format!(
            r#"<?xml version="1.0" encoding="UTF-8"?>
<p:ISO5436_2 xmlns:p="http://www.opengps.eu/2008/ISO5436_2">
<Record1><Revision>ISO5436 - 2000</Revision><FeatureType>SUR</FeatureType><Axes>
<CX><AxisType>I</AxisType><DataType>D</DataType><Increment>1.5e-06</Increment><Offset>0</Offset></CX>
<CY><AxisType>I</AxisType><DataType>D</DataType><Increment>2.5e-06</Increment><Offset>0</Offset></CY>
<CZ><AxisType>A</AxisType><DataType>{z_type}</DataType><Increment>{z_increment}</Increment>{offset}</CZ>
</Axes></Record1>
<Record3><MatrixDimension><SizeX>{nx}</SizeX><SizeY>{ny}</SizeY><SizeZ>1</SizeZ></MatrixDimension>
<DataLink><PointDataLink>bindata/data.bin</PointDataLink><MD5ChecksumPointData>{digest}</MD5ChecksumPointData>{valid_link}</DataLink></Record3>
</p:ISO5436_2>"#
        );
        let mut buf = Cursor::new(Vec::new());
        let mut zip = zip::ZipWriter::new(&mut buf);
        let o = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        zip.start_file(format!("{folder}main.xml"), o).unwrap();
        zip.write_all(xml.as_bytes()).unwrap();
        zip.start_file(format!("{folder}bindata/data.bin"), o).unwrap();
        zip.write_all(data).unwrap();
        if let Some(v) = valid {
            zip.start_file(format!("{folder}bindata/valid.bin"), o).unwrap();
            zip.write_all(v).unwrap();
        }
        zip.finish().unwrap();
        buf.into_inner()
    }

    #[test]
    fn x3p_of_every_z_type_reads_with_scale_and_offset() {
        let (nx, ny) = (5, 3);
        let raw: Vec<i64> = (0..15).map(|k| k * 3 - 20).collect();
        for z_type in ["I", "L", "F", "D"] {
            let data: Vec<u8> = match z_type {
                "I" => raw.iter().flat_map(|&v| (v as i16).to_le_bytes()).collect(),
                "L" => raw.iter().flat_map(|&v| (v as i32).to_le_bytes()).collect(),
                "F" => raw.iter().flat_map(|&v| (v as f32 * 1e-9).to_le_bytes()).collect(),
                _ => raw.iter().flat_map(|&v| (v as f64 * 1e-9).to_le_bytes()).collect(),
            };
            let map = read_x3p(&x3p_bytes(&Spec { offset: "<Offset>2e-9</Offset>", ..spec(nx, ny, z_type, &data) }))
                .unwrap()
                .into_map(None, crate::io::SampleSource::Bytes(&[]))
                .unwrap();
            assert_eq!(map.values.dim(), (3, 5));
            assert_eq!(map.pixel_size, Some((1.5e-6, 2.5e-6)));
            let expect = |k: usize| match z_type {
                "I" | "L" => 2e-9 + 1e-9 * raw[k] as f64,
                "F" => f64::from(raw[k] as f32 * 1e-9),
                _ => raw[k] as f64 * 1e-9,
            };
            for (k, v) in map.values.iter().enumerate() {
                assert!((v - expect(k)).abs() <= 1e-24, "{z_type} {k}: {v} vs {}", expect(k));
            }
        }
    }

    #[test]
    fn empty_offset_and_main_xml_in_a_folder_are_tolerated() {
        let data: Vec<u8> = (0..4).flat_map(|k: i16| k.to_le_bytes()).collect();
        let map =
            read_x3p(&x3p_bytes(&Spec { offset: "<Offset/>", folder: "scan/", ..spec(2, 2, "I", &data) })).unwrap();
        let map = map.into_map(None, crate::io::SampleSource::Bytes(&[])).unwrap();
        assert!((map.values[[1, 1]] / 3e-9 - 1.0).abs() < 1e-15);
    }

    #[test]
    fn an_integer_z_increment_of_zero_is_refused() {
        let data: Vec<u8> = (0..4).flat_map(|k: i16| k.to_le_bytes()).collect();
        for z_type in ["I", "L"] {
            let data: Vec<u8> =
                if z_type == "I" { data.clone() } else { (0..4).flat_map(|k: i32| k.to_le_bytes()).collect() };
            let e = read_x3p(&x3p_bytes(&Spec { z_increment: "0", ..spec(2, 2, z_type, &data) })).unwrap_err();
            assert!(e.to_string().contains("CZ/Increment"), "{z_type}: {e}");
        }
        // Floats are heights as they are: their increment is not used.
        let floats: Vec<u8> = (0..4).flat_map(|k| (k as f32).to_le_bytes()).collect();
        let scan = read_x3p(&x3p_bytes(&Spec { z_increment: "0", ..spec(2, 2, "F", &floats) })).unwrap();
        let map = scan.into_map(None, crate::io::SampleSource::Bytes(&[])).unwrap();
        assert_eq!(map.values[[1, 1]], 3.0);
    }

    #[test]
    fn wrong_checksum_and_missing_data_are_refused() {
        let data: Vec<u8> = (0..4).flat_map(|k: i16| k.to_le_bytes()).collect();
        let e = read_x3p(&x3p_bytes(&Spec {
            checksum: Some("00112233445566778899aabbccddeeff"),
            ..spec(2, 2, "I", &data)
        }))
        .unwrap_err();
        assert!(e.to_string().contains("MD5 checksum"), "{e}");
        let e = read_x3p(&x3p_bytes(&spec(3, 2, "I", &data))).unwrap_err();
        assert!(e.to_string().contains("need 12"), "{e}");
    }

    #[test]
    fn valid_points_mask_marks_holes() {
        let data: Vec<u8> = (0..10).flat_map(|k: i16| k.to_le_bytes()).collect();
        // Points 1 and 9 invalid.
        let valid = [0b1111_1101u8, 0b0000_0001];
        let map = read_x3p(&x3p_bytes(&Spec { valid: Some(&valid), ..spec(5, 2, "I", &data) })).unwrap();
        let map = map.into_map(None, crate::io::SampleSource::Bytes(&[])).unwrap();
        assert!(map.values[[0, 1]].is_nan() && map.values[[1, 4]].is_nan());
        assert_eq!(map.values.iter().filter(|v| v.is_nan()).count(), 2);
    }
}
