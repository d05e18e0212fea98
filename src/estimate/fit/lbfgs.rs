//! L-BFGS, the alternative optimiser (`--solver lbfgs`): argmin's [`LBFGS`] on box-transformed
//! parameters with a backtracking line search that survives failed simulations (`docs/model.md`
//! §7, "Optimiser").
//!
//! * **Bounds.** argmin's L-BFGS is unconstrained, so it works on `u` with
//!   `θ_i = lb_i + (ub_i − lb_i) σ(u_i)`, σ the logistic function: every trial point is inside
//!   the box by construction.
//! * **Objective.** `Φ(θ(u)) / Φ(θ₀)` (scaled so that argmin's absolute tolerances are
//!   relative ones) with the chain-rule gradient `Jᵀr · dθ/du`.
//! * **Failed simulations** make the cost +∞; [`SafeBacktracking`] then shortens the step
//!   (Armijo, halving, at most 20 trials; the first trial is at most 2 units of `u` long). A
//!   line search that finds no decrease leaves the iterate where it was, so L-BFGS stops on
//!   its cost tolerance.
//! * **Polish.** A second run at `final_rtol` starts from the first run's result.
//! * **Iterations.** The budget is `max_iterations × P/2` for P parameters (`max_iterations`
//!   for (α, γ); ×1.5 with a trigger offset, where L-BFGS needs ~35 iterations instead of ~21).
//! * **Status.** At the end the Gauss–Newton step from the final point is computed: the fit
//!   is [`FitStatus::Converged`] if that step is under half a standard error, else
//!   [`FitStatus::Stalled`] (or [`FitStatus::MaxIterations`] if argmin stopped on its limit).

use super::outcome::{FitError, FitStatus, SolverRun};
use super::problem::FitProblem;
use super::qp::box_qp;
use super::settings::SolverSettings;
use argmin::core::{
    CostFunction, Error, Executor, Gradient, IterState, LineSearch, Problem, Solver, State,
    TerminationReason, TerminationStatus, KV,
};
use argmin::solver::quasinewton::LBFGS;
use nalgebra::DVector;

fn logistic(u: f64) -> f64 {
    1.0 / (1.0 + (-u).exp())
}

/// The fit problem seen through the box transform.
pub struct Transformed<'a> {
    /// The problem in θ.
    pub inner: &'a FitProblem,
    /// Lower bounds of every parameter, by entry ([`ParameterLayout::lower`]).
    ///
    /// [`ParameterLayout::lower`]: crate::estimate::parameters::ParameterLayout::lower
    pub lower: Vec<f64>,
    /// Upper bounds of every parameter, by entry.
    pub upper: Vec<f64>,
    /// Φ is divided by this (Φ at the start: the objective L-BFGS sees starts at 1).
    pub scale: f64,
    /// Integrator tolerance of the evaluations.
    pub rtol: f64,
}

impl Transformed<'_> {
    /// The parameters at `u`.
    pub fn theta(&self, u: &DVector<f64>) -> DVector<f64> {
        DVector::from_iterator(
            u.len(),
            (0..u.len()).map(|i| self.lower[i] + (self.upper[i] - self.lower[i]) * logistic(u[i])),
        )
    }

    /// The `u` of the parameters `x` (the inverse of [`Transformed::theta`]; `x` is kept
    /// 1e-9 of the box's width inside each bound, where `u` is finite).
    pub fn to_u(&self, x: &DVector<f64>) -> DVector<f64> {
        DVector::from_iterator(
            x.len(),
            (0..x.len()).map(|i| {
                let f = ((x[i] - self.lower[i]) / (self.upper[i] - self.lower[i]))
                    .clamp(1e-9, 1.0 - 1e-9);
                (f / (1.0 - f)).ln()
            }),
        )
    }
}

impl CostFunction for Transformed<'_> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> Result<f64, Error> {
        match self.inner.point(&self.theta(u), self.rtol) {
            Ok(p) => Ok(p.cost / self.scale),
            Err(_) => Ok(f64::INFINITY),
        }
    }
}

impl Gradient for Transformed<'_> {
    type Param = DVector<f64>;
    type Gradient = DVector<f64>;
    fn gradient(&self, u: &Self::Param) -> Result<DVector<f64>, Error> {
        let p = self.inner.point(&self.theta(u), self.rtol)?;
        let g = p.gradient();
        Ok(DVector::from_iterator(
            u.len(),
            (0..u.len()).map(|i| {
                let s = logistic(u[i]);
                g[i] * (self.upper[i] - self.lower[i]) * s * (1.0 - s) / self.scale
            }),
        ))
    }
}

/// Backtracking (Armijo) line search that treats a non-finite cost as "too far".
#[derive(Clone, Debug)]
pub struct SafeBacktracking {
    /// Armijo constant (1e-4).
    pub c: f64,
    /// Step factor per backtrack (0.5).
    pub rho: f64,
    /// Most trials (20).
    pub max_trials: usize,
    /// Longest first trial step (2, in units of u).
    pub max_step: f64,
    direction: Option<DVector<f64>>,
    x0: Option<DVector<f64>>,
    f0: f64,
    slope: f64,
    alpha: f64,
    trials: usize,
}

impl SafeBacktracking {
    /// The line search with the defaults of its fields.
    pub fn new() -> Self {
        SafeBacktracking {
            c: 1e-4,
            rho: 0.5,
            max_trials: 20,
            max_step: 2.0,
            direction: None,
            x0: None,
            f0: f64::INFINITY,
            slope: 0.0,
            alpha: 1.0,
            trials: 0,
        }
    }
}

impl Default for SafeBacktracking {
    fn default() -> Self {
        Self::new()
    }
}

impl LineSearch<DVector<f64>, f64> for SafeBacktracking {
    fn search_direction(&mut self, d: DVector<f64>) {
        self.direction = Some(d);
    }
    fn initial_step_length(&mut self, alpha: f64) -> Result<(), Error> {
        if !(alpha > 0.0 && alpha.is_finite()) {
            return Err(Error::msg("line search: initial step must be > 0"));
        }
        self.alpha = alpha;
        Ok(())
    }
}

type LsState = IterState<DVector<f64>, DVector<f64>, (), (), (), f64>;

impl SafeBacktracking {
    fn trial<O>(&mut self, problem: &mut Problem<O>, state: LsState) -> Result<LsState, Error>
    where
        O: CostFunction<Param = DVector<f64>, Output = f64>,
    {
        let d = self.direction.as_ref().expect("direction set in init");
        let x = self.x0.as_ref().expect("start set in init") + d * self.alpha;
        self.trials += 1;
        let c = problem.cost(&x)?;
        Ok(state
            .param(x)
            .cost(if c.is_finite() { c } else { f64::INFINITY }))
    }

    fn give_up(&mut self, state: LsState) -> LsState {
        state
            .param(self.x0.clone().expect("start set in init"))
            .cost(self.f0)
            .terminate_with(TerminationReason::SolverExit("no decrease".into()))
    }
}

impl<O> Solver<O, LsState> for SafeBacktracking
where
    O: CostFunction<Param = DVector<f64>, Output = f64>
        + Gradient<Param = DVector<f64>, Gradient = DVector<f64>>,
{
    fn name(&self) -> &str {
        "safe backtracking"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        mut state: LsState,
    ) -> Result<(LsState, Option<KV>), Error> {
        let x0 = state
            .take_param()
            .ok_or_else(|| Error::msg("line search needs a start"))?;
        let f0 = if state.get_cost().is_finite() {
            state.get_cost()
        } else {
            problem.cost(&x0)?
        };
        let g0 = match state.take_gradient() {
            Some(g) => g,
            None => problem.gradient(&x0)?,
        };
        let d = self
            .direction
            .clone()
            .ok_or_else(|| Error::msg("line search needs a direction"))?;
        self.slope = g0.dot(&d);
        self.f0 = f0;
        self.x0 = Some(x0);
        self.trials = 0;
        let norm = d.norm();
        self.alpha = self.alpha.min(if norm > 0.0 {
            self.max_step / norm
        } else {
            1.0
        });
        if self.slope.is_nan() || self.slope >= 0.0 {
            return Ok((self.give_up(state), None));
        }
        let state = self.trial(problem, state)?;
        Ok((state, None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        state: LsState,
    ) -> Result<(LsState, Option<KV>), Error> {
        if self.trials >= self.max_trials {
            return Ok((self.give_up(state), None));
        }
        self.alpha *= self.rho;
        Ok((self.trial(problem, state)?, None))
    }

    fn terminate(&mut self, state: &LsState) -> TerminationStatus {
        if state.get_cost() <= self.f0 + self.c * self.alpha * self.slope {
            TerminationStatus::Terminated(TerminationReason::SolverConverged)
        } else {
            TerminationStatus::NotTerminated
        }
    }
}

/// One L-BFGS run at integrator tolerance `rtol`; returns θ, argmin's termination and the
/// iteration count.
fn run_once(
    problem: &FitProblem,
    start: &DVector<f64>,
    max_iters: u64,
    rtol: f64,
) -> Result<(DVector<f64>, TerminationStatus, u64), FitError> {
    let layout = problem.layout();
    let (lower, upper) = (layout.lower(), layout.upper());
    let clipped = layout.clip(start);
    let scale = problem
        .point(&clipped, rtol)
        .map_err(|e| FitError::Start(e.to_string()))?
        .cost
        .max(f64::MIN_POSITIVE);
    let tp = Transformed {
        inner: problem,
        lower,
        upper,
        scale,
        rtol,
    };
    let u0 = tp.to_u(&clipped);
    let solver = LBFGS::new(SafeBacktracking::new(), 7)
        .with_tolerance_grad(1e-12)
        .and_then(|s| s.with_tolerance_cost(1e-12))
        .map_err(|e| FitError::Solver(e.to_string()))?;
    let mut res = Executor::new(tp, solver)
        .configure(|s| s.param(u0).max_iters(max_iters))
        .run()
        .map_err(FitError::from_optimiser)?;
    let u = {
        let state = res.state();
        state
            .get_best_param()
            .or(state.get_param())
            .cloned()
            .ok_or_else(|| FitError::Solver("L-BFGS returned no parameter".into()))?
    };
    let theta = res
        .problem
        .take_problem()
        .ok_or_else(|| FitError::Solver("problem lost".into()))?
        .theta(&u);
    let state = res.state();
    Ok((
        theta,
        state.get_termination_status().clone(),
        state.get_iter(),
    ))
}

/// Runs L-BFGS (loop tolerance, then polish at `final_rtol`).
pub fn run(
    problem: FitProblem,
    start: &DVector<f64>,
    settings: &SolverSettings,
) -> Result<SolverRun, FitError> {
    // L-BFGS builds its curvature from the steps: with P parameters it needs about P/2 times
    // the iterations it needs for (α, γ) (measured with a trigger offset: 35 instead of 21).
    let np = problem.layout().len() as u64;
    let max = (settings.max_iterations * np).div_ceil(2).max(2);
    let (theta, _, it1) = run_once(&problem, start, max, settings.rtol)?;
    let rest = max.saturating_sub(it1).max(1);
    let (theta, term, it2) = run_once(&problem, &theta, rest, settings.final_rtol)?;
    let status = if matches!(
        term,
        TerminationStatus::Terminated(TerminationReason::MaxItersReached)
    ) {
        FitStatus::MaxIterations
    } else if gn_step_in_se(&problem, &theta, settings) <= 0.5 {
        FitStatus::Converged
    } else {
        FitStatus::Stalled
    };
    Ok(SolverRun {
        problem,
        x: theta,
        status,
        iterations: it1 + it2,
    })
}

/// Length (in standard errors) of the bounded Gauss–Newton step from θ at `final_rtol`: how
/// far θ is from the optimum (infinite when it cannot be computed).
pub fn gn_step_in_se(problem: &FitProblem, x: &DVector<f64>, settings: &SolverSettings) -> f64 {
    let Ok(pt) = problem.point(x, settings.final_rtol) else {
        return f64::INFINITY;
    };
    let h = pt.normal();
    let g = pt.gradient();
    let (lo, hi) = problem.layout().step_bounds(x);
    let Some(p) = box_qp(&h, &g, &lo, &hi) else {
        return f64::INFINITY;
    };
    let predicted = -(g.dot(&p) + 0.5 * p.dot(&h.mul(&p)));
    (predicted.max(0.0) / (pt.cost / pt.residuals.len() as f64)).sqrt()
}
