//! The impact cases of `cases/impact/` (one of the paper's particles on the floor, gravity
//! off) through the whole case path, against the closed-form rebound: head-on, the speed
//! times the restitution; oblique beyond the sliding limit (Maw, Barber & Fawcett 1976:
//! tan(angle) > 7/2 mu (1 + e)), Coulomb's impulse mu (1 + e) m v_n along the floor and its
//! torque about the centre.

use dem_core::case::{Readers, Resolved, RunOutcome, load_case_file, run_resolved};
use dem_core::protocol::Observer;
use std::path::Path;

struct Quiet;
impl Observer for Quiet {}

fn run_impact(name: &str) -> (Resolved, RunOutcome) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/impact").join(format!("{name}.toml"));
    let lc = load_case_file(&path, &[]).unwrap();
    let res = Resolved::new(&lc, &Readers::files()).unwrap();
    let out = run_resolved(&res, &lc.case.output, &mut Quiet).unwrap_or_else(|e| panic!("{name}: {e}"));
    (res, out)
}

fn close(what: &str, got: f64, want: f64, rel: f64) {
    assert!((got - want).abs() <= rel * want.abs(), "{what}: {got} against the closed form {want} (within {rel})");
}

#[test]
fn a_head_on_impact_rebounds_at_the_restitution() {
    let (res, out) = run_impact("normal_wall");
    let e = res.material.restitution;
    let f = &out.final_state;
    let (v, w) = (f.velocities[0], f.angular_velocities[0]);
    close("rebound speed", v.z, e * 0.1, 1e-3);
    assert!(v.x == 0.0 && v.y == 0.0 && w.norm() == 0.0, "a head-on impact stays head-on: {v:?} {w:?}");
    assert!(f.positions[0].z > f.radii[0], "off the floor again");
    assert_eq!(out.stages.last().unwrap().end_reason, "t_end");
}

#[test]
fn an_oblique_impact_beyond_the_sliding_limit_loses_coulombs_impulse() {
    let (res, out) = run_impact("oblique_wall");
    let (e, mu) = (res.material.restitution, res.walls[4].friction);
    let (vt, vn, r) = (0.2, 0.1, res.radii[0]);
    assert!(vt / vn > 3.5 * mu * (1.0 + e), "the case must slide throughout for the closed form to hold");
    let f = &out.final_state;
    let (v, w) = (f.velocities[0], f.angular_velocities[0]);
    close("normal rebound", v.z, e * vn, 1e-3);
    close("tangential rebound", v.x, vt - mu * (1.0 + e) * vn, 1e-3);
    close("spin", w.y, 2.5 * mu * (1.0 + e) * vn / r, 2e-3);
    assert!(v.y.abs() < 1e-15 && w.x.abs() < 1e-9 && w.z.abs() < 1e-9, "no motion out of the plane: {v:?} {w:?}");
}
