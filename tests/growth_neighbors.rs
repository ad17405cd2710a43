//! Growing particles never lose a contact to the neighbour list: at every step every pair
//! that touches (brute force) is listed, while radii grow from 1% to full size.

use crate::common::*;
use dem_core::contact::HertzLaw;
use dem_core::effects::{ExponentialGrowth, Gravity, Growth};
use dem_core::material::DampingMapping;
use dem_core::neighbor::brute_force_pairs;
use dem_core::particles::Particles;
use dem_core::simulation::{Settings, Simulation};
use dem_core::walls::BoxWalls;
use dem_core::{Aabb, Vec3};
use rand::{RngExt, SeedableRng, rngs::StdRng};
use std::collections::HashSet;

#[test]
fn growth_keeps_every_contact_listed() {
    let mut rng = StdRng::seed_from_u64(3);
    let n = 700;
    let side = 16.0 * R;
    let b = Aabb::from_size(side, side, side);
    let target: Vec<f64> = (0..n).map(|_| R * rng.random_range(0.6..1.0)).collect();
    let xi = 0.01;
    let pos: Vec<Vec3> = (0..n)
        .map(|_| Vec3::new(rng.random_range(R..side - R), rng.random_range(R..side - R), rng.random_range(R..side - R)))
        .collect();
    let mat = paper_material(0.5);
    let radius: Vec<f64> = target.iter().map(|r| r * xi).collect();
    let particles = Particles::new(pos, radius, vec![0; n], &[mat]).unwrap();
    let settings = Settings { dt: 1e-8, skin: 0.1 * R, max_radius: R };
    let table = table::<HertzLaw>(mat, wall(0.0), DampingMapping::Paper);
    let mut s = Simulation::<HertzLaw>::new(particles, BoxWalls::closed(b), table, settings).unwrap();
    // Fast growth: full size in ~4.6 T = 46 us, 4600 steps; the fill reaches ~0.5.
    let mut growth = ExponentialGrowth::new(target, xi, 1e-5, 0.0);
    let g = Gravity::earth();
    let mut checked = 0;
    let mut k = 0;
    while !growth.done() || k < 6000 {
        s.step(&g, &mut growth);
        k += 1;
        let listed: HashSet<_> = s.neighbors().pairs().collect();
        let p = &s.particles;
        for pair in brute_force_pairs(&p.pos, &p.radius, 0.0) {
            assert!(listed.contains(&pair), "step {k}: contact {pair:?} missing from the list");
            checked += 1;
        }
        assert!(k < 20_000);
    }
    assert!(s.neighbors().builds() > 5, "growth must force rebuilds ({})", s.neighbors().builds());
    assert!(checked > 50_000, "contacts checked: {checked}");
    assert!(s.particles.pos.iter().all(|q| q.iter().all(|c| c.is_finite())));
}

#[test]
fn gp1_anchor_growth_misses_no_contact() {
    // The anchors' GP1 seeds (a corner of the box, ~1400 particles at 1/100 of d = 25 um)
    // grown at T = 10 us, 4.6 T to full size, against the brute-force oracle every 5 steps.
    let Some(seeds) = dem_suite::bench_states::Packing::anchor("gp1_init") else {
        eprintln!("skipping: ../shared/anchors/data/gp1_init.data not found");
        return;
    };
    let seeds = seeds.sub_box(0.55).sorted();
    let target: Vec<f64> = seeds.radii.iter().map(|r| r * 100.0).collect();
    let mat = paper_material(0.5);
    let n = seeds.len();
    let particles = Particles::new(seeds.pos.clone(), seeds.radii.clone(), vec![0; n], &[mat]).unwrap();
    let settings = Settings { dt: 1e-8, skin: 2.5e-6, max_radius: 12.5e-6 };
    let table = table::<HertzLaw>(mat, wall(0.0), DampingMapping::Paper);
    let mut s = Simulation::<HertzLaw>::new(particles, BoxWalls::closed(seeds.bounds), table, settings).unwrap();
    let mut growth = ExponentialGrowth::new(target, 0.01, 1e-5, 0.0);
    let g = Gravity::earth();
    let (mut checked, mut k) = (0, 0);
    while !growth.done() {
        s.step(&g, &mut growth);
        k += 1;
        if k % 5 == 0 {
            let listed: HashSet<_> = s.neighbors().pairs().collect();
            let p = &s.particles;
            let missed = brute_force_pairs(&p.pos, &p.radius, 0.0)
                .into_iter()
                .inspect(|_| checked += 1)
                .filter(|q| !listed.contains(q))
                .count();
            assert_eq!(missed, 0, "step {k}: {missed} touching pairs missing from the list");
        }
        assert!(k < 20_000);
    }
    assert!(n > 1000 && checked > 100_000, "{n} particles, contacts checked: {checked}");
    assert!(s.neighbors().builds() > 5, "growth must force rebuilds ({})", s.neighbors().builds());
}
