//! Recovery of (α, γ) — and of the nuisance where it is fitted — from lab-like recordings
//! (`tests/fit_support/lab.rs`: simulated at the true velocity, filtered by the true RC, the
//! synth's gains, baselines and trigger offset, AR(1) noise), each impairment alone and all
//! together: every estimate within 3 of its reported standard errors of the truth (a 3-sd
//! band holds a correct estimate 99.7 % of the time; each test is one fixed seed).

use crate::fit_support;

use fit_support::lab::{z, Lab};
use granfit::estimate::ParameterSettings;
use granfit::estimate::{fit_experiment, FitReport, FitSettings, FitStatus};
use granfit::LawParam;

const Z_MAX: f64 = 3.0;

fn fit(lab: &Lab, settings: &FitSettings, seed: u64) -> FitReport {
    let (e, _) = lab.recording(seed);
    let r = fit_experiment(&e, settings).expect("fit");
    assert_eq!(r.status, FitStatus::Converged, "{}", r.name);
    r
}

/// α and γ within `Z_MAX` sd of the truth; returns their z-scores.
fn check_theta(what: &str, lab: &Lab, r: &FitReport) -> [f64; 2] {
    let za = z(
        r.alpha().value,
        r.alpha().std,
        lab.params.value(LawParam::Alpha),
    );
    let zg = z(
        r.gamma().value,
        r.gamma().std,
        lab.params.value(LawParam::Gamma),
    );
    println!(
        "{what}: alpha {:.4} ± {:.4} (z {za:+.2}), gamma {:.4} ± {:.4} (z {zg:+.2}); {} sims, {:.0} ms; {}",
        r.alpha().value,
        r.alpha().std.unwrap(),
        r.gamma().value,
        r.gamma().std.unwrap(),
        r.simulations,
        r.seconds * 1e3,
        r.goodness_of_fit.as_ref().unwrap().verdict
    );
    assert!(za.abs() <= Z_MAX, "{what}: alpha z = {za}");
    assert!(zg.abs() <= Z_MAX, "{what}: gamma z = {zg}");
    [za, zg]
}

#[test]
fn velocity_three_percent_off_with_its_sd_stated() {
    let lab = Lab {
        velocity_error: 0.03,
        velocity_sd_rel: Some(0.03),
        ..Lab::steel()
    };
    let r = fit(&lab, &FitSettings::default(), 11);
    check_theta("velocity +3 %", &lab, &r);
    let v = &r.nuisances[0].velocity_m_s;
    let zv = z(v.value, v.std, lab.v_true());
    println!(
        "  velocity {:.5} ± {:.5} (true {:.5}, z {zv:+.2})",
        v.value,
        v.std.unwrap(),
        lab.v_true()
    );
    assert!(zv.abs() <= Z_MAX, "velocity z = {zv}");
    // The data determine the velocity far better than the stated 3 %.
    assert!(v.std.unwrap() < 0.2 * 0.03 * lab.v_stated);
}

#[test]
fn known_rc_of_one_millisecond() {
    let lab = Lab {
        rc_true_us: Some(1000.0),
        rc_stated_us: Some(1000.0),
        ..Lab::steel()
    };
    let r = fit(&lab, &FitSettings::default(), 12);
    check_theta("RC 1000 µs known", &lab, &r);
    assert_eq!(r.nuisances[0].rc_us.unwrap().value, 1000.0);
    assert!(r.nuisances[0].rc_us.unwrap().std.is_none());
}

#[test]
fn rc_fitted_with_a_prior() {
    let lab = Lab {
        rc_true_us: Some(1000.0),
        rc_stated_us: Some(1200.0),
        rc_sd_us: Some(300.0),
        ..Lab::steel()
    };
    let r = fit(&lab, &FitSettings::default(), 13);
    check_theta("RC 1000 µs, stated 1200 ± 300", &lab, &r);
    let rc = r.nuisances[0].rc_us.unwrap();
    let zr = z(rc.value, rc.std, 1000.0);
    println!(
        "  rc {:.1} ± {:.1} µs (z {zr:+.2})",
        rc.value,
        rc.std.unwrap()
    );
    assert!(zr.abs() <= Z_MAX, "rc z = {zr}");
}

#[test]
fn gains_three_percent_with_gain_sd_stated() {
    let lab = Lab {
        gain_sd: 0.03,
        gain_sd_stated: Some(0.03),
        ..Lab::steel()
    };
    let (e, truth) = lab.recording(14);
    let r = fit_experiment(&e, &FitSettings::default()).unwrap();
    check_theta("gains N(1, 3 %)", &lab, &r);
    for ((bead, g), t) in r.nuisances[0].gains.iter().zip(&truth.sensors) {
        assert_eq!(*bead, t.bead);
        let zg = z(g.value, g.std, t.gain);
        assert!(zg.abs() <= Z_MAX, "gain of bead {bead}: z = {zg}");
    }
}

#[test]
fn trigger_offset_of_0p4_us() {
    let lab = Lab {
        trigger_us: 0.4,
        ..Lab::steel()
    };
    let s = FitSettings {
        parameters: ParameterSettings {
            fit_trigger: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let r = fit(&lab, &s, 15);
    check_theta("trigger 0.4 µs", &lab, &r);
    let t = r.trigger_offset().unwrap();
    assert!(z(t.value, t.std, 0.4).abs() <= Z_MAX);
}

#[test]
fn baselines() {
    let lab = Lab {
        baseline_sigmas: (3.0, 2.0),
        ..Lab::steel()
    };
    let r = fit(&lab, &FitSettings::default(), 16);
    check_theta("baselines", &lab, &r);
}

#[test]
fn ar1_noise_rho_0p8() {
    let lab = Lab {
        rho: 0.8,
        ..Lab::steel()
    };
    let r = fit(&lab, &FitSettings::default(), 17);
    check_theta("AR(1) noise, rho 0.8", &lab, &r);
    let n = &r.noise[0][0];
    assert!((n.rho - 0.8).abs() < 0.1, "noise rho {}", n.rho);
}

#[test]
fn everything_together() {
    let lab = Lab {
        velocity_error: -0.02,
        velocity_sd_rel: Some(0.02),
        gain_sd: 0.03,
        gain_sd_stated: Some(0.03),
        rc_true_us: Some(1000.0),
        rc_stated_us: Some(900.0),
        rc_sd_us: Some(200.0),
        trigger_us: 0.4,
        baseline_sigmas: (3.0, 2.0),
        rho: 0.8,
        ..Lab::steel()
    };
    let s = FitSettings {
        parameters: ParameterSettings {
            fit_trigger: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let r = fit(&lab, &s, 18);
    check_theta("everything together", &lab, &r);
    let v = &r.nuisances[0].velocity_m_s;
    assert!(z(v.value, v.std, lab.v_true()).abs() <= Z_MAX);
    let b = r.budget.unwrap();
    println!("  budget alpha {:?}", b.alpha);
    println!("  budget gamma {:?}", b.gamma);
    assert!(r.goodness_of_fit.as_ref().unwrap().explains);
}

/// A pooled fit of two experiments recorded with the same eight sensors (the same true gains,
/// 3 % off, `gain_sd = 0.03` stated), at two impact velocities each 2 % off with its sd stated:
/// with `shared_gains` there is one gain per sensor bead, shared by both experiments (8 gain
/// parameters, not 16), each velocity stays its experiment's own, and α, γ, every gain and both
/// velocities are recovered within 3 sd.
#[test]
fn pooled_fit_with_gains_shared_by_the_same_sensors() {
    use granfit::estimate::{fit_pooled, ParameterKind};
    let lab = |v_stated: f64, velocity_error: f64| Lab {
        v_stated,
        velocity_error,
        velocity_sd_rel: Some(0.02),
        gain_sd: 0.03,
        gain_sd_stated: Some(0.03),
        seed: 77,
        ..Lab::steel()
    };
    let labs = [lab(1.55, 0.015), lab(1.40, -0.01)];
    let recs: Vec<_> = labs
        .iter()
        .zip([31, 32])
        .map(|(l, s)| l.recording(s))
        .collect();
    // The same physical sensors: the synthetic gains of the two recordings agree.
    let gains = |k: usize| -> Vec<f64> { recs[k].1.sensors.iter().map(|s| s.gain).collect() };
    assert_eq!(gains(0), gains(1));
    assert!(gains(0).iter().any(|g| (g - 1.0).abs() > 0.01));
    let settings = FitSettings {
        parameters: ParameterSettings {
            shared_gains: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let exps: Vec<_> = recs.iter().map(|(e, _)| e).collect();
    let r = fit_pooled(&exps, &settings, &[]).expect("pooled fit");
    assert_eq!(r.status, FitStatus::Converged);
    let n_gains = r
        .parameters
        .iter()
        .filter(|p| matches!(p.kind, ParameterKind::Gain { .. }))
        .count();
    assert_eq!(n_gains, 8, "one gain per sensor bead");
    check_theta("pooled, shared gains", &labs[0], &r);
    assert_eq!(r.nuisances.len(), 2);
    for (k, (l, n)) in labs.iter().zip(&r.nuisances).enumerate() {
        let v = &n.velocity_m_s;
        let zv = z(v.value, v.std, l.v_true());
        println!(
            "  velocity {k}: {:.5} (true {:.5}, z {zv:+.2})",
            v.value,
            l.v_true()
        );
        assert!(zv.abs() <= Z_MAX, "velocity {k}: z = {zv}");
        for ((bead, g), truth) in n.gains.iter().zip(gains(0)) {
            let zg = z(g.value, g.std, truth);
            assert!(zg.abs() <= Z_MAX, "gain of bead {bead}: z = {zg}");
        }
    }
    // Shared: both experiments report the same gain for each bead.
    let values =
        |k: usize| -> Vec<f64> { r.nuisances[k].gains.iter().map(|g| g.1.value).collect() };
    assert_eq!(values(0), values(1));
}
