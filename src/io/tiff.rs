//! TIFF height maps (the `tiff` crate: 8-64 bit integers and floats, strips
//! and tiles, LZW, Deflate, PackBits, predictors, BigTIFF).
//!
//! Scale, in this order:
//! * Park Systems / PSIA: the heights are in private tag 50434 (int16, int32
//!   or float32 as the header says), times the data gain, in the header's z
//!   unit; tag 50435 holds the header with the scan size in um. The baseline
//!   image is only an 8-bit preview and is not read.
//! * asperity's own keys in the ImageDescription (`asperity_dx=`,
//!   `asperity_dy=`, `asperity_height_unit=`), written by [`write_float_tiff`].
//! * ImageJ: `ImageJ=` ImageDescription with `unit=`; the pixel size is
//!   `1 / XResolution` (`1 / YResolution`) in that unit.
//! * GeoTIFF ModelPixelScaleTag (33550): `(sx, sy, sz)` in metres; `sz`, when
//!   not zero, scales the values.
//!
//! Otherwise the file states no scale, and the caller must get one from the
//! user.

use std::io::Cursor;

use ndarray::Array2;
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::encoder::{Rational, TiffEncoder, colortype};
use tiff::tags::{ResolutionUnit, Tag};

use super::binary::{Endian, RawSamples, Sample};
use super::{ChannelData, Format, HeightMap, Quantity, ReadProblem, Scan};
use crate::units::length_unit_factor;

/// Park Systems magic number in tag 50432.
const PARK_MAGIC: u32 = 0x0E03_1301;
const PARK_MAGIC_TAG: u16 = 50432;
const PARK_DATA_TAG: u16 = 50434;
const PARK_HEADER_TAG: u16 = 50435;
const GEO_PIXEL_SCALE_TAG: u16 = 33550;
/// More points than this in one page are refused before decoding.
const MAX_POINTS: u64 = 1 << 28;

fn tiff_err(e: tiff::TiffError) -> ReadProblem {
    match e {
        tiff::TiffError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            ReadProblem::Tiff("the file ends before the data its header points to (truncated?)".into())
        }
        tiff::TiffError::LimitsExceeded => {
            ReadProblem::Tiff("a tag or the image is larger than the reader's limits (a damaged header?)".into())
        }
        e => ReadProblem::Tiff(e.to_string()),
    }
}

/// True for a TIFF file (classic or BigTIFF, either byte order).
pub(super) fn sniff(bytes: &[u8]) -> bool {
    matches!(bytes, [b'I', b'I', 42 | 43, 0, ..] | [b'M', b'M', 0, 42 | 43, ..])
}

/// Decodes page `page` (from 0) of a TIFF file held in memory.
pub(super) fn read_tiff(bytes: &[u8], page: usize) -> Result<Scan, ReadProblem> {
    let (map, raw) = read_page(bytes, page)?;
    let mut scan = Scan::from(map);
    if let Some(raw) = raw {
        scan.channels[0].data = ChannelData::Raw(raw);
    }
    Ok(scan)
}

/// Where the samples of an uncompressed page lie, when they lie in one run
/// of whole samples (one sample per pixel, strips back to back, no
/// predictor): they are then decoded later, straight from the file.
fn uncompressed_run(decoder: &mut Decoder<Cursor<&[u8]>>, bytes: &[u8], nx: usize, ny: usize) -> Option<RawSamples> {
    let unsigned = |decoder: &mut Decoder<Cursor<&[u8]>>, tag: Tag, default: u64| -> Option<u64> {
        match decoder.find_tag_unsigned::<u64>(tag) {
            Ok(Some(v)) => Some(v),
            Ok(None) => Some(default),
            Err(_) => None,
        }
    };
    let plain = unsigned(decoder, Tag::Compression, 1)? == 1
        && unsigned(decoder, Tag::SamplesPerPixel, 1)? == 1
        && unsigned(decoder, Tag::Predictor, 1)? == 1
        && matches!(decoder.find_tag(Tag::TileWidth), Ok(None));
    if !plain {
        return None;
    }
    let sample = match (unsigned(decoder, Tag::SampleFormat, 1)?, unsigned(decoder, Tag::BitsPerSample, 1)?) {
        (1, 8) => Sample::U8,
        (1, 16) => Sample::U16,
        (1, 32) => Sample::U32,
        (1, 64) => Sample::U64,
        (2, 8) => Sample::I8,
        (2, 16) => Sample::I16,
        (2, 32) => Sample::I32,
        (2, 64) => Sample::I64,
        (3, 32) => Sample::F32,
        (3, 64) => Sample::F64,
        _ => return None,
    };
    let offsets = decoder.get_tag_u64_vec(Tag::StripOffsets).ok()?;
    let counts = decoder.get_tag_u64_vec(Tag::StripByteCounts).ok()?;
    let first = *offsets.first()?;
    let back_to_back = offsets.len() == counts.len()
        && offsets.windows(2).zip(&counts).all(|(w, &c)| w[0].checked_add(c) == Some(w[1]));
    // Counts from the file: their sum may not fit (a damaged file).
    let total = counts.iter().try_fold(0u64, |t, &c| t.checked_add(c));
    if !back_to_back || total != Some((nx * ny * sample.size()) as u64) {
        return None;
    }
    let endian = if bytes.starts_with(b"II") { Endian::Little } else { Endian::Big };
    let mut cursor = super::binary::Cursor::new(bytes, Format::Tiff);
    cursor.seek(usize::try_from(first).ok()?).ok()?;
    cursor.raw_samples(nx, ny, sample, endian, "TIFF samples").ok()
}

fn read_page(bytes: &[u8], page: usize) -> Result<(HeightMap, Option<RawSamples>), ReadProblem> {
    let mut limits = Limits::default();
    // Tag values cannot be larger than the file; Park data live in a tag.
    limits.ifd_value_size = bytes.len().max(1 << 20);
    limits.decoding_buffer_size = 1 << 31;
    let mut decoder = Decoder::new(Cursor::new(bytes)).map_err(tiff_err)?.with_limits(limits);
    if page > 0 {
        decoder.seek_to_image(page).map_err(|e| ReadProblem::Tiff(format!("page {page}: {e}")))?;
    }
    if let Some(map) = read_park(&mut decoder)? {
        return Ok((map, None));
    }
    let (width, height) = decoder.dimensions().map_err(tiff_err)?;
    if (width as u64) * (height as u64) > MAX_POINTS {
        return Err(ReadProblem::Unsupported(format!("TIFF of {width} x {height} points (more than {MAX_POINTS})")));
    }
    let colour = decoder.colortype().map_err(tiff_err)?;
    // The samples must fit in the file, compressed at most 1000-fold (more
    // means a damaged or hostile header): checked before anything is decoded.
    if let tiff::ColorType::Gray(bits) = colour {
        let need = (width as u64) * (height as u64) * u64::from(bits).div_ceil(8);
        if need > 1000 * bytes.len() as u64 {
            return Err(ReadProblem::Tiff(format!(
                "the header claims {width} x {height} samples of {bits} bits ({need} bytes), far more than a file of {} bytes holds",
                bytes.len()
            )));
        }
    }
    if !matches!(colour, tiff::ColorType::Gray(_)) {
        return Err(ReadProblem::Unsupported(format!(
            "TIFF with colour type {colour:?}; a height map has one channel"
        )));
    }
    let (nx, ny) = (width as usize, height as usize);
    let raw = uncompressed_run(&mut decoder, bytes, nx, ny);
    let decoded = match &raw {
        // An empty result stands for the samples read later.
        Some(r) => match r.sample {
            Sample::F32 => DecodingResult::F32(Vec::new()),
            Sample::F64 => DecodingResult::F64(Vec::new()),
            Sample::U8 => DecodingResult::U8(Vec::new()),
            Sample::U16 => DecodingResult::U16(Vec::new()),
            Sample::U32 => DecodingResult::U32(Vec::new()),
            Sample::U64 => DecodingResult::U64(Vec::new()),
            Sample::I8 => DecodingResult::I8(Vec::new()),
            Sample::I16 => DecodingResult::I16(Vec::new()),
            Sample::I32 => DecodingResult::I32(Vec::new()),
            Sample::I64 => DecodingResult::I64(Vec::new()),
        },
        None => {
            let bits = match colour {
                tiff::ColorType::Gray(b) => u64::from(b).div_ceil(8),
                _ => 8,
            };
            crate::memory::check((nx * ny) as u64 * (bits + 8), || {
                format!("decoding a TIFF page of {nx} x {ny} points")
            })?;
            decoder.read_image().map_err(tiff_err)?
        }
    };
    let (values, integer, kind) = match decoded {
        DecodingResult::U8(v) => (v.into_iter().map(f64::from).collect::<Vec<_>>(), true, "8-bit unsigned"),
        DecodingResult::U16(v) => (v.into_iter().map(f64::from).collect(), true, "16-bit unsigned"),
        DecodingResult::U32(v) => (v.into_iter().map(f64::from).collect(), true, "32-bit unsigned"),
        DecodingResult::U64(v) => (v.into_iter().map(|x| x as f64).collect(), true, "64-bit unsigned"),
        DecodingResult::I8(v) => (v.into_iter().map(f64::from).collect(), true, "8-bit signed"),
        DecodingResult::I16(v) => (v.into_iter().map(f64::from).collect(), true, "16-bit signed"),
        DecodingResult::I32(v) => (v.into_iter().map(f64::from).collect(), true, "32-bit signed"),
        DecodingResult::I64(v) => (v.into_iter().map(|x| x as f64).collect(), true, "64-bit signed"),
        DecodingResult::F16(v) => (v.into_iter().map(f64::from).collect(), false, "16-bit float"),
        DecodingResult::F32(v) => (v.into_iter().map(f64::from).collect(), false, "32-bit float"),
        DecodingResult::F64(v) => (v, false, "64-bit float"),
    };
    let expected = if raw.is_some() { 0 } else { nx * ny };
    if values.len() != expected {
        return Err(ReadProblem::Tiff(format!(
            "expected {} samples for {nx} x {ny}, decoded {}",
            nx * ny,
            values.len()
        )));
    }
    // Infinite samples are missing points too.
    let values: Vec<f64> = values.into_iter().map(|v| if v.is_finite() { v } else { f64::NAN }).collect();
    let shape = if raw.is_some() { (0, 0) } else { (ny, nx) };
    let mut map = HeightMap {
        values: Array2::from_shape_vec(shape, values).expect("length checked"),
        height_scale: None,
        pixel_size: None,
        integer,
        format: Format::Tiff,
        notes: vec![format!("{kind} samples, page {page}")],
        warnings: Vec::new(),
        quantity: Default::default(),
        channel: "Default".into(),
        unit: None,
        channel_list: String::new(),
    };
    let description = match decoder.find_tag(Tag::ImageDescription) {
        Ok(Some(v)) => v.into_string().ok(),
        _ => None,
    };
    if let Some(text) = description.as_deref() {
        read_description(text, &mut decoder, &mut map)?;
    }
    if map.pixel_size.is_none() {
        let scale = match decoder.find_tag(Tag::Unknown(GEO_PIXEL_SCALE_TAG)) {
            Ok(Some(v)) => v.into_f64_vec().ok(),
            _ => None,
        };
        let usable = |v: f64| v.is_finite() && v > 0.0;
        if let Some(s) = scale.filter(|s| s.len() >= 2 && usable(s[0]) && usable(s[1])) {
            map.pixel_size = Some((s[0], s[1]));
            map.notes.push("pixel size from GeoTIFF ModelPixelScaleTag (metres)".into());
            if s.len() >= 3 && usable(s[2]) {
                map.height_scale = Some(s[2]);
            }
        }
    }
    Ok((map, raw))
}

/// Reads asperity's and ImageJ's keys from an ImageDescription.
fn read_description(text: &str, decoder: &mut Decoder<Cursor<&[u8]>>, map: &mut HeightMap) -> Result<(), ReadProblem> {
    let value =
        |key: &str| text.lines().find_map(|l| l.strip_prefix(key).and_then(|r| r.strip_prefix('='))).map(str::trim);
    let number = |key: &str| -> Result<Option<f64>, ReadProblem> {
        match value(key) {
            None => Ok(None),
            Some(v) => v
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && *x > 0.0)
                .map(Some)
                .ok_or_else(|| ReadProblem::Tiff(format!("ImageDescription: {key}={v} is not a positive number"))),
        }
    };
    if let (Some(dx), Some(dy)) = (number("asperity_dx")?, number("asperity_dy")?) {
        map.pixel_size = Some((dx, dy));
        map.notes.push("pixel size from the asperity ImageDescription".into());
        if value("asperity_map") == Some("gap") {
            map.quantity = Quantity::Gap;
            map.height_scale = Some(1.0);
            map.notes.push("values are the gaps of a contact solution (m)".into());
        } else if value("asperity_map") == Some("displacement") {
            map.quantity = Quantity::Displacement;
            map.height_scale = Some(1.0);
            map.notes.push("values are the elastic deflection of a contact solution (m)".into());
        } else if value("asperity_value_unit") == Some("Pa") {
            map.quantity = Quantity::Pressure;
            map.height_scale = Some(1.0);
            map.notes.push("values are pressures (Pa)".into());
        } else if let Some(unit) = value("asperity_height_unit") {
            let f = length_unit_factor(unit)
                .ok_or_else(|| ReadProblem::Tiff(format!("ImageDescription: unknown height unit '{unit}'")))?;
            map.height_scale = Some(f);
        }
        if value("asperity_converged") == Some("false") {
            map.warnings.push(format!(
                "the file holds a solution that did not converge (error {}, residual {})",
                value("asperity_error").unwrap_or("?"),
                value("asperity_residual").unwrap_or("?")
            ));
        }
        return Ok(());
    }
    if text.starts_with("ImageJ=") {
        let Some(unit) = value("unit") else { return Ok(()) };
        let Some(factor) = length_unit_factor(unit) else {
            map.notes.push(format!("ImageJ unit '{unit}' is not a length; pixel size not taken"));
            return Ok(());
        };
        let mut resolution = |tag| -> Option<f64> {
            match decoder.find_tag(tag) {
                Ok(Some(tiff::decoder::ifd::Value::Rational(n, d))) if n > 0 && d > 0 => Some(n as f64 / d as f64),
                _ => None,
            }
        };
        if let (Some(rx), Some(ry)) = (resolution(Tag::XResolution), resolution(Tag::YResolution)) {
            map.pixel_size = Some((factor / rx, factor / ry));
            map.notes.push(format!("pixel size from ImageJ resolution in {unit}"));
        }
    }
    Ok(())
}

/// The Park Systems layout, if this page is one.
fn read_park(decoder: &mut Decoder<Cursor<&[u8]>>) -> Result<Option<HeightMap>, ReadProblem> {
    let magic = match decoder.find_tag(Tag::Unknown(PARK_MAGIC_TAG)) {
        Ok(Some(v)) => v.into_u32().ok(),
        _ => None,
    };
    if magic != Some(PARK_MAGIC) {
        return Ok(None);
    }
    let bytes_of = |decoder: &mut Decoder<Cursor<&[u8]>>, tag: u16| -> Result<Vec<u8>, ReadProblem> {
        decoder
            .find_tag(Tag::Unknown(tag))
            .map_err(|e| ReadProblem::Tiff(format!("Park Systems tag {tag}: {e}")))?
            .ok_or_else(|| ReadProblem::Tiff(format!("Park Systems TIFF without tag {tag}")))?
            .into_u8_vec()
            .map_err(|e| ReadProblem::Tiff(format!("Park Systems tag {tag}: {e}")))
    };
    let header = ParkHeader::parse(&bytes_of(decoder, PARK_HEADER_TAG)?)?;
    let data = bytes_of(decoder, PARK_DATA_TAG)?;
    let (nx, ny) = (header.width, header.height);
    let size = match header.data_type {
        0 => 2,
        1 | 2 => 4,
        t => {
            return Err(ReadProblem::Unsupported(format!("Park Systems TIFF with data type {t}")));
        }
    };
    if data.len() < nx * ny * size {
        return Err(ReadProblem::Tiff(format!(
            "Park Systems data tag holds {} bytes, {nx} x {ny} samples need {}",
            data.len(),
            nx * ny * size
        )));
    }
    let values: Vec<f64> = data
        .chunks_exact(size)
        .take(nx * ny)
        .map(|c| match header.data_type {
            0 => f64::from(i16::from_le_bytes([c[0], c[1]])),
            1 => f64::from(i32::from_le_bytes([c[0], c[1], c[2], c[3]])),
            _ => f64::from(f32::from_le_bytes([c[0], c[1], c[2], c[3]])),
        })
        .map(|v| if v.is_finite() { v * header.data_gain } else { f64::NAN })
        .collect();
    let unit = length_unit_factor(&header.z_unit).ok_or_else(|| {
        ReadProblem::Unsupported(format!("Park Systems TIFF with z unit '{}' (not a length)", header.z_unit))
    })?;
    Ok(Some(HeightMap {
        values: Array2::from_shape_vec((ny, nx), values).expect("length checked"),
        height_scale: Some(unit),
        pixel_size: Some((header.x_size_um * 1e-6 / nx as f64, header.y_size_um * 1e-6 / ny as f64)),
        integer: false,
        format: Format::ParkTiff,
        notes: vec![format!(
            "Park Systems channel '{}', heights from tag 50434 x data gain {} in {}",
            header.source, header.data_gain, header.z_unit
        )],
        warnings: Vec::new(),
        quantity: Default::default(),
        channel: header.source.clone(),
        unit: Some(header.z_unit.clone()),
        channel_list: String::new(),
    }))
}

/// The fields of the PSIA header (tag 50435) that asperity uses.
#[derive(Debug)]
struct ParkHeader {
    source: String,
    width: usize,
    height: usize,
    x_size_um: f64,
    y_size_um: f64,
    data_gain: f64,
    z_unit: String,
    data_type: i32,
}

impl ParkHeader {
    /// Parses the packed little-endian PSIA header.
    fn parse(b: &[u8]) -> Result<Self, ReadProblem> {
        const LEN: usize = 360;
        if b.len() < LEN {
            return Err(ReadProblem::Tiff(format!(
                "Park Systems header has {} bytes, expected at least {LEN}",
                b.len()
            )));
        }
        let i32_at = |o: usize| i32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"));
        let f64_at = |o: usize| f64::from_le_bytes(b[o..o + 8].try_into().expect("8 bytes"));
        let utf16_at = |o: usize, n: usize| {
            let units: Vec<u16> = b[o..o + n].chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect();
            String::from_utf16_lossy(&units).trim_end_matches('\0').trim().to_string()
        };
        // Offsets of the packed structure: image type (i32), source name
        // (32 UTF-16), image mode (8 UTF-16), low-pass strength (f64),
        // auto flatten, AC track (i32), width, height (i32), angle (f64),
        // sine scan (i32), overscan (f64), x, y direction, fast axis (i32),
        // x size, y size, x centre, y centre, scan rate, set point (f64),
        // set point unit (8 UTF-16), tip bias, sample bias, data gain, data
        // scale, data offset (f64), z unit (8 UTF-16), six i32, z gain and
        // range (f64), three 8-character modes, data type (i32).
        let width = i32_at(100);
        let height = i32_at(104);
        let header = ParkHeader {
            source: utf16_at(4, 64),
            width: usize::try_from(width).unwrap_or(0),
            height: usize::try_from(height).unwrap_or(0),
            x_size_um: f64_at(140),
            y_size_um: f64_at(148),
            data_gain: f64_at(220),
            z_unit: utf16_at(244, 16),
            data_type: i32_at(348),
        };
        if header.width < 2 || header.height < 2 || header.width * header.height > 1 << 28 {
            return Err(ReadProblem::Tiff(format!("Park Systems header: image of {width} x {height} points")));
        }
        for (name, v) in [("x scan size", header.x_size_um), ("y scan size", header.y_size_um)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ReadProblem::Tiff(format!("Park Systems header: {name} {v} um")));
            }
        }
        if !(header.data_gain.is_finite() && header.data_gain != 0.0) {
            return Err(ReadProblem::Tiff(format!("Park Systems header: data gain {}", header.data_gain)));
        }
        Ok(header)
    }
}

/// Writes heights `values` (m) as a single-page 32-bit float grey TIFF (rows
/// = y); see [`write_float_tiff_with_unit`].
pub fn write_float_tiff<W: std::io::Write + std::io::Seek>(
    out: W,
    values: &Array2<f64>,
    pixel_size: Option<(f64, f64)>,
) -> Result<(), tiff::TiffError> {
    write_float_tiff_with_unit(out, values, pixel_size, Quantity::Length)
}

/// Writes `values` (SI: m for lengths, Pa for pressures) as a single-page
/// 32-bit float grey TIFF (rows = y). With `pixel_size = Some((dx, dy))`
/// (m) the ImageDescription carries the exact pixel size and the unit of
/// the values (`asperity_dx=`, `asperity_dy=`, `asperity_height_unit=m` or
/// `asperity_value_unit=Pa`) and, for ImageJ and other readers, `unit=um`
/// with `XResolution`, `YResolution` in pixels per um. NaN values are kept
/// (undefined points).
pub fn write_float_tiff_with_unit<W: std::io::Write + std::io::Seek>(
    out: W,
    values: &Array2<f64>,
    pixel_size: Option<(f64, f64)>,
    quantity: Quantity,
) -> Result<(), tiff::TiffError> {
    write_float_tiff_annotated(out, values, pixel_size, quantity, &[])
}

/// [`write_float_tiff_with_unit`] with more `key=value` lines in the
/// ImageDescription (only when `pixel_size` is given), e.g.
/// `asperity_converged=false`; readers that do not know a key skip it.
pub fn write_float_tiff_annotated<W: std::io::Write + std::io::Seek>(
    out: W,
    values: &Array2<f64>,
    pixel_size: Option<(f64, f64)>,
    quantity: Quantity,
    notes: &[(&str, String)],
) -> Result<(), tiff::TiffError> {
    let (ny, nx) = values.dim();
    let side = |n: usize| u32::try_from(n).map_err(|_| tiff::TiffError::LimitsExceeded);
    let (width, height) = (side(nx)?, side(ny)?);
    let data: Vec<f32> = values.iter().map(|&v| v as f32).collect();
    let mut encoder = TiffEncoder::new(out)?;
    let mut image = encoder.new_image::<colortype::Gray32Float>(width, height)?;
    if let Some((dx, dy)) = pixel_size {
        let unit = match quantity {
            Quantity::Length => "asperity_height_unit=m",
            Quantity::Gap => "asperity_height_unit=m\nasperity_map=gap",
            Quantity::Displacement => "asperity_height_unit=m\nasperity_map=displacement",
            Quantity::Pressure => "asperity_value_unit=Pa",
            // Values that are neither: no unit is claimed for them.
            Quantity::Other => "asperity_value_unit=",
        };
        let mut text = format!("ImageJ=1.54f\nunit=um\nasperity_dx={dx:e}\nasperity_dy={dy:e}\n{unit}\n");
        for (key, value) in notes {
            text.push_str(&format!("{key}={value}\n"));
        }
        image.encoder().write_tag(Tag::ImageDescription, text.as_str())?;
        image.resolution_unit(ResolutionUnit::None);
        image.x_resolution(per_micron(dx));
        image.y_resolution(per_micron(dy));
    }
    image.write_data(&data)
}

/// `1 / d` in pixels per um as a rational with a power-of-ten denominator.
fn per_micron(d: f64) -> Rational {
    let per_um = 1e-6 / d;
    let mut denom = 1u32;
    while denom < 1_000_000_000 && per_um * (denom as f64) * 10.0 < u32::MAX as f64 {
        denom *= 10;
    }
    Rational { n: (per_um * denom as f64).round().max(1.0) as u32, d: denom }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The page decoded, as a command reads it.
    fn read_map(bytes: &[u8], page: usize) -> Result<HeightMap, ReadProblem> {
        read_tiff(bytes, page)?.into_map(None, crate::io::SampleSource::Bytes(bytes))
    }
    use tiff::encoder::{Compression, DeflateLevel};
    use tiff::tags::Predictor;

    fn float_tiff(values: &Array2<f64>, pixel: Option<(f64, f64)>) -> Vec<u8> {
        let mut buf = Cursor::new(Vec::new());
        write_float_tiff(&mut buf, values, pixel).unwrap();
        buf.into_inner()
    }

    #[test]
    fn float_tiff_round_trips_with_its_pixel_size() {
        let values = Array2::from_shape_fn((3, 5), |(i, j)| (i as f64 - 2.0 * j as f64) * 0.25e-6);
        let map = read_map(&float_tiff(&values, Some((3.90625e-7, 4.1e-7))), 0).unwrap();
        assert_eq!(map.values.dim(), (3, 5));
        for (a, b) in map.values.iter().zip(values.iter()) {
            assert_eq!(*a, *b as f32 as f64);
        }
        assert_eq!(map.pixel_size, Some((3.90625e-7, 4.1e-7)));
        assert_eq!(map.height_scale, Some(1.0));
        assert!(!map.integer);
    }

    #[test]
    fn a_map_of_a_solution_that_did_not_converge_warns_when_read() {
        let values = Array2::from_elem((2, 2), 1e6);
        let mut buf = Cursor::new(Vec::new());
        let notes = [("asperity_converged", "false".to_string()), ("asperity_error", "3e-2".into())];
        write_float_tiff_annotated(&mut buf, &values, Some((1e-6, 1e-6)), Quantity::Pressure, &notes).unwrap();
        let map = read_map(&buf.into_inner(), 0).unwrap();
        assert_eq!(map.warnings.len(), 1, "{:?}", map.warnings);
        assert!(map.warnings[0].contains("did not converge (error 3e-2, residual ?)"), "{:?}", map.warnings);
        let mut buf = Cursor::new(Vec::new());
        let notes = [("asperity_converged", "true".to_string())];
        write_float_tiff_annotated(&mut buf, &values, Some((1e-6, 1e-6)), Quantity::Pressure, &notes).unwrap();
        assert!(read_map(&buf.into_inner(), 0).unwrap().warnings.is_empty());
    }

    #[test]
    fn pressure_map_round_trips_as_pressure() {
        let values = Array2::from_shape_fn((4, 3), |(i, j)| (i * 3 + j) as f64 * 1.25e8);
        let mut buf = Cursor::new(Vec::new());
        write_float_tiff_with_unit(&mut buf, &values, Some((1e-6, 1e-6)), Quantity::Pressure).unwrap();
        let map = read_map(buf.get_ref(), 0).unwrap();
        assert_eq!(map.quantity, Quantity::Pressure);
        assert_eq!(map.height_scale, Some(1.0));
        assert!(map.values.iter().zip(values.iter()).all(|(a, b)| *a == *b as f32 as f64));
    }

    #[test]
    fn plain_float_tiff_states_no_scale() {
        let map = read_map(&float_tiff(&Array2::zeros((4, 4)), None), 0).unwrap();
        assert_eq!((map.pixel_size, map.height_scale), (None, None));
    }

    /// Every integer type, in strips and in tiles, compressed three ways.
    #[test]
    fn integer_tiffs_of_every_type_and_layout_decode_exactly() {
        let (nx, ny) = (37u32, 29u32);
        let n = (nx * ny) as usize;
        let ramp = |k: usize| (k * 7919) % 251;
        macro_rules! check {
            ($ct:ty, $t:ty, $offset:expr) => {{
                let data: Vec<$t> = (0..n).map(|k| (ramp(k) as i64 + $offset) as $t).collect();
                let layouts = [
                    Compression::Uncompressed,
                    Compression::Lzw,
                    Compression::Deflate(DeflateLevel::Balanced),
                    Compression::Packbits,
                ];
                for (k, compression) in layouts.into_iter().enumerate() {
                    let mut buf = Cursor::new(Vec::new());
                    let mut enc = TiffEncoder::new(&mut buf).unwrap().with_compression(compression);
                    if k == 1 {
                        enc = enc.with_predictor(Predictor::Horizontal);
                    }
                    enc.write_image::<$ct>(nx, ny, &data).unwrap();
                    let map = read_map(buf.get_ref(), 0).unwrap();
                    assert!(map.integer);
                    assert_eq!(map.values.dim(), (ny as usize, nx as usize));
                    for (a, b) in map.values.iter().zip(data.iter()) {
                        assert_eq!(*a, *b as f64);
                    }
                }
            }};
        }
        check!(colortype::Gray8, u8, 0);
        check!(colortype::Gray16, u16, 1000);
        check!(colortype::Gray32, u32, 100_000);
        check!(colortype::GrayI8, i8, -120);
        check!(colortype::GrayI16, i16, -30000);
        check!(colortype::GrayI32, i32, -2_000_000);
    }

    #[test]
    fn float_tiffs_of_32_and_64_bits_decode_exactly() {
        let data32: Vec<f32> = (0..30).map(|k| k as f32 * 0.37e-6 - 4e-6).collect();
        let data64: Vec<f64> = (0..30).map(|k| k as f64 * 0.37e-6 - 4e-6).collect();
        let mut buf = Cursor::new(Vec::new());
        TiffEncoder::new(&mut buf).unwrap().write_image::<colortype::Gray32Float>(6, 5, &data32).unwrap();
        let map = read_map(buf.get_ref(), 0).unwrap();
        assert!(map.values.iter().zip(&data32).all(|(a, b)| *a == f64::from(*b)) && !map.integer);
        let mut buf = Cursor::new(Vec::new());
        TiffEncoder::new(&mut buf).unwrap().write_image::<colortype::Gray64Float>(6, 5, &data64).unwrap();
        assert!(read_map(buf.get_ref(), 0).unwrap().values.iter().zip(&data64).all(|(a, b)| a == b));
    }

    #[test]
    fn bigtiff_decodes() {
        let data: Vec<f32> = (0..12).map(|k| k as f32).collect();
        let mut buf = Cursor::new(Vec::new());
        TiffEncoder::new_big(&mut buf).unwrap().write_image::<colortype::Gray32Float>(4, 3, &data).unwrap();
        assert_eq!(&buf.get_ref()[..4], b"II+\0");
        let map = read_map(buf.get_ref(), 0).unwrap();
        assert_eq!(map.values[[2, 3]], 11.0);
    }

    /// A little-endian, uncompressed, tiled 16-bit TIFF built by hand (the
    /// encoder writes strips only).
    fn tiled_u16(nx: u32, ny: u32, tile: u32, value: impl Fn(u32, u32) -> u16) -> Vec<u8> {
        let (tx, ty) = (nx.div_ceil(tile), ny.div_ceil(tile));
        let tiles = (tx * ty) as usize;
        let tile_bytes = (tile * tile * 2) as usize;
        let entries: u16 = 11;
        let ifd = 8u32;
        let ifd_len = 2 + 12 * entries as u32 + 4;
        let offsets_at = ifd + ifd_len;
        let counts_at = offsets_at + 4 * tiles as u32;
        let data_at = counts_at + 4 * tiles as u32;
        let mut b = Vec::new();
        b.extend_from_slice(b"II*\0");
        b.extend_from_slice(&ifd.to_le_bytes());
        b.extend_from_slice(&entries.to_le_bytes());
        let mut entry = |tag: u16, typ: u16, count: u32, v: u32| {
            b.extend_from_slice(&tag.to_le_bytes());
            b.extend_from_slice(&typ.to_le_bytes());
            b.extend_from_slice(&count.to_le_bytes());
            b.extend_from_slice(&v.to_le_bytes());
        };
        entry(256, 4, 1, nx);
        entry(257, 4, 1, ny);
        entry(258, 3, 1, 16);
        entry(259, 3, 1, 1);
        entry(262, 3, 1, 1);
        entry(277, 3, 1, 1);
        entry(322, 4, 1, tile);
        entry(323, 4, 1, tile);
        entry(324, 4, tiles as u32, offsets_at);
        entry(325, 4, tiles as u32, counts_at);
        entry(339, 3, 1, 1);
        b.extend_from_slice(&0u32.to_le_bytes());
        for k in 0..tiles {
            b.extend_from_slice(&(data_at + (k * tile_bytes) as u32).to_le_bytes());
        }
        for _ in 0..tiles {
            b.extend_from_slice(&(tile_bytes as u32).to_le_bytes());
        }
        for t in 0..tiles as u32 {
            let (ox, oy) = ((t % tx) * tile, (t / tx) * tile);
            for r in 0..tile {
                for c in 0..tile {
                    let (x, y) = (ox + c, oy + r);
                    let v = if x < nx && y < ny { value(x, y) } else { 0 };
                    b.extend_from_slice(&v.to_le_bytes());
                }
            }
        }
        b
    }

    #[test]
    fn tiled_tiff_decodes_in_place() {
        let f = |x: u32, y: u32| (x * 100 + y) as u16;
        let map = read_map(&tiled_u16(40, 35, 16, f), 0).unwrap();
        assert_eq!(map.values.dim(), (35, 40));
        for ((i, j), v) in map.values.indexed_iter() {
            assert_eq!(*v, f64::from(f(j as u32, i as u32)));
        }
    }

    #[test]
    fn second_page_is_read_with_page_1() {
        let mut buf = Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        enc.write_image::<colortype::Gray32Float>(2, 2, &[1.0, 1.0, 1.0, 1.0]).unwrap();
        enc.write_image::<colortype::Gray32Float>(3, 2, &[2.0; 6]).unwrap();
        let first = read_map(buf.get_ref(), 0).unwrap();
        let second = read_map(buf.get_ref(), 1).unwrap();
        assert_eq!(first.values.dim(), (2, 2));
        assert_eq!(second.values.dim(), (2, 3));
        assert!(read_map(buf.get_ref(), 2).is_err());
    }

    #[test]
    fn rgb_tiff_is_refused() {
        let mut buf = Cursor::new(Vec::new());
        TiffEncoder::new(&mut buf).unwrap().write_image::<colortype::RGB8>(2, 2, &[0u8; 12]).unwrap();
        let e = read_map(buf.get_ref(), 0).unwrap_err().to_string();
        assert!(e.contains("one channel"), "{e}");
    }

    /// A big-endian TIFF of `nx x ny` int16 in `strips` strips, written by hand.
    fn big_endian_i16(nx: u16, ny: u16, strips: u16, values: &[i16]) -> Vec<u8> {
        let rows = ny / strips;
        let mut out = b"MM\0*".to_vec();
        out.extend_from_slice(&8u32.to_be_bytes());
        let entries: u16 = 9;
        let ifd_len = 2 + entries as usize * 12 + 4;
        let arrays = 8 + ifd_len;
        let data = arrays + 8 * strips as usize;
        let mut ifd = entries.to_be_bytes().to_vec();
        let mut entry = |tag: u16, kind: u16, count: u32, value: u32| {
            ifd.extend_from_slice(&tag.to_be_bytes());
            ifd.extend_from_slice(&kind.to_be_bytes());
            ifd.extend_from_slice(&count.to_be_bytes());
            // A SHORT value sits in the first two bytes of the field.
            if kind == 3 && count == 1 {
                ifd.extend_from_slice(&(value as u16).to_be_bytes());
                ifd.extend_from_slice(&[0, 0]);
            } else {
                ifd.extend_from_slice(&value.to_be_bytes());
            }
        };
        entry(256, 3, 1, nx as u32);
        entry(257, 3, 1, ny as u32);
        entry(258, 3, 1, 16);
        entry(259, 3, 1, 1);
        entry(262, 3, 1, 1);
        entry(273, 4, strips as u32, arrays as u32);
        entry(278, 3, 1, rows as u32);
        entry(279, 4, strips as u32, arrays as u32 + 4 * strips as u32);
        entry(339, 3, 1, 2);
        ifd.extend_from_slice(&0u32.to_be_bytes());
        out.extend_from_slice(&ifd);
        let strip_bytes = nx as u32 * rows as u32 * 2;
        for k in 0..strips as u32 {
            out.extend_from_slice(&(data as u32 + k * strip_bytes).to_be_bytes());
        }
        for _ in 0..strips {
            out.extend_from_slice(&strip_bytes.to_be_bytes());
        }
        for v in values {
            out.extend_from_slice(&v.to_be_bytes());
        }
        out
    }

    #[test]
    fn uncompressed_big_endian_strips_are_read_from_the_file_as_they_lie() {
        let values: Vec<i16> = (0..12).map(|k| k * 100 - 600).collect();
        let bytes = big_endian_i16(4, 3, 3, &values);
        let scan = read_tiff(&bytes, 0).unwrap();
        assert!(matches!(scan.channels[0].data, ChannelData::Raw(_)), "read in place");
        let map = read_map(&bytes, 0).unwrap();
        assert_eq!(map.values.dim(), (3, 4));
        assert!(map.integer);
        for (k, v) in map.values.iter().enumerate() {
            assert_eq!(*v, f64::from(values[k]));
        }
        // Every cut of the file is an error, never a panic or a short map.
        for cut in 0..bytes.len() {
            assert!(read_map(&bytes[..cut], 0).is_err(), "cut at {cut}");
        }
    }

    #[test]
    fn strip_byte_counts_that_add_up_past_u64_are_no_panic() {
        // Two strips of 8 bytes; the StripByteCounts entry (the 8th) made
        // two LONG8 values, 8 and the largest u64, at the end of the file.
        let mut bytes = big_endian_i16(4, 2, 2, &[1, 2, 3, 4, 5, 6, 7, 8]);
        let entry = 8 + 2 + 7 * 12;
        assert_eq!(&bytes[entry..entry + 2], &279u16.to_be_bytes());
        let at = bytes.len() as u32;
        bytes[entry + 2..entry + 4].copy_from_slice(&16u16.to_be_bytes());
        bytes[entry + 8..entry + 12].copy_from_slice(&at.to_be_bytes());
        bytes.extend_from_slice(&8u64.to_be_bytes());
        bytes.extend_from_slice(&u64::MAX.to_be_bytes());
        assert!(read_map(&bytes, 0).is_err());
    }

    #[test]
    fn truncated_tiff_is_an_error_not_a_panic() {
        let bytes = float_tiff(&Array2::zeros((8, 8)), Some((1e-6, 1e-6)));
        for cut in [4, 8, 20, bytes.len() / 2, bytes.len() - 3] {
            assert!(read_map(&bytes[..cut], 0).is_err(), "cut at {cut}");
        }
    }

    /// A Park Systems TIFF: an 8-bit preview of 4 x 4, float32 heights of
    /// 6 x 5 in tag 50434, the PSIA header in tag 50435.
    fn park_tiff(heights: &[f32], nx: usize, ny: usize, gain: f64, z_unit: &str) -> Vec<u8> {
        let mut header = vec![0u8; 580];
        let put_i32 = |h: &mut Vec<u8>, o: usize, v: i32| h[o..o + 4].copy_from_slice(&v.to_le_bytes());
        let put_f64 = |h: &mut Vec<u8>, o: usize, v: f64| h[o..o + 8].copy_from_slice(&v.to_le_bytes());
        let put_utf16 = |h: &mut Vec<u8>, o: usize, s: &str| {
            for (k, u) in s.encode_utf16().enumerate() {
                h[o + 2 * k..o + 2 * k + 2].copy_from_slice(&u.to_le_bytes());
            }
        };
        put_utf16(&mut header, 4, "Z Height");
        put_i32(&mut header, 100, nx as i32);
        put_i32(&mut header, 104, ny as i32);
        put_f64(&mut header, 140, 3.0);
        put_f64(&mut header, 148, 2.5);
        put_f64(&mut header, 220, gain);
        put_utf16(&mut header, 244, z_unit);
        put_i32(&mut header, 348, 2);
        let data: Vec<u8> = heights.iter().flat_map(|v| v.to_le_bytes()).collect();
        let mut buf = Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let mut image = enc.new_image::<colortype::Gray8>(4, 4).unwrap();
        image.encoder().write_tag(Tag::Unknown(PARK_MAGIC_TAG), PARK_MAGIC).unwrap();
        image.encoder().write_tag(Tag::Unknown(PARK_DATA_TAG), &data[..]).unwrap();
        image.encoder().write_tag(Tag::Unknown(PARK_HEADER_TAG), &header[..]).unwrap();
        image.write_data(&[7u8; 16]).unwrap();
        buf.into_inner()
    }

    #[test]
    fn park_tiff_reads_the_heights_tag_with_gain_unit_and_scan_size() {
        let (nx, ny) = (6, 5);
        let heights: Vec<f32> = (0..30).map(|k| k as f32 * 0.25 - 3.0).collect();
        let map = read_map(&park_tiff(&heights, nx, ny, -2.0, "nm"), 0).unwrap();
        assert_eq!(map.format, Format::ParkTiff);
        assert_eq!(map.values.dim(), (5, 6));
        for (v, h) in map.values.iter().zip(&heights) {
            assert_eq!(*v, -2.0 * f64::from(*h));
        }
        assert_eq!(map.height_scale, Some(1e-9));
        let (dx, dy) = map.pixel_size.unwrap();
        assert!((dx - 3e-6 / 6.0).abs() < 1e-20 && (dy - 2.5e-6 / 5.0).abs() < 1e-20);
        // A header that does not fit its data is refused.
        assert!(read_map(&park_tiff(&heights[..20], nx, ny, 1.0, "nm"), 0).is_err());
        assert!(read_map(&park_tiff(&heights, nx, ny, 1.0, "V"), 0).unwrap_err().to_string().contains("not a length"));
    }

    #[test]
    fn imagej_and_geotiff_pixel_sizes_are_read() {
        let mut buf = Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let mut image = enc.new_image::<colortype::Gray32Float>(3, 2).unwrap();
        image.encoder().write_tag(Tag::ImageDescription, "ImageJ=1.53t\nunit=micron\n").unwrap();
        image.x_resolution(Rational { n: 2, d: 1 });
        image.y_resolution(Rational { n: 4, d: 1 });
        image.write_data(&[0.0f32; 6]).unwrap();
        let map = read_map(buf.get_ref(), 0).unwrap();
        assert_eq!(map.pixel_size, Some((0.5e-6, 0.25e-6)));
        assert_eq!(map.height_scale, None);

        let mut buf = Cursor::new(Vec::new());
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let mut image = enc.new_image::<colortype::Gray16>(3, 2).unwrap();
        image.encoder().write_tag(Tag::Unknown(GEO_PIXEL_SCALE_TAG), &[2e-6f64, 3e-6, 1e-9][..]).unwrap();
        image.write_data(&[1u16; 6]).unwrap();
        let map = read_map(buf.get_ref(), 0).unwrap();
        assert_eq!(map.pixel_size, Some((2e-6, 3e-6)));
        assert_eq!(map.height_scale, Some(1e-9));
        assert!(map.integer);

        // Scales that are not finite are none.
        for (scale, expect) in
            [([f64::INFINITY, 3e-6, 1e-9], (None, None)), ([2e-6, 3e-6, f64::INFINITY], (Some((2e-6, 3e-6)), None))]
        {
            let mut buf = Cursor::new(Vec::new());
            let mut enc = TiffEncoder::new(&mut buf).unwrap();
            let mut image = enc.new_image::<colortype::Gray16>(3, 2).unwrap();
            image.encoder().write_tag(Tag::Unknown(GEO_PIXEL_SCALE_TAG), &scale[..]).unwrap();
            image.write_data(&[1u16; 6]).unwrap();
            let map = read_map(buf.get_ref(), 0).unwrap();
            assert_eq!((map.pixel_size, map.height_scale), expect, "{scale:?}");
        }
    }

    /// A classic TIFF header whose only IFD claims `width x height` 32-bit
    /// float samples in one strip of 8 bytes.
    fn claiming(width: u32, height: u32) -> Vec<u8> {
        let mut b = b"II*\0".to_vec();
        b.extend_from_slice(&8u32.to_le_bytes());
        let entries: [(u16, u16, u32, u32); 9] = [
            (256, 4, 1, width),
            (257, 4, 1, height),
            (258, 3, 1, 32),
            (259, 3, 1, 1),
            (262, 3, 1, 1),
            (273, 4, 1, 8 + 2 + 9 * 12 + 4),
            (277, 3, 1, 1),
            (279, 4, 1, 8),
            (339, 3, 1, 3),
        ];
        b.extend_from_slice(&(entries.len() as u16).to_le_bytes());
        for (tag, typ, count, v) in entries {
            b.extend_from_slice(&tag.to_le_bytes());
            b.extend_from_slice(&typ.to_le_bytes());
            b.extend_from_slice(&count.to_le_bytes());
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&0u32.to_le_bytes());
        b.extend_from_slice(&[0u8; 8]);
        b
    }

    #[test]
    fn absurd_dimensions_are_refused_before_decoding() {
        // 4e9 points: over the point cap.
        let e = read_map(&claiming(65536, 65536), 0).unwrap_err().to_string();
        assert!(e.contains("more than"), "{e}");
        // 1e8 points (400 MB) in a 150-byte file: refused by the size check.
        let t = std::time::Instant::now();
        let e = read_map(&claiming(10000, 10000), 0).unwrap_err().to_string();
        assert!(e.contains("far more than a file"), "{e}");
        assert!(t.elapsed().as_secs_f64() < 1.0);
        // A consistent header is read.
        assert!(read_map(&claiming(2, 1), 0).is_ok());
    }

    #[test]
    fn rational_of_a_pixel_size_is_close() {
        let r = per_micron(0.390625e-6);
        assert!((r.n as f64 / r.d as f64 - 2.56).abs() < 1e-9);
    }
}
