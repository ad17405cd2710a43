//! A checkpoint of a million particles written, read and resumed: the anchors' dense packing
//! tiled 5 x 5 x 8 (1 000 000 particles, Hertz-Mindlin, paper material, dt 1e-8, no gravity),
//! stepped, checkpointed through `CheckpointFile` (the file `dem run` writes), read back and
//! restored; the restored run and the straight one then take the same steps and must end
//! bit-identical. Prints the file's size, the write and read times and the peak memory.
//!   cargo run --release --example checkpoint_million -- [tiles_z]   (default 8: 1e6 particles)

use dem_core::contact::HertzLaw;
use dem_core::io::{CheckpointFile, RunInfo, TimeSeries};
use dem_core::protocol::{EncodedState, RunState, RunnerClock};
use dem_core::simulation::{Settings, Simulation};
use dem_suite::bench_states::{Packing, hold};
use std::time::Instant;

fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let kib = status.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1));
    kib.and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN) / 1024.0
}

fn main() {
    let z: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(8);
    let dense = Packing::anchor("dense_gp1").expect("../shared/anchors/data/dense_gp1.data");
    let packing = dense.tiled([5, 5, z]).sorted();
    let mut straight = packing.simulation::<HertzLaw>(0.0);
    hold(&mut straight, 20);
    println!(
        "{} particles, {} contacts, peak memory {:.0} MiB before the checkpoint",
        straight.particles.len(),
        straight.contact_count(),
        peak_rss_mib()
    );
    let dir = std::env::temp_dir().join(format!("dem-checkpoint-million-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let t = Instant::now();
    let clock = RunnerClock { next_sample: 1.0, next_snapshot: None, next_checkpoint: None };
    let state = RunState::<HertzLaw, ()> { sim: straight.state(), protocol: (), records: vec![], clock };
    let file = CheckpointFile {
        result: dir.join("million.h5"),
        case_dir: dir.clone(),
        info: RunInfo::default(),
        series: TimeSeries::default(),
        stages: vec![],
        state: EncodedState::encode(&state).unwrap(),
    };
    drop(state);
    let path = file.write().unwrap();
    drop(file);
    let write_s = t.elapsed().as_secs_f64();
    let size = std::fs::metadata(&path).unwrap().len();
    let t = Instant::now();
    let back = CheckpointFile::read(&path).unwrap();
    let state = back.state.decode::<HertzLaw, ()>().unwrap();
    drop(back);
    let settings = Settings { dt: 1e-8, skin: 2.5e-6, max_radius: 0.0 };
    let mut resumed = Simulation::<HertzLaw>::restore(state.sim, None, straight.table.clone(), settings).unwrap();
    let read_s = t.elapsed().as_secs_f64();
    println!(
        "checkpoint {:.0} MB ({:.0} B per particle), written in {write_s:.1} s, read and restored in {read_s:.1} s, peak memory {:.0} MiB",
        size as f64 / 1e6,
        size as f64 / straight.particles.len() as f64,
        peak_rss_mib()
    );
    hold(&mut straight, 20);
    hold(&mut resumed, 20);
    assert!(straight.particles == resumed.particles, "the resumed run differs from the straight one");
    println!("20 steps on: the resumed run is bit-identical to the straight one");
    let _ = std::fs::remove_dir_all(&dir);
}
