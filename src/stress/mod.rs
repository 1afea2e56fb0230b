//! The elastic stresses below the surface produced by a solved contact
//! pressure, on planes at chosen depths.
//!
//! The pressure `p` (Pa) on the grid loads one body's half-space; the
//! stresses depend on that body's Poisson ratio `nu` alone (its Young's
//! modulus scales the strains, not the stresses). Tension is positive and
//! `z` (m) is the depth into the body, so `sigma_zz(z = 0) = -p`.
//!
//! * **Non-periodic**: each component on the plane at depth `z` is the
//!   discrete convolution of the nodal pressures with the stress of a
//!   uniform pressure on one cell (Love 1929; Johnson, *Contact Mechanics*,
//!   ch. 3; the corner functions in [`kernels`]), zero-padded to `2nx x
//!   2ny` as the solver's DC-FFT is, so that no wrapped-around load enters.
//! * **Periodic**: each Fourier mode of the pressure carries the closed-form
//!   stresses of one surface wave ([`kernels::Wave`]).
//!
//! Two real components are convolved at once as the real and imaginary
//! parts of one complex transform: three inverse transforms a depth
//! periodic, three forward and three inverse non-periodic. The transforms
//! are planned and the arrays allocated once, in [`HalfSpaceStress::new`].
//!
//! From the six components each plane gives the von Mises stress
//! `sqrt(((s1 - s2)^2 + (s2 - s3)^2 + (s3 - s1)^2) / 2)` and the largest
//! shear `(s1 - s3) / 2` of the principal stresses `s1 >= s2 >= s3`.

pub mod kernels;
mod transform;

use ndarray::{Array2, ArrayView2};
use rayon::prelude::*;
use rustfft::num_complex::Complex64;

use crate::elastic::{Boundary, Grid, wrapped};
use kernels::Component;
use transform::Fft2;

/// The pairs of components convolved together, as the real and imaginary
/// parts of one transform.
const PAIRS: [(Component, Component); 3] =
    [(Component::Xx, Component::Yy), (Component::Zz, Component::Xy), (Component::Xz, Component::Yz)];

/// Why stresses could not be computed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum StressError {
    /// The pressure's shape is not the grid's.
    #[error("the pressure has {got:?} rows and columns, the grid {expected:?}")]
    ShapeMismatch {
        /// The grid's (rows, columns).
        expected: (usize, usize),
        /// The pressure's.
        got: (usize, usize),
    },
    /// A pressure that is not a finite number.
    #[error("the pressure at row {row}, column {col} is {value}, not a finite number")]
    NonFinitePressure {
        /// Row.
        row: usize,
        /// Column.
        col: usize,
        /// The value.
        value: f64,
    },
    /// Poisson's ratio outside (-1, 0.5].
    #[error("Poisson's ratio {0} is outside (-1, 0.5]")]
    PoissonRatio(f64),
    /// A depth that is not a positive finite length.
    #[error("the depth {0} m is not a positive length (the surface itself is z = 0, where sigma_zz = -p)")]
    Depth(f64),
    /// A grid spacing that is not a positive finite length.
    #[error("the grid spacing {0} m is not a positive length")]
    Spacing(f64),
    /// A grid of one row: a profile, whose line contact has plane-strain
    /// stresses, not these.
    #[error("the grid is a profile (one row): the stresses below a line contact are not supported yet")]
    Profile,
    /// A depth more than [`DEEPEST_IN_SCANS`] times the larger side of the
    /// scan.
    #[error(
        "the depth {} is more than {DEEPEST_IN_SCANS} times the larger side of the scan ({}): so deep the whole \
         contact acts as one point load, which the scan does not resolve; give depths of the contact's scale",
        crate::units::format_length(*.depth),
        crate::units::format_length(*.side)
    )]
    TooDeep {
        /// The depth asked for (m).
        depth: f64,
        /// The larger side of the scan (m).
        side: f64,
    },
}

/// The deepest plane, in sides of the scan: deeper, the stresses are those
/// of one point load (Boussinesq's, falling as 1/z^2) and the distances of
/// the cell formulas lose their digits before they overflow.
pub const DEEPEST_IN_SCANS: f64 = 1000.0;

/// Refuses a depth (m) that is not positive, or deeper than
/// [`DEEPEST_IN_SCANS`] sides of the scan on `grid`.
fn check_depth(depth: f64, grid: Grid) -> Result<(), StressError> {
    if !(depth.is_finite() && depth > 0.0) {
        return Err(StressError::Depth(depth));
    }
    let (lx, ly) = grid.size();
    let side = lx.max(ly);
    if depth > DEEPEST_IN_SCANS * side {
        return Err(StressError::TooDeep { depth, side });
    }
    Ok(())
}

/// Whether the stresses that `depths` ask for can be computed on `grid`:
/// not on a profile ([`check_grid`]), and not at depths that
/// [`HalfSpaceStress::plane`] refuses. Clients call it before they solve,
/// so that a request they cannot serve is refused before the work.
pub fn check_request(depths: &Depths, grid: Grid) -> Result<(), StressError> {
    check_grid(grid)?;
    if let Depths::Given(depths) = depths {
        for &d in depths {
            check_depth(d, grid)?;
        }
    }
    Ok(())
}

/// Whether the stresses below the surface can be computed on `grid`: not on
/// a profile (one row), whose line contact has plane-strain stresses.
/// [`HalfSpaceStress::new`] checks it; clients call it before they solve,
/// so that a request they cannot serve is refused before the work.
pub fn check_grid(grid: Grid) -> Result<(), StressError> {
    if grid.is_profile() { Err(StressError::Profile) } else { Ok(()) }
}

/// The six stress components (Pa) on the plane at one depth, each of the
/// grid's shape `(ny, nx)`.
#[derive(Clone, Debug)]
pub struct StressPlane {
    /// Depth below the surface (m).
    pub depth: f64,
    /// `sigma_xx`.
    pub xx: Array2<f64>,
    /// `sigma_yy`.
    pub yy: Array2<f64>,
    /// `sigma_zz`.
    pub zz: Array2<f64>,
    /// `sigma_yz`.
    pub yz: Array2<f64>,
    /// `sigma_xz`.
    pub xz: Array2<f64>,
    /// `sigma_xy`.
    pub xy: Array2<f64>,
}

/// The wave vectors of a periodic transform's modes.
#[derive(Clone, Copy)]
struct Modes {
    nxf: usize,
    nyf: usize,
    /// The periods (m).
    lx: f64,
    ly: f64,
}

impl Modes {
    /// The wave vector of mode `(k, l)` (column and row frequency indices,
    /// rad/m) and its odd-term counterpart: 0 on a Nyquist mode, whose odd
    /// part has no real counterpart on the grid.
    fn at(self, k: usize, l: usize) -> ((f64, f64), (f64, f64)) {
        let tau = 2.0 * std::f64::consts::PI;
        let kx = tau * wrapped(k, self.nxf) as f64 / self.lx;
        let ky = tau * wrapped(l, self.nyf) as f64 / self.ly;
        let odd_x = if 2 * k == self.nxf { 0.0 } else { kx };
        let odd_y = if 2 * l == self.nyf { 0.0 } else { ky };
        ((kx, ky), (odd_x, odd_y))
    }
}

/// The von Mises stress (Pa) on a vertical section: one row per depth,
/// one column per grid column.
#[derive(Clone, Debug)]
pub struct Section {
    /// The grid row the section goes through.
    pub row: usize,
    /// The depths of its rows (m).
    pub depths: Vec<f64>,
    /// The von Mises stress, shape `(depths, nx)`.
    pub von_mises: Array2<f64>,
}

/// The stresses of one pressure field, plane by plane: plans and arrays are
/// made once, and [`HalfSpaceStress::plane`] reuses them for every depth.
pub struct HalfSpaceStress {
    grid: Grid,
    boundary: Boundary,
    nu: f64,
    fft: Fft2,
    /// Transform lengths along y (rows) and x (columns).
    nyf: usize,
    nxf: usize,
    /// The pressure's spectrum, transposed ([`Fft2::forward`]), divided by
    /// `nxf nyf` so that the inverse needs no scaling.
    pressure: Vec<Complex64>,
    /// A kernel pair's values, then the stresses of the pair.
    field: Vec<Complex64>,
    /// A kernel pair's spectrum, then the product with the pressure's.
    spectrum: Vec<Complex64>,
    /// Periodic: `exp(-|k| z)` of each mode at the plane's depth, computed
    /// once for the three pairs (empty non-periodic).
    decay: Vec<f64>,
}

impl HalfSpaceStress {
    /// Prepares the stresses of the nodal pressure `pressure` (Pa, shape
    /// `(ny, nx)` of `grid`) on the half-space of Poisson's ratio `nu`, with
    /// the boundary the contact was solved with.
    pub fn new(pressure: ArrayView2<f64>, grid: Grid, boundary: Boundary, nu: f64) -> Result<Self, StressError> {
        let shape = (grid.ny, grid.nx);
        if pressure.dim() != shape {
            return Err(StressError::ShapeMismatch { expected: shape, got: pressure.dim() });
        }
        if let Some(((row, col), &value)) = pressure.indexed_iter().find(|(_, v)| !v.is_finite()) {
            return Err(StressError::NonFinitePressure { row, col, value });
        }
        if !(nu > -1.0 && nu <= 0.5) {
            return Err(StressError::PoissonRatio(nu));
        }
        check_grid(grid)?;
        for d in [grid.dx, grid.dy] {
            if !(d.is_finite() && d > 0.0) {
                return Err(StressError::Spacing(d));
            }
        }
        let (nyf, nxf) = match boundary {
            Boundary::Periodic => (grid.ny, grid.nx),
            Boundary::NonPeriodic => (2 * grid.ny, 2 * grid.nx),
        };
        let fft = Fft2::new(nyf, nxf);
        let mut field = vec![Complex64::default(); fft.len()];
        let scale = 1.0 / (nxf * nyf) as f64;
        for (row, values) in field.chunks_exact_mut(nxf).zip(pressure.rows()) {
            for (f, &p) in row.iter_mut().zip(values) {
                *f = Complex64::new(p * scale, 0.0);
            }
        }
        let mut pressure_spectrum = vec![Complex64::default(); fft.len()];
        fft.forward(&mut field, &mut pressure_spectrum);
        let spectrum = vec![Complex64::default(); fft.len()];
        let decay = match boundary {
            Boundary::Periodic => vec![0.0; fft.len()],
            Boundary::NonPeriodic => Vec::new(),
        };
        Ok(HalfSpaceStress { grid, boundary, nu, fft, nyf, nxf, pressure: pressure_spectrum, field, spectrum, decay })
    }

    /// Bytes the stresses of `grid` hold while a plane is computed: three
    /// complex arrays of the transform size, the six components of the
    /// plane and, non-periodic, two lattices of corner values (8 B a node
    /// each), periodic the decay of each mode (8 B).
    pub fn bytes(grid: Grid, boundary: Boundary) -> u64 {
        let n = grid.len() as u64;
        let (transform, lattices) = match boundary {
            Boundary::Periodic => (n, 8 * n),
            Boundary::NonPeriodic => (4 * n, 2 * 8 * n),
        };
        3 * 16 * transform + 6 * 8 * n + lattices
    }

    /// The six components on the plane at depth `depth` (m, > 0).
    pub fn plane(&mut self, depth: f64) -> Result<StressPlane, StressError> {
        check_depth(depth, self.grid)?;
        let shape = (self.grid.ny, self.grid.nx);
        let mut plane = StressPlane {
            depth,
            xx: Array2::zeros(shape),
            yy: Array2::zeros(shape),
            zz: Array2::zeros(shape),
            yz: Array2::zeros(shape),
            xz: Array2::zeros(shape),
            xy: Array2::zeros(shape),
        };
        if self.boundary == Boundary::Periodic {
            self.fill_decay(depth);
        }
        for (first, second) in PAIRS {
            match self.boundary {
                Boundary::Periodic => self.wave_product(first, second, depth),
                Boundary::NonPeriodic => self.cell_product(first, second, depth),
            }
            self.fft.inverse_rows(&mut self.spectrum, &mut self.field, self.grid.ny);
            let (a, b) = plane.pair_mut(first, second);
            for ((row, a), b) in self.field.chunks_exact(self.nxf).zip(a.rows_mut()).zip(b.rows_mut()) {
                for ((v, a), b) in row.iter().zip(a).zip(b) {
                    *a = v.re;
                    *b = v.im;
                }
            }
        }
        Ok(plane)
    }

    /// The planes at `depths` (m) one at a time: each plane and its von
    /// Mises stress go to `on_plane` and into the returned summary against
    /// `yield_strength` (Pa).
    pub fn sample<E: From<StressError>>(
        &mut self,
        depths: &[f64],
        yield_strength: Option<f64>,
        mut on_plane: impl FnMut(&StressPlane, &Array2<f64>) -> Result<(), E>,
    ) -> Result<StressSummary, E> {
        let mut summary = StressSummary::new(yield_strength);
        for &depth in depths {
            let plane = self.plane(depth)?;
            let von_mises = plane.von_mises();
            summary.add(self.grid, &plane, &von_mises);
            on_plane(&plane, &von_mises)?;
        }
        Ok(summary)
    }

    /// The von Mises stress on the vertical section through grid row `row`
    /// (the `x`-`z` plane at `y = row dy`) at each of `depths` (m): a plane
    /// is computed for each depth and its row kept.
    pub fn section(&mut self, row: usize, depths: &[f64]) -> Result<Section, StressError> {
        let mut von_mises = Array2::zeros((depths.len(), self.grid.nx));
        for (k, &depth) in depths.iter().enumerate() {
            let plane = self.plane(depth)?;
            for (j, v) in von_mises.row_mut(k).iter_mut().enumerate() {
                *v = self::von_mises(&plane.tensor(row, j));
            }
        }
        Ok(Section { row, depths: depths.to_vec(), von_mises })
    }

    /// The modes of the periodic transform.
    fn modes(&self) -> Modes {
        Modes { nxf: self.nxf, nyf: self.nyf, lx: self.grid.dx * self.nxf as f64, ly: self.grid.dy * self.nyf as f64 }
    }

    /// `decay = exp(-|k| depth)` of every mode.
    fn fill_decay(&mut self, depth: f64) {
        let modes = self.modes();
        self.decay.par_chunks_mut(modes.nyf).enumerate().for_each(|(k, column)| {
            for (l, e) in column.iter_mut().enumerate() {
                let ((kx, ky), _) = modes.at(k, l);
                *e = (-kx.hypot(ky) * depth).exp();
            }
        });
    }

    /// `spectrum = P (T_first + i T_second)`, the periodic pair's product.
    fn wave_product(&mut self, first: Component, second: Component, depth: f64) {
        let (modes, nu) = (self.modes(), self.nu);
        let i = Complex64::new(0.0, 1.0);
        let (pressure, decay) = (&self.pressure, &self.decay);
        self.spectrum
            .par_chunks_mut(modes.nyf)
            .zip(pressure.par_chunks(modes.nyf))
            .zip(decay.par_chunks(modes.nyf))
            .enumerate()
            .for_each(|(k, ((out, pressure), decay))| {
                for (l, ((o, &p), &e)) in out.iter_mut().zip(pressure).zip(decay).enumerate() {
                    let (k_vec, odd) = modes.at(k, l);
                    let wave = kernels::Wave::with_decay(k_vec, odd, depth, nu, e);
                    *o = p * (wave.stress(first) + i * wave.stress(second));
                }
            });
    }

    /// `spectrum = P FFT(C_first + i C_second)`, the non-periodic pair's
    /// product with the cell kernels `C` laid out by offset on the padded
    /// grid (offset `-n` is no offset of the grid and stays zero).
    fn cell_product(&mut self, first: Component, second: Component, depth: f64) {
        let (nx, ny) = (self.grid.nx, self.grid.ny);
        let (nxf, nu) = (self.nxf, self.nu);
        let (dx, dy) = (self.grid.dx, self.grid.dy);
        // The corner functions on the lattice of cell edges (c - 1/2) d,
        // c = 0..=n, for offsets 0..n; the other quadrants by parity.
        let mut lattice = Array2::from_elem((ny + 1, nx + 1), (0.0, 0.0));
        lattice.axis_iter_mut(ndarray::Axis(0)).into_par_iter().enumerate().for_each(|(cy, mut row)| {
            let y = (cy as f64 - 0.5) * dy;
            for (cx, v) in row.iter_mut().enumerate() {
                *v = kernels::corner_pair((first, second), (cx as f64 - 0.5) * dx, y, depth, nu);
            }
        });
        let (pa, pb) = (first.parity(), second.parity());
        let lattice = &lattice;
        self.field.par_chunks_mut(nxf).enumerate().for_each(|(r, row)| {
            row.fill(Complex64::default());
            // Grid row r is the offset +r; padded row 2ny - j is -j.
            let (j, flip_y) = match r.cmp(&ny) {
                std::cmp::Ordering::Less => (r, false),
                std::cmp::Ordering::Greater => (2 * ny - r, true),
                std::cmp::Ordering::Equal => return,
            };
            let (low, high) = (lattice.row(j), lattice.row(j + 1));
            let (ya, yb) = if flip_y { (pa.1, pb.1) } else { (1.0, 1.0) };
            // Offsets 0..nx in the first half, -1..-(nx-1) mirrored at the end.
            for i in 0..nx {
                let a = high[i + 1].0 - high[i].0 - low[i + 1].0 + low[i].0;
                let b = high[i + 1].1 - high[i].1 - low[i + 1].1 + low[i].1;
                row[i] = Complex64::new(ya * a, yb * b);
                if i > 0 {
                    row[nxf - i] = Complex64::new(ya * pa.0 * a, yb * pb.0 * b);
                }
            }
        });
        self.fft.forward(&mut self.field, &mut self.spectrum);
        self.spectrum.par_iter_mut().zip(self.pressure.par_iter()).for_each(|(s, &p)| *s *= p);
    }
}

impl StressPlane {
    /// The arrays of two different components.
    fn pair_mut(&mut self, a: Component, b: Component) -> (&mut Array2<f64>, &mut Array2<f64>) {
        let StressPlane { xx, yy, zz, yz, xz, xy, .. } = self;
        let mut slots = [
            (Component::Xx, Some(xx)),
            (Component::Yy, Some(yy)),
            (Component::Zz, Some(zz)),
            (Component::Yz, Some(yz)),
            (Component::Xz, Some(xz)),
            (Component::Xy, Some(xy)),
        ];
        let mut take = |c: Component| {
            slots.iter_mut().find(|(k, _)| *k == c).and_then(|(_, slot)| slot.take()).expect("two different components")
        };
        let first = take(a);
        (first, take(b))
    }

    /// The stress tensor at row `i`, column `j`.
    pub fn tensor(&self, i: usize, j: usize) -> [[f64; 3]; 3] {
        let (xx, yy, zz) = (self.xx[[i, j]], self.yy[[i, j]], self.zz[[i, j]]);
        let (yz, xz, xy) = (self.yz[[i, j]], self.xz[[i, j]], self.xy[[i, j]]);
        [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]
    }

    /// The von Mises stress (Pa) on the plane.
    pub fn von_mises(&self) -> Array2<f64> {
        self.map_tensors(von_mises)
    }

    /// The largest shear stress (Pa), `(s1 - s3) / 2`, on the plane.
    pub fn max_shear(&self) -> Array2<f64> {
        self.map_tensors(|t| {
            let s = principal(t);
            0.5 * (s[0] - s[2])
        })
    }

    /// `f` of the stress tensor at every node, rows in parallel.
    fn map_tensors(&self, f: impl Fn(&[[f64; 3]; 3]) -> f64 + Sync) -> Array2<f64> {
        let mut out = Array2::zeros(self.xx.dim());
        out.axis_iter_mut(ndarray::Axis(0)).into_par_iter().enumerate().for_each(|(i, mut row)| {
            for (j, v) in row.iter_mut().enumerate() {
                *v = f(&self.tensor(i, j));
            }
        });
        out
    }
}

/// The von Mises stress of a tensor (Pa).
pub fn von_mises(s: &[[f64; 3]; 3]) -> f64 {
    let d = (s[0][0] - s[1][1]).powi(2) + (s[1][1] - s[2][2]).powi(2) + (s[2][2] - s[0][0]).powi(2);
    let shear = s[0][1].powi(2) + s[1][2].powi(2) + s[0][2].powi(2);
    (0.5 * d + 3.0 * shear).sqrt()
}

/// The principal stresses of a symmetric tensor, largest first: the
/// trigonometric solution of the characteristic cubic.
pub fn principal(s: &[[f64; 3]; 3]) -> [f64; 3] {
    let mean = (s[0][0] + s[1][1] + s[2][2]) / 3.0;
    let off = s[0][1].powi(2) + s[1][2].powi(2) + s[0][2].powi(2);
    let dev = [s[0][0] - mean, s[1][1] - mean, s[2][2] - mean];
    let size2 = (dev[0].powi(2) + dev[1].powi(2) + dev[2].powi(2) + 2.0 * off) / 6.0;
    if size2 <= f64::MIN_POSITIVE {
        return [mean; 3];
    }
    let size = size2.sqrt();
    // det((s - mean I) / size) / 2, clamped against round-off.
    let b = |r: usize, c: usize| if r == c { dev[r] / size } else { s[r][c] / size };
    let det = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1)) - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
        + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
    let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let third = 2.0 * std::f64::consts::PI / 3.0;
    let s1 = mean + 2.0 * size * phi.cos();
    let s3 = mean + 2.0 * size * (phi + third).cos();
    [s1, 3.0 * mean - s1 - s3, s3]
}

/// The largest von Mises stress over the planes given to
/// [`StressSummary::add`], where it is, the largest shear, and the share of
/// the sampled points (every node of every plane) above the yield strength.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StressSummary {
    /// The yield strength compared with (Pa), if any.
    pub yield_strength: Option<f64>,
    /// The largest von Mises stress (Pa; minus infinity before a plane).
    pub max_von_mises: f64,
    /// Its depth (m).
    pub max_depth: f64,
    /// Its position in the plane (m, from the centre of the first node).
    pub max_at: (f64, f64),
    /// The largest shear stress `(s1 - s3) / 2` (Pa).
    pub max_shear: f64,
    /// The points above the yield strength.
    pub yielded_points: usize,
    /// The points sampled.
    pub points: usize,
}

impl StressSummary {
    /// An empty summary against `yield_strength` (Pa; `None`: no share of
    /// yielded points).
    pub fn new(yield_strength: Option<f64>) -> Self {
        StressSummary {
            yield_strength,
            max_von_mises: f64::NEG_INFINITY,
            max_depth: f64::NAN,
            max_at: (f64::NAN, f64::NAN),
            max_shear: f64::NEG_INFINITY,
            yielded_points: 0,
            points: 0,
        }
    }

    /// Takes in the plane `plane` of the grid `grid` with its von Mises
    /// stress `von_mises`.
    pub fn add(&mut self, grid: Grid, plane: &StressPlane, von_mises: &Array2<f64>) {
        let limit = self.yield_strength.unwrap_or(f64::INFINITY);
        for ((i, j), &v) in von_mises.indexed_iter() {
            if v > self.max_von_mises {
                self.max_von_mises = v;
                self.max_depth = plane.depth;
                self.max_at = (j as f64 * grid.dx, i as f64 * grid.dy);
            }
            if v > limit {
                self.yielded_points += 1;
            }
            // The largest shear is at most von Mises / sqrt 3 (pure shear):
            // the principal stresses are needed only where that could beat
            // the largest so far.
            if v > self.max_shear * 3f64.sqrt() {
                let s = principal(&plane.tensor(i, j));
                self.max_shear = self.max_shear.max(0.5 * (s[0] - s[2]));
            }
        }
        self.points += von_mises.len();
    }

    /// The share of the sampled points above the yield strength (`None`
    /// without one, or before a plane).
    pub fn yielded_fraction(&self) -> Option<f64> {
        self.yield_strength.filter(|_| self.points > 0).map(|_| self.yielded_points as f64 / self.points as f64)
    }
}

/// What stresses to compute below each solved case.
#[derive(Clone, Debug, PartialEq)]
pub struct StressRequest {
    /// The planes' depths.
    pub depths: Depths,
    /// Poisson's ratio of the body the stresses are in.
    pub nu: f64,
    /// The yield strength the share of yielded points is read against
    /// (Pa), if any.
    pub yield_strength: Option<f64>,
}

/// The depths to sample: given, or picked from the contact.
#[derive(Clone, Debug, PartialEq)]
pub enum Depths {
    /// These depths (m).
    Given(Vec<f64>),
    /// [`AUTO_DEPTHS`] times the radius of the largest contact patch.
    Auto,
}

/// The depths of [`Depths::Auto`], in radii `a` of the disc with the area
/// of the largest contact patch (at least two pixels): Hertz's largest shear
/// lies at 0.48 a, and at 2 a the stresses of one patch have spread to its
/// neighbours'.
pub const AUTO_DEPTHS: [f64; 5] = [0.1, 0.25, 0.5, 1.0, 2.0];

impl Depths {
    /// The depths (m) for the pressure `pressure` on `grid`.
    pub fn for_pressure(&self, pressure: &Array2<f64>, grid: Grid, boundary: Boundary) -> Vec<f64> {
        match self {
            Depths::Given(d) => d.clone(),
            Depths::Auto => {
                let nodes = largest_patch(pressure, boundary);
                let radius = (nodes as f64 * grid.dx * grid.dy / std::f64::consts::PI).sqrt();
                let radius = radius.max(2.0 * grid.dx.max(grid.dy));
                AUTO_DEPTHS.iter().map(|f| f * radius).collect()
            }
        }
    }
}

/// Depths of a vertical section down to `deepest` (m): [`SECTION_ROWS`]
/// equal steps, the last at `deepest`.
pub fn section_depths(deepest: f64) -> Vec<f64> {
    (1..=SECTION_ROWS).map(|k| deepest * k as f64 / SECTION_ROWS as f64).collect()
}

/// Rows of depth a vertical section samples (each one plane's work).
pub const SECTION_ROWS: usize = 24;

/// What [`below_case`] hands a vertical section to: the section and the
/// grid column of the largest stress.
pub type SectionVisitor<'a, E> = dyn FnMut(&Section, usize) -> Result<(), E> + 'a;

/// The stresses below one solved case that `request` asks for, from its
/// pressure `pressure` (Pa) on `grid` with `boundary`: the summary and the
/// depths sampled (m). Each plane and its von Mises stress go to
/// `on_plane`; with `on_section`, the vertical section through the largest
/// von Mises stress down to the deepest plane ([`section_depths`]) goes to
/// it with the grid column of that stress.
pub fn below_case<E: From<StressError>>(
    request: &StressRequest,
    pressure: &Array2<f64>,
    grid: Grid,
    boundary: Boundary,
    on_plane: impl FnMut(&StressPlane, &Array2<f64>) -> Result<(), E>,
    on_section: Option<&mut SectionVisitor<E>>,
) -> Result<(StressSummary, Vec<f64>), E> {
    let depths = request.depths.for_pressure(pressure, grid, boundary);
    // One transform of the pressure serves the planes and the section.
    let mut stress = HalfSpaceStress::new(pressure.view(), grid, boundary, request.nu)?;
    let summary = stress.sample(&depths, request.yield_strength, on_plane)?;
    if let Some(draw) = on_section
        && summary.points > 0
    {
        let row = ((summary.max_at.1 / grid.dy).round() as usize).min(grid.ny - 1);
        let column = ((summary.max_at.0 / grid.dx).round() as usize).min(grid.nx - 1);
        let deepest = depths.iter().fold(0.0f64, |m, &d| m.max(d));
        draw(&stress.section(row, &section_depths(deepest))?, column)?;
    }
    Ok((summary, depths))
}

/// Nodes of the largest contact patch of `pressure` (4-connected nodes with
/// `p > 0`; across the edges too when periodic).
pub fn largest_patch(pressure: &Array2<f64>, boundary: Boundary) -> usize {
    let (ny, nx) = pressure.dim();
    let mut seen = Array2::from_elem((ny, nx), false);
    let mut stack = Vec::new();
    let mut largest = 0;
    let wrap = boundary == Boundary::Periodic;
    for start in 0..ny * nx {
        let (i0, j0) = (start / nx, start % nx);
        if seen[[i0, j0]] || pressure[[i0, j0]] <= 0.0 {
            continue;
        }
        seen[[i0, j0]] = true;
        stack.push((i0, j0));
        let mut size = 0;
        while let Some((i, j)) = stack.pop() {
            size += 1;
            let neighbours = [
                (i.checked_sub(1).or(wrap.then(|| ny - 1)), Some(j)),
                ((i + 1 < ny).then_some(i + 1).or(wrap.then_some(0)), Some(j)),
                (Some(i), j.checked_sub(1).or(wrap.then(|| nx - 1))),
                (Some(i), (j + 1 < nx).then_some(j + 1).or(wrap.then_some(0))),
            ];
            for (a, b) in neighbours {
                if let (Some(a), Some(b)) = (a, b)
                    && !seen[[a, b]]
                    && pressure[[a, b]] > 0.0
                {
                    seen[[a, b]] = true;
                    stack.push((a, b));
                }
            }
        }
        largest = largest.max(size);
    }
    largest
}

/// The stresses of `pressure` (Pa, on `grid` with `boundary`) in the body
/// of Poisson's ratio `nu`, on the planes at `depths` (m), one at a time:
/// each plane and its von Mises stress go to `on_plane` (to draw or keep)
/// and into the returned summary against `yield_strength` (Pa).
pub fn below_surface<E: From<StressError>>(
    pressure: &Array2<f64>,
    grid: Grid,
    boundary: Boundary,
    nu: f64,
    depths: &[f64],
    yield_strength: Option<f64>,
    on_plane: impl FnMut(&StressPlane, &Array2<f64>) -> Result<(), E>,
) -> Result<StressSummary, E> {
    let mut stress = HalfSpaceStress::new(pressure.view(), grid, boundary, nu)?;
    stress.sample(depths, yield_strength, on_plane)
}

#[cfg(test)]
mod tests;
