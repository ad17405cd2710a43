//! Where a run of a study or a sweep starts: from the beginning, or from the checkpoint a
//! stopped (Ctrl-C) or killed (after a periodic checkpoint) earlier run of it left beside its
//! result file. A checkpoint is continued only when it is of the same settings: another
//! `--set` or an edited case starts the run over, leaving the checkpoint to be replaced.

use super::{Executed, LoadedCase, execute, read_checkpoint, resume_checkpoint};
use crate::analysis::AnalysisOptions;
use crate::error::Result;
use crate::io::{CheckpointFile, checkpoint_path};
use crate::protocol::Observer;
use std::path::Path;

/// How a run of a case into a result file starts.
pub enum Start {
    /// No checkpoint: from the beginning.
    Fresh,
    /// From the checkpoint beside the result file.
    Checkpoint(Box<CheckpointFile>),
    /// A checkpoint is there but cannot be continued (why: unreadable, of other settings):
    /// from the beginning.
    Over(String),
}

impl Start {
    /// Where the run of `lc` into `out` starts, from the checkpoint `out.checkpoint` if any.
    pub fn of(lc: &LoadedCase, out: &Path) -> Start {
        let cp = checkpoint_path(out);
        if !cp.exists() {
            return Start::Fresh;
        }
        match read_checkpoint(&cp) {
            Ok(old) if old.info.resolved_case_json == lc.resolved_json() => Start::Checkpoint(Box::new(old)),
            Ok(_) => Start::Over("it is of other settings".into()),
            Err(e) => Start::Over(e.to_string()),
        }
    }

    /// Runs `lc` into `out` from here, `extra` observing too. Must be called inside the rayon
    /// pool that sets the thread count.
    pub fn run(
        self,
        lc: &LoadedCase,
        out: &Path,
        extra: &mut dyn Observer,
        analysis: &AnalysisOptions,
    ) -> Result<Executed> {
        match self {
            Start::Checkpoint(cp) => resume_checkpoint(*cp, &checkpoint_path(out), extra, analysis),
            Start::Fresh | Start::Over(_) => execute(lc, out, extra, analysis),
        }
    }
}
