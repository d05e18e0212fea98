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

use super::parameters::Stated;
use crate::chain::model::Chain;
use crate::chain::simulate::{Request, Simulation};
use crate::io::Experiment;
use crate::signal::baseline::estimate_baseline;
use crate::signal::grid::{lagrange_derivative, lagrange_stencil, node_grid, trapezoid_weights};
use crate::signal::noise::{ar1_noise, white_noise_std, NoiseEstimate, NoiseSource};
use serde::Serialize;

pub use super::metrics::PaperMetrics;
pub use super::residuals::{Evaluation, ResidualLayout, SensorRows};
pub use crate::signal::baseline::{Baseline, BaselineRule, BaselineStatus, BASELINE_MIN_SAMPLES};
pub use crate::signal::pulse::{find_pulse, parabola_peak, PeakFit, PeakRule, Pulse};

/// How each sensor's window `[t_i, t_i + T]` is chosen from its recording (see the module
/// docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WindowRule {
    /// Shortest window T in µs (default 100, the paper's "T typically about 100 µs").
    pub min_length_us: f64,
    /// Window start before the recorded peak, in half-rise times τ (default 3: the foot of the
    /// pulse, where it is below 1 % of its peak).
    pub lead_rise_times: f64,
    /// Window length in half-rise times when that exceeds `min_length_us` (default 10).
    pub length_rise_times: f64,
}

impl Default for WindowRule {
    fn default() -> Self {
        WindowRule {
            min_length_us: 100.0,
            lead_rise_times: 3.0,
            length_rise_times: 10.0,
        }
    }
}

/// Weights of the combined objective (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Weights {
    /// Weight `w_D` of the peak (D) residuals (default 1).
    pub peaks: f64,
    /// Weight `w_Δ` of the shape (Δ) residuals (default 20; see the module docs).
    pub shapes: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            peaks: 1.0,
            shapes: 20.0,
        }
    }
}

/// Everything that defines the objective; see each field for its default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ObjectiveSettings {
    /// The simulation is recorded every k-th recorded time, k·Δt ≤ this × the fastest pulse's
    /// half-rise time τ, and interpolated (4-point Lagrange) to every recorded time (default
    /// 1/15: k = 2 for steel, 3 for brass, 9 for PTFE at 0.2 µs; interpolation error below
    /// 5e-5 of the peak, under the integrator's at the fit's tolerances, and 2–9 times fewer
    /// dense-output evaluations, which cost as much as the integration itself). 0: every time.
    pub sample_step_rise_times: f64,
    /// Window rule (default [`WindowRule::default`]).
    pub window: WindowRule,
    /// Peak estimator (default [`PeakRule::default`]).
    pub peak: PeakRule,
    /// Weights of the peak and shape residuals (default 1 and 20).
    pub weights: Weights,
    /// Baseline correction (default [`BaselineRule::PrePulse`]).
    pub baseline: BaselineRule,
}

impl Default for ObjectiveSettings {
    fn default() -> Self {
        ObjectiveSettings {
            sample_step_rise_times: 1.0 / 15.0,
            window: WindowRule::default(),
            peak: PeakRule::default(),
            weights: Weights::default(),
            baseline: BaselineRule::default(),
        }
    }
}

impl ObjectiveSettings {
    pub fn validate(&self) -> Result<(), ObjectiveError> {
        let bad = |what: &str, v: f64, exp: &str| {
            Err(ObjectiveError::Settings(format!(
                "{what} = {v} (expected {exp})"
            )))
        };
        let st = self.sample_step_rise_times;
        if !(st.is_finite() && (0.0..=0.5).contains(&st)) {
            return bad("sample_step_rise_times", st, "in [0, 0.5]");
        }
        let w = &self.window;
        if !(w.min_length_us.is_finite() && w.min_length_us > 0.0) {
            return bad("window min_length_us", w.min_length_us, "> 0 µs");
        }
        if !(w.lead_rise_times.is_finite() && w.lead_rise_times >= 1.0) {
            return bad("window lead_rise_times", w.lead_rise_times, ">= 1");
        }
        if !(w.length_rise_times.is_finite() && w.length_rise_times >= 0.0) {
            return bad("window length_rise_times", w.length_rise_times, ">= 0");
        }
        let p = &self.peak;
        if !(p.half_width_rise_times.is_finite()
            && p.half_width_rise_times > 0.0
            && p.half_width_rise_times <= 1.0)
        {
            return bad(
                "peak half_width_rise_times",
                p.half_width_rise_times,
                "in (0, 1]",
            );
        }
        if p.smoothing_samples == 0 || p.smoothing_samples.is_multiple_of(2) {
            return bad(
                "peak smoothing_samples",
                p.smoothing_samples as f64,
                "an odd count",
            );
        }
        let ws = &self.weights;
        for (name, v) in [("weights peaks", ws.peaks), ("weights shapes", ws.shapes)] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, v, "a finite weight >= 0");
            }
        }
        if ws.peaks + ws.shapes <= 0.0 {
            return Err(ObjectiveError::Settings(
                "both weights are 0 (expected at least one > 0)".into(),
            ));
        }
        Ok(())
    }
}

/// Why a recording cannot be turned into a fit target.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObjectiveError {
    #[error("the experiment has no recordings (traces) to fit")]
    NoTraces,
    #[error("sensor bead {bead} is not in the recordings (they have beads {available:?})")]
    MissingSensor { bead: usize, available: Vec<usize> },
    #[error("no sensors chosen")]
    NoSensors,
    #[error("sensor bead {bead}: {problem}")]
    NoPulse { bead: usize, problem: String },
    #[error("invalid objective settings: {0}")]
    Settings(String),
}

/// One sensor's part of a target: its window of the recording and the recorded peak.
#[derive(Debug, Clone, Serialize)]
pub struct SensorTarget {
    pub bead: usize,
    /// Window `[t_i, t_i + T]` actually used (µs), after clipping to the recording.
    pub window_us: (f64, f64),
    /// Half-rise time τ of the recorded pulse (µs).
    pub rise_time_us: f64,
    /// Half-width of the peak parabola (µs), the same for recording and simulation.
    pub peak_half_width_us: f64,
    /// Window sample times (µs) and recorded forces (N).
    pub times_us: Vec<f64>,
    pub force: Vec<f64>,
    /// Trapezoid weights of the window samples (µs); they sum to `length_us`.
    pub dt_us: Vec<f64>,
    pub length_us: f64,
    /// The recorded peak (indices relative to the window).
    pub peak: PeakFit,
    /// Raw maximum of the window's samples (the paper's literal `max_t F`), N.
    pub raw_max: f64,
    /// Per window sample: the first of four simulation rows (in [`Target::request`]) and the
    /// 4-point Lagrange weights that interpolate the simulation to the sample's time.
    pub stencil: Vec<(usize, [f64; 4])>,
    /// Per window sample: the time derivative (µs⁻¹) of the same Lagrange interpolant, which
    /// gives `∂F/∂t₀` of the trigger offset ([`Target::evaluate_with`]).
    pub dstencil: Vec<[f64; 4]>,
    /// Column of this sensor in the simulation.
    pub col: usize,
    /// Index (into the recording) of the window's first sample.
    pub first_sample: usize,
    /// The baseline removed from `force` (and from `pre_force`).
    pub baseline: Baseline,
    /// The corrected recording before the window (samples `0..first_sample`), kept when the
    /// baseline was estimated from them: their influence enters the standard errors.
    pub pre_force: Vec<f64>,
    /// The noise (sd, lag-1 autocorrelation) of the samples before the window
    /// ([`crate::signal::noise::ar1_noise`]; `None` with fewer than 3).
    pub pre_noise: Option<NoiseEstimate>,
}

/// A fit target: the chosen sensors' windows of one experiment and the simulation request that
/// records exactly those samples.
#[derive(Debug, Clone)]
pub struct Target {
    pub name: String,
    pub sensors: Vec<SensorTarget>,
    /// Sensors and the union of the window times, with sensitivities.
    pub request: Request,
    /// Mean recorded peak F̄_m over the chosen sensors (N).
    pub mean_peak: f64,
    pub settings: ObjectiveSettings,
    /// Where each sensor's residuals are and how they are weighted (built once, here).
    pub residuals: ResidualLayout,
    /// What the experiment states about its nuisances (velocity, gains, RC).
    pub stated: Stated,
}

/// One sensor's window before the sampling grid is known.
struct Window {
    bead: usize,
    range: std::ops::Range<usize>,
    pulse: Pulse,
    /// The baseline-corrected recording.
    corrected: Vec<f64>,
    baseline: Baseline,
}

/// Locates sensor `bead`'s pulse, removes its baseline and chooses its window (see the module
/// docs).
fn sensor_window(
    bead: usize,
    t: &[f64],
    raw: &[f64],
    static_n: f64,
    settings: &ObjectiveSettings,
) -> Result<Window, ObjectiveError> {
    let no_pulse = |problem: String| ObjectiveError::NoPulse { bead, problem };
    let w = &settings.window;
    let first = find_pulse(t, raw, &settings.peak).map_err(no_pulse)?;
    let (baseline, y) =
        estimate_baseline(bead, t, raw, &first, settings.baseline, w.lead_rise_times);
    // The pulse again, on the corrected recording (its half-peak level moved).
    let pulse = if baseline.value_n != 0.0 {
        find_pulse(t, &y, &settings.peak).map_err(no_pulse)?
    } else {
        first
    };
    let tau = pulse.rise_time_us;
    let start = pulse.peak.time_us - w.lead_rise_times * tau;
    let len = w.min_length_us.max(w.length_rise_times * tau);
    let lo = t.partition_point(|&v| v < start);
    let hi = t.partition_point(|&v| v <= start + len);
    // The window always holds the samples of the peak fit.
    let p_hi = pulse.peak.first + pulse.peak.weights.len();
    let (lo, hi) = (lo.min(pulse.peak.first), hi.max(p_hi).min(t.len()));
    if hi - lo < 10 {
        return Err(no_pulse(format!(
            "only {} samples in the window [{start:.1}, {:.1}] µs",
            hi - lo,
            start + len
        )));
    }
    // A precompressed chain's sensor reads its static force before the pulse, and so does the
    // model: the baseline is the pre-pulse level beyond it (docs/model.md §12).
    let (mut baseline, mut y, mut pulse) = (baseline, y, pulse);
    if baseline.status == BaselineStatus::Estimated && static_n != 0.0 {
        baseline.value_n -= static_n;
        y.iter_mut().for_each(|v| *v += static_n);
        pulse.peak.value += static_n;
    }
    Ok(Window {
        bead,
        range: lo..hi,
        pulse,
        corrected: y,
        baseline,
    })
}

/// The recorded times the simulation is sampled at (every k-th, k from the fastest pulse's
/// rise time; see the module docs): their indices and times.
fn sampling_grid(
    t: &[f64],
    windows: &[Window],
    settings: &ObjectiveSettings,
) -> Result<(Vec<usize>, Vec<f64>), ObjectiveError> {
    let tau_min = windows
        .iter()
        .map(|w| w.pulse.rise_time_us)
        .fold(f64::INFINITY, f64::min);
    let dt_med = {
        let r = windows[0].range.clone();
        let mut d: Vec<f64> = t[r].windows(2).map(|w| w[1] - w[0]).collect();
        d.sort_by(f64::total_cmp);
        d[d.len() / 2]
    };
    let k = if settings.sample_step_rise_times > 0.0 && dt_med > 0.0 {
        ((settings.sample_step_rise_times * tau_min / dt_med).floor() as usize).clamp(1, 1000)
    } else {
        1
    };
    let ranges: Vec<_> = windows.iter().map(|w| w.range.clone()).collect();
    let (nodes, times) = node_grid(t, &ranges, k);
    // Too few nodes for a 4-point stencil (tiny recordings): every recorded time.
    let (nodes, times) = if nodes.len() < 4 && k > 1 {
        node_grid(t, &ranges, 1)
    } else {
        (nodes, times)
    };
    if nodes.len() < 4 {
        return Err(ObjectiveError::NoPulse {
            bead: windows[0].bead,
            problem: "fewer than 4 samples in the windows".into(),
        });
    }
    Ok((nodes, times))
}

/// Sensor `col`'s part of the target, with its stencils into the sampling grid.
fn sensor_target(
    col: usize,
    w: Window,
    t: &[f64],
    (nodes, times): (&[usize], &[f64]),
    settings: &ObjectiveSettings,
) -> SensorTarget {
    let Window {
        bead,
        range: r,
        pulse,
        corrected: y,
        baseline,
    } = w;
    let tw = t[r.clone()].to_vec();
    let n = tw.len();
    let dt = trapezoid_weights(&tw);
    let mut peak = pulse.peak;
    peak.first -= r.start;
    let force = y[r.clone()].to_vec();
    let raw_max = force.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let stencil: Vec<(usize, [f64; 4])> = r
        .clone()
        .map(|i| lagrange_stencil(nodes, times, i, t[i]))
        .collect();
    let dstencil = r
        .clone()
        .zip(&stencil)
        .map(|(i, (first, _))| lagrange_derivative(&times[*first..*first + 4], t[i]))
        .collect();
    let pre_force = if baseline.status == BaselineStatus::Estimated {
        y[..r.start].to_vec()
    } else {
        Vec::new()
    };
    let pre_noise = ar1_noise(&y[..r.start], NoiseSource::PrePulse);
    SensorTarget {
        bead,
        window_us: (tw[0], tw[n - 1]),
        rise_time_us: pulse.rise_time_us,
        peak_half_width_us: settings.peak.half_width_rise_times * pulse.rise_time_us,
        length_us: dt.iter().sum(),
        dt_us: dt,
        times_us: tw,
        force,
        peak,
        raw_max,
        stencil,
        dstencil,
        col,
        first_sample: r.start,
        baseline,
        pre_force,
        pre_noise,
    }
}

impl Target {
    /// Builds the target of `exp` over `sensors` (default: every recorded sensor).
    pub fn new(
        exp: &Experiment,
        sensors: Option<&[usize]>,
        settings: &ObjectiveSettings,
    ) -> Result<Target, ObjectiveError> {
        settings.validate()?;
        let traces = exp.traces.as_ref().ok_or(ObjectiveError::NoTraces)?;
        let beads: Vec<usize> = sensors.map_or_else(|| traces.beads.clone(), <[usize]>::to_vec);
        if beads.is_empty() {
            return Err(ObjectiveError::NoSensors);
        }
        let t = &traces.time_us;
        // Only a statically loaded scene has a static reading (no chain is built otherwise).
        let scene = exp.scene();
        let statics = scene
            .has_static_load()
            .then(|| Chain::new(&scene).ok().and_then(|c| c.statics))
            .flatten();
        // The static sensor reading: the mean of the bead's two static contact forces.
        let static_n = |b: usize| {
            statics.as_ref().map_or(0.0, |s| {
                0.5 * (s.force.get(b).copied().unwrap_or(0.0)
                    + s.force.get(b + 1).copied().unwrap_or(0.0))
            })
        };
        let mut windows = Vec::with_capacity(beads.len());
        for &bead in &beads {
            let raw = traces
                .column(bead)
                .ok_or_else(|| ObjectiveError::MissingSensor {
                    bead,
                    available: traces.beads.clone(),
                })?;
            windows.push(sensor_window(bead, t, raw, static_n(bead), settings)?);
        }
        let (nodes, times) = sampling_grid(t, &windows, settings)?;
        let out: Vec<SensorTarget> = windows
            .into_iter()
            .enumerate()
            .map(|(col, w)| sensor_target(col, w, t, (&nodes, &times), settings))
            .collect();
        let mean_peak = out.iter().map(|s| s.peak.value).sum::<f64>() / out.len() as f64;
        Ok(Target {
            stated: Stated::of(exp, &beads),
            name: exp.name.clone(),
            request: Request {
                sensors: beads,
                times_us: times,
                sensitivities: true,
                velocity_sensitivity: false,
                contacts: vec![],
            },
            residuals: ResidualLayout::new(&out, &settings.weights),
            sensors: out,
            mean_peak,
            settings: *settings,
        })
    }

    /// Number of residuals: per sensor one peak and one per window sample.
    pub fn n_residuals(&self) -> usize {
        self.residuals.len
    }

    /// Number of recorded samples the objective uses.
    pub fn n_samples(&self) -> usize {
        self.sensors.iter().map(|s| s.times_us.len()).sum()
    }

    /// White-noise level of each sensor's window (N), from second differences
    /// ([`white_noise_std`]).
    pub fn noise_levels(&self) -> Vec<f64> {
        self.sensors
            .iter()
            .map(|s| white_noise_std(&s.force))
            .collect()
    }

    /// The objective Φ expected at the true θ if the recording were the model plus white noise
    /// of its [`Target::noise_levels`]: `Φ/noise_floor ≈ 1` for a fit down to the noise, ≫ 1 for
    /// model error (or a wrong minimum).
    pub fn noise_floor(&self) -> f64 {
        let ns = self.sensors.len() as f64;
        let w = self.settings.weights;
        let mut phi = 0.0;
        for (s, sigma) in self.sensors.iter().zip(self.noise_levels()) {
            let rel = sigma / s.peak.value;
            let peak_var: f64 = s.peak.weights.iter().map(|w| w * w).sum::<f64>() * sigma * sigma;
            let k2 = self.residuals.sensors[s.col].kappa.powi(2);
            phi +=
                k2 * (w.shapes / ns * rel * rel + w.peaks / ns * peak_var / self.mean_peak.powi(2));
        }
        0.5 * phi
    }

    /// Puts the data rows in noise units: sensor n's rows (peak and shapes) are multiplied by
    /// `κ_n = F̂_n / (c̄_n σ̂_n)`, `c̄_n = sqrt(w_Δ/(N_s n_k))` the mean shape coefficient and
    /// σ̂_n `noise_sd[n]` (N; the long-run noise sd), so that each shape row's noise has unit
    /// sd and the peak row keeps its weight relative to them (see [`super::residuals`]).
    pub fn scale_to_noise(&mut self, noise_sd: &[f64]) {
        let ns = self.sensors.len() as f64;
        for ((s, rows), &sd) in self
            .sensors
            .iter()
            .zip(&mut self.residuals.sensors)
            .zip(noise_sd)
        {
            let cbar = (self.settings.weights.shapes / (ns * s.times_us.len() as f64)).sqrt();
            let kappa = if cbar > 0.0 && sd > 0.0 && sd.is_finite() {
                s.peak.value / (cbar * sd)
            } else {
                1.0
            };
            rows.scale(kappa);
        }
    }

    /// Sensor n's noise from its pre-pulse samples if there are at least `min_samples`, else
    /// `None` (the fit then estimates it from residuals).
    pub fn pre_pulse_noise(&self, min_samples: usize) -> Vec<Option<NoiseEstimate>> {
        self.sensors
            .iter()
            .map(|s| s.pre_noise.filter(|n| n.samples >= min_samples))
            .collect()
    }

    /// The request without sensitivities (forward-only evaluations).
    pub fn forward_request(&self) -> Request {
        Request {
            sensitivities: false,
            ..self.request.clone()
        }
    }

    /// The request with every time shifted by the trigger offset `t0_us` (the model is
    /// compared as `F(t_file + t₀)`), with or without sensitivities. `request_at(0.0, true)` is
    /// [`Target::request`].
    pub fn request_at(&self, t0_us: f64, sensitivities: bool) -> Request {
        Request {
            sensors: self.request.sensors.clone(),
            times_us: self.request.times_us.iter().map(|t| t + t0_us).collect(),
            sensitivities,
            velocity_sensitivity: self.request.velocity_sensitivity,
            contacts: self.request.contacts.clone(),
        }
    }

    /// The baseline estimate of each sensor.
    pub fn baselines(&self) -> Vec<Baseline> {
        self.sensors.iter().map(|s| s.baseline).collect()
    }

    /// Panics unless `sim` was recorded at this target's request (times and sensors).
    pub(crate) fn check(&self, sim: &Simulation) {
        assert_eq!(
            sim.times_us.len(),
            self.request.times_us.len(),
            "simulation does not match the target's request"
        );
        assert_eq!(sim.sensors, self.request.sensors);
    }
}
