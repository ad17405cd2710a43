//! `dem fingerprint`: the fingerprint of packings, and whether they are the same packing as a
//! set of references (each metric within or beyond the references' seed-to-seed spread).

use crate::CliError;
use dem_core::analysis::{
    Comparison, Fingerprint, FingerprintInputs, Packing, RestOptions, compare, fingerprint, self_check,
};
use dem_core::case::load_case_file;
use dem_core::io::{PackingFile, read_packing};
use dem_core::material::Material;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// What the command was asked.
pub struct Args {
    /// Packings to fingerprint (and compare).
    pub packings: Vec<PathBuf>,
    /// Reference packings (files or folders of them).
    pub references: Vec<PathBuf>,
    /// Two-sided confidence of the bounds.
    pub confidence: f64,
    /// Material of dumps that carry none: a case file or a result file.
    pub material_from: Option<PathBuf>,
    /// Largest unbalanced-force ratio of a bed called at rest.
    pub at_rest: f64,
    /// One JSON object.
    pub json: bool,
}

/// A file's fingerprint, with the file and when the state was taken.
#[derive(Serialize)]
pub(crate) struct Named {
    pub(crate) path: String,
    pub(crate) time: Option<f64>,
    pub(crate) fingerprint: Fingerprint,
}

/// Folders stand for the result files and dumps in them (sorted by name).
pub(crate) fn expand(paths: &[PathBuf]) -> Result<Vec<PathBuf>, CliError> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| CliError::input(format!("{}: cannot list the folder: {e}", p.display())))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "h5" || x == "dump"))
                .collect();
            if found.is_empty() {
                return Err(CliError::input(format!("{}: no .h5 result or .dump file in this folder", p.display())));
            }
            found.sort();
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

fn material_of(path: &Path) -> Result<Material, CliError> {
    if path.extension().is_some_and(|x| x == "toml") {
        return Ok(load_case_file(path, &[])?.case.material);
    }
    read_packing(path)
        .map_err(|e| CliError::input(e.to_string()))?
        .material
        .ok_or_else(|| CliError::input(format!("--material-from {}: the file records no material", path.display())))
}

pub(crate) fn fingerprint_of(path: &Path, fallback: Option<&Material>) -> Result<Named, CliError> {
    let pf: PackingFile = read_packing(path).map_err(|e| CliError::input(e.to_string()))?;
    let m = pf.material.as_ref().or(fallback).ok_or_else(|| {
        CliError::input(format!(
            "{}: a dump records no material; give --material-from CASE.toml (or a result file of the same material)",
            path.display()
        ))
    })?;
    let packing = Packing::new(&pf.positions, &pf.radii, pf.bounds)
        .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    let inputs = FingerprintInputs {
        net_force: pf.net_force.as_deref(),
        velocities: pf.velocities.as_deref(),
        rest: RestOptions { youngs_modulus: m.youngs_modulus, poisson_ratio: m.poisson_ratio, rattler_below: 4 },
    };
    let fingerprint =
        fingerprint(&packing, &inputs).map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    Ok(Named { path: path.display().to_string(), time: pf.time, fingerprint })
}

fn short(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&v.abs()) {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

fn rest_line(n: &Named, at_rest: f64) -> String {
    let r = &n.fingerprint.rest;
    let ufr = r.unbalanced_force_ratio.map_or("n/a (no forces in the file)".into(), |u| {
        format!("{} ({})", short(u), if u <= at_rest { "at rest" } else { "NOT at rest" })
    });
    let speed = r.max_speed.map_or("n/a".into(), short);
    format!("unbalanced-force ratio {ufr}, largest speed {speed} m/s, rattlers {:.2}%", 100.0 * r.rattler_fraction)
}

fn print_fingerprints(all: &[Named]) {
    let Some(first) = all.first() else { return };
    print!("{:<46}", "metric");
    for (k, _) in all.iter().enumerate() {
        print!(" {:>11}", format!("#{}", k + 1));
    }
    println!();
    for (i, m) in first.fingerprint.metrics.iter().enumerate() {
        print!("{:<46}", m.label);
        for n in all {
            print!(" {:>11}", short(n.fingerprint.metrics[i].value));
        }
        println!();
    }
}

fn print_comparison(c: &Comparison) {
    println!(
        "{:<46} {:>11} {:>11} {:>11} {:>11} {:>11}  verdict",
        "metric", "packing", "ref mean", "ref spread", "distance", "bound"
    );
    for r in &c.rows {
        println!(
            "{:<46} {:>11} {:>11} {:>11} {:>11} {:>11}  {}",
            r.label,
            short(r.candidate_mean),
            short(r.reference_mean),
            short(r.reference_spread),
            short(r.distance),
            short(r.bound),
            if r.within { "within" } else { "BEYOND" }
        );
    }
}

pub fn fingerprint_command(a: &Args) -> Result<(), CliError> {
    if !(a.at_rest > 0.0 && a.at_rest.is_finite()) {
        return Err(CliError::input(format!("--at-rest: must be a positive number, got {}", a.at_rest)));
    }
    let fallback = a.material_from.as_deref().map(material_of).transpose()?;
    let packings: Vec<Named> =
        expand(&a.packings)?.iter().map(|p| fingerprint_of(p, fallback.as_ref())).collect::<Result<_, _>>()?;
    let references: Vec<Named> =
        expand(&a.references)?.iter().map(|p| fingerprint_of(p, fallback.as_ref())).collect::<Result<_, _>>()?;
    let fps = |v: &[Named]| v.iter().map(|n| n.fingerprint.clone()).collect::<Vec<_>>();
    let err = |e: dem_core::analysis::AnalysisError| CliError::input(e.to_string());
    let comparison = if references.is_empty() {
        None
    } else {
        Some(compare(&fps(&packings), &fps(&references), a.confidence).map_err(err)?)
    };
    let each: Vec<Comparison> = if references.is_empty() || packings.len() < 2 {
        Vec::new()
    } else {
        packings
            .iter()
            .map(|p| compare(std::slice::from_ref(&p.fingerprint), &fps(&references), a.confidence))
            .collect::<Result<_, _>>()
            .map_err(err)?
    };
    let selfc =
        if references.len() >= 3 { Some(self_check(&fps(&references), a.confidence).map_err(err)?) } else { None };
    if a.json {
        #[derive(Serialize)]
        struct Out<'a> {
            packings: &'a [Named],
            references: &'a [Named],
            comparison: Option<&'a Comparison>,
            each_packing: &'a [Comparison],
            reference_self_check: Option<&'a Vec<Vec<String>>>,
            at_rest_threshold: f64,
        }
        let out = Out {
            packings: &packings,
            references: &references,
            comparison: comparison.as_ref(),
            each_packing: &each,
            reference_self_check: selfc.as_ref(),
            at_rest_threshold: a.at_rest,
        };
        println!("{}", serde_json::to_string_pretty(&out).map_err(|e| CliError::failure(e.to_string()))?);
        return Ok(());
    }
    for (k, n) in packings.iter().enumerate() {
        println!("#{} {}{}", k + 1, n.path, n.time.map_or(String::new(), |t| format!(" (t = {t:.4e} s)")));
        println!("   {}", rest_line(n, a.at_rest));
    }
    let Some(c) = comparison else {
        print_fingerprints(&packings);
        return Ok(());
    };
    println!("references ({}):", references.len());
    for n in &references {
        println!("   {}: {}", n.path, rest_line(n, a.at_rest));
    }
    println!();
    let how = if c.n_candidates == 1 {
        "prediction interval of one more reference packing".to_string()
    } else {
        format!("two-sample t test of the {} packings' mean", c.n_candidates)
    };
    println!("bounds: {:.0}% {how}; a bound is never below the metric's resolution", 100.0 * c.confidence);
    print_comparison(&c);
    let beyond: Vec<&str> = c.beyond().map(|r| r.key.as_str()).collect();
    let rest_ok = packings.iter().all(|n| n.fingerprint.rest.unbalanced_force_ratio.is_some_and(|u| u <= a.at_rest));
    println!();
    if beyond.is_empty() {
        println!("verdict: the same packing ({} of {} metrics within)", c.rows.len(), c.rows.len());
    } else {
        println!(
            "verdict: beyond the references on {} of {} metrics: {}",
            beyond.len(),
            c.rows.len(),
            beyond.join(", ")
        );
    }
    let family: Vec<&str> = c.beyond_family().map(|r| r.key.as_str()).collect();
    println!(
        "family-wise (Holm over the {} metrics, {:.0}%): {}",
        c.rows.len(),
        100.0 * c.confidence,
        if family.is_empty() { "the same packing".to_string() } else { format!("beyond on {}", family.join(", ")) }
    );
    println!(
        "at rest (unbalanced-force ratio <= {}): {}",
        short(a.at_rest),
        if rest_ok { "yes, every packing" } else { "NO (see above)" }
    );
    for (k, e) in each.iter().enumerate() {
        let b: Vec<&str> = e.beyond().map(|r| r.key.as_str()).collect();
        let f = e.beyond_family().count();
        println!(
            "  #{} alone: {} beyond{}, {f} family-wise",
            k + 1,
            b.len(),
            if b.is_empty() { String::new() } else { format!(" ({})", b.join(", ")) }
        );
    }
    if let Some(s) = selfc {
        let counts: Vec<String> = s
            .iter()
            .map(|b| if b.is_empty() { "0".into() } else { format!("{} ({})", b.len(), b.join(", ")) })
            .collect();
        println!("self-check, each reference against the others: {} beyond", counts.join("; "));
    }
    Ok(())
}
