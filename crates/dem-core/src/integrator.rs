//! Velocity-Verlet ("kick-drift-kick") integration of translation and rotation.
//!
//! A step is: half kick with the old forces, drift, new forces, half kick with them (the
//! first two here, in one pass; the last in the force pass, `crate::forces`). It is
//! second order, time-reversible and symplectic for conservative forces, so an elastic gas
//! keeps its energy without drift. Rotation needs no orientation for spheres: only the
//! angular velocity is integrated, and not at all when contacts exert no torque.

use crate::effects::BodyForce;
use crate::math::Vec3;
use crate::particles::Particles;
use rayon::prelude::*;

/// Below this many particles the streaming passes (kicks, drift, packing, the neighbour
/// check) run on the calling thread: at a few ns per particle, waking the pool for 5000
/// particles costs more than it saves (a dilute 5000-particle step ran 1.4x slower on two
/// threads than on one when they were split from 2048).
pub const PARALLEL_MIN: usize = 16384;

/// Position, velocity, contact velocity; force, 1/mass of one particle.
type KickDriftItem<'a> = (((&'a mut Vec3, &'a mut Vec3), &'a mut Vec3), (&'a Vec3, &'a f64));

/// First half of a step, one pass: v += h (F/m + g) (omega += h T/I when `ROTATE`), the
/// contact velocities set to v + h a (the estimate of v(t + dt)), then x += dt v.
pub fn kick_drift<B: BodyForce, const ROTATE: bool>(p: &mut Particles, h: f64, dt: f64, body: &B, parallel: bool) {
    let g = body.acceleration();
    let lin = |(((x, v), vp), (f, im)): KickDriftItem| {
        let mut a = f * *im;
        if B::ON {
            a += g;
        }
        *v += h * a;
        *vp = *v + h * a;
        *x += dt * *v;
    };
    if parallel {
        (p.pos.par_iter_mut().zip(p.vel.par_iter_mut()).zip(p.vel_pred.par_iter_mut()))
            .zip(p.force.par_iter().zip(p.inv_mass.par_iter()))
            .for_each(lin);
    } else {
        (p.pos.iter_mut().zip(p.vel.iter_mut()).zip(p.vel_pred.iter_mut()))
            .zip(p.force.iter().zip(p.inv_mass.iter()))
            .for_each(lin);
    }
    if ROTATE {
        rotate(p, h, parallel);
    }
}

/// omega += h T/I, and the contact angular velocity omega + h T/I.
fn rotate(p: &mut Particles, h: f64, parallel: bool) {
    let rot = |((w, wp), (t, ii)): ((&mut Vec3, &mut Vec3), (&Vec3, &f64))| {
        let dw = (h * *ii) * t;
        *w += dw;
        *wp = *w + dw;
    };
    if parallel {
        (p.omega.par_iter_mut().zip(p.omega_pred.par_iter_mut()))
            .zip(p.torque.par_iter().zip(p.inv_inertia.par_iter()))
            .for_each(rot);
    } else {
        (p.omega.iter_mut().zip(p.omega_pred.iter_mut())).zip(p.torque.iter().zip(p.inv_inertia.iter())).for_each(rot);
    }
}
