//! The residual vector of the combined objective: where each sensor's rows are and how they are
//! weighted ([`ResidualLayout`], built once with the target), and their evaluation at one
//! simulation with the Jacobian columns the simulation provides ([`Target::evaluate_with`]).
//!
//! Per sensor n (of `N_s`), in order: one peak row `r_D(n) = c_D (F_m(n; θ) − F̂_m(n)) / F̄_m`
//! with `c_D = sqrt(w_D / N_s)`, then one shape row per window sample,
//! `r_Δ(n, k) = c_k (F(t_k; n, θ) / F_m(n; θ) − F^exp(t_k; n) / F̂_m(n))` with
//! `c_k = sqrt(w_Δ w_k / (N_s T_n))` (see [`super::objective`] for the symbols). A Jacobian
//! column of any parameter follows from the derivative series of the interpolated simulation
//! along it ([`Target::residual_column`]): α and γ from the simulator's sensitivities, the
//! trigger offset from the time derivative of the interpolant.

use super::objective::{SensorTarget, Target, Weights};
use crate::signal::pulse::{parabola_peak, PeakFit};
use crate::simulate::Simulation;
use nalgebra::{DMatrix, DVector};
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
}

/// Where every residual is (see the module docs).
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
            });
            i += 1 + n;
        }
        ResidualLayout {
            sensors: rows,
            len: i,
        }
    }
}

/// Residuals (and Jacobian) of the combined objective at one θ.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Per sensor: 1 peak residual, then one shape residual per window sample
    /// ([`ResidualLayout`]).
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

/// Sensor `s`'s window of a simulation column of `m`, through the 4-point `stencil` weights
/// `weights` (the interpolant itself, or its time derivative).
fn interpolate<'a>(
    s: &SensorTarget,
    m: &DMatrix<f64>,
    weights: impl Iterator<Item = &'a [f64; 4]>,
) -> Vec<f64> {
    let col = m.column(s.col);
    s.stencil
        .iter()
        .zip(weights)
        .map(|((r, _), w)| {
            w[0] * col[*r] + w[1] * col[r + 1] + w[2] * col[r + 2] + w[3] * col[r + 3]
        })
        .collect()
}

impl Target {
    /// Sensor `s`'s window of a simulation column of `m`, interpolated to the recorded times.
    pub(crate) fn window(&self, s: &SensorTarget, m: &DMatrix<f64>) -> Vec<f64> {
        interpolate(s, m, s.stencil.iter().map(|(_, w)| w))
    }

    /// Sensor `s`'s window of the time derivative of the interpolated simulation column of `m`
    /// (N/µs): `∂F(t_k + t₀)/∂t₀`.
    fn window_rate(&self, s: &SensorTarget, m: &DMatrix<f64>) -> Vec<f64> {
        interpolate(s, m, s.dstencil.iter())
    }

    /// The simulated peak of sensor `s` (same parabola half-width as the recording's, centred
    /// on the simulation's largest window sample) and its derivative along each series of
    /// `derivs` (envelope theorem: the fitted parabola's value at its vertex, linear in the
    /// samples).
    pub(crate) fn sim_peak(
        &self,
        s: &SensorTarget,
        f: &[f64],
        derivs: &[&[f64]],
    ) -> (PeakFit, Vec<f64>) {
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

    /// Writes sensor `n`'s rows of the Jacobian column of a parameter into `out`: `d` is the
    /// derivative of the interpolated simulation along it, `grad` that of the simulated peak
    /// `fm`, `f` the interpolated simulation.
    pub fn residual_column(
        &self,
        n: usize,
        (f, fm): (&[f64], f64),
        (d, grad): (&[f64], f64),
        out: &mut DVector<f64>,
    ) {
        let rows = &self.residuals.sensors[n];
        out[rows.peak] = rows.peak_weight * grad / self.mean_peak;
        for (k, (i, c)) in rows.shapes.clone().zip(&rows.shape_weights).enumerate() {
            out[i] = c * (d[k] - f[k] / fm * grad) / fm;
        }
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
        let m = self.n_residuals();
        let sens = match (&sim.dforce_dalpha, &sim.dforce_dgamma) {
            (Some(a), Some(g)) => Some([a, g]),
            _ => None,
        };
        let mut r = DVector::zeros(m);
        // The columns: α and γ with sensitivities, then t₀ when asked for.
        let ncols = if sens.is_some() { 2 } else { 0 } + usize::from(trigger);
        let mut cols = vec![DVector::zeros(m); ncols];
        let mut peaks = Vec::with_capacity(self.sensors.len());
        for (n, (s, rows)) in self.sensors.iter().zip(&self.residuals.sensors).enumerate() {
            let f = self.window(s, &sim.force);
            let mut derivs: Vec<Vec<f64>> = Vec::with_capacity(ncols);
            if let Some(series) = sens {
                derivs.extend(series.iter().map(|m| self.window(s, m)));
            }
            if trigger {
                derivs.push(self.window_rate(s, &sim.force));
            }
            let views: Vec<&[f64]> = derivs.iter().map(Vec::as_slice).collect();
            let (peak, grad) = self.sim_peak(s, &f, &views);
            let (fm, fe) = (peak.value, s.peak.value);
            r[rows.peak] = rows.peak_weight * (fm - fe) / self.mean_peak;
            for (k, (i, c)) in rows.shapes.clone().zip(&rows.shape_weights).enumerate() {
                r[i] = c * (f[k] / fm - s.force[k] / fe);
            }
            for (col, (d, g)) in cols.iter_mut().zip(views.iter().zip(&grad)) {
                self.residual_column(n, (&f, fm), (d, *g), col);
            }
            let theta_grad = if sens.is_some() {
                [grad[0], grad[1]]
            } else {
                [0.0; 2]
            };
            peaks.push((peak, theta_grad));
        }
        let trigger_column = trigger.then(|| cols.pop().expect("the t₀ column"));
        let jacobian = sens.map(|_| DMatrix::from_columns(&cols));
        Evaluation {
            residuals: r,
            jacobian,
            trigger_column,
            sim_peaks: peaks,
        }
    }
}
