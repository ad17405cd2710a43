//! Analysis reports as Python dicts: the keys and values of `dem analyze --json`, with its
//! grids and curves handed over as numpy arrays made from the report's own vectors.

use crate::errors;
use dem_core::analysis::AnalysisReport;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;

/// A JSON value as the Python object `json.loads` would give.
fn json_to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_pyobject(py)?.into_any(),
            (None, Some(i)) => i.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(json_to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// Rows of equal length as an `(rows, cols)` float64 array; `None` becomes NaN (a cell with
/// no particle has no mean).
fn grid2<T: Copy>(rows: &[Vec<T>], value: impl Fn(T) -> f64) -> ndarray::Array2<f64> {
    let cols = rows.first().map_or(0, Vec::len);
    ndarray::Array2::from_shape_fn((rows.len(), cols), |(i, j)| value(rows[i][j]))
}

/// `report` as a dict: every key of the CLI's JSON, `porosity_cells` (nx, ny, nz),
/// `porosity_cells_mid` and `cn_map_*` (nx, ny), `rdf_r`, `rdf_g` float64 arrays and
/// `cn_histogram` int64.
pub fn report_dict<'py>(py: Python<'py>, report: &AnalysisReport) -> PyResult<Bound<'py, PyDict>> {
    let value = serde_json::to_value(report).map_err(|e| errors::raise(errors::Kind::Base, e.to_string()))?;
    let d = PyDict::new(py);
    for (k, v) in value.as_object().into_iter().flatten() {
        d.set_item(k, json_to_py(py, v)?)?;
    }
    let cells = &report.porosity_cells;
    let (ny, nz) = (cells.first().map_or(0, Vec::len), cells.first().and_then(|c| c.first()).map_or(0, Vec::len));
    let c3 = ndarray::Array3::from_shape_fn((cells.len(), ny, nz), |(i, j, k)| cells[i][j][k]);
    d.set_item("porosity_cells", c3.into_pyarray(py))?;
    d.set_item("porosity_cells_mid", grid2(&report.porosity_cells_mid, |x| x).into_pyarray(py))?;
    d.set_item("cn_map_mid", grid2(&report.cn_map_mid, |x| x.unwrap_or(f64::NAN)).into_pyarray(py))?;
    d.set_item("cn_map_column", grid2(&report.cn_map_column, |x| x.unwrap_or(f64::NAN)).into_pyarray(py))?;
    d.set_item("rdf_r", report.rdf_r.clone().into_pyarray(py))?;
    d.set_item("rdf_g", report.rdf_g.clone().into_pyarray(py))?;
    let hist: Vec<i64> = report.cn_histogram.iter().map(|&c| c as i64).collect();
    d.set_item("cn_histogram", hist.into_pyarray(py))?;
    Ok(d)
}
