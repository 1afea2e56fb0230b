//! The work of the passes over the nodes, one grid row at a time: what
//! [`super::iteration`] runs inside the row stages of the convolutions
//! (fused) or on its own. Each kernel reads and writes the slices of one row
//! and returns its row's tally; none knows how the rows are split between
//! threads.
//!
//! Passes, with the steps of docs/algorithm.md and the paper's equations:
//! * A, step 1-3, (7)-(9): the gap `g = K p + hi` and its sums ([`gap_row`],
//!   [`GapSums`]);
//! * C, step 4, (10): the direction `d` and `sum (g - gbar) d` ([`Direction`]);
//! * E, steps 6-7, (12)-(13): the CG step to the trial pressure, the linear
//!   gap update `g - alpha K d`, and what the load shift and the projection
//!   need of the trial pressure ([`Step`]);
//! * F, steps 8 and 10, (14)-(17): the projection on `[0, p_max]` with the
//!   load shift, the set changes and the relative error ([`Projection`]).
//!
//! (B, the residual's fallback, and D, `<d, K d>` from the spectrum, have
//! no kernel of their own.)

use super::load::{Window, WindowSums};
use super::nodes::{NodeState, Tally};

/// The sums of pass A over the nodes of a row: what an iteration needs of
/// the gap before it chooses a direction (steps 2-4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct GapSums {
    /// Nodes in `A - P`.
    pub n_free: usize,
    /// Nodes on the cap.
    pub n_capped: usize,
    /// `sum g` over `A - P` (m).
    pub sum_g: f64,
    /// `sum d` over `A - P` of the previous direction (m).
    pub sum_d: f64,
    /// `sum (g - m0)^2` over `A - P` (m^2) about the reference `m0` the
    /// pass was given: the previous iteration's mean gap.
    pub sum_sq: f64,
    /// Largest `g` on the cap (m).
    pub max_capped: f64,
}

impl Default for GapSums {
    /// The sums of no node.
    fn default() -> Self {
        GapSums { n_free: 0, n_capped: 0, sum_g: 0.0, sum_d: 0.0, sum_sq: 0.0, max_capped: f64::NEG_INFINITY }
    }
}

impl Tally for GapSums {
    fn merge(self, o: GapSums) -> GapSums {
        GapSums {
            n_free: self.n_free + o.n_free,
            n_capped: self.n_capped + o.n_capped,
            sum_g: self.sum_g + o.sum_g,
            sum_d: self.sum_d + o.sum_d,
            sum_sq: self.sum_sq + o.sum_sq,
            max_capped: self.max_capped.max(o.max_capped),
        }
    }
}

impl GapSums {
    /// Adds a node of state `s` with gap `g` and previous direction `d`,
    /// its square deviation taken about `reference` (m).
    #[inline(always)]
    pub fn add(&mut self, g: f64, d: f64, s: NodeState, reference: f64) {
        match s {
            NodeState::Free => {
                self.n_free += 1;
                self.sum_g += g;
                self.sum_d += d;
                self.sum_sq += (g - reference) * (g - reference);
            }
            NodeState::Capped => {
                self.n_capped += 1;
                self.max_capped = self.max_capped.max(g);
            }
            NodeState::OutOfContact | NodeState::Excluded => {}
        }
    }

    /// Step 2, eq. (8): the mean gap `gbar` over `A - P` (m); with no free
    /// node, the largest gap on `P`, so that no capped node shows an
    /// opening; zero with neither.
    pub fn mean(&self) -> f64 {
        if self.n_free > 0 {
            self.sum_g / self.n_free as f64
        } else if self.n_capped > 0 {
            self.max_capped
        } else {
            0.0
        }
    }
}

/// Pass A over a row, eq. (7): `g = u + hi` with `u = K p` of the row, and
/// the row's [`GapSums`] about `reference` (m).
pub(super) fn gap_row(g: &mut [f64], u: &[f64], hi: &[f64], d: &[f64], s: &[NodeState], reference: f64) -> GapSums {
    let mut sums = GapSums::default();
    for ((((g, &u), &h), &d), &s) in g.iter_mut().zip(u).zip(hi).zip(d).zip(s) {
        *g = u + h;
        sums.add(*g, d, s, reference);
    }
    sums
}

/// Pass C, eq. (10) with change 1: `d = (g - gbar) + beta d - shift` on
/// `A - P`, zero elsewhere.
#[derive(Clone, Copy, Debug)]
pub(super) struct Direction {
    /// `gbar` (m).
    pub mean: f64,
    /// `R / R_old`, zero for a steepest-descent step.
    pub beta: f64,
    /// `beta sum d_old / n` over `A - P` (m): keeps `sum d = 0` there, so
    /// that the step does not change the load, when `A - P` changed.
    pub shift: f64,
}

impl Direction {
    /// Updates `d` over a row; returns `sum (g - gbar) d` over `A - P`
    /// (m^2), the numerator of eq. (12).
    pub fn apply(&self, d: &mut [f64], g: &[f64], s: &[NodeState]) -> f64 {
        let mut gd = 0.0;
        for ((d, &g), &s) in d.iter_mut().zip(g).zip(s) {
            match s {
                NodeState::Free => {
                    let x = g - self.mean;
                    *d = x + self.beta * *d - self.shift;
                    gd += x * *d;
                }
                NodeState::OutOfContact | NodeState::Capped | NodeState::Excluded => *d = 0.0,
            }
        }
        gd
    }
}

/// What a projection finds, or would find, over some nodes: the relative
/// error's numerator and the changes of the sets.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct ProjectionTally {
    /// `sum |p - p_old|` (Pa), the numerator of eq. (17).
    pub pressure_change: f64,
    /// Nodes whose state changed.
    pub set_changes: usize,
    /// Nodes that entered the contact or left the cap: the paper's
    /// re-entry, which `Restart::OnEntry` restarts the direction on.
    pub entries: usize,
}

impl Tally for ProjectionTally {
    fn merge(self, o: ProjectionTally) -> ProjectionTally {
        ProjectionTally {
            pressure_change: self.pressure_change + o.pressure_change,
            set_changes: self.set_changes + o.set_changes,
            entries: self.entries + o.entries,
        }
    }
}

/// Pass E, eqs. (12)-(13) with change 2: the step to the trial pressure,
/// `p - alpha d` on `A - P`, `-alpha' (g - gbar)` out of contact (re-entry)
/// and `p_max - alpha' (g - gbar)` on the cap (release), `alpha'` the
/// re-entry step; minus infinity on excluded nodes, which no shift brings
/// in. The gap is updated as if the step were linear, `g - alpha t` with
/// `t = K d`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Step {
    /// CG step `alpha` (Pa/m), zero when none is taken.
    pub alpha: f64,
    /// Step of re-entry and release `alpha'` (Pa/m): the last positive CG
    /// step.
    pub reentry: f64,
    /// `gbar` (m).
    pub mean: f64,
    /// `p_max` (Pa).
    pub cap: f64,
    /// The load shift's window, whose sums the pass takes.
    pub window: Window,
}

/// What pass E finds over a row.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct StepSums {
    /// What pass F would find at a zero shift: the set changes, and
    /// `sum |p - p_old|`, which is meant to be read only when no node
    /// changes set (entries are not counted: there are none then).
    pub unshifted: ProjectionTally,
    /// The sums of pass A of the updated gap over the present sets, about
    /// the present mean gap: the next iteration's, when the step is linear.
    pub next_gap: GapSums,
    /// The window sums of the trial pressure, for the load shift.
    pub window: WindowSums,
}

impl Step {
    /// Steps a row: `p` becomes the trial pressure, `g` is updated by
    /// `-alpha t` when `t = K d` of the row is given and a step is taken,
    /// and the row's near-bound nodes replace the list `near_bound`.
    pub fn apply(
        &self,
        p: &mut [f64],
        g: &mut [f64],
        d: &[f64],
        s: &[NodeState],
        t: Option<&[f64]>,
        near_bound: &mut Vec<f64>,
    ) -> StepSums {
        near_bound.clear();
        let mut sums = StepSums::default();
        let nodes = p.iter_mut().zip(g.iter_mut()).zip(d).zip(s);
        match t {
            Some(t) if self.alpha > 0.0 => {
                for ((((p, g), &d), &s), &t) in nodes.zip(t) {
                    self.node::<true>(p, g, d, s, t, &mut sums, near_bound);
                }
            }
            _ => {
                for (((p, g), &d), &s) in nodes {
                    self.node::<false>(p, g, d, s, 0.0, &mut sums, near_bound);
                }
            }
        }
        sums
    }

    /// One node of [`Step::apply`]; `UPDATE_GAP`: the gap is updated by
    /// `-alpha t`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn node<const UPDATE_GAP: bool>(
        &self,
        p: &mut f64,
        g: &mut f64,
        d: f64,
        s: NodeState,
        t: f64,
        sums: &mut StepSums,
        near_bound: &mut Vec<f64>,
    ) {
        let Step { alpha, reentry, mean, cap, window } = *self;
        let unshifted = &mut sums.unshifted;
        // What pass F would find at a zero shift: the node keeps its set
        // while its trial pressure stays within its own bound(s).
        let trial = match s {
            NodeState::Free => {
                let b = *p - alpha * d;
                if b > 0.0 && b < cap {
                    unshifted.pressure_change += (*p - b).abs();
                } else {
                    unshifted.set_changes += 1;
                }
                b
            }
            NodeState::OutOfContact => {
                let b = -reentry * (*g - mean);
                // As pass F: a trial pressure that is not <= 0 (NaN too)
                // leaves the set.
                unshifted.set_changes += usize::from(b > 0.0 || b.is_nan());
                b
            }
            NodeState::Capped => {
                let b = cap - reentry * (*g - mean);
                unshifted.set_changes += usize::from(b < cap || b.is_nan());
                b
            }
            NodeState::Excluded => f64::NEG_INFINITY,
        };
        if UPDATE_GAP {
            *g -= alpha * t;
        }
        *p = trial;
        sums.next_gap.add(*g, d, s, mean);
        window.add(trial, &mut sums.window, near_bound);
    }
}

/// Pass F, eqs. (14) and (17): the trial pressure of pass E shifted by the
/// load shift and projected on `[0, p_max]`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Projection {
    /// Load shift `x` (Pa).
    pub shift: f64,
    /// CG step of pass E (Pa/m), to rebuild the pressure before it.
    pub alpha: f64,
    /// `p_max` (Pa).
    pub cap: f64,
}

impl Projection {
    /// Projects a row: `p` from the trial pressure to the new pressure, the
    /// states updated. The pressure before the step is not kept: it is
    /// `trial + alpha d` on `A - P`, `p_max` on `P` and zero elsewhere.
    pub fn apply(&self, p: &mut [f64], s: &mut [NodeState], d: &[f64]) -> ProjectionTally {
        let Projection { shift: x, alpha, cap } = *self;
        let mut r = ProjectionTally::default();
        for ((p, s), &d) in p.iter_mut().zip(s.iter_mut()).zip(d) {
            let (trial, old) = (*p, *s);
            // Most nodes stay out of contact: only their pressure is written.
            if old == NodeState::OutOfContact && trial + x <= 0.0 {
                *p = 0.0;
                continue;
            }
            let v = (trial + x).clamp(0.0, cap);
            let new = match old {
                NodeState::Excluded => NodeState::Excluded,
                NodeState::OutOfContact | NodeState::Free | NodeState::Capped => NodeState::of_pressure(v, cap),
            };
            *p = v;
            *s = new;
            if new != old {
                r.set_changes += 1;
                if matches!(old, NodeState::OutOfContact | NodeState::Capped) {
                    r.entries += 1;
                }
            }
            let p_old = match old {
                NodeState::Free => trial + alpha * d,
                NodeState::Capped => cap,
                NodeState::OutOfContact | NodeState::Excluded => 0.0,
            };
            // Nodes that stay on the cap add nothing either; skipping them
            // keeps the additions from waiting on each other.
            if v != p_old {
                r.pressure_change += (v - p_old).abs();
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use NodeState::{Capped, Excluded, Free, OutOfContact};

    /// Deterministic pseudo-random numbers in [0, 1) (a 64-bit LCG).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The arrays of one row.
    struct Row {
        p: Vec<f64>,
        state: Vec<NodeState>,
        g: Vec<f64>,
        d: Vec<f64>,
        t: Vec<f64>,
    }

    /// A random row of `n` nodes whose pressures agree with their states,
    /// and whose direction is zero off `A - P`.
    fn random_row(n: usize, cap: f64, seed: u64) -> Row {
        let mut s = seed;
        let state: Vec<NodeState> =
            (0..n).map(|_| [OutOfContact, Free, Free, Capped, Excluded][(5.0 * lcg(&mut s)) as usize]).collect();
        let p = state
            .iter()
            .map(|state| match state {
                Free => cap * (0.05 + 0.9 * lcg(&mut s)),
                Capped => cap,
                OutOfContact | Excluded => 0.0,
            })
            .collect();
        let mut noise = |scale: f64| (0..n).map(|_| scale * (lcg(&mut s) - 0.5)).collect::<Vec<f64>>();
        let (g, t) = (noise(2e-7), noise(1e-7));
        let d = noise(1e-6).into_iter().zip(&state).map(|(d, s)| if *s == Free { d } else { 0.0 }).collect();
        Row { p, state, g, d, t }
    }

    #[test]
    fn the_projection_tallies_the_pressure_change_the_entries_and_the_set_changes() {
        let (cap, alpha) = (10.0, 0.5);
        let mut p = vec![-3.0, 2.0, 4.0, -1.0, 12.0, 8.0, 5.0, f64::NEG_INFINITY];
        let mut s = vec![OutOfContact, OutOfContact, Free, Free, Capped, Capped, Free, Excluded];
        let d = [0.0, 0.0, 1.0, 4.0, 0.0, 0.0, -2.0, 0.0];
        let tally = Projection { shift: 1.0, alpha, cap }.apply(&mut p, &mut s, &d);
        assert_eq!(p, [0.0, 3.0, 5.0, 0.0, 10.0, 9.0, 6.0, 0.0]);
        assert_eq!(s, [OutOfContact, Free, Free, OutOfContact, Capped, Free, Free, Excluded]);
        // Entries: the node that came into contact and the one released from
        // the cap; the free node that left the contact changed set too. The
        // change is against p_old = p~ + alpha d on A - P, p_max on P.
        let want = ProjectionTally { pressure_change: 3.0 + 0.5 + 1.0 + 1.0 + 2.0, set_changes: 3, entries: 2 };
        assert_eq!(tally, want);
    }

    #[test]
    fn pass_e_finds_at_a_zero_shift_what_the_projection_would_find() {
        // What makes skipping pass F after a linear step right.
        let cap = 1e9;
        let mut seen = [false; 2];
        // Settled: the gap is open out of contact and closed on the cap, so
        // that only the step on A - P can change a set.
        for (seed, alpha, settled) in [(1, 1e9, true), (2, 1e13, true), (3, 1e9, false), (4, 3e16, true)] {
            let Row { mut p, mut state, mut g, d, t } = random_row(400, cap, seed);
            if settled {
                for (g, s) in g.iter_mut().zip(&state) {
                    *g = match s {
                        OutOfContact => g.abs(),
                        Capped => -g.abs(),
                        Free | Excluded => *g,
                    };
                }
            }
            let window = crate::solver::load::Window { half_width: 0.0, cap };
            let step = Step { alpha, reentry: alpha, mean: 0.0, cap, window };
            let mut near_bound = Vec::with_capacity(400);
            let sums = step.apply(&mut p, &mut g, &d, &state, Some(&t), &mut near_bound);
            let projected = Projection { shift: 0.0, alpha, cap }.apply(&mut p, &mut state, &d);
            assert_eq!(sums.unshifted.set_changes, projected.set_changes, "alpha {alpha:e}");
            seen[usize::from(projected.set_changes > 0)] = true;
            if projected.set_changes == 0 {
                let (e, f) = (sums.unshifted.pressure_change, projected.pressure_change);
                assert!((e - f).abs() <= 1e-12 * f, "alpha {alpha:e}: {e} against {f}");
            }
        }
        assert_eq!(seen, [true, true], "rows with and without set changes");
    }

    #[test]
    fn the_direction_is_zero_off_the_free_set_and_sums_to_zero_on_it() {
        let Row { state, g, .. } = random_row(300, 1.0, 5);
        let mut s = 5;
        let mut d: Vec<f64> = (0..300).map(|_| lcg(&mut s) - 0.2).collect();
        let sums = gap_row(&mut vec![0.0; 300], &g, &[0.0; 300], &d, &state, 0.0);
        let (mean, beta) = (sums.mean(), 0.7);
        let direction = Direction { mean, beta, shift: beta * sums.sum_d / sums.n_free as f64 };
        let gd = direction.apply(&mut d, &g, &state);
        let free = |i: &usize| state[*i] == Free;
        assert!((0..300).filter(|i| !free(i)).all(|i| d[i] == 0.0));
        let (sum, size) = (0..300).filter(free).fold((0.0, 0.0), |(s, a), i| (s + d[i], a + d[i].abs()));
        assert!(sum.abs() <= 1e-12 * size, "sum d = {sum:e} over |d| = {size:e}");
        let want: f64 = (0..300).filter(free).map(|i| (g[i] - mean) * d[i]).sum();
        assert!((gd - want).abs() <= 1e-12 * want.abs());
    }

    #[test]
    fn with_no_free_node_the_mean_gap_is_the_largest_gap_on_the_cap() {
        // So that no capped node shows an opening.
        let mean =
            |u: [f64; 4], state: [NodeState; 4]| gap_row(&mut [0.0; 4], &u, &[0.0; 4], &[0.0; 4], &state, 0.0).mean();
        assert_eq!(mean([-3.0, -1.0, 5.0, 7.0], [Capped, Capped, OutOfContact, Excluded]), -1.0);
        assert_eq!(mean([-3.0, -1.0, 5.0, 7.0], [Free, Capped, Free, Excluded]), 1.0);
        assert_eq!(mean([-3.0, -1.0, 5.0, 7.0], [OutOfContact, OutOfContact, Excluded, Excluded]), 0.0);
    }
}
