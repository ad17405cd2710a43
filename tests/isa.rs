//! The step's kernels compiled for AVX2 + FMA (taken where the processor has them) against
//! their baseline x86-64 build: the same run, bit for bit, for every law and for growth. (Its own test
//! binary: the instruction-set choice is process-wide.)

mod common;

use common::*;
use dem_core::contact::{
    Cdt, ContactLaw, Epsd2, FrictionlessHertzLaw, FrictionlessJkrLaw, FrictionlessLinearLaw, HertzLaw, JkrLaw,
    LinearLaw, Rolled,
};
use dem_core::effects::{ExponentialGrowth, Gravity, Growth, NoGrowth};
use dem_core::material::{DampingMapping, Material, WallMaterial};
use dem_core::particles::Particles;
use dem_core::simulation::{Settings, Simulation};
use dem_core::walls::BoxWalls;

/// 300 steps of a dense jostled lattice in a closed box under gravity, on one thread;
/// with `grow`, the particles start at 0.97 of their radii and grow to them (the paper's
/// growth, which sets the radii inside the fused kick-drift pass).
/// `mat` is the particles' material; its rolling coefficient is the walls' too.
fn run_with<L: ContactLaw>(mat: Material, baseline: bool, grow: bool) -> (Particles, usize) {
    dem_core::isa::force_baseline(baseline);
    let (pos, rad, vel, omega, b) = jostled_lattice(12, 3);
    let n = pos.len();
    // Swollen 4%: most neighbours overlap, a few pairs deep.
    let rad: Vec<f64> = rad.iter().map(|r| 1.04 * r).collect();
    let start = if grow { rad.iter().map(|r| 0.97 * r).collect() } else { rad.clone() };
    let mut p = Particles::new(pos, start, vec![0; n], &[mat]).unwrap();
    p.vel = vel;
    p.omega = omega;
    p.sync_predicted();
    let table =
        table::<L>(mat, WallMaterial { rolling_friction: mat.rolling_friction, ..wall(0.2) }, DampingMapping::Paper);
    let settings = Settings { dt: 2e-8, skin: 0.1 * R, max_radius: if grow { 1.1 * R } else { 0.0 } };
    let mut sim = Simulation::<L>::new(p, BoxWalls::closed(b), table, settings).unwrap();
    // To full size in ~80 steps (T ln(1/0.97) = 1.5 us).
    let mut growth = ExponentialGrowth::new(rad, 0.97, 5e-5, 0.0);
    for _ in 0..300 {
        if grow {
            sim.step(&Gravity::earth(), &mut growth);
        } else {
            sim.step(&Gravity::earth(), &mut NoGrowth);
        }
    }
    assert!(!grow || growth.done(), "the particles must reach full size");
    let contacts = sim.contact_count();
    dem_core::isa::force_baseline(false);
    (sim.particles, contacts)
}

fn same_bits<L: ContactLaw>(surface_energy: f64, grow: bool) {
    same_bits_with::<L>(Material { surface_energy, ..paper_material(0.5) }, grow)
}

fn same_bits_with<L: ContactLaw>(mat: Material, grow: bool) {
    let (wide, contacts) = run_with::<L>(mat, false, grow);
    let (base, _) = run_with::<L>(mat, true, grow);
    // (A swollen lattice springs apart: after 300 steps about a quarter of a contact per
    // particle is left, a little less with rolling resistance.)
    assert!(5 * contacts > wide.len(), "the lattice must stay in contact ({contacts} contacts, grow {grow})");
    let same = wide.pos == base.pos
        && wide.vel == base.vel
        && wide.omega == base.omega
        && wide.force == base.force
        && wide.radius == base.radius
        && wide.inv_inertia == base.inv_inertia;
    assert!(same, "{}: the {} kernels and the baseline ones give different runs", L::name(), dem_core::isa::name());
}

/// One test (the choice is process-wide, and tests run side by side): all three laws, their
/// frictionless forms (whose bodies do not turn), both rolling models, the paper's growth, and
/// whether the wide kernels ran at all.
#[test]
fn wide_kernels_give_the_baseline_bits() {
    #[cfg(target_arch = "x86_64")]
    let wide = std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    let wide = false;
    dem_core::isa::force_baseline(false);
    if wide {
        assert_eq!(dem_core::isa::name(), "avx2+fma");
    } else {
        eprintln!("no AVX2 + FMA here: the checks compare the baseline with itself");
    }
    same_bits::<LinearLaw>(0.0, false);
    same_bits::<HertzLaw>(0.0, false);
    same_bits::<JkrLaw>(0.0199, false);
    same_bits::<HertzLaw>(0.0, true);
    same_bits::<FrictionlessLinearLaw>(0.0, false);
    same_bits::<FrictionlessHertzLaw>(0.0, false);
    same_bits::<FrictionlessHertzLaw>(0.0, true);
    same_bits::<FrictionlessJkrLaw>(0.0199, false);
    let rolling = Material { rolling_friction: 0.1, ..paper_material(0.5) };
    same_bits_with::<Rolled<HertzLaw, Epsd2>>(rolling, false);
    same_bits_with::<Rolled<HertzLaw, Cdt>>(rolling, true);
}
