//! What a fit compares: each sensor's window of the recording, the simulation request that
//! records exactly those samples, and the combined D + Δ least-squares objective the optimisers
//! of [`crate::estimate`] minimise (residuals in [`super::residuals`], the paper's D (Eq. 2)
//! and Δ_n (Eq. 3) as printed in [`super::metrics`]). The model being compared is the model
//! document's, `docs/model.md`; its section "Sensors" defines what a recording holds.
//!
//! # Windows
//! Each chosen sensor n is compared over one window `[t_i, t_i + T]` of its recording, found
//! from the recording alone ([`WindowRule`]): with `t_p` the time of the (unbiased, see below)
//! peak of the first pulse and `τ` its *half-rise time* (`t_p` minus the time at which the
//! smoothed recording last crossed half the peak before `t_p`),
//! `t_i = t_p − 3τ` and `T = max(100 µs, 10τ)`, clipped to the recording. For steel and brass
//! (τ ≈ 7–11 µs) this is the paper's T ≈ 100 µs starting a little before the pulse's foot; PTFE's
//! pulses are four times slower (τ ≈ 30 µs) and get proportionally longer windows.
//!
//! # Baseline
//! A real recording carries a constant force offset per sensor. With [`BaselineRule::PrePulse`]
//! (the default, [`crate::signal::baseline`]) each sensor's baseline is the **mean of its samples before `t_p − 3τ`** (the
//! window start: the pulse is below 1 % of its peak there and the chain ahead of the wave is
//! at rest), `t_p` and `τ` from a first pass of the pulse locator on the raw recording; it is
//! subtracted from the whole recording and the pulse, window and peak are found again. At
//! least [`BASELINE_MIN_SAMPLES`] (20) samples are required; with fewer the baseline is taken
//! as 0 and the [`Baseline`] (and the fit's report) says so. The mean, not the median: it is
//! linear in the samples, so its influence on the fit (each pre-pulse sample moves it by
//! `1/n_b`) enters the standard errors exactly ([`super::influence`]). On zero-baseline
//! data it subtracts a mean of noise (σ/√n_b: 0.07σ for the first steel sensor's ≈ 200
//! samples), which leaves the recovery and the calibration of the bundled tests unchanged.
//! [`BaselineRule::None`] trusts the recording's zero.
//!
//! # Trigger offset
//! If the file's `t = 0` is not exactly the striker's first contact, the model is compared as
//! `F(t_file + t₀)` ([`crate::estimate::FitSettings::fit_trigger`]): [`Target::request_at`] shifts
//! every simulated time by t₀, so the interpolation stencils below stay the same, and
//! `∂r/∂t₀` is the residuals' derivative through `∂F/∂t₀ = dF/dt`, the time derivative of the
//! same 4-point Lagrange interpolant ([`SensorTarget::dstencil`]; for the peak residual through
//! the parabola's weights, as for α and γ). Against central differences of the simulation the
//! column is accurate to 1e-4 (relative; `tests/it/fit_trigger.rs`). It needs no sensitivities, so
//! forward-only evaluations have it too ([`Target::evaluate_with`]).
//!
//! # Peaks
//! The maximum of noisy samples over-estimates a peak (by ≈ 2σ at 1 % noise and 0.2 µs
//! sampling; the model document, `docs/model.md`, section "Noise"). Every peak here is a least-squares parabola through the samples
//! within `±h` of the top, `h = τ/2` ([`PeakRule`]), evaluated at its vertex. The recording's
//! half-width `h` is used for the simulated trace as well, so that the parabola's own small
//! bias on a flat-topped pulse (≈ +0.05 %) cancels between the two. By the envelope theorem the
//! derivative of the simulated peak is the parabola's derivative at its vertex — the fitted
//! (smoothed) `∂F/∂θ` at the peak time — with no term from the moving vertex. The pulse is
//! located on a 9-sample moving average ([`crate::signal::pulse`]) (first stretch above 70 % of its maximum, until it falls
//! below 50 %) and the parabola is re-centred on its vertex. Measured over 400 noise
//! realisations at 1 % noise (`tests/it/fit_objective.rs`): mean bias +0.02 … +0.09 % of the peak
//! (the raw maximum: +1.3 … +5.6 %).
//!
//! # Sampling
//! The simulation is recorded only where the windows need it, and only every k-th recorded
//! time, k·Δt ≤ τ/15 (k = 2 for steel, 3 for brass, 9 for PTFE at 0.2 µs;
//! [`ObjectiveSettings::sample_step_rise_times`]); a 4-point Lagrange stencil interpolates it
//! (and its sensitivities) to every recorded time (error < 5e-5 of the peak). Residuals are
//! per recorded sample.
//!
//! # Residuals and weights
//! With `N_s` sensors, `F̂_m(n)` the recording's peak, `F̄_m` their mean, `F_m(n; θ)` the
//! simulated peak and `w_k` trapezoid weights of the window samples (`Σ w_k = T_n`):
//!
//! ```text
//! peak  (D's least-squares form):  r_D(n)   = sqrt(w_D / N_s)            · (F_m(n; θ) − F̂_m(n)) / F̄_m
//! shape (Δ_n's least-squares form): r_Δ(n,k) = sqrt(w_Δ w_k / (N_s T_n)) · (F(t_k; n, θ) / F_m(n; θ) − F^exp(t_k; n) / F̂_m(n))
//! objective: Φ(θ) = ½ Σ r² = ½ [w_D mean_n (relative peak error)² + w_Δ mean_n (time-mean squared shape error)]
//! ```
//!
//! The shape residual compares peak-normalised pulses, which is Eq. (3)'s "rescale the
//! recording so that the maxima match" (`F^exp → F^exp F_m^num / F_m^exp`) divided by the
//! simulated peak. Default weights `w_D = 1`, `w_Δ = 20` ([`Weights`]). Measured on synthetic
//! steel and brass recordings (1 % noise, 8 sensors), the standard errors of α̂ and γ̂ are
//! flat for `w_Δ/w_D` between 10 and 1000 and twice as large at 1:1 (a relative peak error
//! is less noisy than the same shape error, whose noise the window average does not remove);
//! 20 keeps the peak term (the paper's D) in the objective, which a single-sensor fit needs.
//! The standard errors of [`crate::estimate`] are valid for any weights.
//!
//! # The paper's D and Δ_n
//! [`Target::paper_metrics`] computes Eq. (2) and Eq. (3) as printed, over the same windows:
//! `D = mean_n |F̂_m(n) − F_m(n)| / F̄_m` and
//! `Δ_n = (1/T) ∫ |s F^exp − F| dt / ∫ s F^exp dt` with `s = F_m(n)/F̂_m(n)` (the rescaled
//! recording in both places; Δ_n is in µs⁻¹ as printed), both with the unbiased peaks above and,
//! as `d_raw`/`delta_raw`, with raw sample maxima.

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
pub use rows::{ResidualLayout, SensorRows};
pub use sensor::SensorTarget;
pub use settings::{ObjectiveError, ObjectiveSettings, Weights, WindowRule};
pub use target::Target;

pub use crate::signal::baseline::{Baseline, BaselineRule, BaselineStatus, BASELINE_MIN_SAMPLES};
pub use crate::signal::pulse::{find_pulse, parabola_peak, PeakFit, PeakRule, Pulse};
