//! Bound-constrained Gauss–Newton with a backtracking line search, as an argmin [`Solver`]: the
//! default optimiser of `docs/model.md` §7, "Optimiser".
//!
//! Each iteration, at θ with residuals r and Jacobian J (one simulation with sensitivities):
//! 1. the step p minimises `½‖J p + r‖²` subject to `lb ≤ θ + p ≤ ub` ([`super::qp`], Clarabel);
//! 2. if the step is shorter than `step_tol_se` standard errors (κ² = predicted decrease of Φ
//!    over Φ/m, m residuals: moving θ by κ standard errors changes Φ by about κ²Φ/m), or every
//!    parameter's step is under its own tolerance ([`ParameterLayout::step_is_small`], with
//!    the [`StepTolerances`]: by default `|p_α| ≤ 1e-4`, `|p_γ| ≤ 1e-4 · max(|γ|, 1e-3)`,
//!    `|p_t₀| ≤ 1e-4 µs`), θ has converged at the current
//!    integrator tolerance: the first time (where the threshold is 5 × `step_tol_se`), the
//!    tolerance is tightened to `final_rtol` and the iteration repeats at the same θ (a
//!    *polish*); at `final_rtol` the solver stops ([`FitStatus::Converged`]);
//! 3. otherwise the trial points `θ + t p`, `t = 1, ½, ¼, …` (at most `max_backtracks`) are
//!    simulated until one satisfies Armijo's condition `Φ(θ + t p) ≤ Φ(θ) + c t ∇Φᵀp`
//!    (`c = 1e-4`). A trial whose simulation fails is rejected like one that does not decrease
//!    Φ: the step is shortened, nothing non-finite reaches the iterate. Within one standard
//!    error of the optimum only two trials are made (the objective's roughness from integrator
//!    error can hide the decrease there). With no acceptable trial the solver polishes (as in
//!    2) or, already polished, stops: [`FitStatus::Converged`] if the step was under one
//!    standard error, else [`FitStatus::Stalled`]. A step the QP solver cannot compute is
//!    treated the same way.
//!
//! The box is convex, so every trial point is feasible. The integrator tolerance is the
//! solver's own state (`rtol`, then `final_rtol` after the polish), passed to every
//! evaluation of the problem.
//!
//! [`StepTolerances`]: crate::estimate::parameters::StepTolerances

use super::outcome::{FitError, FitStatus, SolverRun};
use super::problem::{is_simulation_failure, FitProblem, Point};
use super::qp::box_qp;
use super::settings::SolverSettings;
use crate::estimate::parameters::ParameterLayout;
use argmin::core::{
    Error, Executor, IterState, Problem, Solver, State, TerminationReason, TerminationStatus, KV,
};
use argmin::kv;
use nalgebra::{DMatrix, DVector};
use std::rc::Rc;

/// At the loose integrator tolerance a step shorter than `LOOP_STEP_TOL_FACTOR × step_tol_se`
/// standard errors ends the loop and starts the polish (default 5: 0.25 standard errors).
pub const LOOP_STEP_TOL_FACTOR: f64 = 5.0;

/// argmin's state for this solver.
pub type GnState = IterState<DVector<f64>, DVector<f64>, DMatrix<f64>, (), DVector<f64>, f64>;

/// The solver (see the module docs).
#[derive(Debug, Clone)]
pub struct BoundedGaussNewton {
    /// The parameters: bounds and step tolerances.
    pub layout: ParameterLayout,
    /// Integrator tolerance of the next evaluations (the loop's, then `final_rtol`).
    pub rtol: f64,
    /// Integrator tolerance of the polish and of the final point.
    pub final_rtol: f64,
    /// Convergence: the step is shorter than this many standard errors (default 0.05; while
    /// iterating at the loose tolerance, `LOOP_STEP_TOL_FACTOR` times more).
    pub step_tol_se: f64,
    /// Most trial points per line search (default 12).
    pub max_backtracks: usize,
    /// Armijo constant (default 1e-4).
    pub armijo: f64,
    /// Why the solver stopped (set when it stops by itself).
    pub status: Option<FitStatus>,
}

impl BoundedGaussNewton {
    /// The solver over `layout`, iterating at `rtol` and polishing at `final_rtol`.
    pub fn new(layout: ParameterLayout, rtol: f64, final_rtol: f64, step_tol_se: f64) -> Self {
        BoundedGaussNewton {
            layout,
            rtol,
            final_rtol,
            step_tol_se,
            max_backtracks: 12,
            armijo: 1e-4,
            status: None,
        }
    }

    /// θ clipped into the box, and snapped onto a bound it is within 1e-7 of the box's width
    /// of (Clarabel's interior-point steps stop ~1e-9 short of an active bound).
    fn clip(&self, v: &DVector<f64>) -> DVector<f64> {
        DVector::from_iterator(
            v.len(),
            self.layout.iter().zip(v.iter()).map(|(p, &v)| {
                let (lo, hi) = p.bounds;
                let tol = 1e-7 * (hi - lo);
                let x = v.clamp(lo, hi);
                if x - lo <= tol {
                    lo
                } else if hi - x <= tol {
                    hi
                } else {
                    x
                }
            }),
        )
    }

    /// Everything at `x` at the current tolerance.
    fn point(
        &self,
        problem: &mut Problem<FitProblem>,
        x: &DVector<f64>,
    ) -> Result<Rc<Point>, Error> {
        let rtol = self.rtol;
        problem.problem("point", |p| Ok(p.point(x, rtol)?))
    }

    /// Tightens the integrator tolerance if it is not final yet; returns whether it did.
    fn polish(&mut self) -> bool {
        let tighter = self.rtol > self.final_rtol;
        if tighter {
            self.rtol = self.final_rtol;
        }
        tighter
    }

    /// Polishes (the same θ again at `final_rtol`) or, already polished, stops with `status`.
    fn polish_or_stop(&mut self, state: GnState, status: FitStatus) -> (GnState, Option<KV>) {
        if self.polish() {
            (state, Some(kv!("polish" => true;)))
        } else {
            (self.stop(state, status), None)
        }
    }

    fn stop(&mut self, state: GnState, status: FitStatus) -> GnState {
        self.status = Some(status);
        state.terminate_with(match status {
            FitStatus::Converged => TerminationReason::SolverConverged,
            other => TerminationReason::SolverExit(other.to_string()),
        })
    }
}

impl Solver<FitProblem, GnState> for BoundedGaussNewton {
    fn name(&self) -> &str {
        "bounded Gauss-Newton (Clarabel box QP, backtracking)"
    }

    fn init(
        &mut self,
        problem: &mut Problem<FitProblem>,
        mut state: GnState,
    ) -> Result<(GnState, Option<KV>), Error> {
        let p0 = state
            .take_param()
            .ok_or_else(|| Error::msg("bounded Gauss-Newton needs a start"))?;
        if p0.len() != self.layout.len() {
            return Err(Error::msg(format!(
                "bounded Gauss-Newton: start has {} parameters, bounds {}",
                p0.len(),
                self.layout.len()
            )));
        }
        let p0 = self.clip(&p0);
        let cost = self.point(problem, &p0)?.cost;
        Ok((state.param(p0).cost(cost), None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<FitProblem>,
        mut state: GnState,
    ) -> Result<(GnState, Option<KV>), Error> {
        let x = state
            .take_param()
            .ok_or_else(|| Error::msg("bounded Gauss-Newton: no parameter in state"))?;
        let pt = match self.point(problem, &x) {
            Ok(pt) => pt,
            // The current point only fails after a polish changed the tolerance.
            Err(e) if is_simulation_failure(&e) => {
                return Ok((self.stop(state.param(x), FitStatus::Stalled), None));
            }
            Err(e) => return Err(e),
        };
        let r = &pt.residuals;
        let cost = 0.5 * r.norm_squared();
        let h = pt.normal();
        let g = pt.gradient();
        let (lo, hi) = self.layout.step_bounds(&x);
        let state = state.cost(cost).gradient(g.clone());
        let Some(p) = box_qp(&h, &g, &lo, &hi) else {
            return Ok(self.polish_or_stop(state.param(x), FitStatus::Stalled));
        };
        let slope = g.dot(&p);
        // The step's length in standard errors: moving θ by κ standard errors changes Φ by
        // about κ² Φ/m (m residuals, Φ ≈ ½ Σ var r_i at the optimum).
        let predicted = -(slope + 0.5 * p.dot(&h.mul(&p)));
        let kappa = (predicted.max(0.0) / (cost / r.len() as f64).max(f64::MIN_POSITIVE)).sqrt();
        let polished = self.rtol <= self.final_rtol;
        let kappa_tol = if polished {
            self.step_tol_se
        } else {
            LOOP_STEP_TOL_FACTOR * self.step_tol_se
        };
        let small = self.layout.step_is_small(&x, &p) || kappa <= kappa_tol;
        if small || slope >= 0.0 {
            return Ok(self.polish_or_stop(state.param(x), FitStatus::Converged));
        }
        // Within a standard error of the optimum, the objective's own roughness (integrator
        // error) can hide the decrease: two trials, then polish or stop.
        let trials = if kappa < 1.0 { 2 } else { self.max_backtracks };
        let mut t = 1.0;
        for _ in 0..trials {
            let trial = self.clip(&(&x + &p * t));
            match self.point(problem, &trial) {
                Ok(c) if c.cost <= cost + self.armijo * t * slope => {
                    let c = c.cost;
                    let kv = kv!("step" => t; "cost" => c; "kappa" => kappa;);
                    return Ok((state.param(trial).cost(c), Some(kv)));
                }
                // No decrease, or the simulation failed: a shorter step.
                Ok(_) => {}
                Err(e) if is_simulation_failure(&e) => {}
                Err(e) => return Err(e),
            }
            t *= 0.5;
        }
        let status = if kappa < 1.0 {
            FitStatus::Converged
        } else {
            FitStatus::Stalled
        };
        Ok(self.polish_or_stop(state.param(x), status))
    }
}

/// Runs the solver on `problem` from `start` with `settings` (its loop and polish tolerances,
/// step tolerance and iteration budget).
pub fn run(
    problem: FitProblem,
    start: &DVector<f64>,
    settings: &SolverSettings,
) -> Result<SolverRun, FitError> {
    let solver = BoundedGaussNewton::new(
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
    Ok(SolverRun {
        problem,
        x,
        status,
        iterations,
    })
}
