//! `dem run`: simulate a case, analyse the final packing, write the result, print a summary.

use crate::CliError;
use crate::progress::Progress;
use crate::readers::readers;
use dem_core::analysis::{AnalysisOptions, Packing, analyze};
use dem_core::case::{ProtocolSpec, Resolved, law_name, load_case_file, run_resolved};
use std::path::{Path, PathBuf};

pub fn run(path: &Path, output: Option<PathBuf>, threads: Option<usize>, set: &[String], quiet: bool) -> Result<(), CliError> {
    let lc = load_case_file(path, set)?;
    let res = Resolved::new(&lc, &readers())?;
    let t_end = match res.protocol {
        ProtocolSpec::FreeFall { t_end, .. } | ProtocolSpec::GrowInPlace { t_end, .. } => t_end,
    };
    let _out = output.unwrap_or_else(|| PathBuf::from("out").join(format!("{}.h5", res.name)));
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        if t == 0 {
            return Err(CliError::input("--threads: must be at least 1"));
        }
        builder = builder.num_threads(t);
    }
    let pool = builder.build().map_err(|e| CliError::failure(format!("cannot start threads: {e}")))?;
    let mut progress = Progress::new(t_end, res.radii.len(), quiet);
    progress.println(&format!(
        "{}: {} particles, {}, dt {:.3e} s ({:.3} of Rayleigh), {} thread(s)",
        res.name,
        res.radii.len(),
        law_name(&res),
        res.dt,
        res.dt / res.rayleigh_dt,
        pool.current_num_threads()
    ));
    let outcome = pool.install(|| run_resolved(&res, &lc.case.output, &mut progress));
    progress.finish();
    let outcome = outcome?;
    let f = &outcome.final_state;
    let packing = Packing::new(&f.positions, &f.radii, f.bounds).map_err(|e| CliError::failure(e.to_string()))?;
    let report = pool
        .install(|| analyze(&packing, &AnalysisOptions::default()))
        .map_err(|e| CliError::failure(e.to_string()))?;
    println!("{} done in {:.2} s wall, {} steps, {:.4e} s simulated", res.name, outcome.wall_seconds, outcome.steps, outcome.time);
    for s in &outcome.stages {
        println!("  {:<9} {:>10} steps {:>10.4e} s sim {:>9.2} s wall  {}", s.name, s.steps, s.sim_time, s.wall_seconds, s.end_reason);
    }
    let h = f.bounds.hi.z - f.bounds.lo.z;
    println!("  final box height {:.4e} m{}", h, outcome.settled_height.map(|s| format!(" (settled bed {s:.4e} m)")).unwrap_or_default());
    println!(
        "  porosity {:.4} (cells mean {:.4}), coordination {:.3} +- {:.3}, RDF peaks at {}",
        report.porosity,
        report.porosity_cells_mean,
        report.cn_mean,
        report.cn_std,
        report.rdf_window_peaks.iter().map(|p| p.as_ref().map(|p| format!("{:.3}", p.r)).unwrap_or("-".into())).collect::<Vec<_>>().join(", ")
    );
    Ok(())
}
