//! `granfit fit` and `granfit table`: the JSON document's shape, a bad file in a batch, exit
//! codes, the CSV table and never overwriting an input.

use crate::fit_support;

use fit_support::{recording, synth};
use granfit::chain::material::Material;
use granfit::Params;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn granfit(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granfit"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("run granfit")
}

/// A fresh folder under the target dir with two synthetic steel experiments.
fn folder(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for (i, v) in [1.55, 1.04].iter().enumerate() {
        let (e, truth) = synth(
            &format!("steel-{:02}", i + 1),
            Material::steel(),
            *v,
            Params::new(1.81, -5.58),
            0.01,
            60 + i as u64,
        );
        granfit::io::synth::write(&dir, &e, &truth, false).unwrap();
    }
    dir
}

#[test]
fn json_document_has_the_documented_shape() {
    let dir = folder("fit-json");
    let out = granfit(&["fit", dir.to_str().unwrap(), "--json"], &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&out.stdout).expect("one JSON document on stdout");
    let exps = doc["experiments"].as_array().unwrap();
    assert_eq!(exps.len(), 2);
    let e = &exps[0];
    assert_eq!(e["name"], "steel-01");
    for key in [
        "alpha",
        "gamma",
        "alpha_std",
        "gamma_std",
        "correlation",
        "D",
        "seconds",
    ] {
        assert!(e[key].is_f64(), "{key}: {}", e[key]);
    }
    for key in ["iterations", "simulations"] {
        assert!(e[key].is_u64(), "{key}: {}", e[key]);
    }
    assert_eq!(e["converged"], Value::Bool(true));
    assert!((e["alpha"].as_f64().unwrap() - 1.81).abs() < 0.02);
    assert!(e["alpha_bound"].is_null() && e["gamma_bound"].is_null());
    // The baselines subtracted (pre-pulse rule by default), no notes, no trigger offset.
    assert_eq!(e["baseline_n"].as_object().unwrap().len(), 8);
    assert!(e["notes"].as_array().unwrap().is_empty());
    assert!(e.get("trigger_offset_us").is_none());
    let delta = e["delta"].as_object().unwrap();
    assert_eq!(delta.len(), 8);
    assert!(delta["bead_16"].is_f64());
    let s = &doc["summary"];
    for key in ["alpha_mean", "alpha_sd", "gamma_mean", "gamma_sd"] {
        assert!(s[key].is_f64(), "summary {key}: {}", s[key]);
    }
    assert_eq!(s["n"], 2);
    assert_eq!(doc["materials"][0]["material"], "steel");
    assert!(doc["errors"].as_array().unwrap().is_empty());

    // --sensors, --solver, a start, bounds, the paper protocol and a pooled fit.
    let out = granfit(
        &[
            "fit",
            dir.join("steel-01.toml").to_str().unwrap(),
            "--json",
            "--sensors",
            "9,24,50,63",
            "--alpha0",
            "1.5",
            "--gamma0",
            "-5",
            "--bounds",
            "0.5,3,-20,-0.1",
            "--protocol",
            "both",
            "--pooled",
        ],
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    let e = &doc["experiments"][0];
    assert_eq!(e["sensors"], serde_json::json!([9, 24, 50, 63]));
    assert_eq!(e["start"], serde_json::json!([1.5, -5.0]));
    assert_eq!(e["paper"]["per_sensor"].as_array().unwrap().len(), 4);
    assert!(doc["materials"][0]["pooled"]["alpha"].is_f64());
}

#[test]
fn a_bad_file_fails_clearly_without_stopping_the_batch() {
    let dir = folder("fit-bad");
    std::fs::write(
        dir.join("broken.toml"),
        "name = \"broken\"\nmaterial = \"unobtainium\"\nbeads = 70\nimpact_velocity_m_s = 1.0\n",
    )
    .unwrap();
    let out = granfit(&["fit", dir.to_str().unwrap(), "--json"], &dir);
    assert_eq!(out.status.code(), Some(2), "bad input: exit code 2");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("broken.toml"),
        "the loader's error names the file: {stderr}"
    );
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        doc["experiments"].as_array().unwrap().len(),
        2,
        "the good files are fitted"
    );
    let errs = doc["errors"].as_array().unwrap();
    assert_eq!(errs.len(), 1);
    assert!(errs[0]["path"].as_str().unwrap().ends_with("broken.toml"));

    // A missing path too, and the readable table still lists the good experiments.
    let out = granfit(
        &[
            "fit",
            dir.join("steel-01.toml").to_str().unwrap(),
            "no-such-dir",
        ],
        &dir,
    );
    assert_eq!(out.status.code(), Some(2));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("steel-01") && text.contains("converged"),
        "{text}"
    );

    // Bad options are input errors.
    for args in [
        vec!["fit", "steel-01.toml", "--solver", "simplex"],
        vec!["fit", "steel-01.toml", "--bounds", "1,2,3"],
        vec!["fit", "steel-01.toml", "--alpha0", "9", "--gamma0", "-5"],
        vec!["fit", "steel-01.toml", "--alpha0", "1.5"],
        vec![
            "fit",
            "steel-01.toml",
            "--law",
            "dashpot",
            "--alpha0",
            "1",
            "--gamma0",
            "-5",
        ],
        vec![
            "fit",
            "steel-01.toml",
            "--law",
            "kuwabara-kono",
            "--gamma0",
            "-5",
        ],
        vec!["fit", "steel-01.toml", "--tau0-us", "0.2"],
    ] {
        let out = granfit(&args, &dir);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn table_prints_table_one_and_writes_csv_without_overwriting_inputs() {
    let dir = folder("fit-table");
    let out = granfit(&["table", dir.to_str().unwrap()], &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for col in [
        "material", "m (g)", "E (GPa)", "ν", "α ± sd", "γ ± sd", "n", "pooled",
    ] {
        assert!(text.contains(col), "column {col}: {text}");
    }
    assert!(text.contains("steel"));
    let csv = std::fs::read_to_string(dir.join("granfit-table.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..9],
        [
            "material",
            "mass_g",
            "young_gpa",
            "poisson",
            "alpha_mean",
            "alpha_sd",
            "gamma_mean",
            "gamma_sd",
            "n"
        ]
    );
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(row[0], "steel");
    assert_eq!(row[8], "2");
    assert!((row[4].parse::<f64>().unwrap() - 1.81).abs() < 0.02);

    // --csv naming an input is refused and the input is untouched.
    let manifest = dir.join("steel-01.toml");
    let before = std::fs::read(&manifest).unwrap();
    let out = granfit(
        &[
            "table",
            dir.to_str().unwrap(),
            "--csv",
            manifest.to_str().unwrap(),
        ],
        &dir,
    );
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(std::fs::read(&manifest).unwrap(), before);
    let traces = dir.join("steel-01.csv");
    let before = std::fs::read(&traces).unwrap();
    let out = granfit(
        &[
            "table",
            dir.to_str().unwrap(),
            "--csv",
            traces.to_str().unwrap(),
        ],
        &dir,
    );
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(std::fs::read(&traces).unwrap(), before);
}

#[test]
fn fit_trigger_and_baseline_options() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fit-trigger");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for (i, (v, offset)) in [(1.55, 0.5), (1.04, -1.0)].iter().enumerate() {
        let (e, truth) = recording(
            &format!("rec-{:02}", i + 1),
            Material::steel(),
            *v,
            Params::new(1.81, -5.58),
            0.01,
            *offset,
            1.0,
            0.5,
            80 + i as u64,
        );
        granfit::io::synth::write(&dir, &e, &truth, false).unwrap();
    }
    let d = dir.to_str().unwrap();
    let json = |args: &[&str]| -> Value {
        let out = granfit(args, &dir);
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    // --fit-trigger: t0 and its sd per experiment, a t0 per experiment in the pooled fit.
    let doc = json(&[
        "fit",
        d,
        "--json",
        "--fit-trigger",
        "--pooled",
        "--protocol",
        "both",
    ]);
    for (i, (e, offset)) in doc["experiments"]
        .as_array()
        .unwrap()
        .iter()
        .zip([0.5, -1.0])
        .enumerate()
    {
        let truth =
            granfit::io::synth::Truth::load(&dir.join(format!("rec-{:02}.truth.json", i + 1)))
                .unwrap();
        let (t, sd) = (
            e["trigger_offset_us"].as_f64().unwrap(),
            e["trigger_offset_std_us"].as_f64().unwrap(),
        );
        assert!((t - offset).abs() < 4.0 * sd, "t0 {t} ± {sd} vs {offset}");
        assert!((e["alpha"].as_f64().unwrap() - 1.81).abs() < 0.02, "{e}");
        assert!(e["trigger_offset_bound"].is_null());
        let b = e["baseline_n"].as_object().unwrap();
        assert_eq!(b.len(), 8);
        // Within 0.4σ (4 standard errors of a mean of ≥ 150 samples) of the truth.
        for st in &truth.sensors {
            let got = b[&format!("bead_{}", st.bead)].as_f64().unwrap();
            assert!(
                (got - st.baseline_n).abs() < 0.4 * truth.noise_sigma_n,
                "bead {}: baseline {got} vs {}",
                st.bead,
                st.baseline_n
            );
        }
        assert!(e["notes"].as_array().unwrap().is_empty());
        // The paper's per-sensor fits (each with its own t0, started from the joint fit's).
        assert_eq!(e["paper"]["per_sensor"].as_array().unwrap().len(), 4);
        assert!(
            (e["paper"]["alpha"].as_f64().unwrap() - 1.81).abs() < 0.15,
            "{e}"
        );
    }
    let pooled = &doc["materials"][0]["pooled"];
    assert_eq!(pooled["trigger_offsets_us"].as_array().unwrap().len(), 2);
    assert_eq!(
        pooled["trigger_offsets_std_us"].as_array().unwrap().len(),
        2
    );
    // The text report has a t0 column.
    let out = granfit(
        &["fit", d, "--fit-trigger", "--trigger-bound-us", "3"],
        &dir,
    );
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("t0 ± sd (µs)"), "{text}");
    // Without --fit-trigger no t0 keys; --baseline none subtracts nothing.
    let doc = json(&["fit", d, "--json", "--baseline", "none"]);
    let e = &doc["experiments"][0];
    assert!(e.get("trigger_offset_us").is_none() && e.get("trigger_offset_std_us").is_none());
    assert!(e["baseline_n"]
        .as_object()
        .unwrap()
        .values()
        .all(|v| v.as_f64() == Some(0.0)));
    assert!(doc["materials"][0]["pooled"].is_null());
    // Bad values are input errors (exit code 2).
    for args in [
        vec!["fit", d, "--baseline", "median"],
        vec!["fit", d, "--trigger-bound-us", "3"],
        vec!["fit", d, "--fit-trigger", "--trigger-bound-us", "-1"],
        vec!["table", d, "--fit-trigger", "--trigger-bound-us", "0"],
    ] {
        let out = granfit(&args, &dir);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// `granfit compare --json`: the documented shape, the best law named, Akaike weights summing to
/// 1; `--out` writes the figures.
#[test]
fn compare_json_has_the_documented_shape() {
    let dir = folder("compare-json");
    let figs = dir.join("figs");
    let out = granfit(
        &[
            "compare",
            dir.join("steel-01.toml").to_str().unwrap(),
            "--laws",
            "laplacian,dashpot,kuwabara-kono",
            "--json",
            "--out",
            figs.to_str().unwrap(),
        ],
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    let e = &doc["experiments"][0];
    assert_eq!(e["name"], "steel-01");
    assert_eq!(e["best"], "laplacian");
    let laws = e["laws"].as_array().unwrap();
    assert_eq!(laws.len(), 3);
    let mut w = 0.0;
    for l in laws {
        for key in [
            "law",
            "params",
            "cost",
            "aic",
            "bic",
            "converged",
            "akaike_weight",
        ] {
            assert!(!l[key].is_null(), "{key} in {l}");
        }
        w += l["akaike_weight"].as_f64().unwrap();
    }
    assert!((w - 1.0).abs() < 1e-9);
    assert!(laws[0]["params"]["alpha_std"].as_f64().unwrap() > 0.0);
    assert!(laws[2]["params"]["tau_us"].as_f64().unwrap() > 0.0);
    assert_eq!(doc["summary"]["best"], "laplacian");
    assert!(figs.join("steel-01-compare-residuals.png").is_file());
    assert!(figs.join("steel-01-compare-residuals.svg").is_file());
}

/// `--law` on `fit` and `simulate`: a Kuwabara–Kono fit's JSON has `law` and `tau_us`; a
/// parameter the law does not have, or a missing one, is exit 2 with its flag named; an unknown
/// law is exit 2 with a suggestion.
#[test]
fn law_flags_and_their_errors() {
    let dir = folder("law-flags");
    let m = dir.join("steel-01.toml");
    let m = m.to_str().unwrap();
    let out = granfit(&["fit", m, "--law", "kuwabara-kono", "--json"], &dir);
    assert!(out.status.success());
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    let e = &doc["experiments"][0];
    assert_eq!(e["law"], "kuwabara-kono");
    assert!(e["tau_us"].as_f64().unwrap() > 0.0 && e["alpha"].is_null());
    let bad = granfit(
        &["simulate", m, "--law", "kuwabara-kono", "--alpha", "1.5"],
        &dir,
    );
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--alpha is not a parameter"));
    let missing = granfit(&["simulate", m, "--law", "dashpot"], &dir);
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("needs --gamma"));
    let unknown = granfit(&["fit", m, "--law", "kuwabara"], &dir);
    assert_eq!(unknown.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("kuwabara-kono"));
    let table = granfit(&["table", m, "--law", "dashpot"], &dir);
    assert_eq!(table.status.code(), Some(2));
}
