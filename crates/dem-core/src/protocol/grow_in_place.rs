//! GP, "grow in place" (paper sections 4.4-4.5, SPEC section 3): GP1 with gravity during
//! growth, GP2 without it until every particle is full-size.
//!
//! Transitions:
//! - Seed -> Grow: particles placed at xi times their final radius in the final box
//!   (done before the simulation starts).
//! - Grow -> Settle: every radius has reached its target (eq 12 reaches it at
//!   t0 + T ln(1/xi); the staged schedule when its linear rates get there). With
//!   `adaptive_step` the time step is the case's times the current size ratio during
//!   growth, and the case's again from Settle on; with the contact step policy
//!   ([`crate::step_policy`]) it is set from the contacts in every stage.
//!
//! The staged schedule ([`StagedGrowth`]) is told the bed's touching contacts per particle
//! every `control_interval` steps (on step counts that are multiples of it).
//! - Settle -> Done: quiescent (see [`Quiescence`]), or t_end.

use super::{Protocol, Quiescence, Stage, StageClock, StageRecord, steps, steps_until};
use crate::contact::ContactLaw;
use crate::effects::{ExponentialGrowth, Gravity, Growth, GrowthLaw, NoGrowth, StagedGrowth};
use crate::error::{DemError, Result, require_positive};
use crate::simulation::Simulation;
use crate::step_policy::StepPolicy;
use serde::{Deserialize, Serialize};

/// How the particles grow.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Schedule {
    /// The paper's eq 12 with time constant T, s.
    Exponential {
        /// T, s.
        time_constant: f64,
        /// Eq 12's retimes, in order (None: T throughout).
        #[serde(default)]
        retimes: [Option<Retime>; MAX_RETIMES],
    },
    /// Linear in the size ratio at the rate of the bed's stage (see [`StagedGrowth`]).
    Staged {
        /// df/dt while dilute, forming and jammed, 1/s.
        rates: [f64; 3],
        /// Touching contacts per particle from which the bed is forming, and jammed.
        thresholds: [f64; 2],
        /// Steps between two looks at the bed.
        control_interval: u64,
    },
}

/// Retimes of eq 12 a schedule may hold.
pub const MAX_RETIMES: usize = 3;

/// Steps between two looks at the bed for eq 12's retimes.
pub const RETIME_INTERVAL: u64 = 100;

/// What the bed must reach for eq 12 to be retimed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RetimeTrigger {
    /// Touching contacts per particle (a formed adhesive neck counts).
    Contacts(f64),
    /// The pairs' overlaps over the sums of their radii, summed, per particle
    /// ([`Simulation::overlap_per_particle`]): the box squeezes the bed.
    Overlap(f64),
}

/// Eq 12 goes on with the time constant `time_constant` once the bed reaches `when` (and
/// every retime before it has happened); the size goes on from where it is, what is left
/// of it shrinks at the new pace. Once squeezed by the box the bed is a formed structure
/// that the growth only compresses, at eq 12's slowest rates (its tail approaches full size
/// at xi / T): the growth may then go faster without moving the particles' arrangement
/// (`benches/results/2026-12-22-jkr-gp1-retime.md`). Never back.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Retime {
    /// When.
    pub when: RetimeTrigger,
    /// T from then on, s.
    pub time_constant: f64,
}

/// Parameters of GP.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GrowInPlaceParams {
    /// Initial over final radius (paper: 0.01).
    pub xi: f64,
    /// The growth schedule.
    pub schedule: Schedule,
    /// How the time step is chosen.
    pub step_policy: StepPolicy,
    /// Gravity during growth (GP1: true; GP2: false).
    pub gravity_during_growth: bool,
    /// Factor on gravity during growth (GP1; 1: the case's gravity).
    #[serde(default = "one")]
    pub growth_gravity_scale: f64,
    /// Quiescence criterion of Settle.
    pub quiescence: Quiescence,
    /// End of the run, s.
    pub t_end: f64,
    /// Gravity (None: off in every stage).
    pub gravity: Option<Gravity>,
    /// Scale the time step with the particles' size while they grow, so the ratio of dt to
    /// the Rayleigh step (which is proportional to the radius) stays that of the full-size
    /// particles. Off reproduces the paper (the final size's dt throughout), which makes
    /// the seeds' contacts up to 1/xi times too stiff for the step: adhesive (JKR) seeds
    /// then blow up. On, growth costs about twice the steps.
    pub adaptive_step: bool,
}

impl GrowInPlaceParams {
    /// Refuses non-physical values.
    pub fn validate(&self) -> Result<()> {
        if !(self.xi > 0.0 && self.xi <= 1.0) {
            return Err(DemError::invalid("protocol.xi", format!("must lie in (0, 1], got {}", self.xi)));
        }
        match self.schedule {
            Schedule::Exponential { time_constant, retimes } => {
                require_positive("protocol.growth_time_constant", time_constant)?;
                for (k, r) in retimes.iter().enumerate() {
                    let Some(r) = r else { continue };
                    let field = |name: &str| format!("protocol.growth_retimes[{k}].{name}");
                    require_positive(&field("time_constant"), r.time_constant)?;
                    match r.when {
                        RetimeTrigger::Contacts(z) if !(z >= 0.0 && z.is_finite()) => {
                            return Err(DemError::invalid(
                                field("from_contacts"),
                                format!("must be a number of contacts per particle >= 0, got {z}"),
                            ));
                        }
                        RetimeTrigger::Overlap(o) if !(o > 0.0 && o < 1.0) => {
                            return Err(DemError::invalid(
                                field("from_overlap"),
                                format!(
                                    "must lie in (0, 1) (overlaps over the sums of the radii, per particle), got {o}"
                                ),
                            ));
                        }
                        _ => {}
                    }
                }
            }
            Schedule::Staged { rates, thresholds, control_interval } => {
                for (r, name) in rates.iter().zip(["dilute_rate", "forming_rate", "jammed_rate"]) {
                    require_positive(&format!("protocol.schedule.{name}"), *r)?;
                }
                if !(thresholds[0] >= 0.0 && thresholds[1] >= thresholds[0] && thresholds[1].is_finite()) {
                    return Err(DemError::invalid(
                        "protocol.schedule",
                        format!(
                            "forming_from ({}) must be >= 0 and at most jammed_from ({})",
                            thresholds[0], thresholds[1]
                        ),
                    ));
                }
                if control_interval == 0 {
                    return Err(DemError::invalid("protocol.schedule.control_interval", "must be at least 1 step"));
                }
            }
        }
        if let StepPolicy::Contacts(c) = self.step_policy {
            c.validate()?;
            if self.adaptive_step {
                return Err(DemError::invalid(
                    "protocol.adaptive_step",
                    "must be false with time.policy = \"contacts\" (the contacts set the step)",
                ));
            }
        }
        require_positive("protocol.growth_gravity_scale", self.growth_gravity_scale)?;
        if self.growth_gravity_scale != 1.0 && !self.gravity_during_growth {
            return Err(DemError::invalid(
                "protocol.growth_gravity_scale",
                "scales gravity during growth: it needs gravity_during_growth = true (GP1)",
            ));
        }
        require_positive("protocol.t_end", self.t_end)?;
        self.quiescence.validate("protocol.quiescence")
    }
}

/// The GP state machine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GrowInPlace {
    /// Parameters.
    pub params: GrowInPlaceParams,
    /// Current stage and its clock.
    pub clock: StageClock,
    /// The growth law (targets and progress).
    pub growth: GrowthLaw,
    /// The case's time step (that of the full-size particles), s.
    pub base_dt: f64,
    /// Step at which the adaptive time step is next updated.
    pub next_dt_update: u64,
    /// Step at which the staged schedule next looks at the bed.
    #[serde(default)]
    pub next_control: u64,
    /// Times at which eq 12 was retimed, s, in the schedule's order.
    #[serde(default)]
    pub retimed_at: Vec<f64>,
}

impl GrowInPlace {
    /// Starts in Grow; `target` holds the final radii (the simulation's particles are at
    /// xi times them).
    pub fn new<L: ContactLaw>(params: GrowInPlaceParams, target: Vec<f64>, sim: &Simulation<L>) -> Result<Self> {
        params.validate()?;
        if target.len() != sim.particles.len() {
            return Err(DemError::invalid("particles", "one target radius per particle is needed"));
        }
        let growth = match params.schedule {
            Schedule::Exponential { time_constant, .. } => {
                GrowthLaw::Exponential(ExponentialGrowth::new(target, params.xi, time_constant, sim.time))
            }
            Schedule::Staged { rates, thresholds, .. } => {
                GrowthLaw::Staged(StagedGrowth::new(target, params.xi, rates, thresholds, sim.time))
            }
        };
        Ok(GrowInPlace {
            params,
            clock: StageClock::begin(Stage::Grow, sim, params.quiescence.check_interval),
            growth,
            base_dt: sim.dt,
            next_dt_update: sim.steps,
            next_control: sim.steps,
            retimed_at: Vec::new(),
        })
    }
}

impl Protocol for GrowInPlace {
    fn stage(&self) -> Stage {
        self.clock.stage
    }

    fn t_end(&self) -> f64 {
        self.params.t_end
    }

    fn advance<L: ContactLaw>(&mut self, sim: &mut Simulation<L>, max_steps: u64) -> Result<Option<StageRecord>> {
        let t0 = std::time::Instant::now();
        let stage = self.clock.stage;
        let t_end = self.params.t_end;
        let rec = match stage {
            Stage::Grow => {
                let scale = self.params.growth_gravity_scale;
                let g = if self.params.gravity_during_growth {
                    self.params.gravity.map(|g| Gravity(g.0 * scale))
                } else {
                    None
                };
                let mut max = max_steps;
                if let (GrowthLaw::Staged(st), Schedule::Staged { control_interval, .. }) =
                    (&mut self.growth, self.params.schedule)
                {
                    if sim.steps >= self.next_control {
                        let z = sim.contacts_per_particle();
                        st.control(sim.time, z);
                        self.next_control = next_multiple(sim.steps, control_interval);
                    }
                    max = max.min(self.next_control - sim.steps);
                }
                if let (GrowthLaw::Exponential(eq12), Schedule::Exponential { retimes, .. }) =
                    (&mut self.growth, self.params.schedule)
                    && let Some(Some(next)) = retimes.get(self.retimed_at.len())
                {
                    if sim.steps >= self.next_control {
                        let reached = match next.when {
                            RetimeTrigger::Contacts(z) => sim.contacts_per_particle() >= z,
                            RetimeTrigger::Overlap(o) => sim.overlap_per_particle() >= o,
                        };
                        if reached {
                            eq12.retime(sim.time, next.time_constant);
                            self.retimed_at.push(sim.time);
                        }
                        self.next_control = next_multiple(sim.steps, RETIME_INTERVAL);
                    }
                    max = max.min(self.next_control - sim.steps);
                }
                max = max.min(super::update_step(sim, &self.params.step_policy, g, self.growth.speed(sim.time))?);
                if self.params.adaptive_step {
                    // dt follows the size, updated every `dt_period` steps (the size changes
                    // by ~1% of T in a period). Updates fall on steps fixed by this state
                    // alone, so the trajectory does not depend on how the runner chunks
                    // the steps (output intervals, checkpoints).
                    if sim.steps >= self.next_dt_update {
                        let f = self.growth.factor(sim.time);
                        sim.dt = self.base_dt * f.max(self.params.xi);
                        let period = ((0.01 * self.growth.time_scale() / sim.dt) as u64).clamp(1, 2000);
                        self.next_dt_update = sim.steps + period;
                    }
                    max = max.min(self.next_dt_update - sim.steps);
                }
                let n = steps_until(sim, self.growth.completion_time().min(t_end), max);
                steps(sim, n, g, &mut self.growth);
                self.clock.wall_seconds += t0.elapsed().as_secs_f64();
                if self.growth.done() && self.params.adaptive_step {
                    sim.dt = self.base_dt;
                }
                self.growth.done().then(|| {
                    let reason = if self.retimed_at.is_empty() {
                        "full size".to_string()
                    } else {
                        let at: Vec<String> = self.retimed_at.iter().map(|t| format!("{t:.4e}")).collect();
                        format!("full size (eq 12 retimed at {} s)", at.join(", "))
                    };
                    self.clock.next_stage(Stage::Settle, sim, &reason, self.params.quiescence.check_interval)
                })
            }
            Stage::Settle => {
                let max = max_steps.min(super::update_step(sim, &self.params.step_policy, self.params.gravity, 0.0)?);
                let n = steps_until(sim, self.clock.next_check.min(t_end), max);
                steps(sim, n, self.params.gravity, &mut NoGrowth);
                self.clock.wall_seconds += t0.elapsed().as_secs_f64();
                let q = self.params.quiescence;
                let quiet = self.clock.quiet_at_check(sim, &q);
                quiet.then(|| {
                    self.clock.next_stage(Stage::Done, sim, "quiescent", self.params.quiescence.check_interval)
                })
            }
            _ => None,
        };
        if rec.is_none() && stage != Stage::Done && sim.time >= t_end - 0.5 * sim.dt {
            return Ok(Some(self.clock.next_stage(Stage::Done, sim, "t_end", self.params.quiescence.check_interval)));
        }
        Ok(rec)
    }
}

fn one() -> f64 {
    1.0
}

/// The first multiple of `k` above `steps`.
fn next_multiple(steps: u64, k: u64) -> u64 {
    (steps / k + 1) * k
}
