//! One sensor's part of a fit target: its window of the recording, the recorded peak, the
//! stencils that interpolate the simulation to its samples, its baseline and pre-pulse noise
//! (`docs/model.md` §7–8).

use crate::signal::baseline::Baseline;
use crate::signal::noise::NoiseEstimate;
use crate::signal::pulse::PeakFit;
use serde::Serialize;

/// One sensor's part of a target: its window of the recording and the recorded peak.
#[derive(Debug, Clone, Serialize)]
pub struct SensorTarget {
    /// The sensor bead n (1..=N).
    pub bead: usize,
    /// Window `[t_i, t_i + T]` actually used (µs), after clipping to the recording.
    pub window_us: (f64, f64),
    /// Half-rise time τ of the recorded pulse (µs).
    pub rise_time_us: f64,
    /// Half-width of the peak parabola (µs), the same for recording and simulation.
    pub peak_half_width_us: f64,
    /// Window sample times (µs, the file's time axis).
    pub times_us: Vec<f64>,
    /// Recorded forces at `times_us` (N), baseline removed.
    pub force: Vec<f64>,
    /// Trapezoid weights `w_k` of the window samples (µs); they sum to `length_us`.
    pub dt_us: Vec<f64>,
    /// The window's length T_n (µs): the sum of `dt_us`.
    pub length_us: f64,
    /// The recorded peak (indices relative to the window).
    pub peak: PeakFit,
    /// Raw maximum of the window's samples (the paper's literal `max_t F`), N.
    pub raw_max: f64,
    /// Per window sample: the first of four simulation rows (in
    /// [`Target::request`](super::Target::request)) and the 4-point Lagrange weights that
    /// interpolate the simulation to the sample's time.
    pub stencil: Vec<(usize, [f64; 4])>,
    /// Per window sample: the time derivative (µs⁻¹) of the same Lagrange interpolant, which
    /// gives `∂F/∂t₀` of the trigger offset
    /// ([`Target::evaluate_with`](super::Target::evaluate_with)).
    pub dstencil: Vec<[f64; 4]>,
    /// Column of this sensor in the simulation (its index in the target's sensors).
    pub col: usize,
    /// Index (into the recording) of the window's first sample.
    pub first_sample: usize,
    /// The baseline removed from `force` (and from `pre_force`).
    pub baseline: Baseline,
    /// The corrected recording before the window (samples `0..first_sample`), kept when the
    /// baseline was estimated from them: their influence enters the standard errors.
    pub pre_force: Vec<f64>,
    /// The noise (sd, lag-1 autocorrelation) of the samples before the window
    /// ([`crate::signal::noise::ar1_noise`]; `None` with fewer than 3).
    pub pre_noise: Option<NoiseEstimate>,
}
