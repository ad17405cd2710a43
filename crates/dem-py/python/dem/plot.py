"""Figures of the paper from results (matplotlib, optional: ``pip install dem[plot]``).

Each function returns a :class:`matplotlib.figure.Figure` (made without pyplot, so no global
figure state is touched) and writes a PNG when given ``save=path``; the PNG is
``figsize * dpi`` pixels.

- :func:`rdf`: g(r) curves of one or more results (Fig 2).
- :func:`porosity_map`: mid-height x-y slice of the cell porosities (Fig 3).
- :func:`cn_map`: mean coordination number per x-y cell of the mid-height band (Fig 4).
- :func:`runtime_bars`: wall time by stage, stacked bars (Fig 5).
- :func:`timeseries`: the run's sampled histories (kinetic energy, contacts, CN, plate...)
  against time, one panel each, with the stage boundaries.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import Result, analyze

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["rdf", "porosity_map", "cn_map", "runtime_bars", "timeseries"]

Size = Tuple[float, float]
Results = Union[Result, Sequence[Result]]


def _figure(figsize: Size, dpi: float) -> "Figure":
    try:
        from matplotlib.figure import Figure
    except ImportError:  # pragma: no cover - depends on the environment
        raise ImportError("dem.plot needs matplotlib: pip install 'dem[plot]'") from None
    return Figure(figsize=figsize, dpi=dpi)


def _finish(fig: "Figure", save: Optional[Union[str, "os.PathLike[str]"]]) -> "Figure":
    if save is not None:
        fig.savefig(os.fspath(save), dpi=fig.dpi, format="png")
    return fig


def _as_list(results: Results) -> List[Result]:
    return [results] if isinstance(results, Result) else list(results)


def _labels(results: List[Result], labels: Optional[Sequence[str]]) -> List[str]:
    if labels is None:
        return [r.name for r in results]
    if len(labels) != len(results):
        raise ValueError(f"labels: {len(labels)} labels for {len(results)} results")
    return [str(x) for x in labels]


def _analysis(r: Result) -> Dict[str, Any]:
    return r.analysis if r.analysis is not None else analyze(r)


def rdf(
    results: Results,
    labels: Optional[Sequence[str]] = None,
    save: Optional[Union[str, "os.PathLike[str]"]] = None,
    figsize: Size = (6.4, 4.8),
    dpi: float = 100,
) -> "Figure":
    """g(r) against r in mean diameters, one curve per result (paper Fig 2); an inset
    shows the split second peak (sqrt 3 and 2 d), which the contact peak dwarfs."""
    rs = _as_list(results)
    fig = _figure(figsize, dpi)
    ax = fig.add_subplot()
    inset = ax.inset_axes((0.42, 0.17, 0.55, 0.38)) if rs else None
    for r, label in zip(rs, _labels(rs, labels)):
        a = _analysis(r)
        ax.plot(a["rdf_r"], a["rdf_g"], label=label, lw=1.2)
        if inset is not None:
            inset.plot(a["rdf_r"], a["rdf_g"], lw=1.0)
    ax.axhline(1.0, color="0.6", lw=0.8, ls=":")
    if inset is not None:
        inset.set_xlim(1.4, 2.4)
        inset.set_ylim(0.0, 2.5)
        inset.axhline(1.0, color="0.6", lw=0.8, ls=":")
        inset.tick_params(labelsize=7)
    ax.set_xlabel("r / d")
    ax.set_ylabel("g(r)")
    ax.set_title("Radial distribution function")
    if rs:
        ax.legend(loc="upper left", fontsize=8)
    return _finish(fig, save)


def _map(result: Result, key: str, title: str, cbar: str, cmap: str, save: Any, figsize: Size, dpi: float) -> "Figure":
    a = _analysis(result)
    m = np.ma.masked_invalid(np.asarray(a[key], dtype=np.float64))
    lo, hi = result.bounds
    fig = _figure(figsize, dpi)
    ax = fig.add_subplot()
    # m is [nx][ny]: rows along x; imshow wants rows along y.
    extent = (lo[0] * 1e3, hi[0] * 1e3, lo[1] * 1e3, hi[1] * 1e3)
    im = ax.imshow(m.T, origin="lower", extent=extent, cmap=cmap, interpolation="nearest")
    fig.colorbar(im, ax=ax, label=cbar)
    ax.set_xlabel("x / mm")
    ax.set_ylabel("y / mm")
    ax.set_title(f"{title}: {result.name}")
    return _finish(fig, save)


def porosity_map(
    result: Result,
    save: Optional[Union[str, "os.PathLike[str]"]] = None,
    figsize: Size = (6.4, 4.8),
    dpi: float = 100,
) -> "Figure":
    """Cell porosities of the mid-height x-y slice (paper Fig 3)."""
    return _map(result, "porosity_cells_mid", "Porosity, mid-height slice", "porosity", "viridis", save, figsize, dpi)


def cn_map(
    result: Result,
    save: Optional[Union[str, "os.PathLike[str]"]] = None,
    figsize: Size = (6.4, 4.8),
    dpi: float = 100,
) -> "Figure":
    """Mean coordination number per x-y cell of the mid-height band (paper Fig 4); empty
    cells are blank."""
    return _map(result, "cn_map_mid", "Coordination number, mid-height band", "mean CN", "magma", save, figsize, dpi)


def runtime_bars(
    results: Results,
    labels: Optional[Sequence[str]] = None,
    save: Optional[Union[str, "os.PathLike[str]"]] = None,
    figsize: Size = (6.4, 4.8),
    dpi: float = 100,
) -> "Figure":
    """Wall time of each result, stacked by stage in the order the stages ran, one colour
    per stage name (paper Fig 5)."""
    rs = _as_list(results)
    names = _labels(rs, labels)
    stages: List[str] = []
    for r in rs:
        for s in r.stages:
            if s["name"] not in stages:
                stages.append(s["name"])
    colour = {st: f"C{k % 10}" for k, st in enumerate(stages)}
    fig = _figure(figsize, dpi)
    ax = fig.add_subplot()
    x = np.arange(len(rs))
    labelled = set()
    for k, r in enumerate(rs):
        bottom = 0.0
        for s in r.stages:
            st = s["name"]
            label = st if st not in labelled else None
            labelled.add(st)
            ax.bar(x[k], s["wall_seconds"], bottom=bottom, color=colour[st], label=label)
            bottom += s["wall_seconds"]
    ax.set_xticks(x)
    ax.set_xticklabels(names, rotation=30, ha="right")
    ax.set_ylabel("wall time / s")
    ax.set_title("Run time by stage")
    if stages:
        ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return _finish(fig, save)


# Quantities of :func:`timeseries`: name -> (key of Result.timeseries, axis label, factor, log).
_SERIES: Dict[str, Tuple[str, str, float, bool]] = {
    "kinetic_energy": ("kinetic_energy", "kinetic energy / J", 1.0, True),
    "contacts": ("contacts", "contacts", 1.0, False),
    "cn": ("coordination", "mean CN", 1.0, False),
    "plate": ("plate_z", "plate / mm", 1e3, False),
    "plate_force": ("plate_force", "plate force / N", 1.0, False),
    "max_overlap": ("max_overlap", "max overlap / m", 1.0, True),
    "max_speed": ("max_speed", "max speed / (m/s)", 1.0, True),
    "dt": ("dt", "dt / s", 1.0, True),
}
# The result file's own names for the same series.
_ALIASES = {"coordination": "cn", "plate_z": "plate"}


def timeseries(
    result: Result,
    quantities: Sequence[str] = ("kinetic_energy", "contacts", "cn", "plate"),
    save: Optional[Union[str, "os.PathLike[str]"]] = None,
    figsize: Size = (6.4, 6.4),
    dpi: float = 100,
) -> "Figure":
    """The run's sampled histories against time (ms), one panel per quantity, sharing the
    time axis, with a dotted line where each stage ended and its name over its middle.

    ``quantities`` are names of :data:`Result.timeseries` series: ``kinetic_energy``,
    ``contacts``, ``cn`` (mean coordination number, 2 contacts / N; also ``coordination``),
    ``plate`` (height of the top wall or plate, mm; also ``plate_z``), ``plate_force`` (the
    particles' force on it, N), ``max_overlap``,
    ``max_speed``, ``dt``. Energies, overlaps, speeds and steps are drawn on log axes (their
    zeros left out). A quantity with no finite sample (e.g. ``dt`` of files that predate it)
    gets no panel; an unknown name is a ``ValueError``.
    """
    names = [_ALIASES.get(q, q) for q in quantities]
    unknown = [q for q, n in zip(quantities, names) if n not in _SERIES]
    if unknown:
        raise ValueError(f"quantities: unknown {unknown}; known: {sorted(_SERIES) + sorted(_ALIASES)}")
    ts = result.timeseries
    t = np.asarray(ts["time"], dtype=np.float64) * 1e3

    def values(name: str) -> np.ndarray:
        key, _, factor, log = _SERIES[name]
        v = np.asarray(ts[key], dtype=np.float64) * factor
        return np.where(v > 0, v, np.nan) if log else v

    present = [n for n in dict.fromkeys(names) if np.isfinite(values(n)).any()]
    if not present:
        raise ValueError(f"quantities: none of {list(quantities)} has a sample in {result.path}")
    fig = _figure(figsize, dpi)
    axes = fig.subplots(len(present), 1, sharex=True, squeeze=False)[:, 0]
    ends = np.cumsum([s["sim_time"] for s in result.stages]) * 1e3
    for ax, name in zip(axes, present):
        _, label, _, log = _SERIES[name]
        ax.plot(t, values(name), lw=1.0, color="C0")
        if log:
            ax.set_yscale("log")
        for end in ends[:-1]:
            ax.axvline(end, color="0.6", lw=0.8, ls=":")
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
    starts = np.concatenate([[0.0], ends[:-1]])
    for start, end, s in zip(starts, ends, result.stages):
        if end > start:  # a stage of no time (generate, seed) has no span to name
            axes[0].annotate(s["name"], (0.5 * (start + end), 1.0), xycoords=("data", "axes fraction"),
                             fontsize=7, ha="center", va="bottom", color="0.4")
    axes[-1].set_xlabel("time / ms")
    fig.suptitle(f"Time series: {result.name}", fontsize=10)
    fig.tight_layout()
    return _finish(fig, save)
