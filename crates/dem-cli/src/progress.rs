//! Progress bar of a run: stage, simulated time, particle-steps per second and ETA.

use dem_core::Result;
use dem_core::protocol::{Observer, SimView, Stage, StageRecord};
use indicatif::{ProgressBar, ProgressStyle};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Shows progress on stderr; silent when `quiet`.
pub struct Progress {
    /// Set by SIGINT/SIGTERM: the run stops at the next chunk, keeping `OUT.h5.partial`.
    pub stop: Arc<AtomicBool>,
    bar: Option<ProgressBar>,
    quiet: bool,
    t_end: f64,
    last: (Instant, u64),
    rate: f64,
    n: usize,
}

impl Progress {
    pub fn new(t_end: f64, n: usize, quiet: bool) -> Self {
        let bar = (!quiet).then(|| {
            let b = ProgressBar::new(1000);
            b.set_style(
                ProgressStyle::with_template("{prefix:>9} [{bar:30}] {msg} eta {eta}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            b
        });
        Progress { stop: Arc::new(AtomicBool::new(false)), bar, quiet, t_end, last: (Instant::now(), 0), rate: 0.0, n }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }

    pub fn println(&self, s: &str) {
        match &self.bar {
            Some(b) => b.println(s),
            None if !self.quiet => eprintln!("{s}"),
            None => {}
        }
    }
}

impl Observer for Progress {
    fn sample(&mut self, sim: &dyn SimView, stage: Stage) -> Result<()> {
        let now = Instant::now();
        let dt = now.duration_since(self.last.0).as_secs_f64();
        if dt > 0.5 {
            self.rate = (sim.steps() - self.last.1) as f64 * self.n as f64 / dt;
            self.last = (now, sim.steps());
        }
        if let Some(b) = &self.bar {
            b.set_prefix(stage.name());
            b.set_position((1000.0 * sim.time() / self.t_end).min(1000.0) as u64);
            b.set_message(format!("t = {:.4e} s, {:.2e} particle-steps/s", sim.time(), self.rate));
        }
        Ok(())
    }

    fn interrupted(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    fn stage_done(&mut self, _: &dyn SimView, r: &StageRecord) -> Result<()> {
        self.println(&format!(
            "  {:<9} {:>10} steps  {:>9.4e} s simulated  {:>8.2} s wall  ({})",
            r.name, r.steps, r.sim_time, r.wall_seconds, r.end_reason
        ));
        Ok(())
    }
}
