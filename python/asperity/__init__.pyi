"""Type stubs of asperity: contact of rough surfaces (SI units: m, Pa, N)."""

import os
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

#: A length in metres, or a string with a unit: "0.5um", "3 nm", "1e-6".
_Length = Union[float, str]
#: A pressure or a modulus in pascals, or a string with a unit: "100GPa", "10 MPa".
_Pressure = Union[float, str]
_LevelName = Literal["none", "mean", "plane", "quadratic"]
_PathLike = Union[str, "os.PathLike[str]"]

class Error(OSError):
    """A file could not be read, or a batch could not run; the message is the library's."""

class Surface:
    """A height map: heights (m) on a regular grid indexed [y, x], NaN at holes."""

    def __init__(
        self,
        heights: npt.ArrayLike,
        pixel_size: Optional[Union[_Length, Tuple[_Length, _Length]]] = None,
        *,
        size: Optional[Union[_Length, Tuple[_Length, _Length]]] = None,
    ) -> None:
        """heights: 2-D array-like (m), rows = y; pixel_size: dx = dy or (dx, dy) (m);
        size: (Lx, Ly) (m) instead of pixel_size."""
    @property
    def heights(self) -> npt.NDArray[np.float64]:
        """A copy of the heights (m), shape (ny, nx), indexed [y, x]; NaN at holes."""
    @property
    def pixel_size(self) -> Tuple[float, float]:
        """(dx, dy): the pixel sizes (m) along x (columns) and y (rows)."""
    @property
    def shape(self) -> Tuple[int, int]:
        """(ny, nx), as numpy's shape."""
    @property
    def size(self) -> Tuple[float, float]:
        """(Lx, Ly) = (nx dx, ny dy) (m)."""
    @property
    def undefined_points(self) -> int:
        """Number of undefined (NaN) points."""
    @property
    def path(self) -> Optional[str]:
        """The file read (None for an array)."""
    @property
    def format(self) -> Optional[str]:
        """The file's format ("sur", "tiff", ...; None for an array)."""
    @property
    def channel(self) -> Optional[str]:
        """The channel read (None for an array)."""
    @property
    def pixel_size_source(self) -> Optional[str]:
        """"file", "user" or "assumed" (None for an array)."""
    @property
    def height_scale_source(self) -> Optional[str]:
        """"file", "user" or "assumed" (None for an array)."""
    def level(self, mode: _LevelName = "plane") -> "Surface":
        """A new surface minus the least-squares mean, plane or quadratic."""
    def stats(self, level: _LevelName = "plane") -> Dict[str, Any]:
        """ISO 25178-2 parameters, the keys of `asperity stats --json`: nx, ny, pixel_size_m,
        size_m, undefined_points, sa_m, sq_m, sp_m, sv_m, sz_m (m), ssk, sku, sdq, sdr."""

class Profile:
    """A line scan: heights (m) at points pixel_size (m) apart, NaN at holes."""

    def __init__(self, heights: npt.ArrayLike, pixel_size: _Length) -> None:
        """heights: 1-D array-like (m); pixel_size: the spacing dx (m)."""
    @property
    def heights(self) -> npt.NDArray[np.float64]:
        """A copy of the heights (m), 1-D; NaN at holes."""
    @property
    def pixel_size(self) -> float:
        """The spacing dx (m)."""
    @property
    def shape(self) -> Tuple[int]:
        """(n,)."""
    @property
    def length(self) -> float:
        """n dx (m)."""
    @property
    def undefined_points(self) -> int:
        """Number of undefined (NaN) points."""
    @property
    def path(self) -> Optional[str]:
        """The file read (None for an array)."""
    @property
    def format(self) -> Optional[str]:
        """The file's format (None for an array)."""
    @property
    def channel(self) -> Optional[str]:
        """The channel read (None for an array)."""
    def level(self, mode: _LevelName = "plane") -> "Profile":
        """A new profile minus its least-squares mean, line ("plane") or parabola."""
    def stats(self, level: _LevelName = "plane") -> Dict[str, Any]:
        """ISO 4287 parameters, the keys of `asperity stats --json` for a profile: nx, ny,
        pixel_size_m, size_m, undefined_points, ra_m, rq_m, rp_m, rv_m, rz_m (m), rsk, rku, rdq."""

def read(
    path: _PathLike,
    channel: Optional[Union[str, int]] = None,
    *,
    pixel_size: Optional[_Length] = None,
    size: Optional[Union[_Length, Tuple[_Length, _Length]]] = None,
    height_unit: Optional[str] = None,
    height_scale: Optional[_Length] = None,
    page: int = 0,
) -> Union[Surface, Profile]:
    """Reads a map (Surface) or a line scan (Profile) in any format asperity reads.
    Raises asperity.Error (OSError) for a file that cannot be read, ValueError for a channel
    it does not have, MemoryError for a map too large."""

class Solution:
    """One solve's answer: scalars in SI units, maps as numpy arrays [y, x]."""

    @property
    def area_fraction(self) -> float:
        """Nodes with p > 0 over all nodes."""
    @property
    def plastic_fraction(self) -> float:
        """Nodes at pmax over nodes in contact (0 when elastic)."""
    @property
    def approach(self) -> float:
        """The rigid approach (m), from the highest point; given under displacement control."""
    @property
    def control(self) -> Literal["load", "approach"]:
        """What the solve held fixed."""
    @property
    def area_fraction_half(self) -> Optional[float]:
        """With check_resolution: the area fraction at half the resolution."""
    @property
    def plastic_fraction_half(self) -> Optional[float]:
        """With check_resolution: the plastic fraction at half the resolution."""
    @property
    def mean_gap(self) -> float:
        """The mean gap (m), contact points counting as 0."""
    @property
    def max_pressure(self) -> float:
        """The largest nodal pressure (Pa)."""
    @property
    def mean_pressure(self) -> float:
        """The mean nominal pressure W / (Lx Ly) (Pa)."""
    @property
    def load(self) -> float:
        """The load W (N)."""
    @property
    def pmax(self) -> Optional[float]:
        """The yield pressure (Pa); None when elastic."""
    @property
    def iterations(self) -> int:
        """Iterations done."""
    @property
    def converged(self) -> bool:
        """True when termination is "converged"."""
    @property
    def termination(self) -> Literal["converged", "iteration_limit", "load_not_met", "interrupted"]:
        """Why the iterations stopped."""
    @property
    def error(self) -> float:
        """The last relative pressure change (dimensionless)."""
    @property
    def error_history(self) -> npt.NDArray[np.float64]:
        """The relative pressure change after each iteration."""
    @property
    def residual(self) -> float:
        """The largest complementarity residual, relative to the height range."""
    @property
    def residuals(self) -> Dict[str, float]:
        """gap_on_contact, penetration_outside, opening_on_capped (relative), scale_m (m)."""
    @property
    def load_error(self) -> float:
        """sum(p) dx dy / W - 1."""
    @property
    def contact_nodes(self) -> int:
        """Nodes with p > 0."""
    @property
    def plastic_nodes(self) -> int:
        """Nodes at pmax."""
    @property
    def edge_contact_nodes(self) -> int:
        """Contact nodes on the border of a non-periodic grid."""
    @property
    def seconds(self) -> float:
        """Wall time of the solve (s)."""
    @property
    def shape(self) -> Tuple[int, int]:
        """(ny, nx)."""
    @property
    def pressure(self) -> npt.NDArray[np.float64]:
        """Nodal pressure (Pa), [y, x]."""
    @property
    def gap(self) -> npt.NDArray[np.float64]:
        """Gap (m), [y, x]: 0 on free contact nodes, negative on capped ones, NaN on holes kept out."""
    @property
    def deflection(self) -> npt.NDArray[np.float64]:
        """Elastic deflection (m), [y, x]."""
    @property
    def contact(self) -> npt.NDArray[np.bool_]:
        """p > 0, [y, x]."""
    @property
    def plastic(self) -> npt.NDArray[np.bool_]:
        """p at pmax, [y, x]."""
    def to_dict(self) -> Dict[str, Any]:
        """The scalars with their units in their names, as a case of `asperity solve --json`."""
    def stresses(
        self,
        depths: Union[str, Sequence[Union[float, str]]],
        nu: float,
        yield_strength: Optional[float] = None,
        *,
        force: bool = False,
    ) -> Dict[str, Any]:
        """The stresses below the surface at depths (m, or "auto") in the body of Poisson's ratio nu;
        MemoryError when they would not fit (force=True tries anyway)."""

class Contact:
    """The contact of a surface against a flat: set up once, solve loads one after another.
    Calls from several threads run one after another (a call waits for the solve under way)."""

    def __init__(
        self,
        surface: Surface,
        modulus: Optional[_Pressure] = None,
        pmax: Optional[_Pressure] = None,
        *,
        periodic: bool = False,
        level: Optional[_LevelName] = None,
        holes: Literal["fill", "low", "error"] = "fill",
        tol: float = 1e-8,
        max_iter: int = 5000,
        restart: Literal["never", "entry"] = "never",
        e1: Optional[_Pressure] = None,
        nu1: Optional[float] = None,
        e2: Optional[Union[_Pressure, Literal["inf", "rigid"]]] = None,
        nu2: Optional[float] = None,
        yield_strength: Optional[_Pressure] = None,
        threads: Optional[int] = None,
        warm_start: bool = True,
        force: bool = False,
        check_resolution: bool = False,
    ) -> None:
        """modulus: E* (Pa), or e1, nu1, e2, nu2; pmax (Pa) or yield_strength (Pa, pmax = 3 S);
        neither is elastic. level default: "none" for arrays, "plane" ("mean" if periodic) for
        files. threads: a pool of its own with that many threads. check_resolution: solve every
        case again on every second point (Solution.area_fraction_half, plastic_fraction_half)."""
    def solve(self, mean_pressure: Optional[_Pressure] = None, *, load: Optional[float] = None) -> Solution:
        """Solve at a mean pressure (Pa) or a load (N), warm-started; Ctrl-C raises KeyboardInterrupt."""
    def curve(
        self, mean_pressures: Optional[Sequence[_Pressure]] = None, *, loads: Optional[Sequence[float]] = None
    ) -> List[Solution]:
        """Solve each load in increasing order; solutions in the order given."""
    def solve_approach(self, approach: Union[float, str]) -> Solution:
        """Solve at a rigid approach (m, from the highest point), the load free; warm-started."""
    def approach_curve(self, approaches: Sequence[Union[float, str]]) -> List[Solution]:
        """Solve each approach in increasing order; solutions in the order given."""
    def forget(self) -> None:
        """The next solve starts afresh."""
    @property
    def modulus(self) -> float:
        """E* (Pa)."""
    @property
    def pmax(self) -> Optional[float]:
        """The yield pressure (Pa); None when elastic."""
    @property
    def periodic(self) -> bool:
        """Periodic half-space or isolated surface."""
    @property
    def level(self) -> _LevelName:
        """The levelling applied."""
    @property
    def holes(self) -> Literal["fill", "low", "error"]:
        """The hole policy."""
    @property
    def tol(self) -> float:
        """Tolerance on the relative pressure change."""
    @property
    def max_iter(self) -> int:
        """Most iterations of one solve."""
    @property
    def restart(self) -> Literal["never", "entry"]:
        """When the conjugate direction restarts."""
    @property
    def threads(self) -> Optional[int]:
        """Threads of the contact's own pool; None for the shared pool."""
    @property
    def shape(self) -> Tuple[int, int]:
        """(ny, nx)."""
    @property
    def pixel_size(self) -> Tuple[float, float]:
        """(dx, dy) (m)."""
    @property
    def size(self) -> Tuple[float, float]:
        """(Lx, Ly) (m)."""

def batch(
    manifest: _PathLike,
    out: Optional[_PathLike] = None,
    *,
    jobs: int = 0,
    shard: Optional[str] = None,
    memory_gib: Optional[float] = None,
    force: bool = False,
) -> Dict[str, Any]:
    """Runs a TOML manifest as `asperity batch`; returns cases, solved, skipped, not_converged,
    failed, failed_surfaces, maps_failed, failures [(surface, reason)], out, rows."""
