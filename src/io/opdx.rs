//! Bruker Dektak OPDx (Vision64, Dektak XT stylus profilometers): the magic
//! `VCA DATA 01 00 00 55`, then a tree of named items, little-endian.
//!
//! An item is a name (u32 length, then the bytes), a type byte and its value:
//! booleans (01), integers (04/05 16-bit, 06/07 32-bit, 0A/0B 64-bit),
//! floats (0C, 0D), strings (12: a variable length, then the bytes),
//! quantities (13: value f64, unit name, unit symbol), units (18: name,
//! symbol, value, 12 more bytes), time stamps (15: 9 bytes), string lists
//! (42), type ids (0E), double arrays (40), positions (7C), matrices (00 and
//! 45: width and height u32, then float32) and containers (7D, 46, 47) whose
//! items end at their length or at a terminator (7F). A variable length is
//! a byte giving its width (1, 2 or 4), then the length. The file ends with a
//! terminator.
//!
//! Profiles: `/1D_Data/<name>/Array` (five bytes, then float64 values) times
//! `DataScale` (a quantity whose symbol is the height unit), over `Extent`
//! (from the first to the last point; else the scan length of the
//! measurement settings). Maps: `/2D_Data/<name>/Matrix` (rows top first, x
//! fastest) times `DataScale`, over `Dimension2Extent` (x) and
//! `Dimension1Extent` (y), each from the first to the last point; NaN is
//! undefined. `/MetaData/PrimaryData2D` names the map listed first.

use std::collections::HashMap;

use super::binary::{Cursor, Endian, MAX_POINTS, Sample, grid_size, latin1_or_utf8};
use super::{Channel, Format, Quantity, ReadProblem, Scan};
use crate::units::length_unit_factor;

const MAGIC: &[u8] = b"VCA DATA\x01\x00\x00\x55";
/// Bytes before the values of a profile's double array.
const ARRAY_PREFIX: usize = 5;
/// Containers nested deeper than this are taken as damage.
const MAX_DEPTH: usize = 32;
/// Item paths longer than this (real ones are below 100 bytes) are not
/// kept: their items are read past, and their paths never made.
const MAX_PATH: usize = 1024;

/// True for a Dektak OPDx file.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Opdx, message: message.into() }
}

/// The value of an item, as far as it is needed.
#[derive(Clone, Debug, PartialEq)]
enum Value {
    Bool(bool),
    Int(i128),
    Float(f64),
    Text(String),
    /// A quantity or a unit: a value and the unit's symbol.
    Quantity(f64, String),
    List(Vec<String>),
    /// The bytes of a double array in the file.
    DoubleArray {
        offset: usize,
        len: usize,
    },
    /// The float32 samples of a matrix in the file.
    Matrix {
        offset: usize,
        len: usize,
        nx: u32,
        ny: u32,
    },
    /// Time stamps, type ids, positions: not read.
    Skipped,
}

/// A stretch of the file being read: an item list of the file or a
/// container, every read checked against its end.
struct Span<'a> {
    bytes: &'a [u8],
    pos: usize,
    end: usize,
}

impl<'a> Span<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], ReadProblem> {
        if n > self.end - self.pos {
            let inside = if self.end == self.bytes.len() {
                format!("the file ends at byte {}: truncated?", self.end)
            } else {
                format!("its container ends at byte {}", self.end)
            };
            return Err(bad(format!("{what} at byte {} needs {n} bytes, but {inside}", self.pos)));
        }
        let out = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }
    fn u8(&mut self, what: &str) -> Result<u8, ReadProblem> {
        Ok(self.take(1, what)?[0])
    }
    fn u16(&mut self, what: &str) -> Result<u16, ReadProblem> {
        Ok(u16::from_le_bytes(self.take(2, what)?.try_into().expect("2 bytes")))
    }
    fn u32(&mut self, what: &str) -> Result<u32, ReadProblem> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().expect("4 bytes")))
    }
    fn u64(&mut self, what: &str) -> Result<u64, ReadProblem> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }
    fn f64(&mut self, what: &str) -> Result<f64, ReadProblem> {
        Ok(f64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }
    /// A name: a u32 length, then the bytes.
    fn name(&mut self, what: &str) -> Result<String, ReadProblem> {
        let n = self.u32(what)? as usize;
        Ok(latin1_or_utf8(self.take(n, what)?))
    }
    /// A variable length: its width (1, 2 or 4 bytes), then the length.
    fn varlen(&mut self, what: &str) -> Result<usize, ReadProblem> {
        let at = self.pos;
        Ok(match self.u8(what)? {
            1 => usize::from(self.u8(what)?),
            2 => usize::from(self.u16(what)?),
            4 => self.u32(what)? as usize,
            w => return Err(bad(format!("{what}: a length of width {w} at byte {at} (1, 2 or 4 expected)"))),
        })
    }
    /// The next `n` bytes as a span of their own.
    fn sub(&mut self, n: usize, what: &str) -> Result<Span<'a>, ReadProblem> {
        let start = self.pos;
        self.take(n, what)?;
        Ok(Span { bytes: self.bytes, pos: start, end: start + n })
    }
    /// A variable length and the bytes it counts.
    fn structured(&mut self, what: &str) -> Result<Span<'a>, ReadProblem> {
        let n = self.varlen(what)?;
        self.sub(n, what)
    }
}

/// The items of a file, by path (`/MetaData/DataKind`), in file order.
struct Tree {
    items: Vec<(String, Value)>,
    index: HashMap<String, usize>,
}

impl Tree {
    fn get(&self, path: &str) -> Option<&Value> {
        self.index.get(path).map(|&i| &self.items[i].1)
    }
    fn text(&self, path: &str) -> Option<&str> {
        match self.get(path) {
            Some(Value::Text(s)) => Some(s),
            _ => None,
        }
    }
    fn int(&self, path: &str) -> Option<i128> {
        match self.get(path) {
            Some(Value::Int(i)) => Some(*i),
            _ => None,
        }
    }
    fn quantity(&self, path: &str) -> Option<(f64, &str)> {
        match self.get(path) {
            Some(Value::Quantity(v, s)) => Some((*v, s.as_str())),
            _ => None,
        }
    }
}

/// Reads the items of `span` (a container at `path`, or the file); `path`
/// is `None` for a container whose path is longer than [`MAX_PATH`], whose
/// items are read but not kept.
fn items(span: &mut Span, path: Option<&str>, depth: usize, out: &mut Vec<(String, Value)>) -> Result<(), ReadProblem> {
    let shown = path.map_or_else(|| format!("(a path of more than {MAX_PATH} bytes)"), str::to_string);
    if depth > MAX_DEPTH {
        return Err(bad(format!("containers nested more than {MAX_DEPTH} deep at '{shown}' (a damaged file?)")));
    }
    let top = depth == 0;
    loop {
        if span.pos == span.end {
            if top {
                return Err(bad(format!("the file ends at byte {} before its end marker: truncated?", span.end)));
            }
            return Ok(());
        }
        let at = span.pos;
        let name = span.name(&format!("the name of an item in '{shown}/'"))?;
        let item = path.filter(|p| p.len() + 1 + name.len() <= MAX_PATH).map(|p| format!("{p}/{name}"));
        let what = match &item {
            Some(item) => format!("item '{item}' (from byte {at})"),
            None => format!("an item in '{shown}/' (from byte {at})"),
        };
        let kind = span.u8(&what)?;
        let value = match kind {
            0x01 => Value::Bool(span.u8(&what)? != 0),
            0x04 => Value::Int(i128::from(span.u16(&what)? as i16)),
            0x05 => Value::Int(i128::from(span.u16(&what)?)),
            0x06 => Value::Int(i128::from(span.u32(&what)? as i32)),
            0x07 => Value::Int(i128::from(span.u32(&what)?)),
            0x0A => Value::Int(i128::from(span.u64(&what)? as i64)),
            0x0B => Value::Int(i128::from(span.u64(&what)?)),
            0x0C => Value::Float(f64::from(f32::from_bits(span.u32(&what)?))),
            0x0D => Value::Float(span.f64(&what)?),
            0x12 => {
                let mut s = span.structured(&what)?;
                let n = s.end - s.pos;
                Value::Text(latin1_or_utf8(s.take(n, &what)?))
            }
            0x13 => {
                let mut s = span.structured(&what)?;
                let value = s.f64(&what)?;
                let _unit = s.name(&what)?;
                Value::Quantity(value, s.name(&what)?)
            }
            0x18 => {
                let mut s = span.structured(&what)?;
                let _unit = s.name(&what)?;
                let symbol = s.name(&what)?;
                Value::Quantity(s.f64(&what)?, symbol)
            }
            0x15 => {
                span.take(9, &what)?;
                Value::Skipped
            }
            0x7F => {
                // The end of the list; what follows in the container (a few
                // 0xFF bytes) is not read.
                span.pos = span.end;
                return Ok(());
            }
            0x7D | 0x46 | 0x47 => {
                let mut s = span.structured(&what)?;
                items(&mut s, item.as_deref(), depth + 1, out)?;
                continue;
            }
            0x40 => {
                let _type = span.name(&what)?;
                let s = span.structured(&what)?;
                Value::DoubleArray { offset: s.pos, len: s.end - s.pos }
            }
            0x42 => {
                let _type = span.name(&what)?;
                let mut s = span.structured(&what)?;
                let mut list = Vec::new();
                while s.pos < s.end {
                    list.push(s.name(&what)?);
                }
                Value::List(list)
            }
            0x0E | 0x7C => {
                let _type = span.name(&what)?;
                span.structured(&what)?;
                Value::Skipped
            }
            0x00 | 0x45 => {
                let _type = span.name(&what)?;
                if kind == 0x00 {
                    let _zero = span.u32(&what)?;
                    let _writer = span.name(&what)?;
                }
                let len = span.varlen(&what)?;
                let mut s = span.sub(len, &what)?;
                let ny = s.u32(&what)?;
                let nx = s.u32(&what)?;
                Value::Matrix { offset: s.pos, len: s.end - s.pos, nx, ny }
            }
            k => return Err(bad(format!("{what}: unknown item type 0x{k:02X} at byte {}", span.pos - 1))),
        };
        if let Some(item) = item {
            out.push((item, value));
        }
    }
}

fn tree(bytes: &[u8]) -> Result<Tree, ReadProblem> {
    if !bytes.starts_with(MAGIC) {
        return Err(bad("the file does not start with 'VCA DATA'"));
    }
    let mut span = Span { bytes, pos: MAGIC.len(), end: bytes.len() };
    let mut items_ = Vec::new();
    items(&mut span, Some(""), 0, &mut items_)?;
    let mut index = HashMap::new();
    for (i, (path, _)) in items_.iter().enumerate() {
        index.entry(path.clone()).or_insert(i);
    }
    Ok(Tree { items: items_, index })
}

/// What a scale's unit makes of the values.
fn unit_of(symbol: &str) -> (Quantity, Option<f64>, Option<String>) {
    let symbol = symbol.trim();
    if symbol.is_empty() {
        return (Quantity::Length, None, None);
    }
    match length_unit_factor(symbol) {
        Some(f) => (Quantity::Length, Some(f), Some(symbol.to_string())),
        None => (Quantity::Other, None, Some(symbol.to_string())),
    }
}

/// The spacing of `n` points over an extent from the first to the last.
fn spacing(extent: Option<(f64, &str)>, n: usize) -> Option<f64> {
    let (v, symbol) = extent?;
    let d = v.abs() * length_unit_factor(symbol.trim())? / (n.max(2) - 1) as f64;
    (d.is_finite() && d > 0.0).then_some(d)
}

/// Reads an OPDx file: every profile and map a channel.
pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    let tree = tree(bytes)?;
    let mut scan = Scan::new(Format::Opdx);
    for (path, value) in &tree.items {
        let Some(key) = path.strip_prefix("/MetaData/") else { continue };
        let v = match value {
            Value::Bool(b) => b.to_string(),
            Value::Int(i) => i.to_string(),
            Value::Float(f) => f.to_string(),
            Value::Text(s) => s.chars().take(1000).collect(),
            Value::Quantity(v, s) => format!("{v} {s}").trim().to_string(),
            Value::List(l) => l.join(", "),
            _ => continue,
        };
        if !v.is_empty() && scan.metadata.len() < 1000 {
            scan.metadata.push((key.to_string(), v));
        }
    }
    let mut maps = Vec::new();
    let mut profiles = Vec::new();
    for (path, value) in &tree.items {
        if let (Some(rest), Value::Matrix { .. }) = (path.strip_prefix("/2D_Data/"), value)
            && let Some((name, "Matrix")) = rest.split_once('/')
            && !maps.iter().any(|m| m == name)
        {
            maps.push(name.to_string());
        }
        if let (Some(rest), Value::DoubleArray { .. }) = (path.strip_prefix("/1D_Data/"), value)
            && let Some((name, "Array")) = rest.split_once('/')
            && !profiles.iter().any(|m| m == name)
        {
            profiles.push(name.to_string());
        }
    }
    if let Some(primary) = tree.text("/MetaData/PrimaryData2D")
        && let Some(i) = maps.iter().position(|m| m == primary)
    {
        let p = maps.remove(i);
        maps.insert(0, p);
    }
    let mut channels = Vec::new();
    for name in &maps {
        channels.push(map_channel(bytes, &tree, name, &mut scan)?);
    }
    let mut lines = Vec::new();
    for name in &profiles {
        lines.push(profile_channel(bytes, &tree, name, &mut scan)?);
    }
    if tree.text("/MetaData/DataKind") == Some("Surface Profile") {
        lines.append(&mut channels);
        channels = lines;
    } else {
        channels.append(&mut lines);
    }
    if channels.is_empty() {
        return Err(ReadProblem::NoData(format!(
            "the Dektak OPDx file (data kind '{}') holds no profile (1D_Data) and no map (2D_Data)",
            tree.text("/MetaData/DataKind").unwrap_or("not given")
        )));
    }
    scan.channels = channels;
    Ok(scan)
}

/// The height scale of the channel at `prefix`: value per stored value and
/// what the unit makes of them.
fn data_scale(tree: &Tree, prefix: &str, scan: &mut Scan) -> (f64, Quantity, Option<f64>, Option<String>) {
    match tree.quantity(&format!("{prefix}/DataScale")) {
        Some((v, symbol)) if v.is_finite() && v != 0.0 => {
            let (q, f, u) = unit_of(symbol);
            (v, q, f, u)
        }
        other => {
            scan.warnings.push(match other {
                Some((v, _)) => format!("{prefix}/DataScale is {v}: the values are as stored, in unknown units"),
                None => format!("{prefix} has no DataScale: the values are as stored, in unknown units"),
            });
            (1.0, Quantity::Length, None, None)
        }
    }
}

fn map_channel(bytes: &[u8], tree: &Tree, name: &str, scan: &mut Scan) -> Result<Channel, ReadProblem> {
    let prefix = format!("/2D_Data/{name}");
    let Some(&Value::Matrix { offset, len, nx, ny }) = tree.get(&format!("{prefix}/Matrix")) else {
        return Err(bad(format!("{prefix}/Matrix appears twice, first not as a matrix")));
    };
    let what = format!("{prefix}/Matrix (byte {offset})");
    let (nx, ny) = grid_size(Format::Opdx, i64::from(nx), i64::from(ny), MAX_POINTS, &what)?;
    let need = nx * ny * 4;
    if len < need {
        return Err(bad(format!("{what}: {nx} x {ny} float32 need {need} bytes, the matrix holds {len}")));
    }
    if len > need {
        scan.warnings.push(format!("{what}: {} bytes after the {nx} x {ny} values are not read", len - need));
    }
    let mut c = Cursor::new(bytes, Format::Opdx);
    c.seek(offset)?;
    let raw = c.raw_samples(nx, ny, Sample::F32, Endian::Little, &what)?;
    let (scale, quantity, value_scale, unit) = data_scale(tree, &prefix, scan);
    let dx = spacing(tree.quantity(&format!("{prefix}/Dimension2Extent")), nx);
    let dy = spacing(tree.quantity(&format!("{prefix}/Dimension1Extent")), ny).or(if ny == 1 { dx } else { None });
    let pixel_size = dx.zip(dy);
    if pixel_size.is_none() {
        scan.warnings.push(format!("{prefix}: no length extents (Dimension1Extent, Dimension2Extent): no pixel size"));
    }
    scan.notes.push(format!(
        "map '{name}': {nx} x {ny} float32{}",
        tree.text(&format!("{prefix}/DataKind")).map(|k| format!(", data kind {k}")).unwrap_or_default()
    ));
    Ok(Channel {
        value_scale,
        pixel_size,
        integer: false,
        quantity,
        unit,
        ..Channel::raw(name, raw.scaled(scale, 0.0))
    })
}

fn profile_channel(bytes: &[u8], tree: &Tree, name: &str, scan: &mut Scan) -> Result<Channel, ReadProblem> {
    let prefix = format!("/1D_Data/{name}");
    let Some(&Value::DoubleArray { offset, len }) = tree.get(&format!("{prefix}/Array")) else {
        return Err(bad(format!("{prefix}/Array appears twice, first not as an array")));
    };
    let what = format!("{prefix}/Array (byte {offset})");
    if len < ARRAY_PREFIX + 8 || !(len - ARRAY_PREFIX).is_multiple_of(8) {
        return Err(bad(format!("{what}: {len} bytes are not {ARRAY_PREFIX} bytes and float64 values")));
    }
    let n = (len - ARRAY_PREFIX) / 8;
    if let Some(stated) = tree.int(&format!("{prefix}/NumPoints"))
        && stated != n as i128
    {
        return Err(bad(format!("{prefix}/NumPoints is {stated}, the array holds {n} values")));
    }
    let mut c = Cursor::new(bytes, Format::Opdx);
    c.seek(offset + ARRAY_PREFIX)?;
    let raw = c.raw_samples(n, 1, Sample::F64, Endian::Little, &what)?;
    let (scale, quantity, value_scale, unit) = data_scale(tree, &prefix, scan);
    let extent = tree
        .quantity(&format!("{prefix}/Extent"))
        .or_else(|| tree.quantity("/MetaData/MeasurementSettings/ScanLength"));
    let dx = spacing(extent, n);
    if dx.is_none() {
        scan.warnings.push(format!("{prefix}: no length Extent: no point spacing"));
    }
    scan.notes.push(format!(
        "profile '{name}': {n} float64 points{}",
        tree.text(&format!("{prefix}/DataKind")).map(|k| format!(", data kind {k}")).unwrap_or_default()
    ));
    Ok(Channel {
        value_scale,
        pixel_size: dx.map(|d| (d, d)),
        integer: false,
        quantity,
        unit,
        ..Channel::raw(name, raw.scaled(scale, 0.0))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{damaged_copies, read_every_channel};

    fn name(s: &str) -> Vec<u8> {
        let mut b = (s.len() as u32).to_le_bytes().to_vec();
        b.extend(s.as_bytes());
        b
    }

    /// A variable length of width 1, 2 or 4 (the smallest that fits).
    fn varlen(n: usize) -> Vec<u8> {
        if n < 256 {
            vec![1, n as u8]
        } else if n < 65536 {
            let mut b = vec![2];
            b.extend((n as u16).to_le_bytes());
            b
        } else {
            let mut b = vec![4];
            b.extend((n as u32).to_le_bytes());
            b
        }
    }

    fn terminator() -> Vec<u8> {
        let mut b = name("");
        b.extend([0x7f, 0xff, 0xff]);
        b
    }

    fn item(n: &str, kind: u8, value: &[u8]) -> Vec<u8> {
        let mut b = name(n);
        b.push(kind);
        b.extend(value);
        b
    }

    fn container(n: &str, items: &[Vec<u8>]) -> Vec<u8> {
        let mut content: Vec<u8> = items.concat();
        content.extend(terminator());
        let mut v = varlen(content.len());
        v.extend(content);
        item(n, 0x7d, &v)
    }

    fn string(n: &str, s: &str) -> Vec<u8> {
        let mut v = varlen(s.len());
        v.extend(s.as_bytes());
        item(n, 0x12, &v)
    }

    fn quantity(n: &str, value: f64, symbol: &str) -> Vec<u8> {
        let mut content = value.to_le_bytes().to_vec();
        content.extend(name("Unit"));
        content.extend(name(symbol));
        let mut v = varlen(content.len());
        v.extend(content);
        item(n, 0x13, &v)
    }

    fn unit(n: &str, value: f64, symbol: &str) -> Vec<u8> {
        let mut content = name("Unit");
        content.extend(name(symbol));
        content.extend(value.to_le_bytes());
        content.extend([0u8; 12]);
        let mut v = varlen(content.len());
        v.extend(content);
        item(n, 0x18, &v)
    }

    fn matrix(n: &str, anonymous: bool, nx: usize, ny: usize, values: &[f32]) -> Vec<u8> {
        let mut v = name("Matrix<float>");
        if !anonymous {
            v.extend(0u32.to_le_bytes());
            v.extend(name("WykoData.dll"));
        }
        let mut content = (ny as u32).to_le_bytes().to_vec();
        content.extend((nx as u32).to_le_bytes());
        for x in values {
            content.extend(x.to_le_bytes());
        }
        v.extend(varlen(content.len()));
        v.extend(content);
        item(n, if anonymous { 0x45 } else { 0x00 }, &v)
    }

    fn double_array(n: &str, values: &[f64]) -> Vec<u8> {
        let mut v = name("DoubleArray");
        let mut content = vec![4u8];
        content.extend(((values.len() * 8) as u32).to_le_bytes());
        for x in values {
            content.extend(x.to_le_bytes());
        }
        v.extend(varlen(content.len()));
        v.extend(content);
        item(n, 0x40, &v)
    }

    fn string_list(n: &str, list: &[&str]) -> Vec<u8> {
        let mut v = name("StringList");
        let content: Vec<u8> = list.iter().flat_map(|s| name(s)).collect();
        v.extend(varlen(content.len()));
        v.extend(content);
        item(n, 0x42, &v)
    }

    fn file(items: &[Vec<u8>]) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend(items.concat());
        out.extend(terminator());
        out
    }

    fn map_2d(n: &str, anonymous: bool, values: &[f32], scale: f64) -> Vec<u8> {
        container(
            n,
            &[
                string("DataKind", "Height"),
                item("Dimension1Points", 0x07, &2u32.to_le_bytes()),
                item("Dimension2Points", 0x07, &3u32.to_le_bytes()),
                quantity("Dimension1Extent", 1.0, "\u{b5}m"),
                quantity("Dimension2Extent", 4.0, "\u{b5}m"),
                quantity("DataScale", scale, "nm"),
                item("PositionFunction", 0x7c, &[name("Pos").as_slice(), &varlen(3), &[1, 2, 3]].concat()),
                matrix("Matrix", anonymous, 3, 2, values),
            ],
        )
    }

    fn maps_file(anonymous: bool) -> Vec<u8> {
        let first: Vec<f32> = (0..6).map(|k| k as f32).collect();
        let mut second = first.clone();
        second[4] = f32::NAN;
        file(&[
            container(
                "2D_Data",
                &[map_2d("Intensity", anonymous, &first, 1.0), map_2d("Height", anonymous, &second, 2.0)],
            ),
            container(
                "MetaData",
                &[
                    string("DataKind", "Surface Height"),
                    string("PrimaryData2D", "Height"),
                    item("TimeStamp", 0x15, &[9; 9]),
                    item("Flag", 0x01, &[1]),
                    item("Short", 0x04, &(-3i16).to_le_bytes()),
                    item("Big", 0x0b, &7u64.to_le_bytes()),
                    item("Gain", 0x0d, &0.5f64.to_le_bytes()),
                    item("Id", 0x0e, &[name("TypeId").as_slice(), &varlen(2), &[0, 1]].concat()),
                    container("MeasurementSettings", &[string("InstrumentName", "Dektak Profiler")]),
                    container("2D_Channels", &[string_list("Height", &["Height", "Intensity"])]),
                ],
            ),
        ])
    }

    #[test]
    fn maps_read_scaled_with_the_primary_first_in_both_matrix_kinds() {
        for anonymous in [false, true] {
            let bytes = maps_file(anonymous);
            let scan = read(&bytes).unwrap();
            let names: Vec<&str> = scan.channels.iter().map(|c| c.name.as_str()).collect();
            assert_eq!(names, ["Height", "Intensity"]);
            let get = |k: &str| scan.metadata.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
            assert_eq!(get("MeasurementSettings/InstrumentName").as_deref(), Some("Dektak Profiler"));
            assert_eq!(get("Short").as_deref(), Some("-3"));
            assert_eq!(get("2D_Channels/Height").as_deref(), Some("Height, Intensity"));
            let m = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
            assert_eq!(m.channel, "Height");
            assert_eq!(m.values.dim(), (2, 3));
            assert_eq!((m.values[[0, 2]], m.values[[1, 0]]), (4.0, 6.0));
            assert!(m.values[[1, 1]].is_nan());
            assert_eq!((m.height_scale, m.unit.as_deref()), (Some(1e-9), Some("nm")));
            let (dx, dy) = m.pixel_size.unwrap();
            assert!((dx - 2e-6).abs() < 1e-18 && (dy - 1e-6).abs() < 1e-18, "{dx} {dy}");
        }
    }

    #[test]
    fn profiles_read_scaled_over_their_extent() {
        let values = [1.0, -2.0, 3.5, 0.0, 8.0];
        let bytes = file(&[
            container(
                "1D_Data",
                &[container(
                    "Raw",
                    &[
                        string("DataKind", "Raw"),
                        item("NumPoints", 0x0b, &5u64.to_le_bytes()),
                        unit("DataScale", 1e-3, "\u{b5}m"),
                        quantity("Extent", 2.0, "mm"),
                        double_array("Array", &values),
                    ],
                )],
            ),
            container("MetaData", &[string("DataKind", "Surface Profile")]),
        ]);
        let m = read(&bytes).unwrap().into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(m.values.dim(), (1, 5));
        assert!(m.is_profile());
        assert!((m.values[[0, 2]] - 3.5e-3).abs() < 1e-15);
        assert_eq!((m.height_scale, m.unit.as_deref()), (Some(1e-6), Some("\u{b5}m")));
        assert_eq!(m.pixel_size, Some((0.5e-3, 0.5e-3)));
        // The scan length of the settings when the profile has no extent,
        // and no scale stated.
        let bytes = file(&[
            container("1D_Data", &[container("Raw", &[double_array("Array", &values)])]),
            container("MetaData", &[container("MeasurementSettings", &[quantity("ScanLength", 40.0, "um")])]),
        ]);
        let scan = read(&bytes).unwrap();
        assert!(scan.warnings.iter().any(|w| w.contains("no DataScale")), "{:?}", scan.warnings);
        let m = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(m.height_scale, None);
        let (dx, dy) = m.pixel_size.unwrap();
        assert!((dx - 10e-6).abs() < 1e-18 && dx == dy, "{dx}");
    }

    #[test]
    fn long_items_take_four_byte_lengths() {
        let (nx, ny) = (130, 140);
        let values: Vec<f32> = (0..nx * ny).map(|k| (k % 97) as f32).collect();
        let bytes = file(&[container(
            "2D_Data",
            &[container(
                "Big",
                &[
                    quantity("DataScale", 1.0, "um"),
                    quantity("Dimension1Extent", 139.0, "um"),
                    quantity("Dimension2Extent", 129.0, "um"),
                    matrix("Matrix", false, nx, ny, &values),
                ],
            )],
        )]);
        let m = read(&bytes).unwrap().into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(m.values.dim(), (ny, nx));
        assert_eq!(m.values[[139, 129]], ((nx * ny - 1) % 97) as f64);
        let (dx, dy) = m.pixel_size.unwrap();
        assert!((dx - 1e-6).abs() < 1e-18 && (dy - 1e-6).abs() < 1e-18);
    }

    #[test]
    fn scales_in_other_units_are_not_heights() {
        let bytes = file(&[container(
            "2D_Data",
            &[container("Phase", &[quantity("DataScale", 1.0, "deg"), matrix("Matrix", false, 1, 1, &[3.0])])],
        )]);
        let scan = read(&bytes).unwrap();
        assert_eq!(scan.channels[0].quantity, Quantity::Other);
        assert_eq!(scan.channels[0].unit.as_deref(), Some("deg"));
    }

    #[test]
    fn every_prefix_of_a_file_is_an_error() {
        let bytes = maps_file(false);
        assert!(read(&bytes).is_ok());
        // The two bytes after the final end marker are not read.
        for n in 0..bytes.len() - 2 {
            assert!(read(&bytes[..n]).is_err(), "a prefix of {n} bytes read");
        }
    }

    #[test]
    fn damaged_items_are_named() {
        let bytes = file(&[item("Odd", 0x33, &[0; 8])]);
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("item '/Odd'") && e.contains("unknown item type 0x33"), "{e}");
        let bytes = file(&[container("2D_Data", &[container("H", &[matrix("Matrix", false, 3, 2, &[0.0; 5])])])]);
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("/2D_Data/H/Matrix") && e.contains("need 24 bytes"), "{e}");
        let mut bytes = file(&[string("Name", "abc")]);
        bytes[MAGIC.len() + 4 + 4 + 1] = 3;
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("item '/Name'") && e.contains("width 3"), "{e}");
        // A container longer than the file.
        let mut bytes = file(&[container("C", &[string("A", "b")])]);
        bytes[MAGIC.len() + 4 + 1 + 1 + 1] = 200;
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("item '/C'") && e.contains("truncated"), "{e}");
        let bytes = file(&[container("MetaData", &[string("DataKind", "Surface Height")])]);
        assert!(matches!(read(&bytes), Err(ReadProblem::NoData(_))));
    }

    #[test]
    fn nesting_is_bounded() {
        let mut inner = container("x", &[]);
        for _ in 0..40 {
            inner = container("x", &[inner]);
        }
        assert!(read(&file(&[inner])).unwrap_err().to_string().contains("nested"));
    }

    #[test]
    fn opdx_files_are_told_from_other_formats() {
        assert!(sniff(&maps_file(false)));
        for other in [&b"DIGITAL SURF"[..], b"\x01\x00Directory", b"VCA DATA\x01\x00\x00", b"FRTM_GLIDERV1.00"] {
            assert!(!sniff(other));
        }
    }

    #[test]
    fn items_under_an_overlong_path_are_read_past_and_not_kept() {
        // Every item would carry the 5000-byte name of its container: a
        // file of n such items would hold n times that in paths.
        let long = "x".repeat(5000);
        let bytes = file(&[
            container(&long, &[item("a", 0x01, &[1]), container("b", &[item("c", 0x01, &[0])])]),
            string("after", "kept"),
        ]);
        let tree = tree(&bytes).unwrap();
        assert!(tree.items.iter().all(|(path, _)| path.len() <= MAX_PATH), "{:?}", tree.items.len());
        assert_eq!(tree.text("/after"), Some("kept"));
        // A map under such a path is not found, and says so.
        let bytes = file(&[container("2D_Data", &[map_2d(&long, false, &[1.0; 6], 1.0)])]);
        assert!(matches!(read(&bytes), Err(ReadProblem::NoData(_))));
    }

    #[test]
    fn damaged_bytes_never_panic() {
        let bytes = maps_file(true);
        damaged_copies(&bytes, 3000, |b| read_every_channel(b, read));
    }
}
