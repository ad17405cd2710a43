//! Contact laws, LAMMPS-GRANULAR style: a contact is a fixed sequence of slots (normal,
//! damping, tangential, rolling), each filled by one part chosen at setup. [`Law`] composes
//! the parts as type parameters, so the per-pair code is monomorphised: no dynamic dispatch,
//! and a part that is off ([`NoDamping`], [`Frictionless`], [`NoRolling`]) compiles to
//! nothing and stores nothing in the contact history.
//!
//! Conventions of every kernel: quantities are seen from particle i of the pair (i, j);
//! `normal` points from i to j; the overlap is positive when the bodies interpenetrate; a
//! positive normal force is repulsive; the force returned acts on i (j receives its
//! opposite).

pub mod damping;
pub mod law;
pub mod normal;
pub mod restitution;
pub mod rolling;
pub mod tangential;

pub use damping::{Damping, NoDamping, Viscous};
pub use law::{
    ContactLaw, FrictionlessHertzLaw, FrictionlessJkrLaw, FrictionlessLinearLaw, HertzLaw, JkrLaw, Law, LinearLaw,
    Rolled, WithRolling,
};
pub use normal::{Hertz, Jkr, LinearSpring, NormalEval, NormalModel};
pub use rolling::{Cdt, Epsd2, NoRolling, Rolling, RollingInput, RollingSpring, Spin};
pub use tangential::{Frictionless, LinearTangential, Mindlin, Tangential, TangentialHistory};

use crate::math::Vec3;

/// What per-contact history must be: small plain data the force loop copies, compares and
/// stores in checkpoints. Every part's history and the composed law's satisfy it.
pub trait HistoryData:
    Copy + Default + Send + Sync + PartialEq + std::fmt::Debug + serde::Serialize + serde::de::DeserializeOwned
{
}

impl<T> HistoryData for T where
    T: Copy + Default + Send + Sync + PartialEq + std::fmt::Debug + serde::Serialize + serde::de::DeserializeOwned
{
}

/// Geometry and kinematics of one contact, as the kernels see it.
#[derive(Clone, Copy, Debug)]
pub struct ContactGeometry {
    /// Overlap delta = r_i + r_j - |x_j - x_i| (for a wall: r_i - distance to the wall), m.
    pub overlap: f64,
    /// Unit vector from i towards j (towards the wall).
    pub normal: Vec3,
    /// Effective radius R*, m.
    pub r_eff: f64,
    /// Effective mass m*, kg.
    pub m_eff: f64,
    /// Velocity of i relative to j at the contact point, m/s.
    pub v_rel: Vec3,
    /// sqrt(R* max(overlap, 0)): the Hertzian contact radius, m.
    pub contact_radius: f64,
    /// sqrt(contact_radius m*), which the Hertz and Mindlin dashpots scale with.
    pub sqrt_radius_mass: f64,
}

impl ContactGeometry {
    /// The geometry of a contact, with its two square roots. They are taken here, with the
    /// distance, because the force pass computes the geometry of a batch of pairs before
    /// their laws: the roots of several pairs are then in flight at once instead of each
    /// pair waiting on its own chain of them.
    #[inline(always)]
    pub fn new(overlap: f64, normal: Vec3, r_eff: f64, m_eff: f64, v_rel: Vec3) -> Self {
        let contact_radius = (r_eff * overlap.max(0.0)).sqrt();
        let sqrt_radius_mass = (contact_radius * m_eff).sqrt();
        ContactGeometry { overlap, normal, r_eff, m_eff, v_rel, contact_radius, sqrt_radius_mass }
    }
}

/// What a contact exerts on particle i.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactForce {
    /// Total force on i, N.
    pub force: Vec3,
    /// `normal x F_t` (F_t the tangential force on i): the torque on i is `l_i` times it and
    /// on j `l_j` times it, with l the distance from a centre to the contact point.
    pub torque_dir: Vec3,
    /// The rolling couple: torque on i, N m (on j its opposite); zero without rolling.
    pub rolling_torque: Vec3,
    /// Total normal force, positive repulsive, N (for diagnostics and friction checks).
    pub normal_force: f64,
}
