//! `dem.analyze`: the core analysis of arrays from Python, as the JSON of `dem analyze --json`.

use crate::errors;
use dem_core::analysis::{AnalysisOptions, Packing, analyze as core_analyze};
use dem_core::{Aabb, Vec3};
use numpy::{PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// Checks that `a` has `shape` (`None`: any length on that axis); names `what` otherwise.
fn check_shape(what: &str, a: &PyReadonlyArrayDyn<'_, f64>, shape: &[Option<usize>]) -> PyResult<()> {
    let got = a.shape();
    let ok = got.len() == shape.len() && got.iter().zip(shape).all(|(g, s)| s.is_none_or(|s| s == *g));
    if ok {
        return Ok(());
    }
    let want: Vec<String> = shape.iter().map(|s| s.map_or("N".to_string(), |s| s.to_string())).collect();
    let got: Vec<String> = got.iter().map(|g| g.to_string()).collect();
    Err(errors::config(format!(
        "{what}: expected an array of shape ({}), got shape ({})",
        want.join(", "),
        got.join(", ")
    )))
}

/// Analyses the packing; returns the report as JSON text.
#[pyfunction]
#[pyo3(signature = (positions, radii, r#box, cn_cutoff=1.01, grid=(10, 10, 14), rdf_max=3.0, rdf_bins=300))]
#[allow(clippy::too_many_arguments)]
pub fn analyze(
    py: Python<'_>,
    positions: PyReadonlyArrayDyn<'_, f64>,
    radii: PyReadonlyArrayDyn<'_, f64>,
    r#box: PyReadonlyArrayDyn<'_, f64>,
    cn_cutoff: f64,
    grid: (usize, usize, usize),
    rdf_max: f64,
    rdf_bins: usize,
) -> PyResult<String> {
    check_shape("positions", &positions, &[None, Some(3)])?;
    check_shape("radii", &radii, &[None])?;
    check_shape("box", &r#box, &[Some(2), Some(3)])?;
    let p = positions.as_array();
    let pos: Vec<Vec3> = p.outer_iter().map(|r| Vec3::new(r[0], r[1], r[2])).collect();
    let rad: Vec<f64> = radii.as_array().iter().copied().collect();
    let b: Vec<f64> = r#box.as_array().iter().copied().collect();
    if let Some(v) = b.iter().find(|v| !v.is_finite()) {
        return Err(errors::config(format!("box: corners must be finite, got {v}")));
    }
    let container = Aabb::new(Vec3::new(b[0], b[1], b[2]), Vec3::new(b[3], b[4], b[5]));
    let opts =
        AnalysisOptions { cn_cutoff, grid: [grid.0, grid.1, grid.2], rdf_max, rdf_bins, ..AnalysisOptions::default() };
    // In the fork-aware pool: a child forked after this ran (multiprocessing) can analyse too.
    let report = py.detach(|| {
        dem_core::fork::install(|| {
            let packing = Packing::new(&pos, &rad, container)?;
            core_analyze(&packing, &opts)
        })
    });
    let report = report.map_err(errors::analysis)?;
    serde_json::to_string(&report).map_err(|e| errors::raise(errors::Kind::Base, e.to_string()))
}
