//! The Python module `asperity._asperity`: a thin client of the asperity
//! library, as the command line is. It turns Python arguments into the
//! library's types (SI floats, or strings with units parsed by the library),
//! calls the library, and turns its answers into numpy arrays, dicts and
//! exceptions carrying the library's messages. No physics here.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard, TryLockError};
use std::time::Duration;

use ndarray::{Array1, Array2};
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyMemoryError, PyOSError, PyRuntimeError, PyTypeError, PyUserWarning, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString, PyTuple};

use asperity::batch::{BatchError, Observer, RunOptions, Shard, run_manifest};
use asperity::contact::{Contact as LibContact, ContactError};
use asperity::elastic::{Boundary, Grid};
use asperity::io::{Overrides, ReadOptions, ReadProblem};
use asperity::material::Material;
use asperity::prepare::{LoadedAny, PrepareError, load_any, not_heights};
use asperity::setup::{CaseSetup, Given};
use asperity::solver::{ContactSolution, Restart, SolverOptions};
use asperity::stress::{Depths, StressError, StressRequest};
use asperity::summary::{CaseSummary, StressFields};
use asperity::surface::{HolePolicy, Level, Profile as LibProfile, Surface as LibSurface};
use asperity::units::{Dimension, length_unit_factor, parse_quantity};

create_exception!(
    asperity,
    Error,
    PyOSError,
    "A file could not be read, or a batch could not run: the message is the library's (the text the \
     command line prints after `asperity: error: `). A subclass of OSError."
);

// ---------------------------------------------------------------- errors

/// The message of an error, printable: the text of a file or a name it
/// quotes has its control characters escaped (`asperity::printable`).
fn text(e: impl std::fmt::Display) -> String {
    asperity::printable::escaped(&e.to_string()).into_owned()
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(text(e))
}

/// A failure to read or prepare a file: `asperity.Error`, except a channel
/// that the file does not have (a bad argument: ValueError) and a map too
/// large for the memory (MemoryError).
fn prepare_error(e: PrepareError) -> PyErr {
    match &e {
        PrepareError::Read(r) if matches!(r.problem, ReadProblem::NoChannel(_)) => value_error(e),
        _ if e.is_too_large() => PyMemoryError::new_err(text(e)),
        _ => Error::new_err(text(e)),
    }
}

/// A contact that could not be set up or solved: the arguments are wrong.
fn contact_error(e: ContactError) -> PyErr {
    value_error(e)
}

fn batch_error(e: BatchError) -> PyErr {
    Error::new_err(text(e))
}

fn warn(py: Python<'_>, messages: &[String]) -> PyResult<()> {
    let category = py.get_type::<PyUserWarning>();
    for m in messages {
        // Escaped, a message holds no NUL that would empty it.
        let m = std::ffi::CString::new(text(m)).unwrap_or_default();
        PyErr::warn(py, &category, &m, 1)?;
    }
    Ok(())
}

// ---------------------------------------------------------------- arguments

/// A quantity given as a float (SI) or as a string with a unit (`"100GPa"`,
/// `"0.5um"`), parsed by the library.
fn quantity(obj: &Bound<'_, PyAny>, dimension: Dimension, name: &str) -> PyResult<f64> {
    if let Ok(text) = obj.cast::<PyString>() {
        return parse_quantity(&text.to_cow()?, dimension).map_err(|e| PyValueError::new_err(format!("{name}: {e}")));
    }
    if obj.is_instance_of::<pyo3::types::PyBool>() {
        return Err(PyTypeError::new_err(format!("{name} must be a number or a string with a unit, got a bool")));
    }
    obj.extract::<f64>().map_err(|_| {
        let unit = match dimension {
            Dimension::Length => "m, or a string such as '0.5um'",
            Dimension::Pressure => "Pa, or a string such as '100GPa'",
        };
        let kind = obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
        PyTypeError::new_err(format!("{name} must be a number in {unit}; got {kind}"))
    })
}

fn optional_quantity(obj: Option<&Bound<'_, PyAny>>, dimension: Dimension, name: &str) -> PyResult<Option<f64>> {
    obj.filter(|o| !o.is_none()).map(|o| quantity(o, dimension, name)).transpose()
}

/// One length or a pair `(x, y)` of lengths.
fn length_pair(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(f64, f64)> {
    // The length of a sequence first: its items are taken only when there
    // are two.
    if obj.cast::<PyString>().is_err()
        && let Ok(len) = obj.len()
    {
        if len != 2 {
            return Err(PyValueError::new_err(format!("{name} must be one length or two (x, y), got {len}")));
        }
        let pair = items(obj, name, 2)?;
        return Ok((quantity(&pair[0], Dimension::Length, name)?, quantity(&pair[1], Dimension::Length, name)?));
    }
    let d = quantity(obj, Dimension::Length, name)?;
    Ok((d, d))
}

fn parse_level(text: &str) -> PyResult<Level> {
    text.parse::<Level>().map_err(PyValueError::new_err)
}

/// Heights from any array-like, as a float64 array of `ndim` dimensions.
fn float_array<'py>(py: Python<'py>, heights: &Bound<'py, PyAny>, ndim: usize) -> PyResult<Bound<'py, PyAny>> {
    let numpy = py.import("numpy")?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let array = numpy.call_method("asarray", (heights,), Some(&kwargs))?;
    let got: usize = array.getattr("ndim")?.extract()?;
    if got != ndim {
        let what = if ndim == 2 { "a 2-D array indexed [y, x]" } else { "a 1-D array" };
        return Err(PyValueError::new_err(format!("heights must be {what}, got {got} dimensions")));
    }
    Ok(array)
}

/// An owned copy of the heights in `view`, asked of the memory guard first:
/// a MemoryError, never an abort, when it (and the scaled, levelled and
/// filled copies a surface's preparation makes, as for a file) would not fit.
/// A broadcast view (`np.broadcast_to(0.0, (100000, 100000))`) costs numpy
/// nothing and its copy 80 GB, so the copy is what is checked.
fn owned_heights<D: ndarray::Dimension>(view: ndarray::ArrayView<'_, f64, D>) -> PyResult<ndarray::Array<f64, D>> {
    let shape = view.shape().to_vec();
    let shown = shape.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(" x ");
    let points = shape
        .iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))
        .ok_or_else(|| PyMemoryError::new_err(format!("heights of {shown} points: more points than a number holds")))?;
    asperity::memory::check(asperity::memory::map_bytes(points), || format!("heights of {shown} points"))
        .map_err(|e| PyMemoryError::new_err(format!("{e}; use a smaller array")))?;
    let mut values = Vec::new();
    values
        .try_reserve_exact(points)
        .map_err(|_| PyMemoryError::new_err(format!("heights of {shown} points: their copy cannot be allocated")))?;
    values.extend(view.iter().copied());
    Ok(ndarray::Array::from_shape_vec(view.raw_dim(), values).expect("the view's own shape"))
}

/// The items of a sequence argument (`loads`, `approaches`), at most `most`
/// of them: its length is read before anything is taken from it, so that a
/// broadcast array of 10^10 items is refused instead of reserved.
fn items<'py>(obj: &Bound<'py, PyAny>, name: &str, most: usize) -> PyResult<Vec<Bound<'py, PyAny>>> {
    if obj.cast::<PyString>().is_ok() {
        return Err(PyTypeError::new_err(format!("{name} must be a sequence of numbers, got a string")));
    }
    let len = obj.len().map_err(|_| PyTypeError::new_err(format!("{name} must be a sequence (a list or an array)")))?;
    if len > most {
        return Err(PyValueError::new_err(format!("{name}: {len} items, at most {most}")));
    }
    obj.try_iter()?.collect()
}

/// The most loads or approaches one call takes (as a manifest's `[loads]`).
const MOST_LOADS: usize = 100_000;

/// The most depths one call of `Solution.stresses` takes.
const MOST_DEPTHS: usize = 10_000;

/// A library report (a serde struct) as Python objects, through its JSON:
/// the keys, their order and the values `--json` prints.
fn report<'py>(py: Python<'py>, report: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(report).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

// ---------------------------------------------------------------- surfaces

/// Where a surface read from a file came from.
#[derive(Clone, Debug)]
struct Origin {
    path: String,
    format: String,
    channel: String,
    pixel_source: String,
    height_source: String,
}

/// A height map: heights (m) on a regular grid, indexed [y, x], NaN at
/// undefined points (holes), with pixel sizes dx along x (columns) and dy
/// along y (rows), in metres.
///
/// Surface(heights, pixel_size=None, *, size=None)
///
/// heights: any 2-D array-like of heights in metres, rows = y (converted
/// to float64; NaN marks a hole). pixel_size: dx = dy (m), or (dx, dy);
/// floats in metres or strings with a unit ("0.5um"). size: (Lx, Ly) (m)
/// instead of pixel_size. asperity.read(path) reads one from a file.
#[pyclass(module = "asperity", name = "Surface", frozen)]
struct Surface {
    inner: LibSurface,
    origin: Option<Origin>,
}

#[pymethods]
impl Surface {
    #[new]
    #[pyo3(signature = (heights, pixel_size=None, *, size=None))]
    fn new(
        py: Python<'_>,
        heights: &Bound<'_, PyAny>,
        pixel_size: Option<&Bound<'_, PyAny>>,
        size: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let array = float_array(py, heights, 2)?;
        let h: Array2<f64> = owned_heights(array.cast::<PyArray2<f64>>()?.try_readonly()?.as_array())?;
        let (ny, nx) = h.dim();
        let (dx, dy) = match (pixel_size.filter(|p| !p.is_none()), size.filter(|s| !s.is_none())) {
            (Some(p), None) => length_pair(p, "pixel_size")?,
            (None, Some(s)) => {
                let (lx, ly) = length_pair(s, "size")?;
                (lx / nx.max(1) as f64, ly / ny.max(1) as f64)
            }
            (Some(_), Some(_)) => return Err(PyValueError::new_err("pixel_size and size both set the grid: give one")),
            (None, None) => return Err(PyValueError::new_err("give pixel_size= (m) or size= (m)")),
        };
        let inner = LibSurface::new(h, dx, dy).map_err(value_error)?;
        Ok(Surface { inner, origin: None })
    }

    /// The heights (m) as a new float64 numpy array of shape (ny, nx),
    /// indexed [y, x]; NaN at undefined points. A copy: changing it leaves
    /// the surface as it is.
    #[getter]
    fn heights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        PyArray2::from_array(py, self.inner.heights())
    }

    /// (dx, dy): the pixel sizes (m) along x (columns) and y (rows).
    #[getter]
    fn pixel_size(&self) -> (f64, f64) {
        let g = self.inner.grid();
        (g.dx, g.dy)
    }

    /// (ny, nx): points along y (rows) and x (columns), as numpy's shape.
    #[getter]
    fn shape(&self) -> (usize, usize) {
        self.inner.heights().dim()
    }

    /// (Lx, Ly) = (nx dx, ny dy): the physical size (m).
    #[getter]
    fn size(&self) -> (f64, f64) {
        self.inner.size()
    }

    /// Number of undefined (NaN) points.
    #[getter]
    fn undefined_points(&self) -> usize {
        self.inner.undefined_points()
    }

    /// The file the surface was read from (None for a surface made from an array).
    #[getter]
    fn path(&self) -> Option<String> {
        self.origin.as_ref().map(|o| o.path.clone())
    }

    /// The file's format as the library names it ("sur", "tiff", ...); None for an array.
    #[getter]
    fn format(&self) -> Option<String> {
        self.origin.as_ref().map(|o| o.format.clone())
    }

    /// The channel of the file that was read; None for an array.
    #[getter]
    fn channel(&self) -> Option<String> {
        self.origin.as_ref().map(|o| o.channel.clone())
    }

    /// Where the pixel size came from: "file", "user" or "assumed"; None for an array.
    #[getter]
    fn pixel_size_source(&self) -> Option<String> {
        self.origin.as_ref().map(|o| o.pixel_source.clone())
    }

    /// Where the height scale came from: "file", "user" or "assumed"; None for an array.
    #[getter]
    fn height_scale_source(&self) -> Option<String> {
        self.origin.as_ref().map(|o| o.height_source.clone())
    }

    /// level(mode="plane") -> Surface
    ///
    /// A new surface minus the least-squares form of `mode` over the defined
    /// points: "none", "mean", "plane" (tilt) or "quadratic" (tilt and bow).
    #[pyo3(signature = (mode="plane"))]
    fn level(&self, mode: &str) -> PyResult<Surface> {
        let levelled = self.inner.level(parse_level(mode)?).map_err(value_error)?;
        Ok(Surface { inner: levelled.surface, origin: self.origin.clone() })
    }

    /// stats(level="plane") -> dict
    ///
    /// ISO 25178-2 parameters of the surface levelled by `level` (as
    /// `asperity stats --json` reports them): nx, ny, pixel_size_m [dx, dy],
    /// size_m [Lx, Ly], undefined_points, sa_m, sq_m, sp_m, sv_m, sz_m (m),
    /// ssk, sku (dimensionless; sku is 3 for Gaussian heights), sdq (rms
    /// gradient) and sdr (developed area ratio, a fraction).
    #[pyo3(signature = (level="plane"))]
    fn stats<'py>(&self, py: Python<'py>, level: &str) -> PyResult<Bound<'py, PyAny>> {
        let levelled = self.inner.level(parse_level(level)?).map_err(value_error)?;
        report(py, &levelled.surface.report())
    }

    fn __repr__(&self) -> String {
        let (ny, nx) = self.shape();
        let (dx, dy) = self.pixel_size();
        let from = self.origin.as_ref().map(|o| format!(", path={:?}", o.path)).unwrap_or_default();
        format!("Surface(shape=({ny}, {nx}), pixel_size=({dx:e}, {dy:e}) m{from})")
    }
}

/// A profile (line scan): heights (m) at points dx (m) apart, NaN at
/// undefined points. asperity.read gives one for a file that holds a line
/// scan. Contact does not take profiles: the contact of a profile
/// (plane-strain line contact) is not supported.
///
/// Profile(heights, pixel_size)
///
/// heights: a 1-D array-like of heights in metres. pixel_size: the spacing
/// dx (m; a float or a string with a unit).
#[pyclass(module = "asperity", name = "Profile", frozen)]
struct Profile {
    inner: LibProfile,
    origin: Option<Origin>,
}

#[pymethods]
impl Profile {
    #[new]
    fn new(py: Python<'_>, heights: &Bound<'_, PyAny>, pixel_size: &Bound<'_, PyAny>) -> PyResult<Self> {
        let array = float_array(py, heights, 1)?;
        let h: Array1<f64> = owned_heights(array.cast::<PyArray1<f64>>()?.try_readonly()?.as_array())?;
        let dx = quantity(pixel_size, Dimension::Length, "pixel_size")?;
        Ok(Profile { inner: LibProfile::new(h, dx).map_err(value_error)?, origin: None })
    }

    /// The heights (m) as a new 1-D float64 numpy array; NaN at undefined points.
    #[getter]
    fn heights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_array(py, self.inner.heights())
    }

    /// The spacing dx of the points (m).
    #[getter]
    fn pixel_size(&self) -> f64 {
        self.inner.dx()
    }

    /// (n,): the number of points, as numpy's shape.
    #[getter]
    fn shape(&self) -> (usize,) {
        (self.inner.heights().len(),)
    }

    /// The length n dx (m).
    #[getter]
    fn length(&self) -> f64 {
        self.inner.length()
    }

    /// Number of undefined (NaN) points.
    #[getter]
    fn undefined_points(&self) -> usize {
        self.inner.undefined_points()
    }

    /// The file the profile was read from (None for one made from an array).
    #[getter]
    fn path(&self) -> Option<String> {
        self.origin.as_ref().map(|o| o.path.clone())
    }

    /// The file's format as the library names it; None for an array.
    #[getter]
    fn format(&self) -> Option<String> {
        self.origin.as_ref().map(|o| o.format.clone())
    }

    /// The channel of the file that was read; None for an array.
    #[getter]
    fn channel(&self) -> Option<String> {
        self.origin.as_ref().map(|o| o.channel.clone())
    }

    /// level(mode="plane") -> Profile
    ///
    /// A new profile minus its least-squares mean ("mean"), line ("plane")
    /// or parabola ("quadratic"); "none" leaves it.
    #[pyo3(signature = (mode="plane"))]
    fn level(&self, mode: &str) -> PyResult<Profile> {
        let inner = self.inner.level(parse_level(mode)?).map_err(value_error)?;
        Ok(Profile { inner, origin: self.origin.clone() })
    }

    /// stats(level="plane") -> dict
    ///
    /// ISO 4287 parameters of the profile levelled by `level` ("plane"
    /// removes its line), as `asperity stats --json` reports a profile: nx,
    /// ny (1), pixel_size_m [dx, 0], size_m [L, 0], undefined_points, ra_m,
    /// rq_m, rp_m, rv_m, rz_m (m), rsk, rku (dimensionless) and rdq (rms slope).
    #[pyo3(signature = (level="plane"))]
    fn stats<'py>(&self, py: Python<'py>, level: &str) -> PyResult<Bound<'py, PyAny>> {
        let levelled = self.inner.level(parse_level(level)?).map_err(value_error)?;
        report(py, &levelled.report())
    }

    fn __repr__(&self) -> String {
        let from = self.origin.as_ref().map(|o| format!(", path={:?}", o.path)).unwrap_or_default();
        format!("Profile(points={}, pixel_size={:e} m{from})", self.inner.heights().len(), self.inner.dx())
    }
}

/// read(path, channel=None, *, pixel_size=None, size=None, height_unit=None,
/// height_scale=None, page=0) -> Surface | Profile
///
/// Reads a height map (or a line scan) in any format asperity reads, the
/// format detected from the content. The heights are as the file holds
/// them, in metres (not levelled: Surface.stats and Contact level them).
///
/// channel: the channel of a multi-channel file, by name or index (default:
/// the first channel of heights). What the file lacks can be given:
/// pixel_size (m; one for square pixels, as a float or "0.39um"), size
/// (Lx, Ly) (m) instead, height_unit (the unit of the stored values: "nm",
/// "um", ...), or height_scale (metres per stored value). page: the page of
/// a multi-page TIFF. A file holding a line scan gives a Profile.
///
/// Raises asperity.Error (an OSError) when the file cannot be read,
/// ValueError for a channel the file does not have or a bad argument, and
/// MemoryError for a map too large for the memory. Warnings of the library
/// (assumed units, overrides contradicting the file) are UserWarnings.
#[pyfunction]
#[pyo3(signature = (path, channel=None, *, pixel_size=None, size=None, height_unit=None, height_scale=None, page=0))]
#[allow(clippy::too_many_arguments)]
fn read<'py>(
    py: Python<'py>,
    path: PathBuf,
    channel: Option<&Bound<'py, PyAny>>,
    pixel_size: Option<&Bound<'py, PyAny>>,
    size: Option<&Bound<'py, PyAny>>,
    height_unit: Option<&str>,
    height_scale: Option<&Bound<'py, PyAny>>,
    page: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let channel = match channel.filter(|c| !c.is_none()) {
        None => None,
        Some(c) if c.cast::<PyString>().is_ok() => Some(c.extract::<String>()?),
        Some(c) => Some(
            c.extract::<usize>()
                .map_err(|_| PyTypeError::new_err("channel must be a name (str) or an index (int) from 0"))?
                .to_string(),
        ),
    };
    let overrides = Overrides {
        pixel_size: optional_quantity(pixel_size, Dimension::Length, "pixel_size")?,
        size: size.filter(|s| !s.is_none()).map(|s| length_pair(s, "size")).transpose()?,
        height_scale: optional_quantity(height_scale, Dimension::Length, "height_scale")?,
        height_unit: height_unit
            .map(|u| {
                length_unit_factor(u).ok_or_else(|| {
                    PyValueError::new_err(format!("height_unit: '{u}' is not a length unit (m, mm, um, nm, A)"))
                })
            })
            .transpose()?,
    };
    let options = ReadOptions { page, channel };
    let loaded = py.detach(|| load_any(&path, &overrides, &options, Level::None)).map_err(prepare_error)?;
    let shown = path.display().to_string();
    match loaded {
        LoadedAny::Map(map) => {
            let map = map.heights(&path).map_err(prepare_error)?;
            warn(py, &map.warnings)?;
            let origin = Origin {
                path: shown,
                format: map.format.to_string(),
                channel: map.channel,
                pixel_source: map.pixel_source.to_string(),
                height_source: map.height_source.to_string(),
            };
            Ok(Bound::new(py, Surface { inner: map.surface, origin: Some(origin) })?.into_any())
        }
        LoadedAny::Profile(p) => {
            if p.quantity != asperity::io::Quantity::Length {
                return Err(prepare_error(not_heights(&path, p.channel, p.quantity, p.unit, "see asperity info")));
            }
            warn(py, &p.warnings)?;
            let origin = Origin {
                path: shown,
                format: p.format.to_string(),
                channel: p.channel,
                pixel_source: p.pixel_source.to_string(),
                height_source: p.height_source.to_string(),
            };
            Ok(Bound::new(py, Profile { inner: p.profile, origin: Some(origin) })?.into_any())
        }
    }
}

// ---------------------------------------------------------------- solving

/// Runs `work` with the GIL released; `work` calls its argument after every
/// iteration of a solve and stops the solve on `Break`. A pending Ctrl-C
/// (KeyboardInterrupt, or whatever the SIGINT handler raises) stops the
/// solve at the next iteration and is raised.
///
/// Python sees signals only on its main thread, and the solver calls its
/// observer on whichever thread runs the iteration (a rayon worker, in
/// parts of a solve). So the solve always runs on a thread of its own (in
/// `pool` if given, else on the global pool's terms), and this thread waits
/// for it, checking the signals every few milliseconds and telling the solve
/// to stop through a flag the observer reads.
fn interruptible<T: Send>(
    py: Python<'_>,
    pool: Option<&rayon::ThreadPool>,
    work: impl FnOnce(&mut dyn FnMut() -> ControlFlow<()>) -> T + Send,
) -> PyResult<T> {
    let mut pending: Option<PyErr> = None;
    let out = py.detach(|| {
        let stop = AtomicBool::new(false);
        let done = AtomicBool::new(false);
        let waiting = std::thread::current();
        std::thread::scope(|scope| {
            let solving = scope.spawn(|| {
                // Wakes the waiting thread when the solve ends, even by a panic.
                let _finished = Finished { done: &done, waiting: &waiting };
                let mut observe =
                    || if stop.load(Ordering::Relaxed) { ControlFlow::Break(()) } else { ControlFlow::Continue(()) };
                match pool {
                    Some(pool) => pool.install(|| work(&mut observe)),
                    None => work(&mut observe),
                }
            });
            while !done.load(Ordering::Acquire) {
                std::thread::park_timeout(Duration::from_millis(5));
                if pending.is_none()
                    && let Err(e) = Python::attach(|py| py.check_signals())
                {
                    pending = Some(e);
                    stop.store(true, Ordering::Relaxed);
                }
            }
            solving.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
        })
    });
    match pending {
        Some(e) => Err(e),
        None => Ok(out),
    }
}

/// Sets `done` and wakes `waiting` when dropped.
struct Finished<'a> {
    done: &'a AtomicBool,
    waiting: &'a std::thread::Thread,
}

impl Drop for Finished<'_> {
    fn drop(&mut self) {
        self.done.store(true, Ordering::Release);
        self.waiting.unpark();
    }
}

/// The contact of a surface against a rigid flat (or of two bodies through
/// their composite surface), elastic-perfectly plastic, solved by the FFT
/// conjugate gradient of the library: set up once, then solve loads one
/// after another, each starting from the previous solution.
///
/// Contact(surface, modulus=None, pmax=None, *, periodic=False, level=None,
///         holes="fill", tol=1e-8, max_iter=5000, restart="never",
///         e1=None, nu1=None, e2=None, nu2=None, yield_strength=None,
///         threads=None, warm_start=True, force=False)
///
/// modulus: the composite contact modulus E* (Pa), or the two bodies' Young's
/// moduli e1, e2 (Pa; e2=float("inf") or "rigid" for a rigid flat) and
/// Poisson's ratios nu1, nu2, with 1/E* = (1 - nu1^2)/e1 + (1 - nu2^2)/e2.
/// pmax: the yield pressure (Pa; pressures are capped there), or
/// yield_strength S (Pa) of the softer body for pmax = 3 S; neither is
/// elastic. Pressures and moduli are floats in Pa or strings with a unit
/// ("100GPa").
/// periodic: a periodic surface (Fourier kernel) instead of an isolated
/// one (DC-FFT, the default).
/// level: "none", "mean", "plane" or "quadratic", removed from the surface
/// before the contact. Default: "none" for a surface made from an array;
/// for a surface read from a file what the command line does: "plane", or
/// "mean" when periodic.
/// holes: undefined points are filled by Laplace interpolation ("fill"),
/// kept out of contact ("low"), or refused ("error").
/// tol: the relative change of the pressure per iteration at which a solve
/// stops. max_iter: the most iterations of one solve. restart: "never" or
/// "entry" (the conjugate direction restarts when a node enters the
/// contact or leaves the cap).
/// threads: solve in a thread pool of this many threads, made once for
/// this contact (default: the library's shared pool, one thread per core).
/// warm_start: start each solve from the previous solution (default) or
/// afresh. force: set up even when the estimated memory exceeds what the
/// machine has.
///
/// Raises ValueError for bad arguments (with the library's message), TypeError
/// for arguments of the wrong type and MemoryError when the solve would not
/// fit in the memory. Calls on one contact from several threads run one
/// after another: a call waits (the GIL released) for the solve under way.
#[pyclass(module = "asperity", name = "Contact", frozen)]
struct Contact {
    /// The library's contact, solving one load at a time: a call from
    /// another thread waits for the solve under way ([`Contact::lock`]).
    state: Mutex<LibContact>,
    /// What the getters read without waiting for a solve.
    material: Material,
    options: SolverOptions,
    boundary: Boundary,
    pool: Option<rayon::ThreadPool>,
    threads: Option<usize>,
    grid: Grid,
    level: Level,
    holes: HolePolicy,
}

#[pymethods]
impl Contact {
    #[new]
    #[pyo3(signature = (
        surface, modulus=None, pmax=None, *, periodic=false, level=None, holes="fill", tol=1e-8,
        max_iter=5000, restart="never", e1=None, nu1=None, e2=None, nu2=None, yield_strength=None,
        threads=None, warm_start=true, force=false, check_resolution=false
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        surface: &Bound<'_, PyAny>,
        modulus: Option<&Bound<'_, PyAny>>,
        pmax: Option<&Bound<'_, PyAny>>,
        periodic: bool,
        level: Option<&str>,
        holes: &str,
        tol: f64,
        max_iter: usize,
        restart: &str,
        e1: Option<&Bound<'_, PyAny>>,
        nu1: Option<f64>,
        e2: Option<&Bound<'_, PyAny>>,
        nu2: Option<f64>,
        yield_strength: Option<&Bound<'_, PyAny>>,
        threads: Option<usize>,
        warm_start: bool,
        force: bool,
        check_resolution: bool,
    ) -> PyResult<Self> {
        if surface.cast::<Profile>().is_ok() {
            return Err(PyValueError::new_err(
                "the contact of a profile (a line scan; plane-strain line contact) is not supported: \
                 Contact needs a Surface (a map)",
            ));
        }
        let surface = surface.cast::<Surface>().map_err(|_| {
            PyTypeError::new_err(
                "Contact needs an asperity.Surface: asperity.read(path), or asperity.Surface(heights, pixel_size=...)",
            )
        })?;
        let surface = surface.get();

        let modulus = optional_quantity(modulus, Dimension::Pressure, "modulus")?;
        let e1 = optional_quantity(e1, Dimension::Pressure, "e1")?;
        let e2 = match e2.filter(|e| !e.is_none()) {
            Some(e) if e.extract::<String>().is_ok_and(|t| t == "inf" || t == "rigid") => Some(f64::INFINITY),
            other => optional_quantity(other, Dimension::Pressure, "e2")?,
        };
        let restart = restart.parse::<Restart>().map_err(PyValueError::new_err)?;
        // Checked as the command line and a manifest check it; the errors
        // name the keywords.
        let setup = CaseSetup::new(Given {
            modulus,
            e1,
            nu1,
            e2,
            nu2,
            pmax: optional_quantity(pmax, Dimension::Pressure, "pmax")?,
            yield_strength: optional_quantity(yield_strength, Dimension::Pressure, "yield_strength")?,
            periodic,
            tol: Some(tol),
            max_iter: Some(max_iter),
            restart: Some(restart),
            warm_start,
            check_resolution,
            ..Given::default()
        })
        .map_err(value_error)?;
        let holes = holes.parse::<HolePolicy>().map_err(PyValueError::new_err)?;
        let boundary = setup.boundary;
        // Arrays are taken as given; a measured scan is levelled as the CLI levels it.
        let level = match level {
            Some(l) => parse_level(l)?,
            None if surface.origin.is_none() => Level::None,
            None => setup.level(None),
        };
        let grid = surface.inner.grid();
        if !force {
            asperity::memory::check_contact(grid, boundary, setup.extras()).map_err(|e| {
                PyMemoryError::new_err(format!("{e}; use a smaller surface, or force=True to try anyway"))
            })?;
        }
        if let Some(n) = threads
            && let Err(e) = asperity::settings::check_threads(n)
        {
            return Err(PyValueError::new_err(format!("threads={n}: {}", e.problem)));
        }
        let pool = match threads {
            None => None,
            Some(0) => return Err(PyValueError::new_err("threads must be at least 1 (None: one per core)")),
            Some(n) => Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| PyRuntimeError::new_err(format!("thread pool: {e}")))?,
            ),
        };
        let source = &surface.inner;
        // Levelling, hole filling and the FFT plans, without the GIL and in
        // the pool the solves will run in (the operator sizes its work to it).
        let build = || -> Result<LibContact, PyErr> {
            let levelled = source.level(level).map_err(value_error)?;
            LibContact::new(&levelled.surface).setup(&setup).holes(holes).build().map_err(contact_error)
        };
        let inner = py.detach(|| match &pool {
            Some(p) => p.install(build),
            None => build(),
        })?;
        warn(py, inner.warnings())?;
        let (material, options) = (setup.material, setup.options);
        Ok(Contact { state: Mutex::new(inner), material, options, boundary, pool, threads, grid, level, holes })
    }

    /// solve(mean_pressure=None, *, load=None) -> Solution
    ///
    /// Solves the contact at the mean nominal pressure W / (Lx Ly) (Pa; a
    /// float or a string such as "100MPa"), or at the load W (N), starting
    /// from the previous solution (scaled to the new load). The GIL is
    /// released; Ctrl-C stops the solve within one iteration and raises
    /// KeyboardInterrupt, leaving the contact usable.
    #[pyo3(signature = (mean_pressure=None, *, load=None))]
    fn solve(&self, py: Python<'_>, mean_pressure: Option<&Bound<'_, PyAny>>, load: Option<f64>) -> PyResult<Solution> {
        let p = self.pressure_of(mean_pressure, load)?;
        let mut state = self.lock(py)?;
        let contact: &mut LibContact = &mut state;
        let solution = interruptible(py, self.pool.as_ref(), |check| contact.solve_observed(p, &mut |_, _| check()))?
            .map_err(contact_error)?;
        Ok(self.solution(contact, solution))
    }

    /// curve(mean_pressures=None, *, loads=None) -> list[Solution]
    ///
    /// Solves every mean pressure (Pa; floats or strings with a unit), or
    /// every load (N), in increasing order, each from the previous one, and
    /// returns the solutions in the order given. The GIL is released; Ctrl-C
    /// stops the curve within one iteration and raises KeyboardInterrupt.
    #[pyo3(signature = (mean_pressures=None, *, loads=None))]
    fn curve(
        &self,
        py: Python<'_>,
        mean_pressures: Option<&Bound<'_, PyAny>>,
        loads: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Vec<Solution>> {
        let pressures: Vec<f64> = match (mean_pressures.filter(|p| !p.is_none()), loads.filter(|w| !w.is_none())) {
            (Some(ps), None) => items(ps, "mean_pressures", MOST_LOADS)?
                .iter()
                .map(|p| quantity(p, Dimension::Pressure, "mean pressure"))
                .collect::<PyResult<_>>()?,
            (None, Some(ws)) => items(ws, "loads", MOST_LOADS)?
                .iter()
                .map(|w| self.pressure_of(None, Some(w.extract::<f64>()?)))
                .collect::<PyResult<_>>()?,
            _ => return Err(PyValueError::new_err("give the mean pressures (Pa) or the loads (N): one of them")),
        };
        let mut state = self.lock(py)?;
        let contact: &mut LibContact = &mut state;
        let solutions =
            interruptible(py, self.pool.as_ref(), |check| contact.curve_observed(&pressures, &mut |_, _, _| check()))?
                .map_err(contact_error)?;
        Ok(solutions.into_iter().map(|s| self.solution(contact, s)).collect())
    }

    /// solve_approach(approach) -> Solution
    ///
    /// Solves the contact at the rigid approach (m; a float or a string such
    /// as "100nm"): displacement control, the load free (the solution's
    /// mean_pressure and load). The approach is measured from the highest
    /// point of the surface as solved (levelled, holes filled); periodic,
    /// with the elastic deflection of zero mean. Starts from the previous
    /// solution; releases the GIL and stops on Ctrl-C as solve does.
    fn solve_approach(&self, py: Python<'_>, approach: &Bound<'_, PyAny>) -> PyResult<Solution> {
        let w = quantity(approach, Dimension::Length, "approach")?;
        let mut state = self.lock(py)?;
        let contact: &mut LibContact = &mut state;
        let solution =
            interruptible(py, self.pool.as_ref(), |check| contact.solve_approach_observed(w, &mut |_, _| check()))?
                .map_err(contact_error)?;
        Ok(self.solution(contact, solution))
    }

    /// approach_curve(approaches) -> list[Solution]
    ///
    /// Solves every rigid approach (m; floats or strings with a unit) in
    /// increasing order, each from the previous one, and returns the
    /// solutions in the order given.
    fn approach_curve(&self, py: Python<'_>, approaches: &Bound<'_, PyAny>) -> PyResult<Vec<Solution>> {
        let values: Vec<f64> = items(approaches, "approaches", MOST_LOADS)?
            .iter()
            .map(|w| quantity(w, Dimension::Length, "approach"))
            .collect::<PyResult<_>>()?;
        let mut state = self.lock(py)?;
        let contact: &mut LibContact = &mut state;
        let solutions = interruptible(py, self.pool.as_ref(), |check| {
            contact.approach_curve_observed(&values, &mut |_, _, _| check())
        })?
        .map_err(contact_error)?;
        Ok(solutions.into_iter().map(|s| self.solution(contact, s)).collect())
    }

    /// forget() -> None
    ///
    /// Forgets the previous solution: the next solve starts afresh.
    fn forget(&self, py: Python<'_>) -> PyResult<()> {
        self.lock(py)?.forget();
        Ok(())
    }

    /// The composite contact modulus E* (Pa).
    #[getter]
    fn modulus(&self) -> f64 {
        self.material.modulus
    }

    /// The yield pressure (Pa); None for an elastic contact.
    #[getter]
    fn pmax(&self) -> Option<f64> {
        self.material.pmax
    }

    /// True for the periodic half-space, False for an isolated surface (DC-FFT).
    #[getter]
    fn periodic(&self) -> bool {
        self.boundary == Boundary::Periodic
    }

    /// The levelling applied to the surface: "none", "mean", "plane" or "quadratic".
    #[getter]
    fn level(&self) -> &'static str {
        self.level.name()
    }

    /// What was done with undefined points: "fill", "low" or "error".
    #[getter]
    fn holes(&self) -> &'static str {
        self.holes.name()
    }

    /// The tolerance on the relative pressure change per iteration.
    #[getter]
    fn tol(&self) -> f64 {
        self.options.tol
    }

    /// The most iterations of one solve.
    #[getter]
    fn max_iter(&self) -> usize {
        self.options.max_iter
    }

    /// When the conjugate direction restarts: "never" or "entry".
    #[getter]
    fn restart(&self) -> &'static str {
        self.options.restart.name()
    }

    /// The threads of this contact's own pool; None for the shared pool.
    #[getter]
    fn threads(&self) -> Option<usize> {
        self.threads
    }

    /// (ny, nx): the grid's points along y and x.
    #[getter]
    fn shape(&self) -> (usize, usize) {
        (self.grid.ny, self.grid.nx)
    }

    /// (dx, dy): the pixel sizes (m).
    #[getter]
    fn pixel_size(&self) -> (f64, f64) {
        (self.grid.dx, self.grid.dy)
    }

    /// (Lx, Ly): the nominal size (m); the load is the mean pressure times Lx Ly.
    #[getter]
    fn size(&self) -> (f64, f64) {
        self.grid.size()
    }

    fn __repr__(&self) -> String {
        let m = &self.material;
        let pmax = m.pmax.map_or("None".to_string(), |c| format!("{c:e} Pa"));
        format!(
            "Contact(shape=({}, {}), modulus={:e} Pa, pmax={pmax}, periodic={}, level={:?})",
            self.grid.ny,
            self.grid.nx,
            m.modulus,
            if self.periodic() { "True" } else { "False" },
            self.level.name()
        )
    }
}

impl Contact {
    /// The library's contact, once no other thread is solving with it. The
    /// wait releases the GIL (the solve under way needs it to look for
    /// Ctrl-C) and ends on Ctrl-C with KeyboardInterrupt. A contact whose
    /// solve ended in a panic is handed over with its warm start forgotten.
    fn lock<'a>(&'a self, py: Python<'_>) -> PyResult<MutexGuard<'a, LibContact>> {
        loop {
            match self.state.try_lock() {
                Ok(state) => return Ok(state),
                Err(TryLockError::Poisoned(poisoned)) => {
                    let mut state = poisoned.into_inner();
                    state.forget();
                    self.state.clear_poison();
                    return Ok(state);
                }
                Err(TryLockError::WouldBlock) => {
                    py.detach(|| std::thread::sleep(Duration::from_millis(2)));
                    py.check_signals()?;
                }
            }
        }
    }

    /// The Python solution of a solution of `contact`.
    fn solution(&self, contact: &LibContact, solution: ContactSolution) -> Solution {
        Solution { summary: contact.summary(&solution), inner: solution, grid: self.grid, boundary: self.boundary }
    }

    /// The mean pressure (Pa) of a mean pressure or of a load (N).
    fn pressure_of(&self, mean_pressure: Option<&Bound<'_, PyAny>>, load: Option<f64>) -> PyResult<f64> {
        match (mean_pressure.filter(|p| !p.is_none()), load) {
            (Some(p), None) => quantity(p, Dimension::Pressure, "mean pressure"),
            (None, Some(w)) => {
                let (lx, ly) = self.grid.size();
                Ok(w / (lx * ly))
            }
            _ => Err(PyValueError::new_err("give the mean pressure (Pa) or the load (N): one of them")),
        }
    }
}

/// The solution of one contact solve. Scalars are in SI units; the maps
/// are new numpy arrays of shape (ny, nx), indexed [y, x].
#[pyclass(module = "asperity", name = "Solution", frozen)]
struct Solution {
    inner: ContactSolution,
    grid: Grid,
    /// The boundary it was solved with (for its stresses).
    boundary: Boundary,
    /// The case summary in the surface's context (Sq, Sdq, kappa, ...).
    summary: CaseSummary,
}

#[pymethods]
impl Solution {
    /// The real contact area fraction: nodes with p > 0 over all nodes.
    #[getter]
    fn area_fraction(&self) -> f64 {
        self.inner.area_fraction()
    }

    /// The plastic fraction: nodes at the cap pmax over nodes in contact (0 when elastic).
    #[getter]
    fn plastic_fraction(&self) -> f64 {
        self.inner.plastic_fraction()
    }

    /// The rigid approach w (m), from the highest point of the surface as
    /// solved; given under displacement control.
    #[getter]
    fn approach(&self) -> f64 {
        self.inner.approach
    }

    /// With check_resolution=True: the area fraction of the same case on
    /// every second point of the surface (half the resolution); else None.
    #[getter]
    fn area_fraction_half(&self) -> Option<f64> {
        self.summary.area_fraction_half
    }

    /// With check_resolution=True: the plastic fraction at half the
    /// resolution; else None.
    #[getter]
    fn plastic_fraction_half(&self) -> Option<f64> {
        self.summary.plastic_fraction_half
    }

    /// What the solve held fixed: "load" (solve, curve) or "approach"
    /// (solve_approach, approach_curve).
    #[getter]
    fn control(&self) -> &'static str {
        self.inner.control.name()
    }

    /// The mean gap (m) over the points with a surface, contact points counting as 0.
    #[getter]
    fn mean_gap(&self) -> f64 {
        self.inner.mean_gap()
    }

    /// The largest nodal pressure (Pa).
    #[getter]
    fn max_pressure(&self) -> f64 {
        self.inner.max_pressure()
    }

    /// The mean nominal pressure W / (Lx Ly) asked for (Pa).
    #[getter]
    fn mean_pressure(&self) -> f64 {
        self.inner.mean_pressure
    }

    /// The load W = mean pressure x Lx Ly (N).
    #[getter]
    fn load(&self) -> f64 {
        let (lx, ly) = self.grid.size();
        self.inner.mean_pressure * lx * ly
    }

    /// The yield pressure (Pa); None for an elastic contact.
    #[getter]
    fn pmax(&self) -> Option<f64> {
        self.inner.pmax
    }

    /// Iterations done.
    #[getter]
    fn iterations(&self) -> usize {
        self.inner.iterations
    }

    /// True when the solve reached the tolerance and carries the load (termination "converged").
    #[getter]
    fn converged(&self) -> bool {
        self.inner.converged
    }

    /// Why the iterations stopped: "converged", "iteration_limit", "load_not_met" or "interrupted".
    #[getter]
    fn termination(&self) -> &'static str {
        self.inner.termination.name()
    }

    /// The last relative change of the pressure (dimensionless, the paper's eq. 17).
    #[getter]
    fn error(&self) -> f64 {
        self.inner.error
    }

    /// The relative change of the pressure after each iteration, as a 1-D numpy array.
    #[getter]
    fn error_history<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.error_history)
    }

    /// The largest complementarity residual, relative to the height range (dimensionless).
    #[getter]
    fn residual(&self) -> f64 {
        self.inner.residuals.max()
    }

    /// The complementarity residuals relative to the height range: gap_on_contact,
    /// penetration_outside, opening_on_capped (dimensionless), and scale_m, the length (m)
    /// they are relative to.
    #[getter]
    fn residuals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.inner.residuals;
        let d = PyDict::new(py);
        d.set_item("gap_on_contact", r.gap_on_contact)?;
        d.set_item("penetration_outside", r.penetration_outside)?;
        d.set_item("opening_on_capped", r.opening_on_capped)?;
        d.set_item("scale_m", r.scale_m)?;
        Ok(d)
    }

    /// The relative load error sum(p) dx dy / W - 1 (dimensionless).
    #[getter]
    fn load_error(&self) -> f64 {
        self.inner.load_error
    }

    /// Nodes in contact (p > 0).
    #[getter]
    fn contact_nodes(&self) -> usize {
        self.inner.contact_nodes
    }

    /// Nodes at the cap pmax.
    #[getter]
    fn plastic_nodes(&self) -> usize {
        self.inner.plastic_nodes
    }

    /// Contact nodes on the border of a non-periodic grid (non-zero: the scan is too small
    /// for the load).
    #[getter]
    fn edge_contact_nodes(&self) -> usize {
        self.inner.edge_contact_nodes
    }

    /// The wall time of the solve (s).
    #[getter]
    fn seconds(&self) -> f64 {
        self.inner.timings.total_seconds
    }

    /// (ny, nx): the shape of the maps.
    #[getter]
    fn shape(&self) -> (usize, usize) {
        self.inner.pressure.dim()
    }

    /// The nodal pressure (Pa): float64 array [y, x].
    #[getter]
    fn pressure<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        PyArray2::from_array(py, &self.inner.pressure)
    }

    /// The gap (m): float64 array [y, x]; 0 on free contact nodes, negative on capped ones
    /// (the plastic penetration), positive outside the contact, NaN on points kept out of
    /// contact (holes="low").
    #[getter]
    fn gap<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        PyArray2::from_array(py, &self.inner.gap)
    }

    /// The elastic deflection u = K p (m): float64 array [y, x].
    #[getter]
    fn deflection<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        PyArray2::from_array(py, &self.inner.deflection)
    }

    /// The contact mask p > 0: bool array [y, x].
    #[getter]
    fn contact<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<bool>> {
        self.inner.contact_mask().into_pyarray(py)
    }

    /// The plastic mask p at the cap pmax: bool array [y, x] (all False when elastic).
    #[getter]
    fn plastic<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<bool>> {
        self.inner.plastic_mask().into_pyarray(py)
    }

    /// to_dict() -> dict
    ///
    /// The scalars of the solution with their units in their names: a case of
    /// `asperity solve --json` and a row of a batch's results (mean_pressure_pa, load_n,
    /// area_fraction, plastic_fraction, contact_nodes, plastic_nodes, approach_m, mean_gap_m,
    /// iterations, converged, seconds, max_pressure_pa, error, residual, edge_contact_nodes,
    /// termination, load_error, iteration_seconds, convolutions, convolution_seconds,
    /// residuals, contact_area_m2, sq_m, sdq, reduced_pressure, kappa,
    /// contact_on_filled_nodes).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        report(py, &self.summary)
    }

    /// stresses(depths, nu, yield_strength=None, *, force=False) -> dict
    ///
    /// The elastic stresses of this solution's pressure below the surface, in
    /// the body of Poisson's ratio nu, on the planes at depths (m: a list of
    /// floats or strings such as "0.5um", or "auto": 0.1, 0.25, 0.5, 1 and 2
    /// times the radius of the largest contact patch), computed as the solve
    /// was, periodic or not. A dict: max_von_mises_pa, max_von_mises_depth_m,
    /// max_von_mises_x_m, max_von_mises_y_m, max_shear_pa,
    /// yielded_volume_fraction (the share of the sampled points above
    /// yield_strength, Pa; None without it), depths_m, and von_mises: one
    /// numpy array (Pa) of shape (ny, nx) per depth. The GIL is released.
    /// MemoryError when the stresses and their maps would not fit in the
    /// memory (force=True tries anyway).
    #[pyo3(signature = (depths, nu, yield_strength=None, *, force=false))]
    fn stresses<'py>(
        &self,
        py: Python<'py>,
        depths: &Bound<'py, PyAny>,
        nu: f64,
        yield_strength: Option<f64>,
        force: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let depths = match depths.extract::<String>() {
            Ok(text) if text == "auto" => Depths::Auto,
            Ok(text) => return Err(PyValueError::new_err(format!("depths: '{text}' is not \"auto\" or a list"))),
            Err(_) => Depths::Given(
                items(depths, "depths", MOST_DEPTHS)?
                    .iter()
                    .map(|d| quantity(d, Dimension::Length, "depth"))
                    .collect::<PyResult<Vec<f64>>>()?,
            ),
        };
        let (grid, boundary) = (self.grid, self.boundary);
        // Every plane's von Mises map is kept for the caller: the memory
        // guard counts them, as the command line counts the stresses.
        let planes = match &depths {
            Depths::Given(d) => d.len(),
            Depths::Auto => asperity::stress::AUTO_DEPTHS.len(),
        };
        if !force {
            asperity::memory::check_stresses(grid, boundary, planes).map_err(|e| {
                PyMemoryError::new_err(format!(
                    "{e}; use fewer depths or a smaller surface, or force=True to try anyway"
                ))
            })?;
        }
        asperity::stress::check_request(&depths, grid).map_err(value_error)?;
        let request = StressRequest { depths, nu, yield_strength };
        let s = &self.inner;
        let mut planes = Vec::new();
        let result = py.detach(|| {
            asperity::stress::below_case(
                &request,
                &s.pressure,
                grid,
                boundary,
                |_, von_mises| {
                    planes.push(von_mises.clone());
                    Ok::<(), StressError>(())
                },
                None,
            )
        });
        let (summary, depths) = result.map_err(|e| PyValueError::new_err(e.to_string()))?;
        let out = report(py, &StressFields::of(&summary))?.cast_into::<PyDict>()?;
        out.set_item("depths_m", depths)?;
        // Moved into numpy, not copied: the planes are held once.
        let maps: Vec<Bound<'py, PyArray2<f64>>> = planes.into_iter().map(|v| v.into_pyarray(py)).collect();
        out.set_item("von_mises", maps)?;
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!(
            "Solution(mean_pressure={:e} Pa, area_fraction={:.6}, plastic_fraction={:.6}, iterations={}, \
             termination={:?})",
            self.inner.mean_pressure,
            self.area_fraction(),
            self.plastic_fraction(),
            self.inner.iterations,
            self.termination()
        )
    }
}

// ---------------------------------------------------------------- batch

/// Keeps what the batch says for the user, to show as warnings when it ends.
#[derive(Default)]
struct Collected {
    messages: Mutex<Vec<String>>,
}

impl Observer for Collected {
    fn task_failed(&self, surface: &str, error: &str) {
        self.messages.lock().expect("lock").push(format!("{surface}: {error}; going on with the other surfaces"));
    }
    fn warning(&self, message: &str) {
        self.messages.lock().expect("lock").push(message.to_string());
    }
}

/// batch(manifest, out=None, *, jobs=0, shard=None, memory_gib=None, force=False) -> dict
///
/// Runs the batch of a TOML manifest as `asperity batch` does, writing the same
/// results folder (results.csv, results.jsonl, failed.csv, curves/, maps/); a batch
/// stopped before its end resumes where it was. out: the results folder (default:
/// <manifest>-results beside the manifest). jobs: threads (0: one per core). shard:
/// "I/N" or "auto" (a cluster job array's share of the surfaces). memory_gib: the memory
/// the solves may hold at once (GiB; default 3/4 of the available memory). force: solve
/// surfaces larger than the memory estimate allows.
///
/// Returns a dict: cases, solved, skipped, not_converged, failed (cases lost),
/// failed_surfaces, maps_failed, failures (a list of (surface, reason)), out (the folder),
/// and rows (the results of the manifest's cases, as dicts with the keys of
/// results.jsonl). The GIL is released while the batch runs; Ctrl-C takes effect when it
/// ends. Raises asperity.Error when the manifest or the results folder fails.
#[pyfunction]
#[pyo3(signature = (manifest, out=None, *, jobs=0, shard=None, memory_gib=None, force=false))]
fn batch<'py>(
    py: Python<'py>,
    manifest: PathBuf,
    out: Option<PathBuf>,
    jobs: usize,
    shard: Option<&str>,
    memory_gib: Option<f64>,
    force: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let shard = match shard {
        Some(s) => {
            Shard::parse(s, |k| std::env::var(k).ok()).map_err(|e| PyValueError::new_err(format!("shard: {e}")))?
        }
        None => Shard::ALL,
    };
    asperity::settings::check_threads(jobs)
        .map_err(|e| PyValueError::new_err(format!("jobs={jobs}: {}", e.problem)))?;
    let memory_budget = match memory_gib {
        Some(g) if g.is_finite() && g > 0.0 => Some((g * (1u64 << 30) as f64) as u64),
        Some(g) => return Err(PyValueError::new_err(format!("memory_gib must be positive, got {g}"))),
        None => None,
    };
    let options = RunOptions { jobs, shard, memory_budget, force };
    let observer = Collected::default();
    let result = py.detach(|| run_manifest(&manifest, out.as_deref(), &options, &observer));
    warn(py, &observer.messages.into_inner().expect("lock"))?;
    let report_ = result.map_err(batch_error)?;
    let s = &report_.summary;
    let d = PyDict::new(py);
    d.set_item("cases", s.cases)?;
    d.set_item("solved", s.solved)?;
    d.set_item("skipped", s.skipped)?;
    d.set_item("not_converged", s.not_converged)?;
    d.set_item("failed", s.failed)?;
    d.set_item("failed_surfaces", s.failed_surfaces)?;
    d.set_item("maps_failed", s.maps_failed)?;
    let failures: Vec<Bound<'py, PyTuple>> =
        s.failures.iter().map(|(surface, reason)| PyTuple::new(py, [surface, reason])).collect::<PyResult<_>>()?;
    d.set_item("failures", failures)?;
    d.set_item("out", path_text(&report_.out))?;
    d.set_item("rows", report(py, &report_.rows)?)?;
    Ok(d)
}

fn path_text(path: &Path) -> String {
    path.display().to_string()
}

// ---------------------------------------------------------------- module

/// asperity: contact of rough surfaces, from measured scans to contact area.
#[pymodule]
fn _asperity(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("Error", m.py().get_type::<Error>())?;
    m.add_class::<Surface>()?;
    m.add_class::<Profile>()?;
    m.add_class::<Contact>()?;
    m.add_class::<Solution>()?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(batch, m)?)?;
    Ok(())
}
