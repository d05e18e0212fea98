//! Real-recording defects: a trigger-time offset (the file's t = 0 is not the striker's first
//! contact) and a baseline offset per sensor. Synthetic data from `granfit::io::synth` with
//! `t_true = time_us + trigger_offset_us` and `F = F_clean(t_true) + baseline + σε`.
//!
//! * the t₀ column of the Jacobian against finite differences;
//! * with `fit_trigger` and the pre-pulse baseline rule (α, γ) are recovered within the targets
//!   of the bundled-data recovery (|Δα| ≤ 0.02, |Δγ/γ| ≤ 2 %) and t₀ within 4 sd; without
//!   them the estimates are off by many standard errors;
//! * baselines are estimated within their standard errors, and a recording that starts too
//!   late for one says so;
//! * pooled fits keep a t₀ per experiment; L-BFGS agrees with Gauss–Newton.

use crate::fit_support;

use fit_support::assert_close;
use granfit::chain::material::Material;
use granfit::estimate::objective::{BaselineRule, BaselineStatus, ObjectiveSettings, Target};
use granfit::estimate::ParameterSettings;
use granfit::estimate::SolverSettings;
use granfit::estimate::StartSettings;
use granfit::estimate::{fit_experiment, fit_pooled, FitError, FitReport, FitSettings, FitStatus};
use granfit::estimate::{SolverKind, DEFAULT_TRIGGER_BOUNDS_US};
use granfit::io::synth::Truth;
use granfit::io::Experiment;
use granfit::LawParam;
use granfit::{Params, SimSettings, Simulator};

const STEEL: Params = Params::new(1.81, -5.58);

/// A recording with a trigger offset (µs) and a per-sensor baseline of mean `baseline_sigmas`
/// and spread `spread_sigmas` noise levels (σ = 1 % of the largest clean peak).
fn recording(
    material: Material,
    v: f64,
    truth: Params,
    offset_us: f64,
    baseline_sigmas: f64,
    spread_sigmas: f64,
    seed: u64,
) -> (Experiment, Truth) {
    fit_support::recording(
        "rec",
        material,
        v,
        truth,
        0.01,
        offset_us,
        baseline_sigmas,
        spread_sigmas,
        seed,
    )
}

fn real_recording_settings() -> FitSettings {
    FitSettings::for_recording(BaselineRule::default(), true)
}

fn without_corrections() -> FitSettings {
    FitSettings {
        objective: ObjectiveSettings {
            baseline: BaselineRule::None,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// The larger of |α̂ − α| and |γ̂ − γ| in the fit's own standard errors.
fn worst_z(r: &FitReport, truth: Params) -> f64 {
    let za = (r.alpha().value - truth.value(LawParam::Alpha)) / r.alpha().std.unwrap();
    let zg = (r.gamma().value - truth.value(LawParam::Gamma)) / r.gamma().std.unwrap();
    za.abs().max(zg.abs())
}

#[test]
fn trigger_column_matches_finite_differences() {
    let (e, _) = recording(Material::steel(), 1.77, STEEL, 0.5, 1.0, 0.5, 3);
    let target = Target::new(&e, &ObjectiveSettings::default()).unwrap();
    let mut sim = Simulator::new(
        &e.scene(),
        SimSettings {
            rtol: 1e-11,
            ..Default::default()
        },
    )
    .unwrap();
    let p = Params::new(1.7, -5.2);
    for t0 in [0.0, 0.37, -1.3] {
        let ev = target.evaluate_with(&sim.run(p, &target.request_at(t0, true)).unwrap(), true);
        let col = ev.trigger_column.clone().unwrap();
        assert!(ev.jacobian.is_some());
        let h = 2e-3;
        let mut at = |t: f64| {
            let s = sim.run(p, &target.request_at(t, false)).unwrap();
            target.evaluate_with(&s, false).residuals
        };
        let (rp, rm) = (at(t0 + h), at(t0 - h));
        let fd = (rp - rm) / (2.0 * h);
        let err = (&fd - &col).norm() / fd.norm();
        let (g_fd, g) = (fd.dot(&ev.residuals), col.dot(&ev.residuals));
        println!(
            "t0 = {t0}: relative error of the t0 column {err:.2e}, gradient {g:.6e} vs FD {g_fd:.6e}"
        );
        assert!(err < 2e-3, "t0 = {t0}: t0 column relative error {err:.2e}");
        assert!(
            (g - g_fd).abs() <= 2e-3 * g_fd.abs(),
            "t0 = {t0}: gradient {g} vs FD {g_fd}"
        );
        // The forward evaluation gives the same column (it needs no sensitivities).
        let fwd = target.evaluate_with(&sim.run(p, &target.request_at(t0, false)).unwrap(), true);
        assert!(fwd.jacobian.is_none());
        assert!((fwd.trigger_column.unwrap() - &col).amax() < 1e-9);
    }
    // At t0 = 0 the shifted request is the target's own.
    assert_eq!(target.request_at(0.0, true), target.request);
}

#[test]
fn offset_and_baseline_are_recovered_with_the_corrections_and_biased_without() {
    println!("case                         corrections: Δα (z)     Δγ/γ (z)   t0 (z)  | none: z | t0 only: z");
    for (i, (material, v, truth, offset, base, spread)) in [
        (Material::steel(), 1.77, STEEL, 0.5, 1.0, 0.5),
        (Material::steel(), 1.55, STEEL, -1.0, 2.0, 0.5),
        (
            Material::brass(),
            1.40,
            Params::new(1.85, -6.84),
            0.5,
            0.5,
            0.2,
        ),
        (
            Material::ptfe(),
            1.04,
            Params::new(1.68, -1.56),
            -1.0,
            1.0,
            0.5,
        ),
        // α < 1: finite-difference Jacobian in (α, γ), the interpolant's derivative in t₀.
        (
            Material::steel(),
            1.55,
            Params::new(0.8, -4.0),
            0.5,
            1.0,
            0.5,
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let name = format!("{} v={v} t0={offset} baseline={base}σ", material.name);
        let (e, _) = recording(material, v, truth, offset, base, spread, 70 + i as u64);
        let r = fit_experiment(&e, &real_recording_settings()).unwrap();
        assert_eq!(r.status, FitStatus::Converged, "{name}");
        let t = *r.trigger_offset().expect("a fitted trigger offset");
        let (sa, sg, st) = (
            r.alpha().std.unwrap(),
            r.gamma().std.unwrap(),
            t.std.unwrap(),
        );
        let none = fit_experiment(&e, &without_corrections()).unwrap();
        let trigger_only = fit_experiment(
            &e,
            &FitSettings {
                parameters: ParameterSettings {
                    fit_trigger: true,
                    ..without_corrections().parameters.clone()
                },
                ..without_corrections()
            },
        )
        .unwrap();
        println!(
            "{name:<28} {:+.4} ({:+.1})  {:+.2} % ({:+.1})  {:+.3} ({:+.1}) | {:.1} | {:.1}",
            r.alpha().value - truth.value(LawParam::Alpha),
            (r.alpha().value - truth.value(LawParam::Alpha)) / sa,
            100.0 * (r.gamma().value - truth.value(LawParam::Gamma))
                / truth.value(LawParam::Gamma).abs(),
            (r.gamma().value - truth.value(LawParam::Gamma)) / sg,
            t.value - offset,
            (t.value - offset) / st,
            worst_z(&none, truth),
            worst_z(&trigger_only, truth)
        );
        // With both corrections: the bundled-data targets, and honest standard errors.
        assert_close(
            &format!("{name}: alpha"),
            r.alpha().value,
            truth.value(LawParam::Alpha),
            0.02,
        );
        assert_close(
            &format!("{name}: gamma"),
            r.gamma().value,
            truth.value(LawParam::Gamma),
            0.02 * truth.value(LawParam::Gamma).abs(),
        );
        assert!(worst_z(&r, truth) < 4.0, "{name}: {r:?}");
        assert_close(&format!("{name}: t0"), t.value, offset, 4.0 * st);
        assert_eq!(r.trigger_offsets.len(), 1);
        assert_eq!(t.bound, None);
        // Without them the estimates are off by many standard errors.
        assert!(
            worst_z(&none, truth) > 5.0,
            "{name}: without corrections only {:.1} sd off",
            worst_z(&none, truth)
        );
        assert!(none.trigger_offsets.is_empty());
        // The baseline matters as well: with t0 fitted but the baseline ignored, still biased.
        assert!(
            worst_z(&trigger_only, truth) > 3.0,
            "{name}: trigger only, {:.1} sd off",
            worst_z(&trigger_only, truth)
        );
    }
}

#[test]
fn baselines_are_estimated_and_a_late_start_is_reported() {
    let (e, truth) = recording(Material::steel(), 1.55, STEEL, 0.5, 2.0, 0.5, 81);
    let target = Target::new(&e, &ObjectiveSettings::default()).unwrap();
    for (b, st) in target.baselines().iter().zip(&truth.sensors) {
        assert_eq!(b.status, BaselineStatus::Estimated);
        assert!(b.samples >= 150, "bead {}: {} samples", b.bead, b.samples);
        assert_close(
            &format!("baseline of bead {}", b.bead),
            b.value_n,
            st.baseline_n,
            4.0 * b.std_n,
        );
        // The noise's own level: σ/√n.
        assert_close(
            "baseline sd",
            b.std_n * (b.samples as f64).sqrt(),
            truth.noise_sigma_n,
            0.15 * truth.noise_sigma_n,
        );
    }
    // Zero-baseline data: a noise-level mean.
    let (z, _) = recording(Material::steel(), 1.55, STEEL, 0.0, 0.0, 0.0, 82);
    for b in Target::new(&z, &ObjectiveSettings::default())
        .unwrap()
        .baselines()
    {
        assert!(b.value_n.abs() < 4.0 * b.std_n, "{b:?}");
    }
    // BaselineRule::None leaves the recording alone.
    let off = ObjectiveSettings {
        baseline: BaselineRule::None,
        ..Default::default()
    };
    let t_off = Target::new(&e, &off).unwrap();
    assert!(t_off
        .baselines()
        .iter()
        .all(|b| b.status == BaselineStatus::Off && b.value_n == 0.0));
    let y = e.traces.as_ref().unwrap().column(9).unwrap();
    let s0 = &t_off.sensors[0];
    assert_eq!(s0.force[0], y[s0.first_sample]);
    let s1 = &target.sensors[0];
    assert!((s1.force[0] - (y[s1.first_sample] - s1.baseline.value_n)).abs() < 1e-12);

    // A recording that starts 2 µs before bead 9's window: too few samples for its baseline.
    let start = target.sensors[0].window_us.0 - 2.0;
    let mut late = e.clone();
    let tr = late.traces.as_mut().unwrap();
    let k = tr.time_us.partition_point(|&t| t < start);
    tr.time_us.drain(..k);
    for c in &mut tr.forces {
        c.drain(..k);
    }
    let r = fit_experiment(&late, &real_recording_settings()).unwrap();
    let b9 = r.baselines[0][0];
    assert_eq!((b9.bead, b9.status), (9, BaselineStatus::TooFewSamples));
    assert_eq!(b9.value_n, 0.0);
    assert!(b9.samples < 20);
    assert!(r.baselines[0][1..]
        .iter()
        .all(|b| b.status == BaselineStatus::Estimated));
    let notes = r.notes();
    assert_eq!(notes.len(), 1, "{notes:?}");
    assert!(
        notes[0].contains("bead 9") && notes[0].contains("assumed 0"),
        "{notes:?}"
    );
}

#[test]
fn pooled_fits_keep_a_trigger_offset_per_experiment() {
    let (a, _) = recording(Material::steel(), 1.55, STEEL, 0.5, 1.0, 0.5, 91);
    let (b, _) = recording(Material::steel(), 1.04, STEEL, -1.0, 1.0, 0.5, 92);
    let s = real_recording_settings();
    let ja = fit_experiment(&a, &s).unwrap();
    let jb = fit_experiment(&b, &s).unwrap();
    let pooled = fit_pooled(&[&a, &b], &s, &[&ja, &jb]).unwrap();
    assert_eq!(pooled.status, FitStatus::Converged);
    assert_eq!(pooled.trigger_offsets.len(), 2);
    for (t, truth) in pooled.trigger_offsets.iter().zip([0.5, -1.0]) {
        assert_close("pooled t0", t.value, truth, 4.0 * t.std.unwrap());
    }
    assert_close(
        "pooled alpha",
        pooled.alpha().value,
        STEEL.value(LawParam::Alpha),
        0.02,
    );
    assert_close(
        "pooled gamma",
        pooled.gamma().value,
        STEEL.value(LawParam::Gamma),
        0.02 * STEEL.value(LawParam::Gamma).abs(),
    );
    assert!(worst_z(&pooled, STEEL) < 4.0, "{pooled:?}");
    assert_eq!(pooled.baselines.len(), 2);
    // Started from the combination of the joint fits (their t0 included): a few simulations.
    assert!(
        pooled.simulations <= 6,
        "pooled fit took {} simulations",
        pooled.simulations
    );
    // Cold (start scan and t0 estimates), to the same point.
    let cold = fit_pooled(&[&a, &b], &s, &[]).unwrap();
    assert!((cold.alpha().value - pooled.alpha().value).abs() < 0.2 * pooled.alpha().std.unwrap());
    for (c, p) in cold.trigger_offsets.iter().zip(&pooled.trigger_offsets) {
        assert!((c.value - p.value).abs() < 0.2 * p.std.unwrap());
    }
}

#[test]
fn lbfgs_and_given_starts_fit_the_trigger_too() {
    let truth = Params::new(1.85, -6.84);
    let (e, _) = recording(Material::brass(), 1.40, truth, -1.0, 1.0, 0.5, 95);
    let gn = fit_experiment(&e, &real_recording_settings()).unwrap();
    let lb = fit_experiment(
        &e,
        &FitSettings {
            solver: SolverSettings {
                kind: SolverKind::Lbfgs,
                ..real_recording_settings().solver
            },
            ..real_recording_settings()
        },
    )
    .unwrap();
    assert_eq!(lb.status, FitStatus::Converged);
    let (tg, tl) = (gn.trigger_offset().unwrap(), lb.trigger_offset().unwrap());
    assert!((lb.alpha().value - gn.alpha().value).abs() < 0.2 * gn.alpha().std.unwrap());
    assert!((lb.gamma().value - gn.gamma().value).abs() < 0.2 * gn.gamma().std.unwrap());
    assert!((tl.value - tg.value).abs() < 0.2 * tg.std.unwrap());
    // A given (α, γ) start: t0 starts from its one-step estimate there; a given t0 start too.
    for trigger_start_us in [None, Some(vec![2.0])] {
        let r = fit_experiment(
            &e,
            &FitSettings {
                start: StartSettings {
                    params: Some(Params::new(1.5, -6.0)),
                    trigger_us: trigger_start_us.clone(),
                },
                ..real_recording_settings()
            },
        )
        .unwrap();
        assert_eq!(r.status, FitStatus::Converged);
        if let Some(t) = &trigger_start_us {
            assert_eq!(&r.trigger_start_us, t);
        }
        assert!((r.alpha().value - gn.alpha().value).abs() < 0.2 * gn.alpha().std.unwrap());
        assert!((r.trigger_offset().unwrap().value - tg.value).abs() < 0.2 * tg.std.unwrap());
    }
}

#[test]
fn trigger_settings_are_validated() {
    assert_eq!(
        FitSettings::default().parameters.trigger_bounds_us,
        DEFAULT_TRIGGER_BOUNDS_US
    );
    for bad in [
        FitSettings {
            parameters: ParameterSettings {
                trigger_bounds_us: (1.0, -1.0),
                ..real_recording_settings().parameters.clone()
            },
            ..real_recording_settings()
        },
        FitSettings {
            parameters: ParameterSettings {
                trigger_bounds_us: (f64::NAN, 1.0),
                ..real_recording_settings().parameters.clone()
            },
            ..real_recording_settings()
        },
        FitSettings {
            start: StartSettings {
                trigger_us: Some(vec![7.0]),
                ..real_recording_settings().start.clone()
            },
            ..real_recording_settings()
        },
        {
            let mut s = real_recording_settings();
            s.parameters.tolerances.trigger_us = 0.0;
            s
        },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
    }
    // One trigger start per experiment.
    let (e, _) = recording(Material::steel(), 1.55, STEEL, 0.5, 1.0, 0.5, 96);
    let s = FitSettings {
        start: StartSettings {
            trigger_us: Some(vec![0.0, 0.0]),
            ..real_recording_settings().start.clone()
        },
        ..real_recording_settings()
    };
    assert!(matches!(
        fit_experiment(&e, &s),
        Err(FitError::Settings(m)) if m.to_string().contains("one per experiment")
    ));
}
