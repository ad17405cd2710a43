//! The nine quick cases end to end through the protocols, and determinism.

use dem_core::Result;
use dem_core::case::{ProtocolSpec, Readers, Resolved, RunOutcome, load_case_file, run_resolved};
use dem_core::protocol::{Observer, SimView, Stage};
use std::path::Path;

/// Records the bed centroid height while the particles grow.
#[derive(Default)]
struct Centroid {
    during_growth: Vec<f64>,
}

impl Observer for Centroid {
    fn sample(&mut self, sim: &dyn SimView, stage: Stage) -> Result<()> {
        if stage == Stage::Grow {
            let p = sim.particles();
            self.during_growth.push(p.pos.iter().map(|x| x.z).sum::<f64>() / p.len() as f64);
        }
        Ok(())
    }
}

fn run_quick(name: &str, set: &[&str]) -> (Resolved, RunOutcome, Centroid) {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/quick").join(format!("{name}.toml"));
    let lc = load_case_file(&path, &set).unwrap();
    let res = Resolved::new(&lc, &Readers::none()).unwrap();
    let mut obs = Centroid::default();
    let out = run_resolved(&res, &lc.case.output, &mut obs).unwrap_or_else(|e| panic!("{name}: {e}"));
    (res, out, obs)
}

fn check_common(name: &str, res: &Resolved, out: &RunOutcome) {
    let f = &out.final_state;
    let b = f.bounds;
    for (i, (x, r)) in f.positions.iter().zip(&f.radii).enumerate() {
        assert!(x.iter().all(|c| c.is_finite()), "{name}: particle {i} not finite");
        assert!(
            (0..3).all(|k| x[k] >= b.lo[k] - 1e-3 * r && x[k] <= b.hi[k] + 1e-3 * r),
            "{name}: particle {i} outside {b:?}: {x:?}"
        );
    }
    assert_eq!(f.radii, res.radii, "{name}: every radius at its target");
    let last = out.stages.last().unwrap();
    assert!(last.end_reason == "quiescent" || last.end_reason == "t_end", "{name}: {last:?}");
}

fn ff(law: &str) {
    let name = format!("{law}_ff");
    let (res, out, _) = run_quick(&name, &[]);
    check_common(&name, &res, &out);
    let names: Vec<_> = out.stages.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["generate", "settle", "compress", "relax"], "{name}");
    let ProtocolSpec::FreeFall { compaction_ratio, .. } = res.protocol else { unreachable!() };
    let compaction_ratio = compaction_ratio.unwrap_or(dem_core::case::DEFAULT_COMPACTION);
    let floor = res.bounds.lo.z;
    let settled = out.settled_height.unwrap() - floor;
    let h = out.final_state.bounds.hi.z - floor;
    assert!((h / (compaction_ratio * settled) - 1.0).abs() < 1e-3, "{name}: height {h:e}, settled {settled:e}");
    assert!(out.stages[2].end_reason.contains("compaction"), "{:?}", out.stages[2]);
}

fn gp(law: &str, gp2: bool) {
    let name = format!("{law}_{}", if gp2 { "gp2" } else { "gp1" });
    let (res, out, centroid) = run_quick(&name, &[]);
    check_common(&name, &res, &out);
    let names: Vec<_> = out.stages.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["seed", "grow", "settle"], "{name}");
    assert_eq!(out.stages[1].end_reason, "full size");
    let c = &centroid.during_growth;
    let h = res.bounds.size().z;
    let sink = c[0] - c.iter().copied().fold(f64::INFINITY, f64::min);
    if gp2 {
        // No gravity while growing: the bed expands in place and its centroid stays put.
        assert!(sink < 0.02 * h, "{name}: centroid sank {sink:e} m while gravity was off");
    } else {
        assert!(sink > 0.05 * h, "{name}: with gravity the seeds fall while growing ({sink:e} m)");
    }
}

#[test]
fn quick_linear_ff() {
    ff("linear");
}
#[test]
fn quick_hertz_ff() {
    ff("hertz");
}
#[test]
fn quick_jkr_ff() {
    ff("jkr");
}
#[test]
fn quick_linear_gp1() {
    gp("linear", false);
}
#[test]
fn quick_hertz_gp1() {
    gp("hertz", false);
}
#[test]
fn quick_jkr_gp1() {
    gp("jkr", false);
}
#[test]
fn quick_linear_gp2() {
    gp("linear", true);
}
#[test]
fn quick_hertz_gp2() {
    gp("hertz", true);
}
#[test]
fn quick_jkr_gp2() {
    gp("jkr", true);
}

#[test]
fn same_case_same_state_for_any_thread_count() {
    // A short GP1 run with 2400 particles (five force blocks; the force pass runs in
    // parallel from 4096 listed pairs), grown to a solid fraction of 0.55.
    let set = [
        "protocol.t_end=0.0015",
        "protocol.growth_time_constant=3e-4",
        "particles.count=2400",
        "container.size=[0.3e-3, 0.3e-3, 0.4e-3]",
    ];
    let runs: Vec<RunOutcome> = [1usize, 2, 2]
        .iter()
        .map(|&t| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
            pool.install(|| run_quick("hertz_gp1", &set).1)
        })
        .collect();
    assert!(runs[0].steps > 5_000);
    for r in &runs[1..] {
        assert_eq!(r.final_state, runs[0].final_state, "bit-identical final state");
    }
}

#[test]
fn same_state_for_any_thread_count_under_the_contact_step_and_staged_growth() {
    // The contact step is a function of the state: it must not depend on the threads either.
    let set = [
        "protocol.t_end=0.002",
        "particles.count=2400",
        "container.size=[0.3e-3, 0.3e-3, 0.4e-3]",
        "time.policy=contacts",
        "time.rayleigh_fraction=0.9",
        "protocol.adaptive_step=false",
        "protocol.xi=0.5",
        "protocol.staged_growth={ dilute_rate = 500.0, forming_rate = 100.0, jammed_rate = 200.0 }",
    ];
    let runs: Vec<(RunOutcome, Resolved)> = [1usize, 2]
        .iter()
        .map(|&t| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
            pool.install(|| {
                let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/quick/hertz_gp1.toml");
                let mut text = std::fs::read_to_string(path).unwrap();
                text = text.replace("growth_time_constant = 2e-3", "");
                let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
                let lc = dem_core::case::load_case_str(&text, &set, "hertz_gp1 staged", ".".into()).unwrap();
                let res = Resolved::new(&lc, &Readers::none()).unwrap();
                let out = run_resolved(&res, &lc.case.output, &mut Centroid::default()).unwrap();
                (out, res)
            })
        })
        .collect();
    let (out, res) = &runs[0];
    assert!(out.steps > 2_000);
    assert_eq!(out.stages[1].end_reason, "full size", "{:?}", out.stages);
    assert_eq!(out.final_state.radii, res.radii);
    assert_eq!(runs[1].0.final_state, out.final_state, "bit-identical final state");
}

/// Records the velocity of particle 0 when the growth ends.
#[derive(Default)]
struct EndOfGrowth(Option<dem_core::Vec3>);

impl Observer for EndOfGrowth {
    fn stage_done(&mut self, sim: &dyn SimView, record: &dem_core::protocol::StageRecord) -> Result<()> {
        if record.name == "grow" {
            self.0 = Some(sim.particles().vel[0]);
        }
        Ok(())
    }
}

#[test]
fn growth_gravity_scale_multiplies_gravity_while_growing_only() {
    // One particle alone in a tall box falls freely: at the end of the growth (t_g = T ln 100)
    // its speed is 4 g t_g exactly (velocity Verlet is exact under a constant force).
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/quick/hertz_gp1.toml");
    let set: Vec<String> = [
        "particles.count=1",
        "container.size=[1e-3, 1e-3, 0.1]",
        "protocol.growth_time_constant=2e-4",
        "protocol.growth_gravity_scale=4.0",
        "protocol.t_end=0.0012",
        "protocol.adaptive_step=false",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let lc = load_case_file(&path, &set).unwrap();
    let res = Resolved::new(&lc, &Readers::none()).unwrap();
    let mut obs = EndOfGrowth::default();
    let out = run_resolved(&res, &lc.case.output, &mut obs).unwrap();
    let t_grow = out.stages[1].sim_time;
    let v = obs.0.expect("the growth ended");
    assert!((v.z / (-4.0 * 9.81 * t_grow) - 1.0).abs() < 1e-9, "{} vs {}", v.z, -4.0 * 9.81 * t_grow);
    // Then the case's gravity: over the settle the speed grows by g, not 4 g, per second.
    let t_end = out.time;
    let dv = out.final_state.velocities[0].z - v.z;
    assert!((dv / (-9.81 * (t_end - t_grow)) - 1.0).abs() < 1e-6, "{dv}");
    // And GP2 refuses the scale: there is no gravity to scale while growing.
    let mut bad = set.clone();
    bad.push("protocol.gravity_during_growth=false".into());
    let lc = load_case_file(&path, &bad).unwrap();
    let e = Resolved::new(&lc, &Readers::none()).unwrap_err().to_string();
    assert!(e.contains("protocol.growth_gravity_scale"), "{e}");
}

#[test]
fn compressed_growth_ends_sooner_once_the_box_squeezes_the_bed_and_only_then() {
    // 300 quick spheres grown without gravity to a solid fraction of 0.625: the box squeezes
    // them from f ~ 0.97 on. Retimed there to T / 8, the growth ends well before eq 12's
    // T ln(1 / xi), the same on one and two threads; in a box they do not fill
    // (solid fraction 0.4) the bed is never squeezed and eq 12 runs to its end.
    let t = 2e-3;
    let full = t * 100f64.ln();
    let grow = |height: &str, threads: usize| {
        let set = [
            format!("container.size=[0.15e-3, 0.15e-3, {height}]"),
            format!("protocol.growth_time_constant={t}"),
            format!("protocol.growth_retimes=[{{ time_constant = {}, from_overlap = 2e-3 }}]", t / 8.0),
            "protocol.t_end=0.012".into(),
        ];
        let set: Vec<&str> = set.iter().map(|s| s.as_str()).collect();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| run_quick("hertz_gp2", &set))
    };
    let (res, out, _) = grow("0.174e-3", 1);
    let grown = out.stages.iter().find(|s| s.name == "grow").unwrap();
    assert!(grown.end_reason.starts_with("full size (eq 12 retimed at"), "{}", grown.end_reason);
    assert!(grown.sim_time < 0.9 * full, "grew for {} s of eq 12's {full} s", grown.sim_time);
    assert_eq!(out.final_state.radii, res.radii);
    let (_, two, _) = grow("0.174e-3", 2);
    assert_eq!(two.final_state, out.final_state, "bit-identical final state");
    let (_, loose, _) = grow("0.27e-3", 1);
    let grown = loose.stages.iter().find(|s| s.name == "grow").unwrap();
    assert_eq!(grown.end_reason, "full size");
    assert!((grown.sim_time - full).abs() < 1e-3 * full, "grew for {} s, eq 12: {full} s", grown.sim_time);
}

/// Keeps every checkpoint with the simulated time it was taken at.
#[derive(Default)]
struct Checkpoints(Vec<(f64, dem_core::protocol::EncodedState)>);

impl Observer for Checkpoints {
    fn checkpoint(&mut self, sim: &dyn SimView, state: &dem_core::protocol::EncodedState) -> Result<()> {
        self.0.push((sim.time(), state.clone()));
        Ok(())
    }
}

#[test]
fn a_run_resumed_before_and_after_eq12_is_retimed_ends_bit_identically() {
    // The retimes (one on contacts, one on the squeeze) are part of the protocol's state:
    // resumed from a checkpoint taken before either and from one taken after both, the run
    // ends where the straight run does.
    let set: Vec<String> = [
        "container.size=[0.15e-3, 0.15e-3, 0.174e-3]",
        "protocol.growth_time_constant=2e-3",
        "protocol.growth_retimes=[{ time_constant = 1e-3, from_contacts = 3.0 }, { time_constant = 2.5e-4, from_overlap = 2e-3 }]",
        "protocol.t_end=0.012",
        "output.checkpoint_interval=5e-4",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let lc = load_case_file(&Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/quick/hertz_gp2.toml"), &set).unwrap();
    let res = Resolved::new(&lc, &Readers::none()).unwrap();
    let mut cps = Checkpoints::default();
    let straight = run_resolved(&res, &lc.case.output, &mut cps).unwrap();
    let grown = straight.stages.iter().find(|s| s.name == "grow").unwrap();
    let at: Vec<f64> = grown
        .end_reason
        .trim_start_matches("full size (eq 12 retimed at ")
        .trim_end_matches(" s)")
        .split(", ")
        .map(|t| t.parse().unwrap_or_else(|_| panic!("{}", grown.end_reason)))
        .collect();
    assert_eq!(at.len(), 2, "{}", grown.end_reason);
    let before = cps.0.iter().find(|(t, _)| *t < at[0]).expect("a checkpoint before the first retime");
    let after = cps.0.iter().find(|(t, _)| *t > at[1] + 1e-4).expect("a checkpoint after both");
    for (_, state) in [before, after] {
        let resumed = dem_core::case::resume_resolved(&res, &lc.case.output, &mut Centroid::default(), state).unwrap();
        assert_eq!(resumed.final_state, straight.final_state, "bit-identical final state");
    }
}
