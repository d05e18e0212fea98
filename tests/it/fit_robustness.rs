//! Fits that end on a bound say so; trial points whose simulation fails (or is not finite) are
//! rejected and the step shortened; a start that cannot be simulated is an error, not NaN.

use crate::fit_support;

use fit_support::synth;
use granfit::chain::material::Material;
use granfit::chain::simulate::{Request, SimError, Simulation};
use granfit::estimate::fit::problem::{Evaluator, Member};
use granfit::estimate::objective::{ObjectiveSettings, Target};
use granfit::estimate::ParameterSettings;
use granfit::estimate::SolverSettings;
use granfit::estimate::StartSettings;
use granfit::estimate::{
    fit_experiment, fit_members, BoundSide, Bounds, FitError, FitSettings, FitStatus,
};
use granfit::LawParam;
use granfit::{Params, SimSettings, Simulator};
use std::time::Instant;

#[test]
fn a_fit_that_ends_on_a_bound_is_flagged() {
    // Weak damping (γ = −0.3) fitted with γ ≤ −1: γ̂ sits on its upper bound.
    let (e, _) = synth(
        "weak",
        Material::steel(),
        1.55,
        Params::new(1.81, -0.3),
        0.01,
        51,
    );
    let s = FitSettings {
        parameters: ParameterSettings {
            bounds: Bounds::default()
                .with(LawParam::Alpha, (0.5, 3.0))
                .with(LawParam::Gamma, (-50.0, -1.0)),
            ..Default::default()
        },
        ..Default::default()
    };
    let r = fit_experiment(&e, &s).unwrap();
    assert_eq!(r.gamma().bound, Some(BoundSide::Upper), "{r:?}");
    assert_eq!(r.gamma().value, -1.0);
    assert!(
        r.gamma().std.is_some_and(|v| v.is_finite() && v > 0.0),
        "one-sided sd kept"
    );
    // With γ held on its bound the best α is far from the truth (here on its own lower
    // bound): whichever, its flag matches its value.
    let on_a_bound = r.alpha().value <= 0.5 + 1e-7 || r.alpha().value >= 3.0 - 1e-7;
    assert_eq!(r.alpha().bound.is_some(), on_a_bound, "{r:?}");
    // The step is the box-constrained one: the fit gets below the point an α-only-upwards
    // step would stop at (the fallback start α = 1.2 at γ = −1).
    let s12 = FitSettings {
        start: StartSettings {
            params: Some(Params::new(1.2, -1.0)),
            ..s.clone().start.clone()
        },
        solver: SolverSettings {
            max_iterations: 1,
            ..s.clone().solver
        },
        ..s.clone()
    };
    let stuck = fit_experiment(&e, &s12).unwrap();
    assert!(r.cost <= stuck.cost, "{} vs {}", r.cost, stuck.cost);

    // α bounded below the truth: α̂ on its upper bound.
    let (e, _) = synth(
        "steel",
        Material::steel(),
        1.55,
        Params::new(1.81, -5.58),
        0.01,
        52,
    );
    let s = FitSettings {
        parameters: ParameterSettings {
            bounds: Bounds::default()
                .with(LawParam::Alpha, (0.5, 1.5))
                .with(LawParam::Gamma, (-50.0, -1e-6)),
            ..Default::default()
        },
        ..Default::default()
    };
    let r = fit_experiment(&e, &s).unwrap();
    assert_eq!(r.alpha().bound, Some(BoundSide::Upper), "{r:?}");
    assert!((r.alpha().value - 1.5).abs() < 1e-12, "{r:?}");
    assert!(r.alpha().std.is_some());
    assert!(r.status == FitStatus::Converged, "{:?}", r.status);

    // An interior fit has no flags.
    let r = fit_experiment(&e, &FitSettings::default()).unwrap();
    assert_eq!((r.alpha().bound, r.gamma().bound), (None, None));
}

/// The simulator, failing (or returning NaN forces) on chosen calls.
struct Flaky {
    inner: Simulator,
    calls: usize,
    fail_on: Vec<usize>,
    nan_on: Vec<usize>,
    /// Fail whenever α exceeds this.
    fail_above_alpha: f64,
}

impl Evaluator for Flaky {
    fn simulate(&mut self, p: Params, req: &Request, rtol: f64) -> Result<Simulation, SimError> {
        self.calls += 1;
        if self.fail_on.contains(&self.calls) || p.value(LawParam::Alpha) > self.fail_above_alpha {
            return Err(SimError::Settings(format!(
                "injected failure (call {})",
                self.calls
            )));
        }
        let mut sim = self.inner.simulate(p, req, rtol)?;
        if self.nan_on.contains(&self.calls) {
            sim.force.column_mut(0).fill(f64::NAN);
        }
        Ok(sim)
    }
}

fn flaky_fit(
    e: &granfit::io::Experiment,
    fail_on: Vec<usize>,
    nan_on: Vec<usize>,
    fail_above_alpha: f64,
    start: Params,
) -> Result<granfit::estimate::FitReport, FitError> {
    let target = Target::new(e, &ObjectiveSettings::default()).unwrap();
    let flaky = Flaky {
        inner: Simulator::new(&e.scene(), SimSettings::default()).unwrap(),
        calls: 0,
        fail_on,
        nan_on,
        fail_above_alpha,
    };
    let members = vec![Member {
        target,
        evaluator: Box::new(flaky),
    }];
    let s = FitSettings {
        start: StartSettings {
            params: Some(start),
            ..Default::default()
        },
        ..Default::default()
    };
    fit_members("flaky".into(), "steel".into(), members, &s, Instant::now())
}

fn all_finite(r: &granfit::estimate::FitReport) -> bool {
    [r.alpha().value, r.gamma().value, r.cost, r.correlation]
        .iter()
        .chain(r.alpha().std.iter())
        .chain(r.gamma().std.iter())
        .all(|v| v.is_finite())
}

#[test]
fn failed_trial_points_are_rejected_and_the_step_shortened() {
    let truth = Params::new(1.81, -5.58);
    let (e, _) = synth("steel", Material::steel(), 1.55, truth, 0.01, 53);
    let start = Params::new(1.5, -5.0);
    // Call 1 is the start; calls 2 and 3 are the first trial points (full and half step).
    let r = flaky_fit(&e, vec![2, 3], vec![], f64::INFINITY, start).unwrap();
    assert_eq!(r.failed_simulations, 2, "{r:?}");
    assert_eq!(r.status, FitStatus::Converged);
    assert!(all_finite(&r));
    assert!(
        (r.alpha().value - truth.value(LawParam::Alpha)).abs() < 0.02
            && (r.gamma().value - truth.value(LawParam::Gamma)).abs() < 0.1
    );

    // A trial whose forces are NaN is a failure too.
    let r = flaky_fit(&e, vec![], vec![2], f64::INFINITY, start).unwrap();
    assert_eq!(r.failed_simulations, 1, "{r:?}");
    assert_eq!(r.status, FitStatus::Converged);
    assert!(all_finite(&r));

    // A region where every simulation fails: the steps stay out of it.
    let r = flaky_fit(&e, vec![], vec![], 1.83, Params::new(1.4, -6.5)).unwrap();
    assert!(r.alpha().value <= 1.83 && all_finite(&r), "{r:?}");
    assert!(
        (r.alpha().value - truth.value(LawParam::Alpha)).abs() < 0.02,
        "{r:?}"
    );
}

#[test]
fn a_start_that_cannot_be_simulated_is_an_error() {
    let (e, _) = synth(
        "steel",
        Material::steel(),
        1.55,
        Params::new(1.81, -5.58),
        0.01,
        54,
    );
    match flaky_fit(&e, vec![1], vec![], f64::INFINITY, Params::new(1.5, -5.0)) {
        Err(FitError::Start(msg)) => assert!(msg.contains("injected failure"), "{msg}"),
        other => panic!("expected a start error, got {other:?}"),
    }
}

#[test]
fn settings_are_validated() {
    let bad = [
        FitSettings {
            parameters: ParameterSettings {
                bounds: Bounds::default()
                    .with(LawParam::Alpha, (3.0, 0.5))
                    .with(LawParam::Gamma, (-50.0, -1e-6)),
                ..Default::default()
            },
            ..Default::default()
        },
        FitSettings {
            solver: SolverSettings {
                rtol: 0.0,
                ..Default::default()
            },
            ..Default::default()
        },
        FitSettings {
            solver: SolverSettings {
                final_rtol: 1e-5,
                rtol: 1e-7,
                ..Default::default()
            },
            ..Default::default()
        },
        FitSettings {
            start: StartSettings {
                params: Some(Params::new(5.0, -5.0)),
                ..Default::default()
            },
            ..Default::default()
        },
        FitSettings {
            objective: ObjectiveSettings {
                sensors: Some(vec![]),
                ..Default::default()
            },
            ..Default::default()
        },
    ];
    for s in bad {
        assert!(s.validate().is_err(), "{s:?}");
    }
    assert!(FitSettings::default().validate().is_ok());
    let (e, _) = synth(
        "steel",
        Material::steel(),
        1.55,
        Params::new(1.81, -5.58),
        0.01,
        55,
    );
    let s = FitSettings {
        objective: ObjectiveSettings {
            sensors: Some(vec![9, 17]),
            ..Default::default()
        },
        ..Default::default()
    };
    match fit_experiment(&e, &s) {
        Err(FitError::Objective(err)) => assert!(err.to_string().contains("17"), "{err}"),
        other => panic!("expected a missing-sensor error, got {other:?}"),
    }
}
