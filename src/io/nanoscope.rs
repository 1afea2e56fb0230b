//! Bruker / Veeco / Digital Instruments Nanoscope (`.spm`, `.000`..`.00N`,
//! `.di`): a text header of `\Key: value` lines in sections (`\*File list`,
//! `\*Equipment list`, `\*Scanner list`, `\*Ciao scan list`, one
//! `\*Ciao image list` per channel...) that ends at `\*File list end`, then
//! the channels as little-endian signed integers.
//!
//! Read: every image section (`Ciao image list`, or the older `AFM image
//! list`, `STM image list`, `NCAFM image list`) is a channel, named by the
//! key in brackets of `\@2:Image Data: S [Height] "Height"` (else the quoted
//! text). Its samples are `\Samps/line` x `\Number of lines` of
//! `\Bytes/pixel` (1, 2 or 4) bytes at `\Data offset`, the first stored line
//! being the bottom one. Heights follow the Z scale chain: the hard value of
//! `\@2:Z scale: V [Sens. Zsens] (0.0067 V/LSB) 2.74 V` is the range of the
//! full integer span (2^16 counts for two bytes per pixel, 2^32 for four),
//! times the soft scale `\@Sens. Zsens: V 20.8 nm/V` looked up in the
//! scanner or scan list, giving nm; a channel whose soft scale has no unit
//! (phase, amplitude error) stays in the hard unit (deg, mV) and is not a
//! height. Older headers without the soft scale (`\Z scale: 2.7 V`) give the
//! hard unit alone; a channel with no Z scale at all keeps raw counts and no
//! unit. The pixel size is `\Scan Size` (two numbers, or one with
//! `\Aspect Ratio` fast:slow) over the points. `?*File list` files hold the
//! samples as text numbers after the header, read the same way.
//!
//! Not read: force curves (`\*Force file list`, `Ciao force image list`),
//! the display-only `\@Z magnify`, plane-fit and valid-data fields.

use ndarray::Array2;

use super::binary::{Cursor, Endian, MAX_POINTS, Sample, latin1_or_utf8};
use super::gwy::unit_quantity;
use super::{Channel, ChannelData, Format, Quantity, ReadProblem, Scan};

const MAGIC_BINARY: &[u8] = b"\\*File list";
const MAGIC_TEXT: &[u8] = b"?*File list";
const MAGIC_FORCE: &[u8] = b"\\*Force file list";

/// Headers longer than this are damaged (real ones are below 100 kB).
const HEADER_LIMIT: usize = 16 << 20;

/// True for a Nanoscope file: its first line is `\*File list` (binary
/// samples), `?*File list` (text samples) or `\*Force file list`.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    [MAGIC_BINARY, MAGIC_TEXT, MAGIC_FORCE]
        .iter()
        .any(|m| bytes.starts_with(m) && matches!(bytes.get(m.len()), Some(b'\r' | b'\n')))
}

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Nanoscope, message: message.into() }
}

/// One `\*Name` section of the header.
#[derive(Debug)]
struct Section {
    name: String,
    /// Header line of the section title, from 1.
    line: usize,
    /// `(key, value)`, in the file's order; keys with their `@2:` prefix.
    entries: Vec<(String, String)>,
}

impl Section {
    /// The first value of `key` (any case).
    fn get(&self, key: &str) -> Option<&str> {
        self.entries.iter().find(|(k, _)| k.eq_ignore_ascii_case(key)).map(|(_, v)| v.as_str())
    }

    fn is(&self, names: &[&str]) -> bool {
        names.iter().any(|n| self.name.eq_ignore_ascii_case(n))
    }

    /// `\*Ciao image list (line 312)`, for messages.
    fn place(&self) -> String {
        format!("'\\*{}' (header line {})", self.name, self.line)
    }
}

const IMAGE_LISTS: &[&str] = &["Ciao image list", "AFM image list", "STM image list", "NCAFM image list"];
const SCANNER_LISTS: &[&str] = &["Scanner list", "Microscope list"];
const SCAN_LISTS: &[&str] = &["Ciao scan list", "Afm list", "Stm list", "NC Afm list"];

/// The header: its sections and where it ends.
struct Header {
    sections: Vec<Section>,
    /// Offset of the first byte after the `\*File list end` line.
    end: usize,
    /// Lines end in LF alone (the file went through a text conversion?).
    lf_only: bool,
}

fn parse_header(bytes: &[u8]) -> Result<Header, ReadProblem> {
    let limit = bytes.len().min(HEADER_LIMIT);
    let mut sections: Vec<Section> = Vec::new();
    let mut pos = 0;
    let mut number = 0;
    let mut lf_only = false;
    loop {
        if pos >= limit {
            return Err(bad(format!(
                "the header has no '\\*File list end' line in its first {limit} bytes: truncated or not a complete \
                 Nanoscope file"
            )));
        }
        let rest = &bytes[pos..limit];
        let (raw, next) = match rest.iter().position(|&b| b == b'\n') {
            Some(i) => (&rest[..i], pos + i + 1),
            None => (rest, limit),
        };
        number += 1;
        if number == 1 && !raw.ends_with(b"\r") {
            lf_only = true;
        }
        pos = next;
        let line = latin1_or_utf8(raw);
        let line = line.trim();
        if number == 1 {
            // `?*File list` marks text samples; the section is the same.
            sections.push(Section { name: "File list".into(), line: 1, entries: Vec::new() });
            continue;
        }
        if let Some(name) = line.strip_prefix("\\*") {
            let name = name.trim();
            if name.eq_ignore_ascii_case("File list end") {
                return Ok(Header { sections, end: pos, lf_only });
            }
            sections.push(Section { name: name.to_string(), line: number, entries: Vec::new() });
        } else if let Some(entry) = line.strip_prefix('\\') {
            let (key, value) = split_entry(entry);
            if let Some(section) = sections.last_mut() {
                section.entries.push((key.to_string(), value.to_string()));
            }
        }
        // Other lines (blank, or text continued from the line before) carry
        // no field.
    }
}

/// `@2:Z scale: V ...` into `("@2:Z scale", "V ...")`: the key ends at the
/// first colon after the optional `@N:` prefix.
fn split_entry(entry: &str) -> (&str, &str) {
    let b = entry.as_bytes();
    let skip = if b.len() > 2 && b[0] == b'@' && b[1].is_ascii_digit() && b[2] == b':' { 3 } else { 0 };
    match entry[skip..].find(':') {
        Some(i) => (entry[..skip + i].trim(), entry[skip + i + 1..].trim()),
        None => (entry.trim(), ""),
    }
}

/// A value of the `@` form: `V [Sens. Zsens] (0.0067 V/LSB) 2.74 V`.
#[derive(Debug, PartialEq)]
struct Tagged<'a> {
    /// The soft scale named in brackets (non-empty).
    soft: Option<&'a str>,
    /// What follows the optional parts: the hard value (and unit), or a
    /// quoted text.
    value: &'a str,
}

fn tagged(v: &str) -> Option<Tagged<'_>> {
    let mut chars = v.chars();
    let kind = chars.next()?;
    if !kind.is_ascii_alphabetic() {
        return None;
    }
    let mut rest = chars.as_str();
    if !rest.is_empty() && !rest.starts_with(char::is_whitespace) {
        return None;
    }
    rest = rest.trim_start();
    let mut soft = None;
    if let Some(r) = rest.strip_prefix('[') {
        let close = r.find(']')?;
        let s = r[..close].trim();
        soft = (!s.is_empty()).then_some(s);
        rest = r[close + 1..].trim_start();
    }
    if let Some(r) = rest.strip_prefix('(') {
        // The hard scale's unit may hold parentheses: `(0.0074 log(Arb)/LSB)`.
        let mut depth = 1usize;
        let close = r.char_indices().find_map(|(i, ch)| {
            match ch {
                '(' => depth += 1,
                ')' => depth -= 1,
                _ => {}
            }
            (depth == 0).then_some(i)
        })?;
        rest = r[close + 1..].trim_start();
    }
    Some(Tagged { soft, value: rest.trim() })
}

/// `2.74 V` into `(2.74, "V")`; the unit may be empty.
fn number_unit(s: &str) -> Option<(f64, &str)> {
    let s = s.trim();
    let end = s.find(char::is_whitespace).unwrap_or(s.len());
    let x: f64 = s[..end].parse().ok().filter(|x: &f64| x.is_finite())?;
    Some((x, s[end..].trim()))
}

/// A unit as Nanoscope writes it, in plain text: `~m` is µm, `º` degrees.
fn clean_unit(u: &str) -> String {
    let u = u.trim().replace('~', "µ");
    match u.as_str() {
        "º" | "°" | "deg" | "degree" | "degrees" => "deg".into(),
        _ => u,
    }
}

/// The power-of-ten prefix of a unit and its base: `mV` is `(1e-3, "V")`.
fn prefix_and_base(u: &str) -> (f64, &str) {
    const PREFIXES: &[(char, f64)] = &[('p', 1e-12), ('n', 1e-9), ('µ', 1e-6), ('u', 1e-6), ('m', 1e-3), ('k', 1e3)];
    let mut chars = u.chars();
    if let Some(first) = chars.next() {
        let base = chars.as_str();
        if !base.is_empty()
            && let Some(&(_, f)) = PREFIXES.iter().find(|(p, _)| *p == first)
        {
            return (f, base);
        }
    }
    (1.0, u)
}

/// How the stored counts of one channel become values.
#[derive(Debug)]
struct ZScale {
    /// Value (in `unit`) of one count.
    per_count: f64,
    /// The unit of the values; `None` for raw counts.
    unit: Option<String>,
    /// The chain, for the notes.
    how: String,
    warning: Option<String>,
}

fn z_scale(header: &Header, image: &Section, name: &str, bytes_per_pixel: u32) -> ZScale {
    let span = 2f64.powi(8 * bytes_per_pixel as i32);
    let span_text = format!("2^{}", 8 * bytes_per_pixel);
    let scale_line = ["@2:Z scale", "@3:Z scale", "@4:Z scale"].iter().find_map(|k| image.get(k).map(|v| (k, v)));
    if let Some((key, line)) = scale_line {
        let parsed = tagged(line).and_then(|t| number_unit(t.value).map(|(h, u)| (t.soft, h, clean_unit(u))));
        let Some((soft, hard, hard_unit)) = parsed else {
            return raw_counts(format!(
                "channel '{name}': its Z scale '\\{key}: {line}' ({}) is not 'V [soft scale] (...) value unit': its \
                 values are raw counts",
                image.place()
            ));
        };
        // A scale of 0 would make every value 0: it states no scale.
        if hard == 0.0 {
            return raw_counts(format!(
                "channel '{name}': its Z scale '\\{key}: {line}' ({}) is 0: its values are raw counts",
                image.place()
            ));
        }
        let per_count = hard / span;
        let Some(soft) = soft else {
            return ZScale {
                per_count,
                unit: (!hard_unit.is_empty()).then_some(hard_unit.clone()),
                how: format!("counts x {hard} {hard_unit} / {span_text}"),
                warning: None,
            };
        };
        let sens_key = format!("@{soft}");
        let ordered = header
            .sections
            .iter()
            .filter(|s| s.is(SCANNER_LISTS))
            .chain(header.sections.iter().filter(|s| s.is(SCAN_LISTS)))
            .chain(header.sections.iter().filter(|s| !s.is(IMAGE_LISTS)))
            .chain(std::iter::once(image));
        let sens = ordered.filter_map(|s| s.get(&sens_key)).next();
        let Some(sens) = sens else {
            return ZScale {
                per_count,
                unit: (!hard_unit.is_empty()).then_some(hard_unit.clone()),
                how: format!("counts x {hard} {hard_unit} / {span_text}"),
                warning: Some(format!(
                    "channel '{name}': its soft scale '\\{sens_key}' is not in the header; values are in the hard \
                     unit '{hard_unit}'"
                )),
            };
        };
        let Some((factor, sens_unit)) = tagged(sens).and_then(|t| number_unit(t.value)) else {
            return raw_counts(format!(
                "channel '{name}': its soft scale '\\{sens_key}: {sens}' is not 'V value unit': its values are raw \
                 counts"
            ));
        };
        if factor == 0.0 {
            return raw_counts(format!(
                "channel '{name}': its soft scale '\\{sens_key}: {sens}' is 0: its values are raw counts"
            ));
        }
        let sens_unit = clean_unit(sens_unit);
        let how = |unit: &str| {
            let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
            format!("counts x {hard} {hard_unit} / {span_text} x {factor}{unit} (\\{sens_key})")
        };
        if sens_unit.is_empty() {
            // A soft scale without a unit keeps the hard unit (V, mV, deg).
            return ZScale {
                per_count: per_count * factor,
                unit: (!hard_unit.is_empty()).then_some(hard_unit.clone()),
                how: how(""),
                warning: None,
            };
        }
        let (numerator, denominator) = match sens_unit.split_once('/') {
            Some((n, d)) => (n.trim().to_string(), d.trim().to_string()),
            None => (sens_unit.clone(), String::new()),
        };
        let (fh, bh) = prefix_and_base(&hard_unit);
        let (fd, bd) = prefix_and_base(&denominator);
        let conversion = if denominator == hard_unit {
            Some(1.0)
        } else if !denominator.is_empty() && bh == bd {
            Some(fh / fd)
        } else {
            None
        };
        return match conversion {
            Some(c) => ZScale {
                per_count: per_count * factor * c,
                unit: (!numerator.is_empty()).then_some(numerator),
                how: how(&sens_unit),
                warning: None,
            },
            None => ZScale {
                per_count,
                unit: (!hard_unit.is_empty()).then_some(hard_unit.clone()),
                how: format!("counts x {hard} {hard_unit} / {span_text}"),
                warning: Some(format!(
                    "channel '{name}': the soft scale '\\{sens_key}' is in {sens_unit}, which does not apply to the \
                     hard unit '{hard_unit}'; values are in {hard_unit}"
                )),
            },
        };
    }
    // Older headers: `\Z scale: 2.74 V (0.0067 V/LSB)`, no soft scale.
    if let Some(line) = image.get("Z scale") {
        let head = line.split('(').next().unwrap_or("");
        let Some((hard, unit)) = number_unit(head).filter(|&(hard, _)| hard != 0.0) else {
            return raw_counts(format!(
                "channel '{name}': its Z scale '\\Z scale: {line}' ({}) is not 'value unit' or is 0: its values are \
                 raw counts",
                image.place()
            ));
        };
        let unit = clean_unit(unit);
        return ZScale {
            per_count: hard / span,
            how: format!("counts x {hard} {unit} / {span_text} (old-style Z scale)"),
            unit: (!unit.is_empty()).then_some(unit),
            warning: None,
        };
    }
    raw_counts(format!("channel '{name}' has no Z scale in the header: its values are raw counts"))
}

/// Counts as stored, of no stated unit.
fn raw_counts(warning: String) -> ZScale {
    ZScale { per_count: 1.0, unit: None, how: "raw counts".into(), warning: Some(warning) }
}

/// A count field: a non-negative integer (as Nanoscope writes it, perhaps
/// `512` or `512.0`), naming the field and section in the error.
fn count(section: &Section, key: &str, text: &str) -> Result<usize, ReadProblem> {
    let first = text.split_whitespace().next().unwrap_or("");
    first
        .parse::<f64>()
        .ok()
        .filter(|x| x.is_finite() && *x >= 0.0 && x.fract() == 0.0 && *x <= 1e15)
        .map(|x| x as usize)
        .ok_or_else(|| bad(format!("{}: '\\{key}: {text}' is not a count", section.place())))
}

fn required<'a>(section: &'a Section, key: &str) -> Result<&'a str, ReadProblem> {
    section.get(key).ok_or_else(|| bad(format!("{} has no '\\{key}' field", section.place())))
}

/// The scan size `(x, y, unit)` of `\Scan Size: 10 10 ~m` or `\Scan Size: 10 ~m`.
fn scan_size(text: &str) -> Option<(f64, Option<f64>, String)> {
    let mut parts = text.split_whitespace();
    let x: f64 = parts.next()?.parse().ok()?;
    let second = parts.next()?;
    let (y, unit) = match second.parse::<f64>() {
        Ok(y) => (Some(y), parts.next()?),
        Err(_) => (None, second),
    };
    Some((x, y, clean_unit(unit)))
}

/// `fast:slow` of `\Aspect Ratio: 2:1`.
fn aspect(text: &str) -> Option<(f64, f64)> {
    let (a, b) = text.split_once(':')?;
    let a: f64 = a.trim().parse().ok()?;
    let b: f64 = b.trim().parse().ok()?;
    (a > 0.0 && b > 0.0 && a.is_finite() && b.is_finite()).then_some((a, b))
}

/// What the header says about one channel, before its samples are found.
struct Layout {
    name: String,
    nx: usize,
    ny: usize,
    bytes_per_pixel: u32,
    offset: usize,
    pixel_size: Option<(f64, f64)>,
    z: ZScale,
}

fn sample_type(bytes_per_pixel: u32) -> Sample {
    match bytes_per_pixel {
        1 => Sample::I8,
        2 => Sample::I16,
        _ => Sample::I32,
    }
}

/// The sections of file, equipment, scanner and scan lists whose fields
/// are worth reporting, with the keys reported.
const METADATA: &[(&[&str], &[&str])] = &[
    (&["File list"], &["Version", "Date"]),
    (&["Equipment list"], &["Description", "Microscope", "Controller", "Scanner file"]),
    (SCANNER_LISTS, &["Scanner type", "Serial Number", "Piezo size"]),
    (
        SCAN_LISTS,
        &[
            "Operating mode",
            "@MicroscopeList",
            "Scan Rate",
            "Tip Velocity",
            "Rotate Ang.",
            "X Offset",
            "Y Offset",
            "Capture direction",
            "Tip Serial Number",
        ],
    ),
];

fn metadata(header: &Header) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    for (names, keys) in METADATA {
        for key in *keys {
            let value = header.sections.iter().filter(|s| s.is(names)).find_map(|s| s.get(key));
            let Some(value) = value else { continue };
            // `S [TMMode] "Tapping"` is reported as `Tapping`.
            let value = match tagged(value) {
                Some(t) if key.starts_with('@') => t.value.trim_matches('"').to_string(),
                _ => value.replace('~', "µ"),
            };
            if !value.is_empty() && !out.iter().any(|(k, _)| k == key.trim_start_matches('@')) {
                out.push((key.trim_start_matches('@').to_string(), value));
            }
        }
    }
    out
}

pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    if bytes.starts_with(MAGIC_FORCE) {
        return Err(ReadProblem::Unsupported(
            "Nanoscope force-curve file (\\*Force file list): only images are read; export the curves from the \
             Nanoscope software"
                .into(),
        ));
    }
    if !bytes.starts_with(MAGIC_BINARY) && !bytes.starts_with(MAGIC_TEXT) {
        return Err(bad("the file does not start with '\\*File list'"));
    }
    let text_samples = bytes.starts_with(MAGIC_TEXT);
    let header = parse_header(bytes)?;
    let has_version = header.sections.first().and_then(|s| s.get("Version")).is_some();
    let scan_list = header.sections.iter().find(|s| s.is(SCAN_LISTS));
    let global = |key: &str| scan_list.and_then(|s| s.get(key));
    // The scan list's grid, a fallback for image sections of bogus sizes.
    let global_points = match (scan_list, global("Samps/line"), global("Lines")) {
        (Some(s), Some(x), Some(y)) => count(s, "Samps/line", x).ok().zip(count(s, "Lines", y).ok()),
        _ => None,
    };

    let mut notes = vec![format!(
        "Nanoscope header of {} bytes{}{}",
        header.end,
        header.sections.first().and_then(|s| s.get("Version")).map(|v| format!(", version {v}")).unwrap_or_default(),
        if text_samples { ", samples as text" } else { "" }
    )];
    let mut warnings = Vec::new();
    if header.lf_only {
        warnings.push(
            "the header's lines end in LF, not CR LF: if the file went through a text conversion (e-mail, FTP in \
             ASCII mode), its binary data are damaged"
                .into(),
        );
    }
    if !has_version {
        notes.push("the header has no \\Version (a very old file)".into());
    }
    let force = header.sections.iter().filter(|s| s.is(&["Ciao force image list"])).count();
    if force > 0 {
        notes.push(format!("{force} force-curve channel(s) not read"));
    }

    let images: Vec<&Section> = header.sections.iter().filter(|s| s.is(IMAGE_LISTS)).collect();
    if images.is_empty() {
        if force > 0 {
            return Err(ReadProblem::Unsupported(
                "Nanoscope file of force curves only (Ciao force image list): only images are read".into(),
            ));
        }
        return Err(ReadProblem::NoData("the Nanoscope header lists no image (no '\\*Ciao image list')".into()));
    }
    let single = images.len() == 1;
    let mut layouts = Vec::new();
    for image in &images {
        layouts.push(layout(&header, image, global_points, scan_list, single, text_samples, &mut notes)?);
    }

    let mut channels = Vec::with_capacity(layouts.len());
    if text_samples {
        let mut numbers = TextNumbers { bytes, pos: header.end };
        for l in &layouts {
            channels.push(text_channel(l, &mut numbers)?);
        }
    } else {
        let cursor = Cursor::new(bytes, Format::Nanoscope);
        // Samples past the end of a file whose header lines end in LF: the
        // file was most likely converted as text.
        let hint = |e: ReadProblem| match e {
            ReadProblem::Malformed { message, .. } if header.lf_only => bad(format!(
                "{message} (the header's lines end in LF, not CR LF: the file was probably converted as text, which \
                 damages its binary data; use the original file)"
            )),
            e => e,
        };
        for l in &layouts {
            let what = format!("channel '{}' (\\Data offset {})", l.name, l.offset);
            let mut c = cursor.at(l.offset).map_err(|_| {
                hint(bad(format!(
                    "{what}: the samples start at byte {}, past the end of the file ({} bytes): truncated?",
                    l.offset,
                    bytes.len()
                )))
            })?;
            let raw = c.raw_samples(l.nx, l.ny, sample_type(l.bytes_per_pixel), Endian::Little, &what).map_err(hint)?;
            let (quantity, value_scale) = quantity(&l.z);
            channels.push(Channel {
                name: l.name.clone(),
                data: ChannelData::Raw(raw.scaled(l.z.per_count, 0.0).bottom_up()),
                value_scale,
                pixel_size: l.pixel_size,
                integer: l.z.unit.is_none(),
                quantity,
                unit: l.z.unit.clone(),
            });
        }
    }
    for l in layouts {
        notes.push(format!(
            "channel '{}': {} x {} of {} bytes {}, {}{}",
            l.name,
            l.nx,
            l.ny,
            l.bytes_per_pixel,
            if text_samples { "as text".to_string() } else { format!("at byte {}", l.offset) },
            l.z.how,
            l.z.unit.as_deref().map(|u| format!(" = {u}")).unwrap_or_default()
        ));
        warnings.extend(l.z.warning);
    }
    Ok(Scan { format: Format::Nanoscope, channels, metadata: metadata(&header), notes, warnings })
}

fn quantity(z: &ZScale) -> (Quantity, Option<f64>) {
    match &z.unit {
        Some(u) => unit_quantity(u),
        None => (Quantity::Length, None),
    }
}

/// The layout of one image section.
fn layout(
    header: &Header,
    image: &Section,
    global_points: Option<(usize, usize)>,
    scan_list: Option<&Section>,
    single: bool,
    text_samples: bool,
    notes: &mut Vec<String>,
) -> Result<Layout, ReadProblem> {
    let name_field = ["@2:Image Data", "@3:Image Data", "@4:Image Data", "Image data"]
        .iter()
        .find_map(|k| image.get(k))
        .map(|v| match tagged(v) {
            Some(t) => t.soft.map_or_else(|| t.value.trim_matches('"').trim().to_string(), str::to_string),
            None => v.trim_matches('"').trim().to_string(),
        })
        .filter(|n| !n.is_empty());
    let name = match name_field {
        Some(n) => n,
        None if single => "Default".to_string(),
        None => format!("Default ({})", image.line),
    };
    let samps = required(image, "Samps/line")?;
    let mut nx = count(image, "Samps/line", samps)?;
    let mut ny = match image.get("Number of lines") {
        Some(v) => count(image, "Number of lines", v)?,
        // Some writers put both counts on `\Samps/line`.
        None => match samps.split_whitespace().nth(1) {
            Some(second) => count(image, "Samps/line", second)?,
            None => match global_points {
                Some((_, gy)) => gy,
                None => return Err(bad(format!("{} has no '\\Number of lines' field", image.place()))),
            },
        },
    };
    let points = nx.checked_mul(ny).filter(|&n| n > 0 && n <= MAX_POINTS).ok_or_else(|| {
        bad(format!(
            "{}: a grid of {nx} x {ny} points (\\Samps/line, \\Number of lines): a damaged header?",
            image.place()
        ))
    })?;
    let length = match image.get("Data length") {
        Some(v) => Some(count(image, "Data length", v)?),
        None => None,
    };
    let bytes_per_pixel = match image.get("Bytes/pixel") {
        Some(v) => count(image, "Bytes/pixel", v)?,
        None => match length {
            Some(l) if [1, 2, 4].iter().any(|&b| l == b * points) => l / points,
            _ => 2,
        },
    };
    if ![1, 2, 4].contains(&bytes_per_pixel) {
        return Err(ReadProblem::Unsupported(format!(
            "Nanoscope channel of {bytes_per_pixel} bytes per pixel ({}): only 1, 2 and 4 are read",
            image.place()
        )));
    }
    let offset = if text_samples {
        0
    } else {
        let v = required(image, "Data offset")?;
        count(image, "Data offset", v)?
    };

    let size_field = image.get("Scan Size").or_else(|| scan_list.and_then(|s| s.get("Scan Size")));
    let (mut lx, mut ly, mut size_unit) = (None, None, String::new());
    // A scan size that cannot be read leaves the pixel size unstated (noted below).
    if let Some((x, y, u)) = size_field.and_then(scan_size) {
        lx = Some(x);
        ly = y;
        size_unit = u;
    }
    let ratio = image.get("Aspect Ratio").or_else(|| scan_list.and_then(|s| s.get("Aspect Ratio"))).and_then(aspect);

    // A data block that does not hold the channel's own grid may hold the
    // scan list's (older files state bogus sizes in the image sections).
    if let Some(length) = length.filter(|_| !text_samples) {
        let need = |n: usize| n.checked_mul(bytes_per_pixel);
        if need(points).is_none_or(|n| n > length) {
            match global_points {
                Some((gx, gy))
                    if gx
                        .checked_mul(gy)
                        .filter(|&n| n > 0 && n <= MAX_POINTS)
                        .and_then(need)
                        .is_some_and(|n| n <= length) =>
                {
                    notes.push(format!(
                        "channel '{name}': {nx} x {ny} points do not fit its \\Data length of {length} bytes; the \
                         scan list's {gx} x {gy} are used"
                    ));
                    lx = lx.map(|x| x * gx as f64 / nx as f64);
                    ly = ly.map(|y| y * gy as f64 / ny as f64);
                    nx = gx;
                    ny = gy;
                }
                _ => {
                    return Err(bad(format!(
                        "{}: {nx} x {ny} samples of {bytes_per_pixel} bytes need {} bytes, \\Data length is {length}",
                        image.place(),
                        points * bytes_per_pixel
                    )));
                }
            }
        }
    }

    let factor = unit_quantity(&size_unit);
    let pixel_size = match (lx, factor) {
        (Some(x), (Quantity::Length, Some(f))) => {
            let y = match (ly, ratio) {
                (Some(y), Some((a, b))) if y == x && a != b => {
                    notes.push(format!("channel '{name}': scan height from \\Aspect Ratio {a}:{b}"));
                    x * b / a
                }
                (Some(y), _) => y,
                (None, Some((a, b))) => x * b / a,
                (None, None) => x,
            };
            let (dx, dy) = (x.abs() * f / nx as f64, y.abs() * f / ny as f64);
            (dx > 0.0 && dy > 0.0 && dx.is_finite() && dy.is_finite()).then_some((dx, dy))
        }
        _ => None,
    };
    if pixel_size.is_none() {
        notes.push(format!(
            "channel '{name}': no usable scan size ({}): pixel size not stated",
            size_field.map_or("no \\Scan Size".to_string(), |v| format!("\\Scan Size: {v}"))
        ));
    }
    let z = z_scale(header, image, &name, bytes_per_pixel as u32);
    Ok(Layout { name, nx, ny, bytes_per_pixel: bytes_per_pixel as u32, offset, pixel_size, z })
}

/// The text numbers after the header of a `?*File list` file.
struct TextNumbers<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl TextNumbers<'_> {
    /// The next whitespace-separated number, or `None` at the end.
    fn next_number(&mut self) -> Option<Result<f64, usize>> {
        let rest = self.bytes.get(self.pos..)?;
        let start = rest.iter().position(|b| !b.is_ascii_whitespace())?;
        let len = rest[start..].iter().position(|b| b.is_ascii_whitespace()).unwrap_or(rest.len() - start);
        let at = self.pos + start;
        self.pos = at + len;
        let token = &rest[start..start + len];
        Some(std::str::from_utf8(token).ok().and_then(|t| t.parse::<f64>().ok()).filter(|x| x.is_finite()).ok_or(at))
    }
}

fn text_channel(l: &Layout, numbers: &mut TextNumbers<'_>) -> Result<Channel, ReadProblem> {
    let n = l.nx * l.ny;
    // Never more than the file's bytes could hold (two per number).
    let mut values = Vec::with_capacity(n.min(numbers.bytes.len().saturating_sub(numbers.pos) / 2 + 1));
    for k in 0..n {
        match numbers.next_number() {
            Some(Ok(v)) => values.push(v * l.z.per_count),
            Some(Err(at)) => {
                return Err(bad(format!("channel '{}': sample {k} at byte {at} is not a number", l.name)));
            }
            None => {
                return Err(bad(format!(
                    "channel '{}': the file ends after {k} of its {n} text samples: truncated?",
                    l.name
                )));
            }
        }
    }
    let mut map = Array2::from_shape_vec((l.ny, l.nx), values).expect("nx * ny values");
    map.invert_axis(ndarray::Axis(0));
    let (quantity, value_scale) = quantity(&l.z);
    Ok(Channel {
        name: l.name.clone(),
        data: ChannelData::Values(map.as_standard_layout().into_owned()),
        value_scale,
        pixel_size: l.pixel_size,
        integer: l.z.unit.is_none(),
        quantity,
        unit: l.z.unit.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{damaged_copies, read_every_channel};

    /// One image section of a test file.
    struct Image<'a> {
        name: &'a str,
        nx: usize,
        ny: usize,
        bpp: usize,
        scale: &'a str,
        samples: Vec<i64>,
        extra: &'a str,
    }

    fn image<'a>(name: &'a str, bpp: usize, scale: &'a str, samples: Vec<i64>) -> Image<'a> {
        Image { name, nx: 3, ny: 2, bpp, scale, samples, extra: "" }
    }

    /// A Nanoscope file: the given scanner-list lines, image sections and
    /// their samples; the header is padded to 1024 bytes.
    fn nanoscope(first: &str, scanner: &str, images: &[Image]) -> Vec<u8> {
        let header_len = 2048;
        let mut offsets = Vec::new();
        let mut at = header_len;
        for im in images {
            offsets.push(at);
            at += im.nx * im.ny * im.bpp;
        }
        let mut h = format!(
            "{first}\r\n\\Version: 0x09300201\r\n\\Date: 03:40:34 PM Thu Mar 09 2017\r\n\\Data length: {header_len}\r\n\
             \\*Equipment list\r\n\\Description: Dimension Icon\r\n\\*Scanner list\r\n{scanner}\
             \\*Ciao scan list\r\n\\Scan Size: 500 nm\r\n\\Samps/line: 3\r\n\\Lines: 2\r\n\\Scan Rate: 0.99\r\n\
             \\@Sens. ZsensSens: V 50 nm/V\r\n"
        );
        for (im, off) in images.iter().zip(&offsets) {
            h += &format!(
                "\\*Ciao image list\r\n\\Data offset: {off}\r\n\\Data length: {}\r\n\\Bytes/pixel: {}\r\n\
                 \\Samps/line: {}\r\n\\Number of lines: {}\r\n\\Scan Size: 300 200 nm\r\n{}\
                 \\@2:Image Data: S [{}] \"{} long\"\r\n{}",
                im.nx * im.ny * im.bpp,
                im.bpp,
                im.nx,
                im.ny,
                im.extra,
                im.name,
                im.name,
                im.scale
            );
        }
        h += "\\*File list end\r\n";
        let mut out = h.into_bytes();
        assert!(out.len() <= header_len);
        out.resize(header_len, 0);
        for im in images {
            for &s in &im.samples {
                match im.bpp {
                    1 => out.push(s as i8 as u8),
                    2 => out.extend_from_slice(&(s as i16).to_le_bytes()),
                    _ => out.extend_from_slice(&(s as i32).to_le_bytes()),
                }
            }
        }
        out
    }

    const SCANNER: &str = "\\@Sens. Zsens: V 20 nm/V\r\n\\@Sens. Phase: V 1.000000 \r\n";

    fn map(bytes: &[u8], channel: Option<&str>) -> crate::io::HeightMap {
        read(bytes).unwrap().into_map(channel, SampleSource::Bytes(bytes)).unwrap()
    }

    #[test]
    fn channels_follow_the_z_scale_chain_with_the_first_stored_line_at_the_bottom() {
        let bytes = nanoscope(
            "\\*File list",
            SCANNER,
            &[
                image(
                    "Height",
                    2,
                    "\\@2:Z scale: V [Sens. Zsens] (0.0067 V/LSB) 655.36 V\r\n",
                    vec![1, 2, 3, 4, 5, -6],
                ),
                image("Phase", 2, "\\@2:Z scale: V [Sens. Phase] (0.0055 \u{ba}/LSB) 360 \u{ba}\r\n", vec![0; 6]),
            ],
        );
        let scan = read(&bytes).unwrap();
        assert_eq!(scan.channels.len(), 2);
        assert_eq!(scan.channels[0].name, "Height");
        assert_eq!(scan.channels[1].unit.as_deref(), Some("deg"));
        assert_eq!(scan.channels[1].quantity, Quantity::Other);
        assert!(scan.metadata.iter().any(|(k, v)| k == "Description" && v == "Dimension Icon"), "{:?}", scan.metadata);
        let m = map(&bytes, None);
        assert_eq!(m.channel, "Height");
        assert_eq!(m.values.dim(), (2, 3));
        // One count is 655.36 V / 65536 x 20 nm/V = 0.2 nm; stored line 0 is the bottom row.
        let expect = [[4.0, 5.0, -6.0], [1.0, 2.0, 3.0]];
        for ((i, j), v) in m.values.indexed_iter() {
            assert!((v - 0.2 * expect[i][j]).abs() < 1e-12, "{:?}", m.values);
        }
        assert_eq!(m.height_scale, Some(1e-9));
        assert_eq!(m.unit.as_deref(), Some("nm"));
        assert!(!m.integer);
        let (dx, dy) = m.pixel_size.unwrap();
        assert!((dx - 100e-9).abs() < 1e-20 && (dy - 100e-9).abs() < 1e-20);
    }

    #[test]
    fn four_byte_samples_span_two_to_the_32_and_the_soft_scale_may_be_in_the_scan_list() {
        let bytes = nanoscope(
            "\\*File list",
            SCANNER,
            &[image(
                "ZSensor",
                4,
                "\\@2:Z scale: V [Sens. ZsensSens] (0.00000000572205 V/LSB) 42.94967296 V\r\n",
                vec![100, -100, 1 << 30, 0, 0, 0],
            )],
        );
        let m = map(&bytes, None);
        // 42.94967296 V / 2^32 x 50 nm/V = 5e-7 nm per count.
        assert!((m.values[[1, 0]] - 100.0 * 5e-7).abs() < 1e-15, "{:?}", m.values);
        assert!((m.values[[1, 2]] - f64::from(1 << 30) * 5e-7).abs() < 1e-9);
        assert_eq!(m.unit.as_deref(), Some("nm"));
    }

    #[test]
    fn one_byte_samples_and_a_soft_scale_in_another_prefix_are_converted() {
        let bytes = nanoscope(
            "\\*File list",
            "\\@Sens. Zsens: V 20 nm/V\r\n",
            &[image("Height", 1, "\\@2:Z scale: V [Sens. Zsens] (1 mV/LSB) 2560 mV\r\n", vec![1, -1, 0, 0, 0, 0])],
        );
        let m = map(&bytes, None);
        // 2560 mV / 256 = 10 mV = 0.01 V per count, x 20 nm/V = 0.2 nm.
        assert!((m.values[[1, 0]] - 0.2).abs() < 1e-12, "{:?}", m.values);
        assert!((m.values[[1, 1]] + 0.2).abs() < 1e-12);
    }

    #[test]
    fn channels_not_in_length_units_are_other_quantities() {
        let bytes = nanoscope(
            "\\*File list",
            "\\@Sens. Current: V 10 nA/V\r\n",
            &[
                image("Current", 2, "\\@2:Z scale: V [Sens. Current] (0.0003 V/LSB) 65.536 V\r\n", vec![1; 6]),
                image("Potential", 2, "\\@2:Z scale: V (0.0003 V/LSB) 65.536 V\r\n", vec![2; 6]),
            ],
        );
        let scan = read(&bytes).unwrap();
        let c = &scan.channels[0];
        assert_eq!((c.quantity, c.unit.as_deref(), c.value_scale), (Quantity::Other, Some("nA"), Some(1e-9)));
        let p = &scan.channels[1];
        assert_eq!((p.quantity, p.unit.as_deref(), p.value_scale), (Quantity::Other, Some("V"), Some(1.0)));
        let m = scan.into_map(Some("Potential"), SampleSource::Bytes(&bytes)).unwrap();
        assert!((m.values[[0, 0]] - 0.002).abs() < 1e-15);
    }

    #[test]
    fn a_missing_soft_scale_keeps_the_hard_unit_with_a_warning() {
        let bytes = nanoscope(
            "\\*File list",
            "",
            &[image("Height", 2, "\\@2:Z scale: V [Sens. Nowhere] (0.0003 V/LSB) 65.536 V\r\n", vec![1; 6])],
        );
        let scan = read(&bytes).unwrap();
        assert!(scan.warnings.iter().any(|w| w.contains("Sens. Nowhere")), "{:?}", scan.warnings);
        assert_eq!(scan.channels[0].unit.as_deref(), Some("V"));
        assert_eq!(scan.channels[0].quantity, Quantity::Other);
    }

    #[test]
    fn a_z_scale_or_soft_scale_of_zero_keeps_the_raw_counts() {
        let scanner = "\\@Sens. Zsens: V 20 nm/V\r\n\\@Sens. Zero: V 0 nm/V\r\n";
        let bytes = nanoscope(
            "\\*File list",
            scanner,
            &[
                image("Hard", 2, "\\@2:Z scale: V [Sens. Zsens] (0 V/LSB) 0 V\r\n", vec![3; 6]),
                image("Soft", 2, "\\@2:Z scale: V [Sens. Zero] (0.0067 V/LSB) 655.36 V\r\n", vec![4; 6]),
                image("Old", 2, "\\Z scale: 0 nm (0 nm/LSB)\r\n", vec![5; 6]),
            ],
        );
        let scan = read(&bytes).unwrap();
        for (k, (name, stored)) in [("Hard", 3.0), ("Soft", 4.0), ("Old", 5.0)].into_iter().enumerate() {
            let c = &scan.channels[k];
            assert_eq!((c.unit.as_deref(), c.value_scale, c.integer), (None, None, true), "{name}");
            assert!(
                scan.warnings.iter().any(|w| w.contains(&format!("'{name}'")) && w.contains("raw counts")),
                "{name}: {:?}",
                scan.warnings
            );
            assert_eq!(map(&bytes, Some(name)).values[[0, 0]], stored, "{name}");
        }
    }

    #[test]
    fn old_style_z_scales_and_channels_without_any_keep_what_the_header_says() {
        let bytes = nanoscope(
            "\\*File list",
            "",
            &[
                image("Height", 2, "\\Z scale: 655.36 nm (0.01 nm/LSB)\r\n", vec![3; 6]),
                image("Raw", 2, "", vec![7; 6]),
            ],
        );
        let scan = read(&bytes).unwrap();
        let h = &scan.channels[0];
        assert_eq!((h.unit.as_deref(), h.value_scale, h.integer), (Some("nm"), Some(1e-9), false));
        let r = &scan.channels[1];
        assert_eq!((r.unit.as_deref(), r.value_scale, r.integer, r.quantity), (None, None, true, Quantity::Length));
        assert!(scan.warnings.iter().any(|w| w.contains("'Raw' has no Z scale")), "{:?}", scan.warnings);
        let m = scan.into_map(Some("Raw"), SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(m.values[[0, 0]], 7.0);
        let m = map(&bytes, Some("Height"));
        assert!((m.values[[0, 0]] - 0.03).abs() < 1e-12);
    }

    #[test]
    fn one_number_scan_sizes_use_the_aspect_ratio() {
        let mut im = image("Height", 2, "\\@2:Z scale: V [Sens. Zsens] (1 V/LSB) 65536 V\r\n", vec![0; 8]);
        im.nx = 4;
        im.ny = 2;
        let bytes = nanoscope("\\*File list", SCANNER, &[im]);
        let text = String::from_utf8_lossy(&bytes)
            .replace("\\Scan Size: 300 200 nm", "\\Scan Size: 4 ~m\r\n\\Aspect Ratio: 2:1");
        let mut bytes = text.into_bytes();
        // Keep the samples where the header says (the header is padded).
        let pad = bytes.iter().rposition(|&b| b == b'\n').unwrap();
        bytes.truncate(pad + 1);
        bytes.resize(2048, 0);
        bytes.extend_from_slice(&[0; 16]);
        let m = map(&bytes, None);
        let (dx, dy) = m.pixel_size.unwrap();
        assert!((dx - 1e-6).abs() < 1e-18 && (dy - 1e-6).abs() < 1e-18, "{dx} {dy}");
    }

    #[test]
    fn text_samples_after_the_header_are_read() {
        let mut h = String::from(
            "?*File list\r\n\\Version: 0x04220200\r\n\\*Scanner list\r\n\\@Sens. Zsens: V 20 nm/V\r\n\
             \\*Ciao image list\r\n\\Data offset: 0\r\n\\Data length: 12\r\n\\Bytes/pixel: 2\r\n\\Samps/line: 3\r\n\
             \\Number of lines: 2\r\n\\Scan size: 3 2 ~m\r\n\\@2:Image Data: S [Height] \"Height\"\r\n\
             \\@2:Z scale: V [Sens. Zsens] (1 V/LSB) 65536 V\r\n\\*File list end\r\n",
        );
        h += "1 2 3\r\n4 5 6\r\n";
        let bytes = h.into_bytes();
        let m = map(&bytes, None);
        assert_eq!(m.values, ndarray::arr2(&[[80.0, 100.0, 120.0], [20.0, 40.0, 60.0]]));
        assert_eq!(m.pixel_size, Some((1e-6, 1e-6)));
        let cut = &bytes[..bytes.len() - 4];
        let e = read(cut).unwrap_err().to_string();
        assert!(e.contains("ends after 5 of its 6"), "{e}");
        let mut garbage = bytes.clone();
        let n = garbage.len();
        garbage[n - 3] = b'x';
        assert!(read(&garbage).unwrap_err().to_string().contains("sample 5"));
    }

    #[test]
    fn every_prefix_of_a_file_is_an_error_not_a_panic() {
        let bytes = nanoscope(
            "\\*File list",
            SCANNER,
            &[image("Height", 2, "\\@2:Z scale: V [Sens. Zsens] (0.0067 V/LSB) 655.36 V\r\n", vec![1; 6])],
        );
        for n in 0..bytes.len() {
            let cut = &bytes[..n];
            if let Ok(scan) = read(cut) {
                panic!("a prefix of {n} bytes read as {scan:?}");
            }
        }
    }

    #[test]
    fn damaged_fields_are_named() {
        let good = nanoscope(
            "\\*File list",
            SCANNER,
            &[image("Height", 2, "\\@2:Z scale: V [Sens. Zsens] (0.0067 V/LSB) 655.36 V\r\n", vec![1; 6])],
        );
        let text = String::from_utf8_lossy(&good).to_string();
        let damaged = |from: &str, to: &str| read(text.replacen(from, to, 1).as_bytes()).unwrap_err().to_string();
        let e = damaged("\\Samps/line: 3\r\n\\Number", "\\Samps/line: three\r\n\\Number");
        assert!(e.contains("Samps/line: three") && e.contains("Ciao image list"), "{e}");
        let e = damaged("\\Bytes/pixel: 2", "\\Bytes/pixel: 3");
        assert!(e.contains("3 bytes per pixel"), "{e}");
        let e = damaged("\\Data offset: 2048", "\\Data offset: 999999");
        assert!(e.contains("past the end"), "{e}");
        let e = damaged("\\Data length: 12", "\\Data length: 6");
        assert!(e.contains("Data length is 6"), "{e}");
        // A Z scale that cannot be read leaves the channel in counts, with a warning naming it.
        let text = text.replacen("(0.0067 V/LSB) 655.36 V", "(0.0067 V/LSB) lotsof V", 1);
        let scan = read(text.as_bytes()).unwrap();
        assert!(scan.warnings.iter().any(|w| w.contains("Z scale") && w.contains("lotsof V")), "{:?}", scan.warnings);
        assert_eq!((scan.channels[0].value_scale, scan.channels[0].integer), (None, true));
        let scan = read(text.replacen("\\Scan Size: 300 200 nm", "\\Scan Size: 300 200 ??", 1).as_bytes()).unwrap();
        assert_eq!(scan.channels[0].pixel_size, None);
        assert!(scan.notes.iter().any(|n| n.contains("300 200 ??")), "{:?}", scan.notes);
        let e = damaged("\\*File list end", "\\*File list ending");
        assert!(e.contains("File list end"), "{e}");
        let e = damaged("\\Samps/line: 3\r\n\\Number of lines: 2", "\\Samps/line: 300000\r\n\\Number of lines: 200000");
        assert!(e.contains("300000 x 200000"), "{e}");
    }

    #[test]
    fn a_file_converted_to_lf_line_ends_is_named_as_such() {
        let good = nanoscope(
            "\\*File list",
            SCANNER,
            &[image("Height", 2, "\\@2:Z scale: V [Sens. Zsens] (0.0067 V/LSB) 655.36 V\r\n", vec![1; 6])],
        );
        let converted: Vec<u8> = String::from_utf8_lossy(&good).replace("\r\n", "\n").trim_end_matches('\0').into();
        let e = read(&converted).unwrap_err().to_string();
        assert!(e.contains("converted as text"), "{e}");
        // A file whose header alone is in LF still reads, with a warning.
        let mut lf = String::from_utf8_lossy(&good[..2048]).replace("\r\n", "\n").into_bytes();
        lf.resize(2048, 0);
        lf.extend_from_slice(&good[2048..]);
        let scan = read(&lf).unwrap();
        assert!(scan.warnings.iter().any(|w| w.contains("LF")), "{:?}", scan.warnings);
    }

    #[test]
    fn force_curves_are_refused_and_detection_is_by_the_first_line() {
        let e = read(b"\\*Force file list\r\n\\Version: 0x05120130\r\n").unwrap_err();
        assert!(matches!(e, ReadProblem::Unsupported(_)), "{e}");
        assert!(sniff(b"\\*File list\r\n\\Version: 1"));
        assert!(sniff(b"?*File list\r\n"));
        assert!(sniff(b"\\*File list\n"));
        assert!(sniff(b"\\*Force file list\r\n"));
        for other in
            [&b"\\*File listing"[..], b"GWYP\0\0", b"II*\0", b"\x05\x00\x00\x00", b"Gwyddion Simple Field 1.0\n"]
        {
            assert!(!sniff(other), "{other:?}");
        }
    }

    #[test]
    fn header_values_of_the_at_form_are_parsed() {
        assert_eq!(
            tagged("V [Sens. Zsens] (0.006713867 V/LSB) 55.00000 V"),
            Some(Tagged { soft: Some("Sens. Zsens"), value: "55.00000 V" })
        );
        assert_eq!(tagged("S [] \"Peak Force Error\""), Some(Tagged { soft: None, value: "\"Peak Force Error\"" }));
        assert_eq!(tagged("V 1.000000 "), Some(Tagged { soft: None, value: "1.000000" }));
        assert_eq!(tagged("V [unclosed (1 V/LSB) 2 V"), None);
        assert_eq!(
            tagged("V [Sens. LogStiffnessSens] (0.00000000745058 log(Arb)/LSB) 32.00000 log(Arb)"),
            Some(Tagged { soft: Some("Sens. LogStiffnessSens"), value: "32.00000 log(Arb)" })
        );
        assert_eq!(split_entry("@2:Z scale: V 1"), ("@2:Z scale", "V 1"));
        assert_eq!(split_entry("Date: 09:57:48 AM"), ("Date", "09:57:48 AM"));
        assert_eq!(split_entry("Strip chart : Disabled"), ("Strip chart", "Disabled"));
        assert_eq!(scan_size("10 10 ~m"), Some((10.0, Some(10.0), "µm".into())));
        assert_eq!(scan_size("500 nm"), Some((500.0, None, "nm".into())));
    }

    #[test]
    fn randomly_damaged_files_never_panic() {
        let bytes = nanoscope(
            "\\*File list",
            SCANNER,
            &[
                image("Height", 2, "\\@2:Z scale: V [Sens. Zsens] (0.0067 V/LSB) 655.36 V\r\n", vec![1; 6]),
                image("Phase", 4, "\\@2:Z scale: V [Sens. Phase] (0.0055 deg/LSB) 360 deg\r\n", vec![2; 6]),
            ],
        );
        // The header is where the damage matters.
        let header = bytes.iter().position(|&b| b == 0).unwrap();
        damaged_copies(&bytes[..header], 3000, |b| {
            let mut file = b.to_vec();
            file.extend_from_slice(&bytes[header..]);
            read_every_channel(&file, read);
        });
    }
}
