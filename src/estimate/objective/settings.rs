//! What defines the objective: how each sensor's window is chosen ([`WindowRule`]), the weights
//! of its peak and shape residuals ([`Weights`]), the peak estimator and the baseline rule
//! ([`ObjectiveSettings`]), and why a recording cannot be made a target ([`ObjectiveError`]);
//! `docs/model.md` §7.

use crate::settings::SettingsError;
use crate::signal::baseline::BaselineRule;
use crate::signal::pulse::PeakRule;
use serde::Serialize;

/// How each sensor's window `[t_i, t_i + T]` is chosen from its recording (see the module
/// docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WindowRule {
    /// Shortest window T in µs (default 100, the paper's "T typically about 100 µs").
    pub min_length_us: f64,
    /// Window start before the recorded peak, in half-rise times τ (default 3: the foot of the
    /// pulse, where it is below 1 % of its peak).
    pub lead_rise_times: f64,
    /// Window length in half-rise times when that exceeds `min_length_us` (default 10).
    pub length_rise_times: f64,
}

impl Default for WindowRule {
    fn default() -> Self {
        WindowRule {
            min_length_us: 100.0,
            lead_rise_times: 3.0,
            length_rise_times: 10.0,
        }
    }
}

/// Weights of the combined objective (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Weights {
    /// Weight `w_D` of the peak (D) residuals (default 1).
    pub peaks: f64,
    /// Weight `w_Δ` of the shape (Δ) residuals (default 20; see the module docs).
    pub shapes: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            peaks: 1.0,
            shapes: 20.0,
        }
    }
}

/// Everything that defines the objective; see each field for its default.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectiveSettings {
    /// Sensor beads to fit (default `None`: every recorded sensor).
    pub sensors: Option<Vec<usize>>,
    /// The simulation is recorded every k-th recorded time, k·Δt ≤ this × the fastest pulse's
    /// half-rise time τ, and interpolated (4-point Lagrange) to every recorded time (default
    /// 1/15: k = 2 for steel, 3 for brass, 9 for PTFE at 0.2 µs; interpolation error below
    /// 5e-5 of the peak, under the integrator's at the fit's tolerances, and 2–9 times fewer
    /// dense-output evaluations, which cost as much as the integration itself). 0: every time.
    pub sample_step_rise_times: f64,
    /// Window rule (default [`WindowRule::default`]).
    pub window: WindowRule,
    /// Peak estimator (default [`PeakRule::default`]).
    pub peak: PeakRule,
    /// Weights of the peak and shape residuals (default 1 and 20).
    pub weights: Weights,
    /// Baseline correction (default [`BaselineRule::PrePulse`]).
    pub baseline: BaselineRule,
}

impl Default for ObjectiveSettings {
    fn default() -> Self {
        ObjectiveSettings {
            sensors: None,
            sample_step_rise_times: 1.0 / 15.0,
            window: WindowRule::default(),
            peak: PeakRule::default(),
            weights: Weights::default(),
            baseline: BaselineRule::default(),
        }
    }
}

impl ObjectiveSettings {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let bad = |what: &str, v: f64, exp: &str| Err(SettingsError::value(what, v, exp));
        if self.sensors.as_ref().is_some_and(Vec::is_empty) {
            return Err(SettingsError::EmptyList {
                name: "sensors",
                item: "bead",
            });
        }
        let st = self.sample_step_rise_times;
        if !(st.is_finite() && (0.0..=0.5).contains(&st)) {
            return bad("sample_step_rise_times", st, "in [0, 0.5]");
        }
        let w = &self.window;
        if !(w.min_length_us.is_finite() && w.min_length_us > 0.0) {
            return bad("window min_length_us", w.min_length_us, "> 0 µs");
        }
        if !(w.lead_rise_times.is_finite() && w.lead_rise_times >= 1.0) {
            return bad("window lead_rise_times", w.lead_rise_times, ">= 1");
        }
        if !(w.length_rise_times.is_finite() && w.length_rise_times >= 0.0) {
            return bad("window length_rise_times", w.length_rise_times, ">= 0");
        }
        let p = &self.peak;
        if !(p.half_width_rise_times.is_finite()
            && p.half_width_rise_times > 0.0
            && p.half_width_rise_times <= 1.0)
        {
            return bad(
                "peak half_width_rise_times",
                p.half_width_rise_times,
                "in (0, 1]",
            );
        }
        if p.smoothing_samples == 0 || p.smoothing_samples.is_multiple_of(2) {
            return bad(
                "peak smoothing_samples",
                p.smoothing_samples as f64,
                "an odd count",
            );
        }
        let ws = &self.weights;
        for (name, v) in [("weights peaks", ws.peaks), ("weights shapes", ws.shapes)] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, v, "a finite weight >= 0");
            }
        }
        if ws.peaks + ws.shapes <= 0.0 {
            return bad("weights peaks + shapes", 0.0, "at least one weight > 0");
        }
        Ok(())
    }
}

/// Why a recording cannot be turned into a fit target.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObjectiveError {
    /// The experiment has no traces.
    #[error("the experiment has no recordings (traces) to fit")]
    NoTraces,
    /// A chosen sensor bead is not recorded.
    #[error("sensor bead {bead} is not in the recordings (they have beads {available:?})")]
    MissingSensor {
        /// The bead asked for.
        bead: usize,
        /// The recorded sensor beads.
        available: Vec<usize>,
    },
    /// The sensor list is empty.
    #[error("no sensors chosen")]
    NoSensors,
    /// A sensor's pulse could not be located, or its window holds too few samples (fewer than
    /// 10; fewer than 4 over all windows for the interpolation stencil).
    #[error("sensor bead {bead}: {problem}")]
    NoPulse {
        /// The sensor bead.
        bead: usize,
        /// What is wrong with its recording.
        problem: String,
    },
    /// The settings are invalid ([`ObjectiveSettings::validate`]).
    #[error("invalid objective settings: {0}")]
    Settings(#[from] SettingsError),
    /// A sensor's noise cannot make a likelihood ([`Target::use_sample_likelihood`]).
    ///
    /// [`Target::use_sample_likelihood`]: super::Target::use_sample_likelihood
    #[error("no likelihood: {0}")]
    Noise(String),
}
