//! Invariants of the integrator with no dissipation: free fall follows the parabola, and
//! an elastic, frictionless gas in a closed box keeps its energy.

use crate::common::*;
use dem_core::contact::{Frictionless, Hertz, Law, NoDamping};
use dem_core::effects::{Gravity, NoGravity, NoGrowth};
use dem_core::material::DampingMapping;
use dem_core::{Aabb, Vec3};
use rand::{RngExt, SeedableRng, rngs::StdRng};

type ElasticGas = Law<Hertz, NoDamping, Frictionless>;

#[test]
fn free_fall_matches_the_parabola() {
    let b = Aabb::from_size(1e-3, 1e-3, 1e-2);
    let z0 = 9e-3;
    let mut s = sim::<ElasticGas>(
        vec![Vec3::new(5e-4, 5e-4, z0)],
        vec![R],
        b,
        paper_material(1.0),
        wall(0.0),
        DampingMapping::Paper,
        1e-6,
    );
    s.particles.vel[0] = Vec3::new(1e-3, 0.0, 0.05);
    s.refresh();
    let g = Gravity::earth();
    for _ in 0..20_000 {
        s.step(&g, &mut NoGrowth);
    }
    let t = s.time;
    let z = z0 + 0.05 * t - 0.5 * 9.81 * t * t;
    let p = s.particles.pos[0];
    // Velocity Verlet is exact for constant acceleration: only rounding remains.
    assert!((p.z - z).abs() < 1e-12, "z = {}, parabola {z}", p.z);
    assert!((p.x - (5e-4 + 1e-3 * t)).abs() < 1e-15);
    assert!((s.particles.vel[0].z - (0.05 - 9.81 * t)).abs() < 1e-12);
}

#[test]
fn elastic_gas_keeps_its_energy() {
    let mut rng = StdRng::seed_from_u64(42);
    // 1000 particles on a jittered 10x10x10 lattice of pitch 3.2 R: solid fraction ~0.13.
    let pitch = 3.2 * R;
    let side = 10.0 * pitch;
    let mut pos = Vec::new();
    for i in 0..10 {
        for j in 0..10 {
            for k in 0..10 {
                let jitter =
                    Vec3::new(rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5));
                pos.push(Vec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * pitch + jitter * 0.2 * R);
            }
        }
    }
    let n = pos.len();
    let b = Aabb::from_size(side, side, side);
    let mut s = sim::<ElasticGas>(pos, vec![R; n], b, paper_material(1.0), wall(0.0), DampingMapping::Paper, 1e-8);
    for v in s.particles.vel.iter_mut() {
        *v = Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)) * 0.1;
    }
    s.refresh();
    let energy = |s: &dem_core::simulation::Simulation<ElasticGas>| s.particles.kinetic_energy() + s.contact_energy();
    let e0 = energy(&s);
    let mut collisions = 0;
    let mut worst = 0.0f64;
    for k in 0..100_000 {
        s.step(&NoGravity, &mut NoGrowth);
        if k % 1000 == 0 {
            collisions += s.contact_count();
            worst = worst.max((energy(&s) / e0 - 1.0).abs());
        }
    }
    worst = worst.max((energy(&s) / e0 - 1.0).abs());
    assert!(collisions > 50, "the gas must collide ({collisions} contacts sampled)");
    assert!(s.particles.pos.iter().all(|p| b.contains(p)), "no particle leaves the box");
    assert!(worst < 1e-4, "energy drifted by {worst:e}");
    println!("energy error {worst:e} over 1e5 steps, {collisions} sampled contacts");
}
