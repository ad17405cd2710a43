//! The time-step policy: a fixed step, or the step the contacts call for.
//!
//! With [`StepPolicy::Contacts`] the step is set every `interval` steps from the listed
//! pairs and the wall contacts, as the smallest of
//! - `max_step`;
//! - for each touching contact (or formed adhesive neck), `stability / omega` with
//!   omega = sqrt(S / m*), S the law's normal stiffness at the overlap the contact may
//!   reach before the next update: its overlap plus what its approach adds over `interval`
//!   steps of at most twice the current step (the step at most doubles from one update to
//!   the next), but no more than the contact's energy reaches (its elastic energy plus the
//!   kinetic energy of the approach). The approach speed is the relative speed, raised by
//!   what gravity can add to it before the next update and by the growth closing the gap.
//!   Velocity Verlet is stable for omega dt < 2; a particle held by several contacts
//!   vibrates up to ~2.5 times faster than one contact, hence a default of 0.4;
//! - for each approaching pair, `4 / (steps_per_collision omega_i)`, omega_i at the overlap
//!   of a Hertz impact at that approach speed (the contact then lasts 4.03 / omega_i: a
//!   collision spans at least `steps_per_collision` steps).
//!
//! So a bed at rest, or seeds drifting apart, are stepped at `max_step`, and the step
//! shrinks only where a contact is stiff (large overlap, JKR neck, small particles) or a
//! collision fast. The step is a function of the state alone, updated on step counts that
//! are multiples of `interval`, so a run is the same whatever its chunking and thread count.

use crate::contact::ContactLaw;
use crate::error::{DemError, Result, require_positive};
use crate::material::PairParams;
use crate::math::Vec3;
use crate::simulation::Simulation;
use crate::walls::FACES;
use serde::{Deserialize, Serialize};

/// Settings of the contact-driven step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactStep {
    /// Largest step, s.
    pub max_step: f64,
    /// omega dt of the stiffest contact.
    pub stability: f64,
    /// Fewest steps a collision spans.
    pub steps_per_collision: f64,
    /// Steps between updates of the step.
    pub interval: u64,
    /// Smallest step accepted, s: below it the state is called unstable.
    pub min_step: f64,
}

/// How the time step is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StepPolicy {
    /// The case's step throughout (or the protocol's own rule, GP's `adaptive_step`).
    Fixed,
    /// The step the contacts call for.
    Contacts(ContactStep),
}

impl ContactStep {
    /// The largest step after `dt`.
    fn next_max(&self, dt: f64) -> f64 {
        (2.0 * dt).min(self.max_step)
    }

    /// Refuses settings that cannot work.
    pub fn validate(&self) -> Result<()> {
        require_positive("time.step (the largest step)", self.max_step)?;
        if !(self.stability > 0.0 && self.stability < 2.0) {
            return Err(DemError::invalid(
                "time.stability",
                format!("must lie in (0, 2): velocity Verlet is unstable beyond omega dt = 2; got {}", self.stability),
            ));
        }
        if !(self.steps_per_collision >= 4.0 && self.steps_per_collision.is_finite()) {
            return Err(DemError::invalid(
                "time.steps_per_collision",
                format!("must be at least 4, got {}", self.steps_per_collision),
            ));
        }
        if self.interval == 0 {
            return Err(DemError::invalid("time.update_interval", "must be at least 1 step"));
        }
        require_positive("time.min_step", self.min_step)?;
        if self.min_step > self.max_step {
            return Err(DemError::invalid(
                "time.min_step",
                format!("{} is above the largest step {}", self.min_step, self.max_step),
            ));
        }
        Ok(())
    }
}

/// What one contact asks of the step, as 1 / dt^2 (0 when it cannot touch before the next
/// update): the square keeps roots and divisions out of the loop over every listed pair.
/// `v` bounds the relative speed until then, `closing` the rate at which growth closes the
/// gap; `inv_m` is 1 / m*.
#[inline]
#[allow(clippy::too_many_arguments)]
fn contact_demand<L: ContactLaw>(
    c: &ContactStep,
    lookahead: f64,
    p: &PairParams,
    overlap: f64,
    reach: f64,
    v: f64,
    closing: f64,
    r_eff: f64,
    inv_m: f64,
) -> f64 {
    // Growth closes a gap like an approach: it adds to the speed of the collision.
    let v = v + closing;
    let ahead = overlap + v * lookahead;
    if ahead <= -reach {
        return 0.0;
    }
    // Overlaps are compared through their 5/2 powers, the Hertz energy's: the impact overlap
    // is x^(2/5) with x = 15 m* v^2 / (16 E* sqrt R*), and the root is taken only where the
    // collision criterion may bind.
    let p25 = |d: f64| d * d * d.sqrt();
    let x = 15.0 * v * v / (16.0 * inv_m * p.e_star * r_eff.sqrt());
    let floor = 1e-12 * r_eff;
    let m_eff = 1.0 / inv_m;
    let mut demand = 0.0f64;
    let mut contact = floor;
    if overlap > -reach {
        // A contact (touching, or an adhesive neck): its stiffness at the overlap it may
        // reach before the next update, but never beyond what its energy reaches (Hertz: its
        // elastic energy now plus the kinetic energy of the approach).
        let o = overlap.max(0.0);
        contact = if ahead <= 0.0 || p25(ahead) <= p25(o) + x { ahead } else { (p25(o) + x).powf(0.4) }.max(floor);
        let s = L::stiffness(p, contact, r_eff, m_eff);
        demand = s * inv_m / (c.stability * c.stability);
    }
    // A collision at this approach speed, now or before the next update: it binds only where
    // its overlap passes the contact's or its factor is below `stability`.
    let factor = 4.0 / c.steps_per_collision;
    if v > 0.0 && (x > p25(contact) || factor < c.stability) {
        let s = L::stiffness(p, x.powf(0.4).max(floor), r_eff, m_eff);
        demand = demand.max(s * inv_m / (factor * factor));
    }
    demand
}

/// The step one contact allows (infinite when it cannot touch before the next update).
#[cfg(test)]
#[allow(clippy::too_many_arguments)]
fn contact_limit<L: ContactLaw>(
    c: &ContactStep,
    lookahead: f64,
    p: &PairParams,
    overlap: f64,
    reach: f64,
    v: f64,
    closing: f64,
    r_eff: f64,
    m_eff: f64,
) -> f64 {
    1.0 / contact_demand::<L>(c, lookahead, p, overlap, reach, v, closing, r_eff, 1.0 / m_eff).sqrt()
}

/// The step the contacts of `sim` call for under body acceleration `gravity`;
/// `growth_speed` is the largest rate of radius change, m/s (0 without growth). An error
/// when it falls below `min_step`.
pub fn contact_step<L: ContactLaw>(
    sim: &Simulation<L>,
    c: &ContactStep,
    gravity: Vec3,
    growth_speed: f64,
) -> Result<f64> {
    let p = &sim.particles;
    let dt_max = c.next_max(sim.dt);
    let lookahead = c.interval as f64 * dt_max;
    let mut demand = 1.0 / (dt_max * dt_max);
    let mut worst = None;
    // What gravity may add to a relative speed before the next update (uniform gravity adds
    // nothing between particles, but one may rest while the other falls). Contact forces
    // are left out: a contact's own force opens it, and a push from a third body changes a
    // speed over a collision's duration, more than an update interval.
    let gain = gravity.norm() * lookahead;
    for (i, j) in sim.neighbors().pairs() {
        let (i, j) = (i as usize, j as usize);
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let overlap = ri + rj - (p.pos[j] - p.pos[i]).norm();
        let v = (p.vel[j] - p.vel[i]).norm() + gain;
        let pp = sim.table.pair(p.material[i], p.material[j]);
        let r_eff = ri * rj / (ri + rj);
        let inv_m = p.inv_mass[i] + p.inv_mass[j];
        let reach = L::reach(pp, r_eff);
        let d = contact_demand::<L>(c, lookahead, pp, overlap, reach, v, 2.0 * growth_speed, r_eff, inv_m);
        if d > demand {
            demand = d;
            worst = Some((i, Some(j), overlap));
        }
    }
    let w = &sim.walls;
    for i in 0..p.len() {
        for (face, &(axis, side)) in FACES.iter().enumerate() {
            if !w.active[face] {
                continue;
            }
            let r = p.radius[i];
            let overlap = r - side * (w.position(face) - p.pos[i][axis]);
            let v = (p.vel[i] - w.velocity(face)).norm() + gain;
            if overlap + (v + growth_speed) * lookahead < -0.1 * r {
                continue;
            }
            let wp = sim.table.wall(p.material[i], face);
            let d = contact_demand::<L>(c, lookahead, wp, overlap, L::reach(wp, r), v, growth_speed, r, p.inv_mass[i]);
            if d > demand {
                demand = d;
                worst = Some((i, None, overlap));
            }
        }
    }
    let dt = 1.0 / demand.sqrt();
    if dt < c.min_step {
        let (i, j, overlap) = worst.expect("a contact set the step below the largest");
        let with = j.map_or("a wall".to_string(), |j| format!("particle {j}"));
        return Err(DemError::Unstable {
            step: sim.steps,
            reason: format!(
                "the contacts call for a time step of {dt:.3e} s, below time.min_step {:.3e} s: particle {i} and {with} \
                 overlap by {overlap:.3e} m (radius {:.3e} m); the contact is too stiff or the collision too fast for this \
                 material (lower the growth rate or the impact speed, or the stiffness)",
                c.min_step, p.radius[i]
            ),
        });
    }
    Ok(dt)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::HertzLaw;
    use crate::material::{Material, MixingOptions, PairTable, WallMaterial};

    fn params() -> PairParams {
        let t = PairTable::new(&[Material::paper()], &[WallMaterial::default(); 6], MixingOptions::default(), |_| {
            (0.1, 0.1)
        })
        .unwrap();
        *t.pair(0, 0)
    }

    const C: ContactStep =
        ContactStep { max_step: 1e-6, stability: 0.4, steps_per_collision: 20.0, interval: 1, min_step: 1e-12 };

    #[test]
    fn a_collision_spans_the_steps_asked() {
        let p = params();
        let (r, m) = (6.25e-6, 1.0226e-11);
        for v in [1e-3, 0.1, 1.0] {
            let t_c = crate::timestep::hertz_contact_duration(p.e_star, r, m, v);
            let dt = contact_limit::<HertzLaw>(&C, 1e-6, &p, -1e-10, 0.0, v, 0.0, r, m);
            let steps = t_c / dt;
            assert!((steps / 20.0 - 1.0).abs() < 0.02, "v {v}: {steps} steps");
        }
    }

    #[test]
    fn a_static_contact_is_stepped_by_its_stiffness() {
        let p = params();
        let (r, m, d): (f64, f64, f64) = (6.25e-6, 1.0226e-11, 2.5e-7);
        let s = 2.0 * p.e_star * (r * d).sqrt();
        let dt = contact_limit::<HertzLaw>(&C, 1e-6, &p, d, 0.0, 0.0, 0.0, r, m);
        assert!((dt / (0.4 * (m / s).sqrt()) - 1.0).abs() < 1e-9);
        // Apart and receding: no limit.
        assert_eq!(contact_limit::<HertzLaw>(&C, 1e-6, &p, -1e-7, 0.0, 1e-3, 0.0, r, m), f64::INFINITY);
    }

    #[test]
    fn bad_settings_are_refused() {
        assert!(C.validate().is_ok());
        assert!(ContactStep { stability: 2.0, ..C }.validate().is_err());
        assert!(ContactStep { steps_per_collision: 3.0, ..C }.validate().is_err());
        assert!(ContactStep { interval: 0, ..C }.validate().is_err());
        assert!(ContactStep { min_step: 2e-6, ..C }.validate().is_err());
    }
}
