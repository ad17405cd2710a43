//! Linear spring (paper eq 4, 6): F = k_n delta with k_n chosen so that an impact at the
//! characteristic velocity V stores the Hertzian strain energy (eq 6):
//! k_n = 16/15 sqrt(R*) E* (15 m* V^2 / (16 sqrt(R*) E*))^(1/5).

use super::{NormalEval, NormalModel, window_mean};
use crate::material::PairParams;

/// The linear spring of paper eq 4 with the stiffness of eq 6.
#[derive(Clone, Copy, Debug, Default)]
pub struct LinearSpring;

impl LinearSpring {
    /// k_n of eq 6 for a contact with effective radius `r_eff` and mass `m_eff`.
    #[inline(always)]
    pub fn stiffness(p: &PairParams, r_eff: f64, m_eff: f64) -> f64 {
        let sr = r_eff.sqrt();
        let v = p.impact_velocity;
        16.0 / 15.0 * sr * p.e_star * (15.0 * m_eff * v * v / (16.0 * sr * p.e_star)).powf(0.2)
    }
}

impl NormalModel for LinearSpring {
    type History = ();
    const ADHESIVE: bool = false;
    const NAME: &'static str = "linear";

    fn reach(_: &PairParams, r_eff: f64) -> f64 {
        edge_window_reach(r_eff)
    }

    #[inline(always)]
    fn eval(p: &PairParams, overlap: f64, h: f64, r_eff: f64, m_eff: f64, _: &mut ()) -> Option<NormalEval> {
        if overlap <= -h || (h == 0.0 && overlap <= 0.0) {
            return None;
        }
        let k = Self::stiffness(p, r_eff, m_eff);
        // Window means of delta_+ (the spring) and of the step function (the dashpot).
        let mean1 = window_mean(overlap, h, 1.0, |x| x, |x| x * x);
        let mean0 = window_mean(overlap, h, 0.0, |_| 1.0, |x| x);
        let inside = overlap > 0.0;
        let a = if inside { (r_eff * overlap).sqrt() } else { 0.0 };
        Some(NormalEval {
            force: k * mean1,
            stiffness: if inside { k } else { 0.0 },
            damping_scale: (k * m_eff).sqrt() * mean0,
            contact_radius: a,
            sqrt_radius_mass: (a * m_eff).sqrt(),
        })
    }

    fn energy(p: &PairParams, overlap: f64, r_eff: f64, m_eff: f64, _: &()) -> f64 {
        if overlap <= 0.0 { 0.0 } else { 0.5 * Self::stiffness(p, r_eff, m_eff) * overlap * overlap }
    }
}

/// Separation within which a non-adhesive pair is evaluated, for the edge window: half a
/// step of approach up to 1% of R* (12 m/s for the paper's particles and dt). Faster
/// approaches only get a truncated window.
#[inline(always)]
pub(crate) fn edge_window_reach(r_eff: f64) -> f64 {
    0.01 * r_eff
}
