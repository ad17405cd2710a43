"""Many runs at once: ten from ten Python threads (the GIL is released while each runs) and
four `dem run` processes writing into one folder all finish, each with the result of the
same run made alone."""

from __future__ import annotations

import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

import dem

from conftest import FAST, QUICK


def test_ten_runs_from_ten_threads_equal_runs_made_one_at_a_time(tmp_path: Path) -> None:
    seeds = range(1, 11)
    alone = {s: dem.run(QUICK, overrides=FAST + [f"seed={s}"], threads=1, output=tmp_path / f"alone{s}.h5") for s in seeds}
    with ThreadPoolExecutor(max_workers=10) as pool:
        futures = {
            s: pool.submit(dem.run, QUICK, overrides=FAST + [f"seed={s}"], threads=1 + s % 2, output=tmp_path / "many" / f"run{s}.h5")
            for s in seeds
        }
        together = {s: f.result(timeout=300) for s, f in futures.items()}
    for s in seeds:
        np.testing.assert_array_equal(together[s].positions, alone[s].positions, err_msg=f"seed {s}")
        np.testing.assert_array_equal(together[s].velocities, alone[s].velocities, err_msg=f"seed {s}")
    assert len({together[s].positions.tobytes() for s in seeds}) == 10, "each seed its own packing"


def test_four_processes_write_into_one_folder(tmp_path: Path, cli: Path) -> None:
    out = tmp_path / "shared"
    args = lambda s: [str(cli), "run", str(QUICK), "-o", str(out / f"p{s}.h5"), "--quiet", "--threads", "1", "--set", f"seed={s}"] + [
        a for o in FAST for a in ("--set", o)
    ]
    procs = [subprocess.Popen(args(s), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for s in range(1, 5)]
    for p in procs:
        stdout, stderr = p.communicate(timeout=300)
        assert p.returncode == 0, stderr
    for s in range(1, 5):
        r = dem.load(out / f"p{s}.h5")
        mine = dem.run(QUICK, overrides=FAST + [f"seed={s}"], threads=1, output=tmp_path / f"mine{s}.h5")
        np.testing.assert_array_equal(r.positions, mine.positions, err_msg=f"process {s}")
    assert sorted(p.name for p in out.glob("*.h5")) == [f"p{s}.h5" for s in range(1, 5)]
    assert not list(out.glob("*.partial")) and not list(out.glob("*.checkpoint*"))
