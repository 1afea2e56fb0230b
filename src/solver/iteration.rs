//! One iteration of the capped conjugate gradient, steps 1-10 of
//! docs/algorithm.md. [`Workspace::iterate`] is the driver; each of its
//! steps runs a kernel of [`super::passes`] over blocks of grid rows, most
//! of them inside a row stage of a convolution while the row is in cache:
//!
//! * the gap, steps 1-2, eqs. (7)-(8): pass A in the inverse rows of `K p`;
//!   nothing after a linear step, which has updated the gap already;
//! * the residual, step 3, eq. (9): from the sums of pass A; pass B only
//!   when that would cancel;
//! * the direction and the step, steps 4-7, eqs. (10)-(13): pass C in the
//!   forward rows of `K d`, `<d, K d>` from its spectrum (pass D), pass E in
//!   its inverse rows (`K d` is never stored);
//! * the load shift, step 8, eqs. (14)-(16): from the window sums of pass E
//!   while Newton's steps stay within the window;
//! * the projection and the error, steps 8 and 10, eqs. (14) and (17):
//!   pass F in the forward rows of the next iteration's `K p`, or skipped
//!   after a linear step.
//!
//! What an iteration leaves the next, besides the arrays, is [`CgState`]:
//! how the next gap is found ([`NextGap`]) and whether the next direction is
//! conjugate ([`NextDirection`]).
//!
//! Between iterations `p` is the pressure on `A - P` only: after a skipped
//! pass F the other nodes keep their trial pressure, and
//! [`Workspace::complete_pressure`] makes `p` whole from the states before
//! the solution is read.
//!
//! The passes fused into transforms sum per grid row, the others per chunk
//! of [`CHUNK`] nodes, and both merge their sums in order: the result does
//! not depend on the number of threads.

use std::time::Instant;

use ndarray::Array2;
use rayon::prelude::*;

use super::Restart;
use super::load::{self, LoadSum, Window, WindowedLoad};
use super::nodes::{CHUNK, NodeState, ordered_sum};
use super::passes::{Direction, GapSums, Projection, ProjectionTally, Step, StepSums, gap_row};
use crate::elastic::{ElasticOperator, RowBlocks, Stage};

/// Linear gap updates allowed in a row before the gap is convolved afresh
/// (bounds the drift of the running update to round-off).
const MAX_GAP_UPDATES: usize = 50;
/// Shifts within this many times the last non-zero one are taken from the
/// window.
const WINDOW_REACH: f64 = 16.0;
/// Near-bound nodes a grid row can list, as a share of its nodes (1 in 8).
const NEAR_BOUND_SHARE: usize = 8;

/// What the iterations hold fixed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Imposed {
    /// The load: every iteration ends with the pressure sum `W / Delta`
    /// (Pa) that carries the mean pressure `W / (Lx Ly)` (Pa), by the load
    /// shift; the mean gap over `A - P` stands for the approach.
    Load {
        /// `W / (Lx Ly)` (Pa).
        mean_pressure: f64,
        /// `W / Delta` (Pa).
        pressure_sum: f64,
    },
    /// The rigid approach `w` (m): the gap of eq. (2) is `g - w`, the load
    /// is free, and the projection has no load shift (displacement
    /// control).
    Approach(f64),
}

/// How the next iteration finds its gap `g = K p + hi` (step 1).
#[derive(Clone, Copy, Debug, PartialEq)]
enum NextGap {
    /// By a convolution of `p` (the first iteration).
    Convolve,
    /// By a convolution whose forward row transforms pass F has done, fused:
    /// the operator holds the row spectra of `p`.
    ConvolveTransformedRows,
    /// Already in the gap array: the last step was linear (no load shift, no
    /// node changed set, so `p_new = p - alpha d` exactly) and pass E
    /// updated `g` by `-alpha K d`, taking its `sums` over the sets;
    /// `updates` such updates since the gap was last convolved.
    Updated { sums: GapSums, updates: usize },
}

/// The gap of step 1 as the iteration finds it.
struct Gap {
    /// Its sums over the sets.
    sums: GapSums,
    /// Linear updates it has had since it was last convolved.
    updates: usize,
}

/// Whether the next direction is conjugate to the last (step 4, change 4).
#[derive(Clone, Copy, Debug, PartialEq)]
enum NextDirection {
    /// Steepest descent, `beta = 0`: the first iteration, or a restart.
    SteepestDescent,
    /// Conjugate: `beta = R / R_old`, `R_old` the last iteration's `R`
    /// (eq. 11).
    Conjugate { previous_residual: f64 },
}

impl NextDirection {
    /// `beta` of eq. (10) for this iteration's residual `R` (m^2).
    fn beta(self, residual: f64) -> f64 {
        match self {
            NextDirection::Conjugate { previous_residual } if previous_residual > 0.0 => residual / previous_residual,
            NextDirection::Conjugate { .. } | NextDirection::SteepestDescent => 0.0,
        }
    }

    /// The direction after an iteration whose residual was `residual` and
    /// whose projection brought `entries` nodes into the contact or off the
    /// cap, by the rule `restart`.
    fn after(restart: Restart, entries: usize, residual: f64) -> NextDirection {
        let conjugate = match restart {
            Restart::Never => true,
            Restart::OnEntry => entries == 0,
        };
        if conjugate {
            NextDirection::Conjugate { previous_residual: residual }
        } else {
            NextDirection::SteepestDescent
        }
    }
}

/// What the iterations carry from one to the next besides the arrays.
pub(super) struct CgState {
    /// When the direction restarts.
    restart: Restart,
    /// How the next iteration finds its gap.
    next_gap: NextGap,
    /// Whether the next direction is conjugate.
    next_direction: NextDirection,
    /// Step of re-entry and release (Pa/m): the last positive CG step, the
    /// one given before the first.
    reentry_step: f64,
    /// Mean gap of the last iteration (m), zero before the first: the
    /// reference about which pass A sums the squares of the gap for the next
    /// `R`.
    previous_mean: f64,
    /// Half-width of the load shift's window (Pa), from the last non-zero
    /// shift.
    window_half_width: f64,
    /// Time spent in convolutions (s), with the passes fused into them.
    pub convolution_seconds: f64,
    /// Convolutions done.
    pub convolutions: usize,
}

impl CgState {
    /// Makes the next direction the steepest descent (a restart).
    pub fn restart_direction(&mut self) {
        self.next_direction = NextDirection::SteepestDescent;
    }

    /// A fresh start; `first_step` (Pa/m) is the re-entry step until the
    /// first CG step is known.
    pub fn new(first_step: f64, restart: Restart) -> Self {
        CgState {
            restart,
            next_gap: NextGap::Convolve,
            next_direction: NextDirection::SteepestDescent,
            reentry_step: first_step,
            previous_mean: 0.0,
            window_half_width: 0.0,
            convolution_seconds: 0.0,
            convolutions: 0,
        }
    }
}

/// What the passes find over each grid row, kept until the rows are merged
/// in row order: one array per pass, so that the threads writing one pass's
/// sums of neighbouring rows share as few cache lines as they can.
struct RowSums {
    /// Pass A: the gap sums of a fresh convolution.
    gap: Vec<GapSums>,
    /// Pass C: `sum (g - gbar) d` (m^2).
    gap_dot_direction: Vec<f64>,
    /// Pass E.
    step: Vec<StepSums>,
    /// Pass F.
    projected: Vec<ProjectionTally>,
}

impl RowSums {
    /// Zeroed sums for `rows` grid rows.
    fn new(rows: usize) -> Self {
        RowSums {
            gap: vec![GapSums::default(); rows],
            gap_dot_direction: vec![0.0; rows],
            step: vec![StepSums::default(); rows],
            projected: vec![ProjectionTally::default(); rows],
        }
    }
}

/// One block's share of [`RowSums`].
struct BlockSums<'a> {
    gap: &'a mut [GapSums],
    gap_dot_direction: &'a mut [f64],
    step: &'a mut [StepSums],
    projected: &'a mut [ProjectionTally],
}

/// One row's entries of [`RowSums`].
struct Sums<'a> {
    gap: &'a mut GapSums,
    gap_dot_direction: &'a mut f64,
    step: &'a mut StepSums,
    projected: &'a mut ProjectionTally,
}

/// The working arrays of a solver, allocated once per grid.
pub(super) struct Workspace {
    /// Pressure (Pa) on `A - P`; off it, after a skipped pass F, the trial
    /// pressure of pass E until [`Workspace::complete_pressure`].
    pub p: Array2<f64>,
    /// `K p + hi` (m); the mean gap is subtracted on the fly.
    gap: Array2<f64>,
    /// Search direction `d` (m), zero off `A - P`.
    direction: Array2<f64>,
    /// The state of each node.
    pub state: Vec<NodeState>,
    /// The load sums of a pass of the load shift, one per chunk.
    pub chunk_loads: Vec<LoadSum>,
    /// The sums of pass B, one per chunk.
    chunk_residuals: Vec<f64>,
    /// What the passes find, per grid row.
    rows: RowSums,
    /// The near-bound nodes of pass E, one list per grid row, each with a
    /// fixed capacity: which rows overflow does not depend on how the rows
    /// are split between threads.
    near_bound: Vec<Vec<f64>>,
}

/// The workspace's slices of one block of whole grid rows (a task of the
/// operator's row stages).
struct RowBlock<'a> {
    nx: usize,
    hi: &'a [f64],
    p: &'a mut [f64],
    gap: &'a mut [f64],
    direction: &'a mut [f64],
    state: &'a mut [NodeState],
    sums: BlockSums<'a>,
    near_bound: &'a mut [Vec<f64>],
}

/// The workspace's slices of one grid row.
struct Row<'a> {
    hi: &'a [f64],
    p: &'a mut [f64],
    gap: &'a mut [f64],
    direction: &'a mut [f64],
    state: &'a mut [NodeState],
    sums: Sums<'a>,
    near_bound: &'a mut Vec<f64>,
}

impl RowBlock<'_> {
    /// Grid rows in the block.
    fn rows(&self) -> usize {
        self.near_bound.len()
    }

    /// Row `r` of the block.
    fn row(&mut self, r: usize) -> Row<'_> {
        let at = r * self.nx..(r + 1) * self.nx;
        Row {
            hi: &self.hi[at.clone()],
            p: &mut self.p[at.clone()],
            gap: &mut self.gap[at.clone()],
            direction: &mut self.direction[at.clone()],
            state: &mut self.state[at],
            sums: Sums {
                gap: &mut self.sums.gap[r],
                gap_dot_direction: &mut self.sums.gap_dot_direction[r],
                step: &mut self.sums.step[r],
                projected: &mut self.sums.projected[r],
            },
            near_bound: &mut self.near_bound[r],
        }
    }
}

impl Workspace {
    /// Arrays for a grid of `shape` (rows, columns).
    pub fn new(shape: (usize, usize)) -> Self {
        let n = shape.0 * shape.1;
        Workspace {
            p: Array2::zeros(shape),
            gap: Array2::zeros(shape),
            direction: Array2::zeros(shape),
            state: vec![NodeState::OutOfContact; n],
            chunk_loads: vec![LoadSum::default(); n.div_ceil(CHUNK)],
            chunk_residuals: vec![0.0; n.div_ceil(CHUNK)],
            rows: RowSums::new(shape.0),
            near_bound: (0..shape.0).map(|_| Vec::with_capacity(shape.1.div_ceil(NEAR_BOUND_SHARE))).collect(),
        }
    }

    /// Bytes the arrays of [`Workspace::new`] hold for `shape`: pressure,
    /// gap and direction (8 B a node each), the node states (1 B), the
    /// near-bound lists (`nx / NEAR_BOUND_SHARE` reals a row) and the per-row
    /// and per-chunk sums.
    pub fn bytes(shape: (usize, usize)) -> u64 {
        let (rows, nx) = shape;
        let n = (rows * nx) as u64;
        let per_row = size_of::<GapSums>()
            + size_of::<f64>()
            + size_of::<StepSums>()
            + size_of::<ProjectionTally>()
            + nx.div_ceil(NEAR_BOUND_SHARE) * size_of::<f64>();
        let per_chunk = size_of::<LoadSum>() + size_of::<f64>();
        n * (3 * size_of::<f64>() + size_of::<NodeState>()) as u64
            + (rows * per_row) as u64
            + (n.div_ceil(CHUNK as u64) * per_chunk as u64)
    }

    /// Gives away the gap and direction arrays (for a solution's maps; their
    /// contents are left as they are) and leaves them empty until
    /// [`Workspace::ready_scratch`] allocates them again.
    pub fn hand_over_scratch(&mut self) -> (Array2<f64>, Array2<f64>) {
        (std::mem::take(&mut self.gap), std::mem::take(&mut self.direction))
    }

    /// Allocates the gap and direction arrays if a solution took them. A
    /// solve writes the gap before it reads it and starts the direction at
    /// zero, so fresh arrays serve as well as kept ones.
    pub fn ready_scratch(&mut self) {
        let shape = self.p.dim();
        if self.gap.dim() != shape {
            self.gap = Array2::zeros(shape);
        }
        if self.direction.dim() != shape {
            self.direction = Array2::zeros(shape);
        }
    }

    /// One iteration with the initial separation `hi` (m), the cap `p_max`
    /// (Pa) and what is held fixed, the load or the rigid approach; returns
    /// the relative error of eq. (17).
    pub fn iterate(
        &mut self,
        op: &mut ElasticOperator,
        hi: &Array2<f64>,
        cap: f64,
        imposed: Imposed,
        cg: &mut CgState,
    ) -> f64 {
        let hi = hi.as_slice().expect("standard layout");
        // Steps 1-2, (7)-(8): the gap and its mean over A - P; under
        // displacement control the given approach takes the mean's place.
        let Gap { sums: gap, updates } = self.gap(op, hi, cg);
        let mean = match imposed {
            Imposed::Load { .. } => gap.mean(),
            Imposed::Approach(w) => w,
        };
        // Step 3, (9).
        let residual = self.residual(&gap, mean, cg.previous_mean);
        // Steps 4-5, (10)-(11), change 1: the shift keeps sum d = 0 over
        // A - P (the step load-neutral) when A - P changed; the load is free
        // under displacement control.
        let beta = cg.next_direction.beta(residual);
        let shift = match imposed {
            Imposed::Load { .. } if gap.n_free > 0 => beta * gap.sum_d / gap.n_free as f64,
            Imposed::Load { .. } | Imposed::Approach(_) => 0.0,
        };
        let direction = Direction { mean, beta, shift };
        // Steps 6-7, (12)-(13).
        let window = Window { half_width: cg.window_half_width, cap };
        let alpha = self.direction_and_step(op, hi, direction, gap.n_free > 0 && residual > 0.0, window, cg);
        // Step 8, (14)-(16), change 3; none under displacement control, whose
        // pressure sum is the trial pressure's clipped at a zero shift.
        let (shift, pressure_sum) = match imposed {
            Imposed::Load { pressure_sum, .. } => (self.load_shift(pressure_sum, window), pressure_sum),
            Imposed::Approach(_) => (0.0, self.unshifted_load(window)),
        };
        if shift != 0.0 {
            cg.window_half_width = WINDOW_REACH * shift.abs();
        }
        // Steps 8 and 10, (14) and (17). A linear step leaves the projection
        // nothing to change: its error is pass E's at a zero shift, the gap
        // E updated is the next iteration's, and pass F is skipped (the
        // pressure off A - P is read from the states). Otherwise the next
        // iteration convolves the pressure afresh, and F is fused into
        // those forward row transforms.
        let unshifted = ordered_sum(self.rows.step.iter().map(|r| r.unshifted));
        let linear = shift == 0.0 && unshifted.set_changes == 0;
        let updates = updates + 1;
        let projected = if linear && updates <= MAX_GAP_UPDATES {
            cg.next_gap = NextGap::Updated { sums: ordered_sum(self.rows.step.iter().map(|r| r.next_gap)), updates };
            unshifted
        } else {
            cg.next_gap = NextGap::ConvolveTransformedRows;
            self.project(op, hi, Projection { shift, alpha, cap }, cg)
        };
        // Step 9, change 4.
        cg.next_direction = NextDirection::after(cg.restart, projected.entries, residual);
        cg.previous_mean = mean;
        if pressure_sum > 0.0 {
            projected.pressure_change / pressure_sum
        } else if projected.pressure_change > 0.0 {
            // Every node left the contact: as far from the answer as can be.
            1.0
        } else {
            0.0
        }
    }

    /// Steps 1-2, eq. (7): the gap of the present pressure and its sums over
    /// the sets, with the linear updates it has had since it was last
    /// convolved.
    fn gap(&mut self, op: &mut ElasticOperator, hi: &[f64], cg: &mut CgState) -> Gap {
        match cg.next_gap {
            NextGap::Updated { sums, updates } => Gap { sums, updates },
            NextGap::Convolve => {
                self.transform_pressure_rows(op, hi, cg);
                Gap { sums: self.convolve_gap(op, hi, cg), updates: 0 }
            }
            NextGap::ConvolveTransformedRows => Gap { sums: self.convolve_gap(op, hi, cg), updates: 0 },
        }
    }

    /// The forward row transforms of `K p`, where no pass F did them.
    fn transform_pressure_rows(&mut self, op: &mut ElasticOperator, hi: &[f64], cg: &mut CgState) {
        let clock = Instant::now();
        let blocks = op.row_blocks();
        op.forward_rows(self.blocks(hi, blocks), |block, r, row| row.copy_from_slice(block.row(r).p));
        cg.convolution_seconds += clock.elapsed().as_secs_f64();
    }

    /// The rest of the convolution `K p` from its row spectra, with pass A
    /// fused into the inverse rows: `g = K p + hi` and its sums, the squares
    /// about the previous mean gap.
    fn convolve_gap(&mut self, op: &mut ElasticOperator, hi: &[f64], cg: &mut CgState) -> GapSums {
        debug_assert_eq!(op.stage(), Stage::RowsTransformed, "the forward rows of K p are done");
        let clock = Instant::now();
        let reference = cg.previous_mean;
        let blocks = op.row_blocks();
        op.convolve_columns();
        op.inverse_rows(self.blocks(hi, blocks), |block, r, u| {
            let row = block.row(r);
            *row.sums.gap = gap_row(row.gap, u, row.hi, row.direction, row.state, reference);
        });
        cg.convolution_seconds += clock.elapsed().as_secs_f64();
        cg.convolutions += 1;
        ordered_sum(self.rows.gap.iter().copied())
    }

    /// Step 3, eq. (9): `R = sum (g - m)^2` over `A - P` about `mean`, `m`:
    /// the mean gap `gbar` under load control, the approach under
    /// displacement control. From the sums of pass A about the previous
    /// mean `m0`: `sum (g - m0)^2 - n (gbar - m0)^2 + n (gbar - m)^2`. By a
    /// pass of its own (pass B) only when that difference would lose more
    /// than three digits to cancellation.
    fn residual(&mut self, gap: &GapSums, mean: f64, reference: f64) -> f64 {
        let n = gap.n_free as f64;
        let gbar = if gap.n_free > 0 { gap.sum_g / n } else { mean };
        let offset = n * (gbar - reference) * (gbar - reference);
        let residual = gap.sum_sq - offset + n * (gbar - mean) * (gbar - mean);
        let cancels = residual < 0.0 || offset > 1e3 * residual;
        if !cancels {
            return residual;
        }
        let g = self.gap.as_slice().expect("standard layout");
        g.par_chunks(CHUNK).zip(self.state.par_chunks(CHUNK)).zip(self.chunk_residuals.par_iter_mut()).for_each(
            |((g, s), part)| {
                let mut sum = 0.0;
                for (&g, &s) in g.iter().zip(s) {
                    if s == NodeState::Free {
                        let x = g - mean;
                        sum += x * x;
                    }
                }
                *part = sum;
            },
        );
        ordered_sum(self.chunk_residuals.iter().copied())
    }

    /// Steps 4-7, eqs. (10)-(13): the direction `d` (pass C), the CG step
    /// `alpha = sum (g - gbar) d / <d, K d>` and the step to the trial
    /// pressure (pass E). With a step to take, C is fused into the forward
    /// rows of `K d`, `<d, K d>` comes from its spectrum (pass D: `d` is zero
    /// off `A - P`, so it is `sum t d` over `A - P`) and E is fused into the
    /// inverse rows; otherwise C and E are one plain pass with no step.
    /// Returns `alpha` (Pa/m), zero when no step is taken.
    fn direction_and_step(
        &mut self,
        op: &mut ElasticOperator,
        hi: &[f64],
        direction: Direction,
        take_step: bool,
        window: Window,
        cg: &mut CgState,
    ) -> f64 {
        let blocks = op.row_blocks();
        let (mean, cap) = (direction.mean, window.cap);
        if !take_step {
            let step = Step { alpha: 0.0, reentry: cg.reentry_step, mean, cap, window };
            self.blocks(hi, blocks).for_each(|mut block| {
                for r in 0..block.rows() {
                    let row = block.row(r);
                    *row.sums.gap_dot_direction = direction.apply(row.direction, row.gap, row.state);
                    *row.sums.step = step.apply(row.p, row.gap, row.direction, row.state, None, row.near_bound);
                }
            });
            return 0.0;
        }
        let clock = Instant::now();
        op.forward_rows(self.blocks(hi, blocks), |block, r, row_in| {
            let row = block.row(r);
            *row.sums.gap_dot_direction = direction.apply(row.direction, row.gap, row.state);
            row_in.copy_from_slice(row.direction);
        });
        let td = op.convolve_columns();
        let gd = ordered_sum(self.rows.gap_dot_direction.iter().copied());
        let alpha = if td > 0.0 && (gd / td).is_finite() { gd / td } else { 0.0 };
        if alpha > 0.0 {
            cg.reentry_step = alpha;
        }
        let step = Step { alpha, reentry: cg.reentry_step, mean, cap, window };
        op.inverse_rows(self.blocks(hi, blocks), |block, r, t| {
            let row = block.row(r);
            *row.sums.step = step.apply(row.p, row.gap, row.direction, row.state, Some(t), row.near_bound);
        });
        cg.convolution_seconds += clock.elapsed().as_secs_f64();
        cg.convolutions += 1;
        alpha
    }

    /// Step 8, eqs. (14)-(16): the load shift (Pa) of the trial pressure,
    /// from the window sums of pass E while Newton's steps stay within the
    /// window, by passes over the nodes outside it.
    fn load_shift(&mut self, pressure_sum: f64, window: Window) -> f64 {
        let sums = ordered_sum(self.rows.step.iter().map(|r| r.window));
        let windowed = WindowedLoad { window, sums, near_bound: &self.near_bound };
        let trial = self.p.as_slice().expect("standard layout");
        load::shift_from(trial, &mut self.chunk_loads, pressure_sum, &windowed)
    }

    /// The sum of the trial pressure clipped to `[0, p_max]` at a zero
    /// shift (Pa): the pressure sum after the projection under displacement
    /// control, from the window sums of pass E.
    fn unshifted_load(&self, window: Window) -> f64 {
        let sums = ordered_sum(self.rows.step.iter().map(|r| r.window));
        WindowedLoad { window, sums, near_bound: &self.near_bound }.unshifted_load()
    }

    /// Steps 8 and 10, eqs. (14) and (17): pass F, fused into the forward
    /// row transforms of the next iteration's `K p`.
    fn project(
        &mut self,
        op: &mut ElasticOperator,
        hi: &[f64],
        projection: Projection,
        cg: &mut CgState,
    ) -> ProjectionTally {
        let clock = Instant::now();
        let blocks = op.row_blocks();
        op.forward_rows(self.blocks(hi, blocks), |block, r, row_in| {
            let row = block.row(r);
            *row.sums.projected = projection.apply(row.p, row.state, row.direction);
            row_in.copy_from_slice(row.p);
        });
        cg.convolution_seconds += clock.elapsed().as_secs_f64();
        ordered_sum(self.rows.projected.iter().copied())
    }

    /// The workspace split into the operator's blocks of rows, with the
    /// initial separation `hi`.
    fn blocks<'a>(&'a mut self, hi: &'a [f64], blocks: RowBlocks) -> impl IndexedParallelIterator<Item = RowBlock<'a>> {
        let nx = self.p.ncols();
        let p = self.p.as_slice_mut().expect("standard layout");
        let gap = self.gap.as_slice_mut().expect("standard layout");
        let direction = self.direction.as_slice_mut().expect("standard layout");
        blocks
            .split_nodes(hi)
            .zip(blocks.split_nodes_mut(p))
            .zip(blocks.split_nodes_mut(gap))
            .zip(blocks.split_nodes_mut(direction))
            .zip(blocks.split_nodes_mut(&mut self.state))
            .zip(blocks.split_rows_mut(&mut self.rows.gap))
            .zip(blocks.split_rows_mut(&mut self.rows.gap_dot_direction))
            .zip(blocks.split_rows_mut(&mut self.rows.step))
            .zip(blocks.split_rows_mut(&mut self.rows.projected))
            .zip(blocks.split_rows_mut(&mut self.near_bound))
            .map(
                move |(
                    ((((((((hi, p), gap), direction), state), gap_sums), gap_dot_direction), step), projected),
                    near_bound,
                )| {
                    RowBlock {
                        nx,
                        hi,
                        p,
                        gap,
                        direction,
                        state,
                        sums: BlockSums { gap: gap_sums, gap_dot_direction, step, projected },
                        near_bound,
                    }
                },
            )
    }

    /// The pressure of the states, `p` left as it is (see
    /// [`Workspace::complete_pressure`]).
    #[cfg(test)]
    pub fn pressure(&self, cap: f64) -> Array2<f64> {
        let mut p = self.p.clone();
        for (p, &s) in p.iter_mut().zip(&self.state) {
            match s {
                NodeState::Free => {}
                NodeState::Capped => *p = cap,
                NodeState::OutOfContact | NodeState::Excluded => *p = 0.0,
            }
        }
        p
    }

    /// Makes `p` the pressure of the states: a skipped pass F leaves the
    /// trial pressure of pass E on the nodes out of `A - P` (the next pass E
    /// reads `p` on `A - P` only). `p_max` on `P`, zero out of contact.
    pub fn complete_pressure(&mut self, cap: f64) {
        let p = self.p.as_slice_mut().expect("standard layout");
        p.par_chunks_mut(CHUNK).zip(self.state.par_chunks(CHUNK)).for_each(|(p, s)| {
            for (p, &s) in p.iter_mut().zip(s) {
                match s {
                    NodeState::Free => {}
                    NodeState::Capped => *p = cap,
                    NodeState::OutOfContact | NodeState::Excluded => *p = 0.0,
                }
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::elastic::Boundary;
    use crate::solver::InitialPressure;
    use crate::solver::tests::random_problem;

    #[test]
    fn only_the_entry_rule_restarts_the_direction_and_only_after_an_entry() {
        let conjugate = NextDirection::Conjugate { previous_residual: 2.0 };
        assert_eq!(NextDirection::after(Restart::Never, 3, 2.0), conjugate);
        assert_eq!(NextDirection::after(Restart::OnEntry, 3, 2.0), NextDirection::SteepestDescent);
        assert_eq!(NextDirection::after(Restart::OnEntry, 0, 2.0), conjugate);
        assert_eq!(conjugate.beta(1.0), 0.5);
        assert_eq!(NextDirection::SteepestDescent.beta(1.0), 0.0);
        // After a residual of zero: steepest descent, not a division by zero.
        assert_eq!(NextDirection::Conjugate { previous_residual: 0.0 }.beta(1.0), 0.0);
    }

    #[test]
    fn the_gap_is_convolved_afresh_after_fifty_linear_updates_in_a_row() {
        // Past convergence every step is linear, so the gap would be updated
        // for ever without the refresh.
        let problem = random_problem(12, 16, 23, Boundary::Periodic, None, false);
        let mut solver = problem.solver();
        let pressure_sum = problem.mean_pressure * problem.heights.len() as f64;
        solver
            .initialise(
                InitialPressure::Uniform,
                Imposed::Load { mean_pressure: problem.mean_pressure, pressure_sum },
                f64::INFINITY,
            )
            .unwrap();
        let mut cg = CgState::new(1.0 / solver.self_compliance, Restart::Never);
        let (mut run, mut refreshes) = (0, 0);
        for _ in 0..160 {
            let convolutions = cg.convolutions;
            let updated = matches!(cg.next_gap, NextGap::Updated { .. });
            solver.work.iterate(
                &mut solver.op,
                &solver.separation,
                f64::INFINITY,
                Imposed::Load { mean_pressure: problem.mean_pressure, pressure_sum },
                &mut cg,
            );
            // A step costs one convolution (K d); a gap not updated, one more.
            assert!(cg.convolutions - convolutions <= if updated { 1 } else { 2 });
            match cg.next_gap {
                NextGap::Updated { updates, .. } => {
                    assert_eq!(updates, run + 1);
                    assert!(updates <= MAX_GAP_UPDATES);
                    assert_eq!(solver.op.stage(), Stage::Idle);
                    run = updates;
                }
                NextGap::ConvolveTransformedRows => {
                    refreshes += usize::from(run == MAX_GAP_UPDATES);
                    assert_eq!(solver.op.stage(), Stage::RowsTransformed, "pass F did the forward rows");
                    run = 0;
                }
                NextGap::Convolve => panic!("only the first iteration convolves from scratch"),
            }
        }
        assert!(refreshes >= 2, "{refreshes} runs of {MAX_GAP_UPDATES} linear updates");
    }
}
