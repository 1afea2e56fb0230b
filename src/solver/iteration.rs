//! One iteration of the capped conjugate gradient as six fused passes over
//! the nodes, each run by rayon over fixed chunks whose partial sums are
//! reduced in chunk order (the result does not depend on the thread count).
//!
//! Passes (equation numbers of the paper):
//! * A: `g = K p + hi` (7), sums over `A - P` for the mean gap (8), fused
//!   into the inverse row transforms of `K p`;
//! * B: `R = sum (g - gbar)^2` over `A - P` (9);
//! * C: conjugate direction `d` on `A - P` (10), `sum g d` (12), fused into
//!   the forward row transforms of `K d`;
//! * D: `sum t d` with `t = K d` (12), from the spectrum of `d` (Parseval:
//!   `d` is zero off `A - P`), so it costs no pass;
//! * E: step (13), re-entry and release candidates, fused into the inverse
//!   row transforms of `K d` (`t` is never stored), with the load sums of the
//!   new base for shifts within a window ([`load::Window`]): the load shift
//!   then needs no pass of its own while it stays within the window; and
//!   what pass F would find at a zero shift;
//! * F: projection on `[0, p_max]` with the load shift (14)-(16), changes of
//!   the active sets, relative error (17), fused into the forward row
//!   transforms of the next iteration's `K p`; skipped after a linear step
//!   (no shift, no set changed), when that convolution is not needed.
//!
//! Between iterations `p` is the pressure on `A - P` only: after a skipped
//! pass F the other nodes keep their base, and [`Workspace::settle`] makes
//! `p` whole from the states before the solution is read.
//!
//! The fused passes sum per grid row and reduce the rows in order, the
//! others per fixed chunk: neither depends on the number of threads.
//!
//! The gap array keeps `K p + hi`; the mean `gbar` is subtracted on the fly.
//! A one-byte state per node (zero, free, capped) stands for `p` in the
//! passes that only need the sets.

use std::time::Instant;

use ndarray::Array2;
use rayon::prelude::*;

use super::Restart;
use super::load::{self, Banded, Window, WindowSums};
use crate::elastic::{ElasticOperator, Stage};

/// Nodes per chunk of a pass.
pub(super) const CHUNK: usize = 1 << 14;

/// Node out of contact, `p = 0`.
pub(super) const ZERO: u8 = 0;
/// Node in `A - P`, `0 < p < p_max`.
pub(super) const FREE: u8 = 1;
/// Node at the cap, `p = p_max`.
pub(super) const CAPPED: u8 = 2;
/// Node kept out of contact (an undefined point): `p = 0` always.
pub(super) const EXCLUDED: u8 = 3;

/// The state of a pressure `p` against the cap.
pub(super) fn classify(p: f64, cap: f64) -> u8 {
    if p <= 0.0 {
        ZERO
    } else if p >= cap {
        CAPPED
    } else {
        FREE
    }
}

/// Partial results of one chunk (or row) of a pass: a sum and two counts,
/// whose meaning each pass states.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Partial {
    pub sum: f64,
    pub count: [usize; 2],
}

/// Adds the partials in chunk order.
pub(super) fn reduce(parts: &[Partial]) -> Partial {
    parts.iter().fold(Partial::default(), |a, b| Partial {
        sum: a.sum + b.sum,
        count: [a.count[0] + b.count[0], a.count[1] + b.count[1]],
    })
}

/// The sums of pass A over the nodes of a state: what an iteration needs of
/// the gap before it chooses a direction.
#[derive(Clone, Copy, Debug)]
struct GapSums {
    /// Nodes in `A - P`.
    n_free: usize,
    /// Nodes at the cap.
    n_capped: usize,
    /// `sum g` over `A - P` (m).
    sum_g: f64,
    /// `sum d` over `A - P` of the previous direction (m).
    sum_d: f64,
    /// `sum (g - m0)^2` over `A - P` (m^2) about the reference `m0`.
    sum_sq: f64,
    /// The reference of `sum_sq` (m).
    m0: f64,
    /// Largest `g` on the cap (m).
    max_capped: f64,
}

impl GapSums {
    /// No node yet; `sum_sq` to be taken about `m0`.
    fn new(m0: f64) -> Self {
        GapSums { n_free: 0, n_capped: 0, sum_g: 0.0, sum_d: 0.0, sum_sq: 0.0, m0, max_capped: f64::NEG_INFINITY }
    }

    /// Adds a node of state `s` with gap `g` and previous direction `d`.
    fn add(&mut self, g: f64, d: f64, s: u8) {
        if s == FREE {
            self.n_free += 1;
            self.sum_g += g;
            self.sum_d += d;
            self.sum_sq += (g - self.m0) * (g - self.m0);
        } else if s == CAPPED {
            self.n_capped += 1;
            self.max_capped = self.max_capped.max(g);
        }
    }

    /// The sums of two sets of nodes (same `m0`).
    fn merge(self, o: GapSums) -> GapSums {
        GapSums {
            n_free: self.n_free + o.n_free,
            n_capped: self.n_capped + o.n_capped,
            sum_g: self.sum_g + o.sum_g,
            sum_d: self.sum_d + o.sum_d,
            sum_sq: self.sum_sq + o.sum_sq,
            m0: self.m0,
            max_capped: self.max_capped.max(o.max_capped),
        }
    }

    /// The sums of the rows, added in row order.
    fn of_rows(rows: &[GapSums], m0: f64) -> GapSums {
        rows.iter().fold(GapSums::new(m0), |a, &b| a.merge(b))
    }
}

/// Iterations that may update the gap linearly before it is convolved
/// afresh (bounds the drift of the running update to round-off).
const REFRESH: usize = 50;

/// What the iterations carry from one to the next besides the arrays.
pub(super) struct CgState {
    /// When the direction restarts.
    restart: Restart,
    /// Whether the next direction may be conjugate (no node entered the
    /// contact or left the cap in the last iteration).
    conjugate: bool,
    /// `R_old` of eq. (11).
    g_norm_old: f64,
    /// Last positive CG step (Pa/m), used for re-entry when no CG step is made.
    last_step: f64,
    /// The sums of pass A for the current pressure, when the last step was
    /// linear and the gap array was updated by it (`g - alpha K d`).
    ahead: Option<GapSums>,
    /// Linear updates since the gap was last convolved.
    linear_run: usize,
    /// Mean gap of the last iteration (m), the reference of the next `R`.
    last_mean: Option<f64>,
    /// The forward row transforms of `K p` were done by pass F, fused.
    rows_ready: bool,
    /// Half-width of the load shift's window (Pa), from the last non-zero shift.
    shift_window: f64,
    /// Time spent in convolutions (s) and their number.
    pub convolution_seconds: f64,
    pub convolutions: usize,
}

impl CgState {
    /// A fresh start; `first_step` (Pa/m) is the re-entry step until the
    /// first CG step is known.
    pub fn new(first_step: f64, restart: Restart) -> Self {
        CgState {
            restart,
            conjugate: false,
            g_norm_old: 0.0,
            last_step: first_step,
            ahead: None,
            linear_run: 0,
            last_mean: None,
            rows_ready: false,
            shift_window: 0.0,
            convolution_seconds: 0.0,
            convolutions: 0,
        }
    }
}

/// The working arrays of a solver, allocated once per grid.
pub(super) struct Workspace {
    /// Pressure (Pa) on `A - P`; off it, after a skipped pass F, pass E's
    /// base until [`Workspace::settle`].
    pub p: Array2<f64>,
    /// `K p + hi` (m).
    g: Array2<f64>,
    /// Search direction (m).
    d: Array2<f64>,
    /// Zero, free or capped, per node.
    pub state: Vec<u8>,
    /// One partial result per chunk.
    pub partials: Vec<Partial>,
    /// One partial result per grid row (the passes fused with transforms).
    row_partials: Vec<Partial>,
    /// The gap sums of pass A per grid row (pass A, and pass E for the next
    /// iteration).
    row_gaps: Vec<GapSums>,
    /// The load shift's window sums per grid row (pass E).
    row_windows: Vec<WindowSums>,
    /// The bases near a bound, one list per grid row (pass E), each with a
    /// fixed capacity: which rows overflow does not depend on how the rows
    /// are split between threads.
    near: Vec<Vec<f64>>,
}

/// Shifts within this many times the last one are taken from the window.
const WINDOW_REACH: f64 = 16.0;
/// Near nodes a grid row can keep, as a share of its nodes.
const NEAR_SHARE: usize = 8;

impl Workspace {
    /// Arrays for a grid of `shape` (rows, columns).
    pub fn new(shape: (usize, usize)) -> Self {
        let n = shape.0 * shape.1;
        Workspace {
            p: Array2::zeros(shape),
            g: Array2::zeros(shape),
            d: Array2::zeros(shape),
            state: vec![ZERO; n],
            partials: vec![Partial::default(); n.div_ceil(CHUNK)],
            row_partials: vec![Partial::default(); shape.0],
            row_gaps: vec![GapSums::new(0.0); shape.0],
            row_windows: vec![WindowSums::default(); shape.0],
            near: (0..shape.0).map(|_| Vec::with_capacity(shape.1.div_ceil(NEAR_SHARE))).collect(),
        }
    }

    /// One iteration; returns the relative error eq. (17).
    pub fn iterate(
        &mut self,
        op: &mut ElasticOperator,
        separation: &Array2<f64>,
        cap: f64,
        target: f64,
        cg: &mut CgState,
    ) -> f64 {
        // A: gap of the current pressure (7) and the sums of (8), with
        // sum (g - m0)^2 for (9). After a linear step, pass E has already
        // updated g and taken these sums.
        let nx = self.p.ncols();
        let rows = op.row_chunk();
        let span = rows * nx;
        let ahead = cg.ahead.take().filter(|_| cg.linear_run < REFRESH);
        let sums = match ahead {
            Some(sums) => {
                // Pass F ran (and did these forward rows) only when this
                // iteration was to convolve the pressure afresh.
                debug_assert!(!cg.rows_ready, "forward rows of K p done for a linear iteration");
                cg.linear_run += 1;
                sums
            }
            None => {
                cg.linear_run = 0;
                let m0 = cg.last_mean.unwrap_or(0.0);
                let clock = Instant::now();
                let hi = separation.as_slice().expect("standard layout");
                let p = self.p.as_slice().expect("standard layout");
                let g = self.g.as_slice_mut().expect("standard layout");
                let d = self.d.as_slice().expect("standard layout");
                let state = &self.state;
                debug_assert_eq!(op.stage() == Stage::RowsTransformed, cg.rows_ready, "forward rows of K p pending");
                if !std::mem::take(&mut cg.rows_ready) {
                    op.forward_rows(p.par_chunks(span), |p, r, row| row.copy_from_slice(&p[r * nx..(r + 1) * nx]));
                }
                op.convolve_columns();
                let items = g
                    .par_chunks_mut(span)
                    .zip(hi.par_chunks(span))
                    .zip(d.par_chunks(span))
                    .zip(state.par_chunks(span))
                    .zip(self.row_gaps.par_chunks_mut(rows));
                op.inverse_rows(items, |((((g, hi), d), s), gaps), r, u| {
                    let at = r * nx..(r + 1) * nx;
                    let mut sums = GapSums::new(m0);
                    let nodes = g[at.clone()].iter_mut().zip(u).zip(&hi[at.clone()]).zip(&d[at.clone()]).zip(&s[at]);
                    for ((((g, &u), &h), &d), &s) in nodes {
                        *g = u + h;
                        sums.add(*g, d, s);
                    }
                    gaps[r] = sums;
                });
                cg.convolution_seconds += clock.elapsed().as_secs_f64();
                cg.convolutions += 1;
                GapSums::of_rows(&self.row_gaps, m0)
            }
        };
        let n_free = sums.n_free;
        // (8) the mean gap over A - P; with no free node, the largest gap on
        // P, so that no capped node shows an opening.
        let mean = if n_free > 0 {
            sums.sum_g / n_free as f64
        } else if sums.n_capped > 0 {
            sums.max_capped
        } else {
            0.0
        };
        let sum_d_old = sums.sum_d;
        let state = &self.state;
        let g = self.g.as_slice().expect("standard layout");

        // B: R of eq. (9), sum (g - mean)^2 = sum (g - m0)^2 - n (mean - m0)^2.
        // A separate pass only when that difference would lose more than
        // three digits to cancellation.
        let shift = mean - sums.m0;
        let offset = n_free as f64 * shift * shift;
        let mut g_norm = sums.sum_sq - offset;
        if g_norm < 0.0 || offset > 1e3 * g_norm {
            g.par_chunks(CHUNK).zip(state.par_chunks(CHUNK)).zip(self.partials.par_iter_mut()).for_each(
                |((g, s), part)| {
                    let mut r = Partial::default();
                    for (&g, &s) in g.iter().zip(s) {
                        if s == FREE {
                            let x = g - mean;
                            r.sum += x * x;
                        }
                    }
                    *part = r;
                },
            );
            g_norm = reduce(&self.partials).sum;
        }
        let beta = if cg.conjugate && cg.g_norm_old > 0.0 { g_norm / cg.g_norm_old } else { 0.0 };
        cg.g_norm_old = g_norm;
        // Keeps sum(d) = 0 over A - P (the step load-neutral) when A - P changed.
        let d_shift = if n_free > 0 { beta * sum_d_old / n_free as f64 } else { 0.0 };

        // C, D, E. With a step to take, C is fused into the forward row
        // transforms of `K d`, D comes from its spectrum and E is fused into
        // its inverse row transforms; otherwise C and E are plain passes.
        let dir = Direction { mean, beta, shift: d_shift };
        let window = Window { w: cg.shift_window, cap };
        let alpha = if n_free > 0 && g_norm > 0.0 {
            let clock = Instant::now();
            let d = self.d.as_slice_mut().expect("standard layout");
            let g = self.g.as_slice().expect("standard layout");
            let items = d
                .par_chunks_mut(span)
                .zip(g.par_chunks(span))
                .zip(self.state.par_chunks(span))
                .zip(self.row_partials.par_chunks_mut(rows));
            op.forward_rows(items, |(((d, g), s), parts), r, row| {
                let at = r * nx..(r + 1) * nx;
                let gd = dir.apply(&mut d[at.clone()], &g[at.clone()], &s[at.clone()]);
                row.copy_from_slice(&d[at]);
                parts[r] = Partial { sum: gd, ..Partial::default() };
            });
            // (12): sum t d over A - P is <d, K d>, d being zero elsewhere.
            let td = op.convolve_columns();
            let gd = reduce(&self.row_partials).sum;
            let alpha = if td > 0.0 && (gd / td).is_finite() { gd / td } else { 0.0 };
            if alpha > 0.0 {
                cg.last_step = alpha;
            }
            let step = Step { alpha, reentry: cg.last_step, mean, cap, window };
            op.inverse_rows(self.step_rows(rows), |task, r, t| task.row(&step, r, Some(t)));
            cg.convolution_seconds += clock.elapsed().as_secs_f64();
            cg.convolutions += 1;
            alpha
        } else {
            let d = self.d.as_slice_mut().expect("standard layout");
            let g = self.g.as_slice().expect("standard layout");
            d.par_chunks_mut(nx).zip(g.par_chunks(nx)).zip(self.state.par_chunks(nx)).for_each(|((d, g), s)| {
                dir.apply(d, g, s);
            });
            let step = Step { alpha: 0.0, reentry: cg.last_step, mean, cap, window };
            self.step_rows(rows).for_each(|mut task| {
                for r in 0..task.parts.len() {
                    task.row(&step, r, None);
                }
            });
            0.0
        };
        let p = self.p.as_slice().expect("standard layout");
        // (14)-(16): the shift x that carries the load within the bounds.
        let banded = Banded { window, sums: WindowSums::of_rows(&self.row_windows), near: &self.near };
        let x = load::shift_from(p, &mut self.partials, target, &banded);
        if x != 0.0 {
            cg.shift_window = WINDOW_REACH * x.abs();
        }
        let next = GapSums::of_rows(&self.row_gaps, mean);
        // Linear: no shift is needed and no node changes its set, so
        // p_new = p - alpha d exactly and g holds K p_new + hi.
        let at_zero = reduce(&self.row_partials);
        let linear = x == 0.0 && at_zero.count[1] == 0;

        // F: projection, set changes and relative error (17). After a linear
        // step it has nothing to change: the error is pass E's, the pressure
        // off A - P is read from the state (`Workspace::settle`), and F is
        // skipped. Otherwise the next iteration convolves the pressure
        // afresh, and F is fused into those forward row transforms.
        let f = if linear && cg.linear_run < REFRESH {
            at_zero
        } else {
            let projection = Projection { x, alpha, cap };
            let d = self.d.as_slice().expect("standard layout");
            let p = self.p.as_slice_mut().expect("standard layout");
            let clock = Instant::now();
            let items = p
                .par_chunks_mut(span)
                .zip(self.state.par_chunks_mut(span))
                .zip(d.par_chunks(span))
                .zip(self.row_partials.par_chunks_mut(rows));
            op.forward_rows(items, |(((p, s), d), parts), r, row| {
                let at = r * nx..(r + 1) * nx;
                parts[r] = projection.apply(&mut p[at.clone()], &mut s[at.clone()], &d[at.clone()]);
                row.copy_from_slice(&p[at]);
            });
            cg.convolution_seconds += clock.elapsed().as_secs_f64();
            cg.rows_ready = true;
            reduce(&self.row_partials)
        };
        cg.conjugate = match cg.restart {
            Restart::Never => true,
            Restart::OnEntry => f.count[0] == 0,
        };
        cg.last_mean = Some(mean);
        if linear {
            cg.ahead = Some(next);
        }
        f.sum / target
    }

    /// Pass E's slices, one item per row task of `rows` grid rows.
    fn step_rows(&mut self, rows: usize) -> impl IndexedParallelIterator<Item = StepRows<'_>> {
        let span = rows * self.p.ncols();
        let p = self.p.as_slice_mut().expect("standard layout");
        let g = self.g.as_slice_mut().expect("standard layout");
        let d = self.d.as_slice().expect("standard layout");
        p.par_chunks_mut(span)
            .zip(g.par_chunks_mut(span))
            .zip(d.par_chunks(span))
            .zip(self.state.par_chunks(span))
            .zip(self.row_partials.par_chunks_mut(rows))
            .zip(self.row_gaps.par_chunks_mut(rows))
            .zip(self.row_windows.par_chunks_mut(rows))
            .zip(self.near.par_chunks_mut(rows))
            .map(|(((((((p, g), d), s), parts), gaps), windows), near)| StepRows {
                p,
                g,
                d,
                s,
                parts,
                gaps,
                windows,
                near,
            })
    }

    /// Makes `p` the pressure of the states: pass F, when skipped, leaves
    /// the base of pass E on the nodes out of `A - P` (the next pass E
    /// reads `p` on `A - P` only). `p_max` on `P`, zero out of contact.
    pub fn settle(&mut self, cap: f64) {
        let p = self.p.as_slice_mut().expect("standard layout");
        p.par_chunks_mut(CHUNK).zip(self.state.par_chunks(CHUNK)).for_each(|(p, s)| {
            for (p, &s) in p.iter_mut().zip(s) {
                match s {
                    FREE => {}
                    CAPPED => *p = cap,
                    _ => *p = 0.0,
                }
            }
        });
    }
}

/// Pass F, eqs. (14) and (17): the base of pass E shifted by the load
/// shift `x` and projected on `[0, p_max]`.
#[derive(Clone, Copy)]
struct Projection {
    /// Load shift (Pa).
    x: f64,
    /// CG step of pass E (Pa/m), to rebuild the pressure before it.
    alpha: f64,
    /// `p_max` (Pa).
    cap: f64,
}

impl Projection {
    /// Projects a row: `p` from the base to the new pressure, the states
    /// updated. Returns `sum |p - p_old|` (`sum`), the nodes that entered the
    /// contact or left the cap (`count[0]`) and those that changed set
    /// (`count[1]`). The pressure before the step is not kept: it is
    /// `base + alpha d` on `A - P`, `p_max` on `P` and zero elsewhere.
    fn apply(&self, p: &mut [f64], s: &mut [u8], d: &[f64]) -> Partial {
        let Projection { x, alpha, cap } = *self;
        let mut r = Partial::default();
        for ((p, s), &d) in p.iter_mut().zip(s.iter_mut()).zip(d) {
            let (base, old) = (*p, *s);
            // Most nodes stay out of contact: only their pressure is written.
            if old == ZERO && base + x <= 0.0 {
                *p = 0.0;
                continue;
            }
            let v = (base + x).clamp(0.0, cap);
            let new = if old == EXCLUDED { EXCLUDED } else { classify(v, cap) };
            *p = v;
            *s = new;
            if new != old {
                r.count[1] += 1;
                if old == ZERO || old == CAPPED {
                    r.count[0] += 1;
                }
            }
            let p_old = match old {
                FREE => base + alpha * d,
                CAPPED => cap,
                _ => 0.0,
            };
            // Nodes that stay on the cap add nothing either; skipping them
            // keeps the additions from waiting on each other.
            if v != p_old {
                r.sum += (v - p_old).abs();
            }
        }
        r
    }
}

/// Pass C, eq. (10): `d = (g - gbar) + beta d - shift` on `A - P`, zero
/// elsewhere.
#[derive(Clone, Copy)]
struct Direction {
    /// `gbar` (m).
    mean: f64,
    /// `R / R_old`, zero for a steepest-descent step.
    beta: f64,
    /// Keeps `sum d = 0` over `A - P` (m).
    shift: f64,
}

impl Direction {
    /// Updates `d` over a row; returns `sum (g - gbar) d` over `A - P` (m^2).
    fn apply(&self, d: &mut [f64], g: &[f64], s: &[u8]) -> f64 {
        let mut gd = 0.0;
        for ((d, &g), &s) in d.iter_mut().zip(g).zip(s) {
            if s == FREE {
                let x = g - self.mean;
                *d = x + self.beta * *d - self.shift;
                gd += x * *d;
            } else {
                *d = 0.0;
            }
        }
        gd
    }
}

/// The arrays of pass E over one row task, and the per-row results.
struct StepRows<'a> {
    p: &'a mut [f64],
    g: &'a mut [f64],
    d: &'a [f64],
    s: &'a [u8],
    /// One entry per grid row of the task, as the three below.
    parts: &'a mut [Partial],
    gaps: &'a mut [GapSums],
    windows: &'a mut [WindowSums],
    near: &'a mut [Vec<f64>],
}

impl StepRows<'_> {
    /// Pass E over row `r` of the task, with `t = K d` of the row when a
    /// step is taken.
    fn row(&mut self, step: &Step, r: usize, t: Option<&[f64]>) {
        let nx = self.p.len() / self.parts.len();
        let at = r * nx..(r + 1) * nx;
        (self.parts[r], self.gaps[r], self.windows[r]) = step.apply(
            &mut self.p[at.clone()],
            &mut self.g[at.clone()],
            &self.d[at.clone()],
            &self.s[at],
            t,
            &mut self.near[r],
        );
    }
}

/// Pass E, eq. (13): the step on `A - P`, candidates for re-entry (zero
/// pressure, negative gap) and release (capped, opening gap) with the
/// re-entry step. The gap is updated as if the step were linear,
/// `g - alpha t`, with the sums of pass A for the next iteration over the
/// present sets: they are used when the step is linear (no shift, no node
/// changes set), and pass F is then skipped.
#[derive(Clone, Copy)]
struct Step {
    /// CG step `alpha` (Pa/m), zero when none is taken.
    alpha: f64,
    /// Step of re-entry and release (Pa/m).
    reentry: f64,
    /// `gbar` (m).
    mean: f64,
    /// `p_max` (Pa).
    cap: f64,
    /// The load shift's window.
    window: Window,
}

impl Step {
    /// Steps a row: `p` becomes the base of the projection; `t = K d` of
    /// the row when a step is taken. Returns pass F's results at a zero
    /// shift (`sum |p - p_old|` when no node changes set, in `sum`, and the
    /// nodes that would change set, in `count[1]`), the gap sums of pass A
    /// over the present sets and the window sums of the base for the load
    /// shift, whose near nodes replace the row's list `near`.
    fn apply(
        &self,
        p: &mut [f64],
        g: &mut [f64],
        d: &[f64],
        s: &[u8],
        t: Option<&[f64]>,
        near: &mut Vec<f64>,
    ) -> (Partial, GapSums, WindowSums) {
        near.clear();
        let mut acc = (Partial::default(), GapSums::new(self.mean), WindowSums::default());
        let nodes = p.iter_mut().zip(g.iter_mut()).zip(d).zip(s);
        match t {
            Some(t) if self.alpha > 0.0 => {
                for ((((p, g), &d), &s), &t) in nodes.zip(t) {
                    self.node::<true>(p, g, d, s, t, &mut acc, near);
                }
            }
            _ => {
                for (((p, g), &d), &s) in nodes {
                    self.node::<false>(p, g, d, s, 0.0, &mut acc, near);
                }
            }
        }
        acc
    }

    /// One node of [`Step::apply`]; `STEP`: the gap is updated by `-alpha t`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn node<const STEP: bool>(
        &self,
        p: &mut f64,
        g: &mut f64,
        d: f64,
        s: u8,
        t: f64,
        (r, gaps, sums): &mut (Partial, GapSums, WindowSums),
        near: &mut Vec<f64>,
    ) {
        let Step { alpha, reentry, mean, cap, window } = *self;
        // What pass F would find at a zero shift: the node's set kept while
        // its base stays within its own bound(s).
        let base = match s {
            FREE => {
                let b = *p - alpha * d;
                if b > 0.0 && b < cap {
                    r.sum += (*p - b).abs();
                } else {
                    r.count[1] += 1;
                }
                b
            }
            ZERO => {
                let b = -reentry * (*g - mean);
                // As pass F: a base that is not <= 0 (NaN too) leaves the set.
                r.count[1] += usize::from(b > 0.0 || b.is_nan());
                b
            }
            CAPPED => {
                let b = cap - reentry * (*g - mean);
                r.count[1] += usize::from(b < cap || b.is_nan());
                b
            }
            _ => f64::NEG_INFINITY,
        };
        if STEP {
            *g -= alpha * t;
        }
        *p = base;
        gaps.add(*g, d, s);
        window.add(base, sums, near);
    }
}
