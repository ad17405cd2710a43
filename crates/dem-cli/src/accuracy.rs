//! `dem study accuracy CASE`: what each knob that trades accuracy for speed costs. For every
//! knob value (and several seeds) the case is run and analysed; the error is measured against
//! the knob's most accurate setting, seed by seed, and set beside the seed-to-seed spread of
//! that reference: an error within the spread is reported as such, not ranked. The runs are
//! made by the job runner ([`crate::jobs`]: parallel local jobs, or a Dask cluster with
//! `--scheduler`), then read back from their result files.

use crate::CliError;
use crate::jobs::{Backend, CaseOf, Job, Runner};
use dem_core::analysis::AnalysisReport;
use dem_core::case::{load_case_file, load_case_str};
use serde::Serialize;
use std::path::Path;

/// A knob: its name, its settings (the first is the reference, the most accurate) and what
/// a setting means. Numeric knobs use their value as label; `law` and `protocol` are
/// categorical (their value is the setting's index).
struct Knob {
    name: &'static str,
    settings: Vec<(f64, String)>,
    unit: &'static str,
}

impl Knob {
    fn numeric(name: &'static str, values: &[f64], unit: &'static str) -> Knob {
        Knob { name, settings: values.iter().map(|&v| (v, format!("{v}"))).collect(), unit }
    }
    fn categorical(name: &'static str, labels: &[&str], unit: &'static str) -> Knob {
        Knob { name, settings: labels.iter().enumerate().map(|(i, l)| (i as f64, l.to_string())).collect(), unit }
    }
}

/// The laws of the `law` knob, reference first: Hertz-Mindlin, and the linear spring as its
/// cheap stand-in; for a case with a surface energy, JKR is the reference and the two
/// non-adhesive laws show what leaving adhesion out costs and saves.
const LAWS: [&str; 2] = ["hertz", "linear"];
const ADHESIVE_LAWS: [&str; 3] = ["jkr", "hertz", "linear"];
/// The protocols of the `protocol` knob, for a free-fall case: FF is the reference; GP1
/// and GP2 grow in the box FF of the same seed ended in.
const PROTOCOLS: [&str; 3] = ["ff", "gp1", "gp2"];
/// Overlap per particle from which the `squeeze` knob calls the bed squeezed (the fast JKR
/// presets' setting).
const SQUEEZED_FROM: f64 = 2e-3;
/// Growth time constant of the GP settings of the `protocol` knob, s.
const PROTOCOL_GROWTH_T: f64 = 2e-3;

fn knobs(names: &[String], gp: bool, adhesive: bool) -> Result<Vec<Knob>, CliError> {
    let mut out = Vec::new();
    for n in names {
        out.push(match n.as_str() {
            "dt" => Knob::numeric("dt", &[0.05, 0.1, 0.235, 0.35, 0.5, 0.7], "x Rayleigh step"),
            "growth" if gp => Knob::numeric("growth", &[16e-3, 8e-3, 4e-3, 2e-3, 1e-3], "s (T)"),
            "growth" => continue,
            // Larger seeds start nearer their size: fewer growth steps when dt follows the size.
            "seed_size" if gp => Knob::numeric("seed_size", &[0.01, 0.05, 0.2], "xi (seed / final radius)"),
            "growth_step" if gp => Knob::categorical("growth_step", &["adaptive", "fixed"], "dt while growing"),
            "seed_size" | "growth_step" => continue,
            // The paper's growth k times faster: T / k, and for GP1 gravity x k^2 while growing.
            "time_scale" if gp => Knob::numeric("time_scale", &[1.0, 2.0, 4.0, 8.0, 16.0], "k (T / k, gravity x k^2)"),
            "time_scale" => continue,
            // Eq 12 k times faster once the box squeezes the bed (1: not retimed).
            "squeeze" if gp => Knob::numeric("squeeze", &[1.0, 2.0, 4.0, 8.0, 16.0], "k (T / k once squeezed)"),
            "squeeze" => continue,
            "step_policy" => Knob::categorical(
                "step_policy",
                &["fixed", "contacts_20", "contacts_10", "contacts_6"],
                "the case's step, or the contacts' (N steps a collision, at most 0.94 Rayleigh)",
            ),
            "rest" => Knob::numeric("rest", &[5e-3, 2e-2, 5e-2], "m/s (largest speed at rest)"),
            "stiffness" => Knob::numeric("stiffness", &[1.0, 0.1, 0.01], "x E (dt follows)"),
            "skin" => Knob::numeric("skin", &[0.5, 0.3, 0.1, 0.05], "x d"),
            // Not an accuracy trade but a physics one: what rolling resistance changes, against
            // the paper's laws without it.
            "rolling" => Knob::numeric(
                "rolling",
                &[0.0, 0.05, 0.1, 0.2],
                "mu_r of particles and walls (0: none; the case's model, else EPSD2)",
            ),
            "law" => Knob::categorical("law", if adhesive { &ADHESIVE_LAWS[..] } else { &LAWS[..] }, "contact law"),
            "protocol" if !gp => Knob::categorical("protocol", &PROTOCOLS, "protocol"),
            "protocol" => {
                return Err(CliError::input(
                    "--knobs protocol: give the free-fall case (FF is the reference the GP runs are measured against)",
                ));
            }
            other => {
                return Err(CliError::input(format!(
                    "--knobs: unknown knob {other:?} (dt, growth, seed_size, growth_step, time_scale, squeeze, \
                     step_policy, rest, stiffness, skin, rolling, law, protocol)"
                )));
            }
        });
    }
    Ok(out)
}

/// The case text with one knob set (fields removed or replaced in the TOML table).
/// `reference_result` is the reference run's result file of the same seed (the protocol
/// knob's GP settings take their box height from it).
fn with_knob(
    text: &str,
    knob: &str,
    (v, label): (f64, &str),
    seed: u64,
    e0: f64,
    reference_result: &Path,
) -> Result<String, CliError> {
    let mut t: toml::Table = text.parse().map_err(|e| CliError::input(format!("case: {e}")))?;
    let sub = |t: &mut toml::Table, k: &str| -> toml::Table {
        t.remove(k).and_then(|v| v.as_table().cloned()).unwrap_or_default()
    };
    let set = |t: &mut toml::Table, table: &str, key: &str, val: toml::Value, drop: &[&str]| {
        let mut s = sub(t, table);
        for d in drop {
            s.remove(*d);
        }
        s.insert(key.into(), val);
        t.insert(table.into(), toml::Value::Table(s));
    };
    match knob {
        "dt" => set(&mut t, "time", "rayleigh_fraction", v.into(), &["step"]),
        "growth" => set(&mut t, "protocol", "growth_time_constant", v.into(), &[]),
        "seed_size" => set(&mut t, "protocol", "xi", v.into(), &[]),
        "growth_step" => set(&mut t, "protocol", "adaptive_step", (label == "adaptive").into(), &[]),
        "time_scale" => {
            let p = t.get("protocol").and_then(|p| p.as_table()).cloned().unwrap_or_default();
            let t0 = p.get("growth_time_constant").and_then(|x| x.as_float()).ok_or_else(|| {
                CliError::input("--knobs time_scale: the case needs protocol.growth_time_constant (eq 12)")
            })?;
            set(&mut t, "protocol", "growth_time_constant", (t0 / v).into(), &[]);
            if p.get("gravity_during_growth").and_then(|x| x.as_bool()).unwrap_or(true) {
                let g0 = p.get("growth_gravity_scale").and_then(|x| x.as_float()).unwrap_or(1.0);
                set(&mut t, "protocol", "growth_gravity_scale", (g0 * v * v).into(), &[]);
            }
        }
        "squeeze" => {
            // The case's own retimes give way to this one.
            let mut p = sub(&mut t, "protocol");
            let t0 = p.get("growth_time_constant").and_then(|x| x.as_float()).ok_or_else(|| {
                CliError::input("--knobs squeeze: the case needs protocol.growth_time_constant (eq 12)")
            })?;
            p.remove("growth_retimes");
            if v != 1.0 {
                let mut r = toml::Table::new();
                r.insert("from_overlap".into(), SQUEEZED_FROM.into());
                r.insert("time_constant".into(), (t0 / v).into());
                p.insert("growth_retimes".into(), toml::Value::Array(vec![toml::Value::Table(r)]));
            }
            t.insert("protocol".into(), toml::Value::Table(p));
        }
        "step_policy" => {
            if let Some(n) = label.strip_prefix("contacts_") {
                let n: f64 = n.parse().map_err(|_| CliError::failure(format!("step_policy label {label}")))?;
                set(&mut t, "time", "policy", "contacts".into(), &[]);
                set(&mut t, "time", "rayleigh_fraction", 0.94.into(), &["step"]);
                set(&mut t, "time", "steps_per_collision", n.into(), &[]);
                if t.get("protocol").and_then(|p| p.get("kind")).and_then(|k| k.as_str()) == Some("grow_in_place") {
                    set(&mut t, "protocol", "adaptive_step", false.into(), &[]);
                }
            }
        }
        "rest" => {
            let mut p = sub(&mut t, "protocol");
            let mut q = p.remove("quiescence").and_then(|q| q.as_table().cloned()).unwrap_or_default();
            q.insert("max_speed".into(), v.into());
            p.insert("quiescence".into(), toml::Value::Table(q));
            t.insert("protocol".into(), toml::Value::Table(p));
        }
        "stiffness" => {
            set(&mut t, "material", "youngs_modulus", (e0 * v).into(), &[]);
            // Keep the case's dt as a fraction of the (now larger) Rayleigh step.
            let frac = t.get("time").and_then(|x| x.get("rayleigh_fraction")).and_then(|x| x.as_float());
            if frac.is_none() {
                set(&mut t, "time", "rayleigh_fraction", 0.235.into(), &["step"]);
            }
        }
        "skin" => set(&mut t, "neighbor", "skin_factor", v.into(), &["skin"]),
        "rolling" => {
            // One coefficient for particles and walls: the faces' own are dropped.
            let mut c = sub(&mut t, "container");
            if let Some(faces) = c.get_mut("faces").and_then(|f| f.as_table_mut()) {
                for (_, face) in faces.iter_mut() {
                    if let Some(face) = face.as_table_mut() {
                        face.remove("rolling_friction");
                    }
                }
            }
            c.remove("wall_rolling_friction");
            t.insert("container".into(), toml::Value::Table(c));
            if v > 0.0 {
                let model = t.get("contact").and_then(|c| c.get("rolling")).and_then(|r| r.as_str());
                let model = model.filter(|&m| m != "none").unwrap_or("epsd2").to_string();
                set(&mut t, "contact", "rolling", model.into(), &[]);
                set(&mut t, "material", "rolling_friction", v.into(), &[]);
                set(&mut t, "container", "wall_rolling_friction", v.into(), &[]);
            } else {
                set(&mut t, "contact", "rolling", "none".into(), &[]);
                let mut m = sub(&mut t, "material");
                m.remove("rolling_friction");
                t.insert("material".into(), toml::Value::Table(m));
            }
        }
        "law" => set(&mut t, "contact", "law", label.into(), &[]),
        "protocol" if label != "ff" => {
            let p = sub(&mut t, "protocol");
            let mut g = toml::Table::new();
            g.insert("kind".into(), "grow_in_place".into());
            if let Some(t_end) = p.get("t_end") {
                g.insert("t_end".into(), t_end.clone());
            }
            g.insert("xi".into(), 0.01.into());
            g.insert("growth_time_constant".into(), PROTOCOL_GROWTH_T.into());
            g.insert("gravity_during_growth".into(), (label == "gp1").into());
            g.insert("adaptive_step".into(), true.into());
            t.insert("protocol".into(), toml::Value::Table(g));
            let abs = std::path::absolute(reference_result).map_err(|e| CliError::failure(e.to_string()))?;
            set(&mut t, "container", "height_from", abs.display().to_string().into(), &[]);
        }
        _ => {}
    }
    t.insert("seed".into(), (seed as i64).into());
    toml::to_string(&t).map_err(|e| CliError::failure(e.to_string()))
}

#[derive(Clone, Serialize)]
struct Point {
    knob: String,
    value: f64,
    label: String,
    seed: u64,
    wall_seconds: f64,
    particle_steps_per_s: f64,
    porosity: f64,
    cn_mean: f64,
    #[serde(skip)]
    cells: Vec<f64>,
    #[serde(skip)]
    rdf: Vec<f64>,
}

#[derive(Serialize)]
struct Row {
    knob: String,
    value: f64,
    label: String,
    unit: String,
    /// Mean over the seeds, and the fastest and slowest seed (a run slowed by a busy machine
    /// shows as a wide range).
    wall_seconds: f64,
    wall_seconds_min: f64,
    wall_seconds_max: f64,
    particle_steps_per_s: f64,
    err_porosity: f64,
    err_cn: f64,
    err_cells_rms: f64,
    err_rdf_l2: f64,
    within_seed_spread: bool,
}

/// Error-versus-time plots, one per knob (Pareto front marked), drawn with matplotlib when a
/// Python with it is found ([`crate::python`]).
fn plots(out: &Path) -> String {
    const SCRIPT: &str = r#"
import sys, json, matplotlib
matplotlib.use("Agg")
from matplotlib.figure import Figure
out = sys.argv[1]
rows = json.load(open(f"{out}/accuracy.json"))
for knob in sorted({r["knob"] for r in rows}):
    rs = [r for r in rows if r["knob"] == knob]
    front = [r for r in rs if not any(o["wall_seconds"] < r["wall_seconds"] and o["err_cn"] < r["err_cn"] for o in rs)]
    fig = Figure(figsize=(6, 4), dpi=100)
    ax = fig.add_subplot()
    ax.scatter([r["wall_seconds"] for r in rs], [r["err_cn"] for r in rs], label="settings")
    f = sorted(front, key=lambda r: r["wall_seconds"])
    ax.plot([r["wall_seconds"] for r in f], [r["err_cn"] for r in f], "r-", label="Pareto front")
    for r in rs:
        ax.annotate(r["label"], (r["wall_seconds"], r["err_cn"]))
    ax.set_xlabel("wall time per run (s)"); ax.set_ylabel("error in mean CN"); ax.set_title(f"{knob} ({rs[0]['unit']})")
    ax.legend(); fig.tight_layout(); fig.savefig(f"{out}/error_vs_time_{knob}.png")
"#;
    if crate::python::run_script(SCRIPT, &[out.display().to_string()]) {
        return "\n## Plots\n\nError versus time per knob, Pareto front in red: `error_vs_time_<knob>.png`.\n".into();
    }
    "\n## Plots\n\nNot drawn: no Python with matplotlib was found (`pip install matplotlib`; the runs are kept).\n"
        .into()
}

fn rms(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()).max(1);
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / n as f64).sqrt()
}

/// The sweep's point of one run: its knob setting and seed, and what its result file holds.
fn read_point(h5: &Path, knob: &str, (value, label): (f64, &str), seed: u64) -> Result<Point, String> {
    let f = dem_core::io::ResultFile::open(h5).map_err(|e| e.to_string())?;
    let stages = f.stages().map_err(|e| e.to_string())?;
    let a: AnalysisReport = serde_json::from_str(&f.analysis_json().map_err(|e| e.to_string())?.unwrap_or_default())
        .map_err(|e| format!("{}: no analysis ({e})", h5.display()))?;
    let fin = f.final_state().map_err(|e| e.to_string())?.ok_or("no final state")?;
    let wall: f64 = stages.iter().map(|x| x.wall_seconds).sum();
    Ok(Point {
        knob: knob.to_string(),
        value,
        label: label.to_string(),
        seed,
        wall_seconds: wall,
        particle_steps_per_s: fin.positions.len() as f64 * fin.step as f64 / wall.max(1e-9),
        porosity: a.porosity_cells_mean,
        cn_mean: a.cn_mean,
        cells: a.porosity_cells.iter().flatten().flatten().copied().collect(),
        rdf: a.rdf_g.clone(),
    })
}

/// What `dem study accuracy` was asked.
pub struct AccuracyArgs<'a> {
    /// The case.
    pub case: &'a Path,
    /// Output folder.
    pub out: &'a Path,
    /// Knobs to sweep.
    pub knobs: &'a [String],
    /// Seeds per point.
    pub seeds: u64,
    /// Runs at once (locally).
    pub jobs: usize,
    /// Overrides of the case.
    pub overrides: &'a [String],
    /// A Dask scheduler to send the runs to, instead of running them here.
    pub scheduler: Option<&'a str>,
}

pub fn study_accuracy(args: &AccuracyArgs) -> Result<(), CliError> {
    let AccuracyArgs { case, out, knobs: knob_names, seeds, jobs, overrides: extra, scheduler } = *args;
    if seeds < 2 {
        return Err(CliError::input("--seeds: at least 2 (the seed spread is the yardstick)"));
    }
    let lc = load_case_file(case, extra)?;
    let gp = matches!(lc.case.protocol, dem_core::case::ProtocolSpec::GrowInPlace { .. });
    let e0 = lc.case.material.youngs_modulus;
    let knobs = knobs(knob_names, gp, lc.case.material.surface_energy > 0.0)?;
    std::fs::create_dir_all(out).map_err(|e| CliError::failure(format!("{}: {e}", out.display())))?;
    // Every (knob, setting, seed) run, checked before any runs (except those whose box
    // comes from a reference run not yet made). References run first: the protocol knob's
    // GP runs read their box from them.
    // Categorical settings are named by label, numeric ones by value.
    let name = |knob: &str, (v, label): (f64, &str), s: u64| {
        let stem = if knob == "protocol" || knob == "law" { label.to_string() } else { format!("{v:e}") };
        format!("{knob}_{stem}_s{s}")
    };
    let mut phases: [Vec<Job>; 2] = [Vec::new(), Vec::new()];
    let mut runs = Vec::new();
    for k in &knobs {
        for (idx, (v, label)) in k.settings.iter().enumerate() {
            for s in 1..=seeds {
                let reference = out.join(format!("{}.h5", name(k.name, (k.settings[0].0, &k.settings[0].1), s)));
                let text = with_knob(&lc.text, k.name, (*v, label), s, e0, &reference)?;
                if idx == 0 || k.name != "protocol" {
                    load_case_str(&text, &[], &format!("{} ({}={label})", case.display(), k.name), lc.dir.clone())?;
                }
                let job = Job {
                    name: name(k.name, (*v, label), s),
                    label: format!("{}={label} seed {s}", k.name),
                    case: CaseOf::Text { text, source: k.name.to_string(), dir: lc.dir.clone() },
                };
                runs.push((k.name, *v, label.clone(), s, job.result(out)));
                phases[usize::from(idx > 0)].push(job);
            }
        }
    }
    let runner = Runner::new(match scheduler {
        Some(s) => Backend::Dask { scheduler: s.to_string() },
        None => Backend::Local { jobs },
    });
    let mut errors = Vec::new();
    for batch in &phases {
        errors.extend(runner.run(out, batch)?);
    }
    let mut points = Vec::new();
    if errors.is_empty() {
        for (knob, v, label, s, h5) in &runs {
            match read_point(h5, knob, (*v, label), *s) {
                Ok(p) => points.push(p),
                Err(e) => errors.push(format!("{knob}={label} seed {s}: {e}")),
            }
        }
    }
    if !errors.is_empty() {
        return Err(CliError::failure(format!(
            "the sweep is incomplete (finished runs are kept):\n  {}",
            errors.join("\n  ")
        )));
    }
    let mut rows = Vec::new();
    let mut report = format!("# What accuracy costs in time: {}\n\n", case.display());
    report += &format!(
        "{seeds} seeds per point. Errors are against each knob's most accurate setting (its first value), seed by seed, averaged over seeds; the seed spread is the mean absolute difference between seeds at that reference.\n\n"
    );
    for k in &knobs {
        let at = |v: f64, s: u64| points.iter().find(|p| p.knob == k.name && p.value == v && p.seed == s);
        let reference = k.settings[0].0;
        // Seed spread at the reference: mean over seed pairs of the metric differences.
        let mut spread = [0.0f64; 4];
        let mut pairs = 0.0;
        for a in 1..=seeds {
            for b in a + 1..=seeds {
                let (pa, pb) = (at(reference, a).unwrap(), at(reference, b).unwrap());
                spread[0] += (pa.porosity - pb.porosity).abs();
                spread[1] += (pa.cn_mean - pb.cn_mean).abs();
                spread[2] += rms(&pa.cells, &pb.cells);
                spread[3] += rms(&pa.rdf, &pb.rdf);
                pairs += 1.0;
            }
        }
        spread.iter_mut().for_each(|x| *x /= pairs);
        report += &format!(
            "## {} ({})\n\nReference {} ({}); seed spread: porosity {:.2e}, CN {:.3}, cell-porosity RMS {:.3e}, RDF L2 {:.3}.\n\n",
            k.name, k.unit, k.settings[0].1, k.unit, spread[0], spread[1], spread[2], spread[3]
        );
        report += "| value | wall s (seeds' range) | particle-steps/s | err porosity | err CN | cells RMS | RDF L2 | verdict |\n|---|---|---|---|---|---|---|---|\n";
        let mut krows = Vec::new();
        for (v, label) in &k.settings {
            let v = *v;
            let mut e = [0.0f64; 4];
            let (mut wall, mut rate) = (0.0, 0.0);
            let (mut fastest_seed, mut slowest_seed) = (f64::INFINITY, 0.0f64);
            for s in 1..=seeds {
                let (p, r) = (at(v, s).unwrap(), at(reference, s).unwrap());
                e[0] += (p.porosity - r.porosity).abs();
                e[1] += (p.cn_mean - r.cn_mean).abs();
                e[2] += rms(&p.cells, &r.cells);
                e[3] += rms(&p.rdf, &r.rdf);
                wall += p.wall_seconds;
                fastest_seed = fastest_seed.min(p.wall_seconds);
                slowest_seed = slowest_seed.max(p.wall_seconds);
                rate += p.particle_steps_per_s;
            }
            let f = seeds as f64;
            e.iter_mut().for_each(|x| *x /= f);
            let within = v != reference && e[1] <= spread[1] && e[2] <= spread[2] && e[3] <= spread[3];
            let verdict = if v == reference {
                "reference".to_string()
            } else if within {
                "within seed spread".into()
            } else {
                "beyond seed spread".into()
            };
            report += &format!(
                "| {label} | {:.2} ({fastest_seed:.1}-{slowest_seed:.1}) | {:.3e} | {:.2e} | {:.3} | {:.3e} | {:.3} | {verdict} |\n",
                wall / f,
                rate / f,
                e[0],
                e[1],
                e[2],
                e[3]
            );
            krows.push(Row {
                knob: k.name.into(),
                value: v,
                label: label.clone(),
                unit: k.unit.into(),
                wall_seconds: wall / f,
                wall_seconds_min: fastest_seed,
                wall_seconds_max: slowest_seed,
                particle_steps_per_s: rate / f,
                err_porosity: e[0],
                err_cn: e[1],
                err_cells_rms: e[2],
                err_rdf_l2: e[3],
                within_seed_spread: within,
            });
        }
        // Pareto front on (wall time, CN error): no other point is both faster and more accurate.
        let front: Vec<String> = krows
            .iter()
            .filter(|r| !krows.iter().any(|o| o.wall_seconds < r.wall_seconds && o.err_cn < r.err_cn))
            .map(|r| r.label.clone())
            .collect();
        let fastest = krows.iter().min_by(|a, b| a.wall_seconds.total_cmp(&b.wall_seconds)).unwrap();
        let ref_row = &krows[0];
        report += &format!(
            "\nPareto front (time vs CN error): {}. The fastest setting, {} ({}), takes {:.2}x the reference's time with a CN error of {:.3} ({}).\n\n",
            front.join(", "),
            fastest.label,
            k.unit,
            fastest.wall_seconds / ref_row.wall_seconds,
            fastest.err_cn,
            if fastest.within_seed_spread || fastest.value == ref_row.value {
                "within the seed spread: not distinguishable from the reference"
            } else {
                "beyond the seed spread"
            }
        );
        rows.extend(krows);
    }
    std::fs::write(
        out.join("accuracy.json"),
        serde_json::to_string_pretty(&rows).map_err(|e| CliError::failure(e.to_string()))?,
    )
    .map_err(|e| CliError::failure(e.to_string()))?;
    report += &plots(out);
    std::fs::write(out.join("report.md"), &report).map_err(|e| CliError::failure(e.to_string()))?;
    println!("{report}");
    println!("written: {}, {}", out.join("report.md").display(), out.join("accuracy.json").display());
    Ok(())
}
