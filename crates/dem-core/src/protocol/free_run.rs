//! A free run: the particles as placed or given (positions, velocities) move under the
//! case's effects in the closed box, no plate moving and no growth, until `t_end` or, when
//! asked, until quiescent. What LAMMPS's `run N` does; the scene of an impact on a wall, a
//! rebound, a bed left to settle.
//!
//! Transitions: Run -> Done at `t_end`, or at quiescence (see [`Quiescence`]) with
//! `until_quiescent`.

use super::{Protocol, Quiescence, Stage, StageClock, StageRecord, steps, steps_until};
use crate::contact::ContactLaw;
use crate::effects::{Gravity, NoGrowth};
use crate::error::Result;
use crate::simulation::Simulation;
use crate::step_policy::StepPolicy;
use serde::{Deserialize, Serialize};

/// Parameters of a free run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FreeRunParams {
    /// End of the run, s.
    pub t_end: f64,
    /// Whether the run ends when quiescent (else at t_end only).
    pub until_quiescent: bool,
    /// Quiescence criterion.
    pub quiescence: Quiescence,
    /// Gravity (None: off).
    pub gravity: Option<Gravity>,
    /// How the time step is chosen.
    pub step_policy: StepPolicy,
}

impl FreeRunParams {
    /// Refuses non-physical values.
    pub fn validate(&self) -> Result<()> {
        super::validate_common(self.t_end, &self.step_policy, &self.quiescence)
    }
}

/// The free run's state machine: one stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FreeRun {
    /// Parameters.
    pub params: FreeRunParams,
    /// Current stage and its clock.
    pub clock: StageClock,
}

impl FreeRun {
    /// Starts in Run.
    pub fn new<L: ContactLaw>(params: FreeRunParams, sim: &Simulation<L>) -> Result<Self> {
        params.validate()?;
        Ok(FreeRun { params, clock: StageClock::begin(Stage::Run, sim, params.quiescence.check_interval) })
    }
}

impl Protocol for FreeRun {
    fn stage(&self) -> Stage {
        self.clock.stage
    }

    fn t_end(&self) -> f64 {
        self.params.t_end
    }

    fn advance<L: ContactLaw>(&mut self, sim: &mut Simulation<L>, max_steps: u64) -> Result<Option<StageRecord>> {
        if self.clock.stage == Stage::Done {
            return Ok(None);
        }
        let t0 = std::time::Instant::now();
        let (g, q) = (self.params.gravity, self.params.quiescence);
        let max_steps = max_steps.min(super::update_step(sim, &self.params.step_policy, g, 0.0)?);
        // Without the quiescence rule the checks are not needed: chunks run to t_end.
        let next = if self.params.until_quiescent { self.clock.next_check } else { f64::INFINITY };
        steps(sim, steps_until(sim, next.min(self.params.t_end), max_steps), g, &mut NoGrowth);
        self.clock.wall_seconds += t0.elapsed().as_secs_f64();
        let quiet = self.params.until_quiescent && self.clock.quiet_at_check(sim, &q);
        let reason = if quiet {
            "quiescent"
        } else if sim.time >= self.params.t_end - 0.5 * sim.dt {
            "t_end"
        } else {
            return Ok(None);
        };
        Ok(Some(self.clock.next_stage(Stage::Done, sim, reason, q.check_interval)))
    }
}
