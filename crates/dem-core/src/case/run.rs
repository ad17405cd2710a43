//! Running a resolved case: the scene is matched once to a concrete, monomorphised
//! simulation type (contact law x friction x rolling), then the protocol drives it. This
//! match (`with_law`) is the only place where a case's choices become types. A run starts
//! fresh (generate or seed the particles) or continues from a checkpoint's state.

use super::resolve::Resolved;
use super::schema::{LawKind, OutputSpec, ProtocolSpec, RollingKind};
use crate::contact::{
    Cdt, ContactLaw, Epsd2, FrictionlessHertzLaw, FrictionlessJkrLaw, FrictionlessLinearLaw, HertzLaw, JkrLaw,
    LinearLaw, Rolled, WithRolling,
};
use crate::container::Shape;
use crate::error::Result;
use crate::io::{Snapshot, snapshot_of};
use crate::material::PairTable;
use crate::math::{Aabb, Vec3};
use crate::neighbor::spatial_order;
use crate::particles::Particles;
use crate::protocol::{
    EncodedState, FreeFall, FreeRun, GrowInPlace, Observer, Protocol, Schedule, StageRecord, place_random_in, run,
};
use crate::simulation::{Settings, Simulation};
use crate::walls::BoxWalls;
use rand::{SeedableRng, rngs::StdRng};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// What a run produced besides what the observer received.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunOutcome {
    /// Every stage, Generate or Seed first.
    pub stages: Vec<StageRecord>,
    /// Name of the monomorphised contact law.
    pub contact_law: String,
    /// Final state (stage "final").
    pub final_state: Snapshot,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time, s.
    pub time: f64,
    /// Wall seconds of this run (since it started or resumed).
    pub wall_seconds: f64,
    /// FF: settled bed height, m.
    pub settled_height: Option<f64>,
    /// Neighbour-list builds.
    pub neighbor_builds: u64,
}

/// Runs `res` to its end, reporting to `obs`. Call it inside a rayon pool to choose the
/// number of threads; results do not depend on it.
pub fn run_resolved(res: &Resolved, output: &OutputSpec, obs: &mut dyn Observer) -> Result<RunOutcome> {
    dispatch(res, output, obs, None)
}

/// Continues `res` from `state`, the `state` of a checkpoint written by this engine.
pub fn resume_resolved(
    res: &Resolved,
    output: &OutputSpec,
    obs: &mut dyn Observer,
    state: &EncodedState,
) -> Result<RunOutcome> {
    dispatch(res, output, obs, Some(state))
}

fn dispatch(
    res: &Resolved,
    output: &OutputSpec,
    obs: &mut dyn Observer,
    state: Option<&EncodedState>,
) -> Result<RunOutcome> {
    struct Run<'a, 'o> {
        res: &'a Resolved,
        output: &'a OutputSpec,
        obs: &'o mut dyn Observer,
        state: Option<&'a EncodedState>,
    }
    impl UseLaw for Run<'_, '_> {
        type Out = Result<RunOutcome>;
        fn with<L: ContactLaw>(self) -> Self::Out {
            run_law::<L>(self.res, self.output, self.obs, self.state)
        }
    }
    with_law(res, Run { res, output, obs, state })
}

/// Name of the law a resolved case runs with.
pub fn law_name(res: &Resolved) -> String {
    struct Name;
    impl UseLaw for Name {
        type Out = String;
        fn with<L: ContactLaw>(self) -> String {
            L::name()
        }
    }
    with_law(res, Name)
}

/// What is done with a case's law once it is a type.
trait UseLaw {
    type Out;
    fn with<L: ContactLaw>(self) -> Self::Out;
}

/// `f` with the law `res` runs with. Without friction there is no rolling part (resolution
/// refuses rolling resistance without friction); a case without rolling gets the law it
/// had before rolling existed, type for type.
fn with_law<F: UseLaw>(res: &Resolved, f: F) -> F::Out {
    match (res.law, res.friction) {
        (LawKind::Linear, true) => with_rolling::<LinearLaw, F>(res.rolling, f),
        (LawKind::Linear, false) => f.with::<FrictionlessLinearLaw>(),
        (LawKind::Hertz, true) => with_rolling::<HertzLaw, F>(res.rolling, f),
        (LawKind::Hertz, false) => f.with::<FrictionlessHertzLaw>(),
        (LawKind::Jkr, true) => with_rolling::<JkrLaw, F>(res.rolling, f),
        (LawKind::Jkr, false) => f.with::<FrictionlessJkrLaw>(),
    }
}

fn with_rolling<L, F: UseLaw>(rolling: RollingKind, f: F) -> F::Out
where
    L: ContactLaw + WithRolling<Cdt> + WithRolling<Epsd2>,
{
    match rolling {
        RollingKind::None => f.with::<L>(),
        RollingKind::Cdt => f.with::<Rolled<L, Cdt>>(),
        RollingKind::Epsd2 => f.with::<Rolled<L, Epsd2>>(),
    }
}

/// The line a run starts with, in the CLI and in Python: name, particles, law, step.
pub fn run_header(res: &Resolved) -> String {
    format!(
        "{}: {} particles, {}, dt {:.3e} s ({:.3} of Rayleigh)",
        res.name,
        res.radii.len(),
        law_name(res),
        res.dt,
        res.dt / res.rayleigh_dt
    )
}

/// A simulation and protocol ready to run: fresh, or restored from a checkpoint.
struct Prepared<L: ContactLaw, P> {
    sim: Simulation<L>,
    protocol: P,
    records: Vec<StageRecord>,
    clock: Option<crate::protocol::RunnerClock>,
}

fn restore<L: ContactLaw, P: serde::de::DeserializeOwned>(
    state: &EncodedState,
    shape: Option<Shape>,
    table: PairTable,
    settings: Settings,
) -> Result<Prepared<L, P>> {
    let st = state.decode::<L, P>()?;
    let sim = Simulation::restore(st.sim, shape, table, settings)?;
    Ok(Prepared { sim, protocol: st.protocol, records: st.records, clock: Some(st.clock) })
}

fn run_law<L: ContactLaw>(
    res: &Resolved,
    output: &OutputSpec,
    obs: &mut dyn Observer,
    state: Option<&EncodedState>,
) -> Result<RunOutcome> {
    let t0 = Instant::now();
    let eta = |e| L::damping_factors(e, res.damping);
    let table = PairTable::with_side(&[res.material], &res.walls, res.side_wall.as_ref(), res.mixing, eta)?;
    let mut rng = StdRng::seed_from_u64(res.seed);
    let n = res.radii.len();
    let r_max = res.radii.iter().copied().fold(0.0, f64::max);
    crate::error::require_positive("output.sample_interval", output.sample_interval)?;
    for (field, v) in [
        ("output.snapshot_interval", output.snapshot_interval),
        ("output.checkpoint_interval", output.checkpoint_interval),
    ] {
        if let Some(v) = v {
            crate::error::require_positive(field, v)?;
        }
    }
    let schedule = Schedule {
        sample_interval: output.sample_interval,
        snapshot_interval: output.snapshot_interval,
        max_chunk: 20_000,
        checkpoint_interval: output.checkpoint_interval,
    };
    let settings = Settings { dt: res.dt, skin: res.skin, max_radius: r_max };
    // Generated particles are stored along a space-filling curve (their numbering is ours
    // to choose): neighbours in space are then neighbours in memory, which the force pass
    // needs for locality and for its parallel split. A given initial state keeps its order.
    // Returns the positions and the order in which to take the radii.
    let place = |radii: &[f64], region: &Aabb, rng: &mut StdRng| -> Result<(Vec<Vec3>, Vec<u32>, String)> {
        match &res.given {
            Some(g) => {
                Ok((g.positions.clone(), (0..n as u32).collect(), format!("read {n} particles from the initial state")))
            }
            None => {
                let pos = place_random_in(radii, region, res.shape.as_ref(), rng, "particles.count")?;
                let order = spatial_order(&pos, &res.bounds, 2.0 * r_max);
                let pos = order.iter().map(|&i| pos[i as usize]).collect();
                Ok((pos, order, format!("placed {n} particles at random without overlap")))
            }
        }
    };
    let reorder = |v: &[f64], order: &[u32]| -> Vec<f64> { order.iter().map(|&i| v[i as usize]).collect() };
    let first_stage =
        |sim: &Simulation<L>, name: &str, why: String, obs: &mut dyn Observer| -> Result<Vec<StageRecord>> {
            let rec = StageRecord {
                name: name.into(),
                steps: 0,
                sim_time: 0.0,
                wall_seconds: t0.elapsed().as_secs_f64(),
                end_reason: why,
            };
            obs.stage_done(sim, &rec)?;
            Ok(vec![rec])
        };
    let with_velocities = |mut p: Particles| {
        if let Some(v) = res.given.as_ref().and_then(|g| g.velocities.clone()) {
            p.vel = v;
        }
        p
    };
    // A fresh start: `radii` placed in `region`, the simulation made, the first stage
    // (`stage`: generate or seed) recorded; returns the order the radii were taken in.
    let start = |radii: &[f64],
                 region: &Aabb,
                 stage: &str,
                 table: PairTable,
                 rng: &mut StdRng,
                 obs: &mut dyn Observer|
     -> Result<(Simulation<L>, Vec<StageRecord>, Vec<u32>)> {
        let (pos, order, why) = place(radii, region, rng)?;
        let particles = with_velocities(Particles::new(pos, reorder(radii, &order), vec![0; n], &[res.material])?);
        let walls = BoxWalls { active: res.active, ..BoxWalls::closed(res.bounds) };
        let sim = Simulation::<L>::new_in(particles, walls, res.shape.clone(), table, settings)?;
        let records = first_stage(&sim, stage, why, obs)?;
        Ok((sim, records, order))
    };
    let (sim, stages, settled) = match res.protocol {
        ProtocolSpec::FreeFall { fill_height, .. } => {
            let mut prep: Prepared<L, FreeFall> = match state {
                Some(s) => restore(s, res.shape.clone(), table, settings)?,
                None => {
                    let mut region = res.bounds;
                    if let Some(h) = fill_height {
                        region.hi.z = (region.lo.z + h).min(region.hi.z);
                    }
                    let (sim, records, _) = start(&res.radii, &region, "generate", table, &mut rng, obs)?;
                    let params = res
                        .protocol
                        .free_fall_params(res.gravity, r_max, res.step_policy)?
                        .expect("a free-fall protocol");
                    let protocol = FreeFall::new(params, &sim)?;
                    Prepared { sim, protocol, records, clock: None }
                }
            };
            let stages = drive(&mut prep, &schedule, obs)?;
            (prep.sim, stages, prep.protocol.settled_height)
        }
        ProtocolSpec::GrowInPlace { xi, .. } => {
            let mut prep: Prepared<L, GrowInPlace> = match state {
                Some(s) => restore(s, res.shape.clone(), table, settings)?,
                None => {
                    let seeds: Vec<f64> = res.radii.iter().map(|r| r * xi).collect();
                    let (sim, records, order) = start(&seeds, &res.bounds, "seed", table, &mut rng, obs)?;
                    let params = res
                        .protocol
                        .grow_in_place_params(res.gravity, res.step_policy)?
                        .expect("a grow-in-place protocol");
                    let protocol = GrowInPlace::new(params, reorder(&res.radii, &order), &sim)?;
                    Prepared { sim, protocol, records, clock: None }
                }
            };
            let stages = drive(&mut prep, &schedule, obs)?;
            (prep.sim, stages, None)
        }
        ProtocolSpec::Run { .. } => {
            let mut prep: Prepared<L, FreeRun> = match state {
                Some(s) => restore(s, res.shape.clone(), table, settings)?,
                None => {
                    let (sim, records, _) = start(&res.radii, &res.bounds, "generate", table, &mut rng, obs)?;
                    let params = res.protocol.free_run_params(res.gravity, res.step_policy).expect("a free run");
                    let protocol = FreeRun::new(params, &sim)?;
                    Prepared { sim, protocol, records, clock: None }
                }
            };
            let stages = drive(&mut prep, &schedule, obs)?;
            (prep.sim, stages, None)
        }
    };
    let mut sim = sim;
    sim.particles.sync_predicted();
    Ok(RunOutcome {
        stages,
        contact_law: L::name(),
        final_state: snapshot_of(&sim, "final"),
        steps: sim.steps,
        time: sim.time,
        wall_seconds: t0.elapsed().as_secs_f64(),
        settled_height: settled,
        neighbor_builds: sim.neighbors().builds(),
    })
}

fn drive<L: ContactLaw, P: Protocol + Serialize + Clone>(
    prep: &mut Prepared<L, P>,
    schedule: &Schedule,
    obs: &mut dyn Observer,
) -> Result<Vec<StageRecord>> {
    let records = std::mem::take(&mut prep.records);
    run(&mut prep.sim, &mut prep.protocol, schedule, obs, records, prep.clock)
}
