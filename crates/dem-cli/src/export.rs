//! `dem export`: a state of a result file (a snapshot or the final state) as a LAMMPS data
//! file or a CSV, e.g. the seeds of a GP run for a peer engine to grow from the same start;
//! or the result itself without its snapshots (a `.h5`: provenance, stages, time series, the
//! final state and its analysis), small enough to keep as a reference packing.

use crate::CliError;
use dem_core::analysis::{AnalysisOptions, Packing, analyze};
use dem_core::case::Case;
use dem_core::io::{InitialState, ResultFile, ResultWriter, write_analysis, write_csv, write_lammps_data};
use std::path::Path;

fn final_only(result: &Path, out: &Path) -> Result<(), CliError> {
    let bad = |e: dem_core::io::IoError| CliError::input(e.to_string());
    let file = ResultFile::open(result).map_err(bad)?;
    let last = file
        .final_state()
        .map_err(bad)?
        .ok_or_else(|| CliError::input(format!("{}: no final state (the run did not finish)", result.display())))?;
    let (info, stages, series) =
        (file.info().map_err(bad)?, file.stages().map_err(bad)?, file.timeseries().map_err(bad)?);
    drop(file);
    let packing =
        Packing::new(&last.positions, &last.radii, last.bounds).map_err(|e| CliError::input(e.to_string()))?;
    let report = analyze(&packing, &AnalysisOptions::default()).map_err(|e| CliError::input(e.to_string()))?;
    let fail = |e: dem_core::io::IoError| CliError::failure(e.to_string());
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

pub fn export_command(result: &Path, snapshot: Option<usize>, out: &Path) -> Result<(), CliError> {
    if out.extension().is_some_and(|e| e == "h5") {
        if snapshot.is_some() {
            return Err(CliError::input("--snapshot: a .h5 export keeps the final state only".to_string()));
        }
        if out == result {
            return Err(CliError::input(format!("{}: the export would overwrite its source", out.display())));
        }
        return final_only(result, out);
    }
    let bad = |e: dem_core::io::IoError| CliError::input(e.to_string());
    let file = ResultFile::open(result).map_err(bad)?;
    let state = match snapshot {
        Some(i) => file.snapshot(i).map_err(bad)?,
        None => file.final_state().map_err(bad)?.ok_or_else(|| {
            CliError::input(format!("{}: no final state (the run did not finish); give --snapshot N", result.display()))
        })?,
    };
    let case: Case = serde_json::from_str(&file.info().map_err(bad)?.resolved_case_json)
        .map_err(|e| CliError::input(format!("{}: its case does not read: {e}", result.display())))?;
    drop(file);
    let n = state.positions.len();
    let init = InitialState {
        positions: state.positions,
        radii: state.radii,
        velocities: Some(state.velocities),
        densities: Some(vec![case.material.density; n]),
        types: Some(state.materials.iter().map(|&m| u32::from(m) + 1).collect()),
        bounds: Some(state.bounds),
    };
    let written = match out.extension().and_then(|e| e.to_str()) {
        Some("data") => write_lammps_data(out, &init),
        Some("csv") => write_csv(out, &init),
        _ => {
            return Err(CliError::input(format!(
                "{}: the output must end in .data (LAMMPS), .csv or .h5 (the final state only)",
                out.display()
            )));
        }
    };
    written.map_err(|e| CliError::failure(e.to_string()))?;
    println!(
        "{}: {n} particles at t = {:.6e} s ({}) written to {}",
        result.display(),
        state.time,
        state.stage,
        out.display()
    );
    Ok(())
}
