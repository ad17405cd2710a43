//! Numerical-stability cases (`cases/hard/*.toml`, each documented at its top): stiff and
//! tiny particles, strong adhesion, very fast growth, growth at a fixed step, overlapping
//! initial states, steps near the Rayleigh limit, a corner pile in one grid cell, a state
//! at rest, and energy balances.
//!
//! Every case run through the protocols is watched by [`Invariants`] at each sample: no
//! NaN/Inf position or velocity, no centre outside the box by more than its radius, the
//! largest particle-particle and particle-wall overlap below the case's bound (a fraction
//! of the smallest final diameter), and the kinetic energy below the case's bound (a
//! multiple of the potential-energy scale of the bed).

use dem_core::case::{LoadedCase, Readers, Resolved, RunOutcome, load_case_str, run_resolved};
use dem_core::protocol::{Observer, SimView, Stage};
use dem_core::{DemError, Result, Vec3};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::time::Instant;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-hard-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Loads `cases/hard/NAME.toml` with overrides; relative files resolve in `dir`
/// (default: cases/hard).
fn load(name: &str, set: &[&str], dir: Option<&Path>) -> LoadedCase {
    let path = root().join("cases/hard").join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap();
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let dir = dir.map(Path::to_path_buf).unwrap_or_else(|| root().join("cases/hard"));
    load_case_str(&text, &set, &path.display().to_string(), dir).unwrap()
}

/// What the kinetic energy is compared with.
#[derive(Clone, Copy, Debug)]
enum EnergyScale {
    /// `factor` x sum m g (z - floor) of the first sample (FF: masses are final).
    InitialPe(f64),
    /// `factor` x sum m_final |g| H, H the box height (GP: masses grow).
    FinalMgh(f64),
    /// A bound in J.
    Absolute(f64),
}

/// The invariants checked at every sample, and what was seen.
struct Invariants {
    /// Bound on the largest overlap, as a fraction of the smallest final diameter.
    overlap_frac: f64,
    scale: EnergyScale,
    g: f64,
    d_min: f64,
    m_final_gh: f64,
    ke_bound: Option<f64>,
    /// First violation, if any.
    violation: Option<String>,
    samples: usize,
    worst_overlap: f64,
    worst_ke: f64,
    worst_speed: f64,
    /// (time, stage, contacts, kinetic energy) of every sample.
    series: Vec<(f64, Stage, usize, f64)>,
}

impl Invariants {
    fn new(res: &Resolved, overlap_frac: f64, scale: EnergyScale) -> Self {
        let g = res.gravity.map(|g| g.0.norm()).unwrap_or(9.81);
        let rho = res.material.density;
        let m_final: f64 = res.radii.iter().map(|r| rho * 4.0 / 3.0 * PI * r.powi(3)).sum();
        let d_min = 2.0 * res.radii.iter().copied().fold(f64::INFINITY, f64::min);
        Invariants {
            overlap_frac,
            scale,
            g,
            d_min,
            m_final_gh: m_final * g * res.bounds.size().z,
            ke_bound: None,
            violation: None,
            samples: 0,
            worst_overlap: 0.0,
            worst_ke: 0.0,
            worst_speed: 0.0,
            series: Vec::new(),
        }
    }

    fn fail(&mut self, msg: String) {
        if self.violation.is_none() {
            self.violation = Some(msg);
        }
    }

    fn report(&self, name: &str) -> String {
        format!(
            "{name}: {} samples, worst overlap {:.3e} d (bound {}), worst KE {:.3e} J (bound {:.3e} J), worst speed {:.3e} m/s",
            self.samples,
            self.worst_overlap / self.d_min,
            self.overlap_frac,
            self.worst_ke,
            self.ke_bound.unwrap_or(f64::NAN),
            self.worst_speed
        )
    }
}

impl Observer for Invariants {
    fn sample(&mut self, sim: &dyn SimView, stage: Stage) -> Result<()> {
        let p = sim.particles();
        let b = sim.walls().bounds;
        let (t, step) = (sim.time(), sim.steps());
        if self.ke_bound.is_none() {
            self.ke_bound = Some(match self.scale {
                EnergyScale::InitialPe(f) => {
                    f * p.pos.iter().zip(&p.mass).map(|(x, m)| m * self.g * (x.z - b.lo.z)).sum::<f64>()
                }
                EnergyScale::FinalMgh(f) => f * self.m_final_gh,
                EnergyScale::Absolute(e) => e,
            });
        }
        self.samples += 1;
        let mut wall_overlap = 0.0f64;
        for i in 0..p.len() {
            let (x, v, r) = (p.pos[i], p.vel[i], p.radius[i]);
            if !x.iter().chain(v.iter()).all(|c| c.is_finite()) {
                self.fail(format!("step {step} t {t:e} {stage:?}: particle {i} not finite: x {x:?} v {v:?}"));
                continue;
            }
            for k in 0..3 {
                if x[k] < b.lo[k] - r || x[k] > b.hi[k] + r {
                    self.fail(format!("step {step} t {t:e} {stage:?}: particle {i} outside the box {b:?}: {x:?}"));
                }
                wall_overlap = wall_overlap.max(r - (x[k] - b.lo[k])).max(r - (b.hi[k] - x[k]));
            }
            self.worst_speed = self.worst_speed.max(v.norm());
        }
        let ov = sim.max_overlap().max(wall_overlap);
        self.worst_overlap = self.worst_overlap.max(ov);
        // NaN fails too.
        if ov.is_nan() || ov >= self.overlap_frac * self.d_min {
            self.fail(format!(
                "step {step} t {t:e} {stage:?}: overlap {ov:e} m = {:.4} d > {}",
                ov / self.d_min,
                self.overlap_frac
            ));
        }
        let ke = p.kinetic_energy();
        self.worst_ke = self.worst_ke.max(ke);
        let bound = self.ke_bound.unwrap();
        if ke.is_nan() || ke > bound {
            self.fail(format!("step {step} t {t:e} {stage:?}: kinetic energy {ke:e} J > bound {bound:e} J"));
        }
        self.series.push((t, stage, sim.contact_count(), ke));
        Ok(())
    }
}

/// Resolves and runs `lc` under the invariants; prints what was seen and the wall time.
fn run_case(lc: &LoadedCase, overlap_frac: f64, scale: EnergyScale) -> (Resolved, Result<RunOutcome>, Invariants) {
    let res = Resolved::new(lc, &Readers::files()).unwrap_or_else(|e| panic!("{}: {e}", lc.source));
    let mut inv = Invariants::new(&res, overlap_frac, scale);
    let t0 = Instant::now();
    let out = run_resolved(&res, &lc.case.output, &mut inv);
    let wall = t0.elapsed().as_secs_f64();
    let steps = out.as_ref().map(|o| o.steps).unwrap_or(0);
    println!(
        "{} | {steps} steps, {wall:.2} s wall, dt {:.3e} s = {:.3} Rayleigh",
        inv.report(&res.name),
        res.dt,
        res.dt / res.rayleigh_dt
    );
    (res, out, inv)
}

/// Runs a case that must succeed with every invariant holding.
fn run_ok(lc: &LoadedCase, overlap_frac: f64, scale: EnergyScale) -> (Resolved, RunOutcome, Invariants) {
    let (res, out, inv) = run_case(lc, overlap_frac, scale);
    let out = out.unwrap_or_else(|e| panic!("{}: run failed: {e}", res.name));
    assert!(inv.violation.is_none(), "{}: {}", res.name, inv.violation.as_ref().unwrap());
    assert!(inv.samples > 10, "{}: only {} samples", res.name, inv.samples);
    for (i, x) in out.final_state.positions.iter().enumerate() {
        assert!(x.iter().all(|c| c.is_finite()), "{}: final particle {i} not finite", res.name);
    }
    (res, out, inv)
}

fn stage_names(out: &RunOutcome) -> Vec<&str> {
    out.stages.iter().map(|s| s.name.as_str()).collect()
}

// ---------------------------------------------------------------- stiff and tiny particles

#[test]
fn stiff_particles_ff() {
    let (res, out, inv) = run_ok(&load("stiff_ff", &[], None), 0.01, EnergyScale::InitialPe(1.0));
    assert!((res.dt / res.rayleigh_dt - 0.235).abs() < 1e-9);
    assert!(inv.series.iter().any(|s| s.2 > 0), "the bed must form contacts");
    assert!(out.stages.len() >= 2, "{:?}", stage_names(&out));
}

#[test]
fn stiff_particles_gp() {
    let (_, out, inv) = run_ok(&load("stiff_gp", &[], None), 0.05, EnergyScale::FinalMgh(1.0));
    assert_eq!(stage_names(&out)[..2], ["seed", "grow"]);
    assert!(inv.series.iter().any(|s| s.2 > 0));
}

#[test]
fn tiny_particles_ff() {
    let (res, out, inv) = run_ok(&load("tiny_ff", &[], None), 0.01, EnergyScale::InitialPe(1.0));
    assert!((res.dt / res.rayleigh_dt - 0.235).abs() < 1e-9);
    assert!(inv.series.iter().any(|s| s.2 > 0), "the bed must form contacts");
    assert!(out.stages.len() >= 2);
}

#[test]
fn tiny_particles_gp() {
    let (_, out, inv) = run_ok(&load("tiny_gp", &[], None), 0.05, EnergyScale::FinalMgh(1.0));
    assert_eq!(stage_names(&out)[..2], ["seed", "grow"]);
    assert!(inv.series.iter().any(|s| s.2 > 0));
}

// ---------------------------------------------------------------- strong adhesion

#[test]
fn strong_adhesion_agglomerates_stay_bound() {
    let (_, out, inv) = run_ok(&load("jkr_agglomerate", &[], None), 0.10, EnergyScale::FinalMgh(100.0));
    assert_eq!(stage_names(&out)[..3], ["seed", "grow", "settle"]);
    assert!(inv.worst_speed < 3.0, "no particle faster than the snap-in speed 3 m/s, got {}", inv.worst_speed);
    // Bonds at full size (first settle sample), and never fewer than 90% of them after.
    let settle: Vec<_> = inv.series.iter().filter(|s| s.1 != Stage::Grow && s.1 != Stage::Seed).collect();
    let at_full = settle.first().unwrap().2;
    let fewest = settle.iter().map(|s| s.2).min().unwrap();
    println!("jkr_agglomerate: {at_full} bonds at full size, fewest after {fewest}, last {}", settle.last().unwrap().2);
    assert!(at_full >= 40, "80 particles at solid fraction 0.3 must bond ({at_full} contacts)");
    assert!(fewest as f64 >= 0.9 * at_full as f64, "agglomerates broke up: {at_full} -> {fewest} bonds");
}

// ---------------------------------------------------------------- growth

#[test]
fn very_fast_growth() {
    let lc = load("fast_growth", &[], None);
    let res = Resolved::new(&lc, &Readers::none()).unwrap();
    let h = res.bounds.size().z;
    let mass: f64 = res.radii.iter().map(|r| res.material.density * 4.0 / 3.0 * PI * r.powi(3)).sum();
    let v_growth = h / 1e-4; // box height over the growth time constant
    let (_, out, inv) = run_ok(&lc, 0.05, EnergyScale::Absolute(0.5 * mass * v_growth * v_growth));
    assert_eq!(out.stages[1].end_reason, "full size");
    assert!(inv.worst_speed < v_growth, "{} m/s", inv.worst_speed);
}

#[test]
fn hertz_growth_from_xi_001_at_fixed_step_survives() {
    let (_, out, _) = run_ok(&load("fixed_step_hertz", &[], None), 0.05, EnergyScale::FinalMgh(1.0));
    assert_eq!(out.stages[1].end_reason, "full size");
}

#[test]
fn jkr_growth_at_fixed_step_stops_cleanly() {
    let lc = load("fixed_step_jkr", &[], None);
    let (res, out, inv) = run_case(&lc, 0.05, EnergyScale::FinalMgh(1.0));
    match out {
        Err(DemError::Unstable { step, reason }) => {
            println!("fixed_step_jkr: Unstable at step {step}: {reason}");
            assert!(reason.contains("particle "), "the message names a particle: {reason}");
            assert!(step > 0);
        }
        Ok(o) => panic!(
            "{}: expected DemError::Unstable, the run finished: {:?} ({})",
            res.name,
            o.stages,
            inv.report(&res.name)
        ),
        Err(e) => panic!("{}: expected DemError::Unstable, got {e}", res.name),
    }
    // Samples before the guard fired were finite (the guard runs after every chunk).
    assert!(inv.violation.as_deref().is_none_or(|v| !v.contains("not finite")), "{:?}", inv.violation);
}

// ---------------------------------------------------------------- overlapping initial state

/// 64 particles of radius r on a 4 x 4 x 4 lattice of pitch 2.2 r; along x, neighbours in a
/// row are moved together so that consecutive pairs overlap by 0.05 r .. 0.2 r.
fn write_overlap_state(dir: &Path, r: f64) -> f64 {
    let mut csv = String::from("x,y,z,r\n");
    let mut worst = 0.0f64;
    for k in 0..4 {
        for j in 0..4 {
            let mut x = 3.0 * r;
            for i in 0..4 {
                if i > 0 {
                    let ov = r * (0.05 + 0.05 * ((i + j + k) % 4) as f64);
                    worst = worst.max(ov);
                    x += 2.0 * r - ov;
                }
                csv += &format!("{x:e},{:e},{:e},{r:e}\n", 3.0 * r + j as f64 * 2.4 * r, 3.0 * r + k as f64 * 2.4 * r);
            }
        }
    }
    std::fs::write(dir.join("overlap_state.csv"), csv).unwrap();
    worst
}

#[test]
fn overlapping_initial_state_is_relaxed_safely_or_refused() {
    let d = tmp("overlap");
    let r = 12.5e-6;
    let worst = write_overlap_state(&d, r);
    assert!((worst / r - 0.2).abs() < 1e-12);
    let lc = load("overlap_initial", &[], Some(&d));
    match Resolved::new(&lc, &Readers::files()) {
        Err(e) => {
            // A clear refusal: names the field and says why.
            let msg = e.to_string();
            assert!(msg.contains("particles.initial_state") && msg.contains("overlap"), "{msg}");
        }
        Ok(res) => {
            // Relaxed safely: the invariants hold and nobody is launched (the free-fall
            // speed of the box height is 0.08 m/s).
            let mut inv = Invariants::new(&res, 0.21, EnergyScale::FinalMgh(10.0));
            let out = run_resolved(&res, &lc.case.output, &mut inv);
            println!("{}", inv.report("overlap_initial"));
            let out = out.unwrap_or_else(|e| panic!("overlap_initial: {e}"));
            assert!(out.final_state.positions.iter().all(|x| x.iter().all(|c| c.is_finite())));
            assert!(inv.violation.is_none(), "{}", inv.violation.unwrap());
            assert!(inv.worst_speed < 0.1, "particles launched at {:.3} m/s by the initial overlaps", inv.worst_speed);
        }
    }
}

// ---------------------------------------------------------------- time step near the limit

#[test]
fn step_at_09_rayleigh_runs() {
    let (res, _, inv) = run_ok(&load("dt_near_critical", &[], None), 0.05, EnergyScale::InitialPe(1.0));
    assert!((res.dt / res.rayleigh_dt - 0.9).abs() < 1e-9);
    assert!(inv.series.iter().any(|s| s.2 > 0));
}

#[test]
fn step_at_11_rayleigh_is_refused_unless_allowed() {
    let lc = load("dt_near_critical", &["time.rayleigh_fraction=1.1"], None);
    let err = Resolved::new(&lc, &Readers::none()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(&err, DemError::InvalidParameter { field, .. } if field == "time.step"), "{err:?}");
    assert!(msg.contains("time.step") && msg.contains("Rayleigh") && msg.contains("allow_beyond_critical"), "{msg}");
    // An explicit step beyond it too.
    let rayleigh = Resolved::new(&load("dt_near_critical", &[], None), &Readers::none()).unwrap().rayleigh_dt;
    let step = format!("time.step={:e}", 1.1 * rayleigh);
    let text = std::fs::read_to_string(root().join("cases/hard/dt_near_critical.toml"))
        .unwrap()
        .replace("rayleigh_fraction = 0.9", "");
    let lc2 = load_case_str(&text, std::slice::from_ref(&step), "dt", root()).unwrap();
    let msg2 = Resolved::new(&lc2, &Readers::none()).unwrap_err().to_string();
    assert!(msg2.starts_with("time.step:"), "{msg2}");
    // Allowed on request.
    let lc = load("dt_near_critical", &["time.rayleigh_fraction=1.1", "time.allow_beyond_critical=true"], None);
    let res = Resolved::new(&lc, &Readers::none()).unwrap();
    assert!((res.dt / res.rayleigh_dt - 1.1).abs() < 1e-9);
    let lc2 = load_case_str(&text, &[step, "time.allow_beyond_critical=true".into()], "dt", root()).unwrap();
    assert!(Resolved::new(&lc2, &Readers::none()).is_ok());
}

// ---------------------------------------------------------------- corner pile, one cell

#[test]
fn corner_pile_in_one_grid_cell() {
    let d = tmp("corner");
    let r = 12.5e-6;
    let mut csv = String::from("x,y,z,r\n");
    let mut n = 0;
    for k in 0..3 {
        for j in 0..4 {
            for i in 0..4 {
                csv += &format!(
                    "{:e},{:e},{:e},{r:e}\n",
                    r + 2.0 * r * i as f64,
                    r + 2.0 * r * j as f64,
                    r + 2.0 * r * k as f64
                );
                n += 1;
            }
        }
    }
    std::fs::write(d.join("corner_pile.csv"), csv).unwrap();
    let lc = load("corner_pile", &[], Some(&d));
    // The grid's cell is at least cbrt(V / 2N) (crates/dem-core/src/neighbor/cell_list.rs):
    // the block (8 r wide, 6 r high) lies inside the first cell.
    let cell = (1e-9f64 / (2 * n) as f64).cbrt();
    assert!(8.0 * r < cell, "block {} m, cell {cell} m", 8.0 * r);
    let (_, out, inv) = run_ok(&lc, 0.01, EnergyScale::InitialPe(1.0));
    assert!(inv.series.iter().all(|s| s.2 > 0), "the pile keeps its contacts");
    // The pile stays in its corner: nobody moved by more than 0.1 r.
    let b = out.final_state.bounds;
    for x in &out.final_state.positions {
        assert!(x.x - b.lo.x < 8.1 * r && x.y - b.lo.y < 8.1 * r && x.z - b.lo.z < 6.1 * r, "{x:?}");
    }
}

// ---------------------------------------------------------------- at rest, no gravity

/// 27 separated spheres, gaps of 0.1 d, at rest.
fn at_rest_positions(r: f64) -> Vec<Vec3> {
    let pitch = 2.2 * r;
    let mut v = Vec::new();
    for k in 0..3 {
        for j in 0..3 {
            for i in 0..3 {
                v.push(Vec3::new(1.2 * r + pitch * i as f64, 1.2 * r + pitch * j as f64, 1.2 * r + pitch * k as f64));
            }
        }
    }
    v
}

struct Frozen {
    pos0: Vec<Vec3>,
    samples: usize,
    worst: f64,
    moving: Option<String>,
}

impl Observer for Frozen {
    fn sample(&mut self, sim: &dyn SimView, stage: Stage) -> Result<()> {
        let p = sim.particles();
        self.samples += 1;
        for (i, (x, x0)) in p.pos.iter().zip(&self.pos0).enumerate() {
            let rel = (x - x0).norm() / x0.norm();
            self.worst = self.worst.max(rel);
            if rel > 1e-15 || p.vel[i] != Vec3::zeros() {
                self.moving.get_or_insert(format!(
                    "step {} {stage:?}: particle {i} moved {rel:e} rel, v {:?}",
                    sim.steps(),
                    p.vel[i]
                ));
            }
        }
        if p.kinetic_energy() != 0.0 || sim.contact_count() != 0 {
            self.moving.get_or_insert(format!(
                "step {}: KE {:e}, {} contacts",
                sim.steps(),
                p.kinetic_energy(),
                sim.contact_count()
            ));
        }
        Ok(())
    }
}

#[test]
fn at_rest_without_gravity_nothing_moves_case() {
    let d = tmp("rest");
    let r = 12.5e-6;
    let pos = at_rest_positions(r);
    let mut csv = String::from("x,y,z,r,vx,vy,vz\n");
    for x in &pos {
        csv += &format!("{:e},{:e},{:e},{r:e},0,0,0\n", x.x, x.y, x.z);
    }
    std::fs::write(d.join("at_rest.csv"), csv).unwrap();
    let lc = load("at_rest", &[], Some(&d));
    let res = Resolved::new(&lc, &Readers::files()).unwrap();
    let mut obs = Frozen { pos0: pos.clone(), samples: 0, worst: 0.0, moving: None };
    let out = run_resolved(&res, &lc.case.output, &mut obs).unwrap();
    println!(
        "at_rest: {} steps, {} samples, worst relative move {:e}, stages {:?}",
        out.steps,
        obs.samples,
        obs.worst,
        stage_names(&out)
    );
    assert!(obs.moving.is_none(), "{}", obs.moving.unwrap());
    assert!(out.steps > 1000 && obs.samples > 5);
    assert_eq!(out.final_state.positions, pos, "bit-identical positions");
    assert!(out.final_state.velocities.iter().all(|v| *v == Vec3::zeros()));
}

#[test]
fn at_rest_without_gravity_nothing_moves_every_law() {
    use crate::common::*;
    use dem_core::contact::{ContactLaw, HertzLaw, JkrLaw, LinearLaw};
    use dem_core::effects::{NoGravity, NoGrowth};
    use dem_core::material::DampingMapping;
    use dem_core::simulation::Simulation;
    fn check<L: ContactLaw>(name: &str) {
        let r = R;
        let pos = at_rest_positions(r);
        let n = pos.len();
        let b = dem_core::Aabb::from_size(0.1e-3, 0.1e-3, 0.1e-3);
        let mut s: Simulation<L> =
            sim::<L>(pos.clone(), vec![r; n], b, paper_material(0.95), wall(0.3), DampingMapping::Paper, 1e-8);
        for _ in 0..20_000 {
            s.step(&NoGravity, &mut NoGrowth);
        }
        for (i, (x, x0)) in s.particles.pos.iter().zip(&pos).enumerate() {
            assert!((x - x0).norm() <= 1e-15 * x0.norm(), "{name}: particle {i} moved to {x:?} from {x0:?}");
        }
        assert_eq!(s.particles.kinetic_energy(), 0.0, "{name}");
        assert_eq!(s.contact_count(), 0, "{name}");
        assert_eq!(s.contact_energy(), 0.0, "{name}");
    }
    check::<LinearLaw>("linear");
    check::<HertzLaw>("hertz");
    check::<JkrLaw>("jkr");
}

// ---------------------------------------------------------------- energy balance

mod energy {
    use crate::common::*;
    use dem_core::contact::{Cdt, ContactLaw, Epsd2, Frictionless, Hertz, HertzLaw, Law, NoDamping, Rolled};
    use dem_core::effects::{Gravity, NoGrowth};
    use dem_core::material::{DampingMapping, Material};
    use dem_core::simulation::Simulation;
    use dem_core::timestep::rayleigh_time_step;
    use dem_core::{Aabb, Vec3};
    use rand::{RngExt, SeedableRng, rngs::StdRng};

    type Elastic = Law<Hertz, NoDamping, Frictionless>;

    /// 96 particles on a jittered 4 x 4 x 6 lattice (pitch 3 R across, 3.5 R up; at least
    /// 0.4 R apart and 0.7 R from the walls) in a 175 x 175 x 300 um box, quick material (E = 63 MPa), small random velocities; dt 0.235 Rayleigh.
    fn bed<L: ContactLaw>(mat: Material, wall_friction: f64) -> Simulation<L> {
        let mut rng = StdRng::seed_from_u64(11);
        let mut pos = Vec::new();
        for k in 0..6 {
            for j in 0..4 {
                for i in 0..4 {
                    let jit = Vec3::new(
                        rng.random_range(-0.3..0.3),
                        rng.random_range(-0.3..0.3),
                        rng.random_range(-0.3..0.3),
                    ) * R;
                    pos.push(
                        Vec3::new(
                            2.0 * R + 3.0 * R * i as f64,
                            2.0 * R + 3.0 * R * j as f64,
                            2.0 * R + 3.5 * R * k as f64,
                        ) + jit,
                    );
                }
            }
        }
        let n = pos.len();
        let dt = 0.235 * rayleigh_time_step(R, &mat);
        let b = Aabb::from_size(14.0 * R, 14.0 * R, 300e-6);
        let mut s = sim::<L>(pos, vec![R; n], b, mat, wall(wall_friction), DampingMapping::Paper, dt);
        for v in s.particles.vel.iter_mut() {
            *v =
                Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)) * 0.01;
        }
        s.refresh();
        s
    }

    fn total<L: ContactLaw>(s: &Simulation<L>) -> f64 {
        let pe: f64 = s.particles.pos.iter().zip(&s.particles.mass).map(|(x, m)| m * 9.81 * x.z).sum();
        s.particles.kinetic_energy() + s.contact_energy() + pe
    }

    #[test]
    fn elastic_frictionless_bed_conserves_energy() {
        let mat = Material {
            youngs_modulus: 6.3e7,
            restitution: 1.0,
            friction: 0.0,
            surface_energy: 0.0,
            ..Material::paper()
        };
        let mut s = bed::<Elastic>(mat, 0.0);
        let e0 = total(&s);
        assert_eq!(s.contact_energy(), 0.0, "nothing touches at the start");
        let g = Gravity::earth();
        let (mut worst, mut contacts) = (0.0f64, 0usize);
        let steps = 300_000;
        for k in 0..steps {
            s.step(&g, &mut NoGrowth);
            if k % 200 == 0 {
                worst = worst.max((total(&s) / e0 - 1.0).abs());
                contacts += s.contact_count();
            }
        }
        println!(
            "elastic bed: {steps} steps ({:.1} ms), energy error {worst:e}, {contacts} contacts over the samples",
            s.time * 1e3
        );
        assert!(contacts > 20, "the particles must collide ({contacts} sampled contacts)");
        assert!(worst < 0.01, "energy changed by {worst:e}");
    }

    #[test]
    fn damped_bed_never_gains_energy() {
        damped_bed::<HertzLaw>(0.0);
    }

    /// With rolling resistance too: EPSD2's spring stores (its energy is in the contact
    /// energy) and releases no more than it took, CDT only takes.
    #[test]
    fn damped_bed_with_rolling_resistance_never_gains_energy() {
        damped_bed::<Rolled<HertzLaw, Epsd2>>(0.2);
        damped_bed::<Rolled<HertzLaw, Cdt>>(0.2);
    }

    /// The bed of `bed` settling under gravity (restitution 0.8, friction 0.3, rolling
    /// coefficient `mu_r` between particles): its energy never rises by 1% of the start's.
    fn damped_bed<L: ContactLaw>(mu_r: f64) {
        let mat = Material {
            youngs_modulus: 6.3e7,
            restitution: 0.8,
            friction: 0.3,
            surface_energy: 0.0,
            rolling_friction: mu_r,
            ..Material::paper()
        };
        let mut s = bed::<L>(mat, 0.3);
        let e0 = total(&s);
        let g = Gravity::earth();
        let (mut lowest, mut worst_rise) = (e0, 0.0f64);
        for k in 0..300_000 {
            s.step(&g, &mut NoGrowth);
            if k % 200 == 0 {
                let e = total(&s);
                worst_rise = worst_rise.max((e - lowest) / e0);
                lowest = lowest.min(e);
            }
        }
        let e1 = total(&s);
        println!(
            "damped bed, {}: energy {e0:e} -> {e1:e} J, worst rise above the running minimum {worst_rise:e} of E0",
            L::name()
        );
        assert!(worst_rise < 0.01, "energy rose by {worst_rise:e} of E0");
        assert!(e1 < e0, "dissipation is positive");
    }
}

// ---------------------------------------------------------------- the contact step policy

/// The hard GP cases with the contact step policy instead of their own rule: the largest step
/// is 0.9 of the final size's Rayleigh step (4x the cases' 0.235), the contacts set the rest.
const CONTACT_POLICY: [&str; 3] =
    ["time.policy=contacts", "time.rayleigh_fraction=0.9", "protocol.adaptive_step=false"];

#[test]
fn jkr_growth_from_xi_001_is_stable_under_the_contact_policy() {
    // The case that blows up at the fixed step (above) runs to its end.
    let (_, out, inv) = run_ok(&load("fixed_step_jkr", &CONTACT_POLICY, None), 0.05, EnergyScale::FinalMgh(1.0));
    assert_eq!(out.stages[1].end_reason, "full size", "{:?}", out.stages);
    assert!(inv.series.iter().any(|s| s.2 > 0), "the seeds must have bonded");
}

#[test]
fn hard_growth_cases_hold_under_the_contact_policy() {
    for (name, overlap, scale) in [
        ("stiff_gp", 0.05, EnergyScale::FinalMgh(1.0)),
        ("tiny_gp", 0.05, EnergyScale::FinalMgh(1.0)),
        ("fixed_step_hertz", 0.05, EnergyScale::FinalMgh(1.0)),
        ("jkr_agglomerate", 0.10, EnergyScale::FinalMgh(100.0)),
    ] {
        let (_, out, _) = run_ok(&load(name, &CONTACT_POLICY, None), overlap, scale);
        assert_eq!(out.stages[1].end_reason, "full size", "{name}: {:?}", out.stages);
    }
    // Very fast growth: the pack expands at H / T, no particle may outrun it.
    let lc = load("fast_growth", &CONTACT_POLICY, None);
    let res = Resolved::new(&lc, &Readers::none()).unwrap();
    let mass: f64 = res.radii.iter().map(|r| res.material.density * 4.0 / 3.0 * PI * r.powi(3)).sum();
    let v_growth = res.bounds.size().z / 1e-4;
    let (_, _, inv) = run_ok(&lc, 0.05, EnergyScale::Absolute(0.5 * mass * v_growth * v_growth));
    assert!(inv.worst_speed < v_growth, "{} m/s", inv.worst_speed);
}

#[test]
fn stiff_and_tiny_settling_hold_under_the_contact_policy() {
    // (Bouncing beds: whether a sample catches a contact is chance, so only the invariants.)
    for name in ["stiff_ff", "tiny_ff"] {
        let (_, out, _) = run_ok(&load(name, &CONTACT_POLICY[..2], None), 0.01, EnergyScale::InitialPe(1.0));
        assert!(out.stages.len() >= 2, "{name}");
    }
}
