"""Containers beyond the box from Python: the kind and dimensions of a result's container,
its analysis inside the side wall (as the run stored it, and from arrays), cells outside."""

import math
import os

import numpy as np
import pytest

import dem

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
QUICK = os.path.join(ROOT, "cases", "shapes", "quick")


def test_a_cylinder_result_gives_its_container_and_is_analysed_inside_it(tmp_path):
    r = dem.run(
        os.path.join(QUICK, "cylinder_gp1.toml"),
        overrides={"particles.count": 120, "container.height": 0.1e-3},
        output=tmp_path / "c.h5",
    )
    c = r.container
    assert c["kind"] == "cylinder" and c["radius"] == pytest.approx(0.085e-3) and c["center"] == [0.0, 0.0]
    assert c["volume"] == pytest.approx(math.pi * 0.085e-3**2 * 0.1e-3)
    # bounds stays the bounding box.
    assert np.allclose(r.bounds, [[-0.085e-3, -0.085e-3, 0.0], [0.085e-3, 0.085e-3, 0.1e-3]])
    assert np.all(np.hypot(r.positions[:, 0], r.positions[:, 1]) + r.radii <= 0.085e-3 * (1 + 1e-3))
    again = dem.analyze(r)
    assert again["porosity"] == r.analysis["porosity"]
    # The same from arrays with the cylinder named; without it, the box's porosity (larger).
    arrays = dem.analyze(r.positions, r.radii, r.bounds, container={"kind": "cylinder", "center": [0, 0], "radius": 0.085e-3})
    assert arrays["porosity"] == pytest.approx(again["porosity"], abs=1e-12)
    # Every sphere is inside both: the solid is the same, over pi/4 of the box's volume.
    boxed = dem.analyze(r.positions, r.radii, r.bounds)
    assert 1 - boxed["porosity"] == pytest.approx((1 - again["porosity"]) * math.pi / 4, abs=2e-3)
    # The corner cells of the 10 x 10 grid lie wholly outside the circle.
    cells = again["porosity_cells"]
    assert np.isnan(cells[0, 0, :]).all() and not np.isnan(cells[5, 5, :]).any()


def test_a_mesh_result_names_its_file_and_triangles(tmp_path):
    r = dem.run(
        os.path.join(QUICK, "mesh_gp1.toml"),
        overrides={"particles.count": 60, "container.mesh_scale": 0.63e-6},
        output=tmp_path / "m.h5",
    )
    c = r.container
    assert c["kind"] == "mesh" and c["triangles"] == 48 * 8 and c["mesh_file"].endswith("stepped_die.stl")
    assert dem.analyze(r)["porosity"] == r.analysis["porosity"]
    assert dem.load(tmp_path / "m.h5").container == c


def test_check_and_a_bad_container_name_the_field():
    info = dem.check(os.path.join(QUICK, "cylinder_ff.toml"))["container_info"]
    assert info["kind"] == "cylinder" and info["radius"] == pytest.approx(0.085e-3)
    with pytest.raises(dem.ConfigError, match="container.axis"):
        dem.check(os.path.join(QUICK, "cylinder_ff.toml"), overrides={"container.axis": "x"})
    with pytest.raises(dem.ConfigError, match="container"):
        dem.analyze(np.zeros((1, 3)), [1.0], [[-1, -1, -1], [1, 1, 1]], container={"kind": "sphere"})
