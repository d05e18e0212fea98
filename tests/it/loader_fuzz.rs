//! Property tests of the experiment loader: it returns `Err` (never panics) on random bytes,
//! `Ok` or `Err` (never panics) on mutated valid files, and writes files that load back exactly.
//! A few hundred cases each, so the file runs in seconds.

use granfit::chain::material::Material;
use granfit::io::*;
use proptest::prelude::*;
use proptest::sample::Index;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::common;
use common::MANIFEST;

const MANIFEST_TABLE: &str = r#"beads = 12
impact_velocity_m_s = 0.79

[material]
name = "mysteel"
mass_g = 0.45
young_gpa = 193
poisson = 0.30
"#;

/// A manifest with every table of issue 9: a scope file described by `[traces]`, `[sensors]`.
const MANIFEST_SCOPE: &str = r#"beads = 30
material = "steel"
impact_velocity_m_s = 1.3
impact_velocity_sd_m_s = 0.03

[traces]
file = "scope.csv"
time_unit = "s"
time_column = "TIME"

[traces.columns]
CH1 = 9
CH2 = 24

[traces.n_per_v]
CH1 = 21.7

[traces.offset]
CH2 = 0.01

[sensors]
gain_sd = 0.03
rc_us = 1000
rc_sd_us = 200

[sensors.bead_9]
gain = 1.02
gain_sd = 0.01
"#;

/// A Tektronix-style file for MANIFEST_SCOPE.
const SCOPE_CSV: &str = "Model,MDO3024\nFirmware Version,1.26\n,\nTIME,CH1,CH2\n\
-2.0e-7,0.0,0.01\n\
0.0e+0,1.5e-2,0.02\n\
2.0e-7,3.25E-1,\"0.03\"\n\
4.0e-7,2,-0.5\n";

const CSV: &str = "time_us,bead_9,bead_16,bead_63\n\
0,0,0,0\n\
0.2,1.5,0,0\n\
0.4,3.25,0.01,0\n\
0.7,\"7.5\",1e-3,2\n\
1.0,10.25,2.5E-1,-0.5\n";

/// A folder holding a valid traces CSV, shared by all cases.
fn dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("granfit-loader-fuzz-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("steel-01.csv"), CSV).unwrap();
        std::fs::write(d.join("scope.csv"), SCOPE_CSV).unwrap();
        d
    })
}

/// Loads manifest bytes as `dir()/m.toml` (in memory; the traces are read from disk).
fn load_manifest_bytes(bytes: &[u8]) -> Result<Experiment, LoadError> {
    let path = dir().join("m.toml");
    let m = parse_manifest(bytes, &path)?;
    Experiment::from_manifest(m, &path)
}

fn load_csv_bytes(bytes: &[u8]) -> Result<Traces, LoadError> {
    Traces::parse_csv(bytes, Path::new("t.csv"), 70)
}

/// Runs `f`, turning a panic into a test failure that shows the input.
fn no_panic<T>(input: &[u8], f: impl FnOnce() -> T) -> Result<T, TestCaseError> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|_| {
        TestCaseError::fail(format!(
            "loader panicked on {:?}",
            String::from_utf8_lossy(input)
        ))
    })
}

/// Every error message is a complete one that starts with the file.
fn check_err_message(e: &LoadError) -> Result<(), TestCaseError> {
    let m = e.to_string();
    prop_assert!(m.starts_with(&e.path.display().to_string()), "{m}");
    prop_assert!(m.len() > e.path.display().to_string().len() + 5, "{m}");
    Ok(())
}

/// What a successful CSV load guarantees.
fn check_traces(t: &Traces) -> Result<(), TestCaseError> {
    prop_assert!(t.n_samples() >= 1);
    prop_assert!(t.n_sensors() >= 1);
    prop_assert_eq!(t.forces.len(), t.beads.len());
    for (b, col) in t.iter() {
        prop_assert!((1..=70).contains(&b));
        prop_assert_eq!(col.len(), t.n_samples());
        prop_assert!(col.iter().all(|v| v.is_finite()));
    }
    prop_assert!(t.time_us.windows(2).all(|w| w[0] < w[1]));
    prop_assert!(t.validate().is_ok());
    Ok(())
}

#[derive(Debug, Clone)]
enum Edit {
    Set(Index, u8),
    Flip(Index, u8),
    Truncate(Index),
    Insert(Index, u8),
    InsertText(Index, &'static str),
    Delete(Index),
}

fn edit() -> impl Strategy<Value = Edit> {
    let snippets = prop::sample::select(vec![
        "\n",
        ",",
        "\"",
        "=",
        "[",
        "]",
        "[material]\n",
        "nan",
        "-",
        "e",
        "0",
        "\r",
        "\0",
        "\u{feff}",
        "\u{e9}",
        "bead_",
        "time_us",
        "#",
        "'''",
        "\\",
        "[sensors]\n",
        "[sensors.bead_9]\n",
        "[traces.columns]\n",
        "gain_sd = ",
        "CH",
        "e-7",
        ";",
        "\t",
    ]);
    // Mostly digits and printable ASCII, so that many mutants stay loadable.
    let byte = || prop_oneof![2 => b'0'..=b'9', 2 => 0x20u8..0x7f, 1 => any::<u8>()];
    prop_oneof![
        (any::<Index>(), byte()).prop_map(|(i, b)| Edit::Set(i, b)),
        (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Edit::Flip(i, b)),
        any::<Index>().prop_map(Edit::Truncate),
        (any::<Index>(), byte()).prop_map(|(i, b)| Edit::Insert(i, b)),
        (any::<Index>(), snippets).prop_map(|(i, s)| Edit::InsertText(i, s)),
        any::<Index>().prop_map(Edit::Delete),
    ]
}

fn apply(base: &str, edits: &[Edit]) -> Vec<u8> {
    let mut b = base.as_bytes().to_vec();
    for e in edits {
        let n = b.len();
        match e {
            Edit::Set(i, x) if n > 0 => {
                let k = i.index(n);
                b[k] = *x;
            }
            Edit::Flip(i, x) if n > 0 => {
                let k = i.index(n);
                b[k] ^= x | 1;
            }
            Edit::Truncate(i) => b.truncate(i.index(n + 1)),
            Edit::Insert(i, x) => b.insert(i.index(n + 1), *x),
            Edit::InsertText(i, s) => {
                let k = i.index(n + 1);
                b.splice(k..k, s.bytes());
            }
            Edit::Delete(i) if n > 0 => {
                b.remove(i.index(n));
            }
            _ => {}
        }
    }
    b
}

/// `x` as TOML writes it (Debug is shortest-round-trip and always valid TOML, except for the
/// non-finite values).
fn toml_float(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        }
    } else {
        format!("{x:?}")
    }
}

/// Any float, with the interesting ones (0, ±∞, NaN, small ranges) often.
fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -10.0..10.0f64,
        2 => any::<f64>(),
        1 => prop::sample::select(vec![0.0, -0.0, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 1e-320, f64::MAX]),
    ]
}

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e6..1e6f64,
        prop::num::f64::POSITIVE
            | prop::num::f64::NEGATIVE
            | prop::num::f64::NORMAL
            | prop::num::f64::SUBNORMAL
            | prop::num::f64::ZERO,
    ]
}

fn positive() -> impl Strategy<Value = f64> {
    prop_oneof![
        1e-6..1e6f64,
        prop::num::f64::POSITIVE | prop::num::f64::NORMAL
    ]
}

#[test]
fn scope_manifest_loads() {
    let x = load_manifest_bytes(MANIFEST_SCOPE.as_bytes()).unwrap();
    let t = x.traces.as_ref().unwrap();
    assert_eq!(t.beads, vec![9, 24]);
    assert_eq!(t.time_us, vec![-0.2, 0.0, 0.2, 0.4]);
    assert_eq!(x.calibration.gain_prior(9), (1.02, Some(0.01)));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_manifest_is_err(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        let r = no_panic(&bytes, || load_manifest_bytes(&bytes))?;
        let e = r.expect_err("random bytes loaded as a manifest");
        check_err_message(&e)?;
    }

    #[test]
    fn random_bytes_csv_is_err(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        let r = no_panic(&bytes, || load_csv_bytes(&bytes))?;
        let e = r.expect_err("random bytes loaded as traces");
        check_err_message(&e)?;
    }

    /// Random text from the CSV's own alphabet: more likely to get deep into the parser.
    #[test]
    fn random_csv_like_text_never_panics(
        parts in prop::collection::vec(prop::sample::select(vec![
            "time_us", "bead_", "1", "9", "70", "71", "0", ".", "-", "e", ",", "\n", "\r\n", "\"", " ",
            "nan", "inf", "x",
        ]), 0..80)
    ) {
        let text = parts.concat();
        let r = no_panic(text.as_bytes(), || load_csv_bytes(text.as_bytes()))?;
        match r {
            Ok(t) => check_traces(&t)?,
            Err(e) => check_err_message(&e)?,
        }
    }

    #[test]
    fn mutated_manifest_never_panics(
        which in 0..3usize,
        edits in prop::collection::vec(edit(), 1..4),
    ) {
        let base = [MANIFEST, MANIFEST_TABLE, MANIFEST_SCOPE][which];
        let bytes = apply(base, &edits);
        let r = no_panic(&bytes, || load_manifest_bytes(&bytes))?;
        match r {
            Ok(x) => {
                prop_assert!(x.chain.beads >= 1);
                prop_assert!(x.chain.radius_mm.is_finite() && x.chain.radius_mm > 0.0);
                prop_assert!(x.scene().validate().is_ok());
            }
            Err(e) => check_err_message(&e)?,
        }
    }

    /// Mutated oscilloscope files, read through MANIFEST_SCOPE's `[traces]` table.
    #[test]
    fn mutated_scope_csv_never_panics(edits in prop::collection::vec(edit(), 1..4)) {
        let m = parse_manifest(MANIFEST_SCOPE.as_bytes(), Path::new("m.toml")).unwrap();
        let format = m.traces_format.clone().unwrap();
        let bytes = apply(SCOPE_CSV, &edits);
        let r = no_panic(&bytes, || parse_scope(&bytes, Path::new("scope.csv"), &format, 30))?;
        match r {
            Ok(t) => {
                check_traces(&t)?;
                prop_assert!(t.beads.iter().all(|b| *b == 9 || *b == 24));
            }
            Err(e) => {
                check_err_message(&e)?;
                if let Some(line) = e.line {
                    prop_assert!(line >= 1 && line <= bytes.len() + 1, "{}", e);
                }
            }
        }
    }

    #[test]
    fn mutated_csv_never_panics(edits in prop::collection::vec(edit(), 1..4)) {
        let bytes = apply(CSV, &edits);
        let r = no_panic(&bytes, || load_csv_bytes(&bytes))?;
        match r {
            Ok(t) => check_traces(&t)?,
            Err(e) => {
                check_err_message(&e)?;
                // A position, when given, is inside the file.
                if let Some(line) = e.line {
                    prop_assert!(line >= 1 && line <= bytes.len() + 1, "{}", e);
                }
            }
        }
    }

    /// The loader accepts a manifest exactly when its numbers are physical.
    #[test]
    fn manifest_numbers_accepted_iff_physical(
        beads in prop_oneof![-3i64..100, any::<i64>(), Just(MAX_BEADS as i64), Just(MAX_BEADS as i64 + 1)],
        radius in wild(),
        v in wild(),
        poisson in wild(),
    ) {
        let text = format!(
            "beads = {beads}\nradius_mm = {}\nimpact_velocity_m_s = {}\n[material]\nmass_g = 1\nyoung_gpa = 2\npoisson = {}\n",
            toml_float(radius), toml_float(v), toml_float(poisson)
        );
        let r = no_panic(text.as_bytes(), || load_manifest_bytes(text.as_bytes()))?;
        let physical = (1..=MAX_BEADS as i64).contains(&beads)
            && radius.is_finite() && radius > 0.0
            && v.is_finite() && v > 0.0
            && poisson > -1.0 && poisson < 0.5;
        match r {
            Ok(x) => {
                prop_assert!(physical, "accepted:\n{}", text);
                prop_assert_eq!(x.chain.beads as i64, beads);
                prop_assert_eq!(x.chain.radius_mm.to_bits(), radius.to_bits());
                prop_assert_eq!(x.chain.impact_velocity_m_s.to_bits(), v.to_bits());
                prop_assert_eq!(x.chain.material.poisson.to_bits(), poisson.to_bits());
            }
            Err(e) => {
                prop_assert!(!physical, "rejected:\n{}\n{}", text, e);
                prop_assert!(matches!(e.kind, LoadErrorKind::NotPhysical { .. }), "{}", e);
            }
        }
    }

    /// The loader accepts traces exactly when every value is finite and times increase.
    #[test]
    fn csv_numbers_accepted_iff_valid(
        rows in prop::collection::vec((wild(), wild(), wild()), 1..12),
        sorted in any::<bool>(),
    ) {
        let mut rows = rows;
        if sorted {
            rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let mut text = String::from("time_us,bead_70,bead_1\n");
        for (t, a, b) in &rows {
            text.push_str(&format!("{t},{a},{b}\n"));
        }
        let r = no_panic(text.as_bytes(), || load_csv_bytes(text.as_bytes()))?;
        let finite = rows.iter().all(|(t, a, b)| t.is_finite() && a.is_finite() && b.is_finite());
        let increasing = rows.windows(2).all(|w| w[0].0 < w[1].0);
        match r {
            Ok(t) => {
                prop_assert!(finite && increasing, "accepted:\n{}", text);
                check_traces(&t)?;
                prop_assert_eq!(t.n_samples(), rows.len());
                for (i, (tt, a, b)) in rows.iter().enumerate() {
                    prop_assert_eq!(t.time_us[i].to_bits(), tt.to_bits());
                    prop_assert_eq!(t.column(70).unwrap()[i].to_bits(), a.to_bits());
                    prop_assert_eq!(t.column(1).unwrap()[i].to_bits(), b.to_bits());
                }
            }
            Err(e) => {
                prop_assert!(!(finite && increasing), "rejected:\n{}\n{}", text, e);
                prop_assert!(e.line.is_some() && e.column.is_some(), "{}", e);
            }
        }
    }

    #[test]
    fn traces_round_trip_exactly(
        start in -1e3..1e3f64,
        steps in prop::collection::vec(1e-6..1e3f64, 0..20),
        beads in prop::collection::btree_set(1usize..=70, 1..5),
        seed in prop::collection::vec(finite(), 100),
    ) {
        let mut time_us = vec![start];
        for dt in steps {
            let last = time_us[time_us.len() - 1];
            time_us.push(last + dt);
        }
        let beads: Vec<usize> = beads.into_iter().collect();
        let forces: Vec<Vec<f64>> = (0..beads.len())
            .map(|k| (0..time_us.len()).map(|i| seed[(k * 31 + i) % seed.len()]).collect())
            .collect();
        let t = Traces { time_us, beads, forces };
        let text = t.to_csv_string().unwrap();
        let back = load_csv_bytes(text.as_bytes()).unwrap();
        prop_assert_eq!(back, t);
    }

    #[test]
    fn manifest_round_trips_exactly(
        beads in 1usize..=MAX_BEADS,
        radius in positive(),
        v in positive(),
        wall in any::<bool>(),
        preset in any::<bool>(),
        mass in positive(),
        young in positive(),
        poisson in -0.999..0.499f64,
        name in "[ -~é—]{1,20}",
    ) {
        let material = if preset { Material::ptfe() } else { Material::custom(&name, mass, young, poisson) };
        let path = dir().join("rt.toml");
        let mut x = Experiment::new(&path, material, beads, v);
        x.chain.radius_mm = radius;
        x.chain.wall = wall;
        if name.trim().is_empty() { return Ok(()); }
        x.name = name;
        let text = x.to_manifest().to_toml_string();
        let m = parse_manifest(text.as_bytes(), &path).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        let y = Experiment::from_manifest(m, &path).unwrap();
        prop_assert_eq!(y, x);
    }
}
