//! The block-wise force pass against a plain reference: every touching pair found by brute
//! force, each law evaluated on its own and summed per particle. With ~3000 particles in six
//! blocks, a third of the pairs cross blocks, so a cross share that is lost, doubled or sent
//! to the wrong particle shows. Both sides start from empty contact history (the forces a
//! simulation evaluates when it is built).

use crate::common::*;
use dem_core::contact::{Cdt, ContactGeometry, ContactLaw, Epsd2, HertzLaw, JkrLaw, LinearLaw, Rolled, Spin};
use dem_core::material::{DampingMapping, Material, WallMaterial, effective_mass, effective_radius};
use dem_core::neighbor::brute_force_pairs;
use dem_core::particles::Particles;
use dem_core::simulation::{Settings, Simulation};
use dem_core::walls::{BoxWalls, PlateMotion};
use dem_core::{Aabb, Vec3};

fn check<L: ContactLaw>(surface_energy: f64, rolling_friction: f64) {
    let (pos, rad, vel, omega, b) = jostled_lattice(15, 7);
    let n = pos.len();
    let mat = Material { surface_energy, rolling_friction, ..paper_material(0.5) };
    let mut p = Particles::new(pos, rad, vec![0; n], &[mat]).unwrap();
    p.vel = vel;
    p.omega = omega;
    p.sync_predicted();
    let table = table::<L>(mat, wall(0.2), DampingMapping::Paper);
    let mut walls = BoxWalls::closed(b);
    walls.active = [false; 6];
    let settings = Settings { dt: 1e-8, skin: 0.1 * R, max_radius: 0.0 };
    let sim = Simulation::<L>::new(p.clone(), walls, table.clone(), settings).unwrap();
    assert!(sim.cross_pair_fraction() > 0.1, "the state must exercise cross-block pairs");

    let (mut force, mut torque) = (vec![Vec3::zeros(); n], vec![Vec3::zeros(); n]);
    let (mut touching, mut rolling) = (0, 0.0);
    let reach = 0.05 * R;
    for (i, j) in brute_force_pairs(&p.pos, &p.radius, reach) {
        let (i, j) = (i as usize, j as usize);
        let d = p.pos[j] - p.pos[i];
        let dist = d.norm();
        let normal = d / dist;
        let overlap = p.radius[i] + p.radius[j] - dist;
        let (l_i, l_j) = (p.radius[i] - 0.5 * overlap, p.radius[j] - 0.5 * overlap);
        let v_rel = p.vel[i] - p.vel[j] + (l_i * p.omega[i] + l_j * p.omega[j]).cross(&normal);
        let r_eff = effective_radius(p.radius[i], p.radius[j]);
        let g = ContactGeometry::new(overlap, normal, r_eff, effective_mass(p.mass[i], p.mass[j]), v_rel);
        let mut h = L::History::default();
        let spin = Spin::pair(p.omega[i], p.mass[i], p.radius[i], p.omega[j], p.mass[j], p.radius[j]);
        if let Some(c) = L::evaluate(table.pair(0, 0), &g, &spin, &mut h, 1e-8) {
            touching += 1;
            force[i] += c.force;
            force[j] -= c.force;
            torque[i] += l_i * c.torque_dir + c.rolling_torque;
            torque[j] += l_j * c.torque_dir - c.rolling_torque;
            rolling += c.rolling_torque.norm();
        }
    }
    assert!(touching > n, "{touching} contacts among {n} particles");
    assert_eq!(rolling > 0.0, L::ROLLS, "{}: rolling torques {rolling:e}", L::name());
    let scale_f = force.iter().map(|f| f.norm()).fold(0.0, f64::max);
    let scale_t = torque.iter().map(|t| t.norm()).fold(0.0, f64::max);
    for i in 0..n {
        let df = (sim.particles.force[i] - force[i]).norm() / scale_f;
        assert!(
            df < 1e-12,
            "{}: particle {i}: force {:?} vs reference {:?}",
            L::name(),
            sim.particles.force[i],
            force[i]
        );
        if L::ROTATES {
            let dt = (sim.particles.torque[i] - torque[i]).norm() / scale_t;
            assert!(dt < 1e-12, "{}: particle {i}: torque differs by {dt:e}", L::name());
        }
    }
}

#[test]
fn block_pass_equals_reference_sum_hertz_mindlin() {
    check::<HertzLaw>(0.0, 0.0);
}

#[test]
fn block_pass_equals_reference_sum_linear() {
    check::<LinearLaw>(0.0, 0.0);
}

#[test]
fn block_pass_equals_reference_sum_jkr() {
    check::<JkrLaw>(0.05, 0.0);
}

/// The rolling couples, on i and the opposite on j, through local and cross pairs alike.
#[test]
fn block_pass_equals_reference_sum_with_rolling_resistance() {
    check::<Rolled<HertzLaw, Epsd2>>(0.0, 0.1);
    check::<Rolled<HertzLaw, Cdt>>(0.0, 0.1);
    check::<Rolled<JkrLaw, Epsd2>>(0.05, 0.1);
    check::<Rolled<LinearLaw, Cdt>>(0.0, 0.1);
}

/// A pass evaluates a pair only within the law's reach, and for a non-adhesive law only
/// within the largest edge window the step's speeds allow (`pair_reach` in the force pass).
/// A fast pair just short of touch, inside its window, must still get its force, whatever
/// the other particles do; one just beyond its window none.
fn window_pair<L: ContactLaw>(gap_in_windows: f64) -> (Vec3, Option<Vec3>) {
    let v = 0.3; // m/s each, head on: a window of 0.5 * 2v * dt = v dt
    let dt = 1e-8;
    let gap = gap_in_windows * v * dt;
    let mat = paper_material(0.5);
    // The pair, and a still cluster far from it (they set nothing: the fastest speed is the pair's).
    let mut pos = vec![Vec3::new(5.0 * R, 5.0 * R, 5.0 * R), Vec3::new(7.0 * R + gap, 5.0 * R, 5.0 * R)];
    pos.extend((0..4).map(|k| Vec3::new(20.0 * R + 2.0 * R * k as f64, 20.0 * R, 20.0 * R)));
    let n = pos.len();
    let mut p = Particles::new(pos, vec![R; n], vec![0; n], &[mat]).unwrap();
    p.vel[0] = Vec3::new(v, 0.0, 0.0);
    p.vel[1] = Vec3::new(-v, 0.0, 0.0);
    p.sync_predicted();
    let table = table::<L>(mat, wall(0.2), DampingMapping::Paper);
    let mut walls = BoxWalls::closed(Aabb::from_size(40.0 * R, 40.0 * R, 40.0 * R));
    walls.active = [false; 6];
    let settings = Settings { dt, skin: 0.1 * R, max_radius: 0.0 };
    let sim = Simulation::<L>::new(p.clone(), walls, table.clone(), settings).unwrap();
    let g = ContactGeometry::new(-gap, Vec3::x(), 0.5 * R, 0.5 * p.mass[0], p.vel[0] - p.vel[1]);
    let want = L::evaluate(table.pair(0, 0), &g, &Spin::default(), &mut L::History::default(), dt).map(|c| c.force);
    (sim.particles.force[0], want)
}

#[test]
fn a_pair_inside_its_edge_window_keeps_its_force() {
    for gap in [0.2, 0.9] {
        let (got, want) = window_pair::<HertzLaw>(gap);
        let want = want.expect("inside the window the law gives a force");
        assert!(want.norm() > 0.0 && (got - want).norm() <= 1e-9 * want.norm(), "gap {gap}: {got:?} vs {want:?}");
    }
    let (got, want) = window_pair::<LinearLaw>(0.5);
    assert!(want.is_some_and(|w| (got - w).norm() <= 1e-9 * w.norm() && w.norm() > 0.0), "linear: {got:?}");
    let (got, want) = window_pair::<HertzLaw>(1.1);
    assert!(want.is_none() && got == Vec3::zeros(), "beyond the window no force: {got:?}");
}

/// 400 steps of `p` in a closed box under gravity with growth `g`, on a pool of `threads`,
/// the plate coming down onto the top layer and stopping 0.1 R into it: the particles, the
/// neighbour-list builds and the final contacts. Hertz-Mindlin, or law `L` with rolling
/// coefficient `mu_r` (particles and walls).
fn steps_on<G: dem_core::effects::Growth + Send>(
    threads: usize,
    p: &Particles,
    b: Aabb,
    settings: Settings,
    g: G,
) -> (Particles, u64, usize) {
    steps_of::<HertzLaw, G>(threads, p, b, settings, g, 0.0)
}

fn steps_of<L: ContactLaw, G: dem_core::effects::Growth + Send>(
    threads: usize,
    p: &Particles,
    b: Aabb,
    settings: Settings,
    mut g: G,
    mu_r: f64,
) -> (Particles, u64, usize) {
    let mat = Material { rolling_friction: mu_r, ..paper_material(0.5) };
    let table = table::<L>(mat, WallMaterial { rolling_friction: mu_r, ..wall(0.2) }, DampingMapping::Paper);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let mut walls = BoxWalls::closed(b);
    // The top layer's surfaces are R below the lid.
    walls.plate = PlateMotion { velocity: -3.0, stop_at: Some(b.hi.z - 1.1 * R), servo: None };
    pool.install(|| {
        let mut sim = Simulation::<L>::new(p.clone(), walls, table, settings).unwrap();
        let mut pressed = false;
        for _ in 0..400 {
            sim.step(&dem_core::effects::Gravity::earth(), &mut g);
            pressed |= sim.plate_force() > 0.0;
        }
        assert!(pressed, "the plate must press on the particles");
        assert_eq!(sim.walls.top(), b.hi.z - 1.1 * R, "the plate must stop");
        let (builds, contacts) = (sim.neighbors().builds(), sim.contact_count());
        (sim.particles, builds, contacts)
    })
}

/// A growth that is "on" (so the step takes its separate kick-drift, packing and
/// displacement passes) but changes no size.
struct SameSize;
impl dem_core::effects::Growth for SameSize {
    const ON: bool = true;
    fn apply(&mut self, _: f64, _: &mut Particles) {}
    fn done(&self) -> bool {
        true
    }
}

/// A step without growth fuses kick, drift, packing and the neighbour check into one pass;
/// with growth they are separate. Both must give the same run, bit for bit, on one thread
/// and on two (the dense lattice splits its passes across the pool), walls, plate and
/// gravity on, through several neighbour-list rebuilds.
#[test]
fn fused_and_separate_step_passes_agree_bitwise() {
    use dem_core::effects::NoGrowth;
    let (pos, rad, vel, omega, b) = jostled_lattice(15, 11);
    let n = pos.len();
    let mat = paper_material(0.5);
    let mut p = Particles::new(pos, rad, vec![0; n], &[mat]).unwrap();
    p.vel = vel.iter().map(|v| v * 20.0).collect();
    p.omega = omega;
    p.sync_predicted();
    let settings = Settings { dt: 2e-8, skin: 0.1 * R, max_radius: 0.0 };
    let run = |threads: usize, fused: bool| {
        let (q, builds, _) = if fused {
            steps_on(threads, &p, b, settings, NoGrowth)
        } else {
            steps_on(threads, &p, b, settings, SameSize)
        };
        (q, builds)
    };
    let (reference, builds) = run(1, false);
    assert!(builds >= 3, "the run must rebuild its list a few times (built {builds} times)");
    assert!(reference.vel.iter().zip(&vel).any(|(a, b)| a != b));
    for (threads, fused) in [(1, true), (2, true), (2, false)] {
        let (p, _) = run(threads, fused);
        assert!(
            p.pos == reference.pos
                && p.vel == reference.vel
                && p.omega == reference.omega
                && p.force == reference.force,
            "{threads} thread(s), fused {fused}: the run differs from the separate passes on one thread"
        );
    }
}

/// The paper's growth through `Growth::apply` (its own pass between kick-drift and the
/// neighbour check), as a growth of any other form would run.
struct ViaApply(dem_core::effects::ExponentialGrowth);
impl dem_core::effects::Growth for ViaApply {
    const ON: bool = true;
    fn apply(&mut self, t: f64, p: &mut Particles) {
        self.0.apply(t, p)
    }
    fn done(&self) -> bool {
        self.0.done()
    }
}

/// The paper's growth sets the radii inside the fused kick-drift pass; through `apply` it
/// has a pass of its own. Same run, bit for bit, on one thread and two, while the
/// particles grow into contact and the list is rebuilt for their growth.
#[test]
fn growth_in_the_fused_pass_agrees_bitwise_with_its_own_pass() {
    use dem_core::effects::ExponentialGrowth;
    let (pos, rad, vel, omega, b) = jostled_lattice(15, 5);
    let n = pos.len();
    let mat = paper_material(0.5);
    let start: Vec<f64> = rad.iter().map(|r| 0.9 * r).collect();
    let mut p = Particles::new(pos, start, vec![0; n], &[mat]).unwrap();
    p.vel = vel;
    p.omega = omega;
    p.sync_predicted();
    let settings = Settings { dt: 2e-8, skin: 0.1 * R, max_radius: 1.08 * R };
    // From 0.9 of the targets to full size in ~260 steps (T ln(1/0.9) = 5.3 us), the
    // targets 4% over the lattice's touching size.
    let target: Vec<f64> = rad.iter().map(|r| 1.04 * r).collect();
    let law = ExponentialGrowth::new(target.clone(), 0.9, 5e-5, 0.0);
    let run = |threads: usize, fused: bool| {
        if fused {
            steps_on(threads, &p, b, settings, law.clone())
        } else {
            steps_on(threads, &p, b, settings, ViaApply(law.clone()))
        }
    };
    let (reference, builds, contacts) = run(1, false);
    assert!(builds >= 3, "growth must rebuild the list a few times (built {builds} times)");
    assert!(3 * contacts > n, "the particles must grow into contact ({contacts} contacts)");
    assert!(reference.radius == target, "the particles must reach their targets");
    for (threads, fused) in [(1, true), (2, true), (2, false)] {
        let (q, _, _) = run(threads, fused);
        let same = q.pos == reference.pos
            && q.vel == reference.vel
            && q.omega == reference.omega
            && q.force == reference.force
            && q.radius == reference.radius
            && q.inv_mass == reference.inv_mass
            && q.inv_inertia == reference.inv_inertia;
        assert!(same, "{threads} thread(s), fused {fused}: the run differs from growth in its own pass on one thread");
    }
}

/// With rolling resistance (both models), runs do not depend on the threads, and the fused
/// and separate step passes agree: bit for bit, as without it.
#[test]
fn rolling_runs_are_bit_identical_across_threads_and_passes() {
    let (pos, rad, vel, omega, b) = jostled_lattice(15, 11);
    let n = pos.len();
    let mat = paper_material(0.5);
    let mut p = Particles::new(pos, rad, vec![0; n], &[mat]).unwrap();
    p.vel = vel.iter().map(|v| v * 20.0).collect();
    p.omega = omega;
    p.sync_predicted();
    let settings = Settings { dt: 2e-8, skin: 0.1 * R, max_radius: 0.0 };
    fn compare<L: ContactLaw>(p: &Particles, b: Aabb, settings: Settings) {
        let run = |threads: usize, fused: bool, mu_r: f64| {
            if fused {
                steps_of::<L, _>(threads, p, b, settings, dem_core::effects::NoGrowth, mu_r).0
            } else {
                steps_of::<L, _>(threads, p, b, settings, SameSize, mu_r).0
            }
        };
        let reference = run(1, false, 0.2);
        // The rolling part acts: the same run without its coefficient differs.
        assert!(run(1, false, 0.0).omega != reference.omega, "{}: rolling changed nothing", L::name());
        for (threads, fused) in [(1, true), (2, true), (2, false)] {
            let q = run(threads, fused, 0.2);
            assert!(
                q.pos == reference.pos
                    && q.vel == reference.vel
                    && q.omega == reference.omega
                    && q.force == reference.force,
                "{}: {threads} thread(s), fused {fused}: the run differs from one thread's",
                L::name()
            );
        }
    }
    compare::<Rolled<HertzLaw, Epsd2>>(&p, b, settings);
    compare::<Rolled<HertzLaw, Cdt>>(&p, b, settings);
}
