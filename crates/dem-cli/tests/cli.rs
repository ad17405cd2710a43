//! The `dem` binary as a user meets it: exit codes, messages, files written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn dem(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dem")).args(args).current_dir(root()).output().expect("dem runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-cli-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn paper_cases_pass_check_at_the_papers_time_step() {
    for law in ["linear", "hertz", "jkr"] {
        for p in ["ff", "gp1", "gp2"] {
            let case = format!("cases/paper/{law}_{p}.toml");
            let out = dem(&["check", &case, "--json"]);
            assert!(out.status.success(), "{case}: {}", String::from_utf8_lossy(&out.stderr));
            let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            assert_eq!(v["n_particles"], 5000, "{case}");
            assert!((v["dt"].as_f64().unwrap() - 1e-8).abs() < 1e-20, "{case}");
            let f = v["dt_fraction"].as_f64().unwrap();
            assert!((f - 0.235).abs() < 0.001, "{case}: dt / Rayleigh = {f}");
            for key in ["rayleigh_dt", "effects", "contact_duration", "expected_steps", "particle_mass"] {
                assert!(!v[key].is_null(), "{case}: no {key}");
            }
        }
    }
}

#[test]
fn bad_cases_exit_2_with_a_message_and_no_panic() {
    let dir = root().join("cases/bad");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let out = dem(&["check", path.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {err}", path.display());
        assert!(err.starts_with("error: "), "{}: {err}", path.display());
        assert!(!err.contains("panicked") && !err.contains("backtrace"), "{err}");
        let expected = std::fs::read_to_string(path.with_extension("expected")).unwrap();
        assert!(err.contains(expected.trim()), "{}: {err}", path.display());
        n += 1;
    }
    assert!(n >= 20);
}

#[test]
fn bad_arguments_exit_2() {
    let out = dem(&["check", "cases/quick/hertz_ff.toml", "--set", "particles.count=-3"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("particles.count"));
    let out = dem(&["check", "no/such/case.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read the case file"));
    let out = dem(&["analyze", "cases/quick/hertz_ff.toml"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    let out = dem(&["frobnicate"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn run_writes_a_result_that_analyze_reads() {
    let d = tmp("run");
    let h5 = d.join("gp.h5");
    let out = dem(&[
        "run",
        "cases/quick/hertz_gp1.toml",
        "-o",
        h5.to_str().unwrap(),
        "--quiet",
        "--threads",
        "1",
        "--set",
        "protocol.t_end=0.002",
        "--set",
        "particles.count=80",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("porosity") && stdout.contains("coordination"), "{stdout}");
    assert!(h5.exists() && h5.with_extension("xdmf").exists());
    assert!(!d.join("gp.h5.partial").exists());
    let out = dem(&["analyze", h5.to_str().unwrap(), "--json", "--grid", "5,5,7"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["n_particles", "porosity", "porosity_cells", "cn_mean", "cn_std", "rdf_r", "rdf_g", "rdf_peaks"] {
        assert!(!v[key].is_null(), "no {key}");
    }
    assert_eq!(v["n_particles"], 80);
    assert_eq!(v["porosity_cells"].as_array().unwrap().len(), 5);
    assert_eq!(v["porosity_cells"][0][0].as_array().unwrap().len(), 7);
    let out = dem(&["analyze", h5.to_str().unwrap(), "--grid", "5,x,7"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn a_one_particle_case_finishes_with_its_rdf_reported_absent() {
    let d = tmp("one");
    let h5 = d.join("one.h5");
    let out = dem(&["run", "cases/impact/normal_wall.toml", "-o", h5.to_str().unwrap(), "--threads", "1"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("RDF absent") && stdout.contains("absent: rdf: needs two particles"), "{stdout}");
    assert!(h5.exists() && !d.join("one.h5.partial").exists());
    let out = dem(&["analyze", h5.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["n_particles"], 1);
    assert_eq!(v["rdf_g"].as_array().map(Vec::len), Some(0));
    assert_eq!(v["absent"].as_array().map(Vec::len), Some(1));
    assert!(v["porosity"].as_f64().unwrap() > 0.999);
}

#[cfg(unix)]
#[test]
fn sigint_stops_the_run_with_130_and_keeps_the_partial_file() {
    let d = tmp("sigint");
    let h5 = d.join("x.h5");
    let child = Command::new(env!("CARGO_BIN_EXE_dem"))
        .args(["run", "cases/quick/jkr_ff.toml", "--quiet", "--threads", "1", "-o", h5.to_str().unwrap()])
        .current_dir(root())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the run has started writing (the partial file exists), then interrupt.
    let partial = d.join("x.h5.partial");
    for _ in 0..200 {
        if partial.exists() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    let pid = child.id().to_string();
    assert!(Command::new("kill").args(["-INT", &pid]).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted at step") && err.contains(".partial"), "{err}");
    assert!(partial.exists() && !h5.exists());
    // What was written is readable.
    let out = dem(&["analyze", partial.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "no final state yet: refused cleanly");
    assert!(String::from_utf8_lossy(&out.stderr).contains("no final state"));
}

#[cfg(unix)]
#[test]
fn interrupted_then_resumed_run_equals_a_straight_run() {
    use dem_core::io::ResultFile;
    let d = tmp("resume");
    let (straight, cut) = (d.join("straight.h5"), d.join("cut.h5"));
    let args = |out: &Path| {
        vec![
            "run".to_string(),
            "cases/quick/hertz_ff.toml".into(),
            "--quiet".into(),
            "--threads".into(),
            "1".into(),
            "-o".into(),
            out.to_str().unwrap().into(),
            "--set".into(),
            "output.checkpoint_interval=0.002".into(),
            "--set".into(),
            "particles.count=120".into(),
        ]
    };
    let out = Command::new(env!("CARGO_BIN_EXE_dem")).args(args(&straight)).current_dir(root()).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let child = Command::new(env!("CARGO_BIN_EXE_dem"))
        .args(args(&cut))
        .current_dir(root())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let cp = d.join("cut.h5.checkpoint");
    // Interrupt once the first periodic checkpoint exists (the run is under way).
    for _ in 0..600 {
        if cp.exists() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    if out.status.code() == Some(0) {
        eprintln!("the run finished before the interrupt; resume not exercised this time");
        return;
    }
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(err.contains("dem run --resume"), "{err}");
    let out = dem(&["run", "--resume", cp.to_str().unwrap(), "--quiet", "--threads", "2"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!cp.exists(), "a finished run removes its checkpoint");
    let (a, b) = (ResultFile::open(&straight).unwrap(), ResultFile::open(&cut).unwrap());
    let (fa, fb) = (a.final_state().unwrap().unwrap(), b.final_state().unwrap().unwrap());
    assert_eq!(fa.positions, fb.positions, "bit-identical final positions");
    assert_eq!(fa.velocities, fb.velocities);
    assert_eq!(fa.step, fb.step);
    assert_eq!(a.timeseries().unwrap().time, b.timeseries().unwrap().time);
    assert_eq!(a.snapshot_count().unwrap(), b.snapshot_count().unwrap());
}

/// SIGKILL at several moments: whatever was flushed stays readable (the `.partial` result
/// and its snapshots), and the last checkpoint, if one was written, resumes to the end.
#[cfg(unix)]
#[test]
fn sigkill_at_any_moment_leaves_readable_snapshots_and_a_resumable_checkpoint() {
    use dem_core::io::ResultFile;
    let (mut partials, mut resumed) = (0, 0);
    for (k, delay_ms) in [150u64, 700, 1500, 2600].into_iter().enumerate() {
        let d = tmp(&format!("kill{k}"));
        let h5 = d.join("k.h5");
        let child = Command::new(env!("CARGO_BIN_EXE_dem"))
            .args([
                "run",
                "cases/quick/hertz_gp1.toml",
                "--quiet",
                "--threads",
                "1",
                "-o",
                h5.to_str().unwrap(),
                "--set",
                "output.snapshot_interval=0.001",
                "--set",
                "output.checkpoint_interval=0.001",
                "--set",
                "particles.count=150",
            ])
            .current_dir(root())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = Command::new("kill").args(["-KILL", &child.id().to_string()]).status();
        let _ = child.wait_with_output();
        if h5.exists() {
            continue; // finished before the kill
        }
        let partial = d.join("k.h5.partial");
        if partial.exists() {
            let f = ResultFile::open(&partial)
                .unwrap_or_else(|e| panic!("kill after {delay_ms} ms: partial unreadable: {e}"));
            for i in 0..f.snapshot_count().unwrap() {
                let s = f.snapshot(i).unwrap();
                assert_eq!(s.positions.len(), 150);
            }
            partials += 1;
        }
        let cp = d.join("k.h5.checkpoint");
        if cp.exists() {
            let out = dem(&["run", "--resume", cp.to_str().unwrap(), "--quiet"]);
            assert!(
                out.status.success(),
                "kill after {delay_ms} ms: resume failed: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(h5.exists());
            resumed += 1;
        }
    }
    assert!(partials >= 2 && resumed >= 1, "kills must land mid-run: {partials} partial files read, {resumed} resumed");
}

/// A study killed mid-run continues its unfinished run from the run's last checkpoint, to
/// the same result as a study never stopped; a checkpoint of other settings is not resumed.
#[cfg(unix)]
#[test]
fn killed_study_resumes_its_run_from_the_checkpoint() {
    let (d, straight, other) = (tmp("study-kill"), tmp("study-straight"), tmp("study-other"));
    let args = |out: &Path, count: &str| -> Vec<String> {
        let count = format!("particles.count={count}");
        let out = out.to_str().unwrap();
        let a = ["study", "paper", "--scale", "quick", "--laws", "hertz", "--protocols", "gp1", "--jobs", "1"];
        let a = [&a[..], &["--out", out, "--set", &count]].concat();
        [&a[..], &["--set", "output.checkpoint_interval=0.001"]].concat().into_iter().map(String::from).collect()
    };
    let study = |out: &Path, count: &str| dem(&args(out, count).iter().map(String::as_str).collect::<Vec<_>>());
    let child = Command::new(env!("CARGO_BIN_EXE_dem"))
        .args(args(&d, "100"))
        .current_dir(root())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let cp = d.join("hertz_ff.h5.checkpoint");
    let t0 = std::time::Instant::now();
    while !cp.exists() && !d.join("hertz_ff.h5").exists() && t0.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = Command::new("kill").args(["-KILL", &child.id().to_string()]).status();
    let _ = child.wait_with_output();
    if d.join("hertz_ff.h5").exists() || !cp.exists() {
        eprintln!("the FF run finished before the kill; resume not exercised this time");
        return;
    }
    std::fs::copy(&cp, other.join("hertz_ff.h5.checkpoint")).unwrap();
    let out = study(&d, "100");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("hertz_ff: resuming"), "{err}");
    assert!(study(&straight, "100").status.success());
    let rows = |dir: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
    };
    let (resumed, whole) = (rows(&d), rows(&straight));
    for case in ["hertz_ff", "hertz_gp1"] {
        let row = |v: &serde_json::Value| v.as_array().unwrap().iter().find(|r| r["case"] == case).unwrap().clone();
        let (r, w) = (row(&resumed), row(&whole));
        for key in ["porosity", "cn_mean", "cn_std", "box_height"] {
            assert_eq!(r[key], w[key], "{case} {key}: resumed {} vs straight {}", r[key], w[key]);
        }
    }
    // Other settings (another particle count): that checkpoint is left alone.
    let out = study(&other, "90");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("not resuming") && err.contains("other settings"), "{err}");
}

#[test]
fn reduced_quick_study_reports_every_run_and_column() {
    let d = tmp("study");
    let args = [
        "study",
        "paper",
        "--scale",
        "quick",
        "--out",
        d.to_str().unwrap(),
        "--jobs",
        "2",
        "--set",
        "particles.count=60",
        "--fast",
    ];
    let out = dem(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report = std::fs::read_to_string(d.join("report.md")).unwrap();
    for col in [
        "box height",
        "porosity",
        "cells mean",
        "CN",
        "CN std",
        "RDF peaks",
        "wall s",
        "sim s",
        "cells vs FF",
        "CN vs FF",
        "FF/GP time",
        "fingerprint vs FF",
        "vs GP references",
    ] {
        assert!(report.contains(col), "no column {col}");
    }
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    let rows = v.as_array().unwrap();
    // The fifteen, and JKR's FF compressed to the GP boxes' height, read beside its ratio run.
    assert_eq!(rows.len(), 16);
    assert!(report.contains("| jkr_ff_same_volume |") && report.contains("## JKR FF, both readings"), "{report}");
    let same = rows.iter().find(|r| r["case"] == "jkr_ff_same_volume").unwrap();
    assert!((same["box_height"].as_f64().unwrap() - 0.2059e-3).abs() < 1e-12, "{same}");
    for law in ["linear", "hertz", "jkr"] {
        for p in ["ff", "gp1", "gp2", "gp1_fast", "gp2_fast"] {
            let name = format!("{law}_{p}");
            assert!(report.contains(&format!("| {name} |")), "no row {name}");
            let r = rows.iter().find(|r| r["case"] == name.as_str()).unwrap();
            assert!(r["cn_mean"].as_f64().unwrap() > 0.0);
            if p != "ff" {
                // The GP box is the final FF box: same solid, same container, same porosity.
                let ff = rows.iter().find(|r| r["case"] == format!("{law}_ff").as_str()).unwrap();
                let (a, b) = (r["porosity"].as_f64().unwrap(), ff["porosity"].as_f64().unwrap());
                assert!((a - b).abs() < 1e-3, "{name}: porosity {a} vs FF {b}");
                let (h, h_ff) = (r["box_height"].as_f64().unwrap(), ff["box_height"].as_f64().unwrap());
                assert!((h / h_ff - 1.0).abs() < 1e-9, "{name}: box height {h} vs FF's final {h_ff}");
                assert!(r["ff_over_gp_time"].as_f64().is_some());
            }
        }
    }
    // Resumable: a second call keeps every run.
    let out = dem(&args);
    assert!(out.status.success());
    assert_eq!(String::from_utf8_lossy(&out.stderr).matches("kept").count(), 16);
    // One law's row alone: its three runs, kept, and only they in the report.
    let out = dem(&[&args[..], &["--laws", "hertz"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(String::from_utf8_lossy(&out.stderr).matches("kept").count(), 5);
    let report = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(report.contains("| hertz_gp2 |") && !report.contains("| linear_ff |"));
    // With references for hertz_gp1 (two packings: the study's own GP1 runs), its rows get
    // the fingerprint columns; the others keep a dash.
    let refs = d.join("refs/hertz_gp1");
    std::fs::create_dir_all(&refs).unwrap();
    std::fs::copy(d.join("hertz_gp1.h5"), refs.join("a.h5")).unwrap();
    std::fs::copy(d.join("hertz_gp1_fast.h5"), refs.join("b.h5")).unwrap();
    let refs_dir = d.join("refs");
    let with_refs = [&args[..], &["--laws", "hertz", "--references", refs_dir.to_str().unwrap()]].concat();
    let out = dem(&with_refs);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    let row = |n: &str| v.as_array().unwrap().iter().find(|r| r["case"] == n).unwrap().clone();
    for n in ["hertz_gp1", "hertz_gp1_fast"] {
        let f = row(n)["fingerprint_vs_ff"].clone();
        assert!(f.is_array() && f[1].as_u64().unwrap() >= 15, "{n}: {f}");
        assert!(row(n)["beyond_references"].is_array(), "{n}");
    }
    assert!(row("hertz_gp2")["fingerprint_vs_ff"].is_null());
    let out = dem(&[&args[..], &["--laws", "coulomb"]].concat());
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--laws"));
}

/// A 30-particle, two-seed accuracy sweep of `knobs` on `case` into a fresh folder: the
/// folder and the report.
fn accuracy_sweep(name: &str, case: &str, knobs: &str) -> (PathBuf, String) {
    let d = tmp(name);
    let args = ["study", "accuracy", case, "--knobs", knobs, "--seeds", "2", "--jobs", "2"];
    let out = dem(&[&args[..], &["--set", "particles.count=30", "--out", d.to_str().unwrap()]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report = std::fs::read_to_string(d.join("report.md")).unwrap();
    (d, report)
}

#[test]
fn reduced_accuracy_sweep_reports_reference_spread_and_verdicts() {
    let (d, report) = accuracy_sweep("accuracy", "cases/quick/hertz_gp1.toml", "skin,stiffness");
    for needle in ["## skin", "## stiffness", "seed spread", "reference", "Pareto front", "| 0.05 |", "| 0.01 |"] {
        assert!(report.contains(needle), "no {needle:?} in the report");
    }
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("accuracy.json")).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 4 + 3);
    for r in rows {
        let (lo, mean, hi) =
            (r["wall_seconds_min"].as_f64(), r["wall_seconds"].as_f64(), r["wall_seconds_max"].as_f64());
        let (lo, mean, hi) = (lo.unwrap(), mean.unwrap(), hi.unwrap());
        assert!(0.0 < lo && lo <= mean && mean <= hi, "seeds' wall times {lo} {mean} {hi}");
        let label = r["label"].as_str().unwrap();
        assert!(report.contains(&format!("| {label} | {mean:.2} ({lo:.1}-{hi:.1}) |")), "no time range for {label}");
    }
    // The skin changes which pairs are listed, never a force: the packing is bit-identical.
    for r in rows.iter().filter(|r| r["knob"] == "skin") {
        assert_eq!(r["err_cells_rms"].as_f64().unwrap(), 0.0, "{r}");
        assert_eq!(r["err_rdf_l2"].as_f64().unwrap(), 0.0, "{r}");
    }
}

#[test]
fn seed_size_and_growth_step_knobs_sweep_a_gp_case() {
    let (d, report) = accuracy_sweep("accuracy_seed_step", "cases/quick/hertz_gp1.toml", "seed_size,growth_step");
    for needle in ["## seed_size", "## growth_step", "Reference 0.01", "Reference adaptive", "| 0.2 |", "| fixed |"] {
        assert!(report.contains(needle), "no {needle:?} in the report");
    }
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("accuracy.json")).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 3 + 2);
    assert!(rows.iter().all(|r| r["err_cn"].as_f64().is_some_and(f64::is_finite)), "{rows:?}");
    // An FF case has no growth to tune: the knobs are left out, not run.
    let (_, report) = accuracy_sweep("accuracy_seed_step_ff", "cases/quick/hertz_ff.toml", "seed_size,skin");
    assert!(!report.contains("## seed_size") && report.contains("## skin"));
}

#[test]
fn time_scale_step_policy_and_rest_knobs_sweep_a_gp_case() {
    let knobs = "time_scale,squeeze,step_policy,rest";
    let (d, report) = accuracy_sweep("accuracy_fast_knobs", "cases/quick/hertz_gp1.toml", knobs);
    for needle in [
        "## time_scale",
        "## squeeze",
        "## step_policy",
        "## rest",
        "Reference 1",
        "Reference fixed",
        "| contacts_10 |",
        "| 16 |",
    ] {
        assert!(report.contains(needle), "no {needle:?} in the report");
    }
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("accuracy.json")).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 5 + 5 + 4 + 3);
    assert!(rows.iter().all(|r| r["err_cn"].as_f64().is_some_and(f64::is_finite)), "{rows:?}");
    // The growth 16 x faster takes less time than the paper's (same seeds, same particles).
    let wall = |l: &str| {
        rows.iter().find(|r| r["knob"] == "time_scale" && r["label"] == l).unwrap()["wall_seconds"].as_f64().unwrap()
    };
    assert!(wall("16") < wall("1"), "{} vs {}", wall("16"), wall("1"));
}

#[test]
fn rolling_knob_sweeps_the_rolling_coefficient_from_none() {
    let (d, report) = accuracy_sweep("accuracy_rolling", "cases/quick/hertz_gp1.toml", "rolling");
    for needle in ["## rolling", "Reference 0", "| 0.05 |", "| 0.2 |", "mu_r"] {
        assert!(report.contains(needle), "no {needle:?} in the report");
    }
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("accuracy.json")).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 4);
    // The reference is the plain law; with rolling resistance the packing differs.
    let strong = rows.iter().find(|r| r["label"] == "0.2").unwrap();
    assert!(strong["err_cells_rms"].as_f64().unwrap() > 0.0, "{strong}");
    // Each setting ran the law it names: the plain law at 0, EPSD2 (the case names no model) beyond.
    let law = |file: &str| dem_core::io::ResultFile::open(d.join(file)).unwrap().info().unwrap().contact_law;
    assert_eq!(law("rolling_0e0_s1.h5"), "hertz+viscous-no-tension+mindlin");
    assert_eq!(law("rolling_2e-1_s2.h5"), "hertz+viscous-no-tension+mindlin+epsd2");
}

#[test]
fn law_and_protocol_knobs_run_gp_in_the_reference_box() {
    let (d, report) = accuracy_sweep("accuracy_law_protocol", "cases/quick/hertz_ff.toml", "law,protocol");
    for needle in ["## law", "## protocol", "Reference hertz", "Reference ff", "| linear |", "| gp1 |", "| gp2 |"] {
        assert!(report.contains(needle), "no {needle:?} in the report");
    }
    let rows: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("accuracy.json")).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 2 + 3);
    // GP grows in the box FF ended in: the same global solid, hence the same porosity.
    for r in rows.iter().filter(|r| r["knob"] == "protocol") {
        assert!(r["err_porosity"].as_f64().unwrap() < 1e-9, "{r}");
    }
    // The protocol knob needs a free-fall case.
    let out =
        dem(&["study", "accuracy", "cases/quick/hertz_gp1.toml", "--knobs", "protocol", "--out", d.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("free-fall"));
}

#[test]
fn fingerprint_compares_with_references_and_export_hands_a_state_to_a_peer() {
    let d = tmp("fingerprint");
    // Four quick GP2 packings of different seeds: three references and one to judge.
    for seed in 1..=4 {
        let h5 = d.join(format!("s{seed}.h5"));
        let out = dem(&[
            "run",
            "cases/quick/hertz_gp2.toml",
            "-o",
            h5.to_str().unwrap(),
            "--quiet",
            "--set",
            &format!("seed={seed}"),
            "--set",
            "output.snapshot_interval=1.0",
        ]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let refs = d.join("refs");
    std::fs::create_dir_all(&refs).unwrap();
    for seed in 1..=3 {
        std::fs::rename(d.join(format!("s{seed}.h5")), refs.join(format!("s{seed}.h5"))).unwrap();
    }
    let s4 = d.join("s4.h5");
    let out = dem(&["fingerprint", s4.to_str().unwrap(), "--reference", refs.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["comparison"]["rows"].as_array().unwrap();
    assert!(rows.len() >= 15, "{} metrics", rows.len());
    assert_eq!(v["references"].as_array().unwrap().len(), 3);
    assert_eq!(v["reference_self_check"].as_array().unwrap().len(), 3);
    // The packing compared with itself (three times) is within on every metric, at a spread of 0.
    let same = dem(&["fingerprint", s4.to_str().unwrap(), "-r", s4.to_str().unwrap(), "-r", s4.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&same.stdout);
    assert!(text.contains("verdict: the same packing"), "{text}");
    let rest = v["packings"][0]["fingerprint"]["rest"]["unbalanced_force_ratio"].as_f64();
    assert!(rest.is_some_and(|u| u.is_finite() && u >= 0.0), "forces are stored with the final state");
    // A dump has no material: without --material-from it is refused with the reason.
    let data = d.join("seeds.data");
    let out = dem(&["export", s4.to_str().unwrap(), "--snapshot", "0", "-o", data.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let seeds = dem_core::io::read_lammps_data(&data).unwrap();
    assert_eq!(seeds.len(), 300);
    assert!(seeds.radii.iter().all(|&r| (r - 0.01 * 12.5e-6).abs() < 1e-18), "the seeds' radii");
    let dump = d.join("final.dump");
    let f = dem_core::io::read_packing(&s4).unwrap();
    let mut text = format!("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n{}\nITEM: BOX BOUNDS ff ff ff\n", f.radii.len());
    for k in 0..3 {
        text += &format!("{:e} {:e}\n", f.bounds.lo[k], f.bounds.hi[k]);
    }
    text += "ITEM: ATOMS id radius x y z\n";
    for (i, (x, r)) in f.positions.iter().zip(&f.radii).enumerate() {
        text += &format!("{} {r:e} {:e} {:e} {:e}\n", i + 1, x.x, x.y, x.z);
    }
    std::fs::write(&dump, text).unwrap();
    let out = dem(&["fingerprint", dump.to_str().unwrap(), "-r", refs.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--material-from"));
    let out = dem(&[
        "fingerprint",
        dump.to_str().unwrap(),
        "-r",
        refs.to_str().unwrap(),
        "--material-from",
        "cases/quick/hertz_gp2.toml",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let w: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The dump is the same packing as s4: its metrics are the result file's.
    let (a, b) = (&w["comparison"]["rows"], &v["comparison"]["rows"]);
    for k in 0..rows.len() {
        let (x, y) = (a[k]["candidate_mean"].as_f64().unwrap(), b[k]["candidate_mean"].as_f64().unwrap());
        assert!((x - y).abs() <= 1e-9 * y.abs().max(1.0), "{}: {x} vs {y}", a[k]["key"]);
    }
    // Bad inputs: one reference (no spread), a confidence of 1, a folder with no packings.
    let out = dem(&["fingerprint", s4.to_str().unwrap(), "-r", s4.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("references"));
    let out = dem(&["fingerprint", s4.to_str().unwrap(), "-r", refs.to_str().unwrap(), "--confidence", "1"]);
    assert_eq!(out.status.code(), Some(2));
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let out = dem(&["fingerprint", s4.to_str().unwrap(), "-r", empty.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no .h5 result or .dump file"));
}

#[test]
fn study_protocols_run_ff_and_the_runs_asked_only() {
    let d = tmp("study-protocols");
    let base = ["study", "paper", "--scale", "quick", "--laws", "hertz", "--jobs", "2", "--set", "particles.count=40"];
    let out = dem(&[&base[..], &["--protocols", "gp2_fast", "--out", d.to_str().unwrap()]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    let cases: Vec<&str> = v.as_array().unwrap().iter().map(|r| r["case"].as_str().unwrap()).collect();
    assert_eq!(cases, ["hertz_ff", "hertz_gp2_fast"], "FF always (the GP box is its final one)");
    assert!(v[1]["ff_over_gp_time"].as_f64().is_some_and(|t| t > 0.0));
    let out = dem(&[&base[..], &["--protocols", "gp3", "--out", d.to_str().unwrap()]].concat());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--protocols: unknown run \"gp3\""));
}

/// A small result in `dir`: the quick GP1 case with 60 particles for 3 ms (growing), a
/// snapshot every 1.2 ms (0, 1.2, 2.4 ms) and the final state at 3 ms (about half a second).
fn small_result(dir: &Path) -> PathBuf {
    let h5 = dir.join("small.h5");
    let out = dem(&[
        "run",
        "cases/quick/hertz_gp1.toml",
        "-o",
        h5.to_str().unwrap(),
        "--quiet",
        "--threads",
        "1",
        "--set",
        "particles.count=60",
        "--set",
        "protocol.t_end=0.003",
        "--set",
        "output.snapshot_interval=0.0012",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    h5
}

/// Runs `dem` expecting failure with `code`; returns stderr, which must name `flag`.
fn refused(args: &[&str], code: i32, flag: &str) -> String {
    let out = dem(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
    assert!(err.contains(flag) && !err.contains("panicked"), "{args:?}: {err}");
    err
}

/// The entries of `dir` (names), sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    v.sort();
    v
}

#[test]
fn export_writes_each_format_and_refuses_bad_requests() {
    let d = tmp("export-formats");
    let h5 = small_result(&d);
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let file = dem_core::io::ResultFile::open(&h5).unwrap();
    let (n_snap, last) = (file.snapshot_count().unwrap(), file.final_state().unwrap().unwrap());
    assert_eq!(n_snap, 3);
    assert!(last.time > 2.9e-3, "the final state comes after the last snapshot");
    drop(file);
    // A dump of the final state reads back (the engine's reader, as `dem fingerprint` uses it).
    let dump = d.join("final.dump");
    let out = dem(&["export", &s(&h5), "-o", &s(&dump)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let f = dem_core::io::read_lammps_dump(&dump).unwrap();
    assert_eq!((f.timestep, &f.positions, &f.radii, f.bounds), (last.step, &last.positions, &last.radii, last.bounds));
    assert_eq!(f.velocities.as_ref(), Some(&last.velocities));
    // Every state as frames of one dump, explicit format, any extension.
    let all = d.join("all.txt");
    let out = dem(&["export", &s(&h5), "--format", "lammps-dump", "--all-snapshots", "-o", &s(&all)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&all).unwrap();
    assert_eq!(text.matches("ITEM: TIMESTEP").count(), n_snap + 1, "every snapshot and the final state");
    assert_eq!(dem_core::io::read_lammps_dump(&all).unwrap(), f, "its last frame is the final state");
    // A .pvd collection of .vtu frames in the folder named after it.
    let pvd = d.join("movie.pvd");
    let out = dem(&["export", &s(&h5), "-o", &s(&pvd)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let frames: Vec<String> = (0..=n_snap).map(|k| format!("frame_{k:04}.vtu")).collect();
    assert_eq!(listing(&d.join("movie")), frames);
    let collection = std::fs::read_to_string(&pvd).unwrap();
    assert_eq!(collection.matches("<DataSet ").count(), n_snap + 1);
    assert!(collection.contains("file=\"movie/frame_0000.vtu\""));
    let vtu = std::fs::read_to_string(d.join("movie").join(&frames[n_snap])).unwrap();
    assert!(vtu.contains("NumberOfPoints=\"60\"") && vtu.contains("Name=\"coordination\""));
    // Bad requests: each names its flag, leaves nothing behind and the source intact.
    let before = listing(&d);
    let x = |name: &str| s(&d.join(name));
    refused(&["export", &s(&h5), "--format", "obj", "-o", &x("a.obj")], 2, "--format");
    refused(&["export", &s(&h5), "--format", "vtu", "-o", &x("a.csv")], 2, "--format vtu");
    refused(&["export", &s(&h5), "-o", &x("a.txt")], 2, "--format");
    let err = refused(&["export", &s(&h5), "--snapshot", "99", "-o", &x("a.dump")], 2, "--snapshot 99");
    assert!(err.contains(&format!("{n_snap} snapshots")), "{err}");
    refused(&["export", &s(&h5), "--all-snapshots", "-o", &x("a.csv")], 2, "--all-snapshots");
    refused(&["export", &s(&h5), "--all-snapshots", "-o", &x("a.vtu")], 2, "--all-snapshots");
    refused(&["export", &s(&h5), "--snapshot", "1", "-o", &x("a.pvd")], 2, "--snapshot");
    refused(&["export", &s(&h5), "--snapshot", "1", "-o", &x("a.h5")], 2, "--snapshot");
    refused(&["export", &s(&h5), "--snapshot", "1", "--all-snapshots", "-o", &x("a.dump")], 2, "--all-snapshots");
    let same = d.join(".").join("small.h5");
    refused(&["export", &s(&h5), "-o", &s(&same)], 2, "would overwrite its source");
    refused(&["export", &s(&h5), "--format", "h5", "-o", &s(&same)], 2, "would overwrite its source");
    refused(&["export", &s(&h5), "-o", &x("no/such/dir/a.dump")], 1, "-o");
    assert_eq!(listing(&d), before, "a refused export writes nothing");
    assert_eq!(dem_core::io::ResultFile::open(&h5).unwrap().final_state().unwrap().unwrap(), last);
}

/// A decoded 8-bit RGB PNG.
struct Png {
    width: usize,
    height: usize,
    px: Vec<[u8; 3]>,
}

fn read_png(path: &Path) -> Png {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut reader = png::Decoder::new(file).read_info().unwrap();
    let mut buf = vec![0u8; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.color_type, info.bit_depth), (png::ColorType::Rgb, png::BitDepth::Eight));
    let px = buf[..info.buffer_size()].chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    Png { width: info.width as usize, height: info.height as usize, px }
}

/// `dem render`'s background, where no particle, edge or label is.
const BACKGROUND: [u8; 3] = [245, 245, 245];

#[test]
fn render_draws_shaded_spheres_in_the_box_and_refuses_bad_requests() {
    let d = tmp("render");
    let h5 = small_result(&d);
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let frame = d.join("frame.png");
    let out = dem(&["render", &s(&h5), "--size", "320x240", "-o", &s(&frame)]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("colour: radius (m) from"), "the legend line: {stdout}");
    let img = read_png(&frame);
    assert_eq!((img.width, img.height), (320, 240));
    for (x, y) in [(0, 0), (319, 0), (0, 239), (319, 239)] {
        assert_eq!(img.px[y * 320 + x], BACKGROUND, "corner {x},{y}");
    }
    let distinct: std::collections::HashSet<[u8; 3]> = img.px.iter().copied().collect();
    assert!(distinct.len() > 300, "shaded spheres, not flat: {} colours", distinct.len());
    // Coloured by height, seen from the front: the upper particles are the bright end of
    // viridis (yellow, much green), the lower ones the dark end (purple, little green).
    let z = d.join("z.png");
    let out = dem(&["render", &s(&h5), "--color", "z", "--view", "front", "--size", "300", "-o", &s(&z)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let img = read_png(&z);
    // Particle pixels: coloured (grey are the background, the edges and the labels).
    let coloured = |c: &[u8; 3]| c.iter().max().unwrap() - c.iter().min().unwrap() > 20;
    let rows: Vec<usize> = (0..img.height).filter(|&y| img.px[y * 300..(y + 1) * 300].iter().any(coloured)).collect();
    let (top, bottom) = (rows[0], rows[rows.len() - 1]);
    let band = (bottom - top) / 4;
    let mean_green = |y0: usize, y1: usize| {
        let v: Vec<f64> = (y0..y1)
            .flat_map(|y| img.px[y * 300..(y + 1) * 300].iter())
            .filter(|c| coloured(c))
            .map(|c| c[1] as f64)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let (g_top, g_bottom) = (mean_green(top, top + band), mean_green(bottom - band, bottom + 1));
    assert!(g_top > g_bottom + 60.0, "green at the top {g_top:.0}, at the bottom {g_bottom:.0}");
    // A frame sequence of every state; a stale frame of a longer earlier sequence goes,
    // other files stay.
    let frames = d.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    std::fs::write(frames.join("frame_0099.png"), "old").unwrap();
    std::fs::write(frames.join("notes.txt"), "mine").unwrap();
    let out = dem(&["render", &s(&h5), "--all-snapshots", "--size", "200", "-o", &s(&frames)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let n = dem_core::io::ResultFile::open(&h5).unwrap().snapshot_count().unwrap() + 1;
    let mut expected: Vec<String> = (0..n).map(|k| format!("frame_{k:04}.png")).collect();
    expected.push("notes.txt".into());
    assert_eq!(listing(&frames), expected);
    // The particles grow: each frame has more particle pixels than the one before.
    let covered: Vec<usize> = (0..n)
        .map(|k| read_png(&frames.join(format!("frame_{k:04}.png"))).px.iter().filter(|c| coloured(c)).count())
        .collect();
    assert!(covered.windows(2).all(|w| w[1] > w[0]), "particle pixels per frame {covered:?}");
    // Bad requests.
    let before = listing(&d);
    let x = |name: &str| s(&d.join(name));
    refused(&["render", &s(&h5), "--color", "mass", "-o", &x("a.png")], 2, "--color");
    refused(&["render", &s(&h5), "--view", "oblique", "-o", &x("a.png")], 2, "--view");
    refused(&["render", &s(&h5), "--snapshot", "99", "-o", &x("a.png")], 2, "--snapshot 99");
    refused(&["render", &s(&h5), "--size", "10", "-o", &x("a.png")], 2, "--size 10");
    refused(&["render", &s(&h5), "-o", &x("a.jpg")], 2, "-o");
    refused(&["render", &s(&h5), "--all-snapshots", "-o", &x("a.png")], 2, "-o");
    refused(&["render", &s(&h5), "-o", &x("no/such/dir/a.png")], 1, "-o");
    refused(&["render", &s(&d.join("missing.h5")), "-o", &x("a.png")], 2, "missing.h5");
    assert_eq!(listing(&d), before, "a refused render writes nothing");
}

#[test]
fn a_cylinder_case_is_checked_run_and_analysed_inside_its_wall() {
    let case = "cases/shapes/quick/cylinder_gp1.toml";
    let out = dem(&["check", case]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.contains("container         cylinder, radius 8.5000e-5 m"), "{text}");
    let d = tmp("cylinder");
    let h5 = d.join("c.h5");
    let h5s = h5.to_str().unwrap();
    let out = dem(&["run", case, "-o", h5s, "--set", "particles.count=80", "--set", "container.height=0.08e-3"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stored = String::from_utf8_lossy(&out.stdout).to_string();
    let out = dem(&["analyze", h5s, "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The corner cells of the grid over the bounding box lie outside the circle: null.
    assert!(
        v["porosity_cells"][0][0][0].is_null() && v["porosity_cells"][5][5][0].is_number(),
        "{}",
        v["porosity_cells"]
    );
    let p = v["porosity"].as_f64().unwrap();
    assert!(stored.contains(&format!("porosity {p:.4}")), "analyze gives the run's porosity {p:.4}: {stored}");
    // A cylinder narrower than a particle, and an axis other than z, are refused with exit 2.
    for (set, msg) in [("container.radius=1e-6", "container.radius"), ("container.axis=\"x\"", "container.axis")] {
        let out = dem(&["check", case, "--set", set]);
        assert_eq!(out.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&out.stderr).contains(msg), "{}", String::from_utf8_lossy(&out.stderr));
    }
}
