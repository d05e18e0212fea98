//! What a simulation records ([`Request`]): the sensor beads, the sample times, the
//! sensitivities and the contact forces; and the sample grids, bounded by the [`limits`].

use super::error::SimError;
use super::model::{MAX_SENS, N_SENS};
use crate::limits;

/// What to record.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    /// Sensor beads (1..=N), in output column order.
    pub sensors: Vec<usize>,
    /// Sample times (µs after the striker's first contact), strictly increasing. Times ≤ 0
    /// read 0 N (the chain is at rest before impact).
    pub times_us: Vec<f64>,
    /// Also compute ∂F/∂θ for the law's parameters (∂F/∂α and ∂F/∂γ for the paper's law).
    pub sensitivities: bool,
    /// Also compute ∂F/∂v_imp, the derivative with respect to the impact velocity (N per m/s)
    /// — only when `sensitivities` is true too (ignored otherwise). Default false (as
    /// [`Request::grid`] builds it); see [`Request::with_velocity_sensitivity`].
    pub velocity_sensitivity: bool,
    /// Contacts (1..=N, and N+1 for the wall) whose elastic force `k δ^{3/2}` to record as well
    /// (default: none; the elastic force for every law, as the sensors).
    pub contacts: Vec<usize>,
}

impl Request {
    /// Samples every `step_us` from 0 to `until_us` (inclusive where it falls on the grid).
    ///
    /// Panics when the grid has more than [`limits::MAX_VALUES`] samples or `step_us` is not
    /// finite and > 0; for sizes that come from input use [`Request::try_grid`].
    pub fn grid(sensors: Vec<usize>, until_us: f64, step_us: f64, sensitivities: bool) -> Self {
        Self::try_grid(sensors, until_us, step_us, sensitivities)
            .unwrap_or_else(|e| panic!("Request::grid: {e}"))
    }

    /// [`Request::grid`], refused before anything is allocated when `step_us` is not a finite
    /// interval above 0, `until_us` is not finite, or the samples × sensors (× 3 with
    /// `sensitivities`: force, ∂F/∂α, ∂F/∂γ) exceed [`limits::MAX_VALUES`].
    pub fn try_grid(
        sensors: Vec<usize>,
        until_us: f64,
        step_us: f64,
        sensitivities: bool,
    ) -> Result<Self, SimError> {
        if !(step_us.is_finite() && step_us > 0.0 && until_us.is_finite()) {
            return Err(SimError::Settings(format!(
                "sample grid to {until_us} µs every {step_us} µs (expected a finite end and a \
                 finite interval > 0 µs)"
            )));
        }
        let samples = limits::grid_samples(until_us, step_us);
        let columns = sensors.len().max(1) * if sensitivities { 1 + N_SENS } else { 1 };
        limits::check_values(
            format!(
                "until_us = {} with step_us = {}",
                limits::show(until_us),
                limits::show(step_us)
            ),
            samples,
            columns,
        )?;
        // As many as checked: 0, step, …, the last multiple of step ≤ until (at least 0).
        let n = samples as usize;
        Ok(Request {
            sensors,
            // Rounded to 1e-9 µs so that 0.2-µs grids print as 0.6, not 0.6000000000000001.
            times_us: (0..n)
                .map(|i| (i as f64 * step_us * 1e9).round() / 1e9)
                .collect(),
            sensitivities,
            velocity_sensitivity: false,
            contacts: Vec::new(),
        })
    }

    /// The same request, with the impact-velocity sensitivity on or off (it is computed only
    /// together with `sensitivities`).
    pub fn with_velocity_sensitivity(self, on: bool) -> Self {
        Request {
            velocity_sensitivity: on,
            ..self
        }
    }

    /// Number of sensitivity slots the request asks for: 0, 2 (θ) or 3 (θ, v_imp).
    pub fn n_sensitivities(&self) -> usize {
        match (self.sensitivities, self.velocity_sensitivity) {
            (false, _) => 0,
            (true, false) => N_SENS,
            (true, true) => MAX_SENS,
        }
    }
}
