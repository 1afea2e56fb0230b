//! Carrying the load `sum(p) = target` within the bounds `0 <= p <= cap`.

use rayon::prelude::*;

use super::iteration::{CHUNK, Partial, reduce};

/// Scales the free nodes so that `sum(p) = target` (eq. 16 applied to the
/// free nodes only): capped nodes stay at `cap`, nodes out of contact at 0,
/// free nodes become `min(lambda p, cap)` with `lambda` from Newton's method
/// on this concave piecewise-linear function. When the capped nodes alone
/// carry more than the load, every contact node is scaled down. Returns
/// false, leaving `p` unchanged, when the contact nodes cannot carry the
/// load even at the cap. Used once, on the initial pressure.
pub(super) fn scale_to_load(p: &mut [f64], target: f64, cap: f64) -> bool {
    let (mut n_capped, mut n_free, mut sum_free) = (0usize, 0usize, 0.0);
    for &v in p.iter() {
        if v >= cap {
            n_capped += 1;
        } else if v > 0.0 {
            n_free += 1;
            sum_free += v;
        }
    }
    let carried_by_cap = if n_capped > 0 { cap * n_capped as f64 } else { 0.0 };
    let need = target - carried_by_cap;
    if need <= 0.0 {
        let scale = target / (sum_free + carried_by_cap);
        p.iter_mut().for_each(|v| *v *= scale);
        return true;
    }
    if !(sum_free > 0.0 && (n_free as f64) * cap > need) {
        return false;
    }
    let mut lambda = need / sum_free;
    for _ in 0..64 {
        let (mut carried, mut slope) = (0.0, 0.0);
        for &v in p.iter() {
            if v > 0.0 && v < cap {
                let s = lambda * v;
                if s < cap {
                    carried += s;
                    slope += v;
                } else {
                    carried += cap;
                }
            }
        }
        let rest = need - carried;
        if rest <= need * 1e-15 || slope == 0.0 {
            break;
        }
        lambda += rest / slope;
    }
    for v in p.iter_mut() {
        if *v > 0.0 && *v < cap {
            *v = (lambda * *v).min(cap);
        }
    }
    true
}

/// `(sum clip(base + x, 0, cap), number of nodes strictly inside)`.
fn evaluate(base: &[f64], parts: &mut [Partial], x: f64, cap: f64) -> (f64, usize) {
    base.par_chunks(CHUNK).zip(parts.par_iter_mut()).for_each(|(b, part)| {
        // Most nodes are out of contact and add nothing: branches on them
        // are predicted, and the running sum waits only on contact nodes.
        let mut r = Partial::default();
        for &b in b {
            let v = b + x;
            if v >= cap {
                r.sum += cap;
            } else if v > 0.0 {
                r.sum += v;
                r.count[0] += 1;
            }
        }
        *part = r;
    });
    let r = reduce(parts);
    (r.sum, r.count[0])
}

/// The load shift of a pressure `base` that may break the bounds and the
/// load: the scalar `x` (Pa) with `sum clip(base + x, 0, cap) = target`.
///
/// `x` divided by the CG step is a correction of the rigid approach: nodes
/// come into contact in the order of their gap and leave it in the order of
/// their pressure. The sum is non-decreasing and piecewise linear in `x`;
/// Newton steps are kept inside a bracket, with bisection as the fallback.
/// `at_zero` is the sum and slope at `x = 0`. The largest finite `|base|`
/// bounds the first bracket; it is found (one more pass) only when a Newton
/// step cannot be taken.
pub(super) fn shift_from(base: &[f64], parts: &mut [Partial], target: f64, cap: f64, at_zero: (f64, usize)) -> f64 {
    let tol = 1e-13 * target;
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut x = 0.0;
    let (mut sum, mut slope) = at_zero;
    let mut newton_slope = None;
    // The root lies within one pressure range of 0 (found when first needed).
    let mut reach = None;
    for _ in 0..200 {
        let r = target - sum;
        // Done when the load is met, or when a Newton step stayed on the same
        // linear piece (what is left is round-off).
        if r.abs() <= tol || newton_slope == Some(slope) {
            break;
        }
        if r > 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let newton = if slope > 0 { x + r / slope as f64 } else { f64::NAN };
        if newton > lo && newton < hi {
            x = newton;
            newton_slope = Some(slope);
        } else {
            x = if lo.is_finite() && hi.is_finite() {
                0.5 * (lo + hi)
            } else if r > 0.0 {
                x + *reach.get_or_insert_with(|| pressure_range(base, target, cap))
            } else {
                x - *reach.get_or_insert_with(|| pressure_range(base, target, cap))
            };
            newton_slope = None;
        }
        (sum, slope) = evaluate(base, parts, x, cap);
    }
    x
}

/// A step that brackets the load shift from any point (Pa): the largest
/// finite `|base|`, `cap` and the mean pressure, whichever is largest.
fn pressure_range(base: &[f64], target: f64, cap: f64) -> f64 {
    let span = base
        .par_chunks(CHUNK)
        .map(|b| b.iter().filter(|b| b.is_finite()).fold(0.0f64, |m, &b| m.max(b.abs())))
        .reduce(|| 0.0, f64::max);
    span.max(if cap.is_finite() { cap } else { 0.0 }).max(target / base.len() as f64)
}

/// [`shift_from`] without a first evaluation at hand.
pub(super) fn shift_to_load(base: &[f64], parts: &mut [Partial], target: f64, cap: f64) -> f64 {
    let at_zero = evaluate(base, parts, 0.0, cap);
    shift_from(base, parts, target, cap, at_zero)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parts(n: usize) -> Vec<Partial> {
        vec![Partial::default(); n.div_ceil(CHUNK)]
    }

    #[test]
    fn shift_meets_the_load_within_bounds() {
        let base: Vec<f64> = (0..1000).map(|i| ((i * 7919) % 1000) as f64 - 400.0).collect();
        for (target, cap) in [(1e5, f64::INFINITY), (1e5, 300.0), (2.9e5, 300.0), (10.0, 300.0)] {
            let x = shift_to_load(&base, &mut parts(base.len()), target, cap);
            let sum: f64 = base.iter().map(|b| (b + x).clamp(0.0, cap)).sum();
            assert!((sum / target - 1.0).abs() < 1e-12, "target {target}, cap {cap}: sum {sum}");
        }
    }

    #[test]
    fn shift_brings_in_nodes_in_order_of_their_base() {
        // Too little load on the contact: the least negative bases enter first.
        let base = vec![100.0, -1.0, -2.0, -50.0, -60.0];
        let x = shift_to_load(&base, &mut parts(5), 110.0, 1000.0);
        let p: Vec<f64> = base.iter().map(|b| (b + x).clamp(0.0, 1000.0)).collect();
        assert!(p[1] > 0.0 && p[2] > 0.0 && p[3] == 0.0 && p[4] == 0.0, "{p:?}");
    }

    #[test]
    fn scale_keeps_zeros_and_caps() {
        let mut p = vec![0.0, 1.0, 2.0, 5.0];
        assert!(scale_to_load(&mut p, 12.0, 5.0));
        assert_eq!(p[0], 0.0);
        assert_eq!(p[3], 5.0);
        assert!((p.iter().sum::<f64>() - 12.0).abs() < 1e-12);
        // Cannot be carried by three nodes capped at 5.
        let mut q = vec![0.0, 1.0, 2.0, 5.0];
        assert!(!scale_to_load(&mut q, 16.0, 5.0));
        assert_eq!(q, vec![0.0, 1.0, 2.0, 5.0]);
    }
}
