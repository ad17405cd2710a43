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
