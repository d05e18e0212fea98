//! Where each sensor's rows of the residual vector are and how they are weighted
//! ([`ResidualLayout`], built once with the target; the weights of `docs/model.md` §7).

use super::sensor::SensorTarget;
use super::settings::Weights;
use std::ops::Range;

/// One sensor's rows of the residual vector and their weights.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorRows {
    /// Row of the peak residual.
    pub peak: usize,
    /// Rows of the shape residuals, one per window sample.
    pub shapes: Range<usize>,
    /// `c_D`, the peak row's weight (the row is `c_D (F_m − F̂_m)/F̄_m`).
    pub peak_weight: f64,
    /// `c_k`, each shape row's weight.
    pub shape_weights: Vec<f64>,
    /// κ_n, the noise-unit factor already in both weights (1 without priors; see
    /// [`Target::scale_to_noise`](super::Target::scale_to_noise)).
    pub kappa: f64,
    /// In the sample likelihood (`docs/model.md` §15), the AR(1) whitening that replaces the
    /// D + Δ rows: the peak row is 0 and shape row k is the whitened error of the reading
    /// ([`Whitening::row`]); `None`: the combined objective's rows.
    pub whitening: Option<Whitening>,
}

/// The AR(1) whitening of one sensor's errors `u_k = g f_k − y_k` (model reading minus
/// recording) under noise of marginal sd σ and lag-1 correlation ρ: row 0 is `u_0/σ`, row k > 0
/// `(u_k − ρ u_{k−1}) / (σ sqrt(1 − ρ²))`, so that ½ Σ rows² is the negative log-likelihood of
/// the window up to a constant (the exact AR(1) likelihood, its first sample from the
/// stationary law).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Whitening {
    /// `1/σ`, the first row's factor (N⁻¹).
    pub first: f64,
    /// `1/(σ sqrt(1 − ρ²))`, the factor of `u_k` in the later rows (N⁻¹).
    pub current: f64,
    /// `ρ/(σ sqrt(1 − ρ²))`, the factor of `u_{k−1}` in them (N⁻¹).
    pub previous: f64,
}

impl Whitening {
    /// The whitening of noise with marginal sd `sd_n` (N, > 0) and lag-1 correlation `rho`
    /// (clamped to ±0.999).
    pub fn new(sd_n: f64, rho: f64) -> Self {
        let rho = rho.clamp(-0.999, 0.999);
        let innovation = sd_n * (1.0 - rho * rho).sqrt();
        Whitening {
            first: 1.0 / sd_n,
            current: 1.0 / innovation,
            previous: rho / innovation,
        }
    }

    /// Row k of the series `u` (an error, or a derivative of the reading along a parameter:
    /// the rows are linear in it).
    pub fn row(&self, u: &[f64], k: usize) -> f64 {
        if k == 0 {
            self.first * u[0]
        } else {
            self.current * u[k] - self.previous * u[k - 1]
        }
    }

    /// The log-likelihood's constant of `n` samples, `−(n/2) log 2π + log(first) +
    /// (n − 1) log(current)` (what ½ Σ rows² leaves out; fixed while σ and ρ are).
    pub fn log_normaliser(&self, n: usize) -> f64 {
        let half_log_2pi = 0.5 * (2.0 * std::f64::consts::PI).ln();
        -(n as f64) * half_log_2pi
            + self.first.ln()
            + (n.saturating_sub(1) as f64) * self.current.ln()
    }
}

impl SensorRows {
    /// Multiplies the sensor's rows by `k` (its weights and κ).
    pub fn scale(&mut self, k: f64) {
        self.peak_weight *= k;
        self.shape_weights.iter_mut().for_each(|c| *c *= k);
        self.kappa *= k;
    }
}

/// Where every residual is: each sensor's peak row, then its shape rows, sensor after sensor
/// (data rows only; a fit's prior rows follow them).
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualLayout {
    /// By sensor, in the target's order.
    pub sensors: Vec<SensorRows>,
    /// Number of residuals.
    pub len: usize,
}

impl ResidualLayout {
    /// The layout of `sensors` with objective weights `w`.
    pub fn new(sensors: &[SensorTarget], w: &Weights) -> Self {
        let ns = sensors.len() as f64;
        let c_d = (w.peaks / ns).sqrt();
        let mut rows = Vec::with_capacity(sensors.len());
        let mut i = 0;
        for s in sensors {
            let n = s.times_us.len();
            rows.push(SensorRows {
                peak: i,
                shapes: i + 1..i + 1 + n,
                peak_weight: c_d,
                shape_weights: s
                    .dt_us
                    .iter()
                    .map(|dt| (w.shapes * dt / (ns * s.length_us)).sqrt())
                    .collect(),
                kappa: 1.0,
                whitening: None,
            });
            i += 1 + n;
        }
        ResidualLayout {
            sensors: rows,
            len: i,
        }
    }
}
