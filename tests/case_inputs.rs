//! Cases that read files: a GP box height taken from an FF result, initial states from the
//! anchors' LAMMPS data and from CSV; and the protocol state as serialisable data.

use dem_core::analysis::AnalysisOptions;
use dem_core::case::{Readers, Resolved, execute, load_case_file, load_case_str};
use dem_core::protocol::Observer;
use std::path::PathBuf;

struct Quiet;
impl Observer for Quiet {}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-case-inputs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn gp_height_from_an_ff_result() {
    let d = tmp("height");
    let ff = load_case_file(
        &root().join("cases/quick/hertz_ff.toml"),
        &["protocol.t_end=0.001".into(), "particles.count=40".into()],
    )
    .unwrap();
    let h5 = d.join("ff.h5");
    let done = execute(&ff, &h5, &mut Quiet, &AnalysisOptions::default()).unwrap();
    let top = done.outcome.final_state.bounds.hi.z;
    let set = vec![format!("container.height_from=\"{}\"", h5.display())];
    let gp = load_case_file(&root().join("cases/quick/hertz_gp1.toml"), &set).unwrap();
    let res = Resolved::new(&gp, &Readers::files()).unwrap();
    assert_eq!(res.bounds.hi.z, top, "the GP box top is the FF plate's final height");
}

#[test]
fn gp_seeds_from_the_anchor_lammps_file() {
    let data = ["../shared/anchors/data/gp1_init.data", "shared/anchors/data/gp1_init.data"]
        .iter()
        .map(|p| root().join(p))
        .find(|p| p.exists());
    let Some(data) = data else {
        eprintln!("skipped: ../shared/anchors not found");
        return;
    };
    let set = vec![
        format!("particles.initial_state=\"{}\"", data.display()),
        "container.size=[0.375e-3, 0.375e-3, 0.4746e-3]".into(),
        "material.youngs_modulus=6.3e9".into(),
    ];
    // `count` and `diameter` must go when a state file is given: drop them from the text.
    let text = std::fs::read_to_string(root().join("cases/quick/hertz_gp1.toml"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("count") && !l.starts_with("diameter"))
        .collect::<Vec<_>>()
        .join("\n");
    let lc = load_case_str(&text, &set, "gp1_init", root()).unwrap();
    let res = Resolved::new(&lc, &Readers::files()).unwrap();
    assert_eq!(res.radii.len(), 5000);
    // The file holds seeds of d/100: their final radius is 1/xi times theirs.
    assert!(res.radii.iter().all(|r| (r / 12.5e-6 - 1.0).abs() < 1e-9), "{}", res.radii[0]);
    assert!(res.given.is_some());
}

#[test]
fn ff_from_a_csv_state_keeps_its_velocities() {
    let d = tmp("csv");
    let mut csv = String::from("x,y,z,r,vx,vy,vz\n");
    for k in 0..20 {
        let (i, j) = (k % 4, k / 4);
        csv += &format!(
            "{},{},{},12.5e-6,0.0,0.0,-0.05\n",
            20e-6 + i as f64 * 30e-6,
            20e-6 + (j % 4) as f64 * 30e-6,
            100e-6 + j as f64 * 40e-6
        );
    }
    std::fs::write(d.join("state.csv"), csv).unwrap();
    let text = std::fs::read_to_string(root().join("cases/quick/linear_ff.toml"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("count") && !l.starts_with("diameter"))
        .collect::<Vec<_>>()
        .join("\n");
    let lc = load_case_str(
        &text,
        &["particles.initial_state=\"state.csv\"".into(), "protocol.t_end=2e-4".into()],
        "csv",
        d.clone(),
    )
    .unwrap();
    let done = execute(&lc, &d.join("out.h5"), &mut Quiet, &AnalysisOptions::default()).unwrap();
    assert_eq!(done.outcome.stages[0].end_reason, "read 20 particles from the initial state");
    // Falling at 0.05 m/s plus g t: after 2e-4 s nobody has touched anything yet.
    let vz = done.outcome.final_state.velocities[0].z;
    assert!((vz - (-0.05 - 9.81 * done.outcome.time)).abs() < 1e-9, "{vz}");
}

#[test]
fn protocol_state_round_trips_through_serde() {
    use dem_core::contact::ContactLaw;
    use dem_core::contact::HertzLaw;
    use dem_core::effects::GrowthLaw;
    use dem_core::material::{DampingMapping, Material, MixingOptions, PairTable, WallMaterial};
    use dem_core::particles::Particles;
    use dem_core::protocol::{
        FreeFall, FreeFallParams, GrowInPlace, GrowInPlaceParams, GrowthSchedule, Quiescence, Retime, RetimeTrigger,
    };
    use dem_core::simulation::{Settings, Simulation};
    use dem_core::step_policy::{ContactStep, StepPolicy};
    use dem_core::walls::BoxWalls;
    use dem_core::{Aabb, Vec3};
    let m = Material::paper();
    let p = Particles::new(vec![Vec3::repeat(5e-5)], vec![1e-5], vec![0], &[m]).unwrap();
    let t = PairTable::new(&[m], &[WallMaterial::default(); 6], MixingOptions::default(), |e| {
        HertzLaw::damping_factors(e, DampingMapping::Paper)
    })
    .unwrap();
    let sim = Simulation::<HertzLaw>::new(
        p,
        BoxWalls::closed(Aabb::from_size(1e-4, 1e-4, 1e-4)),
        t,
        Settings { dt: 1e-8, skin: 1e-6, max_radius: 0.0 },
    )
    .unwrap();
    let ff = FreeFall::new(
        FreeFallParams {
            plate_velocity: -2e-3,
            compaction_ratio: 0.943,
            target: Some(dem_core::protocol::CompressionTarget::Pressure {
                pressure: 1e3,
                gain: 2.0,
                max_velocity: 1e-3,
                tolerance: 0.01,
            }),
            plate_gap: 1e-6,
            quiescence: Quiescence::default(),
            relax_until_quiescent: true,
            t_end: 0.1,
            gravity: None,
            step_policy: StepPolicy::Fixed,
        },
        &sim,
    )
    .unwrap();
    let back: FreeFall = serde_json::from_str(&serde_json::to_string(&ff).unwrap()).unwrap();
    assert_eq!(back, ff);
    let params = GrowInPlaceParams {
        xi: 0.01,
        schedule: GrowthSchedule::Exponential { time_constant: 1e-3, retimes: [None; 3] },
        step_policy: StepPolicy::Fixed,
        gravity_during_growth: false,
        growth_gravity_scale: 1.0,
        quiescence: Quiescence::default(),
        t_end: 0.1,
        gravity: None,
        adaptive_step: true,
    };
    let gp = GrowInPlace::new(params, vec![1e-5], &sim).unwrap();
    let back: GrowInPlace = serde_json::from_str(&serde_json::to_string(&gp).unwrap()).unwrap();
    assert_eq!(back, gp);
    // The staged schedule and the contact step round-trip too (the growth law is an untagged
    // enum: each variant must read back as itself).
    let staged = GrowInPlaceParams {
        schedule: GrowthSchedule::Staged { rates: [100.0, 10.0, 30.0], thresholds: [0.5, 4.0], control_interval: 25 },
        step_policy: StepPolicy::Contacts(ContactStep {
            max_step: 4e-8,
            stability: 0.4,
            steps_per_collision: 10.0,
            interval: 25,
            min_step: 4e-11,
        }),
        adaptive_step: false,
        ..params
    };
    let gp = GrowInPlace::new(staged, vec![1e-5], &sim).unwrap();
    let back: GrowInPlace = serde_json::from_str(&serde_json::to_string(&gp).unwrap()).unwrap();
    assert_eq!(back, gp);
    // Eq 12 with retimes, one of them done: its schedule, its remaining amplitude and the
    // times they happened come back.
    let retimed = GrowInPlaceParams {
        schedule: GrowthSchedule::Exponential {
            time_constant: 1e-3,
            retimes: [
                Some(Retime { when: RetimeTrigger::Contacts(5.0), time_constant: 5e-4 }),
                Some(Retime { when: RetimeTrigger::Overlap(2e-3), time_constant: 1e-4 }),
                None,
            ],
        },
        ..params
    };
    let mut gp = GrowInPlace::new(retimed, vec![1e-5], &sim).unwrap();
    if let GrowthLaw::Exponential(g) = &mut gp.growth {
        g.retime(2e-3, 5e-4);
    }
    gp.retimed_at.push(2e-3);
    let back: GrowInPlace = serde_json::from_str(&serde_json::to_string(&gp).unwrap()).unwrap();
    assert_eq!(back, gp);
}

/// A case that would not fit in the machine's memory is refused before its particles are
/// made, naming the setting and both figures; the same case fits a machine with more.
#[test]
fn a_case_beyond_the_memory_is_refused_before_it_allocates() {
    let set = vec!["particles.count=400000".into(), "container.size=[0.02, 0.02, 0.02]".into()];
    let lc = load_case_file(&root().join("cases/quick/hertz_ff.toml"), &set).unwrap();
    let small = Readers { memory: || Some(512.0 * 1024.0 * 1024.0), ..Readers::files() };
    let e = Resolved::new(&lc, &small).expect_err("refused").to_string();
    assert!(
        e.contains("particles.count") && e.contains("GiB at the run's peak") && e.contains("0.5 GiB are available"),
        "{e}"
    );
    let large = Readers { memory: || Some(4.0 * 1024.0 * 1024.0 * 1024.0), ..Readers::files() };
    assert!(Resolved::new(&lc, &large).is_ok());
}

#[test]
fn every_shipped_case_resolves() {
    // Every case a user is pointed to loads and resolves as written (the GP cases of a study
    // take their box from an FF result only when it is given on the command line).
    let mut n = 0;
    for dir in
        ["cases/quick", "cases/quick/fast", "cases/paper", "cases/fast", "cases/impact", "cases/hard", "cases/powders"]
    {
        let mut files: Vec<_> = std::fs::read_dir(root().join(dir)).unwrap().flatten().map(|e| e.path()).collect();
        files.sort();
        for p in files.iter().filter(|p| p.extension().is_some_and(|e| e == "toml")) {
            // A hard case whose state its test writes first ("written by tests/hard_cases.rs
            // as NAME.csv") is resolved by that test.
            if std::fs::read_to_string(p).unwrap().contains("tests/hard_cases.rs as ") {
                continue;
            }
            let lc = load_case_file(p, &[]).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            Resolved::new(&lc, &Readers::files()).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            n += 1;
        }
    }
    assert!(n >= 40, "{n}");
}
