//! Mindlin's no-slip tangential stiffness (paper eq 9): S_t = 8 G* a with a the contact
//! radius (a = sqrt(R* delta) for Hertz), and the dashpot eta_t sqrt(S_t m*) with
//! eta_t = 2 sqrt(5/6) |beta|.

use super::{Tangential, TangentialHistory, spring_dashpot_coulomb};
use crate::contact::NormalEval;
use crate::material::PairParams;
use crate::math::Vec3;

/// Hertz-Mindlin tangential part.
#[derive(Clone, Copy, Debug, Default)]
pub struct Mindlin;

impl Tangential for Mindlin {
    type History = TangentialHistory;
    const ON: bool = true;
    #[inline(always)]
    fn force(
        p: &PairParams,
        n: &NormalEval,
        fn_total: f64,
        _: f64,
        normal: &Vec3,
        v_t: &Vec3,
        h: &mut TangentialHistory,
        dt: f64,
    ) -> Vec3 {
        let kt = Self::stiffness(p, n);
        let ct = p.eta_t * p.sqrt_8g_star * n.sqrt_radius_mass;
        spring_dashpot_coulomb(kt, ct, p.friction, fn_total, normal, v_t, h, dt)
    }
    fn energy(p: &PairParams, n: &NormalEval, h: &TangentialHistory) -> f64 {
        0.5 * Self::stiffness(p, n) * Vec3::from(h.xi).norm_squared()
    }
    #[inline(always)]
    fn stiffness(p: &PairParams, n: &NormalEval) -> f64 {
        8.0 * p.g_star * n.contact_radius
    }
}
