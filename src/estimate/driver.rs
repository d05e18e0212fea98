//! The fit itself: targets and simulators for the experiments, the start, the optimiser runs
//! (with fallback starts when the first run looks wrong) and the report with its standard
//! errors.

use super::diagnostics::{budget, goodness_of_fit, has_nuisances, nuisance_estimates};
use super::influence::influence;
use super::objective::Target;
use super::outcome::{Estimate, FitError, FitReport, FitStatus};
use super::parameters::{ParameterLayout, Stated};
use super::problem::{FitProblem, Member};
use super::qp::box_qp;
use super::settings::{FitSettings, SolverKind};
use super::{gauss_newton, lbfgs, start, uncertainty};
use crate::chain::law::LawParam;
use crate::chain::simulate::{SimSettings, Simulator};
use crate::io::Experiment;
use crate::signal::noise::{ar1_noise, white_noise_std, NoiseEstimate, NoiseSource};
use argmin::core::{Executor, State, TerminationReason, TerminationStatus};
use nalgebra::DVector;
use std::time::Instant;

/// Fits one experiment (all its sensors jointly, or `settings.sensors`).
pub fn fit_experiment(exp: &Experiment, settings: &FitSettings) -> Result<FitReport, FitError> {
    fit_experiments(&[exp], settings)
}

/// Fits (α, γ) shared by all `exps` (one experiment: an ordinary fit).
pub fn fit_experiments(
    exps: &[&Experiment],
    settings: &FitSettings,
) -> Result<FitReport, FitError> {
    settings.validate()?;
    let started = Instant::now();
    let mut members = Vec::with_capacity(exps.len());
    for exp in exps {
        let target = Target::new(exp, settings.sensors.as_deref(), &settings.objective)?;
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

/// The best optimiser run so far: where it ended, why, its objective at `final_rtol` and
/// where it started.
type Run = (DVector<f64>, FitStatus, f64, DVector<f64>);

/// Fits a prepared set of members (targets with their evaluators): the engine behind
/// [`fit_experiment`], open for tests that substitute the simulator. `started` is when the fit
/// began (for the report's wall time).
///
/// The parameters come from the members' stated nuisances and `settings`
/// ([`ParameterLayout::for_members`]). With a prior among them the data rows are put in noise
/// units first ([`Target::scale_to_noise`]), each sensor's noise from its pre-pulse samples
/// (at least `settings.min_noise_samples`) or, where there are fewer, from the residuals of a
/// preliminary fit of the same parameters without priors.
pub fn fit_members(
    name: String,
    material: String,
    mut members: Vec<Member>,
    settings: &FitSettings,
    started: Instant,
) -> Result<FitReport, FitError> {
    settings.validate()?;
    if let (true, Some(t)) = (settings.fit_trigger, &settings.trigger_start_us) {
        if t.len() != members.len() {
            return Err(FitError::Settings(format!(
                "{} trigger starts for {} experiments (expected one per experiment)",
                t.len(),
                members.len()
            )));
        }
    }
    let stated: Vec<Stated> = members.iter().map(|m| m.target.stated.clone()).collect();
    let layout = ParameterLayout::for_members(settings, &stated).map_err(FitError::Settings)?;
    if layout.is_empty() {
        return Err(FitError::Settings(
            "nothing to fit: every parameter is held (hold fewer law parameters, or state a \
             nuisance's uncertainty)"
                .into(),
        ));
    }
    let mut noise: Vec<Vec<Option<NoiseEstimate>>> = members
        .iter()
        .map(|m| m.target.pre_pulse_noise(settings.min_noise_samples))
        .collect();
    let priors = layout.has_priors();
    if priors && noise.iter().flatten().any(Option::is_none) {
        let prelim = optimise(FitProblem::new(members, layout.without_priors()), settings)?;
        let point = prelim
            .problem
            .point(&prelim.x, settings.final_rtol)
            .map_err(|e| FitError::Solver(format!("the preliminary fit: {e}")))?;
        let targets = prelim.problem.targets();
        fill_from_residuals(&mut noise, &targets, &point.members);
        drop(point);
        members = prelim.problem.into_members();
    }
    if priors {
        for (m, nz) in members.iter_mut().zip(&noise) {
            let sd: Vec<f64> = nz
                .iter()
                .map(|n| n.map_or(f64::NAN, |n| n.long_run_sd()))
                .collect();
            m.target.scale_to_noise(&sd);
        }
    }
    let best = optimise(FitProblem::new(members, layout), settings)?;
    let Optimised {
        problem,
        x,
        status,
        start,
        runs,
        iterations,
        floor,
    } = best;
    let run = FinishedRun {
        x: &x,
        status,
        iterations,
        start: &start,
    };
    let mut report = finish(name, material, problem, run, settings, started, noise)?;
    report.starts = runs;
    report.noise_floor = floor;
    report.cost_ratio = report.cost / floor;
    report.noise_units = priors;
    Ok(report)
}

/// Fills the missing noise estimates from the residuals of the evaluations `evals` (the
/// members', at a fit).
fn fill_from_residuals(
    noise: &mut [Vec<Option<NoiseEstimate>>],
    targets: &[Target],
    evals: &[(
        crate::chain::simulate::Simulation,
        super::residuals::Evaluation,
    )],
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

/// An optimised problem: the best run's end point, status and start, the runs and iterations
/// it took, and the noise floor of its targets.
struct Optimised {
    problem: FitProblem,
    x: DVector<f64>,
    status: FitStatus,
    start: DVector<f64>,
    runs: usize,
    iterations: u64,
    floor: f64,
}

/// The start search, the optimiser runs and the fallback starts.
fn optimise(mut problem: FitProblem, settings: &FitSettings) -> Result<Optimised, FitError> {
    let floor: f64 = problem.targets().iter().map(Target::noise_floor).sum();
    let scan = match settings.start {
        Some(_) => None,
        None => Some(start::scan(&problem, settings)?),
    };
    let first = settings.start.or(scan.as_ref().map(|s| s.start)).unwrap();
    let trigger_start: Vec<f64> = if !settings.fit_trigger {
        Vec::new()
    } else if let Some(t) = &settings.trigger_start_us {
        t.clone()
    } else if let Some(scan) = &scan {
        scan.trigger_us.clone()
    } else {
        start::trigger_estimate(&problem, first, settings)?
    };
    let mut runs = 0;
    let mut iterations = 0;
    let mut best: Option<Run> = None;
    let mut starts = vec![problem.layout().vector(first, &trigger_start)];
    let mut i = 0;
    while i < starts.len() {
        let s0 = starts[i].clone();
        i += 1;
        let (p, x, status, iters) = match settings.solver {
            SolverKind::GaussNewton => run_gauss_newton(problem, &s0, settings)?,
            SolverKind::Lbfgs => lbfgs::run(problem, &s0, settings)?,
        };
        problem = p;
        runs += 1;
        iterations += iters;
        let cost = problem
            .point(&x, settings.final_rtol)
            .map(|pt| pt.cost)
            .unwrap_or(f64::INFINITY);
        if best.as_ref().is_none_or(|b| cost < b.2) {
            best = Some((x, status, cost, s0));
        }
        let (x, status, cost, _) = best.clone().unwrap();
        let suspicious = status != FitStatus::Converged
            || problem.layout().on_bound(&x)
            || cost > FALLBACK_COST_RATIO * floor;
        if runs == 1 && suspicious {
            if let Some(scan) = &scan {
                starts.extend(
                    start::fallback_starts(
                        scan,
                        &settings.bounds,
                        problem.layout().alpha_entry().is_some(),
                    )
                    .into_iter()
                    .map(|p| problem.layout().vector(p, &scan.trigger_us)),
                );
            }
        }
        if !suspicious {
            break;
        }
    }
    let (x, status, _, start) = best.unwrap();
    Ok(Optimised {
        problem,
        x,
        status,
        start,
        runs,
        iterations,
        floor,
    })
}

/// A first fit whose objective exceeds this multiple of the noise floor tries the fallback
/// starts of [`start::fallback_starts`] (default 10).
pub const FALLBACK_COST_RATIO: f64 = 10.0;

fn run_gauss_newton(
    problem: FitProblem,
    start: &DVector<f64>,
    settings: &FitSettings,
) -> Result<(FitProblem, DVector<f64>, FitStatus, u64), FitError> {
    let solver = gauss_newton::BoundedGaussNewton::new(
        problem.layout().clone(),
        settings.rtol,
        settings.final_rtol,
        settings.step_tol_se,
    );
    let x0 = start.clone();
    let mut res = Executor::new(problem, solver)
        .configure(|s| s.param(x0).max_iters(settings.max_iterations))
        .run()
        .map_err(FitError::from_optimiser)?;
    let status = match (&res.solver().status, res.state().get_termination_status()) {
        (Some(s), _) => *s,
        (None, TerminationStatus::Terminated(TerminationReason::MaxItersReached)) => {
            FitStatus::MaxIterations
        }
        (None, other) => return Err(FitError::Solver(format!("unexpected termination: {other}"))),
    };
    let iterations = res.state().get_iter();
    let x = res
        .state()
        .get_param()
        .cloned()
        .ok_or_else(|| FitError::Solver("no final parameter".into()))?;
    let problem = res
        .problem
        .take_problem()
        .ok_or_else(|| FitError::Solver("problem lost".into()))?;
    Ok((problem, x, status, iterations))
}

/// Where the chosen optimiser run ended.
struct FinishedRun<'a> {
    x: &'a DVector<f64>,
    status: FitStatus,
    /// Iterations of all runs.
    iterations: u64,
    start: &'a DVector<f64>,
}

/// Evaluates the final point at `final_rtol` and builds the report (`noise`: each sensor's
/// noise estimate where known; the others are estimated from the final residuals).
fn finish(
    name: String,
    material: String,
    problem: FitProblem,
    run: FinishedRun,
    settings: &FitSettings,
    started: Instant,
    mut noise: Vec<Vec<Option<NoiseEstimate>>>,
) -> Result<FitReport, FitError> {
    let x = run.x;
    let point = problem
        .point(x, settings.final_rtol)
        .map_err(|e| FitError::Solver(format!("the final point cannot be simulated: {e}")))?;
    let targets = problem.targets();
    let layout = problem.layout().clone();
    let blocks = influence_blocks(&targets, &point);
    let metrics = point
        .members
        .iter()
        .zip(&targets)
        .map(|((_, ev), target)| target.paper_metrics_of(&ev.readings))
        .collect();
    let pair = layout.pair();
    let prior_rows = layout.n_priors();
    let unc = uncertainty::sandwich_with_priors(
        &point.jacobian,
        prior_rows,
        &blocks,
        &settings.uncertainty,
        pair,
    );
    fill_from_residuals(&mut noise, &targets, &point.members);
    let noise: Vec<Vec<NoiseEstimate>> = noise
        .into_iter()
        .map(|v| v.into_iter().map(|n| n.expect("filled")).collect())
        .collect();
    let evals: Vec<&super::residuals::Evaluation> = point.members.iter().map(|(_, e)| e).collect();
    let gof = goodness_of_fit(&targets, &evals, &noise, layout.len());
    let nuisances = nuisance_estimates(
        &layout,
        &targets,
        x,
        unc.as_ref().map(|u| u.full_std.as_slice()),
    );
    let cost = point.cost;
    let normal_equations = {
        let j = &point.jacobian;
        Some((j.tr_mul(j), j.tr_mul(&point.residuals)))
    };
    let numerical = if settings.numerical_budget.applies(has_nuisances(&layout)) {
        numerical_move(&problem, x, settings.final_rtol / 10.0)
    } else {
        None
    };
    let budget = unc.as_ref().map(|u| {
        budget(
            &layout,
            &point.jacobian,
            prior_rows,
            &blocks,
            &settings.uncertainty,
            numerical,
            Some(u.std),
        )
    });
    let full_std = unc.as_ref().map(|u| u.full_std.clone());
    let estimate = |i: usize| Estimate {
        value: x[i],
        std: full_std.as_ref().map(|s| s[i]),
        bound: layout[i].bound_side(x[i]),
    };
    let fitted_params = layout.params(x);
    let held = |v: f64| Estimate {
        value: v,
        std: None,
        bound: None,
    };
    let law_estimates: Vec<(LawParam, Estimate)> = fitted_params
        .iter()
        .zip(layout.law_entries())
        .map(|((q, v), e)| (q, e.map_or(held(v), estimate)))
        .collect();
    let correlation = match (layout.fitted_law().count() >= 2, unc.as_ref()) {
        (true, Some(u)) => u.correlation,
        _ => f64::NAN,
    };
    let counts = problem.counts();
    let sensors = targets
        .first()
        .map(|t| t.request.sensors.clone())
        .unwrap_or_default();
    Ok(FitReport {
        name,
        material,
        sensors,
        law: layout.law(),
        law_estimates,
        trigger_offsets: layout.triggers().map(|(_, i)| estimate(i)).collect(),
        correlation,
        uncertainty: unc,
        metrics,
        cost,
        converged: run.status == FitStatus::Converged,
        status: run.status,
        solver: settings.solver,
        iterations: run.iterations,
        simulations: counts.simulations,
        failed_simulations: counts.failed,
        seconds: started.elapsed().as_secs_f64(),
        start: layout.params(run.start),
        samples: targets.iter().map(Target::n_samples).sum(),
        starts: 1,
        noise_floor: f64::NAN,
        cost_ratio: f64::NAN,
        trigger_start_us: layout.trigger_values(run.start),
        baselines: targets.iter().map(Target::baselines).collect(),
        normal_equations,
        parameters: layout,
        nuisances,
        budget,
        goodness_of_fit: Some(gof),
        noise,
        noise_units: false,
    })
}

/// Every recorded sample's influence on the normal equations at `point`, member by member
/// (each with its own rows of the Jacobian), for the sandwich covariance.
fn influence_blocks(
    targets: &[Target],
    point: &super::problem::Point,
) -> Vec<(Vec<f64>, nalgebra::DMatrix<f64>)> {
    let mut blocks = Vec::new();
    let mut row = 0;
    for (target, (sim, ev)) in targets.iter().zip(&point.members) {
        let n = ev.residuals.len();
        let jac = point.jacobian.rows(row, n).into_owned();
        row += n;
        blocks.extend(influence(target, sim, ev, &jac));
    }
    blocks
}

/// How far (α̂, γ̂) move when the optimum `x` is re-solved at integrator tolerance `rtol`: one
/// bounded Gauss–Newton step from it (`None` if the simulation or the step fails).
fn numerical_move(problem: &FitProblem, x: &DVector<f64>, rtol: f64) -> Option<[f64; 2]> {
    let pt = problem.point(x, rtol).ok()?;
    let (j, r) = (&pt.jacobian, &pt.residuals);
    let (lo, hi) = problem.layout().step_bounds(x);
    let p = box_qp(&j.tr_mul(j), &j.tr_mul(r), &lo, &hi)?;
    let l = problem.layout();
    let [a, g] = l.pair();
    let m = [p[a].abs(), p[g].abs()];
    m.iter().all(|v| v.is_finite()).then_some(m)
}
