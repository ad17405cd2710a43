//! `dem.analyze`: the core analysis of arrays from Python, with the keys of `dem analyze --json`.

use crate::errors;
use crate::report::report_dict;
use dem_core::analysis::{AnalysisOptions, Packing, analyze as core_analyze};
use dem_core::container::Shape;
use dem_core::{Aabb, Vec3};
use numpy::{PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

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

/// The engine's analysis defaults (those of `dem analyze`), for the Python layer's docs and
/// signatures: `cn_cutoff`, `grid`, `rdf_max`, `rdf_bins`.
pub fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let o = AnalysisOptions::default();
    let d = PyDict::new(py);
    d.set_item("cn_cutoff", o.cn_cutoff)?;
    d.set_item("grid", (o.grid[0], o.grid[1], o.grid[2]))?;
    d.set_item("rdf_max", o.rdf_max)?;
    d.set_item("rdf_bins", o.rdf_bins)?;
    Ok(d)
}

/// Analyses the packing; returns the report as a dict of numpy arrays and plain values.
/// An option left `None` takes the engine's default ([`AnalysisOptions::default`]).
#[pyfunction]
#[pyo3(signature = (positions, radii, bounds, cn_cutoff=None, grid=None, rdf_max=None, rdf_bins=None, shape=None))]
#[allow(clippy::too_many_arguments)]
pub fn analyze<'py>(
    py: Python<'py>,
    positions: PyReadonlyArrayDyn<'_, f64>,
    radii: PyReadonlyArrayDyn<'_, f64>,
    bounds: PyReadonlyArrayDyn<'_, f64>,
    cn_cutoff: Option<f64>,
    grid: Option<(usize, usize, usize)>,
    rdf_max: Option<f64>,
    rdf_bins: Option<usize>,
    shape: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    // The side wall, as a result gives it (`shape_json`) or as its geometry alone.
    let shape: Option<Shape> = match shape {
        None => None,
        Some(s) => {
            let record = serde_json::from_str::<dem_core::container::ShapeRecord>(&s).or_else(|_| {
                serde_json::from_str(&s).map(|geometry| dem_core::container::ShapeRecord { geometry, mesh: None })
            });
            let record = record.map_err(|e| errors::config(format!("container: {e}")))?;
            Some(Shape::from_record(record).map_err(|e| errors::config(e.to_string()))?)
        }
    };
    check_shape("positions", &positions, &[None, Some(3)])?;
    check_shape("radii", &radii, &[None])?;
    check_shape("bounds", &bounds, &[Some(2), Some(3)])?;
    let p = positions.as_array();
    let pos: Vec<Vec3> = p.outer_iter().map(|r| Vec3::new(r[0], r[1], r[2])).collect();
    let rad: Vec<f64> = radii.as_array().iter().copied().collect();
    let b: Vec<f64> = bounds.as_array().iter().copied().collect();
    if let Some(v) = b.iter().find(|v| !v.is_finite()) {
        return Err(errors::config(format!("bounds: corners must be finite, got {v}")));
    }
    let container = Aabb::new(Vec3::new(b[0], b[1], b[2]), Vec3::new(b[3], b[4], b[5]));
    let d = AnalysisOptions::default();
    let opts = AnalysisOptions {
        cn_cutoff: cn_cutoff.unwrap_or(d.cn_cutoff),
        grid: grid.map_or(d.grid, |g| [g.0, g.1, g.2]),
        rdf_max: rdf_max.unwrap_or(d.rdf_max),
        rdf_bins: rdf_bins.unwrap_or(d.rdf_bins),
        ..d
    };
    // In the fork-aware pool: a child forked after this ran (multiprocessing) can analyse too.
    let report = py.detach(|| {
        dem_core::fork::install(|| {
            let packing = Packing::new(&pos, &rad, container)?.within(shape.as_ref());
            core_analyze(&packing, &opts)
        })
    });
    report_dict(py, &report.map_err(errors::analysis)?)
}
