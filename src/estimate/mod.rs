//! Estimating (α, γ) from recordings: the objective, the fit, its uncertainty, the paper's
//! protocol and scans.
//!
//! ```no_run
//! use granfit::io::load_manifest;
//! use granfit::estimate::{fit_experiment, FitSettings};
//! let exp = load_manifest("data/steel/steel-01.toml".as_ref())?;
//! let report = fit_experiment(&exp, &FitSettings::default())?;
//! println!("alpha = {} ± {:?}", report.alpha().value, report.alpha().std);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! * [`objective`]: each sensor's window of the recording and the simulation request;
//!   [`residuals`]: the combined D + Δ least-squares residuals and their layout;
//!   [`metrics`]: the paper's D (Eq. 2) and Δ_n (Eq. 3) as printed.
//! * [`parameters`]: the named parameter vector (α, γ, trigger offsets) with bounds.
//! * [`problem`]: the objective as a least-squares problem (simulations, caching, counting).
//! * [`gauss_newton`] (default) and [`lbfgs`]: the optimisers, both keeping θ in the box on
//!   every step; [`qp`]: the bounded Gauss–Newton step.
//! * [`start`]: the deterministic initial guess (a coarse scan along the D valley).
//! * [`influence`] and [`uncertainty`]: sandwich standard errors with a HAC residual
//!   covariance.
//! * [`protocol`]: the paper's per-sensor protocol, summaries over experiments, pooled fits;
//!   [`batch`]: many manifests at once; [`report`]: the JSON document and Table I.
//! * [`profile`](mod@profile): profile likelihoods of the law's parameters with calibrated 95 % intervals.
//! * [`scan`] and [`scan_maps`]: the paper's D/Δ maps and their valley intersection.
//!
//! The model fitted is the one of the model document, `docs/model.md`.
//!
//! **Real recordings.** Each sensor's baseline is estimated before its pulse and subtracted
//! by default ([`crate::signal::baseline::BaselineRule`]); with [`FitSettings::fit_trigger`] a
//! trigger offset t₀ per experiment (the model compared as `F(t_file + t₀)`, t₀ ∈ ±5 µs by
//! default) is fitted with (α, γ): θ = (α, γ, t₀) for one experiment, (α, γ, t₀_1, …, t₀_E)
//! for a pooled fit, whose experiments keep their own offsets. A 0.5 µs offset left unfitted
//! biases a steel fit's α̂ by ≈ 20 standard errors; fitted, α̂ and γ̂ are unbiased and t₀'s
//! standard error is ≈ 0.013 µs (`tests/it/fit_trigger.rs`, `tests/it/fit_calibration.rs`).

pub mod batch;
pub mod compare;
pub mod diagnostics;
pub mod driver;
pub mod gauss_newton;
pub mod influence;
pub mod lbfgs;
pub mod metrics;
pub mod nuisances;
pub mod objective;
pub mod outcome;
pub mod parameters;
pub mod problem;
pub mod profile;
pub mod protocol;
pub mod qp;
pub mod report;
pub mod residuals;
pub mod scan;
pub mod scan_maps;
pub mod settings;
pub mod start;
pub mod uncertainty;

pub use driver::{fit_experiment, fit_experiments, fit_members, FALLBACK_COST_RATIO};
pub use outcome::{bound_side, BoundSide, Estimate, FitError, FitReport, FitStatus};
pub use parameters::{Parameter, ParameterKind, ParameterLayout, Prior};
pub use profile::{profile, ParameterProfile, ProfilePoint, ProfileReport, ProfileSettings};
pub use protocol::{fit_paper_protocol, fit_pooled, summarize, PaperProtocol, Summary};
pub use settings::{Bounds, FitSettings, NumericalBudget, SolverKind, DEFAULT_TRIGGER_BOUNDS_US};
