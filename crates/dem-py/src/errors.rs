//! Core errors as Python exceptions. The classes live in `dem/_errors.py` (a config error
//! must subclass both `dem.DemError` and `ValueError`, which a Rust-made type cannot); they
//! are looked up when an error is raised. The message is always the core's own.

use dem_core::DemError;
use dem_core::analysis::AnalysisError;
use dem_core::io::IoError;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::PyType;

/// The exception classes of `dem._errors`.
#[derive(Clone, Copy, Debug)]
pub enum Kind {
    /// `dem.ConfigError` (also a `ValueError`): bad case, option or array.
    Config,
    /// `dem.UnstableError` (also a `RuntimeError`): the run blew up.
    Unstable,
    /// `dem.FileError` (also an `OSError`): reading or writing a file failed.
    File,
    /// `dem.DemError`: anything else.
    Base,
}

impl Kind {
    fn class(self) -> &'static str {
        match self {
            Kind::Config => "ConfigError",
            Kind::Unstable => "UnstableError",
            Kind::File => "FileError",
            Kind::Base => "DemError",
        }
    }
}

/// A `dem` exception of `kind` with `message`.
pub fn raise(kind: Kind, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| {
        let class = py
            .import("dem._errors")
            .and_then(|m| m.getattr(kind.class()))
            .and_then(|c| c.cast_into::<PyType>().map_err(PyErr::from));
        match class {
            Ok(c) => PyErr::from_type(c, message),
            // Only when the Python layer is missing (the native module imported alone).
            Err(_) => PyRuntimeError::new_err(message),
        }
    })
}

/// Shorthand for a [`Kind::Config`] error.
pub fn config(message: impl Into<String>) -> PyErr {
    raise(Kind::Config, message)
}

/// Maps an engine error; `Interrupted` becomes `KeyboardInterrupt`.
pub fn dem(e: DemError) -> PyErr {
    let kind = match &e {
        DemError::InvalidParameter { .. } => Kind::Config,
        DemError::Unstable { .. } => Kind::Unstable,
        DemError::Io(_) => Kind::File,
        DemError::Interrupted { .. } => return PyKeyboardInterrupt::new_err(e.to_string()),
    };
    raise(kind, e.to_string())
}

/// Maps a result-file error.
pub fn io(e: IoError) -> PyErr {
    raise(Kind::File, e.to_string())
}

/// Maps a refused analysis input.
pub fn analysis(e: AnalysisError) -> PyErr {
    config(e.to_string())
}
