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
    "__version__",
]

__version__: str = _dem.__version__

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


def _float_array(values: Any, shape: Optional[Tuple[int, ...]] = None) -> np.ndarray:
    """JSON numbers (null = NaN) as a float64 array."""
    a = np.array([np.nan if v is None else v for v in _flatten(values)], dtype=np.float64)
    return a.reshape(shape) if shape is not None else a


def _flatten(values: Any) -> List[Any]:
    if isinstance(values, list):
        return [x for v in values for x in _flatten(v)]
    return [values]


def _shape(values: Any) -> Tuple[int, ...]:
    s: List[int] = []
    while isinstance(values, list):
        s.append(len(values))
        values = values[0] if values else None
    return tuple(s)


_ARRAY_KEYS = ("porosity_cells", "porosity_cells_mid", "cn_map_mid", "cn_map_column", "rdf_r", "rdf_g")


def _report(text: str) -> Dict[str, Any]:
    """The JSON of an analysis report with its arrays as numpy arrays."""
    d: Dict[str, Any] = json.loads(text)
    for k in _ARRAY_KEYS:
        if k in d:
            d[k] = _float_array(d[k], _shape(d[k]))
    if "cn_histogram" in d:
        d["cn_histogram"] = np.array(d["cn_histogram"], dtype=np.int64)
    return d


class Result:
    """A run's result file: final state, stages, time series, case and analysis.

    Made by :func:`run` and :func:`load`. Arrays are float64, C-contiguous, in SI units.
    """

    positions: np.ndarray
    radii: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    materials: np.ndarray
    box: np.ndarray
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
        for k in ("positions", "radii", "velocities", "angular_velocities", "materials", "box"):
            setattr(self, k, raw[k])
        self.stages = raw["stages"]
        self.timeseries = raw["timeseries"]
        self.info = raw["info"]
        self.case = json.loads(raw["case_json"]) if raw["case_json"] else {}
        self.analysis = _report(raw["analysis_json"]) if raw["analysis_json"] else None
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
        (positions, radii, velocities, angular_velocities, materials, box) and step, time, stage."""
        if i < 0:
            i += self.snapshot_count
        if not 0 <= i < self.snapshot_count:
            raise IndexError(f"snapshot {i} out of range: {self.path} has {self.snapshot_count} snapshot(s)")
        return _dem.snapshot(self.path, i)

    def __len__(self) -> int:
        return int(self.radii.shape[0])

    def __repr__(self) -> str:
        stages = ", ".join(s["name"] for s in self.stages) or "none"
        wall = sum(s["wall_s"] for s in self.stages)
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
    box: Any = None,
    cn_cutoff: float = 1.01,
    grid: Tuple[int, int, int] = (10, 10, 14),
    rdf_max: float = 3.0,
    rdf_bins: int = 300,
) -> Dict[str, Any]:
    """Analyse a packing: porosity (global and per cell), coordination, RDF.

    ``positions`` (N, 3), ``radii`` (N,) and ``box`` (2, 3: lower and upper corner), in any
    consistent unit; or a :class:`Result` as the first argument (its final state). Returns
    the keys of ``dem analyze --json`` with arrays as numpy arrays: ``porosity_cells``
    (nx, ny, nz), ``porosity_cells_mid`` and ``cn_map_*`` (nx, ny; NaN for empty cells),
    ``rdf_r``, ``rdf_g``, ``cn_histogram``.
    """
    if isinstance(positions, Result):
        if radii is not None or box is not None:
            raise ConfigError("analyze: give either a Result or positions, radii and box")
        positions, radii, box = positions.positions, positions.radii, positions.box
    if radii is None or box is None:
        raise ConfigError("analyze: radii and box are required with positions")
    try:
        g = tuple(int(x) for x in grid)
    except (TypeError, ValueError):
        raise ConfigError(f"grid: expected three whole numbers (nx, ny, nz), got {grid!r}") from None
    if len(g) != 3 or min(g) < 1:
        raise ConfigError(f"grid: expected three whole numbers >= 1 (nx, ny, nz), got {grid!r}")
    if int(rdf_bins) < 1:
        raise ConfigError(f"rdf_bins: must be at least 1, got {rdf_bins!r}")
    text = _dem.analyze(
        _array("positions", positions),
        _array("radii", radii),
        _array("box", box),
        cn_cutoff=float(cn_cutoff),
        grid=g,
        rdf_max=float(rdf_max),
        rdf_bins=int(rdf_bins),
    )
    return _report(text)
from .sweep import Finished, Job, Sweep, resume, study_paper, sweep  # noqa: E305,E402,F401
