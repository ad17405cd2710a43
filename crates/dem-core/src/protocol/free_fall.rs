//! FF, "generate - settle - compress" (paper section 4.3, SPEC section 3).
//!
//! Transitions:
//! - Generate -> Settle: the particles are placed (done before the simulation starts).
//! - Settle -> Compress: quiescent (see [`Quiescence`]), and not before the free-fall time
//!   of the container's height, so a bed generated at rest does not pass at once. The
//!   settled height is the top of the highest particle; the plate is put just above it
//!   (by `plate_gap`) and set moving at `plate_velocity`, to stop at
//!   `floor + compaction_ratio x (settled height - floor)`, or at the [`CompressionTarget`]:
//!   a height, the height at which the bed has a porosity, or driven by a servo that holds
//!   a pressure. A target at or above the plate's start puts the plate there.
//! - Compress -> Relax: the plate has reached that height (exactly: it stops on it); under
//!   the servo, the pressure has stayed within the tolerance of its target for `hold`
//!   consecutive checks of the quiescence criterion.
//! - Relax -> Done: quiescent (the servo still holding its pressure), or t_end.
//!
//! Any stage ends the run at `t_end`.

use super::{Protocol, Quiescence, Stage, StageClock, StageRecord, bed_top, steps, steps_until};
use crate::analysis::sphere_box::sphere_volume;
use crate::analysis::{Packing, porosity};
use crate::contact::ContactLaw;
use crate::effects::{Gravity, NoGrowth};
use crate::error::{DemError, Result, require_positive};
use crate::simulation::Simulation;
use crate::step_policy::StepPolicy;
use crate::walls::{PlateMotion, Servo};
use serde::{Deserialize, Serialize};

/// Where FF's compression ends, instead of `compaction_ratio`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum CompressionTarget {
    /// The plate stops at this height, m.
    Height(f64),
    /// The plate stops where the bed below it has this porosity (as the analysis measures
    /// it: overlaps and what crosses the walls taken off), to [`POROSITY_TOLERANCE`]: first at
    /// `floor + V / (A (1 - porosity))`, `V` the particles' volume, `A` the floor's area; there
    /// the analysed solid volume (less than `V` by the overlaps) sets the next stop, and so on.
    Porosity(f64),
    /// A servo ([`Servo`]) holds this pressure on the plate, Pa.
    Pressure {
        /// Target pressure, Pa.
        pressure: f64,
        /// Gain on the relative pressure error (full speed beyond `1 / gain` of it).
        gain: f64,
        /// Largest plate speed, m/s.
        max_velocity: f64,
        /// Held when within this fraction of the target.
        tolerance: f64,
    },
}

/// How close to its target a porosity stop ends.
pub const POROSITY_TOLERANCE: f64 = 1e-4;

/// Parameters of FF.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FreeFallParams {
    /// Plate velocity during compression, m/s (negative: down).
    pub plate_velocity: f64,
    /// Final over settled bed height (unless `target` is set).
    pub compaction_ratio: f64,
    /// Where the compression ends instead; `None`: at `compaction_ratio`.
    #[serde(default)]
    pub target: Option<CompressionTarget>,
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
        match self.target {
            Some(CompressionTarget::Height(h)) => require_positive("protocol.compress_to.height", h)?,
            Some(CompressionTarget::Porosity(e)) if !(e > 0.0 && e < 1.0) => {
                return Err(DemError::invalid("protocol.compress_to.porosity", format!("must lie in (0, 1), got {e}")));
            }
            Some(CompressionTarget::Pressure { pressure, gain, max_velocity, tolerance }) => {
                require_positive("protocol.compress_to.pressure", pressure)?;
                require_positive("protocol.compress_to.gain", gain)?;
                require_positive("protocol.compress_to.max_velocity", max_velocity)?;
                if !(tolerance > 0.0 && tolerance < 1.0) {
                    return Err(DemError::invalid(
                        "protocol.compress_to.tolerance",
                        format!("must lie in (0, 1), got {tolerance}"),
                    ));
                }
            }
            _ => {}
        }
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
    /// Height at which the plate stops, m (none under the servo).
    pub target_height: Option<f64>,
    /// Consecutive checks with the servo's pressure within its tolerance.
    #[serde(default)]
    pub held: u32,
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
            held: 0,
        })
    }
}

impl FreeFall {
    /// Sets the plate going from the settled bed: placed `plate_gap` above its top (never
    /// above the container), moving to its stop, or under the servo.
    fn start_compression<L: ContactLaw>(&mut self, sim: &mut Simulation<L>) {
        let b = sim.walls.bounds;
        let h = bed_top(&sim.particles);
        self.settled_height = Some(h);
        let start = (h + self.params.plate_gap).min(b.hi.z);
        let area = sim.plate_area();
        let stop = match self.params.target {
            None => b.lo.z + self.params.compaction_ratio * (h - b.lo.z),
            Some(CompressionTarget::Height(z)) => z,
            Some(CompressionTarget::Porosity(e)) => {
                let solid: f64 = sim.particles.radius.iter().map(|&r| sphere_volume(r)).sum();
                b.lo.z + solid / (area * (1.0 - e))
            }
            Some(CompressionTarget::Pressure { pressure, gain, max_velocity, .. }) => {
                sim.walls.bounds.hi.z = start;
                let servo = Servo { pressure, gain, max_velocity, area, ceiling: b.hi.z };
                sim.walls.plate = PlateMotion { velocity: -max_velocity, stop_at: None, servo: Some(servo) };
                return;
            }
        };
        self.target_height = Some(stop.min(b.hi.z));
        if stop >= start {
            // Nothing to compress: the plate is put at its stop (at most the container's top).
            sim.walls.bounds.hi.z = stop.min(b.hi.z);
            sim.walls.plate = PlateMotion::default();
        } else {
            sim.walls.bounds.hi.z = start;
            sim.walls.plate = PlateMotion { velocity: self.params.plate_velocity, stop_at: Some(stop), servo: None };
        }
    }
}

impl FreeFall {
    /// At a porosity stop: whether the analysed porosity is still above the target, in which
    /// case the plate is sent on to the height the analysed solid volume calls for.
    fn compress_further<L: ContactLaw>(&mut self, sim: &mut Simulation<L>) -> Result<bool> {
        let Some(CompressionTarget::Porosity(target)) = self.params.target else { return Ok(false) };
        let b = sim.walls.bounds;
        let packing = Packing::new(&sim.particles.pos, &sim.particles.radius, b)
            .map_err(|e| DemError::invalid("protocol.compress_to.porosity", e.to_string()))?
            .within(sim.shape.as_ref());
        let now = porosity(&packing).porosity;
        if now <= target + POROSITY_TOLERANCE || b.hi.z <= b.lo.z {
            return Ok(false);
        }
        let solid = (1.0 - now) * packing.domain_volume();
        let area = sim.plate_area();
        let stop = b.lo.z + solid / (area * (1.0 - target));
        self.target_height = Some(stop);
        sim.walls.plate = PlateMotion { velocity: self.params.plate_velocity, stop_at: Some(stop), servo: None };
        Ok(true)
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
        let due = sim.time >= self.clock.next_check - 0.5 * sim.dt;
        let quiet = self.clock.quiet_at_check(sim, &q);
        if let (Stage::Compress, true, Some(s)) = (stage, due, sim.walls.plate.servo) {
            let tolerance = match self.params.target {
                Some(CompressionTarget::Pressure { tolerance, .. }) => tolerance,
                _ => 0.0,
            };
            let within = (sim.plate_force() / s.area - s.pressure).abs() <= tolerance * s.pressure;
            self.held = if within { self.held + 1 } else { 0 };
        }
        let at_end = sim.time >= self.params.t_end - 0.5 * sim.dt;
        let rec = match stage {
            Stage::Settle if quiet && sim.time - self.clock.start_time >= self.settle_min_time => {
                self.start_compression(sim);
                Some(self.clock.next_stage(Stage::Compress, sim, "quiescent", self.params.quiescence.check_interval))
            }
            Stage::Compress if sim.walls.plate.servo.is_some() && self.held >= q.hold => Some(self.clock.next_stage(
                Stage::Relax,
                sim,
                "pressure held within its tolerance",
                self.params.quiescence.check_interval,
            )),
            Stage::Compress if sim.walls.plate.velocity == 0.0 && self.compress_further(sim)? => None,
            Stage::Compress if sim.walls.plate.servo.is_none() && sim.walls.plate.velocity == 0.0 => {
                Some(self.clock.next_stage(
                    Stage::Relax,
                    sim,
                    "plate at the compaction height",
                    self.params.quiescence.check_interval,
                ))
            }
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
