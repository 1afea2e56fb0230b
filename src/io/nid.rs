//! Nanosurf NID / EZD (easyScan, FlexAFM, CoreAFM, DriveAFM): an INI-style
//! text header, the line `#!`, then the samples of every data set, one data
//! set after the other.
//!
//! The `[DataSet]` section lists the groups (`GroupCount`, `Gr<i>-Name`,
//! `Gr<i>-Count`) and, for channel j of group i, the section describing it
//! (`Gr<i>-Ch<j>=DataSet-<i>:<j>`); missing channel keys are gaps, not data.
//! A data set section gives `Points` (x, the fast index) and `Lines`, the
//! `Frame` (`Scan forward`, `Scan backward`, `Spec forward`...), the axes
//! `Dim0Range`/`Dim0Unit` (x) and `Dim1Range`/`Dim1Unit` (y), the values
//! `Dim2Name`, `Dim2Min`, `Dim2Range`, `Dim2Unit`, and how they are stored:
//! `SaveMode=Binary`, `SaveBits` (8, 16, 32 or 64), `SaveSign` (`Signed`,
//! `Unsigned`), `SaveOrder` (`Intel`: little-endian; `Motorola`: big).
//! The data sets follow `#!` in the order of the groups and of their
//! channels, `Points x Lines` samples each, the first stored line the bottom
//! line of the image (as Gwyddion and SurfaceTopography show it).
//!
//! A stored b-bit integer n spans the range: the value is
//! `Dim2Min + Dim2Range * (n + 2^(b-1)) / 2^b` for signed samples and
//! `Dim2Min + Dim2Range * n / 2^b` for unsigned ones, in `Dim2Unit`.
//! Channels are named `Frame (Dim2Name)`: `Scan forward (Z-Axis)`. Nanosurf
//! writes SI units, so a `Dim2Unit` of `A` is ampere (tip current), not
//! ångström. Data sets of frames other than scans (spectroscopy, frequency
//! sweeps) are channels of other values, without a pixel size.

use super::binary::{Cursor, Endian, MAX_POINTS, Sample, grid_size, latin1_or_utf8};
use super::{Channel, Format, Quantity, ReadProblem, Scan};
use crate::units::length_unit_factor;

/// The first line of every NID / EZD file (then CR LF or LF).
const MAGIC: &[u8] = b"[DataSet]";

/// True for a Nanosurf NID or EZD file.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    bytes.strip_prefix(MAGIC).is_some_and(|rest| rest.starts_with(b"\r\n") || rest.starts_with(b"\n"))
}

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Nid, message: message.into() }
}

/// One `[name]` section of the header with its `key=value` lines.
struct Section {
    name: String,
    entries: Vec<(String, String)>,
}

impl Section {
    /// The value of `key` (the last one where the key repeats), trimmed.
    fn get(&self, key: &str) -> Option<&str> {
        self.entries.iter().rev().find(|(k, _)| k == key).map(|(_, v)| v.trim())
    }

    /// A number of `key` that must be there.
    fn number(&self, key: &str) -> Result<f64, ReadProblem> {
        let v = self.get(key).ok_or_else(|| bad(format!("[{}] has no {key}", self.name)))?;
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(format!("[{}] {key}={v} is not a number", self.name)))
    }

    /// A whole number of `key` that must be there.
    fn integer(&self, key: &str) -> Result<i64, ReadProblem> {
        let v = self.get(key).ok_or_else(|| bad(format!("[{}] has no {key}", self.name)))?;
        v.parse::<i64>().map_err(|_| bad(format!("[{}] {key}={v} is not a whole number", self.name)))
    }
}

/// The sections of the header text, and the number of lines that were
/// neither a section, a `key=value` pair nor a `--` comment.
fn parse_header(text: &str) -> (Vec<Section>, usize) {
    let mut sections: Vec<Section> = Vec::new();
    let mut skipped = 0;
    for line in text.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            sections.push(Section { name: name.to_string(), entries: Vec::new() });
        } else if line.starts_with("--") {
            // `-- Scan --=--------`: a heading inside [DataSet-Info].
        } else if let (Some(section), Some((k, v))) = (sections.last_mut(), line.split_once('=')) {
            section.entries.push((k.trim().to_string(), v.trim().to_string()));
        } else {
            skipped += 1;
        }
    }
    (sections, skipped)
}

/// The offset of the `#!` that starts a line and ends the header.
fn header_end(bytes: &[u8]) -> Option<usize> {
    bytes.windows(3).position(|w| w == b"\n#!").map(|p| p + 1)
}

/// What the values of a channel in `unit` are, and metres per unit.
fn value_unit(unit: &str) -> (Quantity, Option<f64>) {
    match unit {
        // SI units throughout: A is the ampere of a current channel.
        "A" => (Quantity::Other, None),
        "" => (Quantity::Length, None),
        u => match length_unit_factor(u) {
            Some(f) => (Quantity::Length, Some(f)),
            None => (Quantity::Other, None),
        },
    }
}

/// Instrument facts worth keeping, from `[DataSet-Info]`.
const INFO_KEYS: &[&str] = &[
    "Date",
    "Time",
    "Head type",
    "Scan head",
    "Op. mode",
    "Cantilever type",
    "Measurement environment",
    "Image size",
    "Time/Line",
    "Scan direction",
    "Setpoint",
    "Software ver.",
    "Controller S/N",
];

pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    if !sniff(bytes) {
        return Err(bad("the first line is not [DataSet]"));
    }
    let end = header_end(bytes)
        .ok_or_else(|| bad("no line '#!' ends the text header: the file is truncated, or its header is damaged"))?;
    let (sections, skipped) = parse_header(&latin1_or_utf8(&bytes[..end]));
    // Sections by name (the first of a name), for lookups in any header size.
    let mut by_name = std::collections::HashMap::new();
    for s in &sections {
        by_name.entry(s.name.as_str()).or_insert(s);
    }
    let find = |name: &str| by_name.get(name).copied();
    let dataset = sections
        .first()
        .filter(|s| s.name == "DataSet")
        .ok_or_else(|| bad("the header does not begin with [DataSet]"))?;
    let groups = dataset.integer("GroupCount")?;
    if groups < 1 {
        return Err(bad(format!("[DataSet] GroupCount={groups} (a damaged header?)")));
    }
    let data_start = end + 2;
    let mut cursor = Cursor::new(bytes, Format::Nid);
    cursor.seek(data_start)?;
    let mut channels = Vec::new();
    let mut notes = Vec::new();
    let mut warnings = Vec::new();
    if skipped > 0 {
        warnings.push(format!("{skipped} header lines that are not 'key=value' were skipped"));
    }
    // The `Gr<i>-Count` and `Gr<i>-Ch<j>` keys of [DataSet], the last of a key.
    let mut counts = std::collections::HashMap::new();
    let mut members = std::collections::BTreeMap::new();
    for (key, value) in &dataset.entries {
        let Some((group, rest)) = key.strip_prefix("Gr").and_then(|k| k.split_once('-')) else { continue };
        let Ok(group) = group.parse::<i64>() else { continue };
        if rest == "Count" {
            counts.insert(group, value.as_str());
        } else if let Some(Ok(index)) = rest.strip_prefix("Ch").map(str::parse::<i64>) {
            members.insert((group, index), (key.as_str(), value.as_str()));
        }
    }
    let mut limits = std::collections::HashMap::new();
    for (&group, count) in counts.iter().filter(|(g, _)| (0..groups).contains(*g)) {
        let count: i64 =
            count.parse().map_err(|_| bad(format!("[DataSet] Gr{group}-Count={count} is not a number")))?;
        if count < 0 {
            return Err(bad(format!("[DataSet] Gr{group}-Count={count} (a damaged header?)")));
        }
        limits.insert(group, count);
    }
    let mut uncounted: Vec<i64> = members.keys().map(|&(g, _)| g).filter(|g| !limits.contains_key(g)).collect();
    uncounted.dedup();
    for group in uncounted.into_iter().filter(|g| (0..groups).contains(g)) {
        warnings.push(format!("[DataSet] has no Gr{group}-Count: the channels of group {group} are skipped"));
    }
    // In the order of the groups and of their channels; keys past a group's
    // count, or of groups past GroupCount, are not data sets.
    for (&(group, index), &(key, name)) in &members {
        if !limits.get(&group).is_some_and(|&count| (0..count).contains(&index)) {
            continue;
        }
        let section =
            find(name).ok_or_else(|| bad(format!("[DataSet] {key}={name}, but the header has no section [{name}]")))?;
        channels.push(data_set(section, &mut cursor, &mut notes, &mut warnings)?);
    }
    if channels.is_empty() {
        return Err(ReadProblem::NoData("the NID header lists no data set (no Gr<i>-Ch<j> key in [DataSet])".into()));
    }
    notes.insert(0, format!("Nanosurf NID: {} data sets in {groups} groups, from byte {data_start}", channels.len()));
    if cursor.remaining() > 0 {
        notes.push(format!("{} bytes after the last data set are not read", cursor.remaining()));
    }
    let mut metadata = vec![("vendor".to_string(), "Nanosurf".to_string())];
    if let Some(info) = find("DataSet-Info") {
        for key in INFO_KEYS {
            if let Some(v) = info.get(key).filter(|v| !v.is_empty()) {
                metadata.push((key.to_string(), v.to_string()));
            }
        }
    }
    if let Some(lever) = find("DataSet\\Calibration\\Cantilever") {
        for (key, name) in [("Manufacturer", "Cantilever manufacturer"), ("Name", "Cantilever")] {
            if let Some(v) = lever.get(key).filter(|v| !v.is_empty()) {
                metadata.push((name.to_string(), v.to_string()));
            }
        }
    }
    Ok(Scan { format: Format::Nid, channels, metadata, notes, warnings })
}

/// The channel of the data set `section`, whose samples are at the cursor
/// (which moves past them).
fn data_set(
    section: &Section,
    cursor: &mut Cursor<'_>,
    notes: &mut Vec<String>,
    warnings: &mut Vec<String>,
) -> Result<Channel, ReadProblem> {
    let id = &section.name;
    let (nx, ny) = grid_size(
        Format::Nid,
        section.integer("Points")?,
        section.integer("Lines")?,
        MAX_POINTS,
        &format!("[{id}] Points, Lines"),
    )?;
    match section.get("SaveMode") {
        Some("Binary") => {}
        Some(mode) => {
            return Err(ReadProblem::Unsupported(format!(
                "Nanosurf NID data set [{id}] saved as SaveMode={mode}: only binary data sets are read"
            )));
        }
        None => warnings.push(format!("[{id}] has no SaveMode: binary data assumed")),
    }
    let bits = section.integer("SaveBits")?;
    let signed = match section.get("SaveSign") {
        Some("Signed") | None => true,
        Some("Unsigned") => false,
        Some(s) => return Err(bad(format!("[{id}] SaveSign={s} is neither Signed nor Unsigned"))),
    };
    let sample = match (bits, signed) {
        (8, true) => Sample::I8,
        (8, false) => Sample::U8,
        (16, true) => Sample::I16,
        (16, false) => Sample::U16,
        (32, true) => Sample::I32,
        (32, false) => Sample::U32,
        (64, true) => Sample::I64,
        (64, false) => Sample::U64,
        _ => return Err(bad(format!("[{id}] SaveBits={bits}: not 8, 16, 32 or 64 bits"))),
    };
    let endian = match section.get("SaveOrder") {
        Some("Intel") | None => Endian::Little,
        Some("Motorola") => Endian::Big,
        Some(o) => return Err(bad(format!("[{id}] SaveOrder={o} is neither Intel nor Motorola"))),
    };
    let raw = cursor.raw_samples(nx, ny, sample, endian, &format!("data set [{id}]"))?.bottom_up();
    let frame = section.get("Frame").unwrap_or("");
    let quantity_name = section.get("Dim2Name").unwrap_or("");
    let name = match (frame, quantity_name) {
        ("", "") => id.clone(),
        ("", q) => q.to_string(),
        (f, "") => f.to_string(),
        (f, q) => format!("{f} ({q})"),
    };
    let unit = section.get("Dim2Unit").unwrap_or("");
    let (mut quantity, mut value_scale) = value_unit(unit);
    // A range of 0 would make every value Dim2Min: it states no scale.
    let range = match section.get("Dim2Range") {
        Some(_) => Some(section.number("Dim2Range")?),
        None => None,
    };
    let (raw, integer) = match range {
        Some(range) if range != 0.0 => {
            let min = match section.get("Dim2Min") {
                Some(_) => section.number("Dim2Min")?,
                None => 0.0,
            };
            let full = 2f64.powi(bits as i32);
            let shift = if signed { min + range / 2.0 } else { min };
            (raw.scaled(range / full, shift), false)
        }
        _ => {
            warnings.push(match range {
                Some(_) => format!("[{id}] Dim2Range=0: channel '{name}' holds the stored counts"),
                None => format!("[{id}] has no Dim2Range: channel '{name}' holds the stored counts"),
            });
            value_scale = None;
            (raw, true)
        }
    };
    // Only scans are images; spectroscopy and sweeps are other values.
    let image = frame.is_empty() || frame.to_ascii_lowercase().contains("scan");
    let pixel_size = if image { pixel_size(section, nx, ny, warnings) } else { None };
    if !image {
        quantity = Quantity::Other;
        notes.push(format!("'{name}' is not an image (Frame={frame}): read as other values, without a pixel size"));
    }
    // `CurLine` is the last line scanned, from 0 (any number: `ny` is at least 1).
    let stopped = section.get("CurLine").and_then(|l| l.parse::<usize>().ok()).filter(|&l| image && l < ny - 1);
    if let Some(line) = stopped {
        warnings.push(format!(
            "'{name}': the scan stopped after line {} of {ny}; the lines after it hold no measured heights",
            line + 1
        ));
    }
    Ok(Channel {
        name,
        pixel_size,
        value_scale,
        integer,
        quantity,
        unit: (!unit.is_empty()).then(|| unit.to_string()),
        ..Channel::raw("", raw)
    })
}

/// The pixel size the data set's x and y ranges give, when they are lengths.
fn pixel_size(section: &Section, nx: usize, ny: usize, warnings: &mut Vec<String>) -> Option<(f64, f64)> {
    let axis = |dim: &str, n: usize| -> Option<f64> {
        let range: f64 = section.get(&format!("{dim}Range"))?.parse().ok()?;
        let unit = length_unit_factor(section.get(&format!("{dim}Unit"))?)?;
        Some(range * unit / n as f64).filter(|d| d.is_finite() && *d > 0.0)
    };
    let dx = axis("Dim0", nx);
    let dy = if ny == 1 { dx } else { axis("Dim1", ny) };
    match (dx, dy) {
        (Some(dx), Some(dy)) => Some((dx, dy)),
        _ => {
            warnings.push(format!(
                "[{}]: Dim0Range/Dim0Unit or Dim1Range/Dim1Unit give no positive length: no pixel size",
                section.name
            ));
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{Damage, read_every_channel};

    /// One data set of a synthetic file: its header lines and samples.
    struct Set {
        frame: &'static str,
        quantity: &'static str,
        unit: &'static str,
        nx: usize,
        ny: usize,
        bits: u32,
        signed: bool,
        intel: bool,
        /// Stored integers, row after row as stored (bottom line first).
        stored: Vec<i64>,
        extra: &'static str,
    }

    fn set(frame: &'static str, quantity: &'static str, unit: &'static str, stored: Vec<i64>) -> Set {
        Set { frame, quantity, unit, nx: 3, ny: 2, bits: 16, signed: true, intel: true, stored, extra: "" }
    }

    /// A NID file of the groups `groups` (each a list of data sets); Dim2Min
    /// -1 and Dim2Range 4 for every set, so that signed n is -1 + 4 (n +
    /// 2^(b-1)) / 2^b.
    fn nid(groups: &[Vec<Set>], newline: &str) -> Vec<u8> {
        let mut head = format!("[DataSet]{newline}Version=2{newline}GroupCount={}{newline}", groups.len());
        let mut sections = String::new();
        for (g, sets) in groups.iter().enumerate() {
            head.push_str(&format!("Gr{g}-Name=Group {g}{newline}Gr{g}-Count={}{newline}", sets.len() * 2));
            for (c, s) in sets.iter().enumerate() {
                // Channel numbers with a gap, as instruments write them.
                let ch = c * 2;
                head.push_str(&format!("Gr{g}-Ch{ch}=DataSet-{g}:{ch}{newline}"));
                sections.push_str(&format!(
                    "{newline}[DataSet-{g}:{ch}]{newline}Version=2{newline}Points={}{newline}Lines={}{newline}\
                     Frame={}{newline}Dim0Name=X*{newline}Dim0Unit=m{newline}Dim0Range=6e-06{newline}Dim0Min=0{newline}\
                     Dim1Name=Y*{newline}Dim1Unit=m{newline}Dim1Range=4e-06{newline}Dim1Min=0{newline}\
                     Dim2Name={}{newline}Dim2Unit={}{newline}Dim2Range=4{newline}Dim2Min=-1{newline}\
                     SaveMode=Binary{newline}SaveBits={}{newline}SaveSign={}{newline}SaveOrder={}{newline}{}",
                    s.nx,
                    s.ny,
                    s.frame,
                    s.quantity,
                    s.unit,
                    s.bits,
                    if s.signed { "Signed" } else { "Unsigned" },
                    if s.intel { "Intel" } else { "Motorola" },
                    s.extra,
                ));
            }
        }
        let info = format!(
            "{newline}[DataSet-Info]{newline}-- Scan --=--------{newline}Date=03-11-2022{newline}\
             Head type=DriveAFM{newline}Op. mode=Lateral Force{newline}"
        );
        let mut out = format!("{head}{info}{sections}{newline}#!").into_bytes();
        for s in groups.iter().flatten() {
            for &v in &s.stored {
                let b = (s.bits / 8) as usize;
                let le = v.to_le_bytes();
                let mut bytes = le[..b].to_vec();
                if !s.intel {
                    bytes.reverse();
                }
                out.extend_from_slice(&bytes);
            }
        }
        out
    }

    fn map(bytes: &[u8], channel: Option<&str>) -> crate::io::HeightMap {
        read(bytes).unwrap().into_map(channel, SampleSource::Bytes(bytes)).unwrap()
    }

    #[test]
    fn every_data_set_of_every_group_is_a_channel_in_file_order() {
        let groups = vec![
            vec![set("Scan forward", "Deflection", "N", vec![0; 6]), set("Scan forward", "Z-Axis", "m", vec![1; 6])],
            vec![set("Scan backward", "Z-Axis", "m", vec![2; 6]), set("Scan backward", "Phase", "\u{b0}", vec![3; 6])],
        ];
        let bytes = nid(&groups, "\r\n");
        let scan = read(&bytes).unwrap();
        let names: Vec<&str> = scan.channels.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(
            names,
            ["Scan forward (Deflection)", "Scan forward (Z-Axis)", "Scan backward (Z-Axis)", "Scan backward (Phase)"]
        );
        let q: Vec<Quantity> = scan.channels.iter().map(|c| c.quantity).collect();
        assert_eq!(q, [Quantity::Other, Quantity::Length, Quantity::Length, Quantity::Other]);
        assert_eq!(scan.default_channel(), 1);
        assert!(scan.metadata.contains(&("Head type".into(), "DriveAFM".into())), "{:?}", scan.metadata);
        // Each channel reads its own block: 16-bit n gives -1 + 4 (n + 32768) / 65536.
        for (i, name) in names.iter().enumerate() {
            let m = map(&bytes, Some(&i.to_string()));
            assert_eq!(&m.channel, name);
            let want = -1.0 + 4.0 * (i as f64 + 32768.0) / 65536.0;
            assert!(m.values.iter().all(|&v| (v - want).abs() < 1e-12), "{name}: {:?}", m.values);
        }
        let m = map(&bytes, None);
        assert_eq!((m.height_scale, m.unit.as_deref(), m.integer), (Some(1.0), Some("m"), false));
        let (dx, dy) = m.pixel_size.unwrap();
        assert!((dx - 2e-6).abs() < 1e-18 && (dy - 2e-6).abs() < 1e-18);
    }

    #[test]
    fn the_first_stored_line_is_the_bottom_row() {
        let bytes = nid(&[vec![set("Scan forward", "Z-Axis", "m", vec![0, 1, 2, 3, 4, 5])]], "\n");
        let m = map(&bytes, None);
        let lsb = 4.0 / 65536.0;
        assert_eq!(m.values.dim(), (2, 3));
        // Stored 0 1 2 / 3 4 5: the second stored line is the top row.
        assert!((m.values[[0, 0]] - m.values[[1, 0]] - 3.0 * lsb).abs() < 1e-12);
        assert!((m.values[[1, 2]] - m.values[[1, 0]] - 2.0 * lsb).abs() < 1e-12);
    }

    #[test]
    fn samples_of_every_width_sign_and_byte_order_span_dim2_range() {
        for bits in [8u32, 16, 32, 64] {
            for signed in [true, false] {
                for intel in [true, false] {
                    let full = 2f64.powi(bits as i32);
                    // The smallest and the largest stored value.
                    let (lo, hi) = if signed {
                        (-(2i128.pow(bits - 1)) as i64, (2i128.pow(bits - 1) - 1) as i64)
                    } else {
                        (0, (2u128.pow(bits) - 1).min(i64::MAX as u128) as i64)
                    };
                    let s = Set {
                        bits,
                        signed,
                        intel,
                        nx: 2,
                        ny: 1,
                        stored: vec![lo, hi],
                        ..set("Scan forward", "Z-Axis", "nm", vec![])
                    };
                    let bytes = nid(&[vec![s]], "\r\n");
                    let m = map(&bytes, None);
                    assert_eq!(m.values.dim(), (1, 2));
                    assert_eq!(m.height_scale, Some(1e-9));
                    let want_hi =
                        if !signed && bits == 64 { (i64::MAX as f64) * 4.0 / full - 1.0 } else { 3.0 - 4.0 / full };
                    let ok = (m.values[[0, 0]] + 1.0).abs() < 1e-9 && (m.values[[0, 1]] - want_hi).abs() < 1e-9;
                    assert!(ok, "{bits} bits signed {signed} intel {intel}: {:?}", m.values);
                }
            }
        }
    }

    #[test]
    fn a_data_set_of_one_line_is_a_profile() {
        let s = Set { nx: 4, ny: 1, stored: vec![0, 1, 2, 3], ..set("Scan forward", "Z-Axis", "m", vec![]) };
        let bytes = nid(&[vec![s]], "\r\n");
        let m = map(&bytes, None);
        assert!(m.is_profile());
        assert_eq!(m.pixel_size, Some((1.5e-6, 1.5e-6)));
    }

    #[test]
    fn current_in_ampere_and_spectroscopy_are_not_heights() {
        let groups = vec![vec![
            set("Spec forward", "Z-Axis", "m", vec![0; 6]),
            set("Scan forward", "Tip current", "A", vec![0; 6]),
            set("Scan forward", "Z-AxisSensor", "m", vec![0; 6]),
        ]];
        let bytes = nid(&groups, "\r\n");
        let scan = read(&bytes).unwrap();
        assert_eq!(scan.channels[0].quantity, Quantity::Other);
        assert_eq!(scan.channels[0].pixel_size, None);
        assert_eq!((scan.channels[1].quantity, scan.channels[1].value_scale), (Quantity::Other, None));
        assert_eq!(scan.channels.len(), 3);
        assert_eq!(scan.default_channel(), 2);
    }

    #[test]
    fn a_range_that_is_missing_or_zero_leaves_the_stored_counts() {
        let text =
            String::from_utf8(nid(&[vec![set("Scan forward", "Z-Axis", "m", vec![1, 2, 3, 4, 5, 6])]], "\n")).unwrap();
        for (to, says) in [("", "has no Dim2Range"), ("Dim2Range=0\n", "Dim2Range=0")] {
            let bytes = text.replace("Dim2Range=4\n", to).into_bytes();
            let scan = read(&bytes).unwrap();
            assert!(
                scan.warnings.iter().any(|w| w.contains(says) && w.contains("stored counts")),
                "{:?}",
                scan.warnings
            );
            let c = &scan.channels[0];
            assert!(c.integer && c.value_scale.is_none(), "{c:?}");
            let map = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
            // The first stored line is the bottom one.
            assert_eq!(map.values.row(0).to_vec(), [4.0, 5.0, 6.0]);
        }
    }

    #[test]
    fn an_unfinished_scan_is_reported() {
        let s = Set { extra: "CurLine=0\r\n", ..set("Scan forward", "Z-Axis", "m", vec![0; 6]) };
        let scan = read(&nid(&[vec![s]], "\r\n")).unwrap();
        assert!(scan.warnings.iter().any(|w| w.contains("stopped after line 1 of 2")), "{:?}", scan.warnings);
        // A line past the last (the largest count there is, too) stopped nothing.
        for past in ["CurLine=1\r\n", "CurLine=18446744073709551615\r\n"] {
            let s = Set { extra: past, ..set("Scan forward", "Z-Axis", "m", vec![0; 6]) };
            let scan = read(&nid(&[vec![s]], "\r\n")).unwrap();
            assert!(!scan.warnings.iter().any(|w| w.contains("stopped")), "{past}: {:?}", scan.warnings);
        }
    }

    #[test]
    fn keys_past_a_group_count_and_groups_without_count_are_not_data_sets() {
        let groups = vec![
            vec![set("Scan forward", "Z-Axis", "m", vec![5; 6])],
            vec![set("Scan backward", "Z-Axis", "m", vec![6; 6])],
        ];
        let text = String::from_utf8(nid(&groups, "\r\n")).unwrap();
        // Channel 0 of group 1 listed past Gr1-Count: its block is not read.
        let past = text.replacen("Gr1-Count=2", "Gr1-Count=0", 1);
        let scan = read(past.as_bytes()).unwrap();
        assert_eq!(scan.channels.len(), 1);
        assert!(scan.notes.iter().any(|n| n.contains("12 bytes after the last data set")), "{:?}", scan.notes);
        let uncounted = text.replacen("Gr1-Count=2\r\n", "", 1);
        let scan = read(uncounted.as_bytes()).unwrap();
        assert_eq!(scan.channels.len(), 1);
        assert!(scan.warnings.iter().any(|w| w.contains("no Gr1-Count")), "{:?}", scan.warnings);
    }

    #[test]
    fn every_truncation_is_an_error() {
        let groups =
            vec![vec![set("Scan forward", "Z-Axis", "m", vec![7; 6]), set("Scan forward", "Phase", "deg", vec![1; 6])]];
        let bytes = nid(&groups, "\r\n");
        assert!(read(&bytes).is_ok());
        for n in 0..bytes.len() {
            assert!(read(&bytes[..n]).is_err(), "a prefix of {n} bytes was read");
        }
    }

    #[test]
    fn damaged_fields_are_named() {
        let good = String::from_utf8(nid(&[vec![set("Scan forward", "Z-Axis", "m", vec![0; 6])]], "\r\n")).unwrap();
        for (from, to, says) in [
            ("SaveBits=16", "SaveBits=12", "SaveBits=12"),
            ("Points=3", "Points=three", "[DataSet-0:0] Points=three"),
            ("Lines=2", "Lines=-2", "Points, Lines"),
            ("GroupCount=1", "GroupCount=0", "GroupCount=0"),
            ("Gr0-Ch0=DataSet-0:0", "Gr0-Ch0=DataSet-9:9", "no section [DataSet-9:9]"),
            ("SaveOrder=Intel", "SaveOrder=Sideways", "SaveOrder=Sideways"),
            ("Dim2Range=4", "Dim2Range=wide", "Dim2Range=wide"),
        ] {
            let e = read(good.replace(from, to).as_bytes()).unwrap_err().to_string();
            assert!(e.contains(says) && e.contains("Nanosurf NID"), "{to}: {e}");
        }
        let e = read(good.replace("SaveMode=Binary", "SaveMode=Text").as_bytes()).unwrap_err();
        assert!(matches!(&e, ReadProblem::Unsupported(m) if m.contains("SaveMode=Text")), "{e}");
        let e = read(good.replace("#!", "#?").as_bytes()).unwrap_err().to_string();
        assert!(e.contains("'#!'"), "{e}");
    }

    #[test]
    fn damaged_bytes_never_panic() {
        let good = nid(
            &[vec![set("Scan forward", "Z-Axis", "m", vec![7; 6]), set("Scan backward", "Phase", "deg", vec![1; 6])]],
            "\r\n",
        );
        // Damage where the text header is read: its numbers and separators.
        Damage::TEXT_HEADER.copies(&good, 3000, |b| read_every_channel(b, read));
    }

    #[test]
    fn nid_files_are_told_from_others() {
        assert!(sniff(b"[DataSet]\r\nVersion=2"));
        assert!(sniff(b"[DataSet]\nVersion=2"));
        for other in [
            &b"[DataSets]\r\n"[..],
            b"II*\0\x08\0\0\0",
            b"Gwyddion Simple Field 1.0\n",
            b"fileType      Image\n",
            b"WSxM file copyright UAM\r\n",
            b"AliconaImaging\0\r\n",
            b"[DataSet]",
        ] {
            assert!(!sniff(other), "{:?}", String::from_utf8_lossy(other));
        }
    }
}
