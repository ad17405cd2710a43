//! The step's cost against the number of particles, on one and two threads, and the memory
//! it takes: the anchors' dense packing cut to ~1000 particles and tiled up to 1 000 000
//! (Hertz-Mindlin, paper material, dt 1e-8, skin 2.5e-6 m, no gravity so the tiles stay at
//! rest, 20 untimed steps first), then
//! GP1 growth from the anchors' seeds (1 and 2 threads).
//!   cargo run --release --example scaling -- [max_particles [min_particles]]   (default 1000000, 0)
//! Prints one row per size: particles, listed pairs, share of cross-block pairs, steps
//! timed (all three runs) and neighbour rebuilds among them,
//! particle-steps/s on 1 thread (the mean of a run before and one after the 2-thread run;
//! all, and without the rebuilds' time) and on 2 threads,
//! their ratio, cost per particle-step without rebuilds relative to the 5000-particle
//! state, and the process's peak resident memory so far.

use dem_core::contact::HertzLaw;
use dem_core::effects::Gravity;
use dem_core::simulation::Simulation;
use dem_suite::bench_states::{Packing, growth, hold};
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

/// Particle-steps per second over `steps` steps (after one untimed step) on `threads`:
/// all of it, and without the time spent in neighbour rebuilds.
fn rate(sim: &mut Simulation<HertzLaw>, steps: usize, threads: usize) -> (f64, f64) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        hold(sim, 1);
        let (t, r0) = (Instant::now(), sim.rebuild_seconds());
        hold(sim, steps);
        let (all, rebuilds) = (t.elapsed().as_secs_f64(), sim.rebuild_seconds() - r0);
        let ps = (sim.particles.len() * steps) as f64;
        (ps / all, ps / (all - rebuilds))
    })
}

fn main() {
    let max: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(1_000_000);
    let dense = Packing::anchor("dense_gp1").expect("../shared/anchors/data/dense_gp1.data");
    let sizes =
        [dense.sub_box(0.45), dense.clone(), dense.tiled([2, 2, 2]), dense.tiled([5, 4, 2]), dense.tiled([5, 5, 8])];
    println!(
        "{:>9} {:>9} {:>6} {:>6} {:>7} {:>11} {:>11} {:>11} {:>6} {:>9} {:>9}",
        "particles",
        "pairs",
        "cross",
        "steps",
        "builds",
        "1t ps/s",
        "1t no-reb",
        "2t ps/s",
        "2t/1t",
        "cost/5k",
        "peak MiB"
    );
    let mut base = None;
    let min: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(0);
    for p in sizes.iter().filter(|p| p.len() <= max && p.len() >= min) {
        let mut sim = p.sorted().simulation::<HertzLaw>(0.0);
        hold(&mut sim, 20);
        let steps = (20_000_000 / p.len()).clamp(20, 2000);
        let builds = sim.neighbors().builds();
        // One thread before and after two: the state's cost per step drifts as it relaxes
        // (the dense packing, loaded without tangential history, gets ~30% cheaper over its
        // first 6000 steps), so a ratio of two runs taken one after the other would credit
        // the later one; the mean of the runs around it does not.
        let (before, r2, after) = (rate(&mut sim, steps, 1), rate(&mut sim, steps, 2), rate(&mut sim, steps, 1));
        let r1 = (0.5 * (before.0 + after.0), 0.5 * (before.1 + after.1));
        if p.len() == 5000 {
            base = Some(r1.1);
        }
        // Cost per particle-step relative to 5000 particles, rebuilds left out: how often a
        // state rebuilds depends on how it moves, not on its size.
        let rel = base.map(|b| b / r1.1).unwrap_or(f64::NAN);
        println!(
            "{:>9} {:>9} {:>6.3} {:>6} {:>7} {:>11.3e} {:>11.3e} {:>11.3e} {:>6.2} {:>9.2} {:>9.0}",
            p.len(),
            sim.neighbors().len(),
            sim.cross_pair_fraction(),
            3 * steps,
            sim.neighbors().builds() - builds,
            r1.0,
            r1.1,
            r2.0,
            r2.0 / r1.0,
            rel,
            peak_rss_mib()
        );
    }
    // Growth: GP1 from the seeds at the paper's time constant, first 2000 steps.
    for threads in [1, 2] {
        let Some((mut sim, mut law)) = growth::<HertzLaw>(8e-3) else { break };
        let g = Gravity::earth();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let t = Instant::now();
        pool.install(|| (0..2000).for_each(|_| sim.step(&g, &mut law)));
        let r = 2000.0 * sim.particles.len() as f64 / t.elapsed().as_secs_f64();
        println!(
            "growth (gp1 seeds, {threads} thread(s), first 2000 steps): {r:.3e} particle-steps/s, {} listed pairs, {} builds",
            sim.neighbors().len(),
            sim.neighbors().builds()
        );
    }
}
