"""The native part of ``dem`` (use the ``dem`` functions instead)."""

from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str
ANALYSIS_DEFAULTS: Dict[str, Any]

def run(
    path: Optional[str] = None,
    json: Optional[str] = None,
    overrides: List[str] = ...,
    progress: bool = False,
    threads: Optional[int] = None,
    output: Optional[str] = None,
) -> str: ...
def run_job(
    path: Optional[str] = None,
    json: Optional[str] = None,
    toml: Optional[str] = None,
    source: Optional[str] = None,
    dir: Optional[str] = None,
    overrides: List[str] = ...,
    progress: bool = False,
    threads: Optional[int] = None,
    output: Optional[str] = None,
) -> Tuple[str, str]: ...
def resume(checkpoint: str, progress: bool = False, threads: Optional[int] = None) -> str: ...
def check(path: Optional[str] = None, json: Optional[str] = None, overrides: List[str] = ...) -> str: ...
def load(path: str) -> Dict[str, Any]: ...
def snapshot(path: str, i: int) -> Dict[str, Any]: ...
def analyze(
    positions: npt.NDArray[np.float64],
    radii: npt.NDArray[np.float64],
    bounds: npt.NDArray[np.float64],
    cn_cutoff: Optional[float] = None,
    grid: Optional[Tuple[int, int, int]] = None,
    rdf_max: Optional[float] = None,
    rdf_bins: Optional[int] = None,
    shape: Optional[str] = None,
) -> Dict[str, Any]: ...
