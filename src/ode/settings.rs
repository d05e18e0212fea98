//! The integrator's settings, counters and errors, and the choice of method.

use super::tableau::{Tableau, DOP853, DOPRI5};

/// Which embedded Runge–Kutta pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Method {
    /// Dormand–Prince 5(4), 6 evaluations per step (FSAL); the default. The Hertz force
    /// `δ^{3/2}` makes the solution only C³ where a contact opens or closes, which caps every
    /// method's order there; DOPRI5 is the cheaper pair on the chain at 1e-6 accuracy
    /// (measured: about 2× fewer evaluations than DOP853, which rejects many steps at the
    /// contact switches).
    #[default]
    Dopri5,
    /// Dormand–Prince 8(5,3), 12 evaluations per step (FSAL) + 3 for dense output.
    Dop853,
}

impl Method {
    /// The method's coefficients.
    pub fn tableau(self) -> &'static Tableau {
        match self {
            Method::Dopri5 => &DOPRI5,
            Method::Dop853 => &DOP853,
        }
    }
}

/// When a simulation integrates with the linearly implicit Rosenbrock–W method
/// ([`super::Rosenbrock`]) instead of the explicit pair of [`Method`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StiffSolver {
    /// In the stiff regime only (default): a power-law damping (`laplacian`, `contact`) with
    /// α < 1, whose derivative `α|L|^{α−1}` is unbounded at L = 0. For α ≥ 1 and the other
    /// laws, the explicit pair.
    #[default]
    Auto,
    /// Never: always the explicit pair.
    Never,
    /// Always.
    Always,
}

/// Settings of the integrator; see each field for its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntegratorSettings {
    /// The Runge–Kutta pair (default [`Method::Dopri5`]).
    pub method: Method,
    /// Relative tolerance of the local error (default 1e-7).
    pub rtol: f64,
    /// Largest step (default: infinity).
    pub h_max: f64,
    /// First step; `None` (default) chooses it by Hairer's `hinit` heuristic.
    pub h_init: Option<f64>,
    /// Smallest step as a fraction of `|t| + 1` before giving up (default 1e-13).
    pub h_min_rel: f64,
    /// Largest number of attempted steps (default 10 000 000).
    pub max_steps: usize,
    /// Safety factor of the controller (default 0.9).
    pub safety: f64,
    /// PI stabilisation exponent β (default `None`: Hairer's choice, 0.04 for DOPRI5 and 0
    /// for DOP853).
    pub beta: Option<f64>,
}

impl Default for IntegratorSettings {
    fn default() -> Self {
        IntegratorSettings {
            method: Method::default(),
            rtol: 1e-7,
            h_max: f64::INFINITY,
            h_init: None,
            h_min_rel: 1e-13,
            max_steps: 10_000_000,
            safety: 0.9,
            beta: None,
        }
    }
}

/// Counters of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct IntegratorStats {
    /// Accepted steps.
    pub accepted: usize,
    /// Steps rejected by the error test (or with a non-finite error).
    pub rejected: usize,
    /// Steps retried because the window had to widen.
    pub vetoed: usize,
    /// Right-hand-side evaluations (each over the then-current window).
    pub rhs_evals: usize,
    /// Sum over evaluations of the number of blocks evaluated.
    pub block_evals: usize,
    /// Times the window moved or the state jumped after an accepted step (each costs one more
    /// evaluation at the new point).
    pub window_changes: usize,
}

/// How an integration failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegratorError {
    /// A retried step fell below `h_min_rel · (|t| + 1)`.
    #[error("step size {h:e} too small at t = {t} (component {component} fails the error test)")]
    StepTooSmall {
        /// The step's start (the system's time unit).
        t: f64,
        /// The step that was too small.
        h: f64,
        /// Index in the state of the component with the largest error (0 when a window that
        /// cannot widen forced the step down).
        component: usize,
    },
    /// The state or its error became NaN or infinite and shorter steps did not help, or the
    /// start state is outside every window's domain.
    #[error("non-finite state at t = {t} in component {component}")]
    NonFinite {
        /// The step's start (the system's time unit).
        t: f64,
        /// Index in the state of the offending component (0 when none is known).
        component: usize,
    },
    /// More than `max_steps` attempted steps.
    #[error("more than {max_steps} steps before t = {t}")]
    MaxSteps {
        /// Where the integration stopped (the system's time unit).
        t: f64,
        /// The settings' `max_steps`.
        max_steps: usize,
    },
    /// A setting out of range (the message says which).
    #[error("invalid settings: {0}")]
    Settings(String),
}

impl IntegratorSettings {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), IntegratorError> {
        let bad = |s: String| Err(IntegratorError::Settings(s));
        if !(self.rtol.is_finite() && self.rtol > 0.0 && self.rtol < 1.0) {
            return bad(format!("rtol = {} (expected 0 < rtol < 1)", self.rtol));
        }
        if self.h_max.is_nan() || self.h_max <= 0.0 {
            return bad(format!("h_max = {} (expected > 0)", self.h_max));
        }
        if let Some(h) = self.h_init {
            if !(h.is_finite() && h > 0.0) {
                return bad(format!("h_init = {h} (expected a finite step > 0)"));
            }
        }
        if !(self.safety > 0.0 && self.safety < 1.0) {
            return bad(format!("safety = {} (expected in (0, 1))", self.safety));
        }
        Ok(())
    }
}
