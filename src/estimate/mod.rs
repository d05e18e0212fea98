//! Estimating a dissipation law's parameters from recordings, in rooms along the data path
//! (below the block-arrow linear algebra of pooled fits, [`arrow`], which knows none of them):
//! what a fit compares ([`objective`]: targets, residuals, the paper's D and Δ_n), its parameter
//! vector ([`parameters`]), what the fit knows of its uncertainty ([`inference`]), the fit
//! itself ([`fit`]: settings, problem, start, Gauss–Newton and L-BFGS, the driver and its
//! report), the report's JSON ([`report`]), and what many fits make ([`studies`]: the paper's
//! protocol, batches and Table I, law comparison, profiles, scans), and the posterior sampled
//! ([`posterior`]: the sample likelihood with NUTS, `granfit sample`). Each room imports only
//! the rooms before it in this list.
//!
//! ```
//! use granfit::io::load_manifest;
//! use granfit::estimate::{fit_experiment, FitSettings};
//! let exp = load_manifest("data/paper/steel-01.toml".as_ref())?;
//! let report = fit_experiment(&exp, &FitSettings::default())?;
//! println!("alpha = {} ± {:?}", report.alpha().value, report.alpha().std);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The model fitted is the one of the model document, `docs/model.md`. Real recordings: each
//! sensor's baseline is estimated before its pulse and subtracted by default
//! ([`crate::signal::baseline::BaselineRule`]); with
//! [`ParameterSettings::fit_trigger`] a trigger offset t₀ per experiment is fitted with the law's
//! parameters (the model compared as `F(t_file + t₀)`); stated uncertainties of the impact
//! velocity, sensor gains and RC make them parameters with priors.

pub mod arrow;
pub mod fit;
pub mod inference;
pub mod objective;
pub mod parameters;
pub mod posterior;
pub mod report;
pub mod studies;

pub use fit::{
    fit_experiment, fit_experiments, fit_members, FitError, FitReport, FitSettings, FitStatus,
    Readout, SensorWindow, SolverKind, SolverSettings, StartSettings, Structure,
    FALLBACK_COST_RATIO,
};
pub use inference::{CovarianceMethod, NumericalBudget, UncertaintySettings};
pub use objective::{ObjectiveSettings, Target, Weights, WindowRule};
pub use parameters::{
    bound_side, BoundSide, Bounds, Estimate, NuisanceGroup, NuisanceMode, Parameter, ParameterKind,
    ParameterLayout, ParameterSettings, Prior, StepTolerances, DEFAULT_TRIGGER_BOUNDS_US,
};
pub use studies::{
    fit_paper_protocol, fit_pooled, profile, summarize, PaperProtocol, ParameterProfile,
    ProfilePoint, ProfileReport, ProfileSettings, Summary,
};
