//! The rolling slot: a torque that resists the relative rolling of two touching bodies, a
//! couple (the torque on i is `M`, on j `-M`; it adds no force). Two models of LIGGGHTS's
//! `rolling_friction` family: [`Cdt`] (constant directional torque) and [`Epsd2`] (an
//! elastic-plastic rolling spring). [`NoRolling`] is the slot left empty: it adds no code
//! and no history, so a law without rolling is exactly the law before the slot existed.
//!
//! Rolling is the relative rotation of the pair in the tangent plane, omega_t = (omega_i -
//! omega_j) projected off the normal, as in LIGGGHTS (`wr = omega_i - omega_j`) and LAMMPS
//! GRANULAR (`v_roll = -R* (omega_i - omega_j) x n`, after Luding 2008 and Wang et al.
//! 2015): for unequal spheres it is their relative angular velocity, not Kuhn & Bagi's
//! radius-weighted rolling velocity. A wall is a body of infinite radius that does not turn:
//! omega_t is the particle's own and R* its radius. Both models cap the torque at
//! mu_r R* F_n0, with F_n0 the normal part's [`NormalModel::rolling_load`]
//! (|F_n|; JKR: |F_ne + 2 F_pulloff|).
//!
//! [`NormalModel::rolling_load`]: super::NormalModel::rolling_load

mod cdt;
mod epsd2;

pub use cdt::{Cdt, STOP_STEPS};
pub use epsd2::{Epsd2, RollingSpring};

use crate::contact::HistoryData;
use crate::material::PairParams;
use crate::math::Vec3;

/// The relative rotation of a contact's bodies: what the rolling part needs beyond the
/// contact's geometry.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Spin {
    /// omega_i - omega_j (a wall: omega_i), rad/s.
    pub omega: Vec3,
    /// Moment of inertia of the relative rotation under a couple, I_i I_j / (I_i + I_j)
    /// (a wall: I_i), kg m2: a torque M changes omega_i - omega_j at M / inertia.
    pub inertia: f64,
}

impl Spin {
    /// The spin of two solid spheres (angular velocity, mass, radius of each).
    #[inline(always)]
    pub fn pair(omega_i: Vec3, mass_i: f64, r_i: f64, omega_j: Vec3, mass_j: f64, r_j: f64) -> Spin {
        let (ii, ij) = (0.4 * mass_i * r_i * r_i, 0.4 * mass_j * r_j * r_j);
        Spin { omega: omega_i - omega_j, inertia: ii * ij / (ii + ij) }
    }

    /// The spin of a solid sphere against a wall.
    #[inline(always)]
    pub fn wall(omega: Vec3, mass: f64, r: f64) -> Spin {
        Spin { omega, inertia: 0.4 * mass * r * r }
    }
}

/// What the law hands the rolling part of a touching contact.
#[derive(Clone, Copy, Debug)]
pub struct RollingInput<'a> {
    /// Unit normal from i towards j.
    pub normal: &'a Vec3,
    /// Effective radius R*, m.
    pub r_eff: f64,
    /// The normal load F_n0 of the cap mu_r R* F_n0, N.
    pub load: f64,
    /// Stiffness of the contact's tangential spring, N/m.
    pub kt: f64,
    /// The bodies' relative rotation.
    pub spin: &'a Spin,
}

impl RollingInput<'_> {
    /// omega_t: the relative angular velocity in the tangent plane (the twist about the
    /// normal is not rolling).
    #[inline(always)]
    pub fn rolling_velocity(&self) -> Vec3 {
        let w = self.spin.omega;
        w - w.dot(self.normal) * self.normal
    }

    /// The largest rolling torque, mu_r R* F_n0, N m.
    #[inline(always)]
    pub fn cap(&self, p: &PairParams) -> f64 {
        p.rolling_friction * self.r_eff * self.load
    }
}

/// A rolling-resistance model.
pub trait Rolling: Copy + Send + Sync + Default + 'static {
    /// Whether the part does anything (false lets the compiler drop it).
    const ON: bool;
    /// Name in the law's name (`cdt`, `epsd2`; empty when off).
    const NAME: &'static str;
    /// The law's contact history given `B`, that of its normal and tangential parts: `B`
    /// itself for a model that keeps none, so such a law stores what it stored before.
    type History<B: HistoryData>: HistoryData;

    /// The normal and tangential parts' history within the law's.
    fn base<B: HistoryData>(h: &mut Self::History<B>) -> &mut B;
    /// The same, shared.
    fn base_of<B: HistoryData>(h: &Self::History<B>) -> &B;
    /// Forgets the model's own history (a contact in its edge window, not touching).
    fn clear<B: HistoryData>(h: &mut Self::History<B>);
    /// Rolling torque on i of a touching contact, N m (j receives its opposite).
    fn torque<B: HistoryData>(p: &PairParams, c: &RollingInput, h: &mut Self::History<B>, dt: f64) -> Vec3;
    /// Energy stored in the model's spring, J, for a contact whose tangential stiffness is
    /// `kt` and effective radius `r_eff`.
    fn energy<B: HistoryData>(kt: f64, r_eff: f64, h: &Self::History<B>) -> f64;
}

/// No rolling resistance.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoRolling;

impl Rolling for NoRolling {
    const ON: bool = false;
    const NAME: &'static str = "";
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
    fn torque<B: HistoryData>(_: &PairParams, _: &RollingInput, _: &mut B, _: f64) -> Vec3 {
        Vec3::zeros()
    }
    fn energy<B: HistoryData>(_: f64, _: f64, _: &B) -> f64 {
        0.0
    }
}
