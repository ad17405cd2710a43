//! Containers beyond the box: a particle at rest on a cylinder's wall and on a mesh's faces
//! (at the Hertz overlap m g = F(overlap), once, also over a shared edge), particles kept
//! inside, and small FF and GP1 runs in a cylinder and a mesh die that come to rest with a
//! plausible porosity and every particle inside.

use crate::common::{R, paper_material};
use dem_core::analysis::{AnalysisOptions, analyze};
use dem_core::case::{Readers, Resolved, load_case_file, run_resolved};
use dem_core::contact::{ContactLaw, HertzLaw};
use dem_core::container::{Cylinder, MeshWall, Shape};
use dem_core::effects::{Gravity, NoGrowth};
use dem_core::material::{DampingMapping, Material, MixingOptions, PairTable, WallMaterial, effective_modulus};
use dem_core::particles::Particles;
use dem_core::protocol::Observer;
use dem_core::simulation::{Settings, Simulation};
use dem_core::walls::BoxWalls;
use dem_core::{Aabb, Vec3};
use std::path::Path;
use std::sync::Arc;

/// A simulation of one particle at `x` in the box `bounds` (faces `active`) with the side
/// wall `shape`, friction and strong damping so that it settles.
fn one<L: ContactLaw>(x: Vec3, bounds: Aabb, active: [bool; 6], shape: Shape) -> Simulation<L> {
    let mat = Material { friction: 0.3, ..paper_material(0.3) };
    let wall = WallMaterial { friction: 0.3, ..WallMaterial::default() };
    let eta = |e| L::damping_factors(e, DampingMapping::Paper);
    let table = PairTable::with_side(&[mat], &[wall; 6], Some(&wall), MixingOptions::default(), eta).unwrap();
    let p = Particles::new(vec![x], vec![R], vec![0], &[mat]).unwrap();
    let walls = BoxWalls { active, ..BoxWalls::closed(bounds) };
    Simulation::new_in(p, walls, Some(shape), table, Settings { dt: 2e-9, skin: 0.2 * R, max_radius: 0.0 }).unwrap()
}

/// The overlap at which a Hertz wall contact bears the particle's weight under `g`.
fn hertz_rest_overlap(g: f64) -> f64 {
    let m = Material::paper();
    let mass = m.density * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let es = effective_modulus(m.youngs_modulus, m.poisson_ratio, m.youngs_modulus, m.poisson_ratio);
    (3.0 * mass * g / (4.0 * es * R.sqrt())).powf(2.0 / 3.0)
}

fn settle<L: ContactLaw>(sim: &mut Simulation<L>, g: Vec3, steps: usize) {
    for _ in 0..steps {
        sim.step(&Gravity(g), &mut NoGrowth);
    }
}

#[test]
fn a_particle_rests_on_the_cylinder_wall_at_the_hertz_overlap() {
    // Gravity along +x, 1000 g (an overlap well above rounding), presses it on the side wall.
    let cyl = Cylinder { center: [1e-4, -2e-4], radius: 10.0 * R };
    let bounds = cyl.bounds(0.0, 20.0 * R);
    let mut active = [false; 6];
    active[4] = true;
    let g = 1000.0 * 9.81;
    let x = Vec3::new(1e-4 + 9.0 * R, -2e-4, 10.0 * R);
    let mut sim = one::<HertzLaw>(x, bounds, active, Shape::Cylinder(cyl));
    settle(&mut sim, Vec3::new(g, 0.0, 0.0), 40_000);
    let want = hertz_rest_overlap(g);
    let got = R - cyl.clearance(&sim.particles.pos[0]);
    assert!((got / want - 1.0).abs() < 0.01, "overlap {got:e}, Hertz {want:e}");
    assert!(sim.particles.vel[0].norm() < 1e-6, "at rest: {:e}", sim.particles.vel[0].norm());
}

/// A closed box as a mesh of 12 triangles, outward.
fn box_mesh(b: &Aabb) -> MeshWall {
    let c = |i: usize| Vec3::new([b.lo.x, b.hi.x][i & 1], [b.lo.y, b.hi.y][(i >> 1) & 1], [b.lo.z, b.hi.z][i >> 2]);
    let v: Vec<Vec3> = (0..8).map(c).collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let t = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    MeshWall::new(v, t, "test", "box").unwrap()
}

#[test]
fn a_particle_rests_on_a_mesh_face_and_on_its_diagonal_at_the_same_overlap() {
    let b = Aabb::from_size(20.0 * R, 20.0 * R, 20.0 * R);
    let mesh = Arc::new(box_mesh(&b));
    let g = 1000.0 * 9.81;
    let want = hertz_rest_overlap(g);
    // Inside one floor triangle, then on the diagonal the floor's two triangles share: one
    // contact either way (the flat join adds none), so the same overlap.
    for (xy, place) in [((14.0, 5.0), "face"), ((10.0, 10.0), "shared edge")] {
        let x = Vec3::new(xy.0 * R, xy.1 * R, R);
        let mut sim = one::<HertzLaw>(x, b, [false; 6], Shape::Mesh(mesh.clone()));
        settle(&mut sim, Vec3::new(0.0, 0.0, -g), 40_000);
        let got = R - sim.particles.pos[0].z;
        assert!((got / want - 1.0).abs() < 0.01, "{place}: overlap {got:e}, Hertz {want:e}");
    }
}

/// Runs a shipped case of `cases/shapes/quick` with `set`, checks every particle inside the
/// side wall and the porosity in `range`; returns the wall seconds.
fn run_shape(name: &str, set: &[&str], range: (f64, f64), max_bound: f64) -> f64 {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/shapes/quick").join(format!("{name}.toml"));
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let lc = load_case_file(&path, &set).unwrap();
    let res = Resolved::new(&lc, &Readers::none()).unwrap();
    struct Quiet;
    impl Observer for Quiet {}
    let out = run_resolved(&res, &lc.case.output, &mut Quiet).unwrap_or_else(|e| panic!("{name}: {e}"));
    let f = &out.final_state;
    let shape = f.shape.as_ref().expect("a side wall");
    for (i, (x, r)) in f.positions.iter().zip(&f.radii).enumerate() {
        assert!(shape.clearance(x) > -0.01 * r, "{name}: particle {i} outside the side wall");
        assert!(x.z > f.bounds.lo.z && x.z < f.bounds.hi.z, "{name}: particle {i} outside floor and top");
    }
    assert!(out.stages.last().unwrap().end_reason == "quiescent", "{name}: {:?}", out.stages);
    let a = analyze(&f.packing().unwrap(), &AnalysisOptions::default()).unwrap();
    assert!(a.porosity > range.0 && a.porosity < range.1, "{name}: porosity {}", a.porosity);
    assert!(a.porosity_lens_error_bound < max_bound, "{name}: bound {}", a.porosity_lens_error_bound);
    out.wall_seconds
}

#[test]
fn a_small_ff_in_a_cylinder_comes_to_rest_inside_at_a_plausible_porosity() {
    run_shape("cylinder_ff", &["particles.count=120", "container.height=0.3e-3"], (0.35, 0.6), 1e-3);
}

#[test]
fn a_small_gp1_in_a_cylinder_comes_to_rest_inside_at_a_plausible_porosity() {
    run_shape("cylinder_gp1", &["particles.count=200", "container.height=0.135e-3"], (0.35, 0.6), 1e-3);
}

#[test]
fn a_small_gp1_in_a_mesh_die_comes_to_rest_inside_at_a_plausible_porosity() {
    // The quick die at half its volume (a scale of 0.5^(1/3)) for half its particles.
    run_shape("mesh_gp1", &["particles.count=150", "container.mesh_scale=0.7937e-6"], (0.35, 0.5), 3e-3);
}

#[test]
fn a_bed_in_a_cylinder_resumes_bit_identically_with_its_wall_histories() {
    let cyl = Cylinder { center: [0.0, 0.0], radius: 5.0 * R };
    let bounds = cyl.bounds(0.0, 30.0 * R);
    let mut active = [false; 6];
    active[4] = true;
    let pos: Vec<Vec3> = (0..60)
        .map(|k| {
            let (ring, layer) = (k % 6, k / 6);
            let a = std::f64::consts::PI / 3.0 * ring as f64 + 0.3 * layer as f64;
            Vec3::new(4.0 * R * a.cos(), 4.0 * R * a.sin(), 1.1 * R + 2.2 * R * layer as f64)
        })
        .collect();
    let make = || {
        let mat = Material { friction: 0.3, ..paper_material(0.5) };
        let wall = WallMaterial { friction: 0.3, ..WallMaterial::default() };
        let eta = |e| HertzLaw::damping_factors(e, DampingMapping::Paper);
        let table = PairTable::with_side(&[mat], &[wall; 6], Some(&wall), MixingOptions::default(), eta).unwrap();
        let n = pos.len();
        let p = Particles::new(pos.clone(), vec![R; n], vec![0; n], &[mat]).unwrap();
        let walls = BoxWalls { active, ..BoxWalls::closed(bounds) };
        let settings = Settings { dt: 1e-8, skin: 0.2 * R, max_radius: 0.0 };
        Simulation::<HertzLaw>::new_in(p, walls, Some(Shape::Cylinder(cyl)), table, settings).unwrap()
    };
    let (mut a, mut b) = (make(), make());
    // Tilted, so that the bed leans on the wall.
    let g = Gravity(Vec3::new(3.0, 0.0, -9.81));
    for _ in 0..30_000 {
        a.step(&g, &mut NoGrowth);
        b.step(&g, &mut NoGrowth);
    }
    let mut bytes = Vec::new();
    ciborium::into_writer(&b.state(), &mut bytes).unwrap();
    let state: dem_core::simulation::SimState<HertzLaw> = ciborium::from_reader(&bytes[..]).unwrap();
    assert!(state.side_history.iter().any(|h| h.engaged()), "particles press on the side wall with friction");
    let table = b.table.clone();
    drop(b);
    let settings = Settings { dt: 1e-8, skin: 0.2 * R, max_radius: 0.0 };
    let mut b = Simulation::restore(state, Some(Shape::Cylinder(cyl)), table, settings).unwrap();
    for _ in 0..30_000 {
        a.step(&g, &mut NoGrowth);
        b.step(&g, &mut NoGrowth);
    }
    assert!(a.particles == b.particles, "continued run differs from the straight one");
}
