//! Reference solutions of axisymmetric frictionless contact, for checking
//! the solver: Hertz in closed form, and any axisymmetric profile by
//! Sneddon's integrals (Sneddon 1965; Johnson, Contact Mechanics, 5.8),
//! evaluated by quadrature, which covers the rounded cone and the rounded
//! flat punch of the paper's figures.
//!
//! For a rigid profile `f(r)` (the gap before loading, `f(0) = 0`) pressed
//! into the composite half-space of modulus `E*` with contact radius `a`:
//!
//! * `J(t) = integral_0^{pi/2} f'(t sin phi) dphi`;
//! * approach `d = a J(a)` (the pressure vanishes smoothly at `r = a`);
//! * load `W = 2 E* (d a - integral_0^a t J(t) dt)`;
//! * pressure `p(r) = (E*/pi) integral_r^a h(t) / sqrt(t^2 - r^2) dt` with
//!   `h(t) = d/dt (t J(t)) = integral_0^{pi/2} [f'(t s) + t s f''(t s)] dphi`,
//!   `s = sin phi`.

pub mod figures;

use std::f64::consts::PI;

/// An axisymmetric profile `f(r)` (m) with its first two derivatives.
pub trait Profile: Sync {
    /// `f(r)` (m), `f(0) = 0`, the gap before loading.
    fn height(&self, r: f64) -> f64;
    /// `f'(r)`.
    fn slope(&self, r: f64) -> f64;
    /// `f''(r)` (1/m).
    fn curvature(&self, r: f64) -> f64;
}

/// A sphere of radius `radius` (m) as the paraboloid `r^2 / (2R)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// Radius (m).
    pub radius: f64,
}

impl Profile for Sphere {
    fn height(&self, r: f64) -> f64 {
        r * r / (2.0 * self.radius)
    }
    fn slope(&self, r: f64) -> f64 {
        r / self.radius
    }
    fn curvature(&self, _r: f64) -> f64 {
        1.0 / self.radius
    }
}

/// A cone of surface slope `slope` (`tan` of the angle between its surface
/// and the plane) whose tip is rounded by a sphere of radius `tip_radius`,
/// tangent at `r = b = R slope`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoundedCone {
    /// Surface slope of the cone.
    pub slope: f64,
    /// Radius of the tip (m).
    pub tip_radius: f64,
}

impl RoundedCone {
    fn b(&self) -> f64 {
        self.tip_radius * self.slope
    }
}

impl Profile for RoundedCone {
    fn height(&self, r: f64) -> f64 {
        let b = self.b();
        if r <= b { r * r / (2.0 * self.tip_radius) } else { b * b / (2.0 * self.tip_radius) + self.slope * (r - b) }
    }
    fn slope(&self, r: f64) -> f64 {
        if r <= self.b() { r / self.tip_radius } else { self.slope }
    }
    fn curvature(&self, r: f64) -> f64 {
        if r <= self.b() { 1.0 / self.tip_radius } else { 0.0 }
    }
}

/// A flat-ended circular punch of radius `flat_radius` whose edge is rounded
/// with radius `edge_radius`: `f = 0` for `r <= b`, `(r - b)^2 / (2R)` beyond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoundedPunch {
    /// Radius of the flat end (m).
    pub flat_radius: f64,
    /// Radius of the rounding at its edge (m).
    pub edge_radius: f64,
}

impl Profile for RoundedPunch {
    fn height(&self, r: f64) -> f64 {
        let e = (r - self.flat_radius).max(0.0);
        e * e / (2.0 * self.edge_radius)
    }
    fn slope(&self, r: f64) -> f64 {
        (r - self.flat_radius).max(0.0) / self.edge_radius
    }
    fn curvature(&self, r: f64) -> f64 {
        if r > self.flat_radius { 1.0 / self.edge_radius } else { 0.0 }
    }
}

/// Composite Simpson's rule with `n` (even) intervals on `[a, b]`.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let n = n + n % 2;
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for k in 1..n {
        s += f(a + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

const PHI: usize = 800;
const RADIAL: usize = 1600;

/// The elastic solution of an axisymmetric profile at one load.
#[derive(Clone, Debug)]
pub struct Axisymmetric<'a, P: Profile> {
    profile: &'a P,
    /// Composite contact modulus (Pa).
    pub modulus: f64,
    /// Contact radius (m).
    pub contact_radius: f64,
    /// Rigid approach (m).
    pub approach: f64,
    /// Load (N).
    pub load: f64,
}

fn j(profile: &impl Profile, t: f64) -> f64 {
    simpson(|phi| profile.slope(t * phi.sin()), 0.0, PI / 2.0, PHI)
}

fn load_at(profile: &impl Profile, modulus: f64, a: f64) -> (f64, f64) {
    let d = a * j(profile, a);
    let w = 2.0 * modulus * (d * a - simpson(|t| t * j(profile, t), 0.0, a, RADIAL));
    (w, d)
}

impl<'a, P: Profile> Axisymmetric<'a, P> {
    /// Solves for the contact radius that carries `load` (N), by bisection
    /// on `a` in `(0, a_max]` (m).
    pub fn at_load(profile: &'a P, modulus: f64, load: f64, a_max: f64) -> Self {
        let (mut lo, mut hi) = (0.0, a_max);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if load_at(profile, modulus, mid).0 < load {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let a = 0.5 * (lo + hi);
        let (w, d) = load_at(profile, modulus, a);
        Axisymmetric { profile, modulus, contact_radius: a, approach: d, load: w }
    }

    /// The contact pressure (Pa) at radius `r` (m); 0 outside the contact.
    pub fn pressure(&self, r: f64) -> f64 {
        let (a, r) = (self.contact_radius, r.abs());
        if r >= a {
            return 0.0;
        }
        let h = |t: f64| {
            simpson(
                |phi| {
                    let s = phi.sin();
                    self.profile.slope(t * s) + t * s * self.profile.curvature(t * s)
                },
                0.0,
                PI / 2.0,
                PHI / 4,
            )
        };
        let top = (a * a - r * r).sqrt();
        // h(t) / t has a finite limit at t -> 0 (r = 0): take it just off zero.
        let tiny = 1e-9 * a;
        self.modulus / PI
            * simpson(
                |s| {
                    let t = (r * r + s * s).sqrt().max(tiny);
                    h(t) / t
                },
                0.0,
                top,
                RADIAL / 4,
            )
    }
}

/// Hertz contact of a sphere of radius `radius` (m) at load `load` (N):
/// contact radius `a = (3 W R / 4 E*)^(1/3)` and peak pressure
/// `p0 = 3 W / (2 pi a^2)`.
pub fn hertz(radius: f64, modulus: f64, load: f64) -> (f64, f64) {
    let a = (3.0 * load * radius / (4.0 * modulus)).cbrt();
    (a, 3.0 * load / (2.0 * PI * a * a))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sneddon_quadrature_reproduces_hertz() {
        let (r, e, w) = (5e-3, 115e9, 3600.0);
        let (a, p0) = hertz(r, e, w);
        let sphere = Sphere { radius: r };
        let s = Axisymmetric::at_load(&sphere, e, w, 10.0 * a);
        assert!((s.contact_radius / a - 1.0).abs() < 1e-6, "{} vs {a}", s.contact_radius);
        assert!((s.approach / (a * a / r) - 1.0).abs() < 1e-6);
        for x in [0.0f64, 0.3, 0.7, 0.95] {
            let exact = p0 * (1.0 - x * x).sqrt();
            assert!((s.pressure(x * a) / p0 - exact / p0).abs() < 1e-5, "r/a = {x}: {} vs {exact}", s.pressure(x * a));
        }
        assert_eq!(s.pressure(1.1 * a), 0.0);
    }

    #[test]
    fn rounded_punch_carries_its_load_and_peaks_near_the_edge() {
        let punch = RoundedPunch { flat_radius: 0.3e-3, edge_radius: 2e-3 };
        let s = Axisymmetric::at_load(&punch, 115e9, 700.0, 2e-3);
        assert!(s.contact_radius > 0.3e-3);
        // The integral of the pressure over the contact is the load.
        let total = simpson(|r| 2.0 * PI * r * s.pressure(r), 0.0, s.contact_radius, 2000);
        assert!((total / 700.0 - 1.0).abs() < 2e-3, "{total}");
        assert!(s.pressure(0.29e-3) > s.pressure(0.0));
    }

    #[test]
    fn sharp_cone_limit_has_the_cone_load() {
        // W = (pi/2) E* tan(beta) a^2 for a sharp cone; a tiny tip changes little.
        let cone = RoundedCone { slope: 0.05, tip_radius: 1e-6 };
        let s = Axisymmetric::at_load(&cone, 100e9, 1000.0, 2e-3);
        let a = (2.0 * 1000.0 / (PI * 100e9 * 0.05)).sqrt();
        assert!((s.contact_radius / a - 1.0).abs() < 1e-3, "{} vs {a}", s.contact_radius);
    }
}
