//! Small builders shared by the physics tests.
#![allow(dead_code)]

use dem_core::contact::ContactLaw;
use dem_core::material::{DampingMapping, Material, MixingOptions, PairTable, WallMaterial};
use dem_core::particles::Particles;
use dem_core::simulation::{Settings, Simulation};
use dem_core::walls::BoxWalls;
use dem_core::{Aabb, Vec3};

/// Radius of the paper's particles (SPEC note A), m.
pub const R: f64 = 12.5e-6;

/// A pair table of one material against six identical walls.
pub fn table<L: ContactLaw>(mat: Material, wall: WallMaterial, mapping: DampingMapping) -> PairTable {
    PairTable::new(&[mat], &[wall; 6], MixingOptions::default(), |e| L::damping_factors(e, mapping)).unwrap()
}

/// A simulation of equal-material particles in `bounds`.
pub fn sim<L: ContactLaw>(
    pos: Vec<Vec3>,
    radius: Vec<f64>,
    bounds: Aabb,
    mat: Material,
    wall: WallMaterial,
    mapping: DampingMapping,
    dt: f64,
) -> Simulation<L> {
    let n = pos.len();
    let particles = Particles::new(pos, radius, vec![0; n], &[mat]).unwrap();
    let settings = Settings { dt, skin: 0.2 * R, max_radius: 0.0 };
    Simulation::new(particles, BoxWalls::closed(bounds), table::<L>(mat, wall, mapping), settings).unwrap()
}

/// The paper's material with restitution `e`.
pub fn paper_material(e: f64) -> Material {
    Material { restitution: e, ..Material::paper() }
}

/// A wall with the particle's elastic constants and the given friction.
pub fn wall(friction: f64) -> WallMaterial {
    WallMaterial { friction, ..WallMaterial::default() }
}

/// A big box around the origin, for contacts away from walls.
pub fn open_box() -> Aabb {
    Aabb::new(Vec3::repeat(-20.0 * R), Vec3::repeat(20.0 * R))
}
