//! What a fit compares (`docs/model.md` §7): each sensor's window of the recording and the
//! simulation request that records exactly those samples ([`Target`]), the combined D + Δ
//! least-squares objective the optimisers minimise ([`Target::evaluate_reading`]), and the
//! paper's D (Eq. 2) and Δ_n (Eq. 3) as printed ([`Target::paper_metrics`]).
//!
//! # Windows
//! Sensor n is compared over one window `[t_i, t_i + T]`, found from the recording alone
//! ([`WindowRule`]): with `t_p` the time of the first pulse's (unbiased) peak and `τ` its
//! *half-rise time* (`t_p` minus the time at which the smoothed recording last crossed half the
//! peak before `t_p`), `t_i = t_p − 3τ` (a little before the pulse's foot) and
//! `T = max(100 µs, 10τ)`, clipped to the recording: the paper's T ≈ 100 µs for steel and brass
//! (τ ≈ 7–11 µs), proportionally longer windows for PTFE's four times slower pulses (τ ≈ 30 µs).
//!
//! # Baseline
//! With [`BaselineRule::PrePulse`] (the default) a sensor's force offset is the **mean of its
//! samples before `t_p − 3τ`** (there the pulse is below 1 % of its peak and the chain ahead of
//! the wave at rest; `t_p`, `τ` from a first pass on the raw recording), subtracted from the
//! whole recording before the pulse, window and peak are found again; under a static load, that
//! mean minus the model's static reading (`docs/model.md` §12). With fewer than
//! [`BASELINE_MIN_SAMPLES`] (20) samples it is 0 and the [`Baseline`] (and the report) says so.
//! The mean, not the median: it is linear in the samples, so its influence (each pre-pulse
//! sample moves it by `1/n_b`) enters the standard errors exactly
//! (`estimate::inference::influence`). On zero-baseline data it subtracts a mean of
//! noise (σ/√n_b: 0.07σ for the first steel sensor's ≈ 200 samples), which leaves the recovery
//! and the calibration of the bundled tests unchanged. [`BaselineRule::None`] trusts the zero.
//!
//! # Trigger offset
//! For a file whose `t = 0` is not exactly the striker's first contact,
//! `ParameterSettings::fit_trigger` (`estimate::parameters`) compares the model as
//! `F(t_file + t₀)`: [`Target::request_at`] shifts every simulated time by t₀ (the stencils
//! stay the same) and `∂F/∂t₀ = dF/dt` is the time derivative of the same
//! 4-point Lagrange interpolant ([`SensorTarget::dstencil`]; for the peak through the parabola's
//! weights). The column is accurate to 1e-4 (relative) against central differences
//! (`tests/it/fit_trigger.rs`) and needs no sensitivities, so forward-only evaluations have it
//! too ([`Target::evaluate_with`]).
//!
//! # Peaks
//! The maximum of noisy samples over-estimates a peak (by ≈ 2σ at 1 % noise and 0.2 µs
//! sampling; `docs/model.md` §10). Every peak here is the vertex of a least-squares parabola
//! through the samples within `±h` of the top, `h = τ/2` ([`PeakRule`]); the recording's `h`
//! serves the simulation too, so that the parabola's own bias on a flat top (≈ +0.05 %) cancels.
//! By the envelope theorem the simulated peak's derivative is the parabola's at its vertex (the
//! smoothed `∂F/∂θ` at the peak time; no term from the moving vertex). The pulse is located on a
//! 9-sample moving average ([`crate::signal::pulse`]: the first stretch above 70 % of its
//! maximum, until it falls below 50 %) and the parabola re-centred on its vertex. Mean bias
//! over 400 realisations at 1 % noise: +0.02 … +0.09 % of the peak (the raw maximum's: +1.3 …
//! +5.6 %; `tests/it/fit_objective.rs`).
//!
//! # Sampling
//! The simulation is recorded at every k-th recorded time of the windows, k·Δt ≤ τ/15 (k = 2
//! for steel, 3 for brass, 9 for PTFE at 0.2 µs; [`ObjectiveSettings::sample_step_rise_times`]),
//! and a 4-point Lagrange stencil interpolates it and its sensitivities to every recorded time
//! (error < 5e-5 of the peak). Residuals are per recorded sample.
//!
//! # Residuals and weights
//! With `N_s` sensors, `F̂_m(n)` the recording's peak, `F̄_m` their mean, `F_m(n; θ)` the
//! simulated peak and `w_k` the trapezoid weights of the window samples (`Σ w_k = T_n`):
//!
//! ```text
//! peak  (D's least-squares form):  r_D(n)   = sqrt(w_D / N_s)            · (F_m(n; θ) − F̂_m(n)) / F̄_m
//! shape (Δ_n's least-squares form): r_Δ(n,k) = sqrt(w_Δ w_k / (N_s T_n)) · (F(t_k; n, θ) / F_m(n; θ) − F^exp(t_k; n) / F̂_m(n))
//! objective: Φ(θ) = ½ Σ r² = ½ [w_D mean_n (relative peak error)² + w_Δ mean_n (time-mean squared shape error)]
//! ```
//!
//! The shape residual is Eq. (3)'s rescaled recording (`F^exp F_m^num / F_m^exp`) divided by
//! the simulated peak. Rows ([`ResidualLayout`]): per sensor its peak row, then a shape row per
//! window sample. F is the sensor's reading `g_n · HP_τ(F_n)` ([`Reading`]: gain, RC high-pass);
//! only the peak row depends on the gain; with a prior in the fit each sensor's rows are in
//! noise units ([`Target::scale_to_noise`]; `docs/model.md` §8). Default weights `w_D = 1`,
//! `w_Δ = 20` ([`Weights`]): on synthetic steel and brass recordings (1 % noise, 8 sensors) the
//! standard errors of α̂ and γ̂ are flat for `w_Δ/w_D` between 10 and 1000 and twice as large at
//! 1:1 (a relative peak error is less noisy than the same shape error, whose noise the window
//! average does not remove); 20 keeps the peak term (the paper's D), which a single-sensor fit
//! needs. The standard errors (`estimate::inference`) are valid for any weights.
//!
//! # The paper's D and Δ_n
//! [`Target::paper_metrics`], over the same windows: `D = mean_n |F̂_m(n) − F_m(n)| / F̄_m` and
//! `Δ_n = (1/T) ∫ |s F^exp − F| dt / ∫ s F^exp dt`, `s = F_m(n)/F̂_m(n)` (the rescaled recording
//! in both places; µs⁻¹ as printed), with the unbiased peaks and, as `d_raw`/`delta_raw`, with
//! raw sample maxima.

mod metrics;
mod reading;
mod residuals;
mod rows;
mod sensor;
mod settings;
mod target;

pub use metrics::PaperMetrics;
pub use reading::{Reading, Stated};
pub use residuals::{Columns, Evaluation};
pub use rows::{ResidualLayout, SensorRows, Whitening};
pub use sensor::SensorTarget;
pub use settings::{ObjectiveError, ObjectiveSettings, Weights, WindowRule};
pub use target::Target;

pub use crate::signal::baseline::{Baseline, BaselineRule, BaselineStatus, BASELINE_MIN_SAMPLES};
pub use crate::signal::pulse::{find_pulse, parabola_peak, PeakFit, PeakRule, Pulse, PulseError};
