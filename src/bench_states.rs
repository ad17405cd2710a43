//! The states the benchmarks and the peer comparison step: the anchors' 5000-particle
//! packings (`../shared/anchors/data`), sub-boxes and periodic tilings of them for the
//! 1e3..1e6 scaling curve, in the paper's material, Hertz-Mindlin, dt 1e-8, skin 2.5e-6 m.

use dem_core::contact::ContactLaw;
use dem_core::effects::{ExponentialGrowth, Gravity, NoGravity, NoGrowth};
use dem_core::io::{InitialState, read_lammps_data};
use dem_core::material::{DampingMapping, Material, MixingOptions, PairTable, WallMaterial};
use dem_core::math::{Aabb, Vec3};
use dem_core::neighbor::spatial_order;
use dem_core::particles::Particles;
use dem_core::simulation::{Settings, Simulation};
use dem_core::walls::BoxWalls;
use std::path::PathBuf;

/// Path of an anchor state (`dense_gp1`, `dilute_ff`, `gp1_init`), if the shared data is here;
/// a name ending in `.data` is a data file's path (e.g. a state `examples/growth_window` wrote).
pub fn anchor_path(name: &str) -> Option<PathBuf> {
    if name.ends_with(".data") {
        return Some(PathBuf::from(name)).filter(|p| p.exists());
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    [root.join("../shared/anchors/data"), root.join("shared/anchors/data")]
        .into_iter()
        .map(|d| d.join(format!("{name}.data")))
        .find(|p| p.exists())
}

/// Positions, radii and box of a state.
#[derive(Clone, Debug)]
pub struct Packing {
    /// Centres, m.
    pub pos: Vec<Vec3>,
    /// Radii, m.
    pub radii: Vec<f64>,
    /// The container.
    pub bounds: Aabb,
}

impl Packing {
    /// An anchor state as stored (file order).
    pub fn anchor(name: &str) -> Option<Packing> {
        let s: InitialState = read_lammps_data(anchor_path(name)?).ok()?;
        Some(Packing { pos: s.positions, radii: s.radii, bounds: s.bounds? })
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// `copies` = (nx, ny, nz) copies of the box side by side. Copies are spaced by the
    /// box size plus the deepest wall overlaps on either side, so no seam overlaps (a seam
    /// that overlapped would push particles apart, rebuild the lists and skew the timing).
    pub fn tiled(&self, copies: [usize; 3]) -> Packing {
        let size = self.bounds.size();
        let (lo, hi) = (self.bounds.lo, self.bounds.hi);
        let period = Vec3::from_fn(|k, _| {
            let below = self.pos.iter().zip(&self.radii).map(|(p, r)| r - (p[k] - lo[k])).fold(0.0, f64::max);
            let above = self.pos.iter().zip(&self.radii).map(|(p, r)| r - (hi[k] - p[k])).fold(0.0, f64::max);
            size[k] + below + above
        });
        let mut out = Packing { pos: Vec::new(), radii: Vec::new(), bounds: self.bounds };
        for cz in 0..copies[2] {
            for cy in 0..copies[1] {
                for cx in 0..copies[0] {
                    let shift = Vec3::new(cx as f64 * period.x, cy as f64 * period.y, cz as f64 * period.z);
                    out.pos.extend(self.pos.iter().map(|p| p + shift));
                    out.radii.extend_from_slice(&self.radii);
                }
            }
        }
        let top = Vec3::from_fn(|k, _| hi[k] + period[k] * (copies[k] - 1) as f64);
        out.bounds = Aabb::new(lo, top);
        out
    }

    /// The particles whose centres lie in the lower `fraction` of the box along x and y
    /// (all heights), in a box shrunk to fit.
    pub fn sub_box(&self, fraction: f64) -> Packing {
        let size = self.bounds.size();
        let hi =
            Vec3::new(self.bounds.lo.x + fraction * size.x, self.bounds.lo.y + fraction * size.y, self.bounds.hi.z);
        let keep: Vec<usize> = (0..self.len())
            .filter(|&i| {
                let (p, r) = (self.pos[i], self.radii[i]);
                p.x + r <= hi.x && p.y + r <= hi.y
            })
            .collect();
        Packing {
            pos: keep.iter().map(|&i| self.pos[i]).collect(),
            radii: keep.iter().map(|&i| self.radii[i]).collect(),
            bounds: Aabb::new(self.bounds.lo, hi),
        }
    }

    /// The same particles stored along a space-filling curve (as the engine stores the
    /// particles it generates, and as LAMMPS sorts its atoms).
    pub fn sorted(&self) -> Packing {
        let r_max = self.radii.iter().copied().fold(0.0, f64::max);
        let order = spatial_order(&self.pos, &self.bounds, 2.0 * r_max);
        Packing {
            pos: order.iter().map(|&i| self.pos[i as usize]).collect(),
            radii: order.iter().map(|&i| self.radii[i as usize]).collect(),
            bounds: self.bounds,
        }
    }

    /// A simulation of the packing with law `L`, the paper's material (with
    /// `surface_energy` for JKR), dt 1e-8 and skin 2.5e-6 m (`DEM_SKIN` sets another, m),
    /// closed box, at rest.
    pub fn simulation<L: ContactLaw>(&self, surface_energy: f64) -> Simulation<L> {
        self.simulation_of(Material { surface_energy, ..Material::paper() })
    }

    /// The same with material `m` (its rolling coefficient against the walls too).
    pub fn simulation_of<L: ContactLaw>(&self, m: Material) -> Simulation<L> {
        self.simulation_growing_to(m, self.radii.iter().copied().fold(0.0, f64::max))
    }

    /// The same, sized (cells, adhesive reach) for particles that will grow to `max_radius`.
    fn simulation_growing_to<L: ContactLaw>(&self, m: Material, max_radius: f64) -> Simulation<L> {
        let n = self.len();
        let particles = Particles::new(self.pos.clone(), self.radii.clone(), vec![0; n], &[m]).expect("valid radii");
        let wall = WallMaterial { rolling_friction: m.rolling_friction, ..WallMaterial::default() };
        let table = PairTable::new(&[m], &[wall; 6], MixingOptions::default(), |e| {
            L::damping_factors(e, DampingMapping::Paper)
        })
        .expect("valid material");
        let skin = std::env::var("DEM_SKIN").ok().and_then(|s| s.parse().ok()).unwrap_or(2.5e-6);
        let settings = Settings { dt: 1e-8, skin, max_radius };
        Simulation::new(particles, BoxWalls::closed(self.bounds), table, settings).expect("valid simulation")
    }
}

/// Runs `steps` steps under gravity without growth.
pub fn settle<L: ContactLaw>(sim: &mut Simulation<L>, steps: usize) {
    let g = Gravity::earth();
    for _ in 0..steps {
        sim.step(&g, &mut NoGrowth);
    }
}

/// Runs `steps` steps without gravity or growth: a tiled or cut packing then stays as it
/// is (under gravity its copies would settle onto each other and rebuild the lists often,
/// which is not the cost of a packing at rest).
pub fn hold<L: ContactLaw>(sim: &mut Simulation<L>, steps: usize) {
    for _ in 0..steps {
        sim.step(&NoGravity, &mut NoGrowth);
    }
}

/// The GP1 anchor (`gp1_init`: seeds at 1/100 of the final size) with the paper's growth
/// law towards d = 25 um, time constant `time_constant`, gravity on.
pub fn growth<L: ContactLaw>(time_constant: f64) -> Option<(Simulation<L>, ExponentialGrowth)> {
    let seeds = Packing::anchor("gp1_init")?.sorted();
    let target: Vec<f64> = seeds.radii.iter().map(|r| r * 100.0).collect();
    let r_final = target.iter().copied().fold(0.0, f64::max);
    let sim = seeds.simulation_growing_to::<L>(Material { surface_energy: 0.0, ..Material::paper() }, r_final);
    let growth = ExponentialGrowth::new(target, 0.01, time_constant, 0.0);
    Some((sim, growth))
}
