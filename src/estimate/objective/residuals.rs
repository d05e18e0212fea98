//! The residual vector of the combined objective: where each sensor's rows are and how they are
//! weighted ([`ResidualLayout`](super::ResidualLayout), built once with the target), and their
//! evaluation at one simulation with the Jacobian columns the simulation provides
//! ([`Target::evaluate_reading`]).
//!
//! # The model reading
//! Sensor n reads `g_n · HP_τ(F_n)` (docs/model.md §8): its gain times the piezo's RC high-pass
//! of the simulated force ([`crate::signal::highpass`]; the identity without an RC). The filter
//! runs on the simulation's node grid (the target's request times, shifted by t₀), from its
//! first node — where every sensor's force is ≈ 0: the grid starts two steps before the
//! earliest window, whose start is the foot of the first pulse (below 1 % of its peak) — and
//! is exact for a force linear between nodes (across a gap in the grid, which falls where a
//! sensor's force is ≈ 0 or after its window, the force is taken as linear too). Then the
//! 4-point Lagrange interpolation to the recorded times, as without a filter. The filter is
//! linear, so every sensitivity series is filtered the same way; `∂/∂τ` comes from
//! [`crate::signal::highpass::filter_with_tau_derivative`].
//!
//! # Rows
//! Per sensor n (of `N_s`), in order: one peak row `r_D(n) = κ_n c_D (g_n F_m(n; θ) − F̂_m(n)) / F̄_m`
//! with `c_D = sqrt(w_D / N_s)`, then one shape row per window sample,
//! `r_Δ(n, k) = κ_n c_k (F(t_k; n, θ) / F_m(n; θ) − F^exp(t_k; n) / F̂_m(n))` with
//! `c_k = sqrt(w_Δ w_k / (N_s T_n))` (see [`super`] for the symbols; F is the
//! filtered force). The shape rows are gain-free; only the peak row depends on g_n:
//! `∂r_D(n)/∂g_n = κ_n c_D F_m(n; θ) / F̄_m`.
//!
//! **Scaling.** Without priors κ_n = 1: the paper's D + Δ_n in least-squares form, the
//! objective of `docs/model.md` §7. With a prior in the fit, its residual `(θ − μ)/σ` has unit
//! variance, and the data rows must be in the same units:
//! `κ_n = F̂_m(n) / (c̄_n σ̂_n)` with `c̄_n = sqrt(w_Δ/(N_s n_k))` (the mean shape coefficient,
//! n_k window samples) and σ̂_n the sensor's long-run noise sd `σ_n sqrt((1 + ρ_n)/(1 − ρ_n))`
//! ([`crate::signal::noise`]), so that each shape row's noise has unit sd (per independent
//! sample) and the peak row keeps its relative weight `w_D : w_Δ`
//! ([`Target::scale_to_noise`]). It is still the combined D + Δ_n objective, weighted by the
//! sensors' noise.
//!
//! # Jacobian columns
//! A column of any parameter follows from the derivative series of the interpolated reading
//! along it ([`Target::residual_column`]): α and γ from the simulator's sensitivities, the
//! trigger offset from the time derivative of the interpolant, τ from the filter's derivative,
//! a gain analytically (above), the impact velocity from the simulator's velocity sensitivity
//! `∂F/∂v` (the forward sensitivity from the striker's initial velocity;
//! `estimate::fit::problem`).

use super::reading::Reading;
use super::sensor::SensorTarget;
use super::target::Target;
use crate::chain::simulate::Simulation;
use crate::signal::highpass::{filter_in_place, filter_with_tau_derivative};
use crate::signal::pulse::{parabola_peak, PeakFit};
use nalgebra::{DMatrix, DVector};

/// Which Jacobian columns besides (α, γ) an evaluation computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Columns {
    /// `∂r/∂t₀` (forward simulations too).
    pub trigger: bool,
    /// `∂r/∂v` of the impact velocity ([`Evaluation::velocity_column`]), when the simulation
    /// has the velocity sensitivity.
    pub velocity: bool,
    /// `∂r/∂τ` (with an RC in the reading).
    pub rc: bool,
    /// `∂r/∂g_n` per sensor.
    pub gains: bool,
}

/// Residuals (and Jacobian) of the combined objective at one θ.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Per sensor: 1 peak residual, then one shape residual per window sample
    /// ([`ResidualLayout`](super::ResidualLayout)).
    pub residuals: DVector<f64>,
    /// `∂r/∂θ` of the law's parameters (columns in slot order: α, γ for the paper's law), rows
    /// as `residuals`, when the simulation had sensitivities.
    pub jacobian: Option<DMatrix<f64>>,
    /// `∂r/∂t₀` (per µs) of the trigger offset, when asked for ([`Target::evaluate_with`]).
    pub trigger_column: Option<DVector<f64>>,
    /// `∂r/∂v` (per m/s) of the impact velocity, when asked for and the simulation has
    /// `∂F/∂v`.
    pub velocity_column: Option<DVector<f64>>,
    /// `∂r/∂τ` (per µs), when asked for with an RC.
    pub rc_column: Option<DVector<f64>>,
    /// `∂r/∂g_n` per sensor (the target's order), when asked for.
    pub gain_columns: Vec<DVector<f64>>,
    /// Per sensor: the model reading `g_n HP_τ(F)` at the window's recorded times (N).
    pub readings: Vec<Vec<f64>>,
    /// Simulated peak per sensor (of the reading: gain and filter included) and its
    /// θ-gradient.
    pub sim_peaks: Vec<(PeakFit, [f64; 2])>,
}

impl Evaluation {
    /// `Φ = ½ ‖r‖²`.
    pub fn cost(&self) -> f64 {
        0.5 * self.residuals.norm_squared()
    }
}

/// Sensor `s`'s window of a node series `col`, through the 4-point `stencil` weights
/// `weights` (the interpolant itself, or its time derivative).
fn interpolate<'a>(
    s: &SensorTarget,
    col: &[f64],
    weights: impl Iterator<Item = &'a [f64; 4]>,
) -> Vec<f64> {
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
        let col: Vec<f64> = m.column(s.col).iter().copied().collect();
        interpolate(s, &col, s.stencil.iter().map(|(_, w)| w))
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
    /// derivative of the interpolated (filtered, gain-free) simulation along it, `grad` that of
    /// its peak `fm`, `f` the interpolated simulation, `gain` the sensor's gain.
    pub fn residual_column(
        &self,
        n: usize,
        (f, fm, gain): (&[f64], f64, f64),
        (d, grad): (&[f64], f64),
        out: &mut DVector<f64>,
    ) {
        let rows = &self.residuals.sensors[n];
        if let Some(w) = rows.whitening {
            out[rows.peak] = 0.0;
            for (k, i) in rows.shapes.clone().enumerate() {
                out[i] = gain * w.row(d, k);
            }
            return;
        }
        out[rows.peak] = rows.peak_weight * (gain * grad) / self.mean_peak;
        for (k, (i, c)) in rows.shapes.clone().zip(&rows.shape_weights).enumerate() {
            out[i] = c * (d[k] - f[k] / fm * grad) / fm;
        }
    }

    /// Writes sensor `n`'s data rows for the model reading `gain · f` into `r`, and (with
    /// `gain_column`) the column of its gain: the D + Δ rows, or the whitened errors of the
    /// sample likelihood ([`Whitening`](super::Whitening)).
    fn data_rows(
        &self,
        n: usize,
        (f, fm, gain): (&[f64], f64, f64),
        r: &mut DVector<f64>,
        gain_column: Option<&mut DVector<f64>>,
    ) {
        let (rows, s) = (&self.residuals.sensors[n], &self.sensors[n]);
        if let Some(w) = rows.whitening {
            let u: Vec<f64> = f.iter().zip(&s.force).map(|(f, y)| gain * f - y).collect();
            r[rows.peak] = 0.0;
            for (k, i) in rows.shapes.clone().enumerate() {
                r[i] = w.row(&u, k);
            }
            if let Some(c) = gain_column {
                for (k, i) in rows.shapes.clone().enumerate() {
                    c[i] = w.row(f, k);
                }
            }
            return;
        }
        let fe = s.peak.value;
        r[rows.peak] = rows.peak_weight * (gain * fm - fe) / self.mean_peak;
        for (k, (i, c)) in rows.shapes.clone().zip(&rows.shape_weights).enumerate() {
            r[i] = c * (f[k] / fm - s.force[k] / fe);
        }
        if let Some(c) = gain_column {
            c[rows.peak] = rows.peak_weight * fm / self.mean_peak;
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
        let cols = Columns {
            trigger,
            ..Columns::default()
        };
        self.evaluate_reading(sim, &Reading::default(), cols)
    }

    /// The residuals of the reading `reading` (gains, RC; `reading.velocity_m_s` is the
    /// velocity `sim` was simulated at, needed for the velocity column) of `sim`, with the
    /// Jacobian columns `cols` (and α, γ when `sim` has sensitivities). See the module docs.
    pub fn evaluate_reading(
        &self,
        sim: &Simulation,
        reading: &Reading,
        cols: Columns,
    ) -> Evaluation {
        self.check(sim);
        let m = self.n_residuals();
        let sens = theta_sensitivities(sim);
        let tau = reading.tau_us;
        let velocity = sim.dforce_dvelocity.as_ref().filter(|_| cols.velocity);
        let want_rc = cols.rc && tau.is_some();
        let mut r = DVector::zeros(m);
        // The columns: α and γ with sensitivities, then t₀, the velocity part, τ.
        let ncols = sens.as_ref().map_or(0, Vec::len)
            + usize::from(cols.trigger)
            + usize::from(velocity.is_some())
            + usize::from(want_rc);
        let mut out_cols = vec![DVector::zeros(m); ncols];
        let mut gain_columns = Vec::new();
        let mut readings = Vec::with_capacity(self.sensors.len());
        let mut peaks = Vec::with_capacity(self.sensors.len());
        // The derivative series the simulation gives: the law's parameters, and the velocity's.
        let theta: Vec<&DMatrix<f64>> = sens.iter().flatten().copied().collect();
        let late: Vec<&DMatrix<f64>> = velocity.into_iter().collect();
        for (n, s) in self.sensors.iter().enumerate() {
            let gain = reading.gain(n);
            let series = (theta.as_slice(), late.as_slice());
            let (f, derivs) = reading_series(s, sim, series, tau, want_rc, cols.trigger);
            let views: Vec<&[f64]> = derivs.iter().map(Vec::as_slice).collect();
            let (mut peak, grad) = self.sim_peak(s, &f, &views);
            let fm = peak.value;
            let mut gain_column = cols.gains.then(|| DVector::zeros(m));
            self.data_rows(n, (&f, fm, gain), &mut r, gain_column.as_mut());
            gain_columns.extend(gain_column);
            for (col, (d, g)) in out_cols.iter_mut().zip(views.iter().zip(&grad)) {
                self.residual_column(n, (&f, fm, gain), (d, *g), col);
            }
            // The first two law parameters' (a one-parameter law's second is 0).
            let slot = |q: usize| if q < theta.len() { gain * grad[q] } else { 0.0 };
            let theta_grad = [slot(0), slot(1)];
            peak.value = gain * fm;
            peaks.push((peak, theta_grad));
            readings.push(f.iter().map(|v| gain * v).collect());
        }
        let rc_column = want_rc.then(|| out_cols.pop().expect("the τ column"));
        let velocity_column = velocity.map(|_| out_cols.pop().expect("the velocity column"));
        let trigger_column = cols.trigger.then(|| out_cols.pop().expect("the t₀ column"));
        let jacobian = sens.map(|_| DMatrix::from_columns(&out_cols));
        Evaluation {
            residuals: r,
            jacobian,
            trigger_column,
            velocity_column,
            rc_column,
            gain_columns,
            readings,
            sim_peaks: peaks,
        }
    }
}

/// The simulation's sensitivities to the law's parameters, in slot order (`None` without
/// sensitivities).
fn theta_sensitivities(sim: &Simulation) -> Option<Vec<&DMatrix<f64>>> {
    (!sim.dforce_dtheta.is_empty()).then(|| sim.dforce_dtheta.iter().collect())
}

/// Sensor `s`'s reading of `sim` at its window samples (the RC high-pass with `tau`, if any,
/// on the node grid, then the 4-point interpolation), and its derivative series in the
/// Jacobian's column order: the simulation's `series.0` (α, γ), the trigger offset's time
/// derivative when `trigger`, `series.1` (the velocity's), and `∂/∂τ` when `want_rc`.
fn reading_series(
    s: &SensorTarget,
    sim: &Simulation,
    series: (&[&DMatrix<f64>], &[&DMatrix<f64>]),
    tau: Option<f64>,
    want_rc: bool,
    trigger: bool,
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let t = &sim.times_us;
    let column = |m: &DMatrix<f64>| -> Vec<f64> { m.column(s.col).iter().copied().collect() };
    let mut node_f = column(&sim.force);
    // Derivative series on the nodes, before the filter.
    let mut node_d: Vec<Vec<f64>> = series.0.iter().chain(series.1).map(|m| column(m)).collect();
    let mut dtau = Vec::new();
    if let Some(tau) = tau {
        for d in node_d.iter_mut() {
            filter_in_place(t, tau, d);
        }
        if want_rc {
            dtau = vec![0.0; node_f.len()];
            filter_with_tau_derivative(t, tau, &mut node_f, &mut dtau);
        } else {
            filter_in_place(t, tau, &mut node_f);
        }
    }
    let at_samples = |d: &[f64]| interpolate(s, d, s.stencil.iter().map(|(_, w)| w));
    let f = at_samples(&node_f);
    let nsens = series.0.len();
    let mut derivs: Vec<Vec<f64>> = node_d[..nsens].iter().map(|d| at_samples(d)).collect();
    if trigger {
        derivs.push(interpolate(s, &node_f, s.dstencil.iter()));
    }
    derivs.extend(node_d[nsens..].iter().map(|d| at_samples(d)));
    if want_rc {
        derivs.push(at_samples(&dtau));
    }
    (f, derivs)
}
