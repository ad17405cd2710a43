//! The HDF5 result file of a run, its writer and its reader, and the XDMF sidecar that lets
//! ParaView open the particles.
//!
//! Layout (every name is fixed; h5py users can rely on it):
//! - root attributes `format = "dem-result"`, `format_version = 1`;
//! - `/info`: attributes of [`RunInfo`] (strings, `seed` u64, `threads` u64, `created_unix`);
//! - `/stages`: 1-D datasets `name`, `steps`, `sim_time`, `wall_seconds`, `end_reason`;
//! - `/timeseries`: 1-D f64 datasets named after the fields of [`TimeSeries`] (`dt` and
//!   `plate_force` absent in older files: read as NaN);
//! - `/snapshots/NNNNNN` (000000, 000001...) and `/final`: datasets `positions` (N,3),
//!   `radii` (N), `velocities` (N,3), `angular_velocities` (N,3), `materials` (N, u16),
//!   `contact_forces` (N,3; absent in files written before 2026-12-17) and attributes `step` (u64), `time` (f64), `stage` (string), `bounds` ((2,3): lo, hi);
//! - `/analysis`: attribute `json` (string) and f64 datasets of any shape;
//! - `/xdmf/vertices_N`: (N,1) u64 0..N-1 for each particle count N of the states, the vertex
//!   lists of the XDMF sidecar's topologies (absent in files written before 2026-12-18).
//!
//! Guarantees:
//! - a run is written to `NAME.partial` and only renamed to `NAME` by
//!   [`ResultWriter::finish`], so a file under its final name is always complete;
//! - after [`ResultWriter::flush`] the `.partial` file on disk is a valid HDF5 file holding
//!   everything written so far, even if the process is then killed (tested by aborting a
//!   child process). While the writer is alive, HDF5's file lock keeps other processes from
//!   opening it (set `HDF5_USE_FILE_LOCKING=FALSE` in the reader to peek at a live run).
//!   HDF5 opens files without close-on-exec: a child process spawned while a file is open
//!   inherits its lock until the child exits;
//! - the groups `/stages`, `/timeseries` and `/analysis` are replaced whole on each write;
//!   HDF5 does not reclaim the space of a replaced group, so rewrite them a bounded number
//!   of times (at stage ends, not every step);
//! - reading a file that is not HDF5, not a result, truncated or corrupt gives an
//!   [`IoError`] naming the file and the missing or unreadable object, never a panic.

use super::atomic::{partial_path, write_atomic};
use super::{IoError, IoResult, xml_escape};
use crate::math::{Aabb, Vec3};
use hdf5::types::VarLenUnicode;
use ndarray::{ArrayView1, ArrayView2};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Value of the root attribute `format` of every result file.
pub const FORMAT_NAME: &str = "dem-result";
/// Layout version written in the root attribute `format_version`.
pub const FORMAT_VERSION: u32 = 1;

/// What produced a run: enough to reproduce it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct RunInfo {
    /// Version of the engine that wrote the file.
    pub engine_version: String,
    /// The case file as the user wrote it.
    pub case_text: String,
    /// The case with every default filled in, as JSON.
    pub resolved_case_json: String,
    /// Seed of the random generator.
    pub seed: u64,
    /// Name of the contact law.
    pub contact_law: String,
    /// How the restitution coefficient was mapped to damping.
    pub damping_mapping: String,
    /// Worker threads used.
    pub threads: usize,
    /// Creation time, seconds since the Unix epoch.
    pub created_unix: f64,
}

/// How one stage of a run went (the protocol's record, stored as it is).
pub use crate::protocol::StageRecord;

/// Scalar histories sampled during a run; every vector has the same length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct TimeSeries {
    /// Simulated time of each sample (s).
    pub time: Vec<f64>,
    /// Total kinetic energy (J).
    pub kinetic_energy: Vec<f64>,
    /// Number of particle contacts (stored as f64, exact up to 2^53).
    pub contacts: Vec<f64>,
    /// Largest overlap (m).
    pub max_overlap: Vec<f64>,
    /// Height of the compression plate (m); NaN where there is none.
    pub plate_z: Vec<f64>,
    /// Largest particle speed (m/s).
    pub max_speed: Vec<f64>,
    /// Mean coordination number.
    pub coordination: Vec<f64>,
    /// Time step at the sample (s); NaN in files written before it was recorded.
    #[serde(default)]
    pub dt: Vec<f64>,
    /// Force of the particles on the top plate (N, positive pushing it up); NaN in files
    /// written before it was recorded.
    #[serde(default)]
    pub plate_force: Vec<f64>,
}

impl TimeSeries {
    /// The series with their dataset names, in a fixed order.
    fn columns(&self) -> [(&'static str, &Vec<f64>); 9] {
        [
            ("time", &self.time),
            ("kinetic_energy", &self.kinetic_energy),
            ("contacts", &self.contacts),
            ("max_overlap", &self.max_overlap),
            ("plate_z", &self.plate_z),
            ("max_speed", &self.max_speed),
            ("coordination", &self.coordination),
            ("dt", &self.dt),
            ("plate_force", &self.plate_force),
        ]
    }

    /// Fills the columns added after a file or checkpoint was written (`dt`, `plate_force`)
    /// with NaN for its samples, so every column has one value per sample.
    pub fn fill_missing(&mut self) {
        let n = self.time.len();
        for c in [&mut self.dt, &mut self.plate_force] {
            let missing = n.saturating_sub(c.len());
            c.splice(0..0, std::iter::repeat_n(f64::NAN, missing));
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }
}

/// The full state of the particles at one step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Step number.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Name of the stage it was taken in.
    pub stage: String,
    /// Particle centres (m).
    pub positions: Vec<Vec3>,
    /// Radii (m).
    pub radii: Vec<f64>,
    /// Velocities (m/s).
    pub velocities: Vec<Vec3>,
    /// Angular velocities (rad/s).
    pub angular_velocities: Vec<Vec3>,
    /// Material index of each particle.
    pub materials: Vec<u16>,
    /// Contact force on each particle (particles and walls, body forces excluded), N;
    /// `None` when the file predates it.
    pub contact_forces: Option<Vec<Vec3>>,
    /// The box at that step (the plate may have moved); a cylinder's or mesh's bounding box.
    pub bounds: Aabb,
    /// The side wall of a container that is not a plain box (`/container` in the file).
    pub shape: Option<crate::container::Shape>,
}

impl Snapshot {
    /// The state as the analysis takes it: in its box, and inside its side wall if any.
    pub fn packing(&self) -> Result<crate::analysis::Packing<'_>, crate::analysis::AnalysisError> {
        Ok(crate::analysis::Packing::new(&self.positions, &self.radii, self.bounds)?.within(self.shape.as_ref()))
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether there is no particle.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Why the per-particle arrays cannot be written together (`None`: one value each).
    pub fn length_mismatch(&self) -> Option<String> {
        let n = self.positions.len();
        [
            ("radii", self.radii.len()),
            ("velocities", self.velocities.len()),
            ("angular_velocities", self.angular_velocities.len()),
            ("materials", self.materials.len()),
        ]
        .into_iter()
        .find(|&(_, len)| len != n)
        .map(|(name, len)| format!("{n} positions but {len} {name}"))
    }
}

/// Maps an HDF5 error about object `what` of file `path`; a truncated file is reported as
/// such because users can act on it (the copy or the run was cut short).
fn h5(path: &Path, what: impl std::fmt::Display) -> impl FnOnce(hdf5::Error) -> IoError {
    let path = path.to_path_buf();
    let what = what.to_string();
    move |e| {
        let msg = e.to_string();
        if msg.contains("truncated") {
            IoError::Truncated { path, reason: format!("{what}: {msg}") }
        } else {
            IoError::Hdf5 { path, message: format!("{what}: {msg}") }
        }
    }
}

/// Opens or creates an HDF5 file with the strong close degree: closing the file then
/// closes every object in it, so no forgotten handle can keep it (and its lock) open after
/// [`ResultWriter::finish`] or the drop of a [`ResultFile`].
fn h5_file(path: &Path, mode: hdf5::file::OpenMode) -> hdf5::Result<hdf5::File> {
    hdf5::File::with_options().with_fapl(|p| p.fclose_degree(hdf5::file::FileCloseDegree::Strong)).open_as(path, mode)
}

fn vlen(path: &Path, what: &str, s: &str) -> IoResult<VarLenUnicode> {
    s.parse::<VarLenUnicode>()
        .map_err(|e| IoError::invalid(path, format!("{what}: {e} (HDF5 strings cannot hold NUL)")))
}

/// Flattens vectors to a row-major (N,3) buffer.
fn flatten(v: &[Vec3]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

/// Writes a run to `NAME.partial` and renames it to `NAME` when finished.
#[derive(Debug)]
pub struct ResultWriter {
    /// `None` only during `finish`.
    file: Option<hdf5::File>,
    /// The name the file will have once finished.
    final_path: PathBuf,
    /// Where it is being written.
    work_path: PathBuf,
    /// Snapshots already in the file; names the next group.
    n_snapshots: usize,
}

impl ResultWriter {
    /// Starts a new result file: creates `final_path.partial` (replacing any left over by a
    /// crashed run) and writes the format attributes.
    pub fn create(final_path: impl AsRef<Path>) -> IoResult<ResultWriter> {
        let final_path = final_path.as_ref().to_path_buf();
        let work_path = partial_path(&final_path);
        // Create the file with std first: HDF5's message for a missing folder or a
        // permission problem is much less clear than the OS's.
        std::fs::File::create(&work_path).map_err(|e| IoError::unwritable(&work_path, e))?;
        let file = h5_file(&work_path, hdf5::file::OpenMode::Create).map_err(|e| IoError::unwritable(&work_path, e))?;
        let w = ResultWriter { file: Some(file), final_path, work_path, n_snapshots: 0 };
        let root = w.file()?;
        w.put_str(root, "format", FORMAT_NAME)?;
        root.new_attr::<u32>()
            .create("format_version")
            .and_then(|a| a.write_scalar(&FORMAT_VERSION))
            .map_err(h5(&w.work_path, "attribute /format_version"))?;
        Ok(w)
    }

    /// Reopens a finished result file to add or replace `/analysis` (or anything else). The
    /// file is copied to `path.partial` and the copy edited, so the finished file stays
    /// intact until [`finish`](Self::finish) renames the copy over it.
    pub fn open_existing(path: impl AsRef<Path>) -> IoResult<ResultWriter> {
        let final_path = path.as_ref().to_path_buf();
        let n_snapshots = ResultFile::open(&final_path)?.snapshot_count()?;
        let work_path = partial_path(&final_path);
        std::fs::copy(&final_path, &work_path).map_err(|e| IoError::unwritable(&work_path, e))?;
        let file =
            h5_file(&work_path, hdf5::file::OpenMode::ReadWrite).map_err(h5(&work_path, "opening for writing"))?;
        Ok(ResultWriter { file: Some(file), final_path, work_path, n_snapshots })
    }

    /// The path being written (`NAME.partial`).
    pub fn partial_path(&self) -> &Path {
        &self.work_path
    }

    /// The path the finished file will have.
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    fn file(&self) -> IoResult<&hdf5::File> {
        // Only `finish` takes the file, and it consumes `self`; this is defensive.
        self.file.as_ref().ok_or_else(|| IoError::unwritable(&self.work_path, "file already closed"))
    }

    /// Replaces the group `name` under the root by an empty one.
    fn fresh_group(&self, name: &str) -> IoResult<hdf5::Group> {
        let f = self.file()?;
        if f.link_exists(name) {
            f.unlink(name).map_err(h5(&self.work_path, format!("removing /{name}")))?;
        }
        f.create_group(name).map_err(h5(&self.work_path, format!("creating /{name}")))
    }

    fn put_str(&self, loc: &hdf5::Location, name: &str, value: &str) -> IoResult<()> {
        let v = vlen(&self.work_path, &format!("{}/{name}", loc.name()), value)?;
        loc.new_attr::<VarLenUnicode>()
            .create(name)
            .and_then(|a| a.write_scalar(&v))
            .map_err(h5(&self.work_path, format!("attribute {} of {}", name, loc.name())))
    }

    fn put_scalar<T: hdf5::H5Type>(&self, loc: &hdf5::Location, name: &str, value: T) -> IoResult<()> {
        loc.new_attr::<T>()
            .create(name)
            .and_then(|a| a.write_scalar(&value))
            .map_err(h5(&self.work_path, format!("attribute {} of {}", name, loc.name())))
    }

    fn put_1d<T: hdf5::H5Type>(&self, g: &hdf5::Group, name: &str, data: &[T]) -> IoResult<()> {
        g.new_dataset_builder()
            .with_data(ArrayView1::from(data))
            .create(name)
            .map(|_| ())
            .map_err(h5(&self.work_path, format!("dataset {}/{name}", g.name())))
    }

    fn put_vec3(&self, g: &hdf5::Group, name: &str, data: &[Vec3]) -> IoResult<()> {
        let flat = flatten(data);
        let view = ArrayView2::from_shape((data.len(), 3), &flat)
            .map_err(|e| IoError::invalid(&self.work_path, format!("{}/{name}: {e}", g.name())))?;
        g.new_dataset_builder()
            .with_data(view)
            .create(name)
            .map(|_| ())
            .map_err(h5(&self.work_path, format!("dataset {}/{name}", g.name())))
    }

    /// Writes (or replaces) `/info`.
    pub fn write_info(&mut self, info: &RunInfo) -> IoResult<()> {
        let g = self.fresh_group("info")?;
        self.put_str(&g, "engine_version", &info.engine_version)?;
        self.put_str(&g, "case_text", &info.case_text)?;
        self.put_str(&g, "resolved_case_json", &info.resolved_case_json)?;
        self.put_scalar(&g, "seed", info.seed)?;
        self.put_str(&g, "contact_law", &info.contact_law)?;
        self.put_str(&g, "damping_mapping", &info.damping_mapping)?;
        self.put_scalar(&g, "threads", info.threads as u64)?;
        self.put_scalar(&g, "created_unix", info.created_unix)?;
        Ok(())
    }

    /// Writes one particle state into a new group at `path` (`snapshots/NNNNNN` or `final`).
    fn write_state(&self, group_path: &str, s: &Snapshot) -> IoResult<()> {
        let n = s.len();
        if let Some(why) = s.length_mismatch() {
            return Err(IoError::invalid(&self.work_path, format!("/{group_path}: {why}")));
        }
        let f = self.file()?;
        let g = f.create_group(group_path).map_err(h5(&self.work_path, format!("creating /{group_path}")))?;
        self.put_vec3(&g, "positions", &s.positions)?;
        self.put_1d(&g, "radii", &s.radii)?;
        self.put_vec3(&g, "velocities", &s.velocities)?;
        self.put_vec3(&g, "angular_velocities", &s.angular_velocities)?;
        self.put_1d(&g, "materials", &s.materials)?;
        if let Some(f) = &s.contact_forces {
            if f.len() != n {
                return Err(IoError::invalid(
                    &self.work_path,
                    format!("/{group_path}: {n} positions but {} contact_forces", f.len()),
                ));
            }
            self.put_vec3(&g, "contact_forces", f)?;
        }
        if let Some(shape) = &s.shape
            && !f.link_exists("container")
        {
            self.write_container(shape)?;
        }
        self.put_scalar(&g, "step", s.step)?;
        self.put_scalar(&g, "time", s.time)?;
        self.put_str(&g, "stage", &s.stage)?;
        let b = [s.bounds.lo.x, s.bounds.lo.y, s.bounds.lo.z, s.bounds.hi.x, s.bounds.hi.y, s.bounds.hi.z];
        let view = ArrayView2::from_shape((2, 3), &b).map_err(|e| IoError::invalid(&self.work_path, e.to_string()))?;
        g.new_attr_builder()
            .with_data(view)
            .create("bounds")
            .map(|_| ())
            .map_err(h5(&self.work_path, format!("attribute bounds of /{group_path}")))
    }

    /// Writes `/container`, the side wall of the states' container (once per file).
    fn write_container(&self, shape: &crate::container::Shape) -> IoResult<()> {
        let g = self.fresh_group("container")?;
        let record = shape.record();
        self.put_str(&g, "kind", shape.kind())?;
        let json =
            serde_json::to_string(&record.geometry).map_err(|e| IoError::invalid(&self.work_path, e.to_string()))?;
        self.put_str(&g, "json", &json)?;
        if let Some((vertices, triangles)) = &record.mesh {
            self.put_vec3(&g, "vertices", vertices)?;
            let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
            let view = ArrayView2::from_shape((triangles.len(), 3), &flat)
                .map_err(|e| IoError::invalid(&self.work_path, e.to_string()))?;
            g.new_dataset_builder()
                .with_data(view)
                .create("triangles")
                .map_err(h5(&self.work_path, "dataset /container/triangles"))?;
        }
        Ok(())
    }

    /// Appends a snapshot as `/snapshots/NNNNNN`, numbered from 000000 in call order.
    pub fn append_snapshot(&mut self, s: &Snapshot) -> IoResult<()> {
        let f = self.file()?;
        if !f.link_exists("snapshots") {
            f.create_group("snapshots").map_err(h5(&self.work_path, "creating /snapshots"))?;
        }
        self.write_state(&format!("snapshots/{:06}", self.n_snapshots), s)?;
        self.n_snapshots += 1;
        Ok(())
    }

    /// Writes (or replaces) `/stages`.
    pub fn write_stages(&mut self, stages: &[StageRecord]) -> IoResult<()> {
        let p = self.work_path.clone();
        let names = stages.iter().map(|s| vlen(&p, "stage name", &s.name)).collect::<IoResult<Vec<_>>>()?;
        let reasons =
            stages.iter().map(|s| vlen(&p, "stage end_reason", &s.end_reason)).collect::<IoResult<Vec<_>>>()?;
        let g = self.fresh_group("stages")?;
        self.put_1d(&g, "name", &names)?;
        self.put_1d(&g, "steps", &stages.iter().map(|s| s.steps).collect::<Vec<_>>())?;
        self.put_1d(&g, "sim_time", &stages.iter().map(|s| s.sim_time).collect::<Vec<_>>())?;
        self.put_1d(&g, "wall_seconds", &stages.iter().map(|s| s.wall_seconds).collect::<Vec<_>>())?;
        self.put_1d(&g, "end_reason", &reasons)?;
        Ok(())
    }

    /// Writes (or replaces) `/timeseries`; every series must have the length of `time`.
    pub fn write_timeseries(&mut self, ts: &TimeSeries) -> IoResult<()> {
        for (name, v) in ts.columns() {
            if v.len() != ts.time.len() {
                return Err(IoError::invalid(
                    &self.work_path,
                    format!("/timeseries: {} samples of time but {} of {name}", ts.time.len(), v.len()),
                ));
            }
        }
        let g = self.fresh_group("timeseries")?;
        for (name, v) in ts.columns() {
            self.put_1d(&g, name, v)?;
        }
        Ok(())
    }

    /// Writes the final state as `/final` (once per file).
    pub fn write_final(&mut self, s: &Snapshot) -> IoResult<()> {
        if self.file()?.link_exists("final") {
            return Err(IoError::invalid(&self.work_path, "/final is already written"));
        }
        self.write_state("final", s)
    }

    /// Writes (or replaces) `/analysis`: the JSON report as attribute `json` and each
    /// `(name, data, shape)` as an f64 dataset of that shape (row-major). Names must be
    /// non-empty, unique and free of `/`; the product of `shape` must equal `data.len()`.
    pub fn write_analysis(&mut self, json: &str, arrays: &[(&str, &[f64], &[usize])]) -> IoResult<()> {
        let mut seen = std::collections::HashSet::new();
        for (name, data, shape) in arrays {
            if name.is_empty() || name.contains('/') || name == &"." || !seen.insert(*name) {
                return Err(IoError::invalid(
                    &self.work_path,
                    format!("/analysis: array name '{name}' is empty, repeated or contains '/'"),
                ));
            }
            let count: usize = shape.iter().product();
            if shape.is_empty() || count != data.len() {
                return Err(IoError::invalid(
                    &self.work_path,
                    format!("/analysis/{name}: shape {shape:?} does not hold {} values", data.len()),
                ));
            }
        }
        let json_v = vlen(&self.work_path, "/analysis json", json)?;
        let g = self.fresh_group("analysis")?;
        g.new_attr::<VarLenUnicode>()
            .create("json")
            .and_then(|a| a.write_scalar(&json_v))
            .map_err(h5(&self.work_path, "attribute json of /analysis"))?;
        for (name, data, shape) in arrays {
            let view = ndarray::ArrayViewD::from_shape(ndarray::IxDyn(shape), data)
                .map_err(|e| IoError::invalid(&self.work_path, format!("/analysis/{name}: {e}")))?;
            g.new_dataset_builder()
                .with_data(view)
                .create(*name)
                .map_err(h5(&self.work_path, format!("dataset /analysis/{name}")))?;
        }
        Ok(())
    }

    /// Makes everything written so far durable in the `.partial` file (HDF5 flush of data
    /// and metadata), so that a process killed afterwards leaves a readable file.
    pub fn flush(&mut self) -> IoResult<()> {
        self.file()?.flush().map_err(h5(&self.work_path, "flush"))
    }

    /// Flushes and closes the file, renames `NAME.partial` to `NAME` and writes the XDMF
    /// sidecar (`NAME` with extension `.xdmf`). Returns the final path.
    pub fn finish(mut self) -> IoResult<PathBuf> {
        let grids = collect_grids(self.file()?, &self.work_path)?;
        self.write_vertex_lists(&grids)?;
        self.flush()?;
        let file = self.file.take().ok_or_else(|| IoError::unwritable(&self.work_path, "file already closed"))?;
        file.close().map_err(h5(&self.work_path, "closing"))?;
        std::fs::rename(&self.work_path, &self.final_path)
            .map_err(|e| IoError::unwritable(&self.final_path, format!("renaming from the .partial file: {e}")))?;
        let xdmf_path = self.final_path.with_extension("xdmf");
        let h5_name = self.final_path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let text = xdmf_text(&h5_name, &grids);
        // Same write-then-rename as the HDF5 file, so a half-written sidecar never shows.
        write_atomic(&xdmf_path, text.as_bytes())?;
        Ok(self.final_path.clone())
    }

    /// `/xdmf/vertices_N` ((N,1) u64, 0..N-1) for each particle count of the grids: the
    /// sidecar's Polyvertex topologies list their vertices from it, which meshio's XDMF reader
    /// needs (VTK's would make do with the count alone).
    fn write_vertex_lists(&self, grids: &[GridRef]) -> IoResult<()> {
        let f = self.file()?;
        if !f.link_exists(XDMF_GROUP) {
            f.create_group(XDMF_GROUP).map_err(h5(&self.work_path, format!("creating /{XDMF_GROUP}")))?;
        }
        let g = f.group(XDMF_GROUP).map_err(h5(&self.work_path, format!("/{XDMF_GROUP}")))?;
        let mut counts: Vec<usize> = grids.iter().map(|g| g.n).collect();
        counts.sort_unstable();
        counts.dedup();
        for n in counts {
            let name = vertex_list_name(n);
            if g.link_exists(&name) {
                continue;
            }
            let ids: Vec<u64> = (0..n as u64).collect();
            let view =
                ArrayView2::from_shape((n, 1), &ids).map_err(|e| IoError::invalid(&self.work_path, e.to_string()))?;
            g.new_dataset_builder()
                .with_data(view)
                .create(name.as_str())
                .map_err(h5(&self.work_path, format!("dataset /{XDMF_GROUP}/{name}")))?;
        }
        Ok(())
    }
}

/// Group of the datasets that only the XDMF sidecar uses.
const XDMF_GROUP: &str = "xdmf";

fn vertex_list_name(n: usize) -> String {
    format!("vertices_{n}")
}

/// One particle grid of the XDMF sidecar.
#[derive(Debug)]
struct GridRef {
    /// HDF5 group path, e.g. `/snapshots/000002`.
    group: String,
    time: f64,
    n: usize,
    /// Whether the group has `contact_forces` (files before 2026-12-17 have none).
    forces: bool,
}

/// Lists the snapshot groups in order, then `/final` unless it is the last snapshot's step
/// (a run that ends on a snapshot: the same state twice would be two grids at one time), with
/// their time and particle count.
fn collect_grids(f: &hdf5::File, path: &Path) -> IoResult<Vec<GridRef>> {
    let step = |group: &str| -> IoResult<u64> {
        let g = f.group(group).map_err(h5(path, group))?;
        g.attr("step").and_then(|a| a.read_scalar::<u64>()).map_err(h5(path, format!("attribute step of {group}")))
    };
    let mut groups: Vec<String> = Vec::new();
    if f.link_exists("snapshots") {
        let g = f.group("snapshots").map_err(h5(path, "/snapshots"))?;
        let mut names = g.member_names().map_err(h5(path, "/snapshots"))?;
        names.sort();
        groups.extend(names.into_iter().map(|n| format!("/snapshots/{n}")));
    }
    if f.link_exists("final") {
        let repeated = match groups.last() {
            Some(last) => step(last)? == step("/final")?,
            None => false,
        };
        if !repeated {
            groups.push("/final".into());
        }
    }
    groups
        .into_iter()
        .map(|group| {
            let g = f.group(&group).map_err(h5(path, &group))?;
            let time = g
                .attr("time")
                .and_then(|a| a.read_scalar::<f64>())
                .map_err(h5(path, format!("attribute time of {group}")))?;
            let n = g.dataset("radii").map_err(h5(path, format!("{group}/radii")))?.size();
            let forces = g.link_exists("contact_forces");
            Ok(GridRef { group, time, n, forces })
        })
        .collect()
}

/// The XDMF 3 text: a temporal collection of Polyvertex grids, one per snapshot and one for
/// the final state (see [`collect_grids`]), whose data stay in the HDF5 file (referenced by its relative name, so the
/// pair can be moved together). Read by VTK's XDMF reader (ParaView, VisIt) and by meshio's
/// `TimeSeriesReader`. meshio's time series keep one mesh, the first grid's points, and read
/// only attributes per step: so the centres are also given as the point attribute `position`
/// (a second reference to the same dataset, no copy), which moves with each step there too.
fn xdmf_text(h5_name: &str, grids: &[GridRef]) -> String {
    let file = xml_escape(h5_name);
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n");
    x.push_str("<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n  <Domain>\n");
    x.push_str("    <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
    for g in grids {
        let n = g.n;
        let item = |path: &str, dims: &str, ty: &str, precision: u8| {
            format!(
                "<DataItem Dimensions=\"{dims}\" NumberType=\"{ty}\" Precision=\"{precision}\" \
                 Format=\"HDF\">{file}:{path}</DataItem>"
            )
        };
        let float = |name: &str, dims: &str| item(&format!("{}/{name}", g.group), dims, "Float", 8);
        let (scalar, vector) = (n.to_string(), format!("{n} 3"));
        let attribute = |x: &mut String, name: &str, kind: &str, data: String| {
            let _ = write!(
                x,
                "        <Attribute Name=\"{name}\" AttributeType=\"{kind}\" Center=\"Node\">\n          {data}\n        </Attribute>\n"
            );
        };
        let _ = write!(
            x,
            "      <Grid Name=\"{}\" GridType=\"Uniform\">\n\
             \x20       <Time Value=\"{:e}\"/>\n\
             \x20       <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"{n}\" NodesPerElement=\"1\">\n          {}\n        </Topology>\n\
             \x20       <Geometry GeometryType=\"XYZ\">\n          {}\n        </Geometry>\n",
            xml_escape(g.group.trim_start_matches('/')),
            g.time,
            item(&format!("/{XDMF_GROUP}/{}", vertex_list_name(n)), &format!("{n} 1"), "UInt", 8),
            float("positions", &vector),
        );
        attribute(&mut x, "position", "Vector", float("positions", &vector));
        attribute(&mut x, "radius", "Scalar", float("radii", &scalar));
        attribute(&mut x, "velocity", "Vector", float("velocities", &vector));
        attribute(&mut x, "angular_velocity", "Vector", float("angular_velocities", &vector));
        attribute(&mut x, "material", "Scalar", item(&format!("{}/materials", g.group), &scalar, "UInt", 2));
        if g.forces {
            attribute(&mut x, "contact_force", "Vector", float("contact_forces", &vector));
        }
        x.push_str("      </Grid>\n");
    }
    x.push_str("    </Grid>\n  </Domain>\n</Xdmf>\n");
    x
}

/// A result file opened for reading.
#[derive(Debug)]
pub struct ResultFile {
    file: hdf5::File,
    path: PathBuf,
    /// `/container`, read once.
    shape: std::sync::OnceLock<Option<crate::container::Shape>>,
}

/// The 8-byte signature that starts every HDF5 file (at offset 0, or 512, 1024... after a
/// user block).
const HDF5_SIGNATURE: [u8; 8] = [0x89, b'H', b'D', b'F', b'\r', b'\n', 0x1a, b'\n'];

/// Whether `path` starts like an HDF5 file; checked before handing the file to HDF5 so a text
/// file gets a plain message instead of HDF5's error stack.
fn has_hdf5_signature(path: &Path) -> IoResult<bool> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path).map_err(|e| IoError::unreadable(path, &e))?;
    let len = f.metadata().map_err(|e| IoError::unreadable(path, &e))?.len();
    let mut offset = 0u64;
    while offset + 8 <= len {
        let mut buf = [0u8; 8];
        f.seek(SeekFrom::Start(offset)).map_err(|e| IoError::unreadable(path, &e))?;
        f.read_exact(&mut buf).map_err(|e| IoError::unreadable(path, &e))?;
        if buf == HDF5_SIGNATURE {
            return Ok(true);
        }
        offset = if offset == 0 { 512 } else { offset * 2 };
    }
    Ok(false)
}

impl ResultFile {
    /// Opens a result file read-only and checks it is one (HDF5, with `/info`).
    pub fn open(path: impl AsRef<Path>) -> IoResult<ResultFile> {
        let path = path.as_ref().to_path_buf();
        if !has_hdf5_signature(&path)? {
            return Err(IoError::NotResult { path, missing: "no HDF5 signature: this is not an HDF5 file".into() });
        }
        let file = h5_file(&path, hdf5::file::OpenMode::Read).map_err(h5(&path, "opening"))?;
        if !file.link_exists("info") {
            return Err(IoError::NotResult { path, missing: "the HDF5 file has no group /info".into() });
        }
        if let Ok(a) = file.attr("format") {
            let format = a.read_scalar::<VarLenUnicode>().map_err(h5(&path, "attribute /format"))?;
            if format.as_str() != FORMAT_NAME {
                return Err(IoError::NotResult {
                    path,
                    missing: format!("root attribute format is '{}', not '{FORMAT_NAME}'", format.as_str()),
                });
            }
        }
        Ok(ResultFile { file, path, shape: std::sync::OnceLock::new() })
    }

    /// Whether `path` opens as a result file (see [`ResultFile::open`]).
    pub fn is_result(path: impl AsRef<Path>) -> bool {
        ResultFile::open(path).is_ok()
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn group(&self, name: &str) -> IoResult<hdf5::Group> {
        if !self.file.link_exists(name) {
            return Err(IoError::NotResult { path: self.path.clone(), missing: format!("no group /{name}") });
        }
        self.file.group(name).map_err(h5(&self.path, format!("/{name}")))
    }

    fn attr_str(&self, g: &hdf5::Group, name: &str) -> IoResult<String> {
        g.attr(name)
            .and_then(|a| a.read_scalar::<VarLenUnicode>())
            .map(|s| s.as_str().to_owned())
            .map_err(h5(&self.path, format!("attribute {name} of {}", g.name())))
    }

    fn attr_scalar<T: hdf5::H5Type>(&self, g: &hdf5::Group, name: &str) -> IoResult<T> {
        g.attr(name)
            .and_then(|a| a.read_scalar::<T>())
            .map_err(h5(&self.path, format!("attribute {name} of {}", g.name())))
    }

    /// Reads a 1-D dataset, checking its length when `len` is given.
    fn read_1d<T: hdf5::H5Type>(&self, g: &hdf5::Group, name: &str, len: Option<usize>) -> IoResult<Vec<T>> {
        let what = format!("{}/{name}", g.name());
        let ds = g.dataset(name).map_err(h5(&self.path, &what))?;
        let shape = ds.shape();
        if shape.len() != 1 || len.is_some_and(|l| shape[0] != l) {
            return Err(IoError::Hdf5 {
                path: self.path.clone(),
                message: format!("{what}: shape {shape:?}, expected [{}]", len.map_or("N".into(), |l| l.to_string())),
            });
        }
        ds.read_raw::<T>().map_err(h5(&self.path, &what))
    }

    fn read_vec3(&self, g: &hdf5::Group, name: &str, n: usize) -> IoResult<Vec<Vec3>> {
        let what = format!("{}/{name}", g.name());
        let ds = g.dataset(name).map_err(h5(&self.path, &what))?;
        if ds.shape() != [n, 3] {
            return Err(IoError::Hdf5 {
                path: self.path.clone(),
                message: format!("{what}: shape {:?}, expected [{n}, 3]", ds.shape()),
            });
        }
        let flat = ds.read_raw::<f64>().map_err(h5(&self.path, &what))?;
        Ok(flat.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect())
    }

    /// The run's provenance (`/info`).
    pub fn info(&self) -> IoResult<RunInfo> {
        let g = self.group("info")?;
        Ok(RunInfo {
            engine_version: self.attr_str(&g, "engine_version")?,
            case_text: self.attr_str(&g, "case_text")?,
            resolved_case_json: self.attr_str(&g, "resolved_case_json")?,
            seed: self.attr_scalar(&g, "seed")?,
            contact_law: self.attr_str(&g, "contact_law")?,
            damping_mapping: self.attr_str(&g, "damping_mapping")?,
            threads: usize::try_from(self.attr_scalar::<u64>(&g, "threads")?).unwrap_or(usize::MAX),
            created_unix: self.attr_scalar(&g, "created_unix")?,
        })
    }

    /// The stage records; empty when none were written (a run killed in its first stage).
    pub fn stages(&self) -> IoResult<Vec<StageRecord>> {
        if !self.file.link_exists("stages") {
            return Ok(Vec::new());
        }
        let g = self.group("stages")?;
        let names: Vec<VarLenUnicode> = self.read_1d(&g, "name", None)?;
        let n = Some(names.len());
        let steps: Vec<u64> = self.read_1d(&g, "steps", n)?;
        let sim_time: Vec<f64> = self.read_1d(&g, "sim_time", n)?;
        let wall: Vec<f64> = self.read_1d(&g, "wall_seconds", n)?;
        let reasons: Vec<VarLenUnicode> = self.read_1d(&g, "end_reason", n)?;
        Ok((0..names.len())
            .map(|i| StageRecord {
                name: names[i].as_str().to_owned(),
                steps: steps[i],
                sim_time: sim_time[i],
                wall_seconds: wall[i],
                end_reason: reasons[i].as_str().to_owned(),
            })
            .collect())
    }

    /// The sampled histories; empty when none were written.
    pub fn timeseries(&self) -> IoResult<TimeSeries> {
        if !self.file.link_exists("timeseries") {
            return Ok(TimeSeries::default());
        }
        let g = self.group("timeseries")?;
        let time: Vec<f64> = self.read_1d(&g, "time", None)?;
        let n = Some(time.len());
        Ok(TimeSeries {
            kinetic_energy: self.read_1d(&g, "kinetic_energy", n)?,
            contacts: self.read_1d(&g, "contacts", n)?,
            max_overlap: self.read_1d(&g, "max_overlap", n)?,
            plate_z: self.read_1d(&g, "plate_z", n)?,
            max_speed: self.read_1d(&g, "max_speed", n)?,
            coordination: self.read_1d(&g, "coordination", n)?,
            dt: if g.link_exists("dt") { self.read_1d(&g, "dt", n)? } else { vec![f64::NAN; time.len()] },
            plate_force: if g.link_exists("plate_force") {
                self.read_1d(&g, "plate_force", n)?
            } else {
                vec![f64::NAN; time.len()]
            },
            time,
        })
    }

    /// Number of snapshots in `/snapshots`.
    pub fn snapshot_count(&self) -> IoResult<usize> {
        if !self.file.link_exists("snapshots") {
            return Ok(0);
        }
        Ok(self.group("snapshots")?.len() as usize)
    }

    /// Snapshot `i` (0-based, in the order written).
    pub fn snapshot(&self, i: usize) -> IoResult<Snapshot> {
        let name = format!("snapshots/{i:06}");
        if !self.file.link_exists("snapshots") || !self.group("snapshots")?.link_exists(&format!("{i:06}")) {
            return Err(IoError::NotResult {
                path: self.path.clone(),
                missing: format!("no snapshot {i} (/{name}); the file has {}", self.snapshot_count()?),
            });
        }
        self.read_state(&name)
    }

    /// The final state, or `None` when the run did not reach its end (`.partial` files).
    pub fn final_state(&self) -> IoResult<Option<Snapshot>> {
        if !self.file.link_exists("final") {
            return Ok(None);
        }
        self.read_state("final").map(Some)
    }

    /// The step of snapshot `i` (its attribute alone, without reading the particles).
    pub fn snapshot_step(&self, i: usize) -> IoResult<u64> {
        let name = format!("snapshots/{i:06}");
        let g = self.file.group(&name).map_err(h5(&self.path, format!("/{name}")))?;
        self.attr_scalar(&g, "step")
    }

    /// The step of the final state, `None` when there is none.
    pub fn final_step(&self) -> IoResult<Option<u64>> {
        if !self.file.link_exists("final") {
            return Ok(None);
        }
        let g = self.group("final")?;
        self.attr_scalar(&g, "step").map(Some)
    }

    fn read_state(&self, name: &str) -> IoResult<Snapshot> {
        let g = self.file.group(name).map_err(h5(&self.path, format!("/{name}")))?;
        let radii: Vec<f64> = self.read_1d(&g, "radii", None)?;
        let n = radii.len();
        let b: Vec<f64> = g
            .attr("bounds")
            .and_then(|a| a.read_raw::<f64>())
            .map_err(h5(&self.path, format!("attribute bounds of /{name}")))?;
        if b.len() != 6 {
            return Err(IoError::Hdf5 {
                path: self.path.clone(),
                message: format!("attribute bounds of /{name}: {} values, expected 6", b.len()),
            });
        }
        Ok(Snapshot {
            step: self.attr_scalar(&g, "step")?,
            time: self.attr_scalar(&g, "time")?,
            stage: self.attr_str(&g, "stage")?,
            positions: self.read_vec3(&g, "positions", n)?,
            velocities: self.read_vec3(&g, "velocities", n)?,
            angular_velocities: self.read_vec3(&g, "angular_velocities", n)?,
            materials: self.read_1d(&g, "materials", Some(n))?,
            contact_forces: if g.link_exists("contact_forces") {
                Some(self.read_vec3(&g, "contact_forces", n)?)
            } else {
                None
            },
            radii,
            bounds: Aabb::new(Vec3::new(b[0], b[1], b[2]), Vec3::new(b[3], b[4], b[5])),
            shape: self.container()?,
        })
    }

    /// The side wall of the run's container (`/container`; None for a box, or a file
    /// written before containers had one).
    pub fn container(&self) -> IoResult<Option<crate::container::Shape>> {
        if let Some(s) = self.shape.get() {
            return Ok(s.clone());
        }
        let shape = if self.file.link_exists("container") {
            let g = self.group("container")?;
            let json = self.attr_str(&g, "json")?;
            let geometry = serde_json::from_str(&json)
                .map_err(|e| IoError::invalid(&self.path, format!("/container json: {e}")))?;
            let mesh = if g.link_exists("triangles") {
                let t: Vec<u32> = g
                    .dataset("triangles")
                    .and_then(|d| d.read_raw::<u32>())
                    .map_err(h5(&self.path, "dataset /container/triangles"))?;
                let v: Vec<f64> = g
                    .dataset("vertices")
                    .and_then(|d| d.read_raw::<f64>())
                    .map_err(h5(&self.path, "dataset /container/vertices"))?;
                let vertices = v.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
                Some((vertices, t.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()))
            } else {
                None
            };
            let record = crate::container::ShapeRecord { geometry, mesh };
            Some(
                crate::container::Shape::from_record(record)
                    .map_err(|e| IoError::invalid(&self.path, format!("/container: {e}")))?,
            )
        } else {
            None
        };
        let _ = self.shape.set(shape.clone());
        Ok(shape)
    }

    /// The JSON report of `/analysis`, or `None` when no analysis was written.
    pub fn analysis_json(&self) -> IoResult<Option<String>> {
        if !self.file.link_exists("analysis") {
            return Ok(None);
        }
        let g = self.group("analysis")?;
        self.attr_str(&g, "json").map(Some)
    }

    /// Names of the arrays in `/analysis` (sorted); empty when there is none.
    pub fn analysis_array_names(&self) -> IoResult<Vec<String>> {
        if !self.file.link_exists("analysis") {
            return Ok(Vec::new());
        }
        let mut names = self.group("analysis")?.member_names().map_err(h5(&self.path, "/analysis"))?;
        names.sort();
        Ok(names)
    }

    /// Array `name` of `/analysis` with its shape, or `None` when absent.
    pub fn analysis_array(&self, name: &str) -> IoResult<Option<(Vec<f64>, Vec<usize>)>> {
        if !self.file.link_exists("analysis") {
            return Ok(None);
        }
        let g = self.group("analysis")?;
        if name.is_empty() || name.contains('/') || !g.link_exists(name) {
            return Ok(None);
        }
        let what = format!("/analysis/{name}");
        let ds = g.dataset(name).map_err(h5(&self.path, &what))?;
        let data = ds.read_raw::<f64>().map_err(h5(&self.path, &what))?;
        Ok(Some((data, ds.shape())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// HDF5 opens files without close-on-exec, so a child process spawned while another
    /// test holds a file open inherits that file's lock until it exits. The test that spawns
    /// a child takes this lock for writing, every other HDF5 test for reading.
    static SPAWN_GUARD: std::sync::RwLock<()> = std::sync::RwLock::new(());

    fn shared_guard() -> std::sync::RwLockReadGuard<'static, ()> {
        SPAWN_GUARD.read().unwrap_or_else(|e| e.into_inner())
    }

    /// A fresh directory per test, so tests can run in parallel.
    fn tmp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dem-io-result-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn info() -> RunInfo {
        RunInfo {
            engine_version: "0.1.0".into(),
            // Longer than HDF5's 64 KiB compact-attribute limit, which variable-length
            // strings must not hit (their bytes live in the global heap).
            case_text: "[case]\nname = \"gp1 ü\"\n".repeat(4000),
            resolved_case_json: "{\"dt\": 1e-8}".into(),
            seed: u64::MAX - 7,
            contact_law: "hertz_mindlin".into(),
            damping_mapping: "tsuji".into(),
            threads: 2,
            created_unix: 1.7e9 + 0.25,
        }
    }

    fn snapshot(k: usize, n: usize) -> Snapshot {
        let f = k as f64;
        Snapshot {
            step: 1000 * k as u64,
            time: 1e-5 * f,
            stage: if k < 2 { "fill".into() } else { "compress".into() },
            positions: (0..n).map(|i| Vec3::new(i as f64 * 1e-5, f, -1.0 / 3.0)).collect(),
            radii: (0..n).map(|i| 1.25e-5 + 1e-9 * i as f64).collect(),
            velocities: (0..n).map(|i| Vec3::new(0.0, -(i as f64), f)).collect(),
            angular_velocities: (0..n).map(|i| Vec3::new(i as f64, 1e300, -0.0)).collect(),
            materials: (0..n).map(|i| (i % 3) as u16).collect(),
            contact_forces: k.is_multiple_of(2).then(|| (0..n).map(|i| Vec3::new(1e-9 * i as f64, -f, 0.5)).collect()),
            bounds: Aabb::from_size(3.75e-4, 3.75e-4, 4.746e-4 - 1e-6 * f),
            shape: None,
        }
    }

    fn stages() -> Vec<StageRecord> {
        vec![
            StageRecord {
                name: "fill".into(),
                steps: 10,
                sim_time: 1e-7,
                wall_seconds: 0.5,
                end_reason: "time".into(),
            },
            StageRecord {
                name: "compress".into(),
                steps: 20,
                sim_time: 2e-7,
                wall_seconds: 1.5,
                end_reason: "settled".into(),
            },
        ]
    }

    fn timeseries() -> TimeSeries {
        let n = 4;
        let v = |s: f64| (0..n).map(|i| s * i as f64).collect::<Vec<_>>();
        TimeSeries {
            time: v(1e-6),
            kinetic_energy: v(1e-12),
            contacts: v(3.0),
            max_overlap: v(1e-9),
            plate_z: vec![f64::NAN; n],
            max_speed: v(0.1),
            coordination: v(1.5),
            dt: v(1e-8),
            plate_force: v(-1e-6),
        }
    }

    /// Writes a full result file and returns its path.
    fn write_full(dir: &Path) -> PathBuf {
        let path = dir.join("run.h5");
        let mut w = ResultWriter::create(&path).unwrap();
        assert_eq!(w.partial_path(), dir.join("run.h5.partial"));
        w.write_info(&info()).unwrap();
        // Stages and series are rewritten as the run goes: the last write must win.
        w.write_stages(&[]).unwrap();
        w.write_timeseries(&TimeSeries::default()).unwrap();
        for k in 0..3 {
            w.append_snapshot(&snapshot(k, 7 + k)).unwrap();
        }
        w.write_stages(&stages()).unwrap();
        w.write_timeseries(&timeseries()).unwrap();
        w.write_final(&snapshot(3, 11)).unwrap();
        w.write_analysis("{\"porosity\": 0.4}", &[("rdf", &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], &[2, 3])]).unwrap();
        assert!(!path.exists(), "the final name must appear only at finish");
        assert_eq!(w.finish().unwrap(), path);
        assert!(!dir.join("run.h5.partial").exists());
        path
    }

    /// NaN != NaN, so compare the series bitwise.
    fn same_series(a: &TimeSeries, b: &TimeSeries) -> bool {
        let bits = |t: &TimeSeries| t.columns().map(|(_, v)| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
        bits(a) == bits(b)
    }

    #[test]
    fn full_round_trip() {
        let _guard = shared_guard();
        let d = tmp_dir("round-trip");
        let path = write_full(&d);
        assert!(ResultFile::is_result(&path));
        let r = ResultFile::open(&path).unwrap();
        assert_eq!(r.info().unwrap(), info());
        assert_eq!(r.stages().unwrap(), stages());
        assert!(same_series(&r.timeseries().unwrap(), &timeseries()));
        assert_eq!(r.snapshot_count().unwrap(), 3);
        for k in 0..3 {
            assert_eq!(r.snapshot(k).unwrap(), snapshot(k, 7 + k));
            assert_eq!(r.snapshot_step(k).unwrap(), 1000 * k as u64);
        }
        assert_eq!(r.final_step().unwrap(), Some(3000));
        let msg = r.snapshot(3).unwrap_err().to_string();
        assert!(msg.contains("no snapshot 3") && msg.contains("has 3"), "{msg}");
        assert_eq!(r.final_state().unwrap(), Some(snapshot(3, 11)));
        assert_eq!(r.analysis_json().unwrap().as_deref(), Some("{\"porosity\": 0.4}"));
        assert_eq!(r.analysis_array_names().unwrap(), vec!["rdf".to_string()]);
        assert_eq!(r.analysis_array("rdf").unwrap(), Some((vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0], vec![2, 3])));
        assert_eq!(r.analysis_array("nope").unwrap(), None);
    }

    #[test]
    fn open_existing_replaces_analysis_and_keeps_the_rest() {
        let _guard = shared_guard();
        let d = tmp_dir("reopen");
        let path = write_full(&d);
        let mut w = ResultWriter::open_existing(&path).unwrap();
        w.write_analysis("{\"v\": 2}", &[("a", &[1.0, 2.0], &[2]), ("b", &[], &[0, 4])]).unwrap();
        // The finished file is untouched until finish.
        assert_eq!(ResultFile::open(&path).unwrap().analysis_json().unwrap().as_deref(), Some("{\"porosity\": 0.4}"));
        w.finish().unwrap();
        let r = ResultFile::open(&path).unwrap();
        assert_eq!(r.analysis_json().unwrap().as_deref(), Some("{\"v\": 2}"));
        assert_eq!(r.analysis_array_names().unwrap(), vec!["a".to_string(), "b".to_string()]);
        assert_eq!(r.analysis_array("b").unwrap(), Some((vec![], vec![0, 4])));
        assert_eq!(r.snapshot_count().unwrap(), 3);
        assert_eq!(r.final_state().unwrap(), Some(snapshot(3, 11)));
        assert_eq!(r.info().unwrap(), info());
    }

    #[test]
    fn writers_refuse_inconsistent_data() {
        let _guard = shared_guard();
        let d = tmp_dir("refuse");
        let mut w = ResultWriter::create(d.join("r.h5")).unwrap();
        let mut s = snapshot(0, 4);
        s.radii.pop();
        let msg = w.append_snapshot(&s).unwrap_err().to_string();
        assert!(msg.contains("4 positions but 3 radii"), "{msg}");
        let mut ts = timeseries();
        ts.max_speed.push(1.0);
        let msg = w.write_timeseries(&ts).unwrap_err().to_string();
        assert!(msg.contains("max_speed"), "{msg}");
        let msg = w.write_analysis("{}", &[("x", &[1.0, 2.0, 3.0], &[2, 2])]).unwrap_err().to_string();
        assert!(msg.contains("shape [2, 2] does not hold 3 values"), "{msg}");
        let msg = w.write_analysis("{}", &[("a/b", &[1.0], &[1])]).unwrap_err().to_string();
        assert!(msg.contains("'a/b'"), "{msg}");
        let mut i = info();
        i.seed = 1;
        i.contact_law = "nul\0inside".into();
        assert!(w.write_info(&i).unwrap_err().to_string().contains("NUL"));
        let msg = ResultWriter::create(d.join("no/such/dir/r.h5")).unwrap_err().to_string();
        assert!(msg.contains("cannot write") && msg.contains("r.h5.partial"), "{msg}");
    }

    #[test]
    fn partial_file_is_readable_after_flush_while_the_writer_lives() {
        let _guard = shared_guard();
        let d = tmp_dir("flush");
        let path = d.join("live.h5");
        let mut w = ResultWriter::create(&path).unwrap();
        w.write_info(&info()).unwrap();
        w.append_snapshot(&snapshot(0, 5)).unwrap();
        w.flush().unwrap();
        // A byte copy of the .partial file is what a reader would find after a crash at
        // this point (the live file itself is locked by HDF5 against other openers).
        let copy = d.join("copy.h5");
        std::fs::copy(w.partial_path(), &copy).unwrap();
        let r = ResultFile::open(&copy).unwrap();
        assert_eq!(r.info().unwrap(), info());
        assert_eq!(r.snapshot_count().unwrap(), 1);
        assert_eq!(r.snapshot(0).unwrap(), snapshot(0, 5));
        assert_eq!(r.final_state().unwrap(), None);
        assert!(r.stages().unwrap().is_empty() && r.timeseries().unwrap().is_empty());
        // Dropping the writer without finish leaves the .partial file and no final name.
        drop(w);
        assert!(!path.exists());
        assert_eq!(ResultFile::open(d.join("live.h5.partial")).unwrap().snapshot_count().unwrap(), 1);
    }

    /// Child half of `partial_file_survives_an_abort`: only acts when run by it.
    #[test]
    #[ignore = "run as a child process by partial_file_survives_an_abort"]
    fn crash_child() {
        let Some(dir) = std::env::var_os("DEM_IO_CRASH_DIR") else {
            return;
        };
        let mut w = ResultWriter::create(Path::new(&dir).join("crash.h5")).unwrap();
        w.write_info(&info()).unwrap();
        w.append_snapshot(&snapshot(0, 5)).unwrap();
        w.append_snapshot(&snapshot(1, 6)).unwrap();
        w.flush().unwrap();
        // Written after the flush and never flushed: may or may not be on disk.
        w.append_snapshot(&snapshot(2, 7)).unwrap();
        std::process::abort();
    }

    #[test]
    fn partial_file_survives_an_abort() {
        let _guard = SPAWN_GUARD.write().unwrap_or_else(|e| e.into_inner());
        let d = tmp_dir("abort");
        let exe = std::env::current_exe().unwrap();
        let status = std::process::Command::new(exe)
            .args(["--exact", "io::result_file::tests::crash_child", "--ignored", "--nocapture"])
            .env("DEM_IO_CRASH_DIR", &d)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()
            .unwrap();
        assert!(!status.success(), "the child must have aborted");
        assert!(!d.join("crash.h5").exists());
        let r = ResultFile::open(d.join("crash.h5.partial")).unwrap();
        assert_eq!(r.info().unwrap(), info());
        assert!(r.snapshot_count().unwrap() >= 2);
        assert_eq!(r.snapshot(1).unwrap(), snapshot(1, 6));
    }

    /// A minimal well-formedness check: every tag closes in order, attributes are quoted.
    fn check_xml(text: &str) -> Result<(), String> {
        let mut stack: Vec<String> = Vec::new();
        let mut rest = text;
        while let Some(start) = rest.find('<') {
            if rest[..start].contains('>') {
                return Err(format!("stray '>' before {}", &rest[start..]));
            }
            let end = rest[start..].find('>').ok_or("unclosed '<'")? + start;
            let tag = &rest[start + 1..end];
            rest = &rest[end + 1..];
            if tag.starts_with('?') || tag.starts_with('!') {
                continue;
            }
            if !tag.matches('"').count().is_multiple_of(2) {
                return Err(format!("unbalanced quotes in <{tag}>"));
            }
            if let Some(name) = tag.strip_prefix('/') {
                match stack.pop() {
                    Some(open) if open == name.trim() => {}
                    other => return Err(format!("</{name}> closes {other:?}")),
                }
            } else if !tag.ends_with('/') {
                stack.push(tag.split_whitespace().next().unwrap_or("").to_string());
            }
        }
        if stack.is_empty() { Ok(()) } else { Err(format!("unclosed {stack:?}")) }
    }

    #[test]
    fn xdmf_sidecar_names_every_grid() {
        let _guard = shared_guard();
        let d = tmp_dir("xdmf");
        let path = write_full(&d);
        let x = std::fs::read_to_string(d.join("run.xdmf")).unwrap();
        check_xml(&x).unwrap();
        assert!(x.contains("CollectionType=\"Temporal\""));
        assert_eq!(x.matches("TopologyType=\"Polyvertex\"").count(), 4);
        for (k, n) in [(0, 7), (1, 8), (2, 9)] {
            for ds in ["positions", "radii", "velocities", "angular_velocities"] {
                assert!(x.contains(&format!("run.h5:/snapshots/{k:06}/{ds}<")), "{k} {ds}");
            }
            assert!(x.contains(&format!("NumberOfElements=\"{n}\"")));
            assert!(x.contains(&format!("Dimensions=\"{n} 3\"")));
            assert!(x.contains(&format!("<Time Value=\"{:e}\"/>", 1e-5 * k as f64)));
        }
        assert!(x.contains("run.h5:/final/positions<") && x.contains("Dimensions=\"11 3\""));
        for name in ["position", "radius", "velocity", "angular_velocity", "material"] {
            assert_eq!(x.matches(&format!("Name=\"{name}\"")).count(), 4, "{name}");
        }
        // Snapshots 0 and 2 have contact forces, snapshot 1 and the final state none.
        assert_eq!(x.matches("Name=\"contact_force\"").count(), 2);
        assert!(x.contains("run.h5:/snapshots/000002/contact_forces<"));
        assert!(!x.contains("run.h5:/snapshots/000001/contact_forces") && !x.contains("/final/contact_forces"));
        // Each topology lists its vertices from a dataset of its particle count.
        for n in [7, 8, 9, 11] {
            assert!(
                x.contains(&format!(
                    "Dimensions=\"{n} 1\" NumberType=\"UInt\" Precision=\"8\" Format=\"HDF\">run.h5:/xdmf/vertices_{n}<"
                )),
                "{n}"
            );
        }
        // The data it names exist with the stated shapes.
        let r = ResultFile::open(&path).unwrap();
        assert_eq!(r.snapshot(2).unwrap().len(), 9);
        for n in [7usize, 8, 9, 11] {
            let ds = r.file.dataset(&format!("xdmf/vertices_{n}")).unwrap();
            assert_eq!(ds.shape(), [n, 1]);
            assert_eq!(ds.read_raw::<u64>().unwrap(), (0..n as u64).collect::<Vec<_>>());
        }
        // A run that ends on a snapshot gives its state once.
        let p2 = d.join("ends-on-a-snapshot.h5");
        let mut w = ResultWriter::create(&p2).unwrap();
        w.write_info(&info()).unwrap();
        w.append_snapshot(&snapshot(0, 7)).unwrap();
        w.append_snapshot(&snapshot(1, 8)).unwrap();
        w.write_final(&snapshot(1, 8)).unwrap();
        w.finish().unwrap();
        let x2 = std::fs::read_to_string(d.join("ends-on-a-snapshot.xdmf")).unwrap();
        assert_eq!(x2.matches("<Grid Name=").count(), 3, "the collection and two states");
        assert!(x2.contains("/snapshots/000001/positions<") && !x2.contains("/final/"));
        // Reopening (to rewrite the analysis) keeps the vertex lists and the sidecar.
        drop(r);
        ResultWriter::open_existing(&path).unwrap().finish().unwrap();
        assert_eq!(std::fs::read_to_string(d.join("run.xdmf")).unwrap(), x);
        assert!(check_xml("<a><b></a></b>").is_err());
    }

    #[test]
    fn files_that_are_not_results_are_named_as_such() {
        let _guard = shared_guard();
        let d = tmp_dir("not-result");
        let fake = d.join("fake.h5");
        std::fs::write(&fake, "x,y,z,r\n1,2,3,4\n").unwrap();
        let e = ResultFile::open(&fake).unwrap_err();
        assert!(matches!(e, IoError::NotResult { .. }), "{e:?}");
        assert!(e.to_string().contains("fake.h5") && e.to_string().contains("not an HDF5 file"), "{e}");
        assert!(!ResultFile::is_result(&fake));

        let other = d.join("other.h5");
        {
            let f = hdf5::File::create(&other).unwrap();
            f.new_dataset::<f64>().shape(3).create("data").unwrap();
        }
        let e = ResultFile::open(&other).unwrap_err();
        assert!(e.to_string().contains("other.h5") && e.to_string().contains("no group /info"), "{e}");

        let e = ResultFile::open(d.join("absent.h5")).unwrap_err();
        assert!(matches!(e, IoError::Unreadable { .. }) && e.to_string().contains("absent.h5"), "{e}");
        std::fs::write(d.join("empty.h5"), "").unwrap();
        assert!(matches!(ResultFile::open(d.join("empty.h5")), Err(IoError::NotResult { .. })));
    }

    #[test]
    fn truncated_and_corrupt_copies_give_errors() {
        let _guard = shared_guard();
        let d = tmp_dir("truncated");
        let path = write_full(&d);
        let bytes = std::fs::read(&path).unwrap();
        for frac in [0.1, 0.5, 0.9, 0.99] {
            let cut = d.join(format!("cut-{frac}.h5"));
            std::fs::write(&cut, &bytes[..(bytes.len() as f64 * frac) as usize]).unwrap();
            let e = ResultFile::open(&cut).unwrap_err();
            assert!(matches!(e, IoError::Truncated { .. }), "{frac}: {e:?}");
            assert!(e.to_string().contains("is truncated") && e.to_string().contains("cut-"), "{e}");
        }
        // Bytes flipped inside the data: whatever HDF5 makes of it, no panic. Reading
        // either fails with an error or returns (wrong) numbers.
        let mut bad = bytes.clone();
        for b in bad.iter_mut().skip(bytes.len() / 3).step_by(97) {
            *b ^= 0x5a;
        }
        let corrupt = d.join("corrupt.h5");
        std::fs::write(&corrupt, &bad).unwrap();
        if let Ok(r) = ResultFile::open(&corrupt) {
            let _ = r.info();
            let _ = r.stages();
            let _ = r.timeseries();
            for i in 0..r.snapshot_count().unwrap_or(0) {
                let _ = r.snapshot(i);
            }
            let _ = r.final_state();
            let _ = r.analysis_json();
        }
    }
}
