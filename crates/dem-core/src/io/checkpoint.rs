//! Checkpoint files: everything a stopped run needs to go on bit for bit, beside its result
//! (`out.h5.checkpoint`).
//!
//! Layout: the 8 bytes [`MAGIC`], the length of the head (u64, little-endian), the head (CBOR:
//! format, version, the result's path, the run information, the outputs so far), then the
//! run's state ([`EncodedState`]: CBOR, f64 as their 8 bytes). The state is written as encoded
//! and read back as bytes, so neither side holds a tree of values: ~0.45 kB per particle of a
//! dense bed on disk and about as much in memory while written, where the JSON of version 1
//! took ~1.2 kB on disk and ~22 kB in memory. Version 1 (JSON, `out.h5.checkpoint.json`) is
//! still read.

use super::{RunInfo, TimeSeries};
use crate::protocol::{EncodedState, StageRecord};
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// The first bytes of a checkpoint file (version 2).
pub const MAGIC: &[u8; 8] = b"DEMCKPT2";

/// A checkpoint: the run's state plus what the recorder wrote so far.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckpointFile {
    /// The result file the run writes.
    pub result: PathBuf,
    /// Folder the case's relative paths are resolved against.
    pub case_dir: PathBuf,
    /// The run information (with the case text).
    pub info: RunInfo,
    /// Time series so far.
    pub series: TimeSeries,
    /// Stages finished so far.
    pub stages: Vec<StageRecord>,
    /// The simulation, protocol and runner state ([`crate::protocol::RunState`]).
    pub state: EncodedState,
}

/// The head's fields that both versions share.
#[derive(Serialize, Deserialize)]
struct Common {
    format: String,
    version: u32,
    result: PathBuf,
    case_dir: PathBuf,
    info: RunInfo,
    series: TimeSeries,
    stages: Vec<StageRecord>,
}

/// What precedes the state in the file.
#[derive(Serialize, Deserialize)]
struct Head {
    #[serde(flatten)]
    common: Common,
    steps: u64,
}

/// Version 1: one JSON document.
#[derive(Deserialize)]
struct JsonV1 {
    #[serde(flatten)]
    common: Common,
    state: serde_json::Value,
}

impl Common {
    /// The checkpoint of this head and `state`, if the format is `version`'s.
    fn with_state(self, version: u32, state: EncodedState) -> Result<CheckpointFile, String> {
        if self.format != "dem-checkpoint" || self.version != version {
            return Err(format!("unknown checkpoint format {} v{}", self.format, self.version));
        }
        let Common { result, case_dir, info, series, stages, .. } = self;
        Ok(CheckpointFile { result, case_dir, info, series, stages, state })
    }
}

/// Path of the checkpoint of result file `out`.
pub fn checkpoint_path(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".checkpoint");
    PathBuf::from(s)
}

/// The result file of checkpoint `cp` (either version's name).
pub fn result_of_checkpoint(cp: &Path) -> PathBuf {
    let s = cp.to_string_lossy();
    let stem = s.strip_suffix(".checkpoint").or_else(|| s.strip_suffix(".checkpoint.json")).unwrap_or(&s);
    PathBuf::from(stem)
}

impl CheckpointFile {
    /// Writes the checkpoint of `self.result` beside it: aside first, then renamed, so a crash
    /// while writing leaves the previous checkpoint whole.
    pub fn write(&self) -> Result<PathBuf, String> {
        let path = checkpoint_path(&self.result);
        let mut tmp = path.clone().into_os_string();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        let common = Common {
            format: "dem-checkpoint".into(),
            version: 2,
            result: self.result.clone(),
            case_dir: self.case_dir.clone(),
            info: self.info.clone(),
            series: self.series.clone(),
            stages: self.stages.clone(),
        };
        let head = Head { common, steps: self.state.steps };
        let mut head_bytes = Vec::new();
        ciborium::into_writer(&head, &mut head_bytes).map_err(|e| format!("cannot serialise the checkpoint: {e}"))?;
        let write = || -> std::io::Result<()> {
            let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
            f.write_all(MAGIC)?;
            f.write_all(&(head_bytes.len() as u64).to_le_bytes())?;
            f.write_all(&head_bytes)?;
            f.write_all(&self.state.bytes)?;
            f.into_inner().map_err(|e| e.into_error())?.sync_all()?;
            std::fs::rename(&tmp, &path)
        };
        write().map_err(|e| format!("cannot write the checkpoint {}: {e}", path.display()))?;
        Ok(path)
    }

    /// Reads a checkpoint of either version; the error says why it is not one.
    pub fn read(path: &Path) -> Result<CheckpointFile, String> {
        let mut f = std::fs::File::open(path).map_err(|e| format!("cannot read the checkpoint: {e}"))?;
        let mut magic = Vec::with_capacity(8);
        (&mut f).take(8).read_to_end(&mut magic).map_err(|e| format!("cannot read the checkpoint: {e}"))?;
        if magic == MAGIC {
            let mut len = [0u8; 8];
            f.read_exact(&mut len).map_err(|e| format!("not a checkpoint: truncated head ({e})"))?;
            let len = u64::from_le_bytes(len);
            let size = f.metadata().map_err(|e| format!("cannot read the checkpoint: {e}"))?.len();
            if len > size {
                return Err(format!("not a checkpoint: a head of {len} bytes in a file of {size}"));
            }
            let mut head = vec![0u8; len as usize];
            f.read_exact(&mut head).map_err(|e| format!("not a checkpoint: truncated head ({e})"))?;
            let head: Head = ciborium::from_reader(&head[..]).map_err(|e| format!("not a checkpoint: {e}"))?;
            let mut bytes = Vec::with_capacity(size.saturating_sub(16 + len) as usize);
            f.read_to_end(&mut bytes).map_err(|e| format!("cannot read the checkpoint: {e}"))?;
            return head.common.with_state(2, EncodedState { steps: head.steps, bytes });
        }
        let mut text = magic;
        f.read_to_end(&mut text).map_err(|e| format!("cannot read the checkpoint: {e}"))?;
        let v1: JsonV1 = serde_json::from_slice(&text).map_err(|e| format!("not a checkpoint: {e}"))?;
        // The JSON tree re-encoded: the same values (JSON numbers round-trip f64 exactly).
        let steps = v1.state["sim"]["steps"].as_u64().ok_or("not a checkpoint: no sim.steps in its state")?;
        let mut bytes = Vec::new();
        ciborium::into_writer(&v1.state, &mut bytes).map_err(|e| format!("not a checkpoint: {e}"))?;
        v1.common.with_state(1, EncodedState { steps, bytes })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    #[serde(tag = "kind")]
    enum Stage {
        Grow { rate: f64 },
    }

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct State {
        steps: u64,
        dt: f64,
        pos: Vec<[f64; 3]>,
        stage: Stage,
        plate: Option<f64>,
    }

    fn state() -> State {
        let pos = (0..50).map(|i| [0.1 * i as f64, 1.0 / (i as f64 + 3.0), -1e-300 * i as f64]).collect();
        State { steps: 12_345, dt: 1.0e-8 / 3.0, pos, stage: Stage::Grow { rate: std::f64::consts::PI }, plate: None }
    }

    fn file(dir: &Path, s: &State) -> CheckpointFile {
        let mut bytes = Vec::new();
        ciborium::into_writer(s, &mut bytes).unwrap();
        let info = RunInfo { case_text: "name = \"x\"".into(), ..RunInfo::default() };
        CheckpointFile {
            result: dir.join("r.h5"),
            case_dir: dir.to_path_buf(),
            info,
            series: TimeSeries { time: vec![0.0, 1e-4], ..TimeSeries::default() },
            stages: vec![StageRecord { name: "seed".into(), ..StageRecord::default() }],
            state: EncodedState { steps: s.steps, bytes },
        }
    }

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dem-checkpoint-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_checkpoint_reads_back_bit_for_bit_and_a_broken_one_is_refused() {
        let d = tmp("v2");
        let cp = file(&d, &state());
        let path = cp.write().unwrap();
        assert_eq!(path, d.join("r.h5.checkpoint"));
        assert_eq!(result_of_checkpoint(&path), d.join("r.h5"));
        let back = CheckpointFile::read(&path).unwrap();
        assert_eq!(back, cp);
        let s: State = ciborium::from_reader(&back.state.bytes[..]).unwrap();
        assert_eq!(s, state());
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..20]).unwrap();
        assert!(CheckpointFile::read(&path).unwrap_err().contains("not a checkpoint"));
        std::fs::write(&path, b"neither").unwrap();
        assert!(CheckpointFile::read(&path).unwrap_err().contains("not a checkpoint"));
    }

    #[test]
    fn a_version_1_json_checkpoint_is_read_with_the_same_values() {
        let d = tmp("v1");
        let cp = file(&d, &state());
        let v1 = serde_json::json!({
            "format": "dem-checkpoint", "version": 1, "result": cp.result, "case_dir": cp.case_dir,
            "info": cp.info, "series": cp.series, "stages": cp.stages,
            "state": { "sim": { "steps": 12_345 }, "rest": serde_json::to_value(state()).unwrap() },
        });
        let path = d.join("r.h5.checkpoint.json");
        std::fs::write(&path, serde_json::to_vec(&v1).unwrap()).unwrap();
        assert_eq!(result_of_checkpoint(&path), d.join("r.h5"));
        let back = CheckpointFile::read(&path).unwrap();
        assert_eq!((back.state.steps, &back.info, &back.series), (12_345, &cp.info, &cp.series));
        #[derive(Deserialize)]
        struct Wrapped {
            rest: State,
        }
        let w: Wrapped = ciborium::from_reader(&back.state.bytes[..]).unwrap();
        assert_eq!(w.rest, state(), "JSON numbers round-trip f64 exactly");
    }
}
