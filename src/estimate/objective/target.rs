//! A fit target ([`Target`]): the chosen sensors' windows of one experiment, found from the
//! recording alone, and the simulation request that records exactly those samples
//! (`docs/model.md` §7, "Windows"; §12 for a statically loaded chain's baseline).

use super::reading::Stated;
use super::rows::{ResidualLayout, Whitening};
use super::sensor::SensorTarget;
use super::settings::{ObjectiveError, ObjectiveSettings};
use crate::chain::model::Chain;
use crate::chain::simulate::{Request, Simulation};
use crate::io::Experiment;
use crate::signal::baseline::{estimate_baseline, Baseline, BaselineStatus};
use crate::signal::grid::{lagrange_derivative, lagrange_stencil, node_grid, trapezoid_weights};
use crate::signal::noise::{ar1_noise, white_noise_std, NoiseEstimate, NoiseSource};
use crate::signal::pulse::{find_pulse, Pulse};

/// A fit target: the chosen sensors' windows of one experiment and the simulation request that
/// records exactly those samples.
#[derive(Debug, Clone)]
pub struct Target {
    /// The experiment's name.
    pub name: String,
    /// The chosen sensors, in the order of the settings' `sensors` (default: the recording's).
    pub sensors: Vec<SensorTarget>,
    /// Sensors and the union of the window times, with sensitivities.
    pub request: Request,
    /// Mean recorded peak F̄_m over the chosen sensors (N).
    pub mean_peak: f64,
    /// The settings the target was built with.
    pub settings: ObjectiveSettings,
    /// Where each sensor's residuals are and how they are weighted (built once, here).
    pub residuals: ResidualLayout,
    /// What the experiment states about its nuisances (velocity, gains, RC).
    pub stated: Stated,
}

/// One sensor's window before the sampling grid is known.
struct Window {
    bead: usize,
    range: std::ops::Range<usize>,
    pulse: Pulse,
    /// The baseline-corrected recording.
    corrected: Vec<f64>,
    baseline: Baseline,
}

/// Locates sensor `bead`'s pulse, removes its baseline and chooses its window (see the module
/// docs).
fn sensor_window(
    bead: usize,
    t: &[f64],
    raw: &[f64],
    static_n: f64,
    settings: &ObjectiveSettings,
) -> Result<Window, ObjectiveError> {
    let no_pulse = |problem: String| ObjectiveError::NoPulse { bead, problem };
    let w = &settings.window;
    let first = find_pulse(t, raw, &settings.peak).map_err(|e| no_pulse(e.to_string()))?;
    let (baseline, y) =
        estimate_baseline(bead, t, raw, &first, settings.baseline, w.lead_rise_times);
    // The pulse again, on the corrected recording (its half-peak level moved).
    let pulse = if baseline.value_n != 0.0 {
        find_pulse(t, &y, &settings.peak).map_err(|e| no_pulse(e.to_string()))?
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
    // A precompressed chain's sensor reads its static force before the pulse, and so does the
    // model: the baseline is the pre-pulse level beyond it (docs/model.md §12).
    let (mut baseline, mut y, mut pulse) = (baseline, y, pulse);
    if baseline.status == BaselineStatus::Estimated && static_n != 0.0 {
        baseline.value_n -= static_n;
        y.iter_mut().for_each(|v| *v += static_n);
        pulse.peak.value += static_n;
    }
    Ok(Window {
        bead,
        range: lo..hi,
        pulse,
        corrected: y,
        baseline,
    })
}

/// The recorded times the simulation is sampled at (every k-th, k from the fastest pulse's
/// rise time; see the module docs): their indices and times.
fn sampling_grid(
    t: &[f64],
    windows: &[Window],
    settings: &ObjectiveSettings,
) -> Result<(Vec<usize>, Vec<f64>), ObjectiveError> {
    let tau_min = windows
        .iter()
        .map(|w| w.pulse.rise_time_us)
        .fold(f64::INFINITY, f64::min);
    let dt_med = {
        let r = windows[0].range.clone();
        let mut d: Vec<f64> = t[r].windows(2).map(|w| w[1] - w[0]).collect();
        d.sort_by(f64::total_cmp);
        d[d.len() / 2]
    };
    let k = if settings.sample_step_rise_times > 0.0 && dt_med > 0.0 {
        ((settings.sample_step_rise_times * tau_min / dt_med).floor() as usize).clamp(1, 1000)
    } else {
        1
    };
    let ranges: Vec<_> = windows.iter().map(|w| w.range.clone()).collect();
    let (nodes, times) = node_grid(t, &ranges, k);
    // Too few nodes for a 4-point stencil (tiny recordings): every recorded time.
    let (nodes, times) = if nodes.len() < 4 && k > 1 {
        node_grid(t, &ranges, 1)
    } else {
        (nodes, times)
    };
    if nodes.len() < 4 {
        return Err(ObjectiveError::NoPulse {
            bead: windows[0].bead,
            problem: "fewer than 4 samples in the windows".into(),
        });
    }
    Ok((nodes, times))
}

/// Sensor `col`'s part of the target, with its stencils into the sampling grid.
fn sensor_target(
    col: usize,
    w: Window,
    t: &[f64],
    (nodes, times): (&[usize], &[f64]),
    settings: &ObjectiveSettings,
) -> SensorTarget {
    let Window {
        bead,
        range: r,
        pulse,
        corrected: y,
        baseline,
    } = w;
    let tw = t[r.clone()].to_vec();
    let n = tw.len();
    let dt = trapezoid_weights(&tw);
    let mut peak = pulse.peak;
    peak.first -= r.start;
    let force = y[r.clone()].to_vec();
    let raw_max = force.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let stencil: Vec<(usize, [f64; 4])> = r
        .clone()
        .map(|i| lagrange_stencil(nodes, times, i, t[i]))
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
    let pre_noise = ar1_noise(&y[..r.start], NoiseSource::PrePulse);
    SensorTarget {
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
        pre_noise,
    }
}

impl Target {
    /// Builds the target of `exp` over `settings.sensors` (default: every recorded sensor).
    pub fn new(exp: &Experiment, settings: &ObjectiveSettings) -> Result<Target, ObjectiveError> {
        settings.validate()?;
        let traces = exp.traces.as_ref().ok_or(ObjectiveError::NoTraces)?;
        let beads: Vec<usize> = settings
            .sensors
            .clone()
            .unwrap_or_else(|| traces.beads.clone());
        if beads.is_empty() {
            return Err(ObjectiveError::NoSensors);
        }
        let t = &traces.time_us;
        // Only a statically loaded scene has a static reading (no chain is built otherwise).
        let scene = exp.scene();
        let statics = scene
            .has_static_load()
            .then(|| Chain::new(&scene).ok().and_then(|c| c.statics))
            .flatten();
        // The static sensor reading: the mean of the bead's two static contact forces.
        let static_n = |b: usize| {
            statics.as_ref().map_or(0.0, |s| {
                0.5 * (s.force.get(b).copied().unwrap_or(0.0)
                    + s.force.get(b + 1).copied().unwrap_or(0.0))
            })
        };
        let mut windows = Vec::with_capacity(beads.len());
        for &bead in &beads {
            let raw = traces
                .column(bead)
                .ok_or_else(|| ObjectiveError::MissingSensor {
                    bead,
                    available: traces.beads.clone(),
                })?;
            windows.push(sensor_window(bead, t, raw, static_n(bead), settings)?);
        }
        let (nodes, times) = sampling_grid(t, &windows, settings)?;
        let out: Vec<SensorTarget> = windows
            .into_iter()
            .enumerate()
            .map(|(col, w)| sensor_target(col, w, t, (&nodes, &times), settings))
            .collect();
        let mean_peak = out.iter().map(|s| s.peak.value).sum::<f64>() / out.len() as f64;
        Ok(Target {
            stated: Stated::of(exp, &beads),
            name: exp.name.clone(),
            request: Request {
                sensors: beads,
                times_us: times,
                sensitivities: true,
                velocity_sensitivity: false,
                contacts: vec![],
            },
            residuals: ResidualLayout::new(&out, &settings.weights),
            sensors: out,
            mean_peak,
            settings: settings.clone(),
        })
    }

    /// Number of residuals: per sensor one peak and one per window sample.
    pub fn n_residuals(&self) -> usize {
        self.residuals.len
    }

    /// Number of recorded samples the objective uses.
    pub fn n_samples(&self) -> usize {
        self.sensors.iter().map(|s| s.times_us.len()).sum()
    }

    /// White-noise level of each sensor's window (N), from second differences
    /// ([`white_noise_std`]).
    pub fn noise_levels(&self) -> Vec<f64> {
        self.sensors
            .iter()
            .map(|s| white_noise_std(&s.force))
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
            let k2 = self.residuals.sensors[s.col].kappa.powi(2);
            phi +=
                k2 * (w.shapes / ns * rel * rel + w.peaks / ns * peak_var / self.mean_peak.powi(2));
        }
        0.5 * phi
    }

    /// Puts the data rows in noise units: sensor n's rows (peak and shapes) are multiplied by
    /// `κ_n = F̂_n / (c̄_n σ̂_n)`, `c̄_n = sqrt(w_Δ/(N_s n_k))` the mean shape coefficient and
    /// σ̂_n `noise_sd[n]` (N; the long-run noise sd), so that each shape row's noise has unit
    /// sd and the peak row keeps its weight relative to them (`docs/model.md` §8, "Priors and
    /// noise units").
    pub fn scale_to_noise(&mut self, noise_sd: &[f64]) {
        let ns = self.sensors.len() as f64;
        for ((s, rows), &sd) in self
            .sensors
            .iter()
            .zip(&mut self.residuals.sensors)
            .zip(noise_sd)
        {
            let cbar = (self.settings.weights.shapes / (ns * s.times_us.len() as f64)).sqrt();
            let kappa = if cbar > 0.0 && sd > 0.0 && sd.is_finite() {
                s.peak.value / (cbar * sd)
            } else {
                1.0
            };
            rows.scale(kappa);
        }
    }

    /// Replaces the D + Δ rows by the sample likelihood's (`docs/model.md` §15): each sensor's
    /// window samples under Gaussian AR(1) noise `noise[n]` (σ, ρ), whitened
    /// ([`Whitening`](super::Whitening)), so that `½‖r‖²` is the negative log-likelihood of the
    /// recorded samples up to [`Target::log_normaliser`]. Sensors whose σ is not positive and
    /// finite are an error.
    pub fn use_sample_likelihood(&mut self, noise: &[NoiseEstimate]) -> Result<(), ObjectiveError> {
        if noise.len() != self.sensors.len() {
            return Err(ObjectiveError::Noise(format!(
                "{} noise estimates for {} sensors",
                noise.len(),
                self.sensors.len()
            )));
        }
        for ((s, rows), n) in self
            .sensors
            .iter()
            .zip(&mut self.residuals.sensors)
            .zip(noise)
        {
            if !(n.sd_n > 0.0 && n.sd_n.is_finite() && n.rho.is_finite()) {
                return Err(ObjectiveError::Noise(format!(
                    "sensor at bead {}: noise sd {} N, lag-1 correlation {} (it needs a positive,\
                     finite sd)",
                    s.bead, n.sd_n, n.rho
                )));
            }
            rows.whitening = Some(Whitening::new(n.sd_n, n.rho));
            rows.kappa = 1.0;
        }
        Ok(())
    }

    /// The constant the sample likelihood's `½‖r‖²` leaves out: `log p(y | θ) = −½‖r‖² +
    /// log_normaliser()` (0 for the D + Δ rows).
    pub fn log_normaliser(&self) -> f64 {
        self.sensors
            .iter()
            .zip(&self.residuals.sensors)
            .filter_map(|(s, r)| r.whitening.map(|w| w.log_normaliser(s.times_us.len())))
            .sum()
    }

    /// Sensor n's noise from its pre-pulse samples if there are at least `min_samples`, else
    /// `None` (the fit then estimates it from residuals).
    pub fn pre_pulse_noise(&self, min_samples: usize) -> Vec<Option<NoiseEstimate>> {
        self.sensors
            .iter()
            .map(|s| s.pre_noise.filter(|n| n.samples >= min_samples))
            .collect()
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
            velocity_sensitivity: self.request.velocity_sensitivity,
            contacts: self.request.contacts.clone(),
        }
    }

    /// The baseline estimate of each sensor.
    pub fn baselines(&self) -> Vec<Baseline> {
        self.sensors.iter().map(|s| s.baseline).collect()
    }

    /// Panics unless `sim` was recorded at this target's request (times and sensors).
    pub(crate) fn check(&self, sim: &Simulation) {
        assert_eq!(
            sim.times_us.len(),
            self.request.times_us.len(),
            "simulation does not match the target's request"
        );
        assert_eq!(sim.sensors, self.request.sensors);
    }
}
