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

/// Adds one node's load `clip(v, 0, cap)` to `sum`, and counts it in
/// `inside` when strictly inside the bounds. Most nodes are out of contact
/// and add nothing: branches on them are predicted, and the running sum
/// waits only on contact nodes.
#[inline]
fn add_clipped(v: f64, cap: f64, sum: &mut f64, inside: &mut usize) {
    if v >= cap {
        *sum += cap;
    } else if v > 0.0 {
        *sum += v;
        *inside += 1;
    }
}

/// The load sum `L(x) = sum clip(b + x, 0, cap)` of a base `b`, prepared
/// for shifts `|x| <= w` in the pass that makes the base, so that Newton's
/// steps within the window need no pass over the nodes. A node at least `w`
/// below zero adds nothing; one at least `w` above the cap adds `cap`; one
/// more than `w` inside `(0, cap)` adds `b + x`. Only the nodes within `w`
/// of a bound (the edge of the contact and of the plastic zone) are kept in
/// a list, to be clipped at each `x`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Window {
    /// Half-width `w` (Pa); zero covers `x = 0` alone.
    pub w: f64,
    /// `p_max` (Pa).
    pub cap: f64,
}

/// The sums of a [`Window`] over some nodes.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct WindowSums {
    /// `sum b` over the nodes inside (Pa).
    pub inside: f64,
    /// Nodes inside.
    pub n_inside: usize,
    /// Nodes above the cap.
    pub n_top: usize,
    /// A near node found its list full: the window serves `x = 0` only.
    pub overflow: bool,
    /// `sum clip(b, 0, cap)` over the near nodes that found their list full
    /// (Pa), and how many of them are strictly inside: their part of `L(0)`.
    pub spill: f64,
    pub n_spill: usize,
}

impl WindowSums {
    /// The sums of the rows, added in row order.
    pub fn of_rows(rows: &[WindowSums]) -> WindowSums {
        rows.iter().fold(WindowSums::default(), |a, &b| a.merge(b))
    }

    /// The sums of two sets of nodes.
    fn merge(self, o: WindowSums) -> WindowSums {
        WindowSums {
            inside: self.inside + o.inside,
            n_inside: self.n_inside + o.n_inside,
            n_top: self.n_top + o.n_top,
            overflow: self.overflow || o.overflow,
            spill: self.spill + o.spill,
            n_spill: self.n_spill + o.n_spill,
        }
    }
}

impl Window {
    /// Adds a node of base `b` (Pa) to `sums`, or to `near` when within `w`
    /// of a bound. `near` never grows past its capacity (no allocation).
    #[inline]
    pub fn add(&self, b: f64, sums: &mut WindowSums, near: &mut Vec<f64>) {
        let Window { w, cap } = *self;
        if b <= -w {
            // Out of contact whatever the shift: most nodes.
        } else if b >= cap + w {
            sums.n_top += 1;
        } else if b > w && b < cap - w {
            sums.inside += b;
            sums.n_inside += 1;
        } else if near.len() < near.capacity() {
            near.push(b);
        } else {
            sums.overflow = true;
            add_clipped(b, cap, &mut sums.spill, &mut sums.n_spill);
        }
    }
}

/// A [`Window`] with its sums over every node and the near nodes' lists.
pub(super) struct Banded<'a> {
    pub window: Window,
    pub sums: WindowSums,
    pub near: &'a [Vec<f64>],
}

impl Banded<'_> {
    /// Whether the load sum at `x` can be had from the window: at `x = 0`
    /// always, elsewhere within `w` and with no list full.
    fn covers(&self, x: f64) -> bool {
        x == 0.0 || (!self.sums.overflow && x.abs() <= self.window.w)
    }

    /// `L(x)` and the nodes strictly inside at `x`, where [`Banded::covers`].
    fn evaluate(&self, x: f64) -> (f64, usize) {
        let WindowSums { inside, n_inside, n_top, spill, n_spill, .. } = self.sums;
        let cap = self.window.cap;
        let mut sum = inside + n_inside as f64 * x + if n_top > 0 { cap * n_top as f64 } else { 0.0 } + spill;
        let mut count = n_inside + n_spill;
        for &b in self.near.iter().flatten() {
            add_clipped(b + x, cap, &mut sum, &mut count);
        }
        (sum, count)
    }
}

/// `(sum clip(base + x, 0, cap), number of nodes strictly inside)`.
fn evaluate(base: &[f64], parts: &mut [Partial], x: f64, cap: f64) -> (f64, usize) {
    base.par_chunks(CHUNK).zip(parts.par_iter_mut()).for_each(|(b, part)| {
        let mut r = Partial::default();
        for &b in b {
            add_clipped(b + x, cap, &mut r.sum, &mut r.count[0]);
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
/// The largest finite `|base|` bounds the first bracket; it is found (one
/// more pass) only when a Newton step cannot be taken. Points within
/// `banded`'s window (always `x = 0`) are evaluated from it, the others by
/// a pass over `base`.
pub(super) fn shift_from(base: &[f64], parts: &mut [Partial], target: f64, banded: &Banded) -> f64 {
    let cap = banded.window.cap;
    let at = |x: f64, parts: &mut [Partial]| {
        if banded.covers(x) { banded.evaluate(x) } else { evaluate(base, parts, x, cap) }
    };
    let tol = 1e-13 * target;
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut x = 0.0;
    let (mut sum, mut slope) = at(0.0, parts);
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
        (sum, slope) = at(x, parts);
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

/// [`shift_from`] of a base whose load sums are not prepared: every point
/// but `x = 0` is a pass over `base`.
pub(super) fn shift_to_load(base: &[f64], parts: &mut [Partial], target: f64, cap: f64) -> f64 {
    let window = Window { w: 0.0, cap };
    let mut sums = WindowSums::default();
    let mut none = Vec::new();
    for &b in base {
        window.add(b, &mut sums, &mut none);
    }
    shift_from(base, parts, target, &Banded { window, sums, near: &[] })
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

    /// The window of `base` (half-width `w`) with lists of `capacity` nodes.
    fn banded_sums(base: &[f64], w: f64, cap: f64, capacity: usize) -> (Window, WindowSums, Vec<Vec<f64>>) {
        let window = Window { w, cap };
        let mut near = vec![Vec::with_capacity(capacity), Vec::with_capacity(capacity)];
        let mut rows = [WindowSums::default(); 2];
        let half = base.len() / 2;
        for (i, &b) in base.iter().enumerate() {
            window.add(b, &mut rows[i / half.max(1) % 2], &mut near[i / half.max(1) % 2]);
        }
        (window, WindowSums::of_rows(&rows), near)
    }

    #[test]
    fn window_gives_the_load_sum_of_a_pass_for_shifts_within_it() {
        let base: Vec<f64> = (0..2000).map(|i| ((i * 7919) % 2000) as f64 - 700.0).collect();
        for cap in [f64::INFINITY, 300.0, 50.0] {
            let w = 40.0;
            let (window, sums, near) = banded_sums(&base, w, cap, 2000);
            let banded = Banded { window, sums, near: &near };
            assert!(!sums.overflow);
            for x in [-40.0, -39.5, -3.0, 0.0, 0.25, 17.0, 40.0] {
                assert!(banded.covers(x));
                let (sum, inside) = banded.evaluate(x);
                let (want, want_inside) = evaluate(&base, &mut parts(base.len()), x, cap);
                assert_eq!(inside, want_inside, "cap {cap}, x {x}");
                assert!((sum - want).abs() <= 1e-12 * want.abs(), "cap {cap}, x {x}: {sum} against {want}");
            }
            assert!(!banded.covers(40.5) && !banded.covers(-41.0));
        }
    }

    #[test]
    fn window_with_full_lists_serves_only_a_zero_shift_and_the_load_is_still_met() {
        let base: Vec<f64> = (0..1000).map(|i| ((i * 7919) % 1000) as f64 - 400.0).collect();
        let (window, sums, near) = banded_sums(&base, 100.0, 300.0, 3);
        assert!(sums.overflow && near.iter().all(|v| v.len() == v.capacity()));
        let banded = Banded { window, sums, near: &near };
        // The nodes that found their list full still count at x = 0.
        assert!(banded.covers(0.0) && !banded.covers(1.0) && !banded.covers(-1.0));
        let (sum, inside) = banded.evaluate(0.0);
        let (want, want_inside) = evaluate(&base, &mut parts(base.len()), 0.0, 300.0);
        assert_eq!(inside, want_inside);
        assert!((sum - want).abs() <= 1e-12 * want, "{sum} against {want}");
        let x = shift_from(&base, &mut parts(base.len()), 1e5, &banded);
        let sum: f64 = base.iter().map(|b| (b + x).clamp(0.0, 300.0)).sum();
        assert!((sum / 1e5 - 1.0).abs() < 1e-12, "sum {sum}");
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
