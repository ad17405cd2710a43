"""Shared fixtures: the repository, a quick case run once from Python, the `dem` CLI."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import List

import pytest

import dem

ROOT = Path(__file__).resolve().parents[2]
QUICK = ROOT / "cases" / "quick" / "hertz_gp1.toml"
# About half a second of wall time: 60 particles, 3 ms simulated, a snapshot every 1 ms.
FAST: List[str] = ["protocol.t_end=0.003", "particles.count=60", "output.snapshot_interval=0.001"]


@pytest.fixture(scope="session")
def quick_result(tmp_path_factory: pytest.TempPathFactory) -> dem.Result:
    out = tmp_path_factory.mktemp("py") / "quick.h5"
    return dem.run(QUICK, overrides=FAST, threads=2, output=out)


def _cli_candidates() -> List[Path]:
    dirs = [os.environ.get("CARGO_TARGET_DIR"), str(ROOT / "target")]
    return [Path(d) / p / "dem" for d in dirs if d for p in ("release", "debug")]


@pytest.fixture(scope="session")
def cli() -> Path:
    """The `dem` command line: $DEM_CLI, else built by cargo (release) into the target dir."""
    if os.environ.get("DEM_CLI"):
        return Path(os.environ["DEM_CLI"])
    found = [p for p in _cli_candidates() if p.exists()]
    if found:
        return found[0]
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.skip("no `dem` CLI (set DEM_CLI) and no cargo to build it")
    subprocess.run([cargo, "build", "--release", "-q", "-p", "dem-cli"], cwd=ROOT, check=True)
    return next(p for p in _cli_candidates() if p.exists())
