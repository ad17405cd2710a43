//! Input and output of the engine: initial states (CSV, LAMMPS/LIGGGHTS data files), the
//! HDF5 result file of a run (with its XDMF sidecar for ParaView), final packings from
//! either a result file or a peer's dump (for comparisons), and states exported for viewers
//! (LAMMPS dumps for OVITO, VTK `.vtu`/`.pvd` for ParaView).
//!
//! Guarantees shared by every reader and writer here:
//! - bad input never panics: it returns an [`IoError`] whose `Display` names the file, the
//!   line or HDF5 object at fault and the reason, ready to be shown to a user as it is;
//! - all numbers are `f64` and are written in Rust's shortest round-trip form, so a state
//!   written and read back is bit-for-bit the same.

pub mod atomic;
pub mod checkpoint;
pub mod initial_state;
pub mod lammps_dump;
pub mod packing_file;
pub mod recorder;
pub mod result_file;
pub mod vtu;

pub use atomic::{AtomicFile, write_atomic};
pub use checkpoint::{CheckpointFile, checkpoint_path, result_of_checkpoint};
pub use initial_state::{InitialState, read_csv, read_lammps_data, write_csv, write_lammps_data};
pub use lammps_dump::{DUMP_COLUMNS, DumpFrame, DumpWriter, is_lammps_dump, read_lammps_dump};
pub use packing_file::{PackingFile, read_packing};
pub use recorder::{Recorder, snapshot_of, write_analysis};
pub use result_file::{ResultFile, ResultWriter, RunInfo, Snapshot, StageRecord, TimeSeries};
pub use vtu::{write_pvd, write_vtu};

use std::path::{Path, PathBuf};
use thiserror::Error;

/// Any failure of reading or writing a file. Every variant carries the path; the message is
/// complete on its own (the CLI prints it without context).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum IoError {
    /// The file does not exist or the operating system refused to read it.
    #[error("cannot read '{}': {reason}", path.display())]
    Unreadable {
        /// The file.
        path: PathBuf,
        /// The operating system's reason (e.g. "No such file or directory").
        reason: String,
    },
    /// The file (or its temporary sibling) could not be created, written or renamed.
    #[error("cannot write '{}': {reason}", path.display())]
    Unwritable {
        /// The file.
        path: PathBuf,
        /// The operating system's (or HDF5's) reason.
        reason: String,
    },
    /// A text file holds something that is not what its format allows.
    #[error("'{}', line {line}: {reason}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number of the offending line.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// The file is readable but is not a result file of this engine.
    #[error("'{}' is not a result file of this engine: {missing}", path.display())]
    NotResult {
        /// The file.
        path: PathBuf,
        /// What was looked for and not found (e.g. "no group /info").
        missing: String,
    },
    /// The HDF5 library reported an error on an object of the file.
    #[error("HDF5 error in '{}': {message}", path.display())]
    Hdf5 {
        /// The file.
        path: PathBuf,
        /// The object concerned and HDF5's message.
        message: String,
    },
    /// The file ends before its own header says it should.
    #[error("'{}' is truncated: {reason}", path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Where it ends and what was still expected.
        reason: String,
    },
    /// Data handed to a writer is inconsistent (lengths differ, a value is not finite...).
    #[error("refusing to write '{}': {reason}", path.display())]
    InvalidData {
        /// The file that would have been written.
        path: PathBuf,
        /// What is inconsistent.
        reason: String,
    },
}

impl IoError {
    pub(crate) fn unreadable(path: &Path, err: &std::io::Error) -> Self {
        IoError::Unreadable { path: path.to_path_buf(), reason: err.to_string() }
    }

    pub(crate) fn unwritable(path: &Path, reason: impl std::fmt::Display) -> Self {
        IoError::Unwritable { path: path.to_path_buf(), reason: reason.to_string() }
    }

    pub(crate) fn parse(path: &Path, line: usize, reason: impl Into<String>) -> Self {
        IoError::Parse { path: path.to_path_buf(), line, reason: reason.into() }
    }

    pub(crate) fn invalid(path: &Path, reason: impl Into<String>) -> Self {
        IoError::InvalidData { path: path.to_path_buf(), reason: reason.into() }
    }

    /// The path the error is about.
    pub fn path(&self) -> &Path {
        match self {
            IoError::Unreadable { path, .. }
            | IoError::Unwritable { path, .. }
            | IoError::Parse { path, .. }
            | IoError::NotResult { path, .. }
            | IoError::Hdf5 { path, .. }
            | IoError::Truncated { path, .. }
            | IoError::InvalidData { path, .. } => path,
        }
    }
}

/// `s` with the five XML special characters escaped, for attribute values and text.
pub(crate) fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Result alias of this module.
pub type IoResult<T> = std::result::Result<T, IoError>;
