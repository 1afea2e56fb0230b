//! Synthetic surfaces generated in code: seeded self-affine random surfaces
//! and analytic shapes, for tests, benchmarks and examples.

use std::f64::consts::PI;

use super::fourier::fft2;
use ndarray::Array2;
use rustfft::num_complex::Complex64;

/// SplitMix64: a small, fast, seedable generator (Steele et al. 2014).
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator started from `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }
}

/// Parameters of an isotropic self-affine surface: power spectral density
/// `C(q)` flat below the roll-off wavevector, `C ~ q^(-2(1 + H))` up to the
/// short-wavelength cut-off, zero above; wavevectors in waves per width.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelfAffine {
    /// Points along x and y.
    pub nx: usize,
    /// Points along y.
    pub ny: usize,
    /// Hurst exponent `H` (0 < H < 1).
    pub hurst: f64,
    /// Roll-off, in waves per scan width (>= 1).
    pub rolloff_waves: f64,
    /// Short-wavelength cut-off, in waves per scan width.
    pub cutoff_waves: f64,
    /// Seed of the random phases and amplitudes.
    pub seed: u64,
}

impl SelfAffine {
    /// An `n x n` surface with the spectrum of the reference surfaces:
    /// roll-off at 2 waves per width, cut-off at `n/8` waves.
    pub fn square(n: usize, hurst: f64, seed: u64) -> Self {
        SelfAffine { nx: n, ny: n, hurst, rolloff_waves: 2.0, cutoff_waves: n as f64 / 8.0, seed }
    }
}

/// Generates a periodic self-affine surface with zero mean and unit rms
/// height (dimensionless; scale it). Gaussian white noise is filtered in
/// Fourier space by `sqrt(C(q))`.
pub fn self_affine(params: &SelfAffine) -> Array2<f64> {
    let SelfAffine { nx, ny, hurst, rolloff_waves, cutoff_waves, seed } = *params;
    let points = nx.checked_mul(ny).expect("SelfAffine: nx * ny points must fit in a usize");
    let mut rng = SplitMix64::new(seed);
    let mut field: Vec<Complex64> = (0..points).map(|_| Complex64::new(rng.normal(), 0.0)).collect();
    fft2(&mut field, nx, ny, false);
    let width = nx.max(ny) as f64;
    for l in 0..ny {
        for k in 0..nx {
            // Wavevector in waves per width of the larger side.
            let fx = crate::elastic::wrapped(k, nx) as f64 * width / nx as f64;
            let fy = crate::elastic::wrapped(l, ny) as f64 * width / ny as f64;
            let q = fx.hypot(fy);
            let amp = if q == 0.0 || q > cutoff_waves {
                0.0
            } else if q < rolloff_waves {
                1.0
            } else {
                (q / rolloff_waves).powf(-(1.0 + hurst))
            };
            field[l * nx + k] *= amp;
        }
    }
    fft2(&mut field, nx, ny, true);
    let mut h = Array2::from_shape_vec((ny, nx), field.into_iter().map(|c| c.re).collect()).expect("shape");
    let mean = h.mean().unwrap_or(0.0);
    h.mapv_inplace(|v| v - mean);
    let rms = (h.iter().map(|v| v * v).sum::<f64>() / h.len() as f64).sqrt();
    if rms > 0.0 {
        h.mapv_inplace(|v| v / rms);
    }
    h
}

/// Root-mean-square slope with forward differences on a periodic grid
/// (wrapping at the edges), `sqrt(mean((dh/dx)^2 + (dh/dy)^2))`.
pub fn rms_slope_periodic(h: &Array2<f64>, dx: f64, dy: f64) -> f64 {
    let (ny, nx) = h.dim();
    let mut s = 0.0;
    for i in 0..ny {
        for j in 0..nx {
            let gx = (h[[i, (j + 1) % nx]] - h[[i, j]]) / dx;
            let gy = (h[[(i + 1) % ny, j]] - h[[i, j]]) / dy;
            s += gx * gx + gy * gy;
        }
    }
    (s / h.len() as f64).sqrt()
}

/// Scales the heights `h` (zero mean) so that their periodic rms slope
/// ([`rms_slope_periodic`]) with pixel sizes `dx`, `dy` (m) is `slope`;
/// returns heights in metres.
pub fn with_rms_slope(h: Array2<f64>, dx: f64, dy: f64, slope: f64) -> Array2<f64> {
    let now = rms_slope_periodic(&h, dx, dy);
    if now > 0.0 { h * (slope / now) } else { h }
}

/// A sphere of radius `radius` (m) as a paraboloid `z = -r^2 / (2R)` centred
/// on the grid, the highest point at the centre (m).
pub fn paraboloid(nx: usize, ny: usize, dx: f64, dy: f64, radius: f64) -> Array2<f64> {
    let (cx, cy) = ((nx as f64 - 1.0) / 2.0, (ny as f64 - 1.0) / 2.0);
    Array2::from_shape_fn((ny, nx), |(i, j)| {
        let x = (j as f64 - cx) * dx;
        let y = (i as f64 - cy) * dy;
        -(x * x + y * y) / (2.0 * radius)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn self_affine_is_seeded_zero_mean_unit_rms() {
        let p = SelfAffine { nx: 64, ny: 48, hurst: 0.8, rolloff_waves: 2.0, cutoff_waves: 16.0, seed: 5 };
        let a = self_affine(&p);
        let b = self_affine(&p);
        assert_eq!(a, b);
        let c = self_affine(&SelfAffine { seed: 6, ..p });
        assert_ne!(a, c);
        assert!(a.mean().unwrap().abs() < 1e-12);
        let rms = (a.iter().map(|v| v * v).sum::<f64>() / a.len() as f64).sqrt();
        assert!((rms - 1.0).abs() < 1e-12);
    }

    #[test]
    fn scaling_to_rms_slope_hits_the_slope() {
        let p = SelfAffine { nx: 32, ny: 32, hurst: 0.5, rolloff_waves: 2.0, cutoff_waves: 8.0, seed: 3 };
        let h = with_rms_slope(self_affine(&p), 1e-6, 2e-6, 0.2);
        assert!((rms_slope_periodic(&h, 1e-6, 2e-6) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn normal_samples_have_unit_variance() {
        let mut r = SplitMix64::new(1);
        let n = 200_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let v = r.normal();
            s += v;
            s2 += v * v;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01 && (var - 1.0).abs() < 0.01, "{mean} {var}");
    }
}
