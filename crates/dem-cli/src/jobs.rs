//! The job runner of the studies (`dem study paper`, `dem study accuracy`): a batch of
//! independent runs, each into its own result file `OUT/NAME.h5`. A run whose result file
//! exists is kept, not run again; one that was stopped (Ctrl-C, or killed after a periodic
//! checkpoint) continues from its checkpoint when that is of the same settings ([`Start`]).
//!
//! Two backends. Locally, `jobs` threads take the runs in turn, each run on a rayon pool of
//! one thread (runs at once scale better than threads per run on small cases); Ctrl-C stops
//! every run at its next chunk of steps with a checkpoint written. With a scheduler, the batch
//! goes to a Dask cluster through the Python module's sweep ([`crate::dask`]), which keeps,
//! resumes and writes by the same rules; the runner waits for it. Either way the caller then
//! reads the result files, so what it makes of them does not depend on where they were run.

use crate::CliError;
use dem_core::analysis::AnalysisOptions;
use dem_core::case::{LoadedCase, Start, load_case_file, load_case_str};
use dem_core::io::checkpoint_path;
use dem_core::protocol::Observer;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// The case of a run.
pub enum CaseOf {
    /// A case file with `--set` overrides.
    File { path: PathBuf, overrides: Vec<String> },
    /// Case text (overrides applied); `source` names it in errors, `dir` resolves its
    /// relative paths.
    Text { text: String, source: String, dir: PathBuf },
}

/// One run of a study.
pub struct Job {
    /// Stem of its result file, `OUT/<name>.h5`.
    pub name: String,
    /// How messages name it.
    pub label: String,
    /// Its case.
    pub case: CaseOf,
}

impl Job {
    /// The run's result file in `out`.
    pub fn result(&self, out: &Path) -> PathBuf {
        out.join(format!("{}.h5", self.name))
    }

    fn load(&self) -> dem_core::Result<LoadedCase> {
        match &self.case {
            CaseOf::File { path, overrides } => load_case_file(path, overrides),
            CaseOf::Text { text, source, dir } => load_case_str(text, &[], source, dir.clone()),
        }
    }
}

/// Where the runs are made.
pub enum Backend {
    /// On this machine, this many runs at once.
    Local { jobs: usize },
    /// On the Dask cluster of this scheduler address.
    Dask { scheduler: String },
}

/// Runs batches of jobs on a backend.
pub struct Runner {
    backend: Backend,
    stop: Arc<AtomicBool>,
}

struct Stop(Arc<AtomicBool>);
impl Observer for Stop {
    fn interrupted(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

impl Runner {
    /// A runner on `backend`; Ctrl-C (or SIGTERM) stops its runs from now on.
    pub fn new(backend: Backend) -> Runner {
        let stop = Arc::new(AtomicBool::new(false));
        {
            let stop = stop.clone();
            let _ = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed));
        }
        Runner { backend, stop }
    }

    /// Makes every run of `batch` whose result file is not in `out` yet. Returns the runs that
    /// failed, one line each (`label: why`); an error where the backend cannot be used at all
    /// (nothing was run by it, nothing written is lost).
    pub fn run(&self, out: &Path, batch: &[Job]) -> Result<Vec<String>, CliError> {
        match &self.backend {
            Backend::Local { jobs } => Ok(self.run_local(out, batch, *jobs)),
            Backend::Dask { scheduler } => {
                let todo: Vec<&Job> = batch.iter().filter(|job| !kept(job, out)).collect();
                if todo.is_empty() {
                    return Ok(Vec::new());
                }
                crate::dask::run_batch(scheduler, out, &todo, &self.stop)
            }
        }
    }

    fn run_local(&self, out: &Path, batch: &[Job], jobs: usize) -> Vec<String> {
        let next = AtomicUsize::new(0);
        let errors = Mutex::new(Vec::new());
        std::thread::scope(|s| {
            for _ in 0..jobs.max(1).min(batch.len()) {
                s.spawn(|| {
                    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a thread");
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        if k >= batch.len() || self.stop.load(Ordering::Relaxed) {
                            break;
                        }
                        let job = &batch[k];
                        if kept(job, out) {
                            continue;
                        }
                        if let Err(e) = self.run_one(job, out, &pool) {
                            errors.lock().unwrap().push(format!("{}: {e}", job.label));
                        }
                    }
                });
            }
        });
        errors.into_inner().unwrap()
    }

    /// One run on this thread's pool: from its checkpoint where it has one of its settings.
    fn run_one(&self, job: &Job, out: &Path, pool: &rayon::ThreadPool) -> dem_core::Result<()> {
        let lc = job.load()?;
        let h5 = job.result(out);
        let cp = checkpoint_path(&h5);
        let start = Start::of(&lc, &h5);
        match &start {
            Start::Checkpoint(_) => eprintln!("{}: resuming {}", job.label, cp.display()),
            Start::Over(why) => eprintln!("{}: not resuming {} ({why}); starting over", job.label, cp.display()),
            Start::Fresh => {}
        }
        if !matches!(start, Start::Checkpoint(_)) {
            eprintln!("{}: running", job.label);
        }
        let mut obs = Stop(self.stop.clone());
        let done = pool.install(|| start.run(&lc, &h5, &mut obs, &AnalysisOptions::default()))?;
        eprintln!("{}: done in {:.1} s", job.label, done.outcome.wall_seconds);
        Ok(())
    }
}

/// Whether the result of `job` is in `out` already (said so when it is).
fn kept(job: &Job, out: &Path) -> bool {
    let h5 = job.result(out);
    let there = h5.exists();
    if there {
        eprintln!("{}: kept {}", job.label, h5.display());
    }
    there
}
