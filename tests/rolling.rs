//! Rolling resistance against closed forms, for both models (CDT and EPSD2) on Hertz-Mindlin.
//!
//! A solid sphere (I = 2/5 m R^2) rolling without slip on a plane, resisted by the torque
//! M_r = mu_r R F_n (F_n = m g; a wall's R* is the radius): m a = F_t and
//! I a / R = -F_t R - M_r give a = -M_r R / (I + m R^2) = -(5/7) mu_r g, so from v0 it stops
//! after d = v0^2 / (2 a) = 7 v0^2 / (10 mu_r g).
//!
//! On a plane tilted by theta, at rest, friction holds the sphere with F_t = m g sin(theta)
//! (it must not slide: mu >= tan(theta)) and the rolling torque must balance F_t's moment
//! F_t R: m g sin(theta) R <= mu_r R m g cos(theta), i.e. it stays at rest exactly when
//! tan(theta) <= mu_r (with the lever R - delta/2 of the contact point, tan(theta) <=
//! mu_r R / (R - delta/2), a relative 1e-7 here). Above it, it rolls down at
//! a = g (sin(theta) - mu_r cos(theta)) / 1.4.

use crate::common::*;
use dem_core::contact::{Cdt, ContactGeometry, ContactLaw, Epsd2, HertzLaw, Rolled, Spin};
use dem_core::effects::{Gravity, NoGrowth};
use dem_core::material::{DampingMapping, Material, WallMaterial, effective_modulus};
use dem_core::simulation::Simulation;
use dem_core::{Aabb, Vec3};

const G: f64 = 9.81;
const DT: f64 = 2e-8;
/// Sliding friction of the floor: enough that the sphere never slides in these tests.
const MU: f64 = 0.5;

type CdtLaw = Rolled<HertzLaw, Cdt>;
type Epsd2Law = Rolled<HertzLaw, Epsd2>;

fn mass() -> f64 {
    paper_material(0.5).density * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

/// One sphere resting on the floor of a long box under gravity `g` (rolling coefficient
/// `mu_r` against the floor, none against the other walls, which it never reaches), at the
/// Hertz overlap of its normal load.
fn on_floor<L: ContactLaw>(g: Vec3, mu_r: f64) -> Simulation<L> {
    let mat = Material { rolling_friction: mu_r, ..paper_material(0.5) };
    let es = effective_modulus(mat.youngs_modulus, mat.poisson_ratio, mat.youngs_modulus, mat.poisson_ratio);
    let d_eq = (3.0 * mass() * g.z.abs() / (4.0 * es * R.sqrt())).powf(2.0 / 3.0);
    let b = Aabb::new(Vec3::new(-1e-3, -50.0 * R, 0.0), Vec3::new(1e-3, 50.0 * R, 10.0 * R));
    let floor = WallMaterial { friction: MU, rolling_friction: mu_r, ..WallMaterial::default() };
    let mut walls = [WallMaterial { friction: MU, ..WallMaterial::default() }; 6];
    walls[4] = floor;
    let table = dem_core::material::PairTable::new(&[mat], &walls, Default::default(), |e| {
        L::damping_factors(e, DampingMapping::Paper)
    })
    .unwrap();
    let particles =
        dem_core::particles::Particles::new(vec![Vec3::new(0.0, 0.0, R - d_eq)], vec![R], vec![0], &[mat]).unwrap();
    let settings = dem_core::simulation::Settings { dt: DT, skin: 0.2 * R, max_radius: 0.0 };
    Simulation::new(particles, dem_core::walls::BoxWalls::closed(b), table, settings).unwrap()
}

/// Launches the sphere rolling without slip at `v0` along x and returns how far it got and
/// when it stopped (its velocity first at or below zero), or where it was after `t_max`.
fn roll<L: ContactLaw>(mu_r: f64, v0: f64, t_max: f64) -> (f64, Option<f64>) {
    let mut s = on_floor::<L>(Vec3::new(0.0, 0.0, -G), mu_r);
    // The contact point is R - delta/2 below the centre (the centre is R - delta above the floor).
    let lever = 0.5 * (R + s.particles.pos[0].z);
    s.particles.vel[0] = Vec3::new(v0, 0.0, 0.0);
    s.particles.omega[0] = Vec3::new(0.0, v0 / lever, 0.0);
    s.refresh();
    let g = Gravity::earth();
    let x0 = s.particles.pos[0].x;
    while s.time < t_max {
        s.step(&g, &mut NoGrowth);
        if s.particles.vel[0].x <= 0.0 {
            return (s.particles.pos[0].x - x0, Some(s.time));
        }
    }
    (s.particles.pos[0].x - x0, None)
}

fn stops_after_the_closed_form_distance<L: ContactLaw>() {
    let (mu_r, v0) = (0.3, 5e-3);
    let a = 5.0 / 7.0 * mu_r * G;
    let (d_want, t_want) = (v0 * v0 / (2.0 * a), v0 / a);
    let (d, t) = roll::<L>(mu_r, v0, 2.0 * t_want);
    let t = t.unwrap_or_else(|| panic!("{}: still rolling after {:e} s", L::name(), 2.0 * t_want));
    println!("{}: stopped after {d:e} m at {t:e} s; closed form {d_want:e} m at {t_want:e} s", L::name());
    assert!((d / d_want - 1.0).abs() < 1e-4, "{}: stopped after {d:e} m, closed form {d_want:e} m", L::name());
    assert!((t / t_want - 1.0).abs() < 1e-3, "{}: stopped at {t:e} s, closed form {t_want:e} s", L::name());
}

#[test]
fn cdt_stops_a_rolling_sphere_after_the_closed_form_distance() {
    stops_after_the_closed_form_distance::<CdtLaw>();
}

#[test]
fn epsd2_stops_a_rolling_sphere_after_the_closed_form_distance() {
    stops_after_the_closed_form_distance::<Epsd2Law>();
}

#[test]
fn without_rolling_resistance_the_sphere_rolls_on() {
    let (mu_r, v0) = (0.3, 5e-3);
    let a = 5.0 / 7.0 * mu_r * G;
    // The same coefficients, a law without the rolling part.
    let (d, t) = roll::<HertzLaw>(mu_r, v0, 1.5 * v0 / a);
    assert!(t.is_none(), "stopped at {t:?}");
    // Nearly at v0 throughout: twice the distance the rolling resistance would allow and more.
    assert!(d > 2.9 * v0 * v0 / (2.0 * a), "{d:e} m");
}

/// The sphere released at rest on a plane tilted by atan(`tan_theta`) (gravity tilted in
/// x-z), for `t`: its displacement along the slope (positive: downhill) and its acceleration
/// over the second half of `t` (from its velocities: the release, while the tangential spring
/// first loads, gives it a small velocity of its own, ~1e-6 m/s, that the displacement keeps).
fn on_incline<L: ContactLaw>(mu_r: f64, tan_theta: f64, t: f64) -> (f64, f64) {
    let theta = tan_theta.atan();
    let g = Vec3::new(G * theta.sin(), 0.0, -G * theta.cos());
    let mut s = on_floor::<L>(g, mu_r);
    s.refresh();
    let x0 = s.particles.pos[0].x;
    let mut half = None;
    while s.time < t {
        s.step(&Gravity(g), &mut NoGrowth);
        if half.is_none() && s.time >= 0.5 * t {
            half = Some((s.time, s.particles.vel[0].x));
        }
    }
    let (t_half, v_half) = half.unwrap();
    (s.particles.pos[0].x - x0, (s.particles.vel[0].x - v_half) / (s.time - t_half))
}

fn holds_below_the_critical_angle_and_rolls_above<L: ContactLaw>() {
    let (mu_r, t) = (0.2, 4e-3);
    // At 0.9 of the critical slope: at rest. CDT creeps by STOP_STEPS g sin(theta) dt^2 / 0.4 a
    // step (its documented price, 4e-9 m over the run); EPSD2's springs deflect by 1e-12 m.
    let (held, _) = on_incline::<L>(mu_r, 0.9 * mu_r, t);
    assert!(held.abs() < 1e-3 * R, "{}: moved {held:e} m below the critical angle", L::name());
    // At 1.1 of it: rolls away, at the closed form's acceleration (which, the difference of
    // two near terms, magnifies an error in the rolling torque tenfold).
    let tan_theta = 1.1 * mu_r;
    let theta = tan_theta.atan();
    let a_want = G * (theta.sin() - mu_r * theta.cos()) / 1.4;
    let (rolled, a) = on_incline::<L>(mu_r, tan_theta, t);
    println!(
        "{}: held within {held:e} m; above the critical angle rolled {rolled:e} m at {a:e} m/s2, closed form \
         {a_want:e} m/s2",
        L::name()
    );
    assert!((a / a_want - 1.0).abs() < 1e-4, "{}: rolls down at {a:e} m/s2, closed form {a_want:e}", L::name());
    assert!(rolled > 50.0 * 1e-3 * R, "{}: rolled {rolled:e} m", L::name());
}

#[test]
fn cdt_holds_a_sphere_on_an_incline_below_the_critical_angle_only() {
    holds_below_the_critical_angle_and_rolls_above::<CdtLaw>();
}

#[test]
fn epsd2_holds_a_sphere_on_an_incline_below_the_critical_angle_only() {
    holds_below_the_critical_angle_and_rolls_above::<Epsd2Law>();
}

#[test]
fn without_rolling_resistance_the_sphere_rolls_down_any_incline() {
    let (_, a) = on_incline::<HertzLaw>(0.2, 0.02, 2e-3);
    let want = G * 0.02f64.atan().sin() / 1.4;
    assert!((a / want - 1.0).abs() < 1e-4, "rolls down at {a:e} m/s2, closed form {want:e}");
}

/// A particle-particle contact held at a fixed overlap (two paper particles, R* = R/2),
/// normal along z, the pair's relative spin `omega` in the tangent plane: the EPSD2 spring.
#[test]
fn epsd2_spring_gives_k_r_times_the_angle_until_its_cap() {
    let mu_r = 0.1;
    let mat = Material { rolling_friction: mu_r, ..paper_material(0.5) };
    let t = table::<Epsd2Law>(mat, wall(0.0), DampingMapping::Paper);
    let p = t.pair(0, 0);
    let (r_eff, m_eff, overlap) = (0.5 * R, 0.5 * mass(), 1e-8);
    let g = ContactGeometry::new(overlap, Vec3::z(), r_eff, m_eff, Vec3::zeros());
    let a = (r_eff * overlap).sqrt();
    let k_r = 8.0 * p.g_star * a * r_eff * r_eff;
    let fn0 = 4.0 / 3.0 * p.e_star * a * overlap;
    let cap = mu_r * r_eff * fn0;
    let w = 30.0;
    let spin = Spin::pair(Vec3::new(w, 0.0, 0.0), mass(), R, Vec3::zeros(), mass(), R);
    let mut h = Default::default();
    let mut capped = false;
    for k in 1..=4000 {
        let c = Epsd2Law::evaluate(p, &g, &spin, &mut h, DT).unwrap();
        let angle = w * DT * k as f64;
        let m = c.rolling_torque;
        assert!(m.y == 0.0 && m.z == 0.0, "the torque opposes the rolling, in the tangent plane: {m:?}");
        if k_r * angle < cap {
            assert!((m.x / (-k_r * angle) - 1.0).abs() < 1e-9, "step {k}: {:e} vs -k_r angle {:e}", m.x, -k_r * angle);
        } else {
            assert!((m.x / -cap - 1.0).abs() < 1e-12, "step {k}: {:e} beyond the cap {cap:e}", m.x);
            capped = true;
        }
    }
    assert!(capped, "the run must reach the cap");
    // A twist about the normal is not rolling: it loads no spring.
    let twist = Spin::pair(Vec3::new(0.0, 0.0, w), mass(), R, Vec3::zeros(), mass(), R);
    let mut h = Default::default();
    let c = Epsd2Law::evaluate(p, &g, &twist, &mut h, DT).unwrap();
    assert_eq!(c.rolling_torque, Vec3::zeros());
    // The stored torque follows the tangent plane as the pair turns, at its length.
    let mut h = Default::default();
    let m0 = Epsd2Law::evaluate(p, &g, &spin, &mut h, DT).unwrap().rolling_torque;
    let turned = Vec3::new(0.3f64.sin(), 0.0, 0.3f64.cos());
    let g2 = ContactGeometry::new(overlap, turned, r_eff, m_eff, Vec3::zeros());
    let m1 = Epsd2Law::evaluate(p, &g2, &Spin::default(), &mut h, DT).unwrap().rolling_torque;
    assert!(m1.dot(&turned).abs() < 1e-12 * m0.norm() && (m1.norm() / m0.norm() - 1.0).abs() < 1e-12, "{m1:?}");
    // Apart, the spring is forgotten.
    let apart = ContactGeometry::new(-1e-9, Vec3::z(), r_eff, m_eff, Vec3::zeros());
    assert!(Epsd2Law::evaluate(p, &apart, &spin, &mut h, DT).is_none());
    assert_eq!(h, Default::default());
}

/// CDT: the full torque mu_r R* F_n against the rolling, and near rest no more than stops
/// the pair's relative rolling in `STOP_STEPS` steps.
#[test]
fn cdt_torque_is_constant_against_the_rolling_and_stops_without_reversing() {
    use dem_core::contact::rolling::STOP_STEPS;
    let mu_r = 0.1;
    let mat = Material { rolling_friction: mu_r, ..paper_material(0.5) };
    let t = table::<CdtLaw>(mat, wall(0.0), DampingMapping::Paper);
    let p = t.pair(0, 0);
    let (r_eff, overlap) = (0.5 * R, 1e-8);
    let g = ContactGeometry::new(overlap, Vec3::z(), r_eff, 0.5 * mass(), Vec3::zeros());
    let fn0 = 4.0 / 3.0 * p.e_star * (r_eff * overlap).sqrt() * overlap;
    let cap = mu_r * r_eff * fn0;
    let inertia = 0.2 * mass() * R * R;
    for w in [Vec3::new(6e3, -8e3, 0.0), Vec3::new(3e-3, 4e-3, 0.0)] {
        let spin = Spin::pair(w, mass(), R, Vec3::zeros(), mass(), R);
        assert!((spin.inertia / inertia - 1.0).abs() < 1e-12);
        let m = CdtLaw::evaluate(p, &g, &spin, &mut Default::default(), DT).unwrap().rolling_torque;
        let want = cap.min(inertia * w.norm() / (STOP_STEPS * DT));
        assert!((m.norm() / want - 1.0).abs() < 1e-12 && (m.normalize() + w.normalize()).norm() < 1e-12, "{m:?}");
    }
    // One spin beyond the band where CDT would stop the pair within STOP_STEPS, one inside.
    assert!(inertia * 1e4 / (STOP_STEPS * DT) > cap && inertia * 5e-3 / (STOP_STEPS * DT) < cap);
}

/// A quick case through the whole run: without `contact.rolling`, or with it "none", the
/// law is the one without the rolling part (its name, its bits); a rolling model runs another
/// law, and another packing.
#[test]
fn a_case_without_rolling_runs_the_plain_law_bit_for_bit() {
    use dem_core::case::{Readers, Resolved, RunOutcome, load_case_file, run_resolved};
    struct Quiet;
    impl dem_core::protocol::Observer for Quiet {}
    let run = |set: &[&str]| -> RunOutcome {
        let mut set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        set.extend(["particles.count=60".to_string(), "protocol.t_end=0.003".to_string()]);
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/quick/hertz_gp1.toml");
        let lc = load_case_file(&path, &set).unwrap();
        let res = Resolved::new(&lc, &Readers::none()).unwrap();
        run_resolved(&res, &lc.case.output, &mut Quiet).unwrap()
    };
    let bits = |o: &RunOutcome| -> Vec<u64> {
        let f = &o.final_state;
        f.positions
            .iter()
            .chain(&f.velocities)
            .chain(&f.angular_velocities)
            .flat_map(|v| v.iter().map(|x| x.to_bits()))
            .collect()
    };
    let plain = run(&[]);
    let none = run(&["contact.rolling=none"]);
    assert_eq!(plain.contact_law, "hertz+viscous-no-tension+mindlin");
    assert_eq!(none.contact_law, plain.contact_law);
    assert_eq!(bits(&none), bits(&plain), "rolling = \"none\" changed the run");
    assert!(plain.steps > 10_000, "{} steps", plain.steps);
    for model in ["cdt", "epsd2"] {
        let rolling = run(&[&format!("contact.rolling={model}"), "material.rolling_friction=0.1"]);
        assert_eq!(rolling.contact_law, format!("hertz+viscous-no-tension+mindlin+{model}"));
        assert_ne!(bits(&rolling), bits(&plain), "{model}: rolling resistance changed nothing");
    }
}

/// What rolling resistance is for: 100 of the quick JKR case's particles (strongly adhesive)
/// poured into a 6 d x 6 d box and left to come to rest settle looser with it than without:
/// the bed stands taller (its particles' mean height, twice which is a uniform bed's height)
/// and each particle touches fewer others.
#[test]
fn a_cohesive_pile_with_rolling_resistance_settles_looser() {
    use dem_core::case::{Readers, Resolved, load_case_str, run_resolved};
    struct Quiet;
    impl dem_core::protocol::Observer for Quiet {}
    let text =
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/quick/jkr_ff.toml"))
            .unwrap();
    let (i, j) = (text.find("[protocol]").unwrap(), text.find("[output]").unwrap());
    let text =
        format!("{}[protocol]\nkind = \"run\"\nt_end = 0.05\nuntil_quiescent = true\n\n{}", &text[..i], &text[j..]);
    let pile = |set: &[&str]| -> (f64, f64) {
        let mut set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        set.extend(
            ["particles.count=100", "container.size=[0.15e-3, 0.15e-3, 0.2e-3]", "time.rayleigh_fraction=0.4"]
                .map(String::from),
        );
        let lc = load_case_str(&text, &set, "jkr pile", ".".into()).unwrap();
        let res = Resolved::new(&lc, &Readers::none()).unwrap();
        let out = run_resolved(&res, &lc.case.output, &mut Quiet).unwrap();
        assert_eq!(out.stages.last().unwrap().end_reason, "quiescent", "{:?}", out.stages);
        let f = &out.final_state;
        let mean_z = f.positions.iter().map(|x| x.z).sum::<f64>() / f.positions.len() as f64;
        let packing = dem_core::analysis::Packing::new(&f.positions, &f.radii, f.bounds).unwrap();
        let cn = dem_core::analysis::coordination(&packing, &Default::default()).unwrap().mean;
        (mean_z, cn)
    };
    let (z0, cn0) = pile(&[]);
    for model in ["epsd2", "cdt"] {
        let (z, cn) = pile(&[&format!("contact.rolling={model}"), "material.rolling_friction=0.1"]);
        println!("{model}: mean height {z:e} m vs {z0:e} m without; CN {cn:.3} vs {cn0:.3}");
        assert!(z > 1.04 * z0, "{model}: mean height {z:e} m, without rolling resistance {z0:e} m");
        assert!(cn < 0.95 * cn0, "{model}: CN {cn}, without rolling resistance {cn0}");
    }
}
