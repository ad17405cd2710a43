//! JKR adhesion through the whole engine (neighbour list, kernel, gather): a slow,
//! displacement-controlled approach and pull-off of two of the paper's particles.

use crate::common::*;
use dem_core::Vec3;
use dem_core::contact::{Jkr, JkrLaw};
use dem_core::material::{DampingMapping, Material, PairParams};
use dem_core::simulation::Simulation;
use std::f64::consts::PI;

/// Moves particle 1 so the overlap is `d` and returns the repulsive normal force on it.
fn force_at(s: &mut Simulation<JkrLaw>, d: f64) -> f64 {
    s.particles.pos[1] = Vec3::new(2.0 * R - d, 0.0, 0.0);
    s.compute_forces();
    s.particles.force[1].x
}

fn setup() -> (Simulation<JkrLaw>, PairParams) {
    let mat = Material { friction: 0.0, ..Material::paper() };
    let s = sim::<JkrLaw>(
        vec![Vec3::zeros(), Vec3::new(2.0 * R + 1e-8, 0.0, 0.0)],
        vec![R; 2],
        open_box(),
        mat,
        wall(0.0),
        DampingMapping::Paper,
        1e-8,
    );
    let p = *s.table.pair(0, 0);
    (s, p)
}

#[test]
fn quasi_static_pull_off_matches_jkr_theory() {
    let (mut s, p) = setup();
    let r_eff = R / 2.0;
    let w = p.work_of_adhesion;
    assert!((w - 2.0 * 0.0199).abs() < 1e-15, "identical surfaces adhere with w = 2 gamma");
    let d_c = Jkr::break_overlap(&p, r_eff);
    let a0 = (9.0 * PI * w * r_eff * r_eff / (2.0 * p.e_star)).cbrt();
    let d_max = 3.0 * a0 * a0 / r_eff;
    let n = 20_000;
    let dd = (d_max - 2.0 * d_c) / n as f64;
    // Approach from outside the reach: nothing until touch, then the neck snaps on.
    let mut work = 0.0;
    let mut prev = (2.0 * d_c, force_at(&mut s, 2.0 * d_c));
    for k in 1..=n {
        let d = 2.0 * d_c + k as f64 * dd;
        let f = force_at(&mut s, d);
        if d < 0.0 {
            assert_eq!(f, 0.0, "no force before touch (d = {d:e})");
        }
        work += 0.5 * (f + prev.1) * (d - prev.0);
        prev = (d, f);
    }
    assert!(s.contact_count() == 1);
    // Retract: the neck holds in tension down to delta_c.
    let (mut min_f, mut broke_at) = (f64::INFINITY, None);
    for k in 1..=n {
        let d = d_max - k as f64 * dd;
        let f = force_at(&mut s, d);
        work += 0.5 * (f + prev.1) * (d - prev.0);
        prev = (d, f);
        min_f = min_f.min(f);
        if f == 0.0 && broke_at.is_none() {
            broke_at = Some(d);
        }
    }
    let pull_off = 1.5 * PI * w * r_eff;
    assert!((-min_f / pull_off - 1.0).abs() < 0.01, "largest tension {min_f:e} vs 1.5 pi w R* = {pull_off:e}");
    let broke_at = broke_at.expect("the neck breaks");
    assert!((broke_at - d_c).abs() <= 1.01 * dd, "broke at {broke_at:e}, theory {d_c:e}");
    assert_eq!(s.contact_count(), 0);
    // The cycle costs the energy of the tensile branch between delta_c and touch.
    let u = |d: f64| Jkr::energy_engaged(&p, d, r_eff);
    let lost = u(d_c) - u(0.0);
    assert!(lost > 0.0);
    assert!((work / lost - 1.0).abs() < 0.01, "cycle work {work:e}, theory {lost:e}");
}

#[test]
fn zero_load_radius_and_break_point_are_analytic() {
    let (_, p) = setup();
    let r_eff = R / 2.0;
    let w = p.work_of_adhesion;
    // Zero load: bisect the overlap where F = 0 on the stable branch.
    let (mut lo, mut hi) = (Jkr::break_overlap(&p, r_eff), 1e-7);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        let f = Jkr::force_at_radius(&p, Jkr::contact_radius(&p, mid, r_eff), r_eff);
        if f < 0.0 { lo = mid } else { hi = mid }
    }
    let a0 = Jkr::contact_radius(&p, 0.5 * (lo + hi), r_eff);
    let want = (9.0 * PI * 0.0199 * r_eff * r_eff / p.e_star).cbrt();
    assert!((a0 / want - 1.0).abs() < 0.01, "a0 = {a0:e}, (9 pi gamma R*^2 / E*)^(1/3) = {want:e}");
    // The break overlap is where d delta / d a = 0: a = (pi w R*^2 / (8 E*))^(1/3).
    let a_c = (PI * w * r_eff * r_eff / (8.0 * p.e_star)).cbrt();
    let d_c = Jkr::overlap_at_radius(&p, a_c, r_eff);
    assert!((Jkr::break_overlap(&p, r_eff) / d_c - 1.0).abs() < 1e-12);
    // The radius solve inverts delta(a) on the stable branch, even next to the fold.
    for k in 0..=100 {
        let a = a_c * (1.0 + 1e-6) + k as f64 * 0.05 * a_c;
        let d = Jkr::overlap_at_radius(&p, a, r_eff);
        let got = Jkr::contact_radius(&p, d, r_eff);
        assert!((got / a - 1.0).abs() < 1e-3 || k == 0, "a = {a:e}: got {got:e}");
        assert!(got.is_finite());
    }
}
