//! A sphere launched sliding, without spin, on a frictional floor under gravity: Coulomb
//! friction decelerates it at mu g until it rolls, at 5/7 of its launch speed; the
//! tangential force never exceeds mu times the normal force. On a frictionless floor (the
//! paper's walls) it slides on at its launch speed without spin, its contact's tangential
//! spring never stretched.

use crate::common::*;
use dem_core::contact::{ContactLaw, HertzLaw, LinearLaw};
use dem_core::effects::{Gravity, NoGrowth};
use dem_core::material::{DampingMapping, effective_modulus};
use dem_core::{Aabb, Vec3};

const MU: f64 = 0.1;
const G: f64 = 9.81;
const V0: f64 = 0.02;

fn slide_then_roll<L: ContactLaw>() {
    let mat = paper_material(0.95);
    let m = mat.density * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let es = effective_modulus(mat.youngs_modulus, mat.poisson_ratio, mat.youngs_modulus, mat.poisson_ratio);
    // Start at the Hertz equilibrium overlap so the normal load is m g from the first step.
    let d_eq = (3.0 * m * G / (4.0 * es * R.sqrt())).powf(2.0 / 3.0);
    let b = Aabb::new(Vec3::new(-1e-3, -50.0 * R, 0.0), Vec3::new(1e-3, 50.0 * R, 10.0 * R));
    let dt = 1e-8;
    let mut s = sim::<L>(vec![Vec3::new(0.0, 0.0, R - d_eq)], vec![R], b, mat, wall(MU), DampingMapping::Paper, dt);
    s.particles.vel[0] = Vec3::new(V0, 0.0, 0.0);
    s.refresh();
    let g = Gravity::earth();
    let t_roll = 2.0 * V0 / (7.0 * MU * G);
    let (mut t_a, mut v_a) = (0.0, 0.0);
    let steps = (2.0 * t_roll / dt) as usize;
    let mut v_late = Vec::new();
    for k in 0..steps {
        s.step(&g, &mut NoGrowth);
        let f = s.particles.force[0];
        let ft = (f.x * f.x + f.y * f.y).sqrt();
        assert!(ft <= MU * f.z.abs() * (1.0 + 1e-12) + 1e-30, "step {k}: |Ft| = {ft:e} > mu |Fn| = {:e}", MU * f.z);
        let t = s.time;
        // Deceleration measured between 10% and 80% of the sliding phase.
        if t_a == 0.0 && t > 0.1 * t_roll {
            (t_a, v_a) = (t, s.particles.vel[0].x);
        }
        if t > 0.8 * t_roll && t - dt <= 0.8 * t_roll {
            let decel = (v_a - s.particles.vel[0].x) / (t - t_a);
            assert!((decel / (MU * G) - 1.0).abs() < 0.01, "deceleration {decel}, mu g = {}", MU * G);
        }
        if t > 1.5 * t_roll {
            v_late.push(s.particles.vel[0].x);
        }
    }
    let v_roll = v_late.iter().sum::<f64>() / v_late.len() as f64;
    assert!((v_roll / (5.0 / 7.0 * V0) - 1.0).abs() < 0.01, "rolls at {v_roll}, 5/7 v0 = {}", 5.0 / 7.0 * V0);
    let w = s.particles.omega[0].y;
    assert!((w * R / v_roll - 1.0).abs() < 0.01, "rolling without slip: omega r = {}, v = {v_roll}", w * R);
}

#[test]
fn hertz_mindlin_slides_at_mu_g_then_rolls_at_five_sevenths() {
    slide_then_roll::<HertzLaw>();
}

#[test]
fn linear_law_slides_at_mu_g_then_rolls_at_five_sevenths() {
    slide_then_roll::<LinearLaw>();
}

/// A frictionless floor exerts no tangential force at all: the sphere keeps its launch speed
/// and no spin, exactly, and the contact's tangential spring stays unstretched (it would
/// hold -ct v_t / kt if the law capped a stretched spring to zero).
fn slides_on_without_friction<L: ContactLaw>(stretch: fn(&L::History) -> [f64; 3]) {
    let mat = paper_material(0.95);
    let m = mat.density * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let es = effective_modulus(mat.youngs_modulus, mat.poisson_ratio, mat.youngs_modulus, mat.poisson_ratio);
    let d_eq = (3.0 * m * G / (4.0 * es * R.sqrt())).powf(2.0 / 3.0);
    let b = Aabb::new(Vec3::new(-1e-3, -50.0 * R, 0.0), Vec3::new(1e-3, 50.0 * R, 10.0 * R));
    let mut s = sim::<L>(vec![Vec3::new(0.0, 0.0, R - d_eq)], vec![R], b, mat, wall(0.0), DampingMapping::Paper, 1e-8);
    s.particles.vel[0] = Vec3::new(V0, 0.0, 0.0);
    s.refresh();
    let g = Gravity::earth();
    let mut touching = 0;
    for k in 0..20_000 {
        s.step(&g, &mut NoGrowth);
        let f = s.particles.force[0];
        assert!(f.x == 0.0 && f.y == 0.0, "step {k}: tangential force {f:?}");
        touching += (f.z > 0.0) as usize;
    }
    assert!(touching > 2_000, "the sphere on the floor ({touching} steps in contact)");
    assert_eq!(s.particles.vel[0].x, V0);
    assert_eq!(s.particles.omega[0], Vec3::zeros());
    assert!(s.state().wall_history[0].iter().all(|h| stretch(h) == [0.0; 3]), "a stretched spring");
}

#[test]
fn hertz_mindlin_on_a_frictionless_floor_slides_on() {
    slides_on_without_friction::<HertzLaw>(|h| h.1.xi);
}

#[test]
fn linear_law_on_a_frictionless_floor_slides_on() {
    slides_on_without_friction::<LinearLaw>(|h| h.1.xi);
}
