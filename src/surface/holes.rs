//! Filling undefined points by Laplace's equation.
//!
//! # The equations
//!
//! Each undefined point takes the mean of its four neighbours (fewer at the
//! edge of the grid, where the normal derivative is zero), the defined points
//! being fixed: the discrete harmonic interpolation. On the undefined points
//! it is the linear system `A x = b` with `(A x)_p = d_p x_p - sum x_q` over
//! the undefined neighbours `q` of `p`, `d_p` the number of neighbours of `p`
//! inside the grid, and `b_p` the sum of the defined neighbours of `p`. `A` is
//! symmetric positive definite when some point is defined (every connected
//! set of undefined points then touches a defined one). A plane is harmonic,
//! so a hole inside a plane is filled with the plane.
//!
//! # The solver
//!
//! Conjugate gradients on the undefined points, preconditioned by one
//! geometric multigrid V-cycle on the same operator:
//!
//! * each coarser grid keeps the even rows and columns of the finer one (and
//!   its last row and column, so that the grids share their edges); a coarse
//!   point is an unknown when its fine point is undefined, the others are
//!   Dirichlet data (zero correction);
//! * bilinear prolongation onto the undefined fine points, its transpose as
//!   restriction, and the Galerkin coarse operators `P^T A P` (nine points),
//!   which keep the fine operator's Dirichlet data however ragged the holes;
//! * one Gauss-Seidel sweep over the unknowns before the coarse correction
//!   and one in the reverse order after it (red-black on the five-point
//!   finest level, four colours on the nine-point coarse levels), so that
//!   the preconditioner is symmetric positive definite;
//! * a dense Cholesky solve on the coarsest level (at most a few hundred
//!   unknowns).
//!
//! The iterations stop when the residual of the equations above, recomputed
//! from the solution, satisfies `|b - A x| <= TOLERANCE |h_D - m|` (2-norms;
//! `h_D` the defined heights, `m` their mean; about 10 to 20 iterations), or,
//! where rounding the answer to `f64` would alone leave a larger residual
//! (a few defined points among millions of undefined ones), `|b - A x| <=
//! FLOOR |x - m|` over the undefined points; they fail with an error after
//! [`MAX_ITERATIONS`]. The work is spread over
//! rayon's threads by bands of rows; sums are taken row by row and the rows'
//! sums added in order, so the answer does not depend on the number of
//! threads. The arrays of all levels are made once per fill.

use std::sync::OnceLock;

use ndarray::Array2;
use rayon::prelude::*;

use super::SurfaceError;

/// Relative residual at which the fill stops: `|b - A x| <= TOLERANCE |h_D - m|`
/// (module documentation; or [`FLOOR`] where rounding makes that out of reach).
pub const TOLERANCE: f64 = 1e-13;

/// The residual that rounding the solution to `f64` alone leaves is about
/// `1.3 EPSILON |x - m|`; the iterations stop at `FLOOR |x - m|` where that
/// is above `TOLERANCE |h_D - m|` (a few defined points among millions of
/// undefined ones), which no iteration could reach.
pub const FLOOR: f64 = 16.0 * f64::EPSILON;

/// Most preconditioned conjugate gradient iterations before the fill gives up
/// with [`SurfaceError::Fill`] (10 to 20 are needed on the holes tried).
pub const MAX_ITERATIONS: usize = 200;

/// How a fill went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FillReport {
    /// Undefined points filled.
    pub holes: usize,
    /// Preconditioned conjugate gradient iterations (V-cycles).
    pub iterations: usize,
    /// Multigrid levels, the finest included (0 without holes).
    pub levels: usize,
    /// `|b - A x| / |h_D - m|` of the answer (0 when the defined heights are
    /// all equal): at most [`TOLERANCE`], unless the [`FLOOR`] stopped the
    /// iterations.
    pub relative_residual: f64,
}

/// Returns `heights` with every NaN replaced by the harmonic interpolation of
/// the defined points around it, to the relative residual [`TOLERANCE`].
/// Refuses a map without a defined point, with an infinite height, or on
/// which the iterations fail to converge in [`MAX_ITERATIONS`].
pub fn laplace_fill(heights: &Array2<f64>) -> Result<Array2<f64>, SurfaceError> {
    laplace_fill_report(heights).map(|(filled, _)| filled)
}

/// [`laplace_fill`], with the iterations and levels it took.
pub fn laplace_fill_report(heights: &Array2<f64>) -> Result<(Array2<f64>, FillReport), SurfaceError> {
    fill(heights, &Settings::default())
}

/// Knobs of the solver; the defaults are the production ones, the tests
/// change them to exercise deep hierarchies, many bands and the cap.
#[derive(Clone, Copy, Debug)]
struct Settings {
    /// Coarsening stops at a level with at most this many unknowns.
    direct_max: usize,
    /// About this many values per parallel task (rows are never split).
    band_points: usize,
    /// Iteration cap.
    max_iterations: usize,
    /// Relative residual sought.
    tolerance: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings { direct_max: 400, band_points: 1 << 17, max_iterations: MAX_ITERATIONS, tolerance: TOLERANCE }
    }
}

/// The problem set up for the iterations.
struct Setup {
    /// Finest first.
    levels: Vec<Level>,
    /// Finest level layout: the defined heights less their mean `m` over
    /// `scale`, 0 at the undefined points (the start: the mean).
    field: Vec<f64>,
    mean: f64,
    /// The largest `|h_D - m|` (0 when the defined heights are all equal).
    scale: f64,
    /// `|h_D - m| / scale`.
    data_norm: f64,
}

fn setup(h: &[f64], ny: usize, nx: usize, settings: &Settings) -> Result<Setup, SurfaceError> {
    let w = nx + 2;
    let band = (settings.band_points / w).max(1);
    // The mean of the defined points and their range, by rows.
    let mut row_sums = vec![(0.0, 0usize, f64::INFINITY, f64::NEG_INFINITY); ny];
    h.par_chunks(nx * band).zip(row_sums.par_chunks_mut(band)).for_each(|(h, sums)| {
        for (row, sum) in h.chunks(nx).zip(sums) {
            for &v in row.iter().filter(|v| !v.is_nan()) {
                *sum = (sum.0 + v, sum.1 + 1, sum.2.min(v), sum.3.max(v));
            }
        }
    });
    let (sum, defined, low, high) =
        row_sums.iter().fold((0.0, 0, f64::INFINITY, f64::NEG_INFINITY), |(s, n, lo, hi), &(rs, rn, rlo, rhi)| {
            (s + rs, n + rn, lo.min(rlo), hi.max(rhi))
        });
    let mean = sum / defined as f64;
    // The largest |h - m|, by which the field is scaled (no square under- or
    // overflows).
    let scale = (high - mean).max(mean - low).max(0.0);
    let inv_scale = if scale > 0.0 { 1.0 / scale } else { 0.0 };

    // The finest level's undefined points and the field: the defined heights
    // less the mean over the scale, the undefined points at 0 (the mean).
    let mut finest = Level::empty(ny, nx, band);
    finest.mask = vec![false; ny * w];
    let mut field = vec![0.0; ny * w];
    let mut row_norms = vec![0.0; ny];
    finest
        .mask
        .par_chunks_mut(w * band)
        .zip(field.par_chunks_mut(w * band))
        .zip(row_norms.par_chunks_mut(band))
        .enumerate()
        .for_each(|(b, ((mask, field), norms))| {
            for (l, ((mask, field), norm)) in mask.chunks_mut(w).zip(field.chunks_mut(w)).zip(norms).enumerate() {
                let i = b * band + l;
                for (j, &v) in h[i * nx..(i + 1) * nx].iter().enumerate() {
                    if v.is_nan() {
                        mask[j + 1] = true;
                    } else {
                        let x = (v - mean) * inv_scale;
                        field[j + 1] = x;
                        *norm += x * x;
                    }
                }
            }
        });
    let data_norm = row_norms.iter().sum::<f64>().sqrt();
    finest.finish();

    let mut levels = vec![finest];
    loop {
        let fine = levels.last_mut().expect("a level");
        if fine.holes <= settings.direct_max || (fine.nx == 1 && fine.ny == 1) {
            break;
        }
        let coarse = fine.coarsen((settings.band_points / (coarse_len(fine.nx) + 2)).max(1));
        levels.push(coarse);
    }
    let last = levels.last_mut().expect("a level");
    last.direct = Some(Direct::new(last)?);
    for k in 0..levels.len() - 1 {
        let wc = levels[k + 1].w;
        let fine = &mut levels[k];
        fine.tmp = vec![0.0; fine.ny * wc];
    }
    Ok(Setup { levels, field, mean, scale, data_norm })
}

fn fill(heights: &Array2<f64>, settings: &Settings) -> Result<(Array2<f64>, FillReport), SurfaceError> {
    let (ny, nx) = heights.dim();
    let holes = heights.iter().filter(|v| v.is_nan()).count();
    if holes == 0 {
        let report = FillReport { holes, iterations: 0, levels: 0, relative_residual: 0.0 };
        return Ok((heights.clone(), report));
    }
    if holes == nx * ny {
        return Err(SurfaceError::Fill("no point is defined".into()));
    }
    if let Some(((row, col), _)) = heights.indexed_iter().find(|(_, v)| v.is_infinite()) {
        return Err(SurfaceError::Infinite { row, col });
    }
    let h = heights.as_standard_layout();
    let h = h.as_slice().expect("standard layout");
    let Setup { levels, field, mean, scale, data_norm } = setup(h, ny, nx, settings)?;
    let mut solver = Pcg::new(levels, field);
    let (iterations, residual) =
        solver.solve(settings.tolerance * data_norm, settings.tolerance, settings.max_iterations)?;
    let relative_residual = if data_norm > 0.0 { residual / data_norm } else { 0.0 };

    let mut out = h.to_vec();
    let (field, w, band) = (&solver.field, nx + 2, solver.levels[0].band);
    out.par_chunks_mut(nx * band).enumerate().for_each(|(b, out)| {
        for (l, row) in out.chunks_mut(nx).enumerate() {
            let i = b * band + l;
            for (v, &x) in row.iter_mut().zip(&field[i * w + 1..]) {
                if v.is_nan() {
                    *v = x * scale + mean;
                }
            }
        }
    });
    let report = FillReport { holes, iterations, levels: solver.levels.len(), relative_residual };
    Ok((Array2::from_shape_vec((ny, nx), out).expect("shape"), report))
}

/// Neighbours of `(i, j)` inside an `ny x nx` grid.
#[inline(always)]
fn degree(i: usize, j: usize, ny: usize, nx: usize) -> f64 {
    ((i > 0) as u8 + (i + 1 < ny) as u8 + (j > 0) as u8 + (j + 1 < nx) as u8) as f64
}

/// Neighbours inside an `ny`-row grid of a point of row `i` not at the grid's
/// left or right edge.
#[inline(always)]
fn inner_degree(i: usize, ny: usize) -> f64 {
    ((i > 0) as u8 + (i + 1 < ny) as u8 + 2) as f64
}

/// Splits the run `s..e` of a row of `nx` points into the inner points
/// `lo..hi`, which have both horizontal neighbours, and the points at the
/// grid's left and right edges.
#[inline(always)]
fn split_run(s: usize, e: usize, nx: usize) -> (usize, usize, [Option<usize>; 2]) {
    let first = (s == 0).then_some(0);
    let last = (e == nx && nx > 1).then_some(nx - 1);
    (s.max(1), e.min(nx - 1), [first, last])
}

/// The coarse levels' nine-point operators, `A_pq = -c_pq`: the couplings
/// `c` of each point to its east, south, south-east and south-west
/// neighbours (the other four are the neighbours' own).
struct Nine {
    e: Vec<f64>,
    s: Vec<f64>,
    se: Vec<f64>,
    sw: Vec<f64>,
}

/// One level of the hierarchy. Arrays hold `ny` rows of `w = nx + 2` values,
/// point `(i, j)` at `i w + j + 1`, the first and last of each row zero; the
/// rows above the first and below the last are taken as zero. Vectors are
/// zero at the defined points: the kernels visit the unknowns only, by runs.
struct Level {
    ny: usize,
    nx: usize,
    w: usize,
    /// Rows per parallel task.
    band: usize,
    /// Unknowns of the level.
    holes: usize,
    /// Runs of unknowns, `j` from `.0` to `.1` (excluded), row `i`'s at
    /// `runs[row_start[i]..row_start[i + 1]]`.
    runs: Vec<(usize, usize)>,
    row_start: Vec<usize>,
    /// Diagonal of the operator on a coarse level, 0 at the defined points.
    diag: Vec<f64>,
    /// Its inverse on the coarse levels (the finest level's kernels take
    /// the diagonal from the grid: the number of neighbours inside it).
    inv_diag: Vec<f64>,
    /// The couplings of a coarse level; `None` on the finest level, where
    /// neighbouring unknowns are coupled by 1 (five points).
    nine: Option<Nine>,
    /// The finest level's undefined points.
    mask: Vec<bool>,
    /// On a coarse level, the points whose Galerkin row is the level's
    /// interior one (all undefined around), for making the next level.
    standard: Vec<bool>,
    /// A row of zeros.
    zeros: Vec<f64>,
    /// Per row partial sums.
    dots: Vec<f64>,
    /// Per band, copies of the rows above and below it.
    halo: Vec<f64>,
    /// Right-hand side and correction on the coarse levels (the finest
    /// level's are the conjugate gradient's vectors).
    f: Vec<f64>,
    u: Vec<f64>,
    /// The residual restricted along the rows, `ny` rows of the next coarser
    /// level's width.
    tmp: Vec<f64>,
    /// The interpolation from the next coarser level's rows to this level's,
    /// and from its columns to this level's.
    rows: Option<Lines>,
    cols: Option<Lines>,
    /// The coarsest level's factor.
    direct: Option<Direct>,
}

/// The rows of the couplings a nine-point row kernel reads: row `i`'s and
/// row `i - 1`'s.
#[derive(Clone, Copy)]
struct NineRows<'a> {
    e: &'a [f64],
    s: &'a [f64],
    se: &'a [f64],
    sw: &'a [f64],
    s_above: &'a [f64],
    se_above: &'a [f64],
    sw_above: &'a [f64],
}

impl<'a> NineRows<'a> {
    fn new(nine: &'a Nine, zeros: &'a [f64], i: usize, w: usize) -> Self {
        let row = |v: &'a [f64]| &v[i * w..(i + 1) * w];
        let above = |v: &'a [f64]| if i > 0 { &v[(i - 1) * w..i * w] } else { zeros };
        NineRows {
            e: row(&nine.e),
            s: row(&nine.s),
            se: row(&nine.se),
            sw: row(&nine.sw),
            s_above: above(&nine.s),
            se_above: above(&nine.se),
            sw_above: above(&nine.sw),
        }
    }

    /// `sum c_pq u_q` over the eight neighbours of point `k` of the row.
    #[inline(always)]
    fn neighbours(&self, k: usize, u: &[f64], north: &[f64], south: &[f64]) -> f64 {
        self.e[k - 1] * u[k - 1]
            + self.e[k] * u[k + 1]
            + self.s_above[k] * north[k]
            + self.s[k] * south[k]
            + self.se_above[k - 1] * north[k - 1]
            + self.sw_above[k + 1] * north[k + 1]
            + self.sw[k] * south[k - 1]
            + self.se[k] * south[k + 1]
    }
}

/// The bilinear interpolation along one direction, from `nc` coarse lines
/// to `nf` fine ones. Coarse line `c` lies on fine line `min(2 c, nf - 1)`
/// (the last fine line is a coarse one when `nf >= 3`, so that the coarse
/// grid keeps the fine grid's ends); a fine line between two coarse ones
/// takes half of each, and when `nf = 2` the second fine line takes all of
/// the one coarse line (zero normal derivative).
struct Lines {
    /// Per fine line: the coarse lines it is interpolated from and their
    /// weights (the second weight 0 on a coarse line).
    parents: Vec<(usize, usize, f64, f64)>,
    /// Per coarse line: the fine lines it is interpolated to, with weights
    /// (unused places weigh 0), the transpose of `parents`.
    children: Vec<[(usize, f64); 3]>,
}

/// Coarse lines for `nf` fine ones.
fn coarse_len(nf: usize) -> usize {
    if nf >= 3 { nf / 2 + 1 } else { 1 }
}

impl Lines {
    fn new(nf: usize) -> Lines {
        let nc = coarse_len(nf);
        let parents: Vec<_> = (0..nf)
            .map(|i| {
                if i % 2 == 0 {
                    (i / 2, i / 2, 1.0, 0.0)
                } else if i + 1 == nf && nf >= 3 {
                    (nc - 1, nc - 1, 1.0, 0.0)
                } else if i + 1 < nf {
                    (i / 2, i / 2 + 1, 0.5, 0.5)
                } else {
                    (i / 2, i / 2, 1.0, 0.0)
                }
            })
            .collect();
        let mut children = vec![[(0, 0.0); 3]; nc];
        let mut count = vec![0; nc];
        for (i, &(near, far, wn, wf)) in parents.iter().enumerate() {
            for (c, wgt) in [(near, wn), (far, wf)] {
                if wgt != 0.0 {
                    children[c][count[c]] = (i, wgt);
                    count[c] += 1;
                }
            }
        }
        Lines { parents, children }
    }

    /// The fine line coarse line `c` lies on.
    fn position(&self, c: usize) -> usize {
        (2 * c).min(self.parents.len() - 1)
    }

    /// Weight of coarse line `c` at fine line `i` (0 outside the grid).
    #[inline(always)]
    fn weight(&self, i: isize, c: usize) -> f64 {
        if i < 0 || i as usize >= self.parents.len() {
            return 0.0;
        }
        let (near, far, wn, wf) = self.parents[i as usize];
        if near == c {
            wn
        } else if far == c {
            wf
        } else {
            0.0
        }
    }
}

/// Splits a band's rows into row `l` (mutable) and the rows above and below
/// it (from the band or its halo).
#[inline(always)]
fn three_rows<'a>(ub: &'a mut [f64], halo: &'a [f64], l: usize, w: usize) -> (&'a [f64], &'a mut [f64], &'a [f64]) {
    let (above, rest) = ub.split_at_mut(l * w);
    let (row, below) = rest.split_at_mut(w);
    let north = if l > 0 { &above[(l - 1) * w..] } else { &halo[..w] };
    let south = if below.is_empty() { &halo[w..] } else { &below[..w] };
    (north, row, south)
}

impl Level {
    fn empty(ny: usize, nx: usize, band: usize) -> Level {
        let w = nx + 2;
        Level {
            ny,
            nx,
            w,
            band,
            holes: 0,
            runs: Vec::new(),
            row_start: Vec::new(),
            diag: Vec::new(),
            inv_diag: Vec::new(),
            nine: None,
            mask: Vec::new(),
            standard: Vec::new(),
            zeros: vec![0.0; w],
            dots: vec![0.0; ny],
            halo: vec![0.0; ny.div_ceil(band) * 2 * w],
            f: Vec::new(),
            u: Vec::new(),
            tmp: Vec::new(),
            rows: None,
            cols: None,
            direct: None,
        }
    }

    /// Counts the unknowns, finds their runs and, on a coarse level, inverts
    /// the diagonal, once the diagonal is known.
    fn finish(&mut self) {
        self.row_start = Vec::with_capacity(self.ny + 1);
        for i in 0..self.ny {
            self.row_start.push(self.runs.len());
            let mut j = 0;
            while j < self.nx {
                if self.is_hole(i, j) {
                    let start = j;
                    while j < self.nx && self.is_hole(i, j) {
                        j += 1;
                    }
                    self.runs.push((start, j));
                    self.holes += j - start;
                } else {
                    j += 1;
                }
            }
        }
        self.row_start.push(self.runs.len());
        if self.nine.is_some() {
            self.inv_diag = self.diag.iter().map(|&d| if d > 0.0 { 1.0 / d } else { 0.0 }).collect();
        }
    }

    #[inline(always)]
    fn runs_of(&self, i: usize) -> &[(usize, usize)] {
        &self.runs[self.row_start[i]..self.row_start[i + 1]]
    }

    #[inline(always)]
    fn is_hole(&self, i: usize, j: usize) -> bool {
        match self.nine {
            None => self.mask[i * self.w + j + 1],
            Some(_) => self.diag[i * self.w + j + 1] > 0.0,
        }
    }

    /// The diagonal of the operator at `(i, j)` (0 at a defined point).
    fn diag_at(&self, i: usize, j: usize) -> f64 {
        match self.nine {
            None if self.mask[i * self.w + j + 1] => degree(i, j, self.ny, self.nx),
            None => 0.0,
            Some(_) => self.diag[i * self.w + j + 1],
        }
    }

    /// Whether the Galerkin row of `(i, j)` is the level's interior one:
    /// every undefined point of the finest level, the coarse points that
    /// [`Level::coarsen`] marked.
    #[inline(always)]
    fn is_standard(&self, i: usize, j: usize) -> bool {
        match self.nine {
            None => self.mask[i * self.w + j + 1],
            Some(_) => self.standard[i * self.w + j + 1],
        }
    }

    /// Coupling `c` of undefined `(i, j)` to `(i + di, j + dj)` (0 outside
    /// the grid, to defined points and beyond the stencil).
    fn coupling(&self, i: usize, j: usize, di: isize, dj: isize) -> f64 {
        let (qi, qj) = (i as isize + di, j as isize + dj);
        if qi < 0 || qj < 0 || qi >= self.ny as isize || qj >= self.nx as isize {
            return 0.0;
        }
        let (qi, qj) = (qi as usize, qj as usize);
        match &self.nine {
            None => (di.abs() + dj.abs() == 1 && self.is_hole(i, j) && self.is_hole(qi, qj)) as u8 as f64,
            Some(nine) => {
                let at = |i: usize, j: usize| i * self.w + j + 1;
                match (di, dj) {
                    (0, 1) => nine.e[at(i, j)],
                    (1, 0) => nine.s[at(i, j)],
                    (1, 1) => nine.se[at(i, j)],
                    (1, -1) => nine.sw[at(i, j)],
                    (0, -1) => nine.e[at(qi, qj)],
                    (-1, 0) => nine.s[at(qi, qj)],
                    (-1, -1) => nine.se[at(qi, qj)],
                    (-1, 1) => nine.sw[at(qi, qj)],
                    _ => 0.0,
                }
            }
        }
    }

    /// The next coarser level: the points of the even rows and columns and
    /// of the last ones, an unknown where the fine point is undefined, with
    /// the Galerkin operator `P^T A P` of the bilinear prolongation `P` onto
    /// the fine undefined points.
    fn coarsen(&mut self, band: usize) -> Level {
        let (nyc, nxc) = (coarse_len(self.ny), coarse_len(self.nx));
        let (rows, cols) = (Lines::new(self.ny), Lines::new(self.nx));
        let mut c = Level::empty(nyc, nxc, band);
        let wc = c.w;
        c.diag = vec![0.0; nyc * wc];
        let mut nine =
            Nine { e: vec![0.0; nyc * wc], s: vec![0.0; nyc * wc], se: vec![0.0; nyc * wc], sw: vec![0.0; nyc * wc] };
        c.standard = vec![false; nyc * wc];
        let (ny, nx) = (self.ny, self.nx);
        // A coarse point whose fine 7 x 7 neighbourhood is standard and
        // inside the grid has the same Galerkin row as any other such point:
        // computed once.
        let interior = OnceLock::new();
        let this = &*self;
        c.diag
            .par_chunks_mut(wc)
            .zip(nine.e.par_chunks_mut(wc))
            .zip(nine.s.par_chunks_mut(wc))
            .zip(nine.se.par_chunks_mut(wc))
            .zip(nine.sw.par_chunks_mut(wc))
            .zip(c.standard.par_chunks_mut(wc))
            .enumerate()
            .for_each(|(a, (((((d, e), s), se), sw), standard))| {
                let ci = rows.position(a);
                // Per fine column: how many standard columns of rows ci-3..=ci+3
                // end there.
                let mut streak = vec![0usize; nx];
                if ci >= 4 && ci + 4 < ny {
                    let mut count = 0;
                    for (j, streak) in streak.iter_mut().enumerate() {
                        count = if (ci - 3..=ci + 3).all(|i| this.is_standard(i, j)) { count + 1 } else { 0 };
                        *streak = count;
                    }
                }
                for b in 0..nxc {
                    let cj = cols.position(b);
                    if !this.is_hole(ci, cj) {
                        continue;
                    }
                    let fast = cj >= 4 && cj + 4 < nx && streak[cj + 3] >= 7;
                    let [dd, ee, ss, sse, ssw] = if fast {
                        *interior.get_or_init(|| this.galerkin(a, b, &rows, &cols))
                    } else {
                        this.galerkin(a, b, &rows, &cols)
                    };
                    d[b + 1] = dd;
                    e[b + 1] = ee;
                    s[b + 1] = ss;
                    se[b + 1] = sse;
                    sw[b + 1] = ssw;
                    standard[b + 1] = fast;
                }
            });
        c.nine = Some(nine);
        c.finish();
        self.rows = Some(rows);
        self.cols = Some(cols);
        c.f = vec![0.0; nyc * wc];
        c.u = vec![0.0; nyc * wc];
        c
    }

    /// Row `(a, b)` of `P^T A P`: the diagonal and the couplings to the east,
    /// south, south-east and south-west.
    fn galerkin(&self, a: usize, b: usize, rows: &Lines, cols: &Lines) -> [f64; 5] {
        let (nyf, nxf) = (self.ny as isize, self.nx as isize);
        let (nyc, nxc) = (rows.children.len() as isize, cols.children.len() as isize);
        let (ci, cj) = (rows.position(a) as isize, cols.position(b) as isize);
        let inside = |i: isize, j: isize| i >= 0 && j >= 0 && i < nyf && j < nxf;
        let hole = |i: isize, j: isize| inside(i, j) && self.is_hole(i as usize, j as usize);
        // The prolongation of coarse point (a, b), on the fine 3 x 3 around it.
        let mut phi = [[0.0; 3]; 3];
        for (di, row) in phi.iter_mut().enumerate() {
            for (dj, v) in row.iter_mut().enumerate() {
                let (i, j) = (ci + di as isize - 1, cj + dj as isize - 1);
                if hole(i, j) {
                    *v = rows.weight(i, a) * cols.weight(j, b);
                }
            }
        }
        // A phi on the fine points the prolongations of the east, south,
        // south-east and south-west neighbours reach: rows ci-1..=ci+2,
        // columns cj-2..=cj+2.
        let mut psi = [[0.0; 5]; 4];
        for (pi, row) in psi.iter_mut().enumerate() {
            for (pj, v) in row.iter_mut().enumerate() {
                let (i, j) = (ci + pi as isize - 1, cj + pj as isize - 2);
                if !hole(i, j) {
                    continue;
                }
                let mut s = 0.0;
                for di in -1..=1isize {
                    for dj in -1..=1isize {
                        let (qi, qj) = (i + di - ci + 1, j + dj - cj + 1);
                        if !(0..3).contains(&qi) || !(0..3).contains(&qj) {
                            continue;
                        }
                        let ph = phi[qi as usize][qj as usize];
                        if ph == 0.0 {
                            continue;
                        }
                        s += if di == 0 && dj == 0 {
                            self.diag_at(i as usize, j as usize) * ph
                        } else {
                            -self.coupling(i as usize, j as usize, di, dj) * ph
                        };
                    }
                }
                *v = s;
            }
        }
        let mut out = [0.0; 5];
        for (n, (oy, ox)) in [(0, 0), (0, 1), (1, 0), (1, 1), (1, -1)].into_iter().enumerate() {
            let (ja, jb) = (a as isize + oy, b as isize + ox);
            if ja >= nyc || jb < 0 || jb >= nxc {
                continue;
            }
            let (ja, jb) = (ja as usize, jb as usize);
            if !hole(rows.position(ja) as isize, cols.position(jb) as isize) {
                continue;
            }
            let mut s = 0.0;
            for (pi, row) in psi.iter().enumerate() {
                let wy = rows.weight(ci + pi as isize - 1, ja);
                if wy == 0.0 {
                    continue;
                }
                for (pj, &v) in row.iter().enumerate() {
                    if v != 0.0 {
                        s += wy * cols.weight(cj + pj as isize - 2, jb) * v;
                    }
                }
            }
            out[n] = if n == 0 { s } else { -s };
        }
        out
    }

    /// Copies the rows above and below each band of `u` into `halo`.
    fn fill_halo(&self, halo: &mut [f64], u: &[f64]) {
        let (ny, w, band) = (self.ny, self.w, self.band);
        halo.par_chunks_mut(2 * w).enumerate().for_each(|(b, halo)| {
            let (top, bottom) = halo.split_at_mut(w);
            let (r0, r1) = (b * band, ((b + 1) * band).min(ny));
            if r0 > 0 {
                top.copy_from_slice(&u[(r0 - 1) * w..r0 * w]);
            }
            if r1 < ny {
                bottom.copy_from_slice(&u[r1 * w..(r1 + 1) * w]);
            }
        });
    }

    /// One Gauss-Seidel sweep on `u` for `A u = f`, forward (red then black;
    /// colours `(i % 2, j % 2)` = (0, 0), (0, 1), (1, 0), (1, 1)) or in the
    /// reverse order. A sweep is two stages: the first colour(s) of each row
    /// then the second, the second stage of row `i` needing the first of
    /// rows `i - 1`, `i` and `i + 1`. Each band does its first stages and the
    /// second stages of its inner rows in one pass (row `i - 1`'s second
    /// stage after row `i`'s first), then the second stages of its first and
    /// last rows once the neighbouring bands' first stages are done.
    ///
    /// `zero`: `u` is taken as zero before the sweep (five-point level only;
    /// `u` need not be cleared). `dots`: `self.dots[i] = f . u` on row `i`
    /// after the sweep.
    fn sweep(&mut self, f: &[f64], u: &mut [f64], backward: bool, zero: bool, dots: bool) {
        debug_assert!(!zero || self.nine.is_none());
        let mut halo = std::mem::take(&mut self.halo);
        let mut row_dots = std::mem::take(&mut self.dots);
        let (w, band) = (self.w, self.band);
        if !zero {
            self.fill_halo(&mut halo, u);
        }
        u.par_chunks_mut(band * w).zip(halo.par_chunks(2 * w)).zip(row_dots.par_chunks_mut(band)).enumerate().for_each(
            |(b, ((ub, halo), row_dots))| {
                let rows = ub.len() / w;
                for l in 0..rows {
                    self.stage(ub, halo, b * band, l, false, backward, zero, f);
                    if l >= 2 {
                        self.stage(ub, halo, b * band, l - 1, true, backward, false, f);
                        if dots {
                            row_dots[l - 1] = self.row_dot(ub, b * band, l - 1, f);
                        }
                    }
                }
            },
        );
        self.fill_halo(&mut halo, u);
        u.par_chunks_mut(band * w).zip(halo.par_chunks(2 * w)).zip(row_dots.par_chunks_mut(band)).enumerate().for_each(
            |(b, ((ub, halo), row_dots))| {
                let rows = ub.len() / w;
                for l in if rows > 1 { vec![0, rows - 1] } else { vec![0] } {
                    self.stage(ub, halo, b * band, l, true, backward, false, f);
                    if dots {
                        row_dots[l] = self.row_dot(ub, b * band, l, f);
                    }
                }
            },
        );
        self.halo = halo;
        self.dots = row_dots;
    }

    /// `f . u` on row `r0 + l` (of a band `ub`).
    #[inline(always)]
    fn row_dot(&self, ub: &[f64], r0: usize, l: usize, f: &[f64]) -> f64 {
        let (i, w) = (r0 + l, self.w);
        let (u, f) = (&ub[l * w..(l + 1) * w], &f[i * w..(i + 1) * w]);
        let mut acc = 0.0;
        for &(s, e) in self.runs_of(i) {
            for k in s + 1..=e {
                acc += f[k] * u[k];
            }
        }
        acc
    }

    /// The first or second stage of a sweep on row `r0 + l` of a band
    /// (`zero`: the first stage of a sweep from zero).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn stage(
        &self,
        ub: &mut [f64],
        halo: &[f64],
        r0: usize,
        l: usize,
        second: bool,
        backward: bool,
        zero: bool,
        f: &[f64],
    ) {
        let (ny, nx, w) = (self.ny, self.nx, self.w);
        let i = r0 + l;
        let runs = self.runs_of(i);
        if runs.is_empty() {
            return;
        }
        let (north, row, south) = three_rows(ub, halo, l, w);
        let f = &f[i * w..(i + 1) * w];
        match &self.nine {
            None => {
                // Red points have an even i + j.
                let colour = (second ^ backward) as usize;
                let inner = 1.0 / inner_degree(i, ny);
                for &(s, e) in runs {
                    let (lo, hi, edges) = split_run(s, e, nx);
                    for j in edges.into_iter().flatten().filter(|j| (i + j + colour).is_multiple_of(2)) {
                        let k = j + 1;
                        let inv = 1.0 / degree(i, j, ny, nx);
                        row[k] = if zero {
                            inv * f[k]
                        } else {
                            inv * (f[k] + row[k - 1] + row[k + 1] + north[k] + south[k])
                        };
                    }
                    if hi <= lo {
                        continue;
                    }
                    let (f, north, south, row) = (&f[..=hi], &north[..=hi], &south[..=hi], &mut row[..hi + 2]);
                    let mut k = lo + (lo + i + colour) % 2 + 1;
                    if zero {
                        while k <= hi {
                            row[k] = inner * f[k];
                            k += 2;
                        }
                    } else {
                        while k <= hi {
                            row[k] = inner * (f[k] + row[k - 1] + row[k + 1] + north[k] + south[k]);
                            k += 2;
                        }
                    }
                }
            }
            Some(nine) => {
                // Rows of parity p in the first stage; columns of parity p
                // first in both.
                let p = backward as usize;
                if (i % 2 == p) == second {
                    return;
                }
                let c = NineRows::new(nine, &self.zeros, i, w);
                let inv_diag = &self.inv_diag[i * w..(i + 1) * w];
                for parity in [p, 1 - p] {
                    for &(s, e) in runs {
                        let mut k = s + (s + parity) % 2 + 1;
                        while k <= e {
                            row[k] = inv_diag[k] * (f[k] + c.neighbours(k, row, north, south));
                            k += 2;
                        }
                    }
                }
            }
        }
    }

    /// After a forward sweep: the residual `f - A u`, restricted along the
    /// rows into `tmp` (`ny` rows of the coarse width `wc`). The points of
    /// the colour updated last (black; `(1, 1)` on a coarse level) have a
    /// zero residual and are skipped.
    fn residual_along_rows(&mut self, f: &[f64], u: &[f64], wc: usize) {
        let mut tmp = std::mem::take(&mut self.tmp);
        let (ny, nx, w, band) = (self.ny, self.nx, self.w, self.band);
        let cols = self.cols.as_ref().expect("cols");
        tmp[..ny * wc].par_chunks_mut(band * wc).enumerate().for_each(|(b, tb)| {
            for (l, t) in tb.chunks_mut(wc).enumerate() {
                let i = b * band + l;
                t.fill(0.0);
                let runs = self.runs_of(i);
                if runs.is_empty() {
                    continue;
                }
                let row = &u[i * w..(i + 1) * w];
                let north = if i > 0 { &u[(i - 1) * w..i * w] } else { &self.zeros };
                let south = if i + 1 < ny { &u[(i + 1) * w..(i + 2) * w] } else { &self.zeros };
                let f = &f[i * w..(i + 1) * w];
                let mut add = |j: usize, r: f64| {
                    let (near, far, wn, wf) = cols.parents[j];
                    t[near + 1] += wn * r;
                    if wf != 0.0 {
                        t[far + 1] += wf * r;
                    }
                };
                match &self.nine {
                    None => {
                        let inner = inner_degree(i, ny);
                        let residual = |j: usize, d: f64| {
                            let k = j + 1;
                            f[k] - d * row[k] + row[k - 1] + row[k + 1] + north[k] + south[k]
                        };
                        for &(s, e) in runs {
                            let (lo, hi, edges) = split_run(s, e, nx);
                            for j in edges.into_iter().flatten().filter(|j| (i + j).is_multiple_of(2)) {
                                add(j, residual(j, degree(i, j, ny, nx)));
                            }
                            let mut j = lo + (lo + i) % 2;
                            while j < hi {
                                add(j, residual(j, inner));
                                j += 2;
                            }
                        }
                    }
                    Some(nine) => {
                        let c = NineRows::new(nine, &self.zeros, i, w);
                        let d = &self.diag[i * w..(i + 1) * w];
                        // On odd rows only the even columns.
                        let step = 1 + i % 2;
                        for &(s, e) in runs {
                            let mut j = if step == 2 { s + s % 2 } else { s };
                            while j < e {
                                let k = j + 1;
                                add(j, f[k] - d[k] * row[k] + c.neighbours(k, row, north, south));
                                j += step;
                            }
                        }
                    }
                }
            }
        });
        self.tmp = tmp;
    }
}

/// `fc = P^T r` on the coarse unknowns, `P` the bilinear prolongation onto
/// the fine undefined points, from `r` restricted along the rows (`tmp`).
fn restrict_columns(fine: &Level, coarse: &Level, fc: &mut [f64]) {
    let (wc, bandc) = (coarse.w, coarse.band);
    let (tmp, rows) = (&fine.tmp, fine.rows.as_ref().expect("rows"));
    fc.par_chunks_mut(bandc * wc).enumerate().for_each(|(b, fb)| {
        for (l, f) in fb.chunks_mut(wc).enumerate() {
            let ic = b * bandc + l;
            let kids = rows.children[ic];
            for &(s, e) in coarse.runs_of(ic) {
                for k in s + 1..=e {
                    let mut sum = 0.0;
                    for (i, wgt) in kids {
                        sum += wgt * tmp[i * wc + k];
                    }
                    f[k] = sum;
                }
            }
        }
    });
}

/// `u += P uc` on the fine undefined points.
fn prolong(coarse: &Level, uc: &[f64], fine: &Level, u: &mut [f64]) {
    let wc = coarse.w;
    let (wf, band) = (fine.w, fine.band);
    let (rows, cols) = (fine.rows.as_ref().expect("rows"), fine.cols.as_ref().expect("cols"));
    u.par_chunks_mut(band * wf).enumerate().for_each(|(b, ub)| {
        for (l, row) in ub.chunks_mut(wf).enumerate() {
            let i = b * band + l;
            let (near, far, wn, wf) = rows.parents[i];
            let cn = &uc[near * wc..(near + 1) * wc];
            let cf = &uc[far * wc..(far + 1) * wc];
            for &(s, e) in fine.runs_of(i) {
                for (j, v) in row[s + 1..=e].iter_mut().enumerate() {
                    let (a, c, wa, wc) = cols.parents[s + j];
                    let mut add = wn * (wa * cn[a + 1] + wc * cn[c + 1]);
                    if wf != 0.0 {
                        add += wf * (wa * cf[a + 1] + wc * cf[c + 1]);
                    }
                    *v += add;
                }
            }
        }
    });
}

/// `u = B f`, `B` one V-cycle from `levels[0]` down; on the finest level
/// (`dots`) also `levels[0].dots[i] = f . u` on row `i`.
fn vcycle(levels: &mut [Level], f: &[f64], u: &mut [f64], dots: bool) {
    let (level, coarser) = levels.split_first_mut().expect("a level");
    if let Some(direct) = level.direct.as_mut() {
        direct.solve(f, u);
        if dots {
            for (i, dot) in level.dots.iter_mut().enumerate() {
                *dot = f[i * level.w..(i + 1) * level.w].iter().zip(&u[i * level.w..]).map(|(a, b)| a * b).sum();
            }
        }
        return;
    }
    let coarse = &mut coarser[0];
    let wc = coarse.w;
    let five = level.nine.is_none();
    if !five {
        u.fill(0.0);
    }
    level.sweep(f, u, false, five, false);
    level.residual_along_rows(f, u, wc);
    let mut fc = std::mem::take(&mut coarse.f);
    let mut uc = std::mem::take(&mut coarse.u);
    restrict_columns(level, coarse, &mut fc);
    vcycle(coarser, &fc, &mut uc, false);
    let coarse = &mut coarser[0];
    prolong(coarse, &uc, level, u);
    coarse.f = fc;
    coarse.u = uc;
    level.sweep(f, u, true, false, dots);
}

/// A dense Cholesky factor of the operator on a level's unknowns.
struct Direct {
    /// Position of each unknown in the level's arrays.
    index: Vec<usize>,
    /// Lower factor, row-major `n x n`.
    factor: Vec<f64>,
    work: Vec<f64>,
}

impl Direct {
    fn new(level: &Level) -> Result<Direct, SurfaceError> {
        let w = level.w;
        let mut number = vec![usize::MAX; level.ny * w];
        let mut index = Vec::new();
        for i in 0..level.ny {
            for j in 0..level.nx {
                if level.is_hole(i, j) {
                    number[i * w + j + 1] = index.len();
                    index.push(i * w + j + 1);
                }
            }
        }
        let n = index.len();
        let mut a = vec![0.0; n * n];
        for i in 0..level.ny {
            for j in 0..level.nx {
                let p = number[i * w + j + 1];
                if p == usize::MAX {
                    continue;
                }
                a[p * n + p] = level.diag_at(i, j);
                for (di, dj) in [(0, 1), (1, 0), (1, 1), (1, -1)] {
                    let c = level.coupling(i, j, di, dj);
                    if c != 0.0 {
                        let (qi, qj) = ((i as isize + di) as usize, (j as isize + dj) as usize);
                        let q = number[qi * w + qj + 1];
                        a[p * n + q] = -c;
                        a[q * n + p] = -c;
                    }
                }
            }
        }
        for k in 0..n {
            for l in 0..=k {
                let mut s = a[k * n + l];
                for m in 0..l {
                    s -= a[k * n + m] * a[l * n + m];
                }
                if l == k {
                    if s.is_nan() || s <= 0.0 {
                        return Err(SurfaceError::Fill("the coarsest multigrid level is singular".into()));
                    }
                    a[k * n + k] = s.sqrt();
                } else {
                    a[k * n + l] = s / a[l * n + l];
                }
            }
        }
        Ok(Direct { index, factor: a, work: vec![0.0; n] })
    }

    fn solve(&mut self, f: &[f64], u: &mut [f64]) {
        let n = self.index.len();
        let (l, y) = (&self.factor, &mut self.work);
        for k in 0..n {
            let mut s = f[self.index[k]];
            for m in 0..k {
                s -= l[k * n + m] * y[m];
            }
            y[k] = s / l[k * n + k];
        }
        for k in (0..n).rev() {
            let mut s = y[k];
            for m in k + 1..n {
                s -= l[m * n + k] * y[m];
            }
            y[k] = s / l[k * n + k];
        }
        u.fill(0.0);
        for (k, &at) in self.index.iter().enumerate() {
            u[at] = y[k];
        }
    }
}

/// Preconditioned conjugate gradients on the finest level.
struct Pcg {
    levels: Vec<Level>,
    /// The defined heights less their mean, and the unknowns.
    field: Vec<f64>,
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    /// Per row partial sums.
    rows: Vec<f64>,
    x_rows: Vec<f64>,
}

impl Pcg {
    fn new(levels: Vec<Level>, field: Vec<f64>) -> Pcg {
        let n = field.len();
        let ny = levels[0].ny;
        Pcg {
            levels,
            field,
            r: vec![0.0; n],
            z: vec![0.0; n],
            p: vec![0.0; n],
            q: vec![0.0; n],
            rows: vec![0.0; ny],
            x_rows: vec![0.0; ny],
        }
    }

    /// Sum of the row sums, in order.
    fn total(&self) -> f64 {
        self.rows.iter().sum()
    }

    /// `r = b - A x` from the field, in differences (`sum (v_q - v_p)` over
    /// the neighbours inside the grid); returns `|r|^2` and `|x|^2`.
    fn recompute_residual(&mut self) -> (f64, f64) {
        let level = &self.levels[0];
        let (ny, nx, w, band) = (level.ny, level.nx, level.w, level.band);
        let v = &self.field;
        self.r
            .par_chunks_mut(band * w)
            .zip(self.rows.par_chunks_mut(band))
            .zip(self.x_rows.par_chunks_mut(band))
            .enumerate()
            .for_each(|(b, ((rb, sums), x_sums))| {
                for (l, ((r, sum), x_sum)) in rb.chunks_mut(w).zip(sums).zip(x_sums).enumerate() {
                    let i = b * band + l;
                    let (mut acc, mut xx) = (0.0, 0.0);
                    for &(s, e) in level.runs_of(i) {
                        for j in s..e {
                            let k = i * w + j + 1;
                            let c = v[k];
                            let mut value = 0.0;
                            if j > 0 {
                                value += v[k - 1] - c;
                            }
                            if j + 1 < nx {
                                value += v[k + 1] - c;
                            }
                            if i > 0 {
                                value += v[k - w] - c;
                            }
                            if i + 1 < ny {
                                value += v[k + w] - c;
                            }
                            r[j + 1] = value;
                            acc += value * value;
                            xx += c * c;
                        }
                    }
                    *sum = acc;
                    *x_sum = xx;
                }
            });
        (self.total(), self.x_rows.iter().sum())
    }

    /// `z = B r`; returns `r . z`.
    fn precondition(&mut self) -> f64 {
        vcycle(&mut self.levels, &self.r, &mut self.z, true);
        self.levels[0].dots.iter().sum()
    }

    /// `q = A p`; returns `p . q`.
    fn apply(&mut self) -> f64 {
        let level = &self.levels[0];
        let (ny, nx, w, band) = (level.ny, level.nx, level.w, level.band);
        let p = &self.p;
        self.q.par_chunks_mut(band * w).zip(self.rows.par_chunks_mut(band)).enumerate().for_each(|(b, (qb, sums))| {
            for (l, (q, sum)) in qb.chunks_mut(w).zip(sums).enumerate() {
                let i = b * band + l;
                let row = &p[i * w..(i + 1) * w];
                let north = if i > 0 { &p[(i - 1) * w..i * w] } else { &level.zeros };
                let south = if i + 1 < ny { &p[(i + 1) * w..(i + 2) * w] } else { &level.zeros };
                let inner = inner_degree(i, ny);
                let mut acc = 0.0;
                for &(s, e) in level.runs_of(i) {
                    let (lo, hi, edges) = split_run(s, e, nx);
                    for j in edges.into_iter().flatten() {
                        let k = j + 1;
                        q[k] = degree(i, j, ny, nx) * row[k] - (row[k - 1] + row[k + 1] + north[k] + south[k]);
                    }
                    if hi > lo {
                        let (row, north, south, q) = (&row[..hi + 2], &north[..=hi], &south[..=hi], &mut q[..=hi]);
                        for k in lo + 1..=hi {
                            q[k] = inner * row[k] - (row[k - 1] + row[k + 1] + north[k] + south[k]);
                        }
                    }
                    for k in s + 1..=e {
                        acc += row[k] * q[k];
                    }
                }
                *sum = acc;
            }
        });
        self.total()
    }

    /// `x += alpha p`, `r -= alpha q`; returns `|r|^2`.
    fn step(&mut self, alpha: f64) -> f64 {
        let level = &self.levels[0];
        let (w, band) = (level.w, level.band);
        let (p, q) = (&self.p, &self.q);
        self.field
            .par_chunks_mut(band * w)
            .zip(self.r.par_chunks_mut(band * w))
            .zip(self.rows.par_chunks_mut(band))
            .enumerate()
            .for_each(|(b, ((xb, rb), sums))| {
                for (l, ((x, r), sum)) in xb.chunks_mut(w).zip(rb.chunks_mut(w)).zip(sums).enumerate() {
                    let i = b * band + l;
                    let (p, q) = (&p[i * w..(i + 1) * w], &q[i * w..(i + 1) * w]);
                    let mut acc = 0.0;
                    for &(s, e) in level.runs_of(i) {
                        for k in s + 1..=e {
                            x[k] += alpha * p[k];
                            r[k] -= alpha * q[k];
                            acc += r[k] * r[k];
                        }
                    }
                    *sum = acc;
                }
            });
        self.total()
    }

    /// `p = z + beta p`.
    fn direction(&mut self, beta: f64) {
        let level = &self.levels[0];
        let (w, band) = (level.w, level.band);
        let z = &self.z;
        self.p.par_chunks_mut(band * w).enumerate().for_each(|(b, pb)| {
            for (l, p) in pb.chunks_mut(w).enumerate() {
                let i = b * band + l;
                let z = &z[i * w..(i + 1) * w];
                for &(s, e) in level.runs_of(i) {
                    for k in s + 1..=e {
                        p[k] = z[k] + beta * p[k];
                    }
                }
            }
        });
    }

    /// Iterates until `|r| <= max(goal, FLOOR |x|)` (the residual
    /// recomputed from the field); returns the iterations and `|r|`.
    fn solve(&mut self, goal: f64, tolerance: f64, max_iterations: usize) -> Result<(usize, f64), SurfaceError> {
        let mut iterations = 0;
        let (mut rr, xx) = self.recompute_residual();
        let mut goal2 = goal.max(FLOOR * xx.sqrt()).powi(2);
        // Restarts only if the recurrence's residual drifts from the true one.
        loop {
            if !rr.is_finite() {
                return Err(SurfaceError::Fill(format!("the residual is not finite after {iterations} iterations")));
            }
            if rr <= goal2 {
                break;
            }
            let mut rz = self.precondition();
            self.p.copy_from_slice(&self.z);
            loop {
                if iterations == max_iterations {
                    return Err(SurfaceError::Fill(format!(
                        "no convergence after {iterations} iterations (relative residual {:.1e} against {:.0e})",
                        rr.sqrt() / goal * tolerance,
                        tolerance
                    )));
                }
                iterations += 1;
                let pq = self.apply();
                if !(pq > 0.0 && rz > 0.0) {
                    break;
                }
                rr = self.step(rz / pq);
                if rr.is_nan() || rr <= goal2 {
                    break;
                }
                let rz_new = self.precondition();
                let beta = rz_new / rz;
                rz = rz_new;
                self.direction(beta);
            }
            let (r2, xx) = self.recompute_residual();
            rr = r2;
            goal2 = goal.max(FLOOR * xx.sqrt()).powi(2);
        }
        Ok((iterations, rr.sqrt()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_filled_hole_in_a_plane_is_the_plane() {
        let plane = |i: usize, j: usize| 2e-6 + 3e-7 * j as f64 - 1e-7 * i as f64;
        let mut h = Array2::from_shape_fn((20, 30), |(i, j)| plane(i, j));
        for i in 5..12 {
            for j in 8..20 {
                h[[i, j]] = f64::NAN;
            }
        }
        h[[15, 3]] = f64::NAN;
        let f = laplace_fill(&h).unwrap();
        for ((i, j), v) in f.indexed_iter() {
            assert!((v - plane(i, j)).abs() < 1e-15, "({i},{j}): {v} vs {}", plane(i, j));
        }
    }

    #[test]
    fn holes_at_the_edge_and_corner_are_filled_with_finite_values() {
        let mut h = Array2::from_shape_fn((8, 8), |(i, j)| (i * j) as f64);
        h[[0, 0]] = f64::NAN;
        h[[0, 1]] = f64::NAN;
        h[[7, 4]] = f64::NAN;
        let f = laplace_fill(&h).unwrap();
        assert!(f.iter().all(|v| v.is_finite()));
        // Bounded by the defined values around (maximum principle).
        assert!(f[[0, 0]] >= 0.0 && f[[0, 0]] <= 7.0);
    }

    #[test]
    fn all_missing_cannot_be_filled() {
        assert!(laplace_fill(&Array2::from_elem((3, 3), f64::NAN)).is_err());
    }

    #[test]
    fn an_infinite_height_is_refused() {
        let mut h = Array2::from_elem((4, 5), 1.0);
        h[[1, 1]] = f64::NAN;
        h[[2, 3]] = f64::NEG_INFINITY;
        assert_eq!(laplace_fill(&h).unwrap_err(), SurfaceError::Infinite { row: 2, col: 3 });
    }

    #[test]
    fn the_scale_of_the_heights_does_not_matter() {
        let h = shapes()[6].1.clone();
        let f = laplace_fill(&h).unwrap();
        for factor in [1e-150, 1e-9, 1e150] {
            let scaled = laplace_fill(&h.mapv(|v| v * factor)).unwrap();
            assert!(difference(&scaled.mapv(|v| v / factor), &f) <= 1e-12, "{factor:e}");
        }
    }

    #[test]
    fn a_surface_without_holes_is_returned_as_it_is() {
        let h = Array2::from_shape_fn((5, 7), |(i, j)| (i * 7 + j) as f64);
        let (f, report) = laplace_fill_report(&h).unwrap();
        assert_eq!(f, h);
        assert_eq!(report.iterations, 0);
    }

    /// The same equations solved directly: banded Cholesky on the undefined
    /// points in row-major order (a south neighbour is at most `nx` unknowns
    /// on).
    fn direct_fill(h: &Array2<f64>) -> Array2<f64> {
        let (ny, nx) = h.dim();
        let mut index = Array2::from_elem((ny, nx), usize::MAX);
        let mut holes = Vec::new();
        for ((i, j), v) in h.indexed_iter() {
            if v.is_nan() {
                index[[i, j]] = holes.len();
                holes.push((i, j));
            }
        }
        let n = holes.len();
        let bw = nx;
        let at = |k: usize, l: usize| k * (bw + 1) + (k - l);
        let mut band = vec![0.0f64; n * (bw + 1)];
        let mut b = vec![0.0; n];
        for (k, &(i, j)) in holes.iter().enumerate() {
            let neighbours = [
                (i > 0).then(|| (i - 1, j)),
                (i + 1 < ny).then(|| (i + 1, j)),
                (j > 0).then(|| (i, j - 1)),
                (j + 1 < nx).then(|| (i, j + 1)),
            ];
            for (a, c) in neighbours.into_iter().flatten() {
                band[at(k, k)] += 1.0;
                if h[[a, c]].is_nan() {
                    let l = index[[a, c]];
                    if l < k {
                        band[at(k, l)] = -1.0;
                    }
                } else {
                    b[k] += h[[a, c]];
                }
            }
        }
        for k in 0..n {
            let lo = k.saturating_sub(bw);
            for l in lo..=k {
                let mut s = band[at(k, l)];
                for m in lo.max(l.saturating_sub(bw))..l {
                    s -= band[at(k, m)] * band[at(l, m)];
                }
                band[at(k, l)] = if l == k { s.sqrt() } else { s / band[at(l, l)] };
            }
        }
        let mut x = b;
        for k in 0..n {
            let mut s = x[k];
            for m in k.saturating_sub(bw)..k {
                s -= band[at(k, m)] * x[m];
            }
            x[k] = s / band[at(k, k)];
        }
        for k in (0..n).rev() {
            let mut s = x[k];
            for m in k + 1..n.min(k + bw + 1) {
                s -= band[at(m, k)] * x[m];
            }
            x[k] = s / band[at(k, k)];
        }
        let mut out = h.clone();
        for (k, &(i, j)) in holes.iter().enumerate() {
            out[[i, j]] = x[k];
        }
        out
    }

    /// A wavy surface with noise about a mean of 1.5.
    fn surface(ny: usize, nx: usize, seed: u64) -> Array2<f64> {
        let mut rng = crate::surface::synthetic::SplitMix64::new(seed);
        Array2::from_shape_fn((ny, nx), |(i, j)| {
            1.5 + (0.3 * i as f64).sin() * (0.2 * j as f64).cos() + 0.2 * rng.normal()
        })
    }

    fn cut(mut h: Array2<f64>, hole: impl Fn(usize, usize) -> bool) -> Array2<f64> {
        for ((i, j), v) in h.indexed_iter_mut() {
            if hole(i, j) {
                *v = f64::NAN;
            }
        }
        h
    }

    /// Random discs of radii 1 to `r`.
    fn discs(ny: usize, nx: usize, count: usize, r: f64, seed: u64) -> Vec<(f64, f64, f64)> {
        let mut rng = crate::surface::synthetic::SplitMix64::new(seed);
        (0..count)
            .map(|_| (rng.uniform() * ny as f64, rng.uniform() * nx as f64, 1.0 + rng.uniform() * (r - 1.0)))
            .collect()
    }

    fn in_discs(d: &[(f64, f64, f64)], i: usize, j: usize) -> bool {
        d.iter().any(|&(ci, cj, r)| (i as f64 - ci).powi(2) + (j as f64 - cj).powi(2) <= r * r)
    }

    /// Hole shapes over the sizes the fill must handle.
    fn shapes() -> Vec<(&'static str, Array2<f64>)> {
        let mut random = crate::surface::synthetic::SplitMix64::new(11);
        let ninety: Vec<bool> = (0..48 * 48).map(|_| random.uniform() < 0.9).collect();
        let small = discs(64, 48, 40, 4.0, 5);
        let odd = discs(37, 23, 8, 5.0, 9);
        vec![
            ("one point", cut(surface(16, 16, 1), |i, j| (i, j) == (7, 9))),
            ("a line across the grid", cut(surface(32, 32, 2), |i, _| i == 10)),
            ("a vertical line", cut(surface(32, 32, 3), |i, j| j == 5 && (3..29).contains(&i))),
            ("a diagonal line", cut(surface(32, 32, 4), |i, j| i == j)),
            (
                "a big central disc",
                cut(surface(64, 64, 5), |i, j| {
                    (i as f64 - 31.5).powi(2) + (j as f64 - 31.5).powi(2) <= 27.0f64.powi(2)
                }),
            ),
            (
                "holes at the edges and corners",
                cut(surface(40, 40, 6), |i, j| {
                    (i < 6 && j < 6)
                        || (i >= 33 && j >= 33)
                        || (i == 0 && (10..30).contains(&j))
                        || (j == 0 && (12..28).contains(&i))
                        || (i == 39 && j == 0)
                        || (i == 0 && j == 39)
                }),
            ),
            ("many small holes", cut(surface(64, 48, 7), |i, j| in_discs(&small, i, j))),
            ("a 90 % hole", cut(surface(48, 48, 8), |i, j| ninety[i * 48 + j])),
            ("all but three points", cut(surface(50, 50, 9), |i, j| ![(3, 4), (25, 40), (49, 0)].contains(&(i, j)))),
            ("37 x 23", cut(surface(37, 23, 10), |i, j| in_discs(&odd, i, j) || (i == 36 && j > 10))),
            ("23 x 37 with a strip", cut(surface(23, 37, 12), |i, j| (5..9).contains(&i) || j == 36)),
            ("a checkerboard", cut(surface(30, 30, 13), |i, j| (i + j) % 2 == 0)),
            ("odd rows and columns", cut(surface(34, 34, 14), |i, j| i % 2 == 1 && j % 2 == 1)),
            (
                "a serpentine channel",
                cut(surface(33, 33, 15), |i, j| {
                    (i % 4 == 1 && (1..32).contains(&j)) || (i % 8 == 3 && j == 31) || (i % 8 == 7 && j == 1)
                }),
            ),
            ("1 x 40", cut(surface(1, 40, 16), |_, j| j < 4 || (10..25).contains(&j) || j == 39)),
            ("33 x 1", cut(surface(33, 1, 17), |i, _| (1..20).contains(&i) || i == 32)),
            ("2 x 2 with three holes", cut(surface(2, 2, 18), |i, j| (i, j) != (1, 0))),
            ("2 x 2 with one hole", cut(surface(2, 2, 19), |i, j| (i, j) == (0, 1))),
            ("2 x 3", cut(surface(2, 3, 20), |i, j| i == 0 || j == 2)),
        ]
    }

    /// Largest difference at the filled points over the largest height.
    fn difference(a: &Array2<f64>, b: &Array2<f64>) -> f64 {
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
    }

    /// Deep hierarchies: coarsened down to a single point or unknown.
    const DEEP: Settings =
        Settings { direct_max: 1, band_points: 1 << 17, max_iterations: MAX_ITERATIONS, tolerance: TOLERANCE };

    #[test]
    fn the_fill_equals_a_direct_solve_of_the_same_equations_on_every_hole_shape() {
        for (name, h) in shapes() {
            assert!(h.iter().any(|v| v.is_nan()) && h.iter().any(|v| !v.is_nan()), "{name}");
            let reference = direct_fill(&h);
            for settings in [Settings::default(), DEEP] {
                let (f, report) = fill(&h, &settings).unwrap();
                for (a, b) in f.iter().zip(&h) {
                    assert!(a.is_finite());
                    assert!(b.is_nan() || a == b, "{name}: a defined point changed");
                }
                let e = difference(&f, &reference);
                assert!(e <= 1e-10, "{name} ({settings:?}): {e:e} from the direct solve, {report:?}");
                assert!(report.relative_residual <= TOLERANCE, "{name}: {report:?}");
            }
        }
    }

    #[test]
    fn deep_hierarchies_take_few_iterations() {
        for (name, h) in shapes() {
            let (_, report) = fill(&h, &DEEP).unwrap();
            assert!(report.iterations <= 30, "{name}: {report:?}");
        }
        let (_, report) = fill(&shapes()[4].1, &Settings::default()).unwrap();
        assert!(report.levels >= 2 && report.iterations <= 20, "{report:?}");
    }

    #[test]
    fn the_interior_shortcut_of_the_galerkin_product_is_the_product() {
        let d = discs(96, 80, 6, 6.0, 41);
        let cases = [
            cut(surface(96, 80, 42), |i, j| i > 0 && j > 0 && i < 95 && j < 79 && !in_discs(&d, i, j)),
            cut(surface(77, 90, 43), |i, j| (i as f64 - 40.0).powi(2) + (j as f64 - 45.0).powi(2) < 1300.0 || j == 89),
        ];
        for h in cases {
            let (ny, nx) = h.dim();
            let levels = setup(h.as_slice().unwrap(), ny, nx, &DEEP).unwrap().levels;
            assert!(levels.len() >= 4);
            for (k, pair) in levels.windows(2).enumerate() {
                let (fine, coarse) = (&pair[0], &pair[1]);
                let (rows, cols) = (fine.rows.as_ref().unwrap(), fine.cols.as_ref().unwrap());
                let nine = coarse.nine.as_ref().unwrap();
                for a in 0..coarse.ny {
                    for b in 0..coarse.nx {
                        let at = a * coarse.w + b + 1;
                        let stored = [coarse.diag[at], nine.e[at], nine.s[at], nine.se[at], nine.sw[at]];
                        let expected = if coarse.is_hole(a, b) { fine.galerkin(a, b, rows, cols) } else { [0.0; 5] };
                        assert_eq!(stored, expected, "level {} point ({a}, {b})", k + 1);
                    }
                }
                if k < 2 {
                    assert!(coarse.standard.iter().any(|&s| s), "no shortcut on level {}", k + 1);
                }
            }
        }
    }

    #[test]
    fn a_plane_and_a_quadratic_harmonic_function_are_reproduced_in_the_holes() {
        let plane = |i: usize, j: usize| 2e-6 + 3e-7 * j as f64 - 1e-7 * i as f64;
        let saddle = |i: usize, j: usize| {
            let (x, y) = (j as f64 - 20.0, i as f64 - 14.0);
            3.0 + x * x - y * y
        };
        let small = discs(48, 40, 25, 5.0, 21);
        let mut random = crate::surface::synthetic::SplitMix64::new(22);
        let ninety: Vec<bool> = (0..48 * 40).map(|_| random.uniform() < 0.9).collect();
        // Holes inside the grid: at an edge the zero normal derivative is not
        // the function's.
        type Hole<'a> = Box<dyn Fn(usize, usize) -> bool + 'a>;
        let holes: [(&str, Hole); 3] = [
            ("a disc", Box::new(|i, j| (i as f64 - 24.0).powi(2) + (j as f64 - 19.0).powi(2) <= 15.0f64.powi(2))),
            ("many discs", Box::new(|i, j| in_discs(&small, i, j))),
            ("90 %", Box::new(|i, j| ninety[i * 40 + j])),
        ];
        for (name, hole) in &holes {
            let inside = |i: usize, j: usize| i > 0 && j > 0 && i < 47 && j < 39 && hole(i, j);
            for settings in [Settings::default(), DEEP] {
                let h = Array2::from_shape_fn((48, 40), |(i, j)| if inside(i, j) { f64::NAN } else { plane(i, j) });
                let f = fill(&h, &settings).unwrap().0;
                for ((i, j), v) in f.indexed_iter() {
                    assert!((v - plane(i, j)).abs() <= 1e-10 * 2e-5, "plane, {name} ({i},{j}): {v} vs {}", plane(i, j));
                }
                let h = Array2::from_shape_fn((48, 40), |(i, j)| if inside(i, j) { f64::NAN } else { saddle(i, j) });
                let f = fill(&h, &settings).unwrap().0;
                for ((i, j), v) in f.indexed_iter() {
                    assert!(
                        (v - saddle(i, j)).abs() <= 1e-10 * 1e3,
                        "x^2 - y^2, {name} ({i},{j}): {v} vs {}",
                        saddle(i, j)
                    );
                }
            }
        }
    }

    #[test]
    fn the_same_result_on_one_and_three_threads_and_any_band() {
        let d = discs(150, 200, 30, 12.0, 31);
        let h = cut(surface(150, 200, 32), |i, j| {
            in_discs(&d, i, j) || (i as f64 - 70.0).powi(2) + (j as f64 - 90.0).powi(2) <= 50.0f64.powi(2)
        });
        let on = |threads: usize, settings: Settings| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| fill(&h, &settings).unwrap())
        };
        let thin = Settings { band_points: 300, ..Settings::default() };
        let (one, report) = on(1, Settings::default());
        assert!(report.levels >= 3, "{report:?}");
        for (threads, settings) in [(3, Settings::default()), (1, thin), (3, thin)] {
            let (other, r) = on(threads, settings);
            assert_eq!(r, report, "{threads} threads, {settings:?}");
            assert!(one.iter().zip(&other).all(|(a, b)| a.to_bits() == b.to_bits()), "{threads} threads, {settings:?}");
        }
        let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        assert_eq!(pool.install(|| laplace_fill(&h).unwrap()), one);
    }

    #[test]
    fn a_tolerance_rounding_cannot_reach_stops_at_the_floor() {
        // 1e-19 is below the residual of the answer rounded to f64.
        let h = shapes()[4].1.clone();
        let settings = Settings { tolerance: 1e-19, ..Settings::default() };
        let (f, report) = fill(&h, &settings).unwrap();
        assert!(report.iterations < 40 && report.relative_residual < 1e-14, "{report:?}");
        assert!(difference(&f, &direct_fill(&h)) <= 1e-12);
    }

    #[test]
    fn the_iteration_cap_gives_an_error_not_an_answer() {
        let h = shapes()[4].1.clone();
        let settings = Settings { max_iterations: 2, ..Settings::default() };
        match fill(&h, &settings) {
            Err(SurfaceError::Fill(message)) => {
                assert!(message.contains("no convergence after 2 iterations"), "{message}")
            }
            other => panic!("{other:?}"),
        }
    }
}
