//! Text height maps: a matrix of heights (rows = y), or an XYZ point list.
//!
//! * Comment lines start with `#`; `key: value` or `key = value` comments
//!   form the header. Gwyddion's ASCII export writes `# Width: 10.000 µm`,
//!   `# Height: 10.000 µm` (the size along y, not a height), `# Value units: m`.
//!   Also read: `x-length`, `y-length`, `XReal`, `YReal`, `x-unit`/`XYUnits`
//!   (for sizes written without a unit), `z-unit`, `ZUnits`, `x-pixels`,
//!   `y-pixels` (checked against the data).
//! * The separator is found on the first data line: `;`, else tab, else `,`,
//!   else spaces. With `;` or tab separators a comma inside a number is a
//!   decimal comma; with `,` separators a decimal comma cannot be told from a
//!   separator, and a ragged row is reported.
//! * `NaN`, `nan`, `bad`, `inf`, `-inf`, `infinity` mark undefined points.
//! * Three columns (and at least four rows) are an XYZ list, gridded whatever
//!   the order of the points (x or y fastest); if the (x, y) are not a
//!   complete regular grid the file is refused (a height matrix exactly
//!   three points wide is not read).
//! * Two columns whose first one rises steadily are a line scan, which is
//!   not supported.

use ndarray::Array2;

use super::{Channel, Format, ReadProblem, Scan};
use crate::units::{Dimension, length_unit_factor, parse_quantity};

/// Header facts read from comment lines.
#[derive(Debug, Default)]
struct Header {
    size_x: Option<Quantity>,
    size_y: Option<Quantity>,
    lateral_unit: Option<f64>,
    height_unit: Option<f64>,
    pixels_x: Option<usize>,
    pixels_y: Option<usize>,
    channel: Option<String>,
}

/// A length in a header: metres when it had a unit, else the bare number.
#[derive(Clone, Copy, Debug)]
enum Quantity {
    Metres(f64),
    Bare(f64),
}

fn normalise(key: &str) -> String {
    key.chars().filter(|c| c.is_alphanumeric()).flat_map(char::to_lowercase).collect()
}

impl Header {
    /// Reads one `key: value` comment. A known key whose value does not
    /// parse is ignored with a warning (comments are free text).
    fn read(&mut self, line: usize, comment: &str, warnings: &mut Vec<String>) {
        if let Err(e) = self.try_read(line, comment) {
            warnings.push(format!("{e}; ignored"));
        }
    }

    fn try_read(&mut self, line: usize, comment: &str) -> Result<(), ReadProblem> {
        let Some((key, value)) = comment.split_once(':').or_else(|| comment.split_once('=')) else {
            return Ok(());
        };
        let value = value.trim();
        let bad = |what: &str| ReadProblem::Line { line, message: format!("header {what}: '{value}'") };
        let length = |v: &str| -> Result<Quantity, ReadProblem> {
            let has_unit = v.chars().last().is_some_and(|c| !(c.is_ascii_digit() || c == '.'));
            match parse_quantity(v, Dimension::Length) {
                Ok(m) if m > 0.0 && has_unit => Ok(Quantity::Metres(m)),
                Ok(m) if m > 0.0 => Ok(Quantity::Bare(m)),
                _ => Err(bad("is not a positive length")),
            }
        };
        let unit = |v: &str| length_unit_factor(v).ok_or_else(|| bad("is not a length unit"));
        let count = |v: &str| v.parse::<usize>().map_err(|_| bad("is not a count"));
        match normalise(key).as_str() {
            "width" | "xlength" | "xreal" | "xsize" | "scansizex" => self.size_x = Some(length(value)?),
            "height" | "ylength" | "yreal" | "ysize" | "scansizey" => self.size_y = Some(length(value)?),
            "xyunits" | "xunit" | "xunits" | "lateralunit" => self.lateral_unit = Some(unit(value)?),
            "valueunits" | "valueunit" | "zunit" | "zunits" | "heightunit" => self.height_unit = Some(unit(value)?),
            "xpixels" | "xres" | "columns" => self.pixels_x = Some(count(value)?),
            "ypixels" | "yres" | "rows" => self.pixels_y = Some(count(value)?),
            "channel" => self.channel = Some(value.to_string()),
            _ => {}
        }
        Ok(())
    }

    fn size(&self, q: Option<Quantity>) -> Option<f64> {
        match q? {
            Quantity::Metres(m) => Some(m),
            Quantity::Bare(v) => self.lateral_unit.map(|u| v * u),
        }
    }
}

/// Parses one token; `None` for a marker of an undefined point.
fn token_value(token: &str, decimal_comma: bool) -> Result<f64, ()> {
    let lower = token.to_ascii_lowercase();
    if matches!(lower.as_str(), "nan" | "bad" | "inf" | "-inf" | "+inf" | "infinity" | "-infinity" | "+infinity") {
        return Ok(f64::NAN);
    }
    let parsed = if decimal_comma { token.replace(',', ".").parse::<f64>() } else { token.parse::<f64>() };
    match parsed {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Ok(f64::NAN),
        Err(_) => Err(()),
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Separator {
    Whitespace,
    Char(char),
}

/// Parses text as a matrix, an XYZ list, or refuses a line scan.
pub(super) fn parse_text(text: &str) -> Result<Scan, ReadProblem> {
    let mut header = Header::default();
    let mut warnings = Vec::new();
    let mut values: Vec<f64> = Vec::with_capacity(text.len() / 8);
    let (mut ncols, mut nrows, mut first_line) = (0usize, 0usize, 0usize);
    let mut separator = Separator::Whitespace;
    let mut decimal_comma = false;
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        let trimmed = line.trim();
        if trimmed.is_empty() {
            continue;
        }
        if let Some(comment) = trimmed.strip_prefix('#') {
            if nrows == 0 {
                header.read(number, comment.trim(), &mut warnings);
            }
            continue;
        }
        if nrows == 0 {
            (separator, decimal_comma) = if trimmed.contains(';') {
                (Separator::Char(';'), trimmed.contains(','))
            } else if trimmed.contains('\t') {
                (Separator::Char('\t'), trimmed.contains(','))
            } else if trimmed.contains(',') {
                (Separator::Char(','), false)
            } else {
                (Separator::Whitespace, false)
            };
        }
        let before = values.len();
        let mut push = |col: usize, token: &str| -> Result<(), ReadProblem> {
            let v = token_value(token, decimal_comma).map_err(|_| ReadProblem::Line {
                line: number,
                message: format!("column {}: '{}' is not a number", col + 1, shorten(token)),
            })?;
            values.push(v);
            Ok(())
        };
        match separator {
            Separator::Whitespace => {
                for (col, token) in trimmed.split_ascii_whitespace().enumerate() {
                    push(col, token)?;
                }
            }
            Separator::Char(c) => {
                // A separator at the end of the line (common in CSV exports) ends it.
                let line = trimmed.strip_suffix(c).unwrap_or(trimmed);
                for (col, token) in line.split(c).map(str::trim).enumerate() {
                    if token.is_empty() && c != '\t' {
                        return Err(ReadProblem::Line {
                            line: number,
                            message: format!("column {}: empty value", col + 1),
                        });
                    }
                    if !token.is_empty() {
                        push(col, token)?;
                    }
                }
            }
        }
        let count = values.len() - before;
        if nrows == 0 {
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
        nrows += 1;
    }
    if nrows == 0 {
        return Err(ReadProblem::NoData("no data lines (only comments or blank lines)".into()));
    }
    if ncols == 2 && nrows >= 3 && rises_steadily(&values, ncols) {
        return Err(ReadProblem::Unsupported(format!(
            "two-column line scan (x, height) with {nrows} points: 1-D profiles are not supported"
        )));
    }
    let mut map = if ncols == 3 && nrows >= 4 {
        super::xyz::grid(&values, nrows, header.lateral_unit, header.height_unit)?
    } else {
        let matrix = Array2::from_shape_vec((nrows, ncols), values).expect("rows have equal length");
        matrix_map(matrix, &header)?
    };
    map.warnings.extend(warnings);
    Ok(map)
}

fn matrix_map(values: Array2<f64>, header: &Header) -> Result<Scan, ReadProblem> {
    let (ny, nx) = values.dim();
    for (axis, stated, found) in [("x-pixels", header.pixels_x, nx), ("y-pixels", header.pixels_y, ny)] {
        if let Some(s) = stated.filter(|&s| s != found) {
            return Err(ReadProblem::NoData(format!("header says {axis} = {s}, the data have {found}")));
        }
    }
    let mut notes = Vec::new();
    if let Some(c) = &header.channel {
        notes.push(format!("channel '{c}'"));
    }
    let mut warnings = Vec::new();
    let pixel_size = match (header.size(header.size_x), header.size(header.size_y)) {
        (Some(lx), Some(ly)) => Some((lx / nx as f64, ly / ny as f64)),
        (Some(lx), None) => {
            warnings.push("the header gives the width only; pixels taken as square".into());
            Some((lx / nx as f64, lx / nx as f64))
        }
        _ => None,
    };
    if header.size_x.is_some() && pixel_size.is_none() {
        notes.push("header sizes have no unit; pixel size not taken".into());
    }
    let name = header.channel.clone().unwrap_or_else(|| "Default".into());
    let channel = Channel { value_scale: header.height_unit, pixel_size, ..Channel::heights(name, values) };
    let mut scan = Scan::single(Format::AsciiMatrix, channel);
    scan.notes = notes;
    scan.warnings = warnings;
    Ok(scan)
}

/// True when the first of two columns increases at a nearly constant step.
fn rises_steadily(values: &[f64], ncols: usize) -> bool {
    let x: Vec<f64> = values.chunks_exact(ncols).map(|r| r[0]).collect();
    let step = (x[x.len() - 1] - x[0]) / (x.len() - 1) as f64;
    step > 0.0 && x.windows(2).all(|w| ((w[1] - w[0]) - step).abs() <= 0.01 * step)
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
        assert!(e.contains("x-pixels = 3") && e.contains("2"), "{e}");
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
    fn missing_point_markers_become_nan() {
        let m = matrix("1 NaN nan\nbad inf -inf\n").unwrap();
        assert_eq!(m.values[[0, 0]], 1.0);
        assert_eq!(m.values.iter().filter(|v| v.is_nan()).count(), 5);
    }

    #[test]
    fn two_column_line_scan_is_unsupported() {
        let e = matrix("0.0 1e-3\n0.1 2e-3\n0.2 1e-3\n0.3 4e-3\n").unwrap_err();
        assert!(matches!(&e, ReadProblem::Unsupported(s) if s.contains("line scan")), "{e}");
    }

    #[test]
    fn a_two_column_matrix_that_is_not_a_scan_is_a_matrix() {
        let m = matrix("5 1\n3 2\n4 1\n").unwrap();
        assert_eq!(m.values.dim(), (3, 2));
    }
}
