//! Particle-steps per second of a full step (neighbour check, forces, integration) on the
//! anchors' 5000-particle states, Hertz-Mindlin with the paper's material, dt 1e-8, skin
//! 2.5e-6 m as in the LAMMPS/LIGGGHTS decks; and the cost of one neighbour-list rebuild.
//! The figures are per particle-step: criterion's "elements" are particles x steps.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use dem_core::contact::{ContactLaw, HertzLaw};
use dem_core::effects::{Gravity, NoGrowth};
use dem_core::material::{DampingMapping, Material, MixingOptions, PairTable, WallMaterial};
use dem_core::particles::Particles;
use dem_core::simulation::{Settings, Simulation};
use dem_core::walls::BoxWalls;
use std::path::PathBuf;

fn anchor(name: &str) -> Option<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    [root.join("../shared/anchors/data").join(name), root.join("shared/anchors/data").join(name)]
        .into_iter()
        .find(|p| p.exists())
}

/// A Hertz-Mindlin simulation of an anchor state, with `pre` steps run so tangential
/// history exists (as the peers' decks do).
pub fn simulation(name: &str, pre: usize) -> Option<Simulation<HertzLaw>> {
    let s = dem_core::io::read_lammps_data(anchor(name)?).ok()?;
    let m = Material::paper();
    let n = s.len();
    let particles = Particles::new(s.positions, s.radii, vec![0; n], &[m]).ok()?;
    let walls = [WallMaterial::default(); 6];
    let table =
        PairTable::new(&[m], &walls, MixingOptions::default(), |e| HertzLaw::damping_factors(e, DampingMapping::Paper))
            .ok()?;
    let settings = Settings { dt: 1e-8, skin: 2.5e-6, max_radius: 0.0 };
    let mut sim = Simulation::new(particles, BoxWalls::closed(s.bounds?), table, settings).ok()?;
    let g = Gravity::earth();
    for _ in 0..pre {
        sim.step(&g, &mut NoGrowth);
    }
    Some(sim)
}

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    g.sample_size(10);
    for (state, label) in [("dense_gp1.data", "dense"), ("dilute_ff.data", "dilute")] {
        let Some(sim0) = simulation(state, 200) else {
            eprintln!("skipping {state}: ../shared/anchors/data not found");
            continue;
        };
        let n = sim0.particles.len();
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut sim = simulation(state, 200).unwrap();
            let steps = 100u64;
            g.throughput(Throughput::Elements(n as u64 * steps));
            g.bench_function(BenchmarkId::new(label, format!("{threads}t")), |b| {
                let grav = Gravity::earth();
                b.iter(|| pool.install(|| (0..steps).for_each(|_| sim.step(&grav, &mut NoGrowth))))
            });
        }
    }
    g.finish();
}

fn rebuild(c: &mut Criterion) {
    let Some(mut sim) = simulation("dense_gp1.data", 0) else { return };
    let mut g = c.benchmark_group("neighbor");
    g.sample_size(20);
    g.throughput(Throughput::Elements(sim.particles.len() as u64));
    g.bench_function("rebuild_dense_5000", |b| b.iter(|| sim.refresh()));
    g.finish();
}

criterion_group!(benches, step, rebuild);
criterion_main!(benches);
