//! The fit itself: targets and simulators for the experiments, the start, the optimiser runs
//! (with fallback starts when the first run looks wrong) and the report with its standard
//! errors.

use super::influence::influence;
use super::objective::Target;
use super::outcome::{Estimate, FitError, FitReport, FitStatus};
use super::parameters::ParameterLayout;
use super::problem::{FitProblem, Member};
use super::settings::{FitSettings, SolverKind};
use super::{gauss_newton, lbfgs, start, uncertainty};
use crate::experiment::Experiment;
use crate::simulate::{SimSettings, Simulator};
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
        .map(|e| e.material.name.clone())
        .unwrap_or_default();
    fit_members(name, material, members, settings, started)
}

/// The best optimiser run so far: where it ended, why, its objective at `final_rtol` and
/// where it started.
type Run = (DVector<f64>, FitStatus, f64, DVector<f64>);

/// Fits a prepared set of members (targets with their evaluators): the engine behind
/// [`fit_experiment`], open for tests that substitute the simulator. `started` is when the fit
/// began (for the report's wall time).
pub fn fit_members(
    name: String,
    material: String,
    members: Vec<Member>,
    settings: &FitSettings,
    started: Instant,
) -> Result<FitReport, FitError> {
    settings.validate()?;
    let layout = ParameterLayout::for_fit(settings, members.len());
    let mut problem = FitProblem::new(members, layout);
    if let (true, Some(t)) = (settings.fit_trigger, &settings.trigger_start_us) {
        if t.len() != problem.n_members() {
            return Err(FitError::Settings(format!(
                "{} trigger starts for {} experiments (expected one per experiment)",
                t.len(),
                problem.n_members()
            )));
        }
    }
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
                    start::fallback_starts(scan, &settings.bounds)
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
    let run = FinishedRun {
        x: &x,
        status,
        iterations,
        start: &start,
    };
    let mut report = finish(name, material, problem, run, settings, started)?;
    report.starts = runs;
    report.noise_floor = floor;
    report.cost_ratio = report.cost / floor;
    Ok(report)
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

/// Evaluates the final point at `final_rtol` and builds the report.
fn finish(
    name: String,
    material: String,
    problem: FitProblem,
    run: FinishedRun,
    settings: &FitSettings,
    started: Instant,
) -> Result<FitReport, FitError> {
    let x = run.x;
    let point = problem
        .point(x, settings.final_rtol)
        .map_err(|e| FitError::Solver(format!("the final point cannot be simulated: {e}")))?;
    let targets = problem.targets();
    let layout = problem.layout().clone();
    let mut blocks = Vec::new();
    let mut metrics = Vec::new();
    let mut row = 0;
    for (target, (sim, ev)) in targets.iter().zip(&point.members) {
        let n = ev.residuals.len();
        let jac = point.jacobian.rows(row, n).into_owned();
        row += n;
        blocks.extend(influence(target, sim, ev, &jac));
        metrics.push(target.paper_metrics(sim));
    }
    let pair = [layout.alpha(), layout.gamma()];
    let unc = uncertainty::sandwich(&point.jacobian, &blocks, &settings.uncertainty, pair);
    let full_std = unc.as_ref().map(|u| u.full_std.clone());
    let estimate = |i: usize| Estimate {
        value: x[i],
        std: full_std.as_ref().map(|s| s[i]),
        bound: layout[i].bound_side(x[i]),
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
        alpha: estimate(layout.alpha()),
        gamma: estimate(layout.gamma()),
        trigger_offsets: layout.triggers().map(|(_, i)| estimate(i)).collect(),
        correlation: unc.as_ref().map_or(f64::NAN, |u| u.correlation),
        uncertainty: unc,
        metrics,
        cost: point.cost,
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
        normal_equations: {
            let j = &point.jacobian;
            Some((j.tr_mul(j), j.tr_mul(&point.residuals)))
        },
        parameters: layout,
    })
}
