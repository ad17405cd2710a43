"""dem.run / dem.load / dem.check from Python: shapes, dtypes, dict cases, progress, Ctrl-C."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import dem
from conftest import FAST, QUICK, ROOT


def _f64(a: np.ndarray, shape: tuple) -> None:
    assert isinstance(a, np.ndarray)
    assert a.dtype == np.float64
    assert a.shape == shape
    assert a.flags["C_CONTIGUOUS"]


def test_quick_case_arrays(quick_result: dem.Result) -> None:
    r = quick_result
    n = 60
    assert len(r) == n
    _f64(r.positions, (n, 3))
    _f64(r.radii, (n,))
    _f64(r.velocities, (n, 3))
    _f64(r.angular_velocities, (n, 3))
    _f64(r.bounds, (2, 3))
    assert np.all(r.bounds[0] < r.bounds[1])
    assert np.all(r.radii > 0)
    lo, hi = r.bounds
    assert np.all((r.positions >= lo) & (r.positions <= hi))
    assert r.complete and r.time == pytest.approx(0.003, rel=1e-3)
    assert [s["name"] for s in r.stages] == ["seed", "grow"]
    for s in r.stages:
        assert set(s) == {"name", "steps", "sim_time", "wall_seconds", "end_reason"}
    assert r.stages[-1]["end_reason"] == "t_end"
    ts = r.timeseries
    assert set(ts) == {"time", "kinetic_energy", "contacts", "max_overlap", "plate_z", "max_speed", "coordination", "dt", "plate_force"}
    m = len(ts["time"])
    assert m > 10
    for v in ts.values():
        _f64(v, (m,))
    assert np.all(np.diff(ts["time"]) > 0)
    assert r.case["name"] == "hertz_gp1" and r.case["particles"]["count"] == n
    assert r.info["seed"] == 1 and r.info["threads"] == 2
    assert r.analysis is not None and r.analysis["n_particles"] == n
    assert Path(r.path).exists()
    assert "hertz_gp1" in repr(r) and "60 particles" in repr(r)


def test_snapshots(quick_result: dem.Result) -> None:
    r = quick_result
    assert r.snapshot_count >= 3
    first, last = r.snapshot(0), r.snapshot(-1)
    _f64(first["positions"], (60, 3))
    _f64(first["bounds"], (2, 3))
    assert first["time"] == 0.0 and last["time"] > first["time"]
    # Radii grow during GP.
    assert np.all(last["radii"] >= first["radii"])
    with pytest.raises(IndexError):
        r.snapshot(r.snapshot_count)


def test_load_equals_run(quick_result: dem.Result) -> None:
    again = dem.load(quick_result.path)
    assert np.array_equal(again.positions, quick_result.positions)
    assert again.stages == quick_result.stages


def test_dict_case_with_dict_overrides_equals_file(quick_result: dem.Result, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    tomllib = pytest.importorskip("tomllib")
    case = tomllib.loads(QUICK.read_text())
    over = {k: float(v) if "." in v else int(v) for k, v in (o.split("=") for o in FAST)}
    r = dem.run(case, overrides=over, progress=True, output=tmp_path / "dict.h5")
    assert np.array_equal(r.positions, quick_result.positions)
    assert np.array_equal(r.radii, quick_result.radii)
    err = capsys.readouterr().err
    assert "hertz_gp1: 60 particles" in err and "grow" in err and "t_end" in err


def test_default_output_is_out_name(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    r = dem.run(QUICK, overrides=["protocol.t_end=0.0005", "particles.count=20"])
    assert Path(r.path) == Path("out") / "hertz_gp1.h5"
    assert (tmp_path / "out" / "hertz_gp1.h5").exists()


def test_check_matches_cli(cli: Path) -> None:
    import json

    py = dem.check(QUICK, FAST)
    out = subprocess.run([cli, "check", QUICK, "--json", *sum((["--set", o] for o in FAST), [])], capture_output=True, text=True, check=True)
    cli_report = json.loads(out.stdout)
    # The machine's free memory moves between the two calls; the rest is the same.
    assert py.pop("memory_available") > 0 and cli_report.pop("memory_available") > 0
    assert py == cli_report
    assert py["memory_bytes"] > 16 * 2**20
    assert py["n_particles"] == 60 and py["dt_fraction"] == pytest.approx(0.235)
    assert "gravity" in py["effects"]


CTRL_C = """
import signal, sys, dem
# A shell that starts a job in the background makes it ignore SIGINT, and Python then installs
# no KeyboardInterrupt handler: install it, so the test does not depend on how it was started.
signal.signal(signal.SIGINT, signal.default_int_handler)
print("started", flush=True)
try:
    dem.run(sys.argv[1], output=sys.argv[2], threads=1)
except KeyboardInterrupt as e:
    print("interrupted:", e, flush=True)
    sys.exit(130)
print("finished", flush=True)
"""


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_ctrl_c_interrupts_and_keeps_partial(tmp_path: Path) -> None:
    out = tmp_path / "long.h5"
    # The full quick case: seconds to tens of seconds, far longer than the 1 s we wait.
    p = subprocess.Popen([sys.executable, "-c", CTRL_C, str(ROOT / "cases/quick/hertz_gp1.toml"), str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout is not None
    assert p.stdout.readline().strip() == "started"
    time.sleep(1.0)
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=30)
    assert time.monotonic() - t0 < 15, "the run should stop within a chunk (loaded machines are slow)"
    assert p.returncode == 130, (stdout, stderr)
    assert "interrupted: interrupted at step" in stdout and "long.h5.partial" in stdout
    assert not out.exists()
    partial = out.with_name(out.name + ".partial")
    assert partial.exists()
    r = dem.load(partial)
    assert not r.complete and len(r) == 300


def test_gil_released_while_running(tmp_path: Path) -> None:
    import threading

    ticks = 0
    done = threading.Event()

    def count() -> None:
        nonlocal ticks
        while not done.is_set():
            ticks += 1
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    try:
        r = dem.run(QUICK, overrides=FAST, output=tmp_path / "gil.h5")
    finally:
        done.set()
        t.join()
    wall = sum(s["wall_seconds"] for s in r.stages)
    # A free GIL lets the counter tick (about once a millisecond) while the engine runs.
    assert ticks > 0.1 * wall / 0.001, (ticks, wall)


def test_result_bounds_has_the_hdf5_name_and_box_is_its_deprecated_alias(quick_result: dem.Result) -> None:
    r = quick_result
    assert r.bounds.shape == (2, 3)
    with pytest.warns(DeprecationWarning, match="Result.bounds"):
        old = r.box
    assert np.array_equal(old, r.bounds)
    assert "bounds" in r.snapshot(0) and "box" not in r.snapshot(0)


def test_rolling_resistance_is_recorded_with_the_law_and_material(quick_result: dem.Result, tmp_path: Path) -> None:
    # Without the key: the plain law, and the case records the default.
    assert quick_result.info["contact_law"] == "hertz+viscous-no-tension+mindlin"
    assert quick_result.case["contact"]["rolling"] == "none" and quick_result.case["material"]["rolling_friction"] == 0.0
    over = FAST + ["contact.rolling=epsd2", "material.rolling_friction=0.1", "container.wall_rolling_friction=0.05"]
    r = dem.run(QUICK, overrides=over, output=tmp_path / "rolling.h5")
    again = dem.load(r.path)
    for res in (r, again):
        assert res.info["contact_law"] == "hertz+viscous-no-tension+mindlin+epsd2"
        assert res.case["contact"]["rolling"] == "epsd2"
        assert res.case["material"]["rolling_friction"] == 0.1
        assert res.case["container"]["wall_rolling_friction"] == 0.05
    assert not np.array_equal(r.angular_velocities, quick_result.angular_velocities)
    # A coefficient without a model would be ignored: refused, naming the field.
    with pytest.raises(dem.ConfigError, match=r"material.rolling_friction: is set, but contact.rolling"):
        dem.run(QUICK, overrides=FAST + ["material.rolling_friction=0.1"], output=tmp_path / "bad.h5")
