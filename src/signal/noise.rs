//! The noise level of a recording: the white-noise level from second differences
//! ([`white_noise_std`]), and a sensor's noise sd with its lag-1 autocorrelation from a quiet
//! stretch ([`NoiseEstimate`], [`ar1_noise`]) — what the fit's noise units and goodness of fit
//! use.
//!
//! # Correlated noise
//! A recording's noise is often coloured (an amplifier's bandwidth, a scope's filter). Modelled
//! as AR(1), `e_k = ρ e_{k−1} + sqrt(1 − ρ²) σ w_k`: [`ar1_noise`] estimates the marginal sd σ
//! (sample sd about the mean) and ρ (lag-1 autocorrelation) of the samples it is given — the
//! pre-pulse samples the baseline averages (their mean is the baseline) when there are enough,
//! else the residuals of a fit. The *long-run* sd `σ sqrt((1 + ρ)/(1 − ρ))`
//! ([`NoiseEstimate::long_run_sd`], ρ clamped to [0, 0.97]) is the noise of a time average: a
//! window of n samples averages like `n (1 − ρ)/(1 + ρ)` independent ones.
//!
//! # White noise
//! One estimator, from second differences: for `y_k = s(t_k) + ε_k` with ε white of standard
//! deviation σ, `Var(y_{k+1} − 2y_k + y_{k−1}) = 6σ²` plus the signal's own second difference,
//! which is negligible for a pulse sampled as finely as the recordings are (0.2 µs against
//! rise times of 7–30 µs). So
//!
//! ```text
//! σ̂² = Σ_k (y_{k+1} − 2y_k + y_{k−1})² / (6 (n − 2))
//! ```
//!
//! It needs no quiet stretch (it works on the comparison window, pulse included, and on a
//! recording that starts late), which is why the fit's noise floor uses it
//! (`estimate::objective::Target::noise_levels`). A pre-pulse sample standard
//! deviation ([`crate::signal::stats::mean_std`]) estimates the same σ only where the
//! recording has enough samples before the pulse; the baseline's standard error uses that,
//! since it is the spread of exactly the samples the baseline averages.

/// σ̂ of white noise on `y` from second differences (see the module docs); NaN for fewer than
/// three samples.
pub fn white_noise_std(y: &[f64]) -> f64 {
    let n = y.len();
    if n < 3 {
        return f64::NAN;
    }
    let ss: f64 = (1..n - 1)
        .map(|k| (y[k + 1] - 2.0 * y[k] + y[k - 1]).powi(2))
        .sum();
    (ss / (6.0 * (n as f64 - 2.0))).sqrt()
}

/// Largest lag-1 autocorrelation [`NoiseEstimate::long_run_sd`] uses (the prewhitening cap
/// of `estimate::uncertainty`).
pub const MAX_NOISE_RHO: f64 = 0.97;

/// Where a sensor's noise estimate comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseSource {
    /// The samples before the comparison window (the baseline's).
    PrePulse,
    /// The residuals of a fit (too few pre-pulse samples).
    Residuals,
    /// Second differences of the window ([`white_noise_std`], ρ = 0): too few pre-pulse
    /// samples and no fit residuals yet.
    SecondDifferences,
}

/// A sensor's noise: marginal sd σ (N), lag-1 autocorrelation ρ, the samples it was estimated
/// from and where they were.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NoiseEstimate {
    /// σ, the marginal sd (N; the sample sd about the mean).
    pub sd_n: f64,
    /// ρ, the lag-1 autocorrelation about the mean, in [−1, 1] (0 for white noise).
    pub rho: f64,
    /// Samples it was estimated from.
    pub samples: usize,
    /// Which samples those were.
    pub source: NoiseSource,
}

impl NoiseEstimate {
    /// `σ sqrt((1 + ρ)/(1 − ρ))`, ρ clamped to [0, [`MAX_NOISE_RHO`]] (see the module docs).
    pub fn long_run_sd(&self) -> f64 {
        let r = self.rho.clamp(0.0, MAX_NOISE_RHO);
        self.sd_n * ((1.0 + r) / (1.0 - r)).sqrt()
    }

    /// Effective number of independent samples among `n` with this noise's autocorrelation:
    /// `n (1 − ρ)/(1 + ρ)` (ρ clamped as in [`NoiseEstimate::long_run_sd`]), at least 1.
    pub fn effective_samples(&self, n: usize) -> f64 {
        let r = self.rho.clamp(0.0, MAX_NOISE_RHO);
        (n as f64 * (1.0 - r) / (1.0 + r)).max(1.0)
    }
}

/// σ (sd about the mean) and ρ (lag-1 autocorrelation about the mean) of `y`; `None` for fewer
/// than 3 samples or a constant series.
pub fn ar1_noise(y: &[f64], source: NoiseSource) -> Option<NoiseEstimate> {
    let n = y.len();
    if n < 3 {
        return None;
    }
    let mean = y.iter().sum::<f64>() / n as f64;
    let ss: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    if !(ss > 0.0 && ss.is_finite()) {
        return None;
    }
    let lag: f64 = y.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum();
    Some(NoiseEstimate {
        sd_n: (ss / (n as f64 - 1.0)).sqrt(),
        rho: (lag / ss).clamp(-1.0, 1.0),
        samples: n,
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// σ and ρ of a long AR(1) series, within a few of their standard errors.
    #[test]
    fn ar1_noise_recovers_sd_and_rho() {
        // A deterministic pseudo-random series (xorshift → Box–Muller).
        let mut state = 0x2545F4914F6CDD1Du64;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (sigma, rho, n) = (0.3, 0.8, 20_000);
        let mut x = 0.0;
        let y: Vec<f64> = (0..n)
            .map(|_| {
                let (u1, u2) = (uniform().max(1e-300), uniform());
                let w = (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
                x = rho * x + (1.0f64 - rho * rho).sqrt() * sigma * w;
                x
            })
            .collect();
        let e = ar1_noise(&y, NoiseSource::PrePulse).unwrap();
        // se(ρ̂) ≈ sqrt((1 − ρ²)/n) = 0.0042; se(σ̂)/σ ≈ sqrt((1 + ρ²)/(2n(1 − ρ²))) = 0.0095.
        assert!((e.rho - rho).abs() < 5.0 * 0.0042, "rho {}", e.rho);
        assert!((e.sd_n / sigma - 1.0).abs() < 5.0 * 0.0095, "sd {}", e.sd_n);
        assert!((e.long_run_sd() / (sigma * 3.0) - 1.0).abs() < 0.1);
        assert!(ar1_noise(&[1.0, 1.0, 1.0], NoiseSource::PrePulse).is_none());
    }
}
