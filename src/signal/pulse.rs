//! Locating the first pulse of a recording and estimating its peak without the noise's bias.
//!
//! The maximum of noisy samples over-estimates a peak (by ≈ 2σ at 1 % noise and 0.2 µs
//! sampling; the model document, `docs/model.md`, section "Noise"). Every peak here is a
//! least-squares parabola through the samples within `±h` of the top, `h = τ/2` ([`PeakRule`],
//! τ the half-rise time), evaluated at its vertex ([`parabola_peak`]). By the envelope theorem
//! the derivative of the peak with respect to the samples is the parabola's value at its vertex
//! as a linear function of them ([`PeakFit::weights`]), with no term from the moving vertex.
//! The pulse is located on a moving average (first stretch above 70 % of its maximum, until it
//! falls below 50 %) and the parabola is re-centred on its vertex ([`find_pulse`]). This is the
//! one home of pulse location: [`find_pulse`] for recordings, [`first_pulse_peak`] for clean
//! simulated series (synthesis).

use super::stats::{moving_average, nearest};
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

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

/// The first pulse of a recording: its unbiased peak, half-rise time and raw maximum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pulse {
    /// The unbiased peak: the vertex of the parabola fitted over the top, centred on the
    /// vertex (value in N, time in µs).
    pub peak: PeakFit,
    /// Half-rise time τ (µs): peak time minus the last half-peak crossing before it.
    pub rise_time_us: f64,
    /// Index of the sample nearest the peak.
    pub peak_index: usize,
}

/// Why a recording has no pulse [`find_pulse`] can measure.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PulseError {
    /// Fewer than 10 samples.
    #[error("only {samples} samples")]
    TooFewSamples {
        /// The recording's samples.
        samples: usize,
    },
    /// The smoothed recording never rises above zero.
    #[error("no positive force in the recording (expected a pulse)")]
    NoPositiveForce,
    /// No sample reaches 70 % of the smoothed maximum.
    #[error("no pulse found")]
    NotFound,
    /// No half-peak crossing before the peak.
    #[error(
        "the pulse is already above half its peak at the first sample (the recording starts too \
         late)"
    )]
    StartsTooLate,
    /// The half-rise time is not positive.
    #[error("cannot measure the pulse's rise time")]
    NoRiseTime,
    /// Too few samples over the top for the parabola.
    #[error("fewer than 5 samples within {half_width_us:.3} µs of the peak, or no peak")]
    NarrowTop {
        /// The half-width of the parabola's span, µs.
        half_width_us: f64,
    },
}

/// Finds the first pulse of a noisy recording (see the module docs): the first stretch where
/// the smoothed recording rises above 70 % of its maximum (and until it falls below 50 %), its
/// top, the half-rise time and the parabola peak (re-centred on the vertex).
pub fn find_pulse(t: &[f64], y: &[f64], rule: &PeakRule) -> Result<Pulse, PulseError> {
    if t.len() < 10 {
        return Err(PulseError::TooFewSamples { samples: t.len() });
    }
    let s = moving_average(y, rule.smoothing_samples);
    let smax = s.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if smax.is_nan() || smax <= 0.0 {
        return Err(PulseError::NoPositiveForce);
    }
    let start = s
        .iter()
        .position(|&v| v >= 0.7 * smax)
        .ok_or(PulseError::NotFound)?;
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
        .ok_or(PulseError::StartsTooLate)?;
    let frac = (level - s[cross]) / (s[cross + 1] - s[cross]);
    let t_half = t[cross] + frac * (t[cross + 1] - t[cross]);
    let tau0 = t[top] - t_half;
    if tau0.is_nan() || tau0 <= 0.0 {
        return Err(PulseError::NoRiseTime);
    }
    let h = rule.half_width_rise_times * tau0;
    let mut peak = parabola_peak(t, y, top, h).ok_or(PulseError::NarrowTop { half_width_us: h })?;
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

/// Index of the first pulse's peak in a *clean* (simulated, noise-free) series `f`, where the
/// first local maximum is the peak — what synthesis uses to place record lengths and report
/// clean peaks; recordings go through [`find_pulse`]: the running maximum up to the first sample that falls
/// below half of it, once the maximum exceeds `threshold`. `None` if the trace never drops so.
pub fn first_pulse_peak(f: &[f64], threshold: f64) -> Option<usize> {
    let (mut m, mut im) = (f64::NEG_INFINITY, 0);
    for (i, &x) in f.iter().enumerate() {
        if x > m {
            m = x;
            im = i;
        } else if m > threshold && x < 0.5 * m {
            return Some(im);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_pulse() {
        let f = [0.0, 0.1, 1.0, 3.0, 2.0, 1.0, 0.5, 4.0, 5.0];
        assert_eq!(first_pulse_peak(&f, 0.5), Some(3));
        assert_eq!(first_pulse_peak(&f, 10.0), None);
        assert_eq!(first_pulse_peak(&[0.0, 1.0, 2.0], 0.5), None);
    }
}
