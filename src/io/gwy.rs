//! Gwyddion native GWY: the magic `GWYP`, then one serialized object, a
//! `GwyContainer`. An object is its type name (NUL-terminated), its size
//! (u32, little-endian) and its components; a component is a name, a type
//! byte and a value: `b` bool, `c` char, `i` int32, `q` int64, `d` double,
//! `s` NUL-terminated string, `o` object, and arrays (u32 count, then the
//! items) `C`, `I`, `Q`, `D`, `S`, `O`. Numbers are little-endian.
//!
//! Read: every `GwyDataField` at a container key `/N/data` is a channel,
//! named by the string `/N/data/title`, in the order of N: `xres` x `yres`
//! doubles (`data`, the top row first), physical size `xreal` x `yreal` in
//! the `GwySIUnit` `si_unit_xy`, values in `si_unit_z` (a unit string,
//! possibly with a power-of-ten prefix; an empty or missing unit means none
//! is stated). Every `GwyDataLine` (at the top of the container, or in the
//! `data` of a `GwySpectra`) is a profile: `res` doubles over `real` in
//! `si_unit_x`, values in `si_unit_y`. The strings of `/N/meta` containers
//! are the metadata. Masks (`/N/mask`) are selections in Gwyddion, not
//! undefined points: they are noted and not applied.
//!
//! Not read: graphs (curves), volume data (`GwyBrick`), XYZ data
//! (`GwySurface`), curve maps; Gwyddion 1 files (`GWYO`) are refused.

use std::collections::BTreeMap;

use super::binary::{Cursor, Endian, Sample};
use super::{Channel, ChannelData, Format, Quantity, ReadProblem, Scan};
use crate::units::length_unit_factor;

const MAGIC: &[u8] = b"GWYP";
const OLD_MAGIC: &[u8] = b"GWYO";

/// Objects nested deeper than this are refused (Gwyddion nests a few).
const MAX_DEPTH: usize = 32;

/// True for a Gwyddion 2 file (and a Gwyddion 1 file, refused when read).
pub(super) fn sniff(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC) || bytes.starts_with(OLD_MAGIC)
}

/// The power-of-ten factor and base of an SI unit with an optional prefix:
/// `mV` is `(1e-3, "V")`, `Pa` is `(1, "Pa")`.
fn si_prefixed(unit: &str) -> Option<(f64, &str)> {
    const BASES: &[&str] =
        &["m", "V", "A", "N", "Hz", "s", "Pa", "W", "F", "S", "T", "C", "K", "J", "Ω", "Ohm", "g", "H", "Wb", "eV"];
    const PREFIXES: &[(&str, i32)] = &[
        ("a", -18),
        ("f", -15),
        ("p", -12),
        ("n", -9),
        ("u", -6),
        ("µ", -6),
        ("μ", -6),
        ("~", -6),
        ("m", -3),
        ("c", -2),
        ("d", -1),
        ("k", 3),
        ("M", 6),
        ("G", 9),
        ("T", 12),
    ];
    if let Some(base) = BASES.iter().find(|b| **b == unit) {
        return Some((1.0, base));
    }
    PREFIXES.iter().find_map(|&(p, e)| {
        let rest = unit.strip_prefix(p)?;
        BASES.iter().find(|b| **b == rest).map(|base| (10f64.powi(e), *base))
    })
}

/// What a unit string measures: lengths (`m`, `nm`, `µm`, `um`, `Å`...)
/// are [`Quantity::Length`] with metres per unit; other SI units with an
/// optional prefix (`V`, `mV`, `nA`, `kHz`, `Pa`) are [`Quantity::Other`]
/// with their SI factor; other units (`deg`, `Arb`) are other quantities of
/// no known factor. `A` is the ampere, as Gwyddion, Igor and Nanoscope write
/// it (`Å` is the ångström). An empty unit states nothing: a length of no
/// known scale.
pub(super) fn unit_quantity(unit: &str) -> (Quantity, Option<f64>) {
    let u = unit.trim();
    if u.is_empty() {
        return (Quantity::Length, None);
    }
    if u != "A"
        && let Some(f) = length_unit_factor(u)
    {
        return (Quantity::Length, Some(f));
    }
    match si_prefixed(u) {
        Some((f, "m")) => (Quantity::Length, Some(f)),
        Some((f, _)) => (Quantity::Other, Some(f)),
        None => (Quantity::Other, None),
    }
}

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Gwy, message: message.into() }
}

/// A component's value; arrays of numbers are where they are in the file.
#[derive(Debug)]
enum Item {
    /// A `b` or `c` component (not used by the reader).
    Byte,
    Int(i32),
    Long(i64),
    Double(f64),
    Text(String),
    Object(Object),
    /// An array of `C`, `I`, `Q` or `D` items at a byte offset.
    Numbers {
        kind: u8,
        count: usize,
        offset: usize,
    },
    /// An array of strings (skipped).
    Strings,
    Objects(Vec<Object>),
}

/// A serialized object: its type and components.
#[derive(Debug)]
struct Object {
    type_name: String,
    /// Offset of the object's type name.
    offset: usize,
    components: Vec<(String, Item)>,
}

impl Object {
    fn get(&self, name: &str) -> Option<&Item> {
        self.components.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }

    fn int(&self, name: &str) -> Option<i64> {
        match self.get(name)? {
            Item::Int(v) => Some(i64::from(*v)),
            Item::Long(v) => Some(*v),
            _ => None,
        }
    }

    fn double(&self, name: &str) -> Option<f64> {
        match self.get(name)? {
            Item::Double(v) => Some(*v),
            Item::Int(v) => Some(f64::from(*v)),
            _ => None,
        }
    }

    fn text(&self, name: &str) -> Option<&str> {
        match self.get(name)? {
            Item::Text(s) => Some(s),
            _ => None,
        }
    }

    fn object(&self, name: &str) -> Option<&Object> {
        match self.get(name)? {
            Item::Object(o) => Some(o),
            _ => None,
        }
    }

    /// The unit string of the `GwySIUnit` component `name`: empty when the
    /// component or its `unitstr` is missing.
    fn unit(&self, name: &str) -> String {
        self.object(name).and_then(|u| u.text("unitstr")).unwrap_or("").trim().to_string()
    }

    fn place(&self) -> String {
        format!("{} at byte {}", self.type_name, self.offset)
    }
}

/// A NUL-terminated string at the cursor (the NUL is consumed).
fn c_string(c: &mut Cursor<'_>, what: &str) -> Result<String, ReadProblem> {
    let start = c.pos();
    let rest = c.take(c.remaining())?;
    let n = rest.iter().position(|&b| b == 0).ok_or_else(|| {
        bad(format!("the {what} starting at byte {start} has no NUL end before byte {}: truncated?", c.len()))
    })?;
    c.seek(start + n + 1)?;
    Ok(super::binary::latin1_or_utf8(&rest[..n]))
}

/// Parses the object at the cursor, which must end by `c.len()`.
fn parse_object(bytes: &[u8], c: &mut Cursor<'_>, depth: usize) -> Result<Object, ReadProblem> {
    let offset = c.pos();
    if depth > MAX_DEPTH {
        return Err(bad(format!("objects nested more than {MAX_DEPTH} deep at byte {offset}: a damaged file?")));
    }
    let type_name = c_string(c, "object type name")?;
    let size = c.u32(Endian::Little)? as usize;
    let start = c.pos();
    let end = start.checked_add(size).filter(|&e| e <= c.len()).ok_or_else(|| {
        bad(format!(
            "the {type_name} at byte {offset} claims {size} bytes from byte {start}, past the end of its container \
             (byte {}): truncated or damaged?",
            c.len()
        ))
    })?;
    // Every read of a component stays inside the object.
    let mut inner = Cursor::new(&bytes[..end], Format::Gwy).at(start)?;
    let mut components = Vec::new();
    while inner.pos() < end {
        let name = c_string(&mut inner, &format!("component name in the {type_name} at byte {offset}"))?;
        let at = inner.pos();
        let kind = inner.u8()?;
        let item = match kind {
            b'b' | b'c' => {
                inner.u8()?;
                Item::Byte
            }
            b'i' => Item::Int(inner.i32(Endian::Little)?),
            b'q' => Item::Long(inner.i64(Endian::Little)?),
            b'd' => Item::Double(inner.f64(Endian::Little)?),
            b's' => Item::Text(c_string(&mut inner, &format!("string '{name}'"))?),
            b'o' => Item::Object(parse_object(bytes, &mut inner, depth + 1)?),
            b'C' | b'I' | b'Q' | b'D' => {
                let count = inner.u32(Endian::Little)? as usize;
                let width = match kind {
                    b'C' => 1,
                    b'I' => 4,
                    _ => 8,
                };
                let offset = inner.pos();
                let need = count.checked_mul(width).filter(|&n| n <= inner.remaining()).ok_or_else(|| {
                    bad(format!(
                        "the array '{name}' at byte {at} in the {type_name} at byte {offset} holds {count} items of \
                         {width} bytes, more than the {} bytes left in the object: truncated or damaged?",
                        inner.remaining()
                    ))
                })?;
                inner.skip(need)?;
                Item::Numbers { kind, count, offset }
            }
            b'S' => {
                let count = inner.u32(Endian::Little)? as usize;
                for _ in 0..count {
                    c_string(&mut inner, &format!("string array '{name}'"))?;
                }
                Item::Strings
            }
            b'O' => {
                let count = inner.u32(Endian::Little)? as usize;
                let mut objects = Vec::new();
                for _ in 0..count {
                    objects.push(parse_object(bytes, &mut inner, depth + 1)?);
                }
                Item::Objects(objects)
            }
            other => {
                return Err(bad(format!(
                    "component '{name}' of the {type_name} at byte {offset} has the unknown type '{}' (byte {at})",
                    char::from(other).escape_default()
                )));
            }
        };
        components.push((name, item));
    }
    c.seek(end)?;
    Ok(Object { type_name, offset, components })
}

/// The samples of a `D` array of `count` doubles in `object`.
fn samples(bytes: &[u8], object: &Object, nx: usize, ny: usize, what: &str) -> Result<super::RawSamples, ReadProblem> {
    let Some(item) = object.get("data") else {
        return Err(bad(format!("{what}: the {} has no 'data'", object.place())));
    };
    let Item::Numbers { kind: b'D', count, offset } = item else {
        return Err(bad(format!("{what}: 'data' of the {} is not an array of doubles", object.place())));
    };
    let need = nx.checked_mul(ny);
    if need != Some(*count) {
        return Err(bad(format!(
            "{what}: the {} holds {count} values in 'data', but its size is {nx} x {ny}",
            object.place()
        )));
    }
    Cursor::new(bytes, Format::Gwy).at(*offset)?.raw_samples(nx, ny, Sample::F64, Endian::Little, what)
}

/// A size field (`xres`, `res`): positive.
fn size(object: &Object, name: &str, what: &str) -> Result<usize, ReadProblem> {
    let v = object.int(name).ok_or_else(|| bad(format!("{what}: the {} has no '{name}'", object.place())))?;
    usize::try_from(v)
        .ok()
        .filter(|&n| n > 0)
        .ok_or_else(|| bad(format!("{what}: '{name}' of the {} is {v}", object.place())))
}

/// The channel of a `GwyDataField`.
fn field_channel(bytes: &[u8], f: &Object, name: String, notes: &mut Vec<String>) -> Result<Channel, ReadProblem> {
    let what = format!("data field '{name}'");
    let (nx, ny) = (size(f, "xres", &what)?, size(f, "yres", &what)?);
    let raw = samples(bytes, f, nx, ny, &what)?;
    let xy = f.unit("si_unit_xy");
    let pixel_size = match (unit_quantity(&xy), f.double("xreal"), f.double("yreal")) {
        ((Quantity::Length, Some(u)), Some(lx), Some(ly))
            if lx > 0.0 && ly > 0.0 && lx.is_finite() && ly.is_finite() =>
        {
            Some((lx * u / nx as f64, ly * u / ny as f64))
        }
        ((Quantity::Length, Some(_)), lx, ly) => {
            notes.push(format!("'{name}': xreal {lx:?} x yreal {ly:?} {xy}: pixel size not stated"));
            None
        }
        _ => {
            notes.push(format!(
                "'{name}': lateral unit '{xy}' {}: pixel size not stated",
                if xy.is_empty() { "empty" } else { "not a length" }
            ));
            None
        }
    };
    Ok(channel(name, raw, pixel_size, f.unit("si_unit_z")))
}

/// The profile of a `GwyDataLine`.
fn line_channel(bytes: &[u8], l: &Object, name: String, notes: &mut Vec<String>) -> Result<Channel, ReadProblem> {
    let what = format!("data line '{name}'");
    let n = size(l, "res", &what)?;
    let raw = samples(bytes, l, n, 1, &what)?;
    let x = l.unit("si_unit_x");
    let pixel_size = match (unit_quantity(&x), l.double("real")) {
        ((Quantity::Length, Some(u)), Some(len)) if len > 0.0 && len.is_finite() => {
            let d = len * u / n as f64;
            Some((d, d))
        }
        _ => {
            notes.push(format!("'{name}': unit '{x}' of the profile's length: point spacing not stated"));
            None
        }
    };
    Ok(channel(name, raw, pixel_size, l.unit("si_unit_y")))
}

/// A channel of doubles whose values are in `unit` (none stated where empty).
fn channel(name: String, raw: super::RawSamples, pixel_size: Option<(f64, f64)>, unit: String) -> Channel {
    let (quantity, value_scale) = unit_quantity(&unit);
    Channel {
        name,
        data: ChannelData::Raw(raw),
        value_scale,
        pixel_size,
        integer: false,
        quantity,
        unit: (!unit.is_empty()).then_some(unit),
    }
}

/// `/12/data` into `(12, "data")`.
fn numbered(key: &str) -> Option<(u64, &str)> {
    let rest = key.strip_prefix('/')?;
    let (n, tail) = rest.split_once('/')?;
    if n.is_empty() || !n.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some((n.parse().ok()?, tail))
}

pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    if bytes.starts_with(OLD_MAGIC) {
        return Err(ReadProblem::Unsupported(
            "Gwyddion 1 file (GWYO): open it in Gwyddion 2 and save it again (GWY) or export it as GSF".into(),
        ));
    }
    if !bytes.starts_with(MAGIC) {
        return Err(bad("the file does not start with 'GWYP'"));
    }
    let mut c = Cursor::new(bytes, Format::Gwy);
    c.seek(MAGIC.len())?;
    let root = parse_object(bytes, &mut c, 0)?;
    if root.type_name != "GwyContainer" {
        return Err(bad(format!("the file holds a {} at byte 4, not a GwyContainer", root.type_name)));
    }

    let mut fields: BTreeMap<u64, &Object> = BTreeMap::new();
    let mut masks = Vec::new();
    let mut others: BTreeMap<&str, usize> = BTreeMap::new();
    let mut lines = Vec::new();
    let mut metas: BTreeMap<u64, &Object> = BTreeMap::new();
    for (key, item) in &root.components {
        let Item::Object(o) = item else { continue };
        match (o.type_name.as_str(), numbered(key)) {
            ("GwyDataField", Some((n, "data"))) => {
                fields.insert(n, o);
            }
            ("GwyDataField", Some((n, "mask"))) => masks.push(n),
            ("GwyContainer", Some((n, "meta"))) => {
                metas.insert(n, o);
            }
            ("GwyDataLine", _) => lines.push((key.as_str(), None, o)),
            ("GwySpectra", _) => {
                if let Some(Item::Objects(curves)) = o.get("data") {
                    let title = o.text("title").filter(|t| !t.is_empty()).unwrap_or(key);
                    for (i, curve) in curves.iter().enumerate().filter(|(_, c)| c.type_name == "GwyDataLine") {
                        lines.push((title, Some((i, curves.len())), curve));
                    }
                }
            }
            ("GwyGraphModel", _) => *others.entry("graph").or_default() += 1,
            ("GwyBrick", _) => *others.entry("volume (GwyBrick)").or_default() += 1,
            ("GwySurface", _) => *others.entry("XYZ (GwySurface)").or_default() += 1,
            ("GwyLawn", _) => *others.entry("curve map (GwyLawn)").or_default() += 1,
            _ => {}
        }
    }

    let mut notes = vec![format!("GWY container of {} items", root.components.len())];
    let mut channels = Vec::new();
    for (&n, f) in &fields {
        let title = root.get(&format!("/{n}/data/title")).and_then(|i| match i {
            Item::Text(t) if !t.trim().is_empty() => Some(t.trim().to_string()),
            _ => None,
        });
        let name = title.unwrap_or_else(|| if fields.len() == 1 { "Default".into() } else { format!("Default ({n})") });
        channels.push(field_channel(bytes, f, name, &mut notes)?);
    }
    for (key, index, l) in lines {
        let name = match index {
            Some((i, total)) if total > 1 => format!("{key} {}", i + 1),
            _ => match root.get(&format!("{key}/title")) {
                Some(Item::Text(t)) if !t.trim().is_empty() => t.trim().to_string(),
                _ => key.to_string(),
            },
        };
        channels.push(line_channel(bytes, l, name, &mut notes)?);
    }
    if !masks.is_empty() {
        let list: Vec<String> = masks.iter().map(|n| format!("/{n}/mask")).collect();
        notes.push(format!("masks {} are Gwyddion selections, not undefined points: not applied", list.join(", ")));
    }
    for (what, n) in &others {
        notes.push(format!("{n} {what} object(s) not read"));
    }
    if channels.is_empty() {
        let held: Vec<String> = others.iter().map(|(w, n)| format!("{n} {w}")).collect();
        return Err(ReadProblem::NoData(format!(
            "the GWY file holds no image (/N/data) or profile{}",
            if held.is_empty() { String::new() } else { format!("; it holds {}", held.join(", ")) }
        )));
    }

    let mut metadata: Vec<(String, String)> = Vec::new();
    for meta in metas.values() {
        for (k, v) in &meta.components {
            if let Item::Text(v) = v
                && !metadata.iter().any(|(m, _)| m == k)
            {
                metadata.push((k.clone(), v.trim().to_string()));
            }
        }
    }
    Ok(Scan { format: Format::Gwy, channels, metadata, notes, warnings: Vec::new() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{damaged_copies, read_every_channel};

    /// A component of a test object.
    enum W<'a> {
        Int(&'a str, i32),
        Double(&'a str, f64),
        Text(&'a str, &'a str),
        Bool(&'a str, bool),
        Obj(&'a str, Vec<u8>),
        Doubles(&'a str, Vec<f64>),
        Strings(&'a str, &'a [&'a str]),
        Objects(&'a str, Vec<Vec<u8>>),
    }

    fn object(type_name: &str, components: Vec<W>) -> Vec<u8> {
        let mut body = Vec::new();
        let name = |body: &mut Vec<u8>, n: &str, t: u8| {
            body.extend_from_slice(n.as_bytes());
            body.push(0);
            body.push(t);
        };
        for c in components {
            match c {
                W::Int(n, v) => {
                    name(&mut body, n, b'i');
                    body.extend_from_slice(&v.to_le_bytes());
                }
                W::Double(n, v) => {
                    name(&mut body, n, b'd');
                    body.extend_from_slice(&v.to_le_bytes());
                }
                W::Text(n, v) => {
                    name(&mut body, n, b's');
                    body.extend_from_slice(v.as_bytes());
                    body.push(0);
                }
                W::Bool(n, v) => {
                    name(&mut body, n, b'b');
                    body.push(u8::from(v));
                }
                W::Obj(n, o) => {
                    name(&mut body, n, b'o');
                    body.extend_from_slice(&o);
                }
                W::Doubles(n, v) => {
                    name(&mut body, n, b'D');
                    body.extend_from_slice(&(v.len() as u32).to_le_bytes());
                    v.iter().for_each(|x| body.extend_from_slice(&x.to_le_bytes()));
                }
                W::Strings(n, v) => {
                    name(&mut body, n, b'S');
                    body.extend_from_slice(&(v.len() as u32).to_le_bytes());
                    for s in v {
                        body.extend_from_slice(s.as_bytes());
                        body.push(0);
                    }
                }
                W::Objects(n, v) => {
                    name(&mut body, n, b'O');
                    body.extend_from_slice(&(v.len() as u32).to_le_bytes());
                    v.iter().for_each(|o| body.extend_from_slice(o));
                }
            }
        }
        let mut out = type_name.as_bytes().to_vec();
        out.push(0);
        out.extend_from_slice(&(body.len() as u32).to_le_bytes());
        out.extend_from_slice(&body);
        out
    }

    fn unit(s: &str) -> Vec<u8> {
        object("GwySIUnit", vec![W::Text("unitstr", s)])
    }

    fn field(nx: i32, ny: i32, real: (f64, f64), xy: &str, z: &str, data: Vec<f64>) -> Vec<u8> {
        object(
            "GwyDataField",
            vec![
                W::Int("xres", nx),
                W::Int("yres", ny),
                W::Double("xreal", real.0),
                W::Double("yreal", real.1),
                W::Obj("si_unit_xy", unit(xy)),
                W::Obj("si_unit_z", unit(z)),
                W::Doubles("data", data),
            ],
        )
    }

    fn gwy(components: Vec<W>) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&object("GwyContainer", components));
        out
    }

    fn two_fields() -> Vec<u8> {
        gwy(vec![
            W::Obj("/10/data", field(2, 1, (2e-6, 1e-6), "m", "V", vec![7.0, 8.0])),
            W::Text("/10/data/title", "Amplitude"),
            W::Obj("/2/data", field(3, 2, (3e-6, 4e-6), "m", "m", (0..6).map(|k| k as f64 * 1e-9).collect())),
            W::Text("/2/data/title", "Height"),
            W::Bool("/2/data/visible", true),
            W::Obj("/2/mask", field(3, 2, (3e-6, 4e-6), "m", "", vec![0.0; 6])),
            W::Obj(
                "/2/meta",
                object("GwyContainer", vec![W::Text("Date", "2024-01-02"), W::Text("Operator", "someone")]),
            ),
            W::Obj("/0/data/log", object("GwyStringList", vec![W::Strings("strings", &["imported"])])),
            W::Obj("/0/graph/graph/1", object("GwyGraphModel", vec![W::Text("title", "profile")])),
        ])
    }

    #[test]
    fn data_fields_are_channels_in_the_order_of_their_numbers() {
        let bytes = two_fields();
        let scan = read(&bytes).unwrap();
        let names: Vec<&str> = scan.channels.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["Height", "Amplitude"]);
        assert_eq!(scan.channels[1].quantity, Quantity::Other);
        assert_eq!(scan.channels[1].unit.as_deref(), Some("V"));
        assert!(scan.notes.iter().any(|n| n.contains("/2/mask") && n.contains("not applied")), "{:?}", scan.notes);
        assert!(scan.notes.iter().any(|n| n.contains("1 graph")), "{:?}", scan.notes);
        assert!(scan.metadata.contains(&("Operator".into(), "someone".into())));
        let m = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(m.channel, "Height");
        assert_eq!(m.values.dim(), (2, 3));
        // The top row is stored first.
        assert!((m.values[[0, 2]] - 2e-9).abs() < 1e-24 && (m.values[[1, 0]] - 3e-9).abs() < 1e-24);
        assert_eq!(m.height_scale, Some(1.0));
        assert_eq!(m.pixel_size, Some((1e-6, 2e-6)));
        assert!(m.values.iter().all(|v| v.is_finite()), "masks are not holes");
    }

    #[test]
    fn empty_or_missing_units_state_nothing_and_prefixes_scale() {
        let no_z = object(
            "GwyDataField",
            vec![
                W::Int("xres", 2),
                W::Int("yres", 2),
                W::Double("xreal", 2.0),
                W::Double("yreal", 2.0),
                W::Doubles("data", vec![1.0, 2.0, 3.0, f64::NAN]),
            ],
        );
        let bytes = gwy(vec![
            W::Obj("/0/data", field(2, 2, (2.0, 2.0), "", "", vec![0.0; 4])),
            W::Obj("/1/data", no_z),
            W::Obj("/2/data", field(2, 2, (2.0, 4.0), "µm", "nm", vec![0.0; 4])),
        ]);
        let scan = read(&bytes).unwrap();
        for c in &scan.channels[..2] {
            assert_eq!(
                (c.value_scale, c.pixel_size, c.unit.as_deref(), c.quantity),
                (None, None, None, Quantity::Length)
            );
        }
        assert_eq!(scan.channels[0].name, "Default (0)");
        let c = &scan.channels[2];
        assert_eq!((c.value_scale, c.unit.as_deref()), (Some(1e-9), Some("nm")));
        assert_eq!(c.pixel_size, Some((1e-6, 2e-6)));
        let m = scan.into_map(Some("1"), SampleSource::Bytes(&bytes)).unwrap();
        assert!(m.values[[1, 1]].is_nan());
    }

    #[test]
    fn data_lines_and_spectra_are_profiles() {
        let line = |n: usize, unit_x: &str| {
            object(
                "GwyDataLine",
                vec![
                    W::Int("res", n as i32),
                    W::Double("real", 4e-6),
                    W::Obj("si_unit_x", unit(unit_x)),
                    W::Obj("si_unit_y", unit("m")),
                    W::Doubles("data", (0..n).map(|k| k as f64).collect()),
                ],
            )
        };
        let spectra = object(
            "GwySpectra",
            vec![
                W::Text("title", "I-V"),
                W::Doubles("coords", vec![0.0; 4]),
                W::Objects("data", vec![line(3, "V"), line(5, "V")]),
            ],
        );
        let bytes =
            gwy(vec![W::Obj("/profile", line(4, "m")), W::Text("/profile/title", "Cut"), W::Obj("/sps/0", spectra)]);
        let scan = read(&bytes).unwrap();
        let names: Vec<&str> = scan.channels.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["Cut", "I-V 1", "I-V 2"]);
        assert!(scan.channels.iter().all(|c| c.is_profile()));
        assert_eq!(scan.channels[0].pixel_size, Some((1e-6, 1e-6)));
        assert_eq!(scan.channels[1].pixel_size, None);
        let m = scan.into_map(Some("I-V 2"), SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(m.values.dim(), (1, 5));
        assert_eq!(m.values[[0, 4]], 4.0);
    }

    #[test]
    fn every_prefix_of_a_file_is_an_error_not_a_panic() {
        let bytes = two_fields();
        for n in 0..bytes.len() {
            assert!(read(&bytes[..n]).is_err(), "a prefix of {n} bytes was read");
        }
    }

    #[test]
    fn damaged_objects_are_named() {
        let bytes = gwy(vec![W::Obj("/0/data", field(3, 2, (1.0, 1.0), "m", "m", vec![0.0; 5]))]);
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("5 values in 'data'") && e.contains("3 x 2"), "{e}");
        let bytes = gwy(vec![W::Obj("/0/data", field(0, 2, (1.0, 1.0), "m", "m", vec![]))]);
        assert!(read(&bytes).unwrap_err().to_string().contains("'xres'"));
        // An object that claims more bytes than its container holds.
        let mut bytes = two_fields();
        let at = bytes.windows(12).position(|w| w == b"GwyDataField").unwrap() + 13;
        bytes[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("GwyDataField at byte") && e.contains("past the end"), "{e}");
        // An unknown component type.
        let mut bytes = gwy(vec![W::Int("/0/x", 1)]);
        let at = bytes.windows(5).position(|w| w == b"/0/x\0").unwrap() + 5;
        bytes[at] = b'z';
        assert!(read(&bytes).unwrap_err().to_string().contains("unknown type 'z'"));
        // Deep nesting is refused, not a stack overflow.
        let mut o = unit("m");
        for _ in 0..100 {
            o = object("GwyContainer", vec![W::Obj("x", o)]);
        }
        let e = read(&gwy(vec![W::Obj("/deep", o)])).unwrap_err().to_string();
        assert!(e.contains("nested"), "{e}");
    }

    #[test]
    fn files_without_images_and_gwyddion_1_files_are_refused_clearly() {
        let bytes = gwy(vec![W::Obj("/0/graph/graph/1", object("GwyGraphModel", vec![]))]);
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("no image") && e.contains("1 graph"), "{e}");
        assert!(matches!(read(b"GWYO\0\0\0\0"), Err(ReadProblem::Unsupported(_))));
        let mut other = MAGIC.to_vec();
        other.extend_from_slice(&unit("m"));
        assert!(read(&other).unwrap_err().to_string().contains("not a GwyContainer"));
    }

    #[test]
    fn detection_is_by_the_magic() {
        assert!(sniff(b"GWYPGwyContainer\0"));
        assert!(sniff(b"GWYO"));
        for other in [&b"GWY"[..], b"Gwyddion Simple Field 1.0\n", b"\\*File list\r\n", b"II*\0", b"\x05\x00\x00\x00"] {
            assert!(!sniff(other), "{other:?}");
        }
    }

    #[test]
    fn units_tell_lengths_from_other_quantities() {
        assert_eq!(unit_quantity("m"), (Quantity::Length, Some(1.0)));
        assert_eq!(unit_quantity("nm"), (Quantity::Length, Some(1e-9)));
        assert_eq!(unit_quantity("km"), (Quantity::Length, Some(1e3)));
        assert_eq!(unit_quantity("Å"), (Quantity::Length, Some(1e-10)));
        assert_eq!(unit_quantity("A"), (Quantity::Other, Some(1.0)));
        assert_eq!(unit_quantity("pA"), (Quantity::Other, Some(1e-12)));
        assert_eq!(unit_quantity("mV"), (Quantity::Other, Some(1e-3)));
        assert_eq!(unit_quantity("Pa"), (Quantity::Other, Some(1.0)));
        assert_eq!(unit_quantity("deg"), (Quantity::Other, None));
        assert_eq!(unit_quantity(""), (Quantity::Length, None));
    }

    #[test]
    fn randomly_damaged_files_never_panic() {
        damaged_copies(&two_fields(), 3000, |b| read_every_channel(b, read));
    }
}
