//! `dem.run`: a case end to end on a worker thread, with the GIL released; `run_job`, the
//! same from the checkpoint an earlier run of it left (a sweep's run on a Dask worker that
//! was lost), and `resume`, the run of a checkpoint (`dem run --resume`).
//!
//! Python runs signal handlers only on its main thread, and the engine runs inside a rayon
//! pool on other threads; so the calling thread stays in a loop that waits (GIL released)
//! for messages of the worker, and in between re-attaches and calls
//! `Python::check_signals`. On Ctrl-C it raises a flag that the worker's observer reports
//! through `Observer::interrupted`; the run then stops at the end of its current chunk with
//! `DemError::Interrupted`, the result file stays as `<out>.partial`, and the pending
//! `KeyboardInterrupt` is raised. Progress lines travel through the same channel and are
//! written to `sys.stderr`, so Python's own redirections see them.

use crate::case::{CaseSource, default_output, resolve};
use crate::errors;
use dem_core::DemError;
use dem_core::analysis::AnalysisOptions;
use dem_core::case::{Executed, LoadedCase, Start, execute, run_header};
use dem_core::io::{checkpoint_path, result_of_checkpoint};
use dem_core::protocol::{Observer, SimView, StageRecord};
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::time::Duration;

/// How often the calling thread looks for signals.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// What the worker tells the calling thread.
enum Msg {
    /// A progress line for stderr.
    Line(String),
    /// The run ended: the result file, or why not.
    Done(Result<PathBuf, DemError>),
    /// The worker panicked (a bug in the engine); the message.
    Panicked(String),
}

/// The worker's observer: progress lines and the stop flag.
struct Watch {
    stop: Arc<AtomicBool>,
    tx: Sender<Msg>,
    progress: bool,
}

impl Observer for Watch {
    fn stage_done(&mut self, _: &dyn SimView, r: &StageRecord) -> dem_core::Result<()> {
        if self.progress {
            let line = format!(
                "  {:<9} {:>10} steps  {:>9.4e} s simulated  {:>8.2} s wall  ({})",
                r.name, r.steps, r.sim_time, r.wall_seconds, r.end_reason
            );
            let _ = self.tx.send(Msg::Line(line));
        }
        Ok(())
    }
    fn interrupted(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// What a run does on its worker thread, inside its pool.
type Work = Box<dyn FnOnce(&mut Watch) -> dem_core::Result<Executed> + Send>;

/// Runs the case; returns the path of the result file written.
#[pyfunction]
#[pyo3(signature = (path=None, json=None, overrides=Vec::new(), progress=false, threads=None, output=None))]
pub fn run(
    py: Python<'_>,
    path: Option<PathBuf>,
    json: Option<String>,
    overrides: Vec<String>,
    progress: bool,
    threads: Option<usize>,
    output: Option<PathBuf>,
) -> PyResult<PathBuf> {
    let (lc, out, header) = prepare(CaseSource::from_args(path, json)?, &overrides, threads, output)?;
    let target = out.clone();
    let work: Work = Box::new(move |w| execute(&lc, &target, w, &AnalysisOptions::default()));
    run_on_worker(py, &out, progress.then_some(header), threads, progress, work)
}

/// Runs the case into `output`, from the checkpoint beside it (`output.checkpoint`) when
/// that is of the same settings; returns the result file and how the run started
/// (`"ran"` or `"resumed"`). A checkpoint of other settings is left to be replaced (said
/// on stderr) and the run starts over.
#[pyfunction]
#[pyo3(signature = (path=None, json=None, toml=None, source=None, dir=None, overrides=Vec::new(), progress=false, threads=None, output=None))]
#[allow(clippy::too_many_arguments)] // the keyword arguments of a Python function
pub fn run_job(
    py: Python<'_>,
    path: Option<PathBuf>,
    json: Option<String>,
    toml: Option<String>,
    source: Option<String>,
    dir: Option<PathBuf>,
    overrides: Vec<String>,
    progress: bool,
    threads: Option<usize>,
    output: Option<PathBuf>,
) -> PyResult<(PathBuf, &'static str)> {
    let src = CaseSource::from_text_args(path, json, toml, source, dir)?;
    let (lc, out, header) = prepare(src, &overrides, threads, output)?;
    let start = py.detach(|| Start::of(&lc, &out));
    let cp = checkpoint_path(&out);
    let (how, line) = match &start {
        Start::Checkpoint(_) => ("resumed", Some(format!("resuming {}", cp.display()))),
        Start::Over(why) => ("ran", Some(format!("not resuming {} ({why}); starting over", cp.display()))),
        Start::Fresh => ("ran", progress.then_some(header)),
    };
    let target = out.clone();
    let work: Work = Box::new(move |w| start.run(&lc, &target, w, &AnalysisOptions::default()));
    Ok((run_on_worker(py, &out, line, threads, progress, work)?, how))
}

/// Continues the run of checkpoint `checkpoint` into its result file; returns that file.
#[pyfunction]
#[pyo3(signature = (checkpoint, progress=false, threads=None))]
pub fn resume(py: Python<'_>, checkpoint: PathBuf, progress: bool, threads: Option<usize>) -> PyResult<PathBuf> {
    check_threads(threads)?;
    if !checkpoint.exists() {
        return Err(errors::raise(
            errors::Kind::File,
            format!(
                "{}: no such checkpoint (written every output.checkpoint_interval and on Ctrl-C)",
                checkpoint.display()
            ),
        ));
    }
    let out = result_of_checkpoint(&checkpoint);
    let header = format!("resuming {}", checkpoint.display());
    let work: Work = Box::new(move |w| dem_core::case::resume(&checkpoint, w, &AnalysisOptions::default()));
    run_on_worker(py, &out, progress.then_some(header), threads, progress, work)
}

fn check_threads(threads: Option<usize>) -> PyResult<()> {
    if threads == Some(0) {
        return Err(errors::config("threads: must be at least 1"));
    }
    Ok(())
}

/// Loads and resolves the case (so that bad input fails before any thread or file is made);
/// the case, its result file and the line that introduces its run.
fn prepare(
    src: CaseSource,
    overrides: &[String],
    threads: Option<usize>,
    output: Option<PathBuf>,
) -> PyResult<(LoadedCase, PathBuf, String)> {
    let lc = src.load(overrides)?;
    let res = resolve(&lc)?;
    check_threads(threads)?;
    let out = output.unwrap_or_else(|| default_output(&res.name));
    let header = format!("{} -> {}", run_header(&res), out.display());
    Ok((lc, out, header))
}

/// Runs `work` on a worker thread (a pool of `threads`) into `out`, relaying `first` and the
/// stage lines (with `progress`) to stderr and Ctrl-C to the run; returns the result file.
fn run_on_worker(
    py: Python<'_>,
    out: &Path,
    first: Option<String>,
    threads: Option<usize>,
    progress: bool,
    work: Work,
) -> PyResult<PathBuf> {
    let (tx, rx) = channel();
    if let Some(line) = first {
        let _ = tx.send(Msg::Line(line));
    }
    let mut partial = out.as_os_str().to_owned();
    partial.push(".partial");
    let partial = PathBuf::from(partial);
    let stop = Arc::new(AtomicBool::new(false));
    let watch = Watch { stop: stop.clone(), tx: tx.clone(), progress };
    let worker = std::thread::Builder::new()
        .name("dem-run".into())
        .spawn(move || on_worker(work, threads, watch, tx))
        .map_err(|e| errors::raise(errors::Kind::Base, format!("cannot start the run thread: {e}")))?;
    let outcome = wait(py, &Mutex::new(rx), &stop, &partial);
    let _ = py.detach(|| worker.join());
    outcome
}

/// The worker thread: builds the pool, runs, reports.
fn on_worker(work: Work, threads: Option<usize>, mut watch: Watch, tx: Sender<Msg>) {
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(t) = threads {
            b = b.num_threads(t);
        }
        let pool = b.build().map_err(|e| DemError::Io(format!("cannot start threads: {e}")))?;
        pool.install(|| work(&mut watch)).map(|done| done.path)
    }));
    let msg = match run {
        Ok(r) => Msg::Done(r),
        Err(p) => Msg::Panicked(
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default(),
        ),
    };
    let _ = tx.send(msg);
}

/// The calling thread: relays progress, polls signals, returns the outcome.
fn wait(py: Python<'_>, rx: &Mutex<Receiver<Msg>>, stop: &AtomicBool, partial: &Path) -> PyResult<PathBuf> {
    let mut pending: Option<PyErr> = None;
    loop {
        // (A Mutex because `detach` needs a Sync receiver; only this thread locks it.)
        let msg = py.detach(|| rx.lock().map_err(|_| RecvTimeoutError::Disconnected)?.recv_timeout(SIGNAL_POLL));
        match msg {
            Ok(Msg::Line(s)) => write_stderr(py, &s),
            Ok(Msg::Done(r)) => {
                return match (r, pending) {
                    // The signal's own exception (KeyboardInterrupt from the default handler).
                    // Ctrl-C: say where it stopped and where the file is.
                    (Err(i @ DemError::Interrupted { .. }), Some(e)) if e.is_instance_of::<PyKeyboardInterrupt>(py) => {
                        Err(PyKeyboardInterrupt::new_err(format!("{i}; what was written is in {}", partial.display())))
                    }
                    // Another exception raised by a signal handler: that one.
                    (Err(DemError::Interrupted { .. }), Some(e)) => Err(e),
                    (Err(e), _) => Err(errors::dem(e)),
                    // Finished before it saw the flag: still honour the signal.
                    (Ok(_), Some(e)) => Err(e),
                    (Ok(p), None) => Ok(p),
                };
            }
            Ok(Msg::Panicked(m)) => {
                return Err(errors::raise(
                    errors::Kind::Base,
                    format!("internal error in the engine (please report): {m}"),
                ));
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => {
                return Err(errors::raise(errors::Kind::Base, "internal error: the run thread ended without a result"));
            }
        }
        if pending.is_none()
            && let Err(e) = py.check_signals()
        {
            stop.store(true, Ordering::Relaxed);
            pending = Some(e);
        }
    }
}

/// Writes one line to Python's `sys.stderr` (falls back to the process's stderr).
fn write_stderr(py: Python<'_>, line: &str) {
    let ok = py
        .import("sys")
        .and_then(|s| s.getattr("stderr"))
        .and_then(|e| {
            e.call_method1("write", (format!("{line}\n"),))?;
            e.call_method0("flush")
        })
        .is_ok();
    if !ok {
        eprintln!("{line}");
    }
}
