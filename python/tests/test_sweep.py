"""Sweeps on Dask: a cluster of two worker processes on this machine runs small sweeps; a
worker killed mid-run is survived (its run continues from its checkpoint elsewhere, to the
same final state as an undisturbed sweep), finished runs are kept, and the CLI's studies
with --scheduler report what they report without."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Dict, Iterator, List

import numpy as np
import pytest

import dem
from conftest import QUICK, ROOT

distributed = pytest.importorskip("distributed")

# 60 particles, 10 ms simulated: a quarter of a second of wall time per run; the victim
# grows 3x slower to its end (~2.5 s) and checkpoints every 2 ms simulated, so a kill lands
# mid-run after a checkpoint.
SMALL = {"particles.count": 60, "protocol.t_end": 0.01}
VICTIM = {"protocol.t_end": 0.08, "protocol.growth_time_constant": 6e-3, "output.checkpoint_interval": 0.002}
STATE = ("positions", "radii", "velocities", "angular_velocities", "bounds")


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    cluster = distributed.LocalCluster(
        processes=True, n_workers=2, threads_per_worker=1, dashboard_address=None
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def _cases() -> Dict[str, dem.Job]:
    cases = {f"seed{s}": dem.Job(QUICK, overrides={"seed": s}) for s in (1, 2)}
    cases["victim"] = dem.Job(QUICK, overrides=VICTIM)
    return cases


def _executing(dask_worker: Any) -> Any:
    return os.getpid(), [str(ts.key) for ts in dask_worker.state.executing]


def test_a_killed_worker_is_survived_and_finished_runs_are_kept(client: Any, tmp_path: Path) -> None:
    calm = {f.name: f for f in dem.sweep(_cases(), tmp_path / "calm", client=client, overrides=SMALL)}
    assert {n: f.how for n, f in calm.items()} == {"seed1": "ran", "seed2": "ran", "victim": "ran"}
    out = tmp_path / "killed"
    runs = dem.sweep(_cases(), out, client=client, overrides=SMALL)
    cp = out / "victim.h5.checkpoint"
    t0 = time.monotonic()
    while not cp.exists() and time.monotonic() - t0 < 30:
        time.sleep(0.01)
    assert cp.exists() and not (out / "victim.h5").exists(), "the victim must be killed mid-run"
    # The worker process running the victim, by the key of its task.
    on = client.run(_executing)
    pids = [pid for pid, keys in on.values() if any(k.startswith("dem-run-victim-") for k in keys)]
    assert len(pids) == 1, on
    os.kill(pids[0], signal.SIGKILL)
    done = {f.name: f for f in runs}
    assert all(f.error is None for f in done.values()), done
    assert done["victim"].how == "resumed", "the victim continued from its checkpoint on another worker"
    for name, f in done.items():
        a, b = f.result, calm[name].result
        assert a is not None and b is not None
        for k in STATE:
            assert np.array_equal(getattr(a, k), getattr(b, k)), f"{name}: {k}"
        for k in b.timeseries:
            assert np.array_equal(a.timeseries[k], b.timeseries[k]), f"{name}: timeseries {k}"
        assert a.analysis is not None and b.analysis is not None
        assert a.analysis["porosity"] == b.analysis["porosity"] and a.analysis["cn_mean"] == b.analysis["cn_mean"]
    assert not cp.exists(), "a finished run removes its checkpoint"
    # A second call on the same folder keeps every run: nothing is run or written again.
    stamps = {p.name: p.stat().st_mtime_ns for p in out.glob("*.h5")}
    again = list(dem.sweep(_cases(), out, client=client, overrides=SMALL))
    assert sorted((f.name, f.how) for f in again) == [("seed1", "kept"), ("seed2", "kept"), ("victim", "kept")]
    assert {p.name: p.stat().st_mtime_ns for p in out.glob("*.h5")} == stamps
    assert np.array_equal(next(f for f in again if f.name == "victim").result.positions, calm["victim"].result.positions)  # type: ignore[union-attr]


def test_a_failed_run_does_not_stop_the_others(client: Any, tmp_path: Path) -> None:
    cases = {"good": dem.Job(QUICK, overrides=SMALL), "bad": dem.Job(QUICK, overrides={"particles.count": -5})}
    done = {f.name: f for f in dem.sweep(cases, tmp_path, client=client)}
    assert done["good"].how == "ran" and done["good"].result is not None
    assert done["bad"].how == "failed" and isinstance(done["bad"].error, dem.ConfigError)
    assert "particles.count" in str(done["bad"].error)
    assert not (tmp_path / "bad.h5").exists()


def test_bad_sweeps_are_refused_before_anything_runs(tmp_path: Path) -> None:
    with pytest.raises(dem.ConfigError, match="two runs are named"):
        dem.sweep([QUICK, QUICK], tmp_path)
    with pytest.raises(dem.ConfigError, match="no file name"):
        dem.sweep([{"particles": {"count": 10}}], tmp_path)
    with pytest.raises(dem.ConfigError, match="exactly one of case"):
        dem.Job()
    with pytest.raises(dem.ConfigError, match="threads"):
        dem.sweep({"a": QUICK}, tmp_path, threads=0)
    assert not list(tmp_path.iterdir())


def test_resume_continues_a_killed_run_to_the_same_state(cli: Path, tmp_path: Path) -> None:
    case = {**SMALL, "protocol.t_end": 0.03, "output.checkpoint_interval": 0.002}
    sets = sum((["--set", f"{k}={v}"] for k, v in case.items()), [])
    h5 = tmp_path / "r.h5"
    child = subprocess.Popen([cli, "run", QUICK, "-o", h5, "--quiet", "--threads", "1", *sets])
    cp = tmp_path / "r.h5.checkpoint"
    t0 = time.monotonic()
    while not cp.exists() and time.monotonic() - t0 < 30:
        time.sleep(0.01)
    child.kill()
    child.wait()
    assert cp.exists() and not h5.exists(), "the run must be killed mid-run"
    r = dem.resume(cp, threads=2)
    whole = dem.run(QUICK, overrides=case, threads=1, output=tmp_path / "whole.h5")
    for k in STATE:
        assert np.array_equal(getattr(r, k), getattr(whole, k)), k
    assert r.complete and not cp.exists()
    with pytest.raises(dem.FileError, match="no such checkpoint"):
        dem.resume(tmp_path / "none.h5.checkpoint")


def _accuracy(cli: Path, out: Path, *extra: str, env: Dict[str, str] | None = None) -> subprocess.CompletedProcess:
    tiny = ["--set", "particles.count=60", "--set", "protocol.t_end=0.01"]
    args = [cli, "study", "accuracy", QUICK, "--knobs", "law", "--seeds", "2", *tiny]
    return subprocess.run(
        [*args, "--out", out, *extra], capture_output=True, text=True, cwd=ROOT, env=env, timeout=120
    )


def _rows(out: Path) -> List[Dict[str, Any]]:
    """accuracy.json without the wall times (the runs are the same, their timings not)."""
    timing = ("wall_seconds", "wall_seconds_min", "wall_seconds_max", "particle_steps_per_s")
    rows = json.loads((out / "accuracy.json").read_text())
    return [{k: v for k, v in r.items() if k not in timing} for r in rows]


def test_cli_study_on_a_scheduler_reports_as_locally(cli: Path, client: Any, tmp_path: Path) -> None:
    env = dict(os.environ, DEM_PYTHON=sys.executable)
    here = _accuracy(cli, tmp_path / "here", "--jobs", "2")
    assert here.returncode == 0, here.stderr
    address = client.scheduler.address
    there = _accuracy(cli, tmp_path / "there", "--scheduler", address, env=env)
    assert there.returncode == 0, there.stderr
    assert there.stderr.count("ran on the cluster") == 4, there.stderr
    assert _rows(tmp_path / "there") == _rows(tmp_path / "here")
    spread = lambda out: [l for l in (out / "report.md").read_text().splitlines() if l.startswith("Reference")]  # noqa: E731
    assert spread(tmp_path / "there") == spread(tmp_path / "here") != []
    # A scheduler that does not answer: a clear error, in bounded time, naming the flag and
    # the address; what was there is kept.
    bad = tmp_path / "bad"
    bad.mkdir()
    kept = bad / "law_hertz_s1.h5"
    kept.write_bytes((tmp_path / "here" / "law_hertz_s1.h5").read_bytes())
    t0 = time.monotonic()
    r = _accuracy(cli, bad, "--scheduler", "tcp://127.0.0.1:9", env=env)
    assert time.monotonic() - t0 < 30
    assert r.returncode == 2, r.stderr
    assert "--scheduler tcp://127.0.0.1:9: no Dask scheduler answered within 10 s" in r.stderr, r.stderr
    assert kept.exists() and sorted(p.name for p in bad.iterdir()) == ["law_hertz_s1.h5"]


def test_cli_scheduler_without_a_python_with_dask_says_how_to_install(cli: Path, tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "DEM_PYTHON"}
    probe = subprocess.run(["python3", "-c", "import dem.sweep, distributed"], capture_output=True, env=env, cwd=tmp_path)
    if probe.returncode == 0:
        pytest.skip("this machine's python3 has dem and dask: no Python without them to try")
    args = [cli.resolve(), "study", "accuracy", QUICK, "--knobs", "law", "--seeds", "2", "--out", tmp_path / "o"]
    # From a folder with no .venv: python3 alone is tried.
    r = subprocess.run([*args, "--scheduler", "tcp://127.0.0.1:9"], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert r.returncode == 2, r.stderr
    assert "--scheduler" in r.stderr and "dask.distributed" in r.stderr and "pip install" in r.stderr, r.stderr


def test_study_paper_runs_ff_then_gp_in_its_box_through_the_sweep(
    cli: Path, client: Any, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    opts = dict(scale="quick", laws=["hertz"], protocols=["gp1"], overrides={"particles.count": 40})
    report = dem.study_paper(tmp_path, client=client, cli=cli, **opts)  # type: ignore[arg-type]
    assert "| hertz_ff |" in report and "| hertz_gp1 |" in report and "| hertz_gp2 |" not in report
    assert report == (tmp_path / "report.md").read_text()
    err = capfd.readouterr().err
    # FF on the cluster first, then GP1 (its box the final FF box), by the CLI's own report.
    assert err.index("hertz_ff: ran on the cluster") < err.index("hertz_gp1: ran on the cluster"), err
    rows = {r["case"]: r for r in json.loads((tmp_path / "summary.json").read_text())}
    assert rows["hertz_gp1"]["box_height"] == rows["hertz_ff"]["box_height"]
    assert rows["hertz_gp1"]["cn_mean"] == dem.load(tmp_path / "hertz_gp1.h5").analysis["cn_mean"]  # type: ignore[index]
    with pytest.raises(dem.ConfigError, match="--laws"):
        dem.study_paper(tmp_path, client=client, cli=cli, laws=["coulomb"])
