//! The TOML case: every field, its unit (SI throughout) and its default. Parsed with serde
//! and `deny_unknown_fields`, so a misspelt key is an error, never silently ignored.
//! README.md documents the same fields for users.

use crate::material::{DampingMapping, Material, WallMaterial};
use crate::protocol::{Quiescence, RetimeTrigger};
use serde::{Deserialize, Serialize};

/// A complete case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Name of the run (default: the file name).
    #[serde(default)]
    pub name: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// Seed of the random placement.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// The particle material.
    pub material: Material,
    /// Number and sizes of the particles, or a file with their initial state.
    pub particles: ParticlesSpec,
    /// The box.
    pub container: ContainerSpec,
    /// The contact law.
    pub contact: ContactSpec,
    /// Effects switched on or off.
    #[serde(default)]
    pub effects: EffectsSpec,
    /// The time step.
    pub time: TimeSpec,
    /// Neighbour search.
    #[serde(default)]
    pub neighbor: NeighborSpec,
    /// The packing protocol.
    pub protocol: ProtocolSpec,
    /// What is written.
    #[serde(default)]
    pub output: OutputSpec,
}

fn default_seed() -> u64 {
    1
}

/// Particles: either generated (`count` with `radius`, `diameter` or `distribution`) or
/// read (`initial_state`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticlesSpec {
    /// Number of particles to generate.
    #[serde(default)]
    pub count: Option<usize>,
    /// Radius of every particle, m.
    #[serde(default)]
    pub radius: Option<f64>,
    /// Diameter of every particle, m (alternative to `radius`).
    #[serde(default)]
    pub diameter: Option<f64>,
    /// A size distribution (alternative to `radius`).
    #[serde(default)]
    pub distribution: Option<SizeDistribution>,
    /// A file with the initial state: CSV `x,y,z,r[,vx,vy,vz]` or a LAMMPS data file
    /// (`.data`, atom style sphere); relative to the case file.
    #[serde(default)]
    pub initial_state: Option<String>,
    /// Largest overlap accepted in an initial state, as a fraction of the smaller radius
    /// (particle-particle) or of the radius (particle-wall). Larger overlaps store elastic
    /// energy that launches particles on the first step, so such states are refused.
    #[serde(default = "default_max_initial_overlap")]
    pub max_initial_overlap: f64,
}

fn default_max_initial_overlap() -> f64 {
    0.01
}

/// Distribution of particle radii.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum SizeDistribution {
    /// Radii uniform in [min_radius, max_radius].
    Uniform {
        /// Smallest radius, m.
        min_radius: f64,
        /// Largest radius, m.
        max_radius: f64,
    },
    /// Log-normal radii with the given median and geometric standard deviation, cut to
    /// [min_radius, max_radius].
    Lognormal {
        /// Median radius, m.
        median_radius: f64,
        /// Geometric standard deviation (> 1).
        geometric_std: f64,
        /// Smallest radius kept, m.
        min_radius: f64,
        /// Largest radius kept, m.
        max_radius: f64,
    },
    /// A sieve analysis: size classes `[smallest diameter, largest diameter, mass fraction]`
    /// (m, m, fractions summing to 1), as powder suppliers give them. Each particle falls in
    /// a class with its share by number (the mass fraction over the class's mean particle
    /// volume), its diameter uniform within the class.
    Sieve {
        /// `[d_min, d_max, mass fraction]` per class, in increasing sizes, not overlapping.
        classes: Vec<[f64; 3]>,
    },
}

/// The container: an axis-aligned box with six walls (the default), a vertical cylinder
/// (side wall, floor, optional lid) or a closed triangle mesh read from STL.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContainerSpec {
    /// `box` (default), `cylinder` or `mesh`.
    #[serde(default)]
    pub shape: ShapeKind,
    /// Box: edge lengths L, W, H (x, y, z), m.
    #[serde(default)]
    pub size: Option<[f64; 3]>,
    /// Box: lower corner, m. Mesh: added to every vertex (after `mesh_scale`), m.
    #[serde(default)]
    pub origin: [f64; 3],
    /// Take the height from the final plate position of this result file (a GP box from
    /// its FF run); relative to the case file. Overrides `size[2]` (a cylinder: `height`).
    #[serde(default)]
    pub height_from: Option<String>,
    /// Cylinder: x and y of the axis, m (default 0, 0).
    #[serde(default)]
    pub center: Option<[f64; 2]>,
    /// Cylinder: the axis, `z` (the only one: gravity and the plate act along z).
    #[serde(default)]
    pub axis: Option<String>,
    /// Cylinder: inner radius, m.
    #[serde(default)]
    pub radius: Option<f64>,
    /// Cylinder: height of the floor, m (default 0).
    #[serde(default)]
    pub floor: Option<f64>,
    /// Cylinder: height from the floor to the lid (or the rim), m.
    #[serde(default)]
    pub height: Option<f64>,
    /// Cylinder: whether it has a lid, the plate FF compresses with (default true).
    #[serde(default)]
    pub lid: Option<bool>,
    /// Mesh: the STL file (binary or ASCII), relative to the case file; a closed surface
    /// with outward normals, the particles inside.
    #[serde(default)]
    pub mesh: Option<String>,
    /// Mesh: factor from the file's units to metres (default 1; an STL in mm: 1e-3).
    #[serde(default)]
    pub mesh_scale: Option<f64>,
    /// Friction coefficient of every wall (unless set per face).
    #[serde(default)]
    pub wall_friction: f64,
    /// Rolling-resistance coefficient of every wall (unless set per face; needs
    /// `contact.rolling`).
    #[serde(default)]
    pub wall_rolling_friction: f64,
    /// Per-face wall materials; a face not given gets `wall_friction` and the particle's
    /// elastic constants.
    #[serde(default)]
    pub faces: FacesSpec,
}

/// Optional per-face wall materials.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FacesSpec {
    /// Face x = origin.x.
    pub x_min: Option<WallMaterial>,
    /// Face x = origin.x + L.
    pub x_max: Option<WallMaterial>,
    /// Face y = origin.y.
    pub y_min: Option<WallMaterial>,
    /// Face y = origin.y + W.
    pub y_max: Option<WallMaterial>,
    /// The floor, z = origin.z.
    pub floor: Option<WallMaterial>,
    /// The top plate (a cylinder's lid).
    pub top: Option<WallMaterial>,
    /// The side wall of a cylinder, or the whole of a mesh.
    pub side: Option<WallMaterial>,
}

/// The kind of container.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    /// An axis-aligned box, six walls.
    #[default]
    Box,
    /// A vertical cylinder: side wall, floor, optional lid.
    Cylinder,
    /// A closed triangle mesh.
    Mesh,
}

/// Which contact law.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LawKind {
    /// Linear spring-dashpot (paper eq 4-7).
    Linear,
    /// Hertz-Mindlin (eq 8-9).
    Hertz,
    /// Hertz-Mindlin + JKR (eq 10).
    Jkr,
}

/// The contact law and its options.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// `linear`, `hertz` or `jkr`.
    pub law: LawKind,
    /// `paper` (the paper's closed forms) or `restitution_exact`.
    #[serde(default)]
    pub damping: DampingMapping,
    /// Characteristic impact velocity of the linear law's stiffness (eq 6), m/s.
    #[serde(default = "default_impact_velocity")]
    pub impact_velocity: f64,
    /// Linear law: tangential over normal stiffness.
    #[serde(default = "one")]
    pub kt_ratio: f64,
    /// Linear law: tangential over normal damping.
    #[serde(default = "one")]
    pub ct_ratio: f64,
    /// Rolling resistance: `none`, `cdt` or `epsd2`, with the coefficients
    /// `material.rolling_friction` and `container.faces.*.rolling_friction`.
    #[serde(default)]
    pub rolling: RollingKind,
}

/// Which rolling-resistance model (LIGGGHTS's `rolling_friction`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RollingKind {
    /// No rolling resistance (the paper's laws).
    #[default]
    None,
    /// Constant directional torque, mu_r R* F_n against the rolling.
    Cdt,
    /// Elastic-plastic rolling spring k_t R*^2, capped at mu_r R* F_n.
    Epsd2,
}

impl RollingKind {
    /// The name a case gives it.
    pub fn name(self) -> &'static str {
        match self {
            RollingKind::None => "none",
            RollingKind::Cdt => "cdt",
            RollingKind::Epsd2 => "epsd2",
        }
    }
}

fn default_impact_velocity() -> f64 {
    0.1
}
fn one() -> f64 {
    1.0
}

/// Effects a case switches on or off; what is off is compiled out of the step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EffectsSpec {
    /// Gravity on.
    pub gravity: bool,
    /// Gravitational acceleration, m/s2.
    pub gravity_acceleration: [f64; 3],
    /// Tangential forces (friction) on; off gives frictionless contacts and no rotation.
    pub friction: bool,
    /// Adhesion on (JKR law only; off turns `jkr` into `hertz`).
    pub adhesion: bool,
}

impl Default for EffectsSpec {
    fn default() -> Self {
        EffectsSpec { gravity: true, gravity_acceleration: [0.0, 0.0, -9.81], friction: true, adhesion: true }
    }
}

/// The time step: `step` or `rayleigh_fraction`, exactly one; under `policy = "contacts"`
/// that is the largest step, and the contacts set the step below it (see
/// [`crate::step_policy`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Time step, s.
    #[serde(default)]
    pub step: Option<f64>,
    /// Time step as a fraction of the Rayleigh step of the smallest particle (eq 11).
    #[serde(default)]
    pub rayleigh_fraction: Option<f64>,
    /// Allow a step beyond the Rayleigh step (otherwise refused).
    #[serde(default)]
    pub allow_beyond_critical: bool,
    /// `fixed` (the step throughout) or `contacts` (the step the contacts call for).
    #[serde(default)]
    pub policy: StepPolicyKind,
    /// Contacts policy: omega dt of the stiffest contact (default 0.4).
    #[serde(default)]
    pub stability: Option<f64>,
    /// Contacts policy: fewest steps a collision spans (default 20).
    #[serde(default)]
    pub steps_per_collision: Option<f64>,
    /// Contacts policy: steps between updates of the step (default 25).
    #[serde(default)]
    pub update_interval: Option<u64>,
    /// Contacts policy: smallest step accepted, s (default 1e-3 of the largest).
    #[serde(default)]
    pub min_step: Option<f64>,
}

/// How the time step is chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepPolicyKind {
    /// The given step throughout (GP's `adaptive_step` may scale it while growing).
    #[default]
    Fixed,
    /// The step the contacts call for, at most the given one.
    Contacts,
}

/// GP's staged growth: the size ratio grows linearly at the rate of the bed's stage, judged
/// by its touching contacts per particle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StagedGrowthSpec {
    /// d(r / r_final)/dt while the bed is dilute, 1/s.
    pub dilute_rate: f64,
    /// ... while contacts form, 1/s.
    pub forming_rate: f64,
    /// ... once it is jammed, 1/s.
    pub jammed_rate: f64,
    /// Touching contacts per particle from which the bed is forming (default 0.5).
    #[serde(default = "default_forming_from")]
    pub forming_from: f64,
    /// Touching contacts per particle from which it is jammed (default 4).
    #[serde(default = "default_jammed_from")]
    pub jammed_from: f64,
    /// Steps between two looks at the bed (default 25).
    #[serde(default = "default_control_interval")]
    pub control_interval: u64,
}

/// One of GP's eq 12 retimes: from the state given (one of `from_contacts`, `from_overlap`)
/// on, eq 12 goes on with this time constant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RetimeSpec {
    /// Eq 12's T from then on, s.
    pub time_constant: f64,
    /// Once the bed has this many touching contacts per particle.
    #[serde(default)]
    pub from_contacts: Option<f64>,
    /// Once the box squeezes the bed: the pairs' overlaps over the sums of their radii,
    /// summed and divided by the number of particles, reach this (a bed of Z contacts per
    /// particle each overlapping by e of the sum: Z e / 2).
    #[serde(default)]
    pub from_overlap: Option<f64>,
}

impl RetimeSpec {
    /// The state it waits for; None unless exactly one of `from_contacts`, `from_overlap`.
    pub fn trigger(&self) -> Option<RetimeTrigger> {
        match (self.from_contacts, self.from_overlap) {
            (Some(z), None) => Some(RetimeTrigger::Contacts(z)),
            (None, Some(o)) => Some(RetimeTrigger::Overlap(o)),
            _ => None,
        }
    }
}

fn default_forming_from() -> f64 {
    0.5
}
fn default_jammed_from() -> f64 {
    4.0
}
fn default_control_interval() -> u64 {
    25
}

/// Neighbour search.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NeighborSpec {
    /// Skin, m (default `skin_factor` x the largest diameter).
    #[serde(default)]
    pub skin: Option<f64>,
    /// Skin as a fraction of the largest diameter.
    #[serde(default = "default_skin_factor")]
    pub skin_factor: f64,
}

fn default_skin_factor() -> f64 {
    0.1
}

impl Default for NeighborSpec {
    fn default() -> Self {
        NeighborSpec { skin: None, skin_factor: default_skin_factor() }
    }
}

/// The packing protocol.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum ProtocolSpec {
    /// FF: generate, settle, compress with the top plate, relax.
    FreeFall {
        /// End of the run, s.
        t_end: f64,
        /// Plate velocity, m/s (negative: down).
        #[serde(default = "default_plate_velocity")]
        plate_velocity: f64,
        /// Final over settled bed height (default 0.943; not with `compress_to`).
        #[serde(default)]
        compaction_ratio: Option<f64>,
        /// Where the compression ends instead: a height, a porosity or a pressure held.
        #[serde(default)]
        compress_to: Option<CompressToSpec>,
        /// Gap above the bed where the plate starts, m (default 0.05 largest diameter).
        #[serde(default)]
        plate_gap: Option<f64>,
        /// Relax ends at quiescence (true) or runs to t_end (false).
        #[serde(default = "yes")]
        relax_until_quiescent: bool,
        /// Height of the region the particles are generated in, m (default: the box).
        #[serde(default)]
        fill_height: Option<f64>,
        /// Quiescence criterion.
        #[serde(default)]
        quiescence: Quiescence,
    },
    /// GP: seed small particles in the final box and grow them (GP1: gravity during
    /// growth; GP2: not).
    GrowInPlace {
        /// End of the run, s.
        t_end: f64,
        /// Initial over final radius.
        #[serde(default = "default_xi")]
        xi: f64,
        /// Growth time constant T of eq 12, s (the paper's snapshots fit 8 ms; its text
        /// reads xi tau = 1 ms). Not with `staged_growth`.
        #[serde(default)]
        growth_time_constant: Option<f64>,
        /// The staged schedule instead of eq 12.
        #[serde(default)]
        staged_growth: Option<StagedGrowthSpec>,
        /// Eq 12's time constant changed as the bed forms, in order (with
        /// `growth_time_constant`).
        #[serde(default)]
        growth_retimes: Vec<RetimeSpec>,
        /// Gravity during growth (GP1) or only after it (GP2).
        #[serde(default = "yes")]
        gravity_during_growth: bool,
        /// GP1: gravity during growth is this many times the case's. With the growth time
        /// constant divided by k, k^2 runs the paper's growth in 1/k of its time: hard
        /// spheres under gravity then move along the same paths, k times faster (the
        /// Froude number T sqrt(g / d) is the paper's). Default 1.
        #[serde(default = "one")]
        growth_gravity_scale: f64,
        /// Scale dt with the particle size during growth (keeps dt / Rayleigh step fixed).
        #[serde(default = "yes")]
        adaptive_step: bool,
        /// Quiescence criterion.
        #[serde(default)]
        quiescence: Quiescence,
    },
    /// A free run: the particles as placed or given (`particles.initial_state` with
    /// velocities) move in the closed box until `t_end`, or until quiescent. Impacts,
    /// rebounds, a bed left to settle.
    Run {
        /// End of the run, s.
        t_end: f64,
        /// End at quiescence too (default: at t_end only).
        #[serde(default)]
        until_quiescent: bool,
        /// Quiescence criterion (with `until_quiescent`).
        #[serde(default)]
        quiescence: Quiescence,
    },
}

impl ProtocolSpec {
    /// End of the run, s, whatever the protocol.
    pub fn t_end(&self) -> f64 {
        match *self {
            ProtocolSpec::FreeFall { t_end, .. }
            | ProtocolSpec::GrowInPlace { t_end, .. }
            | ProtocolSpec::Run { t_end, .. } => t_end,
        }
    }
}

fn default_plate_velocity() -> f64 {
    -2e-3
}
/// The compaction ratio when a case gives no target.
pub const DEFAULT_COMPACTION: f64 = 0.943;

/// `protocol.compress_to`: exactly one of `height`, `porosity`, `pressure` (with the
/// servo's `gain`, `max_velocity` and `tolerance`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct CompressToSpec {
    /// The plate stops at this height, m.
    pub height: Option<f64>,
    /// The plate stops where the bed's porosity is this.
    pub porosity: Option<f64>,
    /// A servo holds this pressure on the plate, Pa.
    pub pressure: Option<f64>,
    /// Servo gain on the relative pressure error (default 1: full speed until the plate
    /// bears the target, in proportion within it).
    pub gain: Option<f64>,
    /// Servo's largest plate speed, m/s (default: the speed of `plate_velocity`).
    pub max_velocity: Option<f64>,
    /// Servo: the pressure is held within this fraction of its target (default 0.02).
    pub tolerance: Option<f64>,
}
fn default_xi() -> f64 {
    0.01
}
fn yes() -> bool {
    true
}

/// What is written to the result.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Simulated time between snapshots, s (absent: the final state only).
    pub snapshot_interval: Option<f64>,
    /// Simulated time between time-series samples, s.
    pub sample_interval: f64,
    /// Simulated time between checkpoints (`OUT.h5.checkpoint`), s; absent: only
    /// when the run is interrupted.
    pub checkpoint_interval: Option<f64>,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec { snapshot_interval: None, sample_interval: 1e-4, checkpoint_interval: None }
    }
}
