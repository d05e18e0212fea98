//! The paper's distances as printed: D (Eq. 2), the mean relative error of the peaks, and
//! Δ_n (Eq. 3), the time-mean relative shape error of sensor n after rescaling the recording so
//! that the maxima match, over the objective's windows (see [`super`]; `docs/model.md` §7).
//! They are reported beside the fit and mapped by `estimate::studies::scan`; the fit
//! itself minimises their least-squares forms ([`super::residuals`]).

use super::target::Target;
use crate::chain::simulate::Simulation;
use serde::Serialize;

/// The paper's distances at one θ (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct PaperMetrics {
    /// Eq. (2) with unbiased peaks (dimensionless: relative to the mean recorded peak).
    pub d: f64,
    /// Eq. (3) per sensor bead (µs⁻¹), with unbiased peaks.
    pub delta: Vec<(usize, f64)>,
    /// Eq. (2) with raw sample maxima (recording: window maximum; simulation: sample maximum).
    pub d_raw: f64,
    /// Eq. (3) with raw sample maxima.
    pub delta_raw: Vec<(usize, f64)>,
    /// Per sensor: `(bead, recorded peak, simulated peak)` (N; both unbiased).
    pub peaks: Vec<(usize, f64, f64)>,
}

impl Target {
    /// The paper's D (Eq. 2) and Δ_n (Eq. 3) at the simulation `sim` (see the module docs).
    pub fn paper_metrics(&self, sim: &Simulation) -> PaperMetrics {
        self.check(sim);
        let readings: Vec<Vec<f64>> = self
            .sensors
            .iter()
            .map(|s| self.window(s, &sim.force))
            .collect();
        self.paper_metrics_of(&readings)
    }

    /// [`Target::paper_metrics`] of the model readings `readings` (per sensor, at the window's
    /// recorded times: gains and RC included,
    /// [`Evaluation::readings`](super::Evaluation::readings)).
    pub fn paper_metrics_of(&self, readings: &[Vec<f64>]) -> PaperMetrics {
        let mut delta = Vec::new();
        let mut delta_raw = Vec::new();
        let mut peaks = Vec::new();
        let (mut d, mut d_raw) = (0.0, 0.0);
        let mean_raw =
            self.sensors.iter().map(|s| s.raw_max).sum::<f64>() / self.sensors.len() as f64;
        for (s, f) in self.sensors.iter().zip(readings) {
            let num = self.sim_peak(s, f, &[]).0.value;
            let num_raw = f.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            d += (s.peak.value - num).abs() / self.mean_peak;
            d_raw += (s.raw_max - num_raw).abs() / mean_raw;
            let eq3 = |fm_exp: f64, fm_num: f64| {
                let sc = fm_num / fm_exp;
                let (mut num_int, mut den) = (0.0, 0.0);
                for ((dt, fe), fn_) in s.dt_us.iter().zip(&s.force).zip(f) {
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
