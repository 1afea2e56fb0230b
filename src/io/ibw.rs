//! Igor Binary Wave (`.ibw`, WaveMetrics Technical Note TN003), as Asylum
//! Research AFMs write it: a binary header (`BinHeader`), a wave header and
//! the wave's numbers, then optional sections (note, units, labels).
//!
//! Read: versions 1, 2 and 3 (`WaveHeader2`: one dimension, `npnts` points
//! spaced `hsA` in `xUnits`) and 5 (`WaveHeader5`: up to four dimensions
//! `nDim`, spaced `sfA` in `dimUnits`; version 7, Igor Pro 8's, is version 5
//! with a long wave name), in either byte order (the low byte of the version
//! field is non-zero in the file's own order, which is that of every field
//! and number). The header checksum (the 16-bit sum of the binary and wave
//! headers, with the 16-byte `wData` field of versions 1 to 3, is zero) is
//! verified. Numbers: float32, float64, signed and unsigned 8-, 16-, 32- and
//! 64-bit integers, the first dimension fastest. A 1-D wave is a profile; a
//! 2-D wave a map (x = the first dimension, the first stored row the bottom
//! one, as Igor shows images), or, when its columns are labelled, one
//! profile per column; each layer of a 3-D wave is a map named by its label
//! (`HeightTrace`...). Values are in the data units (`dataUnits`, or the
//! extended data units of version 5), pixel sizes the spacings of the first
//! two dimensions when their units are lengths. Asylum Research writes one
//! data unit for all layers, so for its files (a note with `ScanSize`...)
//! the unit of each layer comes from the note's `<channel>Unit` entry or
//! from the channel's name (Height, ZSensor, Deflection, Amplitude: m;
//! Phase: deg; Current: A; Frequency: Hz; Capacitance: F; Potential and
//! others: V), as a note (a warning where the wave states no unit). The
//! note's `key: value` lines (ScanSize, ScanRate, ...) are the metadata.
//!
//! Refused: text waves, complex waves, 4-D waves, waves whose points are not
//! stored (dependent waves).

use super::binary::{Cursor, Endian, Sample, latin1_or_utf8};
use super::dates;
use super::gwy::unit_quantity;
use super::{Channel, ChannelData, Format, Quantity, ReadProblem, Scan};

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Ibw, message: message.into() }
}

/// Size of the binary header of each version.
fn bin_header_size(version: u16) -> Option<usize> {
    match version {
        1 => Some(8),
        2 => Some(16),
        3 => Some(20),
        5 | 7 => Some(64),
        _ => None,
    }
}

/// Size of the wave header (without the data) of each version.
fn wave_header_size(version: u16) -> usize {
    if version >= 5 { 320 } else { 110 }
}

/// Bytes the checksum covers: the binary header and the wave header, which
/// in versions 1 to 3 is summed with its 16-byte `wData` field (the first
/// bytes of the numbers, or the padding after them).
fn checksum_size(version: u16) -> Option<usize> {
    Some(bin_header_size(version)? + if version >= 5 { 320 } else { 126 })
}

/// The version and byte order from the first two bytes.
fn version(bytes: &[u8]) -> Option<(u16, Endian)> {
    let raw = u16::from_le_bytes([*bytes.first()?, *bytes.get(1)?]);
    let (v, e) = if raw & 0xff != 0 { (raw, Endian::Little) } else { (raw >> 8, Endian::Big) };
    bin_header_size(v).map(|_| (v, e))
}

/// The 16-bit sum of the headers (zero in an intact file).
fn checksum(headers: &[u8], endian: Endian) -> u16 {
    headers.chunks_exact(2).fold(0u16, |sum, w| {
        let v = match endian {
            Endian::Little => u16::from_le_bytes([w[0], w[1]]),
            Endian::Big => u16::from_be_bytes([w[0], w[1]]),
        };
        sum.wrapping_add(v)
    })
}

/// The sample layout of an Igor number type.
fn sample_type(code: u16) -> Result<Sample, ReadProblem> {
    if code == 0 {
        return Err(ReadProblem::Unsupported("Igor text wave: it holds no numbers to read".into()));
    }
    if code & 1 != 0 {
        return Err(ReadProblem::Unsupported(format!("Igor complex wave (number type {code:#x}): not read")));
    }
    Ok(match code {
        2 => Sample::F32,
        4 => Sample::F64,
        8 => Sample::I8,
        0x10 => Sample::I16,
        0x20 => Sample::I32,
        0x80 => Sample::I64,
        0x48 => Sample::U8,
        0x50 => Sample::U16,
        0x60 => Sample::U32,
        0xc0 => Sample::U64,
        _ => return Err(bad(format!("the wave header's number type {code:#x} is not an Igor number type"))),
    })
}

/// True for an Igor binary wave: a known version in either byte order, and
/// a header whose checksum adds up or whose sizes agree.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    let Some((v, e)) = version(bytes) else { return false };
    let Some(bin) = bin_header_size(v) else { return false };
    let Some(summed) = checksum_size(v) else { return false };
    if bytes.len() < summed {
        return false;
    }
    if checksum(&bytes[..summed], e) == 0 {
        return true;
    }
    // A header damaged elsewhere is still this format when its sizes agree;
    // the reader then says what is wrong.
    let c = Cursor::new(bytes, Format::Ibw);
    let plausible = || -> Result<bool, ReadProblem> {
        let (wfm, npnts, code) = if v >= 5 {
            (c.at(4)?.u32(e)?, c.at(bin + 12)?.u32(e)?, c.at(bin + 16)?.u16(e)?)
        } else {
            (c.at(2)?.u32(e)?, c.at(bin + 42)?.u32(e)?, c.at(bin)?.u16(e)?)
        };
        let Ok(sample) = sample_type(code) else { return Ok(false) };
        let tail = if v >= 5 { 320 } else { 126 };
        Ok(u64::from(npnts) * sample.size() as u64 + tail == u64::from(wfm))
    };
    plausible().unwrap_or(false)
}

/// What the headers say.
struct Wave {
    version: u16,
    endian: Endian,
    name: String,
    sample: Sample,
    /// Points per dimension (1 to 4 non-zero).
    dims: Vec<usize>,
    /// Spacing and unit of each dimension.
    deltas: Vec<f64>,
    dim_units: Vec<String>,
    data_unit: String,
    data_offset: usize,
    note: String,
    /// The labels of each dimension (the first names the dimension).
    labels: Vec<Vec<String>>,
    created: u32,
}

/// A section after the wave data: `size` bytes at the cursor.
fn section<'a>(c: &mut Cursor<'a>, size: u32, what: &str) -> Result<&'a [u8], ReadProblem> {
    let size = size as usize;
    if size > c.remaining() {
        return Err(bad(format!(
            "the {what} of {size} bytes from byte {} runs past the end of the file ({} bytes): truncated?",
            c.pos(),
            c.len()
        )));
    }
    c.take(size)
}

fn text(raw: &[u8]) -> String {
    let raw = raw.iter().position(|&b| b == 0).map_or(raw, |n| &raw[..n]);
    latin1_or_utf8(raw).trim().to_string()
}

/// Labels of one dimension of `count` items stored in `raw`: fields of 32
/// bytes (or of `raw.len() / (count + 1)` for longer labels).
fn labels(raw: &[u8], count: usize) -> Vec<String> {
    if raw.is_empty() {
        return Vec::new();
    }
    let width = if raw.len() == (count + 1) * 32 || count == 0 || !raw.len().is_multiple_of(count + 1) {
        32
    } else {
        raw.len() / (count + 1)
    };
    raw.chunks(width).map(text).collect()
}

fn read_wave(bytes: &[u8]) -> Result<Wave, ReadProblem> {
    let (version, endian) = version(bytes).ok_or_else(|| {
        bad(format!(
            "the version field (first two bytes {:02x?}) is not an Igor binary wave version (1, 2, 3, 5)",
            &bytes[..bytes.len().min(2)]
        ))
    })?;
    let bin = bin_header_size(version).expect("known version");
    let headers = bin + wave_header_size(version);
    let summed = checksum_size(version).expect("known version");
    let c = Cursor::new(bytes, Format::Ibw);
    if bytes.len() < summed {
        return Err(bad(format!(
            "the file ends at byte {} inside the headers of an Igor version {version} wave ({summed} bytes): \
             truncated?",
            bytes.len()
        )));
    }
    let sum = checksum(&bytes[..summed], endian);
    if sum != 0 {
        return Err(bad(format!(
            "the header checksum does not add up (the headers' 16-bit sum is {sum:#06x}, not 0): the first \
             {summed} bytes are damaged"
        )));
    }
    let e = endian;
    let u32_at = |at: usize| -> Result<u32, ReadProblem> { c.at(at)?.u32(e) };
    let wfm_size = u32_at(if version >= 5 { 4 } else { 2 })?;
    let wave = bin;
    let (mut name, code, npnts, dims, deltas, mut dim_units, mut data_unit, created);
    if version >= 5 {
        created = u32_at(wave + 4)?;
        npnts = u32_at(wave + 12)? as usize;
        code = c.at(wave + 16)?.u16(e)?;
        name = c.at(wave + 28)?.text(32)?;
        let mut n = Vec::new();
        let mut d = Vec::new();
        let mut u = Vec::new();
        for k in 0..4 {
            n.push(u32_at(wave + 68 + 4 * k)? as usize);
            d.push(c.at(wave + 84 + 8 * k)?.f64(e)?);
            u.push(c.at(wave + 152 + 4 * k)?.text(4)?);
        }
        data_unit = c.at(wave + 148)?.text(4)?;
        let used = n.iter().take_while(|&&k| k > 0).count();
        if n[used..].iter().any(|&k| k > 0) {
            return Err(bad(format!("the wave header's dimensions nDim = {n:?} have a zero before a non-zero")));
        }
        n.truncate(used);
        d.truncate(used);
        u.truncate(used);
        dims = n;
        deltas = d;
        dim_units = u;
    } else {
        code = c.at(wave)?.u16(e)?;
        name = c.at(wave + 6)?.text(20)?;
        data_unit = c.at(wave + 34)?.text(4)?;
        let x_unit = c.at(wave + 38)?.text(4)?;
        npnts = usize::try_from(c.at(wave + 42)?.i32(e)?).map_err(|_| bad("the wave header's npnts is negative"))?;
        let delta = c.at(wave + 48)?.f64(e)?;
        created = if version > 1 { u32_at(wave + 96)? } else { 0 };
        dims = if npnts > 0 { vec![npnts] } else { Vec::new() };
        deltas = vec![delta];
        dim_units = vec![x_unit];
    }
    let sample = sample_type(code)?;
    if dims.len() == 4 {
        return Err(ReadProblem::Unsupported(format!("Igor 4-D wave ({:?} points): not read", dims)));
    }
    let product = dims.iter().try_fold(1usize, |p, &n| p.checked_mul(n));
    if dims.is_empty() || npnts == 0 {
        return Err(ReadProblem::NoData(format!("the Igor wave '{name}' holds no points")));
    }
    if product != Some(npnts) {
        return Err(bad(format!("the wave header's npnts ({npnts}) is not the product of its dimensions {dims:?}")));
    }
    let data_bytes = npnts.checked_mul(sample.size()).ok_or_else(|| bad(format!("npnts {npnts} is too large")))?;
    // wfmSize counts the wave header, the numbers and (versions 1 to 3) 16
    // bytes of padding.
    let tail = if version >= 5 { 320 } else { 126 };
    let stored = (wfm_size as usize).checked_sub(tail);
    let formula_size = match version {
        3 => u32_at(10)?,
        5 | 7 => u32_at(8)?,
        _ => 0,
    };
    if stored.is_none_or(|s| s < data_bytes) {
        if stored == Some(0) && formula_size > 0 {
            return Err(ReadProblem::NoData(format!(
                "the Igor wave '{name}' is computed by a dependency formula: its {npnts} points are not stored"
            )));
        }
        return Err(bad(format!(
            "the binary header's wfmSize ({wfm_size}) leaves room for {} bytes of numbers, {npnts} points of {} \
             bytes need {data_bytes}",
            stored.unwrap_or(0),
            sample.size()
        )));
    }
    let data_offset = headers;
    let mut after = Cursor::new(bytes, Format::Ibw);
    let past_wave = bin.checked_add(wfm_size as usize).filter(|&p| p <= bytes.len()).ok_or_else(|| {
        bad(format!(
            "the wave of {wfm_size} bytes (wfmSize) from byte {bin} runs past the end of the file ({} bytes): \
             truncated?",
            bytes.len()
        ))
    })?;
    after.seek(past_wave)?;
    let mut note = String::new();
    let mut labels_of = vec![Vec::new(); 4];
    match version {
        2 => note = text(section(&mut after, u32_at(6)?, "wave note")?),
        3 => {
            note = text(section(&mut after, u32_at(6)?, "wave note")?);
            section(&mut after, formula_size, "dependency formula")?;
        }
        5 | 7 => {
            section(&mut after, formula_size, "dependency formula")?;
            note = latin1_or_utf8(section(&mut after, u32_at(12)?, "wave note")?);
            let extended = text(section(&mut after, u32_at(16)?, "extended data units")?);
            if !extended.is_empty() {
                data_unit = extended;
            }
            for k in 0..4 {
                let u = text(section(&mut after, u32_at(20 + 4 * k)?, "extended dimension units")?);
                if let Some(slot) = dim_units.get_mut(k).filter(|_| !u.is_empty()) {
                    *slot = u;
                }
            }
            for (k, slot) in labels_of.iter_mut().enumerate() {
                let raw = section(&mut after, u32_at(36 + 4 * k)?, "dimension labels")?;
                *slot = labels(raw, dims.get(k).copied().unwrap_or(0));
            }
            if version == 7 {
                // Igor Pro 8 keeps names longer than 31 bytes after the
                // string indices, in `optionsSize1` bytes.
                section(&mut after, u32_at(52)?, "string indices")?;
                let long = text(section(&mut after, u32_at(56)?, "long wave name")?);
                if !long.is_empty() {
                    name = long;
                }
            }
        }
        _ => {}
    }
    Ok(Wave {
        version,
        endian,
        name,
        sample,
        dims,
        deltas,
        dim_units,
        data_unit,
        data_offset,
        note,
        labels: labels_of,
        created,
    })
}

/// The `key: value` lines of an Asylum Research note, in order.
fn note_fields(note: &str) -> Vec<(String, String)> {
    note.split(['\r', '\n'])
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .filter(|(k, _)| !k.is_empty() && k.len() < 64)
        .collect()
}

/// The unit of an Asylum Research channel, and whether the note states it.
fn asylum_unit(channel: &str, fields: &[(String, String)]) -> (Option<String>, bool) {
    let mut base = channel;
    for suffix in ["Retrace", "Trace"] {
        if let Some(b) = base.strip_suffix(suffix) {
            base = b;
            break;
        }
    }
    // A trailing `Mod` with digits names a modulation of the same quantity.
    if let Some(i) = base.rfind("Mod")
        && base[i + 3..].bytes().all(|b| b.is_ascii_digit())
        && i > 0
    {
        base = &base[..i];
    }
    if let Some((_, u)) = fields.iter().find(|(k, _)| k.strip_suffix("Unit") == Some(base)) {
        return ((!u.is_empty()).then(|| u.clone()), true);
    }
    let bare = ["Nap", "DAC"].iter().find_map(|p| base.strip_prefix(p)).unwrap_or(base);
    const BY_NAME: &[(&str, Option<&str>)] = &[
        ("Height", Some("m")),
        ("ZSensor", Some("m")),
        ("Deflection", Some("m")),
        ("Amplitude", Some("m")),
        ("Phase", Some("deg")),
        ("Current", Some("A")),
        ("Frequency", Some("Hz")),
        ("Capacitance", Some("F")),
        ("Potential", Some("V")),
        ("Count", None),
        ("QFactor", None),
    ];
    let unit = BY_NAME.iter().find(|(p, _)| bare.starts_with(p)).map_or(Some("V"), |(_, u)| *u);
    (unit.map(str::to_string), false)
}

/// Note keys reported as metadata.
const METADATA: &[&str] = &[
    "MicroscopeModel",
    "Date",
    "Time",
    "Version",
    "IgorFileVersion",
    "ImagingMode",
    "ScanMode",
    "ScanSize",
    "FastScanSize",
    "SlowScanSize",
    "ScanRate",
    "ScanAngle",
    "ScanPoints",
    "ScanLines",
    "XOffset",
    "YOffset",
    "ScanDown",
    "SpringConstant",
    "InvOLS",
    "DriveFrequency",
    "DriveAmplitude",
    "AmplitudeSetpointVolts",
    "DeflectionSetpointVolts",
    "Setpoint",
    "IntegralGain",
    "TipVoltage",
    "SurfaceVoltage",
    "BaseName",
];

pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    let w = read_wave(bytes)?;
    let fields = note_fields(&w.note);
    let asylum =
        ["ScanSize", "MicroscopeModel", "BaseName", "ImagingMode"].iter().any(|k| fields.iter().any(|(f, _)| f == k));
    let mut notes = vec![format!(
        "Igor binary wave version {}, {}, '{}': {:?} points of {:?}",
        w.version,
        if w.endian == Endian::Little { "little-endian" } else { "big-endian" },
        w.name,
        w.dims,
        w.sample
    )];
    let mut warnings = Vec::new();
    let mut metadata = vec![("wave".to_string(), w.name.clone())];
    if w.created != 0 {
        metadata.push(("created".into(), dates::civil(i64::from(w.created) - dates::MAC_TO_UNIX)));
    }
    let note = w.note.trim();
    if fields.is_empty() && !note.is_empty() {
        metadata.push(("note".into(), note.chars().take(500).collect()));
    }
    for key in METADATA {
        if let Some((_, v)) = fields.iter().find(|(k, _)| k == key)
            && !v.is_empty()
        {
            metadata.push((key.to_string(), v.clone()));
        }
    }

    // The channels: one profile; one map; the layers of a 3-D wave; or the
    // columns of a 2-D wave whose columns are labelled (curves, as Asylum
    // Research stores force curves), each a profile.
    let labelled = |d: usize| w.labels.get(d).is_some_and(|l| l.iter().skip(1).any(|s| !s.is_empty()));
    let (nx, ny, layers, label_dim) = match w.dims.as_slice() {
        [n] => (*n, 1, 1, None),
        [x, y] if labelled(1) => (*x, 1, *y, Some(1)),
        [x, y] => (*x, *y, 1, None),
        [x, y, z] => (*x, *y, *z, Some(2)),
        _ => unreachable!("1 to 3 dimensions checked"),
    };
    if label_dim == Some(1) {
        notes.push(format!("the {layers} labelled columns of the 2-D wave are profiles of {nx} points"));
    }
    // Pixel size: the spacing of the first two dimensions in their units.
    let spacing = |k: usize| -> Option<f64> {
        let unit = w.dim_units.get(k)?;
        match unit_quantity(unit) {
            (Quantity::Length, Some(f)) => {
                let d = w.deltas.get(k)?.abs() * f;
                (d > 0.0 && d.is_finite()).then_some(d)
            }
            _ => None,
        }
    };
    let pixel_size = if ny == 1 {
        spacing(0).map(|d| (d, d))
    } else {
        match (spacing(0), spacing(1)) {
            (Some(dx), Some(dy)) => Some((dx, dy)),
            _ => None,
        }
    };
    if pixel_size.is_none() {
        let units: Vec<&str> = w.dim_units.iter().take(2).map(String::as_str).collect();
        notes.push(if units.iter().all(|u| u.is_empty()) {
            "no dimension units: pixel size not stated".to_string()
        } else {
            format!("dimension units {units:?} and spacings {:?}: pixel size not stated", &w.deltas)
        });
    }

    let layer_labels = label_dim.and_then(|d| w.labels.get(d));
    let cursor = Cursor::new(bytes, Format::Ibw);
    let layer_bytes = nx * ny * w.sample.size();
    let mut named_by_asylum = Vec::new();
    let mut channels = Vec::with_capacity(layers);
    for k in 0..layers {
        let label = layer_labels.and_then(|l| l.get(k + 1)).filter(|s| !s.is_empty());
        let name = match label {
            Some(l) => l.clone(),
            None if layers == 1 && !w.name.is_empty() => w.name.clone(),
            None if layers == 1 => "Default".into(),
            None => format!("{} {k}", if w.name.is_empty() { "layer" } else { &w.name }),
        };
        let unit = match label {
            Some(l) if asylum && label_dim == Some(2) => {
                let (unit, stated) = asylum_unit(l, &fields);
                // Lengths keep the wave's own length unit where it has one.
                let unit = match unit {
                    Some(u)
                        if u == "m" && unit_quantity(&w.data_unit).0 == Quantity::Length && !w.data_unit.is_empty() =>
                    {
                        Some(w.data_unit.clone())
                    }
                    u => u,
                };
                if !stated && unit.as_deref().unwrap_or("") != w.data_unit {
                    named_by_asylum.push(format!("{l} {}", unit.as_deref().unwrap_or("(none)")));
                }
                unit
            }
            _ => (!w.data_unit.is_empty()).then(|| w.data_unit.clone()),
        };
        let (quantity, value_scale) = unit.as_deref().map_or((Quantity::Length, None), unit_quantity);
        let what = format!("layer {k} '{name}'");
        let offset = w.data_offset + k * layer_bytes;
        let mut c = cursor.at(offset)?;
        let mut raw = c.raw_samples(nx, ny, w.sample, w.endian, &what)?;
        if ny > 1 {
            raw = raw.bottom_up();
        }
        channels.push(Channel {
            name,
            data: ChannelData::Raw(raw),
            value_scale,
            pixel_size,
            integer: w.sample.is_integer() && unit.is_none(),
            quantity,
            unit,
        });
    }
    if !named_by_asylum.is_empty() {
        let text = format!(
            "units from Asylum Research's channel names (the wave states {} for all layers): {}",
            if w.data_unit.is_empty() { "none".to_string() } else { format!("'{}'", w.data_unit) },
            named_by_asylum.join(", ")
        );
        // Heights given a unit the wave does not state are an assumption;
        // other channels taken out of the wave's length unit are not heights.
        if w.data_unit.is_empty() { warnings.push(text) } else { notes.push(text) }
    }
    Ok(Scan { format: Format::Ibw, channels, metadata, notes, warnings })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{damaged_copies, read_every_channel};

    /// A test wave.
    struct Spec<'a> {
        version: u16,
        endian: Endian,
        code: u16,
        name: &'a str,
        dims: [u32; 4],
        deltas: [f64; 2],
        data_unit: &'a str,
        dim_unit: &'a str,
        data: Vec<u8>,
        note: &'a str,
        labels: &'a [&'a str],
    }

    fn spec<'a>(version: u16, endian: Endian, code: u16, dims: [u32; 4], data: Vec<u8>) -> Spec<'a> {
        Spec {
            version,
            endian,
            code,
            name: "wave0",
            dims,
            deltas: [2e-9, 3e-9],
            data_unit: "m",
            dim_unit: "m",
            data,
            note: "",
            labels: &[],
        }
    }

    fn put(out: &mut [u8], at: usize, bytes: &[u8]) {
        out[at..at + bytes.len()].copy_from_slice(bytes);
    }

    /// An .ibw file of `s`, checksum fixed.
    fn ibw(s: &Spec) -> Vec<u8> {
        let be = s.endian == Endian::Big;
        let u16b = |v: u16| if be { v.to_be_bytes() } else { v.to_le_bytes() };
        let u32b = |v: u32| if be { v.to_be_bytes() } else { v.to_le_bytes() };
        let f64b = |v: f64| if be { v.to_be_bytes() } else { v.to_le_bytes() };
        let bin = bin_header_size(s.version).unwrap();
        let npnts: u32 = s.dims.iter().take_while(|&&d| d > 0).product();
        let mut out = vec![0u8; bin + wave_header_size(s.version)];
        put(&mut out, 0, &u16b(s.version));
        let labels: Vec<u8> = if s.labels.is_empty() {
            Vec::new()
        } else {
            std::iter::once("")
                .chain(s.labels.iter().copied())
                .flat_map(|l| {
                    let mut f = l.as_bytes().to_vec();
                    f.resize(32, 0);
                    f
                })
                .collect()
        };
        if s.version >= 5 {
            let wfm = 320 + s.data.len() as u32;
            put(&mut out, 4, &u32b(wfm));
            put(&mut out, 12, &u32b(s.note.len() as u32));
            put(&mut out, 36 + 8, &u32b(labels.len() as u32));
            let w = bin;
            put(&mut out, w + 4, &u32b(3_000_000_000));
            put(&mut out, w + 12, &u32b(npnts));
            put(&mut out, w + 16, &u16b(s.code));
            put(&mut out, w + 28, s.name.as_bytes());
            for (k, &d) in s.dims.iter().enumerate() {
                put(&mut out, w + 68 + 4 * k, &u32b(d));
                put(&mut out, w + 84 + 8 * k, &f64b(s.deltas.get(k).copied().unwrap_or(1.0)));
            }
            put(&mut out, w + 148, s.data_unit.as_bytes());
            put(&mut out, w + 152, s.dim_unit.as_bytes());
            put(&mut out, w + 156, s.dim_unit.as_bytes());
        } else {
            let wfm = 126 + s.data.len() as u32;
            put(&mut out, 2, &u32b(wfm));
            if s.version >= 2 {
                put(&mut out, 6, &u32b(s.note.len() as u32));
            }
            let w = bin;
            put(&mut out, w, &u16b(s.code));
            put(&mut out, w + 6, s.name.as_bytes());
            put(&mut out, w + 34, s.data_unit.as_bytes());
            put(&mut out, w + 38, s.dim_unit.as_bytes());
            put(&mut out, w + 42, &u32b(npnts));
            put(&mut out, w + 48, &f64b(s.deltas[0]));
        }
        out.extend_from_slice(&s.data);
        if s.version < 5 {
            out.extend_from_slice(&[0; 16]);
        }
        let at = if s.version >= 5 { 2 } else { bin - 2 };
        let summed = checksum_size(s.version).unwrap();
        let sum = checksum(&out[..summed], s.endian);
        put(&mut out, at, &u16b(0u16.wrapping_sub(sum)));
        assert_eq!(checksum(&out[..summed], s.endian), 0);
        out.extend_from_slice(s.note.as_bytes());
        out.extend_from_slice(&labels);
        out
    }

    fn floats(v: &[f32], e: Endian) -> Vec<u8> {
        v.iter().flat_map(|x| if e == Endian::Big { x.to_be_bytes() } else { x.to_le_bytes() }).collect()
    }

    fn map(bytes: &[u8], channel: Option<&str>) -> crate::io::HeightMap {
        read(bytes).unwrap().into_map(channel, SampleSource::Bytes(bytes)).unwrap()
    }

    #[test]
    fn version_5_maps_in_both_byte_orders_are_read_bottom_row_last() {
        for e in [Endian::Little, Endian::Big] {
            let data = floats(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], e);
            let bytes = ibw(&spec(5, e, 2, [3, 2, 0, 0], data));
            assert!(sniff(&bytes));
            let m = map(&bytes, None);
            assert_eq!(m.values, ndarray::arr2(&[[4.0, 5.0, 6.0], [1.0, 2.0, 3.0]]), "{e:?}");
            assert_eq!(m.pixel_size, Some((2e-9, 3e-9)));
            assert_eq!((m.height_scale, m.unit.as_deref(), m.channel.as_str()), (Some(1.0), Some("m"), "wave0"));
        }
    }

    #[test]
    fn every_number_type_is_read() {
        let cases: &[(u16, Vec<u8>, f64)] = &[
            (4, (-2.5f64).to_le_bytes().to_vec(), -2.5),
            (8, vec![0xfe], -2.0),
            (0x48, vec![0xfe], 254.0),
            (0x10, (-300i16).to_le_bytes().to_vec(), -300.0),
            (0x50, 60000u16.to_le_bytes().to_vec(), 60000.0),
            (0x20, (-70000i32).to_le_bytes().to_vec(), -70000.0),
            (0x60, 3_000_000_000u32.to_le_bytes().to_vec(), 3e9),
            (0x80, (-5i64).to_le_bytes().to_vec(), -5.0),
            (0xc0, 5u64.to_le_bytes().to_vec(), 5.0),
        ];
        for (code, data, value) in cases {
            let bytes = ibw(&Spec { data_unit: "", ..spec(5, Endian::Little, *code, [1, 0, 0, 0], data.clone()) });
            let m = map(&bytes, None);
            assert_eq!(m.values[[0, 0]], *value, "type {code:#x}");
            assert_eq!(m.integer, *code != 4, "type {code:#x}");
        }
    }

    #[test]
    fn versions_1_to_3_are_profiles() {
        for (version, e) in [(1, Endian::Little), (2, Endian::Big), (3, Endian::Little)] {
            let data = floats(&[5.0, 4.0, 3.0], e);
            let bytes = ibw(&Spec { note: "a note", ..spec(version, e, 2, [3, 0, 0, 0], data) });
            let m = map(&bytes, None);
            assert_eq!(m.values, ndarray::arr2(&[[5.0, 4.0, 3.0]]), "version {version}");
            assert!(m.is_profile());
            assert_eq!(m.pixel_size, Some((2e-9, 2e-9)));
        }
    }

    #[test]
    fn layers_of_3d_asylum_waves_are_channels_named_by_their_labels() {
        let data = floats(&(0..12).map(|k| k as f32).collect::<Vec<_>>(), Endian::Little);
        let s = Spec {
            labels: &["HeightTrace", "PhaseRetrace", "UserIn0Trace"],
            note: "ScanSize: 2e-05\rScanRate: 1.0016\rMicroscopeModel:Cypher\rUserIn0Unit: V\r",
            ..spec(5, Endian::Little, 2, [2, 2, 3, 0], data)
        };
        let bytes = ibw(&s);
        let scan = read(&bytes).unwrap();
        let got: Vec<(&str, Option<&str>, Quantity)> =
            scan.channels.iter().map(|c| (c.name.as_str(), c.unit.as_deref(), c.quantity)).collect();
        assert_eq!(
            got,
            [
                ("HeightTrace", Some("m"), Quantity::Length),
                ("PhaseRetrace", Some("deg"), Quantity::Other),
                ("UserIn0Trace", Some("V"), Quantity::Other)
            ]
        );
        assert!(scan.notes.iter().any(|w| w.contains("PhaseRetrace deg")), "{:?}", scan.notes);
        assert!(scan.warnings.is_empty(), "{:?}", scan.warnings);
        assert!(scan.metadata.contains(&("MicroscopeModel".into(), "Cypher".into())), "{:?}", scan.metadata);
        assert!(scan.metadata.iter().any(|(k, v)| k == "created" && v.starts_with("1999-")), "{:?}", scan.metadata);
        let m = scan.into_map(Some("UserIn0Trace"), SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(m.values, ndarray::arr2(&[[10.0, 11.0], [8.0, 9.0]]));
    }

    #[test]
    fn labelled_columns_of_a_2d_wave_are_profiles() {
        let data = floats(&[1.0, 2.0, 3.0, 10.0, 20.0, 30.0], Endian::Little);
        let bytes = ibw(&Spec { labels: &["Raw", "Defl"], ..spec(5, Endian::Little, 2, [3, 2, 0, 0], data) });
        // The labels of the test writer are those of dimension 2; move them to dimension 1.
        let mut bytes = bytes;
        let size = 3 * 32u32;
        bytes[36 + 4..36 + 8].copy_from_slice(&size.to_le_bytes());
        bytes[36 + 8..36 + 12].copy_from_slice(&0u32.to_le_bytes());
        let sum = checksum(&bytes[..384], Endian::Little);
        let old = u16::from_le_bytes([bytes[2], bytes[3]]);
        bytes[2..4].copy_from_slice(&old.wrapping_sub(sum).to_le_bytes());
        let scan = read(&bytes).unwrap();
        let names: Vec<&str> = scan.channels.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["Raw", "Defl"]);
        assert!(scan.channels.iter().all(|c| c.is_profile()));
        let m = scan.into_map(Some("Defl"), SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(m.values, ndarray::arr2(&[[10.0, 20.0, 30.0]]));
    }

    #[test]
    fn asylum_heights_of_a_wave_without_units_are_metres_with_a_warning() {
        let s = Spec {
            labels: &["HeightTrace", "PhaseTrace"],
            note: "ScanSize: 1e-6\r",
            data_unit: "",
            ..spec(5, Endian::Little, 2, [1, 1, 2, 0], floats(&[1.0, 2.0], Endian::Little))
        };
        let scan = read(&ibw(&s)).unwrap();
        assert_eq!(scan.channels[0].unit.as_deref(), Some("m"));
        assert!(scan.warnings.iter().any(|w| w.contains("HeightTrace m") && w.contains("states none")));
    }

    #[test]
    fn waves_without_units_state_no_scale() {
        let s = Spec { data_unit: "", dim_unit: "", ..spec(5, Endian::Little, 0x10, [2, 2, 0, 0], vec![0; 8]) };
        let scan = read(&ibw(&s)).unwrap();
        let c = &scan.channels[0];
        assert_eq!((c.value_scale, c.pixel_size, c.unit.as_deref(), c.integer), (None, None, None, true));
    }

    #[test]
    fn every_prefix_of_a_file_is_an_error_not_a_panic() {
        let s = Spec {
            labels: &["HeightTrace"],
            note: "ScanSize: 1e-6\r",
            ..spec(5, Endian::Big, 2, [2, 2, 1, 0], floats(&[1.0; 4], Endian::Big))
        };
        let bytes = ibw(&s);
        for n in 0..bytes.len() {
            assert!(read(&bytes[..n]).is_err(), "a prefix of {n} bytes was read");
        }
        let bytes = ibw(&spec(2, Endian::Little, 2, [2, 0, 0, 0], floats(&[1.0; 2], Endian::Little)));
        for n in 0..bytes.len() {
            assert!(read(&bytes[..n]).is_err(), "a prefix of {n} bytes was read");
        }
    }

    #[test]
    fn damaged_headers_are_named() {
        let good = ibw(&spec(5, Endian::Little, 2, [2, 2, 0, 0], floats(&[1.0; 4], Endian::Little)));
        // A damaged wave name: the checksum fails, the file is still known by its sizes.
        let mut bytes = good.clone();
        bytes[64 + 28] = b'X';
        assert!(sniff(&bytes));
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("checksum"), "{e}");
        // Fields that disagree (with the checksum fixed) are named.
        let mut s = spec(5, Endian::Little, 2, [2, 2, 0, 0], floats(&[1.0; 3], Endian::Little));
        let e = read(&ibw(&s)).unwrap_err().to_string();
        assert!(e.contains("wfmSize") && e.contains("need 16"), "{e}");
        s.code = 0x98;
        s.data = floats(&[1.0; 4], Endian::Little);
        assert!(read(&ibw(&s)).unwrap_err().to_string().contains("number type 0x98"));
        let text = ibw(&spec(5, Endian::Little, 0, [2, 0, 0, 0], vec![b'a', b'b']));
        assert!(matches!(read(&text), Err(ReadProblem::Unsupported(_))));
        let complex = ibw(&spec(5, Endian::Little, 3, [1, 0, 0, 0], vec![0; 8]));
        assert!(read(&complex).unwrap_err().to_string().contains("complex"));
        let four = ibw(&spec(5, Endian::Little, 8, [1, 1, 1, 2], vec![0; 2]));
        assert!(read(&four).unwrap_err().to_string().contains("4-D"));
        let empty = ibw(&spec(5, Endian::Little, 2, [0, 0, 0, 0], vec![]));
        assert!(matches!(read(&empty), Err(ReadProblem::NoData(_))));
    }

    #[test]
    fn detection_needs_a_version_and_a_consistent_header() {
        let good = ibw(&spec(5, Endian::Big, 2, [1, 0, 0, 0], vec![0; 4]));
        assert!(sniff(&good));
        assert!(sniff(&ibw(&spec(1, Endian::Little, 2, [1, 0, 0, 0], vec![0; 4]))));
        let mut zeros = vec![0u8; 400];
        zeros[0] = 5;
        zeros[10] = 1;
        assert!(!sniff(&zeros));
        for other in [&b"GWYP"[..], b"\\*File list\r\n", b"II*\0", b"\x01\x00Directory", b"\x05\x00"] {
            assert!(!sniff(other), "{other:?}");
        }
    }

    #[test]
    fn asylum_channel_units_follow_the_note_then_the_name() {
        let fields = note_fields("UserCalcUnit: °\rHeightUnit: nm\r");
        assert_eq!(asylum_unit("HeightTrace", &fields), (Some("nm".into()), true));
        assert_eq!(asylum_unit("UserCalcRetrace", &fields), (Some("°".into()), true));
        assert_eq!(asylum_unit("NapPhaseRetrace", &fields), (Some("deg".into()), false));
        assert_eq!(asylum_unit("ZSensorTrace", &[]), (Some("m".into()), false));
        assert_eq!(asylum_unit("AmplitudeMod2Trace", &[]), (Some("m".into()), false));
        assert_eq!(asylum_unit("Lateral", &[]), (Some("V".into()), false));
        assert_eq!(asylum_unit("CountTrace", &[]), (None, false));
    }

    #[test]
    fn randomly_damaged_files_never_panic() {
        let s = Spec {
            labels: &["HeightTrace", "PhaseTrace"],
            note: "ScanSize: 1e-6\rMicroscopeModel: MFP3D\r",
            ..spec(5, Endian::Little, 2, [2, 2, 2, 0], floats(&[1.0; 8], Endian::Little))
        };
        let big_endian = ibw(&spec(2, Endian::Big, 0x10, [3, 0, 0, 0], vec![0; 6]));
        for file in [ibw(&s), big_endian] {
            damaged_copies(&file, 3000, |b| read_every_channel(b, read));
        }
    }
}
