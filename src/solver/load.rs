//! Carrying the load: the pressure sum `sum p = W / Delta` met within the
//! bounds `0 <= p <= p_max` (step 8 of docs/algorithm.md, eqs. (14)-(16)).
//!
//! The projection of an iteration is `p = clip(p~ + x, 0, p_max)`, `p~` the
//! trial pressure; the load shift `x` (Pa) is the root of the load sum
//! `L(x) = sum clip(p~ + x, 0, p_max)` minus the pressure sum. `L` is
//! non-decreasing and piecewise linear; its slope is the number of nodes
//! strictly inside the bounds.

use rayon::prelude::*;

use super::nodes::{CHUNK, Tally, ordered_sum};

/// Scales the free nodes so that `sum(p) = pressure_sum` (eq. 16 applied to
/// the free nodes only): capped nodes stay at `cap`, nodes out of contact at
/// 0, free nodes become `min(lambda p, cap)` with `lambda` from Newton's
/// method on this concave piecewise-linear function. When the capped nodes
/// alone carry more than the load, every contact node is scaled down.
/// Returns false, leaving `p` unchanged, when the contact nodes cannot carry
/// the load even at the cap. Used once, on the initial pressure.
pub(super) fn scale_to_load(p: &mut [f64], pressure_sum: f64, cap: f64) -> bool {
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
    let need = pressure_sum - carried_by_cap;
    if need <= 0.0 {
        let scale = pressure_sum / (sum_free + carried_by_cap);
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

/// The load sum over some nodes at one shift: `L(x)` and its slope.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct LoadSum {
    /// `sum clip(p~ + x, 0, p_max)` (Pa).
    pub load: f64,
    /// Nodes strictly inside the bounds at `x`: the slope `dL/dx`.
    pub inside: usize,
}

impl Tally for LoadSum {
    fn merge(self, other: LoadSum) -> LoadSum {
        LoadSum { load: self.load + other.load, inside: self.inside + other.inside }
    }
}

/// Adds one node's load `clip(v, 0, cap)` to `load`, and counts it in
/// `inside` when strictly inside the bounds. Most nodes are out of contact
/// and add nothing: branches on them are predicted, and the running sum
/// waits only on contact nodes.
#[inline]
fn add_clipped(v: f64, cap: f64, load: &mut f64, inside: &mut usize) {
    if v >= cap {
        *load += cap;
    } else if v > 0.0 {
        *load += v;
        *inside += 1;
    }
}

/// The shifts `|x| <= half_width` for which the load sum of a trial
/// pressure is prepared in the pass that makes it (pass E), so that
/// Newton's steps within the window need no pass over the nodes. A node at
/// least `half_width` below zero adds nothing; one at least `half_width`
/// above the cap adds `cap`; one more than `half_width` inside `(0, cap)`
/// adds `p~ + x`. Only the nodes within `half_width` of a bound (the edge of
/// the contact and of the plastic zone: the near-bound nodes) are listed,
/// to be clipped at each `x`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Window {
    /// Half-width (Pa); zero covers `x = 0` alone.
    pub half_width: f64,
    /// `p_max` (Pa).
    pub cap: f64,
}

/// The sums of a [`Window`] over some nodes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct WindowSums {
    /// `sum p~` over the nodes inside the bounds for every shift of the
    /// window (Pa).
    pub inside_sum: f64,
    /// Those nodes.
    pub inside: usize,
    /// Nodes above the cap for every shift of the window.
    pub above_cap: usize,
    /// A near-bound node found its row's list full: the window serves
    /// `x = 0` only.
    pub overflow: bool,
    /// `sum clip(p~, 0, cap)` over the near-bound nodes that found their list
    /// full (Pa), and how many of them are strictly inside: their part of
    /// `L(0)`.
    pub overflow_load: f64,
    /// See `overflow_load`.
    pub overflow_inside: usize,
}

impl Tally for WindowSums {
    fn merge(self, o: WindowSums) -> WindowSums {
        WindowSums {
            inside_sum: self.inside_sum + o.inside_sum,
            inside: self.inside + o.inside,
            above_cap: self.above_cap + o.above_cap,
            overflow: self.overflow || o.overflow,
            overflow_load: self.overflow_load + o.overflow_load,
            overflow_inside: self.overflow_inside + o.overflow_inside,
        }
    }
}

impl Window {
    /// Adds a node of trial pressure `trial` (Pa) to `sums`, or to the
    /// row's list `near_bound` when within the half-width of a bound. The
    /// list never grows past its capacity (no allocation).
    #[inline]
    pub fn add(&self, trial: f64, sums: &mut WindowSums, near_bound: &mut Vec<f64>) {
        let Window { half_width: w, cap } = *self;
        if trial <= -w {
            // Out of contact whatever the shift: most nodes.
        } else if trial >= cap + w {
            sums.above_cap += 1;
        } else if trial > w && trial < cap - w {
            sums.inside_sum += trial;
            sums.inside += 1;
        } else if near_bound.len() < near_bound.capacity() {
            near_bound.push(trial);
        } else {
            sums.overflow = true;
            add_clipped(trial, cap, &mut sums.overflow_load, &mut sums.overflow_inside);
        }
    }
}

/// The load sum of a trial pressure prepared for the shifts of a
/// [`Window`]: the window, its sums over every node and the rows' lists of
/// near-bound nodes.
pub(super) struct WindowedLoad<'a> {
    /// The shifts prepared for.
    pub window: Window,
    /// The window's sums over every node.
    pub sums: WindowSums,
    /// The near-bound nodes' trial pressures, one list per grid row.
    pub near_bound: &'a [Vec<f64>],
}

impl WindowedLoad<'_> {
    /// Whether the load sum at `x` can be had from the window: at `x = 0`
    /// always, elsewhere within the half-width and with no list full.
    fn covers(&self, x: f64) -> bool {
        x == 0.0 || (!self.sums.overflow && x.abs() <= self.window.half_width)
    }

    /// `L(0)`, the load sum at a zero shift (Pa): the window always covers
    /// it.
    pub fn unshifted_load(&self) -> f64 {
        self.evaluate(0.0).load
    }

    /// `L(x)` and its slope, where [`WindowedLoad::covers`] `x`.
    fn evaluate(&self, x: f64) -> LoadSum {
        let WindowSums { inside_sum, inside, above_cap, overflow_load, overflow_inside, .. } = self.sums;
        let cap = self.window.cap;
        let mut load =
            inside_sum + inside as f64 * x + if above_cap > 0 { cap * above_cap as f64 } else { 0.0 } + overflow_load;
        let mut slope = inside + overflow_inside;
        for &trial in self.near_bound.iter().flatten() {
            add_clipped(trial + x, cap, &mut load, &mut slope);
        }
        LoadSum { load, inside: slope }
    }
}

/// `L(x)` and its slope by a pass over the trial pressure, in chunks whose
/// sums `chunks` receives (one per [`CHUNK`] nodes).
fn evaluate(trial: &[f64], chunks: &mut [LoadSum], x: f64, cap: f64) -> LoadSum {
    trial.par_chunks(CHUNK).zip(chunks.par_iter_mut()).for_each(|(b, part)| {
        let mut r = LoadSum::default();
        for &b in b {
            add_clipped(b + x, cap, &mut r.load, &mut r.inside);
        }
        *part = r;
    });
    ordered_sum(chunks.iter().copied())
}

/// The load shift of a trial pressure that may break the bounds and the
/// load: the scalar `x` (Pa) with `sum clip(trial + x, 0, cap) =
/// pressure_sum`.
///
/// `x` divided by the CG step is a correction of the rigid approach: nodes
/// come into contact in the order of their gap and leave it in the order of
/// their pressure. Newton steps are kept inside a bracket, with bisection as
/// the fallback. The largest finite `|trial|` bounds the first bracket; it
/// is found (one more pass) only when a Newton step cannot be taken. Points
/// that `windowed` covers (always `x = 0`) are evaluated from it, the others
/// by a pass over `trial` with one sum per chunk in `chunks`.
pub(super) fn shift_from(trial: &[f64], chunks: &mut [LoadSum], pressure_sum: f64, windowed: &WindowedLoad) -> f64 {
    let cap = windowed.window.cap;
    let at = |x: f64, chunks: &mut [LoadSum]| {
        if windowed.covers(x) { windowed.evaluate(x) } else { evaluate(trial, chunks, x, cap) }
    };
    let tol = 1e-13 * pressure_sum;
    // What a Newton step that stayed on one linear piece leaves: round-off,
    // far below this. The slope alone does not show the piece: as many nodes
    // may have crossed a bound into the inside as out of it.
    let round_off = 1e-11 * pressure_sum;
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut x = 0.0;
    let LoadSum { load: mut sum, inside: mut slope } = at(0.0, chunks);
    let mut newton_slope = None;
    // The root lies within one pressure range of 0 (found when first needed).
    let mut reach = None;
    for _ in 0..200 {
        let r = pressure_sum - sum;
        // Done when the load is met, or when a Newton step stayed on the same
        // linear piece (same slope, and what is left is round-off).
        if r.abs() <= tol || (newton_slope == Some(slope) && r.abs() <= round_off) {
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
                x + *reach.get_or_insert_with(|| pressure_range(trial, pressure_sum, cap))
            } else {
                x - *reach.get_or_insert_with(|| pressure_range(trial, pressure_sum, cap))
            };
            newton_slope = None;
        }
        LoadSum { load: sum, inside: slope } = at(x, chunks);
    }
    x
}

/// A step that brackets the load shift from any point (Pa): the largest
/// finite `|trial|`, `cap` and the mean pressure, whichever is largest.
fn pressure_range(trial: &[f64], pressure_sum: f64, cap: f64) -> f64 {
    let span = trial
        .par_chunks(CHUNK)
        .map(|b| b.iter().filter(|b| b.is_finite()).fold(0.0f64, |m, &b| m.max(b.abs())))
        .reduce(|| 0.0, f64::max);
    span.max(if cap.is_finite() { cap } else { 0.0 }).max(pressure_sum / trial.len() as f64)
}

/// [`shift_from`] of a trial pressure whose load sums are not prepared:
/// every point but `x = 0` is a pass over `trial`.
pub(super) fn shift_to_load(trial: &[f64], chunks: &mut [LoadSum], pressure_sum: f64, cap: f64) -> f64 {
    let window = Window { half_width: 0.0, cap };
    let mut sums = WindowSums::default();
    let mut none = Vec::new();
    for &b in trial {
        window.add(b, &mut sums, &mut none);
    }
    shift_from(trial, chunks, pressure_sum, &WindowedLoad { window, sums, near_bound: &[] })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chunks(n: usize) -> Vec<LoadSum> {
        vec![LoadSum::default(); n.div_ceil(CHUNK)]
    }

    #[test]
    fn shift_meets_the_load_within_bounds() {
        let trial: Vec<f64> = (0..1000).map(|i| ((i * 7919) % 1000) as f64 - 400.0).collect();
        for (pressure_sum, cap) in [(1e5, f64::INFINITY), (1e5, 300.0), (2.9e5, 300.0), (10.0, 300.0)] {
            let x = shift_to_load(&trial, &mut chunks(trial.len()), pressure_sum, cap);
            let sum: f64 = trial.iter().map(|b| (b + x).clamp(0.0, cap)).sum();
            assert!((sum / pressure_sum - 1.0).abs() < 1e-12, "pressure sum {pressure_sum}, cap {cap}: sum {sum}");
        }
    }

    #[test]
    fn a_newton_step_that_keeps_the_slope_but_not_the_piece_goes_on() {
        // From x = 0 (load 14, two nodes inside) Newton's step to x = 1 takes
        // the second node to the cap and brings the third in: two inside
        // again, but a load of 16.8.
        let (trial, cap) = ([5.0, 9.0, -0.2], 10.0);
        let x = shift_to_load(&trial, &mut chunks(3), 16.0, cap);
        let sum: f64 = trial.iter().map(|b| (b + x).clamp(0.0, cap)).sum();
        assert!((sum / 16.0 - 1.0).abs() < 1e-12, "x {x}: load {sum}");
    }

    #[test]
    fn shift_brings_in_nodes_in_order_of_their_trial_pressure() {
        // Too little load on the contact: the least negative trial pressures enter first.
        let trial = vec![100.0, -1.0, -2.0, -50.0, -60.0];
        let x = shift_to_load(&trial, &mut chunks(5), 110.0, 1000.0);
        let p: Vec<f64> = trial.iter().map(|b| (b + x).clamp(0.0, 1000.0)).collect();
        assert!(p[1] > 0.0 && p[2] > 0.0 && p[3] == 0.0 && p[4] == 0.0, "{p:?}");
    }

    /// The window sums of `trial` (half-width `w`) over two rows whose
    /// lists hold `capacity` nodes.
    fn window_sums(trial: &[f64], w: f64, cap: f64, capacity: usize) -> (Window, WindowSums, Vec<Vec<f64>>) {
        let window = Window { half_width: w, cap };
        let mut near_bound = vec![Vec::with_capacity(capacity), Vec::with_capacity(capacity)];
        let mut rows = [WindowSums::default(); 2];
        let half = trial.len() / 2;
        for (i, &b) in trial.iter().enumerate() {
            window.add(b, &mut rows[i / half.max(1) % 2], &mut near_bound[i / half.max(1) % 2]);
        }
        (window, ordered_sum(rows), near_bound)
    }

    #[test]
    fn window_gives_the_load_sum_of_a_pass_for_shifts_within_it() {
        let trial: Vec<f64> = (0..2000).map(|i| ((i * 7919) % 2000) as f64 - 700.0).collect();
        for cap in [f64::INFINITY, 300.0, 50.0] {
            let w = 40.0;
            let (window, sums, near_bound) = window_sums(&trial, w, cap, 2000);
            let windowed = WindowedLoad { window, sums, near_bound: &near_bound };
            assert!(!sums.overflow);
            for x in [-40.0, -39.5, -3.0, 0.0, 0.25, 17.0, 40.0] {
                assert!(windowed.covers(x));
                let got = windowed.evaluate(x);
                let want = evaluate(&trial, &mut chunks(trial.len()), x, cap);
                assert_eq!(got.inside, want.inside, "cap {cap}, x {x}");
                assert!(
                    (got.load - want.load).abs() <= 1e-12 * want.load.abs(),
                    "cap {cap}, x {x}: {} against {}",
                    got.load,
                    want.load
                );
            }
            assert!(!windowed.covers(40.5) && !windowed.covers(-41.0));
        }
    }

    #[test]
    fn window_with_full_lists_serves_only_a_zero_shift_and_the_load_is_still_met() {
        let trial: Vec<f64> = (0..1000).map(|i| ((i * 7919) % 1000) as f64 - 400.0).collect();
        let (window, sums, near_bound) = window_sums(&trial, 100.0, 300.0, 3);
        assert!(sums.overflow && near_bound.iter().all(|v| v.len() == v.capacity()));
        let windowed = WindowedLoad { window, sums, near_bound: &near_bound };
        // The nodes that found their list full still count at x = 0.
        assert!(windowed.covers(0.0) && !windowed.covers(1.0) && !windowed.covers(-1.0));
        let got = windowed.evaluate(0.0);
        let want = evaluate(&trial, &mut chunks(trial.len()), 0.0, 300.0);
        assert_eq!(got.inside, want.inside);
        assert!((got.load - want.load).abs() <= 1e-12 * want.load, "{} against {}", got.load, want.load);
        let x = shift_from(&trial, &mut chunks(trial.len()), 1e5, &windowed);
        let sum: f64 = trial.iter().map(|b| (b + x).clamp(0.0, 300.0)).sum();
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
