//! The stresses of a unit surface pressure, in real space for one
//! rectangular cell (the non-periodic kernels) and in Fourier space for one
//! wave (the periodic transfer functions).
//!
//! Sign convention: tension positive, `z` the depth into the body (m), a
//! pressure `p > 0` pushes into the surface, so `sigma_zz(z = 0) = -p`.
//!
//! **One cell** (Love 1929; Johnson, *Contact Mechanics*, eqs. 3.18-3.20).
//! With Boussinesq's potentials `psi = (1/2 pi) int p / rho` and
//! `phi = ((1 - 2 nu)/2 pi) int p ln(rho + z)` (`rho` the distance from the
//! loaded point), the stresses are
//!
//! ```text
//! s_xx = 2 nu psi_z - z psi_xx - phi_xx     s_xy = -z psi_xy - phi_xy
//! s_yy = 2 nu psi_z - z psi_yy - phi_yy     s_xz = -z psi_xz
//! s_zz = psi_z - z psi_zz                   s_yz = -z psi_yz
//! ```
//!
//! For a uniform unit pressure on the cell `|x'| <= a, |y'| <= b`, each
//! stress is the four-corner sum `S(x+a, y+b) - S(x-a, y+b) - S(x+a, y-b) +
//! S(x-a, y-b)` of a corner function `S(X, Y; z)`, found by integrating the
//! potentials' derivatives twice (`r = sqrt(X^2 + Y^2 + z^2)`,
//! `A = atan(XY / (z r))`):
//!
//! ```text
//! S_xx = -(zX / (r (Y + r)) + 2 nu A + (1 - 2 nu) atan(XY (r - z) / (X^2 r + z Y^2))) / 2 pi
//! S_yy = -(zY / (r (X + r)) + 2 nu A + (1 - 2 nu) atan(XY (r - z) / (Y^2 r + z X^2))) / 2 pi
//! S_zz = -(A + z XY (X^2 + Y^2 + 2 z^2) / (r (X^2 + z^2)(Y^2 + z^2))) / 2 pi
//! S_xz = -z^2 / (r (Y + r)) / 2 pi
//! S_yz = -z^2 / (r (X + r)) / 2 pi
//! S_xy = -(z / r + (1 - 2 nu) ln(r + z)) / 2 pi
//! ```
//!
//! (terms of `X` alone or `Y` alone cancel in the sum and are left out).
//! They agree with a numerical quadrature of Boussinesq's point-load
//! stresses to round-off; the tests check the far field and Hertz.
//!
//! **One wave** `p = P exp(i (kx x + ky y))`, `q = |k|`: the Papkovich-Neuber
//! solution with the surface shear free gives `sigma = T(k, z) P exp(i k.x)`,
//!
//! ```text
//! T_xx = (kx^2 (2 nu - 1 + qz) - 2 nu q^2) e^(-qz) / q^2     T_zz = -(1 + qz) e^(-qz)
//! T_yy = (ky^2 (2 nu - 1 + qz) - 2 nu q^2) e^(-qz) / q^2     T_xz = i kx z e^(-qz)
//! T_xy = kx ky (2 nu - 1 + qz) e^(-qz) / q^2                 T_yz = i ky z e^(-qz)
//! ```
//!
//! and for the mean pressure (`q = 0`) the limit of a uniform load on a
//! region far wider than the depth: `T_zz = -1`, `T_xx = T_yy = -(1 + 2
//! nu)/2`, no shear (the direction average of the `q -> 0` limits, as under
//! the centre of a wide uniformly loaded disc).

use std::f64::consts::PI;

use rustfft::num_complex::Complex64;

/// The six stress components, in the order the module's arrays keep them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    /// `sigma_xx`.
    Xx,
    /// `sigma_yy`.
    Yy,
    /// `sigma_zz`.
    Zz,
    /// `sigma_yz`.
    Yz,
    /// `sigma_xz`.
    Xz,
    /// `sigma_xy`.
    Xy,
}

impl Component {
    /// Whether the cell's stress flips sign when `x` does (`s`) and when
    /// `y` does: the shear stresses with `x` or `y` in their indices are odd
    /// in that coordinate.
    pub fn parity(self) -> (f64, f64) {
        match self {
            Component::Xx | Component::Yy | Component::Zz => (1.0, 1.0),
            Component::Xz => (-1.0, 1.0),
            Component::Yz => (1.0, -1.0),
            Component::Xy => (-1.0, -1.0),
        }
    }
}

/// `a + sqrt(a^2 + c2)` for `c2 >= 0` without the cancellation of a large
/// negative `a`: `c2 / (r - a)` there.
fn plus_hypotenuse(a: f64, r: f64, c2: f64) -> f64 {
    if a >= 0.0 { a + r } else { c2 / (r - a) }
}

/// The corner function `S(X, Y; z)` of `component` (module docs), for the
/// corner offsets `x`, `y` (m), depth `z > 0` (m) and Poisson's ratio `nu`;
/// its four-corner sum is the stress (Pa) of a unit pressure (1 Pa) on the
/// cell.
pub fn corner(component: Component, x: f64, y: f64, z: f64, nu: f64) -> f64 {
    corner_pair((component, component), x, y, z, nu).0
}

/// The corner functions of two components at once, their common terms
/// (the distance `r`, `A`) computed once.
pub fn corner_pair(pair: (Component, Component), x: f64, y: f64, z: f64, nu: f64) -> (f64, f64) {
    let (x2, y2, z2) = (x * x, y * y, z * z);
    let r = (x2 + y2 + z2).sqrt();
    // r - z without cancellation when z dominates.
    let r_minus_z = (x2 + y2) / (r + z);
    let value = |c: Component, a: &dyn Fn() -> f64| -> f64 {
        let s = match c {
            Component::Xx => {
                z * x / (r * plus_hypotenuse(y, r, x2 + z2))
                    + 2.0 * nu * a()
                    + (1.0 - 2.0 * nu) * (x * y * r_minus_z / (x2 * r + z * y2)).atan()
            }
            Component::Yy => {
                z * y / (r * plus_hypotenuse(x, r, y2 + z2))
                    + 2.0 * nu * a()
                    + (1.0 - 2.0 * nu) * (x * y * r_minus_z / (y2 * r + z * x2)).atan()
            }
            Component::Zz => a() + z * x * y * (x2 + y2 + 2.0 * z2) / (r * (x2 + z2) * (y2 + z2)),
            Component::Xz => z2 / (r * plus_hypotenuse(y, r, x2 + z2)),
            Component::Yz => z2 / (r * plus_hypotenuse(x, r, y2 + z2)),
            Component::Xy => z / r + (1.0 - 2.0 * nu) * (r + z).ln(),
        };
        -s / (2.0 * PI)
    };
    let shared = std::cell::OnceCell::new();
    let a = || *shared.get_or_init(|| (x * y / (z * r)).atan());
    (value(pair.0, &a), value(pair.1, &a))
}

/// Stress (Pa) at `(x, y, z)` (m, `z > 0` the depth) of a unit pressure
/// (1 Pa) on the rectangle `|x'| <= dx/2, |y'| <= dy/2` of the surface.
pub fn cell(component: Component, x: f64, y: f64, z: f64, dx: f64, dy: f64, nu: f64) -> f64 {
    let (a, b) = (0.5 * dx, 0.5 * dy);
    let s = |x, y| corner(component, x, y, z, nu);
    s(x + a, y + b) - s(x - a, y + b) - s(x + a, y - b) + s(x - a, y - b)
}

/// The transfer functions `T(k, z)` (module docs) of one wave vector at one
/// depth, with the exponential and the bending factor computed once for
/// all components.
pub struct Wave {
    kx: f64,
    ky: f64,
    odd_x: f64,
    odd_y: f64,
    q2: f64,
    qz: f64,
    e: f64,
    z: f64,
    nu: f64,
}

impl Wave {
    /// The wave vector `(kx, ky)` (rad/m) at depth `z` (m) with Poisson's
    /// ratio `nu`. `odd` are the wave numbers for the terms odd in `kx` and
    /// `ky`: a Nyquist mode passes 0 there, as its odd part has no real
    /// counterpart on the grid.
    pub fn new(k: (f64, f64), odd: (f64, f64), z: f64, nu: f64) -> Self {
        let q = k.0.hypot(k.1);
        Self::with_decay(k, odd, z, nu, (-q * z).exp())
    }

    /// As [`Wave::new`], with the decay `exp(-|k| z)` computed by the
    /// caller (once for several components).
    pub fn with_decay(k: (f64, f64), odd: (f64, f64), z: f64, nu: f64, decay: f64) -> Self {
        let q2 = k.0 * k.0 + k.1 * k.1;
        Wave { kx: k.0, ky: k.1, odd_x: odd.0, odd_y: odd.1, q2, qz: q2.sqrt() * z, e: decay, z, nu }
    }

    /// `T` of `component`.
    pub fn stress(&self, component: Component) -> Complex64 {
        let Wave { kx, ky, odd_x, odd_y, q2, qz, e, z, nu } = *self;
        if q2 == 0.0 {
            let lateral = -(1.0 + 2.0 * nu) / 2.0;
            let value = match component {
                Component::Xx | Component::Yy => lateral,
                Component::Zz => -1.0,
                Component::Yz | Component::Xz | Component::Xy => 0.0,
            };
            return Complex64::new(value, 0.0);
        }
        let bend = 2.0 * nu - 1.0 + qz;
        match component {
            Component::Xx => Complex64::new((kx * kx * bend - 2.0 * nu * q2) * e / q2, 0.0),
            Component::Yy => Complex64::new((ky * ky * bend - 2.0 * nu * q2) * e / q2, 0.0),
            Component::Zz => Complex64::new(-(1.0 + qz) * e, 0.0),
            Component::Xz => Complex64::new(0.0, odd_x * z * e),
            Component::Yz => Complex64::new(0.0, odd_y * z * e),
            Component::Xy => Complex64::new(odd_x * odd_y * bend * e / q2, 0.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: [Component; 6] =
        [Component::Xx, Component::Yy, Component::Zz, Component::Yz, Component::Xz, Component::Xy];

    /// Boussinesq's stresses (Pa) of a unit force (1 N) pushing at the
    /// origin (Johnson eq. 3.102 in Cartesian form).
    fn point_force(c: Component, x: f64, y: f64, z: f64, nu: f64) -> f64 {
        let r2 = x * x + y * y;
        let rho = (r2 + z * z).sqrt();
        let k = 1.0 / (2.0 * PI);
        let r5 = rho.powi(5);
        match c {
            Component::Zz => -3.0 * k * z.powi(3) / r5,
            Component::Xz => -3.0 * k * x * z * z / r5,
            Component::Yz => -3.0 * k * y * z * z / r5,
            Component::Xx | Component::Yy | Component::Xy => {
                // From the potentials psi = k / rho, phi = (1 - 2 nu) k ln(rho + z).
                let s = rho + z;
                let psi_z = -k * z / rho.powi(3);
                let a = if c == Component::Yy { y } else { x };
                match c {
                    Component::Xy => {
                        let psi_xy = 3.0 * k * x * y / r5;
                        let phi_xy = (1.0 - 2.0 * nu) * k * (-x * y * (2.0 * rho + z) / (rho.powi(3) * s * s));
                        -z * psi_xy - phi_xy
                    }
                    _ => {
                        let psi_aa = k * (3.0 * a * a / r5 - 1.0 / rho.powi(3));
                        let phi_aa =
                            (1.0 - 2.0 * nu) * k * (1.0 / (rho * s) - a * a * (2.0 * rho + z) / (rho.powi(3) * s * s));
                        2.0 * nu * psi_z - z * psi_aa - phi_aa
                    }
                }
            }
        }
    }

    #[test]
    fn far_from_the_cell_its_stresses_are_those_of_a_point_force() {
        // A 1 m^2 cell under 1 Pa carries 1 N; at 20 cell widths the
        // difference is of order (cell / distance)^2.
        let nu = 0.3;
        for (x, y, z) in [(0.0, 0.0, 20.0), (12.0, -7.0, 15.0), (-9.0, 14.0, 25.0), (30.0, 5.0, 10.0)] {
            for c in ALL {
                let near = cell(c, x, y, z, 1.0, 1.0, nu);
                let far = point_force(c, x, y, z, nu);
                let scale = point_force(Component::Zz, 0.0, 0.0, (x * x + y * y + z * z).sqrt(), nu).abs();
                assert!((near - far).abs() < 2e-3 * scale, "{c:?} at ({x}, {y}, {z}): {near} against {far}");
            }
        }
    }

    #[test]
    fn just_below_a_cell_its_pressure_is_carried_straight_down() {
        // At a depth far smaller than the cell, the cell is a wide uniform
        // load: sigma_zz = -1, the lateral stresses -(1 + 2 nu)/2, no shear
        // (the limit the periodic mean takes too).
        let nu = 0.25;
        let z = 1e-4;
        assert!((cell(Component::Zz, 0.0, 0.0, z, 1.0, 1.0, nu) + 1.0).abs() < 1e-3);
        for c in [Component::Xx, Component::Yy] {
            let s = cell(c, 0.0, 0.0, z, 1.0, 1.0, nu);
            assert!((s + (1.0 + 2.0 * nu) / 2.0).abs() < 1e-3, "{c:?}: {s}");
        }
        for c in [Component::Xz, Component::Yz, Component::Xy] {
            assert!(cell(c, 0.0, 0.0, z, 1.0, 1.0, nu).abs() < 1e-3);
        }
    }

    #[test]
    fn the_corner_sums_keep_their_digits_far_along_a_negative_axis() {
        // Far along a negative axis `Y + r` computed as written loses nine
        // digits (an error of about 1e-9 of the unit pressure in the corner
        // sum); the rewritten form keeps the sum at round-off of the corner
        // values, which are of order one.
        for (x, y, z) in [(0.5, -4000.0, 3.0), (-3000.0, 0.5, 2.0)] {
            for c in [Component::Xx, Component::Yy, Component::Xz, Component::Yz] {
                let near = cell(c, x, y, z, 1.0, 1.0, 0.3);
                let far = point_force(c, x, y, z, 0.3);
                assert!((near - far).abs() < 1e-13, "{c:?}: {near} against {far}");
            }
        }
    }

    #[test]
    fn a_pair_of_corner_functions_is_two_corner_functions() {
        for (a, b) in [(Component::Xx, Component::Yy), (Component::Zz, Component::Xy), (Component::Xz, Component::Yz)] {
            for (x, y, z) in [(0.3, -1.2, 0.7), (-4.0, 2.5, 0.1), (12.0, 30.0, 5.0)] {
                let (va, vb) = corner_pair((a, b), x, y, z, 0.27);
                assert_eq!((va, vb), (corner(a, x, y, z, 0.27), corner(b, x, y, z, 0.27)), "{a:?} {b:?}");
            }
        }
    }

    #[test]
    fn a_cell_is_symmetric_as_its_component_says() {
        for c in ALL {
            let (sx, sy) = c.parity();
            let s = cell(c, 1.3, 0.7, 0.9, 1.0, 2.0, 0.3);
            assert!((cell(c, -1.3, 0.7, 0.9, 1.0, 2.0, 0.3) - sx * s).abs() < 1e-14, "{c:?}");
            assert!((cell(c, 1.3, -0.7, 0.9, 1.0, 2.0, 0.3) - sy * s).abs() < 1e-14, "{c:?}");
        }
    }

    #[test]
    fn a_plane_strain_wave_has_the_airy_stresses() {
        // ky = 0: sigma_xx = -(1 - kz) e^(-kz), sigma_zz = -(1 + kz) e^(-kz),
        // sigma_yy = nu (sigma_xx + sigma_zz) = -2 nu e^(-kz).
        let (k, z, nu): (f64, f64, f64) = (3.0, 0.4, 0.3);
        let e = (-k * z).exp();
        let wave = Wave::new((k, 0.0), (k, 0.0), z, nu);
        let t = |c| wave.stress(c);
        assert!((t(Component::Xx).re + (1.0 - k * z) * e).abs() < 1e-15);
        assert!((t(Component::Zz).re + (1.0 + k * z) * e).abs() < 1e-15);
        assert!((t(Component::Yy).re + 2.0 * nu * e).abs() < 1e-15);
        assert!((t(Component::Xz).im - k * z * e).abs() < 1e-15);
        assert_eq!(t(Component::Xy), Complex64::new(0.0, 0.0));
    }
}
