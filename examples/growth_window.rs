//! Times a stretch of a real run from one of its checkpoints: the particles as the run left
//! them (velocities, contact histories, the growth under way), not a state frozen at rest.
//! `cargo run --release --example growth_window -- CHECKPOINT [SAMPLES]` resumes the
//! checkpointed run into a scratch result file (the run's own files are not touched) and
//! prints, for each of its next SAMPLES (default 5) time-series samples, the simulated time,
//! particle-steps per second since the one before, contacts and neighbour-list builds; then
//! the mean over them. One thread unless DEM_THREADS says otherwise; DEM_WRITE_STATE=FILE
//! writes the particles at the first sample as a LAMMPS data file (positions, radii,
//! velocities: `dense_steps` and the peers can then step that state with its radii frozen).
//! A profiler target for the middle of a growth, and the measure of what a state frozen at
//! rest leaves out.

use dem_core::analysis::AnalysisOptions;
use dem_core::analysis::sphere_box::sphere_volume;
use dem_core::case::{read_checkpoint, resume_checkpoint};
use dem_core::io::initial_state::{InitialState, write_lammps_data};
use dem_core::protocol::{Observer, SimView, Stage};
use std::time::Instant;

struct Clock {
    wanted: usize,
    last: Option<(Instant, u64)>,
    rows: Vec<(f64, f64, usize, u64)>,
    builds: u64,
    particles: usize,
    write_state: Option<std::path::PathBuf>,
}

impl Observer for Clock {
    fn sample(&mut self, sim: &dyn SimView, _stage: Stage) -> dem_core::error::Result<()> {
        if let Some(path) = self.write_state.take() {
            let (p, b) = (sim.particles(), sim.walls().bounds);
            let state = InitialState {
                positions: p.pos.clone(),
                radii: p.radius.clone(),
                velocities: Some(p.vel.clone()),
                densities: Some(p.mass.iter().zip(&p.radius).map(|(m, &r)| m / sphere_volume(r)).collect()),
                types: None,
                bounds: Some(b),
            };
            write_lammps_data(&path, &state).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        }
        let (now, steps, builds) = (Instant::now(), sim.steps(), sim.neighbor_builds());
        if let Some((t0, s0)) = self.last {
            let secs = now.duration_since(t0).as_secs_f64();
            let rate = (steps - s0) as f64 * sim.particles().len() as f64 / secs;
            self.rows.push((sim.time(), rate, sim.contact_count(), builds - self.builds));
        }
        (self.last, self.builds, self.particles) = (Some((now, steps)), builds, sim.particles().len());
        Ok(())
    }

    fn interrupted(&self) -> bool {
        self.rows.len() >= self.wanted
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        eprintln!("usage: growth_window CHECKPOINT [SAMPLES]");
        std::process::exit(2);
    };
    let wanted = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let threads = std::env::var("DEM_THREADS").ok().and_then(|t| t.parse().ok()).unwrap_or(1);
    let path = std::path::Path::new(path);
    let mut cp = read_checkpoint(path).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    let scratch = std::env::temp_dir().join(format!("dem-growth-window-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).expect("scratch folder");
    cp.result = scratch.join("window.h5");
    let write_state = std::env::var_os("DEM_WRITE_STATE").map(Into::into);
    let mut clock = Clock { wanted, last: None, rows: Vec::new(), builds: 0, particles: 0, write_state };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    // Stopped by the clock once it has its samples: the run reports itself interrupted.
    let ended = pool.install(|| resume_checkpoint(cp, path, &mut clock, &AnalysisOptions::default()));
    let _ = std::fs::remove_dir_all(&scratch);
    if let Err(e) = ended
        && clock.rows.is_empty()
    {
        eprintln!("{}: the run stopped before its second sample: {e}", path.display());
        std::process::exit(1);
    }
    println!("{} particles, {threads} thread(s)", clock.particles);
    println!("{:>12} {:>14} {:>9} {:>7}", "sim_time_s", "particle-st/s", "contacts", "builds");
    for (t, rate, contacts, builds) in &clock.rows {
        println!("{t:>12.6} {rate:>14.3e} {contacts:>9} {builds:>7}");
    }
    let n = clock.rows.len().max(1) as f64;
    // The harmonic mean: the rate over the whole stretch (each sample spans as many steps).
    let mean = n / clock.rows.iter().map(|r| 1.0 / r.1).sum::<f64>();
    println!("mean {mean:.3e} particle-steps/s over {} samples", clock.rows.len());
}
