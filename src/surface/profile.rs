//! Profiles (line scans) in SI units: the `Profile` type, its levelling and
//! its ISO 4287 parameters.
//!
//! Parameters are taken over the whole profile as read (no filter, no
//! sampling lengths), about the mean of the defined points: `Ra` mean
//! absolute height, `Rq` root-mean-square height, `Rp` highest peak, `Rv`
//! depth of the deepest valley (positive), `Rz = Rp + Rv` (over one
//! evaluation length this is also the total height `Rt`), `Rsk` skewness,
//! `Rku` kurtosis (3 for Gaussian heights), and the root-mean-square slope
//! `Rdq = sqrt(mean(((h[i+1] - h[i]) / dx)^2))` over the forward differences
//! whose two heights are defined.

use ndarray::Array1;

use super::level::solve;
use super::stats::moments_of;
use super::{Level, SurfaceError};

/// A profile: heights (m) at points `dx` apart (m); NaN at undefined points.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    heights: Array1<f64>,
    dx: f64,
}

/// ISO 4287 parameters of a profile (m, except `rsk`, `rku`, `rdq`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProfileStats {
    /// Defined points.
    pub defined: usize,
    /// Mean absolute height about the mean (m).
    pub ra: f64,
    /// Root-mean-square height (m).
    pub rq: f64,
    /// Highest peak above the mean (m).
    pub rp: f64,
    /// Deepest valley below the mean, positive (m).
    pub rv: f64,
    /// `Rp + Rv` (m).
    pub rz: f64,
    /// Skewness.
    pub rsk: f64,
    /// Kurtosis.
    pub rku: f64,
    /// Root-mean-square slope.
    pub rdq: f64,
}

/// A profile's points and ISO 4287 parameters, with their units in their
/// names: the fields of `asperity stats --json` for a profile (the CLI adds
/// the file's).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ProfileReport {
    /// Points.
    pub nx: usize,
    /// Always 1.
    pub ny: usize,
    /// `[dx, 0]` (m).
    pub pixel_size_m: [f64; 2],
    /// `[L, 0]`, `L = n dx` (m).
    pub size_m: [f64; 2],
    /// Undefined points.
    pub undefined_points: usize,
    /// Mean absolute height (m).
    pub ra_m: f64,
    /// Root-mean-square height (m).
    pub rq_m: f64,
    /// Highest peak (m).
    pub rp_m: f64,
    /// Deepest valley, positive (m).
    pub rv_m: f64,
    /// `Rp + Rv` (m).
    pub rz_m: f64,
    /// Skewness.
    pub rsk: f64,
    /// Kurtosis.
    pub rku: f64,
    /// Root-mean-square slope.
    pub rdq: f64,
}

impl Profile {
    /// A profile of heights (m; NaN marks undefined points) at spacing `dx`
    /// (m); refuses fewer than 2 points, infinite heights, profiles without
    /// a defined point and non-positive spacings.
    pub fn new(heights: Array1<f64>, dx: f64) -> Result<Self, SurfaceError> {
        let n = heights.len();
        if n < 2 {
            return Err(SurfaceError::TooSmall { nx: n, ny: 1 });
        }
        if !(dx.is_finite() && dx > 0.0) {
            return Err(SurfaceError::BadPixelSize(dx));
        }
        if let Some(col) = heights.iter().position(|v| v.is_infinite()) {
            return Err(SurfaceError::Infinite { row: 0, col });
        }
        if heights.iter().all(|v| v.is_nan()) {
            return Err(SurfaceError::NoData(n));
        }
        Ok(Profile { heights, dx })
    }

    /// Heights (m); NaN at undefined points.
    pub fn heights(&self) -> &Array1<f64> {
        &self.heights
    }

    /// Spacing of the points (m).
    pub fn dx(&self) -> f64 {
        self.dx
    }

    /// Length `n dx` (m), as for a map's size.
    pub fn length(&self) -> f64 {
        self.heights.len() as f64 * self.dx
    }

    /// Number of undefined (NaN) points.
    pub fn undefined_points(&self) -> usize {
        self.heights.iter().filter(|v| v.is_nan()).count()
    }

    /// The profile minus the least-squares form of `level` over the defined
    /// points: its mean, a line (`Level::Plane`, the profile's plane) or a
    /// parabola (`Level::Quadratic`).
    pub fn level(&self, level: Level) -> Result<Profile, SurfaceError> {
        let terms = match level {
            Level::None => return Ok(self.clone()),
            Level::Mean => 1,
            Level::Plane => 2,
            Level::Quadratic => 3,
        };
        let n = self.heights.len();
        let c = (n as f64 - 1.0) / 2.0;
        // Coordinates scaled to [-1, 1] for a well-conditioned fit.
        let s = c.max(0.5);
        let basis = |i: usize| {
            let x = (i as f64 - c) / s;
            [1.0, x, x * x, 0.0, 0.0, 0.0]
        };
        let mut ata = [[0.0f64; 6]; 6];
        let mut atz = [0.0f64; 6];
        let mut defined = 0;
        for (i, &z) in self.heights.iter().enumerate() {
            if z.is_nan() {
                continue;
            }
            defined += 1;
            let b = basis(i);
            for r in 0..terms {
                atz[r] += b[r] * z;
                for k in 0..terms {
                    ata[r][k] += b[r] * b[k];
                }
            }
        }
        let what = if level == Level::Plane { "line" } else { level.name() };
        if defined < terms {
            return Err(SurfaceError::Level {
                what,
                reason: format!("{defined} defined points for {terms} coefficients"),
            });
        }
        let coefficients = solve(&mut ata, &mut atz, terms).ok_or_else(|| SurfaceError::Level {
            what,
            reason: "the defined points do not determine the form".into(),
        })?;
        let heights = Array1::from_iter(self.heights.iter().enumerate().map(|(i, &z)| {
            let b = basis(i);
            z - (0..terms).map(|r| coefficients[r] * b[r]).sum::<f64>()
        }));
        Ok(Profile { heights, dx: self.dx })
    }

    /// The points and the parameters, as `asperity stats --json` reports
    /// them for a profile.
    pub fn report(&self) -> ProfileReport {
        let st = self.stats();
        ProfileReport {
            nx: self.heights.len(),
            ny: 1,
            pixel_size_m: [self.dx, 0.0],
            size_m: [self.length(), 0.0],
            undefined_points: self.undefined_points(),
            ra_m: st.ra,
            rq_m: st.rq,
            rp_m: st.rp,
            rv_m: st.rv,
            rz_m: st.rz,
            rsk: st.rsk,
            rku: st.rku,
            rdq: st.rdq,
        }
    }

    /// ISO 4287 parameters of the profile as it is (level it first).
    pub fn stats(&self) -> ProfileStats {
        let m = moments_of(self.heights.iter());
        let (mut pairs, mut s2) = (0usize, 0.0);
        for w in self.heights.as_slice().expect("a profile is contiguous").windows(2) {
            if w[0].is_nan() || w[1].is_nan() {
                continue;
            }
            let g = (w[1] - w[0]) / self.dx;
            s2 += g * g;
            pairs += 1;
        }
        ProfileStats {
            defined: m.defined,
            ra: m.sa,
            rq: m.sq,
            rp: m.sp,
            rv: m.sv,
            rz: m.sz,
            rsk: m.ssk,
            rku: m.sku,
            rdq: if pairs > 0 { (s2 / pairs as f64).sqrt() } else { 0.0 },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_levelling_removes_a_tilt_exactly_and_quadratic_a_bow() {
        let line = Profile::new(Array1::from_iter((0..50).map(|i| 2e-6 + 1e-3 * i as f64 * 1e-6)), 1e-6).unwrap();
        assert!(line.level(Level::Plane).unwrap().heights().iter().all(|v| v.abs() < 1e-18));
        let bow = Profile::new(Array1::from_iter((0..50).map(|i| ((i as f64 - 20.0) * 1e-7).powi(2))), 1e-6).unwrap();
        assert!(bow.level(Level::Plane).unwrap().stats().rq > 1e-12);
        assert!(bow.level(Level::Quadratic).unwrap().heights().iter().all(|v| v.abs() < 1e-20));
    }

    #[test]
    fn parameters_of_a_sine_profile_are_its_closed_forms() {
        // h = A sin(2 pi x / L) over whole periods: Rq = A / sqrt 2, Ra = 2 A / pi,
        // Rp = Rv = A, Rku = 3/2, Rdq = A (2 pi / L) / sqrt 2 (to the forward difference).
        let (a, n, periods) = (1e-6, 4000, 4.0);
        let dx = 1e-7;
        let l = n as f64 * dx / periods;
        let h = Array1::from_iter((0..n).map(|i| a * (2.0 * std::f64::consts::PI * i as f64 * dx / l).sin()));
        let s = Profile::new(h, dx).unwrap().stats();
        assert!((s.rq / (a / 2f64.sqrt()) - 1.0).abs() < 1e-9, "{s:?}");
        // Ra of the sampled sine is the integral to O((k dx)^2).
        assert!((s.ra / (2.0 * a / std::f64::consts::PI) - 1.0).abs() < 1e-5, "{s:?}");
        assert!(
            (s.rp / a - 1.0).abs() < 1e-6 && (s.rv / a - 1.0).abs() < 1e-6 && (s.rz / (2.0 * a) - 1.0).abs() < 1e-6
        );
        assert!((s.rku - 1.5).abs() < 1e-6 && s.rsk.abs() < 1e-9);
        // Each forward difference is A (2 sin(k dx / 2) / dx) cos(k (i + 1/2) dx),
        // i = 0..n-2: Rdq is the rms of those (the last difference is missing).
        let k = 2.0 * std::f64::consts::PI / l;
        let amplitude = a * 2.0 * (k * dx / 2.0).sin() / dx;
        let mean_cos2 = (0..n - 1).map(|i| (k * (i as f64 + 0.5) * dx).cos().powi(2)).sum::<f64>() / (n - 1) as f64;
        assert!((s.rdq / (amplitude * mean_cos2.sqrt()) - 1.0).abs() < 1e-12, "{s:?}");
        // Which is the closed form A k / sqrt 2 to 1 / n.
        assert!((s.rdq / (a * k / 2f64.sqrt()) - 1.0).abs() < 1.0 / n as f64, "{s:?}");
    }

    #[test]
    fn undefined_points_are_skipped_in_levelling_and_parameters() {
        let mut h = Array1::from_iter((0..10).map(|i| i as f64));
        h[3] = f64::NAN;
        let p = Profile::new(h, 1.0).unwrap();
        assert_eq!(p.undefined_points(), 1);
        let l = p.level(Level::Plane).unwrap();
        assert!(l.heights()[3].is_nan());
        let s = p.stats();
        assert_eq!(s.defined, 9);
        assert!((s.rdq - 1.0).abs() < 1e-15);
    }

    #[test]
    fn bad_profiles_are_refused() {
        assert!(matches!(Profile::new(Array1::zeros(1), 1.0), Err(SurfaceError::TooSmall { .. })));
        assert!(matches!(Profile::new(Array1::zeros(3), 0.0), Err(SurfaceError::BadPixelSize(_))));
        assert!(matches!(Profile::new(Array1::from_elem(3, f64::NAN), 1.0), Err(SurfaceError::NoData(3))));
        assert!(matches!(
            Profile::new(Array1::from_vec(vec![0.0, f64::INFINITY]), 1.0),
            Err(SurfaceError::Infinite { row: 0, col: 1 })
        ));
    }
}
