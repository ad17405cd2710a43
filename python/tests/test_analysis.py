"""dem.analyze against independent computations on a random packing: CN counts exactly
(scipy cKDTree), g(r) by brute force with Monte-Carlo shell volumes, porosity by
Monte-Carlo within 4 standard errors."""

from __future__ import annotations

from typing import Dict, Tuple

import numpy as np
import pytest

import dem

spatial = pytest.importorskip("scipy.spatial")

BOX = np.array([[0.0, 0.0, 0.0], [1.0, 1.2, 0.9]])
CUT = 1.3


@pytest.fixture(scope="module")
def packing() -> Tuple[np.ndarray, np.ndarray]:
    """Random sequential addition of non-overlapping spheres, centres in the box (so some
    stick out through the walls): about 700 spheres, solid fraction about 0.3."""
    rng = np.random.default_rng(7)
    pos = np.empty((0, 3))
    rad = np.empty(0)
    lo, hi = BOX
    while len(rad) < 700:
        x = rng.uniform(lo, hi)
        r = rng.uniform(0.045, 0.055)
        if len(rad) == 0 or np.all(np.linalg.norm(pos - x, axis=1) >= rad + r):
            pos = np.vstack([pos, x])
            rad = np.append(rad, r)
    return np.ascontiguousarray(pos), rad


@pytest.fixture(scope="module")
def report(packing: Tuple[np.ndarray, np.ndarray]) -> Dict:
    pos, rad = packing
    return dem.analyze(pos, rad, BOX, cn_cutoff=CUT, grid=(2, 2, 2), rdf_max=3.0, rdf_bins=30)


def test_shapes(report: Dict) -> None:
    assert report["porosity_cells"].shape == (2, 2, 2)
    assert report["porosity_cells_mid"].shape == (2, 2)
    assert report["cn_map_mid"].shape == (2, 2) and report["cn_map_column"].shape == (2, 2)
    assert report["rdf_r"].shape == (30,) and report["rdf_g"].shape == (30,)
    assert report["cn_histogram"].dtype == np.int64
    assert report["n_particles"] == 700 and report["n_overlaps"] == 0


def test_coordination_exact(packing: Tuple[np.ndarray, np.ndarray], report: Dict) -> None:
    pos, rad = packing
    tree = spatial.cKDTree(pos)
    pairs = tree.query_pairs(CUT * 2 * rad.max(), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    close = np.linalg.norm(pos[i] - pos[j], axis=1) <= CUT * (rad[i] + rad[j])
    cn = np.bincount(np.concatenate([i[close], j[close]]), minlength=len(rad))
    assert cn.sum() > 100, "the cutoff should give a fair number of contacts"
    hist = np.bincount(cn)
    got = report["cn_histogram"]
    assert np.array_equal(np.trim_zeros(got, "b"), hist)
    assert report["cn_mean"] == pytest.approx(cn.mean(), abs=1e-12)
    assert report["cn_std"] == pytest.approx(cn.std(), abs=1e-12)
    lo, hi = BOX
    walls = ((pos - lo) <= CUT * rad[:, None]).sum() + ((hi - pos) <= CUT * rad[:, None]).sum()
    assert report["cn_wall_contacts"] == walls


def _mc_solid(pos: np.ndarray, rad: np.ndarray, pts: np.ndarray) -> np.ndarray:
    # Spheres do not overlap and radii differ by < 25 %: a point inside a sphere has that
    # sphere's centre among its 4 nearest.
    d, k = spatial.cKDTree(pos).query(pts, k=4)
    return np.any(d < rad[k], axis=1)


def test_porosity_monte_carlo(packing: Tuple[np.ndarray, np.ndarray], report: Dict) -> None:
    pos, rad = packing
    rng = np.random.default_rng(11)
    lo, hi = BOX
    m = 400_000
    pts = rng.uniform(lo, hi, (m, 3))
    void = ~_mc_solid(pos, rad, pts)
    p = void.mean()
    se = np.sqrt(p * (1 - p) / m)
    assert abs(report["porosity"] - p) < 4 * se, (report["porosity"], p, se)
    # Per cell of the 2 x 2 x 2 grid.
    cell = np.floor((pts - lo) / (hi - lo) * 2).astype(int).clip(0, 1)
    for a in range(2):
        for b in range(2):
            for c in range(2):
                sel = (cell[:, 0] == a) & (cell[:, 1] == b) & (cell[:, 2] == c)
                pc, mc = void[sel].mean(), sel.sum()
                se = np.sqrt(pc * (1 - pc) / mc)
                assert abs(report["porosity_cells"][a, b, c] - pc) < 4 * se


def test_rdf_brute_force(packing: Tuple[np.ndarray, np.ndarray], report: Dict) -> None:
    pos, rad = packing
    n, bins, rmax_d = len(rad), 30, 3.0
    d = 2 * rad.mean()
    edges = np.linspace(0, rmax_d * d, bins + 1)
    # Numerator: ordered pairs by distance, brute force.
    diff = pos[:, None, :] - pos[None, :, :]
    dist = np.sqrt((diff**2).sum(-1))[~np.eye(n, dtype=bool)]
    counts = np.histogram(dist, edges)[0].astype(float)
    # Denominator: sum over reference particles of the shell volume inside the box, by
    # Monte-Carlo (pairs with uniform random points; count_neighbors is cumulative).
    rng = np.random.default_rng(5)
    lo, hi = BOX
    m = 200_000
    pts = rng.uniform(lo, hi, (m, 3))
    cum = spatial.cKDTree(pos).count_neighbors(spatial.cKDTree(pts), edges).astype(float)
    shell_pairs = np.diff(cum)
    vol = np.prod(hi - lo)
    shell_vol = shell_pairs * vol / m
    rho = (n - 1) / vol
    ok = shell_pairs > 0
    g = np.zeros(bins)
    g[ok] = counts[ok] / (rho * shell_vol[ok])
    got = report["rdf_g"]
    assert np.allclose(report["rdf_r"], (np.arange(bins) + 0.5) * rmax_d / bins)
    # Relative error of the Monte-Carlo volume ~ 1 / sqrt(pairs); allow 5 of those.
    tol = 5 * g / np.sqrt(np.maximum(shell_pairs, 1)) + 1e-12
    assert np.all(np.abs(got - g) <= tol), np.c_[got, g, tol]
    # Spheres do not overlap: nothing below the smallest contact distance.
    assert np.all(got[report["rdf_r"] < 0.8] == 0)
    assert got[(report["rdf_r"] > 1.5)].mean() == pytest.approx(1.0, abs=0.15)
