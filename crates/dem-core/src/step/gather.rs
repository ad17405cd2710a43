//! Pass 2 of the force pass: each particle gathers the shares of the cross pairs in which it
//! is second, then its wall contacts, and takes the step's second half kick where its force
//! becomes final.

use super::body::Body;
use super::forces::{Inputs, Kick};
use super::kick;
use super::plan::CrossOut;
use super::policy::BLOCK;
use super::side::{SideWall, flat_wall_contact};
use super::threads::for_blocks;
#[cfg(target_arch = "x86_64")]
use super::wall_lanes::{BlockWalls, WallBatch};
use crate::contact::ContactLaw;
use crate::effects::BodyForce;
use crate::math::{Aabb, Vec3};
use crate::walls::{FACES, SideContacts, TOP};

/// Quiet fours are looked for in a block with at most one pair within reach per `LOOK`
/// particles in pass 1: in a denser block few fours are quiet, and the looking cost the
/// dense bed 6-10%.
const LOOK: usize = 4;

/// Runs pass 2 over every block, with the container's side wall `side` (a box:
/// [`super::side::NoSide`]); a particle farther than `wall_reach` from every box face
/// (`super::pairs::wall_reach`) has no wall contact this step. `cross_live` says which
/// cross slots may hold a non-zero share, `near` how many pairs each block had within reach
/// in pass 1.
#[allow(clippy::too_many_arguments)]
pub(super) fn pass<L: ContactLaw, B: BodyForce, S: SideWall>(
    inp: &Inputs,
    side: &S,
    part: Part<L::History>,
    kick: Option<Kick<B>>,
    wall_reach: f64,
    cross_col_start: &[u32],
    cross_col: &[u32],
    cross: &[CrossOut],
    cross_live: &[bool],
    near: &[u32],
    cuts: &[usize],
    parallel: bool,
) {
    let blocks = 0..inp.bodies.len().div_ceil(BLOCK);
    // Within `inner`, a particle's surface is beyond the reach of every active wall.
    let mut inner = inp.walls.bounds;
    for (face, &(axis, side)) in FACES.iter().enumerate() {
        let bound = if side < 0.0 { &mut inner.lo[axis] } else { &mut inner.hi[axis] };
        *bound =
            if inp.walls.active[face] { inp.walls.position(face) - side * wall_reach } else { side * f64::INFINITY };
    }
    let (h, g) = kick.as_ref().map_or((0.0, Vec3::zeros()), |k| (k.h, k.body.acceleration()));
    let (inv_mass, inv_inertia) = kick.as_ref().map_or((&[][..], &[][..]), |k| (k.inv_mass, k.inv_inertia));
    let part = Part { kick: kick.map(|k| (k.vel, k.omega)), ..part };
    let run = |p: Part<L::History>, _| {
        // Compiled for AVX2 too, as pass 1 is: where few pairs touch (a falling bed, early
        // growth) these streaming passes are most of the step (dilute: +8%).
        crate::isa::wide(
            #[inline(always)]
            move || {
                // Every array cut to the block's particles up front: no bounds checks in the loop.
                let (a, n) = (p.first, p.force.len());
                let (force, torque, plate_force) = (p.force, &mut p.torque[..n], &mut p.plate_force[..n]);
                let (wall_history, wall_engaged) = (&mut p.wall_history[..n], &mut p.wall_engaged[..n]);
                // Empty for a box (never indexed then: `S::ON` is false).
                let side_history = &mut p.side_history[..if S::ON { n } else { 0 }];
                let (bodies, col_start) = (&inp.bodies[a..a + n], &cross_col_start[a..a + n + 1]);
                let mut kick =
                    p.kick.map(|(v, o)| (&mut v[..n], &mut o[..n], &inv_mass[a..a + n], &inv_inertia[a..a + n]));
                // With AVX2 the kick runs apart, four particles at a time, after each block's
                // gather (whose forces are then still in L1): `super::lanes`.
                #[cfg(target_arch = "x86_64")]
                let lanes = kick.is_some() && crate::isa::avx2();
                #[cfg(not(target_arch = "x86_64"))]
                let lanes = false;
                // With lanes, the box faces' contacts too, noted as the particles come and
                // evaluated four at a time (`super::wall_lanes`).
                #[cfg(target_arch = "x86_64")]
                let (wall_lanes, mut slot) =
                    (lanes && !S::ON && WallBatch::serves::<L>(), std::mem::MaybeUninit::uninit());
                #[cfg(target_arch = "x86_64")]
                let batch = WallBatch::empty_in(&mut slot);
                #[cfg(not(target_arch = "x86_64"))]
                let wall_lanes = false;
                // The noted wall contacts, into the particles' forces.
                #[cfg(target_arch = "x86_64")]
                macro_rules! flush {
                    () => {{
                        let w = BlockWalls {
                            bodies,
                            force: &mut *force,
                            torque: &mut *torque,
                            plate_force: &mut *plate_force,
                            history: &mut *wall_history,
                            engaged: &mut *wall_engaged,
                        };
                        // SAFETY: `wall_lanes` (every use's condition) holds only where
                        // `avx2()` found AVX2 and the law has a lane kernel.
                        unsafe { batch.flush::<L>(inp, w) };
                    }};
                }
                let mut begin = 0;
                while begin < n {
                    let end = (begin + BLOCK).min(n);
                    // Particles up to here need no gather and no wall (a quiet four, below).
                    let mut quiet_until = begin;
                    let look = lanes && LOOK * near[(a + begin) / BLOCK] as usize <= end - begin;
                    for l in begin..end {
                        // Four particles at a time: no cross share that may be non-zero (the
                        // four's slots are the run from the first's start to the fourth's end),
                        // none engaged with or near a wall. Their forces stay as pass 1 left
                        // them, for the kick after the block; most particles of a loose bed.
                        #[cfg(target_arch = "x86_64")]
                        if look
                            && (l - begin) % 4 == 0
                            && l + 4 <= end
                            && !cross_col[col_start[l] as usize..col_start[l + 4] as usize]
                                .iter()
                                .any(|&c| cross_live[c as usize])
                            && !wall_engaged[l..l + 4].iter().any(|&e| e)
                            // SAFETY: `lanes` holds only where `avx2()` found AVX2.
                            && unsafe { super::lanes::none_near_wall4(&bodies[l..l + 4], &inner) }
                            && (!S::ON || !bodies[l..l + 4].iter().any(|b| side.near(b, inp.reach)))
                        {
                            quiet_until = l + 4;
                        }
                        if l < quiet_until {
                            plate_force[l] = 0.0;
                            continue;
                        }
                        let (mut f, mut t) = (force[l], torque[l]);
                        // A zero share is left out: adding it would change nothing, since a
                        // sum begun at +0 is never -0.
                        for &c in &cross_col[col_start[l] as usize..col_start[l + 1] as usize] {
                            if !cross_live[c as usize] {
                                continue;
                            }
                            let o = &cross[c as usize];
                            f += o.force;
                            if L::ROTATES {
                                t += o.torque;
                            }
                        }
                        let b = &bodies[l];
                        plate_force[l] = 0.0;
                        #[cfg(target_arch = "x86_64")]
                        let noted = wall_lanes && near_wall(b, &inner) && {
                            if !batch.note::<L>(l, b, inp, &mut wall_history[l]) {
                                wall_engaged[l] = engaged(&wall_history[l]);
                            }
                            true
                        };
                        #[cfg(not(target_arch = "x86_64"))]
                        let noted = false;
                        if noted {
                        } else if near_wall(b, &inner) {
                            let w = wall_forces::<L>(b, inp, &mut wall_history[l]);
                            (f, t) = (f + w.force, t + w.torque);
                            plate_force[l] = w.plate;
                            wall_engaged[l] = engaged(&wall_history[l]);
                        } else if wall_engaged[l] {
                            wall_history[l] = Default::default();
                            wall_engaged[l] = false;
                        }
                        if S::ON {
                            let sh = &mut side_history[l];
                            if side.near(b, inp.reach) {
                                let (fs, ts) = side.forces::<L>(b, inp.table, inp.dt, inp.reach, sh);
                                (f, t) = (f + fs, t + ts);
                            } else if sh.engaged() {
                                *sh = SideContacts::default();
                            }
                            wall_engaged[l] |= sh.engaged();
                        }
                        force[l] = f;
                        if L::ROTATES {
                            torque[l] = t;
                        }
                        if !lanes && let Some((vel, omega, inv_mass, inv_inertia)) = &mut kick {
                            kick_one::<B, L>(&mut vel[l], &mut omega[l], f, t, inv_mass[l], inv_inertia[l], h, g);
                        }
                        #[cfg(target_arch = "x86_64")]
                        if wall_lanes && batch.full() {
                            flush!();
                        }
                    }
                    #[cfg(target_arch = "x86_64")]
                    if wall_lanes {
                        flush!();
                    }
                    #[cfg(target_arch = "x86_64")]
                    if lanes && let Some((vel, omega, inv_mass, inv_inertia)) = &mut kick {
                        let r = begin..end;
                        let (vel, omega, f, t) =
                            (&mut vel[r.clone()], &mut omega[r.clone()], &force[r.clone()], &torque[r.clone()]);
                        let (im, ii) = (&inv_mass[r.clone()], &inv_inertia[r]);
                        let gv = B::ON.then_some(g);
                        // SAFETY: `lanes` holds only where `avx2()` found AVX2.
                        let done = unsafe {
                            if L::ROTATES {
                                super::lanes::kick4::<true>(vel, omega, f, t, im, ii, h, gv)
                            } else {
                                super::lanes::kick4::<false>(vel, omega, f, t, im, ii, h, gv)
                            }
                        };
                        for l in done..vel.len() {
                            kick_one::<B, L>(&mut vel[l], &mut omega[l], f[l], t[l], im[l], ii[l], h, g);
                        }
                    }
                    begin = end;
                }
            },
        )
    };
    for_blocks(part, blocks, &|p: Part<L::History>, mid| p.split(mid), &run, &|(), ()| (), cuts, parallel);
}
/// The second half kick of one particle with its total force `f` and torque `t`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn kick_one<B: BodyForce, L: ContactLaw>(
    vel: &mut Vec3,
    omega: &mut Vec3,
    f: Vec3,
    t: Vec3,
    inv_mass: f64,
    inv_inertia: f64,
    h: f64,
    g: Vec3,
) {
    *vel += kick::velocity::<B>(f, inv_mass, h, g);
    if L::ROTATES {
        *omega += kick::angular(t, inv_inertia, h);
    }
}

/// A run of whole blocks of pass 2's outputs (and of the velocities, when it kicks).
pub(super) struct Part<'a, H> {
    pub(super) first: usize,
    pub(super) force: &'a mut [Vec3],
    pub(super) torque: &'a mut [Vec3],
    pub(super) wall_history: &'a mut [[H; 6]],
    pub(super) wall_engaged: &'a mut [bool],
    /// Side-wall histories; empty for a box.
    pub(super) side_history: &'a mut [SideContacts<H>],
    pub(super) plate_force: &'a mut [f64],
    pub(super) kick: Option<(&'a mut [Vec3], &'a mut [Vec3])>,
}

impl<H> Part<'_, H> {
    /// Splits before block `mid`.
    fn split(self, mid: usize) -> (Self, Self) {
        let at = mid * BLOCK - self.first;
        let (f0, f1) = self.force.split_at_mut(at);
        let (t0, t1) = self.torque.split_at_mut(at);
        let (w0, w1) = self.wall_history.split_at_mut(at);
        let (e0, e1) = self.wall_engaged.split_at_mut(at);
        let (s0, s1) = self.side_history.split_at_mut(at.min(self.side_history.len()));
        let (p0, p1) = self.plate_force.split_at_mut(at);
        let (k0, k1) = match self.kick {
            Some((v, o)) => {
                let ((v0, v1), (o0, o1)) = (v.split_at_mut(at), o.split_at_mut(at));
                (Some((v0, o0)), Some((v1, o1)))
            }
            None => (None, None),
        };
        let first = self.first;
        (
            Part {
                first,
                force: f0,
                torque: t0,
                wall_history: w0,
                wall_engaged: e0,
                side_history: s0,
                plate_force: p0,
                kick: k0,
            },
            Part {
                first: mid * BLOCK,
                force: f1,
                torque: t1,
                wall_history: w1,
                wall_engaged: e1,
                side_history: s1,
                plate_force: p1,
                kick: k1,
            },
        )
    }
}

/// Whether a particle may touch a wall: its surface reaches out of `inner`, the box shrunk
/// by the reach. Most particles are near no wall, and this is all they cost; six
/// comparisons, not short-circuited (a branch per axis cost more than the comparisons).
#[inline(always)]
pub(crate) fn near_wall(b: &Body, inner: &Aabb) -> bool {
    let (x, r) = (&b.pos, b.radius);
    (x.x - r <= inner.lo.x)
        | (x.y - r <= inner.lo.y)
        | (x.z - r <= inner.lo.z)
        | (x.x + r >= inner.hi.x)
        | (x.y + r >= inner.hi.y)
        | (x.z + r >= inner.hi.z)
}

/// Whether any of a particle's wall histories is not the default (its contacts hold state).
#[inline(always)]
pub(super) fn engaged<H: Default + PartialEq>(wh: &[H; 6]) -> bool {
    wh.iter().any(|h| *h != H::default())
}

/// The unit normal of box face `face`, from the particle towards the wall.
#[inline(always)]
pub(super) fn face_normal(face: usize) -> Vec3 {
    // Each component chosen in a register: written into a zeroed vector by index, the
    // vector's wide reads waited on that narrow store (a tenth of `wall_forces`).
    let (axis, side) = FACES[face];
    let on = |a: usize| if axis == a { side } else { 0.0 };
    Vec3::new(on(0), on(1), on(2))
}

/// What [`wall_forces`] returns, through memory: each vector on its own 16-byte boundary, so
/// that the caller's loads (two components, then one) each read within one of the callee's
/// stores. (As a tuple, the torque's first two components straddled two stores and their
/// load waited for both: a tenth of a dense bed's `wall_forces` time.)
#[repr(C)]
pub(super) struct WallSums {
    pub(super) force: Vec3,
    _pad: f64,
    pub(super) torque: Vec3,
    pub(super) plate: f64,
}

/// Force, torque and force on the plate of a particle's contacts with the walls, for a
/// particle [`near_wall`]. Out of line: such particles are few, and inlined into pass 2
/// the law's registers pushed the loop's onto the stack (a dilute step ran 4% slower).
#[inline(never)]
pub(super) fn wall_forces<L: ContactLaw>(b: &Body, inp: &Inputs, wh: &mut [L::History; 6]) -> WallSums {
    let (walls, table, dt, reach) = (inp.walls, inp.table, inp.dt, inp.reach);
    let (mut f, mut t, mut plate) = (Vec3::zeros(), Vec3::zeros(), 0.0);
    let (x, r) = (b.pos, b.radius);
    // Made once, as `WallBatch::note` has it.
    let blank = L::History::default();
    for (face, &(axis, side)) in FACES.iter().enumerate() {
        if !walls.active[face] {
            continue;
        }
        let overlap = r - side * (walls.position(face) - x[axis]);
        let h = &mut wh[face];
        if overlap <= -reach {
            *h = blank;
            continue;
        }
        let normal = face_normal(face);
        let params = table.wall(b.material, face);
        if let Some((cf, ct, cr)) = flat_wall_contact::<L>(b, overlap, normal, walls.velocity(face), params, h, dt) {
            f += cf;
            if L::ROTATES {
                t += ct;
            }
            if L::ROLLS {
                t += cr;
            }
            if face == TOP {
                plate = -cf.z;
            }
        }
    }
    WallSums { force: f, _pad: 0.0, torque: t, plate }
}
