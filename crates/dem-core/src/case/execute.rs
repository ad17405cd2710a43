//! One case end to end, as the CLI and the Python module run it: resolve, simulate while
//! recording into the result file, analyse the final packing, store the analysis.

use super::{LoadedCase, Readers, Resolved, RunOutcome, law_name, load_case_str, resume_resolved, run_resolved};
use crate::analysis::{AnalysisOptions, AnalysisReport, analyze};
use crate::error::{DemError, Result};
use crate::io::{CheckpointFile, Recorder, RunInfo, checkpoint_path};
use crate::protocol::{EncodedState, Observer, SimView, Stage, StageRecord};
use std::path::{Path, PathBuf};

/// What [`execute`] returns.
pub struct Executed {
    /// The resolved case.
    pub resolved: Resolved,
    /// The run.
    pub outcome: RunOutcome,
    /// Analysis of the final packing.
    pub analysis: AnalysisReport,
    /// The result file written.
    pub path: PathBuf,
}

/// Hands every event to two observers.
struct Tee<'a> {
    a: &'a mut dyn Observer,
    b: &'a mut dyn Observer,
}

impl Observer for Tee<'_> {
    fn sample(&mut self, s: &dyn SimView, st: Stage) -> Result<()> {
        self.a.sample(s, st)?;
        self.b.sample(s, st)
    }
    fn snapshot(&mut self, s: &dyn SimView, st: Stage) -> Result<()> {
        self.a.snapshot(s, st)?;
        self.b.snapshot(s, st)
    }
    fn stage_done(&mut self, s: &dyn SimView, r: &StageRecord) -> Result<()> {
        self.a.stage_done(s, r)?;
        self.b.stage_done(s, r)
    }
    fn checkpoint(&mut self, s: &dyn SimView, state: &EncodedState) -> Result<()> {
        self.a.checkpoint(s, state)?;
        self.b.checkpoint(s, state)
    }
    fn interrupted(&self) -> bool {
        self.a.interrupted() || self.b.interrupted()
    }
}

/// Runs `lc` into the result file `out`, with `extra` observing too (progress, Ctrl-C).
/// Must be called inside the rayon pool that sets the thread count.
pub fn execute(lc: &LoadedCase, out: &Path, extra: &mut dyn Observer, analysis: &AnalysisOptions) -> Result<Executed> {
    let res = Resolved::new(lc, &Readers::files())?;
    let info = RunInfo {
        engine_version: env!("CARGO_PKG_VERSION").to_string(),
        case_text: lc.text.clone(),
        resolved_case_json: lc.resolved_json(),
        seed: res.seed,
        contact_law: law_name(&res),
        damping_mapping: format!("{:?}", res.damping),
        threads: rayon::current_num_threads(),
        created_unix: std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs_f64())
            .unwrap_or(0.0),
    };
    let mut rec = Recorder::create(out, &info, &lc.dir).map_err(|e| DemError::Io(e.to_string()))?;
    let outcome = run_resolved(&res, &lc.case.output, &mut Tee { a: &mut rec, b: extra })?;
    finish(rec, res, outcome, analysis)
}

/// Continues the run checkpointed in `checkpoint` (written by [`execute`] or an earlier
/// resume) into its result file, with `extra` observing too. Snapshots already in the
/// result's `.partial` file are kept.
pub fn resume(checkpoint: &Path, extra: &mut dyn Observer, analysis: &AnalysisOptions) -> Result<Executed> {
    resume_checkpoint(read_checkpoint(checkpoint)?, checkpoint, extra, analysis)
}

/// Reads a checkpoint file and checks its format.
pub fn read_checkpoint(checkpoint: &Path) -> Result<CheckpointFile> {
    CheckpointFile::read(checkpoint).map_err(|e| DemError::invalid(checkpoint.display().to_string(), e))
}

/// [`resume`] of a checkpoint already read (by [`read_checkpoint`] from `checkpoint`).
pub fn resume_checkpoint(
    cp: CheckpointFile,
    checkpoint: &Path,
    extra: &mut dyn Observer,
    analysis: &AnalysisOptions,
) -> Result<Executed> {
    let source = checkpoint.display().to_string();
    let lc = load_case_str(&cp.info.case_text, &[], &source, cp.case_dir.clone())?;
    let res = Resolved::new(&lc, &Readers::files())?;
    let partial = {
        let mut s = cp.result.as_os_str().to_owned();
        s.push(".partial");
        PathBuf::from(s)
    };
    let mut snapshots = Vec::new();
    if let Ok(f) = crate::io::ResultFile::open(&partial) {
        let n = f.snapshot_count().map_err(|e| DemError::Io(e.to_string()))?;
        for i in 0..n {
            let s = f.snapshot(i).map_err(|e| DemError::Io(e.to_string()))?;
            // Keep only what precedes the checkpoint; later snapshots will be written again.
            if s.step <= cp.state.steps {
                snapshots.push(s);
            }
        }
    }
    let mut rec = Recorder::resume(&cp.result, &cp, &snapshots).map_err(|e| DemError::Io(e.to_string()))?;
    let outcome = resume_resolved(&res, &lc.case.output, &mut Tee { a: &mut rec, b: extra }, &cp.state)?;
    finish(rec, res, outcome, analysis)
}

fn finish(rec: Recorder, res: Resolved, outcome: RunOutcome, analysis: &AnalysisOptions) -> Result<Executed> {
    let f = &outcome.final_state;
    let packing = f.packing().map_err(|e| DemError::invalid("analysis", e.to_string()))?;
    let report = analyze(&packing, analysis).map_err(|e| DemError::invalid("analysis", e.to_string()))?;
    let last = outcome.final_state.clone();
    let path = rec.finish(last, &report).map_err(|e| DemError::Io(e.to_string()))?;
    // The run is complete: its checkpoint (of either version) is no longer needed.
    let cp = checkpoint_path(&path);
    let _ = std::fs::remove_file(&cp);
    let _ = std::fs::remove_file(cp.with_extension("checkpoint.json"));
    Ok(Executed { resolved: res, outcome, analysis: report, path })
}
