//! A block's contacts with the box faces, four at a time in the law's lane kernel
//! ([`super::law_lanes::wall4`]), for pass 2. The particles near a wall note their faces
//! within reach as they come; the contacts noted are evaluated face by face (a quad then
//! shares its wall, normal and, in a one-material bed, its constants), each adding to its
//! particle's sum in face order from zero, as the one-contact code (`super::gather`'s
//! `wall_forces`) adds them, so with the same bits.

use super::body::Body;
use super::forces::Inputs;
use super::gather::{engaged, face_normal as normal};
use super::law_lanes::{self, LaneLaw, WallQuad};
use super::pairs::PairOut;
use super::side::flat_wall_contact;
use crate::contact::{ContactLaw, HertzLaw, JkrLaw, LinearLaw};
use crate::math::Vec3;
use crate::walls::{FACES, TOP};
use std::mem::MaybeUninit;

/// Particles noted before their contacts are evaluated.
const CAP: usize = 64;

/// The particles noted and their wall contacts not yet evaluated. Made for every block of
/// pass 2, so its arrays are not initialised: each entry is written before it is read
/// (below `particles`, or a face's `contacts`).
pub(super) struct WallBatch {
    /// The particles (their indices in the block's arrays), in order, and the sums of
    /// their contacts' forces and torques and their plate forces.
    particles: usize,
    particle: Slots<u32, CAP>,
    force: Slots<Vec3, CAP>,
    torque: Slots<Vec3, CAP>,
    plate: Slots<f64, CAP>,
    /// Per face, its contacts: the particle's place in `particle`, and the overlap.
    contacts: [usize; 6],
    slot: [Slots<u8, CAP>; 6],
    overlap: [Slots<f64, CAP>; 6],
}

/// `N` values, each written before it is read.
struct Slots<T: Copy, const N: usize>([MaybeUninit<T>; N]);

impl<T: Copy, const N: usize> Slots<T, N> {
    #[inline(always)]
    fn set(&mut self, k: usize, v: T) {
        self.0[k] = MaybeUninit::new(v);
    }

    /// # Safety
    /// Entry `k` was set.
    #[inline(always)]
    unsafe fn get(&self, k: usize) -> T {
        // SAFETY: the caller's.
        unsafe { self.0[k].assume_init() }
    }

    /// # Safety
    /// Entry `k` was set.
    #[inline(always)]
    unsafe fn get_mut(&mut self, k: usize) -> &mut T {
        // SAFETY: the caller's.
        unsafe { self.0[k].assume_init_mut() }
    }
}

/// What a block's pass 2 hands to [`WallBatch::flush`]: its particles' packed copies, the
/// forces, torques and plate forces to add to, and the wall histories (six a particle).
pub(super) struct BlockWalls<'a, H> {
    pub bodies: &'a [Body],
    pub force: &'a mut [Vec3],
    pub torque: &'a mut [Vec3],
    pub plate_force: &'a mut [f64],
    pub history: &'a mut [[H; 6]],
    pub engaged: &'a mut [bool],
}

impl WallBatch {
    /// An empty batch in `slot`, written in place: only its counts (a batch returned by
    /// value was copied, all 7 kB of it, for every block).
    #[inline(always)]
    pub(super) fn empty_in(slot: &mut MaybeUninit<WallBatch>) -> &mut WallBatch {
        let p = slot.as_mut_ptr();
        // SAFETY: `p` points to `slot`; the counts are written, and every other field is
        // `MaybeUninit` storage, valid uninitialised.
        unsafe {
            (&raw mut (*p).particles).write(0);
            (&raw mut (*p).contacts).write([0; 6]);
            &mut *p
        }
    }

    /// Whether pass 2 takes the law's wall contacts here: JKR's, whose one-contact solve is
    /// dear (dense bed: 3-18% faster). Hertz's and the linear law's are cheap one by one, and
    /// the batch's bookkeeping cost about what the lanes saved (dense Hertz -5% to +10%,
    /// mid-growth and falling beds 6-12% slower, in the same runs; their kernels stay
    /// tested here, bit for bit, for a choice made per block).
    #[inline(always)]
    pub(super) fn serves<L: ContactLaw>() -> bool {
        std::any::TypeId::of::<L>() == std::any::TypeId::of::<JkrLaw>()
    }

    /// Notes the contacts of particle `l` (`b`) with the active faces within reach, and
    /// clears the histories of those beyond it, as `wall_forces` does. For a law whose
    /// contact starts at the edge of its window (Hertz, linear) a contact apart by more
    /// than its window is not noted either: the law would give nothing and clear its
    /// history, which this does (its test is the law's, on the same numbers). Returns
    /// whether it noted any; when not, the particle's forces are final. Out of line, as
    /// `wall_forces`: inlined, it pushes pass 2's registers onto the stack.
    #[inline(never)]
    pub(super) fn note<L: ContactLaw>(&mut self, l: usize, b: &Body, inp: &Inputs, wh: &mut [L::History; 6]) -> bool {
        let (walls, reach, dt) = (inp.walls, inp.reach, inp.dt);
        let (x, r) = (b.pos, b.radius);
        let p = self.particles;
        let mut any = false;
        // Made once: built anew for each face, its copy's wide loads waited on the narrow
        // stores that had just built it (60% of this function's time with JKR).
        let blank = L::History::default();
        for (face, &(axis, side)) in FACES.iter().enumerate() {
            if !walls.active[face] {
                continue;
            }
            let overlap = r - side * (walls.position(face) - x[axis]);
            let apart = overlap <= -reach
                || law_lanes::windowed::<L>() && overlap <= 0.0 && {
                    // `flat_wall_contact`'s relative velocity and `Law::evaluate`'s window.
                    let n = normal(face);
                    let arm = r - 0.5 * overlap;
                    let v_rel = (b.vel - walls.velocity(face)) + (arm * b.omega).cross(&n);
                    let h = 0.5 * v_rel.dot(&n).abs() * dt;
                    overlap <= -h || (h == 0.0 && overlap <= 0.0)
                };
            if apart {
                wh[face] = blank;
                continue;
            }
            let k = self.contacts[face];
            self.slot[face].set(k, p as u8);
            self.overlap[face].set(k, overlap);
            self.contacts[face] = k + 1;
            any = true;
        }
        if any {
            self.particle.set(p, l as u32);
            self.force.set(p, Vec3::zeros());
            self.torque.set(p, Vec3::zeros());
            self.plate.set(p, 0.0);
            self.particles = p + 1;
        }
        any
    }

    /// Whether the batch is full: flush it before the next particle.
    #[inline(always)]
    pub(super) fn full(&self) -> bool {
        self.particles == CAP
    }

    /// Evaluates the contacts noted, adds each particle's sums to its force and torque,
    /// sets its plate force and whether it is engaged, and empties the batch.
    ///
    /// # Safety
    /// AVX2 and FMA; `L` has a lane kernel ([`WallBatch::serves`]).
    #[inline(never)]
    pub(super) unsafe fn flush<L: ContactLaw>(&mut self, inp: &Inputs, w: BlockWalls<L::History>) {
        if self.particles == 0 {
            return;
        }
        // SAFETY (the three calls): the caller has AVX2 and FMA.
        let history = w.history.as_flattened_mut();
        if let Some(h) = law_lanes::as_law::<L, HertzLaw>(history) {
            unsafe { self.evaluate::<HertzLaw>(inp, w.bodies, h) };
        } else if let Some(h) = law_lanes::as_law::<L, LinearLaw>(history) {
            unsafe { self.evaluate::<LinearLaw>(inp, w.bodies, h) };
        } else if let Some(h) = law_lanes::as_law::<L, JkrLaw>(history) {
            unsafe { self.evaluate::<JkrLaw>(inp, w.bodies, h) };
        }
        for p in 0..self.particles {
            // SAFETY: the particles below `particles` were noted.
            let (l, f, t, plate) =
                unsafe { (self.particle.get(p) as usize, self.force.get(p), self.torque.get(p), self.plate.get(p)) };
            w.force[l] += f;
            w.torque[l] += t;
            w.plate_force[l] = plate;
            w.engaged[l] = engaged(&w.history[l]);
        }
        self.particles = 0;
        self.contacts = [0; 6];
    }

    /// Evaluates the contacts noted into the particles' sums, face by face, with `K`'s
    /// histories `hist` (six a particle); those in their edge window one by one.
    ///
    /// # Safety
    /// AVX2 and FMA.
    #[inline(always)]
    unsafe fn evaluate<K: LaneLaw>(&mut self, inp: &Inputs, bodies: &[Body], hist: &mut [K::History]) {
        let (walls, table, dt) = (inp.walls, inp.table, inp.dt);
        let mut out = [PairOut::default(); 4];
        for face in 0..FACES.len() {
            let (slot, overlap, count) = (&self.slot[face], &self.overlap[face], self.contacts[face]);
            let (normal, wall_vel) = (normal(face), walls.velocity(face));
            for g0 in (0..count).step_by(4) {
                let m = (count - g0).min(4);
                // Lanes beyond the batch repeat its first contact (computed, not written).
                let pick = |l: usize| g0 + if l < m { l } else { 0 };
                // SAFETY: the contacts below `count` and their particles were noted.
                let particle = |k: usize| unsafe { self.particle.get(slot.get(k) as usize) as usize };
                let body = |k: usize| &bodies[particle(k)];
                let q = WallQuad {
                    bodies: std::array::from_fn(|l| body(pick(l))),
                    // SAFETY: as above.
                    overlap: std::array::from_fn(|l| unsafe { overlap.get(pick(l)) }),
                    normal,
                    wall_vel,
                    params: std::array::from_fn(|l| table.wall(body(pick(l)).material, face)),
                    hk: std::array::from_fn(|l| FACES.len() * particle(pick(l)) + face),
                    n: m,
                };
                // SAFETY: the caller has AVX2 and FMA.
                let lanes = unsafe { law_lanes::wall4::<K>(&q, hist, dt, &mut out) };
                for (l, o) in out[..m].iter().enumerate() {
                    let k = g0 + l;
                    let contact = if lanes.left >> l & 1 == 1 {
                        let h = &mut hist[q.hk[l]];
                        let o = q.overlap[l];
                        flat_wall_contact::<K>(q.bodies[l], o, normal, wall_vel, q.params[l], h, dt)
                            .map(|(force, arm, _)| (force, arm))
                    } else if lanes.live >> l & 1 == 1 {
                        Some((o.force, o.l_i * o.torque_dir))
                    } else {
                        None
                    };
                    if let Some((f, t)) = contact {
                        // SAFETY: as above.
                        let p = unsafe { slot.get(k) } as usize;
                        // SAFETY: particle `p` was noted.
                        unsafe {
                            *self.force.get_mut(p) += f;
                            *self.torque.get_mut(p) += t;
                            if face == TOP {
                                *self.plate.get_mut(p) = -f.z;
                            }
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::TangentialHistory;
    use crate::contact::normal::{JkrHistory, StiffnessCache};
    use crate::material::{Material, MixingOptions, PairTable, WallMaterial};
    use crate::math::Aabb;
    use crate::neighbor::NeighborList;
    use crate::step::gather::wall_forces;
    use crate::step::lanes::tests::uniform;
    use crate::walls::BoxWalls;

    #[test]
    fn wall_contacts_in_lanes_are_the_one_contact_code_bit_for_bit() {
        if !(is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")) {
            eprintln!("no AVX2 here: nothing to compare");
            return;
        }
        same_bits::<HertzLaw>(0.0, |xi, _| ((), TangentialHistory { xi }));
        same_bits::<LinearLaw>(0.0, |xi, _| (StiffnessCache::default(), TangentialHistory { xi }));
        same_bits::<JkrLaw>(0.02, |xi, k| {
            let sqrt_a = [0.0, 4e-4, 1e-6, 1e-3][k % 4];
            (JkrHistory { engaged: k % 3 != 0, sqrt_a }, TangentialHistory { xi })
        });
    }

    /// Particles against the faces of a box whose plate moves down (one face off in the
    /// second round): deep, ordinary, barely touching, in the edge window, apart within and
    /// beyond the window, beyond reach, at edges and corners (two or three faces), two
    /// materials, springs stored or not: each particle's force, torque, plate force, wall
    /// histories and engagement are `wall_forces`' bit for bit, the batch flushed when full
    /// and at the end.
    fn same_bits<K: LaneLaw>(surface_energy: f64, history: impl Fn([f64; 3], usize) -> K::History) {
        let hard = Material { surface_energy, ..Material::paper() };
        let soft = Material { youngs_modulus: 1e8, friction: 0.5, ..hard };
        let wall = WallMaterial { friction: 0.3, work_of_adhesion: 2.0 * surface_energy, ..WallMaterial::default() };
        // Two faces frictionless (no tangential force, an unstretched spring), as the paper's.
        let slick = WallMaterial { friction: 0.0, ..wall };
        let faces = [wall, slick, wall, wall, slick, wall];
        let table = PairTable::new(&[hard, soft], &faces, MixingOptions::default(), |_| (0.3, 0.3)).unwrap();
        let (r, dt, reach) = (1e-5, 1e-8, 2e-8);
        let side = 20.0 * r;
        let mut walls = BoxWalls::closed(Aabb::new(Vec3::zeros(), Vec3::new(side, side, side)));
        walls.plate.velocity = -0.05;
        let nl = NeighborList::new(1e-6);
        let mut u = uniform(0x5851_f42d_4c95_7f2d);
        let (mut bodies, mut start) = (Vec::new(), Vec::new());
        let n = 300;
        for k in 0..n {
            let radius = r * (1.0 + 0.3 * u());
            let gap = |u: &mut dyn FnMut() -> f64, kind: usize| match kind {
                0 => -2e-2 * radius,
                1 | 2 => -1e-3 * radius * (0.1 + u()),
                3 => -1e-11 * u(),
                4 => 1e-12 * u(),
                5 => 0.5 * reach,
                6 => 2.0 * reach,
                _ => 5.0 * radius,
            };
            // Near one, two or three faces (each of them low or high side).
            let mut pos = Vec3::new(0.5 * side, 0.5 * side, 0.5 * side);
            for axis in 0..(1 + k % 3) {
                let a = (axis + k / 3) % 3;
                let d = radius + gap(&mut u, (k / 7 + axis) % 8);
                pos[a] = if (k + a) % 2 == 0 { d } else { side - d };
            }
            let vel = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 2e-2;
            let omega = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 50.0;
            bodies.push(Body::new(pos, radius, vel, 1e-11 * (1.0 + u()), omega, (k % 5 == 0) as u16, 1e-8));
            let wh: [K::History; 6] = std::array::from_fn(|f| {
                let xi = match (k + f) % 3 {
                    0 => [0.0; 3],
                    1 => [1e-9, -2e-9, 5e-10],
                    _ => [3e-6, 1e-6, -2e-6],
                };
                history(xi, k + f)
            });
            start.push(wh);
        }
        let name = K::name();
        for round in 0..2 {
            if round == 1 {
                walls.active[2] = false;
            }
            let inp = Inputs { bodies: &bodies, table: &table, nl: &nl, walls: &walls, dt, reach };
            let f0: Vec<Vec3> = (0..n).map(|k| Vec3::new(k as f64, 1.0, -2.0) * 1e-6).collect();
            let (mut force, mut torque, mut plate, mut wh, mut engaged) =
                (f0.clone(), f0.clone(), vec![7.0; n], start.clone(), vec![false; n]);
            let mut slot = MaybeUninit::uninit();
            let batch = WallBatch::empty_in(&mut slot);
            let mut noted = 0;
            for l in 0..n {
                plate[l] = 0.0;
                if batch.note::<K>(l, &bodies[l], &inp, &mut wh[l]) {
                    noted += 1;
                } else {
                    engaged[l] = crate::step::gather::engaged(&wh[l]);
                }
                if batch.full() || l + 1 == n {
                    let w = BlockWalls {
                        bodies: &bodies,
                        force: &mut force,
                        torque: &mut torque,
                        plate_force: &mut plate,
                        history: &mut wh,
                        engaged: &mut engaged,
                    };
                    // SAFETY: AVX2 and FMA checked above; the laws have kernels.
                    unsafe { batch.flush::<K>(&inp, w) };
                }
            }
            assert!(noted > n / 3, "{name}: {noted} particles with contacts noted");
            let mut touching = 0;
            for l in 0..n {
                let mut h = start[l];
                let w = wall_forces::<K>(&bodies[l], &inp, &mut h);
                let (fw, tw, pw) = (w.force, w.torque, w.plate);
                touching += (fw != Vec3::zeros()) as usize;
                let bits = |v: Vec3| v.map(f64::to_bits);
                assert_eq!(bits(force[l]), bits(f0[l] + fw), "{name}, round {round}, particle {l}: force");
                assert_eq!(bits(torque[l]), bits(f0[l] + tw), "{name}, round {round}, particle {l}: torque");
                assert_eq!(plate[l].to_bits(), pw.to_bits(), "{name}, round {round}, particle {l}: plate");
                assert_eq!(format!("{:?}", wh[l]), format!("{h:?}"), "{name}, round {round}, particle {l}: histories");
                let want = h.iter().any(|h| *h != K::History::default());
                assert_eq!(engaged[l], want, "{name}, round {round}, particle {l}: engaged");
            }
            assert!(touching > n / 4, "{name}: {touching} particles touching a wall");
        }
    }
}
