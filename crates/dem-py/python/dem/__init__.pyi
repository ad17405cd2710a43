import os
from typing import Any, Dict, Iterator, List, Mapping, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from ._errors import ConfigError as ConfigError
from ._errors import DemError as DemError
from ._errors import FileError as FileError
from ._errors import UnstableError as UnstableError

__version__: str
ANALYSIS_DEFAULTS: Dict[str, Any]

PathLike = Union[str, os.PathLike[str]]
Case = Union[PathLike, Mapping[str, Any]]
Overrides = Union[Sequence[str], Mapping[str, Any], None]
F64 = npt.NDArray[np.float64]

class Result:
    positions: F64
    """(N, 3) final positions, m."""
    radii: F64
    """(N,) radii, m."""
    velocities: F64
    """(N, 3) m/s."""
    angular_velocities: F64
    """(N, 3) rad/s."""
    materials: npt.NDArray[np.uint16]
    bounds: F64
    container: Dict[str, Any]
    @property
    def box(self) -> F64: ...
    """(2, 3): lower and upper corner of the container at the end, m."""
    stages: List[Dict[str, Any]]
    """name, steps, sim_time, wall_seconds, end_reason of each stage."""
    timeseries: Dict[str, F64]
    """time, kinetic_energy, contacts, max_overlap, plate_z, max_speed, coordination."""
    case: Dict[str, Any]
    info: Dict[str, Any]
    path: str
    analysis: Optional[Dict[str, Any]]
    snapshot_count: int
    complete: bool
    step: int
    time: float
    def __init__(self, raw: Dict[str, Any]) -> None: ...
    @property
    def name(self) -> str: ...
    def snapshot(self, i: int) -> Dict[str, Any]: ...
    def __len__(self) -> int: ...

def run(
    case: Case,
    overrides: Overrides = None,
    progress: bool = False,
    threads: Optional[int] = None,
    output: Optional[PathLike] = None,
) -> Result: ...
def load(path: PathLike) -> Result: ...
def check(case: Case, overrides: Overrides = None) -> Dict[str, Any]: ...
def analyze(
    positions: Union[Result, npt.ArrayLike],
    radii: Optional[npt.ArrayLike] = None,
    bounds: Optional[npt.ArrayLike] = None,
    cn_cutoff: Optional[float] = None,
    grid: Optional[Tuple[int, int, int]] = None,
    rdf_max: Optional[float] = None,
    rdf_bins: Optional[int] = None,
    container: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]: ...
def resume(checkpoint: PathLike, progress: bool = False, threads: Optional[int] = None) -> Result: ...

class Job:
    case: Optional[Case]
    overrides: Overrides
    toml: Optional[str]
    source: Optional[str]
    dir: Optional[PathLike]
    def __init__(
        self,
        case: Optional[Case] = None,
        overrides: Overrides = None,
        toml: Optional[str] = None,
        source: Optional[str] = None,
        dir: Optional[PathLike] = None,
    ) -> None: ...

class Finished(NamedTuple):
    name: str
    result: Optional[Result]
    how: str
    """"kept", "ran", "resumed" or "failed"."""
    error: Optional[BaseException]

class Sweep(Iterator[Finished]):
    def __iter__(self) -> Sweep: ...
    def __next__(self) -> Finished: ...
    def close(self) -> None: ...
    def __enter__(self) -> Sweep: ...
    def __exit__(self, *exc: Any) -> None: ...

def sweep(
    cases: Union[Mapping[str, Union[Case, Job]], Sequence[Union[Case, Job]]],
    out: PathLike,
    client: Optional[Any] = None,
    overrides: Overrides = None,
    *,
    threads: int = 1,
    retries: int = 1,
    allowed_failures: int = 3,
    n_workers: Optional[int] = None,
) -> Sweep: ...
def study_paper(
    out: PathLike,
    client: Optional[Any] = None,
    laws: Optional[Sequence[str]] = None,
    protocols: Optional[Sequence[str]] = None,
    overrides: Overrides = None,
    *,
    scale: str = "full",
    fast: bool = False,
    cases: Optional[PathLike] = None,
    references: Optional[PathLike] = None,
    n_workers: Optional[int] = None,
    cli: Optional[PathLike] = None,
) -> str: ...
