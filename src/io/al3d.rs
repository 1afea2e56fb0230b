//! Alicona Imaging AL3D (InfiniteFocus focus-variation microscopes): the
//! magic `AliconaImaging\0\r\n`, then tag records of 52 bytes (a key of 20
//! bytes and a value of 30, NUL-padded text, then CR LF): `Version`,
//! `TagCount`, and `TagCount` more tags; a comment of 256 bytes; then the
//! images at the offsets the tags give.
//!
//! Read: `Cols` (x, the fast index) and `Rows`, `PixelSizeXMeter` and
//! `PixelSizeYMeter`, the depth image at `DepthImageOffset`: little-endian
//! float32 heights in metres, row after row from the top, each row padded to
//! a multiple of 8 bytes. Points equal to `InvalidPixelValue` (as float32)
//! or not finite are undefined. The icon and the texture (colour) image are
//! not read.

use ndarray::Array2;

use super::binary::{Cursor, Endian, Invalid, MAX_POINTS, Sample, grid_size};
use super::{Channel, ChannelData, Format, ReadProblem, Scan};

const MAGIC: &[u8] = b"AliconaImaging\0\r\n";
const KEY: usize = 20;
const VALUE: usize = 30;
const TAG: usize = KEY + VALUE + 2;
const COMMENT: usize = 256;

/// True for an AL3D file.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Al3d, message: message.into() }
}

/// One tag record at the cursor: `(key, value)`.
fn tag(cursor: &mut Cursor<'_>) -> Result<(String, String), ReadProblem> {
    let at = cursor.pos();
    let key = cursor.text(KEY)?;
    let value = cursor.text(VALUE)?;
    if cursor.take(2)? != b"\r\n" {
        return Err(bad(format!("the tag record '{key}' at byte {at} does not end in CR LF: a damaged header")));
    }
    Ok((key.trim().to_string(), value.trim().to_string()))
}

pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    if !sniff(bytes) {
        return Err(bad("the file does not start with 'AliconaImaging'"));
    }
    let mut cursor = Cursor::new(bytes, Format::Al3d);
    cursor.skip(MAGIC.len())?;
    let mut tags = Vec::new();
    for expected in ["Version", "TagCount"] {
        let at = cursor.pos();
        let (key, value) = tag(&mut cursor)?;
        if key != expected {
            return Err(bad(format!("the tag at byte {at} is '{key}', not {expected}")));
        }
        tags.push((key, value));
    }
    let count = tags[1].1.parse::<usize>().map_err(|_| bad(format!("TagCount '{}' is not a count", tags[1].1)))?;
    if count.checked_mul(TAG).is_none_or(|n| n > cursor.remaining()) {
        return Err(bad(format!(
            "TagCount {count}: {count} tag records of {TAG} bytes from byte {} do not fit in the file: truncated?",
            cursor.pos()
        )));
    }
    for _ in 0..count {
        tags.push(tag(&mut cursor)?);
    }
    let comment = cursor.text(COMMENT)?;
    let get = |key: &str| tags.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str());
    let require = |key: &str| get(key).ok_or_else(|| bad(format!("the header has no {key} tag")));
    let integer = |key: &str| -> Result<i64, ReadProblem> {
        let v = require(key)?;
        v.parse().map_err(|_| bad(format!("{key} '{v}' is not a whole number")))
    };
    let number = |key: &str| -> Result<f64, ReadProblem> {
        let v = require(key)?;
        v.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| bad(format!("{key} '{v}' is not a number")))
    };
    let (nx, ny) = grid_size(Format::Al3d, integer("Cols")?, integer("Rows")?, MAX_POINTS, "Cols, Rows")?;
    let mut warnings = Vec::new();
    let (dx, dy) = (number("PixelSizeXMeter")?.abs(), number("PixelSizeYMeter")?.abs());
    let pixel_size = if dx > 0.0 && dy > 0.0 {
        Some((dx, dy))
    } else {
        warnings.push(format!("PixelSizeXMeter, PixelSizeYMeter are {dx} x {dy}: no pixel size"));
        None
    };
    let offset = integer("DepthImageOffset")?;
    let offset = usize::try_from(offset).ok().filter(|&o| o > 0).ok_or_else(|| {
        ReadProblem::NoData(format!("the AL3D file holds no depth image (DepthImageOffset {offset})"))
    })?;
    if offset < cursor.pos() {
        return Err(bad(format!(
            "DepthImageOffset {offset} points into the header, which ends at byte {}",
            cursor.pos()
        )));
    }
    let invalid = match get("InvalidPixelValue") {
        Some(v) => match v.parse::<f64>() {
            Ok(x) if x.is_finite() => Invalid::Equal(f64::from(x as f32)),
            Ok(_) => Invalid::NonFinite,
            Err(_) => return Err(bad(format!("InvalidPixelValue '{v}' is not a number"))),
        },
        None => Invalid::NonFinite,
    };
    // Rows are padded to a multiple of 8 bytes.
    let stride = (nx * 4).div_ceil(8) * 8;
    let mut depth = cursor.at(offset)?;
    let data = if stride == nx * 4 {
        ChannelData::Raw(depth.raw_samples(nx, ny, Sample::F32, Endian::Little, "the depth image")?.invalid(invalid))
    } else {
        // The last row's padding may be missing: need all but it.
        let need = (ny - 1).checked_mul(stride).and_then(|n| n.checked_add(nx * 4));
        if need.is_none_or(|n| n > depth.remaining()) {
            return Err(bad(format!(
                "the depth image of {ny} rows of {stride} bytes from byte {offset} runs past the end of the file ({} bytes): truncated?",
                bytes.len()
            )));
        }
        let mut values = Vec::with_capacity(nx * ny);
        for row in 0..ny {
            depth.seek(offset + row * stride)?;
            let stored = depth.samples(nx, Sample::F32, Endian::Little, "a row of the depth image")?;
            values.extend(stored.into_iter().map(|v| match invalid {
                Invalid::Equal(x) if v == x => f64::NAN,
                _ => v,
            }));
        }
        ChannelData::Values(Array2::from_shape_vec((ny, nx), values).expect("nx * ny values"))
    };
    let channel = Channel {
        data,
        value_scale: Some(1.0),
        pixel_size,
        unit: Some("m".into()),
        ..Channel::heights("Default", Array2::zeros((0, 0)))
    };
    let mut notes =
        vec![format!("Alicona AL3D: {nx} x {ny} float32 depth image from byte {offset}, rows of {stride} bytes")];
    if get("TextureImageOffset").is_some_and(|v| v != "0") {
        notes.push("the texture (colour) image is not read".into());
    }
    let mut metadata = vec![("vendor".to_string(), "Alicona Imaging".to_string())];
    for key in ["Version", "CreatingApplication"] {
        if let Some(v) = get(key).filter(|v| !v.is_empty()) {
            metadata.push((key.to_string(), v.to_string()));
        }
    }
    if !comment.trim().is_empty() {
        metadata.push(("Comment".to_string(), comment.trim().to_string()));
    }
    Ok(Scan { format: Format::Al3d, channels: vec![channel], metadata, notes, warnings })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{Damage, read_every_channel};

    fn record(key: &str, value: &str) -> Vec<u8> {
        let mut r = vec![0u8; TAG];
        r[..key.len()].copy_from_slice(key.as_bytes());
        r[KEY..KEY + value.len()].copy_from_slice(value.as_bytes());
        r[TAG - 2..].copy_from_slice(b"\r\n");
        r
    }

    /// An AL3D file of `nx x ny` heights (rows from the top), rows padded
    /// to 8 bytes, with the invalid marker `invalid`.
    fn al3d(nx: usize, ny: usize, heights: &[f32], invalid: &str) -> Vec<u8> {
        let tags = [
            ("Cols", nx.to_string()),
            ("Rows", ny.to_string()),
            ("CreatingApplication", "MeasureSuite 5.3.6".to_string()),
            ("PixelSizeXMeter", "4.38027e-07".to_string()),
            ("PixelSizeYMeter", "2e-07".to_string()),
            ("InvalidPixelValue", invalid.to_string()),
            ("TextureImageOffset", "0".to_string()),
        ];
        let header = MAGIC.len() + TAG * (tags.len() + 3) + COMMENT;
        let mut out = MAGIC.to_vec();
        out.extend(record("Version", "1"));
        out.extend(record("TagCount", &(tags.len() + 1).to_string()));
        for (k, v) in &tags {
            out.extend(record(k, v));
        }
        out.extend(record("DepthImageOffset", &header.to_string()));
        let mut comment = vec![0u8; COMMENT];
        comment[..9].copy_from_slice(b"a comment");
        comment[COMMENT - 2..].copy_from_slice(b"\r\n");
        out.extend(comment);
        assert_eq!(out.len(), header);
        let stride = (nx * 4).div_ceil(8) * 8;
        for row in heights.chunks(nx) {
            let mut bytes: Vec<u8> = row.iter().flat_map(|v| v.to_le_bytes()).collect();
            bytes.resize(stride, 0);
            out.extend(bytes);
        }
        out
    }

    fn map(bytes: &[u8]) -> crate::io::HeightMap {
        read(bytes).unwrap().into_map(None, SampleSource::Bytes(bytes)).unwrap()
    }

    #[test]
    fn depth_images_are_heights_in_metres_with_invalid_points() {
        let marker = 3e15f32;
        for nx in [2usize, 3] {
            let mut heights: Vec<f32> = (0..nx * 2).map(|i| i as f32 * 1e-6).collect();
            heights[1] = marker;
            heights[nx] = f32::NAN;
            let bytes = al3d(nx, 2, &heights, "3.000000028082e+15");
            let m = map(&bytes);
            assert_eq!(m.values.dim(), (2, nx));
            assert!(m.values[[0, 1]].is_nan() && m.values[[1, 0]].is_nan(), "{nx}: {:?}", m.values);
            assert_eq!(m.values[[1, nx - 1]], f64::from((2 * nx - 1) as f32 * 1e-6));
            assert_eq!((m.height_scale, m.unit.as_deref()), (Some(1.0), Some("m")));
            assert_eq!(m.pixel_size, Some((4.38027e-07, 2e-07)));
        }
    }

    #[test]
    fn metadata_and_layout_are_reported() {
        let scan = read(&al3d(2, 1, &[1.0, 2.0], "nan")).unwrap();
        assert!(scan.metadata.contains(&("CreatingApplication".into(), "MeasureSuite 5.3.6".into())));
        assert!(scan.notes[0].contains("2 x 1 float32"), "{:?}", scan.notes);
    }

    #[test]
    fn every_truncation_is_an_error() {
        for nx in [2usize, 3] {
            let bytes = al3d(nx, 2, &vec![1.0; nx * 2], "nan");
            assert!(read(&bytes).is_ok());
            // Odd rows: the last row's padding may be missing.
            let last = if nx % 2 == 1 { bytes.len() - 4 } else { bytes.len() };
            assert!(read(&bytes[..last]).is_ok());
            for n in 0..last {
                assert!(read(&bytes[..n]).is_err(), "{nx}: a prefix of {n} bytes was read");
            }
        }
    }

    #[test]
    fn damaged_fields_are_named() {
        let good = al3d(2, 2, &[0.0; 4], "nan");
        let header = (good.len() - 16).to_string();
        let replace = |from: Vec<u8>, to: Vec<u8>| -> Vec<u8> {
            let at = good.windows(from.len()).position(|w| w == from).unwrap();
            let mut b = good.clone();
            b[at..at + to.len()].copy_from_slice(&to);
            b
        };
        for (from, to, says) in [
            (record("Cols", "2"), record("Coli", "2"), "no Cols tag"),
            (record("Rows", "2"), record("Rows", "x"), "Rows 'x'"),
            (record("TagCount", "8"), record("TagCount", "9"), "not end in CR LF"),
            (record("TagCount", "8"), record("TagCount", "9999"), "do not fit"),
            (record("Version", "1"), record("Vershun", "1"), "not Version"),
            (record("PixelSizeYMeter", "2e-07"), record("PixelSizeYMeter", "z"), "PixelSizeYMeter 'z'"),
            (record("DepthImageOffset", &header), record("DepthImageOffset", "-5"), "no depth image"),
            (record("DepthImageOffset", &header), record("DepthImageOffset", "20"), "points into the header"),
            (record("InvalidPixelValue", "nan"), record("InvalidPixelValue", "big"), "InvalidPixelValue 'big'"),
        ] {
            let e = read(&replace(from, to.clone())).unwrap_err().to_string();
            assert!(e.contains(says), "{}: {e}", String::from_utf8_lossy(&to));
        }
    }

    #[test]
    fn damaged_bytes_never_panic() {
        let good = al3d(3, 2, &[1.0; 6], "3e15");
        // Damage where the text header is read: its numbers and separators.
        Damage::TEXT_HEADER.copies(&good, 3000, |b| read_every_channel(b, read));
    }

    #[test]
    fn al3d_files_are_told_from_others() {
        assert!(sniff(b"AliconaImaging\0\r\nVersion"));
        for other in [&b"AliconaImaging\r\n"[..], b"[DataSet]\r\n", b"II*\0\x08\0\0\0", b"fileType      Image\n"] {
            assert!(!sniff(other), "{:?}", String::from_utf8_lossy(other));
        }
    }
}
