//! `dem study paper`: the paper's nine runs (3 laws x FF/GP1/GP2), run by the job runner
//! ([`crate::jobs`]: parallel local jobs, or a Dask cluster with `--scheduler`), analysed, and
//! compared in `OUT/report.md` and `OUT/summary.json`. The three FF runs go first; each GP box
//! takes its height from the final plate of its law's FF run. Resumable: a case whose result
//! file exists is not run again, and one that was stopped (Ctrl-C, or killed after a periodic
//! checkpoint) continues from its checkpoint when that checkpoint is of the same settings.

use crate::CliError;
use crate::jobs::{Backend, CaseOf, Job, Runner};
use dem_core::analysis::{AnalysisReport, Fingerprint, compare, pair_distances};
use dem_core::case::load_case_file;
use dem_core::io::{ResultFile, StageRecord};
use serde::Serialize;
use std::path::{Path, PathBuf};

const LAWS: [&str; 3] = ["linear", "hertz", "jkr"];
const PROTOCOLS: [&str; 3] = ["ff", "gp1", "gp2"];
/// The fast presets' runs: `<law>_<gp>_fast`, from `<fast dir>/<law>_<gp>.toml`.
const FAST: [&str; 2] = ["gp1_fast", "gp2_fast"];

/// The JKR FF run that ends at the GP boxes' height, beside the one compressed by the ratio
/// (`<dir>/jkr_ff_same_volume.toml`): the paper says all runs end in the same volume, but
/// the adhesive bed settles looser, so the ratio leaves it looser than the GP boxes.
const SAME_VOLUME: &str = "jkr_ff_same_volume";

/// Whether run `name` is of the FF phase (its GP runs take their box from `<law>_ff`).
fn is_ff(name: &str) -> bool {
    name.ends_with("_ff") || name == SAME_VOLUME
}

/// The case file of run `name`.
fn case_file(name: &str, dir: &Path, fast_dir: &Path) -> PathBuf {
    match name.strip_suffix("_fast") {
        Some(base) => fast_dir.join(format!("{base}.toml")),
        None => dir.join(format!("{name}.toml")),
    }
}

/// The paper's figures (SPEC section 5), for FF; GP runs are compared with their FF.
#[allow(clippy::approx_constant)] // 6.28 is the paper's coordination number, not tau
fn paper_ff(law: &str) -> (f64, f64) {
    // (cell-averaged porosity, mean CN)
    match law {
        "linear" => (0.377, 6.28),
        "hertz" => (0.380, 6.23),
        _ => (0.376, 6.26),
    }
}

#[derive(Serialize)]
struct Row {
    case: String,
    law: String,
    protocol: String,
    porosity: f64,
    porosity_cells_mean: f64,
    cn_mean: f64,
    cn_std: f64,
    rdf_peaks: Vec<Option<(f64, f64)>>,
    stages: Vec<StageRecord>,
    /// Height of the box at the end (FF: where the plate stopped), m.
    box_height: f64,
    wall_seconds: f64,
    sim_time: f64,
    /// GP only: relative difference from the FF run of the same law.
    rel_err_porosity_cells: Option<f64>,
    rel_err_cn: Option<f64>,
    /// GP only: FF wall time over this run's.
    ff_over_gp_time: Option<f64>,
    /// GP only, with references: fingerprint metrics within the seed spread of its FF run's,
    /// of how many, and the largest distance over its bound.
    fingerprint_vs_ff: Option<(usize, usize, f64)>,
    /// GP only, with references: metrics beyond the paper-settings GP references (one more
    /// packing's 95% prediction interval), and how many metrics.
    beyond_references: Option<(usize, usize)>,
    paper_ff_porosity_cells: f64,
    paper_ff_cn: f64,
}

/// What `dem study paper` was asked.
pub struct PaperArgs {
    /// Folder of the nine cases (default by scale).
    pub cases: Option<PathBuf>,
    /// Output folder.
    pub out: PathBuf,
    /// Runs at once.
    pub jobs: usize,
    /// The quick scale.
    pub quick: bool,
    /// Laws to run.
    pub laws: Vec<String>,
    /// Overrides of every case.
    pub overrides: Vec<String>,
    /// Also run the fast GP presets.
    pub fast: bool,
    /// Only these runs of each law (ff, gp1, gp2, gp1_fast, gp2_fast; FF always, the GP
    /// boxes take its height); empty: all asked.
    pub protocols: Vec<String>,
    /// Reference packings, `<dir>/<law>_<gp>/` (for the fingerprint columns).
    pub references: PathBuf,
    /// A Dask scheduler to send the runs to, instead of running them here.
    pub scheduler: Option<String>,
}

pub fn study_paper(a: &PaperArgs) -> Result<(), CliError> {
    let (out, jobs, quick, laws, overrides) = (a.out.as_path(), a.jobs, a.quick, &a.laws, &a.overrides);
    let dir = a.cases.clone().unwrap_or_else(|| PathBuf::from(if quick { "cases/quick" } else { "cases/paper" }));
    let fast_dir = PathBuf::from(if quick { "cases/quick/fast" } else { "cases/fast" });
    if jobs == 0 {
        return Err(CliError::input("--jobs: must be at least 1"));
    }
    std::fs::create_dir_all(out).map_err(|e| CliError::failure(format!("{}: {e}", out.display())))?;
    // In the study's order, whatever the order asked for.
    let laws: Vec<&str> = LAWS.into_iter().filter(|l| laws.iter().any(|x| x == l)).collect();
    if laws.is_empty() {
        return Err(CliError::input("--laws: name at least one of linear, hertz, jkr"));
    }
    let mut protocols: Vec<&str> = PROTOCOLS.iter().chain(if a.fast { &FAST[..] } else { &[] }).copied().collect();
    if !a.protocols.is_empty() {
        for p in &a.protocols {
            if !PROTOCOLS.contains(&p.as_str()) && !FAST.contains(&p.as_str()) {
                return Err(CliError::input(format!(
                    "--protocols: unknown run {p:?} (ff, gp1, gp2, gp1_fast, gp2_fast)"
                )));
            }
        }
        protocols = PROTOCOLS.iter().chain(&FAST).copied().filter(|p| a.protocols.iter().any(|x| x == p)).collect();
    }
    // GP runs take their box from their law's FF run: it is always one of the runs (kept when
    // its result is there).
    if !protocols.contains(&"ff") {
        protocols.insert(0, "ff");
    }
    let mut names: Vec<String> = laws.iter().flat_map(|l| protocols.iter().map(move |p| format!("{l}_{p}"))).collect();
    if let Some(k) = names.iter().position(|n| n == "jkr_ff")
        && dir.join(format!("{SAME_VOLUME}.toml")).is_file()
    {
        names.insert(k + 1, SAME_VOLUME.to_string());
    }
    // Check every case before running any.
    for n in &names {
        load_case_file(&case_file(n, &dir, &fast_dir), overrides)?;
    }
    let runner = Runner::new(match &a.scheduler {
        Some(s) => Backend::Dask { scheduler: s.clone() },
        None => Backend::Local { jobs },
    });
    let mut errors = Vec::new();
    // FF first; each GP box then takes its height from the final plate of its law's FF run
    // (the paper's protocol: the GP box is the final FF box).
    for phase in ["ff", "gp"] {
        let batch: Vec<Job> = names
            .iter()
            .filter(|n| is_ff(n) == (phase == "ff"))
            .map(|name| {
                let mut set = overrides.to_vec();
                if let Some((law, _)) = name.split_once('_')
                    && !is_ff(name)
                {
                    // GP in the box its law's FF run ended in.
                    let ff = std::path::absolute(out.join(format!("{law}_ff.h5"))).unwrap_or_default();
                    set.push(format!("container.height_from=\"{}\"", ff.display()));
                }
                let path = case_file(name, &dir, &fast_dir);
                Job { name: name.clone(), label: name.clone(), case: CaseOf::File { path, overrides: set } }
            })
            .collect();
        errors.extend(runner.run(out, &batch)?);
    }
    if !errors.is_empty() {
        return Err(CliError::failure(format!(
            "the study is incomplete (finished runs are kept):\n  {}",
            errors.join("\n  ")
        )));
    }
    let mut rows = Vec::new();
    for n in &names {
        let h5 = out.join(format!("{n}.h5"));
        let f = ResultFile::open(&h5).map_err(|e| CliError::failure(e.to_string()))?;
        let stages = f.stages().map_err(|e| CliError::failure(e.to_string()))?;
        let json = f.analysis_json().map_err(|e| CliError::failure(e.to_string()))?.unwrap_or_default();
        let a: AnalysisReport = serde_json::from_str(&json)
            .map_err(|e| CliError::failure(format!("{}: no analysis ({e}); run dem analyze on it", h5.display())))?;
        let end = f.final_state().map_err(|e| CliError::failure(e.to_string()))?;
        let box_height = end.map_or(f64::NAN, |s| s.bounds.hi.z - s.bounds.lo.z);
        let (law, protocol) = n.split_once('_').expect("names are law_protocol");
        let (pp, pc) = paper_ff(law);
        rows.push(Row {
            case: n.clone(),
            law: law.into(),
            protocol: protocol.into(),
            porosity: a.porosity,
            porosity_cells_mean: a.porosity_cells_mean,
            cn_mean: a.cn_mean,
            cn_std: a.cn_std,
            rdf_peaks: a.rdf_window_peaks.iter().map(|p| p.map(|p| (p.r, p.g))).collect(),
            wall_seconds: stages.iter().map(|s| s.wall_seconds).sum(),
            sim_time: stages.iter().map(|s| s.sim_time).sum(),
            stages,
            box_height,
            rel_err_porosity_cells: None,
            rel_err_cn: None,
            ff_over_gp_time: None,
            fingerprint_vs_ff: None,
            beyond_references: None,
            paper_ff_porosity_cells: pp,
            paper_ff_cn: pc,
        });
    }
    for &law in &laws {
        let ff = rows
            .iter()
            .find(|r| r.law == law && r.protocol == "ff")
            .map(|r| (r.porosity_cells_mean, r.cn_mean, r.wall_seconds));
        if let Some((fp, fc, ft)) = ff {
            let ff_print = crate::fingerprint::fingerprint_of(&out.join(format!("{law}_ff.h5")), None)?.fingerprint;
            for r in rows.iter_mut().filter(|r| r.law == law && !is_ff(&r.case)) {
                r.rel_err_porosity_cells = Some(r.porosity_cells_mean / fp - 1.0);
                r.rel_err_cn = Some(r.cn_mean / fc - 1.0);
                r.ff_over_gp_time = Some(ft / r.wall_seconds);
                let gp = r.protocol.trim_end_matches("_fast");
                let Some(refs) = reference_prints(&a.references.join(format!("{law}_{gp}")))? else { continue };
                let mine = crate::fingerprint::fingerprint_of(&out.join(format!("{}.h5", r.case)), None)?.fingerprint;
                // One particle over N and one particle's volume over the box's are the rattler
                // and porosity resolutions: whether the references hold as many particles, and
                // in the same box.
                let same = |k: &str| {
                    let (a, b) = (mine.metric(k).map(|m| m.resolution), refs[0].metric(k).map(|m| m.resolution));
                    a.zip(b).is_some_and(|(a, b)| (a / b - 1.0).abs() < 1e-9)
                };
                // References of another particle count (a study run with --set particles.count)
                // have another spread; references with other wall shells hold other metrics.
                let d = if same("rattlers") { pair_distances(&mine, &ff_print, &refs, 0.95).ok() } else { None };
                let Some(d) = d else {
                    eprintln!(
                        "{}: the references are of another particle count or hold other metrics: not compared",
                        r.case
                    );
                    continue;
                };
                let within = d.iter().filter(|x| x.1 <= 1.0).count();
                r.fingerprint_vs_ff = Some((within, d.len(), d.iter().map(|x| x.1).fold(0.0, f64::max)));
                // References in another box (this FF run's height against theirs) would be
                // beyond on the box alone: their spread serves above, their values do not.
                if !same("porosity") {
                    eprintln!("{}: the references are in another box: the packing is not judged against them", r.case);
                    continue;
                }
                let c =
                    compare(std::slice::from_ref(&mine), &refs, 0.95).map_err(|e| CliError::failure(e.to_string()))?;
                r.beyond_references = Some((c.beyond().count(), c.rows.len()));
            }
        }
    }
    let summary = serde_json::to_string_pretty(&rows).map_err(|e| CliError::failure(e.to_string()))?;
    std::fs::write(out.join("summary.json"), summary).map_err(|e| CliError::failure(e.to_string()))?;
    let figures = figures(out, &names);
    let mut report = report(&rows, &dir, quick);
    report += &figures;
    std::fs::write(out.join("report.md"), &report).map_err(|e| CliError::failure(e.to_string()))?;
    println!("{report}");
    println!("written: {}, {}", out.join("report.md").display(), out.join("summary.json").display());
    Ok(())
}

/// The fingerprints of the reference packings in `dir`, when there are two or more.
fn reference_prints(dir: &Path) -> Result<Option<Vec<Fingerprint>>, CliError> {
    if !dir.is_dir() {
        return Ok(None);
    }
    let files = crate::fingerprint::expand(&[dir.to_path_buf()])?;
    if files.len() < 2 {
        return Ok(None);
    }
    let prints: Vec<Fingerprint> = files
        .iter()
        .map(|f| crate::fingerprint::fingerprint_of(f, None).map(|n| n.fingerprint))
        .collect::<Result<_, _>>()?;
    Ok(Some(prints))
}

/// The paper's Figures 2-5 as PNGs, drawn by the Python module's `dem.plot` when a Python
/// with it (and matplotlib) is found ([`crate::python`]). Returns the report's section on them.
fn figures(out: &Path, names: &[String]) -> String {
    const SCRIPT: &str = r#"
import sys, dem, dem.plot
out, names = sys.argv[1], sys.argv[2:]
rs = [dem.load(f"{out}/{n}.h5") for n in names]
dem.plot.rdf(rs, labels=names, save=f"{out}/fig2_rdf.png")
for n, r in zip(names, rs):
    dem.plot.porosity_map(r, save=f"{out}/fig3_porosity_{n}.png")
    dem.plot.cn_map(r, save=f"{out}/fig4_cn_{n}.png")
dem.plot.runtime_bars(rs, labels=names, save=f"{out}/fig5_runtime.png")
"#;
    let args: Vec<String> = std::iter::once(out.display().to_string()).chain(names.iter().cloned()).collect();
    if crate::python::run_script(SCRIPT, &args) {
        return "\n## Figures\n\n![RDF (Fig 2)](fig2_rdf.png)\n\n![Run time by stage (Fig 5)](fig5_runtime.png)\n\n\
                Mid-height porosity and CN maps (Figs 3-4): `fig3_porosity_<run>.png`, `fig4_cn_<run>.png`.\n"
            .into();
    }
    "\n## Figures\n\nNot drawn: no Python with the `dem` module and matplotlib was found \
     (`pip install ./crates/dem-py[plot]`, then run the study again: the runs are kept).\n"
        .into()
}

fn pct(x: Option<f64>) -> String {
    x.map_or("-".into(), |x| format!("{:+.2}%", 100.0 * x))
}

fn report(rows: &[Row], dir: &Path, quick: bool) -> String {
    let mut s = format!(
        "# The paper's 3x3 study ({} cases from `{}`)\n\n",
        if quick { "quick" } else { "full-size" },
        dir.display()
    );
    if quick {
        s += "Quick cases (300 particles, E/100): for checking the pipeline, not for comparison with the paper's numbers.\n\n";
    }
    s += "| run | box height mm | porosity | cells mean | CN | CN std | RDF peaks r (g) | wall s | sim s | cells vs FF | CN vs FF | FF/GP time | fingerprint vs FF | vs GP references |\n";
    s += "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    for r in rows {
        let peaks: Vec<String> =
            r.rdf_peaks.iter().map(|p| p.map_or("-".into(), |(r, g)| format!("{r:.2} ({g:.1})"))).collect();
        s += &format!(
            "| {} | {:.4} | {:.4} | {:.4} | {:.3} | {:.3} | {} | {:.1} | {:.4} | {} | {} | {} | {} | {} |\n",
            r.case,
            1e3 * r.box_height,
            r.porosity,
            r.porosity_cells_mean,
            r.cn_mean,
            r.cn_std,
            peaks.join(", "),
            r.wall_seconds,
            r.sim_time,
            pct(r.rel_err_porosity_cells),
            pct(r.rel_err_cn),
            r.ff_over_gp_time.map_or("-".into(), |t| format!("{t:.2}")),
            r.fingerprint_vs_ff.map_or("-".into(), |(w, n, m)| format!("{w}/{n} within (worst {m:.1}x)")),
            r.beyond_references.map_or("-".into(), |(b, n)| format!("{} of {n} within", n - b)),
        );
    }
    s += "\nFingerprint vs FF: the GP packing's metrics against its FF run's, each within when the difference is \
          inside the bound on two packings drawn like the GP references (`references/<law>_<gp>`: 95%, t(n-1) s sqrt 2, \
          never below the metric's resolution); vs GP references: within one more reference packing's 95% prediction \
          interval (`dem fingerprint`). `-`: no references for that law and protocol, or none of that particle count (vs GP references: or box).\n";
    s += "\n## Wall time by stage (s)\n\n| run | stages |\n|---|---|\n";
    for r in rows {
        let st: Vec<String> = r.stages.iter().map(|x| format!("{} {:.1}", x.name, x.wall_seconds)).collect();
        s += &format!("| {} | {} |\n", r.case, st.join(", "));
    }
    s += "\n## The paper's values (SPEC section 5)\n\n| law | FF cell-averaged porosity | FF CN |\n|---|---|---|\n";
    for law in LAWS {
        let (p, c) = paper_ff(law);
        s += &format!("| {law} | {p} | {c} |\n");
    }
    s += "\nThe paper: macroscopic porosity 0.387 in all runs, GP1/GP2 within 1% (porosity) and 0.2-1.4% (CN) of FF, \
          GP about 4x faster than FF.\n";
    s += &jkr_readings(rows);
    s
}

/// The JKR FF row read both ways, beside the paper's: compressed by the ratio from its looser
/// settled bed, and compressed to the GP boxes' height (the paper's "same volume").
fn jkr_readings(rows: &[Row]) -> String {
    let ratio = rows.iter().find(|r| r.case == "jkr_ff");
    let same = rows.iter().find(|r| r.case == SAME_VOLUME);
    let (Some(ratio), Some(same)) = (ratio, same) else { return String::new() };
    let (pp, pc) = paper_ff("jkr");
    let mut s = "\n## JKR FF, both readings of the paper's end state\n\n\
                 | reading | box height mm | porosity | cells mean | CN |\n|---|---|---|---|---|\n"
        .to_string();
    for (label, r) in
        [("by the compaction ratio 0.943 (`jkr_ff`)", ratio), ("to the GP boxes' height (`jkr_ff_same_volume`)", same)]
    {
        s += &format!(
            "| {label} | {:.4} | {:.4} | {:.4} | {:.3} |\n",
            1e3 * r.box_height,
            r.porosity,
            r.porosity_cells_mean,
            r.cn_mean
        );
    }
    s += &format!("| the paper | 0.4745 | 0.387 | {pp} | {pc} |\n");
    s += "\nThe paper ends all nine runs in the same box; the adhesive bed settles looser than the others, so the \
          ratio leaves it in a taller box. The JKR GP runs above take their box from `jkr_ff`; the paper's GP cases as \
          written (`cases/paper/jkr_gp1.toml`, `jkr_gp2.toml`: 0.4745 mm) are the same-volume reading's.\n";
    s
}
