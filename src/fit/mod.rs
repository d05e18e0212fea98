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
//!
//! **Real recordings.** Each sensor's baseline is estimated before its pulse and subtracted
//! by default ([`crate::objective::BaselineRule`]); with [`FitSettings::fit_trigger`] a trigger
//! offset t₀ per experiment (the model compared as `F(t_file + t₀)`, t₀ ∈ ±5 µs by default) is
//! fitted with (α, γ): θ = (α, γ, t₀) for one experiment, (α, γ, t₀_1, …, t₀_E) for a pooled
//! fit, whose experiments keep their own offsets. A 0.5 µs offset left unfitted biases a steel
//! fit's α̂ by ≈ 20 standard errors; fitted, α̂ and γ̂ are unbiased and t₀'s standard error is
//! ≈ 0.013 µs (`tests/fit_trigger.rs`, `tests/fit_calibration.rs`).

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
use crate::objective::{Baseline, ObjectiveError, ObjectiveSettings, PaperMetrics, Target};
use crate::simulate::{SimError, SimSettings, Simulator};
use argmin::core::{Executor, State, TerminationReason, TerminationStatus};
use nalgebra::{DMatrix, DVector};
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
    /// Most iterations, polish included (default 30; L-BFGS gets P/2 times as many for P
    /// parameters, see [`lbfgs`]).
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
    /// Also fit a trigger offset t₀ (µs) per experiment: the model is compared as
    /// `F(t_file + t₀)`, for recordings whose t = 0 is not exactly the striker's first contact
    /// (default false; real recordings should turn it on). See [`problem`].
    pub fit_trigger: bool,
    /// Bounds of every trigger offset (µs; default ±5: an oscilloscope's trigger is a fraction
    /// of a µs to a few µs off; a steel pulse rises in ≈ 7 µs).
    pub trigger_bounds_us: (f64, f64),
    /// Start of the trigger offsets, one per experiment (default `None`: estimated at the
    /// start, see [`start`]).
    pub trigger_start_us: Option<Vec<f64>>,
    /// Convergence: last step |Δt₀| ≤ this for every trigger offset (µs; default 1e-4, a few
    /// percent of a steel experiment's standard error of t₀).
    pub xtol_trigger_us: f64,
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
            fit_trigger: false,
            trigger_bounds_us: DEFAULT_TRIGGER_BOUNDS_US,
            trigger_start_us: None,
            xtol_trigger_us: 1e-4,
        }
    }
}

/// Default bounds of a fitted trigger offset (µs).
pub const DEFAULT_TRIGGER_BOUNDS_US: (f64, f64) = (-5.0, 5.0);

impl FitSettings {
    /// Lower and upper bounds of a parameter vector of `n` entries: α, γ, then trigger offsets.
    pub fn parameter_bounds(&self, n: usize) -> (Vec<f64>, Vec<f64>) {
        let (lo, hi) = (self.bounds.lower(), self.bounds.upper());
        let (tl, th) = self.trigger_bounds_us;
        let lower = (0..n).map(|i| if i < 2 { lo[i] } else { tl }).collect();
        let upper = (0..n).map(|i| if i < 2 { hi[i] } else { th }).collect();
        (lower, upper)
    }

    /// A parameter vector clipped into its bounds.
    pub fn clip(&self, x: &DVector<f64>) -> DVector<f64> {
        let (lo, hi) = self.parameter_bounds(x.len());
        DVector::from_iterator(x.len(), (0..x.len()).map(|i| x[i].clamp(lo[i], hi[i])))
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), FitError> {
        let bad = |m: String| Err(FitError::Settings(m));
        self.bounds.validate().map_err(FitError::Settings)?;
        let (tl, th) = self.trigger_bounds_us;
        if !(tl.is_finite() && th.is_finite() && tl < th) {
            return bad(format!(
                "trigger bounds [{tl}, {th}] µs (expected lo < hi, finite)"
            ));
        }
        if let Some(t) = &self.trigger_start_us {
            if let Some(v) = t.iter().find(|v| !(**v >= tl && **v <= th)) {
                return bad(format!(
                    "trigger start {v} µs is outside the trigger bounds [{tl}, {th}] µs"
                ));
            }
        }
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
            ("xtol_trigger_us", self.xtol_trigger_us),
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
    /// The fitted trigger offsets t₀ (µs; the model is compared as `F(t_file + t₀)`), one per
    /// experiment, when `fit_trigger` is on; empty otherwise.
    pub trigger_offsets: Vec<Estimate>,
    /// Where the optimiser started the trigger offsets (µs; empty without `fit_trigger`).
    pub trigger_start_us: Vec<f64>,
    /// Per experiment: each fitted sensor's baseline estimate (N), subtracted before the fit.
    pub baselines: Vec<Vec<Baseline>>,
    /// `(JᵀJ, Jᵀr)` at the fit, over (α, γ[, t₀ per experiment]): the local quadratic model of
    /// Φ, which lets a pooled fit start from the combination of its experiments' fits
    /// ([`protocol::fit_pooled`]).
    #[serde(skip)]
    pub normal_equations: Option<(DMatrix<f64>, DVector<f64>)>,
}

impl FitReport {
    pub fn params(&self) -> Params {
        Params::new(self.alpha.value, self.gamma.value)
    }

    /// The (first) experiment's fitted trigger offset, if fitted.
    pub fn trigger_offset(&self) -> Option<&Estimate> {
        self.trigger_offsets.first()
    }

    /// The fitted trigger offsets' values (µs), one per experiment (empty if not fitted).
    pub fn trigger_values_us(&self) -> Vec<f64> {
        self.trigger_offsets.iter().map(|e| e.value).collect()
    }

    /// What the report must say about the inputs: sensors whose baseline could not be
    /// estimated (and was taken as 0).
    pub fn notes(&self) -> Vec<String> {
        let names: Vec<&str> = self.name.split('+').collect();
        let mut out = Vec::new();
        for (i, b) in self.baselines.iter().enumerate() {
            for note in b.iter().filter_map(Baseline::note) {
                match (self.baselines.len() > 1, names.get(i)) {
                    (true, Some(n)) => out.push(format!("{n}: {note}")),
                    _ => out.push(note),
                }
            }
        }
        out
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
    let mut problem = FitProblem::new(members, settings.rtol).with_trigger(settings.fit_trigger);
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
    let t0_start: Vec<f64> = if !settings.fit_trigger {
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
    let mut best: Option<(DVector<f64>, FitStatus, f64, DVector<f64>)> = None;
    let mut starts = vec![problem.x_of(first, &t0_start)];
    let mut i = 0;
    while i < starts.len() {
        let s0 = starts[i].clone();
        i += 1;
        problem.set_rtol(settings.rtol);
        let (p, x, status, iters) = match settings.solver {
            SolverKind::GaussNewton => run_gauss_newton(problem, &s0, settings)?,
            SolverKind::Lbfgs => lbfgs::run(problem, &s0, settings)?,
        };
        problem = p;
        runs += 1;
        iterations += iters;
        problem.set_rtol(settings.final_rtol);
        let cost = problem.point(&x).map(|pt| pt.cost).unwrap_or(f64::INFINITY);
        if best.as_ref().is_none_or(|b| cost < b.2) {
            best = Some((x, status, cost, s0));
        }
        let (x, status, cost, _) = best.clone().unwrap();
        let suspicious = status != FitStatus::Converged
            || on_bound(&x, settings)
            || cost > FALLBACK_COST_RATIO * floor;
        if runs == 1 && suspicious {
            if let Some(scan) = &scan {
                let t0 = if settings.fit_trigger {
                    &scan.trigger_us[..]
                } else {
                    &[]
                };
                starts.extend(
                    start::fallback_starts(scan, &settings.bounds)
                        .into_iter()
                        .map(|p| problem.x_of(p, t0)),
                );
            }
        }
        if !suspicious {
            break;
        }
    }
    let (x, status, _, start) = best.unwrap();
    let mut report = finish(
        name, material, problem, &x, status, iterations, &start, settings, t0,
    )?;
    report.starts = runs;
    report.noise_floor = floor;
    report.cost_ratio = report.cost / floor;
    Ok(report)
}

/// A first fit whose objective exceeds this multiple of the noise floor tries the fallback
/// starts of [`start::fallback_starts`] (default 10).
pub const FALLBACK_COST_RATIO: f64 = 10.0;

fn on_bound(x: &DVector<f64>, s: &FitSettings) -> bool {
    let b = &s.bounds;
    bound_side(x[0], b.alpha).is_some()
        || bound_side(x[1], b.gamma).is_some()
        || x.iter()
            .skip(2)
            .any(|v| bound_side(*v, s.trigger_bounds_us).is_some())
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
    start: &DVector<f64>,
    settings: &FitSettings,
) -> Result<(FitProblem, DVector<f64>, FitStatus, u64), FitError> {
    let (lower, upper) = settings.parameter_bounds(problem.n_params());
    let mut solver = gauss_newton::BoundedGaussNewton::new(lower, upper, settings.final_rtol);
    solver.xtol_alpha = settings.xtol_alpha;
    solver.xtol_gamma_rel = settings.xtol_gamma_rel;
    solver.xtol_trigger_us = settings.xtol_trigger_us;
    solver.step_tol_se = settings.step_tol_se;
    let x0 = start.clone();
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
    Ok((problem, x, status, iterations))
}

/// Evaluates the final point at `final_rtol` and builds the report.
#[allow(clippy::too_many_arguments)]
fn finish(
    name: String,
    material: String,
    problem: FitProblem,
    x: &DVector<f64>,
    status: FitStatus,
    iterations: u64,
    start: &DVector<f64>,
    settings: &FitSettings,
    t0: Instant,
) -> Result<FitReport, FitError> {
    problem.set_rtol(settings.final_rtol);
    let point = problem
        .point(x)
        .map_err(|e| FitError::Solver(format!("the final point cannot be simulated: {e}")))?;
    let targets = problem.targets();
    let mut blocks = Vec::new();
    let mut metrics = Vec::new();
    let mut row = 0;
    for (target, (sim, ev)) in targets.iter().zip(&point.members) {
        let n = ev.residuals.len();
        let jac = point.jacobian.rows(row, n).into_owned();
        row += n;
        blocks.extend(target.influence_with(sim, ev, &jac));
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
    let theta = problem::theta_of(x);
    let trigger_offsets = (2..x.len())
        .map(|i| Estimate {
            value: x[i],
            std: unc.as_ref().map(|u| u.extra_std[i - 2]),
            bound: side(x[i], settings.trigger_bounds_us),
        })
        .collect();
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
        start: problem::theta_of(start),
        samples: targets.iter().map(Target::n_samples).sum(),
        starts: 1,
        noise_floor: f64::NAN,
        cost_ratio: f64::NAN,
        trigger_offsets,
        trigger_start_us: start.iter().skip(2).copied().collect(),
        baselines: targets.iter().map(Target::baselines).collect(),
        normal_equations: {
            let j = &point.jacobian;
            Some((j.tr_mul(j), j.tr_mul(&point.residuals)))
        },
    })
}

/// A [`Simulator`] boxed as an [`Evaluator`] for `exp`'s scene.
pub fn simulator_for(exp: &Experiment) -> Result<Box<dyn Evaluator>, FitError> {
    Ok(Box::new(
        Simulator::new(&exp.scene(), SimSettings::default()).map_err(FitError::Scene)?,
    ))
}
