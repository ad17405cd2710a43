//! [`Body`]: what a contact needs of a particle, packed, and the pass that packs it.

use crate::math::Vec3;
use crate::particles::Particles;
use rayon::prelude::*;

/// What a contact needs of a particle, packed: one cache line and a half per particle
/// instead of six arrays, and one bounds check. The layout is fixed (`repr(C)`, 32-byte
/// aligned: [pos radius] [vel mass] [omega material+travel]) because the four-lane passes
/// (`super::lanes`, `super::law_lanes`) load and store it as three registers.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
pub(crate) struct Body {
    pub(super) pos: Vec3,
    pub(super) radius: f64,
    /// The contact velocity (v + h a, the estimate of v(t + dt)).
    pub(super) vel: Vec3,
    pub(super) mass: f64,
    /// The contact angular velocity.
    pub(super) omega: Vec3,
    pub(super) material: u16,
    /// How far the body moves in a step of dt at its contact velocity, |vel| dt (rounded
    /// to the nearest f32, in the padding after `material`): a pair of bodies that do not
    /// touch and are farther apart than their travels' sum cannot come within their edge
    /// window, so the force pass culls it (`super::pairs::Reach`).
    pub(super) travel: f32,
}

impl Body {
    /// A body moving at `vel` in steps of `dt`.
    #[inline(always)]
    pub(crate) fn new(pos: Vec3, radius: f64, vel: Vec3, mass: f64, omega: Vec3, material: u16, dt: f64) -> Self {
        Body { pos, radius, vel, mass, omega, material, travel: travel(vel.norm_squared(), dt) }
    }
}

/// A body's travel (see [`Body::travel`]) from the square of its speed: the operations
/// that `super::lanes` does four at a time.
#[inline(always)]
pub(super) fn travel(speed2: f64, dt: f64) -> f32 {
    (speed2.sqrt() * dt) as f32
}

/// Copies the particles' contact data into `bodies`, for steps of `dt`.
pub(crate) fn pack(p: &Particles, bodies: &mut Vec<Body>, dt: f64, parallel: bool) {
    bodies.resize(p.len(), Body::default());
    let fill = |(i, b): (usize, &mut Body)| {
        *b = Body::new(p.pos[i], p.radius[i], p.vel_pred[i], p.mass[i], p.omega_pred[i], p.material[i], dt);
    };
    if parallel {
        bodies.par_iter_mut().enumerate().for_each(fill);
    } else {
        bodies.iter_mut().enumerate().for_each(fill);
    }
}
