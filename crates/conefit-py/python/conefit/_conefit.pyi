"""Type stubs of the extension module conefit._conefit (re-exported by the package conefit)."""

import os
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
DEFAULT_TOLERANCE: float

PathLike = Union[str, "os.PathLike[str]"]
ProgressCallback = Callable[[str, int, int], Any]
Check = Union[None, bool, PathLike, Sequence[PathLike]]

class Error(Exception):
    """What conefit refuses: a surface it cannot prepare, a check surface it cannot build, an output it cannot write."""

class ReadError(Error):
    """A file that cannot be read or parsed; the message is "FILE:LINE: what"."""

    path: str
    line: Optional[int]
    byte: Optional[int]
    reason: str

class Surface:
    """A surface prepared for fitting: welded, oriented, scaled, with its search tree and curvature."""

    @staticmethod
    def open(
        path: PathLike,
        flip: bool = False,
        faces: Optional[Sequence[int]] = None,
        chord: Optional[float] = None,
        units: Optional[str] = None,
    ) -> "Surface":
        """Reads a mesh (STL, OBJ, PLY) or a CAD model (IGES, STEP: its B-spline faces, or `faces`)."""
    @staticmethod
    def from_arrays(
        vertices: npt.ArrayLike, triangles: npt.ArrayLike, flip: bool = False, units: Optional[str] = None
    ) -> "Surface":
        """A surface from an (n, 3) array of positions and an (m, 3) array of vertex indices (model units)."""
    def info(self) -> Dict[str, Any]:
        """What `conefit info --json` prints: size, topology, bounding box, area, curvature, faces."""
    def mesh(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
        """The prepared mesh in model units: vertices (n, 3) float64 and triangles (m, 3) int64."""
    @property
    def path(self) -> Optional[str]: ...
    @property
    def triangles(self) -> int: ...
    @property
    def size(self) -> float:
        """The longest side of the bounding box, model units (what normalized lengths are relative to)."""
    @property
    def units(self) -> str:
        """The model's length unit: "mm", "cm", "m", "inch", "ft" or "unknown"."""
    @property
    def warnings(self) -> List[str]: ...

class Tool:
    """A conical tool: the paper's (L, c, w) or a tapered mill's radii, with an optional shank and holder."""

    def __init__(
        self,
        *,
        length: float,
        slope: float,
        width: float,
        shank: Optional[Tuple[float, float]] = None,
        holder: Optional[Tuple[float, float]] = None,
    ) -> None: ...
    @staticmethod
    def from_radii(
        r1: float,
        r2: float,
        length: float,
        shank: Optional[Tuple[float, float]] = None,
        holder: Optional[Tuple[float, float]] = None,
    ) -> "Tool": ...
    @property
    def length(self) -> float: ...
    @property
    def slope(self) -> float: ...
    @property
    def width(self) -> float: ...
    @property
    def r1(self) -> float: ...
    @property
    def r2(self) -> float: ...
    @property
    def shank(self) -> Optional[Tuple[float, float]]: ...
    @property
    def holder(self) -> Optional[Tuple[float, float]]: ...

class Patch:
    """One patch of a fit, model units (its report.json entry)."""

    id: int
    selected: bool
    area_fraction: float
    max_error: float
    min_error: float
    within_tolerance: bool
    collision_free: Optional[bool]
    clearance: Optional[float]
    limited_by: List[str]
    @property
    def axis(self) -> npt.NDArray[np.float64]:
        """The tool axis at increasing times, (n, 6): p (x, y, z) then q (x, y, z)."""

class Fit:
    """A finished fit, in model units."""

    @property
    def coverage(self) -> float: ...
    @property
    def selected_coverage(self) -> float: ...
    @property
    def tolerance(self) -> float: ...
    @property
    def tool(self) -> Tool: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def input(self) -> str: ...
    @property
    def patches(self) -> List[Patch]: ...
    @property
    def selected(self) -> List[int]: ...
    def report(self) -> Dict[str, Any]:
        """report.json as a dict."""
    def write(self, dir: PathLike) -> List[str]:
        """Writes every output `conefit fit -o DIR` writes; returns the paths."""

class Sweep:
    """The result of a sweep over tools."""

    @property
    def best(self) -> Optional[str]: ...
    @property
    def plan(self) -> List[Tuple[str, float]]: ...
    @property
    def plan_coverage(self) -> float: ...
    @property
    def fits(self) -> Dict[str, Fit]: ...
    @property
    def warnings(self) -> List[str]: ...
    def report(self) -> Dict[str, Any]:
        """sweep.json as a dict."""
    def write(self, dir: PathLike) -> List[str]:
        """Writes sweep.json, sweep.html and the outputs of the best tool and the plan's."""

def default_params() -> Dict[str, Any]:
    """Table 1's parameters with their defaults (the names `params=` takes)."""

def fit(
    surface: Surface,
    tool: Tool,
    tolerance: Optional[float] = None,
    params: Optional[Dict[str, Any]] = None,
    check: Check = None,
    normalized: bool = False,
    progress: Optional[ProgressCallback] = None,
    clearance: Optional[float] = None,
) -> Fit:
    """Fits conical envelopes of `tool` to `surface` (the paper's Sec. 4-5)."""

def sweep(
    surface: Surface,
    tools: Union[None, PathLike, Dict[str, Tool], Sequence[Tool]] = None,
    grid: Optional[str] = None,
    tolerance: Optional[float] = None,
    params: Optional[Dict[str, Any]] = None,
    check: Check = None,
    normalized: bool = False,
    shank: Optional[Tuple[float, float]] = None,
    holder: Optional[Tuple[float, float]] = None,
    progress: Optional[ProgressCallback] = None,
    clearance: Optional[float] = None,
) -> Sweep:
    """Fits every tool of a catalogue (or a grid of (L, c, w)) to `surface`: best tool, plan, fits."""
