//! The PI step-size controller of Hairer's DOPRI5/DOP853 codes (Hairer, Nørsett & Wanner,
//! *Solving ODEs I*, §II.4, and Hairer & Wanner, *Solving ODEs II*, §IV.2 for the PI form).
//!
//! After an accepted step with error `err ≤ 1` the next step is
//! `h / clamp(err^{1/(q+1) − 0.75 β} / err_prev^β / safety, fac_min, fac_max)`, never larger
//! than the step just taken if the previous attempt was rejected; after a rejection it is
//! `h / min(err^{…} / safety, 1 / fac_min)`.

use super::tableau::ControllerConstants;

/// The controller's constants and its memory (the previous accepted error, the last
/// rejection).
#[derive(Debug, Clone, Copy)]
pub struct PiController {
    exponent: f64,
    beta: f64,
    safety: f64,
    fac_min: f64,
    fac_max: f64,
    /// Error of the last accepted step (at least 1e-4).
    err_prev: f64,
    last_rejected: bool,
}

impl PiController {
    /// `beta` overrides the tableau's default PI exponent.
    pub fn new(constants: &ControllerConstants, safety: f64, beta: Option<f64>) -> Self {
        let beta = beta.unwrap_or(constants.beta);
        PiController {
            exponent: constants.exponent - beta * 0.75,
            beta,
            safety,
            fac_min: constants.fac_min,
            fac_max: constants.fac_max,
            err_prev: 1e-4,
            last_rejected: false,
        }
    }

    /// The next step after accepting a step `h` with scaled error `err ≤ 1`.
    pub fn accept(&mut self, h: f64, err: f64) -> f64 {
        let fac = (err.powf(self.exponent) / self.err_prev.powf(self.beta) / self.safety)
            .clamp(self.fac_min, self.fac_max);
        let mut h_new = h / fac;
        self.err_prev = err.max(1e-4);
        if self.last_rejected {
            h_new = h_new.min(h);
        }
        self.last_rejected = false;
        h_new
    }

    /// The retry after rejecting a step `h` with scaled error `err > 1`.
    pub fn reject(&mut self, h: f64, err: f64) -> f64 {
        self.last_rejected = true;
        h / (err.powf(self.exponent) / self.safety).min(1.0 / self.fac_min)
    }

    /// The retry after a step whose error is not finite: a tenth of it.
    pub fn reject_non_finite(&mut self, h: f64) -> f64 {
        self.last_rejected = true;
        h * 0.1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::tableau::DOPRI5;

    #[test]
    fn steps_grow_and_shrink_within_bounds() {
        let mut c = PiController::new(&DOPRI5.controller, 0.9, None);
        // A tiny error grows the step by at most 1 / fac_min = 10.
        assert!((c.accept(1.0, 1e-12) - 10.0).abs() < 1e-12);
        // A rejection shrinks it at most 1 / fac_min times, and the next accepted step cannot grow.
        let h = c.reject(1.0, 1e6);
        assert!((h - 0.1).abs() < 1e-12, "{h}");
        assert_eq!(c.accept(h, 1e-12), h);
        assert_eq!(c.reject_non_finite(2.0), 0.2);
    }
}
