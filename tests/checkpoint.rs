//! Checkpoints: a run stopped, saved and continued ends bit-identical to one that was
//! never stopped (the simulation's state, and whole case runs through the CLI path).

use crate::common::*;
use dem_core::contact::{ContactLaw, Epsd2, HertzLaw, JkrLaw, Rolled};
use dem_core::effects::{Gravity, NoGrowth};
use dem_core::material::{DampingMapping, Material};
use dem_core::simulation::{Settings, SimState, Simulation};
use dem_core::{Aabb, Vec3};
use rand::{RngExt, SeedableRng, rngs::StdRng};

fn bed<L: ContactLaw>(mat: Material) -> Simulation<L> {
    let mut rng = StdRng::seed_from_u64(11);
    let side = 12.0 * R;
    let pos: Vec<Vec3> = (0..150)
        .map(|k| {
            Vec3::new(
                1.5 * R + (k % 5) as f64 * 2.02 * R,
                1.5 * R + ((k / 5) % 5) as f64 * 2.02 * R,
                1.02 * R + (k / 25) as f64 * 2.02 * R,
            ) + Vec3::new(rng.random_range(-0.02..0.02), rng.random_range(-0.02..0.02), 0.0) * R
        })
        .collect();
    let n = pos.len();
    let mut s =
        sim::<L>(pos, vec![R; n], Aabb::from_size(side, side, 40.0 * R), mat, wall(0.2), DampingMapping::Paper, 1e-8);
    s.refresh();
    s
}

fn split_run<L: ContactLaw>(mat: Material) {
    let g = Gravity::earth();
    let mut a = bed::<L>(mat);
    let mut b = bed::<L>(mat);
    for _ in 0..40_000 {
        a.step(&g, &mut NoGrowth);
        b.step(&g, &mut NoGrowth);
    }
    // Through CBOR, as the checkpoint file stores it.
    let mut bytes = Vec::new();
    ciborium::into_writer(&b.state(), &mut bytes).unwrap();
    let state: SimState<L> = ciborium::from_reader(&bytes[..]).unwrap();
    let mut again = Vec::new();
    ciborium::into_writer(&state, &mut again).unwrap();
    assert!(again == bytes, "the state survives CBOR exactly");
    let table = b.table.clone();
    drop(b);
    let mut b =
        Simulation::<L>::restore(state, None, table, Settings { dt: 1e-8, skin: 0.2 * R, max_radius: 0.0 }).unwrap();
    let mut contacts = 0;
    for k in 0..40_000 {
        a.step(&g, &mut NoGrowth);
        b.step(&g, &mut NoGrowth);
        if k % 500 == 0 {
            contacts += a.contact_count();
        }
    }
    assert!(a.particles == b.particles, "continued run differs from the straight one");
    assert!(contacts > 50, "the bed must be in contact after the restore ({contacts} sampled)");
}

#[test]
fn restored_hertz_bed_continues_bit_identically() {
    split_run::<HertzLaw>(paper_material(0.5));
}

#[test]
fn restored_jkr_bed_continues_bit_identically() {
    split_run::<JkrLaw>(Material { restitution: 0.5, ..Material::paper() });
}

/// EPSD2 keeps its rolling spring in the contact history: it must survive the checkpoint too.
#[test]
fn restored_bed_with_a_rolling_spring_continues_bit_identically() {
    split_run::<Rolled<HertzLaw, Epsd2>>(Material { rolling_friction: 0.2, ..paper_material(0.5) });
}

/// A run that fails a guard leaves the state before the failing chunk as its checkpoint.
#[test]
fn guard_failure_leaves_the_last_good_state_as_checkpoint() {
    use dem_core::analysis::AnalysisOptions;
    use dem_core::case::{execute, load_case_file};
    use dem_core::protocol::Observer;
    struct Quiet;
    impl Observer for Quiet {}
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let d = std::env::temp_dir().join(format!("dem-guard-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let lc = load_case_file(&root.join("cases/hard/fixed_step_jkr.toml"), &[]).unwrap();
    let out = d.join("bad.h5");
    let err = match execute(&lc, &out, &mut Quiet, &AnalysisOptions::default()) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("the fixed-step JKR growth is expected to fail its guards"),
    };
    assert!(err.contains("particle") && err.contains("last good state"), "{err}");
    let cp = dem_core::io::checkpoint_path(&out);
    let file = dem_core::io::CheckpointFile::read(&cp).expect("checkpoint written");
    #[derive(serde::Deserialize)]
    struct Run {
        sim: Sim,
    }
    #[derive(serde::Deserialize)]
    struct Sim {
        particles: Particles,
        steps: u64,
    }
    #[derive(serde::Deserialize)]
    struct Particles {
        pos: Vec<[f64; 3]>,
    }
    let run: Run = ciborium::from_reader(&file.state.bytes[..]).unwrap();
    assert_eq!(run.sim.steps, file.state.steps);
    assert!(run.sim.particles.pos.iter().flatten().all(|c| c.is_finite()), "the saved state is finite");
}
