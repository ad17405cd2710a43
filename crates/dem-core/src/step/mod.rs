//! One time step, whole: its data layout, its passes and how they split across threads.
//!
//! [`Stepper::advance`] always runs, in this order (the simulation has already moved the
//! plate and the clock):
//! 1. half kick of velocities and angular velocities with the forces of the previous step
//!    (plus the body force, if on), the contact velocities predicted for t + dt, and the
//!    drift of positions, in one pass ([`drift`]; with the growth and the packing of the
//!    force pass's [`body::Body`]s folded in where the growth is one factor for all);
//! 2. growth of radii (if on), masses following at constant density;
//! 3. neighbour check, and rebuild with contact-history remap when needed;
//! 4. contact forces ([`forces`]): pairs block by block ([`pairs`]), then each particle's
//!    share of the pairs reaching across blocks and its wall contacts ([`gather`]); no atomics;
//! 5. second half kick ([`kick`]), in the same pass as the end of 4.
//!
//! The contact law `L` is a type parameter: the per-pair code is monomorphised for it.
//! Forces are gathered in a fixed order per particle, so results do not depend on the
//! number of threads: runs are bit-identical for any thread count. Which passes split is
//! [`policy::ParallelPolicy`]'s decision; the split itself is [`threads`] on the caller's
//! [`team`].

mod body;
mod drift;
mod forces;
mod gather;
mod inner;
mod kick;
mod lanes;
#[cfg(target_arch = "x86_64")]
mod law_lanes;
mod pairs;
mod plan;
pub mod policy;
mod side;
mod team;
pub(crate) use team::after_fork;
mod threads;
#[cfg(target_arch = "x86_64")]
mod wall_lanes;

use crate::contact::ContactLaw;
use crate::container::Shape;
use crate::effects::{BodyForce, Growth, NoGravity};
use crate::material::PairTable;
use crate::neighbor::NeighborList;
use crate::particles::Particles;
use crate::walls::{BoxWalls, SideContacts};
use body::Body;
use drift::{kick_drift, kick_drift_pack};
use plan::ForcePlan;
use policy::ParallelPolicy;

/// What a step acts on, lent by the simulation.
pub(crate) struct World<'a> {
    pub particles: &'a mut Particles,
    pub walls: &'a BoxWalls,
    /// The side wall, for a container that is not a plain box.
    pub shape: Option<&'a Shape>,
    pub table: &'a PairTable,
    pub dt: f64,
}

/// The step's own data: the neighbour list and the contact history keyed by it, the packed
/// bodies, the force pass's plan, the wall contacts' history.
pub(crate) struct Stepper<L: ContactLaw> {
    neighbors: NeighborList,
    history: Vec<L::History>,
    history_spare: Vec<L::History>,
    bodies: Vec<Body>,
    plan: ForcePlan,
    wall_history: Vec<[L::History; 6]>,
    /// Whether a particle has wall history (derived from `wall_history` and `side_history`).
    wall_engaged: Vec<bool>,
    /// Each particle's contacts with the side wall; empty for a box.
    side_history: Vec<SideContacts<L::History>>,
    /// A mesh's triangles by cell (for the largest radius and the reach).
    mesh_grid: Option<crate::container::mesh::grid::TriangleGrid>,
    plate_force: Vec<f64>,
    /// Largest reach of any contact kind, m.
    reach: f64,
    /// Wall time spent rebuilding the neighbour list, s.
    rebuild_seconds: f64,
}

impl<L: ContactLaw> Stepper<L> {
    /// For `n` particles of radius at most `r_max`, a neighbour skin `skin`, the laws' largest
    /// reach `reach` and the side wall `shape`; empty until the first [`Stepper::refresh`].
    pub(crate) fn new(n: usize, skin: f64, reach: f64, shape: Option<&Shape>, r_max: f64) -> Self {
        let side = shape.is_some();
        let mesh_grid = match shape {
            Some(Shape::Mesh(m)) => Some(crate::container::mesh::grid::TriangleGrid::new(m, r_max, reach)),
            _ => None,
        };
        Stepper {
            neighbors: NeighborList::new(skin),
            history: Vec::new(),
            history_spare: Vec::new(),
            bodies: Vec::new(),
            plan: ForcePlan::default(),
            wall_history: vec![Default::default(); n],
            wall_engaged: vec![false; n],
            side_history: if side { vec![Default::default(); n] } else { Vec::new() },
            mesh_grid,
            plate_force: vec![0.0; n],
            reach,
            rebuild_seconds: 0.0,
        }
    }

    /// The neighbour list.
    pub(crate) fn neighbors(&self) -> &NeighborList {
        &self.neighbors
    }

    /// History of each listed pair, in [`NeighborList::pairs`] order.
    pub(crate) fn history(&self) -> &[L::History] {
        &self.history
    }

    /// History of each particle's wall contacts.
    pub(crate) fn wall_history(&self) -> &[[L::History; 6]] {
        &self.wall_history
    }

    /// Each particle's contacts with the side wall (empty for a box).
    pub(crate) fn side_history(&self) -> &[SideContacts<L::History>] {
        &self.side_history
    }

    /// Force of each particle on the plate, N.
    pub(crate) fn plate_force(&self) -> &[f64] {
        &self.plate_force
    }

    /// Wall time spent rebuilding the neighbour list so far, s.
    pub(crate) fn rebuild_seconds(&self) -> f64 {
        self.rebuild_seconds
    }

    /// Share of the listed pairs whose particles lie in different force blocks.
    pub(crate) fn cross_pair_fraction(&self) -> f64 {
        self.plan.cross_fraction(self.neighbors.len())
    }

    /// Takes over a saved state's contact history: the pairs as rows (`rows`, `js`) with
    /// their `history`, each particle's wall history and plate force. The list must have been
    /// built (by [`Stepper::refresh`]) for the same particles.
    pub(crate) fn restore(
        &mut self,
        (rows, js): (&[u32], &[u32]),
        history: &[L::History],
        wall_history: Vec<[L::History; 6]>,
        side_history: Vec<SideContacts<L::History>>,
        plate_force: Vec<f64>,
    ) {
        self.neighbors.remap(rows, js, history, &mut self.history);
        self.wall_engaged = wall_history.iter().map(|w| w.iter().any(|h| *h != L::History::default())).collect();
        for (e, s) in self.wall_engaged.iter_mut().zip(&side_history) {
            *e |= s.engaged();
        }
        self.wall_history = wall_history;
        if !self.side_history.is_empty() {
            self.side_history = side_history;
        }
        self.plate_force = plate_force;
    }

    fn policy(&self, w: &World) -> ParallelPolicy {
        ParallelPolicy::now(w.particles.len(), self.neighbors.len())
    }

    /// Rebuilds the neighbour list (keeping contact history) and recomputes forces; after
    /// positions or radii changed from outside the step.
    pub(crate) fn refresh(&mut self, w: World) {
        w.particles.sync_predicted();
        self.rebuild_neighbors(w.particles, w.walls);
        self.compute_forces(w);
    }

    /// One step from the particles' state after the plate and the clock moved to `time`
    /// (the order: the module documentation).
    pub(crate) fn advance<B: BodyForce, G: Growth>(&mut self, w: World, time: f64, body: &B, growth: &mut G) {
        let (h, dt) = (0.5 * w.dt, w.dt);
        let uniform = if G::ON { growth.uniform(time) } else { None };
        if G::ON && uniform.is_none() {
            // A growth of its own form: separate passes, its own in the middle.
            let par = self.policy(&w).stealing();
            if L::ROTATES {
                kick_drift::<B, true>(w.particles, h, dt, body, par);
            } else {
                kick_drift::<B, false>(w.particles, h, dt, body, par);
            }
            growth.apply(time, w.particles);
            if self.neighbors.needs_rebuild(&w.particles.pos, &w.particles.radius, par) {
                self.rebuild_neighbors(w.particles, w.walls);
            }
            self.force_pass(w, Some((h, body)), true, None);
            return;
        }
        // Sizes fixed or grown by one factor: the kick-drift pass also sets the radii,
        // packs the force pass's bodies and checks the displacements.
        let n = w.particles.len();
        let reference = self.neighbors.reference(n);
        let team = self.policy(&w).team();
        if team {
            self.plan.cuts(&self.neighbors, n);
        }
        let cuts = team.then_some(&self.plan.cuts[..]);
        let recorded = self.plan.inner.recorded(n);
        let (p, bodies) = (&mut *w.particles, &mut self.bodies);
        let (worst, swept) = match (L::ROTATES, uniform) {
            (true, Some(g)) => kick_drift_pack::<B, true, true>(p, bodies, reference, recorded, g, h, dt, body, cuts),
            (false, Some(g)) => kick_drift_pack::<B, false, true>(p, bodies, reference, recorded, g, h, dt, body, cuts),
            (true, None) => {
                kick_drift_pack::<B, true, false>(p, bodies, reference, recorded, (1.0, &[]), h, dt, body, cuts)
            }
            (false, None) => {
                kick_drift_pack::<B, false, false>(p, bodies, reference, recorded, (1.0, &[]), h, dt, body, cuts)
            }
        };
        if worst.is_none_or(|m| self.neighbors.exceeded(m)) {
            self.rebuild_neighbors(w.particles, w.walls);
        }
        self.force_pass(w, Some((h, body)), false, Some(swept));
    }

    fn rebuild_neighbors(&mut self, p: &Particles, walls: &BoxWalls) {
        let t0 = std::time::Instant::now();
        let (rows, js) = self.neighbors.take_rows();
        self.neighbors.build(&p.pos, &p.radius, &walls.bounds, self.reach);
        self.neighbors.remap(&rows, &js, &self.history, &mut self.history_spare);
        std::mem::swap(&mut self.history, &mut self.history_spare);
        self.plan.build(&self.neighbors, p.len());
        self.rebuild_seconds += t0.elapsed().as_secs_f64();
    }

    /// Contact forces and torques of the current state into `particles.force/torque`, no kick.
    pub(crate) fn compute_forces(&mut self, w: World) {
        self.force_pass::<NoGravity>(w, None, true, None);
    }

    /// The force pass, and with `kick` = (h, body force) the second half kick fused into it;
    /// `pack`: the bodies are packed first (else they are already); `swept`: what the
    /// kick-drift pass measured of them for the inner list.
    fn force_pass<B: BodyForce>(&mut self, w: World, kick: Option<(f64, &B)>, pack: bool, swept: Option<inner::Swept>) {
        let policy = self.policy(&w);
        if pack {
            body::pack(w.particles, &mut self.bodies, w.dt, policy.stealing());
        }
        let inp = forces::Inputs {
            bodies: &self.bodies,
            table: w.table,
            nl: &self.neighbors,
            walls: w.walls,
            dt: w.dt,
            reach: self.reach,
        };
        let p = w.particles;
        let out = forces::Outputs {
            force: &mut p.force,
            torque: &mut p.torque,
            history: &mut self.history,
            wall_history: &mut self.wall_history,
            wall_engaged: &mut self.wall_engaged,
            side_history: &mut self.side_history,
            plate_force: &mut self.plate_force,
        };
        let kick = kick.map(|(h, body)| forces::Kick {
            h,
            body,
            vel: &mut p.vel,
            omega: &mut p.omega,
            inv_mass: &p.inv_mass,
            inv_inertia: &p.inv_inertia,
        });
        // The one match on the container's kind: each kind's pass is compiled apart.
        let parallel = policy.forces();
        match w.shape {
            None => forces::compute::<L, B, _>(&inp, &side::NoSide, &mut self.plan, out, kick, swept, parallel),
            Some(Shape::Cylinder(c)) => forces::compute::<L, B, _>(&inp, c, &mut self.plan, out, kick, swept, parallel),
            Some(Shape::Mesh(m)) => {
                let grid = self.mesh_grid.as_ref().expect("a mesh's grid is built with the stepper");
                let side = side::MeshSide { wall: m, grid };
                forces::compute::<L, B, _>(&inp, &side, &mut self.plan, out, kick, swept, parallel)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::contact::HertzLaw;
    use crate::effects::{ExponentialGrowth, Gravity, NoGrowth};
    use crate::material::{Material, MixingOptions, PairTable, WallMaterial};
    use crate::math::{Aabb, Vec3};
    use crate::particles::Particles;
    use crate::simulation::{Settings, Simulation};
    use crate::walls::BoxWalls;
    use std::sync::atomic::Ordering;

    /// 4096 particles of radius r on a 16^3 lattice of pitch 2.2 r, jostled, moving: some
    /// blocks' pairs mostly within reach (the lower half, squeezed to pitch 1.98 r), others
    /// mostly apart; 600 steps under gravity in a closed box on `threads`, with pass 1's
    /// blocks forced one way (`way`, see `pairs::FORCED_WAY`); with `grow`, from 0.9 r to r
    /// by the paper's growth law over the steps.
    fn run(way: u8, threads: usize, grow: bool) -> (Particles, Vec<u64>) {
        super::pairs::FORCED_WAY.store(way, Ordering::Relaxed);
        let r = 1e-5;
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut pos = Vec::new();
        for z in 0..16 {
            let pitch = if z < 8 { 1.98 } else { 2.2 };
            for y in 0..16 {
                for x in 0..16 {
                    let jitter = Vec3::new(next(), next(), next()) * 0.04 * r;
                    pos.push(Vec3::new(x as f64 + 1.0, y as f64 + 1.0, z as f64 + 1.0) * pitch * r + jitter);
                }
            }
        }
        let n = pos.len();
        let r0 = if grow { 0.9 * r } else { r };
        let mut p = Particles::new(pos, vec![r0; n], vec![0; n], &[Material::paper()]).unwrap();
        for v in p.vel.iter_mut() {
            *v = Vec3::new(next(), next(), next()) * 3.0;
        }
        p.sync_predicted();
        let t = PairTable::new(&[Material::paper()], &[WallMaterial::default(); 6], MixingOptions::default(), |_| {
            (0.3, 0.3)
        })
        .unwrap();
        let walls = BoxWalls::closed(Aabb::from_size(38.0 * r, 38.0 * r, 38.0 * r));
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut sim =
                Simulation::<HertzLaw>::new(p, walls, t, Settings { dt: 2e-9, skin: 0.3 * r, max_radius: 0.0 })
                    .unwrap();
            let mut growth = ExponentialGrowth::new(vec![r; n], 0.9, 4e-7, 0.0);
            for _ in 0..600 {
                if grow {
                    sim.step(&Gravity::earth(), &mut growth);
                } else {
                    sim.step(&Gravity::earth(), &mut NoGrowth);
                }
            }
            let h = sim.state().history.iter().flat_map(|h| h.1.xi.map(f64::to_bits)).collect();
            (sim.particles, h)
        })
    }

    /// 60 particles by three walls of a closed box (the floor, the side x = hi, the side
    /// y = lo), each at its own gap from it, from touching by 2e-4 r to apart by 3e-2 r (the
    /// law's reach is 1e-2 r), moving towards it at 0.01-1 m/s: 40 steps of 1e-8 s under
    /// gravity, with the faces' contacts looked for out to the law's reach (`wide`) or only
    /// out to the speeds' bound (`super::pairs::wall_reach`).
    fn by_the_walls(wide: bool) -> (Particles, Vec<[<HertzLaw as crate::contact::ContactLaw>::History; 6]>, usize) {
        super::pairs::WIDE_WALL_REACH.store(wide, Ordering::Relaxed);
        let (r, side) = (1e-5, 40.0 * 1e-5);
        let mut u = super::lanes::tests::uniform(0x5851_f42d_4c95_7f2d);
        let (mut pos, mut vel, mut gaps) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..60 {
            let gap = r * if k % 7 == 0 { -2e-4 * u() } else { 10f64.powf(-5.0 + 3.5 * u()) };
            let speed = 10f64.powf(-2.0 + 2.0 * u());
            let (a, b) = ((2 + 3 * (k / 3 % 10)) as f64 * r, (5 + 3 * (k / 30)) as f64 * r);
            let (x, v) = match k % 3 {
                0 => (Vec3::new(a, b, r + gap), Vec3::new(0.0, 0.0, -speed)),
                1 => (Vec3::new(side - r - gap, a, b + 3.0 * r), Vec3::new(speed, 0.0, 0.0)),
                _ => (Vec3::new(a + 3.0 * r, r + gap, b + 3.0 * r), Vec3::new(0.0, -speed, 0.0)),
            };
            pos.push(x);
            vel.push(v + Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 0.1 * speed);
            gaps.push(gap);
        }
        let sim = forty_steps(pos, vel, r, side);
        super::pairs::WIDE_WALL_REACH.store(false, Ordering::Relaxed);
        // Those the speeds' bound (2 (1 m/s) dt at most) leaves out where the law's reach does not.
        let between = gaps.iter().filter(|&&g| g > 2.5e-8 && g < 1e-7).count();
        (sim.particles.clone(), sim.state().wall_history, between)
    }

    /// 40 steps of 1e-8 s under gravity of particles of radius `r` at `pos` moving at `vel`,
    /// Hertz-Mindlin, in a closed cubic box of side `side` whose walls have friction (so
    /// that their contacts keep a history).
    fn forty_steps(pos: Vec<Vec3>, vel: Vec<Vec3>, r: f64, side: f64) -> Simulation<HertzLaw> {
        let n = pos.len();
        let mut p = Particles::new(pos, vec![r; n], vec![0; n], &[Material::paper()]).unwrap();
        p.vel = vel;
        p.sync_predicted();
        let wall = WallMaterial { friction: 0.3, ..WallMaterial::default() };
        let t = PairTable::new(&[Material::paper()], &[wall; 6], MixingOptions::default(), |_| (0.3, 0.3)).unwrap();
        let walls = BoxWalls::closed(Aabb::from_size(side, side, side));
        let settings = Settings { dt: 1e-8, skin: 0.3 * r, max_radius: 0.0 };
        let mut sim = Simulation::<HertzLaw>::new(p, walls, t, settings).unwrap();
        for _ in 0..40 {
            sim.step(&Gravity::earth(), &mut NoGrowth);
        }
        sim
    }

    /// 60 pairs of particles of radius r, far from each other, each pair head on at its own
    /// gap (from touching by 2e-4 r to apart by 3e-2 r; the law's reach is 1e-2 r) and its
    /// own closing speed (1e-4 to 1 m/s), and a lone particle at 1 m/s that sets the pass's
    /// cap: 40 steps of 1e-8 s under gravity, with the pairs evaluated out to the law's
    /// reach (`wide`) or only out to their own travels' bound (`super::pairs::Reach`).
    /// Returns the particles, the pairs' histories and how many pairs lie within the cap
    /// but beyond their travels.
    fn pairs_at_their_gaps(wide: bool) -> (Particles, Vec<<HertzLaw as crate::contact::ContactLaw>::History>, usize) {
        super::pairs::WIDE_PAIR_REACH.store(wide, Ordering::Relaxed);
        let (r, dt) = (1e-5, 1e-8);
        let mut u = super::lanes::tests::uniform(0x9e37_79b9_7f4a_7c15);
        let (mut pos, mut vel, mut between) = (Vec::new(), Vec::new(), 0);
        for k in 0..61usize {
            let centre =
                Vec3::new((k % 4) as f64, (k / 4 % 4) as f64, (k / 16) as f64) * 6.0 * r + Vec3::repeat(4.0 * r);
            if k == 60 {
                pos.push(centre);
                vel.push(Vec3::new(0.0, 1.0, 0.0));
                continue;
            }
            let gap = r * if k % 7 == 0 { -2e-4 * u() } else { 10f64.powf(-5.0 + 3.5 * u()) };
            let speed = 10f64.powf(-4.0 + 4.0 * u());
            let dir = Vec3::new(1.0, 0.3 * (u() - 0.5), 0.3 * (u() - 0.5)).normalize();
            pos.push(centre - (r + 0.5 * gap) * dir);
            pos.push(centre + (r + 0.5 * gap) * dir);
            let jitter = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 0.1 * speed;
            vel.push(0.5 * speed * dir + jitter);
            vel.push(-0.5 * speed * dir);
            between += (gap > 1.2 * speed * dt && gap < 2.0 * dt) as usize;
        }
        let sim = forty_steps(pos, vel, r, 30.0 * r);
        super::pairs::WIDE_PAIR_REACH.store(false, Ordering::Relaxed);
        (sim.particles.clone(), sim.state().history, between)
    }

    #[test]
    fn pairs_looked_for_only_as_far_as_their_travels_give_the_same_bits() {
        let (wide, wide_history, between) = pairs_at_their_gaps(true);
        let (tight, tight_history, _) = pairs_at_their_gaps(false);
        assert!(between >= 5, "pairs within the cap but beyond their travels ({between})");
        assert!(wide_history.iter().filter(|h| **h != Default::default()).count() >= 10, "contacts");
        assert!(wide.pos == tight.pos && wide.vel == tight.vel && wide.omega == tight.omega);
        assert!(wide.force == tight.force && wide.torque == tight.torque);
        assert!(wide_history == tight_history, "pair histories");
    }

    #[test]
    fn wall_contacts_looked_for_only_as_far_as_the_speeds_reach_give_the_same_bits() {
        let (wide, wide_history, between) = by_the_walls(true);
        let (tight, tight_history, _) = by_the_walls(false);
        assert!(between >= 5, "particles within the law's reach but beyond the speeds' ({between})");
        assert!(wide_history.iter().filter(|h| h.iter().any(|h| *h != Default::default())).count() >= 10, "contacts");
        assert!(wide.pos == tight.pos && wide.vel == tight.vel && wide.omega == tight.omega);
        assert!(wide.force == tight.force && wide.torque == tight.torque);
        assert!(wide_history == tight_history, "wall histories");
    }

    #[test]
    fn the_dense_and_sparse_ways_of_pass_1_give_the_same_bits() {
        for grow in [false, true] {
            let dense = run(1, 1, grow);
            let sparse = run(2, 1, grow);
            let no_inner = run(3, 1, grow);
            let own_sweep = run(4, 1, grow);
            let chosen = run(0, 2, grow);
            super::pairs::FORCED_WAY.store(0, Ordering::Relaxed);
            assert!(dense.1.iter().any(|&b| b != 0), "contacts with tangential history");
            for (name, other) in [
                ("sparse", &sparse),
                ("sparse without the inner list", &no_inner),
                ("sparse, the inner list planned from its own sweep", &own_sweep),
                ("each block's choice, two threads", &chosen),
            ] {
                let name = format!("{name}, growing: {grow}");
                assert!(
                    dense.0.pos == other.0.pos && dense.0.vel == other.0.vel && dense.0.omega == other.0.omega,
                    "{name}"
                );
                assert!(dense.0.force == other.0.force && dense.0.torque == other.0.torque, "{name}");
                assert_eq!(dense.1, other.1, "{name}: histories");
            }
        }
    }
}
