//! Packing protocols as explicit state machines (SPEC section 3).
//!
//! - [`FreeFall`] (FF): Generate -> Settle -> Compress -> Relax -> Done.
//! - [`GrowInPlace`] (GP1, GP2): Seed -> Grow -> Settle -> Done.
//! - [`FreeRun`]: Run -> Done (the particles as given, for a time or until quiescent).
//!
//! Each protocol is a serialisable value holding its current [`Stage`] and that stage's
//! state (start time, quiescence count, growth law...), so a run can be checkpointed
//! between any two calls of [`Protocol::advance`]. Transitions are taken only inside
//! `advance`, each with a stated criterion recorded as the stage's `end_reason`.
//! The effects of each stage (gravity on or off, growth) are chosen per stage and passed to
//! the monomorphised step, so an effect that is off costs nothing in that stage.

mod free_fall;
mod free_run;
mod grow_in_place;
pub mod packing_limit;
mod placement;
mod quiescence;
mod runner;

pub use free_fall::{CompressionTarget, FreeFall, FreeFallParams, POROSITY_TOLERANCE};
pub use free_run::{FreeRun, FreeRunParams};
pub use grow_in_place::{
    GrowInPlace, GrowInPlaceParams, MAX_RETIMES, Retime, RetimeTrigger, Schedule as GrowthSchedule,
};
pub use placement::{MAX_RSA_FILL, place_random, place_random_in};
pub use quiescence::{Quiescence, QuietTracker};
pub use runner::{EncodedState, Observer, RunState, RunnerClock, Schedule, SimView, run};

use crate::contact::ContactLaw;
use crate::effects::{BodyForce, Gravity, Growth, NoGravity};
use crate::error::Result;
use crate::math::Vec3;
use crate::simulation::Simulation;
use crate::step_policy::{StepPolicy, contact_step};
use serde::{Deserialize, Serialize};

/// A stage of a protocol.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// FF: random placement in the full container, at rest.
    Generate,
    /// Fall (FF) or settle after growth (GP) under gravity until quiescent.
    Settle,
    /// FF: the plate descends until the bed is at the compaction ratio.
    Compress,
    /// FF: the plate stands still; until quiescent or t_end.
    Relax,
    /// GP: random placement of small particles in the final box.
    Seed,
    /// GP: radii grow by the paper's eq 12.
    Grow,
    /// A free run: the particles as given, no plate, no growth.
    Run,
    /// Finished.
    Done,
}

impl Stage {
    /// Lower-case name, as in results.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Generate => "generate",
            Stage::Settle => "settle",
            Stage::Compress => "compress",
            Stage::Relax => "relax",
            Stage::Seed => "seed",
            Stage::Grow => "grow",
            Stage::Run => "run",
            Stage::Done => "done",
        }
    }
}

/// What one finished stage cost and why it ended.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageRecord {
    /// Stage name.
    pub name: String,
    /// Steps taken in the stage.
    pub steps: u64,
    /// Simulated time spent in the stage, s.
    pub sim_time: f64,
    /// Wall-clock time spent in the stage, s.
    pub wall_seconds: f64,
    /// The criterion that ended it.
    pub end_reason: String,
}

/// Book-keeping of the current stage (serialisable).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageClock {
    /// The stage.
    pub stage: Stage,
    /// Simulated time at its start, s.
    pub start_time: f64,
    /// Step count at its start.
    pub start_step: u64,
    /// Wall seconds spent in it so far.
    pub wall_seconds: f64,
    /// Time of the next quiescence check, s.
    pub next_check: f64,
    /// Quiescence count.
    pub quiet: QuietTracker,
}

impl StageClock {
    fn begin<L: ContactLaw>(stage: Stage, sim: &Simulation<L>, check_interval: f64) -> Self {
        StageClock {
            stage,
            start_time: sim.time,
            start_step: sim.steps,
            wall_seconds: 0.0,
            next_check: sim.time + check_interval,
            quiet: QuietTracker::default(),
        }
    }

    /// Ends the current stage with `reason` and begins `next`; returns the ended stage's record.
    fn next_stage<L: ContactLaw>(
        &mut self,
        next: Stage,
        sim: &Simulation<L>,
        reason: &str,
        check_interval: f64,
    ) -> StageRecord {
        let rec = self.finish(sim, reason);
        *self = StageClock::begin(next, sim, check_interval);
        rec
    }

    /// Whether the particles are quiescent by `q` at a check that is due (the time has reached
    /// the next check, which is then scheduled); false between checks.
    fn quiet_at_check<L: ContactLaw>(&mut self, sim: &Simulation<L>, q: &Quiescence) -> bool {
        sim.time >= self.next_check - 0.5 * sim.dt && {
            self.next_check += q.check_interval;
            self.quiet.check(q, &sim.particles)
        }
    }

    fn finish<L: ContactLaw>(&self, sim: &Simulation<L>, reason: impl Into<String>) -> StageRecord {
        StageRecord {
            name: self.stage.name().to_string(),
            steps: sim.steps - self.start_step,
            sim_time: sim.time - self.start_time,
            wall_seconds: self.wall_seconds,
            end_reason: reason.into(),
        }
    }
}

/// A packing protocol.
pub trait Protocol {
    /// The current stage.
    fn stage(&self) -> Stage;
    /// Runs at most `max_steps` steps of the current stage; returns the record of a stage
    /// that ended (the protocol then is in the next stage).
    fn advance<L: ContactLaw>(&mut self, sim: &mut Simulation<L>, max_steps: u64) -> Result<Option<StageRecord>>;
    /// Simulated time at which the run stops whatever the stage, s.
    fn t_end(&self) -> f64;
}

/// Refuses the settings every protocol shares: the end time, the contact step's parameters
/// (under that policy), the quiescence criterion.
fn validate_common(t_end: f64, step_policy: &StepPolicy, quiescence: &Quiescence) -> Result<()> {
    crate::error::require_positive("protocol.t_end", t_end)?;
    if let StepPolicy::Contacts(c) = step_policy {
        c.validate()?;
    }
    quiescence.validate("protocol.quiescence")
}

/// `n` steps with gravity `g` (if any) and growth `growth`, dispatched once for the chunk.
fn steps<L: ContactLaw, G: Growth>(sim: &mut Simulation<L>, n: u64, g: Option<Gravity>, growth: &mut G) {
    match g {
        Some(g) => steps_with(sim, n, &g, growth),
        None => steps_with(sim, n, &NoGravity, growth),
    }
}

fn steps_with<L: ContactLaw, B: BodyForce, G: Growth>(sim: &mut Simulation<L>, n: u64, b: &B, growth: &mut G) {
    for _ in 0..n {
        sim.step(b, growth);
    }
}

/// With the contact step policy, sets `sim.dt` from the contacts on step counts that are
/// multiples of its interval, and returns the steps to the next update (`u64::MAX` under a
/// fixed policy). `gravity`: the body force of the coming steps; `growth_speed`: the
/// largest rate of radius change, m/s.
fn update_step<L: ContactLaw>(
    sim: &mut Simulation<L>,
    policy: &StepPolicy,
    gravity: Option<Gravity>,
    growth_speed: f64,
) -> Result<u64> {
    let StepPolicy::Contacts(c) = policy else { return Ok(u64::MAX) };
    if sim.steps.is_multiple_of(c.interval) {
        sim.dt = contact_step(sim, c, gravity.map_or(Vec3::zeros(), |g| g.0), growth_speed)?;
    }
    Ok(c.interval - sim.steps % c.interval)
}

/// Steps until simulated time `t` (at least one), capped at `max`.
fn steps_until<L: ContactLaw>(sim: &Simulation<L>, t: f64, max: u64) -> u64 {
    (((t - sim.time) / sim.dt).ceil().max(1.0) as u64).min(max.max(1))
}

/// Height of the top of the bed: the highest point of any particle, m.
pub fn bed_top(p: &crate::particles::Particles) -> f64 {
    p.pos.iter().zip(&p.radius).map(|(x, r)| x.z + r).fold(f64::NEG_INFINITY, f64::max)
}
