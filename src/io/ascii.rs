//! Whitespace-separated ASCII matrix: one row of heights per line (rows = y),
//! lines starting with `#` are comments, blank lines are skipped.

use ndarray::Array2;

use super::ReadProblem;

/// Parses an ASCII matrix. Every data line must hold the same number of
/// numbers; NaN and infinite values are refused with their line and column.
pub fn parse_ascii_matrix(text: &str) -> Result<Array2<f64>, ReadProblem> {
    let mut values = Vec::new();
    let mut ncols = 0usize;
    let mut nrows = 0usize;
    let mut first_line = 0usize;
    for (index, line) in text.lines().enumerate() {
        let number = index + 1;
        let trimmed = line.trim_start();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        let before = values.len();
        for (col, token) in trimmed.split_ascii_whitespace().enumerate() {
            let v: f64 = token.parse().map_err(|_| ReadProblem::Line {
                line: number,
                message: format!("column {}: '{}' is not a number", col + 1, shorten(token)),
            })?;
            if !v.is_finite() {
                return Err(ReadProblem::Line {
                    line: number,
                    message: format!(
                        "column {}: height '{token}' is not finite (holes are not supported yet)",
                        col + 1
                    ),
                });
            }
            values.push(v);
        }
        let count = values.len() - before;
        if nrows == 0 {
            ncols = count;
            first_line = number;
        } else if count != ncols {
            return Err(ReadProblem::Line {
                line: number,
                message: format!("{count} values, but line {first_line} has {ncols} (ragged rows)"),
            });
        }
        nrows += 1;
    }
    if nrows == 0 {
        return Err(ReadProblem::NoData(
            "no data lines (only comments or blank lines)".into(),
        ));
    }
    Ok(Array2::from_shape_vec((nrows, ncols), values).expect("rows have equal length"))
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

    #[test]
    fn reads_matrix_with_comments_and_blank_lines() {
        let m = parse_ascii_matrix("# heights in m\n1 2 3\n\n 4\t5 6e-1\n# end\n").unwrap();
        assert_eq!(m.dim(), (2, 3));
        assert_eq!(m[[1, 2]], 0.6);
        assert_eq!(m[[0, 0]], 1.0);
    }

    #[test]
    fn ragged_rows_name_the_line() {
        let e = parse_ascii_matrix("1 2\n3 4\n5\n").unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("ragged"), "{e}");
    }

    #[test]
    fn text_token_names_line_and_column() {
        let e = parse_ascii_matrix("# c\n1 2\n3 abc\n").unwrap_err().to_string();
        assert!(
            e.contains("line 3") && e.contains("column 2") && e.contains("'abc'"),
            "{e}"
        );
    }

    #[test]
    fn nan_and_infinity_are_refused() {
        for bad in ["NaN", "inf", "-infinity"] {
            let e = parse_ascii_matrix(&format!("1 2\n3 {bad}\n")).unwrap_err().to_string();
            assert!(e.contains("line 2") && e.contains("not finite"), "{e}");
        }
    }

    #[test]
    fn comments_only_is_no_data() {
        assert!(matches!(
            parse_ascii_matrix("# a\n\n# b\n"),
            Err(ReadProblem::NoData(_))
        ));
    }
}
