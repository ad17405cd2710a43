//! Head-on normal impacts of the paper's particles at 0.1 m/s, dt = 1e-8 s, particle on
//! particle and particle on wall, against closed forms: elastic Hertz (energy, maximum
//! overlap, duration) and the restitution of the damped laws.

use crate::common::*;
use dem_core::contact::{ContactLaw, Frictionless, Hertz, HertzLaw, Law, LinearLaw, NoDamping};
use dem_core::effects::{NoGravity, NoGrowth};
use dem_core::material::{DampingMapping, Material, effective_modulus};
use dem_core::timestep::{hertz_contact_duration, hertz_max_overlap};
use dem_core::{Aabb, Vec3};

const V: f64 = 0.1;
const DT: f64 = 1e-8;

#[derive(Debug)]
struct Impact {
    restitution: f64,
    energy_ratio: f64,
    max_overlap: f64,
    duration: f64,
}

/// Runs one impact; `wall` = against the floor, else two particles approaching at V.
fn impact<L: ContactLaw>(mat: Material, mapping: DampingMapping, against_wall: bool, phase: f64) -> Impact {
    impact_at::<L>(mat, mapping, against_wall, phase, DT)
}

/// The same with time step `dt`.
fn impact_at<L: ContactLaw>(mat: Material, mapping: DampingMapping, against_wall: bool, phase: f64, dt: f64) -> Impact {
    // Start clear of the contact by 1 to 2 steps of approach: `phase` moves the instant of
    // touch-down across one step, where discretisation errors show.
    let gap = (1.0 + phase) * V * dt;
    let (pos, bounds, vel) = if against_wall {
        let b = Aabb::new(Vec3::new(-5.0 * R, -5.0 * R, 0.0), Vec3::new(5.0 * R, 5.0 * R, 10.0 * R));
        (vec![Vec3::new(0.0, 0.0, R + gap)], b, vec![Vec3::new(0.0, 0.0, -V)])
    } else {
        (
            vec![Vec3::new(-R - gap / 2.0, 0.0, 0.0), Vec3::new(R + gap / 2.0, 0.0, 0.0)],
            open_box(),
            vec![Vec3::new(V / 2.0, 0.0, 0.0), Vec3::new(-V / 2.0, 0.0, 0.0)],
        )
    };
    let n = pos.len();
    let mut s = sim::<L>(pos, vec![R; n], bounds, mat, wall(0.0), mapping, dt);
    s.particles.vel = vel;
    s.refresh();
    let ke0 = s.particles.kinetic_energy();
    let overlap = |s: &dem_core::simulation::Simulation<L>| {
        let p = &s.particles;
        if against_wall { R - p.pos[0].z } else { 2.0 * R - (p.pos[1] - p.pos[0]).norm() }
    };
    let (mut t_in, mut t_out, mut max_ov) = (None, None, 0.0f64);
    let mut prev = overlap(&s);
    for _ in 0..200_000 {
        s.step(&NoGravity, &mut NoGrowth);
        let ov = overlap(&s);
        max_ov = max_ov.max(ov);
        // Entry and exit times by linear interpolation of the overlap's sign change.
        if prev <= 0.0 && ov > 0.0 && t_in.is_none() {
            t_in = Some(s.time - dt * ov / (ov - prev));
        }
        if prev > 0.0 && ov <= 0.0 && t_in.is_some() {
            t_out = Some(s.time - dt * ov / (ov - prev));
        }
        prev = ov;
        if t_out.is_some() && ov < -1e-8 {
            break;
        }
    }
    // Separation speed after the impact over approach speed before it.
    let p = &s.particles;
    let v_out = if against_wall { p.vel[0].z } else { (p.vel[1] - p.vel[0]).x };
    Impact {
        restitution: v_out / V,
        energy_ratio: s.particles.kinetic_energy() / ke0,
        max_overlap: max_ov,
        duration: t_out.expect("contact ended") - t_in.expect("contact began"),
    }
}

/// Particle-particle and particle-wall, each at three touch-down phases.
fn cases() -> impl Iterator<Item = (bool, f64)> {
    [false, true].into_iter().flat_map(|w| [0.0, 1.0 / 3.0, 2.0 / 3.0].map(|p| (w, p)))
}

type ElasticHertz = Law<Hertz, NoDamping, Frictionless>;

#[test]
fn elastic_hertz_matches_closed_form() {
    let mat = paper_material(1.0);
    let es = effective_modulus(mat.youngs_modulus, mat.poisson_ratio, mat.youngs_modulus, mat.poisson_ratio);
    let m = mat.density * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    for (against_wall, phase) in cases() {
        let got = impact::<ElasticHertz>(mat, DampingMapping::Paper, against_wall, phase);
        let (r_eff, m_eff) = if against_wall { (R, m) } else { (R / 2.0, m / 2.0) };
        let d_max = hertz_max_overlap(es, r_eff, m_eff, V);
        let t_c = hertz_contact_duration(es, r_eff, m_eff, V);
        // Velocity Verlet alone gives 4e-5..2.6e-4 here (the Hertz onset is not smooth);
        // with the edge window of the normal part the error is ~2e-6 (see the note of
        // `window_mean`), and 1e-6 is reached from dt = 5e-9.
        assert!((got.energy_ratio - 1.0).abs() < 3e-6, "wall={against_wall}: {got:?}");
        assert!((got.max_overlap / d_max - 1.0).abs() < 0.02, "wall={against_wall}: {got:?} vs {d_max}");
        assert!((got.duration / t_c - 1.0).abs() < 0.02, "wall={against_wall}: {got:?} vs {t_c}");
        assert!((got.restitution - 1.0).abs() < 2e-6, "{got:?}");
    }
}

#[test]
fn linear_law_rebounds_with_requested_restitution() {
    for (against_wall, phase) in cases() {
        for e in [0.95, 0.8, 0.5, 0.3] {
            let got = impact::<LinearLaw>(paper_material(e), DampingMapping::Paper, against_wall, phase);
            assert!((got.restitution / e - 1.0).abs() < 0.01, "wall={against_wall} phase={phase} e={e}: {got:?}");
        }
    }
}

#[test]
fn hertz_paper_damping_reproduces_independent_1d_integration() {
    // SPEC section 2.2: a 1-D integration of eq 8 without tension gives these.
    for (against_wall, phase) in cases() {
        for (e, want) in [(0.95, 0.9505), (0.8, 0.808), (0.5, 0.550), (0.3, 0.397)] {
            let got = impact::<HertzLaw>(paper_material(e), DampingMapping::Paper, against_wall, phase);
            assert!((got.restitution - want).abs() < 0.005, "wall={against_wall} phase={phase} e={e}: {got:?}");
        }
    }
}

#[test]
fn hertz_restitution_exact_mapping_gives_back_e() {
    for (against_wall, phase) in cases() {
        for e in [0.95, 0.8, 0.5, 0.3] {
            let got = impact::<HertzLaw>(paper_material(e), DampingMapping::RestitutionExact, against_wall, phase);
            assert!((got.restitution / e - 1.0).abs() < 0.01, "wall={against_wall} phase={phase} e={e}: {got:?}");
        }
    }
}

#[test]
fn hertz_restitution_at_the_contact_policys_steps_per_collision() {
    // The contact step policy (time.policy = "contacts") resolves a collision with at least
    // `steps_per_collision` steps (default 20, the fast presets 10). What that costs in
    // restitution, against SPEC's 0.9505, over touch-down phases.
    let mat = paper_material(0.95);
    let es = effective_modulus(mat.youngs_modulus, mat.poisson_ratio, mat.youngs_modulus, mat.poisson_ratio);
    let m = mat.density * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    // Measured: 40 steps 3.8e-4, 20 steps 1.1e-3, 10 steps 2.7e-3, 6 steps 4.8e-3, always
    // more dissipative than the resolved impact (6 steps is within the 0.005 the paper's dt
    // is held to above).
    for (steps, tol) in [(40.0, 5e-4), (20.0, 1.5e-3), (10.0, 3e-3), (6.0, 5e-3)] {
        let mut worst = 0.0f64;
        let mut all = Vec::new();
        for (against_wall, phase) in cases() {
            let (r_eff, m_eff) = if against_wall { (R, m) } else { (R / 2.0, m / 2.0) };
            let dt = hertz_contact_duration(es, r_eff, m_eff, V) / steps;
            let got = impact_at::<HertzLaw>(mat, DampingMapping::Paper, against_wall, phase, dt);
            worst = worst.max((got.restitution - 0.9505).abs());
            all.push(got.restitution);
        }
        println!("{steps} steps a collision: restitution within {worst:.2e} of 0.9505: {all:.5?}");
        assert!(worst < tol, "{steps} steps: {worst}");
    }
}
