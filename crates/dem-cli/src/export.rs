//! `dem export`: states of a result file (the final one by default, snapshot K, or every
//! state) in the formats other tools read:
//! - `lammps-dump` (`.dump`, `.lammpstrj`): a LAMMPS text dump, one frame per state, for OVITO
//!   or a peer engine;
//! - `vtu` (`.vtu`: one state; `.pvd`: every state, a collection of `.vtu` files in the folder
//!   named after it), for ParaView;
//! - `data` (`.data`) or `csv` (`.csv`): one state as a LAMMPS data file or a CSV, e.g. the
//!   seeds of a GP run for a peer engine to grow from the same start;
//! - `h5`: the result itself without its snapshots (provenance, stages, time series, the final
//!   state and its analysis), small enough to keep as a reference packing.
//!
//! The format is `--format`, or else the output's extension; the two must agree. Every file
//! is written under a temporary name and renamed when complete.

use crate::CliError;
use crate::frames;
use crate::states::{Selection, Source, StateRef, coordination_of, describe, refuse_overwriting};
use clap::ValueEnum;
use dem_core::analysis::{AnalysisOptions, analyze};
use dem_core::case::Case;
use dem_core::io::{
    DumpWriter, InitialState, IoError, ResultWriter, Snapshot, write_analysis, write_csv, write_lammps_data, write_pvd,
    write_vtu,
};
use std::path::{Path, PathBuf};

/// The formats of `dem export`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// LAMMPS text dump (OVITO): id type x y z radius vx vy vz omegax omegay omegaz.
    LammpsDump,
    /// VTK XML UnstructuredGrid (ParaView); a .pvd output collects every state.
    Vtu,
    /// CSV x,y,z,r,vx,vy,vz (one state).
    Csv,
    /// LAMMPS data file, atom style sphere (one state).
    Data,
    /// The result file without its snapshots.
    H5,
}

impl Format {
    /// The name `--format` takes.
    fn name(self) -> &'static str {
        match self {
            Format::LammpsDump => "lammps-dump",
            Format::Vtu => "vtu",
            Format::Csv => "csv",
            Format::Data => "data",
            Format::H5 => "h5",
        }
    }

    /// The format an extension stands for.
    fn of_extension(ext: &str) -> Option<Format> {
        match ext {
            "dump" | "lammpstrj" => Some(Format::LammpsDump),
            "vtu" | "pvd" => Some(Format::Vtu),
            "csv" => Some(Format::Csv),
            "data" => Some(Format::Data),
            "h5" => Some(Format::H5),
            _ => None,
        }
    }
}

/// The arguments of `dem export`.
pub struct Args {
    pub result: PathBuf,
    pub format: Option<Format>,
    pub snapshot: Option<usize>,
    pub all_snapshots: bool,
    pub output: PathBuf,
}

/// The format from `--format` and the output's extension, which must not contradict it.
fn resolve_format(given: Option<Format>, out: &Path) -> Result<Format, CliError> {
    let ext = out.extension().and_then(|e| e.to_str()).unwrap_or("");
    match (given, Format::of_extension(ext)) {
        (Some(f), Some(g)) if f != g => Err(CliError::input(format!(
            "--format {}: the output {} ends in .{ext}, which is the {} format; name it for the format or drop --format",
            f.name(),
            out.display(),
            g.name()
        ))),
        (Some(f), _) | (None, Some(f)) => Ok(f),
        (None, None) => Err(CliError::input(format!(
            "-o {}: no format for its extension; give --format lammps-dump|vtu|csv|data|h5, or name it \
             .dump, .lammpstrj, .vtu, .pvd, .csv, .data or .h5",
            out.display()
        ))),
    }
}

/// Checks that the states asked for fit the format (one state, or many).
fn check_selection(format: Format, collection: bool, sel: Selection) -> Result<(), CliError> {
    match (format, sel) {
        (Format::H5, Selection::Snapshot(_)) => {
            Err(CliError::input("--snapshot: an h5 export keeps the final state only"))
        }
        (Format::H5, Selection::All) => {
            Err(CliError::input("--all-snapshots: an h5 export keeps the final state only"))
        }
        (Format::Csv | Format::Data, Selection::All) => Err(CliError::input(format!(
            "--all-snapshots: a {} file holds one state; give --snapshot K (or neither flag: the final state), \
             or use --format lammps-dump or vtu for every state",
            format.name()
        ))),
        (Format::Vtu, Selection::All) if !collection => {
            Err(CliError::input("--all-snapshots: every state in vtu is a .pvd collection; name the output OUT.pvd"))
        }
        (Format::Vtu, Selection::Snapshot(_)) if collection => Err(CliError::input(
            "--snapshot: a .pvd collection holds every state; name the output OUT.vtu for one state",
        )),
        _ => Ok(()),
    }
}

pub fn export_command(a: &Args) -> Result<(), CliError> {
    let format = resolve_format(a.format, &a.output)?;
    let collection = format == Format::Vtu && a.output.extension().is_some_and(|e| e == "pvd");
    let mut sel = Selection::from_flags(a.snapshot, a.all_snapshots);
    check_selection(format, collection, sel)?;
    if collection {
        sel = Selection::All;
    }
    if a.output.is_dir() {
        return Err(CliError::input(format!("-o {}: is a folder; give a file name", a.output.display())));
    }
    refuse_overwriting(&a.result, &a.output)?;
    let source = Source::open(&a.result)?;
    let states = source.select(sel)?;
    let fail = |e: IoError| CliError::failure(format!("-o {}: {e}", a.output.display()));
    match format {
        Format::LammpsDump => {
            let mut w = DumpWriter::create(&a.output).map_err(fail)?;
            for &s in &states {
                w.push(&source.read(s)?).map_err(fail)?;
            }
            w.finish().map_err(fail)?;
        }
        Format::Vtu if collection => write_collection(&source, &states, &a.output)?,
        Format::Vtu => {
            let s = source.read(states[0])?;
            write_vtu(&a.output, &s, coordination_of(&s)?.as_deref()).map_err(fail)?;
        }
        Format::H5 => return final_only(source, &a.output),
        Format::Csv | Format::Data => {
            let init = initial_state(&source, source.read(states[0])?)?;
            let written =
                if format == Format::Csv { write_csv(&a.output, &init) } else { write_lammps_data(&a.output, &init) };
            written.map_err(fail)?;
        }
    }
    let what = describe(&states);
    println!("{}: {what} written as {} to {}", a.result.display(), format.name(), a.output.display());
    Ok(())
}

/// `OUT.pvd` naming `OUT/frame_NNNN.vtu`, one per state (the frames first, the collection
/// last, so a collection under its name lists only complete frames).
fn write_collection(source: &Source, states: &[StateRef], out: &Path) -> Result<(), CliError> {
    let dir = out.with_extension("");
    frames::create_folder(&dir, "-o")?;
    let folder = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let mut entries = Vec::with_capacity(states.len());
    for (k, &s) in states.iter().enumerate() {
        let state = source.read(s)?;
        let name = frames::frame_name(k, "vtu");
        write_vtu(dir.join(&name), &state, coordination_of(&state)?.as_deref())
            .map_err(|e| CliError::failure(format!("-o {}: {e}", out.display())))?;
        entries.push((state.time, format!("{folder}/{name}")));
    }
    frames::remove_stale(&dir, states.len(), "vtu")?;
    write_pvd(out, &entries).map_err(|e| CliError::failure(format!("-o {}: {e}", out.display())))
}

/// A state as the initial state of a case: with the run's density and the material as type.
fn initial_state(source: &Source, state: Snapshot) -> Result<InitialState, CliError> {
    let info = source.file().info().map_err(|e| CliError::input(e.to_string()))?;
    let case: Case = serde_json::from_str(&info.resolved_case_json)
        .map_err(|e| CliError::input(format!("{}: its case does not read: {e}", source.file().path().display())))?;
    let n = state.positions.len();
    Ok(InitialState {
        types: Some(state.materials.iter().map(|&m| u32::from(m) + 1).collect()),
        positions: state.positions,
        radii: state.radii,
        velocities: Some(state.velocities),
        densities: Some(vec![case.material.density; n]),
        bounds: Some(state.bounds),
    })
}

/// The result without its snapshots, re-analysed.
fn final_only(source: Source, out: &Path) -> Result<(), CliError> {
    let bad = |e: IoError| CliError::input(e.to_string());
    let result = source.file().path().to_path_buf();
    let file = source.file();
    let last = source.read(StateRef::Final)?;
    let (info, stages, series) =
        (file.info().map_err(bad)?, file.stages().map_err(bad)?, file.timeseries().map_err(bad)?);
    drop(source);
    let packing = last.packing().map_err(|e| CliError::input(e.to_string()))?;
    let report = analyze(&packing, &AnalysisOptions::default()).map_err(|e| CliError::input(e.to_string()))?;
    let fail = |e: IoError| CliError::failure(format!("-o {}: {e}", out.display()));
    let mut w = ResultWriter::create(out).map_err(fail)?;
    w.write_info(&info).map_err(fail)?;
    w.write_stages(&stages).map_err(fail)?;
    w.write_timeseries(&series).map_err(fail)?;
    w.write_final(&last).map_err(fail)?;
    write_analysis(&mut w, &report).map_err(fail)?;
    w.finish().map_err(fail)?;
    println!(
        "{}: the final state (t = {:.6e} s) and the run's record written to {}",
        result.display(),
        last.time,
        out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_format_follows_the_flag_or_the_extension_and_they_must_agree() {
        let f = |given, out: &str| resolve_format(given, Path::new(out)).map_err(|e| e.message);
        assert_eq!(f(None, "a.lammpstrj"), Ok(Format::LammpsDump));
        assert_eq!(f(None, "a.pvd"), Ok(Format::Vtu));
        assert_eq!(f(Some(Format::Csv), "a.txt"), Ok(Format::Csv));
        assert!(f(Some(Format::Vtu), "a.csv").unwrap_err().starts_with("--format vtu: the output a.csv ends in .csv"));
        assert!(f(None, "a.txt").unwrap_err().contains("give --format"));
        let sel = |format, collection, s| check_selection(format, collection, s).map_err(|e| e.message);
        assert!(sel(Format::Csv, false, Selection::All).unwrap_err().starts_with("--all-snapshots"));
        assert!(sel(Format::Vtu, false, Selection::All).unwrap_err().contains("OUT.pvd"));
        assert!(sel(Format::Vtu, true, Selection::Snapshot(1)).unwrap_err().starts_with("--snapshot"));
        assert!(sel(Format::H5, false, Selection::Snapshot(0)).unwrap_err().starts_with("--snapshot"));
        assert!(sel(Format::LammpsDump, false, Selection::All).is_ok());
    }
}
