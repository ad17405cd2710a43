"""dem.plot makes the paper's figures as PNGs of figsize * dpi pixels (Agg backend)."""

from __future__ import annotations

from pathlib import Path

import pytest

import dem

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
from matplotlib.figure import Figure  # noqa: E402

import dem.plot  # noqa: E402


def _png_size(path: Path) -> tuple:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


@pytest.mark.parametrize("name", ["rdf", "porosity_map", "cn_map", "runtime_bars"])
def test_plot_png(name: str, quick_result: dem.Result, tmp_path: Path) -> None:
    f = getattr(dem.plot, name)
    out = tmp_path / f"{name}.png"
    arg = [quick_result, quick_result] if name in ("rdf", "runtime_bars") else quick_result
    kw = {"labels": ["a", "b"]} if name in ("rdf", "runtime_bars") else {}
    fig = f(arg, save=out, figsize=(5.0, 4.0), dpi=80, **kw)
    assert isinstance(fig, Figure)
    assert _png_size(out) == (400, 320)


def test_plot_default_size_and_labels_check(quick_result: dem.Result, tmp_path: Path) -> None:
    out = tmp_path / "rdf.png"
    dem.plot.rdf(quick_result, save=out)
    assert _png_size(out) == (640, 480)
    with pytest.raises(ValueError, match="labels"):
        dem.plot.rdf([quick_result], labels=["a", "b"])


def test_runtime_bars_stack_each_run_in_its_stage_order(quick_result: dem.Result, tmp_path: Path) -> None:
    # An FF run first: its stages (generate, settle) come before the GP run's (seed, grow,
    # settle) in the legend, but each bar must still stack its own stages as they ran.
    from conftest import FAST, ROOT

    ff = dem.run(ROOT / "cases" / "quick" / "hertz_ff.toml", overrides=FAST, output=tmp_path / "ff.h5")
    runs = [ff, quick_result]
    fig = dem.plot.runtime_bars(runs)
    bars = list(fig.axes[0].patches)
    assert len(bars) == sum(len(r.stages) for r in runs)
    colour_of: dict = {}
    for k, r in enumerate(runs):
        mine = [b for b in bars if b.get_x() + 0.5 * b.get_width() == pytest.approx(k)]
        assert [b.get_height() for b in mine] == pytest.approx([s["wall_seconds"] for s in r.stages])
        tops = [b.get_y() + b.get_height() for b in mine]
        assert [b.get_y() for b in mine] == pytest.approx([0.0] + tops[:-1])
        # One colour per stage name, the same in every bar (settle in both runs).
        for b, s in zip(mine, r.stages):
            assert colour_of.setdefault(s["name"], b.get_facecolor()) == b.get_facecolor(), s["name"]
    assert len(set(colour_of.values())) == len(colour_of), "two stages share a colour"
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend == list(dict.fromkeys(s["name"] for r in runs for s in r.stages))


def test_timeseries_draws_one_panel_per_quantity_present(quick_result: dem.Result, tmp_path: Path) -> None:
    import copy

    import numpy as np

    out = tmp_path / "timeseries.png"
    fig = dem.plot.timeseries(quick_result, save=out, figsize=(6.0, 6.0), dpi=60)
    assert _png_size(out) == (360, 360)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["kinetic energy / J", "contacts", "mean CN", "plate / mm"]
    ts = quick_result.timeseries
    cn = fig.axes[2].get_lines()[0]
    assert np.array_equal(cn.get_xdata(), ts["time"] * 1e3)
    assert np.array_equal(cn.get_ydata(), ts["coordination"])
    assert np.array_equal(fig.axes[3].get_lines()[0].get_ydata(), ts["plate_z"] * 1e3)
    assert fig.axes[0].get_yscale() == "log"
    # A series with no sample gets no panel; the file's own names work too.
    old = copy.copy(quick_result)
    old.timeseries = {**ts, "dt": np.full_like(ts["dt"], np.nan)}
    fig = dem.plot.timeseries(old, quantities=("coordination", "dt", "plate_z", "max_speed"))
    assert [ax.get_ylabel() for ax in fig.axes] == ["mean CN", "plate / mm", "max speed / (m/s)"]
    # The plate's force, and each stage with a span named over its middle.
    fig = dem.plot.timeseries(quick_result, quantities=("plate_force",))
    assert np.array_equal(fig.axes[0].get_lines()[0].get_ydata(), ts["plate_force"])
    named = [t.get_text() for t in fig.axes[0].texts]
    assert named == [s["name"] for s in quick_result.stages if s["sim_time"] > 0], named
    with pytest.raises(ValueError, match="quantities: unknown \\['mass'\\]"):
        dem.plot.timeseries(quick_result, quantities=("cn", "mass"))
    with pytest.raises(ValueError, match="quantities: none of"):
        dem.plot.timeseries(old, quantities=("dt",))
