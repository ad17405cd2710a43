import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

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
    box: F64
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
    box: Optional[npt.ArrayLike] = None,
    cn_cutoff: Optional[float] = None,
    grid: Optional[Tuple[int, int, int]] = None,
    rdf_max: Optional[float] = None,
    rdf_bins: Optional[int] = None,
) -> Dict[str, Any]: ...
