//! Influence coefficients of the elastic half-space.
//!
//! Two kernels relate the nodal pressures `p` (Pa) to the normal surface
//! deflection `u` (m) of the composite half-space with contact modulus `E*`
//! (Pa), `1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2`:
//!
//! * **non-periodic** (DC-FFT): the deflection at `(x, y)` caused by a uniform
//!   pressure on one rectangular cell of sides `dx` x `dy` centred at the
//!   origin, Love's solution (Johnson, *Contact Mechanics*, eq. 3.25):
//!
//!   `K(x, y) = [F(x+a, y+b) - F(x+a, y-b) - F(x-a, y+b) + F(x-a, y-b)] / (pi E*)`
//!
//!   with `a = dx/2`, `b = dy/2` and the antiderivative of `1/r`,
//!   `F(x, y) = x asinh(y/|x|) + y asinh(x/|y|)` (each term 0 on its axis).
//!   At the centre of a square cell `K = 4 dx ln(1 + sqrt 2) / (pi E*)`; far
//!   away it tends to Boussinesq's `dx dy / (pi E* r)`.
//! * **periodic**: in Fourier space `u_hat(q) = 2 / (E* |q|) p_hat(q)` with
//!   `q = 2 pi (k/Lx, l/Ly)`; the `q = 0` mode is set to zero, so the
//!   deflection has zero mean (the rigid approach absorbs the constant).
//! * **profiles** (a grid of one row): the plane-strain line contact of a
//!   surface that does not vary along y. Periodic, the same kernel
//!   `2 / (E* |q|)` with `q = 2 pi k / Lx`; non-periodic, the deflection of a
//!   uniformly loaded strip ([`strip`]), zero-padded to `2 nx` along x.

use std::f64::consts::PI;

/// `x asinh(y/|x|) + y asinh(x/|y|)`, the antiderivative of `1/sqrt(x^2 + y^2)`
/// in `x` and `y` up to terms that cancel in the four-corner sum (m).
fn love_antiderivative(x: f64, y: f64) -> f64 {
    let mut f = 0.0;
    if x != 0.0 {
        f += x * (y / x.abs()).asinh();
    }
    if y != 0.0 {
        f += y * (x / y.abs()).asinh();
    }
    f
}

/// Deflection (m) at `(x, y)` (m) of the half-space of contact modulus
/// `modulus` (Pa) under a unit pressure (1 Pa) on the rectangle
/// `|x'| <= dx/2, |y'| <= dy/2`: Love's formula, Johnson eq. 3.25.
pub fn love_rectangle(x: f64, y: f64, dx: f64, dy: f64, modulus: f64) -> f64 {
    let a = 0.5 * dx;
    let b = 0.5 * dy;
    let s = love_antiderivative(x + a, y + b) - love_antiderivative(x + a, y - b) - love_antiderivative(x - a, y + b)
        + love_antiderivative(x - a, y - b);
    s / (PI * modulus)
}

/// Deflection (m) at `x` (m) of a plane-strain half-plane of contact
/// modulus `modulus` (Pa) under a unit pressure (1 Pa) on the strip
/// `|x'| <= dx/2` (per unit length along the strip; Johnson, *Contact
/// Mechanics*, ch. 2):
///
/// `u(x) = -(2 / (pi E*)) [G(x + b) - G(x - b)]`, `G(t) = t ln(|t| / c)`,
/// `b = dx/2`.
///
/// The half-plane's deflection is defined up to a constant: it is measured
/// here from a datum at the distance `datum` (`c`, m), where a distant load
/// deflects the surface by zero; a rigid approach absorbs any other choice.
pub fn strip(x: f64, dx: f64, modulus: f64, datum: f64) -> f64 {
    let g = |t: f64| if t == 0.0 { 0.0 } else { t * (t.abs() / datum).ln() };
    let b = 0.5 * dx;
    -2.0 * (g(x + b) - g(x - b)) / (PI * modulus)
}

/// Signed index on a wrapped FFT axis of length `n`: `i` for `i <= n/2`,
/// `i - n` above, so that index `n - i` stands for `-i`.
pub fn wrapped(i: usize, n: usize) -> isize {
    if i <= n / 2 { i as isize } else { i as isize - n as isize }
}

/// Periodic kernel `2 / (E* |q|)` (m/Pa per unit wave amplitude) for the
/// Fourier mode `(k, l)` of an `nx` x `ny` grid of physical size `lx` x `ly`
/// (m); `k` and `l` are FFT indices. The `q = 0` mode gives 0.
pub fn periodic_fourier(k: usize, l: usize, nx: usize, ny: usize, lx: f64, ly: f64, modulus: f64) -> f64 {
    let qx = 2.0 * PI * wrapped(k, nx) as f64 / lx;
    let qy = 2.0 * PI * wrapped(l, ny) as f64 / ly;
    let q = qx.hypot(qy);
    if q == 0.0 { 0.0 } else { 2.0 / (modulus * q) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_coefficient_of_square_cell_matches_closed_form() {
        let dx = 1e-6;
        let e = 1e11;
        let expect = 4.0 * dx * (1.0 + 2f64.sqrt()).ln() / (PI * e);
        let got = love_rectangle(0.0, 0.0, dx, dx, e);
        assert!((got / expect - 1.0).abs() < 1e-14, "{got} vs {expect}");
    }

    #[test]
    fn far_field_tends_to_boussinesq_point_load() {
        let (dx, dy, e) = (1e-6, 2e-6, 1e11);
        for &(x, y) in &[(300e-6, 0.0), (0.0, 250e-6), (200e-6, 180e-6)] {
            let r: f64 = f64::hypot(x, y);
            let boussinesq = dx * dy / (PI * e * r);
            let got = love_rectangle(x, y, dx, dy, e);
            // Next term of the multipole expansion is O((dx/r)^2).
            assert!((got / boussinesq - 1.0).abs() < 1e-4, "{got} vs {boussinesq}");
        }
    }

    #[test]
    fn love_kernel_is_even_in_both_axes() {
        let (dx, dy, e) = (1.0, 1.5, 1.0);
        for &(x, y) in &[(0.3, 0.7), (2.0, 5.0), (7.0, 0.0)] {
            let k = love_rectangle(x, y, dx, dy, e);
            for (sx, sy) in [(-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
                let m = love_rectangle(sx * x, sy * y, dx, dy, e);
                assert!((k - m).abs() <= 1e-15 * k.abs());
            }
        }
    }

    #[test]
    fn wrapped_index_maps_upper_half_to_negative() {
        assert_eq!(wrapped(0, 8), 0);
        assert_eq!(wrapped(4, 8), 4);
        assert_eq!(wrapped(5, 8), -3);
        assert_eq!(wrapped(3, 7), 3);
        assert_eq!(wrapped(4, 7), -3);
    }

    #[test]
    fn periodic_kernel_zero_mode_is_zero_and_decays_as_one_over_q() {
        let (n, l, e) = (16, 1e-3, 2e11);
        assert_eq!(periodic_fourier(0, 0, n, n, l, l, e), 0.0);
        let k1 = periodic_fourier(1, 0, n, n, l, l, e);
        let k2 = periodic_fourier(2, 0, n, n, l, l, e);
        assert!((k1 / k2 - 2.0).abs() < 1e-14);
        let expect = 2.0 / (e * 2.0 * PI / l);
        assert!((k1 / expect - 1.0).abs() < 1e-14);
        // Negative frequencies wrap: index n-1 is -1.
        assert_eq!(periodic_fourier(0, n - 1, n, n, l, l, e), periodic_fourier(0, 1, n, n, l, l, e));
    }
}
