//! Velocity-Verlet ("kick-drift-kick") integration of translation and rotation.
//!
//! A step is: half kick with the old forces, drift, new forces, half kick with them (the
//! first two here, in one pass; the last in the force pass, `super::forces`). It is
//! second order, time-reversible and symplectic for conservative forces, so an elastic gas
//! keeps its energy without drift. Rotation needs no orientation for spheres: only the
//! angular velocity is integrated, and not at all when contacts exert no torque.

use super::body::Body;
use super::inner::{Recorded, Swept};
use super::kick;
use super::lanes::Maxima;
#[cfg(target_arch = "x86_64")]
use super::lanes::{Lanes, kick_drift_pack4};
use super::policy::BLOCK;
use super::threads::for_blocks;
use crate::effects::BodyForce;
use crate::math::Vec3;
use crate::neighbor::{Moved, displacement};
use crate::particles::{Particles, Sphere};
use rayon::prelude::*;

/// Position, velocity, contact velocity; force, 1/mass of one particle.
type KickDriftItem<'a> = (((&'a mut Vec3, &'a mut Vec3), &'a mut Vec3), (&'a Vec3, &'a f64));

/// First half of a step, one pass: v += h (F/m + g) (omega += h T/I when `ROTATE`), the
/// contact velocities set to v + h a (the estimate of v(t + dt)), then x += dt v.
pub fn kick_drift<B: BodyForce, const ROTATE: bool>(p: &mut Particles, h: f64, dt: f64, body: &B, parallel: bool) {
    let g = body.acceleration();
    let lin = |(((x, v), vp), (f, im)): KickDriftItem| {
        let dv = kick::velocity::<B>(*f, *im, h, g);
        *v += dv;
        *vp = *v + dv;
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
        let dw = kick::angular(*t, *ii, h);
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

/// [`kick_drift`] (with rotation when `ROTATE`), the growth of every radius to its target
/// times `growth.0` when `GROW`, the packing of the force pass's bodies and the neighbour
/// list's displacement check, in one pass over the particles instead of four (in a dilute
/// bed, where there are few contacts, these streaming passes are most of the step).
/// `parallel`: the threads' runs of blocks (`ForcePlan::cuts`), None for one thread.
/// Returns the largest displacements since the list's last build (for
/// `NeighborList::exceeded`), or None if it was built for another number of particles; and
/// for the inner list's plan, the largest contact speed and, given the inner list's
/// recording `recorded`, the largest displacements since (the plan's own sweep over the
/// bodies, done here while they are in registers: it was 8% of a step early in a growth).
/// Arithmetic and results are those of the separate passes, bit for bit
/// (tests/force_pass.rs). The contact velocities go straight into the bodies: the arrays
/// `vel_pred` and `omega_pred` are the separate passes' (their stores were 12% of a dilute
/// step), and keep what those or `sync_predicted` last wrote.
#[allow(clippy::too_many_arguments)]
pub(crate) fn kick_drift_pack<B: BodyForce, const ROTATE: bool, const GROW: bool>(
    p: &mut Particles,
    bodies: &mut Vec<Body>,
    reference: Option<(&[Vec3], &[f64])>,
    recorded: Option<Recorded>,
    growth: (f64, &[f64]),
    h: f64,
    dt: f64,
    body: &B,
    parallel: Option<&[usize]>,
) -> (Option<Moved>, Swept) {
    bodies.resize(p.len(), Body::default());
    let p_len = p.len();
    let (ref_pos, ref_radius) = reference.unwrap_or((&[], &[]));
    let checked = ref_pos.len() == p.len();
    let (inner_pos, inner_radius) = recorded.as_ref().map_or((&[][..], &[][..]), |r| (r.pos, r.radius));
    let inner = inner_pos.len() == p.len();
    let (factor, target) = growth;
    assert!(!GROW || target.len() == p.len(), "one target radius per particle");
    let g = body.acceleration();
    let run = |s: Stream, first: usize| -> Maxima {
        // Compiled for AVX2 too (`crate::isa`: a dilute step +5%), where the common forms
        // then run four particles at a time (`super::lanes`: +10% more), the rest and
        // the last few particles one at a time.
        crate::isa::wide(
            #[inline(always)]
            move || {
                let n = s.pos.len();
                // Every array cut to the same length up front, so the loop carries no bounds checks.
                let (pos, vel, bodies) = (s.pos, &mut s.vel[..n], &mut s.bodies[..n]);
                let (omega, omega_pred) = (&mut s.omega[..n], &s.omega_pred[..n]);
                let (force, torque, material) = (&s.force[..n], &s.torque[..n], &s.material[..n]);
                let (radius, mass) = (&mut s.radius[..n], &mut s.mass[..n]);
                let (inv_mass, inv_inertia) = (&mut s.inv_mass[..n], &mut s.inv_inertia[..n]);
                let (density, target) =
                    if GROW { (&s.density[..n], &target[first..first + n]) } else { (&[][..], &[][..]) };
                let (ref_pos, ref_radius) = if checked {
                    (&ref_pos[first..first + n], &ref_radius[first..first + n])
                } else {
                    (&[][..], &[][..])
                };
                let (inner_pos, inner_radius) = if inner {
                    (&inner_pos[first..first + n], &inner_radius[first..first + n])
                } else {
                    (&[][..], &[][..])
                };
                let mut most = Maxima::default();
                let mut start = 0;
                #[cfg(target_arch = "x86_64")]
                if checked && crate::isa::avx2() {
                    let lanes = Lanes {
                        pos: &mut pos[..],
                        vel: &mut vel[..],
                        omega: &mut omega[..],
                        omega_pred,
                        bodies: &mut bodies[..],
                        force,
                        torque,
                        radius: &mut radius[..],
                        mass: &mut mass[..],
                        inv_mass: &mut inv_mass[..],
                        inv_inertia: &mut inv_inertia[..],
                        material,
                        ref_pos,
                        ref_radius,
                        inner_pos,
                        inner_radius,
                        growth: (factor, target, density),
                    };
                    let g = B::ON.then_some(g);
                    // SAFETY: `avx2()` checked that this processor has AVX2.
                    (start, most) = unsafe {
                        if inner {
                            kick_drift_pack4::<ROTATE, GROW, true>(lanes, h, dt, g)
                        } else {
                            kick_drift_pack4::<ROTATE, GROW, false>(lanes, h, dt, g)
                        }
                    };
                }
                for l in start..n {
                    let dv = kick::velocity::<B>(force[l], inv_mass[l], h, g);
                    vel[l] += dv;
                    let vp = vel[l] + dv;
                    pos[l] += dt * vel[l];
                    let wp = if ROTATE {
                        let dw = kick::angular(torque[l], inv_inertia[l], h);
                        omega[l] += dw;
                        omega[l] + dw
                    } else {
                        omega_pred[l]
                    };
                    // After the kick, which used the old mass: as `Growth::apply` after `kick_drift`.
                    if GROW {
                        let r = target[l] * factor;
                        let sphere = Sphere::new(density[l], r);
                        radius[l] = r;
                        mass[l] = sphere.mass;
                        inv_mass[l] = sphere.inv_mass;
                        inv_inertia[l] = sphere.inv_inertia;
                    }
                    let x = pos[l];
                    bodies[l] = Body::new(x, radius[l], vp, mass[l], wp, material[l], dt);
                    let mut here = Maxima { speed2: vp.norm_squared(), ..Maxima::default() };
                    if checked {
                        here.list = displacement(&x, &ref_pos[l], radius[l], ref_radius[l]);
                    }
                    if inner {
                        here.inner = displacement(&x, &inner_pos[l], radius[l], inner_radius[l]);
                    }
                    most = most.max(here);
                }
                most
            },
        )
    };
    let all = Stream {
        pos: &mut p.pos,
        vel: &mut p.vel,
        omega: &mut p.omega,
        omega_pred: &p.omega_pred,
        bodies,
        radius: &mut p.radius,
        mass: &mut p.mass,
        inv_mass: &mut p.inv_mass,
        inv_inertia: &mut p.inv_inertia,
        force: &p.force,
        torque: &p.torque,
        material: &p.material,
        density: &p.density,
    };
    let most = if let Some(cuts) = parallel {
        // Split as the force pass splits its blocks, so each thread moves the particles it
        // then computes and kicks (`super::threads`).
        let mine = |(first, s): (usize, Stream<'_>), _| run(s, first);
        let blocks = 0..p_len.div_ceil(BLOCK);
        for_blocks((0, all), blocks, &split_at_block, &mine, &Maxima::max, cuts, true).unwrap_or_default()
    } else {
        run(all, 0)
    };
    let moved = recorded.filter(|_| inner).map(|r| (most.inner, r.number));
    (checked.then_some(most.list), Swept { speed2: most.speed2, moved })
}

/// Cuts a stream of particles from `first` before block `b`.
fn split_at_block<'a>((first, s): (usize, Stream<'a>), b: usize) -> ((usize, Stream<'a>), (usize, Stream<'a>)) {
    let (x, y) = s.split(b * BLOCK - first);
    ((first, x), (b * BLOCK, y))
}

/// The arrays [`kick_drift_pack`] writes and reads, over a range of particles.
struct Stream<'a> {
    pos: &'a mut [Vec3],
    vel: &'a mut [Vec3],
    omega: &'a mut [Vec3],
    omega_pred: &'a [Vec3],
    bodies: &'a mut [Body],
    radius: &'a mut [f64],
    mass: &'a mut [f64],
    inv_mass: &'a mut [f64],
    inv_inertia: &'a mut [f64],
    force: &'a [Vec3],
    torque: &'a [Vec3],
    material: &'a [u16],
    density: &'a [f64],
}

impl Stream<'_> {
    fn split(self, mid: usize) -> (Self, Self) {
        let (pos0, pos1) = self.pos.split_at_mut(mid);
        let (vel0, vel1) = self.vel.split_at_mut(mid);
        let (w0, w1) = self.omega.split_at_mut(mid);
        let (wp0, wp1) = self.omega_pred.split_at(mid);
        let (b0, b1) = self.bodies.split_at_mut(mid);
        let (r0, r1) = self.radius.split_at_mut(mid);
        let (m0, m1) = self.mass.split_at_mut(mid);
        let (im0, im1) = self.inv_mass.split_at_mut(mid);
        let (ii0, ii1) = self.inv_inertia.split_at_mut(mid);
        let (f0, f1) = self.force.split_at(mid);
        let (t0, t1) = self.torque.split_at(mid);
        let (mat0, mat1) = self.material.split_at(mid);
        let (d0, d1) = self.density.split_at(mid);
        let first = Stream {
            pos: pos0,
            vel: vel0,
            omega: w0,
            omega_pred: wp0,
            bodies: b0,
            radius: r0,
            mass: m0,
            inv_mass: im0,
            inv_inertia: ii0,
            force: f0,
            torque: t0,
            material: mat0,
            density: d0,
        };
        let second = Stream {
            pos: pos1,
            vel: vel1,
            omega: w1,
            omega_pred: wp1,
            bodies: b1,
            radius: r1,
            mass: m1,
            inv_mass: im1,
            inv_inertia: ii1,
            force: f1,
            torque: t1,
            material: mat1,
            density: d1,
        };
        (first, second)
    }
}
