//! The step's cost against the number of particles, on one and two threads, and the memory
//! it takes: the anchors' dense packing cut to ~1000 particles and tiled up to 1 000 000
//! (Hertz-Mindlin, paper material, dt 1e-8, skin 2.5e-6 m, 20 untimed steps first), then
//! GP1 growth from the anchors' seeds.
//!   cargo run --release --example scaling -- [max_particles]   (default 1000000)
//! Prints one row per size: particles, listed pairs, share of cross-block pairs,
//! particle-steps/s on 1 and 2 threads, their ratio, cost per particle-step relative to the
//! 5000-particle state, and the process's peak resident memory so far.

use dem_core::contact::HertzLaw;
use dem_core::effects::Gravity;
use dem_core::simulation::Simulation;
use dem_suite::bench_states::{Packing, growth, settle};
use std::time::Instant;

fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let kib = status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(f64::NAN);
    kib / 1024.0
}

/// Particle-steps per second over `steps` steps (after one untimed step) on `threads`.
fn rate(sim: &mut Simulation<HertzLaw>, steps: usize, threads: usize) -> f64 {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        settle(sim, 1);
        let t = Instant::now();
        settle(sim, steps);
        (sim.particles.len() * steps) as f64 / t.elapsed().as_secs_f64()
    })
}

fn main() {
    let max: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(1_000_000);
    let dense = Packing::anchor("dense_gp1").expect("../shared/anchors/data/dense_gp1.data");
    let sizes =
        [dense.sub_box(0.45), dense.clone(), dense.tiled([2, 2, 2]), dense.tiled([5, 4, 2]), dense.tiled([5, 5, 8])];
    println!(
        "{:>9} {:>9} {:>6} {:>11} {:>11} {:>6} {:>9} {:>9}",
        "particles", "pairs", "cross", "1t ps/s", "2t ps/s", "2t/1t", "cost/5k", "peak MiB"
    );
    let mut base = None;
    for p in sizes.iter().filter(|p| p.len() <= max) {
        let mut sim = p.sorted().simulation::<HertzLaw>(0.0);
        settle(&mut sim, 20);
        let steps = (4_000_000 / p.len()).clamp(3, 1000);
        let r1 = rate(&mut sim, steps, 1);
        let r2 = rate(&mut sim, steps, 2);
        if p.len() == 5000 {
            base = Some(r1);
        }
        let rel = base.map(|b| b / r1).unwrap_or(f64::NAN);
        println!(
            "{:>9} {:>9} {:>6.3} {:>11.3e} {:>11.3e} {:>6.2} {:>9.2} {:>9.0}",
            p.len(),
            sim.neighbors().len(),
            sim.cross_pair_fraction(),
            r1,
            r2,
            r2 / r1,
            rel,
            peak_rss_mib()
        );
    }
    // Growth: GP1 from the seeds at the paper's time constant, first 2000 steps.
    if let Some((mut sim, mut law)) = growth::<HertzLaw>(8e-3) {
        let g = Gravity::earth();
        let t = Instant::now();
        for _ in 0..2000 {
            sim.step(&g, &mut law);
        }
        let r = 2000.0 * sim.particles.len() as f64 / t.elapsed().as_secs_f64();
        println!(
            "growth (gp1 seeds, 1 thread, first 2000 steps): {r:.3e} particle-steps/s, {} listed pairs",
            sim.neighbors().len()
        );
    }
}
