//! Colour maps, value ranges and tick marks for pictures and plots.

use std::fmt;
use std::str::FromStr;

use super::canvas::Colour;

/// Perceptually uniform colour maps (colorous), and grey.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Colormap {
    /// Viridis (blue to yellow).
    Viridis,
    /// Inferno (black to yellow through red).
    Inferno,
    /// Magma (black to white through purple).
    Magma,
    /// Plasma (blue to yellow through magenta).
    Plasma,
    /// Cividis (blue to yellow, readable with colour-vision deficiency).
    Cividis,
    /// Greys (black to white).
    Greys,
}

impl Colormap {
    /// The colour at `t` in `[0, 1]` (clamped).
    pub fn at(self, t: f64) -> Colour {
        let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 };
        let g = match self {
            Colormap::Viridis => colorous::VIRIDIS,
            Colormap::Inferno => colorous::INFERNO,
            Colormap::Magma => colorous::MAGMA,
            Colormap::Plasma => colorous::PLASMA,
            Colormap::Cividis => colorous::CIVIDIS,
            Colormap::Greys => return [(255.0 * t) as u8; 3],
        };
        let c = g.eval_continuous(t);
        [c.r, c.g, c.b]
    }
}

impl FromStr for Colormap {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "viridis" => Colormap::Viridis,
            "inferno" => Colormap::Inferno,
            "magma" => Colormap::Magma,
            "plasma" => Colormap::Plasma,
            "cividis" => Colormap::Cividis,
            "greys" | "grays" | "grey" | "gray" => Colormap::Greys,
            _ => {
                return Err(format!("unknown colour map '{s}' (viridis, inferno, magma, plasma, cividis, greys)"));
            }
        })
    }
}

impl fmt::Display for Colormap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Colormap::Viridis => "viridis",
            Colormap::Inferno => "inferno",
            Colormap::Magma => "magma",
            Colormap::Plasma => "plasma",
            Colormap::Cividis => "cividis",
            Colormap::Greys => "greys",
        })
    }
}

/// A value range mapped to `[0, 1]`, linearly or logarithmically.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Low end.
    pub lo: f64,
    /// High end.
    pub hi: f64,
    /// Logarithmic.
    pub log: bool,
}

impl Range {
    /// The range of the finite values of `values` (positive ones when `log`);
    /// a degenerate range is widened.
    pub fn of<'a>(values: impl Iterator<Item = &'a f64>, log: bool) -> Range {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in values {
            if v.is_finite() && (!log || v > 0.0) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        if !lo.is_finite() {
            (lo, hi) = if log { (1.0, 10.0) } else { (0.0, 1.0) };
        }
        if hi <= lo {
            (lo, hi) = if log {
                (lo / 2.0, lo * 2.0)
            } else if lo == 0.0 {
                (0.0, 1.0)
            } else {
                (lo - lo.abs() * 0.5, lo + lo.abs() * 0.5)
            };
        }
        Range { lo, hi, log }
    }

    /// Position of `v` in the range, `0` at `lo`, `1` at `hi` (not clamped).
    pub fn position(&self, v: f64) -> f64 {
        if self.log {
            (v.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }

    /// Tick values inside the range: 1, 2, 5 x 10^k steps (linear), decades
    /// (logarithmic, or the linear ticks when the range spans less than one).
    pub fn ticks(&self) -> Vec<f64> {
        if self.log {
            let (a, b) = (self.lo.log10().ceil() as i32, self.hi.log10().floor() as i32);
            if b > a {
                return (a..=b).map(|k| 10f64.powi(k)).collect();
            }
        }
        let span = self.hi - self.lo;
        let raw = span / 5.0;
        let mag = 10f64.powf(raw.log10().floor());
        let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|s| span / s <= 6.0).unwrap_or(10.0 * mag);
        let first = (self.lo / step).ceil() as i64;
        let last = (self.hi / step).floor() as i64;
        (first..=last).map(|k| k as f64 * step).filter(|v| !self.log || *v > 0.0).collect()
    }
}

/// A value with an SI prefix and at most four significant digits, without
/// trailing zeros: `3 GPa`, `2.5 um`, `100 MPa`; `sep` goes between number
/// and unit.
pub fn si(value: f64, unit: &str, sep: &str) -> String {
    si_digits(value, unit, sep, 4)
}

/// [`si`] with `significant` digits (at least 4) before trailing zeros are
/// cut: `si_digits(10.0001e6, "Pa", "", 6)` is `10.0001MPa`.
pub fn si_digits(value: f64, unit: &str, sep: &str, significant: usize) -> String {
    if value == 0.0 {
        return format!("0{sep}{unit}");
    }
    if !value.is_finite() {
        return format!("{value}{sep}{unit}");
    }
    const PREFIXES: &[(f64, &str)] = &[
        (1e12, "T"),
        (1e9, "G"),
        (1e6, "M"),
        (1e3, "k"),
        (1.0, ""),
        (1e-3, "m"),
        (1e-6, "µ"),
        (1e-9, "n"),
        (1e-12, "p"),
    ];
    let a = value.abs() * (1.0 + 1e-12);
    let (f, p) = PREFIXES.iter().find(|(f, _)| a >= *f).copied().unwrap_or((1e-15, "f"));
    let x = value / f;
    let extra = significant.max(4) as i32 - 4;
    let digits = 3 - (x.abs().log10().floor() as i32).clamp(0, 3) + extra;
    let s = format!("{x:.*}", digits as usize);
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    format!("{s}{sep}{p}{unit}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn si_labels_are_short_and_exact_enough() {
        assert_eq!(si(3e9, "Pa", " "), "3 GPa");
        assert_eq!(si(2.5e-6, "m", " "), "2.5 µm");
        assert_eq!(si(1e8, "Pa", ""), "100MPa");
        assert_eq!(si(31622776.6, "Pa", ""), "31.62MPa");
        assert_eq!(si(0.0, "m", " "), "0 m");
        assert_eq!(si(-4e-9, "m", " "), "-4 nm");
        assert_eq!(si(0.39e-6, "m", " "), "390 nm");
    }

    #[test]
    fn linear_ticks_are_round_and_inside() {
        let t = Range { lo: 0.0, hi: 3.1e9, log: false }.ticks();
        assert_eq!(t, vec![0.0, 1e9, 2e9, 3e9]);
        let t = Range { lo: -0.13, hi: 0.42, log: false }.ticks();
        assert_eq!(t.first(), Some(&-0.1));
        assert!(t.iter().all(|v| (-0.13..=0.42).contains(v)));
    }

    #[test]
    fn log_ticks_are_decades() {
        assert_eq!(Range { lo: 3e6, hi: 2e9, log: true }.ticks(), vec![1e7, 1e8, 1e9]);
        // Less than a decade: linear ticks.
        assert!(!Range { lo: 2.0, hi: 5.0, log: true }.ticks().is_empty());
    }

    #[test]
    fn ranges_skip_nan_and_widen_when_flat() {
        let v = [f64::NAN, 2.0, 2.0];
        let r = Range::of(v.iter(), false);
        assert!(r.lo < 2.0 && r.hi > 2.0);
        let r = Range::of([0.0, 1e-3, 1.0].iter(), true);
        assert_eq!((r.lo, r.hi), (1e-3, 1.0));
        assert_eq!(Colormap::Viridis.at(0.0), [68, 1, 84]);
        assert!("jet".parse::<Colormap>().is_err());
    }
}
