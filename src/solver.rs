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

use ndarray::{Array2, ArrayView2, Zip};

use crate::elastic::{Boundary, ElasticError, ElasticOperator, Grid};

/// Relative margin below `p_max` above which a node counts as plastic.
pub const PLASTIC_MARGIN: f64 = 1e-9;

/// Errors from setting up or running a contact solve.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SolverError {
    /// The elastic operator could not be built.
    #[error(transparent)]
    Elastic(#[from] ElasticError),
    /// The grid is smaller than 2 x 2.
    #[error("the grid must be at least 2 x 2 nodes, got {nx} x {ny}")]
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
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            tol: 1e-10,
            max_iter: 5000,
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
        self.gap_on_contact
            .max(self.penetration_outside)
            .max(self.opening_on_capped)
    }
}

/// The solution of one contact case.
#[derive(Clone, Debug)]
pub struct ContactSolution {
    /// Nodal pressure (Pa), shape `(ny, nx)`.
    pub pressure: Array2<f64>,
    /// Gap `hi + u - w` (m); zero on free contact nodes, negative on capped
    /// ones (the plastic penetration), positive outside the contact.
    pub gap: Array2<f64>,
    /// Elastic deflection `u = K p` (m).
    pub deflection: Array2<f64>,
    /// Rigid approach `w` (m): the mean of `hi + u` over the free contact
    /// nodes. For a periodic surface the deflection has zero mean.
    pub approach: f64,
    /// Requested mean nominal pressure `W / (Lx Ly)` (Pa).
    pub mean_pressure: f64,
    /// Yield pressure (Pa), `None` for elastic contact.
    pub pmax: Option<f64>,
    /// Iterations done.
    pub iterations: usize,
    /// Relative error eq. (17) after each iteration.
    pub error_history: Vec<f64>,
    /// The last relative error.
    pub error: f64,
    /// True when the error reached the tolerance within the iteration limit.
    pub converged: bool,
    /// Complementarity residuals of the final state.
    pub residuals: Complementarity,
    /// Nodes with `p > 0`.
    pub contact_nodes: usize,
    /// Nodes with `p >= p_max (1 - 1e-9)`.
    pub plastic_nodes: usize,
    /// Contact nodes on the outer rows or columns of the grid (non-periodic
    /// only; a non-zero count means the scan is too small for the load).
    pub edge_contact_nodes: usize,
    /// `Delta sum(p) / W - 1`: the relative load error.
    pub load_error: f64,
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
        if self.contact_nodes == 0 {
            0.0
        } else {
            self.plastic_nodes as f64 / self.contact_nodes as f64
        }
    }

    /// Mean gap over the domain (m), counting contact nodes as 0.
    pub fn mean_gap(&self) -> f64 {
        self.gap.iter().map(|&g| g.max(0.0)).sum::<f64>() / self.nodes() as f64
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
    /// Diagonal of the influence matrix (m/Pa): the step of last resort.
    self_compliance: f64,
    p: Array2<f64>,
    g: Array2<f64>,
    d: Array2<f64>,
    t: Array2<f64>,
}

impl Solver {
    /// Prepares a solver for the composite surface `heights` (m, growing
    /// toward the counter-body, shape `(ny, nx)`) on `grid`, with contact
    /// modulus `modulus` (Pa) and the given boundary.
    pub fn new(heights: ArrayView2<f64>, grid: Grid, modulus: f64, boundary: Boundary) -> Result<Self, SolverError> {
        if grid.nx < 2 || grid.ny < 2 {
            return Err(SolverError::GridTooSmall {
                nx: grid.nx,
                ny: grid.ny,
            });
        }
        if heights.dim() != (grid.ny, grid.nx) {
            return Err(SolverError::ShapeMismatch {
                expected: (grid.ny, grid.nx),
                got: heights.dim(),
            });
        }
        if let Some(((row, col), &value)) = heights.indexed_iter().find(|(_, v)| !v.is_finite()) {
            return Err(SolverError::NonFiniteHeight { row, col, value });
        }
        let mut op = ElasticOperator::new(grid, modulus, boundary)?;
        let top = heights.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v));
        let bottom = heights.iter().fold(f64::INFINITY, |m, &v| m.min(v));
        let separation = heights.mapv(|z| top - z);
        let shape = (grid.ny, grid.nx);
        let mut delta = Array2::zeros(shape);
        delta[[0, 0]] = 1.0;
        let mut response = Array2::zeros(shape);
        op.apply(delta.view(), response.view_mut());
        Ok(Solver {
            op,
            separation,
            height_range: top - bottom,
            self_compliance: response[[0, 0]],
            p: Array2::zeros(shape),
            g: Array2::zeros(shape),
            d: Array2::zeros(shape),
            t: Array2::zeros(shape),
        })
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.op.grid()
    }

    /// The boundary condition.
    pub fn boundary(&self) -> Boundary {
        self.op.boundary()
    }

    /// The elastic operator (for benchmarks and diagnostics).
    pub fn operator_mut(&mut self) -> &mut ElasticOperator {
        &mut self.op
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
        check_positive("mean pressure", mean_pressure)?;
        if let Some(c) = pmax {
            check_positive("p_max", c)?;
            if mean_pressure > c {
                return Err(SolverError::InfeasibleLoad { mean_pressure, pmax: c });
            }
        }
        if !(options.tol.is_finite() && options.tol > 0.0) {
            return Err(SolverError::NonPositive {
                name: "tolerance",
                value: options.tol,
            });
        }
        let cap = pmax.unwrap_or(f64::INFINITY);
        let nodes = self.p.len();
        // Target sum of nodal pressures: W / Delta.
        let target = mean_pressure * nodes as f64;
        self.initialise(initial, mean_pressure, target, cap)?;

        let mut history = Vec::new();
        let mut converged = false;
        let mut conjugate = false;
        let mut g_norm_old = 0.0;
        let mut last_step = 1.0 / self.self_compliance;
        for _ in 0..options.max_iter {
            let step = self.iterate(cap, target, &mut conjugate, &mut g_norm_old, last_step);
            if step > 0.0 {
                last_step = step;
            }
            let error = self.relative_change(target);
            history.push(error);
            if error <= options.tol {
                converged = true;
                break;
            }
        }
        Ok(self.finish(mean_pressure, pmax, history, converged))
    }

    /// Sets `p` to the initial pressure, feasible and carrying the load.
    fn initialise(
        &mut self,
        initial: InitialPressure,
        mean_pressure: f64,
        target: f64,
        cap: f64,
    ) -> Result<(), SolverError> {
        match initial {
            InitialPressure::Uniform => self.p.fill(mean_pressure.min(cap)),
            InitialPressure::Given(prev) => {
                if prev.dim() != self.p.dim() {
                    return Err(SolverError::InvalidInitialPressure(format!(
                        "shape {:?}, expected {:?}",
                        prev.dim(),
                        self.p.dim()
                    )));
                }
                if prev.iter().any(|v| !v.is_finite() || *v < 0.0) {
                    return Err(SolverError::InvalidInitialPressure(
                        "negative or non-finite values".into(),
                    ));
                }
                let sum: f64 = prev.sum();
                if sum > 0.0 {
                    let scale = target / sum;
                    Zip::from(&mut self.p)
                        .and(&prev)
                        .for_each(|p, &q| *p = (q * scale).min(cap));
                } else {
                    self.p.fill(mean_pressure.min(cap));
                }
            }
        }
        let p = self.p.as_slice_mut().expect("standard layout");
        if !scale_to_load(p, target, cap) {
            shift_to_load(p, target, cap);
        }
        Ok(())
    }

    /// One iteration of the capped conjugate gradient. Leaves the previous
    /// pressure in `t` and returns the CG step length `alpha` (0 when there
    /// was nothing to step on).
    fn iterate(&mut self, cap: f64, target: f64, conjugate: &mut bool, g_norm_old: &mut f64, last_step: f64) -> f64 {
        // (7) gap of the current pressure.
        self.op.apply(self.p.view(), self.g.view_mut());
        let p = self.p.as_slice_mut().expect("standard layout");
        let g = self.g.as_slice_mut().expect("standard layout");
        let d = self.d.as_slice_mut().expect("standard layout");
        let hi = self.separation.as_slice().expect("standard layout");
        let free = |p: f64| p > 0.0 && p < cap;

        let (mut n_free, mut sum_free, mut max_capped) = (0usize, 0.0, f64::NEG_INFINITY);
        for ((gi, &h), &pi) in g.iter_mut().zip(hi).zip(p.iter()) {
            *gi += h;
            if free(pi) {
                n_free += 1;
                sum_free += *gi;
            } else if pi >= cap {
                max_capped = max_capped.max(*gi);
            }
        }
        // (8) normalise the gap by its mean over A - P; with no free node,
        // by the largest gap on P, so that no capped node shows an opening.
        let mean = if n_free > 0 {
            sum_free / n_free as f64
        } else if max_capped.is_finite() {
            max_capped
        } else {
            0.0
        };
        let mut g_norm = 0.0;
        for (gi, &pi) in g.iter_mut().zip(p.iter()) {
            *gi -= mean;
            if free(pi) {
                g_norm += *gi * *gi;
            }
        }
        // (9)-(11) conjugate direction on A - P.
        let beta = if *conjugate && *g_norm_old > 0.0 {
            g_norm / *g_norm_old
        } else {
            0.0
        };
        *g_norm_old = g_norm;
        let mut sum_d = 0.0;
        for ((di, &gi), &pi) in d.iter_mut().zip(g.iter()).zip(p.iter()) {
            if free(pi) {
                *di = gi + beta * *di;
                sum_d += *di;
            } else {
                *di = 0.0;
            }
        }
        // Keep the step load-neutral after A - P changed.
        if n_free > 0 {
            let shift = sum_d / n_free as f64;
            for (di, &pi) in d.iter_mut().zip(p.iter()) {
                if free(pi) {
                    *di -= shift;
                }
            }
        }
        // (12) step length from t = K d.
        let mut alpha = 0.0;
        if n_free > 0 && g_norm > 0.0 {
            self.op.apply(self.d.view(), self.t.view_mut());
            let t = self.t.as_slice().expect("standard layout");
            let d = self.d.as_slice().expect("standard layout");
            let g = self.g.as_slice().expect("standard layout");
            let p = self.p.as_slice().expect("standard layout");
            let (mut gd, mut td) = (0.0, 0.0);
            for (((&ti, &di), &gi), &pi) in t.iter().zip(d).zip(g).zip(p) {
                if free(pi) {
                    gd += gi * di;
                    td += ti * di;
                }
            }
            if td > 0.0 && (gd / td).is_finite() {
                alpha = gd / td;
            }
        }
        let reentry_step = if alpha > 0.0 { alpha } else { last_step };

        // (13) step, re-entry and release.
        let p = self.p.as_slice_mut().expect("standard layout");
        let g = self.g.as_slice().expect("standard layout");
        let d = self.d.as_slice().expect("standard layout");
        let p_old = self.t.as_slice_mut().expect("standard layout");
        for (((pi, po), &gi), &di) in p.iter_mut().zip(p_old.iter_mut()).zip(g).zip(d) {
            *po = *pi;
            *pi = if free(*pi) {
                // (13) CG step on A - P.
                *pi - alpha * di
            } else if *pi <= 0.0 {
                // Re-entry candidate: positive where the node overlaps.
                -reentry_step * gi
            } else {
                // Capped node: released where its gap opens.
                cap - reentry_step * gi
            };
        }
        // (14)-(16) cap, non-negativity and load in one projection.
        shift_to_load(p, target, cap);
        let changes = p
            .iter()
            .zip(p_old.iter())
            .filter(|&(&new, &old)| (old <= 0.0 && new > 0.0) || (old >= cap && new < cap))
            .count();
        *conjugate = changes == 0;
        alpha
    }

    /// Eq. (17): `sum |p - p_old| / sum p` with `p_old` held in `t`.
    fn relative_change(&self, target: f64) -> f64 {
        let change: f64 = Zip::from(&self.p).and(&self.t).fold(0.0, |s, &a, &b| s + (a - b).abs());
        change / target
    }

    /// Computes gap, deflection, approach and diagnostics of the final state.
    fn finish(&mut self, mean_pressure: f64, pmax: Option<f64>, history: Vec<f64>, converged: bool) -> ContactSolution {
        let cap = pmax.unwrap_or(f64::INFINITY);
        let mut deflection = Array2::zeros(self.p.dim());
        self.op.apply(self.p.view(), deflection.view_mut());
        let mut gap = &deflection + &self.separation;
        let (mut n_free, mut sum_free, mut max_capped) = (0usize, 0.0, f64::NEG_INFINITY);
        Zip::from(&gap).and(&self.p).for_each(|&g, &p| {
            if p > 0.0 && p < cap {
                n_free += 1;
                sum_free += g;
            } else if p >= cap {
                max_capped = max_capped.max(g);
            }
        });
        let approach = if n_free > 0 {
            sum_free / n_free as f64
        } else if max_capped.is_finite() {
            max_capped
        } else {
            0.0
        };
        gap.mapv_inplace(|g| g - approach);

        let (mut on_contact, mut penetration, mut opening) = (0.0f64, 0.0f64, 0.0f64);
        Zip::from(&gap).and(&self.p).for_each(|&g, &p| {
            if p <= 0.0 {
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
        let contact_nodes = self.p.iter().filter(|&&p| p > 0.0).count();
        let plastic_nodes = self.p.iter().filter(|&&p| p >= threshold).count();
        let edge_contact_nodes = match self.op.boundary() {
            Boundary::Periodic => 0,
            Boundary::NonPeriodic => {
                let (ny, nx) = self.p.dim();
                self.p
                    .indexed_iter()
                    .filter(|&((i, j), &p)| p > 0.0 && (i == 0 || j == 0 || i == ny - 1 || j == nx - 1))
                    .count()
            }
        };
        let target = mean_pressure * self.p.len() as f64;
        let load_error = self.p.sum() / target - 1.0;
        ContactSolution {
            pressure: self.p.clone(),
            gap,
            deflection,
            approach,
            mean_pressure,
            pmax,
            iterations: history.len(),
            error: history.last().copied().unwrap_or(0.0),
            error_history: history,
            converged,
            residuals,
            contact_nodes,
            plastic_nodes,
            edge_contact_nodes,
            load_error,
        }
    }
}

fn check_positive(name: &'static str, value: f64) -> Result<(), SolverError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SolverError::NonPositive { name, value })
    }
}

/// Scales the free nodes so that `sum(p) = target` without breaking the
/// bounds (eq. 16 applied to A - P only): capped nodes stay at `cap`, nodes
/// out of contact at 0, free nodes become `min(lambda p, cap)` with
/// `lambda` from Newton's method on this concave piecewise-linear function.
/// When the capped nodes alone carry more than the load, every contact node
/// is scaled down. Returns false, leaving `p` unchanged, when the contact
/// nodes cannot carry the load even at the cap.
fn scale_to_load(p: &mut [f64], target: f64, cap: f64) -> bool {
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

/// Balances the load by a uniform shift: `p = clip(base + x, 0, cap)` with
/// the scalar `x` (Pa) such that `sum(p) = target`. `x / alpha` is the
/// correction of the rigid approach: nodes come into contact in the order of
/// their gap. `sum(clip(base + x))` is non-decreasing and piecewise linear
/// in `x`; the root is found by Newton steps kept inside a bracket, with
/// bisection as the fallback. `base` is overwritten with the result.
fn shift_to_load(base: &mut [f64], target: f64, cap: f64) {
    let eval = |x: f64| {
        let (mut sum, mut slope) = (0.0, 0usize);
        for &b in base.iter() {
            let v = b + x;
            if v >= cap {
                sum += cap;
            } else if v > 0.0 {
                sum += v;
                slope += 1;
            }
        }
        (sum, slope)
    };
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut x = 0.0;
    let tol = target * 1e-15;
    for _ in 0..200 {
        let (sum, slope) = eval(x);
        let r = target - sum;
        if r.abs() <= tol {
            break;
        }
        if r > 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let newton = if slope > 0 { x + r / slope as f64 } else { f64::NAN };
        x = if newton > lo && newton < hi {
            newton
        } else if lo.is_finite() && hi.is_finite() {
            0.5 * (lo + hi)
        } else {
            // Expand the bracket: the largest useful shift is one pressure range.
            let span = base
                .iter()
                .fold(0.0f64, |m, &b| m.max(b.abs()))
                .max(if cap.is_finite() { cap } else { 0.0 });
            let span = span.max(target / base.len() as f64);
            if r > 0.0 { x + span } else { x - span }
        };
    }
    for b in base.iter_mut() {
        *b = (*b + x).clamp(0.0, cap);
    }
}
