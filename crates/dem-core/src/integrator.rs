//! Velocity-Verlet ("kick-drift-kick") integration of translation and rotation.
//!
//! A step is: half kick with the old forces, drift, new forces, half kick with them. It is
//! second order, time-reversible and symplectic for conservative forces, so an elastic gas
//! keeps its energy without drift. Rotation needs no orientation for spheres: only the
//! angular velocity is integrated, and not at all when contacts exert no torque.

use crate::effects::BodyForce;
use crate::math::Vec3;
use crate::particles::Particles;
use rayon::prelude::*;

/// Below this many particles the passes run on the calling thread: splitting work that
/// small costs more than it saves.
pub const PARALLEL_MIN: usize = 2048;

/// v += h (F/m + g); omega += h T/I when `ROTATE`. With `PREDICT` (the first half kick
/// of a step) it also sets the contact velocities to v + 2h a, the estimate of v(t + dt).
pub fn kick<B: BodyForce, const ROTATE: bool, const PREDICT: bool>(
    p: &mut Particles,
    h: f64,
    body: &B,
    parallel: bool,
) {
    let g = body.acceleration();
    let lin = |((v, vp), (f, im)): ((&mut Vec3, &mut Vec3), (&Vec3, &f64))| {
        let mut a = f * *im;
        if B::ON {
            a += g;
        }
        *v += h * a;
        if PREDICT {
            *vp = *v + h * a;
        }
    };
    let rot = |((w, wp), (t, ii)): ((&mut Vec3, &mut Vec3), (&Vec3, &f64))| {
        let dw = (h * *ii) * t;
        *w += dw;
        if PREDICT {
            *wp = *w + dw;
        }
    };
    if parallel {
        (p.vel.par_iter_mut().zip(p.vel_pred.par_iter_mut()))
            .zip(p.force.par_iter().zip(p.inv_mass.par_iter()))
            .for_each(lin);
        if ROTATE {
            (p.omega.par_iter_mut().zip(p.omega_pred.par_iter_mut()))
                .zip(p.torque.par_iter().zip(p.inv_inertia.par_iter()))
                .for_each(rot);
        }
    } else {
        (p.vel.iter_mut().zip(p.vel_pred.iter_mut())).zip(p.force.iter().zip(p.inv_mass.iter())).for_each(lin);
        if ROTATE {
            (p.omega.iter_mut().zip(p.omega_pred.iter_mut()))
                .zip(p.torque.iter().zip(p.inv_inertia.iter()))
                .for_each(rot);
        }
    }
}

/// x += dt v.
pub fn drift(p: &mut Particles, dt: f64, parallel: bool) {
    let f = |(x, v): (&mut Vec3, &Vec3)| *x += dt * v;
    if parallel {
        p.pos.par_iter_mut().zip(p.vel.par_iter()).for_each(f);
    } else {
        p.pos.iter_mut().zip(p.vel.iter()).for_each(f);
    }
}
