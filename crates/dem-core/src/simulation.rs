//! The simulation world and the fixed order of one step.
//!
//! [`Simulation::step`] always runs, in this order:
//! 1. half kick of velocities and angular velocities with the forces of the previous step
//!    (plus the body force, if on), the contact velocities predicted for t + dt, and the
//!    drift of positions, in one pass;
//! 2. drift of the moving plate; time advances by dt;
//! 3. growth of radii (if on), masses following at constant density;
//! 4. neighbour check, and rebuild with contact-history remap when needed;
//! 5. contact forces: pairs block by block, then each particle's share of pairs reaching
//!    across blocks and its wall contacts (see [`crate::forces`]; no atomics);
//! 6. second half kick, in the same pass as the end of 5.
//!
//! The contact law `L` is a type parameter: the per-pair code is monomorphised for it.
//! Forces are gathered in a fixed order per particle, so results do not depend on the
//! number of threads: runs are bit-identical for any thread count.

use crate::contact::ContactLaw;
use crate::effects::{BodyForce, Growth};
use crate::error::{DemError, Result, require_positive};
use crate::integrator::{PARALLEL_MIN, STEALING_MIN, kick_drift, kick_drift_pack};

/// Listed pairs from which the force pass runs in parallel (below, a pass takes a few
/// microseconds and splitting it costs more than it saves).
const PARALLEL_PAIRS: usize = 1024;
use crate::forces::{self, Body, ForcePlan};
use crate::material::{PairTable, effective_mass, effective_radius};
use crate::neighbor::NeighborList;
use crate::particles::Particles;
use crate::walls::{BoxWalls, FACES};
use serde::{Deserialize, Serialize};

/// Numerical settings of a simulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Time step, s.
    pub dt: f64,
    /// Neighbour-list skin, m.
    pub skin: f64,
    /// Largest radius any particle will reach (growth), m; sizes the adhesive reach.
    pub max_radius: f64,
}

/// Everything a simulation needs to continue exactly where it was: the particles (with the
/// forces of the last evaluation, which the next half kick uses), the container, time and
/// step count, and the contact history keyed by particle pair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct SimState<L: ContactLaw> {
    /// The particles.
    pub particles: Particles,
    /// The container.
    pub walls: BoxWalls,
    /// Time step, s.
    pub dt: f64,
    /// Simulated time, s.
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    /// Listed pairs (i < j), sorted, with their history.
    pub pairs: Vec<(u32, u32)>,
    /// History of each listed pair.
    pub history: Vec<L::History>,
    /// History of each particle's wall contacts.
    pub wall_history: Vec<[L::History; 6]>,
    /// Force of each particle on the plate, N.
    pub plate_force: Vec<f64>,
}

/// The state of a DEM run: particles, container, contact history, time.
pub struct Simulation<L: ContactLaw> {
    /// The particles.
    pub particles: Particles,
    /// The container.
    pub walls: BoxWalls,
    /// Effective constants of every contact kind.
    pub table: PairTable,
    /// Time step, s.
    pub dt: f64,
    /// Simulated time, s.
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    neighbors: NeighborList,
    history: Vec<L::History>,
    history_spare: Vec<L::History>,
    bodies: Vec<Body>,
    plan: ForcePlan,
    wall_history: Vec<[L::History; 6]>,
    /// Whether a particle has wall history (derived from `wall_history`).
    wall_engaged: Vec<bool>,
    plate_force: Vec<f64>,
    /// Largest adhesive reach of any contact kind, m.
    reach: f64,
    /// Wall time spent rebuilding the neighbour list, s.
    rebuild_seconds: f64,
}

impl<L: ContactLaw> Simulation<L> {
    /// A simulation of `particles` in `walls` with the contact constants `table`. Builds the
    /// neighbour list and evaluates the initial forces (velocity Verlet needs them).
    pub fn new(particles: Particles, walls: BoxWalls, table: PairTable, settings: Settings) -> Result<Self> {
        require_positive("time_step", settings.dt)?;
        require_positive("neighbor.skin", settings.skin)?;
        let size = walls.bounds.size();
        if !(size.iter().all(|s| s.is_finite() && *s > 0.0)) {
            return Err(DemError::invalid("container", format!("box must have positive size, got {size:?}")));
        }
        if particles.material.iter().any(|&m| m as usize >= table.n_materials()) {
            return Err(DemError::invalid("particles.material", "refers to a material that is not defined"));
        }
        let n = particles.len();
        let max_radius = settings.max_radius.max(particles.max_radius());
        let reach = table.all().map(|p| L::reach(p, max_radius)).fold(0.0, f64::max);
        let mut sim = Simulation {
            particles,
            walls,
            table,
            dt: settings.dt,
            time: 0.0,
            steps: 0,
            neighbors: NeighborList::new(settings.skin),
            history: Vec::new(),
            history_spare: Vec::new(),
            bodies: Vec::new(),
            plan: ForcePlan::default(),
            wall_history: vec![Default::default(); n],
            wall_engaged: vec![false; n],
            plate_force: vec![0.0; n],
            reach,
            rebuild_seconds: 0.0,
        };
        sim.refresh();
        Ok(sim)
    }

    /// The state to save in a checkpoint.
    pub fn state(&self) -> SimState<L> {
        SimState {
            particles: self.particles.clone(),
            walls: self.walls.clone(),
            dt: self.dt,
            time: self.time,
            steps: self.steps,
            pairs: self.neighbors.pairs().collect(),
            history: self.history.clone(),
            wall_history: self.wall_history.clone(),
            plate_force: self.plate_force.clone(),
        }
    }

    /// Continues from a saved state: the neighbour list is rebuilt and the history carried
    /// over by pair; forces are not recomputed (they are part of the state), so the run
    /// goes on bit-identically to one that was never stopped.
    pub fn restore(state: SimState<L>, table: PairTable, settings: Settings) -> Result<Self> {
        let n = state.particles.len();
        if state.pairs.len() != state.history.len() || state.wall_history.len() != n || state.plate_force.len() != n {
            return Err(DemError::invalid("checkpoint", "inconsistent array lengths"));
        }
        if state.pairs.windows(2).any(|w| w[0] >= w[1]) || state.pairs.iter().any(|&(i, j)| i >= j || j as usize >= n) {
            return Err(DemError::invalid("checkpoint", "pair list is not sorted or names unknown particles"));
        }
        let mut sim = Simulation::new(
            state.particles.clone(),
            state.walls.clone(),
            table,
            Settings { dt: state.dt, ..settings },
        )?;
        // Rows of the saved list, for the remap onto the new one.
        let mut rows = vec![0u32; n + 1];
        for &(i, _) in &state.pairs {
            rows[i as usize + 1] += 1;
        }
        for k in 0..n {
            rows[k + 1] += rows[k];
        }
        let js: Vec<u32> = state.pairs.iter().map(|&(_, j)| j).collect();
        sim.neighbors.remap(&rows, &js, &state.history, &mut sim.history);
        sim.particles = state.particles;
        sim.wall_engaged = state.wall_history.iter().map(|w| w.iter().any(|h| *h != L::History::default())).collect();
        sim.wall_history = state.wall_history;
        sim.plate_force = state.plate_force;
        sim.time = state.time;
        sim.steps = state.steps;
        Ok(sim)
    }

    /// Rebuilds the neighbour list (keeping contact history) and recomputes forces; call it
    /// after changing positions or radii from outside the step.
    pub fn refresh(&mut self) {
        self.particles.sync_predicted();
        self.rebuild_neighbors();
        self.compute_forces();
    }

    /// Whether a streaming pass is split across threads: from `min` particles, or from an
    /// eighth of that in a dense bed (two listed pairs a particle), whose step is long enough
    /// for the split to pay. `min` is [`PARALLEL_MIN`] for the passes the step's team runs
    /// and [`STEALING_MIN`] for those split by rayon's work stealing, which costs more.
    fn parallel(&self, min: usize) -> bool {
        let n = self.particles.len();
        self.enough_blocks() && (n >= min || (n >= min / 8 && self.neighbors.len() >= 2 * n))
    }

    /// Whether there are threads to split over and at least two force blocks for each, so
    /// that the runs of blocks can be cut to equal work: with one each, a 300-particle bed
    /// was split 256 / 44 particles and ran slower on two threads than on one.
    fn enough_blocks(&self) -> bool {
        let threads = rayon::current_num_threads();
        threads > 1 && self.particles.len().div_ceil(forces::BLOCK) >= 2 * threads
    }

    /// Advances one time step with body force `body` and growth `growth` (see the module
    /// documentation for the order).
    pub fn step<B: BodyForce, G: Growth>(&mut self, body: &B, growth: &mut G) {
        let h = 0.5 * self.dt;
        self.walls.advance(self.dt);
        self.steps += 1;
        self.time += self.dt;
        let time = self.time;
        let uniform = if G::ON { growth.uniform(time) } else { None };
        if G::ON && uniform.is_none() {
            // A growth of its own form: separate passes, its own in the middle.
            let par = self.parallel(STEALING_MIN);
            if L::ROTATES {
                kick_drift::<B, true>(&mut self.particles, h, self.dt, body, par);
            } else {
                kick_drift::<B, false>(&mut self.particles, h, self.dt, body, par);
            }
            growth.apply(time, &mut self.particles);
            if self.neighbors.needs_rebuild(&self.particles.pos, &self.particles.radius, par) {
                self.rebuild_neighbors();
            }
            self.force_pass(Some((h, body)), true);
            return;
        }
        // Sizes fixed or grown by one factor: the kick-drift pass also sets the radii,
        // packs the force pass's bodies and checks the displacements.
        let n = self.particles.len();
        let reference = self.neighbors.reference(n);
        let par = self.parallel(PARALLEL_MIN);
        let cuts = if par { Some(self.plan.cuts(&self.neighbors, n)) } else { None };
        let (p, bodies, dt, par) = (&mut self.particles, &mut self.bodies, self.dt, cuts);
        let worst = match (L::ROTATES, uniform) {
            (true, Some(g)) => kick_drift_pack::<B, true, true>(p, bodies, reference, g, h, dt, body, par),
            (false, Some(g)) => kick_drift_pack::<B, false, true>(p, bodies, reference, g, h, dt, body, par),
            (true, None) => kick_drift_pack::<B, true, false>(p, bodies, reference, (1.0, &[]), h, dt, body, par),
            (false, None) => kick_drift_pack::<B, false, false>(p, bodies, reference, (1.0, &[]), h, dt, body, par),
        };
        if worst.is_none_or(|w| self.neighbors.exceeded(w)) {
            self.rebuild_neighbors();
        }
        self.force_pass(Some((h, body)), false);
    }

    fn rebuild_neighbors(&mut self) {
        let t0 = std::time::Instant::now();
        let (rows, js) = self.neighbors.take_rows();
        let p = &self.particles;
        self.neighbors.build(&p.pos, &p.radius, &self.walls.bounds, self.reach);
        self.neighbors.remap(&rows, &js, &self.history, &mut self.history_spare);
        std::mem::swap(&mut self.history, &mut self.history_spare);
        self.plan.build(&self.neighbors, self.particles.len());
        self.rebuild_seconds += t0.elapsed().as_secs_f64();
    }

    /// Contact forces and torques of the current state into `particles.force/torque`
    /// (see [`crate::forces`]: the order of summation, hence the result, is the same for
    /// any number of threads).
    pub fn compute_forces(&mut self) {
        self.force_pass::<crate::effects::NoGravity>(None, true);
    }

    /// The force pass, and with `kick` = (h, body force) the second half kick fused into it;
    /// `pack`: the bodies are packed first (else they are already).
    fn force_pass<B: BodyForce>(&mut self, kick: Option<(f64, &B)>, pack: bool) {
        if pack {
            let par = self.parallel(STEALING_MIN);
            forces::pack(&self.particles, &mut self.bodies, par);
        }
        // Also split when the streaming passes are, with few pairs (seeds growing): pass 2
        // streams over every particle, and on one thread it read the half that the other
        // thread's kick-drift had just written (GP1 seeds: 2.3x slower on two threads).
        let par = self.parallel(PARALLEL_MIN) || (self.enough_blocks() && self.neighbors.len() >= PARALLEL_PAIRS);
        let inp = forces::Inputs {
            bodies: &self.bodies,
            table: &self.table,
            nl: &self.neighbors,
            walls: &self.walls,
            dt: self.dt,
            reach: self.reach,
        };
        let p = &mut self.particles;
        let out = forces::Outputs {
            force: &mut p.force,
            torque: &mut p.torque,
            history: &mut self.history,
            wall_history: &mut self.wall_history,
            wall_engaged: &mut self.wall_engaged,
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
        forces::compute::<L, B>(&inp, &mut self.plan, out, kick, par);
    }

    /// Wall time spent rebuilding the neighbour list so far, s (for benchmarks: a state's
    /// rebuild rate depends on how it moves, not on the code's cost per step).
    pub fn rebuild_seconds(&self) -> f64 {
        self.rebuild_seconds
    }

    /// Share of the listed pairs whose particles lie in different blocks of the force pass.
    pub fn cross_pair_fraction(&self) -> f64 {
        self.plan.cross_fraction(self.neighbors.len())
    }

    /// The neighbour list.
    pub fn neighbors(&self) -> &NeighborList {
        &self.neighbors
    }

    /// Contact history of listed pair `k` (in [`NeighborList::pairs`] order).
    pub fn pair_history(&self, k: usize) -> &L::History {
        &self.history[k]
    }

    /// Force the particles exert on the top plate (positive pushes it up), N.
    pub fn plate_force(&self) -> f64 {
        self.plate_force.iter().sum()
    }

    /// Number of particle-particle contacts (positive overlap or, for adhesive laws, a
    /// formed neck).
    pub fn contact_count(&self) -> usize {
        let p = &self.particles;
        self.neighbors
            .pairs()
            .enumerate()
            .filter(|&(k, (i, j))| {
                let (i, j) = (i as usize, j as usize);
                let d = (p.pos[j] - p.pos[i]).norm();
                d < p.radius[i] + p.radius[j] || (L::ADHESIVE && self.history[k] != L::History::default())
            })
            .count()
    }

    /// Largest particle-particle overlap, m (0 when none).
    pub fn max_overlap(&self) -> f64 {
        let p = &self.particles;
        self.neighbors
            .pairs()
            .map(|(i, j)| {
                let (i, j) = (i as usize, j as usize);
                p.radius[i] + p.radius[j] - (p.pos[j] - p.pos[i]).norm()
            })
            .fold(0.0, f64::max)
    }

    /// Energy stored in all contacts (particle pairs and walls), J.
    pub fn contact_energy(&self) -> f64 {
        let p = &self.particles;
        let mut e = 0.0;
        for (k, (i, j)) in self.neighbors.pairs().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let overlap = p.radius[i] + p.radius[j] - (p.pos[j] - p.pos[i]).norm();
            let pp = self.table.pair(p.material[i], p.material[j]);
            let (re, me) = (effective_radius(p.radius[i], p.radius[j]), effective_mass(p.mass[i], p.mass[j]));
            e += L::energy(pp, overlap, re, me, &self.history[k]);
        }
        for i in 0..p.len() {
            for (face, &(axis, side)) in FACES.iter().enumerate() {
                if self.walls.active[face] {
                    let overlap = p.radius[i] - side * (self.walls.position(face) - p.pos[i][axis]);
                    let wp = self.table.wall(p.material[i], face);
                    e += L::energy(wp, overlap, p.radius[i], p.mass[i], &self.wall_history[i][face]);
                }
            }
        }
        e
    }
}
