//! Quantities with units at the edges: `0.39um`, `100GPa`, `10 MPa`, `1e-6`.
//!
//! Everything inside asperity is SI (m, Pa); these parsers turn what a user
//! types into SI numbers. A bare number is taken as SI by [`parse_quantity`];
//! [`parse_plausible`], which the command line and the manifests use, takes a
//! bare number as SI only where it is plausible for what it stands for
//! ([`Meaning`]), so that `--modulus 100` is an error, not 100 Pa. The library
//! and Python take numbers as given (many users work in dimensionless units
//! there).

use std::fmt;

/// The kind of quantity a parser accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dimension {
    /// Metres: `m`, `mm`, `um`/`µm`, `nm`, `pm`, `A`/`Å` (angstrom).
    Length,
    /// Pascals: `Pa`, `kPa`, `MPa`, `GPa`, `TPa`.
    Pressure,
}

impl fmt::Display for Dimension {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Dimension::Length => "length",
            Dimension::Pressure => "pressure",
        })
    }
}

/// A quantity that could not be parsed.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum UnitError {
    /// No number at the start.
    #[error("'{0}' does not start with a number")]
    NotANumber(String),
    /// A number too large (or an exponent too long) for a double.
    #[error("'{0}' is out of range")]
    OutOfRange(String),
    /// A unit that this dimension does not know.
    #[error("'{text}': unknown {dimension} unit '{unit}' (use {known})")]
    UnknownUnit {
        /// The whole input.
        text: String,
        /// The unit part.
        unit: String,
        /// The expected dimension.
        dimension: Dimension,
        /// The units accepted.
        known: &'static str,
    },
    /// A bare number that, read as SI, is implausible for what it stands for.
    #[error(
        "{value} {si} is not a plausible {meaning}; write {text}{suggested}, or {text}{si} if you mean it",
        value = text.trim(),
        si = dimension.si_unit(),
        text = text.trim()
    )]
    Implausible {
        /// The whole input.
        text: String,
        /// What the number stands for: `contact modulus`, `pixel size`.
        meaning: &'static str,
        /// Its dimension.
        dimension: Dimension,
        /// The unit the number most likely has.
        suggested: &'static str,
    },
}

impl Dimension {
    /// The SI unit's symbol: `m` or `Pa`.
    pub fn si_unit(self) -> &'static str {
        match self {
            Dimension::Length => "m",
            Dimension::Pressure => "Pa",
        }
    }
}

/// What a number given by a user stands for, and the range in which a bare
/// number (no unit) is plausible as SI: moduli and pressures from 1 kPa to
/// 10 TPa, pixel sizes and height scales from 1 pm to 10 mm, scan sizes and
/// other lengths from 1 pm to 1 m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Meaning {
    /// How messages name it.
    pub name: &'static str,
    /// Its dimension.
    pub dimension: Dimension,
    /// Smallest plausible SI value of a bare number.
    pub smallest: f64,
    /// Largest plausible SI value of a bare number.
    pub largest: f64,
    /// The unit suggested for an implausible bare number.
    pub suggested: &'static str,
}

impl Meaning {
    const fn pressure(name: &'static str, suggested: &'static str) -> Meaning {
        Meaning { name, dimension: Dimension::Pressure, smallest: 1e3, largest: 1e13, suggested }
    }
    const fn length(name: &'static str, largest: f64, suggested: &'static str) -> Meaning {
        Meaning { name, dimension: Dimension::Length, smallest: 1e-12, largest, suggested }
    }
    /// The composite contact modulus E*.
    pub const CONTACT_MODULUS: Meaning = Meaning::pressure("contact modulus", "GPa");
    /// A body's Young's modulus.
    pub const YOUNGS_MODULUS: Meaning = Meaning::pressure("Young's modulus", "GPa");
    /// A mean nominal pressure (a load).
    pub const PRESSURE: Meaning = Meaning::pressure("mean pressure", "MPa");
    /// The yield pressure p_max.
    pub const YIELD_PRESSURE: Meaning = Meaning::pressure("yield pressure", "GPa");
    /// A yield strength.
    pub const YIELD_STRENGTH: Meaning = Meaning::pressure("yield strength", "MPa");
    /// The pixel size of a scan.
    pub const PIXEL_SIZE: Meaning = Meaning::length("pixel size", 1e-2, "um");
    /// Metres per stored height value.
    pub const HEIGHT_SCALE: Meaning = Meaning::length("height scale", 1e-2, "nm");
    /// A side of a scan.
    pub const SCAN_SIZE: Meaning = Meaning::length("scan size", 1.0, "um");
    /// The rigid approach of a displacement-controlled solve.
    pub const APPROACH: Meaning = Meaning::length("approach", 1e-2, "um");
    /// A depth below the surface (where stresses are sampled).
    pub const DEPTH: Meaning = Meaning::length("depth", 1e-2, "um");
    /// Any other length of a surface (a radius, a wavelength, a height).
    pub const LENGTH: Meaning = Meaning::length("length", 1.0, "um");
}

/// Parses `text` as [`parse_quantity`] does, but refuses a bare positive
/// number outside the plausible range of `meaning` (a number with a unit is
/// taken as written; zero and negative numbers are left to the caller's
/// checks of sign).
///
/// ```
/// use asperity::units::{parse_plausible, Meaning};
/// assert_eq!(parse_plausible("100GPa", Meaning::CONTACT_MODULUS).unwrap(), 100e9);
/// assert_eq!(parse_plausible("1e11", Meaning::CONTACT_MODULUS).unwrap(), 1e11);
/// assert_eq!(parse_plausible("100Pa", Meaning::CONTACT_MODULUS).unwrap(), 100.0);
/// let e = parse_plausible("100", Meaning::CONTACT_MODULUS).unwrap_err();
/// assert_eq!(e.to_string(), "100 Pa is not a plausible contact modulus; write 100GPa, or 100Pa if you mean it");
/// ```
pub fn parse_plausible(text: &str, meaning: Meaning) -> Result<f64, UnitError> {
    let value = parse_quantity(text, meaning.dimension)?;
    let bare = text.trim().len() == number_prefix_len(text.trim());
    if bare && value > 0.0 && !(meaning.smallest..=meaning.largest).contains(&value) {
        return Err(UnitError::Implausible {
            text: text.to_string(),
            meaning: meaning.name,
            dimension: meaning.dimension,
            suggested: meaning.suggested,
        });
    }
    Ok(value)
}

/// Units as decimal exponents of their SI factor, so that `0.39um` parses to
/// exactly the same `f64` as `0.39e-6`.
const LENGTH_UNITS: &[(&str, i32)] =
    &[("m", 0), ("mm", -3), ("um", -6), ("µm", -6), ("μm", -6), ("nm", -9), ("pm", -12), ("A", -10), ("Å", -10)];

const PRESSURE_UNITS: &[(&str, i32)] = &[("Pa", 0), ("kPa", 3), ("MPa", 6), ("GPa", 9), ("TPa", 12)];

/// Parses `text` as a quantity of `dimension` and returns it in SI units.
///
/// ```
/// use asperity::units::{parse_quantity, Dimension};
/// assert_eq!(parse_quantity("0.39um", Dimension::Length).unwrap(), 0.39e-6);
/// assert_eq!(parse_quantity("3 GPa", Dimension::Pressure).unwrap(), 3e9);
/// assert_eq!(parse_quantity("1e-6", Dimension::Length).unwrap(), 1e-6);
/// ```
pub fn parse_quantity(text: &str, dimension: Dimension) -> Result<f64, UnitError> {
    let trimmed = text.trim();
    let split = number_prefix_len(trimmed);
    let (number, unit) = trimmed.split_at(split);
    let value: f64 = number.parse().map_err(|_| UnitError::NotANumber(text.to_string()))?;
    let finite = |v: f64| {
        if v.is_finite() { Ok(v) } else { Err(UnitError::OutOfRange(text.to_string())) }
    };
    let unit = unit.trim();
    if unit.is_empty() {
        return finite(value);
    }
    let (table, known) = match dimension {
        Dimension::Length => (LENGTH_UNITS, "m, mm, um, nm, pm or A"),
        Dimension::Pressure => (PRESSURE_UNITS, "Pa, kPa, MPa, GPa or TPa"),
    };
    let &(_, exponent) = table.iter().find(|(name, _)| *name == unit).ok_or_else(|| UnitError::UnknownUnit {
        text: text.to_string(),
        unit: unit.to_string(),
        dimension,
        known,
    })?;
    // Shift the decimal exponent in the text and parse once: correctly rounded.
    let (mantissa, own_exponent) = match number.find(['e', 'E']) {
        Some(i) => {
            let e = number[i + 1..].parse::<i32>().map_err(|_| UnitError::OutOfRange(text.to_string()))?;
            (&number[..i], e)
        }
        None => (number, 0),
    };
    let total = own_exponent.checked_add(exponent).ok_or_else(|| UnitError::OutOfRange(text.to_string()))?;
    let shifted: f64 = format!("{mantissa}e{total}").parse().map_err(|_| UnitError::NotANumber(text.to_string()))?;
    finite(shifted)
}

/// The factor to metres of a length unit as files spell it: `m`, `mm`,
/// `um`, `µm`, `micron`, `nm`, `A`, `Å`, `angstrom`, `pm` (case-sensitive for
/// the SI prefixes, so `mm` is not `Mm`). `None` for anything else.
pub fn length_unit_factor(name: &str) -> Option<f64> {
    let exponent = match name.trim() {
        "m" | "meter" | "metre" | "meters" | "metres" => 0,
        "mm" | "millimeter" | "millimetre" => -3,
        "um" | "µm" | "μm" | "micron" | "microns" | "micrometer" | "micrometre" => -6,
        "nm" | "nanometer" | "nanometre" => -9,
        "A" | "\u{c5}" | "\u{212b}" | "angstrom" | "Angstrom" => -10,
        "pm" => -12,
        _ => return None,
    };
    Some(10f64.powi(exponent))
}

/// Length of the longest prefix of `s` that looks like a floating-point
/// number (sign, digits, point, exponent).
fn number_prefix_len(s: &str) -> usize {
    let b = s.as_bytes();
    let mut i = 0;
    if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    let digits_start = i;
    while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
        i += 1;
    }
    if i > digits_start && i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        if j < b.len() && b[j].is_ascii_digit() {
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
            i = j;
        }
    }
    i
}

/// Formats a pressure (Pa) with an SI prefix for tables: `3.00 GPa`.
pub fn format_pressure(pa: f64) -> String {
    format_si(pa, "Pa")
}

/// Formats a length (m) with an SI prefix for tables: `390 nm`.
pub fn format_length(m: f64) -> String {
    format_si(m, "m")
}

fn format_si(value: f64, unit: &str) -> String {
    const PREFIXES: &[(f64, &str)] = &[
        (1e12, "T"),
        (1e9, "G"),
        (1e6, "M"),
        (1e3, "k"),
        (1.0, ""),
        (1e-3, "m"),
        (1e-6, "u"),
        (1e-9, "n"),
        (1e-12, "p"),
    ];
    if value == 0.0 || !value.is_finite() {
        return format!("{value} {unit}");
    }
    let a = value.abs();
    // Past the prefixes (a thousand tera, a thousandth of femto) the
    // number is written with its exponent, not as hundreds of digits.
    if !(1e-18..1e15).contains(&a) {
        return format!("{value:.3e} {unit}");
    }
    let (factor, prefix) = PREFIXES.iter().find(|(f, _)| a >= *f * 0.9995).copied().unwrap_or((1e-15, "f"));
    format!("{:.3} {prefix}{unit}", value / factor)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_past_the_prefixes_are_written_with_their_exponent() {
        assert_eq!(format_pressure(1.7908954600460695e115), "1.791e115 Pa");
        assert_eq!(format_length(-3e-20), "-3.000e-20 m");
        assert_eq!(format_pressure(999e12), "999.000 TPa");
        assert_eq!(format_length(2e-15), "2.000 fm");
    }

    #[test]
    fn bare_numbers_are_si_only_where_plausible() {
        let ok = |s, m| parse_plausible(s, m).unwrap();
        assert_eq!(ok("1e11", Meaning::CONTACT_MODULUS), 1e11);
        assert_eq!(ok("1e3", Meaning::PRESSURE), 1e3);
        assert_eq!(ok("1e13", Meaning::YIELD_PRESSURE), 1e13);
        assert_eq!(ok("39e-9", Meaning::PIXEL_SIZE), 39e-9);
        assert_eq!(ok("1e-12", Meaning::HEIGHT_SCALE), 1e-12);
        // A unit is taken as written, however odd the value.
        assert_eq!(ok("10Pa", Meaning::PRESSURE), 10.0);
        assert_eq!(ok("39m", Meaning::PIXEL_SIZE), 39.0);
        // Sign and zero are the callers' to check.
        assert_eq!(ok("0", Meaning::PRESSURE), 0.0);
        assert_eq!(ok("-10", Meaning::PRESSURE), -10.0);
        let message = |s, m| parse_plausible(s, m).unwrap_err().to_string();
        assert_eq!(
            message("10", Meaning::PRESSURE),
            "10 Pa is not a plausible mean pressure; write 10MPa, or 10Pa if you mean it"
        );
        assert_eq!(
            message("39", Meaning::PIXEL_SIZE),
            "39 m is not a plausible pixel size; write 39um, or 39m if you mean it"
        );
        assert_eq!(
            message("999", Meaning::LENGTH),
            "999 m is not a plausible length; write 999um, or 999m if you mean it"
        );
        assert!(message("1e14", Meaning::YOUNGS_MODULUS).contains("not a plausible Young's modulus"));
        assert!(message("1e-13", Meaning::HEIGHT_SCALE).contains("write 1e-13nm"));
        // Other errors are those of the plain parser.
        assert_eq!(
            parse_plausible("10MPA", Meaning::PRESSURE).unwrap_err(),
            parse_quantity("10MPA", Dimension::Pressure).unwrap_err()
        );
    }

    #[test]
    fn lengths_with_and_without_units() {
        let l = |s| parse_quantity(s, Dimension::Length).unwrap();
        assert_eq!(l("0.39um"), 0.39e-6);
        assert_eq!(l("0.39 µm"), 0.39e-6);
        assert_eq!(l("2mm"), 2e-3);
        assert_eq!(l("5nm"), 5e-9);
        assert_eq!(l("3A"), 3e-10);
        assert_eq!(l("1.5e-6"), 1.5e-6);
        assert_eq!(l("1.5e-6m"), 1.5e-6);
        assert_eq!(l("-2m"), -2.0);
    }

    #[test]
    fn pressures_with_prefixes() {
        let p = |s| parse_quantity(s, Dimension::Pressure).unwrap();
        assert_eq!(p("100GPa"), 100e9);
        assert_eq!(p("3GPa"), 3e9);
        assert_eq!(p("10MPa"), 10e6);
        assert_eq!(p("250 kPa"), 250e3);
        assert_eq!(p("1e9"), 1e9);
    }

    #[test]
    fn wrong_unit_names_the_unit_and_the_choices() {
        let e = parse_quantity("3GPa", Dimension::Length).unwrap_err();
        assert!(e.to_string().contains("unknown length unit 'GPa'"), "{e}");
        let e = parse_quantity("10 psi", Dimension::Pressure).unwrap_err();
        assert!(e.to_string().contains("'psi'") && e.to_string().contains("MPa"), "{e}");
    }

    #[test]
    fn garbage_is_not_a_number() {
        for s in ["", "GPa", "abc", "e5", "."] {
            assert!(matches!(parse_quantity(s, Dimension::Pressure), Err(UnitError::NotANumber(_))), "{s}");
        }
    }

    #[test]
    fn huge_exponents_are_out_of_range_not_wrong() {
        let cases = [
            ("1e400GPa", Dimension::Pressure),
            ("1e99999999999GPa", Dimension::Pressure),
            ("1e2147483647GPa", Dimension::Pressure),
            ("1e400", Dimension::Pressure),
            ("1e-99999999999um", Dimension::Length),
        ];
        for (s, d) in cases {
            let r = parse_quantity(s, d);
            assert!(matches!(r, Err(UnitError::OutOfRange(_))), "{s}: {r:?}");
        }
        // Underflow to zero is a number (and zero is refused later as not positive).
        assert_eq!(parse_quantity("1e-400um", Dimension::Length), Ok(0.0));
    }

    #[test]
    fn nan_and_inf_are_not_numbers_with_units() {
        // "nan" and "inf" have no numeric prefix: refused here, so no NaN
        // parameter enters the solver from the command line.
        assert!(parse_quantity("nan", Dimension::Pressure).is_err());
        assert!(parse_quantity("inf", Dimension::Length).is_err());
    }

    #[test]
    fn file_unit_spellings_map_to_metres() {
        assert_eq!(length_unit_factor("µm"), Some(1e-6));
        assert_eq!(length_unit_factor("micron"), Some(1e-6));
        assert_eq!(length_unit_factor(" nm "), Some(1e-9));
        assert_eq!(length_unit_factor("Å"), Some(1e-10));
        assert_eq!(length_unit_factor("m"), Some(1.0));
        assert_eq!(length_unit_factor("Mm"), None);
        assert_eq!(length_unit_factor(""), None);
    }

    #[test]
    fn si_formatting_picks_a_prefix() {
        assert_eq!(format_pressure(3e9), "3.000 GPa");
        assert_eq!(format_pressure(10e6), "10.000 MPa");
        assert_eq!(format_length(0.39e-6), "390.000 nm");
        assert_eq!(format_length(0.0), "0 m");
    }
}
