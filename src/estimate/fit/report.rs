//! The report of one fit ([`FitReport`]): the estimates with their standard errors, the
//! nuisances, the uncertainty budget and the goodness of fit, the paper's D and Δ_n, and what the
//! fit cost. Its JSON form is `estimate::report`'s.

use super::outcome::FitStatus;
use super::settings::SolverKind;
use crate::chain::law::{Law, LawParam, Params};
use crate::estimate::inference::{Budget, GoodnessOfFit, NuisanceEstimates, Uncertainty};
use crate::estimate::objective::PaperMetrics;
use crate::estimate::parameters::{Estimate, ParameterLayout};
use crate::io::Experiment;
use crate::signal::baseline::Baseline;
use crate::signal::noise::NoiseEstimate;
use nalgebra::{DMatrix, DVector};

/// The result of one fit.
///
/// Serialized (serde) as an experiment's entry of the `granfit fit --json` document
/// (`estimate::report`).
#[derive(Debug, Clone)]
pub struct FitReport {
    /// The experiment's name (several, joined by '+', for a pooled fit).
    pub name: String,
    /// The bead material's name (of the first experiment in a pooled fit).
    pub material: String,
    /// The fitted sensor beads (of the first experiment in a pooled fit).
    pub sensors: Vec<usize>,
    /// The dissipation law fitted (default of [`super::FitSettings::law`]: the paper's).
    pub law: Law,
    /// The law's parameters in slot order ([`Law::params`]): fitted ones with their standard
    /// errors, held ones ([`ParameterSettings::hold`]) without.
    ///
    /// [`ParameterSettings::hold`]: crate::estimate::parameters::ParameterSettings::hold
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
    /// How the fit ended.
    pub status: FitStatus,
    /// Whether `status` is [`FitStatus::Converged`].
    pub converged: bool,
    /// The optimiser that ran.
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
    /// (`fit_pooled`, `estimate::studies::protocol`).
    pub normal_equations: Option<(DMatrix<f64>, DVector<f64>)>,
    /// Per experiment: the impact velocity, the sensor gains and the RC constant, fitted or
    /// held (a held value has no standard error).
    pub nuisances: Vec<NuisanceEstimates>,
    /// The uncertainty budget of α̂ and γ̂ ([`crate::estimate::inference::diagnostics`]; `None` without standard
    /// errors).
    pub budget: Option<Budget>,
    /// Whether the model explains the recording ([`crate::estimate::inference::diagnostics`]).
    pub goodness_of_fit: Option<GoodnessOfFit>,
    /// Per experiment and sensor: the noise estimate (sd, lag-1 autocorrelation) the noise
    /// units and the goodness of fit use.
    pub noise: Vec<Vec<NoiseEstimate>>,
    /// The fitted parameter vector over `parameters` (the point the report describes).
    pub x: DVector<f64>,
    /// Per experiment and fitted sensor: the window the fit compared, with the recording and
    /// the model reading at `x` ([`SensorWindow`]).
    pub windows: Vec<Vec<SensorWindow>>,
    /// Whether the data rows were put in noise units (the fit has priors; see
    /// [`crate::estimate::objective`]).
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

/// One sensor's window as the fit compared it at its end point: the recorded samples and the
/// model reading there ([`FitReport::windows`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SensorWindow {
    /// The sensor bead.
    pub bead: usize,
    /// The window's sample times on the file's time axis (µs; model time is this plus t₀).
    pub times_us: Vec<f64>,
    /// The recording there, its baseline removed (N).
    pub recorded: Vec<f64>,
    /// The model reading `g_n · HP_τ(F_n(t + t₀))` at the fit (N).
    pub model: Vec<f64>,
}

impl SensorWindow {
    /// Recording − model at each sample (N): the fit's residual in force units.
    pub fn residuals(&self) -> Vec<f64> {
        self.recorded
            .iter()
            .zip(&self.model)
            .map(|(y, m)| y - m)
            .collect()
    }
}
