//! The Python the CLI hands work to: drawing a study's figures (`dem.plot`, matplotlib) and
//! sending a study's runs to a Dask scheduler (`dem.sweep`). The candidates, in order:
//! `$DEM_PYTHON` (e.g. the interpreter of `dem.study_paper`, which calls this CLI),
//! `.venv/bin/python` (the project's venv), `python3`.

use std::process::{Command, Stdio};

/// The interpreters to try, in order.
pub fn candidates() -> Vec<String> {
    let mut c: Vec<String> = std::env::var("DEM_PYTHON").ok().filter(|p| !p.is_empty()).into_iter().collect();
    c.extend([".venv/bin/python".to_string(), "python3".to_string()]);
    c
}

/// Runs `script` (`python -c`) with `args` on the first candidate that runs it to success;
/// whether one did. What it prints is dropped: a candidate without the modules fails quietly
/// and the next is tried.
pub fn run_script(script: &str, args: &[String]) -> bool {
    candidates().iter().any(|py| succeeds(py, script, args))
}

/// The first candidate that imports every module of `modules`.
pub fn with_modules(modules: &[&str]) -> Option<String> {
    let script = format!("import {}", modules.join(", "));
    candidates().into_iter().find(|py| succeeds(py, &script, &[]))
}

/// Whether `py -c script args...` exits with success (output dropped).
fn succeeds(py: &str, script: &str, args: &[String]) -> bool {
    Command::new(py)
        .args(["-c", script])
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}
