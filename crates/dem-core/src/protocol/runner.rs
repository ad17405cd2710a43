//! Drives a protocol to its end: chunks of steps between output events, stage records,
//! samples and snapshots handed to an [`Observer`], and run-time guards.
//!
//! Guards, checked after every chunk: no position or velocity is NaN or infinite; no
//! particle centre is outside the container by more than its radius; no particle travels
//! more than half its radius per step (runaway energy); no overlap exceeds a quarter of the
//! smaller radius. A failing guard stops the run with [`DemError::Unstable`], naming the
//! particle, the step, the stage and the likely cause; the last periodic checkpoint (if
//! `checkpoint_interval` is set) holds the last good state.

use super::packing_limit::{CLOSE, random_close_packing, solid_fraction};
use super::{Protocol, Stage, StageRecord};
use crate::contact::ContactLaw;
use crate::container::Shape;
use crate::error::{DemError, Result};
use crate::particles::Particles;
use crate::simulation::Simulation;
use crate::walls::BoxWalls;
use serde::{Deserialize, Serialize};

/// Read access to a running simulation, whatever its contact law.
pub trait SimView {
    /// The particles.
    fn particles(&self) -> &Particles;
    /// The container.
    fn walls(&self) -> &BoxWalls;
    /// The container's side wall, when it is not a plain box.
    fn shape(&self) -> Option<&Shape>;
    /// Simulated time, s.
    fn time(&self) -> f64;
    /// Steps taken.
    fn steps(&self) -> u64;
    /// Time step, s.
    fn dt(&self) -> f64;
    /// Particle-particle contacts.
    fn contact_count(&self) -> usize;
    /// Largest particle-particle overlap, m.
    fn max_overlap(&self) -> f64;
    /// Force on the top plate, N.
    fn plate_force(&self) -> f64;
    /// Neighbour-list rebuilds so far.
    fn neighbor_builds(&self) -> u64;
}

impl<L: ContactLaw> SimView for Simulation<L> {
    fn particles(&self) -> &Particles {
        &self.particles
    }
    fn walls(&self) -> &BoxWalls {
        &self.walls
    }
    fn shape(&self) -> Option<&Shape> {
        self.shape.as_ref()
    }
    fn time(&self) -> f64 {
        self.time
    }
    fn steps(&self) -> u64 {
        self.steps
    }
    fn dt(&self) -> f64 {
        self.dt
    }
    fn contact_count(&self) -> usize {
        Simulation::contact_count(self)
    }
    fn max_overlap(&self) -> f64 {
        Simulation::max_overlap(self)
    }
    fn plate_force(&self) -> f64 {
        Simulation::plate_force(self)
    }
    fn neighbor_builds(&self) -> u64 {
        self.neighbors().builds()
    }
}

/// Receives what a run produces, as it is produced.
pub trait Observer {
    /// A time-series sample.
    fn sample(&mut self, _sim: &dyn SimView, _stage: Stage) -> Result<()> {
        Ok(())
    }
    /// A snapshot is due.
    fn snapshot(&mut self, _sim: &dyn SimView, _stage: Stage) -> Result<()> {
        Ok(())
    }
    /// A stage ended.
    fn stage_done(&mut self, _sim: &dyn SimView, _record: &StageRecord) -> Result<()> {
        Ok(())
    }
    /// A checkpoint: `state` (a [`RunState`], encoded) is everything the simulation needs
    /// to continue; the observer adds its own data (outputs so far) and stores it.
    fn checkpoint(&mut self, _sim: &dyn SimView, _state: &EncodedState) -> Result<()> {
        Ok(())
    }
    /// Whether the run should stop now (e.g. Ctrl-C).
    fn interrupted(&self) -> bool {
        false
    }
}

/// When the observer is called.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Schedule {
    /// Simulated time between time-series samples, s.
    pub sample_interval: f64,
    /// Simulated time between snapshots, s (None: final state only).
    pub snapshot_interval: Option<f64>,
    /// Most steps per chunk (bounds the latency of progress and Ctrl-C).
    pub max_chunk: u64,
    /// Simulated time between checkpoints, s (None: only when interrupted).
    pub checkpoint_interval: Option<f64>,
}

/// When the runner next calls the observer: part of a checkpoint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunnerClock {
    /// Time of the next sample, s.
    pub next_sample: f64,
    /// Time of the next snapshot, s.
    pub next_snapshot: Option<f64>,
    /// Time of the next checkpoint, s.
    pub next_checkpoint: Option<f64>,
}

/// A [`RunState`] encoded as CBOR (f64 stored as their 8 bytes: exact), with the step it
/// was taken at.
#[derive(Clone, Debug, PartialEq)]
pub struct EncodedState {
    /// Steps taken when the state was taken.
    pub steps: u64,
    /// The CBOR encoding.
    pub bytes: Vec<u8>,
}

impl EncodedState {
    /// Encodes `state`.
    pub fn encode<L: ContactLaw, P: Serialize>(state: &RunState<L, P>) -> Result<Self> {
        let mut bytes = Vec::new();
        ciborium::into_writer(state, &mut bytes)
            .map_err(|e| DemError::Io(format!("cannot serialise the checkpoint: {e}")))?;
        Ok(EncodedState { steps: state.sim.steps, bytes })
    }

    /// Decodes the state of a run of law `L` and protocol `P`.
    pub fn decode<L: ContactLaw, P: serde::de::DeserializeOwned>(&self) -> Result<RunState<L, P>> {
        ciborium::from_reader(&self.bytes[..])
            .map_err(|e| DemError::invalid("checkpoint", format!("not a checkpoint of this case and law: {e}")))
    }
}

/// What a checkpoint holds besides the observer's own data: the simulation, the protocol
/// (with its stage state) and the runner's clock.
#[derive(Serialize, Deserialize)]
#[serde(bound(serialize = "P: Serialize", deserialize = "P: serde::de::DeserializeOwned"))]
pub struct RunState<L: ContactLaw, P> {
    /// The simulation.
    pub sim: crate::simulation::SimState<L>,
    /// The protocol and its stage state.
    pub protocol: P,
    /// Stages finished so far.
    pub records: Vec<StageRecord>,
    /// The runner's next events.
    pub clock: RunnerClock,
}

/// Runs `protocol` on `sim` to its end; returns `records` (the stages before, e.g.
/// Generate) followed by those of the stages it ran. `clock` continues a checkpointed run.
pub fn run<L: ContactLaw, P: Protocol + Serialize + Clone>(
    sim: &mut Simulation<L>,
    protocol: &mut P,
    schedule: &Schedule,
    obs: &mut dyn Observer,
    mut records: Vec<StageRecord>,
    clock: Option<RunnerClock>,
) -> Result<Vec<StageRecord>> {
    let mut clock = match clock {
        Some(c) => c,
        None => {
            let clock = RunnerClock {
                next_sample: sim.time + schedule.sample_interval,
                next_snapshot: schedule.snapshot_interval.map(|dt| sim.time + dt),
                next_checkpoint: schedule.checkpoint_interval.map(|dt| sim.time + dt),
            };
            obs.sample(sim, protocol.stage())?;
            if clock.next_snapshot.is_some() {
                obs.snapshot(sim, protocol.stage())?;
            }
            clock
        }
    };
    let checkpoint =
        |sim: &Simulation<L>, protocol: &P, records: &[StageRecord], clock: RunnerClock, obs: &mut dyn Observer| {
            let state = RunState::<L, &P> { sim: sim.state(), protocol, records: records.to_vec(), clock };
            obs.checkpoint(sim, &EncodedState::encode(&state)?)
        };
    while protocol.stage() != Stage::Done {
        if obs.interrupted() {
            checkpoint(sim, protocol, &records, clock, obs)?;
            return Err(DemError::Interrupted { step: sim.steps, stage: protocol.stage().name().into() });
        }
        let horizon = clock
            .next_snapshot
            .unwrap_or(f64::INFINITY)
            .min(clock.next_sample)
            .min(clock.next_checkpoint.unwrap_or(f64::INFINITY));
        let to_event = (((horizon - sim.time) / sim.dt).ceil().max(1.0)) as u64;
        let stage = protocol.stage();
        // The state before this chunk: if the chunk fails a guard, it is the checkpoint.
        let last_good = (sim.state(), protocol.clone(), clock);
        let record = protocol.advance(sim, to_event.min(schedule.max_chunk))?;
        if let Err(e) = check_guards(sim, stage) {
            let (state, p, c) = last_good;
            let good = RunState::<L, &P> { sim: state, protocol: &p, records: records.clone(), clock: c };
            let step = good.sim.steps;
            if let Ok(encoded) = EncodedState::encode(&good) {
                obs.checkpoint(sim, &encoded)?;
            }
            return Err(match e {
                DemError::Unstable { step: s, reason } => DemError::Unstable {
                    step: s,
                    reason: format!("{reason}; the last good state (step {step}) is in the checkpoint"),
                },
                other => other,
            });
        }
        let half = 0.5 * sim.dt;
        if sim.time >= clock.next_sample - half {
            obs.sample(sim, protocol.stage())?;
            while clock.next_sample <= sim.time + half {
                clock.next_sample += schedule.sample_interval;
            }
        }
        if let (Some(t), Some(dt)) = (clock.next_snapshot, schedule.snapshot_interval)
            && sim.time >= t - half
        {
            obs.snapshot(sim, protocol.stage())?;
            clock.next_snapshot = Some(next_after(t, dt, sim.time + half));
        }
        if let Some(rec) = record {
            obs.stage_done(sim, &rec)?;
            records.push(rec);
        }
        if let (Some(t), Some(dt)) = (clock.next_checkpoint, schedule.checkpoint_interval)
            && sim.time >= t - half
            && protocol.stage() != Stage::Done
        {
            clock.next_checkpoint = Some(next_after(t, dt, sim.time + half));
            checkpoint(sim, protocol, &records, clock, obs)?;
        }
    }
    Ok(records)
}

fn next_after(mut t: f64, dt: f64, now: f64) -> f64 {
    while t <= now {
        t += dt;
    }
    t
}

/// Largest particle-particle overlap the guard lets pass, as a fraction of the smaller
/// radius: well beyond any physical packing (a JKR neck at 1 J/m2 reaches ~7%), so a
/// larger one means the contact law is under-resolved.
pub const GUARD_MAX_OVERLAP: f64 = 0.25;
/// Largest distance a particle may travel in one step, as a fraction of its radius: beyond
/// it contacts are stepped over.
pub const GUARD_MAX_STEP_TRAVEL: f64 = 0.5;

fn check_guards<L: ContactLaw>(sim: &Simulation<L>, stage: Stage) -> Result<()> {
    let p = &sim.particles;
    let b = &sim.walls.bounds;
    let unstable = |reason: String| Err(DemError::Unstable { step: sim.steps, reason });
    for i in 0..p.len() {
        let (x, v) = (p.pos[i], p.vel[i]);
        if !(x.iter().chain(v.iter()).all(|c| c.is_finite())) {
            return unstable(format!(
                "particle {i} has a non-finite position or velocity in stage {}: the time step {:e} s \
                 is probably too large for this stiffness (compare it with the Rayleigh step)",
                stage.name(),
                sim.dt
            ));
        }
        let r = p.radius[i];
        let beyond_side = sim.shape.as_ref().is_some_and(|s| s.clearance(&x) < -r);
        if beyond_side || (0..3).any(|k| x[k] < b.lo[k] - r || x[k] > b.hi[k] + r) {
            return unstable(format!(
                "particle {i} left the container at {:?} in stage {}: it passed through a wall, \
                 usually because the time step {:e} s is too large for the impact speed {:.3e} m/s",
                [x.x, x.y, x.z],
                stage.name(),
                sim.dt,
                v.norm()
            ));
        }
        if v.norm() * sim.dt > GUARD_MAX_STEP_TRAVEL * r {
            return unstable(format!(
                "particle {i} moves {:.3e} m/s in stage {}, more than half its radius per step: runaway \
                 kinetic energy, usually from overlaps too stiff for the time step {:e} s",
                v.norm(),
                stage.name(),
                sim.dt
            ));
        }
    }
    for (i, j) in sim.neighbors().pairs() {
        let (i, j) = (i as usize, j as usize);
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let overlap = ri + rj - (p.pos[j] - p.pos[i]).norm();
        if overlap > GUARD_MAX_OVERLAP * ri.min(rj) {
            let share = 100.0 * overlap / ri.min(rj);
            // A bed grown beyond the densest packing of its sizes overlaps whatever the step.
            let mut box_now = *b;
            box_now.hi.z = sim.walls.top();
            let (phi, limit) = (solid_fraction(&p.radius, box_now.volume()), random_close_packing(&p.radius));
            if stage == Stage::Grow && phi > limit - CLOSE {
                return unstable(format!(
                    "particles {i} and {j} overlap by {share:.0}% of the smaller radius in stage grow: the bed is \
                     overfull, its particles fill {phi:.3} of the box, at or beyond the densest random packing of \
                     their sizes (about {limit:.3}), so growing them forces overlaps whatever the time step; use a \
                     taller box, fewer or smaller particles, or container.height_from a free-fall result"
                ));
            }
            return unstable(format!(
                "particles {i} and {j} overlap by {share:.0}% of the smaller radius in stage {}: the contact is \
                 under-resolved; lower the time step {:e} s (or the impact speed / growth rate)",
                stage.name(),
                sim.dt
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::HertzLaw;
    use crate::material::{Material, MixingOptions, PairTable, WallMaterial};
    use crate::math::{Aabb, Vec3};
    use crate::simulation::Settings;

    /// Eight spheres of radius r on a cube's corners, 1.7 r apart (30% overlaps), in a box of
    /// side `side` r.
    fn eight_overlapping(side: f64) -> Simulation<HertzLaw> {
        let r = 1e-5;
        let c = 0.5 * side * r;
        let pos = (0..8)
            .map(|k| {
                Vec3::new(c, c, c)
                    + 0.85 * r * Vec3::new([-1.0, 1.0][k & 1], [-1.0, 1.0][k >> 1 & 1], [-1.0, 1.0][k >> 2])
            })
            .collect();
        let p = Particles::new(pos, vec![r; 8], vec![0; 8], &[Material::paper()]).unwrap();
        let t = PairTable::new(&[Material::paper()], &[WallMaterial::default(); 6], MixingOptions::default(), |_| {
            (0.1, 0.1)
        })
        .unwrap();
        let walls = BoxWalls::closed(Aabb::from_size(side * r, side * r, side * r));
        Simulation::new(p, walls, t, Settings { dt: 1e-9, skin: 1e-6, max_radius: 0.0 }).unwrap()
    }

    #[test]
    fn an_overlap_in_an_overfull_growth_is_blamed_on_the_box_not_the_step() {
        // Side 3.4 r: the eight fill 0.85 of the box, beyond any random packing.
        let e = check_guards(&eight_overlapping(3.4), Stage::Grow).unwrap_err().to_string();
        assert!(e.contains("overfull") && e.contains("taller box") && !e.contains("lower the time step"), "{e}");
        // Side 8 r: 0.08 of the box; the overlap is the step's.
        let e = check_guards(&eight_overlapping(8.0), Stage::Grow).unwrap_err().to_string();
        assert!(e.contains("under-resolved") && e.contains("lower the time step"), "{e}");
        // Outside the growth the same overlap is the step's too.
        let e = check_guards(&eight_overlapping(3.4), Stage::Settle).unwrap_err().to_string();
        assert!(e.contains("lower the time step"), "{e}");
    }
}
