//! The scheduler backend of the job runner (`--scheduler ADDRESS`): the batch of runs (case
//! file and overrides, or case text and its folder; the output folder) goes as JSON to the
//! found Python's `dem.sweep.main`, which submits each run to the Dask cluster of that
//! scheduler (keeping finished runs, resuming checkpointed ones, resubmitting those of lost
//! workers) and reports each as it finishes, one JSON line on its stdout.

use crate::CliError;
use crate::jobs::{CaseOf, Job};
use serde::Deserialize;
use std::collections::HashSet;
use std::io::{BufRead, BufReader, Read, Write};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};

/// How long the Python side waits for the scheduler to answer, s.
const CONNECT_TIMEOUT_S: u32 = 10;
/// What the Python side runs: `dem.sweep.main` on the arguments that follow (imported from
/// the module: the package's attribute `dem.sweep` is the function).
const MAIN: &str = "import sys; from dem.sweep import main; sys.exit(main(sys.argv[1:]))";
/// The exit code of `dem.sweep.main` when no scheduler answered.
const NO_SCHEDULER: i32 = 3;
/// Lines of the Python side's stderr shown when it fails.
const STDERR_TAIL: usize = 15;

/// One run's line from `dem.sweep.main`.
#[derive(Deserialize)]
struct Report {
    name: String,
    /// kept, ran, resumed or failed.
    how: String,
    error: Option<String>,
    wall_seconds: Option<f64>,
}

/// Makes the runs of `batch` into `out` on the cluster of `scheduler`; the runs that failed,
/// one line each (`label: why`), or an error where the cluster cannot be used at all.
pub fn run_batch(scheduler: &str, out: &Path, batch: &[&Job], stop: &AtomicBool) -> Result<Vec<String>, CliError> {
    let py = crate::python::with_modules(&["dem.sweep", "distributed"]).ok_or_else(|| {
        CliError::input(format!(
            "--scheduler {scheduler}: no Python with the `dem` module and dask.distributed was found (tried {}); \
             install both into one, e.g. `.venv/bin/python -m pip install \"./crates/dem-py[sweep]\"` \
             (the module with dask[distributed]), or name one with DEM_PYTHON=/path/to/python",
            crate::python::candidates().join(", ")
        ))
    })?;
    let input = batch_json(out, batch)?;
    let mut child = Command::new(&py)
        .args(["-c", MAIN, "--scheduler", scheduler, "--connect-timeout", &CONNECT_TIMEOUT_S.to_string()])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| CliError::failure(format!("--scheduler: cannot start {py}: {e}")))?;
    // Drained aside, so that neither pipe fills while the other is read.
    let mut stderr = child.stderr.take().expect("piped");
    let drain = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    // Written in full and closed: the Python side reads it to the end before it connects.
    let written = child.stdin.take().expect("piped").write_all(input.as_bytes());
    let label = |name: &str| batch.iter().find(|j| j.name == name).map_or(name.to_string(), |j| j.label.clone());
    let mut errors = Vec::new();
    let mut reported = HashSet::new();
    for line in BufReader::new(child.stdout.take().expect("piped")).lines() {
        let Ok(line) = line else { break };
        // Anything else a library prints on stdout is not ours.
        let Ok(r) = serde_json::from_str::<Report>(&line) else { continue };
        let l = label(&r.name);
        match (r.error, r.how.as_str()) {
            (Some(e), _) => errors.push(format!("{l}: {e}")),
            (None, "kept") => eprintln!("{l}: kept {}", out.join(format!("{}.h5", r.name)).display()),
            (None, how) => eprintln!("{l}: {how} on the cluster, done in {:.1} s", r.wall_seconds.unwrap_or(f64::NAN)),
        }
        reported.insert(r.name);
    }
    let status = child.wait().map_err(|e| CliError::failure(format!("--scheduler: {py}: {e}")))?;
    let err = drain.join().unwrap_or_default();
    let tail: Vec<&str> = err.lines().rev().take(STDERR_TAIL).collect::<Vec<_>>().into_iter().rev().collect();
    if status.code() == Some(NO_SCHEDULER) {
        return Err(CliError::input(format!(
            "--scheduler {scheduler}: {}; nothing was sent to it (the results in {} are kept)",
            tail.last().copied().unwrap_or("no Dask scheduler answered"),
            out.display()
        )));
    }
    written.map_err(|e| CliError::failure(format!("--scheduler: cannot hand the runs to {py}: {e}")))?;
    let why = if stop.load(Ordering::Relaxed) {
        "interrupted (a run already on the cluster goes on and writes its result)".to_string()
    } else {
        format!("not reported: the Dask sweep ({py}) ended with {status}:\n    {}", tail.join("\n    "))
    };
    for job in batch.iter().filter(|j| !reported.contains(&j.name)) {
        errors.push(format!("{}: {why}", job.label));
    }
    Ok(errors)
}

/// The batch as `dem.sweep.main` reads it: the output folder and, per run, its name and its
/// case (file and overrides, or text and folder), every path absolute (the workers may not
/// share this folder as their current one).
fn batch_json(out: &Path, batch: &[&Job]) -> Result<String, CliError> {
    let abs = |p: &Path| {
        // A case file named without a folder has an empty one: the current folder.
        let p = if p.as_os_str().is_empty() { Path::new(".") } else { p };
        std::path::absolute(p)
            .map(|p| p.display().to_string())
            .map_err(|e| CliError::failure(format!("{}: {e}", p.display())))
    };
    let mut runs = Vec::new();
    for job in batch {
        runs.push(match &job.case {
            CaseOf::File { path, overrides } => {
                serde_json::json!({"name": job.name, "case": abs(path)?, "overrides": overrides})
            }
            CaseOf::Text { text, source, dir } => {
                serde_json::json!({"name": job.name, "toml": text, "source": source, "dir": abs(dir)?})
            }
        });
    }
    Ok(serde_json::json!({"out": abs(out)?, "runs": runs}).to_string())
}
