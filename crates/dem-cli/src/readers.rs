//! File readers the case resolution needs (initial states, heights of earlier runs).

use dem_core::case::Readers;
use dem_core::{DemError, Result, Vec3};
use std::path::Path;

fn read_state(path: &Path) -> Result<(Vec<Vec3>, Vec<f64>, Option<Vec<Vec3>>)> {
    Err(DemError::invalid(path.display().to_string(), "initial-state files are not readable yet"))
}

fn read_height(path: &Path) -> Result<f64> {
    Err(DemError::invalid(path.display().to_string(), "result files are not readable yet"))
}

/// The readers of this build.
pub fn readers() -> Readers {
    Readers { state: read_state, height: read_height }
}
