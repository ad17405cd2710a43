//! The normal slot: elastic (and adhesive) force as a function of the overlap.

mod hertz;
mod jkr;
mod linear;

pub use hertz::Hertz;
pub use jkr::Jkr;
pub(crate) use jkr::JkrHistory;
pub use linear::LinearSpring;
pub(crate) use linear::StiffnessCache;

use super::ContactGeometry;
use crate::material::PairParams;

/// What the normal part hands to the damping and tangential parts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalEval {
    /// Elastic plus adhesive normal force, positive repulsive, N (window mean, see below).
    pub force: f64,
    /// Normal stiffness S at the current overlap, N/m (linear: k_n; Hertz/JKR: 2 E* a);
    /// 0 when the surfaces are apart (edge window).
    pub stiffness: f64,
    /// sqrt(S m*) entering the dashpot, sqrt(N kg/m) (window mean).
    pub damping_scale: f64,
    /// Contact radius a, m (Mindlin: kt = 8 G* a); 0 when apart.
    pub contact_radius: f64,
    /// sqrt(a m*) (Mindlin's dashpot is eta_t sqrt(8 G*) times it). Handed over because
    /// the normal part already has it: Hertz's dashpot is sqrt(2 E*) times the same root,
    /// and sharing it saves square roots in the hottest loop.
    pub sqrt_radius_mass: f64,
}

/// Mean of x_+^p over the window [d - h, d + h] (h >= 0), given x^p and x^(p+1).
///
/// Why a window mean: each force evaluation is applied by the two half kicks around it, i.e.
/// over one step centred on it. Where a force law is not smooth at touch (linear: force
/// kink and dashpot jump; Hertz: delta^(3/2) and the dashpot's delta^(1/4)), sampling it
/// at one instant makes the impulse of the step in which the contact opens or closes wrong
/// to O(dt), and the rebound scatters with the phase of the impact (+-1.5% in restitution
/// and 1e-4 in energy at 30 steps per contact). The window mean, with the overlap moving at
/// the current approach speed, is exact at the edges; inside the contact it is replaced by
/// its series, which differs from the plain sample by O(h^2) (second order, like the
/// integrator) and avoids the cancellation of the difference quotient.
#[inline(always)]
pub(crate) fn window_mean(d: f64, h: f64, p: f64, pow_p: impl Fn(f64) -> f64, pow_p1: impl Fn(f64) -> f64) -> f64 {
    if d >= 8.0 * h {
        let q = (h / d) * (h / d);
        let c2 = p * (p - 1.0) / 6.0;
        let c4 = c2 * (p - 2.0) * (p - 3.0) / 20.0;
        pow_p(d) * (1.0 + q * (c2 + q * c4))
    } else if d <= -h {
        0.0
    } else {
        let hi = pow_p1(d + h);
        let lo = if d > h { pow_p1(d - h) } else { 0.0 };
        (hi - lo) / ((p + 1.0) * 2.0 * h)
    }
}

/// A normal force law.
pub trait NormalModel: Copy + Send + Sync + Default + 'static {
    /// Per-contact state of this part (JKR: whether the neck has formed).
    type History: crate::contact::HistoryData;
    /// Whether the law pulls (acts at negative overlap).
    const ADHESIVE: bool;
    /// Short name used in results and messages.
    const NAME: &'static str;

    /// Largest separation (m, >= 0) at which a pair may feel a force: a formed adhesive
    /// neck, or the edge window.
    fn reach(p: &PairParams, r_eff: f64) -> f64;

    /// Evaluates the law at `g.overlap`, as a mean over the window overlap +- `half_window`
    /// where the law is not smooth (see [`window_mean`]); `None` means no contact (the
    /// caller then resets the contact's history). Must not return NaN for finite input.
    fn eval(p: &PairParams, g: &ContactGeometry, half_window: f64, h: &mut Self::History) -> Option<NormalEval>;

    /// Elastic (plus surface) energy stored in the contact, J, for energy checks.
    fn energy(p: &PairParams, overlap: f64, r_eff: f64, m_eff: f64, h: &Self::History) -> f64;

    /// The normal load F_n0 (N, >= 0) that caps the rolling torque at mu_r R* F_n0, given
    /// the part's evaluation `n` and the total normal force `fn_total`: |F_n| for a law that
    /// does not pull.
    #[inline(always)]
    fn rolling_load(_: &PairParams, _: &NormalEval, fn_total: f64, _: f64) -> f64 {
        fn_total.abs()
    }
}
