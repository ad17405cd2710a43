//! Steps one of the anchors' 5000-particle states (paper material, dt 1e-8, skin 2.5e-6 m,
//! gravity, 200 untimed steps first so tangential history exists):
//! `cargo run --release --example dense_steps -- [steps] [law] [state]` prints
//! particle-steps/s; law: hertz (default), jkr, linear, frictionless; state: dense_gp1
//! (default) or dilute_ff. Used by `benches/compare/peers.sh` and as a profiler target.

use dem_core::contact::{ContactLaw, FrictionlessHertzLaw, HertzLaw, JkrLaw, LinearLaw};
use dem_core::effects::{Gravity, NoGrowth};
use dem_core::material::{DampingMapping, Material, MixingOptions, PairTable, WallMaterial};
use dem_core::particles::Particles;
use dem_core::simulation::{Settings, Simulation};
use dem_core::walls::BoxWalls;
use std::time::Instant;

fn run<L: ContactLaw>(steps: u64, surface_energy: f64, state: &str) {
    let path = [format!("../shared/anchors/data/{state}.data"), format!("shared/anchors/data/{state}.data")]
        .into_iter()
        .find(|p| std::path::Path::new(p).exists())
        .unwrap_or_else(|| panic!("../shared/anchors/data/{state}.data not found"));
    let s = dem_core::io::read_lammps_data(&path).expect("readable state");
    let m = Material { surface_energy, ..Material::paper() };
    let n = s.len();
    let particles = Particles::new(s.positions, s.radii, vec![0; n], &[m]).unwrap();
    let table = PairTable::new(&[m], &[WallMaterial::default(); 6], MixingOptions::default(), |e| {
        L::damping_factors(e, DampingMapping::Paper)
    })
    .unwrap();
    let settings = Settings { dt: 1e-8, skin: 2.5e-6, max_radius: 0.0 };
    let mut sim = Simulation::<L>::new(particles, BoxWalls::closed(s.bounds.unwrap()), table, settings).unwrap();
    let g = Gravity::earth();
    for _ in 0..200 {
        sim.step(&g, &mut NoGrowth);
    }
    let t = Instant::now();
    for _ in 0..steps {
        sim.step(&g, &mut NoGrowth);
    }
    let secs = t.elapsed().as_secs_f64();
    println!(
        "{state} {}: {} particles, {} steps, {:.3} s, {:.3e} particle-steps/s, {} contacts, {} listed pairs, {} builds",
        L::name(),
        n,
        steps,
        secs,
        n as f64 * steps as f64 / secs,
        sim.contact_count(),
        sim.neighbors().len(),
        sim.neighbors().builds()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let steps = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(2000);
    let state = args.get(3).map(String::as_str).unwrap_or("dense_gp1");
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    pool.install(|| match args.get(2).map(String::as_str).unwrap_or("hertz") {
        "linear" => run::<LinearLaw>(steps, 0.0, state),
        "jkr" => run::<JkrLaw>(steps, 0.0199, state),
        "frictionless" => run::<FrictionlessHertzLaw>(steps, 0.0, state),
        _ => run::<HertzLaw>(steps, 0.0, state),
    });
}
