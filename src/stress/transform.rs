//! A two-dimensional complex FFT over a row-major array, split into row
//! transforms and a blocked transpose so that every transform runs on
//! contiguous memory. The spectrum is left transposed (one row per `x`
//! frequency): the products taken there need no layout of their own, and
//! the inverse transposes back.

use std::sync::Arc;

use rayon::prelude::*;
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

/// Rows of the output a task of the transpose writes at once.
const TRANSPOSE_BLOCK: usize = 16;

/// Planned transforms of an array of `rows` x `cols` complex values.
pub struct Fft2 {
    rows: usize,
    cols: usize,
    along_rows: Arc<dyn Fft<f64>>,
    along_rows_inverse: Arc<dyn Fft<f64>>,
    along_cols: Arc<dyn Fft<f64>>,
    along_cols_inverse: Arc<dyn Fft<f64>>,
}

impl Fft2 {
    /// Plans the transforms of a `rows` x `cols` array.
    pub fn new(rows: usize, cols: usize) -> Self {
        let mut planner = FftPlanner::<f64>::new();
        Fft2 {
            rows,
            cols,
            along_rows: planner.plan_fft_forward(cols),
            along_rows_inverse: planner.plan_fft_inverse(cols),
            along_cols: planner.plan_fft_forward(rows),
            along_cols_inverse: planner.plan_fft_inverse(rows),
        }
    }

    /// Values in the array.
    pub fn len(&self) -> usize {
        self.rows * self.cols
    }

    /// The forward transform of `data` (`rows` x `cols`, row-major; left
    /// as scratch) into `spectrum`, transposed: `spectrum[k * rows + l]` is
    /// the mode of column frequency `k` and row frequency `l`. Unscaled.
    pub fn forward(&self, data: &mut [Complex64], spectrum: &mut [Complex64]) {
        transform_rows(&self.along_rows, data, self.cols);
        transpose(data, spectrum, self.rows, self.cols);
        transform_rows(&self.along_cols, spectrum, self.rows);
    }

    /// The inverse of [`Fft2::forward`] for the first `keep` rows of `data`
    /// (row-major; the other rows are left as they were: a zero-padded
    /// transform needs only the grid's): `spectrum` (transposed) is left as
    /// scratch. Unscaled: a forward and an inverse multiply by `rows *
    /// cols`.
    pub fn inverse_rows(&self, spectrum: &mut [Complex64], data: &mut [Complex64], keep: usize) {
        transform_rows(&self.along_cols_inverse, spectrum, self.rows);
        let kept = &mut data[..keep * self.cols];
        transpose(spectrum, kept, self.cols, self.rows);
        transform_rows(&self.along_rows_inverse, kept, self.cols);
    }
}

/// Transforms every row of length `len` of `data` in place, rows in
/// parallel.
fn transform_rows(fft: &Arc<dyn Fft<f64>>, data: &mut [Complex64], len: usize) {
    let scratch_len = fft.get_inplace_scratch_len();
    // A few rows per task keep the scratch's allocation rare.
    let per_task = (data.len() / len).div_ceil(4 * rayon::current_num_threads()).max(1) * len;
    data.par_chunks_mut(per_task).for_each(|rows| {
        let mut scratch = vec![Complex64::default(); scratch_len];
        for row in rows.chunks_exact_mut(len) {
            fft.process_with_scratch(row, &mut scratch);
        }
    });
}

/// `output[c * rows + r] = input[r * cols + c]`, a block of output rows per
/// task: each task reads short contiguous runs of every input row.
fn transpose(input: &[Complex64], output: &mut [Complex64], rows: usize, cols: usize) {
    output.par_chunks_mut(TRANSPOSE_BLOCK * rows).enumerate().for_each(|(block, out)| {
        let c0 = block * TRANSPOSE_BLOCK;
        let width = out.len() / rows;
        for r in 0..rows {
            let run = &input[r * cols + c0..r * cols + c0 + width];
            for (dc, &v) in run.iter().enumerate() {
                out[dc * rows + r] = v;
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_forward_and_an_inverse_give_back_the_array_times_its_size() {
        let (rows, cols) = (6, 10);
        let fft = Fft2::new(rows, cols);
        let original: Vec<Complex64> =
            (0..rows * cols).map(|i| Complex64::new((i as f64 * 0.37).sin(), (i as f64 * 0.11).cos())).collect();
        let mut data = original.clone();
        let mut spectrum = vec![Complex64::default(); fft.len()];
        fft.forward(&mut data, &mut spectrum);
        // The mode (k, l) is the plain double sum.
        let (k, l) = (3, 2);
        let direct: Complex64 = (0..rows)
            .flat_map(|r| (0..cols).map(move |c| (r, c)))
            .map(|(r, c)| {
                let angle = -2.0 * std::f64::consts::PI * (k * c) as f64 / cols as f64
                    - 2.0 * std::f64::consts::PI * (l * r) as f64 / rows as f64;
                original[r * cols + c] * Complex64::from_polar(1.0, angle)
            })
            .sum();
        assert!((spectrum[k * rows + l] - direct).norm() < 1e-12);
        let mut again = spectrum.clone();
        fft.inverse_rows(&mut spectrum, &mut data, rows);
        for (a, b) in data.iter().zip(&original) {
            assert!((a / (rows * cols) as f64 - b).norm() < 1e-14);
        }
        // The first rows alone, the others untouched.
        let mut part = vec![Complex64::new(7.0, 0.0); fft.len()];
        fft.inverse_rows(&mut again, &mut part, 2);
        assert_eq!(&part[..2 * cols], &data[..2 * cols]);
        assert!(part[2 * cols..].iter().all(|&v| v == Complex64::new(7.0, 0.0)));
    }
}
