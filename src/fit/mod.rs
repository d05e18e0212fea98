//! Fitting (α, γ) to recordings.
//!
//! ```no_run
//! use granfit::experiment::load_manifest;
//! use granfit::fit::{fit_experiment, FitSettings};
//! let exp = load_manifest("data/steel/steel-01.toml".as_ref())?;
//! let report = fit_experiment(&exp, &FitSettings::default())?;
//! println!("alpha = {} ± {:?}", report.alpha.value, report.alpha.std);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! * [`objective`](crate::objective): the combined D + Δ least-squares objective and the paper's
//!   D and Δ_n.
//! * [`problem`]: the objective as an argmin problem (simulations, caching, counting).
//! * [`gauss_newton`] (default) and [`lbfgs`]: the optimisers, both keeping θ in the box
//!   [`Bounds`] on every step.
//! * [`start`]: the deterministic initial guess (a coarse scan along the D valley).
//! * [`uncertainty`]: sandwich standard errors with a HAC residual covariance.
//! * [`protocol`]: the paper's per-sensor protocol, summaries over experiments, pooled fits.

pub mod batch;
pub mod gauss_newton;
pub mod lbfgs;
pub mod problem;
pub mod protocol;
pub mod qp;
pub mod report;
pub mod start;
pub mod uncertainty;

use crate::experiment::Experiment;
use crate::model::Params;
use crate::objective::{ObjectiveError, ObjectiveSettings, PaperMetrics, Target};
use crate::simulate::{SimError, SimSettings, Simulator};
use argmin::core::{Executor, State, TerminationReason, TerminationStatus};
use nalgebra::{DVector, Matrix2, Vector2};
use problem::{Evaluator, FitProblem, Member};
use serde::Serialize;
use std::time::Instant;
use uncertainty::{Uncertainty, UncertaintySettings};

pub use protocol::{fit_paper_protocol, fit_pooled, summarize, PaperProtocol, Summary};

/// Box bounds on θ, enforced on every step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bounds {
    /// α ∈ [lo, hi] (default [0.5, 3]).
    pub alpha: (f64, f64),
    /// γ ∈ [lo, hi] (default [−50, −1e-6]: dissipative).
    pub gamma: (f64, f64),
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds {
            alpha: (0.5, 3.0),
            gamma: (-50.0, -1e-6),
        }
    }
}

impl Bounds {
    pub fn lower(&self) -> [f64; 2] {
        [self.alpha.0, self.gamma.0]
    }
    pub fn upper(&self) -> [f64; 2] {
        [self.alpha.1, self.gamma.1]
    }
    pub fn validate(&self) -> Result<(), String> {
        let (a, g) = (self.alpha, self.gamma);
        if !(a.0.is_finite() && a.1.is_finite() && a.0 > 0.0 && a.0 < a.1) {
            return Err(format!(
                "alpha bounds [{}, {}] (expected 0 < lo < hi, finite)",
                a.0, a.1
            ));
        }
        if !(g.0.is_finite() && g.1.is_finite() && g.0 < g.1) {
            return Err(format!(
                "gamma bounds [{}, {}] (expected lo < hi, finite)",
                g.0, g.1
            ));
        }
        Ok(())
    }
    /// θ clipped into the box.
    pub fn clip(&self, p: Params) -> Params {
        Params::new(
            p.alpha.clamp(self.alpha.0, self.alpha.1),
            p.gamma.clamp(self.gamma.0, self.gamma.1),
        )
    }
}

/// The optimiser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SolverKind {
    /// Bounded Gauss–Newton with a line search ([`gauss_newton`]; default).
    #[default]
    GaussNewton,
    /// L-BFGS on box-transformed parameters ([`lbfgs`]).
    Lbfgs,
}

impl std::str::FromStr for SolverKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "gn" | "gauss-newton" | "gauss_newton" => Ok(SolverKind::GaussNewton),
            "lbfgs" | "l-bfgs" => Ok(SolverKind::Lbfgs),
            _ => Err(format!("unknown solver '{s}' (expected gn or lbfgs)")),
        }
    }
}

/// Everything a fit can be told; see each field for its default.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitSettings {
    /// Sensor beads to fit (default `None`: every recorded sensor).
    pub sensors: Option<Vec<usize>>,
    /// Optimiser (default Gauss–Newton).
    pub solver: SolverKind,
    /// Start (default `None`: the deterministic start search of [`start`]).
    pub start: Option<Params>,
    /// Bounds (default α ∈ [0.5, 3], γ ∈ [−50, −1e-6]).
    pub bounds: Bounds,
    /// Objective: windows, peak estimator, weights (default [`ObjectiveSettings::default`]).
    pub objective: ObjectiveSettings,
    /// Integrator tolerance while iterating (default 1e-6: 2.8e-4 of the peak, well below 1 %
    /// noise, at a third of the cost of the default 3e-9).
    pub rtol: f64,
    /// Integrator tolerance of the polish iterations and the reported point (default 1e-7: on
    /// noise-free synthetic data the fit is then within 2e-4 of the true α and 4e-4 of γ,
    /// under 5 % of the standard errors at 1 % noise; at 1e-6 throughout the bias reaches
    /// 2e-3 in α, 0.7 standard errors).
    pub final_rtol: f64,
    /// Most iterations, polish included (default 30).
    pub max_iterations: u64,
    /// Convergence: the last step is shorter than this many standard errors (default 0.05;
    /// see [`gauss_newton`]).
    pub step_tol_se: f64,
    /// Convergence, alternatively: last step |Δα| ≤ this (default 1e-4).
    pub xtol_alpha: f64,
    /// Convergence: last step |Δγ| ≤ this × |γ| (default 1e-4).
    pub xtol_gamma_rel: f64,
    /// Standard errors (default HAC with Andrews' bandwidth).
    pub uncertainty: UncertaintySettings,
}

impl Default for FitSettings {
    fn default() -> Self {
        FitSettings {
            sensors: None,
            solver: SolverKind::GaussNewton,
            start: None,
            bounds: Bounds::default(),
            objective: ObjectiveSettings::default(),
            rtol: 1e-6,
            final_rtol: 1e-7,
            max_iterations: 30,
            step_tol_se: 0.05,
            xtol_alpha: 1e-4,
            xtol_gamma_rel: 1e-4,
            uncertainty: UncertaintySettings::default(),
        }
    }
}

impl FitSettings {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), FitError> {
        let bad = |m: String| Err(FitError::Settings(m));
        self.bounds.validate().map_err(FitError::Settings)?;
        self.objective.validate()?;
        for (name, v) in [("rtol", self.rtol), ("final_rtol", self.final_rtol)] {
            if !(v.is_finite() && v > 0.0 && v < 1e-2) {
                return bad(format!("{name} = {v} (expected 0 < {name} < 0.01)"));
            }
        }
        if self.final_rtol > self.rtol {
            return bad(format!(
                "final_rtol = {} is looser than rtol = {} (expected final_rtol <= rtol)",
                self.final_rtol, self.rtol
            ));
        }
        if self.max_iterations == 0 {
            return bad("max_iterations = 0 (expected >= 1)".into());
        }
        for (name, v) in [
            ("step_tol_se", self.step_tol_se),
            ("xtol_alpha", self.xtol_alpha),
            ("xtol_gamma_rel", self.xtol_gamma_rel),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("{name} = {v} (expected > 0)"));
            }
        }
        if let Some(p) = self.start {
            let b = &self.bounds;
            if !(p.alpha >= b.alpha.0
                && p.alpha <= b.alpha.1
                && p.gamma >= b.gamma.0
                && p.gamma <= b.gamma.1)
            {
                return bad(format!(
                    "start (alpha {}, gamma {}) is outside the bounds alpha [{}, {}], gamma [{}, {}]",
                    p.alpha, p.gamma, b.alpha.0, b.alpha.1, b.gamma.0, b.gamma.1
                ));
            }
        }
        if let Some(s) = &self.sensors {
            if s.is_empty() {
                return bad("sensors: empty list (expected at least one bead)".into());
            }
        }
        if let Some(b) = self.uncertainty.bandwidth_samples {
            if !(b.is_finite() && b >= 1.0) {
                return bad(format!("bandwidth_samples = {b} (expected >= 1)"));
            }
        }
        Ok(())
    }
}

/// Why a fit stopped (kept apart from errors: every status comes with a result).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FitStatus {
    /// The last step was below the tolerances at the final integrator tolerance.
    Converged,
    /// `max_iterations` reached first.
    MaxIterations,
    /// No trial point along the step decreased the objective (at the final tolerance).
    Stalled,
}

impl std::fmt::Display for FitStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FitStatus::Converged => "converged",
            FitStatus::MaxIterations => "max iterations",
            FitStatus::Stalled => "stalled (no decrease along the step)",
        })
    }
}

/// Which bound a parameter ended on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundSide {
    Lower,
    Upper,
}

/// A fitted parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    pub value: f64,
    /// Standard error (`None` when the Hessian is singular). When `bound` is set it is
    /// one-sided: the interval extends only into the box.
    pub std: Option<f64>,
    /// The bound the estimate ended on, if any.
    pub bound: Option<BoundSide>,
}

/// Why a fit could not be done (a fit that ran reports a [`FitStatus`] instead).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("invalid fit settings: {0}")]
    Settings(String),
    #[error(transparent)]
    Objective(#[from] ObjectiveError),
    #[error("cannot simulate the experiment's scene: {0}")]
    Scene(SimError),
    #[error("no starting point could be simulated: {0}")]
    Start(String),
    #[error("the optimiser failed: {0}")]
    Solver(String),
}

/// The result of one fit.
#[derive(Debug, Clone, Serialize)]
pub struct FitReport {
    /// The experiment's name (several, joined by '+', for a pooled fit).
    pub name: String,
    pub material: String,
    pub sensors: Vec<usize>,
    pub alpha: Estimate,
    pub gamma: Estimate,
    /// Correlation of α̂ and γ̂ (NaN without standard errors).
    pub correlation: f64,
    /// Full uncertainty estimate.
    pub uncertainty: Option<Uncertainty>,
    /// The paper's D and Δ_n at the fit (one entry per experiment).
    pub metrics: Vec<PaperMetrics>,
    /// Φ = ½‖r‖² at the fit.
    pub cost: f64,
    pub status: FitStatus,
    pub converged: bool,
    pub solver: SolverKind,
    /// Iterations of the optimiser (polish included; the start search not).
    pub iterations: u64,
    /// Simulations run, start search included (one per experiment and θ).
    pub simulations: usize,
    /// Simulations that failed (their trial points were rejected).
    pub failed_simulations: usize,
    /// Wall time of the fit (s), from target to report.
    pub seconds: f64,
    /// Where the optimiser started.
    pub start: Params,
    /// Samples used (all experiments).
    pub samples: usize,
    /// Optimiser runs (1, or more when the fallback starts were tried).
    pub starts: usize,
    /// Φ expected at the truth for white noise of the recording's level.
    pub noise_floor: f64,
    /// `cost / noise_floor`: ≈ 1 when the model fits down to the noise.
    pub cost_ratio: f64,
    /// `(JᵀJ, Jᵀr)` at the fit: the local quadratic model of Φ, which lets a pooled fit start
    /// from the combination of its experiments' fits ([`protocol::fit_pooled`]).
    #[serde(skip)]
    pub normal_equations: Option<(Matrix2<f64>, Vector2<f64>)>,
}

impl FitReport {
    pub fn params(&self) -> Params {
        Params::new(self.alpha.value, self.gamma.value)
    }
}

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
    let t0 = Instant::now();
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
    fit_members(name, material, members, settings, t0)
}

/// Fits a prepared set of members (targets with their evaluators): the engine behind
/// [`fit_experiment`], open for tests that substitute the simulator.
pub fn fit_members(
    name: String,
    material: String,
    members: Vec<Member>,
    settings: &FitSettings,
    t0: Instant,
) -> Result<FitReport, FitError> {
    settings.validate()?;
    let mut problem = FitProblem::new(members, settings.rtol);
    let floor: f64 = problem.targets().iter().map(Target::noise_floor).sum();
    let scan = match settings.start {
        Some(_) => None,
        None => Some(start::scan(&problem, &settings.bounds)?),
    };
    let first = settings.start.or(scan.as_ref().map(|s| s.start)).unwrap();
    let mut runs = 0;
    let mut iterations = 0;
    let mut best: Option<(Params, FitStatus, f64, Params)> = None;
    let mut starts = vec![first];
    let mut i = 0;
    while i < starts.len() {
        let s0 = starts[i];
        i += 1;
        problem.set_rtol(settings.rtol);
        let (p, theta, status, iters) = match settings.solver {
            SolverKind::GaussNewton => run_gauss_newton(problem, s0, settings)?,
            SolverKind::Lbfgs => lbfgs::run(problem, s0, settings)?,
        };
        problem = p;
        runs += 1;
        iterations += iters;
        problem.set_rtol(settings.final_rtol);
        let cost = problem
            .point(theta)
            .map(|pt| pt.cost)
            .unwrap_or(f64::INFINITY);
        if best.as_ref().is_none_or(|b| cost < b.2) {
            best = Some((theta, status, cost, s0));
        }
        let (theta, status, cost, _) = best.unwrap();
        let suspicious = status != FitStatus::Converged
            || on_bound(theta, &settings.bounds)
            || cost > FALLBACK_COST_RATIO * floor;
        if runs == 1 && suspicious {
            if let Some(scan) = &scan {
                starts.extend(start::fallback_starts(scan, &settings.bounds));
            }
        }
        if !suspicious {
            break;
        }
    }
    let (theta, status, _, start) = best.unwrap();
    let mut report = finish(
        name, material, problem, theta, status, iterations, start, settings, t0,
    )?;
    report.starts = runs;
    report.noise_floor = floor;
    report.cost_ratio = report.cost / floor;
    Ok(report)
}

/// A first fit whose objective exceeds this multiple of the noise floor tries the fallback
/// starts of [`start::fallback_starts`] (default 10).
pub const FALLBACK_COST_RATIO: f64 = 10.0;

fn on_bound(p: Params, b: &Bounds) -> bool {
    bound_side(p.alpha, b.alpha).is_some() || bound_side(p.gamma, b.gamma).is_some()
}

/// Which bound `v` sits on (within 1e-7 of the box's width).
pub fn bound_side(v: f64, (lo, hi): (f64, f64)) -> Option<BoundSide> {
    let tol = 1e-7 * (hi - lo);
    if v <= lo + tol {
        Some(BoundSide::Lower)
    } else if v >= hi - tol {
        Some(BoundSide::Upper)
    } else {
        None
    }
}

fn run_gauss_newton(
    problem: FitProblem,
    start: Params,
    settings: &FitSettings,
) -> Result<(FitProblem, Params, FitStatus, u64), FitError> {
    let b = &settings.bounds;
    let mut solver =
        gauss_newton::BoundedGaussNewton::new(b.lower(), b.upper(), settings.final_rtol);
    solver.xtol_alpha = settings.xtol_alpha;
    solver.xtol_gamma_rel = settings.xtol_gamma_rel;
    solver.step_tol_se = settings.step_tol_se;
    let x0 = DVector::from_vec(vec![start.alpha, start.gamma]);
    let res = Executor::new(problem, solver)
        .configure(|s| {
            s.param(x0)
                .max_iters(settings.max_iterations)
                .counting(true)
        })
        .run()
        .map_err(|e| {
            if problem::is_simulation_failure(&e) {
                FitError::Start(e.to_string())
            } else {
                FitError::Solver(e.to_string())
            }
        })?;
    let mut res = res;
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
    Ok((problem, Params::new(x[0], x[1]), status, iterations))
}

/// Evaluates the final point at `final_rtol` and builds the report.
#[allow(clippy::too_many_arguments)]
fn finish(
    name: String,
    material: String,
    problem: FitProblem,
    theta: Params,
    status: FitStatus,
    iterations: u64,
    start: Params,
    settings: &FitSettings,
    t0: Instant,
) -> Result<FitReport, FitError> {
    problem.set_rtol(settings.final_rtol);
    let point = problem
        .point(theta)
        .map_err(|e| FitError::Solver(format!("the final point cannot be simulated: {e}")))?;
    let targets = problem.targets();
    let mut blocks = Vec::new();
    let mut metrics = Vec::new();
    for (target, (sim, ev)) in targets.iter().zip(&point.members) {
        blocks.extend(target.influence(sim, ev));
        metrics.push(target.paper_metrics(sim));
    }
    let unc = uncertainty::sandwich(&point.jacobian, &blocks, &settings.uncertainty);
    let b = &settings.bounds;
    let side = bound_side;
    let counts = problem.counts();
    let sensors = targets
        .first()
        .map(|t| t.request.sensors.clone())
        .unwrap_or_default();
    Ok(FitReport {
        name,
        material,
        sensors,
        alpha: Estimate {
            value: theta.alpha,
            std: unc.as_ref().map(|u| u.std[0]),
            bound: side(theta.alpha, b.alpha),
        },
        gamma: Estimate {
            value: theta.gamma,
            std: unc.as_ref().map(|u| u.std[1]),
            bound: side(theta.gamma, b.gamma),
        },
        correlation: unc.as_ref().map_or(f64::NAN, |u| u.correlation),
        uncertainty: unc,
        metrics,
        cost: point.cost,
        converged: status == FitStatus::Converged,
        status,
        solver: settings.solver,
        iterations,
        simulations: counts.simulations,
        failed_simulations: counts.failed,
        seconds: t0.elapsed().as_secs_f64(),
        start,
        samples: targets.iter().map(Target::n_samples).sum(),
        starts: 1,
        noise_floor: f64::NAN,
        cost_ratio: f64::NAN,
        normal_equations: {
            let j = &point.jacobian;
            let h = j.tr_mul(j);
            let g = j.tr_mul(&point.residuals);
            Some((
                Matrix2::new(h[(0, 0)], h[(0, 1)], h[(1, 0)], h[(1, 1)]),
                Vector2::new(g[0], g[1]),
            ))
        },
    })
}

/// A [`Simulator`] boxed as an [`Evaluator`] for `exp`'s scene.
pub fn simulator_for(exp: &Experiment) -> Result<Box<dyn Evaluator>, FitError> {
    Ok(Box::new(
        Simulator::new(&exp.scene(), SimSettings::default()).map_err(FitError::Scene)?,
    ))
}
