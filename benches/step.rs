//! Particle-steps per second of a full step (neighbour check, forces, integration), Hertz-
//! Mindlin with the paper's material, dt 1e-8, skin 2.5e-6 m as in the LAMMPS/LIGGGHTS decks,
//! on one and two threads:
//! - `step`: the anchors' dense (`dense_gp1`) and dilute falling (`dilute_ff`) states, and the
//!   middle of a paper-settings GP1 growth (`mid10`, `mid20`, `mid30`: its particles at 10, 20
//!   and 30 ms, radii frozen; neighbours listed, few to most of them touching);
//! - `growth`: GP1 growing from the anchors' seeds (`gp1_init`, paper time constant 8 ms);
//! - `scale`: the dense state cut down to ~900 particles and tiled up to 1 000 000 (without
//!   gravity, so the tiles do not settle onto each other);
//! - `neighbor`: one neighbour-list rebuild of the dense state.
//!
//! The figures are per particle-step: criterion's "elements" are particles x steps. Particles
//! are stored along a space-filling curve, as the engine stores those it generates.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use dem_core::contact::HertzLaw;
use dem_core::effects::Gravity;
use dem_core::simulation::Simulation;
use dem_suite::bench_states::{Packing, growth, hold, settle};
use std::time::Duration;

fn pools() -> Vec<(usize, rayon::ThreadPool)> {
    [1usize, 2].map(|t| (t, rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap())).into()
}

fn bench_sim(c: &mut Criterion, group: &str, label: &str, make: impl Fn() -> Simulation<HertzLaw>, steps: u64) {
    let mut g = c.benchmark_group(group);
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(500));
    for (threads, pool) in pools() {
        let mut sim = make();
        g.throughput(Throughput::Elements(sim.particles.len() as u64 * steps));
        g.bench_function(BenchmarkId::new(label, format!("{threads}t")), |b| {
            let grav = Gravity::earth();
            b.iter(|| pool.install(|| (0..steps).for_each(|_| sim.step(&grav, &mut dem_core::effects::NoGrowth))))
        });
    }
    g.finish();
}

fn step(c: &mut Criterion) {
    for (state, label) in
        [("dense_gp1", "dense"), ("dilute_ff", "dilute"), ("mid10", "mid10"), ("mid20", "mid20"), ("mid30", "mid30")]
    {
        let Some(p) = Packing::anchor(state) else {
            eprintln!("skipping {state}: ../shared/anchors/data not found");
            continue;
        };
        let p = p.sorted();
        // 200 untimed steps build the tangential history, as the peers' decks do.
        bench_sim(
            c,
            "step",
            label,
            || {
                let mut s = p.simulation::<HertzLaw>(0.0);
                settle(&mut s, 200);
                s
            },
            100,
        );
    }
}

fn growth_steps(c: &mut Criterion) {
    if growth::<HertzLaw>(8e-3).is_none() {
        eprintln!("skipping growth: ../shared/anchors/data not found");
        return;
    }
    let mut g = c.benchmark_group("growth");
    g.sample_size(10);
    for (threads, pool) in pools() {
        let (mut sim, mut law) = growth::<HertzLaw>(8e-3).unwrap();
        let steps = 100u64;
        g.throughput(Throughput::Elements(sim.particles.len() as u64 * steps));
        g.bench_function(BenchmarkId::new("gp1_seeds", format!("{threads}t")), |b| {
            let grav = Gravity::earth();
            b.iter(|| pool.install(|| (0..steps).for_each(|_| sim.step(&grav, &mut law))))
        });
    }
    g.finish();
}

fn scale(c: &mut Criterion) {
    let Some(dense) = Packing::anchor("dense_gp1") else { return };
    let cases = [
        ("1k", dense.sub_box(0.45)),
        ("5k", dense.clone()),
        ("40k", dense.tiled([2, 2, 2])),
        ("200k", dense.tiled([5, 4, 2])),
        ("1M", dense.tiled([5, 5, 8])),
    ];
    for (label, p) in cases {
        let p = p.sorted();
        let steps = (2_000_000 / p.len()).clamp(1, 200) as u64;
        bench_sim(
            c,
            "scale",
            label,
            || {
                let mut s = p.simulation::<HertzLaw>(0.0);
                hold(&mut s, 20);
                s
            },
            steps,
        );
    }
}

fn rebuild(c: &mut Criterion) {
    let Some(p) = Packing::anchor("dense_gp1") else { return };
    let mut sim = p.sorted().simulation::<HertzLaw>(0.0);
    let mut g = c.benchmark_group("neighbor");
    g.sample_size(20);
    g.throughput(Throughput::Elements(sim.particles.len() as u64));
    g.bench_function("rebuild_dense_5000", |b| b.iter(|| sim.refresh()));
    g.finish();
}

criterion_group!(benches, step, growth_steps, scale, rebuild, step_policy);
criterion_main!(benches);

/// One update of the contact step policy (`time.policy = "contacts"`, every 25 steps by
/// default) on the dense state and in the middle of a growth, beside a step's cost above.
fn step_policy(c: &mut Criterion) {
    use dem_core::step_policy::{ContactStep, contact_step};
    let policy =
        ContactStep { max_step: 4e-8, stability: 0.4, steps_per_collision: 10.0, interval: 25, min_step: 4e-11 };
    let mut g = c.benchmark_group("step_policy");
    g.sample_size(20);
    for state in ["dense_gp1", "mid20"] {
        let Some(p) = Packing::anchor(state) else { continue };
        let mut s = p.sorted().simulation::<HertzLaw>(0.0);
        settle(&mut s, 200);
        g.throughput(Throughput::Elements(s.particles.len() as u64));
        let grav = Gravity::earth().0;
        g.bench_function(BenchmarkId::new("update", state), |b| {
            b.iter(|| contact_step(&s, &policy, grav, 0.0).unwrap())
        });
    }
    g.finish();
}
