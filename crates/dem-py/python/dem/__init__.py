"""DEM packing of spherical powders: run cases, load results, analyse packings.

>>> import dem
>>> r = dem.run("cases/quick/hertz_gp1.toml", overrides={"particles.count": 60})
>>> r.analysis["porosity"]
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _dem
from ._errors import ConfigError, DemError, FileError, UnstableError

__all__ = [
    "run",
    "load",
    "analyze",
    "check",
    "Result",
    "DemError",
    "ConfigError",
    "UnstableError",
    "FileError",
    "ANALYSIS_DEFAULTS",
    "__version__",
]

__version__: str = _dem.__version__
#: The analysis options ``analyze`` (and ``dem analyze``) use when not given: the engine's.
ANALYSIS_DEFAULTS: Dict[str, Any] = dict(_dem.ANALYSIS_DEFAULTS)

PathLike = Union[str, "os.PathLike[str]"]
Case = Union[PathLike, Mapping[str, Any]]
Overrides = Union[Sequence[str], Mapping[str, Any], None]


def _toml_literal(key: str, value: Any) -> str:
    """A value of an override dict as the TOML text of ``--set key=value``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, str, list, tuple)) and not isinstance(value, bool):
        # JSON numbers, strings (with escapes) and arrays of them are valid TOML values.
        try:
            return json.dumps(value, allow_nan=False)
        except ValueError:
            pass
    raise ConfigError(f"--set {key}: cannot write {value!r} as a TOML value")


def _overrides(overrides: Overrides) -> List[str]:
    if overrides is None:
        return []
    if isinstance(overrides, str):
        raise ConfigError("overrides: expected a list of 'key.path=value' strings or a dict, got a string")
    if isinstance(overrides, Mapping):
        return [f"{k}={_toml_literal(str(k), v)}" for k, v in overrides.items()]
    out = list(overrides)
    for o in out:
        if not isinstance(o, str):
            raise ConfigError(f"overrides: expected 'key.path=value' strings, got {o!r}")
    return out


def _case_args(case: Case) -> Dict[str, Any]:
    if isinstance(case, Mapping):
        try:
            text = json.dumps(case, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise ConfigError(f"<dict>: not a case table: {e}") from None
        return {"json": text}
    if isinstance(case, (str, os.PathLike)):
        return {"path": os.fspath(case)}
    raise ConfigError(f"case: expected a path to a TOML file or a dict, got {type(case).__name__}")


class Result:
    """A run's result file: final state, stages, time series, case and analysis.

    Made by :func:`run` and :func:`load`. Arrays are float64, C-contiguous, in SI units.
    """

    positions: np.ndarray
    radii: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    materials: np.ndarray
    bounds: np.ndarray
    container: Dict[str, Any]
    stages: List[Dict[str, Any]]
    timeseries: Dict[str, np.ndarray]
    case: Dict[str, Any]
    info: Dict[str, Any]
    path: str
    analysis: Optional[Dict[str, Any]]
    snapshot_count: int
    complete: bool
    step: int
    time: float

    def __init__(self, raw: Dict[str, Any]) -> None:
        self.path = os.fspath(raw["path"])
        for k in ("positions", "radii", "velocities", "angular_velocities", "materials", "bounds"):
            setattr(self, k, raw[k])
        # The container's kind ("box", "cylinder", "mesh") and dimensions; ``bounds`` stays
        # its bounding box. The side wall itself (JSON) goes to :func:`analyze`.
        self.container = json.loads(raw["container_json"])
        self._shape_json: Optional[str] = raw["shape_json"]
        self.stages = raw["stages"]
        self.timeseries = raw["timeseries"]
        self.info = raw["info"]
        self.case = json.loads(raw["case_json"]) if raw["case_json"] else {}
        self.analysis = raw["analysis"]
        self.snapshot_count = raw["snapshot_count"]
        self.complete = raw["complete"]
        self.step = raw["step"]
        self.time = raw["time"]

    @property
    def name(self) -> str:
        """The case name."""
        return str(self.case.get("name") or os.path.splitext(os.path.basename(self.path))[0])

    def snapshot(self, i: int) -> Dict[str, Any]:
        """Snapshot ``i`` (0-based; negative counts from the end) as a dict of arrays
        (positions, radii, velocities, angular_velocities, materials, bounds) and step, time, stage."""
        if i < 0:
            i += self.snapshot_count
        if not 0 <= i < self.snapshot_count:
            raise IndexError(f"snapshot {i} out of range: {self.path} has {self.snapshot_count} snapshot(s)")
        return _dem.snapshot(self.path, i)

    @property
    def box(self) -> np.ndarray:
        """The container's corners: the former name of :attr:`bounds`."""
        import warnings

        warnings.warn("Result.box is now Result.bounds (the HDF5 name)", DeprecationWarning, stacklevel=2)
        return self.bounds

    def __len__(self) -> int:
        return int(self.radii.shape[0])

    def __repr__(self) -> str:
        stages = ", ".join(s["name"] for s in self.stages) or "none"
        wall = sum(s["wall_seconds"] for s in self.stages)
        por = f", porosity {self.analysis['porosity']:.4f}" if self.analysis else ""
        state = "" if self.complete else ", UNFINISHED"
        return (
            f"<dem.Result {self.name!r}: {len(self)} particles, t = {self.time:.4g} s, "
            f"stages [{stages}], {wall:.2f} s wall{por}{state}, path {self.path!r}>"
        )


def run(
    case: Case,
    overrides: Overrides = None,
    progress: bool = False,
    threads: Optional[int] = None,
    output: Optional[PathLike] = None,
) -> Result:
    """Run a case end to end (simulate, write the HDF5 result, analyse) and load its result.

    ``case`` is a path to a TOML case or a dict of the same shape (its relative paths resolve
    against the current folder). ``overrides`` are ``--set`` strings (``"a.b=value"``) or a
    dict ``{"a.b": value}``. ``output`` defaults to ``out/<name>.h5``. The GIL is released
    while running; Ctrl-C raises ``KeyboardInterrupt`` and leaves what was written in
    ``<output>.partial``. ``progress=True`` prints a line per stage to ``sys.stderr``.
    """
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise ConfigError(f"threads: must be a whole number >= 1, got {threads!r}")
    path = _dem.run(
        overrides=_overrides(overrides),
        progress=bool(progress),
        threads=threads,
        output=None if output is None else os.fspath(output),
        **_case_args(case),
    )
    return load(path)


def load(path: PathLike) -> Result:
    """Load a result file written by ``dem run`` or :func:`run` (an unfinished ``.partial``
    file gives its last snapshot, with ``complete`` False)."""
    return Result(_dem.load(os.fspath(path)))


def check(case: Case, overrides: Overrides = None) -> Dict[str, Any]:
    """Validate a case and return its derived figures, as ``dem check --json``."""
    out: Dict[str, Any] = json.loads(_dem.check(overrides=_overrides(overrides), **_case_args(case)))
    return out


def _array(name: str, value: Any) -> np.ndarray:
    try:
        return np.ascontiguousarray(np.asarray(value, dtype=np.float64))
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{name}: not an array of numbers: {e}") from None


def analyze(
    positions: Any,
    radii: Any = None,
    bounds: Any = None,
    cn_cutoff: Optional[float] = None,
    grid: Optional[Tuple[int, int, int]] = None,
    rdf_max: Optional[float] = None,
    rdf_bins: Optional[int] = None,
    container: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]:
    """Analyse a packing: porosity (global and per cell), coordination, RDF.

    ``positions`` (N, 3), ``radii`` (N,) and ``bounds`` (2, 3: lower and upper corner), in any
    consistent unit; or a :class:`Result` as the first argument (its final state). Options
    left ``None`` take the engine's defaults, :data:`ANALYSIS_DEFAULTS` (CN cutoff 1.01 of
    r_i + r_j, a 10 x 10 x 14 grid, the RDF to 3 diameters in 300 bins). Returns the keys of
    ``dem analyze --json`` with arrays as numpy arrays: ``porosity_cells`` (nx, ny, nz),
    ``porosity_cells_mid`` and ``cn_map_*`` (nx, ny; NaN for empty cells), ``rdf_r``,
    ``rdf_g``, ``cn_histogram``. A Result in a cylinder or mesh is analysed inside its side
    wall; with arrays, ``container={"kind": "cylinder", "center": [x, y], "radius": R}``
    does the same for a cylinder (``bounds`` its bounding box, floor to top; cells wholly
    outside have a NaN porosity).
    """
    shape: Optional[str] = None
    if container is not None:
        if not isinstance(container, dict) or container.get("kind") != "cylinder":
            raise ConfigError(f"container: expected {{'kind': 'cylinder', 'center': [x, y], 'radius': R}}, got {container!r}")
        shape = json.dumps({k: container[k] for k in ("kind", "center", "radius") if k in container})
    if isinstance(positions, Result):
        if radii is not None or bounds is not None or container is not None:
            raise ConfigError("analyze: give either a Result or positions, radii and bounds")
        shape = positions._shape_json
        positions, radii, bounds = positions.positions, positions.radii, positions.bounds
    if radii is None or bounds is None:
        raise ConfigError("analyze: radii and bounds are required with positions")
    g = None
    if grid is not None:
        try:
            g = tuple(int(x) for x in grid)
        except (TypeError, ValueError):
            raise ConfigError(f"grid: expected three whole numbers (nx, ny, nz), got {grid!r}") from None
        if len(g) != 3 or min(g) < 1:
            raise ConfigError(f"grid: expected three whole numbers >= 1 (nx, ny, nz), got {grid!r}")
    if rdf_bins is not None and int(rdf_bins) < 1:
        raise ConfigError(f"rdf_bins: must be at least 1, got {rdf_bins!r}")
    report: Dict[str, Any] = _dem.analyze(
        _array("positions", positions),
        _array("radii", radii),
        _array("bounds", bounds),
        cn_cutoff=None if cn_cutoff is None else float(cn_cutoff),
        grid=g,
        rdf_max=None if rdf_max is None else float(rdf_max),
        rdf_bins=None if rdf_bins is None else int(rdf_bins),
        shape=shape,
    )
    return report


from .sweep import Finished, Job, Sweep, resume, study_paper, sweep  # noqa: E305,E402,F401
