//! Height maps in SI units.

use ndarray::Array2;

pub mod synthetic;

use crate::elastic::Grid;

/// Errors in building a surface.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SurfaceError {
    /// Fewer than 2 x 2 points.
    #[error("the surface must have at least 2 x 2 points, got {nx} x {ny}")]
    TooSmall {
        /// Points along x (columns).
        nx: usize,
        /// Points along y (rows).
        ny: usize,
    },
    /// A height is NaN or infinite.
    #[error("height at row {row}, column {col} is not finite ({value}); holes are not supported yet")]
    NonFinite {
        /// Row (y index, from 0).
        row: usize,
        /// Column (x index, from 0).
        col: usize,
        /// The value.
        value: f64,
    },
    /// A pixel size is zero, negative or not finite.
    #[error("pixel size must be positive and finite, got {0} m")]
    BadPixelSize(f64),
}

/// A height map: heights (m) on a regular grid, indexed `[row, col] = [y, x]`,
/// with pixel sizes `dx` along the columns and `dy` along the rows (m).
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    heights: Array2<f64>,
    dx: f64,
    dy: f64,
}

impl Surface {
    /// Builds a surface from heights (m) and pixel sizes (m); refuses grids
    /// smaller than 2 x 2, non-finite heights and non-positive pixel sizes.
    pub fn new(heights: Array2<f64>, dx: f64, dy: f64) -> Result<Self, SurfaceError> {
        let (ny, nx) = heights.dim();
        if nx < 2 || ny < 2 {
            return Err(SurfaceError::TooSmall { nx, ny });
        }
        for d in [dx, dy] {
            if !(d.is_finite() && d > 0.0) {
                return Err(SurfaceError::BadPixelSize(d));
            }
        }
        if let Some(((row, col), &value)) = heights.indexed_iter().find(|(_, v)| !v.is_finite()) {
            return Err(SurfaceError::NonFinite { row, col, value });
        }
        Ok(Surface { heights, dx, dy })
    }

    /// Heights (m), shape `(ny, nx)`.
    pub fn heights(&self) -> &Array2<f64> {
        &self.heights
    }

    /// The grid of the surface.
    pub fn grid(&self) -> Grid {
        let (ny, nx) = self.heights.dim();
        Grid {
            nx,
            ny,
            dx: self.dx,
            dy: self.dy,
        }
    }

    /// Physical size `(Lx, Ly)` (m).
    pub fn size(&self) -> (f64, f64) {
        self.grid().size()
    }

    /// Root-mean-square height about the mean (m).
    pub fn rms_height(&self) -> f64 {
        let mean = self.heights.mean().unwrap_or(0.0);
        (self.heights.iter().map(|h| (h - mean).powi(2)).sum::<f64>() / self.heights.len() as f64).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn surface_refuses_small_grids_holes_and_bad_pixels() {
        assert_eq!(
            Surface::new(Array2::zeros((1, 5)), 1.0, 1.0).unwrap_err(),
            SurfaceError::TooSmall { nx: 5, ny: 1 }
        );
        let mut h = Array2::zeros((3, 3));
        h[[1, 2]] = f64::NAN;
        assert!(matches!(
            Surface::new(h, 1.0, 1.0),
            Err(SurfaceError::NonFinite { row: 1, col: 2, .. })
        ));
        assert_eq!(
            Surface::new(Array2::zeros((2, 2)), 0.0, 1.0).unwrap_err(),
            SurfaceError::BadPixelSize(0.0)
        );
        assert_eq!(
            Surface::new(Array2::zeros((2, 2)), 1.0, -1.0).unwrap_err(),
            SurfaceError::BadPixelSize(-1.0)
        );
    }

    #[test]
    fn rms_height_of_two_level_surface() {
        let h = Array2::from_shape_vec((2, 2), vec![1.0, -1.0, 1.0, -1.0]).unwrap();
        let s = Surface::new(h, 1.0, 2.0).unwrap();
        assert_eq!(s.rms_height(), 1.0);
        assert_eq!(s.size(), (2.0, 4.0));
    }
}
