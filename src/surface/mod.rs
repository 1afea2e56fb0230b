//! Height maps in SI units: the `Surface` type, levelling, holes, the
//! composite of two bodies, statistics and spectra. Nothing here reads files.

pub mod edges;
mod fourier;
pub mod holes;
mod level;
pub mod profile;
pub mod psd;
pub mod stats;
pub mod synthetic;

use ndarray::{Array2, Zip};

pub use level::{Level, Levelled};
pub use profile::{Profile, ProfileStats};

use crate::elastic::Grid;

/// Errors in building or combining surfaces.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SurfaceError {
    /// Fewer than 2 points along x, or no row.
    #[error("the surface must have at least 2 points along x and one row (a profile), got {nx} x {ny}")]
    TooSmall {
        /// Points along x (columns).
        nx: usize,
        /// Points along y (rows).
        ny: usize,
    },
    /// A height is infinite (undefined points are NaN, never infinite).
    #[error("height at row {row}, column {col} is infinite")]
    Infinite {
        /// Row (y index, from 0).
        row: usize,
        /// Column (x index, from 0).
        col: usize,
    },
    /// A height so large that the sums of squares of the heights (Sq, the
    /// levelling, the solve's energy) would overflow a double.
    #[error(
        "height at row {row}, column {col} is {value:e}, beyond +-{LARGEST_HEIGHT:e} in any unit: the sums of \
         squares of such heights overflow a double (if the value marks an undefined point, give it as NaN)"
    )]
    TooLarge {
        /// Row (y index, from 0).
        row: usize,
        /// Column (x index, from 0).
        col: usize,
        /// The height.
        value: f64,
    },
    /// No point of the surface is defined.
    #[error("no point of the surface is defined (all {0} points are missing)")]
    NoData(usize),
    /// A pixel size is zero, negative or not finite.
    #[error("pixel size must be positive and finite, got {0} m")]
    BadPixelSize(f64),
    /// Two surfaces that must share a grid do not.
    #[error("the surfaces do not share a grid: {0}")]
    GridMismatch(String),
    /// Undefined points where the chosen hole policy refuses them.
    #[error(
        "{count} undefined {points} (first at row {row}, column {col}): fill them or keep them out of contact \
         (the hole policies fill and low)",
        points = if *count == 1 { "point" } else { "points" }
    )]
    Holes {
        /// Number of undefined points.
        count: usize,
        /// Row of the first one.
        row: usize,
        /// Column of the first one.
        col: usize,
    },
    /// A level of undefined points could not be filled (no defined point
    /// touches it).
    #[error("cannot fill the undefined points: {0}")]
    Fill(String),
    /// Too few defined points to fit the levelling.
    #[error("cannot level by {what}: {reason}")]
    Level {
        /// The levelling asked for.
        what: &'static str,
        /// Why it failed.
        reason: String,
    },
}

/// The largest height a surface may hold (in any unit): `2^28` points of
/// twice this range still have a sum of squares below 1e300.
pub const LARGEST_HEIGHT: f64 = 1e140;

/// A height map: heights (m) on a regular grid, indexed `[row, col] = [y, x]`,
/// with pixel sizes `dx` along the columns and `dy` along the rows (m).
/// Undefined points (holes) are NaN.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    heights: Array2<f64>,
    dx: f64,
    dy: f64,
}

/// What to do with undefined points before a contact solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HolePolicy {
    /// Fill them by the solution of Laplace's equation with the defined
    /// neighbours as boundary values (the default).
    Fill,
    /// Keep them out of contact: they never touch.
    Low,
    /// Refuse a surface with undefined points.
    Error,
}

impl HolePolicy {
    /// The name used on the command line and in reports.
    pub fn name(&self) -> &'static str {
        match self {
            HolePolicy::Fill => "fill",
            HolePolicy::Low => "low",
            HolePolicy::Error => "error",
        }
    }
}

impl std::str::FromStr for HolePolicy {
    type Err = String;

    /// Parses `fill`, `low` or `error`.
    fn from_str(text: &str) -> Result<HolePolicy, String> {
        match text {
            "fill" => Ok(HolePolicy::Fill),
            "low" => Ok(HolePolicy::Low),
            "error" => Ok(HolePolicy::Error),
            _ => Err(format!("unknown hole policy '{text}' (fill, low or error)")),
        }
    }
}

impl Surface {
    /// Builds a surface from heights (m; NaN marks undefined points) and
    /// pixel sizes (m); refuses grids smaller than 2 x 2, infinite heights,
    /// surfaces without a defined point and non-positive pixel sizes.
    /// A surface of one row is a profile: its contact is the plane-strain
    /// line contact of a surface that does not vary along y.
    pub fn new(heights: Array2<f64>, dx: f64, dy: f64) -> Result<Self, SurfaceError> {
        let (ny, nx) = heights.dim();
        if nx < 2 || ny < 1 {
            return Err(SurfaceError::TooSmall { nx, ny });
        }
        for d in [dx, dy] {
            if !(d.is_finite() && d > 0.0) {
                return Err(SurfaceError::BadPixelSize(d));
            }
        }
        if let Some(((row, col), _)) = heights.indexed_iter().find(|(_, v)| v.is_infinite()) {
            return Err(SurfaceError::Infinite { row, col });
        }
        if let Some(((row, col), &value)) = heights.indexed_iter().find(|(_, v)| v.abs() > LARGEST_HEIGHT) {
            return Err(SurfaceError::TooLarge { row, col, value });
        }
        if heights.iter().all(|v| v.is_nan()) {
            return Err(SurfaceError::NoData(heights.len()));
        }
        Ok(Surface { heights, dx, dy })
    }

    /// Every second point of each row and column, from the first: the same
    /// scan (of the same size for an even number of points) at half the
    /// resolution, pixel sizes doubled.
    pub fn every_second_point(&self) -> Result<Surface, SurfaceError> {
        let heights = self.heights.slice(ndarray::s![..;2, ..;2]).to_owned();
        Surface::new(heights, 2.0 * self.dx, 2.0 * self.dy)
    }

    /// Heights (m), shape `(ny, nx)`; NaN at undefined points.
    pub fn heights(&self) -> &Array2<f64> {
        &self.heights
    }

    /// The grid of the surface.
    pub fn grid(&self) -> Grid {
        let (ny, nx) = self.heights.dim();
        Grid { nx, ny, dx: self.dx, dy: self.dy }
    }

    /// Physical size `(Lx, Ly)` (m).
    pub fn size(&self) -> (f64, f64) {
        self.grid().size()
    }

    /// Number of undefined (NaN) points.
    pub fn undefined_points(&self) -> usize {
        self.heights.iter().filter(|v| v.is_nan()).count()
    }

    /// Root-mean-square height about the mean of the defined points (m).
    pub fn rms_height(&self) -> f64 {
        stats::moments(&self.heights).sq
    }

    /// The surface levelled by `level` (least squares over defined points).
    pub fn level(&self, level: Level) -> Result<Levelled, SurfaceError> {
        level::level(self, level)
    }

    /// The surface with undefined points handled for a contact solve: the
    /// heights (all finite) and, for [`HolePolicy::Low`], the mask of points
    /// that may not touch.
    pub fn for_contact(&self, policy: HolePolicy) -> Result<(Array2<f64>, Option<Array2<bool>>), SurfaceError> {
        let count = self.undefined_points();
        if count == 0 {
            return Ok((self.heights.clone(), None));
        }
        match policy {
            HolePolicy::Error => {
                let ((row, col), _) = self.heights.indexed_iter().find(|(_, v)| v.is_nan()).expect("a hole exists");
                Err(SurfaceError::Holes { count, row, col })
            }
            HolePolicy::Fill => Ok((holes::laplace_fill(&self.heights)?, None)),
            HolePolicy::Low => {
                let excluded = self.heights.mapv(f64::is_nan);
                // The value is irrelevant: these points are kept out of contact.
                let low = self.heights.iter().copied().filter(|v| !v.is_nan()).fold(f64::INFINITY, f64::min);
                Ok((self.heights.mapv(|v| if v.is_nan() { low } else { v }), Some(excluded)))
            }
        }
    }

    /// The surface with its undefined points filled by Laplace's equation.
    pub fn filled(&self) -> Result<Surface, SurfaceError> {
        Ok(Surface { heights: holes::laplace_fill(&self.heights)?, dx: self.dx, dy: self.dy })
    }

    /// The composite surface of two bodies facing each other: `z = z1 + z2`.
    ///
    /// Each height map is the outward height of its own body (peaks
    /// positive), both given on the same grid in the plane of contact as seen
    /// from the first body; the gap between the bodies then closes where
    /// `z1 + z2` is largest. A point undefined in either map is undefined in
    /// the composite. The grids must have the same shape and pixel sizes (to
    /// 1e-6 relative).
    pub fn composite(&self, other: &Surface) -> Result<Surface, SurfaceError> {
        if self.heights.dim() != other.heights.dim() {
            let (a, b) = (self.heights.dim(), other.heights.dim());
            return Err(SurfaceError::GridMismatch(format!(
                "{} x {} points against {} x {} (columns x rows)",
                a.1, a.0, b.1, b.0
            )));
        }
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs());
        if !close(self.dx, other.dx) || !close(self.dy, other.dy) {
            return Err(SurfaceError::GridMismatch(format!(
                "pixel sizes {:e} x {:e} m against {:e} x {:e} m",
                self.dx, self.dy, other.dx, other.dy
            )));
        }
        let mut heights = self.heights.clone();
        Zip::from(&mut heights).and(&other.heights).for_each(|a, &b| *a += b);
        Ok(Surface { heights, dx: self.dx, dy: self.dy })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn surface_refuses_small_grids_infinities_empty_maps_and_bad_pixels() {
        assert_eq!(Surface::new(Array2::zeros((5, 1)), 1.0, 1.0).unwrap_err(), SurfaceError::TooSmall { nx: 1, ny: 5 });
        // One row is a profile.
        assert!(Surface::new(Array2::zeros((1, 5)), 1.0, 1.0).is_ok());
        let mut h = Array2::zeros((3, 3));
        h[[1, 2]] = f64::INFINITY;
        assert_eq!(Surface::new(h, 1.0, 1.0).unwrap_err(), SurfaceError::Infinite { row: 1, col: 2 });
        assert_eq!(Surface::new(Array2::from_elem((2, 2), f64::NAN), 1.0, 1.0).unwrap_err(), SurfaceError::NoData(4));
        assert_eq!(Surface::new(Array2::zeros((2, 2)), 0.0, 1.0).unwrap_err(), SurfaceError::BadPixelSize(0.0));
        assert_eq!(Surface::new(Array2::zeros((2, 2)), 1.0, -1.0).unwrap_err(), SurfaceError::BadPixelSize(-1.0));
        // Heights whose squares overflow the sums: refused, naming the point.
        for value in [-f64::MAX, 1e200, -1.5e140] {
            let mut h = Array2::zeros((3, 3));
            h[[2, 0]] = value;
            assert_eq!(Surface::new(h, 1.0, 1.0).unwrap_err(), SurfaceError::TooLarge { row: 2, col: 0, value });
        }
        let mut h = Array2::zeros((3, 3));
        h[[0, 0]] = LARGEST_HEIGHT;
        assert!(Surface::new(h, 1.0, 1.0).unwrap().rms_height().is_finite());
    }

    #[test]
    fn holes_are_kept_and_counted() {
        let mut h = Array2::zeros((3, 4));
        h[[0, 1]] = f64::NAN;
        h[[2, 3]] = f64::NAN;
        let s = Surface::new(h, 1.0, 1.0).unwrap();
        assert_eq!(s.undefined_points(), 2);
        assert!(matches!(s.for_contact(HolePolicy::Error), Err(SurfaceError::Holes { count: 2, row: 0, col: 1 })));
        let (heights, excluded) = s.for_contact(HolePolicy::Low).unwrap();
        assert!(heights.iter().all(|v| v.is_finite()));
        let excluded = excluded.unwrap();
        assert!(excluded[[0, 1]] && excluded[[2, 3]] && !excluded[[0, 0]]);
    }

    #[test]
    fn composite_sums_heights_and_checks_the_grid() {
        let a = Surface::new(Array2::from_elem((2, 3), 1.0), 1e-6, 1e-6).unwrap();
        let mut hb = Array2::from_elem((2, 3), 0.5);
        hb[[1, 1]] = f64::NAN;
        let b = Surface::new(hb, 1e-6, 1e-6).unwrap();
        let c = a.composite(&b).unwrap();
        assert_eq!(c.heights()[[0, 0]], 1.5);
        assert!(c.heights()[[1, 1]].is_nan());
        let wrong_shape = Surface::new(Array2::zeros((3, 3)), 1e-6, 1e-6).unwrap();
        assert!(matches!(a.composite(&wrong_shape), Err(SurfaceError::GridMismatch(_))));
        let wrong_pixel = Surface::new(Array2::zeros((2, 3)), 2e-6, 1e-6).unwrap();
        let e = a.composite(&wrong_pixel).unwrap_err().to_string();
        assert!(e.contains("pixel sizes"), "{e}");
    }

    #[test]
    fn rms_height_of_two_level_surface() {
        let h = Array2::from_shape_vec((2, 2), vec![1.0, -1.0, 1.0, -1.0]).unwrap();
        let s = Surface::new(h, 1.0, 2.0).unwrap();
        assert_eq!(s.rms_height(), 1.0);
        assert_eq!(s.size(), (2.0, 4.0));
    }
}
