//! Digital Surf SUR (MountainsMap; many profilometers and microscopes write
//! it): one or more objects, each a 512-byte header, a comment, a private
//! zone and its points.
//!
//! Header (little-endian; big-endian where the format field at byte 12 is
//! 257, the Macintosh variant): magic `DIGITAL SURF` (points stored plain) or
//! `DSCOMPRESSED` (points in zlib streams), the number of objects (14), the
//! object type (18: profile, surface, series, image layers...), object and
//! operator names (20, 50), channels per object (80), acquisition type
//! (82), non-measured points flag (86), values per point of spectra (94),
//! bits per point (98: 16 or 32, signed; 8 for image layers, unsigned), the
//! smallest point value (100), points per line and lines (108, 112), total
//! points (116), the x, y and z steps (120-128, float32) in the step units
//! (180, 196, 212), axis names (132-164), inversion (290), date (306-316),
//! comment and private zone sizes (334, 336) and the z offset (474).
//!
//! Heights are `point * z step + z offset` in the z step unit, negated for
//! inverted objects (and mirrored as the inversion type says); where the
//! non-measured flag is set, points equal to the smallest value minus 2 are
//! undefined. Rows are stored top first, x fastest. Compressed points are a
//! count of streams, their raw and zipped lengths, then the streams.

use std::io::Read;

use ndarray::Array2;

use super::binary::{Cursor, Endian, Invalid, MAX_POINTS, Sample, decode_samples, grid_size};
use super::{Channel, ChannelData, Format, Quantity, ReadProblem, Scan};
use crate::units::length_unit_factor;

const HEADER: usize = 512;
const MAGIC_PLAIN: &[u8] = b"DIGITAL SURF";
const MAGIC_COMPRESSED: &[u8] = b"DSCOMPRESSED";
/// The format field of files written on a Macintosh (big-endian).
const MACINTOSH: u16 = 257;
/// More zlib streams than this in one object are taken as a damaged header.
const MAX_STREAMS: u32 = 1 << 16;

/// True for a Digital Surf SUR file, plain or compressed.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC_PLAIN) || bytes.starts_with(MAGIC_COMPRESSED)
}

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Sur, message: message.into() }
}

/// The object types of the format, by the number in the header.
fn type_name(kind: u16) -> &'static str {
    match kind {
        1 => "profile",
        2 => "surface",
        3 => "binary image",
        4 => "series of profiles",
        5 => "series of surfaces",
        6 => "meridian disc",
        7 => "multilayer profile",
        8 => "multilayer surface",
        9 => "parallel disc",
        10 => "intensity image",
        11 => "intensity surface",
        12 => "RGB image",
        13 => "RGB surface",
        14 => "force curve",
        15 => "series of force curves",
        16 => "RGB intensity surface",
        17 => "contour profile",
        18 => "series of RGB images",
        20 => "spectrum",
        21 => "hyperspectral cube",
        _ => "unknown",
    }
}

fn acquisition_name(kind: u16) -> Option<&'static str> {
    Some(match kind {
        1 => "contact stylus",
        2 => "scanning optical gauge",
        3 => "thermocouple",
        5 => "contact stylus with skid",
        6 => "AFM",
        7 => "STM",
        8 => "video",
        9 => "interferometer",
        10 => "structured light projection",
        _ => return None,
    })
}

/// One object's header, as read.
struct Object {
    /// Byte where the object starts.
    start: usize,
    compressed: bool,
    endian: Endian,
    n_objects: u16,
    kind: u16,
    object_name: String,
    operator: String,
    channels_per_object: u16,
    acquisition: u16,
    non_measured: bool,
    w_size: i32,
    bits: u16,
    zmin: i32,
    nx: usize,
    ny: usize,
    dx: f32,
    dy: f32,
    dz: f32,
    z_name: String,
    dx_unit: String,
    dy_unit: String,
    dz_unit: String,
    ratios: [f32; 3],
    inversion: u16,
    /// Seconds, minutes, hours, day, month, year.
    date: [u16; 6],
    duration: f32,
    compressed_size: u32,
    comment: String,
    z_offset: f32,
    /// Byte where the points (or the stream directory) start.
    data: usize,
}

/// Units as old files spell them: the micro sign of an MS-DOS code page.
fn fix_unit(unit: String) -> String {
    match unit.as_str() {
        "\u{e6}m" => "\u{b5}m".into(),
        _ => unit,
    }
}

/// The header of the object at `start` (object `index` from 0).
fn header(bytes: &[u8], start: usize, index: usize) -> Result<Object, ReadProblem> {
    let at = |field: &str, offset: usize| format!("object {index}, {field} (byte {})", start + offset);
    let mut c = Cursor::new(bytes, Format::Sur);
    c.seek(start)?;
    if c.remaining() < HEADER {
        return Err(bad(format!(
            "object {index} at byte {start}: its {HEADER}-byte header is cut off after {} bytes: truncated?",
            c.remaining()
        )));
    }
    let magic = c.take(12)?;
    let compressed = match magic {
        MAGIC_PLAIN => false,
        MAGIC_COMPRESSED => true,
        _ => {
            return Err(bad(format!(
                "{}: '{}' is neither 'DIGITAL SURF' nor 'DSCOMPRESSED'",
                at("magic", 0),
                String::from_utf8_lossy(magic)
            )));
        }
    };
    let format = c.u16(Endian::Little)?;
    let e = if format == MACINTOSH { Endian::Big } else { Endian::Little };
    let n_objects = c.u16(e)?;
    let _version = c.u16(e)?;
    let kind = c.u16(e)?;
    let object_name = c.text(30)?.trim().to_string();
    let operator = c.text(30)?.trim().to_string();
    let channels_per_object = c.u16(e)?;
    let acquisition = c.u16(e)?;
    let _range = c.u16(e)?;
    let non_measured = c.u16(e)? == 1;
    let _absolute = c.u16(e)?;
    let _gauge = c.f32(e)?;
    let w_size = c.i32(e)?;
    let bits = c.u16(e)?;
    let zmin = c.i32(e)?;
    let _zmax = c.i32(e)?;
    let nx = c.i32(e)?;
    let ny = c.i32(e)?;
    let total = c.i32(e)?;
    let (nx, ny) =
        grid_size(Format::Sur, i64::from(nx), i64::from(ny), MAX_POINTS, &at("points per line and lines", 108))?;
    if i64::from(total) != (nx * ny) as i64 {
        return Err(bad(format!(
            "{}: {total} points, but {nx} points x {ny} lines make {}",
            at("total points", 116),
            nx * ny
        )));
    }
    let dx = c.f32(e)?;
    let dy = c.f32(e)?;
    let dz = c.f32(e)?;
    let _x_name = c.text(16)?;
    let _y_name = c.text(16)?;
    let z_name = c.text(16)?.trim().to_string();
    let dx_unit = fix_unit(c.text(16)?.trim().to_string());
    let dy_unit = fix_unit(c.text(16)?.trim().to_string());
    let dz_unit = fix_unit(c.text(16)?.trim().to_string());
    c.skip(3 * 16)?; // the axis length units
    let ratios = [c.f32(e)?, c.f32(e)?, c.f32(e)?];
    let _imprint = c.u16(e)?;
    let inversion = c.u16(e)?;
    let _levelling = c.u16(e)?;
    c.skip(12)?;
    let mut date = [0u16; 6];
    for d in date.iter_mut() {
        *d = c.u16(e)?;
    }
    let _weekday = c.u16(e)?;
    let duration = c.f32(e)?;
    let compressed_size = c.u32(e)?;
    c.skip(6)?;
    let comment_size = usize::from(c.u16(e)?);
    let private_size = usize::from(c.u16(e)?);
    c.skip(128)?; // client zone
    let _x_offset = c.f32(e)?;
    let _y_offset = c.f32(e)?;
    let z_offset = c.f32(e)?;
    debug_assert_eq!(c.pos(), start + 474 + 4);
    c.seek(start + HEADER)?;
    let comment = c.take(comment_size).map_err(|_| {
        bad(format!(
            "{}: a comment of {comment_size} bytes runs past the end of the file: truncated?",
            at("comment size", 334)
        ))
    })?;
    let comment = super::binary::latin1_or_utf8(comment.split(|&b| b == 0).next().unwrap_or(&[])).trim().to_string();
    c.skip(private_size).map_err(|_| {
        bad(format!(
            "{}: a private zone of {private_size} bytes runs past the end of the file: truncated?",
            at("private zone size", 336)
        ))
    })?;
    Ok(Object {
        start,
        compressed,
        endian: e,
        n_objects,
        kind,
        object_name,
        operator,
        channels_per_object,
        acquisition,
        non_measured,
        w_size,
        bits,
        zmin,
        nx,
        ny,
        dx,
        dy,
        dz,
        z_name,
        dx_unit,
        dy_unit,
        dz_unit,
        ratios,
        inversion,
        date,
        duration,
        compressed_size,
        comment,
        z_offset,
        data: c.pos(),
    })
}

/// Decompresses the zlib streams of a compressed object, which must give
/// `need` bytes; returns them and the byte after the streams.
fn inflate_streams(bytes: &[u8], o: &Object, index: usize, need: usize) -> Result<(Vec<u8>, usize), ReadProblem> {
    let mut c = Cursor::new(bytes, Format::Sur);
    c.seek(o.data)?;
    let count = c.u32(o.endian)?;
    if count == 0 || count > MAX_STREAMS {
        return Err(bad(format!(
            "object {index}: {count} compressed streams announced at byte {} (a damaged header?)",
            o.data
        )));
    }
    let mut lengths = Vec::new();
    let mut raw_total = 0usize;
    for _ in 0..count {
        let raw = c.u32(o.endian)? as usize;
        let zipped = c.u32(o.endian)? as usize;
        raw_total = raw_total.checked_add(raw).filter(|&t| t <= need).ok_or_else(|| {
            bad(format!(
                "object {index}: the compressed streams announce more than the {need} bytes of {} x {} points",
                o.nx, o.ny
            ))
        })?;
        lengths.push((raw, zipped));
    }
    if raw_total != need {
        return Err(bad(format!(
            "object {index}: the compressed streams hold {raw_total} bytes, {} x {} points of {} bits need {need}",
            o.nx, o.ny, o.bits
        )));
    }
    let mut out = Vec::new();
    for (k, &(raw, zipped)) in lengths.iter().enumerate() {
        let at = c.pos();
        let stream = c.take(zipped).map_err(|_| {
            bad(format!(
                "object {index}: compressed stream {k} of {zipped} bytes at byte {at} runs past the end of the file: truncated?"
            ))
        })?;
        let before = out.len();
        flate2::read::ZlibDecoder::new(stream)
            .take(raw as u64 + 1)
            .read_to_end(&mut out)
            .map_err(|e| bad(format!("object {index}: compressed stream {k} at byte {at} is damaged: {e}")))?;
        if out.len() - before != raw {
            return Err(bad(format!(
                "object {index}: compressed stream {k} at byte {at} gives {} bytes, its directory says {raw}",
                out.len() - before
            )));
        }
    }
    Ok((out, c.pos()))
}

/// What the values of an object are, from its type, z unit and z axis name.
fn quantity(o: &Object) -> (Quantity, Option<f64>, Option<String>) {
    let unit = o.dz_unit.as_str();
    let image = matches!(o.kind, 3 | 10 | 12 | 18);
    if unit.is_empty() {
        return (if image { Quantity::Other } else { Quantity::Length }, None, None);
    }
    // "A" is an angstrom for heights and an ampere for a current.
    let name = o.z_name.to_lowercase();
    let current = unit == "A" && (name.contains("curr") || name.contains("courant") || name == "i");
    match length_unit_factor(unit) {
        Some(f) if !image && !current => (Quantity::Length, Some(f), Some(unit.to_string())),
        _ => (Quantity::Other, None, Some(unit.to_string())),
    }
}

/// Reads a SUR file: every object a channel.
pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    let first = header(bytes, 0, 0)?;
    let announced = usize::from(first.n_objects.max(1));
    // Objects of several channels (RGB images, intensity layers) store one
    // object per channel.
    let most = announced.saturating_mul(usize::from(first.channels_per_object.max(1)));
    let single = most == 1;
    let mut scan = Scan::new(Format::Sur);
    metadata(&first, &mut scan.metadata);
    let mut pos = 0;
    let mut index = 0;
    while index < most {
        if index > 0 && !bytes.get(pos..).is_some_and(sniff) {
            break;
        }
        let o = header(bytes, pos, index)?;
        pos = read_object(bytes, &o, index, single, &mut scan)?;
        index += 1;
    }
    if index < announced {
        return Err(bad(format!(
            "the first header announces {announced} objects, the file ends after {index} (at byte {pos}): truncated?"
        )));
    }
    if pos < bytes.len() {
        scan.notes.push(format!("{} bytes after the last object are not read", bytes.len() - pos));
    }
    if scan.channels.is_empty() {
        return Err(ReadProblem::Unsupported(format!(
            "Digital Surf SUR file of {}: no object holds a profile or a map",
            type_name(first.kind)
        )));
    }
    Ok(scan)
}

fn metadata(o: &Object, out: &mut Vec<(String, String)>) {
    let mut put = |k: &str, v: String| {
        if !v.is_empty() {
            out.push((k.to_string(), v));
        }
    };
    put("object type", type_name(o.kind).to_string());
    put("object name", o.object_name.clone());
    put("operator", o.operator.clone());
    if let Some(a) = acquisition_name(o.acquisition) {
        put("acquisition", a.to_string());
    }
    let [s, mi, h, d, mo, y] = o.date;
    if y > 0 && (1..=12).contains(&mo) && (1..=31).contains(&d) {
        put("date", format!("{y:04}-{mo:02}-{d:02} {h:02}:{mi:02}:{s:02}"));
    }
    if o.duration > 0.0 && o.duration.is_finite() {
        put("measurement duration", format!("{} s", o.duration));
    }
    put("comment", o.comment.chars().take(2000).collect());
}

/// Reads the points of object `index` into a channel of `scan`; returns the
/// byte after the object.
fn read_object(bytes: &[u8], o: &Object, index: usize, single: bool, scan: &mut Scan) -> Result<usize, ReadProblem> {
    let (sample, signed) = match o.bits {
        16 => (Sample::I16, true),
        32 => (Sample::I32, true),
        8 => (Sample::U8, false),
        b => {
            return Err(ReadProblem::Unsupported(format!(
                "Digital Surf SUR object {index} with points of {b} bits (byte {}; 8, 16 and 32 are read)",
                o.start + 98
            )));
        }
    };
    // Values per point: only spectral objects have several (older files
    // leave other bytes at this place).
    let spectral = matches!(o.kind, 20 | 21);
    let layers = if spectral { usize::try_from(o.w_size.max(1)).unwrap_or(1) } else { 1 };
    let points = (o.nx * o.ny).checked_mul(layers).filter(|&n| n <= MAX_POINTS).ok_or_else(|| {
        bad(format!("object {index}: {} x {} points of {layers} values each is more than a file holds", o.nx, o.ny))
    })?;
    let need = points * sample.size();
    let what = format!("object {index} ({}, {} x {} points)", type_name(o.kind), o.nx, o.ny);
    // Where the points are and where the object ends.
    let (stored, end) = if o.compressed {
        crate::memory::check((need + points * 8) as u64, || format!("decoding the compressed {what}"))?;
        let (raw, end) = inflate_streams(bytes, o, index, need)?;
        if o.compressed_size != 0 && o.compressed_size as usize != end - o.data {
            scan.warnings.push(format!(
                "object {index}: the header gives {} compressed bytes, the streams take {}",
                o.compressed_size,
                end - o.data
            ));
        }
        (Some(raw), end)
    } else {
        let left = bytes.len() - o.data;
        if left < need {
            return Err(bad(format!(
                "{what}: {need} bytes of points from byte {} need more than the {left} bytes left: truncated?",
                o.data
            )));
        }
        (None, o.data + need)
    };
    let mut data_start = o.data;
    if single && stored.is_none() && end < bytes.len() && !bytes.get(end..).is_some_and(sniff) {
        // Some writers leave bytes between the header zones and the points,
        // which then end the file.
        data_start = bytes.len() - need;
        scan.warnings.push(format!(
            "{} bytes more than the header accounts for: the points are taken from the end of the file (byte {data_start})",
            bytes.len() - end
        ));
    }
    if spectral {
        scan.warnings.push(format!("{what}: a {} of {layers} values per point is not read", type_name(o.kind)));
        return Ok(if data_start == o.data { end } else { bytes.len() });
    }
    let (quantity, value_scale, unit) = quantity(o);
    let mut dz = f64::from(o.dz);
    let (mut value_scale, mut unit) = (value_scale, unit);
    if !(dz.is_finite() && dz != 0.0) {
        scan.warnings.push(format!("{what}: the z step (byte {}) is {dz}: the values are raw counts", o.start + 128));
        dz = 1.0;
        value_scale = None;
        unit = None;
    }
    let inverted = matches!(o.inversion, 1..=3);
    let scale = if inverted { -dz } else { dz };
    let shift = if f64::from(o.z_offset).is_finite() { f64::from(o.z_offset) } else { 0.0 };
    // The non-measured marker, as the stored value it is (the smallest
    // value less 2; for unsigned bytes there is none).
    let marker = (o.non_measured && signed).then(|| f64::from(o.zmin) - 2.0);
    let mirror_x = o.inversion == 2;
    let upside_down = o.inversion == 3;
    let data = match stored {
        None if !mirror_x => {
            let mut c = Cursor::new(bytes, Format::Sur);
            c.seek(data_start)?;
            let mut raw = c.raw_samples(o.nx, o.ny, sample, o.endian, &what)?.scaled(scale, shift);
            if let Some(m) = marker {
                raw = raw.invalid(Invalid::Equal(m));
            }
            if upside_down {
                raw = raw.bottom_up();
            }
            ChannelData::Raw(raw)
        }
        _ => {
            let raw = match &stored {
                Some(raw) => raw.as_slice(),
                None => &bytes[data_start..data_start + need],
            };
            let values: Vec<f64> = decode_samples(raw, sample, o.endian)
                .into_iter()
                .map(|v| if Some(v) == marker || v.is_nan() { f64::NAN } else { v * scale + shift })
                .collect();
            let mut map = Array2::from_shape_vec((o.ny, o.nx), values).expect("nx * ny samples");
            if mirror_x {
                map.invert_axis(ndarray::Axis(1));
            }
            if upside_down {
                map.invert_axis(ndarray::Axis(0));
            }
            ChannelData::Values(map.as_standard_layout().into_owned())
        }
    };
    let pixel_size = pixel_size(o, index, scan);
    if o.ratios.iter().any(|&r| r != 1.0 && r != 0.0) {
        scan.notes.push(format!(
            "object {index}: unit ratios {} {} {} (axis length units to step units) not applied; the steps are in their step units",
            o.ratios[0], o.ratios[1], o.ratios[2]
        ));
    }
    // The z axis names the layer (Z, Intensity, Red...); else the object.
    let name =
        [&o.z_name, &o.object_name].into_iter().find(|n| !n.is_empty()).cloned().unwrap_or_else(|| "Default".into());
    scan.notes.push(format!(
        "object {index}: {what_kind}, {} x {} points of {} bits{}{}{}",
        o.nx,
        o.ny,
        o.bits,
        if o.compressed { ", zlib-compressed" } else { "" },
        if marker.is_some() { ", non-measured points marked" } else { "" },
        match o.inversion {
            1 => ", inverted",
            2 => ", inverted and mirrored left to right",
            3 => ", inverted and mirrored top to bottom",
            _ => "",
        },
        what_kind = type_name(o.kind)
    ));
    scan.channels.push(Channel { name, data, value_scale, pixel_size, integer: true, quantity, unit });
    Ok(if data_start == o.data { end } else { bytes.len() })
}

/// The pixel size in metres, where the steps and their units are lengths.
fn pixel_size(o: &Object, index: usize, scan: &mut Scan) -> Option<(f64, f64)> {
    let mut step = |v: f32, unit: &str, axis: &str, byte: usize| -> Option<f64> {
        let v = f64::from(v).abs();
        let Some(f) = length_unit_factor(unit) else {
            scan.notes.push(format!("object {index}: the {axis} step unit '{unit}' is not a length"));
            return None;
        };
        if !(v.is_finite() && v > 0.0) {
            scan.warnings.push(format!("object {index}: the {axis} step (byte {}) is {v}", o.start + byte));
            return None;
        }
        Some(v * f)
    };
    let dx = step(o.dx, &o.dx_unit, "x", 120)?;
    if o.ny == 1 {
        return Some((dx, dx));
    }
    let dy = step(o.dy, &o.dy_unit, "y", 124)?;
    Some((dx, dy))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{damaged_copies, read_every_channel};
    use std::io::Write;

    /// One SUR object for tests.
    #[derive(Clone)]
    struct Obj {
        compressed: bool,
        big: bool,
        n_objects: u16,
        kind: u16,
        bits: u16,
        nx: i32,
        ny: i32,
        total: Option<i32>,
        dx: f32,
        dy: f32,
        dz: f32,
        units: [&'static str; 3],
        z_name: &'static str,
        zmin: i32,
        non_measured: bool,
        inversion: u16,
        z_offset: f32,
        comment: &'static [u8],
        private: usize,
        points: Vec<i64>,
        streams: usize,
    }

    fn obj(nx: i32, ny: i32, bits: u16, points: Vec<i64>) -> Obj {
        Obj {
            compressed: false,
            big: false,
            n_objects: 1,
            kind: if ny == 1 { 1 } else { 2 },
            bits,
            nx,
            ny,
            total: None,
            dx: 0.5,
            dy: 0.25,
            dz: 2.0,
            units: ["\u{b5}m", "\u{b5}m", "nm"],
            z_name: "Z",
            zmin: -100,
            non_measured: false,
            inversion: 0,
            z_offset: 0.0,
            comment: b"",
            private: 0,
            points,
            streams: 1,
        }
    }

    fn put(h: &mut [u8], at: usize, b: &[u8]) {
        h[at..at + b.len()].copy_from_slice(b);
    }

    fn write(o: &Obj) -> Vec<u8> {
        let mut h = vec![0u8; HEADER];
        let e16 = |v: u16| if o.big { v.to_be_bytes() } else { v.to_le_bytes() };
        let e32 = |v: i32| if o.big { v.to_be_bytes() } else { v.to_le_bytes() };
        let ef = |v: f32| if o.big { v.to_be_bytes() } else { v.to_le_bytes() };
        put(&mut h, 0, if o.compressed { MAGIC_COMPRESSED } else { MAGIC_PLAIN });
        put(&mut h, 12, &(if o.big { MACINTOSH } else { 0 }).to_le_bytes());
        put(&mut h, 14, &e16(o.n_objects));
        put(&mut h, 16, &e16(1));
        put(&mut h, 18, &e16(o.kind));
        put(&mut h, 20, b"sample 7");
        put(&mut h, 50, b"inspector");
        put(&mut h, 82, &e16(9));
        put(&mut h, 86, &e16(u16::from(o.non_measured)));
        put(&mut h, 98, &e16(o.bits));
        put(&mut h, 100, &e32(o.zmin));
        put(&mut h, 104, &e32(1000));
        put(&mut h, 108, &e32(o.nx));
        put(&mut h, 112, &e32(o.ny));
        put(&mut h, 116, &e32(o.total.unwrap_or(o.nx * o.ny)));
        put(&mut h, 120, &ef(o.dx));
        put(&mut h, 124, &ef(o.dy));
        put(&mut h, 128, &ef(o.dz));
        put(&mut h, 132, b"X");
        put(&mut h, 148, b"Y");
        put(&mut h, 164, o.z_name.as_bytes());
        for (k, u) in o.units.iter().enumerate() {
            // Latin-1, as the instruments write it.
            let latin: Vec<u8> = u.chars().map(|c| c as u32 as u8).collect();
            put(&mut h, 180 + 16 * k, &latin);
            put(&mut h, 228 + 16 * k, &latin);
        }
        for k in 0..3 {
            put(&mut h, 276 + 4 * k, &ef(1.0));
        }
        put(&mut h, 290, &e16(o.inversion));
        for (k, v) in [5u16, 4, 3, 2, 1, 2024].into_iter().enumerate() {
            put(&mut h, 306 + 2 * k, &e16(v));
        }
        put(&mut h, 334, &e16(o.comment.len() as u16));
        put(&mut h, 336, &e16(o.private as u16));
        put(&mut h, 474, &ef(o.z_offset));
        let mut data = Vec::new();
        for &p in &o.points {
            match (o.bits, o.big) {
                (16, false) => data.extend((p as i16).to_le_bytes()),
                (16, true) => data.extend((p as i16).to_be_bytes()),
                (32, false) => data.extend((p as i32).to_le_bytes()),
                (32, true) => data.extend((p as i32).to_be_bytes()),
                _ => data.push(p as u8),
            }
        }
        let mut body = Vec::new();
        if o.compressed {
            let e32u = |v: u32| if o.big { v.to_be_bytes() } else { v.to_le_bytes() };
            let chunk = data.len().div_ceil(o.streams);
            let zipped: Vec<(usize, Vec<u8>)> = data
                .chunks(chunk)
                .map(|c| {
                    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
                    z.write_all(c).unwrap();
                    (c.len(), z.finish().unwrap())
                })
                .collect();
            body.extend(e32u(zipped.len() as u32));
            for (raw, z) in &zipped {
                body.extend(e32u(*raw as u32));
                body.extend(e32u(z.len() as u32));
            }
            for (_, z) in &zipped {
                body.extend(z);
            }
            let size = body.len() as u32;
            put(&mut h, 324, &e32u(size));
        } else {
            body = data;
        }
        let mut out = h;
        out.extend(o.comment);
        out.extend(vec![7u8; o.private]);
        out.extend(body);
        out
    }

    fn values(bytes: &[u8], channel: Option<&str>) -> crate::io::HeightMap {
        read(bytes).unwrap().into_map(channel, SampleSource::Bytes(bytes)).unwrap()
    }

    #[test]
    fn points_of_16_and_32_bits_in_both_byte_orders_follow_the_z_scale_chain() {
        let points: Vec<i64> = vec![-5, 0, 7, 30000, -30000, 12];
        for bits in [16, 32] {
            for big in [false, true] {
                for compressed in [false, true] {
                    let o = Obj { big, compressed, z_offset: 3.0, ..obj(3, 2, bits, points.clone()) };
                    let bytes = write(&o);
                    let map = values(&bytes, None);
                    assert_eq!(map.values.dim(), (2, 3));
                    for (v, p) in map.values.iter().zip(&points) {
                        assert_eq!(*v, *p as f64 * 2.0 + 3.0, "bits {bits} big {big} compressed {compressed}");
                    }
                    assert_eq!(map.height_scale, Some(1e-9));
                    assert_eq!(map.unit.as_deref(), Some("nm"));
                    assert_eq!(map.pixel_size, Some((0.5e-6, 0.25e-6)));
                    assert!(map.integer);
                    assert_eq!(map.channel, "Z");
                }
            }
        }
    }

    #[test]
    fn non_measured_points_are_undefined_only_where_the_flag_is_set() {
        let points = vec![-102, 5, -102, 8];
        let o = Obj { non_measured: true, ..obj(2, 2, 32, points.clone()) };
        let map = values(&write(&o), None);
        assert!(map.values[[0, 0]].is_nan() && map.values[[1, 0]].is_nan());
        assert_eq!(map.values[[0, 1]], 10.0);
        let map = values(&write(&obj(2, 2, 32, points)), None);
        assert_eq!(map.values[[0, 0]], -204.0);
        // Compressed files too.
        let o = Obj { non_measured: true, compressed: true, streams: 2, ..obj(2, 2, 16, vec![-102, 5, 6, 7]) };
        let map = values(&write(&o), None);
        assert!(map.values[[0, 0]].is_nan());
        assert_eq!(map.values[[1, 1]], 14.0);
    }

    #[test]
    fn inversion_negates_and_mirrors_as_the_header_says() {
        let points = vec![1, 2, 3, 4, 5, 6];
        let o = Obj { inversion: 1, ..obj(3, 2, 16, points.clone()) };
        let m = values(&write(&o), None).values;
        assert_eq!((m[[0, 0]], m[[1, 2]]), (-2.0, -12.0));
        let o = Obj { inversion: 2, ..obj(3, 2, 16, points.clone()) };
        let m = values(&write(&o), None).values;
        assert_eq!((m[[0, 0]], m[[0, 2]], m[[1, 0]]), (-6.0, -2.0, -12.0));
        let o = Obj { inversion: 3, ..obj(3, 2, 16, points) };
        let m = values(&write(&o), None).values;
        assert_eq!((m[[0, 0]], m[[1, 0]]), (-8.0, -2.0));
    }

    #[test]
    fn several_objects_are_channels_and_a_profile_has_one_row() {
        let a = Obj { n_objects: 2, ..obj(3, 2, 16, vec![1, 2, 3, 4, 5, 6]) };
        let b = Obj {
            z_name: "Intensity",
            units: ["mm", "mm", ""],
            kind: 10,
            compressed: true,
            ..obj(3, 2, 32, vec![9, 9, 9, 9, 9, 9])
        };
        let p = Obj { units: ["mm", "", "\u{e6}m"], ..obj(4, 1, 16, vec![1, -1, 1, -1]) };
        let mut bytes = write(&a);
        bytes.extend(write(&b));
        let scan = read(&bytes).unwrap();
        assert_eq!(scan.channels.len(), 2);
        assert_eq!(scan.channels[1].quantity, Quantity::Other);
        assert_eq!(scan.channels[1].pixel_size, Some((0.5e-3, 0.25e-3)));
        let m = scan.clone().into_map(Some("1"), SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(m.values[[1, 2]], 18.0);
        assert!(scan.metadata.iter().any(|(k, v)| k == "date" && v == "2024-01-02 03:04:05"), "{:?}", scan.metadata);
        // A profile, with the old MS-DOS micro sign.
        let bytes = write(&p);
        let m = values(&bytes, None);
        assert_eq!(m.values.dim(), (1, 4));
        assert_eq!(m.pixel_size, Some((0.5e-3, 0.5e-3)));
        assert_eq!((m.height_scale, m.unit.as_deref()), (Some(1e-6), Some("\u{b5}m")));
    }

    #[test]
    fn spectra_are_skipped_and_other_objects_ignore_the_values_per_point_field() {
        let mut bytes = write(&obj(2, 1, 16, vec![1, 2]));
        bytes[94..98].copy_from_slice(&7i32.to_le_bytes());
        assert_eq!(values(&bytes, None).values[[0, 1]], 4.0);
        let a = Obj { n_objects: 2, kind: 20, ..obj(2, 1, 16, vec![1, 2, 3, 4, 5, 6]) };
        let mut bytes = write(&a);
        bytes[94..98].copy_from_slice(&3i32.to_le_bytes());
        bytes.extend(write(&obj(2, 1, 16, vec![5, 6])));
        let scan = read(&bytes).unwrap();
        assert_eq!(scan.channels.len(), 1);
        assert!(scan.warnings.iter().any(|w| w.contains("spectrum of 3 values")), "{:?}", scan.warnings);
        assert_eq!(scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap().values[[0, 0]], 10.0);
    }

    #[test]
    fn comment_and_private_zone_are_skipped_and_the_comment_kept() {
        let o = Obj { comment: b"polished steel", private: 33, ..obj(2, 2, 32, vec![1, 2, 3, 4]) };
        let bytes = write(&o);
        let scan = read(&bytes).unwrap();
        assert!(scan.metadata.iter().any(|(k, v)| k == "comment" && v == "polished steel"));
        let m = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(m.values[[1, 1]], 8.0);
    }

    #[test]
    fn points_are_taken_from_the_end_when_the_header_accounts_for_fewer_bytes() {
        let mut bytes = write(&obj(2, 1, 16, vec![0, 0]));
        let at = bytes.len() - 4;
        bytes.splice(at..at, [0xee, 0xee]);
        bytes[at + 2..].copy_from_slice(&[3, 0, 4, 0]);
        let scan = read(&bytes).unwrap();
        assert!(scan.warnings.iter().any(|w| w.contains("end of the file")), "{:?}", scan.warnings);
        let m = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!((m.values[[0, 0]], m.values[[0, 1]]), (6.0, 8.0));
    }

    #[test]
    fn image_layers_of_unsigned_bytes_are_not_heights() {
        let o = Obj { kind: 10, units: ["um", "um", ""], z_name: "Intensity", ..obj(2, 2, 8, vec![0, 128, 255, 7]) };
        let bytes = write(&o);
        let scan = read(&bytes).unwrap();
        assert_eq!((scan.channels[0].quantity, scan.channels[0].name.as_str()), (Quantity::Other, "Intensity"));
        let m = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!((m.values[[0, 1]], m.values[[1, 0]]), (256.0, 510.0));
    }

    #[test]
    fn units_that_are_not_lengths_are_not_heights() {
        let o = Obj { units: ["um", "um", "V"], ..obj(2, 2, 16, vec![1, 2, 3, 4]) };
        let scan = read(&write(&o)).unwrap();
        assert_eq!(scan.channels[0].quantity, Quantity::Other);
        assert_eq!(scan.channels[0].unit.as_deref(), Some("V"));
        let o = Obj { units: ["nm", "nm", "A"], z_name: "Current", ..obj(2, 2, 16, vec![1, 2, 3, 4]) };
        assert_eq!(read(&write(&o)).unwrap().channels[0].quantity, Quantity::Other);
        let o = Obj { units: ["nm", "nm", "A"], ..obj(2, 2, 16, vec![1, 2, 3, 4]) };
        let c = &read(&write(&o)).unwrap().channels[0];
        assert_eq!((c.quantity, c.value_scale), (Quantity::Length, Some(1e-10)));
        let o = Obj { units: ["um", "um", ""], ..obj(2, 2, 16, vec![1, 2, 3, 4]) };
        let c = &read(&write(&o)).unwrap().channels[0];
        assert_eq!((c.quantity, c.value_scale, c.unit.clone()), (Quantity::Length, None, None));
    }

    #[test]
    fn every_prefix_of_a_file_is_an_error() {
        let a = Obj { n_objects: 2, comment: b"x", ..obj(3, 2, 16, vec![1, 2, 3, 4, 5, 6]) };
        let b = Obj { compressed: true, ..obj(3, 2, 32, vec![1, 2, 3, 4, 5, 6]) };
        let mut bytes = write(&a);
        bytes.extend(write(&b));
        assert!(read(&bytes).is_ok());
        for n in 0..bytes.len() {
            let cut = &bytes[..n];
            if let Ok(scan) = read(cut) {
                // Raw samples must still lie in what is left.
                let r = scan.into_map(None, SampleSource::Bytes(cut));
                assert!(r.is_err(), "a prefix of {n} bytes read");
            }
        }
        let single = write(&obj(3, 2, 16, vec![1, 2, 3, 4, 5, 6]));
        for n in 0..single.len() {
            assert!(read(&single[..n]).is_err(), "a prefix of {n} bytes read");
        }
    }

    #[test]
    fn damaged_header_fields_are_named() {
        let e = read(&write(&Obj { total: Some(5), ..obj(3, 2, 16, vec![0; 6]) })).unwrap_err().to_string();
        assert!(e.contains("total points (byte 116)") && e.contains("3 points x 2 lines"), "{e}");
        let e = read(&write(&obj(-3, 2, 16, vec![0; 6]))).unwrap_err().to_string();
        assert!(e.contains("points per line and lines (byte 108)"), "{e}");
        let e = read(&write(&obj(3, 2, 12, vec![0; 6]))).unwrap_err().to_string();
        assert!(e.contains("12 bits") && e.contains("byte 98"), "{e}");
        let mut bytes = write(&Obj { compressed: true, ..obj(3, 2, 16, vec![0; 6]) });
        let last = bytes.len() - 3;
        bytes[last] ^= 0xff;
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("compressed stream 0") && e.contains("damaged"), "{e}");
        let mut bytes = write(&Obj { n_objects: 2, ..obj(3, 2, 16, vec![0; 6]) });
        bytes.extend(b"DIGITAL SURX");
        bytes.extend([0u8; 500]);
        assert!(read(&bytes).unwrap_err().to_string().contains("announces 2 objects"));
    }

    #[test]
    fn sur_files_are_told_from_other_formats() {
        assert!(sniff(&write(&obj(2, 1, 16, vec![0, 0]))));
        assert!(sniff(&write(&Obj { compressed: true, ..obj(2, 1, 16, vec![0, 0]) })));
        for other in
            [&b"II*\0xxxxxxxxxxxx"[..], b"\x01\x00Directory", b"VCA DATA\x01\x00\x00U", b"FRTM_GLIDERV1.00", b"DIGITAL"]
        {
            assert!(!sniff(other));
        }
    }

    #[test]
    fn damaged_bytes_never_panic() {
        let a = Obj { n_objects: 2, comment: b"x", ..obj(3, 2, 16, vec![1, 2, 3, 4, 5, 6]) };
        let b = Obj { compressed: true, inversion: 2, ..obj(3, 2, 32, vec![1, 2, 3, 4, 5, 6]) };
        let mut bytes = write(&a);
        bytes.extend(write(&b));
        damaged_copies(&bytes, 3000, |b| read_every_channel(b, read));
    }
}
