"""What a result offers other tools, read back by readers that share no code with the engine:
the XDMF sidecar by VTK's XDMF reader (ParaView's) and meshio's time-series reader, `dem export`'s
.vtu/.pvd by meshio and VTK, its LAMMPS dumps by ASE (and numpy), its CSV by the csv module and
numpy. Every value must equal what dem.load reads from the HDF5 file, exactly: the exports
print each number in its shortest round-trip form."""

from __future__ import annotations

import csv
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Dict, List

import meshio
import numpy as np
import pytest
from ase.calculators.lammps import convert
from ase.io import read as ase_read
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
from vtkmodules.vtkIOXdmf2 import vtkXdmfReader
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

import dem

State = Dict[str, Any]


def _states(r: dem.Result) -> List[State]:
    """The states in time order as the XDMF and `--all-snapshots` list them: every snapshot,
    then the final state unless it is the last snapshot's step."""
    states = [r.snapshot(i) for i in range(r.snapshot_count)]
    if not states or states[-1]["step"] != r.step:
        final = {k: getattr(r, k) for k in ("positions", "radii", "velocities", "angular_velocities", "materials", "bounds")}
        states.append({**final, "step": r.step, "time": r.time})
    return states


def _export(cli: Path, result: dem.Result, *args: Any) -> None:
    subprocess.run([cli, "export", result.path, *args], check=True, capture_output=True)


def _point_arrays(data: Any) -> Dict[str, np.ndarray]:
    pd = data.GetPointData()
    return {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)) for i in range(pd.GetNumberOfArrays())}


def _same_as_state(points: np.ndarray, arrays: Dict[str, np.ndarray], s: State) -> None:
    assert np.array_equal(points, s["positions"])
    assert np.array_equal(arrays["radius"], s["radii"])
    assert np.array_equal(arrays["velocity"], s["velocities"])
    assert np.array_equal(arrays["angular_velocity"], s["angular_velocities"])
    assert np.array_equal(arrays["material"], s["materials"])


def test_vtk_reads_the_xdmf_sidecar(quick_result: dem.Result) -> None:
    states = _states(quick_result)
    reader = vtkXdmfReader()
    reader.SetFileName(str(Path(quick_result.path).with_suffix(".xdmf")))
    reader.UpdateInformation()
    times = reader.GetOutputInformation(0).Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    assert np.array_equal(times, [s["time"] for s in states])
    for t, s in zip(times, states):
        reader.UpdateTimeStep(t)
        grid = reader.GetOutputDataObject(0)
        assert grid.GetNumberOfPoints() == len(quick_result) == grid.GetNumberOfCells()
        arrays = _point_arrays(grid)
        _same_as_state(vtk_to_numpy(grid.GetPoints().GetData()), arrays, s)
        assert np.array_equal(arrays["position"], s["positions"])
        assert np.array_equal(arrays["contact_force"], s["contact_forces"])


def test_meshio_reads_the_xdmf_sidecar_as_a_time_series(quick_result: dem.Result) -> None:
    # meshio's time series hold one mesh, the first grid's; the moving centres come with each
    # step as the point data "position".
    states = _states(quick_result)
    with meshio.xdmf.TimeSeriesReader(Path(quick_result.path).with_suffix(".xdmf")) as reader:
        points, cells = reader.read_points_cells()
        assert np.array_equal(points, states[0]["positions"])
        assert [(c.type, len(c.data)) for c in cells] == [("vertex", len(quick_result))]
        assert reader.num_steps == len(states)
        for k, s in enumerate(states):
            t, point_data, _ = reader.read_data(k)
            assert t == s["time"]
            _same_as_state(point_data["position"], point_data, s)


def test_vtu_reads_back_in_meshio_and_vtk(cli: Path, quick_result: dem.Result, tmp_path: Path) -> None:
    s = quick_result.snapshot(1)
    out = tmp_path / "s1.vtu"
    _export(cli, quick_result, "--snapshot", "1", "-o", out)
    m = meshio.read(out)
    assert [(c.type, len(c.data)) for c in m.cells] == [("vertex", len(quick_result))]
    _same_as_state(m.points, m.point_data, s)
    assert np.array_equal(m.field_data["TimeValue"], [s["time"]])
    r = vtkXMLUnstructuredGridReader()
    r.SetFileName(str(out))
    r.Update()
    grid = r.GetOutput()
    arrays = _point_arrays(grid)
    _same_as_state(vtk_to_numpy(grid.GetPoints().GetData()), arrays, s)
    # The coordination written per particle is the analysis's: same histogram, same mean.
    a = dem.analyze(s["positions"], s["radii"], s["bounds"])
    cn = arrays["coordination"]
    assert np.array_equal(np.bincount(cn, minlength=len(a["cn_histogram"])), a["cn_histogram"])
    assert cn.mean() == pytest.approx(a["cn_mean"], rel=1e-12)


def test_pvd_collects_every_state_as_vtu(cli: Path, quick_result: dem.Result, tmp_path: Path) -> None:
    states = _states(quick_result)
    out = tmp_path / "movie.pvd"
    _export(cli, quick_result, "-o", out)
    sets = ET.parse(out).getroot().findall("./Collection/DataSet")
    assert [float(d.get("timestep", "nan")) for d in sets] == [s["time"] for s in states]
    for d, s in zip(sets, states):
        m = meshio.read(tmp_path / d.get("file", ""))
        _same_as_state(m.points, m.point_data, s)


def test_lammps_dump_reads_back_in_ase(cli: Path, quick_result: dem.Result, tmp_path: Path) -> None:
    states = _states(quick_result)
    out = tmp_path / "all.dump"
    _export(cli, quick_result, "--all-snapshots", "-o", out)
    frames = ase_read(out, index=":", format="lammps-dump-text")
    assert len(frames) == len(states)
    per_ase = convert(1.0, "velocity", "metal", "ASE")  # ASE reads LAMMPS metal units
    for atoms, s in zip(frames, states):
        assert atoms.info["timestep"] == s["step"]
        assert np.array_equal(atoms.get_positions(), s["positions"])
        assert np.allclose(atoms.get_velocities() / per_ase, s["velocities"], rtol=1e-15, atol=0.0)
        assert np.array_equal(atoms.arrays["type"], s["materials"] + 1)
        lo, hi = s["bounds"]
        assert np.array_equal(np.diag(atoms.cell.array), hi - lo)
        assert np.array_equal(atoms.get_celldisp().ravel(), lo)
    # The columns ASE drops (radius, angular velocity), read by numpy from the last frame.
    text = out.read_text().splitlines()
    header = max(i for i, line in enumerate(text) if line.startswith("ITEM: ATOMS"))
    cols = text[header].split()[2:]
    assert cols == "id type x y z radius vx vy vz omegax omegay omegaz".split()
    rows = np.loadtxt(text[header + 1 :])
    assert np.array_equal(rows[:, cols.index("radius")], states[-1]["radii"])
    omega = rows[:, [cols.index(c) for c in ("omegax", "omegay", "omegaz")]]
    assert np.array_equal(omega, states[-1]["angular_velocities"])


def test_csv_reads_back_in_csv_and_numpy(cli: Path, quick_result: dem.Result, tmp_path: Path) -> None:
    s = quick_result.snapshot(0)
    out = tmp_path / "seeds.csv"
    _export(cli, quick_result, "--snapshot", "0", "-o", out)
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["x", "y", "z", "r", "vx", "vy", "vz"]
    assert np.array_equal([[float(r[c]) for c in "xyz"] for r in rows], s["positions"])
    assert np.array_equal([float(r["r"]) for r in rows], s["radii"])
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.array_equal(table[:, 4:7], s["velocities"])
