"""Bad input raises dem.ConfigError (a ValueError) with the core's message; never a panic."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict

import numpy as np
import pytest

import dem
from conftest import QUICK, ROOT

BAD = sorted((ROOT / "cases" / "bad").glob("*.toml"))


def test_exception_tree() -> None:
    assert issubclass(dem.ConfigError, dem.DemError) and issubclass(dem.ConfigError, ValueError)
    assert issubclass(dem.UnstableError, dem.DemError) and issubclass(dem.UnstableError, RuntimeError)
    assert issubclass(dem.FileError, dem.DemError) and issubclass(dem.FileError, OSError)
    assert issubclass(dem.DemError, Exception)


@pytest.mark.parametrize("case", BAD, ids=[p.stem for p in BAD])
def test_bad_case_corpus(case: Path) -> None:
    expected = case.with_suffix(".expected").read_text().strip()
    with pytest.raises(dem.ConfigError) as e:
        dem.check(case)
    assert expected in str(e.value)


def _case() -> Dict[str, Any]:
    import tomllib

    return tomllib.loads(QUICK.read_text())


def test_bad_dict_case() -> None:
    pytest.importorskip("tomllib")
    case = _case()
    case["particles"]["colour"] = "red"
    with pytest.raises(dem.ConfigError, match=r"<dict>: particles.colour: unknown field `colour`"):
        dem.run(case)
    case = _case()
    case["material"]["poisson_ratio"] = "high"
    with pytest.raises(dem.ConfigError, match=r"material.poisson_ratio"):
        dem.check(case)
    case = _case()
    case["material"]["density"] = None
    with pytest.raises(dem.ConfigError, match=r"<dict>"):
        dem.check(case)
    with pytest.raises(dem.ConfigError, match=r"case: expected a path"):
        dem.run(42)  # type: ignore[arg-type]


def test_bad_overrides_and_options(tmp_path: Path) -> None:
    with pytest.raises(dem.ConfigError, match=r"unknown field `nope`"):
        dem.check(QUICK, ["material.nope=1"])
    with pytest.raises(dem.ConfigError, match=r"--set material: expected key.path=value"):
        dem.check(QUICK, ["material"])
    with pytest.raises(dem.ConfigError, match=r"particles.count"):
        dem.check(QUICK, {"particles.count": -5})
    with pytest.raises(dem.ConfigError, match=r"threads"):
        dem.run(QUICK, threads=0, output=tmp_path / "x.h5")
    with pytest.raises(dem.ConfigError, match=r"cannot read the case file"):
        dem.run(tmp_path / "missing.toml")


def test_load_errors(tmp_path: Path) -> None:
    with pytest.raises(dem.FileError, match=r"missing.h5"):
        dem.load(tmp_path / "missing.h5")
    (tmp_path / "junk.h5").write_text("not hdf5")
    with pytest.raises(OSError):
        dem.load(tmp_path / "junk.h5")


POS = np.random.default_rng(0).uniform(0.1, 0.9, (20, 3))
RAD = np.full(20, 0.05)
BOX = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])


@pytest.mark.parametrize(
    "args, message",
    [
        ((POS[:, :2], RAD, BOX), r"positions: expected an array of shape \(N, 3\), got shape \(20, 2\)"),
        ((POS, RAD[:19], BOX), r"length mismatch: `positions` has 20 entries but `radii` has 19"),
        ((POS, RAD.reshape(4, 5), BOX), r"radii: expected an array of shape \(N\)"),
        ((POS, RAD, BOX[0]), r"bounds: expected an array of shape \(2, 3\), got shape \(3\)"),
        ((np.where(np.arange(60).reshape(20, 3) == 7, np.nan, POS), RAD, BOX), r"`positions` \(entry 2\) is not finite"),
        ((POS, -RAD, BOX), r"`radii` \(entry 0\) must be > 0"),
        ((POS, RAD, BOX[::-1]), r"`container` is empty on axis 0"),
        ((POS, RAD, [[0, 0, 0], [1, 1, np.inf]]), r"bounds: corners must be finite"),
        ((POS, ["a"] * 20, BOX), r"radii: not an array of numbers"),
    ],
)
def test_bad_arrays(args: Any, message: str) -> None:
    with pytest.raises(dem.ConfigError, match=message):
        dem.analyze(*args)


def test_bad_analysis_options() -> None:
    with pytest.raises(dem.ConfigError, match=r"cn_cutoff"):
        dem.analyze(POS, RAD, BOX, cn_cutoff=-1.0)
    with pytest.raises(dem.ConfigError, match=r"grid"):
        dem.analyze(POS, RAD, BOX, grid=(10, 0, 3))
    with pytest.raises(dem.ConfigError, match=r"grid"):
        dem.analyze(POS, RAD, BOX, grid=(10, 3))  # type: ignore[arg-type]
    with pytest.raises(dem.ConfigError, match=r"rdf_max"):
        dem.analyze(POS, RAD, BOX, rdf_max=float("nan"))
