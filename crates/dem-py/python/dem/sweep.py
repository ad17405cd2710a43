"""Sweeps: many independent runs (a study's cases, knob settings, seeds) on a Dask cluster
(``dask.distributed``), each into its own result file ``OUT/NAME.h5``.

The rules are the CLI studies': a run whose result file exists is kept, not run again (a
second call on the same folder only loads); a run that left a checkpoint of the same
settings (``NAME.h5.checkpoint``, written every ``output.checkpoint_interval`` and on
Ctrl-C) continues from it, to the final state an undisturbed run reaches, bit for bit. A
worker lost while running a run (killed, out of memory, its machine gone) is noticed by the
scheduler, which gives the run to another worker, where it continues from its checkpoint; a
run is given up (``distributed.KilledWorker``) after ``allowed_failures`` lost workers.

Every path is made absolute before it is handed to a worker: the workers must see the same
files at the same paths (one machine, or a shared file system).

``python -c "import sys; from dem.sweep import main; sys.exit(main(sys.argv[1:]))" --scheduler ADDR``
reads a batch of runs (JSON) on stdin and reports each run as one JSON line: the way
``dem study paper|accuracy --scheduler ADDR`` hands its runs to a cluster.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import uuid
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Dict, Iterator, List, Mapping, NamedTuple, Optional, Sequence, Tuple, Union

from . import _dem
from ._errors import ConfigError, DemError, UnstableError
from ._resume import resume

if TYPE_CHECKING:
    from distributed import Client, Future

    from . import Case, Overrides, PathLike, Result

__all__ = ["Job", "Finished", "Sweep", "sweep", "study_paper", "resume", "main"]

# Workers that may die running one run before it is given up, on the cluster `sweep` starts
# (Dask's own default; a cluster of yours takes `distributed.scheduler.allowed-failures`).
ALLOWED_FAILURES = 3
# Tries again after an exception other than the engine's own verdicts (a file system error,
# a worker out of memory); a bad case or an unstable run fails the same on every worker.
RETRIES = 1


@dataclass(frozen=True)
class Job:
    """One run of a sweep: a case (a TOML file or a dict) with its own ``overrides`` (applied
    after the sweep's), or the case as TOML text (``toml``) whose relative paths resolve
    against ``dir`` (default: the current folder), ``source`` naming it in errors."""

    case: Optional["Case"] = None
    overrides: "Overrides" = None
    toml: Optional[str] = None
    source: Optional[str] = None
    dir: Optional["PathLike"] = None

    def __post_init__(self) -> None:
        if (self.case is None) == (self.toml is None):
            raise ConfigError("Job: give exactly one of case (a TOML file or a dict) and toml (case text)")
        if self.toml is not None and not isinstance(self.toml, str):
            raise ConfigError(f"Job: toml must be the case's TOML text, got {type(self.toml).__name__}")
        if self.toml is None and (self.source is not None or self.dir is not None):
            raise ConfigError("Job: source and dir go with toml (a case file's paths are relative to its folder)")

    def _native(self) -> Dict[str, Any]:
        """The case arguments of ``_dem.run_job``, every path absolute."""
        from . import _case_args

        if self.toml is not None:
            d = os.path.abspath(os.fspath(self.dir)) if self.dir is not None else os.getcwd()
            return {"toml": self.toml, "source": self.source or "<toml>", "dir": d}
        args = _case_args(self.case)  # type: ignore[arg-type]
        if "path" in args:
            args["path"] = os.path.abspath(args["path"])
        return args


class Finished(NamedTuple):
    """A run of a sweep, as it finished: ``how`` is ``"kept"`` (its result was there),
    ``"ran"``, ``"resumed"`` (from its checkpoint) or ``"failed"`` (``result`` None,
    ``error`` the exception: the engine's, or Dask's ``KilledWorker``)."""

    name: str
    result: Optional["Result"]
    how: str
    error: Optional[BaseException]


def _run_one(kwargs: Dict[str, Any]) -> Union[Tuple[str, str], DemError]:
    """A run on a worker: kept where its result exists (an earlier try finished it), else
    run or continued from its checkpoint. A bad case or an unstable run is returned, not
    raised: it would fail the same on any worker, so Dask must not try it again."""
    if os.path.exists(kwargs["output"]):
        return kwargs["output"], "kept"
    try:
        path, how = _dem.run_job(**kwargs)
    except (ConfigError, UnstableError) as e:
        return e
    return os.fspath(path), how


def _name_of(case: Any) -> str:
    target = case.case if isinstance(case, Job) else case
    if isinstance(target, (str, os.PathLike)):
        return os.path.splitext(os.path.basename(os.fspath(target)))[0]
    raise ConfigError(
        "cases: a dict case or case text has no file name to name its result by: give cases as {name: case}"
    )


def _jobs(cases: Union[Mapping[str, Any], Sequence[Any]]) -> Dict[str, Job]:
    if isinstance(cases, (str, os.PathLike)):
        raise ConfigError("cases: expected several cases ({name: case} or a list of case files), got one path")
    named = list(cases.items()) if isinstance(cases, Mapping) else [(_name_of(c), c) for c in cases]
    jobs: Dict[str, Job] = {}
    for name, c in named:
        if not isinstance(name, str) or not name or name in (".", "..") or "/" in name or os.sep in name:
            raise ConfigError(f"cases: {name!r} cannot name a result file (NAME.h5 in the output folder)")
        if name in jobs:
            raise ConfigError(f"cases: two runs are named {name!r}: their results would be the same file")
        jobs[name] = c if isinstance(c, Job) else Job(case=c)
    if not jobs:
        raise ConfigError("cases: no runs given")
    return jobs


def _count(name: str, value: Any, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise ConfigError(f"{name}: must be a whole number >= {least}, got {value!r}")
    return value


def _local_cluster(n_workers: Optional[int], allowed_failures: int) -> Tuple["Client", Any]:
    """A client of a new cluster of worker processes on this machine, one thread each."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError(
            "sweep: dask.distributed is not installed: pip install \"dask[distributed]\" (or dem[sweep])"
        ) from None
    cluster = LocalCluster(
        n_workers=n_workers or os.cpu_count() or 1,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        scheduler_kwargs={"allowed_failures": allowed_failures},
    )
    return Client(cluster), cluster


class Sweep(Iterator[Finished]):
    """The runs of :func:`sweep` as they finish (kept ones first). Iterate it; ``close()``
    (or leaving a ``with`` block) cancels what is still queued and stops the cluster the
    sweep started, if it started one."""

    def __init__(
        self,
        kept: List[Finished],
        futures: Dict[str, str],
        submitted: List["Future"],
        client: Optional["Client"],
        own: Optional[Any],
    ) -> None:
        self._kept = kept
        self._names = futures
        self._futures = submitted
        self._client = client
        self._own = own
        self._completed: Optional[Iterator["Future"]] = None
        if submitted:
            from distributed import as_completed

            self._completed = iter(as_completed(submitted))

    def __iter__(self) -> "Sweep":
        return self

    def __next__(self) -> Finished:
        if self._kept:
            return self._kept.pop(0)
        if self._completed is None:
            raise StopIteration
        try:
            fut = next(self._completed)
        except StopIteration:
            self.close()
            raise
        return self._finished(fut)

    def _finished(self, fut: "Future") -> Finished:
        from . import load

        name = self._names[fut.key]
        try:
            value = fut.result()
        except Exception as e:  # Dask's KilledWorker, or an exception left after the retries
            return Finished(name, None, "failed", e)
        if isinstance(value, DemError):
            return Finished(name, None, "failed", value)
        path, how = value
        return Finished(name, load(path), how, None)

    def close(self) -> None:
        """Cancels the runs not finished yet and stops the sweep's own cluster."""
        self._completed = None
        if self._client is not None:
            pending = [f for f in self._futures if not f.done()]
            if pending:
                self._client.cancel(pending)
            if self._own is not None:
                self._client.close()
                self._own.close()
        self._futures = []
        self._client = None

    def __enter__(self) -> "Sweep":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def sweep(
    cases: Union[Mapping[str, Union["Case", Job]], Sequence[Union["Case", Job]]],
    out: "PathLike",
    client: Optional["Client"] = None,
    overrides: "Overrides" = None,
    *,
    threads: int = 1,
    retries: int = RETRIES,
    allowed_failures: int = ALLOWED_FAILURES,
    n_workers: Optional[int] = None,
) -> Sweep:
    """Run ``cases`` on a Dask cluster, each into ``out/NAME.h5``; the runs as they finish
    (:class:`Finished`: name, result, how, error), kept runs first.

    ``cases``: ``{name: case}`` (a TOML file, a dict or a :class:`Job`), or a list of case
    files (named by their stem). ``overrides`` apply to every run, before a Job's own.
    ``client``: a ``distributed.Client``; without one, a cluster of worker processes on this
    machine is started (``n_workers``, default one per core, one thread each; it allows
    ``allowed_failures`` lost workers per run) and stopped when the sweep ends. ``threads``:
    the engine's threads per run. ``retries``: tries again after an exception other than a
    bad case or an unstable run (those fail the same anywhere and are reported at once).

    A run whose result exists is kept; one with a checkpoint of the same settings continues
    from it; a run that fails does not stop the others (``how == "failed"``).
    """
    from . import _overrides

    jobs = _jobs(cases)
    _count("threads", threads, 1)
    _count("retries", retries, 0)
    _count("allowed_failures", allowed_failures, 0)
    if n_workers is not None:
        _count("n_workers", n_workers, 1)
    folder = os.path.abspath(os.fspath(out))
    os.makedirs(folder, exist_ok=True)
    base = _overrides(overrides)
    kept: List[Finished] = []
    todo: List[Tuple[str, Dict[str, Any]]] = []
    for name, job in jobs.items():
        output = os.path.join(folder, f"{name}.h5")
        if os.path.exists(output):
            from . import load

            kept.append(Finished(name, load(output), "kept", None))
            continue
        kwargs = dict(job._native(), overrides=base + _overrides(job.overrides), threads=threads, output=output)
        todo.append((name, kwargs))
    if not todo:
        return Sweep(kept, {}, [], None, None)
    own = None
    if client is None:
        client, own = _local_cluster(n_workers, allowed_failures)
    names: Dict[str, str] = {}
    futures = []
    for name, kwargs in todo:
        # A key of its own per submission: two sweeps of the same names never share a task.
        key = f"dem-run-{name}-{uuid.uuid4().hex}"
        futures.append(client.submit(_run_one, kwargs, key=key, retries=retries, pure=False))
        names[key] = name
    return Sweep(kept, names, futures, client, own)


def study_paper(
    out: "PathLike",
    client: Optional["Client"] = None,
    laws: Optional[Sequence[str]] = None,
    protocols: Optional[Sequence[str]] = None,
    overrides: "Overrides" = None,
    *,
    scale: str = "full",
    fast: bool = False,
    cases: Optional["PathLike"] = None,
    references: Optional["PathLike"] = None,
    n_workers: Optional[int] = None,
    cli: Optional["PathLike"] = None,
) -> str:
    """The paper's study (``dem study paper``) with its runs on a Dask cluster; returns the
    report (``out/report.md``; ``out/summary.json`` beside it).

    The study is the CLI's: ``dem study paper --scheduler ADDRESS`` on ``out``, which runs FF
    first and then each GP in the box its law's FF run ended in, both phases through
    :func:`sweep` on the cluster of ``client`` (without one, a cluster of ``n_workers``
    worker processes on this machine, stopped at the end), and then builds the report from
    the result files: the same report however the runs were made. Finished runs are kept
    and checkpointed ones continue, so a second call resumes the study. ``cli`` is the
    ``dem`` command line (default ``$DEM_CLI``, else ``dem`` on the PATH).
    """
    from . import _overrides

    exe = os.fspath(cli) if cli is not None else os.environ.get("DEM_CLI") or shutil.which("dem")
    if not exe:
        raise ConfigError(
            "study_paper: no `dem` command line found: put it on the PATH (cargo install --path crates/dem-cli) "
            "or name it with cli= or DEM_CLI"
        )
    if scale not in ("full", "quick"):
        raise ConfigError(f"scale: 'full' or 'quick', got {scale!r}")
    args = [exe, "study", "paper", "--out", os.fspath(out), "--scale", scale]
    for flag, values in (("--laws", laws), ("--protocols", protocols)):
        if values is not None:
            items = [values] if isinstance(values, str) else list(values)
            args += [flag, ",".join(items)]
    for o in _overrides(overrides):
        args += ["--set", o]
    if fast:
        args.append("--fast")
    if cases is not None:
        args += ["--cases", os.fspath(cases)]
    if references is not None:
        args += ["--references", os.fspath(references)]
    own = None
    if client is None:
        client, own = _local_cluster(n_workers, ALLOWED_FAILURES)
    try:
        address = client.scheduler.address if client.scheduler is not None else None
        if not address or address.startswith("inproc://"):
            raise ConfigError(
                f"client: its scheduler ({address}) cannot be reached from another process: use a cluster "
                "on tcp (LocalCluster(processes=True), or a scheduler's address)"
            )
        # The CLI hands each phase to this interpreter's dem.sweep.
        env = dict(os.environ, DEM_PYTHON=sys.executable)
        tail: List[str] = []
        # Its progress lines go on to this process's stderr as they come; the last ones are
        # kept for the error.
        with subprocess.Popen(
            args + ["--scheduler", address], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
        ) as proc:
            assert proc.stderr is not None
            for line in proc.stderr:
                sys.stderr.write(line)
                tail = (tail + [line.rstrip()])[-20:]
            code = proc.wait()
    finally:
        if own is not None:
            client.close()
            own.close()
    if code != 0:
        kind = ConfigError if code == 2 else DemError
        raise kind("dem study paper failed (exit code {}):\n{}".format(code, "\n".join(tail)))
    with open(os.path.join(os.fspath(out), "report.md"), encoding="utf-8") as f:
        return f.read()


# The exit code of `main` when no scheduler answered (the CLI's message names --scheduler).
NO_SCHEDULER = 3


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The CLI's Dask backend: the batch on stdin (``{"out": DIR, "runs": [{"name",
    "case", "overrides"} or {"name", "toml", "source", "dir"}]}``) swept on the cluster of
    ``--scheduler``; one JSON line per run on stdout (name, how, error, wall_seconds)."""
    p = argparse.ArgumentParser(prog="dem.sweep", description="Run a batch of dem runs on a Dask cluster.")
    p.add_argument("--scheduler", required=True, help="address of the Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--connect-timeout", type=float, default=10.0, help="seconds to wait for the scheduler")
    p.add_argument("--threads", type=int, default=1, help="engine threads per run")
    a = p.parse_args(argv)
    try:
        batch = json.load(sys.stdin)
        folder = batch["out"]
        jobs = {
            r["name"]: Job(
                case=r.get("case"), overrides=r.get("overrides"), toml=r.get("toml"), source=r.get("source"), dir=r.get("dir")
            )
            for r in batch["runs"]
        }
    except (ValueError, KeyError, TypeError) as e:
        print(f"dem.sweep: the batch on stdin: {type(e).__name__}: {e}", file=sys.stderr)
        return 2
    from distributed import Client

    try:
        client = Client(a.scheduler, timeout=a.connect_timeout)
    except Exception as e:  # refused, timed out, or not an address: all say the same to the user
        print(f"no Dask scheduler answered within {a.connect_timeout:g} s ({type(e).__name__}: {e})", file=sys.stderr)
        return NO_SCHEDULER
    try:
        with client, sweep(jobs, folder, client=client, threads=a.threads) as runs:
            for f in runs:
                wall = sum(s["wall_seconds"] for s in f.result.stages) if f.result is not None else None
                error = None if f.error is None else f"{type(f.error).__name__}: {f.error}"
                line = {"name": f.name, "how": f.how, "error": error, "wall_seconds": wall}
                print(json.dumps(line), flush=True)
    except KeyboardInterrupt:
        return 130
    return 0
