//! Levelling: subtraction of a least-squares mean, plane or quadratic form,
//! fitted over the defined points.

use std::fmt;
use std::str::FromStr;

use ndarray::Array2;

use super::{Surface, SurfaceError};

/// The form subtracted from a surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// Nothing: the heights as read.
    None,
    /// The mean height.
    Mean,
    /// The least-squares plane `a + b x + c y` (removes tilt).
    Plane,
    /// The least-squares quadratic `a + b x + c y + d x^2 + e x y + f y^2`
    /// (removes tilt and bow).
    Quadratic,
}

impl Level {
    /// The name used on the command line and in reports.
    pub fn name(&self) -> &'static str {
        match self {
            Level::None => "none",
            Level::Mean => "mean",
            Level::Plane => "plane",
            Level::Quadratic => "quadratic",
        }
    }

    fn terms(&self) -> usize {
        match self {
            Level::None => 0,
            Level::Mean => 1,
            Level::Plane => 3,
            Level::Quadratic => 6,
        }
    }
}

impl fmt::Display for Level {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Level {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(Level::None),
            "mean" => Ok(Level::Mean),
            "plane" => Ok(Level::Plane),
            "quadratic" => Ok(Level::Quadratic),
            _ => Err(format!("unknown levelling '{s}' (none, mean, plane or quadratic)")),
        }
    }
}

/// A levelled surface and the form that was removed.
#[derive(Clone, Debug)]
pub struct Levelled {
    /// The surface minus the fitted form.
    pub surface: Surface,
    /// Coefficients of the form in `1, x, y, x^2, x y, y^2` (as many as the
    /// levelling has), with `x`, `y` in metres from the centre of the grid.
    pub coefficients: Vec<f64>,
}

/// The basis `1, x, y, x^2, x y, y^2` at scaled coordinates `(x, y)`.
fn basis(x: f64, y: f64) -> [f64; 6] {
    [1.0, x, y, x * x, x * y, y * y]
}

pub(super) fn level(surface: &Surface, level: Level) -> Result<Levelled, SurfaceError> {
    let terms = level.terms();
    if terms == 0 {
        return Ok(Levelled { surface: surface.clone(), coefficients: Vec::new() });
    }
    let (ny, nx) = surface.heights.dim();
    let (cx, cy) = ((nx as f64 - 1.0) / 2.0, (ny as f64 - 1.0) / 2.0);
    // Coordinates scaled to [-1, 1] for a well-conditioned fit.
    let (sx, sy) = (cx.max(0.5), cy.max(0.5));
    let mut ata = [[0.0f64; 6]; 6];
    let mut atz = [0.0f64; 6];
    let mut defined = 0usize;
    for ((i, j), &z) in surface.heights.indexed_iter() {
        if z.is_nan() {
            continue;
        }
        defined += 1;
        let b = basis((j as f64 - cx) / sx, (i as f64 - cy) / sy);
        for r in 0..terms {
            atz[r] += b[r] * z;
            for c in 0..terms {
                ata[r][c] += b[r] * b[c];
            }
        }
    }
    if defined < terms {
        return Err(SurfaceError::Level {
            what: level.name(),
            reason: format!("{defined} defined points for {terms} coefficients"),
        });
    }
    let scaled = solve(&mut ata, &mut atz, terms).ok_or_else(|| SurfaceError::Level {
        what: level.name(),
        reason: "the defined points do not determine the form (they lie on a line?)".into(),
    })?;
    let mut heights: Array2<f64> = surface.heights.clone();
    for ((i, j), z) in heights.indexed_iter_mut() {
        if z.is_nan() {
            continue;
        }
        let b = basis((j as f64 - cx) / sx, (i as f64 - cy) / sy);
        *z -= (0..terms).map(|r| scaled[r] * b[r]).sum::<f64>();
    }
    // Back to metres from the centre.
    let (ux, uy) = (sx * surface.dx, sy * surface.dy);
    let scale = [1.0, 1.0 / ux, 1.0 / uy, 1.0 / (ux * ux), 1.0 / (ux * uy), 1.0 / (uy * uy)];
    let coefficients = (0..terms).map(|r| scaled[r] * scale[r]).collect();
    Ok(Levelled { surface: Surface { heights, dx: surface.dx, dy: surface.dy }, coefficients })
}

/// Solves the `n x n` system `a x = b` by Gaussian elimination with partial
/// pivoting; `None` when it is singular.
pub(super) fn solve(a: &mut [[f64; 6]; 6], b: &mut [f64; 6], n: usize) -> Option<[f64; 6]> {
    let norm = (0..n).map(|i| a[i][i].abs()).fold(0.0f64, f64::max);
    for col in 0..n {
        let pivot = (col..n).max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()))?;
        if a[pivot][col].abs() <= 1e-12 * norm {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..n {
            let f = a[row][col] / a[col][col];
            let pivot_row = a[col];
            for (x, p) in a[row][col..n].iter_mut().zip(&pivot_row[col..n]) {
                *x -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0f64; 6];
    for row in (0..n).rev() {
        let s: f64 = (row + 1..n).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn surface_from(f: impl Fn(f64, f64) -> f64, nx: usize, ny: usize, dx: f64, dy: f64) -> Surface {
        let h = Array2::from_shape_fn((ny, nx), |(i, j)| f(j as f64 * dx, i as f64 * dy));
        Surface::new(h, dx, dy).unwrap()
    }

    #[test]
    fn plane_levelling_removes_a_tilted_plane_exactly() {
        let s = surface_from(|x, y| 3e-6 + 0.01 * x - 0.02 * y, 17, 11, 1e-6, 2e-6);
        let l = s.level(Level::Plane).unwrap();
        assert!(l.surface.heights().iter().all(|v| v.abs() < 1e-18), "{:?}", l.surface.heights());
        assert!((l.coefficients[1] - 0.01).abs() < 1e-12 && (l.coefficients[2] + 0.02).abs() < 1e-12);
    }

    #[test]
    fn quadratic_levelling_removes_a_bowl_but_plane_does_not() {
        let bowl = |x: f64, y: f64| 1e3 * ((x - 5e-6).powi(2) + 2.0 * (y - 3e-6).powi(2)) + 0.1 * x;
        let s = surface_from(bowl, 12, 9, 1e-6, 1e-6);
        let q = s.level(Level::Quadratic).unwrap();
        let max = q.surface.heights().iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(max < 1e-18, "{max}");
        let p = s.level(Level::Plane).unwrap();
        assert!(p.surface.heights().iter().fold(0.0f64, |m, v| m.max(v.abs())) > 1e-9);
    }

    #[test]
    fn levelling_uses_defined_points_only() {
        let mut h = Array2::from_shape_fn((6, 6), |(i, j)| 1e-6 * (j as f64) + 2e-6 * (i as f64));
        h[[2, 3]] = f64::NAN;
        h[[0, 0]] = f64::NAN;
        let s = Surface::new(h, 1.0, 1.0).unwrap();
        let l = s.level(Level::Plane).unwrap();
        assert!(l.surface.heights()[[2, 3]].is_nan());
        assert!(l.surface.heights().iter().filter(|v| !v.is_nan()).all(|v| v.abs() < 1e-18));
    }

    #[test]
    fn mean_levelling_gives_zero_mean_and_none_changes_nothing() {
        let s = surface_from(|x, _| 5.0 + x, 4, 4, 1.0, 1.0);
        let m = s.level(Level::Mean).unwrap();
        assert!(m.surface.heights().sum().abs() < 1e-12);
        assert_eq!(s.level(Level::None).unwrap().surface, s);
        assert_eq!("plane".parse::<Level>(), Ok(Level::Plane));
        assert!("tilt".parse::<Level>().is_err());
    }

    #[test]
    fn plane_through_collinear_points_is_refused() {
        let mut h = Array2::from_elem((4, 4), f64::NAN);
        for k in 0..4 {
            h[[k, k]] = k as f64;
        }
        let s = Surface::new(h, 1.0, 1.0).unwrap();
        assert!(matches!(s.level(Level::Plane), Err(SurfaceError::Level { .. })));
    }
}
