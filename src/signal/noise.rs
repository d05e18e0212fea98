//! The white-noise level of a recording.
//!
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
//! recording that starts late), which is why it is the one kept: the fit's noise floor uses it
//! ([`crate::estimate::objective::Target::noise_levels`]). A pre-pulse sample standard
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
