//! # dem-py
//!
//! The native part (`dem._dem`) of the Python module `dem`. It only converts and forwards:
//! cases and overrides in, core calls, numpy arrays and dicts out. The Python layer
//! (`python/dem/`) builds the public API (`dem.run`, `dem.load`, `dem.Result`, ...) on it,
//! and defines the exception tree that [`errors`] raises.
#![warn(missing_docs)]

mod analyze;
mod case;
mod errors;
mod report;
mod result;
mod run;

use pyo3::prelude::*;

/// The native module `dem._dem`.
#[pymodule]
#[pyo3(name = "_dem")]
fn dem_native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::run_job, m)?)?;
    m.add_function(wrap_pyfunction!(run::resume, m)?)?;
    m.add_function(wrap_pyfunction!(case::check, m)?)?;
    m.add_function(wrap_pyfunction!(result::load, m)?)?;
    m.add_function(wrap_pyfunction!(result::snapshot, m)?)?;
    m.add_function(wrap_pyfunction!(analyze::analyze, m)?)?;
    m.add("ANALYSIS_DEFAULTS", analyze::defaults(m.py())?)?;
    Ok(())
}
