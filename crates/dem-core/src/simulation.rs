//! The simulation world and the fixed order of one step.
//!
//! [`Simulation::step`] always runs, in this order:
//! 1. half kick of velocities and angular velocities with the forces of the previous step
//!    (plus the body force, if on), and the contact velocities predicted for t + dt;
//! 2. drift of positions and of the moving plate; time advances by dt;
//! 3. growth of radii (if on), masses following at constant density;
//! 4. neighbour check, and rebuild with contact-history remap when needed;
//! 5. contact forces: every listed pair in parallel into a per-pair buffer (no atomics),
//!    then per particle a gather of its pairs plus its wall contacts;
//! 6. second half kick.
//!
//! The contact law `L` is a type parameter: the per-pair code is monomorphised for it.
//! Forces are gathered in a fixed order per particle, so results do not depend on the
//! number of threads: runs are bit-identical for any thread count.

use crate::contact::{ContactForce, ContactGeometry, ContactLaw};
use crate::effects::{BodyForce, Growth};
use crate::error::{DemError, Result, require_positive};
use crate::integrator::{PARALLEL_MIN, drift, kick};
use crate::material::{PairParams, PairTable, effective_mass, effective_radius};
use crate::math::Vec3;
use crate::neighbor::NeighborList;
use crate::particles::Particles;
use crate::walls::{BoxWalls, FACES, TOP};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// What a listed pair contributed in the current step.
#[derive(Clone, Copy, Debug, Default)]
struct PairOut {
    /// Force on the first particle (the second gets its opposite).
    force: Vec3,
    /// normal x tangential force; torques are l_i and l_j times it.
    torque_dir: Vec3,
    l_i: f64,
    l_j: f64,
}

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
    pair_out: Vec<PairOut>,
    wall_history: Vec<[L::History; 6]>,
    plate_force: Vec<f64>,
    /// Largest adhesive reach of any contact kind, m.
    reach: f64,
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
            pair_out: Vec::new(),
            wall_history: vec![Default::default(); n],
            plate_force: vec![0.0; n],
            reach,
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

    fn parallel(&self) -> bool {
        self.particles.len() >= PARALLEL_MIN && rayon::current_num_threads() > 1
    }

    /// Advances one time step with body force `body` and growth `growth` (see the module
    /// documentation for the order).
    pub fn step<B: BodyForce, G: Growth>(&mut self, body: &B, growth: &mut G) {
        let par = self.parallel();
        let h = 0.5 * self.dt;
        if L::ROTATES {
            kick::<B, true, true>(&mut self.particles, h, body, par);
        } else {
            kick::<B, false, true>(&mut self.particles, h, body, par);
        }
        drift(&mut self.particles, self.dt, par);
        self.walls.advance(self.dt);
        self.steps += 1;
        self.time += self.dt;
        if G::ON {
            growth.apply(self.time, &mut self.particles);
        }
        if self.neighbors.needs_rebuild(&self.particles.pos, &self.particles.radius) {
            self.rebuild_neighbors();
        }
        self.compute_forces();
        if L::ROTATES {
            kick::<B, true, false>(&mut self.particles, h, body, par);
        } else {
            kick::<B, false, false>(&mut self.particles, h, body, par);
        }
    }

    fn rebuild_neighbors(&mut self) {
        let (rows, js) = self.neighbors.take_rows();
        let p = &self.particles;
        self.neighbors.build(&p.pos, &p.radius, &self.walls.bounds, self.reach);
        self.neighbors.remap(&rows, &js, &self.history, &mut self.history_spare);
        std::mem::swap(&mut self.history, &mut self.history_spare);
        self.pair_out.resize(self.neighbors.len(), PairOut::default());
    }

    /// Contact forces and torques of the current state into `particles.force/torque`.
    ///
    /// Serial: each pair's force is added to both particles as it is computed. Parallel:
    /// pairs are computed independently into a buffer, then each particle gathers its own
    /// (no atomics). Both add a particle's contributions in the same order (pairs in which it
    /// is second, then those in which it is first, then walls), so the results are
    /// bit-identical whatever the number of threads.
    pub fn compute_forces(&mut self) {
        if self.parallel() { self.forces_parallel() } else { self.forces_serial() }
    }

    fn forces_serial(&mut self) {
        let (dt, reach, table, nl) = (self.dt, self.reach, &self.table, &self.neighbors);
        let p = &mut self.particles;
        p.force.iter_mut().for_each(|f| *f = Vec3::zeros());
        if L::ROTATES {
            p.torque.iter_mut().for_each(|t| *t = Vec3::zeros());
        }
        for (k, h) in self.history.iter_mut().enumerate() {
            let (i, j) = (nl.is[k] as usize, nl.js[k] as usize);
            let o = pair_force::<L>(p, table, i, j, h, dt, reach);
            p.force[j] -= o.force;
            p.force[i] += o.force;
            if L::ROTATES {
                p.torque[j] += o.l_j * o.torque_dir;
                p.torque[i] += o.l_i * o.torque_dir;
            }
        }
        for i in 0..p.len() {
            let (f, t, pf) = wall_forces::<L>(p, i, &self.walls, table, &mut self.wall_history[i], dt, reach);
            p.force[i] += f;
            if L::ROTATES {
                p.torque[i] += t;
            }
            self.plate_force[i] = pf;
        }
    }

    fn forces_parallel(&mut self) {
        let (dt, reach, table, nl) = (self.dt, self.reach, &self.table, &self.neighbors);
        let p = &self.particles;
        const CH: usize = 1024;
        self.pair_out.par_chunks_mut(CH).zip(self.history.par_chunks_mut(CH)).enumerate().for_each(
            |(c, (outs, hs))| {
                for (o, (out, h)) in outs.iter_mut().zip(hs.iter_mut()).enumerate() {
                    let k = c * CH + o;
                    *out = pair_force::<L>(p, table, nl.is[k] as usize, nl.js[k] as usize, h, dt, reach);
                }
            },
        );
        let pair_out = &self.pair_out;
        let walls = &self.walls;
        let mut force = std::mem::take(&mut self.particles.force);
        let mut torque = std::mem::take(&mut self.particles.torque);
        let p = &self.particles;
        (
            force.par_iter_mut(),
            torque.par_iter_mut(),
            self.wall_history.par_iter_mut(),
            self.plate_force.par_iter_mut(),
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(i, (f, t, wh, pf))| {
                let mut fi = Vec3::zeros();
                let mut ti = Vec3::zeros();
                for &k in nl.col(i) {
                    let o = &pair_out[k as usize];
                    fi -= o.force;
                    if L::ROTATES {
                        ti += o.l_j * o.torque_dir;
                    }
                }
                for k in nl.row(i) {
                    let o = &pair_out[k];
                    fi += o.force;
                    if L::ROTATES {
                        ti += o.l_i * o.torque_dir;
                    }
                }
                let (fw, tw, plate) = wall_forces::<L>(p, i, walls, table, wh, dt, reach);
                *f = fi + fw;
                if L::ROTATES {
                    *t = ti + tw;
                }
                *pf = plate;
            });
        self.particles.force = force;
        self.particles.torque = torque;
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

/// Force, torque and force on the plate of particle `i`'s contacts with the walls.
#[inline(always)]
fn wall_forces<L: ContactLaw>(
    p: &Particles,
    i: usize,
    walls: &BoxWalls,
    table: &PairTable,
    wh: &mut [L::History; 6],
    dt: f64,
    reach: f64,
) -> (Vec3, Vec3, f64) {
    let (mut f, mut t, mut plate) = (Vec3::zeros(), Vec3::zeros(), 0.0);
    let (x, r) = (p.pos[i], p.radius[i]);
    for (face, &(axis, side)) in FACES.iter().enumerate() {
        if !walls.active[face] {
            continue;
        }
        let overlap = r - side * (walls.position(face) - x[axis]);
        let h = &mut wh[face];
        if overlap <= -reach {
            *h = Default::default();
            continue;
        }
        let mut normal = Vec3::zeros();
        normal[axis] = side;
        let l = r - 0.5 * overlap;
        let mut v_rel = p.vel_pred[i] - walls.velocity(face);
        if L::ROTATES {
            v_rel += (l * p.omega_pred[i]).cross(&normal);
        }
        let g = ContactGeometry { overlap, normal, r_eff: r, m_eff: p.mass[i], v_rel };
        if let Some(c) = L::evaluate(table.wall(p.material[i], face), &g, h, dt) {
            f += c.force;
            if L::ROTATES {
                t += l * c.torque_dir;
            }
            if face == TOP {
                plate = -c.force.z;
            }
        }
    }
    (f, t, plate)
}

/// Force of listed pair (i, j). Kept free of `self` so the pass borrows only what it reads.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pair_force<L: ContactLaw>(
    p: &Particles,
    table: &PairTable,
    i: usize,
    j: usize,
    h: &mut L::History,
    dt: f64,
    reach: f64,
) -> PairOut {
    let d = p.pos[j] - p.pos[i];
    let dist2 = d.norm_squared();
    let (ri, rj) = (p.radius[i], p.radius[j]);
    let touch = ri + rj;
    let far = touch + reach;
    if dist2 >= far * far {
        *h = Default::default();
        return PairOut::default();
    }
    let dist = dist2.sqrt();
    // Coincident centres have no line of centres; any direction pushes them apart.
    let normal = if dist > 0.0 { d * (1.0 / dist) } else { Vec3::x() };
    let overlap = touch - dist;
    let (l_i, l_j) = (ri - 0.5 * overlap, rj - 0.5 * overlap);
    let mut v_rel = p.vel_pred[i] - p.vel_pred[j];
    if L::ROTATES {
        v_rel += (l_i * p.omega_pred[i] + l_j * p.omega_pred[j]).cross(&normal);
    }
    let g = ContactGeometry {
        overlap,
        normal,
        r_eff: effective_radius(ri, rj),
        m_eff: effective_mass(p.mass[i], p.mass[j]),
        v_rel,
    };
    let pp: &PairParams = table.pair(p.material[i], p.material[j]);
    match L::evaluate(pp, &g, h, dt) {
        Some(ContactForce { force, torque_dir, .. }) => PairOut { force, torque_dir, l_i, l_j },
        None => PairOut::default(),
    }
}
