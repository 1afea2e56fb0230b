//! The capped conjugate-gradient solver of the simplified elastic-perfectly
//! plastic contact (the paper's eqs. (7)-(17), with the changes written out in
//! `docs/algorithm.md`).
//!
//! The discrete problem: find nodal pressures `p` (Pa) with
//!
//! * `g = hi + K p - w` (eq. 2), `hi = max(z) - z` the initial separation of
//!   the composite surface `z` (m), `K` the elastic operator, `w` the rigid
//!   approach (m);
//! * `Delta sum(p) = W` (eq. 3), `Delta = dx dy`;
//! * `g = 0` where `0 < p < p_max`, `g >= 0` where `p = 0`, `g <= 0` where
//!   `p = p_max` (eqs. 4-6 with the cap; on capped nodes the negative gap is
//!   the plastic penetration the simplified model leaves unresolved).
//!
//! It is the minimum of `1/2 p.Kp + p.hi` over `0 <= p <= p_max` with the
//! load fixed, a convex quadratic programme with a unique solution.
//! The solver knows nothing of files and prints nothing.
//!
//! # Files
//!
//! * `mod.rs`: [`Solver`], its options, the initial pressure, the loop of
//!   iterations and the diagnostics of the solution;
//! * `iteration.rs`: one iteration, a driver whose steps carry the names of
//!   docs/algorithm.md, and what iterations pass on to the next;
//! * `passes.rs`: the work of each pass on one grid row;
//! * `load.rs`: the load shift and the initial load balance;
//! * `nodes.rs`: the node states, the chunks and the ordered sums every
//!   pass uses (it imports no other file of the solver; `load.rs` imports
//!   only it, `passes.rs` those two, `iteration.rs` all three).
//!
//! # Words
//!
//! * *Sets*: `A` the contact (`p > 0`), `P` the plastic zone (`p = p_max`),
//!   `A - P` the free contact. Each node has a state: out of contact, free,
//!   capped, or excluded (an undefined point that never touches).
//! * *Pressure sum*: `W / Delta`, the sum of nodal pressures (Pa) that
//!   carries the load `W`; every iteration ends with `sum p` equal to it.
//! * *Gap*: the array `g = K p + hi` (m); the gap of eq. (2) is `g - w`, and
//!   the mean of `g` over `A - P`, `gbar`, stands for `w` during the
//!   iterations.
//! * *Residual* `R`: `sum (g - gbar)^2` over `A - P` (m^2), eq. (9).
//! * *Trial pressure* `p~`: the pressure after the CG step of eq. (13),
//!   before the projection: `p - alpha d` on `A - P`, `-alpha' (g - gbar)`
//!   out of contact (re-entry), `p_max - alpha' (g - gbar)` on the cap
//!   (release), minus infinity on excluded nodes; `alpha'` is the re-entry
//!   step, the last positive CG step.
//! * *Load shift* `x` (Pa): the constant with
//!   `sum clip(p~ + x, 0, p_max)` equal to the pressure sum; the projection
//!   is `p = clip(p~ + x, 0, p_max)` (eqs. (14)-(16), change 3).
//! * *Shift window*: the shifts `|x| <= w` for which the pass that makes
//!   `p~` also prepares the load sum, so that Newton's steps within it need
//!   no pass; the *near-bound* nodes, within `w` of 0 or `p_max`, are listed
//!   per grid row to be clipped at each `x`.
//! * *Linear step*: one with no load shift and no node changing set, so that
//!   `p_new = p - alpha d` exactly: the next gap is `g - alpha K d`, updated
//!   in place instead of convolved (at most 50 times in a row), and the
//!   projection, which has nothing to change, is skipped.
//! * *Pass*: a loop over the nodes, lettered after the steps of an
//!   iteration: A the gap, B the residual (when it cannot be had from A's
//!   sums), C the direction, D `<d, K d>` (from the spectrum, no loop), E
//!   the step, F the projection. A pass is *fused* when it runs inside a row
//!   stage of a convolution, on each row while it is in cache.
//! * *Row block*: the whole grid rows that one task of the operator's row
//!   stages transforms; the fused passes are handed one row of a block at a
//!   time.
//! * *Tally*: what a pass sums over a chunk of nodes or a grid row; tallies
//!   are merged in chunk or row order, so a solve gives the same bits on any
//!   number of threads.

mod iteration;
mod load;
mod nodes;
mod passes;
#[cfg(test)]
mod tests;

use std::ops::ControlFlow;
use std::time::Instant;

use ndarray::{Array2, ArrayView2, Zip};

use crate::elastic::{Boundary, ElasticError, ElasticOperator, Grid};
use iteration::{CgState, Imposed, Workspace};
use nodes::NodeState;

/// Relative margin below `p_max` above which a node counts as plastic.
pub const PLASTIC_MARGIN: f64 = 1e-9;

/// Errors from setting up or running a contact solve.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SolverError {
    /// The elastic operator could not be built.
    #[error(transparent)]
    Elastic(#[from] ElasticError),
    /// The grid has fewer than 2 nodes along x, or no row.
    #[error("the grid must have at least 2 nodes along x and one row (a profile), got {nx} x {ny}")]
    GridTooSmall {
        /// Nodes along x.
        nx: usize,
        /// Nodes along y.
        ny: usize,
    },
    /// The height array does not have the grid's shape.
    #[error("heights have shape {got:?}, the grid is {expected:?} (rows, columns)")]
    ShapeMismatch {
        /// Shape of the grid `(ny, nx)`.
        expected: (usize, usize),
        /// Shape received.
        got: (usize, usize),
    },
    /// A height is NaN or infinite.
    #[error("height at row {row}, column {col} is not finite ({value})")]
    NonFiniteHeight {
        /// Row (y index).
        row: usize,
        /// Column (x index).
        col: usize,
        /// The value.
        value: f64,
    },
    /// A parameter is zero, negative or not a number.
    #[error("{name} must be positive and finite, got {value}")]
    NonPositive {
        /// Which parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The iteration limit is zero.
    #[error("the iteration limit must be at least 1")]
    NoIterations,
    /// The mean pressure exceeds the yield pressure: even full contact, with
    /// every node at `p_max`, cannot carry the load.
    #[error(
        "mean pressure {mean_pressure} Pa exceeds p_max {pmax} Pa: the load cannot be carried even in full contact"
    )]
    InfeasibleLoad {
        /// Requested mean pressure (Pa).
        mean_pressure: f64,
        /// Yield pressure (Pa).
        pmax: f64,
    },
    /// With nodes kept out of contact, the others cannot carry the load even
    /// all at `p_max`.
    #[error(
        "mean pressure {mean_pressure} Pa exceeds p_max {pmax} Pa times the share {share} of points that may touch \
         (the others are undefined and kept out of contact): the load cannot be carried"
    )]
    InfeasibleOnContactable {
        /// Requested mean pressure (Pa).
        mean_pressure: f64,
        /// Yield pressure (Pa).
        pmax: f64,
        /// Fraction of the nodes that may touch.
        share: f64,
    },
    /// A periodic elastic contact at an approach of at least the mean
    /// separation: with a deflection of zero mean the surface cannot close
    /// every gap, and the load grows without bound.
    #[error(
        "approach {approach:.4e} m reaches the mean separation {full_contact:.4e} m of the periodic surface: with a \
         deflection of zero mean that is full contact under an unbounded load (give a smaller approach, or a cap p_max)"
    )]
    ApproachBeyondFullContact {
        /// The given approach (m).
        approach: f64,
        /// The mean of the initial separation `max(z) - z` (m).
        full_contact: f64,
    },
    /// Every node is excluded from contact.
    #[error("no node can touch: every point is undefined")]
    NothingToTouch,
    /// A parameter is not a finite number.
    #[error("{name} must be a finite number, got {value}")]
    NonFinite {
        /// Which parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A load or an approach so large for this surface and modulus that the
    /// pressures, deflections and elastic energy of its solve would overflow
    /// a double (past about 1e300): no finite answer could come of it.
    #[error(
        "the {what} {value:e} {} is far beyond the scale of this surface and modulus: the pressures and the \
         elastic energy of its solve would overflow a double",
        if *.what == "approach" { "m" } else { "Pa" }
    )]
    BeyondDouble {
        /// `mean pressure` or `approach`.
        what: &'static str,
        /// The value given (Pa or m).
        value: f64,
    },
    /// A solve ended with a number that is not finite: never reported as
    /// an answer.
    #[error("the solve's {what} came out as {value}, not a number an answer can have")]
    NonFiniteResult {
        /// Which quantity.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// An initial pressure has the wrong shape or holds negative or
    /// non-finite values.
    #[error("initial pressure is invalid: {0}")]
    InvalidInitialPressure(String),
}

/// Options of one solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverOptions {
    /// Accuracy goal on the relative change of pressure per iteration,
    /// eq. (17): `sum |p - p_old| / sum p`.
    pub tol: f64,
    /// Largest number of iterations.
    pub max_iter: usize,
    /// When the conjugate direction restarts from the steepest descent.
    pub restart: Restart,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions { tol: 1e-8, max_iter: 5000, restart: Restart::Never }
    }
}

impl SolverOptions {
    /// Refuses what no solve can run with: a tolerance that is not a
    /// positive number, an iteration limit of 0. (How loose a tolerance is
    /// sensible is the caller's business: [`crate::settings`].)
    pub fn check(&self) -> Result<(), SolverError> {
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(SolverError::NonPositive { name: "tolerance", value: self.tol });
        }
        if self.max_iter == 0 {
            return Err(SolverError::NoIterations);
        }
        Ok(())
    }
}

/// When the conjugate direction `d` of eq. (10) is reset to the gap
/// deviation (`beta = 0`, steepest descent on `A - P`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Restart {
    /// Never after the first iteration: `d` stays conjugate across changes
    /// of the contact and plastic sets (the default; 34-47 % fewer
    /// iterations than [`Restart::OnEntry`] on a rough 1024^2 surface,
    /// elastic or capped, periodic or not: `cargo run --release --example
    /// iteration_cost -- 1024 entry` against `-- 1024`; see
    /// `docs/algorithm.md`, change 4).
    #[default]
    Never,
    /// Whenever a node enters the contact or leaves the cap: the paper's
    /// re-entry flag `delta` of eq. (10).
    OnEntry,
}

impl Restart {
    /// `never` or `entry`.
    pub fn name(self) -> &'static str {
        match self {
            Restart::Never => "never",
            Restart::OnEntry => "entry",
        }
    }
}

impl std::str::FromStr for Restart {
    type Err = String;

    /// Parses `never` or `entry`.
    fn from_str(text: &str) -> Result<Restart, String> {
        match text {
            "never" => Ok(Restart::Never),
            "entry" => Ok(Restart::OnEntry),
            _ => Err(format!("unknown restart '{text}' (never or entry)")),
        }
    }
}

/// Where the iterations start.
#[derive(Clone, Copy, Debug)]
pub enum InitialPressure<'a> {
    /// Uniform pressure equal to the mean pressure on every node.
    Uniform,
    /// A previous solution (Pa), scaled to the new load (warm start).
    Given(ArrayView2<'a, f64>),
    /// The solution of this solver's last solve, as `Given` takes it,
    /// without a copy of it (uniform when there was none).
    Last,
}

/// Complementarity residuals of a solution, relative to the height range of
/// the surface (dimensionless). All zero for an exact solution.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Complementarity {
    /// Largest `|g|` on the free contact nodes `A - P` (`0 < p < p_max`).
    pub gap_on_contact: f64,
    /// Largest penetration `-g` on nodes out of contact (`p = 0`).
    pub penetration_outside: f64,
    /// Largest opening `g > 0` on capped nodes (`p = p_max`).
    pub opening_on_capped: f64,
    /// The length (m) the residuals are divided by: the height range, or
    /// the deflection range for a flat surface.
    pub scale_m: f64,
}

impl Complementarity {
    /// The largest of the three residuals.
    pub fn max(&self) -> f64 {
        self.gap_on_contact.max(self.penetration_outside).max(self.opening_on_capped)
    }
}

/// Why the iterations of a solve stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The relative pressure change reached the tolerance and the load is
    /// carried to 1e-9.
    Converged,
    /// The iteration limit came first.
    IterationLimit,
    /// The tolerance was reached but the load is not carried to 1e-9.
    LoadNotMet,
    /// The caller stopped the solve (its observer said so).
    Interrupted,
}

impl Termination {
    /// `converged`, `iteration_limit`, `load_not_met`, `interrupted`.
    pub fn name(self) -> &'static str {
        match self {
            Termination::Converged => "converged",
            Termination::IterationLimit => "iteration_limit",
            Termination::LoadNotMet => "load_not_met",
            Termination::Interrupted => "interrupted",
        }
    }
}

/// What a solve held fixed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Control {
    /// The mean nominal pressure (load control): the approach follows.
    Load,
    /// The rigid approach (displacement control): the load follows.
    Approach,
}

impl Control {
    /// `load` or `approach`.
    pub fn name(self) -> &'static str {
        match self {
            Control::Load => "load",
            Control::Approach => "approach",
        }
    }
}

/// The same case solved on every second point of the surface, for the
/// check of the discretisation ([`crate::contact::ContactBuilder::check_resolution`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfResolution {
    /// Area fraction `|A| / |D|` at half the resolution.
    pub area_fraction: f64,
    /// Plastic fraction `|P| / |A|` at half the resolution.
    pub plastic_fraction: f64,
    /// Whether that solve converged.
    pub converged: bool,
}

impl HalfResolution {
    /// The fractions of `solution`, a solve of the coarser grid.
    pub fn of(solution: &ContactSolution) -> Self {
        HalfResolution {
            area_fraction: solution.area_fraction(),
            plastic_fraction: solution.plastic_fraction(),
            converged: solution.converged,
        }
    }
}

/// The solution of one contact case.
#[derive(Clone, Debug)]
pub struct ContactSolution {
    /// Nodal pressure (Pa), shape `(ny, nx)`.
    pub pressure: Array2<f64>,
    /// Gap `hi + u - w` (m); zero on free contact nodes, negative on capped
    /// ones (the plastic penetration), positive outside the contact, NaN on
    /// excluded nodes.
    pub gap: Array2<f64>,
    /// Elastic deflection `u = K p` (m).
    pub deflection: Array2<f64>,
    /// Rigid approach `w` (m), from the highest point of the composite
    /// surface (where `hi = 0`): given under displacement control, else the
    /// mean of `hi + u` over the free contact nodes. For a periodic surface
    /// the deflection has zero mean.
    pub approach: f64,
    /// Mean nominal pressure `W / (Lx Ly)` (Pa): requested under load
    /// control, the sum of the solved pressure under displacement control.
    pub mean_pressure: f64,
    /// What the solve held fixed.
    pub control: Control,
    /// Yield pressure (Pa), `None` for elastic contact.
    pub pmax: Option<f64>,
    /// Iterations done.
    pub iterations: usize,
    /// Relative error eq. (17) after each iteration.
    pub error_history: Vec<f64>,
    /// The last relative error.
    pub error: f64,
    /// True when the error reached the tolerance within the iteration limit
    /// and the load is carried to 1e-9 (`termination` is `Converged`).
    pub converged: bool,
    /// Why the iterations stopped.
    pub termination: Termination,
    /// Complementarity residuals of the final state.
    pub residuals: Complementarity,
    /// Nodes with `p > 0`.
    pub contact_nodes: usize,
    /// Nodes with `p >= p_max (1 - 1e-9)`.
    pub plastic_nodes: usize,
    /// Contact nodes on the outer rows or columns of the grid (non-periodic
    /// only; a non-zero count means the scan is too small for the load).
    pub edge_contact_nodes: usize,
    /// `Delta sum(p) / W - 1`: the relative load error (zero under
    /// displacement control, where the load is what the pressure sums to).
    pub load_error: f64,
    /// Where the time of the solve went.
    pub timings: Timings,
    /// The same case at half the resolution, when a resolution check was
    /// asked for (the solver leaves it `None`; [`crate::contact::Contact`]
    /// fills it).
    pub half_resolution: Option<HalfResolution>,
}

/// Wall-clock time of one solve and of the FFT convolutions in it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timings {
    /// The whole solve, from the initial pressure to the diagnostics (s).
    pub total_seconds: f64,
    /// The iterations alone (s): `total_seconds` without the initial
    /// pressure and the diagnostics of the solution.
    pub iteration_seconds: f64,
    /// Time inside the convolutions `K p`, `K d` of the iterations (s),
    /// including the passes over the nodes fused into their row transforms
    /// (the projection of the iteration before `K p` and the gap after it;
    /// the direction before `K d` and the step after it).
    pub convolution_seconds: f64,
    /// Convolutions done by the iterations (one per iteration with a CG
    /// step, one more when the gap is convolved afresh).
    pub convolutions: usize,
}

impl ContactSolution {
    /// Nodes in the domain.
    pub fn nodes(&self) -> usize {
        self.pressure.len()
    }

    /// Real contact area fraction `|A| / |D|`.
    pub fn area_fraction(&self) -> f64 {
        self.contact_nodes as f64 / self.nodes() as f64
    }

    /// Plastic fraction `|P| / |A|` (0 without contact or when elastic).
    pub fn plastic_fraction(&self) -> f64 {
        if self.contact_nodes == 0 { 0.0 } else { self.plastic_nodes as f64 / self.contact_nodes as f64 }
    }

    /// Mean gap over the nodes with a surface (m), counting contact nodes
    /// as 0 (excluded nodes have no gap and are left out).
    pub fn mean_gap(&self) -> f64 {
        let (sum, n) =
            self.gap.iter().filter(|g| !g.is_nan()).fold((0.0, 0usize), |(s, n), &g| (s + g.max(0.0), n + 1));
        if n == 0 { 0.0 } else { sum / n as f64 }
    }

    /// Largest nodal pressure (Pa).
    pub fn max_pressure(&self) -> f64 {
        self.pressure.iter().fold(0.0, |m, &p| m.max(p))
    }

    /// Contact mask: `p > 0`.
    pub fn contact_mask(&self) -> Array2<bool> {
        self.pressure.mapv(|p| p > 0.0)
    }

    /// Plastic mask: `p >= p_max (1 - 1e-9)`; all false when elastic.
    pub fn plastic_mask(&self) -> Array2<bool> {
        let cap = plastic_threshold(self.pmax);
        self.pressure.mapv(|p| p >= cap)
    }
}

fn plastic_threshold(pmax: Option<f64>) -> f64 {
    pmax.map_or(f64::INFINITY, |c| c * (1.0 - PLASTIC_MARGIN))
}

/// A solver for one surface on one grid: owns the elastic operator and the
/// working arrays, so that loads can be solved one after another without
/// planning or allocating again.
pub struct Solver {
    op: ElasticOperator,
    /// Initial separation `hi = max(z) - z` (m).
    separation: Array2<f64>,
    /// `max(hi) - min(hi)` (m).
    height_range: f64,
    /// The mean of `hi` over the nodes that may touch (m): a periodic
    /// surface's approach of full contact.
    mean_separation: f64,
    /// Diagonal of the influence matrix (m/Pa): the step of last resort.
    self_compliance: f64,
    /// Nodes that never carry pressure (undefined points kept out of
    /// contact), if any.
    excluded: Option<Array2<bool>>,
    /// Nodes that may carry pressure.
    contactable: usize,
    work: Workspace,
}

impl Solver {
    /// Prepares a solver for the composite surface `heights` (m, growing
    /// toward the counter-body, shape `(ny, nx)`) on `grid`, with contact
    /// modulus `modulus` (Pa) and the given boundary. A grid of one row is a
    /// profile: its contact is the plane-strain line contact of a surface
    /// that does not vary along y ([`Grid::is_profile`]); its pressures are
    /// per unit area as a map's are, so the load per unit length is the mean
    /// pressure times the profile's length.
    pub fn new(heights: ArrayView2<f64>, grid: Grid, modulus: f64, boundary: Boundary) -> Result<Self, SolverError> {
        Self::with_excluded(heights, None, grid, modulus, boundary)
    }

    /// As [`Solver::new`], with `excluded` marking nodes that never touch
    /// (their pressure stays 0 and their height is ignored; the load is
    /// carried by the other nodes). Area fractions stay relative to all
    /// nodes, the nominal area `Lx Ly`.
    pub fn with_excluded(
        heights: ArrayView2<f64>,
        excluded: Option<&Array2<bool>>,
        grid: Grid,
        modulus: f64,
        boundary: Boundary,
    ) -> Result<Self, SolverError> {
        if grid.nx < 2 || grid.ny < 1 {
            return Err(SolverError::GridTooSmall { nx: grid.nx, ny: grid.ny });
        }
        if heights.dim() != (grid.ny, grid.nx) {
            return Err(SolverError::ShapeMismatch { expected: (grid.ny, grid.nx), got: heights.dim() });
        }
        if let Some(((row, col), &value)) = heights.indexed_iter().find(|(_, v)| !v.is_finite()) {
            return Err(SolverError::NonFiniteHeight { row, col, value });
        }
        let shape = (grid.ny, grid.nx);
        if let Some(mask) = excluded.filter(|m| m.dim() != shape) {
            return Err(SolverError::ShapeMismatch { expected: shape, got: mask.dim() });
        }
        let is_out = |i: usize, j: usize| excluded.is_some_and(|m| m[[i, j]]);
        let contactable = heights.indexed_iter().filter(|((i, j), _)| !is_out(*i, *j)).count();
        if contactable == 0 {
            return Err(SolverError::NothingToTouch);
        }
        let mut op = ElasticOperator::new(grid, modulus, boundary)?;
        let (mut top, mut bottom) = (f64::NEG_INFINITY, f64::INFINITY);
        for ((i, j), &z) in heights.indexed_iter() {
            if !is_out(i, j) {
                top = top.max(z);
                bottom = bottom.min(z);
            }
        }
        let separation = Array2::from_shape_fn(shape, |(i, j)| if is_out(i, j) { 0.0 } else { top - heights[[i, j]] });
        let mut delta = Array2::zeros(shape);
        delta[[0, 0]] = 1.0;
        let mut response = Array2::zeros(shape);
        op.apply(delta.view(), response.view_mut());
        // Zero on the excluded nodes, so the plain sum is theirs alone.
        let mean_separation = separation.sum() / contactable as f64;
        Ok(Solver {
            op,
            separation,
            height_range: top - bottom,
            mean_separation,
            self_compliance: response[[0, 0]],
            excluded: excluded.cloned(),
            contactable,
            work: Workspace::new(shape),
        })
    }

    /// Bytes a solver of `grid` and `boundary` holds at the peak of a solve:
    /// the operator ([`ElasticOperator::bytes`]), the separation (8 B a
    /// node), the working arrays and the solution's pressure (8 B a node;
    /// its gap and deflection take two of the working arrays). Nodes kept out
    /// of contact add a mask of 1 B a node.
    pub fn bytes(grid: Grid, boundary: Boundary) -> u64 {
        let n = grid.len() as u64;
        ElasticOperator::bytes(grid, boundary) + 2 * 8 * n + Workspace::bytes((grid.ny, grid.nx))
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.op.grid()
    }

    /// The boundary condition.
    pub fn boundary(&self) -> Boundary {
        self.op.boundary()
    }

    /// Solves the contact at mean nominal pressure `mean_pressure` (Pa) with
    /// yield pressure `pmax` (Pa, `None` for elastic contact).
    pub fn solve(
        &mut self,
        mean_pressure: f64,
        pmax: Option<f64>,
        options: &SolverOptions,
        initial: InitialPressure,
    ) -> Result<ContactSolution, SolverError> {
        self.solve_observed(mean_pressure, pmax, options, initial, &mut |_, _| ControlFlow::Continue(()))
    }

    /// As [`Solver::solve`], calling `observer(iteration, error)` after every
    /// iteration (for progress reports; the solver itself prints nothing).
    /// When it returns `ControlFlow::Break`, the solve stops there and the
    /// state reached is returned with `Termination::Interrupted`.
    pub fn solve_observed(
        &mut self,
        mean_pressure: f64,
        pmax: Option<f64>,
        options: &SolverOptions,
        initial: InitialPressure,
        observer: &mut dyn FnMut(usize, f64) -> ControlFlow<()>,
    ) -> Result<ContactSolution, SolverError> {
        check_positive("mean pressure", mean_pressure)?;
        self.check_scale(Control::Load, mean_pressure)?;
        if let Some(c) = pmax {
            check_positive("p_max", c)?;
            // Full contact at the cap carries p_max on the contactable share.
            if mean_pressure * self.work.p.len() as f64 > c * self.contactable as f64 {
                let share = self.contactable as f64 / self.work.p.len() as f64;
                return Err(if mean_pressure > c {
                    SolverError::InfeasibleLoad { mean_pressure, pmax: c }
                } else {
                    SolverError::InfeasibleOnContactable { mean_pressure, pmax: c, share }
                });
            }
        }
        // The sum of nodal pressures that carries the load: W / Delta.
        let pressure_sum = mean_pressure * self.work.p.len() as f64;
        self.run(Imposed::Load { mean_pressure, pressure_sum }, pmax, options, initial, observer)
    }

    /// Solves the contact at the rigid approach `approach` (m, from the
    /// highest point of the composite surface; for a periodic surface the
    /// deflection has zero mean) with yield pressure `pmax` (Pa, `None` for
    /// elastic contact): displacement control, the load free. The
    /// solution's `mean_pressure` is the load it carries. An approach of
    /// zero or less touches nowhere. A warm start (`InitialPressure::Given`)
    /// is taken as it is, clipped to `[0, p_max]`; `Uniform` starts from no
    /// pressure.
    pub fn solve_approach(
        &mut self,
        approach: f64,
        pmax: Option<f64>,
        options: &SolverOptions,
        initial: InitialPressure,
    ) -> Result<ContactSolution, SolverError> {
        self.solve_approach_observed(approach, pmax, options, initial, &mut |_, _| ControlFlow::Continue(()))
    }

    /// As [`Solver::solve_approach`], with an observer as in
    /// [`Solver::solve_observed`].
    pub fn solve_approach_observed(
        &mut self,
        approach: f64,
        pmax: Option<f64>,
        options: &SolverOptions,
        initial: InitialPressure,
        observer: &mut dyn FnMut(usize, f64) -> ControlFlow<()>,
    ) -> Result<ContactSolution, SolverError> {
        if !approach.is_finite() {
            return Err(SolverError::NonFinite { name: "approach", value: approach });
        }
        self.check_scale(Control::Approach, approach)?;
        if let Some(c) = pmax {
            check_positive("p_max", c)?;
        }
        if pmax.is_none() && self.op.boundary() == Boundary::Periodic {
            let full_contact = self.mean_separation;
            if approach >= full_contact {
                return Err(SolverError::ApproachBeyondFullContact { approach, full_contact });
            }
        }
        self.run(Imposed::Approach(approach), pmax, options, initial, observer)
    }

    /// Refuses a mean pressure (Pa, [`Control::Load`]) or an approach (m,
    /// [`Control::Approach`]) whose solve would overflow a double
    /// ([`SolverError::BeyondDouble`]), before any solve.
    pub fn check_scale(&self, control: Control, value: f64) -> Result<(), SolverError> {
        match control {
            Control::Load => self.check_within_double("mean pressure", value, value),
            Control::Approach => self.check_within_double("approach", value, value / self.self_compliance),
        }
    }

    /// Refuses a load or approach whose solve would overflow: `pressure`
    /// (Pa) is the nodal pressure it brings about, at most. The deflection
    /// of any node is at most the sum of every node's pressure times the
    /// self-compliance (the largest influence coefficient), and the elastic
    /// energy at most that times the sum of the pressures.
    fn check_within_double(&self, what: &'static str, value: f64, pressure: f64) -> Result<(), SolverError> {
        let nodes = self.work.p.len() as f64;
        let pressure_sum = pressure.abs() * nodes;
        let energy = pressure_sum * pressure_sum * self.self_compliance;
        if energy.is_finite() && energy < 1e300 { Ok(()) } else { Err(SolverError::BeyondDouble { what, value }) }
    }

    /// The iterations of one solve, whatever is held fixed.
    fn run(
        &mut self,
        imposed: Imposed,
        pmax: Option<f64>,
        options: &SolverOptions,
        initial: InitialPressure,
        observer: &mut dyn FnMut(usize, f64) -> ControlFlow<()>,
    ) -> Result<ContactSolution, SolverError> {
        options.check()?;
        let started = Instant::now();
        let cap = pmax.unwrap_or(f64::INFINITY);
        self.initialise(initial, imposed, cap)?;
        self.work.ready_scratch();

        let mut state = CgState::new(1.0 / self.self_compliance, options.restart);
        // Grows by doubling at most a few times; not once per iteration.
        let mut history = Vec::with_capacity(options.max_iter.min(1 << 12));
        let mut termination = Termination::IterationLimit;
        let iterating = Instant::now();
        // An approach of zero or less touches nowhere: the zero start is
        // the solution, and no iteration is needed.
        let max_iter = match imposed {
            Imposed::Approach(w) if w <= 0.0 => {
                termination = Termination::Converged;
                0
            }
            Imposed::Load { .. } | Imposed::Approach(_) => options.max_iter,
        };
        let mut stall = Stall::default();
        for _ in 0..max_iter {
            let error = self.work.iterate(&mut self.op, &self.separation, cap, imposed, &mut state);
            history.push(error);
            if error <= options.tol {
                termination = Termination::Converged;
                break;
            }
            if stall.after(error) {
                state.restart_direction();
            }
            if observer(history.len(), error).is_break() {
                termination = Termination::Interrupted;
                break;
            }
        }
        let iteration_seconds = iterating.elapsed().as_secs_f64();
        let mut solution = self.finish(imposed, pmax, history, termination == Termination::Converged);
        // A load the projection could not meet is not a converged answer.
        if termination == Termination::Converged && solution.load_error.abs() > 1e-9 {
            termination = Termination::LoadNotMet;
        }
        solution.termination = termination;
        solution.converged = termination == Termination::Converged;
        // Whatever the input, no answer holds a number that is not finite.
        for (what, value) in [
            ("mean pressure", solution.mean_pressure),
            ("approach", solution.approach),
            ("relative error", solution.error),
            ("load error", solution.load_error),
        ] {
            if !value.is_finite() {
                return Err(SolverError::NonFiniteResult { what, value });
            }
        }
        solution.timings = Timings {
            total_seconds: started.elapsed().as_secs_f64(),
            iteration_seconds,
            convolution_seconds: state.convolution_seconds,
            convolutions: state.convolutions,
        };
        Ok(solution)
    }

    /// Sets `p` to the initial pressure: feasible, and under load control
    /// carrying the load. A start from a solution (`Given`, or `Last`,
    /// which is in `p` already) is scaled to the load under load control
    /// and taken as it is under displacement control; with no pressure to
    /// start from, the load control's start is uniform and the displacement
    /// control's is zero (the first iteration's re-entry step builds the
    /// contact), as it is for an approach that touches nowhere.
    fn initialise(&mut self, initial: InitialPressure, imposed: Imposed, cap: f64) -> Result<(), SolverError> {
        let p = &mut self.work.p;
        let from_solution = match initial {
            InitialPressure::Uniform => false,
            InitialPressure::Given(prev) => {
                if prev.dim() != p.dim() {
                    return Err(SolverError::InvalidInitialPressure(format!(
                        "shape {:?}, expected {:?}",
                        prev.dim(),
                        p.dim()
                    )));
                }
                if prev.iter().any(|v| !v.is_finite() || *v < 0.0) {
                    return Err(SolverError::InvalidInitialPressure("negative or non-finite values".into()));
                }
                p.assign(&prev);
                true
            }
            InitialPressure::Last => true,
        };
        match imposed {
            Imposed::Load { pressure_sum, .. } => {
                let sum: f64 = if from_solution { p.sum() } else { 0.0 };
                if sum > 0.0 {
                    let scale = pressure_sum / sum;
                    p.mapv_inplace(|q| (q * scale).min(cap));
                } else {
                    p.fill((pressure_sum / self.contactable as f64).min(cap));
                }
            }
            Imposed::Approach(w) if from_solution && w > 0.0 => p.mapv_inplace(|q| q.min(cap)),
            Imposed::Approach(_) => p.fill(0.0),
        }
        if let Some(mask) = &self.excluded {
            Zip::from(&mut *p).and(mask).for_each(|p, &out| {
                if out {
                    *p = 0.0;
                }
            });
        }
        let p = p.as_slice_mut().expect("standard layout");
        if let Imposed::Load { pressure_sum, .. } = imposed
            && !load::scale_to_load(p, pressure_sum, cap)
        {
            let x = load::shift_to_load(p, &mut self.work.chunk_loads, pressure_sum, cap);
            p.iter_mut().for_each(|v| *v = (*v + x).clamp(0.0, cap));
        }
        let states = self.work.state.as_mut_slice();
        for (s, &v) in states.iter_mut().zip(p.iter()) {
            *s = NodeState::of_pressure(v, cap);
        }
        if let Some(mask) = &self.excluded {
            for (s, &out) in states.iter_mut().zip(mask.iter()) {
                if out {
                    *s = NodeState::Excluded;
                }
            }
        }
        Ok(())
    }

    /// Computes gap, deflection, approach and diagnostics of the final state.
    fn finish(&mut self, imposed: Imposed, pmax: Option<f64>, history: Vec<f64>, converged: bool) -> ContactSolution {
        let cap = pmax.unwrap_or(f64::INFINITY);
        self.work.complete_pressure(cap);
        let pressure = self.work.p.clone();
        // The solution's deflection and gap take the workspace's gap and
        // direction arrays, which the next solve allocates afresh: at the
        // peak of a solve the maps cost one copy (the pressure, kept for a
        // warm start), not three.
        let (mut deflection, mut gap) = self.work.hand_over_scratch();
        self.op.apply(pressure.view(), deflection.view_mut());
        Zip::from(&mut gap).and(&deflection).and(&self.separation).for_each(|g, &u, &h| *g = u + h);
        let (mut n_free, mut sum_free, mut max_capped) = (0usize, 0.0, f64::NEG_INFINITY);
        Zip::from(&gap).and(&pressure).for_each(|&g, &p| {
            if p > 0.0 && p < cap {
                n_free += 1;
                sum_free += g;
            } else if p >= cap {
                max_capped = max_capped.max(g);
            }
        });
        let approach = if let Imposed::Approach(w) = imposed {
            w
        } else if n_free > 0 {
            sum_free / n_free as f64
        } else if max_capped.is_finite() {
            max_capped
        } else {
            0.0
        };
        gap.mapv_inplace(|g| g - approach);
        if let Some(mask) = &self.excluded {
            // No surface there: no gap.
            Zip::from(&mut gap).and(mask).for_each(|g, &out| {
                if out {
                    *g = f64::NAN;
                }
            });
        }

        let (mut on_contact, mut penetration, mut opening) = (0.0f64, 0.0f64, 0.0f64);
        Zip::from(&gap).and(&pressure).for_each(|&g, &p| {
            if g.is_nan() {
            } else if p <= 0.0 {
                penetration = penetration.max(-g);
            } else if p >= cap {
                opening = opening.max(g);
            } else {
                on_contact = on_contact.max(g.abs());
            }
        });
        let scale = if self.height_range > 0.0 {
            self.height_range
        } else {
            let hi = deflection.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v));
            let lo = deflection.iter().fold(f64::INFINITY, |m, &v| m.min(v));
            if hi > lo { hi - lo } else { 1.0 }
        };
        let residuals = Complementarity {
            gap_on_contact: on_contact / scale,
            penetration_outside: penetration / scale,
            opening_on_capped: opening / scale,
            scale_m: scale,
        };

        let threshold = plastic_threshold(pmax);
        let contact_nodes = pressure.iter().filter(|&&p| p > 0.0).count();
        let plastic_nodes = pressure.iter().filter(|&&p| p >= threshold).count();
        let edge_contact_nodes = match self.op.boundary() {
            Boundary::Periodic => 0,
            Boundary::NonPeriodic => {
                // A profile's edges are its two ends.
                let (ny, nx) = pressure.dim();
                let on_edge = |i: usize, j: usize| j == 0 || j == nx - 1 || (ny > 1 && (i == 0 || i == ny - 1));
                pressure.indexed_iter().filter(|&((i, j), &p)| p > 0.0 && on_edge(i, j)).count()
            }
        };
        let (control, mean_pressure, load_error) = match imposed {
            Imposed::Load { mean_pressure, pressure_sum } => {
                (Control::Load, mean_pressure, pressure.sum() / pressure_sum - 1.0)
            }
            Imposed::Approach(_) => (Control::Approach, pressure.sum() / pressure.len() as f64, 0.0),
        };
        ContactSolution {
            pressure,
            gap,
            deflection,
            approach,
            mean_pressure,
            control,
            pmax,
            iterations: history.len(),
            error: history.last().copied().unwrap_or(0.0),
            error_history: history,
            converged,
            termination: if converged { Termination::Converged } else { Termination::IterationLimit },
            residuals,
            contact_nodes,
            plastic_nodes,
            edge_contact_nodes,
            load_error,
            timings: Timings::default(),
            half_resolution: None,
        }
    }
}

/// Iterations without a new smallest error after which the conjugate
/// direction restarts from the steepest descent. A converging solve makes a
/// new smallest error every few iterations; a capped solve whose few free
/// nodes trade places with capped ones can cycle instead, the conjugate
/// direction carrying the cycle on (seen on a measured profile, whose error
/// stayed at 6e-8 for 5000 iterations; with this restart it converges in
/// 215). On the certified references, the data/ scans and the cap sweep it
/// never fires.
const STALL_ITERATIONS: usize = 100;

/// Counts the iterations since the smallest error so far.
#[derive(Default)]
struct Stall {
    smallest: Option<f64>,
    since: usize,
}

impl Stall {
    /// Takes in an iteration's error; true when the direction should
    /// restart (then the count starts again).
    fn after(&mut self, error: f64) -> bool {
        if self.smallest.is_none_or(|s| error < s) {
            self.smallest = Some(error);
            self.since = 0;
            return false;
        }
        self.since += 1;
        if self.since == STALL_ITERATIONS {
            self.since = 0;
            return true;
        }
        false
    }
}

fn check_positive(name: &'static str, value: f64) -> Result<(), SolverError> {
    if value.is_finite() && value > 0.0 { Ok(()) } else { Err(SolverError::NonPositive { name, value }) }
}
