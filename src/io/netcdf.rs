//! NetCDF classic (`CDF\x01`) and 64-bit offset (`CDF\x02`) files as
//! SurfaceTopography and contact.engineering write them, read and written.
//!
//! The layout (big-endian): magic, number of records, the dimensions
//! (name, length; 0 for the record dimension), the global attributes, then
//! the variables (name, dimension ids, attributes, type, size, offset of the
//! data: 32-bit in classic files, 64-bit in 64-bit offset files).
//!
//! Read: the variable `heights`: `heights(x, y)` (x the slow index of the
//! stored values, as SurfaceTopography writes it), `heights(y, x)`, or
//! `heights(x)` for a line scan; byte, short, int, float or double values,
//! with `scale_factor`, `add_offset` and `_FillValue` (else
//! `missing_value`) applied as NetCDF readers do; NaN and the optional
//! variable `mask` (non-zero where a point is undefined) mark holes. The
//! unit is the `unit` attribute of the variable `x` (SurfaceTopography's
//! convention) or of `heights`; the physical sizes are the `length`
//! attributes of the variables `x` and `y`; `periodic` and the global
//! `json` (the info dictionary) go to the metadata. Nonuniform line scans
//! (`heights(n)`), CDF-5 files and files without `heights` are refused.
//!
//! [`write_netcdf`] writes heights in metres as SurfaceTopography does.

use std::io::Write;

use ndarray::Array2;

use super::binary::{Cursor, Endian, Invalid, MAX_POINTS, Sample, decode_samples, latin1_or_utf8};
use super::{Channel, ChannelData, Format, Quantity, ReadProblem, Scan};
use crate::units::length_unit_factor;

const NC_DIMENSION: u32 = 0x0A;
const NC_VARIABLE: u32 = 0x0B;
const NC_ATTRIBUTE: u32 = 0x0C;
/// `numrecs` of a file still being written.
const STREAMING: u32 = 0xFFFF_FFFF;
const BE: Endian = Endian::Big;

/// True for a NetCDF 3 file (classic, 64-bit offset, or CDF-5, which is
/// refused by name).
pub(super) fn sniff(bytes: &[u8]) -> bool {
    bytes.len() >= 4 && bytes.starts_with(b"CDF") && matches!(bytes[3], 1 | 2 | 5)
}

/// The external types of NetCDF 3.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum NcType {
    Byte,
    Char,
    Short,
    Int,
    Float,
    Double,
}

impl NcType {
    fn from_code(code: u32) -> Option<Self> {
        Some(match code {
            1 => NcType::Byte,
            2 => NcType::Char,
            3 => NcType::Short,
            4 => NcType::Int,
            5 => NcType::Float,
            6 => NcType::Double,
            _ => return None,
        })
    }

    fn code(self) -> u32 {
        match self {
            NcType::Byte => 1,
            NcType::Char => 2,
            NcType::Short => 3,
            NcType::Int => 4,
            NcType::Float => 5,
            NcType::Double => 6,
        }
    }

    fn size(self) -> usize {
        match self {
            NcType::Byte | NcType::Char => 1,
            NcType::Short => 2,
            NcType::Int | NcType::Float => 4,
            NcType::Double => 8,
        }
    }

    fn sample(self) -> Option<Sample> {
        Some(match self {
            NcType::Byte => Sample::I8,
            NcType::Char => return None,
            NcType::Short => Sample::I16,
            NcType::Int => Sample::I32,
            NcType::Float => Sample::F32,
            NcType::Double => Sample::F64,
        })
    }

    fn name(self) -> &'static str {
        match self {
            NcType::Byte => "byte",
            NcType::Char => "char",
            NcType::Short => "short",
            NcType::Int => "int",
            NcType::Float => "float",
            NcType::Double => "double",
        }
    }
}

/// An attribute's values: text, or (the first few) numbers.
#[derive(Clone, Debug, PartialEq)]
enum Value {
    Text(String),
    Numbers(Vec<f64>),
}

#[derive(Clone, Debug)]
struct Attribute {
    name: String,
    value: Value,
}

#[derive(Clone, Debug)]
struct Dimension {
    name: String,
    /// 0 for the record (unlimited) dimension.
    len: u32,
}

#[derive(Clone, Debug)]
struct Variable {
    name: String,
    dims: Vec<usize>,
    attrs: Vec<Attribute>,
    kind: NcType,
    begin: u64,
}

impl Variable {
    fn attr(&self, name: &str) -> Option<&Value> {
        self.attrs.iter().find(|a| a.name == name).map(|a| &a.value)
    }

    fn text(&self, name: &str) -> Option<&str> {
        match self.attr(name) {
            Some(Value::Text(t)) if !t.trim().is_empty() => Some(t.trim()),
            _ => None,
        }
    }

    fn number(&self, name: &str) -> Option<f64> {
        match self.attr(name) {
            Some(Value::Numbers(v)) => v.first().copied(),
            Some(Value::Text(t)) => t.trim().parse().ok(),
            None => None,
        }
    }
}

struct Header {
    version: u8,
    numrecs: u32,
    dims: Vec<Dimension>,
    attrs: Vec<Attribute>,
    vars: Vec<Variable>,
}

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::NetCdf, message: message.into() }
}

/// A count of list elements at the cursor, each taking at least `min`
/// bytes, checked against the bytes left.
fn count(c: &mut Cursor, min: usize, what: &str) -> Result<usize, ReadProblem> {
    let at = c.pos();
    let n = c.u32(BE)? as usize;
    if n.checked_mul(min).is_none_or(|b| b > c.remaining()) {
        return Err(c.problem(format!(
            "the header gives {n} {what} at byte {at}, more than the {} bytes left can hold: truncated or damaged?",
            c.remaining()
        )));
    }
    Ok(n)
}

/// Skips the padding to the next multiple of 4 after `n` bytes.
fn pad(c: &mut Cursor, n: usize) -> Result<(), ReadProblem> {
    c.skip((4 - n % 4) % 4)
}

fn name(c: &mut Cursor) -> Result<String, ReadProblem> {
    let n = count(c, 1, "bytes of a name")?;
    let raw = c.take(n)?;
    pad(c, n)?;
    Ok(latin1_or_utf8(raw))
}

/// The tag of a list (dimensions, attributes, variables) and its length;
/// an absent list is two zero words.
fn list(c: &mut Cursor, tag: u32, min: usize, what: &str) -> Result<usize, ReadProblem> {
    let at = c.pos();
    let found = c.u32(BE)?;
    if found == 0 {
        let n = c.u32(BE)?;
        if n != 0 {
            return Err(c.problem(format!("an absent list of {what} at byte {at} gives {n} elements")));
        }
        return Ok(0);
    }
    if found != tag {
        return Err(c.problem(format!("byte {at} should start the list of {what} (tag {tag}), it holds {found}")));
    }
    count(c, min, what)
}

fn attributes(c: &mut Cursor) -> Result<Vec<Attribute>, ReadProblem> {
    let n = list(c, NC_ATTRIBUTE, 12, "attributes")?;
    let mut out = Vec::new();
    for _ in 0..n {
        let name = name(c)?;
        let at = c.pos();
        let kind = NcType::from_code(c.u32(BE)?)
            .ok_or_else(|| c.problem(format!("attribute '{name}' has an unknown type at byte {at}")))?;
        let len = count(c, kind.size(), &format!("values of attribute '{name}'"))?;
        let bytes = c.take(len * kind.size())?;
        pad(c, len * kind.size())?;
        let value = match kind.sample() {
            None => Value::Text(latin1_or_utf8(bytes).trim_end_matches('\0').to_string()),
            Some(sample) => {
                let head = &bytes[..bytes.len().min(16 * kind.size())];
                Value::Numbers(decode_samples(head, sample, BE))
            }
        };
        out.push(Attribute { name, value });
    }
    Ok(out)
}

fn parse_header(bytes: &[u8]) -> Result<Header, ReadProblem> {
    let mut c = Cursor::new(bytes, Format::NetCdf);
    let magic = c.take(4)?;
    let version = magic[3];
    let numrecs = c.u32(BE)?;
    let n = list(&mut c, NC_DIMENSION, 8, "dimensions")?;
    let mut dims = Vec::new();
    for _ in 0..n {
        let name = name(&mut c)?;
        let len = c.u32(BE)?;
        dims.push(Dimension { name, len });
    }
    let attrs = attributes(&mut c)?;
    let n = list(&mut c, NC_VARIABLE, 24, "variables")?;
    let mut vars = Vec::new();
    for _ in 0..n {
        let name = name(&mut c)?;
        let rank = count(&mut c, 4, &format!("dimensions of variable '{name}'"))?;
        let mut ids = Vec::new();
        for _ in 0..rank {
            let at = c.pos();
            let id = c.u32(BE)? as usize;
            if id >= dims.len() {
                return Err(c.problem(format!(
                    "variable '{name}' names dimension {id} at byte {at}; the file has {}",
                    dims.len()
                )));
            }
            ids.push(id);
        }
        let attrs = attributes(&mut c)?;
        let at = c.pos();
        let kind = NcType::from_code(c.u32(BE)?)
            .ok_or_else(|| c.problem(format!("variable '{name}' has an unknown type at byte {at}")))?;
        let _vsize = c.u32(BE)?;
        let begin = if version == 1 { u64::from(c.u32(BE)?) } else { c.u64(BE)? };
        vars.push(Variable { name, dims: ids, attrs, kind, begin });
    }
    Ok(Header { version, numrecs, dims, attrs, vars })
}

/// Reads the `heights` of a NetCDF file.
pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    match bytes.get(3) {
        Some(1 | 2) if bytes.starts_with(b"CDF") => {}
        Some(5) if bytes.starts_with(b"CDF") => {
            return Err(ReadProblem::Unsupported(
                "NetCDF CDF-5 (64-bit data) file: only classic and 64-bit offset files are read; save it as \
                 NETCDF3_64BIT_OFFSET"
                    .into(),
            ));
        }
        _ => return Err(bad("the file does not start with CDF and a version 1 or 2: not a NetCDF 3 file")),
    }
    let h = parse_header(bytes)?;
    let var = |name: &str| h.vars.iter().find(|v| v.name == name);
    let heights = var("heights").ok_or_else(|| {
        let names: Vec<&str> = h.vars.iter().map(|v| v.name.as_str()).collect();
        ReadProblem::Unsupported(format!(
            "NetCDF file without a variable 'heights' (not written by SurfaceTopography or contact.engineering); \
             its variables are {}",
            if names.is_empty() { "none".to_string() } else { names.join(", ") }
        ))
    })?;
    let record = |id: usize| h.dims[id].len == 0;
    let length = |id: usize| -> Result<usize, ReadProblem> {
        if !record(id) {
            return Ok(h.dims[id].len as usize);
        }
        if h.numrecs == STREAMING {
            return Err(ReadProblem::Unsupported("NetCDF file still being written (streaming record count)".into()));
        }
        Ok(h.numrecs as usize)
    };
    let names: Vec<&str> = heights.dims.iter().map(|&d| h.dims[d].name.as_str()).collect();
    // (nx, ny) and whether x is the slow index of the stored values.
    let (nx, ny, x_slow) = match names.as_slice() {
        ["n"] => {
            return Err(ReadProblem::Unsupported(
                "NetCDF nonuniform line scan (heights over 'n' at the positions of x): only uniform grids are read"
                    .into(),
            ));
        }
        [_] => (length(heights.dims[0])?, 1, false),
        ["y", "x"] => (length(heights.dims[1])?, length(heights.dims[0])?, false),
        [_, _] => (length(heights.dims[0])?, length(heights.dims[1])?, true),
        _ => {
            return Err(ReadProblem::Unsupported(format!(
                "NetCDF heights of {} dimensions ({}): maps of two and line scans of one are read",
                names.len(),
                names.join(", ")
            )));
        }
    };
    let dims_text = names.join(", ");
    if nx == 0 || ny == 0 || nx.checked_mul(ny).is_none_or(|n| n > MAX_POINTS) {
        return Err(bad(format!("heights({dims_text}) is a grid of {nx} x {ny} points")));
    }
    let sample = heights
        .kind
        .sample()
        .ok_or_else(|| ReadProblem::Unsupported("NetCDF heights of type char: numbers are read".to_string()))?;
    // Where a variable's values are: in the file, or (for a variable along
    // the record dimension, whose records interleave with those of the
    // other record variables) gathered record after record.
    let record_vars: Vec<&Variable> = h.vars.iter().filter(|v| v.dims.first().is_some_and(|&d| record(d))).collect();
    let per_record = |v: &Variable| -> Option<usize> {
        v.dims[1..].iter().try_fold(v.kind.size(), |n, &d| n.checked_mul(h.dims[d].len as usize))
    };
    let record_size = if record_vars.len() == 1 {
        per_record(record_vars[0])
    } else {
        record_vars.iter().try_fold(0usize, |n, v| n.checked_add(per_record(v)?.div_ceil(4) * 4))
    };
    let raw_at = |v: &Variable, sample: Sample| -> Result<(super::RawSamples, Option<Vec<u8>>), ReadProblem> {
        let begin = usize::try_from(v.begin).ok().filter(|&b| b <= bytes.len()).ok_or_else(|| {
            bad(format!(
                "the data of '{}' start at byte {}, past the end of the file ({} bytes): truncated?",
                v.name,
                v.begin,
                bytes.len()
            ))
        })?;
        let what = format!("variable '{}'", v.name);
        let order = |raw: super::RawSamples| if x_slow { raw.column_major() } else { raw };
        if !v.dims.first().is_some_and(|&d| record(d)) {
            let mut c = Cursor::new(bytes, Format::NetCdf).at(begin)?;
            return Ok((order(c.raw_samples(nx, ny, sample, BE, &what)?), None));
        }
        let slab = per_record(v).ok_or_else(|| bad(format!("{what}: the size of a record overflows")))?;
        let stride = record_size.ok_or_else(|| bad("the size of a record overflows"))?;
        let records = length(v.dims[0])?;
        let mut gathered = Vec::with_capacity((nx * ny * sample.size()).min(bytes.len()));
        for r in 0..records {
            let start = r.checked_mul(stride).and_then(|o| o.checked_add(begin));
            let slice = start.and_then(|s| bytes.get(s..s.checked_add(slab)?)).ok_or_else(|| {
                bad(format!(
                    "{what}: record {r} of {records} lies past the end of the file ({} bytes): truncated?",
                    bytes.len()
                ))
            })?;
            gathered.extend_from_slice(slice);
        }
        let raw = Cursor::new(&gathered, Format::NetCdf).raw_samples(nx, ny, sample, BE, &what)?;
        Ok((order(raw), Some(gathered)))
    };
    let mut scan = Scan::new(Format::NetCdf);
    let (mut raw, gathered) = raw_at(heights, sample)?;
    let scale = heights.number("scale_factor");
    let offset = heights.number("add_offset");
    // A scale of 0 would make every height the offset, one not finite none.
    if let Some(s) = scale.filter(|s| !(s.is_finite() && *s != 0.0)) {
        return Err(bad(format!("the scale_factor of heights is {s}: it gives no heights")));
    }
    if let Some(o) = offset.filter(|o| !o.is_finite()) {
        return Err(bad(format!("the add_offset of heights is {o}: it gives no heights")));
    }
    if scale.is_some() || offset.is_some() {
        raw = raw.scaled(scale.unwrap_or(1.0), offset.unwrap_or(0.0));
    }
    let fill = heights.number("_FillValue").or_else(|| heights.number("missing_value"));
    if let Some(fill) = fill {
        raw = raw.invalid(Invalid::Equal(fill));
    }
    let integer = sample.is_integer() && scale.is_none();

    // Holes from the mask, where there is one.
    let decode = |raw: &super::RawSamples, gathered: &Option<Vec<u8>>| raw.decode(gathered.as_deref().unwrap_or(bytes));
    let data = match (var("mask"), &gathered) {
        (None, None) => ChannelData::Raw(raw),
        (None, Some(_)) => {
            scan.notes.push("heights gathered from the records of the file".into());
            ChannelData::Values(decode(&raw, &gathered)?)
        }
        (Some(mask), _) => {
            if mask.dims != heights.dims {
                return Err(bad(format!("the variable 'mask' does not have the dimensions of heights({dims_text})")));
            }
            let mask_sample =
                mask.kind.sample().ok_or_else(|| bad("the variable 'mask' is of type char, not numbers"))?;
            let (mask_raw, mask_gathered) = raw_at(mask, mask_sample)?;
            let flags = decode(&mask_raw, &mask_gathered)?;
            let mut values = decode(&raw, &gathered)?;
            values.zip_mut_with(&flags, |v, &m| {
                if m != 0.0 {
                    *v = f64::NAN;
                }
            });
            scan.notes.push("undefined points from the variable 'mask'".into());
            ChannelData::Values(values)
        }
    };

    // Units and sizes.
    let (x, y) = (var("x"), var("y"));
    fn unit_of(v: Option<&Variable>) -> Option<&str> {
        v.and_then(|v| v.text("unit").or_else(|| v.text("units")))
    }
    let lateral_unit = unit_of(x).or_else(|| unit_of(y)).or_else(|| unit_of(Some(heights)));
    let height_unit = unit_of(Some(heights)).or(lateral_unit);
    let (value_scale, quantity) = match height_unit {
        Some(u) => match length_unit_factor(u) {
            Some(f) => (Some(f), Quantity::Length),
            None => (None, Quantity::Other),
        },
        None => (None, Quantity::Length),
    };
    if let (Some(a), Some(b)) = (unit_of(x), unit_of(Some(heights)))
        && a != b
    {
        scan.notes.push(format!("x in {a}, heights in {b}"));
    }
    let lengths = (x.and_then(|v| v.number("length")), y.and_then(|v| v.number("length")));
    let lengths = if ny == 1 { (lengths.0, lengths.0) } else { lengths };
    let pixel_size = match (lengths, lateral_unit.map(|u| (u, length_unit_factor(u)))) {
        ((Some(lx), Some(ly)), Some((_, Some(f)))) if lx > 0.0 && ly > 0.0 && lx.is_finite() && ly.is_finite() => {
            Some((lx * f / nx as f64, ly * f / if ny == 1 { nx as f64 } else { ny as f64 }))
        }
        ((Some(_), Some(_)), None) => {
            scan.warnings
                .push("the lengths of x and y are given without a unit: no pixel size taken from the file".into());
            None
        }
        ((Some(_), Some(_)), Some((u, _))) => {
            scan.warnings.push(format!(
                "lengths in '{u}', not a length unit or not positive: no pixel size taken from the file"
            ));
            None
        }
        _ => {
            scan.warnings
                .push("no length attribute on the variables x and y: no pixel size taken from the file".into());
            None
        }
    };
    scan.notes.push(format!(
        "NetCDF {}, heights({dims_text}) of {}, {nx} x {ny} points",
        if h.version == 1 { "classic" } else { "64-bit offset" },
        heights.kind.name()
    ));
    if let Some(p) = x.and_then(|v| v.number("periodic")) {
        scan.metadata.push(("periodic".into(), if p != 0.0 { "yes" } else { "no" }.into()));
    }
    for a in h.attrs.iter().take(50) {
        match (&a.value, a.name.as_str()) {
            (Value::Text(t), "json") => info_metadata(t, &mut scan.metadata),
            (Value::Text(t), _) => scan.metadata.push((a.name.clone(), t.chars().take(300).collect())),
            (Value::Numbers(v), _) => {
                let shown: Vec<String> = v.iter().map(f64::to_string).collect();
                scan.metadata.push((a.name.clone(), shown.join(", ")));
            }
        }
    }
    scan.channels.push(Channel {
        name: "heights".into(),
        data,
        value_scale,
        pixel_size,
        integer,
        quantity,
        unit: height_unit.map(str::to_string),
    });
    Ok(scan)
}

/// The entries of the `json` info dictionary, as text.
fn info_metadata(json: &str, out: &mut Vec<(String, String)>) {
    match serde_json::from_str::<serde_json::Value>(json) {
        Ok(serde_json::Value::Object(map)) => {
            for (k, v) in map.into_iter().take(50) {
                let text = match v {
                    serde_json::Value::String(s) => s,
                    other => other.to_string(),
                };
                out.push((k, text.chars().take(300).collect()));
            }
        }
        _ => out.push(("json".into(), json.chars().take(300).collect())),
    }
}

/// An attribute to write.
enum Attr {
    Text(String),
    Doubles(Vec<f64>),
    Ints(Vec<i32>),
}

/// A variable to write, with its data already encoded (big-endian).
struct VarOut<'a> {
    name: &'a str,
    dims: Vec<u32>,
    attrs: Vec<(&'a str, Attr)>,
    kind: NcType,
    data: Vec<u8>,
}

fn put_u32(out: &mut Vec<u8>, v: u32) {
    out.extend_from_slice(&v.to_be_bytes());
}

fn put_name(out: &mut Vec<u8>, name: &str) {
    put_u32(out, name.len() as u32);
    out.extend_from_slice(name.as_bytes());
    out.extend(std::iter::repeat_n(0u8, (4 - name.len() % 4) % 4));
}

fn put_attrs(out: &mut Vec<u8>, attrs: &[(&str, Attr)]) {
    if attrs.is_empty() {
        out.extend_from_slice(&[0; 8]);
        return;
    }
    put_u32(out, NC_ATTRIBUTE);
    put_u32(out, attrs.len() as u32);
    for (name, value) in attrs {
        put_name(out, name);
        let (kind, len, bytes): (NcType, usize, Vec<u8>) = match value {
            Attr::Text(t) => (NcType::Char, t.len(), t.as_bytes().to_vec()),
            Attr::Doubles(v) => (NcType::Double, v.len(), v.iter().flat_map(|x| x.to_be_bytes()).collect()),
            Attr::Ints(v) => (NcType::Int, v.len(), v.iter().flat_map(|x| x.to_be_bytes()).collect()),
        };
        put_u32(out, kind.code());
        put_u32(out, len as u32);
        let n = bytes.len();
        out.extend_from_slice(&bytes);
        out.extend(std::iter::repeat_n(0u8, (4 - n % 4) % 4));
    }
}

/// A NetCDF file of version 1 or 2 with these dimensions, global attributes
/// and variables, each variable's data after the header in turn.
fn encode(version: u8, numrecs: u32, dims: &[(&str, u32)], attrs: &[(&str, Attr)], vars: &[VarOut]) -> Vec<u8> {
    let mut out = b"CDF".to_vec();
    out.push(version);
    put_u32(&mut out, numrecs);
    if dims.is_empty() {
        out.extend_from_slice(&[0; 8]);
    } else {
        put_u32(&mut out, NC_DIMENSION);
        put_u32(&mut out, dims.len() as u32);
        for (name, len) in dims {
            put_name(&mut out, name);
            put_u32(&mut out, *len);
        }
    }
    put_attrs(&mut out, attrs);
    let mut begins = Vec::new();
    if vars.is_empty() {
        out.extend_from_slice(&[0; 8]);
    } else {
        put_u32(&mut out, NC_VARIABLE);
        put_u32(&mut out, vars.len() as u32);
        for v in vars {
            put_name(&mut out, v.name);
            put_u32(&mut out, v.dims.len() as u32);
            for &d in &v.dims {
                put_u32(&mut out, d);
            }
            put_attrs(&mut out, &v.attrs);
            put_u32(&mut out, v.kind.code());
            let padded = v.data.len().div_ceil(4) * 4;
            put_u32(&mut out, u32::try_from(padded).unwrap_or(u32::MAX));
            begins.push(out.len());
            out.extend_from_slice(if version == 1 { &[0; 4][..] } else { &[0; 8][..] });
        }
    }
    for (v, at) in vars.iter().zip(begins) {
        let begin = out.len() as u64;
        if version == 1 {
            out[at..at + 4].copy_from_slice(&(begin as u32).to_be_bytes());
        } else {
            out[at..at + 8].copy_from_slice(&begin.to_be_bytes());
        }
        out.extend_from_slice(&v.data);
        out.extend(std::iter::repeat_n(0u8, (4 - v.data.len() % 4) % 4));
    }
    out
}

/// Writes heights (m) with pixel sizes (m) as NetCDF the way
/// SurfaceTopography writes a topography (64-bit offset format): the
/// dimensions `x` and `y`, the variable `heights(x, y)` of doubles with
/// `unit = "m"` (x the slow index), the coordinate variables `x` and `y`
/// with their `length`, `periodic = 0` and `unit`, and where points are
/// undefined (NaN) the variable `mask` (1 there). A map of one row is
/// written as a line scan, `heights(x)`.
pub fn write_netcdf<W: Write>(mut out: W, heights: &Array2<f64>, dx: f64, dy: f64) -> std::io::Result<()> {
    let (ny, nx) = heights.dim();
    let too_big = || std::io::Error::new(std::io::ErrorKind::InvalidInput, "a grid too large for NetCDF 3");
    let (nx32, ny32) = (u32::try_from(nx).map_err(|_| too_big())?, u32::try_from(ny).map_err(|_| too_big())?);
    let profile = ny == 1;
    // Stored with x slow: column after column of the map.
    let order: Vec<f64> =
        if profile { heights.iter().copied().collect() } else { heights.t().iter().copied().collect() };
    let holes = order.iter().any(|v| v.is_nan());
    let spatial = if profile { vec![0] } else { vec![0, 1] };
    let coordinate = |name: &'static str, dim: u32, n: usize, step: f64| VarOut {
        name,
        dims: vec![dim],
        attrs: vec![
            ("length", Attr::Doubles(vec![n as f64 * step])),
            ("periodic", Attr::Ints(vec![0])),
            ("unit", Attr::Text("m".into())),
        ],
        kind: NcType::Double,
        data: (0..n).flat_map(|i| (i as f64 * step).to_be_bytes()).collect(),
    };
    let mut vars = vec![VarOut {
        name: "heights",
        dims: spatial.clone(),
        attrs: vec![("unit", Attr::Text("m".into()))],
        kind: NcType::Double,
        data: order.iter().flat_map(|v| v.to_be_bytes()).collect(),
    }];
    if holes {
        vars.push(VarOut {
            name: "mask",
            dims: spatial,
            attrs: Vec::new(),
            kind: NcType::Byte,
            data: order.iter().map(|v| u8::from(v.is_nan())).collect(),
        });
    }
    vars.push(coordinate("x", 0, nx, dx));
    let dims: Vec<(&str, u32)> = if profile {
        vec![("x", nx32)]
    } else {
        vars.push(coordinate("y", 1, ny, dy));
        vec![("x", nx32), ("y", ny32)]
    };
    out.write_all(&encode(2, 0, &dims, &[], &vars))?;
    out.flush()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{damaged_copies, read_every_channel};

    fn doubles(v: &[f64]) -> Vec<u8> {
        v.iter().flat_map(|x| x.to_be_bytes()).collect()
    }

    #[test]
    fn written_maps_read_back_with_their_grid_size_unit_and_holes() {
        let mut heights = Array2::from_shape_fn((3, 5), |(i, j)| 1e-7 * (i as f64 * 10.0 + j as f64));
        for holes in [false, true] {
            if holes {
                heights[[1, 3]] = f64::NAN;
            }
            let mut buf = Vec::new();
            write_netcdf(&mut buf, &heights, 0.5e-6, 0.25e-6).unwrap();
            assert!(sniff(&buf));
            let scan = read(&buf).unwrap();
            let c = &scan.channels[0];
            assert_eq!(
                (c.name.as_str(), c.points(), c.unit.as_deref(), c.value_scale),
                ("heights", (5, 3), Some("m"), Some(1.0))
            );
            let (dx, dy) = c.pixel_size.unwrap();
            assert!((dx / 0.5e-6 - 1.0).abs() < 1e-15 && (dy / 0.25e-6 - 1.0).abs() < 1e-15);
            assert!(scan.metadata.contains(&("periodic".into(), "no".into())));
            let map = scan.into_map(None, SampleSource::Bytes(&buf)).unwrap();
            for (a, b) in map.values.iter().zip(heights.iter()) {
                assert!(a == b || (a.is_nan() && b.is_nan()), "{a} vs {b}");
            }
        }
        // A line scan.
        let line = Array2::from_shape_fn((1, 4), |(_, j)| j as f64 * 1e-9);
        let mut buf = Vec::new();
        write_netcdf(&mut buf, &line, 2e-6, 2e-6).unwrap();
        let scan = read(&buf).unwrap();
        assert!(scan.notes.iter().any(|n| n.contains("heights(x) of double")), "{:?}", scan.notes);
        assert_eq!(scan.channels[0].pixel_size, Some((2e-6, 2e-6)));
        let map = scan.into_map(None, SampleSource::Bytes(&buf)).unwrap();
        assert_eq!(map.values, line);
    }

    /// The layout of the SurfaceTopography sample: heights(x, y) in nm.
    fn st_like(version: u8, kind: NcType, data: Vec<u8>, heights_attrs: Vec<(&'static str, Attr)>) -> Vec<u8> {
        let coordinate = |name, dim, len: f64| VarOut {
            name,
            dims: vec![dim],
            attrs: vec![
                ("length", Attr::Doubles(vec![len])),
                ("periodic", Attr::Ints(vec![1])),
                ("unit", Attr::Text("nm".into())),
            ],
            kind: NcType::Double,
            data: doubles(&[0.0; 2]),
        };
        let vars = [
            coordinate("y", 1, 6.0),
            VarOut { name: "heights", dims: vec![0, 1], attrs: heights_attrs, kind, data },
            coordinate("x", 0, 4.0),
        ];
        encode(
            version,
            0,
            &[("x", 2), ("y", 3)],
            &[("json", Attr::Text("{\"instrument\": {\"name\": \"AFM\"}, \"operator\": \"Ada\"}".into()))],
            &vars,
        )
    }

    #[test]
    fn classic_and_64_bit_files_of_every_type_read_with_x_the_slow_index() {
        // Stored x slow: heights[x][y] = 10 x + y.
        let stored = [0.0, 1.0, 2.0, 10.0, 11.0, 12.0];
        for version in [1, 2] {
            for kind in [NcType::Byte, NcType::Short, NcType::Int, NcType::Float, NcType::Double] {
                let data: Vec<u8> = match kind {
                    NcType::Byte => stored.iter().map(|&v| v as i8 as u8).collect(),
                    NcType::Short => stored.iter().flat_map(|&v| (v as i16).to_be_bytes()).collect(),
                    NcType::Int => stored.iter().flat_map(|&v| (v as i32).to_be_bytes()).collect(),
                    NcType::Float => stored.iter().flat_map(|&v| (v as f32).to_be_bytes()).collect(),
                    _ => doubles(&stored),
                };
                let bytes = st_like(version, kind, data, vec![("unit", Attr::Text("nm".into()))]);
                let scan = read(&bytes).unwrap();
                let c = &scan.channels[0];
                assert_eq!((c.points(), c.value_scale, c.unit.as_deref()), ((2, 3), Some(1e-9), Some("nm")));
                assert_eq!(c.integer, matches!(kind, NcType::Byte | NcType::Short | NcType::Int));
                assert_eq!(c.pixel_size, Some((2e-9, 2e-9)));
                let meta = |k: &str| scan.metadata.iter().find(|(key, _)| key == k).map(|(_, v)| v.clone());
                assert_eq!(meta("operator").as_deref(), Some("Ada"));
                assert_eq!(meta("instrument").as_deref(), Some("{\"name\":\"AFM\"}"));
                assert_eq!(meta("periodic").as_deref(), Some("yes"));
                let map = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
                assert_eq!(map.values.dim(), (3, 2));
                assert_eq!((map.values[[0, 1]], map.values[[2, 0]], map.values[[2, 1]]), (10.0, 2.0, 12.0));
            }
        }
    }

    #[test]
    fn scale_factor_offset_and_fill_values_apply_and_y_x_order_is_row_major() {
        let data: Vec<u8> = [1i16, -1, 3, 4, 5, 6].iter().flat_map(|v| v.to_be_bytes()).collect();
        let attrs = vec![
            ("scale_factor", Attr::Doubles(vec![0.5])),
            ("add_offset", Attr::Doubles(vec![1.0])),
            ("_FillValue", Attr::Ints(vec![-1])),
        ];
        let bytes = st_like(2, NcType::Short, data, attrs);
        let scan = read(&bytes).unwrap();
        assert!(!scan.channels[0].integer);
        let map = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        // Stored x slow: (x 0: 1 -1 3), (x 1: 4 5 6).
        assert_eq!((map.values[[0, 0]], map.values[[2, 1]]), (1.5, 4.0));
        assert!(map.values[[1, 0]].is_nan());
        // heights(y, x): rows as stored.
        let vars = [VarOut {
            name: "heights",
            dims: vec![1, 0],
            attrs: Vec::new(),
            kind: NcType::Double,
            data: doubles(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]),
        }];
        let bytes = encode(1, 0, &[("x", 2), ("y", 3)], &[], &vars);
        let scan = read(&bytes).unwrap();
        let c = &scan.channels[0];
        assert_eq!((c.points(), c.value_scale, c.unit.as_deref(), c.pixel_size), ((2, 3), None, None, None));
        assert!(!scan.warnings.is_empty());
        let map = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!((map.values[[0, 1]], map.values[[2, 0]]), (2.0, 5.0));
    }

    #[test]
    fn a_scale_factor_of_zero_or_not_finite_and_an_offset_not_finite_are_refused() {
        let data: Vec<u8> = [1i16, 2, 3, 4, 5, 6].iter().flat_map(|v| v.to_be_bytes()).collect();
        for (name, attr) in [
            ("scale_factor", Attr::Doubles(vec![0.0])),
            ("scale_factor", Attr::Doubles(vec![f64::NAN])),
            ("scale_factor", Attr::Text("inf".into())),
            ("add_offset", Attr::Doubles(vec![f64::INFINITY])),
        ] {
            let e = read(&st_like(2, NcType::Short, data.clone(), vec![(name, attr)])).unwrap_err().to_string();
            assert!(e.contains(name) && e.contains("NetCDF"), "{e}");
        }
        // A negative scale factor is a scale.
        let bytes = st_like(2, NcType::Short, data, vec![("scale_factor", Attr::Doubles(vec![-2.0]))]);
        let map = read(&bytes).unwrap().into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(map.values[[0, 0]], -2.0);
    }

    #[test]
    fn the_mask_variable_marks_holes() {
        let mask = VarOut {
            name: "mask",
            dims: vec![0, 1],
            attrs: Vec::new(),
            kind: NcType::Byte,
            data: vec![0, 0, 1, 0, 0, 0],
        };
        let heights = VarOut {
            name: "heights",
            dims: vec![0, 1],
            attrs: Vec::new(),
            kind: NcType::Double,
            data: doubles(&[1.0; 6]),
        };
        let bytes = encode(2, 0, &[("x", 2), ("y", 3)], &[], &[heights, mask]);
        let map = read(&bytes).unwrap().into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert!(map.values[[2, 0]].is_nan());
        assert_eq!(map.values.iter().filter(|v| v.is_nan()).count(), 1);
    }

    #[test]
    fn heights_along_the_record_dimension_are_gathered_from_the_records() {
        // heights(x, y) with x the record dimension, stored x slow: 10 x + y.
        let rows = |x: usize| doubles(&[10.0 * x as f64, 10.0 * x as f64 + 1.0, 10.0 * x as f64 + 2.0]);
        let heights =
            |data| VarOut { name: "heights", dims: vec![0, 1], attrs: Vec::new(), kind: NcType::Double, data };
        let alone = encode(2, 2, &[("x", 0), ("y", 3)], &[], &[heights([rows(0), rows(1)].concat())]);
        // With a second record variable (a short per record, padded to 4),
        // the records interleave: heights of x 0, t of x 0, heights of x 1...
        let mut interleaved = encode(
            1,
            2,
            &[("x", 0), ("y", 3)],
            &[],
            &[
                heights(vec![0; 24]),
                VarOut { name: "t", dims: vec![0], attrs: Vec::new(), kind: NcType::Short, data: vec![0; 4] },
            ],
        );
        // The header already gives heights and t their first records (at
        // header and header + 24); the records follow, 28 bytes each.
        let header = interleaved.len() - 28;
        interleaved.truncate(header);
        for x in 0..2 {
            interleaved.extend_from_slice(&rows(x));
            interleaved.extend_from_slice(&[0, 7, 0, 0]);
        }
        for bytes in [alone, interleaved] {
            let scan = read(&bytes).unwrap();
            assert_eq!(scan.channels[0].points(), (2, 3));
            let map = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
            assert_eq!((map.values[[0, 1]], map.values[[2, 0]], map.values[[2, 1]]), (10.0, 2.0, 12.0));
        }
    }

    #[test]
    fn other_netcdf_files_are_refused_by_what_they_are() {
        let vars = [VarOut { name: "H", dims: vec![0], attrs: Vec::new(), kind: NcType::Float, data: vec![0; 8] }];
        let e = read(&encode(1, 0, &[("dimx", 2)], &[], &vars)).unwrap_err();
        assert!(matches!(e, ReadProblem::Unsupported(_)) && e.to_string().contains("variables are H"), "{e}");
        let vars = [
            VarOut { name: "x", dims: vec![0], attrs: Vec::new(), kind: NcType::Double, data: doubles(&[0.0, 1.0]) },
            VarOut {
                name: "heights",
                dims: vec![0],
                attrs: Vec::new(),
                kind: NcType::Double,
                data: doubles(&[0.0, 1.0]),
            },
        ];
        let e = read(&encode(2, 0, &[("n", 2)], &[], &vars)).unwrap_err();
        assert!(e.to_string().contains("nonuniform"), "{e}");
        let e = read(b"CDF\x05\0\0\0\0").unwrap_err();
        assert!(e.to_string().contains("CDF-5"), "{e}");
    }

    #[test]
    fn every_truncation_is_an_error() {
        let heights = Array2::from_shape_fn((2, 3), |(i, j)| (i + j) as f64);
        let mut buf = Vec::new();
        write_netcdf(&mut buf, &heights, 1.0, 1.0).unwrap();
        // The reader needs the header and the heights; the coordinate
        // variables after them are not read.
        let heights_end = buf.len() - 3 * 8 - 2 * 8;
        let scan = read(&buf[..heights_end]);
        assert!(scan.is_ok());
        for n in 0..heights_end {
            assert!(read(&buf[..n]).is_err(), "prefix of {n} bytes");
        }
        let e = read(&buf[..heights_end - 1]).unwrap_err().to_string();
        assert!(e.contains("variable 'heights'") && e.contains("truncated"), "{e}");
    }

    #[test]
    fn damaged_headers_are_named() {
        let heights = Array2::from_shape_fn((2, 3), |(i, j)| (i + j) as f64);
        let mut buf = Vec::new();
        write_netcdf(&mut buf, &heights, 1.0, 1.0).unwrap();
        let mut bad = buf.clone();
        bad[8..12].copy_from_slice(&7u32.to_be_bytes());
        let e = read(&bad).unwrap_err().to_string();
        assert!(e.contains("byte 8 should start the list of dimensions"), "{e}");
        let mut bad = buf.clone();
        bad[12..16].copy_from_slice(&0x4000_0000u32.to_be_bytes());
        let e = read(&bad).unwrap_err().to_string();
        assert!(e.contains("1073741824 dimensions at byte 12"), "{e}");
    }

    #[test]
    fn detection_is_by_the_magic() {
        assert!(sniff(b"CDF\x01\0\0\0\0") && sniff(b"CDF\x02") && sniff(b"CDF\x05"));
        for other in [&b"CDF\x03"[..], b"\x89HDF\r\n\x1a\n", b"II*\0", b"aISO-1.0", b"CDF"] {
            assert!(!sniff(other));
        }
    }

    #[test]
    fn damaged_bytes_never_panic() {
        let heights = Array2::from_shape_fn((2, 3), |(i, j)| (i + j) as f64);
        let mut written = Vec::new();
        write_netcdf(&mut written, &heights, 1.0, 1.0).unwrap();
        damaged_copies(&written, 3000, |b| read_every_channel(b, read));
        let attrs = vec![("scale_factor", Attr::Doubles(vec![2.0])), ("_FillValue", Attr::Ints(vec![7]))];
        let file = st_like(2, NcType::Int, (0..6i32).flat_map(|v| v.to_be_bytes()).collect(), attrs);
        damaged_copies(&file, 3000, |b| read_every_channel(b, read));
        // Heights and a mask along the record dimension: their records
        // interleave (24 bytes of heights, 3 of mask and 1 of padding).
        let var = |name, kind, data| VarOut { name, dims: vec![0, 1], attrs: Vec::new(), kind, data };
        let mut records = encode(
            1,
            2,
            &[("x", 0), ("y", 3)],
            &[],
            &[var("heights", NcType::Double, vec![0; 24]), var("mask", NcType::Byte, vec![0; 4])],
        );
        records.truncate(records.len() - 28);
        for x in 0..2 {
            records.extend_from_slice(&doubles(&[1.0, 2.0, 3.0]));
            records.extend_from_slice(&[0, x, 0, 0]);
        }
        for bytes in [&written, &file, &records] {
            let scan = read(bytes).unwrap();
            assert!(scan.into_map(None, SampleSource::Bytes(bytes)).is_ok());
        }
        damaged_copies(&records, 3000, |b| read_every_channel(b, read));
    }
}
