//! Steps one of the anchors' 5000-particle states (paper material, dt 1e-8, skin 2.5e-6 m,
//! gravity, 200 untimed steps first so tangential history exists):
//! `cargo run --release --example dense_steps -- [steps] [law] [state]` prints
//! particle-steps/s; law: hertz (default), jkr, linear, frictionless, hertz_cdt, hertz_epsd2
//! (rolling resistance, mu_r 0.1 between particles and against the walls); state: dense_gp1
//! (default), dilute_ff, mid10/20/30 or a data file's path; DEM_THREADS (default 1) sets the
//! threads, DEM_NO_SORT keeps the file's particle order, DEM_SUB_BOX=f keeps the particles of
//! the lower fraction f of the box along x and y (fewer particles of the same state: whether a
//! step's cost is its caches'). Used by `benches/compare/peers.sh` and as a profiler target.

use dem_core::contact::{Cdt, ContactLaw, Epsd2, FrictionlessHertzLaw, HertzLaw, JkrLaw, LinearLaw, Rolled};
use dem_core::effects::{Gravity, NoGrowth};
use dem_core::material::Material;
use dem_suite::bench_states::{Packing, settle};
use std::time::Instant;

fn run<L: ContactLaw>(steps: u64, surface_energy: f64, state: &str) {
    run_of::<L>(steps, Material { surface_energy, ..Material::paper() }, state)
}

fn run_of<L: ContactLaw>(steps: u64, m: Material, state: &str) {
    let p = Packing::anchor(state).unwrap_or_else(|| panic!("../shared/anchors/data/{state}.data not found"));
    // Stored along a space-filling curve, as LAMMPS sorts its atoms (atom_modify sort).
    let p = if std::env::var_os("DEM_NO_SORT").is_none() { p.sorted() } else { p };
    let p = match std::env::var("DEM_SUB_BOX").ok().and_then(|f| f.parse().ok()) {
        Some(f) => p.sub_box(f),
        None => p,
    };
    let n = p.len();
    let mut sim = p.simulation_of::<L>(m);
    settle(&mut sim, 200);
    let g = Gravity::earth();
    let t = Instant::now();
    for _ in 0..steps {
        sim.step(&g, &mut NoGrowth);
    }
    let secs = t.elapsed().as_secs_f64();
    println!(
        "{state} {} ({} threads): {} particles, {} steps, {:.3} s, {:.3e} particle-steps/s, {} contacts, {} listed pairs, {} builds, {:.3} cross",
        L::name(),
        rayon::current_num_threads(),
        n,
        steps,
        secs,
        n as f64 * steps as f64 / secs,
        sim.contact_count(),
        sim.neighbors().len(),
        sim.neighbors().builds(),
        sim.cross_pair_fraction()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let steps = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(2000);
    let state = args.get(3).map(String::as_str).unwrap_or("dense_gp1");
    let threads = std::env::var("DEM_THREADS").ok().and_then(|t| t.parse().ok()).unwrap_or(1);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| match args.get(2).map(String::as_str).unwrap_or("hertz") {
        "linear" => run::<LinearLaw>(steps, 0.0, state),
        "jkr" => run::<JkrLaw>(steps, 0.0199, state),
        "frictionless" => run::<FrictionlessHertzLaw>(steps, 0.0, state),
        "hertz_cdt" | "hertz_epsd2" => {
            let m = Material { surface_energy: 0.0, rolling_friction: 0.1, ..Material::paper() };
            if args[2] == "hertz_cdt" {
                run_of::<Rolled<HertzLaw, Cdt>>(steps, m, state)
            } else {
                run_of::<Rolled<HertzLaw, Epsd2>>(steps, m, state)
            }
        }
        _ => run::<HertzLaw>(steps, 0.0, state),
    });
}
