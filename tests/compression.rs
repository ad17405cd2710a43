//! FF's compression to a target: a height (the plate stops on it), a porosity (the analysed
//! porosity of the bed below the plate, to its tolerance) and a pressure held by the servo
//! (within its tolerance while it holds, recorded in the time series). A small bed of the
//! quick FF case (120 particles in a box half as tall).

use dem_core::Result;
use dem_core::analysis::{Packing, porosity};
use dem_core::case::{Readers, Resolved, RunOutcome, load_case_str, run_resolved};
use dem_core::protocol::POROSITY_TOLERANCE;
use dem_core::protocol::{Observer, SimView, Stage};
use std::path::Path;

const AREA: f64 = 0.15e-3 * 0.15e-3;
const TOP: f64 = 0.3e-3;

/// The plate's height and force at each sample, with the stage.
#[derive(Default)]
struct Plate {
    samples: Vec<(Stage, f64, f64)>,
}

impl Observer for Plate {
    fn sample(&mut self, sim: &dyn SimView, stage: Stage) -> Result<()> {
        self.samples.push((stage, sim.walls().top(), sim.plate_force()));
        Ok(())
    }
}

fn compress_to(target: &str) -> (RunOutcome, Plate) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("cases/quick/hertz_ff.toml")).unwrap();
    let text: String = text.lines().filter(|l| !l.starts_with("compaction_ratio")).collect::<Vec<_>>().join("\n");
    let set = [
        "particles.count=120".to_string(),
        format!("container.size=[0.15e-3, 0.15e-3, {TOP:e}]"),
        format!("protocol.compress_to={target}"),
    ];
    let lc = load_case_str(&text, &set, "compression", root.join("cases/quick")).unwrap();
    let res = Resolved::new(&lc, &Readers::none()).unwrap();
    let mut plate = Plate::default();
    let out = run_resolved(&res, &lc.case.output, &mut plate).unwrap_or_else(|e| panic!("{target}: {e}"));
    let names: Vec<_> = out.stages.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["generate", "settle", "compress", "relax"], "{target}");
    (out, plate)
}

#[test]
fn the_plate_stops_on_the_target_height() {
    // Below the settled bed (~1e-4 m): compressed to it, exactly.
    let (out, plate) = compress_to("{ height = 8.5e-5 }");
    assert_eq!(out.final_state.bounds.hi.z, 8.5e-5);
    assert!(out.settled_height.unwrap() > 9e-5, "{:?}", out.settled_height);
    assert_eq!(out.stages[2].end_reason, "plate at the compaction height");
    // It came down from above the bed: its start was higher than the target.
    let compress: Vec<f64> = plate.samples.iter().filter(|s| s.0 == Stage::Compress).map(|s| s.1).collect();
    assert!(compress[0] > 9e-5 && compress.windows(2).all(|w| w[1] <= w[0]), "{compress:?}");
}

#[test]
fn the_plate_stops_where_the_bed_has_the_target_porosity() {
    let (out, _) = compress_to("{ porosity = 0.42 }");
    let f = &out.final_state;
    // The analysed porosity (overlaps taken off) where the plate stopped, after relaxing
    // under it: the box does not move, only overlaps relax.
    let p = porosity(&Packing::new(&f.positions, &f.radii, f.bounds).unwrap()).porosity;
    assert!((p - 0.42).abs() < POROSITY_TOLERANCE + 2e-4, "porosity {p}");
    // The first estimate, from the particles' volume, stops short of it (overlaps and the
    // parts beyond the walls hold no solid): the stop was corrected at least once.
    let solid: f64 = f.radii.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum();
    let first = f.bounds.lo.z + solid / (AREA * (1.0 - 0.42));
    assert!(f.bounds.hi.z < first - 1e-9, "stopped at {:e}, first estimate {first:e}", f.bounds.hi.z);
}

#[test]
fn the_servo_holds_the_target_pressure() {
    let pressure = 200.0;
    let (out, plate) = compress_to(&format!("{{ pressure = {pressure}, gain = 2.0, tolerance = 0.02 }}"));
    assert_eq!(out.stages[2].end_reason, "pressure held within its tolerance");
    // While relaxing, the servo still holds it: every sample within the tolerance (the
    // stage ended after three checks in a row within it), the plate never above the box.
    let relax: Vec<f64> = plate.samples.iter().filter(|s| s.0 == Stage::Relax).map(|s| s.2 / AREA).collect();
    assert!(!relax.is_empty());
    for p in &relax {
        assert!((p - pressure).abs() <= 0.05 * pressure, "pressure {p} Pa in {relax:?}");
    }
    let mean = relax.iter().sum::<f64>() / relax.len() as f64;
    assert!((mean - pressure).abs() <= 0.02 * pressure, "mean {mean}");
    assert!(plate.samples.iter().all(|s| s.1 <= TOP));
    // It compressed the bed: the plate ends below the settled top, bearing the bed (the
    // bed's weight alone is ~1 Pa).
    assert!(out.final_state.bounds.hi.z < out.settled_height.unwrap());
}
