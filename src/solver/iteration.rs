//! One iteration of the capped conjugate gradient as six fused passes over
//! the nodes, each run by rayon over fixed chunks whose partial sums are
//! reduced in chunk order (the result does not depend on the thread count).
//!
//! Passes (equation numbers of the paper):
//! * A: `g = K p + hi` (7), sums over `A - P` for the mean gap (8);
//! * B: `R = sum (g - gbar)^2` over `A - P` (9);
//! * C: conjugate direction `d` on `A - P` (10), `sum g d` (12);
//! * D: `sum t d` with `t = K d` (12);
//! * E: step (13), re-entry and release candidates, first load sum;
//! * F: projection on `[0, p_max]` with the load shift (14)-(16), changes of
//!   the active sets, relative error (17).
//!
//! The gap array keeps `K p + hi`; the mean `gbar` is subtracted on the fly.
//! A one-byte state per node (zero, free, capped) stands for `p` in the
//! passes that only need the sets.

use std::time::Instant;

use ndarray::Array2;
use rayon::prelude::*;

use super::load;
use crate::elastic::ElasticOperator;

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

/// Partial results of one chunk of a pass.
#[derive(Clone, Copy, Debug)]
pub(super) struct Partial {
    pub sum: [f64; 2],
    pub count: [usize; 2],
    pub max: f64,
}

impl Default for Partial {
    fn default() -> Self {
        Partial { sum: [0.0; 2], count: [0; 2], max: f64::NEG_INFINITY }
    }
}

/// Adds the partials in chunk order.
pub(super) fn reduce(parts: &[Partial]) -> Partial {
    parts.iter().fold(Partial::default(), |a, b| Partial {
        sum: [a.sum[0] + b.sum[0], a.sum[1] + b.sum[1]],
        count: [a.count[0] + b.count[0], a.count[1] + b.count[1]],
        max: a.max.max(b.max),
    })
}

/// What the iterations carry from one to the next besides the arrays.
pub(super) struct CgState {
    /// Whether the next direction may be conjugate (no node entered the
    /// contact or left the cap in the last iteration).
    conjugate: bool,
    /// `R_old` of eq. (11).
    g_norm_old: f64,
    /// Last positive CG step (Pa/m), used for re-entry when no CG step is made.
    last_step: f64,
    /// Time spent in convolutions (s) and their number.
    pub convolution_seconds: f64,
    pub convolutions: usize,
}

impl CgState {
    /// A fresh start; `first_step` (Pa/m) is the re-entry step until the
    /// first CG step is known.
    pub fn new(first_step: f64) -> Self {
        CgState { conjugate: false, g_norm_old: 0.0, last_step: first_step, convolution_seconds: 0.0, convolutions: 0 }
    }
}

/// The working arrays of a solver, allocated once per grid.
pub(super) struct Workspace {
    /// Pressure (Pa).
    pub p: Array2<f64>,
    /// `K p + hi` (m).
    g: Array2<f64>,
    /// Search direction (m).
    d: Array2<f64>,
    /// `K d` (m), then the previous pressure (Pa).
    t: Array2<f64>,
    /// Zero, free or capped, per node.
    pub state: Vec<u8>,
    /// One partial result per chunk.
    pub partials: Vec<Partial>,
}

impl Workspace {
    pub fn new(shape: (usize, usize)) -> Self {
        let n = shape.0 * shape.1;
        Workspace {
            p: Array2::zeros(shape),
            g: Array2::zeros(shape),
            d: Array2::zeros(shape),
            t: Array2::zeros(shape),
            state: vec![ZERO; n],
            partials: vec![Partial::default(); n.div_ceil(CHUNK)],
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
        // A: gap of the current pressure (7) and the sums of (8).
        let clock = Instant::now();
        op.apply(self.p.view(), self.g.view_mut());
        cg.convolution_seconds += clock.elapsed().as_secs_f64();
        cg.convolutions += 1;
        let hi = separation.as_slice().expect("standard layout");
        let g = self.g.as_slice_mut().expect("standard layout");
        let d = self.d.as_slice().expect("standard layout");
        let state = &self.state;
        g.par_chunks_mut(CHUNK)
            .zip(hi.par_chunks(CHUNK))
            .zip(d.par_chunks(CHUNK))
            .zip(state.par_chunks(CHUNK))
            .zip(self.partials.par_iter_mut())
            .for_each(|((((g, hi), d), s), part)| {
                let mut r = Partial::default();
                for (((g, &h), &d), &s) in g.iter_mut().zip(hi).zip(d).zip(s) {
                    *g += h;
                    if s == FREE {
                        r.count[0] += 1;
                        r.sum[0] += *g;
                        r.sum[1] += d;
                    } else if s == CAPPED {
                        r.count[1] += 1;
                        r.max = r.max.max(*g);
                    }
                }
                *part = r;
            });
        let a = reduce(&self.partials);
        let n_free = a.count[0];
        // (8) the mean gap over A - P; with no free node, the largest gap on
        // P, so that no capped node shows an opening.
        let mean = if n_free > 0 {
            a.sum[0] / n_free as f64
        } else if a.count[1] > 0 {
            a.max
        } else {
            0.0
        };
        let sum_d_old = a.sum[1];

        // B: R of eq. (9).
        let g = self.g.as_slice().expect("standard layout");
        g.par_chunks(CHUNK).zip(state.par_chunks(CHUNK)).zip(self.partials.par_iter_mut()).for_each(
            |((g, s), part)| {
                let mut r = Partial::default();
                for (&g, &s) in g.iter().zip(s) {
                    if s == FREE {
                        let x = g - mean;
                        r.sum[0] += x * x;
                    }
                }
                *part = r;
            },
        );
        let g_norm = reduce(&self.partials).sum[0];
        let beta = if cg.conjugate && cg.g_norm_old > 0.0 { g_norm / cg.g_norm_old } else { 0.0 };
        cg.g_norm_old = g_norm;
        // Keeps sum(d) = 0 over A - P (the step load-neutral) when A - P changed.
        let d_shift = if n_free > 0 { beta * sum_d_old / n_free as f64 } else { 0.0 };

        // C: direction (10) and sum g d of (12).
        let d = self.d.as_slice_mut().expect("standard layout");
        d.par_chunks_mut(CHUNK)
            .zip(g.par_chunks(CHUNK))
            .zip(state.par_chunks(CHUNK))
            .zip(self.partials.par_iter_mut())
            .for_each(|(((d, g), s), part)| {
                let mut r = Partial::default();
                for ((d, &g), &s) in d.iter_mut().zip(g).zip(s) {
                    if s == FREE {
                        let x = g - mean;
                        *d = x + beta * *d - d_shift;
                        r.sum[0] += x * *d;
                    } else {
                        *d = 0.0;
                    }
                }
                *part = r;
            });
        let gd = reduce(&self.partials).sum[0];

        // D: step length (12) from t = K d.
        let mut alpha = 0.0;
        if n_free > 0 && g_norm > 0.0 {
            let clock = Instant::now();
            op.apply(self.d.view(), self.t.view_mut());
            cg.convolution_seconds += clock.elapsed().as_secs_f64();
            cg.convolutions += 1;
            let t = self.t.as_slice().expect("standard layout");
            let d = self.d.as_slice().expect("standard layout");
            t.par_chunks(CHUNK)
                .zip(d.par_chunks(CHUNK))
                .zip(state.par_chunks(CHUNK))
                .zip(self.partials.par_iter_mut())
                .for_each(|(((t, d), s), part)| {
                    let mut r = Partial::default();
                    for ((&t, &d), &s) in t.iter().zip(d).zip(s) {
                        if s == FREE {
                            r.sum[0] += t * d;
                        }
                    }
                    *part = r;
                });
            let td = reduce(&self.partials).sum[0];
            if td > 0.0 && (gd / td).is_finite() {
                alpha = gd / td;
            }
        }
        if alpha > 0.0 {
            cg.last_step = alpha;
        }
        let step = cg.last_step;

        // E: step on A - P (13); candidates for re-entry (zero pressure,
        // negative gap) and release (capped, opening gap), same step.
        let p = self.p.as_slice_mut().expect("standard layout");
        let p_old = self.t.as_slice_mut().expect("standard layout");
        let d = self.d.as_slice().expect("standard layout");
        p.par_chunks_mut(CHUNK)
            .zip(p_old.par_chunks_mut(CHUNK))
            .zip(g.par_chunks(CHUNK))
            .zip(d.par_chunks(CHUNK))
            .zip(state.par_chunks(CHUNK))
            .zip(self.partials.par_iter_mut())
            .for_each(|(((((p, po), g), d), s), part)| {
                let mut r = Partial::default();
                for ((((p, po), &g), &d), &s) in p.iter_mut().zip(po).zip(g).zip(d).zip(s) {
                    *po = *p;
                    let base = match s {
                        FREE => *p - alpha * d,
                        ZERO => -step * (g - mean),
                        CAPPED => cap - step * (g - mean),
                        _ => f64::NEG_INFINITY,
                    };
                    *p = base;
                    if s != EXCLUDED {
                        r.max = r.max.max(base.abs());
                    }
                    if base >= cap {
                        r.sum[0] += cap;
                    } else if base > 0.0 {
                        r.sum[0] += base;
                        r.count[0] += 1;
                    }
                }
                *part = r;
            });
        let e = reduce(&self.partials);
        // (14)-(16): the shift x that carries the load within the bounds.
        let x = load::shift_from(p, &mut self.partials, target, cap, (e.sum[0], e.count[0]), e.max);

        // F: projection, set changes and relative error (17).
        let p_old = self.t.as_slice().expect("standard layout");
        let state = &mut self.state;
        p.par_chunks_mut(CHUNK)
            .zip(state.par_chunks_mut(CHUNK))
            .zip(p_old.par_chunks(CHUNK))
            .zip(self.partials.par_iter_mut())
            .for_each(|(((p, s), po), part)| {
                let mut r = Partial::default();
                for ((p, s), &po) in p.iter_mut().zip(s.iter_mut()).zip(po) {
                    let v = (*p + x).clamp(0.0, cap);
                    let new = if *s == EXCLUDED { EXCLUDED } else { classify(v, cap) };
                    if (*s == ZERO && new != ZERO) || (*s == CAPPED && new != CAPPED) {
                        r.count[0] += 1;
                    }
                    *p = v;
                    *s = new;
                    r.sum[0] += (v - po).abs();
                }
                *part = r;
            });
        let f = reduce(&self.partials);
        cg.conjugate = f.count[0] == 0;
        f.sum[0] / target
    }
}
