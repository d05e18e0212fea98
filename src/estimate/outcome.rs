//! What a fit returns: its status, each estimate with its standard error and bound, the
//! report of the whole fit, and why a fit could not be done.

use super::diagnostics::{Budget, GoodnessOfFit, NuisanceEstimates};
use super::parameters::ParameterLayout;
use super::uncertainty::Uncertainty;
use super::SolverKind;
use crate::chain::law::{Law, LawParam, Params};
use crate::chain::simulate::SimError;
use crate::estimate::metrics::PaperMetrics;
use crate::estimate::objective::ObjectiveError;
use crate::io::Experiment;
use crate::signal::baseline::Baseline;
use crate::signal::noise::NoiseEstimate;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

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

impl FitError {
    /// An error of an optimiser run: a simulation that failed where no step can be shortened
    /// (the start) is [`FitError::Start`], anything else [`FitError::Solver`].
    pub fn from_optimiser(e: argmin::core::Error) -> Self {
        if super::problem::is_simulation_failure(&e) {
            FitError::Start(e.to_string())
        } else {
            FitError::Solver(e.to_string())
        }
    }
}

/// The result of one fit.
///
/// Serialized (serde) as an experiment's entry of the `granfit fit --json` document
/// ([`super::report`]).
#[derive(Debug, Clone)]
pub struct FitReport {
    /// The experiment's name (several, joined by '+', for a pooled fit).
    pub name: String,
    pub material: String,
    pub sensors: Vec<usize>,
    /// The dissipation law fitted (default of [`super::FitSettings::law`]: the paper's).
    pub law: Law,
    /// The law's parameters in slot order ([`Law::params`]): fitted ones with their standard
    /// errors, held ones (`FitSettings::hold`) without.
    pub law_estimates: Vec<(LawParam, Estimate)>,
    /// Correlation of the first two fitted law parameters, α̂ and γ̂ for the paper's law (NaN
    /// without standard errors or with one fitted parameter).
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
    /// The fitted parameters (the rows and columns of `normal_equations` and of the
    /// uncertainty's full covariance).
    pub parameters: ParameterLayout,
    /// `(JᵀJ, Jᵀr)` at the fit, over `parameters`: the local quadratic model of Φ, which lets a
    /// pooled fit start from the combination of its experiments' fits
    /// ([`super::protocol::fit_pooled`]).
    pub normal_equations: Option<(DMatrix<f64>, DVector<f64>)>,
    /// Per experiment: the impact velocity, the sensor gains and the RC constant, fitted or
    /// held (a held value has no standard error).
    pub nuisances: Vec<NuisanceEstimates>,
    /// The uncertainty budget of α̂ and γ̂ ([`super::diagnostics`]; `None` without standard
    /// errors).
    pub budget: Option<Budget>,
    /// Whether the model explains the recording ([`super::diagnostics`]).
    pub goodness_of_fit: Option<GoodnessOfFit>,
    /// Per experiment and sensor: the noise estimate (sd, lag-1 autocorrelation) the noise
    /// units and the goodness of fit use.
    pub noise: Vec<Vec<NoiseEstimate>>,
    /// Whether the data rows were put in noise units (the fit has priors; see
    /// [`super::residuals`]).
    pub noise_units: bool,
}

impl FitReport {
    /// The fitted law and its parameters.
    pub fn params(&self) -> Params {
        let theta: Vec<f64> = self.law_estimates.iter().map(|(_, e)| e.value).collect();
        Params::of_law(self.law, &theta).expect("one estimate per law parameter")
    }

    /// The estimate of the law parameter `param`, if the law has it.
    pub fn law_estimate(&self, param: LawParam) -> Option<&Estimate> {
        self.law_estimates
            .iter()
            .find(|(q, _)| *q == param)
            .map(|(_, e)| e)
    }

    /// The estimate of `param`: the law's, or (for a law without it) the value the law holds
    /// it at, without a standard error (the dashpot's α = 1).
    pub fn estimate(&self, param: LawParam) -> Estimate {
        self.law_estimate(param).copied().unwrap_or(Estimate {
            value: param.spec().neutral,
            std: None,
            bound: None,
        })
    }

    /// α̂ ([`FitReport::estimate`] of α).
    pub fn alpha(&self) -> Estimate {
        self.estimate(LawParam::Alpha)
    }

    /// γ̂ ([`FitReport::estimate`] of γ).
    pub fn gamma(&self) -> Estimate {
        self.estimate(LawParam::Gamma)
    }

    /// The (first) experiment's fitted trigger offset, if fitted.
    pub fn trigger_offset(&self) -> Option<&Estimate> {
        self.trigger_offsets.first()
    }

    /// The fitted trigger offsets' values (µs), one per experiment (empty if not fitted).
    pub fn trigger_values_us(&self) -> Vec<f64> {
        self.trigger_offsets.iter().map(|e| e.value).collect()
    }

    /// The recording of `exp` (the experiment this report fitted) as the fit read it: each
    /// sensor's estimated baseline subtracted and the time axis moved by the fitted trigger
    /// offset (model time = file time + t₀), so that plots and scans compare it with the model
    /// directly.
    pub fn corrected(&self, exp: &Experiment) -> Experiment {
        let mut e = exp.clone();
        if let Some(tr) = e.traces.as_mut() {
            let t0 = self.trigger_values_us().first().copied().unwrap_or(0.0);
            for t in tr.time_us.iter_mut() {
                *t += t0;
            }
            if let Some(bases) = self.baselines.first() {
                for b in bases {
                    if let Some(j) = tr.beads.iter().position(|&x| x == b.bead) {
                        for f in tr.forces[j].iter_mut() {
                            *f -= b.value_n;
                        }
                    }
                }
            }
        }
        e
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
