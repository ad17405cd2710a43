//! Constant directional torque (LIGGGHTS `rolling_friction cdt`; Ai et al. 2011, model A):
//! M_i = -mu_r R* F_n0 omega_t / |omega_t|, no history.
//!
//! The rule at omega_t -> 0: the torque is capped at I* |omega_t| / (STOP_STEPS dt), I* the
//! inertia of the pair's relative rotation ([`super::Spin`]). The plain model flips its
//! full torque every step once a pair has stopped rolling, since each step overshoots zero
//! (LIGGGHTS has this chatter: the pair then spins back and forth at up to
//! mu_r R* F_n0 dt / I*, which for a JKR neck is tens of rad/s). Below the band edge
//! |omega_t| = STOP_STEPS dt mu_r R* F_n0 / I* the cap makes the torque a rotational dashpot
//! that takes a lone pair's rolling to rest over STOP_STEPS steps instead of past zero in one:
//! the band is the rolling that CDT's own torque would stop within STOP_STEPS steps, so at
//! that resolution the model is unchanged.
//! STOP_STEPS = 12 (the kissing number) keeps that dashpot from overshooting on a sphere
//! with up to 12 such contacts at once, and stable up to 24. Above the band edge, i.e. for
//! every pair that rolls at all, the torque is LIGGGHTS's. The price: a pair held at rest
//! by rolling resistance against a moment M creeps at |omega_t| = STOP_STEPS dt M / I* (the
//! dashpot's lag); a sphere held on an incline by its weight alone moves by
//! STOP_STEPS g sin(theta) dt^2 / 0.4 a step, 1.5e-14 m at dt = 1e-8 s.

use super::{Rolling, RollingInput};
use crate::contact::HistoryData;
use crate::material::PairParams;
use crate::math::Vec3;

/// Fewest steps in which the CDT torque alone stops a pair's relative rolling.
pub const STOP_STEPS: f64 = 12.0;

/// Constant directional torque.
#[derive(Clone, Copy, Debug, Default)]
pub struct Cdt;

impl Rolling for Cdt {
    const ON: bool = true;
    const NAME: &'static str = "cdt";
    type History<B: HistoryData> = B;

    #[inline(always)]
    fn base<B: HistoryData>(h: &mut B) -> &mut B {
        h
    }
    #[inline(always)]
    fn base_of<B: HistoryData>(h: &B) -> &B {
        h
    }
    #[inline(always)]
    fn clear<B: HistoryData>(_: &mut B) {}

    #[inline(always)]
    fn torque<B: HistoryData>(p: &PairParams, c: &RollingInput, _: &mut B, dt: f64) -> Vec3 {
        let wt = c.rolling_velocity();
        let speed = wt.norm();
        if speed > 0.0 {
            let m = c.cap(p).min(c.spin.inertia * speed / (STOP_STEPS * dt));
            wt * (-m / speed)
        } else {
            Vec3::zeros()
        }
    }

    fn energy<B: HistoryData>(_: f64, _: f64, _: &B) -> f64 {
        0.0
    }
}
