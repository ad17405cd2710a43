//! Effects a scene switches on or off: body forces (gravity) and particle growth. Each is a
//! type; the "off" variants are zero-sized and their `ON` constant is false, so the step
//! compiled for them contains no code, no branch and no memory for the effect.
//!
//! The protocol passes the effects into each [`crate::simulation::Simulation::step`] call,
//! so one simulation can run a stage without gravity and the next with it (paper GP2).

use crate::math::Vec3;
use crate::particles::Particles;
use serde::{Deserialize, Serialize};

/// A uniform acceleration of every particle.
pub trait BodyForce: Sync {
    /// Whether the effect is on.
    const ON: bool;
    /// The acceleration, m/s2.
    fn acceleration(&self) -> Vec3;
}

/// No body force.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoGravity;

impl BodyForce for NoGravity {
    const ON: bool = false;
    #[inline(always)]
    fn acceleration(&self) -> Vec3 {
        Vec3::zeros()
    }
}

/// Gravity: a constant acceleration (SPEC: 9.81 m/s2 along -z).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gravity(pub Vec3);

impl Gravity {
    /// Earth gravity along -z.
    pub fn earth() -> Self {
        Gravity(Vec3::new(0.0, 0.0, -9.81))
    }
}

impl BodyForce for Gravity {
    const ON: bool = true;
    #[inline(always)]
    fn acceleration(&self) -> Vec3 {
        self.0
    }
}

/// A change of particle sizes with time, applied before the forces of each step.
pub trait Growth {
    /// Whether the effect is on.
    const ON: bool;
    /// Sets the radii (and, through [`Particles::set_radius`], masses) for time `time`.
    fn apply(&mut self, time: f64, particles: &mut Particles);
    /// Whether every particle has reached its final size.
    fn done(&self) -> bool;
    /// For a growth in which every radius is its target times one factor: the factor at
    /// `time` and the targets, with the growth's state advanced as [`Growth::apply`] would;
    /// the step then sets the radii inside its kick-drift pass instead of in a pass of
    /// their own. `None`: use `apply` (the default), or the sizes no longer change.
    fn uniform(&mut self, _time: f64) -> Option<(f64, &[f64])> {
        None
    }
}

/// Sizes stay as they are.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoGrowth;

impl Growth for NoGrowth {
    const ON: bool = false;
    #[inline(always)]
    fn apply(&mut self, _: f64, _: &mut Particles) {}
    fn done(&self) -> bool {
        true
    }
}

/// The paper's growth law (eq 12): r = r_target min(1, 1 + xi - exp(-(t - t0) / T)).
///
/// The paper writes the exponent as t / (xi tau); SPEC section 3 explains why its cases use
/// T fitted to the paper's snapshots (8 ms) rather than xi tau = 1 ms. Both are just a T.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExponentialGrowth {
    /// Final radius of each particle, m.
    pub target: Vec<f64>,
    /// Initial size ratio xi (paper: 0.01).
    pub xi: f64,
    /// Time constant T, s.
    pub time_constant: f64,
    /// Time at which growth starts (or was retimed), s.
    pub t_start: f64,
    /// What is left of the size to grow, 1 + xi - f, at `t_start` (1 until retimed).
    #[serde(default = "one")]
    pub amplitude: f64,
    finished: bool,
}

fn one() -> f64 {
    1.0
}

impl ExponentialGrowth {
    /// Growth towards `target` radii from `xi` times them, starting at `t_start`.
    pub fn new(target: Vec<f64>, xi: f64, time_constant: f64, t_start: f64) -> Self {
        ExponentialGrowth { target, xi, time_constant, t_start, amplitude: 1.0, finished: false }
    }

    /// Size ratio r / r_target at time `t`: 1 + xi - a exp(-(t - t0) / T), at most 1.
    #[inline]
    pub fn factor(&self, t: f64) -> f64 {
        let s = (t - self.t_start).max(0.0) / self.time_constant;
        (1.0 + self.xi - self.amplitude * (-s).exp()).min(1.0)
    }

    /// Time at which every particle is full-size: t0 + T ln(a / xi).
    pub fn completion_time(&self) -> f64 {
        self.t_start + self.time_constant * (self.amplitude / self.xi).ln()
    }

    /// Goes on from time `t` with the time constant `time_constant`: the size goes on from
    /// where it is, and what is left of it shrinks that much faster (or slower).
    pub fn retime(&mut self, t: f64, time_constant: f64) {
        let s = (t - self.t_start).max(0.0) / self.time_constant;
        self.amplitude *= (-s).exp();
        self.t_start = t;
        self.time_constant = time_constant;
    }
}

/// Both schedules are one size factor on every target radius: their `Growth` is written
/// once, over the factor of time each defines.
macro_rules! uniform_growth {
    ($t:ty) => {
        impl Growth for $t {
            const ON: bool = true;
            fn apply(&mut self, time: f64, particles: &mut Particles) {
                if let Some((f, target)) = self.uniform(time) {
                    for (i, &rt) in target.iter().enumerate() {
                        particles.set_radius(i, rt * f);
                    }
                }
            }
            fn done(&self) -> bool {
                self.finished
            }
            fn uniform(&mut self, time: f64) -> Option<(f64, &[f64])> {
                if self.finished {
                    return None;
                }
                let f = self.factor(time);
                self.finished = f >= 1.0;
                Some((f, &self.target))
            }
        }
    };
}

uniform_growth!(ExponentialGrowth);

/// A growth whose rate the state sets: the size ratio f = r / r_target grows linearly at
/// the rate of the bed's stage, dilute, forming or jammed, judged by the touching contacts
/// per particle Z (stage 1 from `thresholds[0]`, stage 2 from `thresholds[1]`; the stage
/// never goes back). The protocol reports Z through [`StagedGrowth::control`] at steps fixed
/// by the state, so the growth is the same whatever the chunking of the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StagedGrowth {
    /// Final radius of each particle, m.
    pub target: Vec<f64>,
    /// df/dt in the dilute, forming and jammed stages, 1/s.
    pub rates: [f64; 3],
    /// Z from which the bed is forming, and jammed.
    pub thresholds: [f64; 2],
    /// Current stage (0 dilute, 1 forming, 2 jammed).
    pub stage: usize,
    /// Size ratio at `t0`.
    pub f0: f64,
    /// Time of the last rate change, s.
    pub t0: f64,
    finished: bool,
}

impl StagedGrowth {
    /// Growth towards `target` from `xi` times it, starting at `t_start` in the dilute stage.
    pub fn new(target: Vec<f64>, xi: f64, rates: [f64; 3], thresholds: [f64; 2], t_start: f64) -> Self {
        StagedGrowth { target, rates, thresholds, stage: 0, f0: xi, t0: t_start, finished: false }
    }

    /// Size ratio at time `t`.
    #[inline]
    pub fn factor(&self, t: f64) -> f64 {
        (self.f0 + self.rates[self.stage] * (t - self.t0).max(0.0)).min(1.0)
    }

    /// Takes the bed's touching contacts per particle `z` at time `t`: enters the stages it
    /// has reached.
    pub fn control(&mut self, t: f64, z: f64) {
        let f = self.factor(t);
        let mut stage = self.stage;
        while stage < 2 && z >= self.thresholds[stage] {
            stage += 1;
        }
        if stage != self.stage {
            self.f0 = f;
            self.t0 = t;
            self.stage = stage;
        }
    }

    /// Current df/dt, 1/s.
    pub fn rate(&self) -> f64 {
        self.rates[self.stage]
    }
}

uniform_growth!(StagedGrowth);

/// The growth schedule of a GP run: the paper's eq 12, or the staged rates. The step asks
/// it once per step for the size factor (a match outside the particle loops).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum GrowthLaw {
    /// Eq 12.
    Exponential(ExponentialGrowth),
    /// Rates set by the bed's stage.
    Staged(StagedGrowth),
}

impl GrowthLaw {
    /// Size ratio at time `t`.
    pub fn factor(&self, t: f64) -> f64 {
        match self {
            GrowthLaw::Exponential(g) => g.factor(t),
            GrowthLaw::Staged(g) => g.factor(t),
        }
    }

    /// Time at which every particle is full-size if the rate holds, s.
    pub fn completion_time(&self) -> f64 {
        match self {
            GrowthLaw::Exponential(g) => g.completion_time(),
            GrowthLaw::Staged(g) => g.t0 + (1.0 - g.f0) / g.rate(),
        }
    }

    /// Time over which the size changes by its order: T for eq 12, 1 / rate when staged, s.
    pub fn time_scale(&self) -> f64 {
        match self {
            GrowthLaw::Exponential(g) => g.time_constant,
            GrowthLaw::Staged(g) => 1.0 / g.rate(),
        }
    }

    /// Largest rate of radius change at time `t`, m/s.
    pub fn speed(&self, t: f64) -> f64 {
        let (rate, target) = match self {
            GrowthLaw::Exponential(g) => {
                let s = (t - g.t_start).max(0.0) / g.time_constant;
                (g.amplitude * (-s).exp() / g.time_constant, &g.target)
            }
            GrowthLaw::Staged(g) => (g.rate(), &g.target),
        };
        rate * target.iter().copied().fold(0.0, f64::max)
    }
}

impl Growth for GrowthLaw {
    const ON: bool = true;
    fn apply(&mut self, time: f64, particles: &mut Particles) {
        match self {
            GrowthLaw::Exponential(g) => g.apply(time, particles),
            GrowthLaw::Staged(g) => g.apply(time, particles),
        }
    }
    fn done(&self) -> bool {
        match self {
            GrowthLaw::Exponential(g) => g.done(),
            GrowthLaw::Staged(g) => g.done(),
        }
    }
    #[inline]
    fn uniform(&mut self, time: f64) -> Option<(f64, &[f64])> {
        match self {
            GrowthLaw::Exponential(g) => g.uniform(time),
            GrowthLaw::Staged(g) => g.uniform(time),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retimed_eq12_goes_on_from_its_size_and_ends_sooner() {
        let (xi, t) = (0.01, 2e-3);
        let mut g = ExponentialGrowth::new(vec![1.0], xi, t, 0.0);
        let plain = g.clone();
        let ts = 7e-3;
        let before = g.factor(ts);
        g.retime(ts, t / 8.0);
        assert!((g.factor(ts) - before).abs() < 1e-15, "no jump in size");
        // What is left to grow, 1 + xi - f, shrinks 8 x faster from then on.
        let left = |g: &ExponentialGrowth, t: f64| 1.0 + xi - g.factor(t);
        let dt = 1e-4;
        let ratio = left(&g, ts + dt) / left(&g, ts);
        assert!((ratio - (-8.0 * dt / t).exp()).abs() < 1e-12, "{ratio}");
        // Full size where the remainder is xi: ts + (T / 8) ln(a / xi), a = exp(-ts / T).
        let end = ts + t / 8.0 * ((-ts / t).exp() / xi).ln();
        assert!((g.completion_time() - end).abs() < 1e-15);
        assert!(end < plain.completion_time());
        assert!((g.factor(end) - 1.0).abs() < 1e-12);
        let law = GrowthLaw::Exponential(g);
        let rate = (-ts / t).exp() / (t / 8.0);
        assert!((law.speed(ts) - rate).abs() < 1e-9 * rate, "{} vs {rate}", law.speed(ts));
        // Not retimed, eq 12 as before: speed exp(-t / T) / T.
        let law = GrowthLaw::Exponential(plain);
        assert_eq!(law.speed(0.0), 1.0 / t);
    }

    #[test]
    fn staged_growth_changes_rate_at_its_thresholds_without_a_jump() {
        let mut g = StagedGrowth::new(vec![2.0, 1.0], 0.5, [100.0, 10.0, 40.0], [0.5, 4.0], 0.0);
        assert_eq!(g.factor(1e-3), 0.6);
        g.control(1e-3, 0.4); // still dilute
        assert_eq!((g.stage, g.rate()), (0, 100.0));
        g.control(2e-3, 0.6); // forming: the factor goes on from where it was
        assert_eq!(g.stage, 1);
        assert!((g.factor(2e-3) - 0.7).abs() < 1e-15);
        assert!((g.factor(3e-3) - 0.71).abs() < 1e-15);
        g.control(3e-3, 0.2); // never back
        assert_eq!(g.stage, 1);
        g.control(3e-3, 9.0); // past both thresholds at once: jammed
        assert_eq!(g.stage, 2);
        let law = GrowthLaw::Staged(g.clone());
        assert!((law.completion_time() - (3e-3 + 0.29 / 40.0)).abs() < 1e-15);
        assert_eq!(law.speed(3e-3), 40.0 * 2.0);
        let (f, t) = g.uniform(1.0).unwrap();
        assert_eq!((f, t), (1.0, &[2.0, 1.0][..]));
        assert!(g.done());
        assert!(g.uniform(1.1).is_none());
    }

    #[test]
    fn the_untagged_growth_law_reads_back_as_itself() {
        for law in [
            GrowthLaw::Exponential(ExponentialGrowth::new(vec![1.0], 0.01, 8e-3, 0.0)),
            GrowthLaw::Staged(StagedGrowth::new(vec![1.0], 0.3, [1.0, 2.0, 3.0], [0.5, 4.0], 1e-3)),
        ] {
            let back: GrowthLaw = serde_json::from_str(&serde_json::to_string(&law).unwrap()).unwrap();
            assert_eq!(back, law);
        }
        // Eq 12's speed: r_target e^(-t/T) / T.
        let e = GrowthLaw::Exponential(ExponentialGrowth::new(vec![1.0, 3.0], 0.01, 2.0, 0.0));
        assert!((e.speed(2.0) - 3.0 * (-1.0f64).exp() / 2.0).abs() < 1e-15);
        assert_eq!(e.time_scale(), 2.0);
    }
}
