//! The optimiser runs of a fit ([`optimise`]): the start search (or the given start), a run of
//! the chosen optimiser, and — when that run looks wrong (not converged, on a bound, or with an
//! objective far above the noise floor) — the fallback starts of [`super::start`]; the run with
//! the lowest objective at the final tolerance wins.

use super::outcome::{FitError, FitStatus, SolverRun};
use super::problem::FitProblem;
use super::settings::{FitSettings, SolverKind, SolverSettings};
use super::{gauss_newton, lbfgs, start};
use crate::estimate::objective::Target;
use nalgebra::DVector;

impl SolverKind {
    /// Runs this optimiser on `problem` from `start`.
    pub fn run(
        self,
        problem: FitProblem,
        start: &DVector<f64>,
        settings: &SolverSettings,
    ) -> Result<SolverRun, FitError> {
        match self {
            SolverKind::GaussNewton => gauss_newton::run(problem, start, settings),
            SolverKind::Lbfgs => lbfgs::run(problem, start, settings),
        }
    }
}

/// A run's end point, how it ended, its objective at `final_rtol` and where it started.
#[derive(Debug, Clone)]
struct Candidate {
    x: DVector<f64>,
    status: FitStatus,
    cost: f64,
    start: DVector<f64>,
}

/// An optimised problem: the best run's end point, status and start, the runs and iterations
/// it took, and the noise floor of its targets.
pub struct Optimised {
    /// The problem (its members and counters).
    pub problem: FitProblem,
    /// The best run's end point.
    pub x: DVector<f64>,
    /// How the best run ended.
    pub status: FitStatus,
    /// Where it started.
    pub start: DVector<f64>,
    /// Optimiser runs (1, or more when the fallback starts were tried).
    pub runs: usize,
    /// Iterations of all runs.
    pub iterations: u64,
    /// Φ expected at the truth for white noise of the recordings' level.
    pub floor: f64,
}

/// The start search, the optimiser runs and the fallback starts (see the module docs).
pub fn optimise(mut problem: FitProblem, settings: &FitSettings) -> Result<Optimised, FitError> {
    let floor: f64 = problem.targets().iter().map(Target::noise_floor).sum();
    let solver = &settings.solver;
    let scan = match settings.start.params {
        Some(_) => None,
        None => Some(start::scan(&problem, settings)?),
    };
    let first = settings
        .start
        .params
        .or(scan.as_ref().map(|s| s.start))
        .expect("a given start or the scan's");
    let trigger_start: Vec<f64> = if !settings.parameters.fit_trigger {
        Vec::new()
    } else if let Some(t) = &settings.start.trigger_us {
        t.clone()
    } else if let Some(scan) = &scan {
        scan.trigger_us.clone()
    } else {
        start::trigger_estimate(&problem, first, settings)?
    };
    let mut runs = 0;
    let mut iterations = 0;
    let mut best: Option<Candidate> = None;
    let mut starts = vec![problem.layout().vector(first, &trigger_start)];
    let mut i = 0;
    while i < starts.len() {
        let s0 = starts[i].clone();
        i += 1;
        let run = solver.kind.run(problem, &s0, solver)?;
        problem = run.problem;
        runs += 1;
        iterations += run.iterations;
        let cost = problem
            .point(&run.x, solver.final_rtol)
            .map(|pt| pt.cost)
            .unwrap_or(f64::INFINITY);
        if best.as_ref().is_none_or(|b| cost < b.cost) {
            best = Some(Candidate {
                x: run.x,
                status: run.status,
                cost,
                start: s0,
            });
        }
        let b = best.as_ref().expect("set above");
        let suspicious = b.status != FitStatus::Converged
            || problem.layout().on_bound(&b.x)
            || b.cost > FALLBACK_COST_RATIO * floor;
        if runs == 1 && suspicious {
            if let Some(scan) = &scan {
                starts.extend(
                    start::fallback_starts(
                        scan,
                        &settings.parameters.bounds,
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
    let best = best.expect("at least one run");
    Ok(Optimised {
        problem,
        x: best.x,
        status: best.status,
        start: best.start,
        runs,
        iterations,
        floor,
    })
}

/// A first fit whose objective exceeds this multiple of the noise floor tries the fallback
/// starts of [`start::fallback_starts`] (default 10).
pub const FALLBACK_COST_RATIO: f64 = 10.0;
