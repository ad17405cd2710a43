//! The simulation world: particles, container, contact constants, time, and the step's own
//! data ([`crate::step`], which holds the order of a step and its passes).
//!
//! The contact law `L` is a type parameter: the per-pair code is monomorphised for it.
//! Runs are bit-identical for any thread count.

use crate::contact::ContactLaw;
use crate::container::Shape;
use crate::effects::{BodyForce, Growth};
use crate::error::{DemError, Result, require_positive};
use crate::material::{PairTable, effective_mass, effective_radius};
use crate::neighbor::NeighborList;
use crate::particles::Particles;
use crate::step::{Stepper, World};
use crate::walls::{BoxWalls, FACES, SideContacts};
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
    /// History of each particle's side-wall contacts (empty for a box; the side wall
    /// itself is the case's, [`Simulation::restore`] takes it again).
    #[serde(default)]
    pub side_history: Vec<SideContacts<L::History>>,
    /// Force of each particle on the plate, N.
    pub plate_force: Vec<f64>,
}

/// The state of a DEM run: particles, container, contact history, time.
pub struct Simulation<L: ContactLaw> {
    /// The particles.
    pub particles: Particles,
    /// The container.
    pub walls: BoxWalls,
    /// The container's side wall, when it is not a plain box (`walls` is then its bounding
    /// box, the faces it replaces switched off).
    pub shape: Option<Shape>,
    /// Effective constants of every contact kind.
    pub table: PairTable,
    /// Time step, s.
    pub dt: f64,
    /// Simulated time, s.
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    core: Stepper<L>,
}

impl<L: ContactLaw> Simulation<L> {
    /// A simulation of `particles` in `walls` with the contact constants `table`. Builds the
    /// neighbour list and evaluates the initial forces (velocity Verlet needs them).
    pub fn new(particles: Particles, walls: BoxWalls, table: PairTable, settings: Settings) -> Result<Self> {
        Self::new_in(particles, walls, None, table, settings)
    }

    /// [`Simulation::new`] in a container with the side wall `shape` (its material the
    /// table's side, [`PairTable::with_side`]).
    pub fn new_in(
        particles: Particles,
        walls: BoxWalls,
        shape: Option<Shape>,
        table: PairTable,
        settings: Settings,
    ) -> Result<Self> {
        if shape.is_some() && !table.has_side() {
            return Err(DemError::invalid("container", "a side wall needs its material (PairTable::with_side)"));
        }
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
        let core = Stepper::new(n, settings.skin, reach, shape.as_ref(), max_radius);
        let mut sim = Simulation { particles, walls, shape, table, dt: settings.dt, time: 0.0, steps: 0, core };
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
            pairs: self.core.neighbors().pairs().collect(),
            history: self.core.history().to_vec(),
            wall_history: self.core.wall_history().to_vec(),
            side_history: self.core.side_history().to_vec(),
            plate_force: self.core.plate_force().to_vec(),
        }
    }

    /// Continues from a saved state: the neighbour list is rebuilt and the history carried
    /// over by pair; forces are not recomputed (they are part of the state), so the run
    /// goes on bit-identically to one that was never stopped. `shape` is the case's side wall.
    pub fn restore(state: SimState<L>, shape: Option<Shape>, table: PairTable, settings: Settings) -> Result<Self> {
        let n = state.particles.len();
        if state.pairs.len() != state.history.len() || state.wall_history.len() != n || state.plate_force.len() != n {
            return Err(DemError::invalid("checkpoint", "inconsistent array lengths"));
        }
        let side = if shape.is_some() { n } else { 0 };
        if state.side_history.len() != side {
            return Err(DemError::invalid(
                "checkpoint",
                format!(
                    "has side-wall histories of {} particles, the case's container needs {side}",
                    state.side_history.len()
                ),
            ));
        }
        if state.pairs.windows(2).any(|w| w[0] >= w[1]) || state.pairs.iter().any(|&(i, j)| i >= j || j as usize >= n) {
            return Err(DemError::invalid("checkpoint", "pair list is not sorted or names unknown particles"));
        }
        let mut sim = Simulation::new_in(
            state.particles.clone(),
            state.walls.clone(),
            shape,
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
        sim.core.restore((&rows, &js), &state.history, state.wall_history, state.side_history, state.plate_force);
        sim.particles = state.particles;
        sim.time = state.time;
        sim.steps = state.steps;
        Ok(sim)
    }

    /// Rebuilds the neighbour list (keeping contact history) and recomputes forces; call it
    /// after changing positions or radii from outside the step.
    pub fn refresh(&mut self) {
        let w = World {
            particles: &mut self.particles,
            walls: &self.walls,
            shape: self.shape.as_ref(),
            table: &self.table,
            dt: self.dt,
        };
        self.core.refresh(w);
    }

    /// Advances one time step with body force `body` and growth `growth`: the plate and the
    /// clock move, then the particles ([`crate::step`] gives the order of the passes).
    pub fn step<B: BodyForce, G: Growth>(&mut self, body: &B, growth: &mut G) {
        let core = &self.core;
        self.walls.advance(self.dt, || core.plate_force().iter().sum());
        self.steps += 1;
        self.time += self.dt;
        let w = World {
            particles: &mut self.particles,
            walls: &self.walls,
            shape: self.shape.as_ref(),
            table: &self.table,
            dt: self.dt,
        };
        self.core.advance(w, self.time, body, growth);
    }

    /// Contact forces and torques of the current state into `particles.force/torque`
    /// (the order of summation, hence the result, is the same for any number of threads).
    pub fn compute_forces(&mut self) {
        let w = World {
            particles: &mut self.particles,
            walls: &self.walls,
            shape: self.shape.as_ref(),
            table: &self.table,
            dt: self.dt,
        };
        self.core.compute_forces(w);
    }

    /// Wall time spent rebuilding the neighbour list so far, s (for benchmarks: a state's
    /// rebuild rate depends on how it moves, not on the code's cost per step).
    pub fn rebuild_seconds(&self) -> f64 {
        self.core.rebuild_seconds()
    }

    /// Share of the listed pairs whose particles lie in different blocks of the force pass.
    pub fn cross_pair_fraction(&self) -> f64 {
        self.core.cross_pair_fraction()
    }

    /// The neighbour list.
    pub fn neighbors(&self) -> &NeighborList {
        self.core.neighbors()
    }

    /// Contact history of listed pair `k` (in [`NeighborList::pairs`] order).
    pub fn pair_history(&self, k: usize) -> &L::History {
        &self.core.history()[k]
    }

    /// Area the top plate presses on, m^2: the box's cross-section, or the side wall's.
    pub fn plate_area(&self) -> f64 {
        let b = &self.walls.bounds;
        match &self.shape {
            None => (b.hi.x - b.lo.x) * (b.hi.y - b.lo.y),
            Some(s) => s.plate_area(b),
        }
    }

    /// Force the particles exert on the top plate (positive pushes it up), N.
    pub fn plate_force(&self) -> f64 {
        self.core.plate_force().iter().sum()
    }

    /// Number of particle-particle contacts (positive overlap or, for adhesive laws, a
    /// formed neck).
    pub fn contact_count(&self) -> usize {
        let p = &self.particles;
        self.core
            .neighbors()
            .pairs()
            .enumerate()
            .filter(|&(k, (i, j))| {
                let (i, j) = (i as usize, j as usize);
                let d = (p.pos[j] - p.pos[i]).norm();
                d < p.radius[i] + p.radius[j] || (L::ADHESIVE && self.core.history()[k] != L::History::default())
            })
            .count()
    }

    /// Touching contacts per particle, Z (each contact counts for both its particles).
    pub fn contacts_per_particle(&self) -> f64 {
        2.0 * self.contact_count() as f64 / self.particles.len().max(1) as f64
    }

    /// Overlap (negative: gap) and sum of radii of every listed particle pair, m.
    fn pair_overlaps(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        let p = &self.particles;
        self.core.neighbors().pairs().map(|(i, j)| {
            let (i, j) = (i as usize, j as usize);
            let reach = p.radius[i] + p.radius[j];
            (reach - (p.pos[j] - p.pos[i]).norm(), reach)
        })
    }

    /// Largest particle-particle overlap, m (0 when none).
    pub fn max_overlap(&self) -> f64 {
        self.pair_overlaps().map(|(overlap, _)| overlap).fold(0.0, f64::max)
    }

    /// How hard the bed is squeezed: the overlaps of the particle pairs over the sums of
    /// their radii, summed, per particle (a bed of Z contacts per particle, each overlapping
    /// by e of the sum, gives Z e / 2; a few deep collisions among many free particles, little).
    pub fn overlap_per_particle(&self) -> f64 {
        let sum: f64 = self.pair_overlaps().filter(|&(overlap, _)| overlap > 0.0).map(|(o, reach)| o / reach).sum();
        sum / self.particles.len().max(1) as f64
    }

    /// Energy stored in all contacts (particle pairs and walls), J.
    pub fn contact_energy(&self) -> f64 {
        let p = &self.particles;
        let mut e = 0.0;
        for (k, (i, j)) in self.core.neighbors().pairs().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let overlap = p.radius[i] + p.radius[j] - (p.pos[j] - p.pos[i]).norm();
            let pp = self.table.pair(p.material[i], p.material[j]);
            let (re, me) = (effective_radius(p.radius[i], p.radius[j]), effective_mass(p.mass[i], p.mass[j]));
            e += L::energy(pp, overlap, re, me, &self.core.history()[k]);
        }
        for i in 0..p.len() {
            for (face, &(axis, side)) in FACES.iter().enumerate() {
                if self.walls.active[face] {
                    let overlap = p.radius[i] - side * (self.walls.position(face) - p.pos[i][axis]);
                    let wp = self.table.wall(p.material[i], face);
                    e += L::energy(wp, overlap, p.radius[i], p.mass[i], &self.core.wall_history()[i][face]);
                }
            }
            if let Some(shape) = &self.shape {
                let overlap = p.radius[i] - shape.clearance(&p.pos[i]);
                let h = self.core.side_history()[i].history[0];
                e += L::energy(self.table.side(p.material[i]), overlap, p.radius[i], p.mass[i], &h);
            }
        }
        e
    }
}
