//! Text height maps and profiles: a matrix of heights (rows = y), an XYZ
//! point list, or a profile (one column of heights, or `x height` columns).
//!
//! * Before the data, any line that is not all numbers is header text, with
//!   or without a leading `#` (`#` and `%` lines are comments anywhere).
//!   Header facts are `key: value`, `key = value` (several `k=v` on a line,
//!   as in `h=650 w=650`) or `key,value` (CSV exports):
//!   - sizes: `Width`, `Height` (Gwyddion: the size along y, not a height),
//!     `x-length`, `y-length`, `XReal`, `YReal`, `Length` (of a profile),
//!     each with its own unit (`# Width: 12.34 µm`, `# Height: 5678.9 nm`),
//!     or in `x-unit`/`XYUnits`;
//!   - `pixel size = 3.69862e-007 m`, `Resolution,0.156 um/sample`;
//!   - points: `w`/`x-pixels`/`XRes`/`columns`, `h`/`y-pixels`/`YRes`/`rows`
//!     (checked against the data);
//!   - the unit of the values: `Value units`, `z-unit`, `ZUnits`, `data
//!     unit`; `height conversion factor (-> m) = 2.9e-8` makes the height
//!     value x factor in the unit named (so `data unit = rad` is then a
//!     height); a unit that is not a length without a conversion makes the
//!     values a non-height channel;
//!   - `Channel`: the channel's name.
//! * A line of column names right before the data (`x [mm], z [um]`,
//!   `Lateral um,Raw Micrometer`) and a row of units (`mm;µm`) give the units
//!   of the columns.
//! * The separator is found on the first data line: `;`, else tab, else `,`,
//!   else spaces. With `;` or tab separators a comma inside a number is a
//!   decimal comma; with `,` separators a decimal comma cannot be told from a
//!   separator, and a ragged row is reported. Empty fields at the end of a
//!   row are ignored.
//! * `NaN`, `nan`, `bad`, `inf`, `-inf`, `infinity` mark undefined points.
//! * Shapes: one column is a profile of heights; two columns whose first one
//!   rises at a constant step (to the printed precision) are a profile `x,
//!   height`; three columns are an XYZ list (gridded whatever the order of
//!   the points) unless the header says the file is a matrix (Gwyddion's
//!   `Width`/`Height`/`Channel`, or `w`/`h` equal to the data's shape);
//!   anything else is a matrix.

use ndarray::Array2;

use super::{Channel, Format, Quantity, ReadProblem, Scan};
use crate::units::{Dimension, length_unit_factor, parse_quantity};

/// Header facts read from the text before the data.
#[derive(Debug, Default)]
struct Header {
    size_x: Option<Length>,
    size_y: Option<Length>,
    pixel: Option<Length>,
    lateral_unit: Option<f64>,
    /// The unit of the values, as named, and its factor to metres if a length.
    value_unit: Option<(String, Option<f64>)>,
    /// `height conversion factor (-> UNIT) = f`: metres per value.
    conversion: Option<f64>,
    pixels_x: Option<usize>,
    pixels_y: Option<usize>,
    channel: Option<String>,
    /// Gwyddion's export keys were seen: the file is a matrix.
    matrix_keys: bool,
}

/// Why a header value is not taken.
enum HeaderValue {
    /// It does not read as the key's kind of value: ignored, with a warning
    /// (headers are free text).
    Unreadable(ReadProblem),
    /// It reads, and is wrong (a size of zero): an error.
    Wrong(ReadProblem),
}

/// A length in a header: metres when it had a unit, else the bare number.
#[derive(Clone, Copy, Debug)]
enum Length {
    Metres(f64),
    Bare(f64),
}

fn normalise(key: &str) -> String {
    key.chars().filter(|c| c.is_alphanumeric()).flat_map(char::to_lowercase).collect()
}

impl Header {
    /// Reads one header line. A known key whose value does not parse is
    /// ignored with a warning (headers are free text); a size that parses
    /// and is zero or negative is an error (the file is wrong, and no pixel
    /// size could come of it).
    fn read(&mut self, line: usize, text: &str, warnings: &mut Vec<String>) -> Result<(), ReadProblem> {
        for (key, value) in pairs(text) {
            match self.read_pair(line, key, value) {
                Ok(()) => {}
                Err(HeaderValue::Unreadable(e)) => warnings.push(format!("{e}; ignored")),
                Err(HeaderValue::Wrong(e)) => return Err(e),
            }
        }
        Ok(())
    }

    fn read_pair(&mut self, line: usize, key: &str, value: &str) -> Result<(), HeaderValue> {
        let value = value.trim();
        let bad = |what: &str| {
            HeaderValue::Unreadable(ReadProblem::Line { line, message: format!("header {what}: '{value}'") })
        };
        let length = |v: &str| -> Result<Length, HeaderValue> {
            let has_unit = v.chars().last().is_some_and(|c| !(c.is_ascii_digit() || c == '.'));
            match parse_quantity(v, Dimension::Length) {
                Ok(m) if m > 0.0 && has_unit => Ok(Length::Metres(m)),
                Ok(m) if m > 0.0 => Ok(Length::Bare(m)),
                Ok(m) => Err(HeaderValue::Wrong(ReadProblem::Line {
                    line,
                    message: format!(
                        "header {}: '{value}': the {} is {}, where a scan has a positive size",
                        key.trim(),
                        key.trim().to_lowercase(),
                        if m == 0.0 { "zero" } else { "negative" }
                    ),
                })),
                Err(_) => Err(bad("is not a positive length")),
            }
        };
        let unit = |v: &str| length_unit_factor(v).ok_or_else(|| bad("is not a length unit"));
        let count = |v: &str| v.parse::<usize>().map_err(|_| bad("is not a count"));
        let key_norm = normalise(key);
        if key_norm.starts_with("heightconversionfactor") {
            // `height conversion factor (-> m)`: the unit is named in the key.
            let target = key.split_once("->").map(|(_, u)| u.trim_end_matches(')').trim()).unwrap_or("m");
            let to_metres = length_unit_factor(target).ok_or_else(|| bad("names no length unit"))?;
            let f: f64 = value.parse().map_err(|_| bad("is not a number"))?;
            if !(f.is_finite() && f != 0.0) {
                return Err(bad("is not a conversion factor"));
            }
            self.conversion = Some(f * to_metres);
            return Ok(());
        }
        match key_norm.as_str() {
            "width" | "xlength" | "xreal" | "xsize" | "scansizex" | "breite" => {
                self.matrix_keys |= key_norm == "width";
                self.size_x = Some(length(value)?);
            }
            "height" | "ylength" | "yreal" | "ysize" | "scansizey" | "hohe" => {
                self.matrix_keys |= key_norm == "height";
                self.size_y = Some(length(value)?);
            }
            "length" => self.size_x = Some(length(value)?),
            "pixelsize" | "resolution" | "pixelspacing" | "spacing" => {
                let v = value.split('/').next().unwrap_or(value).trim();
                self.pixel = Some(length(v)?);
            }
            "xyunits" | "xunit" | "xunits" | "lateralunit" | "yunit" => self.lateral_unit = Some(unit(value)?),
            "valueunits" | "valueunit" | "zunit" | "zunits" | "heightunit" | "dataunit" | "unit" => {
                self.value_unit = Some((value.to_string(), length_unit_factor(value)));
            }
            "xpixels" | "xres" | "columns" | "w" | "numberofcolumns" => self.pixels_x = Some(count(value)?),
            "ypixels" | "yres" | "rows" | "h" | "numberofrows" | "numberoflines" => self.pixels_y = Some(count(value)?),
            "channel" | "kanal" => {
                self.matrix_keys = true;
                self.channel = Some(value.to_string());
            }
            _ => {}
        }
        Ok(())
    }

    fn size(&self, q: Option<Length>) -> Option<f64> {
        match q? {
            Length::Metres(m) => Some(m),
            Length::Bare(v) => self.lateral_unit.map(|u| v * u),
        }
    }

    /// The pixel size stated directly (`pixel size`, `Resolution`), in m.
    fn pixel(&self) -> Option<f64> {
        self.size(self.pixel)
    }

    /// Metres per value and what the values are, from the header.
    fn value_scale(&self) -> (Option<f64>, Quantity, Option<String>) {
        if let Some(f) = self.conversion {
            return (Some(f), Quantity::Length, Some("m".into()));
        }
        match &self.value_unit {
            Some((name, Some(f))) => (Some(*f), Quantity::Length, Some(name.clone())),
            Some((name, None)) => (None, Quantity::Other, Some(name.clone())),
            None => (None, Quantity::Length, None),
        }
    }
}

/// The `(key, value)` pairs of a header line: `key: value`, `key = value`,
/// several `k=v` separated by spaces, or `key,value`.
fn pairs(text: &str) -> Vec<(&str, &str)> {
    if text.matches('=').count() > 1 && !text.contains(':') {
        // `h=650 w=650`: each space-separated word with `=` starts a pair.
        let mut out: Vec<(&str, &str)> = Vec::new();
        let mut rest = text.trim();
        while let Some(eq) = rest.find('=') {
            let key = rest[..eq].trim();
            let after = &rest[eq + 1..];
            let next_eq = after.find('=');
            let (value, tail) = match next_eq {
                Some(n) => {
                    let cut = after[..n].trim_end().rfind(char::is_whitespace).unwrap_or(n);
                    (&after[..cut], &after[cut..])
                }
                None => (after, ""),
            };
            out.push((key, value.trim()));
            if tail.is_empty() || tail.len() == rest.len() {
                break;
            }
            rest = tail;
        }
        return out;
    }
    if let Some((k, v)) = text.split_once(':').or_else(|| text.split_once('=')) {
        return vec![(k, v)];
    }
    match text.split_once([',', ';', '\t']) {
        Some((k, v)) => vec![(k, v.split([',', ';', '\t']).next().unwrap_or(v))],
        None => Vec::new(),
    }
}

/// Parses one token; NaN for a marker of an undefined point.
fn token_value(token: &str, decimal_comma: bool) -> Result<f64, ()> {
    let lower = token.to_ascii_lowercase();
    if matches!(lower.as_str(), "nan" | "bad" | "inf" | "-inf" | "+inf" | "infinity" | "-infinity" | "+infinity") {
        return Ok(f64::NAN);
    }
    let parsed = if decimal_comma { token.replace(',', ".").parse::<f64>() } else { token.parse::<f64>() };
    match parsed {
        Ok(v) if v.is_finite() => Ok(v),
        // `1e400` is a number too large for a double, not a marked hole.
        Ok(_) | Err(_) => Err(()),
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Separator {
    Whitespace,
    Char(char),
}

impl Separator {
    /// The separator a line uses, and whether commas are decimal commas.
    fn of(line: &str) -> (Separator, bool) {
        if line.contains(';') {
            (Separator::Char(';'), line.contains(','))
        } else if line.contains('\t') {
            (Separator::Char('\t'), line.contains(','))
        } else if line.contains(',') {
            (Separator::Char(','), false)
        } else {
            (Separator::Whitespace, false)
        }
    }

    /// The fields of a line, without the empty fields at its end.
    fn split(self, line: &str) -> Vec<&str> {
        match self {
            Separator::Whitespace => line.split_ascii_whitespace().collect(),
            Separator::Char(c) => {
                let mut fields: Vec<&str> = line.split(c).map(str::trim).collect();
                while fields.last().is_some_and(|f| f.is_empty()) {
                    fields.pop();
                }
                fields
            }
        }
    }
}

/// The values of a row, or the column and text of the first field that is
/// not a number. Empty fields inside a tab-separated row are skipped.
fn row_values(fields: &[&str], sep: Separator, decimal_comma: bool, out: &mut Vec<f64>) -> Result<(), (usize, String)> {
    for (col, field) in fields.iter().enumerate() {
        if field.is_empty() {
            if sep == Separator::Char('\t') {
                continue;
            }
            return Err((col, String::new()));
        }
        out.push(token_value(field, decimal_comma).map_err(|_| (col, field.to_string()))?);
    }
    Ok(())
}

/// Digits after the decimal point of a plain decimal token (none for
/// scientific notation), for the printed precision of a coordinate.
fn decimals(token: &str) -> Option<usize> {
    if token.contains(['e', 'E']) {
        return None;
    }
    Some(token.split_once(['.', ',']).map_or(0, |(_, d)| d.len()))
}

/// Parses text as a matrix, an XYZ list or a profile.
pub(super) fn parse_text(text: &str) -> Result<Scan, ReadProblem> {
    let mut header = Header::default();
    let mut warnings = Vec::new();
    // Header lines without a key (their text), the last two kept for names and units.
    let mut last_lines: Vec<String> = Vec::new();
    let mut values: Vec<f64> = Vec::with_capacity(text.len() / 8);
    let (mut ncols, mut nrows, mut first_line) = (0usize, 0usize, 0usize);
    let (mut separator, mut decimal_comma) = (Separator::Whitespace, false);
    let mut x_decimals: Option<usize> = Some(0);
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        let trimmed = line.trim().trim_start_matches('\u{feff}');
        if trimmed.is_empty() {
            continue;
        }
        if let Some(comment) = trimmed.strip_prefix('#').or_else(|| trimmed.strip_prefix('%')) {
            if nrows == 0 {
                header.read(number, comment.trim(), &mut warnings)?;
                push_last(&mut last_lines, comment.trim());
            }
            continue;
        }
        let (sep, comma) = if nrows == 0 { Separator::of(trimmed) } else { (separator, decimal_comma) };
        let fields = sep.split(trimmed);
        let before = values.len();
        match row_values(&fields, sep, comma, &mut values) {
            Ok(()) if values.len() > before => {}
            Ok(()) => continue,
            Err((col, token)) => {
                values.truncate(before);
                let data_like =
                    token.is_empty() && fields.iter().all(|f| f.is_empty() || token_value(f, comma).is_ok());
                if nrows == 0 && !data_like {
                    // Text before the data is header.
                    header.read(number, trimmed, &mut warnings)?;
                    push_last(&mut last_lines, trimmed);
                    continue;
                }
                let message = if token.is_empty() {
                    format!("column {}: empty value", col + 1)
                } else {
                    format!("column {}: '{}' is not a number", col + 1, shorten(&token))
                };
                return Err(ReadProblem::Line { line: number, message });
            }
        }
        let count = values.len() - before;
        if nrows == 0 {
            (separator, decimal_comma) = (sep, comma);
            ncols = count;
            first_line = number;
        } else if count != ncols {
            let hint = if separator == Separator::Char(',') {
                " (with ',' as separator, decimal commas are not readable: use '.' or ';')"
            } else {
                ""
            };
            return Err(ReadProblem::Line {
                line: number,
                message: format!("{count} values, but line {first_line} has {ncols} (ragged rows){hint}"),
            });
        }
        if ncols == 2 || ncols == 1 {
            x_decimals = match (x_decimals, fields.first().and_then(|f| decimals(f))) {
                (Some(a), Some(b)) => Some(a.max(b)),
                _ => None,
            };
        }
        nrows += 1;
    }
    if nrows == 0 {
        return Err(ReadProblem::NoData("no data lines (only comments, header or blank lines)".into()));
    }
    let columns = column_units(&last_lines, separator, ncols);
    let mut scan = if ncols == 1 || (ncols == 2 && nrows >= 3 && rises(&values, ncols, x_decimals)) {
        profile(values, nrows, ncols, &header, &columns)?
    } else if ncols == 3 && nrows >= 4 && !says_matrix(&header, nrows) {
        let lateral = columns.units[0].or(header.lateral_unit);
        let height = columns.units[2].or(header.value_scale().0);
        super::xyz::grid(&values, nrows, lateral, height)?
    } else {
        let matrix = Array2::from_shape_vec((nrows, ncols), values).expect("rows have equal length");
        matrix_map(matrix, &header)?
    };
    scan.warnings.extend(warnings);
    Ok(scan)
}

fn push_last(lines: &mut Vec<String>, text: &str) {
    lines.push(text.to_string());
    if lines.len() > 2 {
        lines.remove(0);
    }
}

/// True when the header says the data are a matrix (so three columns are
/// not an XYZ list).
fn says_matrix(header: &Header, nrows: usize) -> bool {
    header.matrix_keys || header.pixels_x == Some(3) || header.pixels_y == Some(nrows)
}

/// Units of the columns, from a line of names or a row of units right before
/// the data.
#[derive(Debug, Default)]
struct Columns {
    /// Metres per value of each column, where a unit is named.
    units: Vec<Option<f64>>,
    /// The unit of each column as named.
    unit_names: Vec<Option<String>>,
}

fn column_units(last_lines: &[String], separator: Separator, ncols: usize) -> Columns {
    let mut columns = Columns { units: vec![None; ncols], unit_names: vec![None; ncols] };
    for line in last_lines.iter().rev() {
        if line.contains(':') || line.contains('=') {
            break;
        }
        let fields = split_names(line, separator);
        if fields.len() != ncols {
            break;
        }
        let all_units = fields.iter().all(|f| length_unit_factor(f.trim_matches(['[', ']', '(', ')'])).is_some());
        for (k, field) in fields.iter().enumerate() {
            if let (None, Some((factor, name))) = (columns.units[k], unit_of_field(field)) {
                columns.units[k] = Some(factor);
                columns.unit_names[k] = Some(name);
            }
        }
        if !all_units {
            // A line of names ends the search (a units row sits below its names).
            break;
        }
    }
    columns
}

/// The fields of a line of column names: with spaces as separator, a
/// bracketed unit belongs to the name before it (`x [mm] z [nm]`).
fn split_names(line: &str, separator: Separator) -> Vec<String> {
    let fields = separator.split(line);
    if separator != Separator::Whitespace {
        return fields.into_iter().map(str::to_string).collect();
    }
    let mut out: Vec<String> = Vec::new();
    for f in fields {
        match out.last_mut() {
            Some(last) if f.starts_with(['[', '(']) => {
                last.push(' ');
                last.push_str(f);
            }
            _ => out.push(f.to_string()),
        }
    }
    out
}

/// The length unit a column name or unit field carries: `[mm]`, `(um)`,
/// `X_(microns)`, `Lateral um`, `Raw Micrometer`, or a bare `mm`.
fn unit_of_field(field: &str) -> Option<(f64, String)> {
    let f = field.trim();
    let bracketed = f.rfind(['[', '(']).and_then(|open| {
        let inner = &f[open + 1..];
        inner.find([']', ')']).map(|close| &inner[..close])
    });
    let last_word = f.rsplit([' ', '_', '-']).next();
    [bracketed, last_word, Some(f)].into_iter().flatten().map(str::trim).find_map(|w| {
        let factor = length_unit_factor(w)
            .or_else(|| (w.chars().count() > 2).then(|| length_unit_factor(&w.to_lowercase())).flatten());
        factor.map(|f| (f, w.to_string()))
    })
}

/// A profile: one column of heights, or `x, height` columns.
fn profile(
    values: Vec<f64>,
    nrows: usize,
    ncols: usize,
    header: &Header,
    columns: &Columns,
) -> Result<Scan, ReadProblem> {
    let heights: Vec<f64> = values.chunks_exact(ncols).map(|r| r[ncols - 1]).collect();
    let mut notes = Vec::new();
    let (mut value_scale, quantity, mut unit) = header.value_scale();
    if let Some(u) = columns.units.get(ncols - 1).copied().flatten()
        && header.conversion.is_none()
    {
        value_scale = Some(u);
        unit = columns.unit_names[ncols - 1].clone();
    }
    let pixel = if ncols == 2 {
        let step = fitted_step(&values, ncols);
        let x_unit = columns.units[0].or(header.lateral_unit);
        notes.push(format!(
            "profile of {nrows} points, x step {step:.6e}{}",
            if x_unit.is_none() { " (no unit)" } else { "" }
        ));
        // The header's resolution is exact where the printed x are rounded.
        let stated = header.pixel().filter(|p| x_unit.is_some_and(|u| (p / (step * u) - 1.0).abs() < 0.01));
        stated.or(x_unit.map(|u| step * u))
    } else {
        notes.push(format!("profile of {nrows} heights"));
        header.pixel().or_else(|| header.size(header.size_x).map(|l| l / nrows as f64))
    };
    let name = header.channel.clone().unwrap_or_else(|| "Default".into());
    let channel = Channel {
        value_scale,
        pixel_size: pixel.map(|d| (d, d)),
        quantity,
        unit,
        ..Channel::heights(name, Array2::from_shape_vec((1, nrows), heights).expect("one row"))
    };
    let mut scan = Scan::single(Format::TextProfile, channel);
    scan.notes = notes;
    Ok(scan)
}

fn matrix_map(values: Array2<f64>, header: &Header) -> Result<Scan, ReadProblem> {
    let (ny, nx) = values.dim();
    for (axis, stated, found) in [("columns", header.pixels_x, nx), ("rows", header.pixels_y, ny)] {
        if let Some(s) = stated.filter(|&s| s != found) {
            return Err(ReadProblem::NoData(format!("the header says {s} {axis}, the data have {found}")));
        }
    }
    let mut notes = Vec::new();
    let mut warnings = Vec::new();
    let pixel_size = match (header.size(header.size_x), header.size(header.size_y), header.pixel()) {
        (Some(lx), Some(ly), _) => Some((lx / nx as f64, ly / ny as f64)),
        (_, _, Some(p)) => Some((p, p)),
        (Some(lx), None, None) => {
            warnings.push("the header gives the width only; pixels taken as square".into());
            Some((lx / nx as f64, lx / nx as f64))
        }
        _ => None,
    };
    if header.size_x.is_some() && pixel_size.is_none() {
        notes.push("header sizes have no unit; pixel size not taken".into());
    }
    let (value_scale, quantity, unit) = header.value_scale();
    let name = header.channel.clone().unwrap_or_else(|| "Default".into());
    let channel = Channel { value_scale, pixel_size, quantity, unit, ..Channel::heights(name, values) };
    let mut scan = Scan::single(Format::AsciiMatrix, channel);
    scan.notes = notes;
    scan.warnings = warnings;
    Ok(scan)
}

/// True when the first of two columns rises at a constant step, to the
/// precision it is printed with (`decimals` after the point, when printed
/// without an exponent): a profile `x, height`.
fn rises(values: &[f64], ncols: usize, decimals: Option<usize>) -> bool {
    let x: Vec<f64> = values.chunks_exact(ncols).map(|r| r[0]).collect();
    let step = fitted_step(values, ncols);
    let start = x.iter().sum::<f64>() / x.len() as f64 - step * (x.len() - 1) as f64 / 2.0;
    // Each printed x is within half a unit of its last digit, and so are the
    // two ends the step is taken from.
    let printed = decimals.map_or(0.0, |d| 10f64.powi(-(d.min(300) as i32)));
    let tolerance = (0.01 * step).max(1.0001 * printed);
    step > 0.0
        && x.windows(2).all(|w| w[1] >= w[0])
        && x.iter().enumerate().all(|(i, &v)| (v - (start + i as f64 * step)).abs() <= tolerance)
}

/// The least-squares step of the first column against the row index: the
/// spacing of a profile whose x are printed rounded.
fn fitted_step(values: &[f64], ncols: usize) -> f64 {
    let x: Vec<f64> = values.chunks_exact(ncols).map(|r| r[0]).collect();
    let n = x.len() as f64;
    let (mean_i, mean_x) = ((n - 1.0) / 2.0, x.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, &v) in x.iter().enumerate() {
        let di = i as f64 - mean_i;
        sxy += di * (v - mean_x);
        sxx += di * di;
    }
    if sxx > 0.0 { sxy / sxx } else { 0.0 }
}

fn shorten(token: &str) -> String {
    if token.chars().count() > 20 {
        format!("{}...", token.chars().take(20).collect::<String>())
    } else {
        token.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matrix(text: &str) -> Result<crate::io::HeightMap, ReadProblem> {
        parse_text(text)?.into_map(None, crate::io::SampleSource::Bytes(text.as_bytes()))
    }

    fn warnings(text: &str) -> Vec<String> {
        parse_text(text).unwrap().warnings
    }

    #[test]
    fn reads_matrix_with_comments_and_blank_lines() {
        let m = matrix("# heights in m\n1 2 3\n\n 4\t5 6e-1\n# end\n").unwrap();
        assert_eq!(m.values.dim(), (2, 3));
        assert_eq!(m.values[[1, 2]], 0.6);
        assert_eq!((m.pixel_size, m.height_scale), (None, None));
    }

    #[test]
    fn gwyddion_header_gives_size_and_unit() {
        let t = "# Channel: ZSensor\n# Width: 10.00 µm\n# Height: 5.00 µm\n# Value units: nm\n1 2 3 4\n5 6 7 8\n";
        let m = matrix(t).unwrap();
        assert_eq!(m.values.dim(), (2, 4));
        let (dx, dy) = m.pixel_size.unwrap();
        assert!((dx - 2.5e-6).abs() < 1e-18 && (dy - 2.5e-6).abs() < 1e-18);
        assert_eq!(m.height_scale, Some(1e-9));
    }

    #[test]
    fn sizes_without_unit_take_the_lateral_unit() {
        let m = matrix("# x-length = 8\n# y-length = 4\n# x-unit = um\n1 2\n3 4\n").unwrap();
        assert_eq!(m.pixel_size, Some((4e-6, 2e-6)));
        let m = matrix("# x-length = 8\n1 2\n3 4\n").unwrap();
        assert_eq!(m.pixel_size, None);
    }

    #[test]
    fn header_pixel_count_must_match_the_data() {
        let e = matrix("# x-pixels: 3\n1 2\n3 4\n").unwrap_err().to_string();
        assert!(e.contains("header says 3 columns, the data have 2"), "{e}");
        let e = matrix("h=3 w=2\n1 2\n3 4\n").unwrap_err().to_string();
        assert!(e.contains("header says 3 rows, the data have 2"), "{e}");
    }

    #[test]
    fn unreadable_header_values_are_ignored_with_a_warning() {
        let m = matrix("# Width: 512 px\n# rows: y\n1 2\n3 4\n").unwrap();
        assert_eq!(m.pixel_size, None);
        let w = warnings("# Width: 512 px\n# rows: y\n1 2\n3 4\n");
        assert_eq!(w.len(), 2, "{w:?}");
        let m = matrix("# Width: 4 um\n1 2\n3 4\n").unwrap();
        assert_eq!(m.pixel_size, Some((2e-6, 2e-6)));
        assert!(warnings("# Width: 4 um\n1 2\n3 4\n")[0].contains("square"));
    }

    #[test]
    fn a_size_of_zero_or_less_in_the_header_says_so() {
        let e = matrix("# Width: 0\n# Height: 5 um\n1 2\n3 4\n").unwrap_err().to_string();
        assert_eq!(e, "line 1: header Width: '0': the width is zero, where a scan has a positive size");
        let e = matrix("# Width: 4 um\n# Height: -2 um\n1 2\n3 4\n").unwrap_err().to_string();
        assert!(e.starts_with("line 2: ") && e.contains("the height is negative"), "{e}");
        let e = matrix("# Pixel size: 0 nm\n1 2\n3 4\n").unwrap_err().to_string();
        assert!(e.contains("is zero"), "{e}");
    }

    #[test]
    fn header_only_is_no_data() {
        let e = matrix("# Width: 10 um\n# Height: 10 um\n\n").unwrap_err();
        assert!(matches!(e, ReadProblem::NoData(_)), "{e}");
    }

    #[test]
    fn separators_comma_semicolon_tab() {
        assert_eq!(matrix("1,2,3\n4,5,6\n").unwrap().values[[1, 1]], 5.0);
        assert_eq!(matrix("1;2;3\n4;5;6\n").unwrap().values[[1, 2]], 6.0);
        assert_eq!(matrix("1\t2\n3\t4\n").unwrap().values[[1, 0]], 3.0);
    }

    #[test]
    fn trailing_separators_are_tolerated_and_empty_values_refused() {
        assert_eq!(matrix("1;2;\n3;4;\n").unwrap().values.dim(), (2, 2));
        assert_eq!(matrix("1,2,\n3,4,\n").unwrap().values.dim(), (2, 2));
        let e = matrix("1,,2\n3,4,5\n").unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("column 2: empty value"), "{e}");
    }

    #[test]
    fn decimal_commas_are_read_with_semicolons_and_tabs() {
        let m = matrix("1,5;2,25\n3;4,75\n").unwrap();
        assert_eq!(m.values.iter().copied().collect::<Vec<_>>(), vec![1.5, 2.25, 3.0, 4.75]);
        let m = matrix("0,5\t1,5\n2,5\t3,5\n").unwrap();
        assert_eq!(m.values[[1, 1]], 3.5);
    }

    #[test]
    fn decimal_commas_with_comma_separator_are_reported_as_ragged() {
        let e = matrix("1,5,2\n3,4,75,1\n").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("decimal commas"), "{e}");
    }

    #[test]
    fn ragged_rows_name_the_line() {
        let e = matrix("1 2\n3 4\n5\n").unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("ragged"), "{e}");
    }

    #[test]
    fn text_token_names_line_and_column() {
        let e = matrix("# c\n1 2\n3 abc\n").unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("column 2") && e.contains("'abc'"), "{e}");
    }

    #[test]
    fn a_number_too_large_for_a_double_is_an_error_not_a_hole() {
        let e = matrix("1 2\n3 1e400\n").unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("'1e400'"), "{e}");
    }

    #[test]
    fn missing_point_markers_become_nan() {
        let m = matrix("1 NaN nan\nbad inf -inf\n").unwrap();
        assert_eq!(m.values[[0, 0]], 1.0);
        assert_eq!(m.values.iter().filter(|v| v.is_nan()).count(), 5);
    }

    fn scan(text: &str) -> Scan {
        parse_text(text).unwrap()
    }

    #[test]
    fn two_columns_rising_at_a_constant_step_are_a_profile() {
        let m = matrix("0.0 1e-3\n0.1 2e-3\n0.2 1e-3\n0.3 4e-3\n").unwrap();
        assert!(m.is_profile());
        assert_eq!(m.format, Format::TextProfile);
        assert_eq!(m.values.dim(), (1, 4));
        assert_eq!(m.values[[0, 3]], 4e-3);
        // No unit for x: the step is not a pixel size.
        assert_eq!(m.pixel_size, None);
        assert!(m.notes.iter().any(|n| n.contains("x step 1.000000e-1") && n.contains("no unit")), "{:?}", m.notes);
    }

    #[test]
    fn a_profile_printed_coarsely_is_still_a_profile() {
        // Dektak prints a 0.156 um step to one decimal: 0.0 0.2 0.3 0.5 0.6 ...
        let text: String = (0..200).map(|i| format!("{:.1},{:.5},,\n", i as f64 * 0.156, (i as f64).sin())).collect();
        let m = matrix(&format!("Lateral um,Raw Micrometer,\n{text}")).unwrap();
        assert!(m.is_profile());
        let (dx, _) = m.pixel_size.unwrap();
        assert!((dx / 0.156e-6 - 1.0).abs() < 1e-3, "{dx}");
        assert_eq!(m.height_scale, Some(1e-6));
    }

    #[test]
    fn a_dektak_csv_export_reads_its_profile_and_units() {
        let mut t = String::from(
            "Scan Parameters\nScan Type,Standard Scan\nID,0\nLength,2.0 um\nResolution,0.5 um/sample\n\n\
             Analytical Results\nFunction,R.Cur Pos,Result\nRa,1.0 um,0.00525 um\n\nScan Data\nLateral um,Raw Micrometer,\n",
        );
        for (i, h) in [0.1, 0.2, -0.1, 0.0].iter().enumerate() {
            t.push_str(&format!("{:.1},{h},,\n", i as f64 * 0.5));
        }
        let m = matrix(&t).unwrap();
        assert_eq!(m.values.dim(), (1, 4));
        assert_eq!(m.pixel_size, Some((0.5e-6, 0.5e-6)));
        assert_eq!(m.height_scale, Some(1e-6));
    }

    #[test]
    fn one_column_is_a_profile_with_the_header_spacing() {
        let m = matrix("pixel size = 2 um\nvalue units: nm\n1\n2\n3\n").unwrap();
        assert!(m.is_profile());
        assert_eq!(m.pixel_size, Some((2e-6, 2e-6)));
        assert_eq!(m.height_scale, Some(1e-9));
    }

    #[test]
    fn column_names_and_a_unit_row_give_the_units() {
        let m = matrix("X_(microns),y1\n0.0386,2.1\n0.0772,2.0\n0.1158,2.2\n").unwrap();
        assert!((m.pixel_size.unwrap().0 / 0.0386e-6 - 1.0).abs() < 1e-9);
        assert_eq!(m.height_scale, None);
        // A semicolon CSV with decimal commas and a unit row.
        let m = matrix("Position;Height\nmm;µm\n0,0;1,5\n0,5;2,5\n1,0;1,0\n").unwrap();
        assert_eq!(m.pixel_size, Some((0.5e-3, 0.5e-3)));
        assert_eq!(m.height_scale, Some(1e-6));
        assert_eq!(m.values[[0, 0]], 1.5);
        // x [mm], y [mm], z [nm] for an XYZ list.
        let xyz: String = (0..9).map(|k| format!("{} {} {}\n", k % 3, k / 3, k)).collect();
        let m = matrix(&format!("x [mm] y [mm] z [nm]\n{xyz}")).unwrap();
        assert_eq!(m.pixel_size, Some((1e-3, 1e-3)));
        assert_eq!(m.height_scale, Some(1e-9));
    }

    #[test]
    fn a_header_without_hashes_gives_size_unit_and_conversion() {
        // The layout of SurfaceTopography's matrix-2: phase in rad, converted to m.
        let t = "h=2 w=3\npixel size=0.5 um\ndata unit=rad\nheight conversion factor (-> m)=2e-8\n1 2 3\n4 5 6\n";
        let m = matrix(t).unwrap();
        assert_eq!(m.values.dim(), (2, 3));
        assert_eq!(m.pixel_size, Some((0.5e-6, 0.5e-6)));
        assert_eq!(m.height_scale, Some(2e-8));
        assert_eq!(m.quantity, Quantity::Length);
        // Without the conversion the values are phases, not heights.
        let m = matrix("h=2 w=3\npixel size=0.5 um\ndata unit=rad\n1 2 3\n4 5 6\n").unwrap();
        assert_eq!((m.quantity, m.unit.as_deref(), m.height_scale), (Quantity::Other, Some("rad"), None));
    }

    #[test]
    fn a_gwyddion_export_three_points_wide_is_a_matrix_not_xyz() {
        let t = "# Channel: My Channel Name\n# Width: 12.34 µm\n# Height: 5678.9 nm\n# Value units: m\n\
                 1 1.5 3\n-2 -3 -6\n0 0 0\n9 9 9";
        let s = scan(t);
        assert_eq!(s.format, Format::AsciiMatrix);
        assert_eq!(s.channels[0].name, "My Channel Name");
        let m = matrix(t).unwrap();
        assert_eq!(m.values.dim(), (4, 3));
        let (dx, dy) = m.pixel_size.unwrap();
        assert!((dx / (12.34e-6 / 3.0) - 1.0).abs() < 1e-12 && (dy / (5678.9e-9 / 4.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn empty_fields_at_the_end_of_a_row_are_ignored() {
        assert_eq!(matrix("1,2,,\n3,4,,\n").unwrap().values.dim(), (2, 2));
    }

    #[test]
    fn a_two_column_matrix_that_is_not_a_scan_is_a_matrix() {
        let m = matrix("5 1\n3 2\n4 1\n").unwrap();
        assert_eq!(m.values.dim(), (3, 2));
    }
}
