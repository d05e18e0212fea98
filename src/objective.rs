//! What a fit minimises: the paper's distances D (Eq. 2) and Δ_n (Eq. 3), their least-squares
//! forms, and the combined objective the optimisers of [`crate::fit`] minimise.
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
//! (the default) each sensor's baseline is the **mean of its samples before `t_p − 3τ`** (the
//! window start: the pulse is below 1 % of its peak there and the chain ahead of the wave is
//! at rest), `t_p` and `τ` from a first pass of the pulse locator on the raw recording; it is
//! subtracted from the whole recording and the pulse, window and peak are found again. At
//! least [`BASELINE_MIN_SAMPLES`] (20) samples are required; with fewer the baseline is taken
//! as 0 and the [`Baseline`] (and the fit's report) says so. The mean, not the median: it is
//! linear in the samples, so its influence on the fit (each pre-pulse sample moves it by
//! `1/n_b`) enters the standard errors exactly ([`Target::influence_with`]). On zero-baseline
//! data it subtracts a mean of noise (σ/√n_b: 0.07σ for the first steel sensor's ≈ 200
//! samples), which leaves the recovery and the calibration of the bundled tests unchanged.
//! [`BaselineRule::None`] trusts the recording's zero.
//!
//! # Trigger offset
//! If the file's `t = 0` is not exactly the striker's first contact, the model is compared as
//! `F(t_file + t₀)` ([`crate::fit::FitSettings::fit_trigger`]): [`Target::request_at`] shifts
//! every simulated time by t₀, so the interpolation stencils below stay the same, and
//! `∂r/∂t₀` is the residuals' derivative through `∂F/∂t₀ = dF/dt`, the time derivative of the
//! same 4-point Lagrange interpolant ([`SensorTarget::dstencil`]; for the peak residual through
//! the parabola's weights, as for α and γ). Against central differences of the simulation the
//! column is accurate to 1e-4 (relative; `tests/fit_trigger.rs`). It needs no sensitivities, so
//! forward-only evaluations have it too ([`Target::evaluate_with`]).
//!
//! # Peaks
//! The maximum of noisy samples over-estimates a peak (by ≈ 2σ at 1 % noise and 0.2 µs
//! sampling; MODEL.md, Noise). Every peak here is a least-squares parabola through the samples
//! within `±h` of the top, `h = τ/2` ([`PeakRule`]), evaluated at its vertex. The recording's
//! half-width `h` is used for the simulated trace as well, so that the parabola's own small
//! bias on a flat-topped pulse (≈ +0.05 %) cancels between the two. By the envelope theorem the
//! derivative of the simulated peak is the parabola's derivative at its vertex — the fitted
//! (smoothed) `∂F/∂θ` at the peak time — with no term from the moving vertex. The pulse is
//! located on a 9-sample moving average (first stretch above 70 % of its maximum, until it falls
//! below 50 %) and the parabola is re-centred on its vertex. Measured over 400 noise
//! realisations at 1 % noise (`tests/fit_objective.rs`): mean bias +0.02 … +0.09 % of the peak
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
//! The standard errors of [`crate::fit`] are valid for any weights.
//!
//! # The paper's D and Δ_n
//! [`Target::paper_metrics`] computes Eq. (2) and Eq. (3) as printed, over the same windows:
//! `D = mean_n |F̂_m(n) − F_m(n)| / F̄_m` and
//! `Δ_n = (1/T) ∫ |s F^exp − F| dt / ∫ s F^exp dt` with `s = F_m(n)/F̂_m(n)` (the rescaled
//! recording in both places; Δ_n is in µs⁻¹ as printed), both with the unbiased peaks above and,
//! as `d_raw`/`delta_raw`, with raw sample maxima.

use crate::experiment::Experiment;
use crate::simulate::{Request, Simulation};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use serde::Serialize;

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

/// How peaks are estimated (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PeakRule {
    /// Half-width of the parabola fit in half-rise times τ (default 0.5: about 35 samples of a
    /// steel pulse at 0.2 µs; bias < 0.1 % of the peak at 1 % noise).
    pub half_width_rise_times: f64,
    /// Moving-average length (samples, odd) used only to locate the pulse and its half-rise
    /// crossing in a noisy recording (default 9).
    pub smoothing_samples: usize,
}

impl Default for PeakRule {
    fn default() -> Self {
        PeakRule {
            half_width_rise_times: 0.5,
            smoothing_samples: 9,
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

/// How each sensor's baseline (a constant force offset of the recording) is estimated and
/// removed before peaks, windows and shapes are computed (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BaselineRule {
    /// The mean of the samples before the window start `t_p − 3τ` (at least
    /// [`BASELINE_MIN_SAMPLES`] of them; otherwise the baseline is taken as 0 and the
    /// [`Baseline`] says so). Default.
    #[default]
    PrePulse,
    /// No baseline correction (the recording's zero is exact).
    None,
}

impl std::str::FromStr for BaselineRule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().replace('_', "-").as_str() {
            "pre-pulse" | "prepulse" => Ok(BaselineRule::PrePulse),
            "none" | "off" => Ok(BaselineRule::None),
            _ => Err(format!(
                "unknown baseline rule '{s}' (expected pre-pulse or none)"
            )),
        }
    }
}

/// Fewest pre-pulse samples [`BaselineRule::PrePulse`] averages (20: the mean is then within
/// ±0.45σ of the true baseline 95 % of the time for white noise; 40 µs of steel data at 0.2 µs
/// sampling hold 200).
pub const BASELINE_MIN_SAMPLES: usize = 20;

/// What the baseline rule did for one sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BaselineStatus {
    /// Estimated from the pre-pulse samples and subtracted.
    Estimated,
    /// Fewer than [`BASELINE_MIN_SAMPLES`] samples before the window: assumed 0.
    TooFewSamples,
    /// [`BaselineRule::None`]: assumed 0.
    Off,
}

/// One sensor's baseline estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Baseline {
    pub bead: usize,
    /// The offset subtracted from the recording (N; 0 unless `status` is `Estimated`).
    pub value_n: f64,
    /// Samples it was estimated from (the first `samples` of the recording).
    pub samples: usize,
    /// Standard error of the mean for white noise, σ̂/√samples (N; NaN when not estimated).
    pub std_n: f64,
    pub status: BaselineStatus,
}

impl Baseline {
    /// A sentence for the report when the baseline could not be estimated.
    pub fn note(&self) -> Option<String> {
        match self.status {
            BaselineStatus::TooFewSamples => Some(format!(
                "bead {}: only {} samples before the window (at least {BASELINE_MIN_SAMPLES} \
                 needed): baseline assumed 0",
                self.bead, self.samples
            )),
            _ => None,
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

/// A parabola-vertex peak estimate and its linear sensitivity to the samples it used.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PeakFit {
    /// Peak value (N).
    pub value: f64,
    /// Time of the vertex (µs).
    pub time_us: f64,
    /// First sample used (index into the series given to the estimator).
    pub first: usize,
    /// `∂value/∂y_{first + j}`: the fitted parabola's value at its vertex as a linear
    /// function of the samples (envelope theorem: the vertex's motion does not count).
    pub weights: Vec<f64>,
}

/// Least-squares parabola through the samples with `|t − t_c| ≤ h`, evaluated at its vertex.
/// Returns `None` when fewer than 5 samples are in reach or the parabola opens upwards; a vertex
/// beyond the fitted samples is clamped to them.
pub fn parabola_peak(t: &[f64], y: &[f64], center: usize, h: f64) -> Option<PeakFit> {
    let tc = t[center];
    let mut lo = center;
    while lo > 0 && tc - t[lo - 1] <= h {
        lo -= 1;
    }
    let mut hi = center;
    while hi + 1 < t.len() && t[hi + 1] - tc <= h {
        hi += 1;
    }
    if hi - lo + 1 < 5 {
        return None;
    }
    let scale = h.max(1e-12);
    let mut ata = Matrix3::<f64>::zeros();
    let mut aty = Vector3::<f64>::zeros();
    for i in lo..=hi {
        let x = (t[i] - tc) / scale;
        let a = Vector3::new(1.0, x, x * x);
        ata += a * a.transpose();
        aty += a * y[i];
    }
    let inv = ata.try_inverse()?;
    let c = inv * aty;
    if c[2] >= 0.0 {
        return None;
    }
    let (x_lo, x_hi) = ((t[lo] - tc) / scale, (t[hi] - tc) / scale);
    let xv = (-c[1] / (2.0 * c[2])).clamp(x_lo, x_hi);
    let phi = Vector3::new(1.0, xv, xv * xv);
    let value = phi.dot(&c);
    let row = inv * phi; // value = Σ_i (rowᵀ a_i) y_i
    let weights = (lo..=hi)
        .map(|i| {
            let x = (t[i] - tc) / scale;
            row[0] + row[1] * x + row[2] * x * x
        })
        .collect();
    Some(PeakFit {
        value,
        time_us: tc + xv * scale,
        first: lo,
        weights,
    })
}

fn moving_average(y: &[f64], len: usize) -> Vec<f64> {
    let half = len / 2;
    let n = y.len();
    let mut prefix = Vec::with_capacity(n + 1);
    prefix.push(0.0);
    for &v in y {
        prefix.push(prefix.last().unwrap() + v);
    }
    (0..n)
        .map(|i| {
            let a = i.saturating_sub(half);
            let b = (i + half + 1).min(n);
            (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

/// The first pulse of a recording: its unbiased peak, half-rise time and raw maximum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pulse {
    pub peak: PeakFit,
    /// Half-rise time τ (µs): peak time minus the last half-peak crossing before it.
    pub rise_time_us: f64,
    /// Index of the sample nearest the peak.
    pub peak_index: usize,
}

/// Finds the first pulse of a noisy recording (see the module docs): the first stretch where
/// the smoothed recording rises above 70 % of its maximum (and until it falls below 50 %), its
/// top, the half-rise time and the parabola peak (re-centred on the vertex).
pub fn find_pulse(t: &[f64], y: &[f64], rule: &PeakRule) -> Result<Pulse, String> {
    if t.len() < 10 {
        return Err(format!("only {} samples", t.len()));
    }
    let s = moving_average(y, rule.smoothing_samples);
    let smax = s.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if smax.is_nan() || smax <= 0.0 {
        return Err("no positive force in the recording (expected a pulse)".into());
    }
    let start = s
        .iter()
        .position(|&v| v >= 0.7 * smax)
        .ok_or("no pulse found")?;
    // The pulse lasts until the smoothed recording falls below half the maximum (hysteresis:
    // noise at the 70 % crossing does not end it).
    let mut top = start;
    let mut i = start;
    while i < s.len() && s[i] >= 0.5 * smax {
        if s[i] > s[top] {
            top = i;
        }
        i += 1;
    }
    let level = 0.5 * s[top];
    let cross = s[..top]
        .iter()
        .rposition(|&v| v < level)
        .ok_or("the pulse is already above half its peak at the first sample (the recording starts too late)")?;
    let frac = (level - s[cross]) / (s[cross + 1] - s[cross]);
    let t_half = t[cross] + frac * (t[cross + 1] - t[cross]);
    let tau0 = t[top] - t_half;
    if tau0.is_nan() || tau0 <= 0.0 {
        return Err("cannot measure the pulse's rise time".into());
    }
    let h = rule.half_width_rise_times * tau0;
    let mut peak = parabola_peak(t, y, top, h)
        .ok_or_else(|| format!("fewer than 5 samples within {h:.3} µs of the peak, or no peak"))?;
    // Re-centre on the vertex (at most 3 times) so that the fit is symmetric about the top.
    for _ in 0..3 {
        let center = nearest(t, peak.time_us);
        if center == top {
            break;
        }
        top = center;
        match parabola_peak(t, y, center, h) {
            Some(p) => peak = p,
            None => break,
        }
    }
    let peak_index = nearest(t, peak.time_us);
    Ok(Pulse {
        rise_time_us: peak.time_us - t_half,
        peak,
        peak_index,
    })
}

/// Every k-th recorded time (on the global grid of indices) within two steps of a window, and
/// the last recorded time where a window reaches it: where the simulation is recorded.
fn node_grid(t: &[f64], ranges: &[std::ops::Range<usize>], k: usize) -> (Vec<usize>, Vec<f64>) {
    let mut is_node = vec![false; t.len()];
    for r in ranges {
        let a = r.start.saturating_sub(2 * k) / k * k;
        let b = (r.end - 1 + 2 * k).min(t.len() - 1);
        let mut i = a;
        while i <= b {
            is_node[i] = true;
            i += k;
        }
        if r.end - 1 + 2 * k > t.len() - 1 {
            is_node[t.len() - 1] = true;
        }
    }
    let nodes: Vec<usize> = (0..t.len()).filter(|&i| is_node[i]).collect();
    let times = nodes.iter().map(|&i| t[i]).collect();
    (nodes, times)
}

/// The 4-point Lagrange stencil that interpolates values at the recorded times `nodes`
/// (indices, with times `node_t`) to recorded sample `i` at time `t`: the first of four
/// consecutive node positions (two on each side where there are) and the weights.
fn lagrange_stencil(nodes: &[usize], node_t: &[f64], i: usize, t: f64) -> (usize, [f64; 4]) {
    let p = nodes.partition_point(|&n| n <= i).saturating_sub(1);
    if nodes[p] == i {
        // A node itself: exact.
        let first = p.saturating_sub(1).min(nodes.len().saturating_sub(4));
        let mut w = [0.0; 4];
        w[p - first] = 1.0;
        return (first, w);
    }
    let first = p.saturating_sub(1).min(nodes.len() - 4);
    let ts = &node_t[first..first + 4];
    let mut w = [0.0; 4];
    for a in 0..4 {
        let mut v = 1.0;
        for b in 0..4 {
            if a != b {
                v *= (t - ts[b]) / (ts[a] - ts[b]);
            }
        }
        w[a] = v;
    }
    (first, w)
}

/// The derivative `d/dt` at `t` of the Lagrange basis on the four nodes `ts`.
fn lagrange_derivative(ts: &[f64], t: f64) -> [f64; 4] {
    let mut w = [0.0; 4];
    for a in 0..4 {
        let mut sum = 0.0;
        for b in 0..4 {
            if b == a {
                continue;
            }
            let mut prod = 1.0 / (ts[a] - ts[b]);
            for c in 0..4 {
                if c != a && c != b {
                    prod *= (t - ts[c]) / (ts[a] - ts[c]);
                }
            }
            sum += prod;
        }
        w[a] = sum;
    }
    w
}

/// Applies the baseline rule to one sensor's recording `y` whose (uncorrected) first pulse is
/// `pulse`: the estimate and the corrected recording.
fn estimate_baseline(
    bead: usize,
    t: &[f64],
    y: &[f64],
    pulse: &Pulse,
    settings: &ObjectiveSettings,
) -> (Baseline, Vec<f64>) {
    let none = |samples, status| Baseline {
        bead,
        value_n: 0.0,
        samples,
        std_n: f64::NAN,
        status,
    };
    match settings.baseline {
        BaselineRule::None => (none(0, BaselineStatus::Off), y.to_vec()),
        BaselineRule::PrePulse => {
            let end = pulse.peak.time_us - settings.window.lead_rise_times * pulse.rise_time_us;
            let n = t.partition_point(|&v| v < end);
            if n < BASELINE_MIN_SAMPLES {
                return (none(n, BaselineStatus::TooFewSamples), y.to_vec());
            }
            let mean = y[..n].iter().sum::<f64>() / n as f64;
            let var = y[..n].iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            let b = Baseline {
                bead,
                value_n: mean,
                samples: n,
                std_n: (var / n as f64).sqrt(),
                status: BaselineStatus::Estimated,
            };
            (b, y.iter().map(|v| v - mean).collect())
        }
    }
}

fn nearest(t: &[f64], x: f64) -> usize {
    match t.binary_search_by(|v| v.total_cmp(&x)) {
        Ok(i) => i,
        Err(0) => 0,
        Err(i) if i >= t.len() => t.len() - 1,
        Err(i) => {
            if x - t[i - 1] <= t[i] - x {
                i - 1
            } else {
                i
            }
        }
    }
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
}

/// Residuals (and Jacobian) of the combined objective at one θ.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Per sensor: 1 peak residual, then one shape residual per window sample.
    pub residuals: DVector<f64>,
    /// `∂r/∂(α, γ)`, rows as `residuals`, when the simulation had sensitivities.
    pub jacobian: Option<DMatrix<f64>>,
    /// `∂r/∂t₀` (per µs) of the trigger offset, when asked for ([`Target::evaluate_with`]).
    pub trigger_column: Option<DVector<f64>>,
    /// Simulated peak per sensor and its θ-gradient.
    pub sim_peaks: Vec<(PeakFit, [f64; 2])>,
}

impl Evaluation {
    /// `Φ = ½ ‖r‖²`.
    pub fn cost(&self) -> f64 {
        0.5 * self.residuals.norm_squared()
    }
}

/// The paper's distances at one θ (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PaperMetrics {
    /// Eq. (2) with unbiased peaks.
    pub d: f64,
    /// Eq. (3) per sensor bead (µs⁻¹), with unbiased peaks.
    pub delta: Vec<(usize, f64)>,
    /// Eq. (2) with raw sample maxima (recording: window maximum; simulation: sample maximum).
    pub d_raw: f64,
    /// Eq. (3) with raw sample maxima.
    pub delta_raw: Vec<(usize, f64)>,
    /// Recorded peaks (unbiased) and simulated peaks per sensor (N).
    pub peaks: Vec<(usize, f64, f64)>,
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
        let mut ranges = Vec::new();
        for &bead in &beads {
            let raw = traces
                .column(bead)
                .ok_or_else(|| ObjectiveError::MissingSensor {
                    bead,
                    available: traces.beads.clone(),
                })?;
            let no_pulse = |problem: String| ObjectiveError::NoPulse { bead, problem };
            let w = &settings.window;
            let first = find_pulse(t, raw, &settings.peak).map_err(no_pulse)?;
            let (baseline, y) = estimate_baseline(bead, t, raw, &first, settings);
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
            ranges.push((bead, lo..hi, pulse, y, baseline));
        }
        // The simulation is sampled on a coarser grid of recorded times (every k-th, k from
        // the fastest pulse's rise time) and interpolated to every recorded time in a window.
        let tau_min = ranges
            .iter()
            .map(|(_, _, p, _, _)| p.rise_time_us)
            .fold(f64::INFINITY, f64::min);
        let dt_med = {
            let (_, r, _, _, _) = &ranges[0];
            let mut d: Vec<f64> = t[r.clone()].windows(2).map(|w| w[1] - w[0]).collect();
            d.sort_by(f64::total_cmp);
            d[d.len() / 2]
        };
        let k = if settings.sample_step_rise_times > 0.0 && dt_med > 0.0 {
            ((settings.sample_step_rise_times * tau_min / dt_med).floor() as usize).clamp(1, 1000)
        } else {
            1
        };
        let (nodes, times) = node_grid(
            t,
            &ranges
                .iter()
                .map(|(_, r, _, _, _)| r.clone())
                .collect::<Vec<_>>(),
            k,
        );
        // Too few nodes for a 4-point stencil (tiny recordings): every recorded time.
        let (nodes, times) = if nodes.len() < 4 && k > 1 {
            node_grid(
                t,
                &ranges
                    .iter()
                    .map(|(_, r, _, _, _)| r.clone())
                    .collect::<Vec<_>>(),
                1,
            )
        } else {
            (nodes, times)
        };
        if nodes.len() < 4 {
            return Err(ObjectiveError::NoPulse {
                bead: beads[0],
                problem: "fewer than 4 samples in the windows".into(),
            });
        }
        let mut out = Vec::new();
        for (col, (bead, r, pulse, y, baseline)) in ranges.into_iter().enumerate() {
            let tw = t[r.clone()].to_vec();
            let n = tw.len();
            let dt: Vec<f64> = (0..n)
                .map(|k| {
                    let a = if k > 0 { tw[k - 1] } else { tw[k] };
                    let b = if k + 1 < n { tw[k + 1] } else { tw[k] };
                    0.5 * (b - a)
                })
                .collect();
            let mut peak = pulse.peak;
            peak.first -= r.start;
            let force = y[r.clone()].to_vec();
            let raw_max = force.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let stencil: Vec<(usize, [f64; 4])> = r
                .clone()
                .map(|i| lagrange_stencil(&nodes, &times, i, t[i]))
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
            out.push(SensorTarget {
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
            });
        }
        let mean_peak = out.iter().map(|s| s.peak.value).sum::<f64>() / out.len() as f64;
        Ok(Target {
            name: exp.name.clone(),
            request: Request {
                sensors: beads,
                times_us: times,
                sensitivities: true,
                contacts: vec![],
            },
            sensors: out,
            mean_peak,
            settings: *settings,
        })
    }

    /// Number of residuals: per sensor one peak and one per window sample.
    pub fn n_residuals(&self) -> usize {
        self.sensors.iter().map(|s| 1 + s.times_us.len()).sum()
    }

    /// Number of recorded samples the objective uses.
    pub fn n_samples(&self) -> usize {
        self.sensors.iter().map(|s| s.times_us.len()).sum()
    }

    /// White-noise level of each sensor's window (N), from second differences:
    /// `σ̂² = Σ (y_{k+1} − 2y_k + y_{k−1})² / (6 (n − 2))` (the pulse's own curvature is
    /// negligible at 0.2 µs sampling).
    pub fn noise_levels(&self) -> Vec<f64> {
        self.sensors
            .iter()
            .map(|s| {
                let y = &s.force;
                let n = y.len();
                let ss: f64 = (1..n - 1)
                    .map(|k| (y[k + 1] - 2.0 * y[k] + y[k - 1]).powi(2))
                    .sum();
                (ss / (6.0 * (n as f64 - 2.0))).sqrt()
            })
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
            phi += w.shapes / ns * rel * rel + w.peaks / ns * peak_var / self.mean_peak.powi(2);
        }
        0.5 * phi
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
            contacts: self.request.contacts.clone(),
        }
    }

    /// The baseline estimate of each sensor.
    pub fn baselines(&self) -> Vec<Baseline> {
        self.sensors.iter().map(|s| s.baseline).collect()
    }

    /// Sensor `s`'s window of a simulation column of `m`, interpolated to the recorded times.
    fn window(&self, s: &SensorTarget, m: &DMatrix<f64>) -> Vec<f64> {
        let col = m.column(s.col);
        s.stencil
            .iter()
            .map(|(r, w)| {
                w[0] * col[*r] + w[1] * col[r + 1] + w[2] * col[r + 2] + w[3] * col[r + 3]
            })
            .collect()
    }

    /// Sensor `s`'s window of the time derivative of the interpolated simulation column of `m`
    /// (N/µs): `∂F(t_k + t₀)/∂t₀`.
    fn window_rate(&self, s: &SensorTarget, m: &DMatrix<f64>) -> Vec<f64> {
        let col = m.column(s.col);
        s.stencil
            .iter()
            .zip(&s.dstencil)
            .map(|((r, _), w)| {
                w[0] * col[*r] + w[1] * col[r + 1] + w[2] * col[r + 2] + w[3] * col[r + 3]
            })
            .collect()
    }

    /// The simulated peak of sensor `s` (same parabola half-width as the recording's, centred
    /// on the simulation's largest window sample) and its derivative along each series of
    /// `derivs` (envelope theorem: the fitted parabola's value at its vertex, linear in the
    /// samples).
    fn sim_peak(&self, s: &SensorTarget, f: &[f64], derivs: &[&[f64]]) -> (PeakFit, Vec<f64>) {
        let top = (0..f.len()).fold(0, |b, i| if f[i] > f[b] { i } else { b });
        let peak = parabola_peak(&s.times_us, f, top, s.peak_half_width_us).unwrap_or(PeakFit {
            value: f[top],
            time_us: s.times_us[top],
            first: top,
            weights: vec![1.0],
        });
        let grad = derivs
            .iter()
            .map(|d| {
                peak.weights
                    .iter()
                    .enumerate()
                    .map(|(j, w)| w * d[peak.first + j])
                    .sum()
            })
            .collect();
        (peak, grad)
    }

    fn check(&self, sim: &Simulation) {
        assert_eq!(
            sim.times_us.len(),
            self.request.times_us.len(),
            "simulation does not match the target's request"
        );
        assert_eq!(sim.sensors, self.request.sensors);
    }

    /// Residuals of the combined objective (and their Jacobian when `sim` has sensitivities).
    pub fn evaluate(&self, sim: &Simulation) -> Evaluation {
        self.evaluate_with(sim, false)
    }

    /// [`Target::evaluate`], and with `trigger` also `∂r/∂t₀` of a trigger offset t₀
    /// ([`Evaluation::trigger_column`]; with or without sensitivities): `sim` was recorded at
    /// [`Target::request_at`]`(t₀)`, and the derivative of the model `F(t_k + t₀)` is the time
    /// derivative of the same 4-point Lagrange interpolant that gives the residuals.
    pub fn evaluate_with(&self, sim: &Simulation, trigger: bool) -> Evaluation {
        self.check(sim);
        let ns = self.sensors.len() as f64;
        let w = self.settings.weights;
        let c_d = (w.peaks / ns).sqrt();
        let m = self.n_residuals();
        let sens = sim.dforce_dalpha.is_some() && sim.dforce_dgamma.is_some();
        let mut r = DVector::zeros(m);
        let mut jac = sens.then(|| DMatrix::zeros(m, 2));
        let mut jt = trigger.then(|| DVector::zeros(m));
        let mut peaks = Vec::with_capacity(self.sensors.len());
        let mut i = 0;
        for s in &self.sensors {
            let f = self.window(s, &sim.force);
            let (da, dg) = match (&sim.dforce_dalpha, &sim.dforce_dgamma) {
                (Some(a), Some(g)) if sens => (self.window(s, a), self.window(s, g)),
                _ => (vec![], vec![]),
            };
            let dt = if trigger {
                self.window_rate(s, &sim.force)
            } else {
                vec![]
            };
            let mut derivs: Vec<&[f64]> = Vec::with_capacity(3);
            if sens {
                derivs.push(&da);
                derivs.push(&dg);
            }
            if trigger {
                derivs.push(&dt);
            }
            let (peak, g) = self.sim_peak(s, &f, &derivs);
            let grad = if sens { [g[0], g[1]] } else { [0.0; 2] };
            let grad_t = if trigger { g[derivs.len() - 1] } else { 0.0 };
            let fm = peak.value;
            r[i] = c_d * (fm - s.peak.value) / self.mean_peak;
            if let Some(j) = jac.as_mut() {
                j[(i, 0)] = c_d * grad[0] / self.mean_peak;
                j[(i, 1)] = c_d * grad[1] / self.mean_peak;
            }
            if let Some(j) = jt.as_mut() {
                j[i] = c_d * grad_t / self.mean_peak;
            }
            i += 1;
            let fe = s.peak.value;
            for k in 0..f.len() {
                let c = (w.shapes * s.dt_us[k] / (ns * s.length_us)).sqrt();
                r[i] = c * (f[k] / fm - s.force[k] / fe);
                if let Some(j) = jac.as_mut() {
                    j[(i, 0)] = c * (da[k] - f[k] / fm * grad[0]) / fm;
                    j[(i, 1)] = c * (dg[k] - f[k] / fm * grad[1]) / fm;
                }
                if let Some(j) = jt.as_mut() {
                    j[i] = c * (dt[k] - f[k] / fm * grad_t) / fm;
                }
                i += 1;
            }
            peaks.push((peak, grad));
        }
        Evaluation {
            residuals: r,
            jacobian: jac,
            trigger_column: jt,
            sim_peaks: peaks,
        }
    }

    /// Per sensor: the data residuals `e_k = F^exp(t_k) − F(t_k; θ)` (N) over the window, and the
    /// influence `g_k = Jᵀ ∂r/∂y_k` of each recorded sample on the normal equations (2 × n), so
    /// that a perturbation `δy` of the recording moves the Gauss–Newton solution by
    /// `δθ = −(JᵀJ)⁻¹ Σ_k g_k δy_k`. Used by [`crate::fit`]'s sandwich covariance.
    /// See [`Target::influence_with`] for the series a baseline estimate adds.
    pub fn influence(&self, sim: &Simulation, ev: &Evaluation) -> Vec<(Vec<f64>, DMatrix<f64>)> {
        let jac = ev
            .jacobian
            .as_ref()
            .expect("influence needs an evaluation with a Jacobian");
        self.influence_with(sim, ev, jac)
    }

    /// [`Target::influence`] for any Jacobian `jac` of these residuals (rows as
    /// [`Evaluation::residuals`], one column per fitted parameter: α, γ, trigger offsets, …);
    /// the influences are `P × n` for P columns.
    ///
    /// When a sensor's baseline was estimated (the mean of its first `n_b` samples, subtracted
    /// from all), those samples influence the fit too, each by `−(1/n_b) Σ_k g_k`: the sensor's
    /// series then starts at the recording's first sample (`e` = the corrected samples before
    /// the window, where the model is zero), so that the HAC sum sees one contiguous series.
    pub fn influence_with(
        &self,
        sim: &Simulation,
        ev: &Evaluation,
        jac: &DMatrix<f64>,
    ) -> Vec<(Vec<f64>, DMatrix<f64>)> {
        let np = jac.ncols();
        let ns = self.sensors.len() as f64;
        let w = self.settings.weights;
        let c_d = (w.peaks / ns).sqrt();
        let fbar = self.mean_peak;
        // Row index of each sensor's peak residual.
        let mut rows = Vec::with_capacity(self.sensors.len());
        let mut i = 0;
        for s in &self.sensors {
            rows.push(i);
            i += 1 + s.times_us.len();
        }
        // ∂r_D(n')/∂F̂(n) = c_D [−δ_{nn'} / F̄ − (F_m(n') − F̂(n')) / (F̄² N_s)]
        // Σ_{n'} J_D(n')ᵀ (second term) is common to all n.
        let mut common = vec![0.0; np];
        for ((s, &row), (sim_peak, _)) in self.sensors.iter().zip(&rows).zip(&ev.sim_peaks) {
            let diff = sim_peak.value - s.peak.value;
            for (a, c) in common.iter_mut().enumerate() {
                *c -= jac[(row, a)] * c_d * diff / (fbar * fbar * ns);
            }
        }
        let mut out = Vec::with_capacity(self.sensors.len());
        for (n, s) in self.sensors.iter().enumerate() {
            let f = self.window(s, &sim.force);
            let fe = s.peak.value;
            let row = rows[n];
            let len = s.times_us.len();
            let off = s.pre_force.len();
            let mut g = DMatrix::zeros(np, off + len);
            // Through F̂(n): shape residuals r = c (u_num − y/F̂) → ∂r/∂F̂ = c y / F̂².
            let mut via_peak = common.clone();
            for (a, v) in via_peak.iter_mut().enumerate() {
                *v -= jac[(row, a)] * c_d / fbar;
            }
            for k in 0..len {
                let c = (w.shapes * s.dt_us[k] / (ns * s.length_us)).sqrt();
                for (a, v) in via_peak.iter_mut().enumerate() {
                    let jk = jac[(row + 1 + k, a)];
                    *v += jk * c * s.force[k] / (fe * fe);
                    g[(a, off + k)] = -jk * c / fe;
                }
            }
            for (j, wt) in s.peak.weights.iter().enumerate() {
                for (a, v) in via_peak.iter().enumerate() {
                    g[(a, off + s.peak.first + j)] += wt * v;
                }
            }
            let mut e: Vec<f64> = s.pre_force.clone();
            e.extend((0..len).map(|k| s.force[k] - f[k]));
            if s.baseline.status == BaselineStatus::Estimated && off > 0 {
                // The baseline is the mean of the first n_b samples (n_b ≤ off + len).
                let nb = s.baseline.samples.min(off + len);
                let total: Vec<f64> = (0..np)
                    .map(|a| (off..off + len).map(|k| g[(a, k)]).sum::<f64>())
                    .collect();
                for k in 0..nb {
                    for (a, t) in total.iter().enumerate() {
                        g[(a, k)] -= t / nb as f64;
                    }
                }
            }
            out.push((e, g));
        }
        out
    }

    /// The paper's D (Eq. 2) and Δ_n (Eq. 3) at the simulation `sim` (see the module docs).
    pub fn paper_metrics(&self, sim: &Simulation) -> PaperMetrics {
        self.check(sim);
        let mut delta = Vec::new();
        let mut delta_raw = Vec::new();
        let mut peaks = Vec::new();
        let (mut d, mut d_raw) = (0.0, 0.0);
        let mean_raw =
            self.sensors.iter().map(|s| s.raw_max).sum::<f64>() / self.sensors.len() as f64;
        for s in &self.sensors {
            let f = self.window(s, &sim.force);
            let num = self.sim_peak(s, &f, &[]).0.value;
            let num_raw = f.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            d += (s.peak.value - num).abs() / self.mean_peak;
            d_raw += (s.raw_max - num_raw).abs() / mean_raw;
            let eq3 = |fm_exp: f64, fm_num: f64| {
                let sc = fm_num / fm_exp;
                let (mut num_int, mut den) = (0.0, 0.0);
                for ((dt, fe), fn_) in s.dt_us.iter().zip(&s.force).zip(&f) {
                    num_int += dt * (sc * fe - fn_).abs();
                    den += dt * sc * fe;
                }
                num_int / den / s.length_us
            };
            delta.push((s.bead, eq3(s.peak.value, num)));
            delta_raw.push((s.bead, eq3(s.raw_max, num_raw)));
            peaks.push((s.bead, s.peak.value, num));
        }
        let ns = self.sensors.len() as f64;
        PaperMetrics {
            d: d / ns,
            delta,
            d_raw: d_raw / ns,
            delta_raw,
            peaks,
        }
    }
}
