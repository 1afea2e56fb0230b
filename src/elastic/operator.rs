//! The FFT convolution `u = K * p`, planned once per grid.
//!
//! Layout: arrays are `[row, col] = [y, x]`. A 2-D real transform is done as
//! real-to-complex transforms of the rows (realfft), then complex transforms
//! of the columns (rustfft), gathered a few columns at a time so that each
//! group fits in cache. The kernel's spectrum is real (the kernel is even in
//! `x` and in `y`) and is stored as one real number per mode, for half the
//! `y` frequencies (it is even in `l` too).
//!
//! For the non-periodic case (DC-FFT) the pressure occupies the first
//! `ny` x `nx` nodes of a `2ny` x `2nx` zero-padded grid. The forward pass
//! transforms only the `ny` non-zero rows; the inverse pass transforms back
//! only the `ny` rows that are kept. The row spectra of the `ny` kept rows are
//! the only complex array (`ny` x `(nxf/2 + 1)`); each column is padded to
//! `2ny` in a small per-task buffer.
//!
//! A profile (a grid of one row) has columns of length 1, whose transforms
//! are the identity: its column stage is the kernel product alone.
//!
//! All buffers and scratch space are allocated in [`ElasticOperator::new`];
//! [`ElasticOperator::apply`] allocates nothing. Large grids are split into
//! a fixed number of row and column chunks that rayon runs in parallel, each
//! with its own scratch.

use std::sync::Arc;

use ndarray::{Array2, ArrayView2, ArrayViewMut2, Axis};
use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

use super::ElasticError;
use super::kernel::{love_rectangle, periodic_fourier, strip, wrapped};

/// Columns transformed together in one column task (one contiguous buffer).
const COLUMN_GROUP: usize = 8;
/// Grids with fewer nodes than this run the transform on the calling thread.
const PARALLEL_MIN_NODES: usize = 128 * 128;

/// Boundary condition of the half-space in the plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Boundary {
    /// The surface repeats with the period of the scan (`Lx`, `Ly`).
    Periodic,
    /// An isolated scan on an infinite half-space: linear convolution by
    /// zero padding (DC-FFT).
    NonPeriodic,
}

/// A regular grid of `nx` x `ny` nodes with pixel sizes `dx`, `dy` (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// Nodes along x (columns).
    pub nx: usize,
    /// Nodes along y (rows).
    pub ny: usize,
    /// Pixel size along x (m).
    pub dx: f64,
    /// Pixel size along y (m).
    pub dy: f64,
}

impl Grid {
    /// Number of nodes `nx ny`.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// True for a grid without nodes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// True for a grid of one row: a profile, whose contact is the
    /// plane-strain line contact of a surface that does not vary along y
    /// (per unit length of it).
    pub fn is_profile(&self) -> bool {
        self.ny == 1
    }

    /// Cell area `dx dy` (m^2).
    pub fn cell_area(&self) -> f64 {
        self.dx * self.dy
    }

    /// Physical size `(Lx, Ly) = (nx dx, ny dy)` (m).
    pub fn size(&self) -> (f64, f64) {
        (self.nx as f64 * self.dx, self.ny as f64 * self.dy)
    }
}

struct RowScratch {
    real: Vec<f64>,
    fft: Vec<Complex64>,
}

struct ColumnScratch {
    columns: Vec<Complex64>,
    fft: Vec<Complex64>,
}

/// Where an [`ElasticOperator`] is in a convolution: what its spectrum
/// array holds. The stages run in this order, each once per convolution;
/// debug builds check it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stage {
    /// Nothing of use: [`ElasticOperator::forward_rows`] comes next.
    Idle,
    /// The row spectra of the input:
    /// [`ElasticOperator::convolve_columns`] comes next.
    RowsTransformed,
    /// The row spectra of the output: [`ElasticOperator::inverse_rows`]
    /// comes next.
    Convolved,
}

/// How the row stages split the grid: blocks of `rows_per_block` whole
/// rows (the last block the rest), one parallel task each, in row order.
/// A caller of the row stages splits its arrays with it, so that block `i`
/// of its data goes with block `i` of the spectrum.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct RowBlocks {
    nx: usize,
    ny: usize,
    rows_per_block: usize,
}

impl RowBlocks {
    /// Number of blocks.
    pub(crate) fn count(&self) -> usize {
        self.ny.div_ceil(self.rows_per_block)
    }

    /// An array of one value per node (`ny nx`, row-major) split into the
    /// blocks.
    pub(crate) fn split_nodes<'a, T: Sync>(&self, nodes: &'a [T]) -> rayon::slice::Chunks<'a, T> {
        debug_assert_eq!(nodes.len(), self.nx * self.ny, "one value per node");
        nodes.par_chunks(self.rows_per_block * self.nx)
    }

    /// As [`RowBlocks::split_nodes`], mutable.
    pub(crate) fn split_nodes_mut<'a, T: Send>(&self, nodes: &'a mut [T]) -> rayon::slice::ChunksMut<'a, T> {
        debug_assert_eq!(nodes.len(), self.nx * self.ny, "one value per node");
        nodes.par_chunks_mut(self.rows_per_block * self.nx)
    }

    /// An array of one value per grid row split into the blocks.
    pub(crate) fn split_rows_mut<'a, T: Send>(&self, rows: &'a mut [T]) -> rayon::slice::ChunksMut<'a, T> {
        debug_assert_eq!(rows.len(), self.ny, "one value per grid row");
        rows.par_chunks_mut(self.rows_per_block)
    }
}

/// The elastic influence operator of a grid: `u = K * p`, deflection (m)
/// from nodal pressures (Pa), for a given contact modulus `E*`.
pub struct ElasticOperator {
    grid: Grid,
    boundary: Boundary,
    /// FFT lengths along x and y (`nx`, `ny` periodic; `2nx`, `2ny` DC-FFT).
    nxf: usize,
    nyf: usize,
    /// Complex values per row spectrum, `nxf/2 + 1`.
    nxc: usize,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    col_forward: Arc<dyn Fft<f64>>,
    col_inverse: Arc<dyn Fft<f64>>,
    /// Kernel spectrum, normalised by `1/(nxf nyf)`; shape `(nxc, nyf/2 + 1)`.
    kernel: Array2<f64>,
    /// Row spectra of the kept rows; shape `(ny, nxc)`. What they hold is
    /// `stage`.
    spectrum: Array2<Complex64>,
    /// Which stage of a convolution `spectrum` is at.
    stage: Stage,
    /// The blocks of rows of the row stages.
    row_blocks: RowBlocks,
    row_scratch: Vec<RowScratch>,
    col_chunk: usize,
    col_scratch: Vec<ColumnScratch>,
    /// `sum_l K |X|^2` per column of the half spectrum, weighted for the
    /// columns it stands for (the energy of the last convolution).
    column_energy: Vec<f64>,
}

/// Transform lengths along x and y: the grid's, periodic; doubled for
/// DC-FFT (zero padding), except along y for a profile, whose plane-strain
/// kernel acts along x alone.
fn transform_lengths(grid: Grid, boundary: Boundary) -> (usize, usize) {
    match (boundary, grid.is_profile()) {
        (Boundary::Periodic, _) => (grid.nx, grid.ny),
        (Boundary::NonPeriodic, false) => (2 * grid.nx, 2 * grid.ny),
        (Boundary::NonPeriodic, true) => (2 * grid.nx, 1),
    }
}

impl ElasticOperator {
    /// Plans the transforms and computes the kernel spectrum for `grid`, the
    /// contact modulus `modulus` (Pa) and the `boundary`.
    pub fn new(grid: Grid, modulus: f64, boundary: Boundary) -> Result<Self, ElasticError> {
        if grid.nx < 1 || grid.ny < 1 {
            return Err(ElasticError::EmptyGrid);
        }
        for (name, v) in [("dx", grid.dx), ("dy", grid.dy), ("modulus", modulus)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ElasticError::NonPositive { name, value: v });
            }
        }
        let (nxf, nyf) = transform_lengths(grid, boundary);
        let nxc = nxf / 2 + 1;
        let mut real_planner = RealFftPlanner::<f64>::new();
        let r2c = real_planner.plan_fft_forward(nxf);
        let c2r = real_planner.plan_fft_inverse(nxf);
        let mut planner = FftPlanner::<f64>::new();
        let col_forward = planner.plan_fft_forward(nyf);
        let col_inverse = planner.plan_fft_inverse(nyf);

        let chunks = if grid.len() < PARALLEL_MIN_NODES { 1 } else { 2 * rayon::current_num_threads() };
        let row_blocks = RowBlocks { nx: grid.nx, ny: grid.ny, rows_per_block: grid.ny.div_ceil(chunks).max(1) };
        let col_chunk = nxc.div_ceil(chunks).max(1);
        let row_scratch_len = r2c.get_scratch_len().max(c2r.get_scratch_len());
        let row_scratch = (0..row_blocks.count())
            .map(|_| RowScratch { real: vec![0.0; nxf], fft: vec![Complex64::default(); row_scratch_len] })
            .collect();
        let col_scratch_len = col_forward.get_inplace_scratch_len().max(col_inverse.get_inplace_scratch_len());
        let col_scratch = (0..nxc.div_ceil(col_chunk))
            .map(|_| ColumnScratch {
                columns: vec![Complex64::default(); COLUMN_GROUP * nyf],
                fft: vec![Complex64::default(); col_scratch_len],
            })
            .collect();

        let mut op = ElasticOperator {
            grid,
            boundary,
            nxf,
            nyf,
            nxc,
            r2c,
            c2r,
            col_forward,
            col_inverse,
            kernel: Array2::zeros((nxc, nyf / 2 + 1)),
            spectrum: Array2::zeros((grid.ny, nxc)),
            stage: Stage::Idle,
            row_blocks,
            row_scratch,
            col_chunk,
            col_scratch,
            column_energy: vec![0.0; nxc],
        };
        op.kernel = match (boundary, grid.is_profile()) {
            (Boundary::Periodic, _) => op.periodic_spectrum(modulus),
            (Boundary::NonPeriodic, false) => op.love_spectrum(modulus),
            (Boundary::NonPeriodic, true) => op.strip_spectrum(modulus),
        };
        Ok(op)
    }

    /// Bytes an operator of `grid` and `boundary` holds: the row spectra
    /// (`ny (nxf/2 + 1)` complex values), the kernel's half spectrum
    /// (`(nxf/2 + 1)(nyf/2 + 1)` reals) and the threads' scratch, with
    /// `nxf, nyf` the transform lengths (`nx, ny` periodic, `2nx, 2ny`
    /// DC-FFT). Kept beside [`ElasticOperator::new`] so that the two change
    /// together; the memory guard adds it up.
    pub fn bytes(grid: Grid, boundary: Boundary) -> u64 {
        let ny = grid.ny as u64;
        let (nxf, nyf) = transform_lengths(grid, boundary);
        let (nxf, nyf) = (nxf as u64, nyf as u64);
        let nxc = nxf / 2 + 1;
        let complex = size_of::<Complex64>() as u64;
        let spectra = ny * nxc * complex + nxc * (nyf / 2 + 1) * size_of::<f64>() as u64;
        // A row block's real row and transform scratch (at most a row's
        // spectrum each), a column chunk's group of columns and its scratch.
        let tasks = if grid.len() < PARALLEL_MIN_NODES { 1 } else { 2 * rayon::current_num_threads() as u64 };
        let scratch = tasks * (nxf * 8 + nxc * complex + 2 * COLUMN_GROUP as u64 * nyf * complex);
        spectra + scratch
    }

    /// The grid this operator was planned for.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The boundary condition.
    pub fn boundary(&self) -> Boundary {
        self.boundary
    }

    /// Periodic kernel `2/(E*|q|)` sampled on the modes, times `1/(nx ny)`.
    fn periodic_spectrum(&self, modulus: f64) -> Array2<f64> {
        let Grid { nx, ny, .. } = self.grid;
        let (lx, ly) = self.grid.size();
        let norm = 1.0 / (nx * ny) as f64;
        Array2::from_shape_fn((self.nxc, self.nyf / 2 + 1), |(k, l)| {
            norm * periodic_fourier(k, l, nx, ny, lx, ly, modulus)
        })
    }

    /// Spectrum of the plane-strain strip coefficients ([`strip`]) on the
    /// wrapped `2nx` line of a profile, times `1/nxf`, with the datum of the
    /// deflection at the profile's length.
    fn strip_spectrum(&self, modulus: f64) -> Array2<f64> {
        let (nxf, nxc, dx) = (self.nxf, self.nxc, self.grid.dx);
        let datum = self.grid.nx as f64 * dx;
        let mut line: Vec<f64> = (0..nxf).map(|k| strip(wrapped(k, nxf) as f64 * dx, dx, modulus, datum)).collect();
        let mut out = vec![Complex64::default(); nxc];
        self.r2c.process(&mut line, &mut out).expect("kernel line length matches the plan");
        let norm = 1.0 / nxf as f64;
        Array2::from_shape_fn((nxc, 1), |(k, _)| norm * out[k].re)
    }

    /// Spectrum of Love's influence coefficients on the wrapped `2ny x 2nx`
    /// grid, times `1/(nxf nyf)`. Uses the evenness of the kernel: only rows
    /// `0..=ny` are evaluated and every transform is real.
    fn love_spectrum(&self, modulus: f64) -> Array2<f64> {
        let Grid { dx, dy, .. } = self.grid;
        let (nxf, nyf, nxc) = (self.nxf, self.nyf, self.nxc);
        let half_y = nyf / 2 + 1;
        // Row transforms of the kernel rows l = 0..=ny (y >= 0).
        let mut rows = Array2::<f64>::zeros((half_y, nxc));
        let r2c = &self.r2c;
        rows.axis_iter_mut(Axis(0)).into_par_iter().enumerate().for_each_init(
            || (vec![0.0; nxf], vec![Complex64::default(); nxc], r2c.make_scratch_vec()),
            |(line, out, scratch), (l, mut row)| {
                let y = wrapped(l, nyf) as f64 * dy;
                for (k, v) in line.iter_mut().enumerate() {
                    *v = love_rectangle(wrapped(k, nxf) as f64 * dx, y, dx, dy, modulus);
                }
                r2c.process_with_scratch(line, out, scratch).expect("kernel row lengths match the plan");
                for (r, c) in row.iter_mut().zip(out.iter()) {
                    *r = c.re;
                }
            },
        );
        // Column transforms: each column is real and even in l.
        let mut planner = RealFftPlanner::<f64>::new();
        let col_r2c = planner.plan_fft_forward(nyf);
        let norm = 1.0 / (nxf * nyf) as f64;
        let mut kernel = Array2::<f64>::zeros((nxc, half_y));
        kernel.axis_iter_mut(Axis(0)).into_par_iter().enumerate().for_each_init(
            || (vec![0.0; nyf], vec![Complex64::default(); half_y], col_r2c.make_scratch_vec()),
            |(line, out, scratch), (k, mut krow)| {
                for (l, v) in line.iter_mut().enumerate() {
                    *v = rows[[wrapped(l, nyf).unsigned_abs(), k]];
                }
                col_r2c.process_with_scratch(line, out, scratch).expect("kernel column lengths match the plan");
                for (r, c) in krow.iter_mut().zip(out.iter()) {
                    *r = norm * c.re;
                }
            },
        );
        kernel
    }

    /// Computes the deflection `u = K * p` (m) of the nodal pressures `p`
    /// (Pa). Both arrays have the grid's shape `(ny, nx)`. Allocates nothing.
    /// Returns the energy `sum_i p_i u_i` (Pa m), from the spectrum.
    pub fn apply(&mut self, p: ArrayView2<f64>, mut u: ArrayViewMut2<f64>) -> f64 {
        let Grid { nx, ny, .. } = self.grid;
        assert_eq!(p.dim(), (ny, nx), "pressure shape must match the grid");
        assert_eq!(u.dim(), (ny, nx), "deflection shape must match the grid");
        let rows = self.row_blocks.rows_per_block;
        self.forward_rows(p.axis_chunks_iter(Axis(0), rows).into_par_iter(), |p, r, row| {
            row.iter_mut().zip(p.row(r)).for_each(|(x, &v)| *x = v)
        });
        let energy = self.convolve_columns();
        self.inverse_rows(u.axis_chunks_iter_mut(Axis(0), rows).into_par_iter(), |u, r, row| {
            u.row_mut(r).iter_mut().zip(row).for_each(|(x, &v)| *x = v)
        });
        energy
    }

    /// The blocks of rows the row stages run as tasks: the callers of
    /// [`ElasticOperator::forward_rows`] and [`ElasticOperator::inverse_rows`]
    /// split their arrays with it.
    pub(crate) fn row_blocks(&self) -> RowBlocks {
        self.row_blocks
    }

    /// Which stage of a convolution the operator is at.
    pub(crate) fn stage(&self) -> Stage {
        self.stage
    }

    /// Stage 1 of a convolution: `fill(block, r, row)` writes the `nx` input
    /// values of row `r` of a block of rows, then the row is transformed.
    /// `blocks` yields the caller's slices of each block of
    /// [`ElasticOperator::row_blocks`], in row order, so that work on the
    /// nodes can be fused with the transform while the row is in cache.
    ///
    /// Starts a convolution; one that was started and not taken to its
    /// column stage is dropped (a solve may end on a projection whose
    /// forward rows no iteration convolves).
    pub(crate) fn forward_rows<I, F>(&mut self, blocks: I, fill: F)
    where
        I: IndexedParallelIterator,
        F: Fn(&mut I::Item, usize, &mut [f64]) + Sync + Send,
    {
        debug_assert_ne!(self.stage, Stage::Convolved, "the output of a convolution was never read");
        debug_assert_eq!(blocks.len(), self.row_blocks.count(), "one item per block of rows");
        let nx = self.grid.nx;
        let r2c = &self.r2c;
        self.spectrum
            .axis_chunks_iter_mut(Axis(0), self.row_blocks.rows_per_block)
            .into_par_iter()
            .zip(blocks)
            .zip(self.row_scratch.par_iter_mut())
            .for_each(|((mut spec_rows, mut block), s)| {
                for (r, mut srow) in spec_rows.rows_mut().into_iter().enumerate() {
                    fill(&mut block, r, &mut s.real[..nx]);
                    s.real[nx..].fill(0.0);
                    let out = srow.as_slice_mut().expect("spectrum rows are contiguous");
                    r2c.process_with_scratch(&mut s.real, out, &mut s.fft).expect("row lengths match the plan");
                }
            });
        self.stage = Stage::RowsTransformed;
    }

    /// Stage 2: column transforms, kernel product and inverse column
    /// transforms. Returns the energy `sum_i x_i (K x)_i` of the input `x`
    /// of stage 1 by Parseval's theorem, `sum_q K(q) |X(q)|^2`, summed in
    /// column order (the same for any number of threads).
    pub(crate) fn convolve_columns(&mut self) -> f64 {
        debug_assert_eq!(self.stage, Stage::RowsTransformed, "the column stage needs the forward rows first");
        if self.nyf == 1 {
            return self.multiply_profile();
        }
        let (ny, nyf, nxf) = (self.grid.ny, self.nyf, self.nxf);
        let col_chunk = self.col_chunk;
        let (fwd, inv) = (&self.col_forward, &self.col_inverse);
        self.spectrum
            .axis_chunks_iter_mut(Axis(1), col_chunk)
            .into_par_iter()
            .zip(self.kernel.axis_chunks_iter(Axis(0), col_chunk))
            .zip(self.col_scratch.par_iter_mut())
            .zip(self.column_energy.par_chunks_mut(col_chunk))
            .enumerate()
            .for_each(|(chunk, (((mut cols, kern), s), energy))| {
                let ncols = cols.ncols();
                let mut c0 = 0;
                while c0 < ncols {
                    let group = COLUMN_GROUP.min(ncols - c0);
                    let buf = &mut s.columns[..group * nyf];
                    for (l, row) in cols.rows().into_iter().enumerate() {
                        let row = &row.to_slice().expect("spectrum rows are contiguous")[c0..c0 + group];
                        for (j, &v) in row.iter().enumerate() {
                            buf[j * nyf + l] = v;
                        }
                    }
                    for j in 0..group {
                        buf[j * nyf + ny..(j + 1) * nyf].fill(Complex64::default());
                    }
                    fwd.process_with_scratch(buf, &mut s.fft);
                    for j in 0..group {
                        let krow = kern.row(c0 + j);
                        let krow = krow.as_slice().expect("kernel rows are contiguous");
                        let weight = column_weight(chunk * col_chunk + c0 + j, nxf);
                        energy[c0 + j] = weight * multiply_even(&mut buf[j * nyf..(j + 1) * nyf], krow);
                    }
                    inv.process_with_scratch(buf, &mut s.fft);
                    for (l, mut row) in cols.rows_mut().into_iter().enumerate() {
                        let row = &mut row.as_slice_mut().expect("spectrum rows are contiguous")[c0..c0 + group];
                        for (j, v) in row.iter_mut().enumerate() {
                            *v = buf[j * nyf + l];
                        }
                    }
                    c0 += group;
                }
            });
        self.stage = Stage::Convolved;
        self.column_energy.iter().sum()
    }

    /// Stage 2 of a profile, whose columns have length 1 (transform length
    /// `nyf = 1`): the transform of a column is the column itself, so the
    /// stage is the product of the one row spectrum by the kernel, without
    /// the gathering and the transform calls that each of the `nxc` columns
    /// would cost. The same numbers as the general stage, to the bit.
    fn multiply_profile(&mut self) -> f64 {
        let nxf = self.nxf;
        let spectrum = self.spectrum.as_slice_mut().expect("the spectrum is contiguous");
        let kernel = self.kernel.as_slice().expect("the kernel is contiguous");
        spectrum
            .par_chunks_mut(self.col_chunk)
            .zip(kernel.par_chunks(self.col_chunk))
            .zip(self.column_energy.par_chunks_mut(self.col_chunk))
            .enumerate()
            .for_each(|(chunk, ((values, kernel), energy))| {
                for (j, ((x, &k), e)) in values.iter_mut().zip(kernel).zip(energy.iter_mut()).enumerate() {
                    *e = column_weight(chunk * self.col_chunk + j, nxf) * (k * x.norm_sqr());
                    *x *= k;
                }
            });
        self.stage = Stage::Convolved;
        self.column_energy.iter().sum()
    }

    /// Stage 3: inverse row transforms of the `ny` kept rows; `take(block, r,
    /// row)` receives the `nx` output values of row `r` of a block (blocks as
    /// in [`ElasticOperator::forward_rows`]). Ends the convolution: the
    /// transforms use the spectrum as scratch.
    pub(crate) fn inverse_rows<I, F>(&mut self, blocks: I, take: F)
    where
        I: IndexedParallelIterator,
        F: Fn(&mut I::Item, usize, &[f64]) + Sync + Send,
    {
        debug_assert_eq!(self.stage, Stage::Convolved, "the inverse rows need the column stage first");
        debug_assert_eq!(blocks.len(), self.row_blocks.count(), "one item per block of rows");
        let (nx, nxc, nxf) = (self.grid.nx, self.nxc, self.nxf);
        let c2r = &self.c2r;
        let even = nxf % 2 == 0;
        self.spectrum
            .axis_chunks_iter_mut(Axis(0), self.row_blocks.rows_per_block)
            .into_par_iter()
            .zip(blocks)
            .zip(self.row_scratch.par_iter_mut())
            .for_each(|((mut spec_rows, mut block), s)| {
                for (r, mut srow) in spec_rows.rows_mut().into_iter().enumerate() {
                    let input = srow.as_slice_mut().expect("spectrum rows are contiguous");
                    // realfft requires exactly real DC and Nyquist bins.
                    input[0].im = 0.0;
                    if even {
                        input[nxc - 1].im = 0.0;
                    }
                    c2r.process_with_scratch(input, &mut s.real, &mut s.fft).expect("row lengths match the plan");
                    take(&mut block, r, &s.real[..nx]);
                }
            });
        self.stage = Stage::Idle;
    }
}

/// How many columns of the full spectrum (length `nxf` along x) column `k`
/// of the half spectrum stands for in a sum over all modes: columns
/// `0 < k < nxf/2` stand for `k` and `nxf - k`, column 0 and the Nyquist
/// column for themselves.
fn column_weight(k: usize, nxf: usize) -> f64 {
    if k == 0 || 2 * k == nxf { 1.0 } else { 2.0 }
}

/// Multiplies a column spectrum of length `n` by a real kernel that is even
/// in the frequency index and stored for indices `0..=n/2`; returns
/// `sum_l K_l |c_l|^2` of the column before the product.
fn multiply_even(column: &mut [Complex64], half_kernel: &[f64]) -> f64 {
    let n = column.len();
    let half = n / 2;
    let mut energy = 0.0;
    for (c, &k) in column[..=half].iter_mut().zip(half_kernel.iter()) {
        energy += k * c.norm_sqr();
        *c *= k;
    }
    for (l, c) in column.iter_mut().enumerate().skip(half + 1) {
        let k = half_kernel[n - l];
        energy += k * c.norm_sqr();
        *c *= k;
    }
    energy
}
