//! [`Recorder`]: the observer that writes a run into its result file as it goes: the run
//! information first, each snapshot when due (flushed, so a killed run keeps what was
//! written), stages and time series at every stage end, then the final state and the
//! analysis, and the rename into place.

use super::{CheckpointFile, IoError, ResultWriter, RunInfo, Snapshot, TimeSeries};
use crate::analysis::AnalysisReport;
use crate::error::Result;
use crate::protocol::{EncodedState, Observer, SimView, Stage, StageRecord};
use std::path::{Path, PathBuf};

/// Writes a run to `out.h5` (through `out.h5.partial`), and its checkpoints to
/// `out.h5.checkpoint`.
pub struct Recorder {
    writer: ResultWriter,
    series: TimeSeries,
    stages: Vec<StageRecord>,
    info: RunInfo,
    case_dir: PathBuf,
}

fn to_dem(e: IoError) -> crate::DemError {
    crate::DemError::Io(format!("cannot write the result: {e}"))
}

/// The state seen through `sim` as a snapshot.
pub fn snapshot_of(sim: &dyn SimView, stage: &str) -> Snapshot {
    let p = sim.particles();
    Snapshot {
        step: sim.steps(),
        time: sim.time(),
        stage: stage.to_string(),
        positions: p.pos.clone(),
        radii: p.radius.clone(),
        velocities: p.vel.clone(),
        angular_velocities: p.omega.clone(),
        materials: p.material.clone(),
        contact_forces: Some(p.force.clone()),
        bounds: sim.walls().bounds,
        shape: sim.shape().cloned(),
    }
}

impl Recorder {
    /// Starts the result file `out` with `info`; `case_dir` resolves the case's relative
    /// paths on resume.
    pub fn create(out: &Path, info: &RunInfo, case_dir: &Path) -> std::result::Result<Self, IoError> {
        if let Some(dir) = out.parent()
            && !dir.as_os_str().is_empty()
        {
            std::fs::create_dir_all(dir)
                .map_err(|e| IoError::Unwritable { path: dir.to_path_buf(), reason: e.to_string() })?;
        }
        let mut writer = ResultWriter::create(out)?;
        writer.write_info(info)?;
        writer.flush()?;
        Ok(Recorder {
            writer,
            series: TimeSeries::default(),
            stages: Vec::new(),
            info: info.clone(),
            case_dir: case_dir.to_path_buf(),
        })
    }

    /// Continues a checkpointed run: the outputs so far (`snapshots` from the old partial
    /// file, `series`, `stages`) are written first.
    pub fn resume(out: &Path, cp: &CheckpointFile, snapshots: &[Snapshot]) -> std::result::Result<Self, IoError> {
        let mut r = Recorder::create(out, &cp.info, &cp.case_dir)?;
        for s in snapshots {
            r.writer.append_snapshot(s)?;
        }
        r.series = cp.series.clone();
        // A checkpoint written before a column was recorded: its samples so far have none.
        r.series.fill_missing();
        r.stages = cp.stages.clone();
        r.writer.write_stages(&r.stages)?;
        r.writer.write_timeseries(&r.series)?;
        r.writer.flush()?;
        Ok(r)
    }

    /// Writes the final state and the analysis and moves the file into place.
    pub fn finish(mut self, last: Snapshot, analysis: &AnalysisReport) -> std::result::Result<PathBuf, IoError> {
        self.writer.write_stages(&self.stages)?;
        self.writer.write_timeseries(&self.series)?;
        self.writer.write_final(&last)?;
        write_analysis(&mut self.writer, analysis)?;
        self.writer.finish()
    }
}

/// Stores `a` in `/analysis` of an open writer: the report as JSON plus its main arrays.
pub fn write_analysis(w: &mut ResultWriter, a: &AnalysisReport) -> std::result::Result<(), IoError> {
    let json = serde_json::to_string(a).unwrap_or_default();
    let cells: Vec<f64> = a.porosity_cells.iter().flatten().flatten().copied().collect();
    let (nx, ny) = (a.porosity_cells.len(), a.porosity_cells.first().map_or(0, Vec::len));
    let nz = a.porosity_cells.first().and_then(|v| v.first()).map_or(0, Vec::len);
    w.write_analysis(
        &json,
        &[
            ("rdf_r", &a.rdf_r, &[a.rdf_r.len()]),
            ("rdf_g", &a.rdf_g, &[a.rdf_g.len()]),
            ("porosity_cells", &cells, &[nx, ny, nz]),
        ],
    )
}

impl Observer for Recorder {
    fn sample(&mut self, sim: &dyn SimView, _: Stage) -> Result<()> {
        let p = sim.particles();
        let contacts = sim.contact_count() as f64;
        let s = &mut self.series;
        s.time.push(sim.time());
        s.kinetic_energy.push(p.kinetic_energy());
        s.contacts.push(contacts);
        s.max_overlap.push(sim.max_overlap());
        s.plate_z.push(sim.walls().top());
        s.max_speed.push(p.max_speed());
        s.coordination.push(if p.is_empty() { 0.0 } else { 2.0 * contacts / p.len() as f64 });
        s.dt.push(sim.dt());
        s.plate_force.push(sim.plate_force());
        Ok(())
    }

    fn snapshot(&mut self, sim: &dyn SimView, stage: Stage) -> Result<()> {
        self.writer.append_snapshot(&snapshot_of(sim, stage.name())).map_err(to_dem)?;
        self.writer.flush().map_err(to_dem)
    }

    fn checkpoint(&mut self, _: &dyn SimView, state: &EncodedState) -> Result<()> {
        self.writer.write_stages(&self.stages).map_err(to_dem)?;
        self.writer.write_timeseries(&self.series).map_err(to_dem)?;
        self.writer.flush().map_err(to_dem)?;
        let cp = CheckpointFile {
            result: self.writer.final_path().to_path_buf(),
            case_dir: self.case_dir.clone(),
            info: self.info.clone(),
            series: self.series.clone(),
            stages: self.stages.clone(),
            state: state.clone(),
        };
        cp.write().map(|_| ()).map_err(crate::DemError::Io)
    }

    fn stage_done(&mut self, _: &dyn SimView, record: &StageRecord) -> Result<()> {
        self.stages.push(record.clone());
        self.writer.write_stages(&self.stages).map_err(to_dem)?;
        self.writer.write_timeseries(&self.series).map_err(to_dem)?;
        self.writer.flush().map_err(to_dem)
    }
}
