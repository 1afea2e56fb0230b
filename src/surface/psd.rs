//! Power spectral densities of a surface.
//!
//! With `h_hat(q) = dx dy sum h(x) exp(-i q.x)` over the grid, the 2-D PSD is
//! `C(q) = |h_hat(q)|^2 / (Lx Ly)` (m^4), so that `h_rms^2 = sum_q C(q) / (Lx Ly)
//! = integral C d^2q / (2 pi)^2`; it is averaged over rings of width
//! `2 pi / Lx` around `|q| = k 2 pi / Lx`. The 1-D PSD along x is
//! `C(q) = |dx sum h exp(-i q x)|^2 / Lx` (m^3) averaged over the rows, so that
//! `h_rms^2 = (1/pi) integral_0^inf C dq`. A non-periodic surface is
//! multiplied by a Hann window (normalised to keep the rms) to limit the
//! leakage of its edges; a periodic one is not.

use std::f64::consts::PI;

use rustfft::FftPlanner;
use rustfft::num_complex::Complex64;

use super::Surface;
use super::fourier::fft2;

/// A radially averaged 2-D PSD and a 1-D PSD along x on the same wavevectors.
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    /// Wavevectors `k 2 pi / Lx`, `k = 1 ..= nx/2` (1/m).
    pub q: Vec<f64>,
    /// Radially averaged 2-D PSD (m^4); NaN where a ring holds no mode.
    pub c2d: Vec<f64>,
    /// Fourier modes in each ring of the 2-D average.
    pub modes: Vec<usize>,
    /// 1-D PSD along x averaged over rows (m^3).
    pub c1d_x: Vec<f64>,
    /// Whether a Hann window was applied.
    pub windowed: bool,
}

/// Hann window of length `n`, scaled to a mean square of 1.
fn hann(n: usize) -> Vec<f64> {
    let w: Vec<f64> = (0..n).map(|j| (PI * (j as f64 + 0.5) / n as f64).sin().powi(2)).collect();
    let ms = w.iter().map(|v| v * v).sum::<f64>() / n as f64;
    w.into_iter().map(|v| v / ms.sqrt()).collect()
}

impl Surface {
    /// The PSDs of the surface, which must have no undefined point (fill or
    /// level first). `periodic` skips the window.
    pub fn spectrum(&self, periodic: bool) -> Spectrum {
        let g = self.grid();
        let (nx, ny) = (g.nx, g.ny);
        let (lx, ly) = g.size();
        let mean = self.heights.iter().sum::<f64>() / self.heights.len() as f64;
        let (wx, wy) = if periodic { (vec![1.0; nx], vec![1.0; ny]) } else { (hann(nx), hann(ny)) };
        let dq = 2.0 * PI / lx;
        let kmax = nx / 2;
        let q: Vec<f64> = (1..=kmax).map(|k| k as f64 * dq).collect();

        // 1-D along x, averaged over rows.
        let mut planner = FftPlanner::<f64>::new();
        let fft = planner.plan_fft_forward(nx);
        let mut row = vec![Complex64::default(); nx];
        let mut c1d = vec![0.0; kmax];
        for i in 0..ny {
            for j in 0..nx {
                row[j] = Complex64::new((self.heights[[i, j]] - mean) * wx[j], 0.0);
            }
            fft.process(&mut row);
            for k in 1..=kmax {
                c1d[k - 1] += (row[k] * g.dx).norm_sqr() / lx;
            }
        }
        c1d.iter_mut().for_each(|c| *c /= ny as f64);

        // 2-D, radially averaged.
        let mut field: Vec<Complex64> = (0..nx * ny)
            .map(|n| {
                let (i, j) = (n / nx, n % nx);
                Complex64::new((self.heights[[i, j]] - mean) * wx[j] * wy[i], 0.0)
            })
            .collect();
        fft2(&mut field, nx, ny, false);
        let mut sum = vec![0.0; kmax];
        let mut count = vec![0usize; kmax];
        let norm = g.dx * g.dy;
        for l in 0..ny {
            for k in 0..nx {
                let qx = crate::elastic::wrapped(k, nx) as f64 * 2.0 * PI / lx;
                let qy = crate::elastic::wrapped(l, ny) as f64 * 2.0 * PI / ly;
                let bin = (qx.hypot(qy) / dq).round() as usize;
                if bin >= 1 && bin <= kmax {
                    sum[bin - 1] += (field[l * nx + k] * norm).norm_sqr() / (lx * ly);
                    count[bin - 1] += 1;
                }
            }
        }
        let c2d = sum.iter().zip(&count).map(|(&s, &c)| if c > 0 { s / c as f64 } else { f64::NAN }).collect();
        Spectrum { q, c2d, modes: count, c1d_x: c1d, windowed: !periodic }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    #[test]
    fn one_d_psd_of_a_sinusoid_integrates_to_its_variance() {
        // h = a cos(2 pi 5 x / L): rms^2 = a^2/2 = (1/pi) sum C dq (periodic).
        let (nx, ny, dx, a) = (64, 8, 1e-6, 2e-7);
        let h = Array2::from_shape_fn((ny, nx), |(_, j)| a * (2.0 * PI * 5.0 * j as f64 / nx as f64).cos());
        let s = Surface::new(h, dx, dx).unwrap().spectrum(true);
        let dq = s.q[0];
        let integral: f64 = s.c1d_x.iter().map(|c| c * dq).sum::<f64>() / PI;
        assert!((integral / (a * a / 2.0) - 1.0).abs() < 1e-12, "{integral}");
        // All of it at k = 5.
        assert!(s.c1d_x[4] > 1e6 * s.c1d_x[3].max(1e-300));
    }

    #[test]
    fn two_d_psd_of_a_band_limited_surface_sums_to_its_variance() {
        use crate::surface::synthetic::{SelfAffine, self_affine};
        // Cut-off at 10 waves: every mode lies in a ring k <= 16.
        let (n, dx) = (32, 1e-6);
        let p = SelfAffine { nx: n, ny: n, hurst: 0.7, rolloff_waves: 2.0, cutoff_waves: 10.0, seed: 3 };
        let surface = Surface::new(self_affine(&p) * 1e-7, dx, dx).unwrap();
        let s = surface.spectrum(true);
        let l = n as f64 * dx;
        let total: f64 = s.c2d.iter().zip(&s.modes).filter(|(c, _)| c.is_finite()).map(|(c, &m)| c * m as f64).sum();
        let var = surface.rms_height().powi(2);
        assert!((total / (l * l) / var - 1.0).abs() < 1e-10, "{} vs {var}", total / (l * l));
    }
}
