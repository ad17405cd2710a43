//! `dem run`: simulate a case, analyse the final packing, write the result, print a summary.

use crate::CliError;
use crate::analyze::print_summary;
use crate::progress::Progress;
use dem_core::analysis::AnalysisOptions;
use dem_core::case::{Executed, Readers, Resolved, execute, load_case_file, run_header};
use std::path::{Path, PathBuf};

pub fn run(
    path: &Path,
    output: Option<PathBuf>,
    threads: Option<usize>,
    set: &[String],
    quiet: bool,
) -> Result<(), CliError> {
    let lc = load_case_file(path, set)?;
    // Resolve once up front so bad input fails before any thread or file is made.
    let res = Resolved::new(&lc, &Readers::files())?;
    let t_end = res.protocol.t_end();
    let out = output.unwrap_or_else(|| PathBuf::from("out").join(format!("{}.h5", res.name)));
    let pool = pool(threads)?;
    let mut progress = Progress::new(t_end, res.radii.len(), quiet);
    progress.println(&format!("{}, {} thread(s) -> {}", run_header(&res), pool.current_num_threads(), out.display()));
    let done = with_interrupt(&mut progress, &out, |progress| {
        pool.install(|| execute(&lc, &out, progress, &AnalysisOptions::default()))
    })?;
    summary(&done);
    Ok(())
}

/// `dem run --resume CHECKPOINT`.
pub fn resume(cp: &Path, threads: Option<usize>, quiet: bool) -> Result<(), CliError> {
    let pool = pool(threads)?;
    let mut progress = Progress::new(f64::INFINITY, 0, quiet);
    progress.println(&format!("resuming {} on {} thread(s)", cp.display(), pool.current_num_threads()));
    let out = dem_core::io::result_of_checkpoint(cp);
    let done = with_interrupt(&mut progress, &out, |progress| {
        pool.install(|| dem_core::case::resume(cp, progress, &AnalysisOptions::default()))
    })?;
    summary(&done);
    Ok(())
}

fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, CliError> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        if t == 0 {
            return Err(CliError::input("--threads: must be at least 1"));
        }
        builder = builder.num_threads(t);
    }
    builder.build().map_err(|e| CliError::failure(format!("cannot start threads: {e}")))
}

/// Runs `f` with Ctrl-C/SIGTERM stopping it cleanly (a checkpoint is written).
fn with_interrupt(
    progress: &mut Progress,
    out: &Path,
    f: impl FnOnce(&mut Progress) -> dem_core::Result<Executed>,
) -> Result<Executed, CliError> {
    let stop = progress.stop.clone();
    // A second Ctrl-C while stopping is ignored; the run ends at the next chunk (<= 20000 steps).
    let _ = ctrlc::set_handler(move || stop.store(true, std::sync::atomic::Ordering::Relaxed));
    let done = f(progress);
    progress.finish();
    done.map_err(|e| {
        let mut e = CliError::from(e);
        if e.code == 130 {
            let cp = dem_core::io::checkpoint_path(out);
            e.message = format!(
                "{}; what was written is in {}.partial; continue with: dem run --resume {}",
                e.message,
                out.display(),
                cp.display()
            );
        }
        e
    })
}

fn summary(done: &Executed) {
    let res = &done.resolved;
    let o = &done.outcome;
    println!("{} done in {:.2} s wall: {} steps, {:.4e} s simulated", res.name, o.wall_seconds, o.steps, o.time);
    println!("  {:<9} {:>10} {:>12} {:>10}  end", "stage", "steps", "sim time/s", "wall/s");
    for s in &o.stages {
        println!("  {:<9} {:>10} {:>12.4e} {:>10.2}  {}", s.name, s.steps, s.sim_time, s.wall_seconds, s.end_reason);
    }
    let b = o.final_state.bounds;
    println!(
        "  final box height {:.4e} m{}",
        b.hi.z - b.lo.z,
        o.settled_height.map(|s| format!(" (settled bed top {:.4e} m)", s - b.lo.z)).unwrap_or_default()
    );
    print_summary(&done.analysis);
    println!("  result: {}", done.path.display());
}
