"""``dem.resume``: continue a stopped run from its checkpoint, as ``dem run --resume``."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Optional

from . import _dem
from ._errors import ConfigError

if TYPE_CHECKING:
    from . import PathLike, Result


def resume(checkpoint: "PathLike", progress: bool = False, threads: Optional[int] = None) -> "Result":
    """Continue the run of ``checkpoint`` (``OUT.h5.checkpoint``: written every
    ``output.checkpoint_interval`` and on Ctrl-C) into its result file ``OUT.h5`` and load
    that. The final state is bit-identical to that of a run never stopped, whatever
    ``threads``; snapshots already in ``OUT.h5.partial`` are kept."""
    from . import load

    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise ConfigError(f"threads: must be a whole number >= 1, got {threads!r}")
    return load(_dem.resume(os.fspath(checkpoint), progress=bool(progress), threads=threads))
