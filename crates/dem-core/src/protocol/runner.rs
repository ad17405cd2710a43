//! Drives a protocol to its end: chunks of steps between output events, stage records,
//! samples and snapshots handed to an [`Observer`], and run-time guards.
//!
//! Guards, checked after every chunk: no position or velocity is NaN or infinite, and no
//! particle centre is outside the container by more than its radius. A failing guard stops
//! the run with [`DemError::Unstable`], naming the particle, the step, the stage and the
//! likely cause.

use super::{Protocol, Stage, StageRecord};
use crate::contact::ContactLaw;
use crate::error::{DemError, Result};
use crate::particles::Particles;
use crate::simulation::Simulation;
use crate::walls::BoxWalls;

/// Read access to a running simulation, whatever its contact law.
pub trait SimView {
    /// The particles.
    fn particles(&self) -> &Particles;
    /// The container.
    fn walls(&self) -> &BoxWalls;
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
}

/// Runs `protocol` on `sim` to its end; returns the records of the stages it ran.
pub fn run<L: ContactLaw, P: Protocol>(
    sim: &mut Simulation<L>,
    protocol: &mut P,
    schedule: &Schedule,
    obs: &mut dyn Observer,
) -> Result<Vec<StageRecord>> {
    let mut records = Vec::new();
    let mut next_sample = sim.time + schedule.sample_interval;
    let mut next_snapshot = schedule.snapshot_interval.map(|dt| sim.time + dt);
    obs.sample(sim, protocol.stage())?;
    if next_snapshot.is_some() {
        obs.snapshot(sim, protocol.stage())?;
    }
    while protocol.stage() != Stage::Done {
        if obs.interrupted() {
            return Err(DemError::Interrupted { step: sim.steps, stage: protocol.stage().name().into() });
        }
        let horizon = next_snapshot.unwrap_or(f64::INFINITY).min(next_sample);
        let to_event = (((horizon - sim.time) / sim.dt).ceil().max(1.0)) as u64;
        let stage = protocol.stage();
        let record = protocol.advance(sim, to_event.min(schedule.max_chunk))?;
        check_guards(sim, stage)?;
        let half = 0.5 * sim.dt;
        if sim.time >= next_sample - half {
            obs.sample(sim, protocol.stage())?;
            while next_sample <= sim.time + half {
                next_sample += schedule.sample_interval;
            }
        }
        if let (Some(t), Some(dt)) = (next_snapshot, schedule.snapshot_interval)
            && sim.time >= t - half {
                obs.snapshot(sim, protocol.stage())?;
                let mut t = t;
                while t <= sim.time + half {
                    t += dt;
                }
                next_snapshot = Some(t);
            }
        if let Some(rec) = record {
            obs.stage_done(sim, &rec)?;
            records.push(rec);
        }
    }
    Ok(records)
}

fn check_guards<L: ContactLaw>(sim: &Simulation<L>, stage: Stage) -> Result<()> {
    let p = &sim.particles;
    let b = &sim.walls.bounds;
    for i in 0..p.len() {
        let (x, v) = (p.pos[i], p.vel[i]);
        if !(x.iter().chain(v.iter()).all(|c| c.is_finite())) {
            return Err(DemError::Unstable {
                step: sim.steps,
                reason: format!(
                    "particle {i} has a non-finite position or velocity in stage {}: the time step {:e} s \
                     is probably too large for this stiffness (compare it with the Rayleigh step)",
                    stage.name(),
                    sim.dt
                ),
            });
        }
        let r = p.radius[i];
        if (0..3).any(|k| x[k] < b.lo[k] - r || x[k] > b.hi[k] + r) {
            return Err(DemError::Unstable {
                step: sim.steps,
                reason: format!(
                    "particle {i} left the container at {:?} in stage {}: it passed through a wall, \
                     usually because the time step {:e} s is too large for the impact speed {:.3e} m/s",
                    [x.x, x.y, x.z],
                    stage.name(),
                    sim.dt,
                    v.norm()
                ),
            });
        }
    }
    Ok(())
}
