"""Runs and analyses in child processes, made by fork (Python's multiprocessing default on
Linux) and by spawn, after the parent ran and analysed on several threads: threads do not
survive a fork, so whatever waits for them must be made again in the child."""

from __future__ import annotations

import multiprocessing as mp
from pathlib import Path
from typing import Any, Tuple

import numpy as np
import pytest

import dem

from conftest import FAST, QUICK


def _bed() -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(7)
    return rng.uniform(0.1, 0.9, (3000, 3)), np.full(3000, 0.01), np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])


def _work(out: str) -> Tuple[float, float, bytes]:
    report = dem.analyze(*_bed())
    r = dem.run(QUICK, overrides=FAST, threads=2, output=out)
    return report["porosity"], report["cn_mean"], r.positions.tobytes()


def _child(queue: Any, out: str) -> None:
    queue.put(_work(out))


# Python warns when a process with threads forks: the point of the test.
@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded:DeprecationWarning")
@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_a_child_analyses_and_runs_after_its_parent_did_on_threads(method: str, tmp_path: Path) -> None:
    if method not in mp.get_all_start_methods():
        pytest.skip(f"no {method} start method here")
    mine = _work(str(tmp_path / "parent.h5"))
    ctx = mp.get_context(method)
    queue = ctx.Queue()
    child = ctx.Process(target=_child, args=(queue, str(tmp_path / "child.h5")))
    child.start()
    child.join(120)
    if child.is_alive():
        child.kill()
        pytest.fail(f"the {method} child still waits after 120 s")
    assert child.exitcode == 0
    assert queue.get(timeout=10) == mine, "the child's analysis and run equal the parent's"
