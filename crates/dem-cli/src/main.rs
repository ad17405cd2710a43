//! `dem`: run, check and analyse DEM packing cases from the command line.
//!
//! Exit codes: 0 success, 2 bad input (case, arguments, files), 1 a run that failed
//! (numerically unstable, I/O), 130 interrupted.

mod accuracy;
mod analyze;
mod check;
mod dask;
mod export;
mod fingerprint;
mod frames;
mod jobs;
mod progress;
mod python;
mod render;
mod run;
mod states;
mod study;

use clap::{Parser, Subcommand};
use dem_core::DemError;
use dem_core::analysis::AnalysisOptions;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "dem", version, about = "Fast, validated DEM packing of spherical powders")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case: simulate, analyse the final packing, print the summary.
    Run {
        /// The TOML case (not with --resume).
        #[arg(required_unless_present = "resume", conflicts_with = "resume")]
        case: Option<PathBuf>,
        /// Continue the run of a checkpoint (`OUT.h5.checkpoint`, written every
        /// output.checkpoint_interval and on Ctrl-C) into its result file.
        #[arg(long, value_name = "CHECKPOINT", conflicts_with_all = ["output", "set"])]
        resume: Option<PathBuf>,
        /// Result file (default: out/<case name>.h5).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Override a case field, e.g. --set time.rayleigh_fraction=0.1 (repeatable).
        #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
        set: Vec<String>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Analyse the final packing of a result file, store the analysis in it, print it.
    Analyze {
        /// The result file.
        result: PathBuf,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Coordination cutoff factor on r_i + r_j.
        #[arg(long, default_value_t = AnalysisOptions::default().cn_cutoff)]
        cn_cutoff: f64,
        /// Porosity grid NX,NY,NZ.
        #[arg(long, default_value_t = AnalysisOptions::default().grid.map(|n| n.to_string()).join(","))]
        grid: String,
        /// RDF range, in mean diameters.
        #[arg(long, default_value_t = AnalysisOptions::default().rdf_max)]
        rdf_max: f64,
        /// RDF bins.
        #[arg(long, default_value_t = AnalysisOptions::default().rdf_bins)]
        rdf_bins: usize,
    },
    /// Fingerprint packings (result files or LAMMPS dumps) and compare them with references:
    /// each metric within or beyond the references' seed-to-seed spread.
    Fingerprint {
        /// Packings: result files (.h5, their final state), LAMMPS dumps, or folders of them.
        #[arg(required = true)]
        packings: Vec<PathBuf>,
        /// Reference packings (files or folders; at least two). Without: print the fingerprints.
        #[arg(long = "reference", short = 'r', value_name = "FILE|DIR")]
        references: Vec<PathBuf>,
        /// Two-sided confidence of the within/beyond bounds.
        #[arg(long, default_value_t = 0.95)]
        confidence: f64,
        /// Material of dumps (which record none): a case file or a result file.
        #[arg(long, value_name = "CASE.toml|RESULT.h5")]
        material_from: Option<PathBuf>,
        /// Largest unbalanced-force ratio (mean net force / mean contact force) of a bed at rest.
        #[arg(long, default_value_t = 1e-2)]
        at_rest: f64,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Write states of a result file for other tools: a LAMMPS dump (OVITO), VTK .vtu/.pvd
    /// (ParaView), a CSV or LAMMPS data file (a peer engine's start), or (h5) the result
    /// without its snapshots. The final state unless --snapshot K or --all-snapshots.
    Export {
        /// The result file.
        result: PathBuf,
        /// The format (default: from the output's extension: .dump/.lammpstrj, .vtu/.pvd,
        /// .csv, .data, .h5; a .pvd collects every state).
        #[arg(long, value_enum)]
        format: Option<export::Format>,
        /// Snapshot number (0: the first, at the start of the run); default the final state.
        #[arg(long, conflicts_with = "all_snapshots")]
        snapshot: Option<usize>,
        /// Every snapshot, then the final state: frames of one dump, or a .pvd collection.
        #[arg(long)]
        all_snapshots: bool,
        /// Output file.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Render a state of a result file as a PNG: shaded spheres in their box, coloured by a
    /// quantity (viridis, with its colour bar); --all-snapshots writes a frame per state.
    Render {
        /// The result file.
        result: PathBuf,
        /// Snapshot number; default the final state.
        #[arg(long, conflicts_with = "all_snapshots")]
        snapshot: Option<usize>,
        /// Every snapshot, then the final state, as OUT/frame_0000.png, frame_0001.png...
        /// (one colour scale and one framing for all).
        #[arg(long)]
        all_snapshots: bool,
        /// The quantity that colours the particles: radius, cn (coordination number), z
        /// (height), speed.
        #[arg(long, value_enum, default_value = "radius")]
        color: render::Quantity,
        /// The direction of view: iso (from the front, right and above), front (along +y),
        /// side (along -x), top (down -z). Orthographic.
        #[arg(long, value_enum, default_value = "iso")]
        view: render::View,
        /// Image size in pixels: N (square) or WxH.
        #[arg(long, default_value = "800")]
        size: String,
        /// Output: a .png file, or with --all-snapshots a folder.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Studies: `paper` runs the paper's nine cases and compares them.
    Study {
        #[command(subcommand)]
        which: StudyCommand,
    },
    /// Validate a case and print its derived quantities.
    Check {
        /// The TOML case.
        case: PathBuf,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Override a case field (repeatable).
        #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
        set: Vec<String>,
    },
}

#[derive(Subcommand)]
enum StudyCommand {
    /// Sweep the knobs that trade accuracy for time on one case: OUT/report.md, OUT/accuracy.json.
    Accuracy {
        /// The case.
        case: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "out/accuracy")]
        out: PathBuf,
        /// Knobs to sweep (comma separated): dt, growth, seed_size, growth_step, time_scale and
        /// squeeze (GP cases: time constant, initial size ratio xi, adaptive or fixed dt while
        /// growing, the growth k times faster with gravity x k^2, eq 12 k times faster once the
        /// box squeezes the bed), step_policy (the case's step or the
        /// contacts'), rest (the largest speed of a bed at rest), stiffness, skin, rolling (the
        /// rolling-resistance coefficient mu_r, 0 to 0.2), law, protocol
        /// (FF cases: GP1 and GP2 in the box FF of the same seed ended in).
        #[arg(long, default_value = "dt,growth,stiffness,skin,law", value_delimiter = ',')]
        knobs: Vec<String>,
        /// Seeds per point (>= 2).
        #[arg(long, default_value_t = 3)]
        seeds: u64,
        /// Runs at once here (one thread each); with --scheduler, the cluster's worker threads.
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        /// Override a field of the case (repeatable).
        #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
        set: Vec<String>,
        /// Send the runs to the Dask cluster of this scheduler (e.g. tcp://host:8786) instead of
        /// running them here; needs a Python with the `dem` module and dask.distributed.
        #[arg(long, value_name = "ADDRESS")]
        scheduler: Option<String>,
    },
    /// The paper's 3x3 comparison: run (resumably), analyse, write OUT/report.md and OUT/summary.json.
    Paper {
        /// Folder of the nine cases (default cases/paper, or cases/quick with --scale quick).
        #[arg(long)]
        cases: Option<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "out/study")]
        out: PathBuf,
        /// Cases run at once here (one thread each); with --scheduler, the cluster's worker threads.
        #[arg(long, default_value_t = 2)]
        jobs: usize,
        /// full (cases/paper) or quick (cases/quick).
        #[arg(long, default_value = "full", value_parser = ["full", "quick"])]
        scale: String,
        /// Contact laws whose three runs to make and compare (comma separated), e.g. one row
        /// of the study at a time.
        #[arg(long, default_value = "linear,hertz,jkr", value_delimiter = ',', value_parser = ["linear", "hertz", "jkr"])]
        laws: Vec<String>,
        /// Override a field of every case (repeatable), e.g. --set particles.count=1000.
        #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
        set: Vec<String>,
        /// Also run each law's fast GP presets (cases/fast, or cases/quick/fast) in its FF box.
        #[arg(long)]
        fast: bool,
        /// Only these runs of each law (comma separated: ff, gp1, gp2, gp1_fast, gp2_fast; FF is
        /// always run or kept, the GP boxes take its height), e.g. gp1_fast,gp2_fast for FF
        /// against the fast presets alone.
        #[arg(long, value_delimiter = ',')]
        protocols: Vec<String>,
        /// Reference packings, one folder per law and protocol (e.g. references/hertz_gp1),
        /// for the report's fingerprint columns (default: references, or references/quick
        /// with --scale quick).
        #[arg(long)]
        references: Option<PathBuf>,
        /// Send the runs to the Dask cluster of this scheduler (e.g. tcp://host:8786) instead of
        /// running them here; needs a Python with the `dem` module and dask.distributed.
        #[arg(long, value_name = "ADDRESS")]
        scheduler: Option<String>,
    },
}

/// An error of the command line: what to print and the exit code.
#[derive(Debug)]
pub struct CliError {
    message: String,
    code: u8,
}

impl From<DemError> for CliError {
    fn from(e: DemError) -> Self {
        let code = match e {
            DemError::InvalidParameter { .. } => 2,
            DemError::Unstable { .. } => 1,
            DemError::Interrupted { .. } => 130,
            DemError::Io(_) => 1,
        };
        CliError { message: e.to_string(), code }
    }
}

impl CliError {
    /// A failure with exit code 1.
    pub fn failure(message: impl Into<String>) -> Self {
        CliError { message: message.into(), code: 1 }
    }
    /// Bad input, exit code 2.
    pub fn input(message: impl Into<String>) -> Self {
        CliError { message: message.into(), code: 2 }
    }
}

fn main() -> ExitCode {
    // Output piped into a reader that stops early (`dem run ... | head`) ends the process
    // quietly, as for any Unix tool, instead of a panic on the failed write: the run itself
    // is in the result file. Rust ignores SIGPIPE by default; this restores the default.
    // SAFETY: called before any thread starts; SIG_DFL is a valid disposition.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match cli.command {
        Command::Run { case, resume, output, threads, set, quiet } => match (case, resume) {
            (_, Some(cp)) => run::resume(&cp, threads, quiet),
            (Some(case), None) => run::run(&case, output, threads, &set, quiet),
            (None, None) => Err(CliError::input("give a case file or --resume CHECKPOINT")),
        },
        Command::Check { case, json, set } => check::check(&case, json, &set),
        Command::Study { which: StudyCommand::Accuracy { case, out, knobs, seeds, jobs, set, scheduler } } => {
            accuracy::study_accuracy(&accuracy::AccuracyArgs {
                case: &case,
                out: &out,
                knobs: &knobs,
                seeds,
                jobs,
                overrides: &set,
                scheduler: scheduler.as_deref(),
            })
        }
        Command::Study {
            which: StudyCommand::Paper { cases, out, jobs, scale, laws, set, fast, protocols, references, scheduler },
        } => study::study_paper(&study::PaperArgs {
            cases,
            out,
            jobs,
            quick: scale == "quick",
            laws,
            overrides: set,
            fast,
            protocols,
            references: references
                .unwrap_or_else(|| PathBuf::from(if scale == "quick" { "references/quick" } else { "references" })),
            scheduler,
        }),
        Command::Fingerprint { packings, references, confidence, material_from, at_rest, json } => {
            fingerprint::fingerprint_command(&fingerprint::Args {
                packings,
                references,
                confidence,
                material_from,
                at_rest,
                json,
            })
        }
        Command::Export { result, format, snapshot, all_snapshots, output } => {
            export::export_command(&export::Args { result, format, snapshot, all_snapshots, output })
        }
        Command::Render { result, snapshot, all_snapshots, color, view, size, output } => {
            render::render_command(&render::Args { result, snapshot, all_snapshots, color, view, size, output })
        }
        Command::Analyze { result, json, cn_cutoff, grid, rdf_max, rdf_bins } => {
            analyze::analyze_command(&result, json, cn_cutoff, &grid, rdf_max, rdf_bins)
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}
