//! Cases from Python: a TOML file, a dict (handed over as JSON text by the Python layer)
//! turned into TOML and loaded like a file, or TOML text with the folder its relative paths
//! resolve against (a run of a study handed over by the CLI); `dem.check`.

use crate::errors;
use dem_core::case::{LoadedCase, Readers, Resolved, load_case_file, load_case_str};
use pyo3::prelude::*;
use std::path::{Path, PathBuf};

/// Where a case comes from.
pub enum CaseSource {
    /// A TOML file.
    File(PathBuf),
    /// A dict of the same shape as the TOML, as JSON text.
    Json(String),
    /// TOML text; `source` names it in errors, `dir` resolves its relative paths.
    Toml { text: String, source: String, dir: PathBuf },
}

impl CaseSource {
    /// From the arguments of the native functions: exactly one of path, json, toml.
    pub fn from_args(path: Option<PathBuf>, json: Option<String>) -> PyResult<Self> {
        Self::from_text_args(path, json, None, None, None)
    }

    /// As [`CaseSource::from_args`], with TOML text (named `source`, its paths relative to
    /// `dir`) as a third way.
    pub fn from_text_args(
        path: Option<PathBuf>,
        json: Option<String>,
        toml: Option<String>,
        source: Option<String>,
        dir: Option<PathBuf>,
    ) -> PyResult<Self> {
        match (path, json, toml) {
            (Some(p), None, None) => Ok(CaseSource::File(p)),
            (None, Some(j), None) => Ok(CaseSource::Json(j)),
            (None, None, Some(text)) => Ok(CaseSource::Toml {
                text,
                source: source.unwrap_or_else(|| "<toml>".into()),
                dir: dir.unwrap_or_else(|| std::env::current_dir().unwrap_or_default()),
            }),
            _ => Err(errors::config("case: give a path to a TOML file, a dict or TOML text")),
        }
    }

    /// Loads the case with `overrides` (`key.path=value`, as the CLI's `--set`).
    pub fn load(&self, overrides: &[String]) -> PyResult<LoadedCase> {
        match self {
            CaseSource::File(p) => load_case_file(p, overrides).map_err(errors::dem),
            CaseSource::Json(j) => {
                let text = json_to_toml(j)?;
                // Relative paths in a dict case resolve against the current folder.
                let dir = std::env::current_dir().unwrap_or_default();
                load_case_str(&text, overrides, "<dict>", dir).map_err(errors::dem)
            }
            CaseSource::Toml { text, source, dir } => {
                load_case_str(text, overrides, source, dir.clone()).map_err(errors::dem)
            }
        }
    }
}

/// JSON object text -> TOML text (the same table).
fn json_to_toml(json: &str) -> PyResult<String> {
    let table: toml::Table = serde_json::from_str(json)
        .map_err(|e| errors::config(format!("<dict>: not a case table: {e} (None values have no TOML form)")))?;
    toml::to_string(&table).map_err(|e| errors::config(format!("<dict>: cannot be written as TOML: {e}")))
}

/// Resolves `lc` as a run would (reads initial-state files), without running it.
pub fn resolve(lc: &LoadedCase) -> PyResult<Resolved> {
    Resolved::new(lc, &Readers::files()).map_err(errors::dem)
}

/// `dem check`: the derived figures of a case, as JSON text (the CLI's `check --json`).
#[pyfunction]
#[pyo3(signature = (path=None, json=None, overrides=Vec::new()))]
pub fn check(path: Option<PathBuf>, json: Option<String>, overrides: Vec<String>) -> PyResult<String> {
    let lc = CaseSource::from_args(path, json)?.load(&overrides)?;
    let report = resolve(&lc)?.check_report();
    serde_json::to_string(&report).map_err(|e| errors::raise(errors::Kind::Base, e.to_string()))
}

/// Default result path: `out/<case name>.h5`, as the CLI.
pub fn default_output(name: &str) -> PathBuf {
    Path::new("out").join(format!("{name}.h5"))
}
