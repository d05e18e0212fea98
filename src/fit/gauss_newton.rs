//! Bound-constrained Gauss–Newton with a backtracking line search, as an argmin [`Solver`].
//!
//! Each iteration, at θ with residuals r and Jacobian J (one simulation with sensitivities):
//! 1. the step p minimises `½‖J p + r‖²` subject to `lb ≤ θ + p ≤ ub` ([`super::qp`], Clarabel);
//! 2. if the step is shorter than `step_tol_se` standard errors (κ² = predicted decrease of Φ
//!    over Φ/m, m residuals: moving θ by κ standard errors changes Φ by about κ²Φ/m), or
//!    `|p_α| ≤ xtol_alpha`, `|p_γ| ≤ xtol_gamma_rel · |γ|` (and `|p_t₀| ≤ xtol_trigger_us` for
//!    every trigger offset, when they are fitted), θ has converged at the current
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
//!    standard error, else [`FitStatus::Stalled`].
//!
//! The box is convex, so every trial point is feasible.

use super::problem::{is_simulation_failure, FitProblem};
use super::qp::{box_qp, QpSource};
use super::FitStatus;
use argmin::core::{Error, IterState, Problem, Solver, State, TerminationReason, KV};
use argmin::kv;
use nalgebra::{DMatrix, DVector};

/// At the loose integrator tolerance a step shorter than `LOOP_STEP_TOL_FACTOR × step_tol_se`
/// standard errors ends the loop and starts the polish (default 5: 0.25 standard errors).
pub const LOOP_STEP_TOL_FACTOR: f64 = 5.0;

/// argmin's state for this solver.
pub type GnState = IterState<DVector<f64>, DVector<f64>, DMatrix<f64>, (), DVector<f64>, f64>;

/// The solver (see the module docs).
#[derive(Debug, Clone)]
pub struct BoundedGaussNewton {
    /// Bounds of every parameter (α, γ, then the trigger offsets, if fitted).
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    /// Convergence: |p_α| ≤ this (default 1e-4).
    pub xtol_alpha: f64,
    /// Convergence: |p_γ| ≤ this × |γ| (default 1e-4).
    pub xtol_gamma_rel: f64,
    /// Convergence: |p_t₀| ≤ this for every trigger offset (µs; default 1e-4).
    pub xtol_trigger_us: f64,
    /// Convergence: the step is shorter than this many standard errors (default 0.05; while
    /// iterating at the loose tolerance, `LOOP_STEP_TOL_FACTOR` times more).
    pub step_tol_se: f64,
    /// Integrator tolerance of the polish and of the final point.
    pub final_rtol: f64,
    /// Most trial points per line search (default 12).
    pub max_backtracks: usize,
    /// Armijo constant (default 1e-4).
    pub armijo: f64,
    /// Why the solver stopped (set when it stops by itself).
    pub status: Option<FitStatus>,
    /// Trial points rejected for not decreasing Φ.
    pub rejected_trials: usize,
    /// Trial points rejected because their simulation failed.
    pub failed_trials: usize,
    /// Steps Clarabel could not solve (solved by active-set enumeration instead).
    pub qp_fallbacks: usize,
    /// Polishes done (integrator tolerance tightened).
    pub polishes: usize,
}

impl BoundedGaussNewton {
    pub fn new(lower: Vec<f64>, upper: Vec<f64>, final_rtol: f64) -> Self {
        assert_eq!(lower.len(), upper.len());
        BoundedGaussNewton {
            lower,
            upper,
            xtol_alpha: 1e-4,
            xtol_gamma_rel: 1e-4,
            xtol_trigger_us: 1e-4,
            step_tol_se: 0.05,
            final_rtol,
            max_backtracks: 12,
            armijo: 1e-4,
            status: None,
            rejected_trials: 0,
            failed_trials: 0,
            qp_fallbacks: 0,
            polishes: 0,
        }
    }

    /// θ clipped into the box, and snapped onto a bound it is within 1e-7 of the box's width
    /// of (Clarabel's interior-point steps stop ~1e-9 short of an active bound).
    fn clip(&self, v: &DVector<f64>) -> DVector<f64> {
        DVector::from_iterator(
            v.len(),
            (0..v.len()).map(|i| {
                let (lo, hi) = (self.lower[i], self.upper[i]);
                let tol = 1e-7 * (hi - lo);
                let x = v[i].clamp(lo, hi);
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

    /// Tightens the integrator tolerance if it is not final yet; returns whether it did.
    fn polish(&mut self, problem: &mut Problem<FitProblem>) -> Result<bool, Error> {
        problem
            .problem("polish", |p| {
                if p.rtol() > self.final_rtol {
                    p.set_rtol(self.final_rtol);
                    Ok(true)
                } else {
                    Ok(false)
                }
            })
            .inspect(|&done| {
                if done {
                    self.polishes += 1;
                }
            })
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
        if p0.len() != self.lower.len() {
            return Err(Error::msg(format!(
                "bounded Gauss-Newton: start has {} parameters, bounds {}",
                p0.len(),
                self.lower.len()
            )));
        }
        let p0 = self.clip(&p0);
        let cost = problem.cost(&p0)?;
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
        let r = match problem.apply(&x) {
            Ok(r) => r,
            // The current point only fails after a polish changed the tolerance.
            Err(e) if is_simulation_failure(&e) => {
                self.failed_trials += 1;
                return Ok((self.stop(state.param(x), FitStatus::Stalled), None));
            }
            Err(e) => return Err(e),
        };
        let j = problem.jacobian(&x)?;
        let cost = 0.5 * r.norm_squared();
        let h = j.tr_mul(&j);
        let g = j.tr_mul(&r);
        let n = x.len();
        let lo: Vec<f64> = (0..n).map(|i| self.lower[i] - x[i]).collect();
        let hi: Vec<f64> = (0..n).map(|i| self.upper[i] - x[i]).collect();
        let (p, src) = box_qp(&h, &g, &lo, &hi);
        if src == QpSource::ActiveSet {
            self.qp_fallbacks += 1;
        }
        let state = state.cost(cost).gradient(g.clone());
        let slope = g.dot(&p);
        // The step's length in standard errors: moving θ by κ standard errors changes Φ by
        // about κ² Φ/m (m residuals, Φ ≈ ½ Σ var r_i at the optimum).
        let predicted = -(slope + 0.5 * p.dot(&(&h * &p)));
        let kappa = (predicted.max(0.0) / (cost / r.len() as f64).max(f64::MIN_POSITIVE)).sqrt();
        let polished = problem.problem("rtol", |q| Ok(q.rtol() <= self.final_rtol))?;
        let kappa_tol = if polished {
            self.step_tol_se
        } else {
            LOOP_STEP_TOL_FACTOR * self.step_tol_se
        };
        let small = (p[0].abs() <= self.xtol_alpha
            && p[1].abs() <= self.xtol_gamma_rel * x[1].abs().max(1e-3)
            && p.iter().skip(2).all(|v| v.abs() <= self.xtol_trigger_us))
            || kappa <= kappa_tol;
        if small || slope >= 0.0 {
            if self.polish(problem)? {
                return Ok((state.param(x), Some(kv!("polish" => true;))));
            }
            return Ok((self.stop(state.param(x), FitStatus::Converged), None));
        }
        // Within a standard error of the optimum, the objective's own roughness (integrator
        // error) can hide the decrease: two trials, then polish or stop.
        let trials = if kappa < 1.0 { 2 } else { self.max_backtracks };
        let mut t = 1.0;
        for _ in 0..trials {
            let trial = self.clip(&(&x + &p * t));
            match problem.cost(&trial) {
                Ok(c) if c <= cost + self.armijo * t * slope => {
                    let kv = kv!("step" => t; "cost" => c; "kappa" => kappa;);
                    return Ok((state.param(trial).cost(c), Some(kv)));
                }
                Ok(_) => self.rejected_trials += 1,
                Err(e) if is_simulation_failure(&e) => self.failed_trials += 1,
                Err(e) => return Err(e),
            }
            t *= 0.5;
        }
        if self.polish(problem)? {
            return Ok((state.param(x), Some(kv!("polish" => true;))));
        }
        if kappa < 1.0 {
            return Ok((self.stop(state.param(x), FitStatus::Converged), None));
        }
        Ok((self.stop(state.param(x), FitStatus::Stalled), None))
    }
}
