//! Elastic-plastic spring without dashpot (LIGGGHTS `rolling_friction epsd2`, after Iwashita
//! & Oda 1998): a rolling spring of stiffness k_r = k_t R*^2, k_t the contact's tangential
//! stiffness (Mindlin's 8 G* a, or the linear law's kt_ratio k_n), loaded incrementally by
//! the relative rolling rotation, M_i <- M_i - k_r omega_t dt, and capped at mu_r R* F_n0
//! (full mobilisation: the spring then holds the capped torque and the pair rolls freely
//! against it). The torque is kept in the contact history and, like the tangential spring's
//! stretch, turned into the current tangent plane each step. LIGGGHTS's `epsd` (the
//! original EPSD) instead takes k_r = 2.25 k_n mu_r^2 R*^2 and adds a dashpot; `epsd2` is the
//! model named here.

use super::{Rolling, RollingInput};
use crate::contact::HistoryData;
use crate::contact::tangential::into_tangent_plane;
use crate::material::PairParams;
use crate::math::Vec3;
use serde::{Deserialize, Serialize};

/// The rolling spring's state: the torque it exerts on i, N m.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RollingSpring {
    /// Torque on i (j: its opposite), in the tangent plane.
    pub torque: [f64; 3],
}

/// The EPSD2 rolling spring.
#[derive(Clone, Copy, Debug, Default)]
pub struct Epsd2;

impl Epsd2 {
    /// Rolling stiffness k_r = k_t R*^2, N m / rad.
    #[inline(always)]
    pub fn stiffness(kt: f64, r_eff: f64) -> f64 {
        kt * r_eff * r_eff
    }
}

impl Rolling for Epsd2 {
    const ON: bool = true;
    const NAME: &'static str = "epsd2";
    type History<B: HistoryData> = (B, RollingSpring);

    #[inline(always)]
    fn base<B: HistoryData>(h: &mut (B, RollingSpring)) -> &mut B {
        &mut h.0
    }
    #[inline(always)]
    fn base_of<B: HistoryData>(h: &(B, RollingSpring)) -> &B {
        &h.0
    }
    #[inline(always)]
    fn clear<B: HistoryData>(h: &mut (B, RollingSpring)) {
        h.1 = RollingSpring::default();
    }

    #[inline(always)]
    fn torque<B: HistoryData>(p: &PairParams, c: &RollingInput, h: &mut (B, RollingSpring), dt: f64) -> Vec3 {
        let kr = Self::stiffness(c.kt, c.r_eff);
        let mut m = into_tangent_plane(Vec3::from(h.1.torque), c.normal) - (kr * dt) * c.rolling_velocity();
        let cap = c.cap(p);
        let m2 = m.norm_squared();
        if m2 > cap * cap {
            m *= cap / m2.sqrt();
        }
        h.1.torque = m.into();
        m
    }

    fn energy<B: HistoryData>(kt: f64, r_eff: f64, h: &(B, RollingSpring)) -> f64 {
        let kr = Self::stiffness(kt, r_eff);
        if kr > 0.0 { 0.5 * Vec3::from(h.1.torque).norm_squared() / kr } else { 0.0 }
    }
}
