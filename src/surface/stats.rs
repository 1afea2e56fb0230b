//! Areal surface texture parameters (ISO 25178-2) over the defined points.
//!
//! Heights are taken about the mean of the defined points: `Sa` mean
//! absolute height, `Sq` root-mean-square height, `Sp` highest peak, `Sv`
//! depth of the deepest pit (positive), `Sz = Sp + Sv`, `Ssk` skewness,
//! `Sku` kurtosis (not the excess: 3 for a Gaussian surface).
//!
//! Slopes follow SurfaceTopography's rms gradient: forward differences
//! `dh/dx = (h[i][j+1] - h[i][j]) / dx`, `dh/dy = (h[i+1][j] - h[i][j]) / dy`
//! on the `(nx - 1) x (ny - 1)` overlap (non-periodic), over the points
//! whose three heights are defined: `Sdq = sqrt(mean(dh/dx^2 + dh/dy^2))`,
//! `Sdr = mean(sqrt(1 + dh/dx^2 + dh/dy^2) - 1)` (a fraction, not percent).

use ndarray::Array2;

use super::Surface;

/// Height parameters (m, except the dimensionless `ssk`, `sku`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    /// Defined points.
    pub defined: usize,
    /// Mean height (m).
    pub mean: f64,
    /// Mean absolute height about the mean (m).
    pub sa: f64,
    /// Root-mean-square height (m).
    pub sq: f64,
    /// Highest peak above the mean (m).
    pub sp: f64,
    /// Deepest pit below the mean, positive (m).
    pub sv: f64,
    /// `Sp + Sv` (m).
    pub sz: f64,
    /// Skewness.
    pub ssk: f64,
    /// Kurtosis.
    pub sku: f64,
}

/// Height moments over the defined (non-NaN) values.
pub fn moments(h: &Array2<f64>) -> Moments {
    moments_of(h.iter())
}

/// Height moments over the defined (non-NaN) values of any sequence.
pub fn moments_of<'a>(values: impl Iterator<Item = &'a f64>) -> Moments {
    let defined: Vec<f64> = values.copied().filter(|v| !v.is_nan()).collect();
    let n = defined.len();
    if n == 0 {
        return Moments::default();
    }
    let mean = defined.iter().sum::<f64>() / n as f64;
    let (mut a, mut s2, mut s3, mut s4) = (0.0, 0.0, 0.0, 0.0);
    let (mut hi, mut lo) = (f64::NEG_INFINITY, f64::INFINITY);
    for &v in &defined {
        let d = v - mean;
        a += d.abs();
        s2 += d * d;
        s3 += d * d * d;
        s4 += d * d * d * d;
        hi = hi.max(d);
        lo = lo.min(d);
    }
    let nf = n as f64;
    let sq = (s2 / nf).sqrt();
    let (ssk, sku) = if sq > 0.0 { (s3 / nf / sq.powi(3), s4 / nf / sq.powi(4)) } else { (0.0, 0.0) };
    Moments { defined: n, mean, sa: a / nf, sq, sp: hi, sv: -lo, sz: hi - lo, ssk, sku }
}

/// Slope parameters over the forward-difference overlap.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Slopes {
    /// Points of the overlap with their three heights defined.
    pub pairs: usize,
    /// Root-mean-square gradient.
    pub sdq: f64,
    /// Developed interfacial area ratio (fraction).
    pub sdr: f64,
}

/// `Sdq` and `Sdr` of `h` with pixel sizes `dx`, `dy` (m); of a profile
/// (one row), its slope along x alone (ISO 4287's `Rdq`) and the developed
/// length ratio.
pub fn slopes(h: &Array2<f64>, dx: f64, dy: f64) -> Slopes {
    let (ny, nx) = h.dim();
    let (mut pairs, mut g2, mut area) = (0usize, 0.0, 0.0);
    // One squared slope `s`: its share of Sdq and of Sdr, with
    // sqrt(1 + s) - 1 written without cancellation for small slopes.
    let mut add = |s: f64| {
        g2 += s;
        area += s / ((1.0 + s).sqrt() + 1.0);
        pairs += 1;
    };
    if ny == 1 {
        for w in h.row(0).as_slice().expect("standard layout").windows(2) {
            if !(w[0].is_nan() || w[1].is_nan()) {
                add(((w[1] - w[0]) / dx).powi(2));
            }
        }
    } else {
        for i in 0..ny.saturating_sub(1) {
            for j in 0..nx.saturating_sub(1) {
                let (z, zx, zy) = (h[[i, j]], h[[i, j + 1]], h[[i + 1, j]]);
                if !(z.is_nan() || zx.is_nan() || zy.is_nan()) {
                    add(((zx - z) / dx).powi(2) + ((zy - z) / dy).powi(2));
                }
            }
        }
    }
    if pairs == 0 {
        return Slopes::default();
    }
    Slopes { pairs, sdq: (g2 / pairs as f64).sqrt(), sdr: area / pairs as f64 }
}

/// All parameters of a surface.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    /// Height parameters.
    pub moments: Moments,
    /// Slope parameters.
    pub slopes: Slopes,
}

impl Surface {
    /// ISO 25178-2 parameters of the surface as it is (level it first).
    pub fn stats(&self) -> Stats {
        let g = self.grid();
        Stats { moments: moments(&self.heights), slopes: slopes(&self.heights, g.dx, g.dy) }
    }

    /// The grid and the parameters, as `asperity stats --json` reports them.
    pub fn report(&self) -> SurfaceReport {
        let g = self.grid();
        let (st, (lx, ly)) = (self.stats(), g.size());
        let m = st.moments;
        SurfaceReport {
            nx: g.nx,
            ny: g.ny,
            pixel_size_m: [g.dx, g.dy],
            size_m: [lx, ly],
            undefined_points: self.undefined_points(),
            sa_m: m.sa,
            sq_m: m.sq,
            sp_m: m.sp,
            sv_m: m.sv,
            sz_m: m.sz,
            ssk: m.ssk,
            sku: m.sku,
            sdq: st.slopes.sdq,
            sdr: st.slopes.sdr,
        }
    }
}

/// A surface's grid and ISO 25178-2 parameters, with their units in their
/// names: the fields of `asperity stats --json` (the CLI adds the file's).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SurfaceReport {
    /// Points along x.
    pub nx: usize,
    /// Points along y.
    pub ny: usize,
    /// `[dx, dy]` (m).
    pub pixel_size_m: [f64; 2],
    /// `[Lx, Ly]` (m).
    pub size_m: [f64; 2],
    /// Undefined points.
    pub undefined_points: usize,
    /// Mean absolute height (m).
    pub sa_m: f64,
    /// Root-mean-square height (m).
    pub sq_m: f64,
    /// Highest peak (m).
    pub sp_m: f64,
    /// Deepest pit, positive (m).
    pub sv_m: f64,
    /// `Sp + Sv` (m).
    pub sz_m: f64,
    /// Skewness.
    pub ssk: f64,
    /// Kurtosis.
    pub sku: f64,
    /// Root-mean-square gradient.
    pub sdq: f64,
    /// Developed interfacial area ratio (a fraction).
    pub sdr: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_of_a_symmetric_two_level_surface() {
        let h = Array2::from_shape_vec((2, 2), vec![1.0, -1.0, -1.0, 1.0]).unwrap();
        let m = moments(&h);
        assert_eq!((m.sa, m.sq, m.sp, m.sv, m.sz, m.ssk, m.sku), (1.0, 1.0, 1.0, 1.0, 2.0, 0.0, 1.0));
    }

    #[test]
    fn kurtosis_of_gaussian_heights_is_three_not_zero() {
        let mut rng = super::super::synthetic::SplitMix64::new(4);
        let h = Array2::from_shape_fn((300, 300), |_| rng.normal());
        let m = moments(&h);
        assert!((m.sku - 3.0).abs() < 0.05 && m.ssk.abs() < 0.05, "{m:?}");
    }

    #[test]
    fn slopes_of_a_tilted_plane_are_its_gradient() {
        let (dx, dy) = (1e-6, 2e-6);
        let h = Array2::from_shape_fn((5, 7), |(i, j)| 0.3 * j as f64 * dx + 0.4 * i as f64 * dy);
        let s = slopes(&h, dx, dy);
        assert_eq!(s.pairs, 24);
        assert!((s.sdq - 0.5).abs() < 1e-12);
        assert!((s.sdr - (1.25f64.sqrt() - 1.0)).abs() < 1e-12);
    }

    #[test]
    fn undefined_points_are_skipped() {
        let mut h = Array2::from_shape_fn((4, 4), |(_, j)| j as f64);
        h[[1, 1]] = f64::NAN;
        let m = moments(&h);
        assert_eq!(m.defined, 15);
        let s = slopes(&h, 1.0, 1.0);
        // (1,1) is used by the overlap points (0,1), (1,0) and (1,1).
        assert_eq!(s.pairs, 9 - 3);
        assert!((s.sdq - 1.0).abs() < 1e-12);
    }
}
