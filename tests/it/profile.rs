//! Profile likelihoods (`granfit::estimate::profile`, `granfit profile`): the profile's minimum
//! is the fit, its curvature is the Schur complement of JᵀJ (the other parameters really are
//! re-fitted), the calibrated profile interval agrees with the Wald interval on a near-quadratic
//! steel fit, it covers the truth at the nominal rate over noise replicates, and bad names are
//! errors (library) and exit code 2 (CLI).

use crate::fit_support;

use fit_support::{add_noise, synth};
use granfit::chain::law::Law;
use granfit::chain::material::Material;
use granfit::estimate::ParameterSettings;
use granfit::estimate::{profile, FitError, FitSettings, ParameterProfile, ProfileSettings};
use granfit::LawParam;
use granfit::Params;
use rayon::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const TRUTH: Params = Params::new(1.81, -5.58);

fn wald_width(p: &ParameterProfile) -> f64 {
    p.wald[1] - p.wald[0]
}

/// The profile of both parameters of a well-determined steel fit (70 beads, v 1.40 m/s, 1 %
/// white noise).
#[test]
fn profile_is_minimal_at_the_fit_and_agrees_with_wald_when_quadratic() {
    let (exp, _) = synth("prof", Material::steel(), 1.40, TRUTH, 0.01, 5);
    let r = profile(&exp, &FitSettings::default(), &ProfileSettings::default()).unwrap();
    assert_eq!(r.parameters.len(), 2);
    for p in &r.parameters {
        assert_eq!(p.points.len(), 21, "{}: the default grid", p.name);
        assert!(p.notes.is_empty(), "{}: {:?}", p.name, p.notes);
        // The minimum is at the fit: 0 at θ̂, ≥ −1e-3 ΔΦ* elsewhere (the fit converges to a
        // step of 0.05 sd, a cost error of ~1e-3 of ΔΦ* in the quadratic model).
        let at = p.points.iter().find(|q| q.value == p.estimate).unwrap();
        assert_eq!(at.delta, 0.0);
        let lowest = p
            .points
            .iter()
            .map(|q| q.delta / p.threshold)
            .fold(f64::INFINITY, f64::min);
        assert!(lowest >= -1e-3, "{}: ΔΦ/ΔΦ* = {lowest}", p.name);
        assert!(p.points.iter().all(|q| q.converged));
        // Re-fitting the others: the profile's curvature at the first grid points is
        // 1/(JᵀJ)⁻¹_θθ (the Schur complement), not the θθ entry of JᵀJ (which is larger by
        // 1/(1 − ρ²) ≈ 5 for the correlation of α̂ and γ̂). 10 %: the Gauss–Newton model drops
        // the residuals' second derivatives (O(noise/signal)) and the cubic term at 0.4 sd.
        let i = p.points.iter().position(|q| q.value == p.estimate).unwrap();
        for q in [&p.points[i - 1], &p.points[i + 1]] {
            let model = 0.5 * ((q.value - p.estimate) / p.hessian_std).powi(2);
            let ratio = q.delta / model;
            println!("{}: curvature ratio {ratio:.4}", p.name);
            assert!((ratio - 1.0).abs() < 0.1, "{}: {ratio}", p.name);
        }
        // Both intervals on a near-parabola: the same within 10 % of the width. The
        // threshold makes them equal for an exact parabola; what is left is Φ's departure from
        // it (the cubic term over ±2 sd) and the fits' convergence tolerance.
        let (lo, hi) = (p.interval[0].unwrap(), p.interval[1].unwrap());
        let w = wald_width(p);
        println!(
            "{}: profile [{lo:.5}, {hi:.5}], Wald [{:.5}, {:.5}], ends off by {:.2} %, {:.2} % of the width",
            p.name,
            p.wald[0],
            p.wald[1],
            100.0 * (lo - p.wald[0]) / w,
            100.0 * (hi - p.wald[1]) / w
        );
        assert!((lo - p.wald[0]).abs() <= 0.1 * w, "{}", p.name);
        assert!((hi - p.wald[1]).abs() <= 0.1 * w, "{}", p.name);
    }
}

/// A one-parameter law without nuisances (Kuwabara–Kono's τ): nothing else to re-fit, the
/// profile is the objective at the held value — 0 at τ̂, and its interval is Wald's within 10 %
/// of the width (the same argument as above) and lies near the truth.
#[test]
fn one_parameter_law_profile_without_nuisances() {
    let truth = Params::of_law(Law::KuwabaraKono, &[0.18]).unwrap();
    let (exp, _) = synth("prof-kk", Material::steel(), 1.40, truth, 0.01, 8);
    let settings = FitSettings {
        parameters: ParameterSettings {
            law: Law::KuwabaraKono,
            ..Default::default()
        },
        ..Default::default()
    };
    let r = profile(&exp, &settings, &ProfileSettings::default()).unwrap();
    let p = &r.parameters[0];
    assert_eq!((r.parameters.len(), p.name), (1, "tau_us"));
    assert!(p.notes.is_empty(), "{:?}", p.notes);
    let at = p.points.iter().find(|q| q.value == p.estimate).unwrap();
    assert_eq!(at.delta, 0.0);
    assert!(p.points.iter().all(|q| q.delta >= -1e-3 * p.threshold));
    let (lo, hi) = (p.interval[0].unwrap(), p.interval[1].unwrap());
    let w = wald_width(p);
    assert!((lo - p.wald[0]).abs() <= 0.1 * w && (hi - p.wald[1]).abs() <= 0.1 * w);
    // The truth within twice the interval's half-width (≈ 3.9 sd).
    assert!((p.estimate - 0.18).abs() <= hi - lo, "{lo} … {hi}");
}

/// Over 60 noise replicates the profile 95 % interval of α holds the truth in a fraction
/// consistent with 95 % (binomial sd 2.8 %: ≥ 85 % is 3.5 sd below), and its mean width is the
/// Wald interval's within 10 % (so that it does not cover by being wide).
#[test]
fn profile_interval_covers_the_truth() {
    const REPLICATES: u64 = 60;
    let (clean, truth) = synth("cover", Material::steel(), 1.40, TRUTH, 0.0, 1);
    let sigma = 0.01 * truth.clean_peak_n;
    let grid = ProfileSettings {
        params: Some(vec!["alpha".into()]),
        width_sd: 3.2,
        points_per_side: 4,
        stop_at_crossing: true,
        ..ProfileSettings::default()
    };
    let runs: Vec<(bool, f64)> = (0..REPLICATES)
        .into_par_iter()
        .map(|r| {
            let e = add_noise(&clean, sigma, 0.0, 20_000 + r);
            let p = profile(&e, &FitSettings::default(), &grid).unwrap();
            let a = &p.parameters[0];
            let (lo, hi) = (a.interval[0].unwrap(), a.interval[1].unwrap());
            (
                lo <= TRUTH.value(LawParam::Alpha) && TRUTH.value(LawParam::Alpha) <= hi,
                (hi - lo) / wald_width(a),
            )
        })
        .collect();
    let covered = runs.iter().filter(|r| r.0).count() as f64 / REPLICATES as f64;
    let width = runs.iter().map(|r| r.1).sum::<f64>() / REPLICATES as f64;
    println!(
        "{REPLICATES} replicates: truth inside the profile 95 % interval of α in {:.1} %, width / Wald {width:.4}",
        100.0 * covered
    );
    assert!(covered >= 0.85, "{covered}");
    assert!((width - 1.0).abs() < 0.1, "{width}");
}

#[test]
fn bad_parameter_names_are_errors() {
    let (exp, _) = synth("names", Material::steel(), 1.40, TRUTH, 0.01, 5);
    let named = |v: &[&str]| ProfileSettings {
        params: Some(v.iter().map(|s| s.to_string()).collect()),
        ..ProfileSettings::default()
    };
    let err = |s: &FitSettings, p: &ProfileSettings| match profile(&exp, s, p) {
        Err(FitError::Settings(m)) => m.to_string(),
        other => panic!("expected a settings error, got {:?}", other.map(|_| ())),
    };
    let d = FitSettings::default();
    assert!(err(&d, &named(&["gama"])).contains("did you mean gamma?"));
    assert!(err(&d, &named(&["tau_us"])).contains("law laplacian has no parameter tau_us"));
    let dashpot = FitSettings {
        parameters: ParameterSettings {
            law: Law::Dashpot,
            ..Default::default()
        },
        ..FitSettings::default()
    };
    assert!(err(&dashpot, &named(&["alpha"])).contains("its parameters: gamma"));
    let bad_grid = ProfileSettings {
        width_sd: -1.0,
        ..ProfileSettings::default()
    };
    assert!(err(&d, &bad_grid).contains("width_sd"));
}

fn granfit(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granfit"))
        .args(args)
        .output()
        .expect("run granfit")
}

fn steel_01() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/paper/steel-01.toml")
}

#[test]
fn cli_writes_the_document_and_figures() {
    let m = steel_01();
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("profile-cli");
    let _ = std::fs::remove_dir_all(&out);
    let o = granfit(&[
        "profile",
        m.to_str().unwrap(),
        "--params",
        "gamma",
        "--points",
        "3",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: Value = serde_json::from_slice(&o.stdout).unwrap();
    let ps = doc["parameters"].as_array().unwrap();
    assert_eq!(ps.len(), 1);
    let g = &ps[0];
    assert_eq!(g["name"], "gamma");
    let est = g["estimate"].as_f64().unwrap();
    let [lo, hi] = [0, 1].map(|k| g["interval_95"][k].as_f64().unwrap());
    let [wlo, whi] = [0, 1].map(|k| g["wald_95"][k].as_f64().unwrap());
    assert!(lo < est && est < hi && wlo < est && est < whi);
    let profile = g["profile"].as_array().unwrap();
    assert_eq!(profile.len(), 7);
    let values: Vec<f64> = profile.iter().map(|p| p[0].as_f64().unwrap()).collect();
    assert!(values.windows(2).all(|w| w[0] < w[1]), "{values:?}");
    assert!(profile.iter().all(|p| p[1].as_f64().unwrap() > 0.0));
    let saved: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("profile.json")).unwrap()).unwrap();
    assert_eq!(saved, doc);
    for ext in ["svg", "png"] {
        let f = out.join(format!("profile-gamma.{ext}"));
        assert!(
            std::fs::metadata(&f).unwrap().len() > 1000,
            "{}",
            f.display()
        );
    }
}

#[test]
fn cli_rejects_bad_input_with_exit_code_2() {
    let m = steel_01();
    let m = m.to_str().unwrap();
    for (args, says) in [
        (
            vec!["profile", m, "--params", "alpah"],
            "did you mean alpha?",
        ),
        (
            vec!["profile", m, "--params", "tau_us"],
            "has no parameter tau_us",
        ),
        (vec!["profile", m, "--width-sd", "0"], "width_sd"),
        (vec!["profile", "no-such.toml"], "no-such.toml"),
    ] {
        let o = granfit(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}
