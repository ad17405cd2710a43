//! Result files (from the CLI or from Python) as dicts of numpy arrays and plain values;
//! the Python layer wraps them in `dem.Result`.

use crate::errors;
use crate::report::report_dict;
use dem_core::Vec3;
use dem_core::analysis::AnalysisReport;
use dem_core::io::{ResultFile, Snapshot};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;

/// `(N, 3)` C-contiguous float64 array of `v`.
pub fn vec3_array<'py>(py: Python<'py>, v: &[Vec3]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = v.iter().flat_map(|x| [x.x, x.y, x.z]).collect();
    ndarray::Array2::from_shape_vec((v.len(), 3), flat).expect("3 values per row").into_pyarray(py)
}

fn f64_array<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    v.to_vec().into_pyarray(py)
}

/// The state arrays of `s` (and its step, time, stage, container) into `d`.
fn put_state(d: &Bound<'_, PyDict>, s: &Snapshot) -> PyResult<()> {
    let py = d.py();
    d.set_item("positions", vec3_array(py, &s.positions))?;
    d.set_item("radii", f64_array(py, &s.radii))?;
    d.set_item("velocities", vec3_array(py, &s.velocities))?;
    d.set_item("angular_velocities", vec3_array(py, &s.angular_velocities))?;
    d.set_item("materials", s.materials.clone().into_pyarray(py))?;
    if let Some(f) = &s.contact_forces {
        d.set_item("contact_forces", vec3_array(py, f))?;
    }
    let b = s.bounds;
    let corners = ndarray::arr2(&[[b.lo.x, b.lo.y, b.lo.z], [b.hi.x, b.hi.y, b.hi.z]]);
    d.set_item("bounds", corners.into_pyarray(py))?;
    // The container's kind and dimensions, and the side wall as the analysis takes it.
    let info = match &s.shape {
        None => dem_core::container::ContainerInfo::of_box(&b),
        Some(shape) => shape.describe(&b),
    };
    let fail = |e: serde_json::Error| errors::raise(errors::Kind::Base, e.to_string());
    d.set_item("container_json", serde_json::to_string(&info).map_err(fail)?)?;
    let shape = s.shape.as_ref().map(serde_json::to_string).transpose().map_err(fail)?;
    d.set_item("shape_json", shape)?;
    d.set_item("step", s.step)?;
    d.set_item("time", s.time)?;
    d.set_item("stage", &s.stage)?;
    Ok(())
}

/// Everything in the result file at `path`: final state (or, in an unfinished file, the last
/// snapshot; `complete` tells which), stages, time series, run information, case JSON and
/// the analysis (a dict, as `analyze` gives, or None).
#[pyfunction]
pub fn load(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let f = ResultFile::open(&path).map_err(errors::io)?;
    let d = PyDict::new(py);
    d.set_item("path", f.path().to_path_buf())?;
    let count = f.snapshot_count().map_err(errors::io)?;
    d.set_item("snapshot_count", count)?;
    let state = match f.final_state().map_err(errors::io)? {
        Some(s) => Some((s, true)),
        None if count > 0 => Some((f.snapshot(count - 1).map_err(errors::io)?, false)),
        None => None,
    };
    match state {
        Some((s, complete)) => {
            put_state(&d, &s)?;
            d.set_item("complete", complete)?;
        }
        None => {
            return Err(errors::raise(
                errors::Kind::File,
                format!("'{}' holds no particle state (the run stopped before its first snapshot)", path.display()),
            ));
        }
    }
    let stages = PyList::empty(py);
    for s in f.stages().map_err(errors::io)? {
        let r = PyDict::new(py);
        r.set_item("name", s.name)?;
        r.set_item("steps", s.steps)?;
        r.set_item("sim_time", s.sim_time)?;
        r.set_item("wall_seconds", s.wall_seconds)?;
        r.set_item("end_reason", s.end_reason)?;
        stages.append(r)?;
    }
    d.set_item("stages", stages)?;
    let ts = f.timeseries().map_err(errors::io)?;
    let t = PyDict::new(py);
    for (name, v) in [
        ("time", &ts.time),
        ("kinetic_energy", &ts.kinetic_energy),
        ("contacts", &ts.contacts),
        ("max_overlap", &ts.max_overlap),
        ("plate_z", &ts.plate_z),
        ("max_speed", &ts.max_speed),
        ("coordination", &ts.coordination),
        ("dt", &ts.dt),
        ("plate_force", &ts.plate_force),
    ] {
        t.set_item(name, f64_array(py, v))?;
    }
    d.set_item("timeseries", t)?;
    let info = f.info().map_err(errors::io)?;
    let i = PyDict::new(py);
    i.set_item("engine_version", &info.engine_version)?;
    i.set_item("seed", info.seed)?;
    i.set_item("contact_law", &info.contact_law)?;
    i.set_item("damping_mapping", &info.damping_mapping)?;
    i.set_item("threads", info.threads)?;
    i.set_item("created_unix", info.created_unix)?;
    i.set_item("case_text", &info.case_text)?;
    d.set_item("info", i)?;
    d.set_item("case_json", info.resolved_case_json)?;
    let analysis = match f.analysis_json().map_err(errors::io)? {
        Some(text) => {
            let report: AnalysisReport = serde_json::from_str(&text).map_err(|e| {
                errors::raise(
                    errors::Kind::File,
                    format!("'{}': /analysis: not an analysis report: {e}", path.display()),
                )
            })?;
            Some(report_dict(py, &report)?)
        }
        None => None,
    };
    d.set_item("analysis", analysis)?;
    Ok(d)
}

/// Snapshot `i` of the result file at `path`.
#[pyfunction]
pub fn snapshot(py: Python<'_>, path: PathBuf, i: usize) -> PyResult<Bound<'_, PyDict>> {
    let f = ResultFile::open(&path).map_err(errors::io)?;
    let n = f.snapshot_count().map_err(errors::io)?;
    if i >= n {
        return Err(pyo3::exceptions::PyIndexError::new_err(format!(
            "snapshot {i} out of range: '{}' has {n} snapshot(s)",
            path.display()
        )));
    }
    let s = f.snapshot(i).map_err(errors::io)?;
    let d = PyDict::new(py);
    put_state(&d, &s)?;
    Ok(d)
}
