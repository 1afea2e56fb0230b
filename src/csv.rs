//! CSV columns derived from a row's serde form, so that a field added to a
//! row (or to the [`crate::summary::CaseSummary`] it holds) becomes a column
//! of the same name, with no header kept by hand: the batch's `results.csv`
//! and curves, and `asperity solve --csv`.
//!
//! The rules, from the JSON the row serialises to:
//! - a field is a column of its name, in the order of the struct;
//! - a nested object's fields are columns named `<field>_<inner>`;
//! - an `[x, y]` pair is two columns: the name, then the name with `_y`
//!   before its unit suffix (`pixel_size_m`, `pixel_size_y_m`); a longer
//!   list is `<field>_0`, `<field>_1`, ...;
//! - numbers are written with the shortest digits that read back to the
//!   same float (as JSON writes them), `null` (`None`, or a float that is
//!   not finite) as an empty field, `true`/`false` as words, and text is
//!   quoted when it holds a comma, a quote or a line break.

use serde::Serialize;
use serde_json::Value;

/// The `(column, field)` pairs of `row`, in order.
pub fn columns(row: &impl Serialize) -> Vec<(String, String)> {
    let value = serde_json::to_value(row).expect("rows serialise to JSON");
    let mut out = Vec::new();
    match &value {
        Value::Object(fields) => {
            for (name, v) in fields {
                flatten(name, v, &mut out);
            }
        }
        other => flatten("value", other, &mut out),
    }
    out
}

/// The header line (without its line break) of rows shaped like `row`.
pub fn header(row: &impl Serialize) -> String {
    columns(row).into_iter().map(|(name, _)| name).collect::<Vec<_>>().join(",")
}

/// The fields of `row` as one CSV line (without its line break).
pub fn line(row: &impl Serialize) -> String {
    columns(row).into_iter().map(|(_, field)| field).collect::<Vec<_>>().join(",")
}

fn flatten(name: &str, value: &Value, out: &mut Vec<(String, String)>) {
    match value {
        Value::Object(fields) => {
            for (inner, v) in fields {
                flatten(&format!("{name}_{inner}"), v, out);
            }
        }
        Value::Array(items) if items.len() == 2 => {
            flatten(name, &items[0], out);
            flatten(&second_of_pair(name), &items[1], out);
        }
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                flatten(&format!("{name}_{i}"), v, out);
            }
        }
        scalar => out.push((name.to_string(), field(scalar))),
    }
}

/// `pixel_size_m` -> `pixel_size_y_m`; a name without a unit suffix gets
/// `_y` at its end.
fn second_of_pair(name: &str) -> String {
    match name.rsplit_once('_') {
        Some((stem, unit)) => format!("{stem}_y_{unit}"),
        None => format!("{name}_y"),
    }
}

fn field(value: &Value) -> String {
    match value {
        Value::Null => String::new(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.to_string(),
        Value::String(s) => text(s),
        Value::Array(_) | Value::Object(_) => unreachable!("flattened before"),
    }
}

/// A CSV text field, quoted when it holds a comma, a quote or a line break.
pub fn text(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Inner {
        a: f64,
        b: Option<u32>,
    }

    #[derive(Serialize)]
    struct Row {
        name: String,
        pixel_size_m: [f64; 2],
        inner: Inner,
        #[serde(flatten)]
        flat: Inner,
        ok: bool,
    }

    #[test]
    fn columns_follow_the_fields_with_pairs_nesting_and_flattening() {
        let row = Row {
            name: "a,\"b\"".into(),
            pixel_size_m: [1e-6, 2.5e-7],
            inner: Inner { a: f64::NAN, b: Some(3) },
            flat: Inner { a: 0.1 + 0.2, b: None },
            ok: true,
        };
        assert_eq!(header(&row), "name,pixel_size_m,pixel_size_y_m,inner_a,inner_b,a,b,ok");
        assert_eq!(line(&row), "\"a,\"\"b\"\"\",1e-6,2.5e-7,,3,0.30000000000000004,,true");
        let back: f64 = "0.30000000000000004".parse().unwrap();
        assert_eq!(back, 0.1 + 0.2);
    }
}
