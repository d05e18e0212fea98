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
            });
            i += 1 + n;
        }
        ResidualLayout {
            sensors: rows,
            len: i,
        }
    }
}
