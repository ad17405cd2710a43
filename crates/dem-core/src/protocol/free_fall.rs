//! FF, "generate - settle - compress" (paper section 4.3, SPEC section 3).
//!
//! Transitions:
//! - Generate -> Settle: the particles are placed (done before the simulation starts).
//! - Settle -> Compress: quiescent (see [`Quiescence`]), and not before the free-fall time
//!   of the container's height, so a bed generated at rest does not pass at once. The
//!   settled height is the top of the highest particle; the plate is put just above it
//!   (by `plate_gap`) and set moving at `plate_velocity`, to stop at
//!   `floor + compaction_ratio x (settled height - floor)`.
//! - Compress -> Relax: the plate has reached that height (exactly: it stops on it).
//! - Relax -> Done: quiescent, or t_end.
//!
//! Any stage ends the run at `t_end`.

use super::{Protocol, Quiescence, Stage, StageClock, StageRecord, bed_top, steps, steps_until};
use crate::contact::ContactLaw;
use crate::effects::{Gravity, NoGrowth};
use crate::error::{DemError, Result, require_positive};
use crate::simulation::Simulation;
use crate::step_policy::StepPolicy;
use crate::walls::PlateMotion;
use serde::{Deserialize, Serialize};

/// Parameters of FF.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FreeFallParams {
    /// Plate velocity during compression, m/s (negative: down).
    pub plate_velocity: f64,
    /// Final over settled bed height.
    pub compaction_ratio: f64,
    /// Gap between the bed top and the plate when compression starts, m.
    pub plate_gap: f64,
    /// Quiescence criterion of Settle and Relax.
    pub quiescence: Quiescence,
    /// Whether Relax ends at quiescence (else it runs to t_end).
    pub relax_until_quiescent: bool,
    /// End of the run, s.
    pub t_end: f64,
    /// Gravity (None: off).
    pub gravity: Option<Gravity>,
    /// How the time step is chosen.
    pub step_policy: StepPolicy,
}

impl FreeFallParams {
    /// Refuses non-physical values.
    pub fn validate(&self) -> Result<()> {
        if !(self.plate_velocity.is_finite() && self.plate_velocity < 0.0) {
            return Err(DemError::invalid(
                "protocol.plate_velocity",
                format!("must be < 0 (downwards), got {}", self.plate_velocity),
            ));
        }
        if !(self.compaction_ratio > 0.0 && self.compaction_ratio <= 1.0) {
            return Err(DemError::invalid(
                "protocol.compaction_ratio",
                format!("must lie in (0, 1], got {}", self.compaction_ratio),
            ));
        }
        require_positive("protocol.plate_gap", self.plate_gap)?;
        super::validate_common(self.t_end, &self.step_policy, &self.quiescence)
    }
}

/// The FF state machine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FreeFall {
    /// Parameters.
    pub params: FreeFallParams,
    /// Current stage and its clock.
    pub clock: StageClock,
    /// Earliest end of Settle, s.
    pub settle_min_time: f64,
    /// Bed height at the end of Settle, m.
    pub settled_height: Option<f64>,
    /// Height at which the plate stops, m.
    pub target_height: Option<f64>,
}

impl FreeFall {
    /// Starts in Settle (the particles are already generated).
    pub fn new<L: ContactLaw>(params: FreeFallParams, sim: &Simulation<L>) -> Result<Self> {
        params.validate()?;
        let b = &sim.walls.bounds;
        let settle_min_time = match params.gravity {
            Some(g) if g.0.norm() > 0.0 => (2.0 * (b.hi.z - b.lo.z) / g.0.norm()).sqrt(),
            _ => 0.0,
        };
        Ok(FreeFall {
            params,
            clock: StageClock::begin(Stage::Settle, sim, params.quiescence.check_interval),
            settle_min_time,
            settled_height: None,
            target_height: None,
        })
    }
}

impl Protocol for FreeFall {
    fn stage(&self) -> Stage {
        self.clock.stage
    }

    fn t_end(&self) -> f64 {
        self.params.t_end
    }

    fn advance<L: ContactLaw>(&mut self, sim: &mut Simulation<L>, max_steps: u64) -> Result<Option<StageRecord>> {
        let t0 = std::time::Instant::now();
        let g = self.params.gravity;
        let stage = self.clock.stage;
        let max_steps = max_steps.min(super::update_step(sim, &self.params.step_policy, g, 0.0)?);
        let mut n = steps_until(sim, self.clock.next_check.min(self.params.t_end), max_steps);
        if stage == Stage::Compress {
            // End the chunk on the step the plate stops, so Relax starts on a step fixed by
            // the physics, not by how the runner chunks the steps.
            let pl = sim.walls.plate;
            if let Some(stop) = pl.stop_at
                && pl.velocity != 0.0
            {
                let to_stop = ((stop - sim.walls.bounds.hi.z) / (pl.velocity * sim.dt)).ceil().max(1.0) as u64;
                n = n.min(to_stop);
            }
        }
        if stage != Stage::Done {
            steps(sim, n, g, &mut NoGrowth);
        }
        self.clock.wall_seconds += t0.elapsed().as_secs_f64();
        let q = self.params.quiescence;
        let quiet = self.clock.quiet_at_check(sim, &q);
        let at_end = sim.time >= self.params.t_end - 0.5 * sim.dt;
        let rec = match stage {
            Stage::Settle if quiet && sim.time - self.clock.start_time >= self.settle_min_time => {
                let floor = sim.walls.bounds.lo.z;
                let h = bed_top(&sim.particles);
                let target = floor + self.params.compaction_ratio * (h - floor);
                self.settled_height = Some(h);
                self.target_height = Some(target);
                sim.walls.bounds.hi.z = (h + self.params.plate_gap).min(sim.walls.bounds.hi.z);
                sim.walls.plate = PlateMotion { velocity: self.params.plate_velocity, stop_at: Some(target) };
                Some(self.clock.next_stage(Stage::Compress, sim, "quiescent", self.params.quiescence.check_interval))
            }
            Stage::Compress if sim.walls.plate.velocity == 0.0 => Some(self.clock.next_stage(
                Stage::Relax,
                sim,
                "plate at the compaction height",
                self.params.quiescence.check_interval,
            )),
            Stage::Relax if quiet && self.params.relax_until_quiescent => {
                Some(self.clock.next_stage(Stage::Done, sim, "quiescent", self.params.quiescence.check_interval))
            }
            _ => None,
        };
        if rec.is_none() && at_end && stage != Stage::Done {
            return Ok(Some(self.clock.next_stage(Stage::Done, sim, "t_end", self.params.quiescence.check_interval)));
        }
        Ok(rec)
    }
}
