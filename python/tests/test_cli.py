"""The CLI and Python write and read the same results: bit-identical final states, and
dem.analyze equals `dem analyze --json` on the same file."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import dem
from conftest import FAST, QUICK


@pytest.fixture(scope="module")
def cli_result(cli: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "cli.h5"
    sets = sum((["--set", o] for o in FAST), [])
    subprocess.run([cli, "run", QUICK, "-o", out, "--quiet", "--threads", "1", *sets], check=True, capture_output=True)
    return out


def test_cli_and_python_results_are_identical(quick_result: dem.Result, cli_result: Path) -> None:
    c = dem.load(cli_result)
    p = quick_result
    for k in ("positions", "radii", "velocities", "angular_velocities", "materials", "bounds"):
        assert np.array_equal(getattr(c, k), getattr(p, k)), k
    for k in p.timeseries:
        assert np.array_equal(c.timeseries[k], p.timeseries[k]), k
    strip = lambda st: [{k: v for k, v in s.items() if k != "wall_seconds"} for s in st]  # noqa: E731
    assert strip(c.stages) == strip(p.stages)
    assert c.case == p.case
    assert c.snapshot_count == p.snapshot_count
    assert np.array_equal(c.snapshot(1)["positions"], p.snapshot(1)["positions"])


def _same(a: Any, b: Any) -> bool:
    """JSON value `b` (null for NaN) equals `a` (numpy arrays allowed), exactly."""
    if isinstance(a, np.ndarray):
        bb = np.array(json.loads(json.dumps(b).replace("null", "NaN")), dtype=np.float64)
        return a.shape == bb.shape and np.array_equal(a.astype(np.float64), bb, equal_nan=True)
    return bool(a == b)


def test_analyze_equals_cli_json(cli: Path, cli_result: Path, tmp_path: Path) -> None:
    f = tmp_path / "a.h5"
    shutil.copy(cli_result, f)
    opts = dict(cn_cutoff=1.05, grid=(3, 3, 4), rdf_max=2.5, rdf_bins=50)
    out = subprocess.run(
        [cli, "analyze", f, "--json", "--cn-cutoff", "1.05", "--grid", "3,3,4", "--rdf-max", "2.5", "--rdf-bins", "50"],
        check=True, capture_output=True, text=True,
    )
    want = json.loads(out.stdout)
    got = dem.analyze(dem.load(f), **opts)  # type: ignore[arg-type]
    assert set(got) == set(want)
    for k in want:
        assert _same(got[k], want[k]), k
    assert got["porosity_cells"].shape == (3, 3, 4)
    assert got["cn_map_mid"].shape == (3, 3) and got["rdf_r"].shape == (50,)
    # The stored analysis (written by `dem analyze`) loads the same.
    stored = dem.load(f).analysis
    assert stored is not None and all(_same(stored[k], want[k]) for k in want)


def test_analysis_defaults_are_the_engines(cli: Path, cli_result: Path, tmp_path: Path) -> None:
    """dem.analyze without options, `dem analyze` without flags and the analysis a run
    stores use one set of defaults: the engine's, which ANALYSIS_DEFAULTS shows."""
    f = tmp_path / "d.h5"
    shutil.copy(cli_result, f)
    ran = dem.load(f).analysis
    out = subprocess.run([cli, "analyze", f, "--json"], check=True, capture_output=True, text=True)
    want = json.loads(out.stdout)
    got = dem.analyze(dem.load(f))
    assert ran is not None
    for k in want:
        assert _same(got[k], want[k]) and _same(ran[k], want[k]), k
    d = dem.ANALYSIS_DEFAULTS
    assert got["porosity_cells"].shape == tuple(d["grid"]) and got["rdf_r"].shape == (d["rdf_bins"],)
    help_text = subprocess.run([cli, "analyze", "--help"], check=True, capture_output=True, text=True).stdout
    for flag, v in [("cn-cutoff", d["cn_cutoff"]), ("grid", ",".join(map(str, d["grid"]))), ("rdf-bins", d["rdf_bins"])]:
        assert f"--{flag}" in help_text and f"[default: {v}]" in help_text, flag
