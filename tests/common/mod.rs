//! Small builders shared by the physics tests.
#![allow(dead_code)]

use dem_core::contact::ContactLaw;
use dem_core::material::{DampingMapping, Material, MixingOptions, PairTable, WallMaterial};
use dem_core::neighbor::spatial_order;
use dem_core::particles::Particles;
use dem_core::simulation::{Settings, Simulation};
use dem_core::walls::BoxWalls;
use dem_core::{Aabb, Vec3};
use rand::{RngExt, SeedableRng, rngs::StdRng};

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

/// A jostled lattice with random sizes, velocities and spins: many contacts, some overlaps
/// deep into the edge window, some pairs just apart. Stored in Morton order, as generated
/// particles are, so blocks are compact regions.
pub fn jostled_lattice(n_side: usize, seed: u64) -> (Vec<Vec3>, Vec<f64>, Vec<Vec3>, Vec<Vec3>, Aabb) {
    let mut rng = StdRng::seed_from_u64(seed);
    let a = 2.0 * R;
    let side = (n_side as f64 + 1.0) * a;
    let b = Aabb::from_size(side, side, side);
    let mut pos = Vec::new();
    for z in 0..n_side {
        for y in 0..n_side {
            for x in 0..n_side {
                let jitter = Vec3::from_fn(|_, _| rng.random_range(-0.04..0.04) * a);
                pos.push(Vec3::new(x as f64 + 1.0, y as f64 + 1.0, z as f64 + 1.0) * a + jitter);
            }
        }
    }
    let order = spatial_order(&pos, &b, a);
    let pos: Vec<Vec3> = order.iter().map(|&i| pos[i as usize]).collect();
    let n = pos.len();
    let rad = (0..n).map(|_| R * rng.random_range(0.97..1.03)).collect();
    let vel = (0..n).map(|_| Vec3::from_fn(|_, _| rng.random_range(-0.05..0.05))).collect();
    let omega = (0..n).map(|_| Vec3::from_fn(|_, _| rng.random_range(-2e3..2e3))).collect();
    (pos, rad, vel, omega, b)
}
