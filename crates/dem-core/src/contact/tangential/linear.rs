//! Linear tangential spring-dashpot of the linear law (paper eq 4): k_t = kt_ratio k_n and
//! c_t = ct_ratio c_n (both ratios 1 by default, SPEC section 2.1).

use super::{Tangential, TangentialHistory, spring_dashpot_coulomb};
use crate::contact::NormalEval;
use crate::material::PairParams;
use crate::math::Vec3;

/// Tangential part of the linear spring-dashpot law.
#[derive(Clone, Copy, Debug, Default)]
pub struct LinearTangential;

impl Tangential for LinearTangential {
    type History = TangentialHistory;
    const ON: bool = true;
    #[inline(always)]
    fn force(
        p: &PairParams,
        n: &NormalEval,
        fn_total: f64,
        m_eff: f64,
        normal: &Vec3,
        v_t: &Vec3,
        h: &mut TangentialHistory,
        dt: f64,
    ) -> Vec3 {
        let kt = Self::stiffness(p, n);
        let ct = p.ct_ratio * p.eta_n * (n.stiffness * m_eff).sqrt();
        spring_dashpot_coulomb(kt, ct, p.friction, fn_total, normal, v_t, h, dt)
    }
    fn energy(p: &PairParams, n: &NormalEval, h: &TangentialHistory) -> f64 {
        0.5 * Self::stiffness(p, n) * Vec3::from(h.xi).norm_squared()
    }
    #[inline(always)]
    fn stiffness(p: &PairParams, n: &NormalEval) -> f64 {
        p.kt_ratio * n.stiffness
    }
}
