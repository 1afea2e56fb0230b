//! Gwyddion Simple Field (`.gsf`): the line `Gwyddion Simple Field 1.0`, then
//! `Key = Value` lines (`XRes`, `YRes` required; `XReal`, `YReal` in
//! `XYUnits`; `ZUnits`), then 1 to 4 NUL bytes padding the header to a
//! multiple of 4, then `XRes x YRes` little-endian float32, row by row.

use std::io::Write;

use ndarray::Array2;

use super::binary::{Cursor, Endian, Sample};
use super::{Channel, Format, ReadProblem, Scan};
use crate::units::length_unit_factor;

/// The first line of every GSF file.
pub(super) const MAGIC: &[u8] = b"Gwyddion Simple Field 1.0\n";

/// True for a GSF file.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

pub(super) fn read_gsf(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    let bad = |m: String| ReadProblem::Gsf(m);
    if !bytes.starts_with(MAGIC) {
        return Err(bad("the first line is not 'Gwyddion Simple Field 1.0'".into()));
    }
    let end = MAGIC.len()
        + bytes[MAGIC.len()..].iter().position(|&b| b == 0).ok_or_else(|| bad("no NUL byte ends the header".into()))?;
    let header = std::str::from_utf8(&bytes[MAGIC.len()..end]).map_err(|_| bad("header is not UTF-8 text".into()))?;
    let mut fields = std::collections::HashMap::new();
    for line in header.lines().filter(|l| !l.trim().is_empty()) {
        let (k, v) = line.split_once('=').ok_or_else(|| bad(format!("header line '{line}' is not 'Key = Value'")))?;
        fields.insert(k.trim().to_string(), v.trim().to_string());
    }
    let count = |key: &str| -> Result<usize, ReadProblem> {
        let v = fields.get(key).ok_or_else(|| bad(format!("header lacks {key}")))?;
        v.parse::<usize>()
            .ok()
            .filter(|&n| n > 0 && n < 1 << 20)
            .ok_or_else(|| bad(format!("{key} = {v} is not a size")))
    };
    let (nx, ny) = (count("XRes")?, count("YRes")?);
    let real = |key: &str| -> Result<Option<f64>, ReadProblem> {
        fields
            .get(key)
            .map(|v| {
                v.parse::<f64>().ok().filter(|x| x.is_finite() && *x > 0.0).ok_or_else(|| bad(format!("{key} = {v}")))
            })
            .transpose()
    };
    // Data start after the padding: the header and 1-4 NULs fill a multiple of 4.
    let start = (end / 4 + 1) * 4;
    let need = nx.checked_mul(ny).and_then(|n| n.checked_mul(4)).ok_or_else(|| bad("size overflows".into()))?;
    if bytes.len() < start + need {
        return Err(bad(format!(
            "{nx} x {ny} float32 need {need} bytes after the header, the file has {}",
            bytes.len() - start.min(bytes.len())
        )));
    }
    // Decoded later, for the channel used, straight from the file.
    let mut cursor = Cursor::new(bytes, Format::Gsf);
    cursor.seek(start)?;
    let samples = cursor.raw_samples(nx, ny, Sample::F32, Endian::Little, "heights")?;
    let unit = |key: &str| -> Result<Option<f64>, ReadProblem> {
        fields
            .get(key)
            .map(|u| length_unit_factor(u).ok_or_else(|| bad(format!("{key} = {u} is not a length unit"))))
            .transpose()
    };
    let lateral = unit("XYUnits")?;
    let mut notes = Vec::new();
    let pixel_size = match (real("XReal")?, real("YReal")?, lateral) {
        (Some(lx), Some(ly), Some(u)) => Some((lx * u / nx as f64, ly * u / ny as f64)),
        (Some(_), Some(_), None) => {
            notes.push("XReal, YReal given without XYUnits; pixel size not taken".into());
            None
        }
        _ => None,
    };
    let name = fields.get("Title").cloned().unwrap_or_else(|| "Default".into());
    let channel = Channel {
        value_scale: unit("ZUnits")?,
        pixel_size,
        unit: fields.get("ZUnits").cloned(),
        ..Channel::raw(name, samples)
    };
    let mut scan = Scan::single(Format::Gsf, channel);
    scan.notes = notes;
    Ok(scan)
}

/// Writes heights (m) with pixel sizes (m) as GSF, units in metres.
pub fn write_gsf<W: Write>(mut out: W, values: &Array2<f64>, dx: f64, dy: f64) -> std::io::Result<()> {
    let (ny, nx) = values.dim();
    let mut header = Vec::from(MAGIC);
    write!(
        header,
        "XRes = {nx}\nYRes = {ny}\nXReal = {:e}\nYReal = {:e}\nXYUnits = m\nZUnits = m\nTitle = written by asperity\n",
        nx as f64 * dx,
        ny as f64 * dy
    )?;
    let pad = 4 - header.len() % 4;
    header.extend(std::iter::repeat_n(0u8, pad));
    out.write_all(&header)?;
    let mut data = Vec::with_capacity(nx * ny * 4);
    for &v in values.iter() {
        data.extend_from_slice(&(v as f32).to_le_bytes());
    }
    out.write_all(&data)?;
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gsf_round_trips_heights_and_sizes() {
        let values = Array2::from_shape_fn((3, 7), |(i, j)| 1e-7 * (i as f64 - j as f64));
        for title_len in 0..4 {
            // Headers of every length modulo 4 pad correctly.
            let mut buf = Vec::new();
            write_gsf(&mut buf, &values, 0.5e-6, 0.25e-6).unwrap();
            let extra = "x".repeat(title_len);
            let text = String::from_utf8_lossy(&buf[..buf.iter().position(|&b| b == 0).unwrap()]).to_string();
            let text = text.replace("asperity", &format!("asperity{extra}"));
            let mut again = text.into_bytes();
            again.extend(std::iter::repeat_n(0u8, 4 - again.len() % 4));
            again.extend_from_slice(&buf[buf.len() - 21 * 4..]);
            let map = read_gsf(&again).unwrap().into_map(None, crate::io::SampleSource::Bytes(&again)).unwrap();
            assert_eq!(map.values.dim(), (3, 7));
            for (a, b) in map.values.iter().zip(values.iter()) {
                assert_eq!(*a, *b as f32 as f64);
            }
            let (dx, dy) = map.pixel_size.unwrap();
            assert!((dx / 0.5e-6 - 1.0).abs() < 1e-15 && (dy / 0.25e-6 - 1.0).abs() < 1e-15);
            assert_eq!(map.height_scale, Some(1.0));
        }
    }

    #[test]
    fn gsf_errors_are_clear() {
        let e = read_gsf(b"Gwyddion Simple Field 1.0\nXRes = 4\n\0\0").unwrap_err().to_string();
        assert!(e.contains("YRes"), "{e}");
        let e = read_gsf(b"Gwyddion Simple Field 1.0\nXRes = 4\nYRes = 4\n\0\0\0\0").unwrap_err().to_string();
        assert!(e.contains("need 64 bytes"), "{e}");
        let e = read_gsf(b"Gwyddion Simple Field 1.0\nXRes = 4\nYRes = 4\n").unwrap_err().to_string();
        assert!(e.contains("NUL"), "{e}");
        // Found by fuzzing: a NUL inside the first line once sliced the header backwards.
        let e = read_gsf(b"Gwyddion Simple Field 1\x01\0\0XRes = 8\n").unwrap_err().to_string();
        assert!(e.contains("first line"), "{e}");
    }
}
