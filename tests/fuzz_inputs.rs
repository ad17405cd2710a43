//! Property tests (proptest) of everything that reads user input: the case parser and its
//! resolution, `--set` overrides, the CSV / LAMMPS initial-state readers and the STL meshes
//! of mesh containers (binary and ASCII, read and checked). The property
//! is always the same: no panic, and either Ok (with the documented guarantees) or an Err
//! whose message is not empty.
//!
//! Reproducible: every test has a fixed RNG seed (`RngSeed::Fixed`, ChaCha), no failure
//! persistence. The default run generates about 100 000 inputs in total (see [`SHARE`]);
//! `DEM_FUZZ_CASES=N` scales the total to N (e.g. 1000000 for a long run).

use dem_core::case::{LoadedCase, Readers, Resolved, RollingKind, apply_override, case_from_table, load_case_str};
use dem_core::io::{InitialState, read_csv, read_lammps_data, write_csv, write_lammps_data};
use dem_core::{Aabb, Vec3};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

/// Default total number of generated inputs over all tests.
const DEFAULT_TOTAL: u64 = 100_000;

/// Each test's share of the total, in per mille (sums to 1000).
const SHARE: &[(&str, u64)] = &[
    ("grammar", 220),
    ("mutated_case", 180),
    ("stl_mutated", 30),
    ("stl_random", 20),
    ("random_text", 50),
    ("overrides", 100),
    ("override_table", 50),
    ("csv_mutated", 100),
    ("csv_random", 50),
    ("lammps_mutated", 100),
    ("lammps_truncated", 50),
    ("lammps_random", 50),
];

fn cases(name: &str) -> u32 {
    let total = std::env::var("DEM_FUZZ_CASES").ok().and_then(|s| s.parse::<u64>().ok()).unwrap_or(DEFAULT_TOTAL);
    let per_mille = SHARE.iter().find(|s| s.0 == name).unwrap().1;
    ((total * per_mille / 1000).max(1)) as u32
}

fn cfg(name: &str, seed: u64) -> Config {
    Config {
        cases: cases(name),
        failure_persistence: None,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(seed),
        max_shrink_iters: 2000,
        max_global_rejects: 100_000,
        ..Config::default()
    }
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A private scratch folder per test (cleared once).
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dem-fuzz-{}-{name}", std::process::id()));
    let _ = std::fs::create_dir_all(&d);
    d
}

static OK_COUNT: AtomicU64 = AtomicU64::new(0);

// ---------------------------------------------------------------- value grammar

/// A TOML float literal: interesting values, typical magnitudes, anything.
fn float_lit() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => prop::sample::select(vec![
            "0.0", "-0.0", "1.0", "-1.0", "0.5", "1e-300", "1e300", "-1e300", "inf", "-inf", "nan", "5e-324",
            "1.7976931348623157e308", "2.5e-5", "1.25e-5", "1e-8", "6.3e9", "6.3e7", "0.24", "0.95", "0.1", "0.0199",
            "2500.0", "0.15e-3", "0.08", "1e-4", "0.943", "-2e-3", "0.01", "2e-3", "1.1", "0.235", "0.4999999", "0.5",
        ])
        .prop_map(str::to_string),
        2 => (1u32..1000, -12i32..4).prop_map(|(m, e)| format!("{m}e{e}")),
        1 => any::<f64>().prop_map(|v| if v.is_nan() { "nan".into() } else if v.is_infinite() { if v > 0.0 { "inf".into() } else { "-inf".into() } } else { format!("{v:e}") }),
    ]
}

fn int_lit() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => (0i64..400).prop_map(|v| v.to_string()),
        1 => prop::sample::select(vec!["0", "-1", "1", "2000", "100000", "9223372036854775807", "-9223372036854775808", "4294967296"]).prop_map(str::to_string),
        1 => any::<i64>().prop_map(|v| v.to_string()),
    ]
}

fn word() -> impl Strategy<Value = String> {
    prop::sample::select(vec![
        "hertz",
        "jkr",
        "linear",
        "Hertz",
        "",
        "free_fall",
        "grow_in_place",
        "run",
        "paper",
        "restitution_exact",
        "uniform",
        "lognormal",
        "x.csv",
        "state.data",
        "../nope",
        "out/ff.h5",
        "\u{e9}\u{4e2d}",
        "a\\\"b",
    ])
    .prop_map(|s| format!("\"{s}\""))
}

fn scalar_lit() -> impl Strategy<Value = String> {
    prop_oneof![4 => float_lit(), 2 => int_lit(), 1 => any::<bool>().prop_map(|b| b.to_string()), 2 => word()]
}

/// Any value: scalars, arrays (often of three floats), inline tables.
fn any_lit() -> impl Strategy<Value = String> {
    let leaf = scalar_lit();
    leaf.prop_recursive(2, 8, 4, |inner| {
        prop_oneof![
            3 => prop::collection::vec(float_lit(), 3).prop_map(|v| format!("[{}]", v.join(", "))),
            1 => prop::collection::vec(inner.clone(), 0..5).prop_map(|v| format!("[{}]", v.join(", "))),
            1 => prop::collection::vec((key_name(), inner), 0..4).prop_map(|v| {
                let mut seen = std::collections::HashSet::new();
                let body: Vec<String> = v.into_iter().filter(|(k, _)| seen.insert(k.clone())).map(|(k, x)| format!("{k} = {x}")).collect();
                format!("{{ {} }}", body.join(", "))
            }),
        ]
    })
}

const SECTIONS: &[(&str, &[&str])] = &[
    (
        "material",
        &[
            "density",
            "youngs_modulus",
            "poisson_ratio",
            "restitution",
            "friction",
            "surface_energy",
            "rolling_friction",
        ],
    ),
    ("particles", &["count", "radius", "diameter", "distribution", "initial_state"]),
    (
        "container",
        &[
            "shape",
            "size",
            "origin",
            "height_from",
            "wall_friction",
            "wall_rolling_friction",
            "faces",
            "center",
            "axis",
            "radius",
            "floor",
            "height",
            "lid",
            "mesh",
            "mesh_scale",
        ],
    ),
    ("contact", &["law", "damping", "impact_velocity", "kt_ratio", "ct_ratio", "rolling"]),
    ("effects", &["gravity", "gravity_acceleration", "friction", "adhesion"]),
    ("time", &["step", "rayleigh_fraction", "allow_beyond_critical"]),
    ("neighbor", &["skin", "skin_factor"]),
    (
        "protocol",
        &[
            "kind",
            "t_end",
            "xi",
            "growth_time_constant",
            "gravity_during_growth",
            "adaptive_step",
            "quiescence",
            "plate_velocity",
            "compaction_ratio",
            "compress_to",
            "plate_gap",
            "relax_until_quiescent",
            "fill_height",
        ],
    ),
    ("output", &["sample_interval", "snapshot_interval"]),
];

fn all_keys() -> Vec<&'static str> {
    let mut v: Vec<&str> = SECTIONS.iter().flat_map(|s| s.1.iter().copied()).collect();
    v.extend([
        "name",
        "seed",
        "description",
        "kind",
        "min_radius",
        "max_radius",
        "median_radius",
        "geometric_std",
        "max_speed",
        "rms_speed",
        "check_interval",
        "hold",
        "floor",
        "top",
        "x_min",
        "work_of_adhesion",
        "height",
        "porosity",
        "pressure",
        "gain",
        "max_velocity",
        "tolerance",
        "bogus",
    ]);
    v
}

fn key_name() -> impl Strategy<Value = String> {
    prop_oneof![
        8 => prop::sample::select(all_keys()).prop_map(str::to_string),
        1 => "[a-z_]{1,12}",
    ]
}

/// A value fitting key `k` most of the time (so that resolution is reached), else anything.
fn value_for(k: &'static str) -> BoxedStrategy<String> {
    let typed: BoxedStrategy<String> = match k {
        "count" => prop_oneof![
            6 => (0i64..3000).prop_map(|v| v.to_string()),
            1 => prop::sample::select(vec!["-1", "0", "100000", "1.5", "\"300\"", "1e3"]).prop_map(str::to_string),
        ]
        .boxed(),
        "seed" | "hold" => int_lit().boxed(),
        "law" => prop::sample::select(vec!["\"hertz\"", "\"jkr\"", "\"linear\"", "\"dmt\""]).prop_map(str::to_string).boxed(),
        "shape" => prop::sample::select(vec!["\"box\"", "\"cylinder\"", "\"cylinder\"", "\"mesh\"", "\"sphere\""]).prop_map(str::to_string).boxed(),
        "axis" => prop::sample::select(vec!["\"z\"", "\"x\"", "\"\""]).prop_map(str::to_string).boxed(),
        "lid" => any::<bool>().prop_map(|b| b.to_string()).boxed(),
        "center" => prop::collection::vec(float_lit(), 2).prop_map(|v| format!("[{}]", v.join(", "))).boxed(),
        "mesh" => prop::sample::select(vec![
            "\"cases/shapes/quick/stepped_die.stl\"",
            "\"cases/bad/data/open_die.stl\"",
            "\"cases/bad/data/inverted_die.stl\"",
            "\"cases/bad/data/not_stl.stl\"",
            "\"no/such.stl\"",
        ])
        .prop_map(str::to_string)
        .boxed(),
        "mesh_scale" => prop::sample::select(vec!["1e-6", "1.0", "1e-8", "-1.0", "0.0", "nan"]).prop_map(str::to_string).boxed(),
        "damping" => prop::sample::select(vec!["\"paper\"", "\"restitution_exact\"", "\"none\""]).prop_map(str::to_string).boxed(),
        "rolling" => prop::sample::select(vec!["\"none\"", "\"cdt\"", "\"epsd2\"", "\"sds\"", "\"CDT\""]).prop_map(str::to_string).boxed(),
        // Mostly zero or a plausible coefficient, so that the rolling rules are reached.
        "rolling_friction" | "wall_rolling_friction" => prop_oneof![
            2 => Just("0.0".to_string()),
            2 => prop::sample::select(vec!["0.05", "0.2", "1.0", "-0.1"]).prop_map(str::to_string),
            1 => float_lit(),
        ]
        .boxed(),
        "kind" => prop::sample::select(vec!["\"free_fall\"", "\"grow_in_place\"", "\"ff\""]).prop_map(str::to_string).boxed(),
        "gravity" | "friction_on" | "adhesion" | "allow_beyond_critical" | "gravity_during_growth" | "adaptive_step"
        | "relax_until_quiescent" => any::<bool>().prop_map(|b| b.to_string()).boxed(),
        "size" | "origin" | "gravity_acceleration" => prop::collection::vec(float_lit(), 3).prop_map(|v| format!("[{}]", v.join(", "))).boxed(),
        "distribution" => (
            prop::sample::select(vec!["uniform", "lognormal", "sieve", "normal"]),
            float_lit(),
            float_lit(),
            float_lit(),
            float_lit(),
        )
            .prop_map(|(kind, a, b, c, d): (&str, String, String, String, String)| match kind {
                "uniform" => format!("{{ kind = \"uniform\", min_radius = {a}, max_radius = {b} }}"),
                // Well-conditioned cuts (see `lognormal_narrow_cut_hangs` for the others).
                "lognormal" => format!(
                    "{{ kind = \"lognormal\", median_radius = {a}, geometric_std = {}, min_radius = {}, max_radius = {} }}",
                    ["1.2", "1.5", "3.0", "1.0", "0.5", "1e3"][b.len() % 6],
                    ["0.5", "1.0", "0.9"][d.len() % 3].parse::<f64>().unwrap() * a.parse::<f64>().unwrap_or(1.0),
                    ["2.0", "1.0", "1.1"][c.len() % 3].parse::<f64>().unwrap() * a.parse::<f64>().unwrap_or(1.0),
                ),
                "sieve" => format!("{{ kind = \"sieve\", classes = [[{a}, {b}, {c}], [{b}, {d}, 0.5]] }}"),
                _ => format!("{{ kind = \"{kind}\", sigma = {a} }}"),
            })
            .boxed(),
        "quiescence" => (float_lit(), float_lit(), float_lit(), int_lit())
            .prop_map(|(a, b, c, h)| format!("{{ max_speed = {a}, rms_speed = {b}, check_interval = {c}, hold = {h} }}"))
            .boxed(),
        "compress_to" => (prop::sample::select(vec!["height", "porosity", "pressure", "gain", "tolerance"]), float_lit(), float_lit())
            .prop_map(|(k, a, b)| format!("{{ {k} = {a}, max_velocity = {b} }}"))
            .boxed(),
        "faces" => (prop::sample::select(vec!["floor", "top", "x_min", "y_max", "side"]), float_lit(), float_lit(), float_lit())
            .prop_map(|(f, a, b, c)| format!("{{ {f} = {{ friction = {a}, work_of_adhesion = {b}, rolling_friction = {c} }} }}"))
            .boxed(),
        "initial_state" | "height_from" | "name" | "description" => word().boxed(),
        _ => float_lit().boxed(),
    };
    prop_oneof![6 => typed, 1 => any_lit()].boxed()
}

/// A section with each of its keys present or not, plus random extra keys.
fn section(name: &'static str, keys: &'static [&'static str]) -> impl Strategy<Value = String> {
    let entries: Vec<BoxedStrategy<Option<String>>> = keys
        .iter()
        .map(|&k| prop::option::weighted(0.6, value_for(k)).prop_map(move |v| v.map(|v| format!("{k} = {v}"))).boxed())
        .collect();
    (entries, prop::collection::vec((key_name(), any_lit()), 0..2), prop::bool::weighted(0.92)).prop_map(
        move |(e, extra, present)| {
            if !present {
                return String::new();
            }
            let mut s = format!("[{name}]\n");
            let mut seen: std::collections::HashSet<String> = std::collections::HashSet::new();
            for line in e.into_iter().flatten() {
                seen.insert(line.split(" = ").next().unwrap().to_string());
                s += &line;
                s.push('\n');
            }
            for (k, v) in extra {
                if seen.insert(k.clone()) {
                    s += &format!("{k} = {v}\n");
                }
            }
            s
        },
    )
}

fn case_document() -> impl Strategy<Value = String> {
    let sections: Vec<BoxedStrategy<String>> = SECTIONS.iter().map(|&(n, k)| section(n, k).boxed()).collect();
    (prop::option::of(value_for("name")), prop::option::of(int_lit()), sections, any::<bool>()).prop_map(
        |(name, seed, secs, shuffle)| {
            let mut s = String::new();
            if let Some(n) = name {
                s += &format!("name = {n}\n");
            }
            if let Some(v) = seed {
                s += &format!("seed = {v}\n");
            }
            let mut secs = secs;
            if shuffle {
                secs.reverse();
            }
            for sec in secs {
                s += &sec;
            }
            s
        },
    )
}

/// Parses and resolves `text`; panics only if the engine does. Returns whether it resolved.
fn parse_and_resolve(text: &str, overrides: &[String]) -> bool {
    match load_case_str(text, overrides, "fuzz", root()) {
        Err(e) => {
            assert!(!e.to_string().is_empty());
            false
        }
        Ok(lc) => resolve(&lc),
    }
}

fn resolve(lc: &LoadedCase) -> bool {
    match Resolved::new(lc, &Readers::none()) {
        Err(e) => {
            assert!(!e.to_string().trim().is_empty(), "an error without a message");
            false
        }
        Ok(res) => {
            // What a resolved case guarantees.
            assert!(res.dt.is_finite() && res.dt > 0.0, "dt {}", res.dt);
            assert!(
                res.dt <= res.rayleigh_dt || lc.case.time.allow_beyond_critical,
                "dt {} beyond {}",
                res.dt,
                res.rayleigh_dt
            );
            assert!(!res.radii.is_empty() && res.radii.iter().all(|r| r.is_finite() && *r > 0.0));
            assert!(res.skin.is_finite() && res.skin > 0.0);
            let s = res.bounds.size();
            assert!(s.iter().all(|v| v.is_finite() && *v > 0.0), "box {:?}", res.bounds);
            // Rolling resistance: a model comes with friction and a coefficient somewhere, a
            // coefficient with a model; every coefficient is finite and >= 0.
            let mu_r =
                std::iter::once(res.material.rolling_friction).chain(res.walls.iter().map(|w| w.rolling_friction));
            let mu_r: Vec<f64> = mu_r.collect();
            assert!(mu_r.iter().all(|m| m.is_finite() && *m >= 0.0), "{mu_r:?}");
            let any = mu_r.iter().any(|&m| m > 0.0);
            if res.rolling == RollingKind::None {
                assert!(!any, "rolling coefficients {mu_r:?} without a model");
            } else {
                assert!(
                    res.friction && any,
                    "{:?} with friction {} and coefficients {mu_r:?}",
                    res.rolling,
                    res.friction
                );
            }
            OK_COUNT.fetch_add(1, Ordering::Relaxed);
            true
        }
    }
}

/// Keeps generated particle counts and distributions small enough to resolve in microseconds
/// (a count of 1e12 is a separate, documented finding: see `huge_count_*` below).
fn tame(text: &str) -> bool {
    for line in text.lines() {
        if let Some(v) = line.trim().strip_prefix("count = ")
            && v.trim().parse::<i64>().is_ok_and(|n| n > 100_000)
        {
            return false;
        }
        if line.contains("lognormal") && !line.contains("median_radius") {
            // Rejection sampling of a very narrow cut of a very wide log-normal takes
            // minutes: a finding of its own (see `lognormal_narrow_cut_*`).
            return false;
        }
    }
    true
}

// ---------------------------------------------------------------- mutations

fn real_cases() -> Vec<String> {
    let mut v = Vec::new();
    for dir in ["cases/quick", "cases/paper", "cases/hard", "cases/bad", "cases/powders", "cases/shapes/quick"] {
        let mut files: Vec<_> = std::fs::read_dir(root().join(dir)).unwrap().flatten().map(|e| e.path()).collect();
        files.sort();
        for p in files {
            if p.extension().is_some_and(|e| e == "toml") {
                v.push(std::fs::read_to_string(&p).unwrap());
            }
        }
    }
    v
}

#[derive(Clone, Debug)]
enum Edit {
    Flip(usize, u8),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
    DupLine(usize),
    Truncate(usize),
}

const TOKENS: &[&[u8]] = &[
    b"=",
    b"[",
    b"]",
    b"\"",
    b"{",
    b"}",
    b".",
    b",",
    b"#",
    b"\n",
    b" ",
    b"-",
    b"e",
    b"0",
    b"9",
    b"1e400",
    b"nan",
    b"inf",
    b"true",
    b"[[x]]",
    b"\xc3\xa9",
    b"\xff",
    b"\x00",
    b"'''",
    b"\"\"\"",
    b"\\u00",
    b"count = 0\n",
    b"[protocol]\n",
    b"law = \"jkr\"\n",
    b"rolling = \"cdt\"\n",
    b"rolling_friction = 0.1\n",
    b"step = 1e-3\n",
];

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        3 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        3 => (any::<usize>(), prop_oneof![prop::sample::select(TOKENS).prop_map(|t| t.to_vec()), prop::collection::vec(any::<u8>(), 1..4)]).prop_map(|(i, t)| Edit::Insert(i, t)),
        2 => (any::<usize>(), 1usize..20).prop_map(|(i, n)| Edit::Delete(i, n)),
        1 => any::<usize>().prop_map(Edit::DupLine),
        1 => any::<usize>().prop_map(Edit::Truncate),
    ]
}

fn apply_edits(mut b: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        let n = b.len();
        match e {
            Edit::Flip(i, x) if n > 0 => b[i % n] = *x,
            Edit::Insert(i, t) => {
                let at = i % (n + 1);
                b.splice(at..at, t.iter().copied());
            }
            Edit::Delete(i, k) if n > 0 => {
                let at = i % n;
                b.drain(at..(at + k).min(n));
            }
            Edit::DupLine(i) if n > 0 => {
                let at = i % n;
                let s = b[..at].iter().rposition(|&c| c == b'\n').map_or(0, |p| p + 1);
                let e = b[at..].iter().position(|&c| c == b'\n').map_or(n, |p| at + p + 1);
                let line = b[s..e].to_vec();
                b.splice(e..e, line);
            }
            Edit::Truncate(i) => b.truncate(i % (n + 1)),
            _ => {}
        }
    }
    b
}

// ---------------------------------------------------------------- (a) the case parser

proptest! {
    #![proptest_config(cfg("grammar", 0xD3A1))]
    /// Documents built from the real keys with random values of random types, random extra
    /// keys and missing sections.
    #[test]
    fn grammar_documents_parse_or_fail_cleanly(doc in case_document()) {
        prop_assume!(tame(&doc));
        parse_and_resolve(&doc, &[]);
    }
}

proptest! {
    #![proptest_config(cfg("mutated_case", 0xD3A2))]
    /// Real case files (quick, paper, hard, bad) with random flips, inserts, deletes,
    /// duplicated lines and truncation.
    #[test]
    fn mutated_case_files_parse_or_fail_cleanly(pick in any::<prop::sample::Index>(), edits in prop::collection::vec(edit(), 1..6)) {
        let files = real_cases_cached();
        let base = pick.get(files);
        let text = String::from_utf8_lossy(&apply_edits(base.as_bytes().to_vec(), &edits)).into_owned();
        prop_assume!(tame(&text));
        parse_and_resolve(&text, &[]);
    }
}

proptest! {
    #![proptest_config(cfg("random_text", 0xD3A3))]
    /// Random byte strings (lossily decoded) and random printable text.
    #[test]
    fn random_text_parses_or_fails_cleanly(bytes in prop::collection::vec(any::<u8>(), 0..400), text in "[ -~\n]{0,300}") {
        parse_and_resolve(&String::from_utf8_lossy(&bytes), &[]);
        parse_and_resolve(&text, &[]);
    }
}

fn real_cases_cached() -> &'static [String] {
    static C: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
    C.get_or_init(real_cases)
}

// ---------------------------------------------------------------- (b) --set overrides

fn key_path() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (prop::sample::select(SECTIONS.iter().map(|s| s.0).collect::<Vec<_>>()), key_name()).prop_map(|(s, k)| format!("{s}.{k}")),
        1 => key_name(),
        1 => prop::collection::vec(key_name(), 1..5).prop_map(|v| v.join(".")),
        1 => "[a-z._ ]{0,12}",
        1 => prop::sample::select(vec!["", ".", "a..b", "material.", ".material", "material.density.x", "protocol.quiescence.hold", "container.faces.floor.friction", " time . step ", "contact.rolling", "material.rolling_friction", "container.faces.floor.rolling_friction", "container.wall_rolling_friction"]).prop_map(str::to_string),
    ]
}

fn override_value() -> impl Strategy<Value = String> {
    prop_oneof![4 => any_lit(), 1 => "[ -~]{0,16}", 1 => Just(String::new())]
}

fn override_str() -> impl Strategy<Value = String> {
    prop_oneof![
        10 => (key_path(), override_value()).prop_map(|(k, v)| format!("{k}={v}")),
        1 => "[ -~]{0,24}",
    ]
}

proptest! {
    #![proptest_config(cfg("overrides", 0xD3B1))]
    /// Random `--set` overrides applied to real case files, then resolution.
    #[test]
    fn overrides_on_real_cases(pick in any::<prop::sample::Index>(), set in prop::collection::vec(override_str(), 1..5)) {
        let files = real_cases_cached();
        let base = pick.get(&files[..18]); // quick and paper: valid bases
        prop_assume!(set.iter().all(|o| tame(&o.replace('=', " = "))));
        parse_and_resolve(base, &set);
    }
}

proptest! {
    #![proptest_config(cfg("override_table", 0xD3B2))]
    /// `apply_override` directly, building a table from nothing, then `case_from_table`
    /// and resolution.
    #[test]
    fn apply_override_builds_tables(set in prop::collection::vec(override_str(), 1..25)) {
        let mut table = Default::default();
        for o in &set {
            if let Err(e) = apply_override(&mut table, o) {
                prop_assert!(!e.is_empty());
            }
        }
        prop_assume!(set.iter().all(|o| tame(&o.replace('=', " = "))));
        match case_from_table(table, "fuzz") {
            Err(e) => prop_assert!(!e.to_string().is_empty()),
            Ok(case) => {
                let lc = LoadedCase { case, text: String::new(), dir: root(), source: "fuzz".into() };
                resolve(&lc);
            }
        }
    }
}

// ---------------------------------------------------------------- (c) initial-state readers

fn base_state() -> InitialState {
    let n = 20;
    let positions: Vec<Vec3> = (0..n)
        .map(|i| {
            Vec3::new(
                1e-5 + 3e-5 * (i % 4) as f64,
                1e-5 + 3e-5 * (i / 4 % 4) as f64,
                1e-5 + 3e-5 * (i / 16) as f64 + 1.0 / 3.0 * 1e-7,
            )
        })
        .collect();
    InitialState {
        radii: (0..n).map(|i| 12.5e-6 * (1.0 + 0.01 * i as f64)).collect(),
        velocities: Some((0..n).map(|i| Vec3::new(0.0, -1e-3 * i as f64, 0.1 / 7.0)).collect()),
        densities: Some(vec![2500.0; n]),
        types: Some(vec![1; n]),
        bounds: Some(Aabb::new(Vec3::zeros(), Vec3::new(1.5e-4, 1.5e-4, 3e-4))),
        positions,
    }
}

fn base_files() -> &'static (Vec<u8>, Vec<u8>) {
    static F: std::sync::OnceLock<(Vec<u8>, Vec<u8>)> = std::sync::OnceLock::new();
    F.get_or_init(|| {
        let d = scratch("base");
        let s = base_state();
        let (c, l) = (d.join("base.csv"), d.join("base.data"));
        write_csv(&c, &s).unwrap();
        write_lammps_data(&l, &s).unwrap();
        // The unmutated files read back exactly (positions, radii, velocities).
        let back = read_csv(&c).unwrap();
        assert_eq!((&back.positions, &back.radii, &back.velocities), (&s.positions, &s.radii, &s.velocities));
        assert_eq!(read_lammps_data(&l).unwrap(), s);
        (std::fs::read(&c).unwrap(), std::fs::read(&l).unwrap())
    })
}

/// Writes `bytes` to a scratch file and reads it with `reader`: Ok must satisfy the
/// readers' guarantees, Err must name the file.
fn read_back(name: &str, ext: &str, bytes: &[u8], lammps: bool) -> Result<(), TestCaseError> {
    thread_local! { static N: std::cell::Cell<u64> = const { std::cell::Cell::new(0) }; }
    let k = N.with(|n| {
        n.set(n.get() + 1);
        n.get()
    });
    let p = scratch(name).join(format!("f{}.{ext}", k % 8));
    std::fs::write(&p, bytes).unwrap();
    let r = if lammps { read_lammps_data(&p) } else { read_csv(&p) };
    match r {
        Ok(s) => {
            prop_assert!(s.check().is_ok(), "{:?}", s.check());
            // CSV refuses a file without rows; LAMMPS accepts "0 atoms" (resolution then
            // refuses "no particles").
            prop_assert!(lammps || !s.is_empty());
            OK_COUNT.fetch_add(1, Ordering::Relaxed);
        }
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.contains(&*p.display().to_string()), "message does not name the file: {msg}");
        }
    }
    Ok(())
}

const NUM_TOKENS: &[&[u8]] = &[
    b",",
    b"\n",
    b" ",
    b"#",
    b"-",
    b"e",
    b"E",
    b"0",
    b"1",
    b".",
    b"nan",
    b"inf",
    b"1e309",
    b"-0",
    b"+",
    b"\t",
    b"Atoms",
    b"Atoms # sphere",
    b"Velocities",
    b"atoms",
    b"atom types",
    b"xlo xhi",
    b"xy xz yz",
    b"99999999999999999999",
    b"18446744073709551615",
    b"4294967296",
    b"\r\n",
    b"\xff",
];

fn reader_edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        3 => (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        4 => (any::<usize>(), prop::sample::select(NUM_TOKENS).prop_map(|t| t.to_vec())).prop_map(|(i, t)| Edit::Insert(i, t)),
        2 => (any::<usize>(), 1usize..30).prop_map(|(i, n)| Edit::Delete(i, n)),
        2 => any::<usize>().prop_map(Edit::DupLine),
        1 => any::<usize>().prop_map(Edit::Truncate),
    ]
}

/// The quick stepped die, binary, and a closed tetrahedron as ASCII STL.
fn base_stl() -> &'static (Vec<u8>, Vec<u8>) {
    static F: std::sync::OnceLock<(Vec<u8>, Vec<u8>)> = std::sync::OnceLock::new();
    F.get_or_init(|| {
        let binary = std::fs::read(root().join("cases/shapes/quick/stepped_die.stl")).unwrap();
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut ascii = String::from("solid tetra\n");
        for t in [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]] {
            ascii += "facet normal 0 0 0\nouter loop\n";
            for i in t {
                let p: [f64; 3] = v[i];
                ascii += &format!("vertex {} {} {}\n", p[0], p[1], p[2]);
            }
            ascii += "endloop\nendfacet\n";
        }
        ascii += "endsolid tetra\n";
        let a = scratch("stl_base").join("tetra.stl");
        std::fs::write(&a, &ascii).unwrap();
        // Both read back as closed, outward meshes.
        for (p, volume) in [(root().join("cases/shapes/quick/stepped_die.stl"), None), (a, Some(1.0 / 6.0))] {
            let (vx, t) = dem_core::container::mesh::stl::read(&p, 1.0, Vec3::zeros(), "mesh").unwrap();
            let m = dem_core::container::MeshWall::new(vx, t, "mesh", "stl").unwrap();
            if let Some(want) = volume {
                assert!((m.volume() - want).abs() < 1e-12, "{}", m.volume());
            }
        }
        (binary, ascii.into_bytes())
    })
}

/// Writes `bytes` as an STL and reads it into a mesh container: Ok is a closed, outward mesh
/// with a positive volume, Err names the field.
fn read_stl_back(name: &str, bytes: &[u8]) -> Result<(), TestCaseError> {
    let p = scratch(name).join("f.stl");
    std::fs::write(&p, bytes).unwrap();
    let r = dem_core::container::mesh::stl::read(&p, 1.0, Vec3::zeros(), "container.mesh")
        .and_then(|(v, t)| dem_core::container::MeshWall::new(v, t, "container.mesh", "f.stl"));
    match r {
        Ok(m) => prop_assert!(m.volume() > 0.0 && m.volume().is_finite(), "volume {}", m.volume()),
        Err(e) => prop_assert!(e.to_string().starts_with("container.mesh: "), "{e}"),
    }
    Ok(())
}

proptest! {
    #![proptest_config(cfg("stl_mutated", 0xD3E1))]
    #[test]
    fn stl_mutated(edits in prop::collection::vec(reader_edit(), 1..6), ascii in any::<bool>()) {
        let (b, a) = base_stl();
        read_stl_back("stl_mutated", &apply_edits(if ascii { a.clone() } else { b.clone() }, &edits))?;
    }
}

proptest! {
    #![proptest_config(cfg("stl_random", 0xD3E2))]
    #[test]
    fn stl_random(bytes in prop::collection::vec(any::<u8>(), 0..400), count in any::<u32>()) {
        read_stl_back("stl_random", &bytes)?;
        // A binary header announcing `count` triangles, followed by what there is.
        let mut b = vec![b' '; 80];
        b.extend_from_slice(&count.to_le_bytes());
        b.extend_from_slice(&bytes);
        read_stl_back("stl_random", &b)?;
    }
}

proptest! {
    #![proptest_config(cfg("csv_mutated", 0xD3C1))]
    #[test]
    fn csv_mutated(edits in prop::collection::vec(reader_edit(), 1..6)) {
        read_back("csv_mutated", "csv", &apply_edits(base_files().0.clone(), &edits), false)?;
    }
}

proptest! {
    #![proptest_config(cfg("csv_random", 0xD3C2))]
    #[test]
    fn csv_random(bytes in prop::collection::vec(any::<u8>(), 0..300), rows in prop::collection::vec(prop::collection::vec(float_lit(), 0..9), 0..6)) {
        read_back("csv_random", "csv", &bytes, false)?;
        let text: String = rows.iter().map(|r| r.join(",") + "\n").collect();
        read_back("csv_random", "csv", text.as_bytes(), false)?;
    }
}

proptest! {
    #![proptest_config(cfg("lammps_mutated", 0xD3D1))]
    #[test]
    fn lammps_mutated(edits in prop::collection::vec(reader_edit(), 1..6)) {
        read_back("lammps_mutated", "data", &apply_edits(base_files().1.clone(), &edits), true)?;
    }
}

proptest! {
    #![proptest_config(cfg("lammps_truncated", 0xD3D2))]
    /// Truncated at any byte (both formats).
    #[test]
    fn truncated_files(at in any::<prop::sample::Index>()) {
        let (c, l) = base_files();
        read_back("lammps_truncated", "data", &l[..at.index(l.len() + 1)], true)?;
        read_back("lammps_truncated", "csv", &c[..at.index(c.len() + 1)], false)?;
    }
}

proptest! {
    #![proptest_config(cfg("lammps_random", 0xD3D3))]
    #[test]
    fn lammps_random(bytes in prop::collection::vec(any::<u8>(), 0..300), n in int_lit(), lo in float_lit(), hi in float_lit(), rows in prop::collection::vec(prop::collection::vec(scalar_lit(), 0..11), 0..5), vel in any::<bool>()) {
        read_back("lammps_random", "data", &bytes, true)?;
        let mut t = format!("title\n\n{n} atoms\n1 atom types\n{lo} {hi} xlo xhi\n{lo} {hi} ylo yhi\n{lo} {hi} zlo zhi\n\nAtoms # sphere\n\n");
        for r in &rows {
            t += &r.join(" ");
            t.push('\n');
        }
        if vel {
            t += "\nVelocities\n\n";
            for (i, r) in rows.iter().enumerate() {
                t += &format!("{} {}\n", i + 1, r.iter().take(3).cloned().collect::<Vec<_>>().join(" "));
            }
        }
        read_back("lammps_random", "data", t.as_bytes(), true)?;
    }
}

// ---------------------------------------------------------------- findings

/// `particles.count` so large that the radii cannot be allocated: must be refused with a
/// message, not a panic ("capacity overflow") or an abort (allocation failure).
#[test]
fn huge_count_is_refused_cleanly() {
    let text = std::fs::read_to_string(root().join("cases/quick/hertz_gp1.toml")).unwrap();
    let lc = load_case_str(&text, &["particles.count=2305843009213693952".into()], "fuzz", root()).unwrap();
    let r = std::panic::catch_unwind(|| Resolved::new(&lc, &Readers::none()).map(|r| r.radii.len()));
    assert!(matches!(r, Ok(Err(_))), "Resolved::new panicked (or accepted) on particles.count = 2^61");
}

/// A log-normal cut to a window far narrower than its spread: the rejection sampler must
/// give up and refuse the case, not hang (it once drew ~1e9 candidates per particle).
#[test]
fn lognormal_narrow_cut_is_refused_not_sampled_for_hours() {
    let text = std::fs::read_to_string(root().join("cases/quick/hertz_gp1.toml"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("diameter"))
        .collect::<Vec<_>>()
        .join("\n");
    let set = vec![
        "particles.distribution={ kind = \"lognormal\", median_radius = 1e-5, geometric_std = 1e100, min_radius = 1e-5, max_radius = 1.00000001e-5 }".to_string(),
        "particles.count=10".into(),
    ];
    let lc = load_case_str(&text, &set, "fuzz", root()).unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(Resolved::new(&lc, &Readers::none()).map(|r| r.radii.len()));
    });
    let r = rx.recv_timeout(std::time::Duration::from_secs(10));
    assert!(r.is_ok(), "Resolved::new did not return within 10 s (still sampling)");
}

/// Counts generated and the share that resolved / read back Ok (printed with --nocapture).
#[test]
fn zz_report() {
    println!(
        "fuzz: DEFAULT_TOTAL {DEFAULT_TOTAL}, DEM_FUZZ_CASES {:?}, Ok so far in this process {}",
        std::env::var("DEM_FUZZ_CASES").ok(),
        OK_COUNT.load(Ordering::Relaxed)
    );
}
