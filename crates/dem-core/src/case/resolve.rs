//! From a parsed [`Case`] to the resolved quantities a run needs (sizes, box, time step,
//! effects), with every check that can be made before the run, and the derived figures
//! `dem check` prints.

use super::LoadedCase;
use super::schema::{
    Case, CompressToSpec, DEFAULT_COMPACTION, LawKind, OutputSpec, ProtocolSpec, RollingKind, SizeDistribution,
    StepPolicyKind,
};
use crate::container::Shape;
use crate::effects::Gravity;
use crate::error::{DemError, Result, require_positive};
use crate::material::{DampingMapping, Material, MixingOptions, WallMaterial, effective_modulus};
use crate::math::{Aabb, Vec3};
use crate::protocol::packing_limit::{random_close_packing, solid_fraction};
use crate::protocol::{
    CompressionTarget, FreeFallParams, FreeRunParams, GrowInPlaceParams, GrowthSchedule, MAX_RETIMES, MAX_RSA_FILL,
    Retime, RetimeTrigger,
};
use crate::step_policy::{ContactStep, StepPolicy};
use crate::timestep::{hertz_contact_duration, linear_contact_duration, rayleigh_time_step};
use rand::{RngExt, SeedableRng, rngs::StdRng};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Particles given by a file.
#[derive(Clone, Debug, PartialEq)]
pub struct GivenState {
    /// Positions, m.
    pub positions: Vec<Vec3>,
    /// Velocities, m/s, if the file has them.
    pub velocities: Option<Vec<Vec3>>,
}

/// Everything a run needs, resolved and checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Resolved {
    /// Run name.
    pub name: String,
    /// The contact law actually used (JKR without adhesion is Hertz).
    pub law: LawKind,
    /// Friction on.
    pub friction: bool,
    /// The rolling-resistance model (`None` unless the case names one).
    pub rolling: RollingKind,
    /// Gravity, if on.
    pub gravity: Option<Gravity>,
    /// Particle material.
    pub material: Material,
    /// Wall materials, faces -x, +x, -y, +y, floor, top.
    pub walls: [WallMaterial; 6],
    /// Options entering the pair constants.
    pub mixing: MixingOptions,
    /// Damping mapping.
    pub damping: DampingMapping,
    /// The container (a cylinder's or mesh's: its bounding box).
    pub bounds: Aabb,
    /// Which faces of the box are walls.
    pub active: [bool; 6],
    /// The side wall of a container that is not a plain box.
    pub shape: Option<crate::container::Shape>,
    /// Material of the side wall.
    pub side_wall: Option<WallMaterial>,
    /// Final radius of every particle, m.
    pub radii: Vec<f64>,
    /// Positions (and velocities) from a file; None: generated at random.
    pub given: Option<GivenState>,
    /// Time step, s (under the contact policy, the largest).
    pub dt: f64,
    /// How the step is chosen.
    pub step_policy: StepPolicy,
    /// Rayleigh step of the smallest final particle, s.
    pub rayleigh_dt: f64,
    /// Neighbour skin, m.
    pub skin: f64,
    /// The protocol.
    pub protocol: ProtocolSpec,
    /// Seed.
    pub seed: u64,
    /// Simulated time between snapshots, s (for the output estimate).
    pub snapshot_interval: Option<f64>,
    /// Simulated time between time-series samples, s (for the memory estimate).
    pub sample_interval: f64,
}

/// Positions, radii and (optional) velocities read from an initial-state file.
pub type StateFile = (Vec<Vec3>, Vec<f64>, Option<Vec<Vec3>>);
/// Reads an initial-state file (CSV or LAMMPS data).
pub type StateReader = fn(&std::path::Path) -> Result<StateFile>;
/// Reads the final plate height of a result file, m.
pub type HeightReader = fn(&std::path::Path) -> Result<f64>;
/// The memory available to the run, bytes (None: unknown).
pub type MemoryReader = fn() -> Option<f64>;

/// File readers the resolution may need (provided by the I/O layer).
#[derive(Clone, Copy)]
pub struct Readers {
    /// Initial states.
    pub state: StateReader,
    /// Heights of earlier runs.
    pub height: HeightReader,
    /// The machine's memory.
    pub memory: MemoryReader,
}

impl Readers {
    /// The file readers of [`crate::io`]: `.csv` files as CSV, any other initial state as
    /// a LAMMPS data file; heights from the final state of a result file.
    pub fn files() -> Self {
        fn state(p: &std::path::Path) -> Result<StateFile> {
            let is_csv = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
            let s = if is_csv { crate::io::read_csv(p) } else { crate::io::read_lammps_data(p) };
            let s = s.map_err(|e| DemError::Io(e.to_string()))?;
            Ok((s.positions, s.radii, s.velocities))
        }
        fn height(p: &std::path::Path) -> Result<f64> {
            let f = crate::io::ResultFile::open(p).map_err(|e| DemError::Io(e.to_string()))?;
            match f.final_state().map_err(|e| DemError::Io(e.to_string()))? {
                Some(s) => Ok(s.bounds.hi.z),
                None => Err(DemError::invalid(p.display().to_string(), "the run has no final state (unfinished?)")),
            }
        }
        Readers { state, height, memory: super::memory::available_bytes }
    }

    /// Readers that refuse every file (for cases that read none).
    pub fn none() -> Self {
        fn state(p: &std::path::Path) -> Result<StateFile> {
            Err(DemError::invalid(p.display().to_string(), "no initial-state reader in this build"))
        }
        fn height(p: &std::path::Path) -> Result<f64> {
            Err(DemError::invalid(p.display().to_string(), "no result-file reader in this build"))
        }
        Readers { state, height, memory: super::memory::available_bytes }
    }
}

impl Resolved {
    /// Resolves `lc`, reading files with `readers`.
    pub fn new(lc: &LoadedCase, readers: &Readers) -> Result<Self> {
        let case: &Case = &lc.case;
        case.material.validate("material")?;
        let e = &case.effects;
        let law = match (case.contact.law, e.adhesion) {
            (LawKind::Jkr, false) => LawKind::Hertz,
            (l, _) => l,
        };
        if law == LawKind::Jkr && case.material.surface_energy <= 0.0 {
            return Err(DemError::invalid(
                "material.surface_energy",
                "contact.law = \"jkr\" needs a surface energy > 0",
            ));
        }
        let gravity = if e.gravity {
            let g = Vec3::from(e.gravity_acceleration);
            if !g.iter().all(|c| c.is_finite()) {
                return Err(DemError::invalid("effects.gravity_acceleration", "must be finite"));
            }
            Some(Gravity(g))
        } else {
            None
        };
        // Container.
        let container = super::container::resolve_container(&case.container, &lc.dir, readers.height)?;
        let (bounds, walls, shape) = (container.bounds, container.faces, container.shape.as_ref());
        check_rolling(case, &walls)?;
        let size = bounds.size();
        // What the particles may fill: the box, or the part of it inside the side wall.
        let domain_volume = |region: &Aabb| shape.map_or(region.volume(), |s| s.volume(region));
        // Particles.
        let p = &case.particles;
        let mut rng = StdRng::seed_from_u64(case.seed);
        let available = (readers.memory)();
        let (radii, given) = if let Some(file) = &p.initial_state {
            if p.count.is_some() || p.radius.is_some() || p.diameter.is_some() || p.distribution.is_some() {
                return Err(DemError::invalid(
                    "particles",
                    "give either initial_state or count with radius/diameter/distribution, not both",
                ));
            }
            let (pos, r, vel) = (readers.state)(&lc.dir.join(file))
                .map_err(|err| DemError::invalid("particles.initial_state", err.to_string()))?;
            crate::error::require_non_negative("particles.max_initial_overlap", p.max_initial_overlap)?;
            check_initial_overlaps(&pos, &r, &bounds, container.shape.as_ref(), p.max_initial_overlap)?;
            // A GP state file holds the seeds: their final size is 1/xi times theirs.
            let scale = match case.protocol {
                ProtocolSpec::GrowInPlace { xi, .. } if xi > 0.0 => 1.0 / xi,
                _ => 1.0,
            };
            (r.iter().map(|r| r * scale).collect(), Some(GivenState { positions: pos, velocities: vel }))
        } else {
            let n =
                p.count.ok_or_else(|| DemError::invalid("particles.count", "is missing (or give initial_state)"))?;
            if n == 0 {
                return Err(DemError::invalid("particles.count", "must be at least 1"));
            }
            if n > MAX_PARTICLES {
                return Err(DemError::invalid(
                    "particles.count",
                    format!("{n} particles are more than this build runs ({MAX_PARTICLES}, about 24 GB of state)"),
                ));
            }
            // Before the radii are made: a case that does not fit fails here, not when killed.
            super::memory::refuse_beyond_memory("particles.count", n, 0.0, available)?;
            let radii = match (p.radius, p.diameter, &p.distribution) {
                (Some(r), None, None) => {
                    require_positive("particles.radius", r)?;
                    vec![r; n]
                }
                (None, Some(d), None) => {
                    require_positive("particles.diameter", d)?;
                    vec![0.5 * d; n]
                }
                (None, None, Some(dist)) => sample_sizes(dist, n, &mut rng)?,
                (None, None, None) => {
                    return Err(DemError::invalid("particles", "give radius, diameter or distribution"));
                }
                _ => return Err(DemError::invalid("particles", "give only one of radius, diameter, distribution")),
            };
            (radii, None)
        };
        if radii.is_empty() {
            return Err(DemError::invalid("particles", "no particles"));
        }
        let r_min = radii.iter().copied().fold(f64::INFINITY, f64::min);
        let r_max = radii.iter().copied().fold(0.0, f64::max);
        // Time step.
        let rayleigh_dt = rayleigh_time_step(r_min, &case.material);
        let t = &case.time;
        let dt = match (t.step, t.rayleigh_fraction) {
            (Some(dt), None) => {
                require_positive("time.step", dt)?;
                dt
            }
            (None, Some(f)) => {
                require_positive("time.rayleigh_fraction", f)?;
                f * rayleigh_dt
            }
            _ => return Err(DemError::invalid("time", "give exactly one of step and rayleigh_fraction")),
        };
        if dt > rayleigh_dt && !t.allow_beyond_critical {
            return Err(DemError::invalid(
                "time.step",
                format!(
                    "{dt:e} s is {:.2} times the Rayleigh step {rayleigh_dt:e} s of the smallest particle: contacts \
                     would be unstable; lower it, or set time.allow_beyond_critical = true",
                    dt / rayleigh_dt
                ),
            ));
        }
        let step_policy = match t.policy {
            StepPolicyKind::Fixed => {
                for (name, given) in [
                    ("stability", t.stability.is_some()),
                    ("steps_per_collision", t.steps_per_collision.is_some()),
                    ("update_interval", t.update_interval.is_some()),
                    ("min_step", t.min_step.is_some()),
                ] {
                    if given {
                        return Err(DemError::invalid(
                            format!("time.{name}"),
                            "is a setting of the contact step policy: set time.policy = \"contacts\" or remove it",
                        ));
                    }
                }
                StepPolicy::Fixed
            }
            StepPolicyKind::Contacts => {
                let c = ContactStep {
                    max_step: dt,
                    stability: t.stability.unwrap_or(0.4),
                    steps_per_collision: t.steps_per_collision.unwrap_or(20.0),
                    interval: t.update_interval.unwrap_or(25),
                    min_step: t.min_step.unwrap_or(1e-3 * dt),
                };
                c.validate()?;
                StepPolicy::Contacts(c)
            }
        };
        let skin = match case.neighbor.skin {
            Some(s) => {
                require_positive("neighbor.skin", s)?;
                s
            }
            None => {
                require_positive("neighbor.skin_factor", case.neighbor.skin_factor)?;
                case.neighbor.skin_factor * 2.0 * r_max
            }
        };
        if skin > MAX_SKIN_DIAMETERS * 2.0 * r_max {
            let field = if case.neighbor.skin.is_some() { "neighbor.skin" } else { "neighbor.skin_factor" };
            return Err(DemError::invalid(
                field,
                format!(
                    "a skin of {skin:e} m is more than {MAX_SKIN_DIAMETERS} particle diameters: each particle would \
                     list hundreds of neighbours and every step evaluate them; the skin only has to cover what \
                     particles move between rebuilds (0.1-0.5 d is usual)"
                ),
            ));
        }
        let t_end = case.protocol.t_end();
        refuse_absurd_output(&case.output, dt, radii.len(), t_end)?;
        // The whole run's peak, blamed on what takes the most: the particles or the samples.
        let samples = samples(t_end, case.output.sample_interval);
        let field =
            if samples * super::memory::BYTES_PER_SAMPLE > radii.len() as f64 * super::memory::BYTES_PER_PARTICLE {
                "output.sample_interval"
            } else if given.is_some() {
                "particles.initial_state"
            } else {
                "particles.count"
            };
        super::memory::refuse_beyond_memory(field, radii.len(), samples, available)?;
        // Protocol.
        let protocol = case.protocol.clone();
        let solid: f64 = radii.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum();
        if let Some(p) = protocol.free_fall_params(gravity, r_max, step_policy)? {
            p.validate()?;
            if let Some(CompressionTarget::Height(h)) = p.target
                && !(h > bounds.lo.z && h <= bounds.hi.z)
            {
                return Err(DemError::invalid(
                    "protocol.compress_to.height",
                    format!(
                        "must lie above the floor ({:e} m) and at most at the container's top ({:e} m), got {h:e}",
                        bounds.lo.z, bounds.hi.z
                    ),
                ));
            }
        }
        if let Some(p) = protocol.grow_in_place_params(gravity, step_policy)? {
            p.validate()?;
        }
        if let Some(p) = protocol.free_run_params(gravity, step_policy) {
            p.validate()?;
        }
        if let Some(s) = shape {
            refuse_narrow(s, &bounds, r_max)?;
            if matches!(protocol, ProtocolSpec::FreeFall { .. }) && !container.active[crate::walls::TOP] {
                return Err(match s {
                    Shape::Cylinder(_) => DemError::invalid(
                        "container.lid",
                        "free_fall compresses the bed with the lid: set lid = true (or use grow_in_place or run)",
                    ),
                    Shape::Mesh(_) => DemError::invalid(
                        "container.shape",
                        "free_fall compresses the bed with a plate, and a mesh has none: use grow_in_place or run",
                    ),
                });
            }
        }
        match protocol {
            ProtocolSpec::FreeFall { fill_height, .. } => {
                if let Some(h) = fill_height {
                    require_positive("protocol.fill_height", h)?;
                }
                let region = match shape {
                    None => fill_height.unwrap_or(size.z).min(size.z) * size.x * size.y,
                    Some(_) => {
                        let mut region = bounds;
                        region.hi.z = fill_height.map_or(region.hi.z, |h| (region.lo.z + h).min(region.hi.z));
                        domain_volume(&region)
                    }
                };
                if given.is_none() {
                    refuse_unplaceable(
                        radii.len(),
                        solid / region,
                        "the generation region",
                        "a taller container or fill_height",
                    )?;
                }
            }
            ProtocolSpec::GrowInPlace { .. } => refuse_overfull(&radii, domain_volume(&bounds))?,
            ProtocolSpec::Run { .. } => {
                if given.is_none() {
                    refuse_unplaceable(
                        radii.len(),
                        solid / domain_volume(&bounds),
                        "the box",
                        "a larger box or an initial_state",
                    )?;
                }
            }
        }
        if let Some(g) = &given
            && g.positions.len() != radii.len()
        {
            return Err(DemError::invalid("particles.initial_state", "positions and radii differ in number"));
        }
        let mixing = MixingOptions {
            impact_velocity: case.contact.impact_velocity,
            kt_ratio: case.contact.kt_ratio,
            ct_ratio: case.contact.ct_ratio,
        };
        Ok(Resolved {
            name: case.name.clone().unwrap_or_else(|| "case".into()),
            law,
            friction: e.friction,
            rolling: case.contact.rolling,
            gravity,
            material: case.material,
            walls,
            mixing,
            damping: case.contact.damping,
            bounds,
            active: container.active,
            shape: container.shape.clone(),
            side_wall: container.side,
            radii,
            given,
            dt,
            step_policy,
            rayleigh_dt,
            skin,
            protocol,
            seed: case.seed,
            snapshot_interval: case.output.snapshot_interval,
            sample_interval: case.output.sample_interval,
        })
    }

    /// The container's kind and dimensions.
    pub fn container_info(&self) -> crate::container::ContainerInfo {
        match &self.shape {
            None => crate::container::ContainerInfo::of_box(&self.bounds),
            Some(s) => s.describe(&self.bounds),
        }
    }

    /// The effects switched on, by name.
    pub fn effects(&self) -> Vec<String> {
        let mut v = Vec::new();
        if self.gravity.is_some() {
            v.push("gravity".to_string());
        }
        if self.friction {
            v.push("friction".into());
        }
        if self.rolling != RollingKind::None {
            v.push(format!("rolling_resistance ({})", self.rolling.name()));
        }
        if self.law == LawKind::Jkr {
            v.push("adhesion".into());
        }
        if self.material.restitution < 1.0 {
            v.push("damping".into());
        }
        match self.protocol {
            ProtocolSpec::FreeFall { .. } => v.push("moving_plate".into()),
            ProtocolSpec::Run { .. } => {}
            ProtocolSpec::GrowInPlace { gravity_during_growth, .. } => {
                v.push("growth".into());
                if !gravity_during_growth && self.gravity.is_some() {
                    v.push("gravity_after_growth".into());
                }
            }
        }
        v
    }

    /// The figures `dem check` reports.
    pub fn check_report(&self) -> CheckReport {
        let m = &self.material;
        let r_max = self.radii.iter().copied().fold(0.0, f64::max);
        let mass = m.density * 4.0 / 3.0 * PI * r_max.powi(3);
        let (r_eff, m_eff) = (r_max / 2.0, mass / 2.0);
        let es = effective_modulus(m.youngs_modulus, m.poisson_ratio, m.youngs_modulus, m.poisson_ratio);
        let v = self.mixing.impact_velocity;
        let duration = match self.law {
            LawKind::Linear => {
                let p = crate::material::PairParams {
                    e_star: es,
                    g_star: 0.0,
                    restitution: m.restitution,
                    eta_n: 0.0,
                    eta_t: 0.0,
                    friction: 0.0,
                    rolling_friction: 0.0,
                    work_of_adhesion: 0.0,
                    impact_velocity: v,
                    kt_ratio: 1.0,
                    ct_ratio: 1.0,
                    sqrt_2e_star: 0.0,
                    sqrt_8g_star: 0.0,
                    jkr_c: 0.0,
                }
                .with_roots();
                let k = crate::contact::LinearSpring::stiffness(&p, r_eff, m_eff);
                let c = -2.0 * crate::material::beta(m.restitution) * (k * m_eff).sqrt();
                linear_contact_duration(k, c, m_eff)
            }
            _ => hertz_contact_duration(es, r_eff, m_eff, v),
        };
        let t_end = self.protocol.t_end();
        let protocol = match self.protocol {
            ProtocolSpec::FreeFall { .. } => "free_fall",
            ProtocolSpec::GrowInPlace { gravity_during_growth: true, .. } => {
                "grow_in_place (GP1: gravity during growth)"
            }
            ProtocolSpec::GrowInPlace { .. } => "grow_in_place (GP2: gravity after growth)",
            ProtocolSpec::Run { until_quiescent: true, .. } => "run (until quiescent or t_end)",
            ProtocolSpec::Run { .. } => "run (to t_end)",
        };
        let solid: f64 = self.radii.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum();
        CheckReport {
            name: self.name.clone(),
            n_particles: self.radii.len(),
            radius_min: self.radii.iter().copied().fold(f64::INFINITY, f64::min),
            radius_max: r_max,
            particle_mass: mass,
            rayleigh_dt: self.rayleigh_dt,
            dt: self.dt,
            dt_fraction: self.dt / self.rayleigh_dt,
            contact_duration: duration,
            contact_duration_velocity: v,
            steps_per_contact: duration / self.dt,
            expected_steps: (t_end / self.dt).ceil() as u64,
            particle_steps: (t_end / self.dt).ceil() * self.radii.len() as f64,
            snapshot_bytes: snapshot_bytes(self.snapshot_interval, self.radii.len(), t_end),
            memory_bytes: super::memory::peak_bytes(self.radii.len(), samples(t_end, self.sample_interval)),
            memory_available: super::memory::available_bytes(),
            t_end,
            contact_law: match self.rolling {
                RollingKind::None => format!("{:?}", self.law).to_lowercase(),
                r => format!("{:?}+{}", self.law, r.name()).to_lowercase(),
            },
            damping: format!("{:?}", self.damping),
            effects: self.effects(),
            protocol: protocol.into(),
            container: [0, 1, 2].map(|k| self.bounds.size()[k]),
            container_info: self.container_info(),
            solid_fraction_final_box: solid
                / self.shape.as_ref().map_or(self.bounds.volume(), |s| s.volume(&self.bounds)),
            packing_limit: random_close_packing(&self.radii),
            skin: self.skin,
            step_policy: match self.step_policy {
                StepPolicy::Fixed => "fixed".into(),
                StepPolicy::Contacts(c) => format!(
                    "contacts: at most the step above, omega dt <= {} per contact, >= {} steps per collision, updated every {} steps",
                    c.stability, c.steps_per_collision, c.interval
                ),
            },
            growth: match self.protocol {
                ProtocolSpec::GrowInPlace {
                    growth_time_constant: Some(t),
                    xi,
                    growth_gravity_scale,
                    ref growth_retimes,
                    ..
                } => {
                    let g = if growth_gravity_scale != 1.0 {
                        format!(", gravity x {growth_gravity_scale} while growing")
                    } else {
                        String::new()
                    };
                    let c: String = growth_retimes
                        .iter()
                        .filter_map(|r| match r.trigger()? {
                            RetimeTrigger::Contacts(z) => {
                                Some(format!(", T = {:e} s from {z} contacts per particle", r.time_constant))
                            }
                            RetimeTrigger::Overlap(o) => Some(format!(
                                ", T = {:e} s once squeezed (overlap per particle {o} of the radii's sums)",
                                r.time_constant
                            )),
                        })
                        .collect();
                    let end = if c.is_empty() { "full size at" } else { "without its retimes full size at" };
                    Some(format!("eq 12 from xi = {xi}, T = {t:e} s ({end} {:.4e} s){g}{c}", t * (1.0 / xi).ln()))
                }
                ProtocolSpec::GrowInPlace { staged_growth: Some(s), xi, .. } => Some(format!(
                    "staged from xi = {xi}: df/dt {} / {} / {} 1/s while dilute / forming (from {} contacts per particle) / jammed (from {})",
                    s.dilute_rate, s.forming_rate, s.jammed_rate, s.forming_from, s.jammed_from
                )),
                _ => None,
            },
        }
    }
}

fn no_container_info() -> crate::container::ContainerInfo {
    crate::container::ContainerInfo::of_box(&Aabb::from_size(0.0, 0.0, 0.0))
}

/// Most particles a case may ask for.
pub const MAX_PARTICLES: usize = 20_000_000;

/// Refuses an initial state whose particles overlap each other or the walls by more than
/// Largest neighbour skin accepted, in particle diameters.
const MAX_SKIN_DIAMETERS: f64 = 4.0;

/// Refuses output intervals shorter than the time step: at most one record a step is
/// written, and an interval below a step's rounding never advances (a run that hangs).
fn refuse_absurd_output(o: &OutputSpec, dt: f64, n: usize, t_end: f64) -> Result<()> {
    for (field, v) in [
        ("output.sample_interval", Some(o.sample_interval)),
        ("output.snapshot_interval", o.snapshot_interval),
        ("output.checkpoint_interval", o.checkpoint_interval),
    ] {
        if let Some(v) = v {
            require_positive(field, v)?;
            if v < dt {
                return Err(DemError::invalid(
                    field,
                    format!("{v:e} s is shorter than the time step {dt:e} s: give at least one step"),
                ));
            }
        }
    }
    let bytes = snapshot_bytes(o.snapshot_interval, n, t_end);
    if bytes > MAX_SNAPSHOT_BYTES {
        return Err(DemError::invalid(
            "output.snapshot_interval",
            format!(
                "snapshots every {:e} s up to t_end {t_end} s would write ~{:.0} GiB; take fewer (a longer interval)",
                o.snapshot_interval.unwrap_or(t_end),
                bytes / (1u64 << 30) as f64
            ),
        ));
    }
    Ok(())
}

/// Refuses a random placement of `n` particles filling `fill` of `region`: without overlap it
/// jams near 0.38, and at most [`MAX_RSA_FILL`] is attempted.
fn refuse_unplaceable(n: usize, fill: f64, region: &str, remedy: &str) -> Result<()> {
    if fill > MAX_RSA_FILL {
        return Err(DemError::invalid(
            "particles.count",
            format!(
                "{n} particles fill {fill:.3} of {region}; random placement without overlap jams near 0.38 and at \
                 most {MAX_RSA_FILL} is attempted: use {remedy}"
            ),
        ));
    }
    Ok(())
}

/// Time-series samples of a run to `t_end` every `interval` (both checked elsewhere; a
/// non-positive interval counts as one sample).
fn samples(t_end: f64, interval: f64) -> f64 {
    if interval > 0.0 && t_end.is_finite() { (t_end / interval).floor() + 1.0 } else { 1.0 }
}

/// Most snapshot output a case may ask for, bytes.
const MAX_SNAPSHOT_BYTES: f64 = 256.0 * (1u64 << 30) as f64;

/// Bytes of the snapshots of `n` particles every `interval` up to `t_end` (position,
/// velocity, angular velocity, contact force, radius: 13 doubles and a material each).
fn snapshot_bytes(interval: Option<f64>, n: usize, t_end: f64) -> f64 {
    let count = interval.map_or(0.0, |i| (t_end / i).floor() + 1.0);
    (count + 1.0) * n as f64 * (13.0 * 8.0 + 2.0)
}

/// Refuses a side wall too narrow for the largest particle (radius `r_max`).
fn refuse_narrow(shape: &Shape, bounds: &Aabb, r_max: f64) -> Result<()> {
    let field = match shape {
        Shape::Cylinder(_) => "container.radius",
        Shape::Mesh(m) => {
            let fit = m.largest_fit(24);
            if fit <= r_max {
                return Err(DemError::invalid(
                    "container.mesh",
                    format!(
                        "{}: the largest sphere inside has a radius of about {fit:e} m, no more than the largest \
                         particle's {r_max:e} m",
                        m.file()
                    ),
                ));
            }
            "container.mesh"
        }
    };
    let size = bounds.size();
    if size.x.min(size.y) <= 2.0 * r_max || size.z <= 2.0 * r_max {
        return Err(DemError::invalid(
            field,
            format!(
                "the container ({:e} x {:e} x {:e} m) is no wider than the largest particle (diameter {:e} m)",
                size.x,
                size.y,
                size.z,
                2.0 * r_max
            ),
        ));
    }
    Ok(())
}

/// Refuses a grow-in-place box that its particles, at their final size, would fill beyond
/// the densest random packing of their sizes (`protocol::packing_limit`).
fn refuse_overfull(radii: &[f64], volume: f64) -> Result<()> {
    let phi = solid_fraction(radii, volume);
    let limit = random_close_packing(radii);
    if phi > limit {
        return Err(DemError::invalid(
            "particles.count",
            format!(
                "the {} grown particles would fill {phi:.3} of the box, beyond the densest \
                 random packing of their sizes (about {limit:.3}): growing them in place would have to crush \
                 them; use a taller box, fewer or smaller particles, or container.height_from a free-fall result",
                radii.len()
            ),
        ));
    }
    Ok(())
}

/// `max` (a fraction of the smaller radius), or lie outside the side wall.
fn check_initial_overlaps(pos: &[Vec3], r: &[f64], bounds: &Aabb, shape: Option<&Shape>, max: f64) -> Result<()> {
    if pos.len() != r.len() {
        return Err(DemError::invalid("particles.initial_state", "positions and radii differ in number"));
    }
    let r_min = r.iter().copied().fold(f64::INFINITY, f64::min);
    let mut nl = crate::neighbor::NeighborList::new(1e-9 * r_min.max(1e-300));
    nl.build(pos, r, bounds, 0.0);
    let worst = nl
        .pairs()
        .map(|(i, j)| {
            let (i, j) = (i as usize, j as usize);
            let ov = r[i] + r[j] - (pos[j] - pos[i]).norm();
            (ov / r[i].min(r[j]), i, j)
        })
        .fold((0.0, 0, 0), |a, b| if b.0 > a.0 { b } else { a });
    if worst.0 > max {
        return Err(DemError::invalid(
            "particles.initial_state",
            format!(
                "particles {} and {} overlap by {:.1}% of the smaller radius (at most {:.1}% is accepted, \
                 particles.max_initial_overlap): the stored elastic energy would launch them; separate them, or \
                 start from smaller particles and grow them (grow_in_place)",
                worst.1,
                worst.2,
                100.0 * worst.0,
                100.0 * max
            ),
        ));
    }
    for (i, (x, &ri)) in pos.iter().zip(r).enumerate() {
        let side = shape.map_or(f64::INFINITY, |s| s.clearance(x));
        for k in 0..3 {
            let gap = (x[k] - bounds.lo[k]).min(bounds.hi[k] - x[k]).min(side);
            if gap < ri * (1.0 - max) {
                return Err(DemError::invalid(
                    "particles.initial_state",
                    format!(
                        "particle {i} overlaps a wall by {:.1}% of its radius (at most {:.1}% is accepted, \
                         particles.max_initial_overlap), or lies outside the container",
                        100.0 * (1.0 - gap / ri),
                        100.0 * max
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The faces' names in `container.faces`, in the walls' order.
const FACE_NAMES: [&str; 6] = ["x_min", "x_max", "y_min", "y_max", "floor", "top"];

/// The rolling model against the rolling coefficients (already checked >= 0): a coefficient
/// without a model would be silently ignored, a model without any coefficient does nothing,
/// and rolling acts on rotations, which only friction starts; each is refused.
fn check_rolling(case: &Case, walls: &[WallMaterial; 6]) -> Result<()> {
    let model = case.contact.rolling;
    let mu_r = case.material.rolling_friction;
    let wall = walls.iter().position(|w| w.rolling_friction > 0.0);
    if model == RollingKind::None {
        let field = if mu_r > 0.0 {
            Some("material.rolling_friction".to_string())
        } else if case.container.wall_rolling_friction > 0.0 {
            Some("container.wall_rolling_friction".to_string())
        } else {
            wall.map(|k| format!("container.faces.{}.rolling_friction", FACE_NAMES[k]))
        };
        if let Some(field) = field {
            return Err(DemError::invalid(
                field,
                "is set, but contact.rolling = \"none\": name a rolling model (contact.rolling = \"cdt\" or \"epsd2\") \
                 or remove the coefficient",
            ));
        }
        return Ok(());
    }
    let name = model.name();
    if !case.effects.friction {
        return Err(DemError::invalid(
            "contact.rolling",
            format!(
                "\"{name}\" needs friction (effects.friction = true): rolling resistance acts on rotations, which only \
                 friction starts"
            ),
        ));
    }
    if mu_r == 0.0 && wall.is_none() {
        return Err(DemError::invalid(
            "material.rolling_friction",
            format!(
                "contact.rolling = \"{name}\" needs a rolling coefficient > 0 (here, or for the walls: \
                 container.wall_rolling_friction or container.faces.*.rolling_friction)"
            ),
        ));
    }
    Ok(())
}

fn sample_sizes(d: &SizeDistribution, n: usize, rng: &mut StdRng) -> Result<Vec<f64>> {
    match *d {
        SizeDistribution::Sieve { ref classes } => sample_sieve(classes, n, rng),
        SizeDistribution::Uniform { min_radius, max_radius } => {
            require_positive("particles.distribution.min_radius", min_radius)?;
            if !(max_radius >= min_radius && max_radius.is_finite()) {
                return Err(DemError::invalid("particles.distribution.max_radius", "must be >= min_radius"));
            }
            Ok((0..n)
                .map(|_| if max_radius > min_radius { rng.random_range(min_radius..max_radius) } else { min_radius })
                .collect())
        }
        SizeDistribution::Lognormal { median_radius, geometric_std, min_radius, max_radius } => {
            require_positive("particles.distribution.median_radius", median_radius)?;
            require_positive("particles.distribution.min_radius", min_radius)?;
            if !(geometric_std > 1.0 && geometric_std.is_finite()) {
                return Err(DemError::invalid("particles.distribution.geometric_std", "must be > 1"));
            }
            if !(max_radius > min_radius && median_radius >= min_radius && median_radius <= max_radius) {
                return Err(DemError::invalid(
                    "particles.distribution",
                    "need min_radius <= median_radius <= max_radius and min_radius < max_radius",
                ));
            }
            let s = geometric_std.ln();
            let mut out = Vec::with_capacity(n);
            // A cut that keeps less than 1 draw in 1000 is refused rather than sampled for
            // hours.
            let mut draws = 0usize;
            while out.len() < n {
                draws += 1;
                if draws > 1000 * n + 10_000 {
                    return Err(DemError::invalid(
                        "particles.distribution",
                        "the cut [min_radius, max_radius] keeps less than 1/1000 of the log-normal distribution: widen it or narrow geometric_std",
                    ));
                }
                // Box-Muller; rejection keeps the cut distribution exact.
                let (u1, u2): (f64, f64) = (rng.random_range(f64::EPSILON..1.0), rng.random_range(0.0..1.0));
                let z = (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos();
                let r = median_radius * (s * z).exp();
                if r >= min_radius && r <= max_radius {
                    out.push(r);
                }
            }
            Ok(out)
        }
    }
}

/// How far from 1 the mass fractions of a sieve analysis may sum (rounding in a table).
const SIEVE_SUM_TOLERANCE: f64 = 1e-3;

/// Radii drawn from sieve classes `[d_min, d_max, mass fraction]`: a class by its number
/// share, `w / E[d^3]` with `E[d^3] = (b^4 - a^4) / (4 (b - a))` for diameters uniform in
/// `[a, b]`, then a diameter uniform in it.
fn sample_sieve(classes: &[[f64; 3]], n: usize, rng: &mut StdRng) -> Result<Vec<f64>> {
    let field = "particles.distribution.classes";
    if classes.is_empty() {
        return Err(DemError::invalid(field, "give at least one class [d_min, d_max, mass fraction]"));
    }
    let mut previous_max = 0.0;
    for (k, &[a, b, w]) in classes.iter().enumerate() {
        if !(a > 0.0 && b > a && b.is_finite()) {
            return Err(DemError::invalid(field, format!("class {k}: need 0 < d_min < d_max (m), got [{a:e}, {b:e}]")));
        }
        if a < previous_max {
            return Err(DemError::invalid(
                field,
                format!(
                    "class {k} starts at {a:e} m, inside the class before it (up to {previous_max:e} m): give classes in increasing sizes, not overlapping"
                ),
            ));
        }
        if !(w > 0.0 && w <= 1.0) {
            return Err(DemError::invalid(field, format!("class {k}: mass fraction must lie in (0, 1], got {w}")));
        }
        previous_max = b;
    }
    let total: f64 = classes.iter().map(|c| c[2]).sum();
    if (total - 1.0).abs() > SIEVE_SUM_TOLERANCE {
        return Err(DemError::invalid(field, format!("the mass fractions sum to {total}, not 1")));
    }
    let mean_cube = |a: f64, b: f64| (b.powi(4) - a.powi(4)) / (4.0 * (b - a));
    let shares: Vec<f64> = classes.iter().map(|&[a, b, w]| w / mean_cube(a, b)).collect();
    let sum: f64 = shares.iter().sum();
    let mut cumulative = 0.0;
    let edges: Vec<f64> = shares
        .iter()
        .map(|s| {
            cumulative += s / sum;
            cumulative
        })
        .collect();
    Ok((0..n)
        .map(|_| {
            let u: f64 = rng.random_range(0.0..1.0);
            let k = edges.iter().position(|&e| u < e).unwrap_or(classes.len() - 1);
            let [a, b, _] = classes[k];
            0.5 * rng.random_range(a..b)
        })
        .collect())
}

/// Derived figures of a case (`dem check`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckReport {
    /// Run name.
    pub name: String,
    /// Number of particles.
    pub n_particles: usize,
    /// Smallest final radius, m.
    pub radius_min: f64,
    /// Largest final radius, m.
    pub radius_max: f64,
    /// Mass of the largest particle, kg.
    pub particle_mass: f64,
    /// Rayleigh step of the smallest particle (eq 11), s.
    pub rayleigh_dt: f64,
    /// Time step, s.
    pub dt: f64,
    /// dt / Rayleigh step.
    pub dt_fraction: f64,
    /// Duration of a head-on contact of two of the largest particles, s.
    pub contact_duration: f64,
    /// Impact speed of that estimate, m/s.
    pub contact_duration_velocity: f64,
    /// Steps per contact at that speed.
    pub steps_per_contact: f64,
    /// Steps to t_end (an upper bound: stages may end at quiescence).
    pub expected_steps: u64,
    /// Particles times steps to t_end: the work of the run (an upper bound).
    pub particle_steps: f64,
    /// Bytes the snapshots will take (the final state and the time series add little).
    pub snapshot_bytes: f64,
    /// Peak memory of the run, bytes (an upper estimate: a dense bed, checkpoints).
    pub memory_bytes: f64,
    /// Memory available on this machine, bytes (None: unknown).
    pub memory_available: Option<f64>,
    /// End time, s.
    pub t_end: f64,
    /// Contact law used.
    pub contact_law: String,
    /// Damping mapping.
    pub damping: String,
    /// Effects switched on.
    pub effects: Vec<String>,
    /// The protocol.
    pub protocol: String,
    /// Container edge lengths (a cylinder's or mesh's bounding box), m.
    pub container: [f64; 3],
    /// The container's kind and dimensions.
    #[serde(default = "no_container_info")]
    pub container_info: crate::container::ContainerInfo,
    /// Solid fraction of the final-size particles in the container.
    pub solid_fraction_final_box: f64,
    /// Densest random packing of the particles' sizes (`protocol::packing_limit`): a
    /// grow-in-place box filled beyond it is refused, within `packing_limit::CLOSE` of it warned of.
    pub packing_limit: f64,
    /// Neighbour skin, m.
    pub skin: f64,
    /// How the step is chosen.
    pub step_policy: String,
    /// GP: the growth schedule.
    pub growth: Option<String>,
}

/// The target of `protocol.compress_to`: exactly one of height, porosity and pressure, the
/// servo's settings with a pressure only (defaults: gain 1, the speed of `plate_velocity`,
/// tolerance 2%).
fn compression_target(c: &CompressToSpec, plate_velocity: f64) -> Result<CompressionTarget> {
    let given = [("height", c.height), ("porosity", c.porosity), ("pressure", c.pressure)];
    let named: Vec<&str> = given.iter().filter(|(_, v)| v.is_some()).map(|(n, _)| *n).collect();
    if named.len() != 1 {
        return Err(DemError::invalid(
            "protocol.compress_to",
            format!(
                "give exactly one of height, porosity, pressure; got {}",
                if named.is_empty() { "none".to_string() } else { named.join(", ") }
            ),
        ));
    }
    if c.pressure.is_none() {
        for (name, v) in [("gain", c.gain), ("max_velocity", c.max_velocity), ("tolerance", c.tolerance)] {
            if v.is_some() {
                return Err(DemError::invalid(
                    format!("protocol.compress_to.{name}"),
                    "sets the servo, which only a pressure target has".to_string(),
                ));
            }
        }
    }
    Ok(match (c.height, c.porosity, c.pressure) {
        (Some(h), _, _) => CompressionTarget::Height(h),
        (_, Some(e), _) => CompressionTarget::Porosity(e),
        (_, _, Some(pressure)) => CompressionTarget::Pressure {
            pressure,
            gain: c.gain.unwrap_or(1.0),
            max_velocity: c.max_velocity.unwrap_or(plate_velocity.abs()),
            tolerance: c.tolerance.unwrap_or(0.02),
        },
        _ => unreachable!("one target is given"),
    })
}

impl ProtocolSpec {
    /// The FF protocol's parameters under `gravity` (None for another protocol); an unset
    /// plate gap is a tenth of the largest radius `r_max`; an error when the compression's
    /// end is given twice or its table is not one target. Resolution validates exactly what
    /// the run then uses.
    pub(crate) fn free_fall_params(
        &self,
        gravity: Option<Gravity>,
        r_max: f64,
        step_policy: StepPolicy,
    ) -> Result<Option<FreeFallParams>> {
        let ProtocolSpec::FreeFall {
            t_end,
            plate_velocity,
            compaction_ratio,
            compress_to,
            plate_gap,
            quiescence,
            relax_until_quiescent,
            ..
        } = *self
        else {
            return Ok(None);
        };
        let target = match compress_to {
            None => None,
            Some(_) if compaction_ratio.is_some() => {
                return Err(DemError::invalid(
                    "protocol.compress_to",
                    "give either compaction_ratio or compress_to, not both".to_string(),
                ));
            }
            Some(c) => Some(compression_target(&c, plate_velocity)?),
        };
        Ok(Some(FreeFallParams {
            plate_velocity,
            compaction_ratio: compaction_ratio.unwrap_or(DEFAULT_COMPACTION),
            target,
            plate_gap: plate_gap.unwrap_or(0.1 * r_max),
            quiescence,
            relax_until_quiescent,
            t_end,
            gravity,
            step_policy,
        }))
    }

    /// The free run's parameters under `gravity` (None for another protocol).
    pub(crate) fn free_run_params(&self, gravity: Option<Gravity>, step_policy: StepPolicy) -> Option<FreeRunParams> {
        match *self {
            ProtocolSpec::Run { t_end, until_quiescent, quiescence } => {
                Some(FreeRunParams { t_end, until_quiescent, quiescence, gravity, step_policy })
            }
            _ => None,
        }
    }

    /// The GP protocol's parameters under `gravity` (None for another protocol); an error
    /// when the schedule is given twice or not at all.
    pub(crate) fn grow_in_place_params(
        &self,
        gravity: Option<Gravity>,
        step_policy: StepPolicy,
    ) -> Result<Option<GrowInPlaceParams>> {
        let ProtocolSpec::GrowInPlace {
            t_end,
            xi,
            growth_time_constant,
            staged_growth,
            ref growth_retimes,
            gravity_during_growth,
            growth_gravity_scale,
            adaptive_step,
            quiescence,
        } = *self
        else {
            return Ok(None);
        };
        if !growth_retimes.is_empty() && growth_time_constant.is_none() {
            return Err(DemError::invalid(
                "protocol.growth_retimes",
                "retime eq 12: they need growth_time_constant (not staged_growth)",
            ));
        }
        if growth_retimes.len() > MAX_RETIMES {
            return Err(DemError::invalid(
                "protocol.growth_retimes",
                format!("at most {MAX_RETIMES} retimes, got {}", growth_retimes.len()),
            ));
        }
        let mut retimes = [None; MAX_RETIMES];
        for (k, r) in growth_retimes.iter().enumerate() {
            let when = r.trigger().ok_or_else(|| {
                DemError::invalid(format!("protocol.growth_retimes[{k}]"), "give one of from_contacts and from_overlap")
            })?;
            retimes[k] = Some(Retime { when, time_constant: r.time_constant });
        }
        let schedule = match (growth_time_constant, staged_growth) {
            (Some(time_constant), None) => GrowthSchedule::Exponential { time_constant, retimes },
            (None, Some(s)) => GrowthSchedule::Staged {
                rates: [s.dilute_rate, s.forming_rate, s.jammed_rate],
                thresholds: [s.forming_from, s.jammed_from],
                control_interval: s.control_interval,
            },
            (Some(_), Some(_)) => {
                return Err(DemError::invalid(
                    "protocol",
                    "give growth_time_constant (eq 12) or staged_growth, not both",
                ));
            }
            (None, None) => {
                return Err(DemError::invalid(
                    "protocol.growth_time_constant",
                    "is missing (eq 12's T, s; or give staged_growth)",
                ));
            }
        };
        Ok(Some(GrowInPlaceParams {
            xi,
            schedule,
            step_policy,
            gravity_during_growth,
            growth_gravity_scale,
            quiescence,
            t_end,
            gravity,
            adaptive_step,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A gas-atomised 15-45 um powder, as a supplier's sieve table.
    const AM_POWDER: [[f64; 3]; 5] =
        [[15e-6, 20e-6, 0.08], [20e-6, 25e-6, 0.17], [25e-6, 32e-6, 0.32], [32e-6, 38e-6, 0.25], [38e-6, 45e-6, 0.18]];

    #[test]
    fn a_sieve_table_is_sampled_with_its_mass_fractions() {
        let mut rng = StdRng::seed_from_u64(7);
        let radii = sample_sieve(&AM_POWDER, 200_000, &mut rng).unwrap();
        let mass =
            |lo: f64, hi: f64| radii.iter().filter(|&&r| 2.0 * r >= lo && 2.0 * r < hi).map(|r| r.powi(3)).sum::<f64>();
        let total = mass(0.0, 1.0);
        for [a, b, w] in AM_POWDER {
            let got = mass(a, b) / total;
            assert!((got - w).abs() < 0.03 * w, "class [{a:e}, {b:e}]: mass fraction {got}, table {w}");
        }
        // Within a class, diameters are uniform: the mean of the first class is its middle.
        let first: Vec<f64> = radii.iter().filter(|&&r| 2.0 * r < 20e-6).map(|r| 2.0 * r).collect();
        let mean = first.iter().sum::<f64>() / first.len() as f64;
        assert!((mean - 17.5e-6).abs() < 0.05e-6, "{mean:e}");
        // Number shares favour the fines: a tenth of the mass, a quarter of the particles.
        assert!(first.len() as f64 > 0.2 * radii.len() as f64, "{}", first.len());
    }

    #[test]
    fn a_bad_sieve_table_names_the_class_and_the_reason() {
        let mut rng = StdRng::seed_from_u64(1);
        let err = |c: &[[f64; 3]]| sample_sieve(c, 10, &mut StdRng::seed_from_u64(1)).unwrap_err().to_string();
        assert!(err(&[]).contains("at least one class"));
        assert!(err(&[[20e-6, 15e-6, 1.0]]).contains("class 0: need 0 < d_min < d_max"));
        assert!(
            err(&[[15e-6, 25e-6, 0.5], [20e-6, 30e-6, 0.5]])
                .contains("class 1 starts at 2e-5 m, inside the class before it")
        );
        assert!(err(&[[15e-6, 25e-6, 0.5], [25e-6, 30e-6, 0.4]]).contains("the mass fractions sum to 0.9, not 1"));
        assert!(
            err(&[[15e-6, 25e-6, -0.5], [25e-6, 30e-6, 1.5]]).contains("class 0: mass fraction must lie in (0, 1]")
        );
        assert!(sample_sieve(&[[15e-6, 25e-6, 0.4], [25e-6, 30e-6, 0.6]], 10, &mut rng).is_ok());
    }
}
