//! `dem analyze`: analyse the final packing of a result file and store the analysis in it.

use crate::CliError;
use dem_core::analysis::{AnalysisOptions, AnalysisReport, analyze};
use dem_core::io::{ResultFile, ResultWriter, write_analysis};
use std::path::Path;

/// Prints the headline figures of an analysis.
pub fn print_summary(a: &AnalysisReport) {
    let peaks: Vec<String> = a
        .rdf_window_peaks
        .iter()
        .map(|p| p.as_ref().map_or("-".to_string(), |p| format!("{:.3} (g {:.2})", p.r, p.g)))
        .collect();
    println!("  particles {}", a.n_particles);
    println!(
        "  porosity {:.4} (mean of {} cells {:.4})",
        a.porosity,
        // Cells wholly outside a cylinder or mesh have none (NaN).
        a.porosity_cells.iter().flatten().flatten().filter(|c| !c.is_nan()).count(),
        a.porosity_cells_mean
    );
    println!(
        "  coordination {:.3} +- {:.3} (cutoff factor applied; {} wall contacts)",
        a.cn_mean, a.cn_std, a.cn_wall_contacts
    );
    if a.rdf_g.is_empty() {
        println!("  RDF absent");
    } else {
        println!("  RDF peaks near 1, sqrt 3, 2 d: {}", peaks.join(", "));
    }
    let sp = &a.size_profile;
    if sp.segregation_index != 0.0 {
        let d: Vec<String> = sp.diameter.iter().map(|d| d.map_or("-".into(), |d| format!("{:.1}", d * 1e6))).collect();
        println!(
            "  size segregation index {:+.4} (top vs bottom third); mean diameter by layer, bottom up, um: {}",
            sp.segregation_index,
            d.join(" ")
        );
    }
    for why in &a.absent {
        println!("  absent: {why}");
    }
}

fn parse_grid(s: &str) -> Result<[usize; 3], CliError> {
    let v: Vec<usize> = s
        .split(',')
        .map(|x| x.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .map_err(|_| CliError::input(format!("--grid: expected NX,NY,NZ (whole numbers), got {s:?}")))?;
    match v[..] {
        [x, y, z] if x > 0 && y > 0 && z > 0 => Ok([x, y, z]),
        _ => Err(CliError::input(format!("--grid: expected three positive numbers NX,NY,NZ, got {s:?}"))),
    }
}

pub fn analyze_command(
    path: &Path,
    json: bool,
    cn_cutoff: f64,
    grid: &str,
    rdf_max: f64,
    rdf_bins: usize,
) -> Result<(), CliError> {
    let grid = parse_grid(grid)?;
    let file = ResultFile::open(path).map_err(|e| CliError::input(e.to_string()))?;
    let last = file
        .final_state()
        .map_err(|e| CliError::input(e.to_string()))?
        .ok_or_else(|| CliError::input(format!("{}: the run has no final state (unfinished?)", path.display())))?;
    drop(file);
    let opts = AnalysisOptions { cn_cutoff, grid, rdf_max, rdf_bins, ..AnalysisOptions::default() };
    let packing = last.packing().map_err(|e| CliError::input(e.to_string()))?;
    let report = analyze(&packing, &opts).map_err(|e| CliError::input(e.to_string()))?;
    let mut w = ResultWriter::open_existing(path).map_err(|e| CliError::failure(e.to_string()))?;
    write_analysis(&mut w, &report).map_err(|e| CliError::failure(e.to_string()))?;
    w.finish().map_err(|e| CliError::failure(e.to_string()))?;
    if json {
        println!("{}", serde_json::to_string(&report).map_err(|e| CliError::failure(e.to_string()))?);
    } else {
        println!("{}", path.display());
        print_summary(&report);
    }
    Ok(())
}
