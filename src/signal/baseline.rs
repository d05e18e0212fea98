//! The constant force offset of a recording (its baseline), estimated before the first pulse.
//!
//! With [`BaselineRule::PrePulse`] (the default) a sensor's baseline is the **mean of its
//! samples before `t_p − L·τ`** (`t_p` the peak time, τ the half-rise time, L the window's lead
//! in rise times, 3 by default: the pulse is below 1 % of its peak there and the chain ahead of
//! the wave is at rest). At least [`BASELINE_MIN_SAMPLES`] samples are required; with fewer the
//! baseline is taken as 0 and the [`Baseline`] says so. The mean, not the median: it is linear
//! in the samples, so its influence on a fit enters the standard errors exactly. Its standard
//! error is the sample standard deviation of the same samples over √n
//! ([`crate::signal::stats::mean_std`]). The model document states the rule (`docs/model.md`,
//! §8 "Beyond the paper", "Baselines").

use super::pulse::Pulse;
use super::stats::mean_std;
use serde::Serialize;

/// How each sensor's baseline (a constant force offset of the recording) is estimated and
/// removed before peaks, windows and shapes are computed (see the module docs). On the command
/// line: `pre-pulse` (alias `prepulse`, `pre_pulse`) or `none` (alias `off`).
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

/// Fewest pre-pulse samples [`BaselineRule::PrePulse`] averages (20: the mean is then within
/// ±0.45σ of the true baseline 95 % of the time for white noise; 40 µs of steel data at 0.2 µs
/// sampling hold 200).
pub const BASELINE_MIN_SAMPLES: usize = 20;

/// What the baseline rule did for one sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Baseline {
    /// The sensor bead.
    pub bead: usize,
    /// The offset subtracted from the recording (N; 0 unless `status` is `Estimated`).
    pub value_n: f64,
    /// Samples it was estimated from (the first `samples` of the recording).
    pub samples: usize,
    /// Standard error of the mean for white noise, σ̂/√samples (N; NaN when not estimated).
    pub std_n: f64,
    /// Whether it was estimated, and if not why.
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

/// Applies the baseline `rule` to one sensor's recording `y` (times `t`) whose uncorrected
/// first pulse is `pulse`, averaging the samples before `t_p − lead_rise_times · τ`: the
/// estimate and the corrected recording.
pub fn estimate_baseline(
    bead: usize,
    t: &[f64],
    y: &[f64],
    pulse: &Pulse,
    rule: BaselineRule,
    lead_rise_times: f64,
) -> (Baseline, Vec<f64>) {
    let none = |samples, status| Baseline {
        bead,
        value_n: 0.0,
        samples,
        std_n: f64::NAN,
        status,
    };
    match rule {
        BaselineRule::None => (none(0, BaselineStatus::Off), y.to_vec()),
        BaselineRule::PrePulse => {
            let end = pulse.peak.time_us - lead_rise_times * pulse.rise_time_us;
            let n = t.partition_point(|&v| v < end);
            if n < BASELINE_MIN_SAMPLES {
                return (none(n, BaselineStatus::TooFewSamples), y.to_vec());
            }
            let (mean, std) = mean_std(y[..n].iter().copied());
            let b = Baseline {
                bead,
                value_n: mean,
                samples: n,
                std_n: std / (n as f64).sqrt(),
                status: BaselineStatus::Estimated,
            };
            (b, y.iter().map(|v| v - mean).collect())
        }
    }
}
