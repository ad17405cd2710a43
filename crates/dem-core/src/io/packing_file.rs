//! A final packing from any file the engine can compare: one of its result files (the
//! `/final` state, with the material and gravity of the case that made it) or a LAMMPS /
//! LIGGGHTS text dump (the material then comes from the caller).

use super::lammps_dump::{is_lammps_dump, read_lammps_dump};
use super::{IoError, IoResult, ResultFile};
use crate::analysis::sphere_box::sphere_volume;
use crate::case::Case;
use crate::material::Material;
use crate::math::{Aabb, Vec3};
use std::path::Path;

/// A packing as read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct PackingFile {
    /// Centres, m.
    pub positions: Vec<Vec3>,
    /// Radii, m.
    pub radii: Vec<f64>,
    /// The container (with the plate where it ended).
    pub bounds: Aabb,
    /// Velocities, m/s, when the file has them.
    pub velocities: Option<Vec<Vec3>>,
    /// Net force on each particle (contacts, walls, body forces), N, when the file has it.
    pub net_force: Option<Vec<Vec3>>,
    /// The particle material, when the file records it (result files).
    pub material: Option<Material>,
    /// Simulated time of the state, s (`None` for dumps, which give only a timestep).
    pub time: Option<f64>,
}

/// Reads the final packing of the result file or LAMMPS dump at `path`.
pub fn read_packing(path: impl AsRef<Path>) -> IoResult<PackingFile> {
    let path = path.as_ref();
    if is_lammps_dump(path) {
        let f = read_lammps_dump(path)?;
        return Ok(PackingFile {
            positions: f.positions,
            radii: f.radii,
            bounds: f.bounds,
            velocities: f.velocities,
            net_force: f.forces,
            material: None,
            time: None,
        });
    }
    let file = ResultFile::open(path)?;
    let last = file.final_state()?.ok_or_else(|| IoError::NotResult {
        path: path.to_path_buf(),
        missing: "no final state (/final): the run did not finish".into(),
    })?;
    let info = file.info()?;
    let case: Case = serde_json::from_str(&info.resolved_case_json).map_err(|e| IoError::NotResult {
        path: path.to_path_buf(),
        missing: format!("its case (/info resolved_case_json) does not read: {e}"),
    })?;
    let g = if case.effects.gravity { Vec3::from(case.effects.gravity_acceleration) } else { Vec3::zeros() };
    let rho = case.material.density;
    let net_force = last
        .contact_forces
        .as_ref()
        .map(|f| f.iter().zip(&last.radii).map(|(f, &r)| f + rho * sphere_volume(r) * g).collect());
    Ok(PackingFile {
        net_force,
        velocities: Some(last.velocities),
        positions: last.positions,
        radii: last.radii,
        bounds: last.bounds,
        material: Some(case.material),
        time: Some(last.time),
    })
}
