//! A fit from experiments to report: targets and simulators for the experiments, the
//! parameters their manifests and the settings make, the noise units when there are priors
//! (`docs/model.md` §8, "Priors and noise units"), the
//! optimiser runs ([`super::optimise`]) and the report, built once from the finished run with
//! its standard errors, budget and goodness of fit.

use super::optimise::{optimise, Optimised};
use super::outcome::{FitError, FitStatus};
use super::problem::{FitProblem, Member, Point};
use super::qp::box_qp;
use super::readout::SensorWindow;
use super::report::FitReport;
use super::settings::FitSettings;
use crate::chain::law::LawParam;
use crate::chain::simulate::{SimSettings, Simulation, Simulator};
use crate::estimate::inference::{
    budget, goodness_of_fit, has_nuisances, influence, nuisance_estimates, sandwich_with_priors,
    Block, Budget, GoodnessOfFit, NuisanceEstimates, Uncertainty,
};
use crate::estimate::objective::{Evaluation, Stated, Target};
use crate::estimate::parameters::{Estimate, ParameterLayout};
use crate::io::Experiment;
use crate::settings::SettingsError;
use crate::signal::noise::{ar1_noise, white_noise_std, NoiseEstimate, NoiseSource};
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use std::time::Instant;

/// Fits one experiment (all its sensors jointly, or `settings.objective.sensors`).
pub fn fit_experiment(exp: &Experiment, settings: &FitSettings) -> Result<FitReport, FitError> {
    fit_experiments(&[exp], settings)
}

/// Fits the law's parameters shared by all `exps` (one experiment: an ordinary fit).
pub fn fit_experiments(
    exps: &[&Experiment],
    settings: &FitSettings,
) -> Result<FitReport, FitError> {
    settings.validate()?;
    let started = Instant::now();
    let mut members = Vec::with_capacity(exps.len());
    for exp in exps {
        let target = Target::new(exp, &settings.objective)?;
        let sim = Simulator::new(&exp.scene(), SimSettings::default()).map_err(FitError::Scene)?;
        sim.check_request(&target.request)
            .map_err(FitError::Scene)?;
        members.push(Member {
            target,
            evaluator: Box::new(sim),
        });
    }
    let name = exps
        .iter()
        .map(|e| e.name.as_str())
        .collect::<Vec<_>>()
        .join("+");
    let material = exps
        .first()
        .map(|e| e.chain.material.name.clone())
        .unwrap_or_default();
    fit_members(name, material, members, settings, started)
}

/// Fits a prepared set of members (targets with their evaluators): the engine behind
/// [`fit_experiment`], open for tests that substitute the simulator. `started` is when the fit
/// began (for the report's wall time).
///
/// The parameters come from the members' stated nuisances and `settings`
/// ([`ParameterLayout::for_members`]). With a prior among them the data rows are put in noise
/// units first ([`Target::scale_to_noise`]), each sensor's noise from its pre-pulse samples
/// (at least `settings.uncertainty.min_noise_samples`) or, where there are fewer, from the
/// residuals of a preliminary fit of the same parameters without priors.
pub fn fit_members(
    name: String,
    material: String,
    members: Vec<Member>,
    settings: &FitSettings,
    started: Instant,
) -> Result<FitReport, FitError> {
    settings.validate()?;
    if let (true, Some(t)) = (settings.parameters.fit_trigger, &settings.start.trigger_us) {
        if t.len() != members.len() {
            return Err(SettingsError::TriggerStarts {
                given: t.len(),
                experiments: members.len(),
            }
            .into());
        }
    }
    let stated: Vec<Stated> = members.iter().map(|m| m.target.stated.clone()).collect();
    let layout = ParameterLayout::for_members(&settings.parameters, &stated)?;
    if layout.is_empty() {
        return Err(SettingsError::NothingToFit.into());
    }
    let noise_units = layout.has_priors();
    let (members, noise) = in_noise_units(members, &layout, settings)?;
    let optimised = optimise(
        FitProblem::new(members, layout).with_structure(settings.solver.structure),
        settings,
    )?;
    let head = ReportHead {
        name,
        material,
        started,
        noise_units,
        noise,
    };
    finish(head, optimised, settings)
}

/// Each member's noise estimates (pre-pulse, else from a preliminary fit's residuals) and, when
/// the fit has priors, the members with their data rows scaled to noise units.
type Prepared = (Vec<Member>, Vec<Vec<Option<NoiseEstimate>>>);

/// The noise of every sensor and, with priors in `layout`, the data rows in noise units (see
/// [`fit_members`]).
fn in_noise_units(
    mut members: Vec<Member>,
    layout: &ParameterLayout,
    settings: &FitSettings,
) -> Result<Prepared, FitError> {
    let min = settings.uncertainty.min_noise_samples;
    let mut noise: Vec<Vec<Option<NoiseEstimate>>> = members
        .iter()
        .map(|m| m.target.pre_pulse_noise(min))
        .collect();
    if !layout.has_priors() {
        return Ok((members, noise));
    }
    if noise.iter().flatten().any(Option::is_none) {
        let problem = FitProblem::new(members, layout.without_priors())
            .with_structure(settings.solver.structure);
        let prelim = optimise(problem, settings)?;
        let point = prelim
            .problem
            .point(&prelim.x, settings.solver.final_rtol)
            .map_err(|e| FitError::Solver(format!("the preliminary fit: {e}")))?;
        let targets = prelim.problem.targets();
        fill_from_residuals(&mut noise, &targets, &point.members);
        drop(point);
        members = prelim.problem.into_members();
    }
    for (m, nz) in members.iter_mut().zip(&noise) {
        let sd: Vec<f64> = nz
            .iter()
            .map(|n| n.map_or(f64::NAN, |n| n.long_run_sd()))
            .collect();
        m.target.scale_to_noise(&sd);
    }
    Ok((members, noise))
}

/// Fills the missing noise estimates from the residuals of the evaluations `evals` (the
/// members', at a fit).
fn fill_from_residuals(
    noise: &mut [Vec<Option<NoiseEstimate>>],
    targets: &[Target],
    evals: &[(Simulation, Evaluation)],
) {
    for ((nz, t), (_, ev)) in noise.iter_mut().zip(targets).zip(evals) {
        for ((slot, s), model) in nz.iter_mut().zip(&t.sensors).zip(&ev.readings) {
            if slot.is_none() {
                let e: Vec<f64> = s.force.iter().zip(model).map(|(y, f)| y - f).collect();
                *slot = ar1_noise(&e, NoiseSource::Residuals).or_else(|| {
                    Some(NoiseEstimate {
                        sd_n: white_noise_std(&s.force),
                        rho: 0.0,
                        samples: s.force.len(),
                        source: NoiseSource::SecondDifferences,
                    })
                });
            }
        }
    }
}

/// What the report knows before the run: names, start time, and the noise estimates so far.
struct ReportHead {
    name: String,
    material: String,
    started: Instant,
    /// Whether the data rows were put in noise units.
    noise_units: bool,
    noise: Vec<Vec<Option<NoiseEstimate>>>,
}

/// What the final point says of the estimate's uncertainty and of the model's fit.
struct Inference {
    uncertainty: Option<Uncertainty>,
    budget: Option<Budget>,
    goodness_of_fit: GoodnessOfFit,
    nuisances: Vec<NuisanceEstimates>,
    noise: Vec<Vec<NoiseEstimate>>,
}

/// The uncertainty, budget, goodness of fit and nuisance estimates at the final `point` of
/// `problem` (`noise`: each sensor's noise estimate where known; the others are estimated from
/// the final residuals).
fn inference(
    problem: &FitProblem,
    point: &Point,
    targets: &[Target],
    mut noise: Vec<Vec<Option<NoiseEstimate>>>,
    settings: &FitSettings,
) -> Inference {
    let layout = problem.layout();
    let x = &point.x;
    let blocks = influence_blocks(targets, point);
    let unc = &settings.uncertainty;
    let uncertainty = sandwich_with_priors(&point.jacobian, &blocks, unc, layout.pair());
    fill_from_residuals(&mut noise, targets, &point.members);
    let noise: Vec<Vec<NoiseEstimate>> = noise
        .into_iter()
        .map(|v| v.into_iter().map(|n| n.expect("filled")).collect())
        .collect();
    let evals: Vec<&Evaluation> = point.members.iter().map(|(_, e)| e).collect();
    let full_std = uncertainty.as_ref().map(|u| u.full_std.as_slice());
    let numerical = if unc.numerical_budget.applies(has_nuisances(layout)) {
        numerical_move(problem, x, settings.solver.final_rtol / 10.0)
    } else {
        None
    };
    let budget = uncertainty.as_ref().map(|u| {
        let j = &point.jacobian;
        budget(layout, j, &blocks, unc, numerical, Some(u.std))
    });
    Inference {
        budget,
        goodness_of_fit: goodness_of_fit(targets, &evals, &noise, layout.len()),
        nuisances: nuisance_estimates(layout, targets, x, full_std),
        uncertainty,
        noise,
    }
}

/// Evaluates the final point at `final_rtol` and builds the report, once.
fn finish(
    head: ReportHead,
    optimised: Optimised,
    settings: &FitSettings,
) -> Result<FitReport, FitError> {
    let Optimised {
        problem,
        x,
        status,
        start,
        runs,
        iterations,
        floor,
    } = optimised;
    let point = problem
        .point(&x, settings.solver.final_rtol)
        .map_err(|e| FitError::Solver(format!("the final point cannot be simulated: {e}")))?;
    let targets = problem.targets();
    let layout = problem.layout().clone();
    let inf = inference(&problem, &point, &targets, head.noise, settings);
    let full_std = inf.uncertainty.as_ref().map(|u| u.full_std.clone());
    let estimate = |i: usize| Estimate {
        value: x[i],
        std: full_std.as_ref().map(|s| s[i]),
        bound: layout[i].bound_side(x[i]),
    };
    let correlation = match (layout.fitted_law().count() >= 2, inf.uncertainty.as_ref()) {
        (true, Some(u)) => u.correlation,
        _ => f64::NAN,
    };
    let counts = problem.counts();
    Ok(FitReport {
        name: head.name,
        material: head.material,
        sensors: targets
            .first()
            .map(|t| t.request.sensors.clone())
            .unwrap_or_default(),
        law: layout.law(),
        law_estimates: law_estimates(&layout, &x, &estimate),
        trigger_offsets: layout.triggers().map(|(_, i)| estimate(i)).collect(),
        correlation,
        uncertainty: inf.uncertainty,
        metrics: point
            .members
            .iter()
            .zip(&targets)
            .map(|((_, ev), target)| target.paper_metrics_of(&ev.readings))
            .collect(),
        cost: point.cost,
        converged: status == FitStatus::Converged,
        status,
        solver: settings.solver.kind,
        iterations,
        simulations: counts.simulations,
        failed_simulations: counts.failed,
        seconds: head.started.elapsed().as_secs_f64(),
        start: layout.params(&start),
        samples: targets.iter().map(Target::n_samples).sum(),
        starts: runs,
        noise_floor: floor,
        cost_ratio: point.cost / floor,
        trigger_start_us: layout.trigger_values(&start),
        baselines: targets.iter().map(Target::baselines).collect(),
        normal_equations: Some((point.normal().to_dense(), point.gradient())),
        parameters: layout,
        nuisances: inf.nuisances,
        budget: inf.budget,
        goodness_of_fit: Some(inf.goodness_of_fit),
        noise: inf.noise,
        noise_units: head.noise_units,
        windows: targets
            .iter()
            .zip(&point.members)
            .map(|(t, (_, ev))| windows(t, ev))
            .collect(),
        x,
    })
}

/// Each sensor's window of `target` with the model reading of `ev` there.
fn windows(target: &Target, ev: &Evaluation) -> Vec<SensorWindow> {
    target
        .sensors
        .iter()
        .zip(&ev.readings)
        .map(|(s, model)| SensorWindow {
            bead: s.bead,
            times_us: s.times_us.clone(),
            recorded: s.force.clone(),
            model: model.clone(),
        })
        .collect()
}

/// The law's parameters at `x` in slot order: the fitted ones as `estimate` gives them, the
/// held ones without a standard error.
fn law_estimates(
    layout: &ParameterLayout,
    x: &DVector<f64>,
    estimate: &dyn Fn(usize) -> Estimate,
) -> Vec<(LawParam, Estimate)> {
    let held = |v: f64| Estimate {
        value: v,
        std: None,
        bound: None,
    };
    layout
        .params(x)
        .iter()
        .zip(layout.law_entries())
        .map(|((q, v), e)| (q, e.map_or(held(v), estimate)))
        .collect()
}

/// Every recorded sample's influence on the normal equations at `point`, member by member
/// (each sensor of a member with the member's block of the Jacobian), for the sandwich
/// covariance; the members in parallel when there are several.
fn influence_blocks(targets: &[Target], point: &Point) -> Vec<Vec<Block>> {
    let one =
        |((target, (sim, ev)), jac): ((&Target, &(Simulation, Evaluation)), &DMatrix<f64>)| {
            influence(target, sim, ev, jac)
        };
    let members: Vec<_> = targets
        .iter()
        .zip(&point.members)
        .zip(&point.jacobian.blocks)
        .collect();
    if targets.len() > 1 {
        members.into_par_iter().map(one).collect()
    } else {
        members.into_iter().map(one).collect()
    }
}

/// How far (α̂, γ̂) move when the optimum `x` is re-solved at integrator tolerance `rtol`: one
/// bounded Gauss–Newton step from it (`None` if the simulation or the step fails).
fn numerical_move(problem: &FitProblem, x: &DVector<f64>, rtol: f64) -> Option<[f64; 2]> {
    let pt = problem.point(x, rtol).ok()?;
    let (lo, hi) = problem.layout().step_bounds(x);
    let p = box_qp(&pt.normal(), &pt.gradient(), &lo, &hi)?;
    let l = problem.layout();
    let [a, g] = l.pair();
    let m = [p[a].abs(), p[g].abs()];
    m.iter().all(|v| v.is_finite()).then_some(m)
}
