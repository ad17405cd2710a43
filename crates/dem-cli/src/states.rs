//! The states of a result file that `dem export` and `dem render` take: the final state,
//! snapshot K, or every state in time order; each error names the flag at fault.

use crate::CliError;
use dem_core::analysis::{CoordinationOptions, coordination};
use dem_core::io::{IoError, ResultFile, Snapshot};
use std::path::{Path, PathBuf};

/// Which states a command takes, from `--snapshot K` / `--all-snapshots` / neither.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Selection {
    /// The final state (the default).
    Final,
    /// Snapshot K (`--snapshot K`).
    Snapshot(usize),
    /// Every snapshot, then the final state (`--all-snapshots`).
    All,
}

impl Selection {
    /// From the two flags (clap keeps them exclusive).
    pub fn from_flags(snapshot: Option<usize>, all: bool) -> Selection {
        match (snapshot, all) {
            (Some(k), _) => Selection::Snapshot(k),
            (None, true) => Selection::All,
            (None, false) => Selection::Final,
        }
    }
}

/// One state of a result file, by where it is stored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StateRef {
    /// `/snapshots/K`.
    Snapshot(usize),
    /// `/final`.
    Final,
}

/// A result file opened to read its states.
pub struct Source {
    file: ResultFile,
    path: PathBuf,
}

fn bad(e: IoError) -> CliError {
    CliError::input(e.to_string())
}

impl Source {
    /// Opens `path`; a file that is not a result is bad input.
    pub fn open(path: &Path) -> Result<Source, CliError> {
        Ok(Source { file: ResultFile::open(path).map_err(bad)?, path: path.to_path_buf() })
    }

    /// The result file.
    pub fn file(&self) -> &ResultFile {
        &self.file
    }

    /// The states of `sel`, in time order. `All` is every snapshot then the final state,
    /// unless the final state is the last snapshot's step (the same state twice).
    pub fn select(&self, sel: Selection) -> Result<Vec<StateRef>, CliError> {
        let count = self.file.snapshot_count().map_err(bad)?;
        let final_step = self.file.final_step().map_err(bad)?;
        let unfinished = || format!("{}: no final state (the run did not finish)", self.path.display());
        match sel {
            Selection::Final => match final_step {
                Some(_) => Ok(vec![StateRef::Final]),
                None => Err(CliError::input(format!("{}; give --snapshot K or --all-snapshots", unfinished()))),
            },
            Selection::Snapshot(k) if k < count => Ok(vec![StateRef::Snapshot(k)]),
            Selection::Snapshot(k) => Err(CliError::input(match count {
                0 => format!("--snapshot {k}: {} has no snapshots", self.path.display()),
                _ => format!("--snapshot {k}: {} has {count} snapshots, 0 to {}", self.path.display(), count - 1),
            })),
            Selection::All => {
                let mut states: Vec<StateRef> = (0..count).map(StateRef::Snapshot).collect();
                let last_step = count.checked_sub(1).map(|k| self.file.snapshot_step(k)).transpose().map_err(bad)?;
                if final_step.is_some() && final_step != last_step {
                    states.push(StateRef::Final);
                }
                if states.is_empty() {
                    return Err(CliError::input(format!("--all-snapshots: {}; it has no snapshots", unfinished())));
                }
                Ok(states)
            }
        }
    }

    /// Reads one state.
    pub fn read(&self, s: StateRef) -> Result<Snapshot, CliError> {
        match s {
            StateRef::Snapshot(k) => self.file.snapshot(k).map_err(bad),
            StateRef::Final => self.file.final_state().map_err(bad)?.ok_or_else(|| {
                CliError::input(format!("{}: no final state (the run did not finish)", self.path.display()))
            }),
        }
    }
}

/// What a list of states is, in words: "the final state", "snapshot 2", "5 states (every
/// snapshot and the final state)".
pub fn describe(states: &[StateRef]) -> String {
    match states {
        [StateRef::Final] => "the final state".to_string(),
        [StateRef::Snapshot(k)] => format!("snapshot {k}"),
        _ => format!(
            "{} states (every snapshot{})",
            states.len(),
            if states.contains(&StateRef::Final) { " and the final state" } else { "" }
        ),
    }
}

/// Refuses an output that is the source itself (the same file under any name).
pub fn refuse_overwriting(source: &Path, out: &Path) -> Result<(), CliError> {
    let same = match (std::fs::canonicalize(source), std::fs::canonicalize(out)) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(CliError::input(format!(
            "-o {}: the output would overwrite its source {}",
            out.display(),
            source.display()
        )));
    }
    Ok(())
}

/// Per-particle coordination of a state, as the analysis counts it (centre distance within
/// 1.01 (r_i + r_j), `dem analyze`'s default); `None` for a state without particles.
pub fn coordination_of(s: &Snapshot) -> Result<Option<Vec<usize>>, CliError> {
    if s.is_empty() {
        return Ok(None);
    }
    let p = s.packing().map_err(|e| CliError::input(e.to_string()))?;
    let c = coordination(&p, &CoordinationOptions::default()).map_err(|e| CliError::input(e.to_string()))?;
    Ok(Some(c.per_particle))
}
