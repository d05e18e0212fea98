//! Why a simulation failed ([`SimError`]): a bad scene, parameters, request or settings, a
//! request beyond the [`limits`](crate::limits), or the integrator's failure.

use super::model::ParamsError;
use super::scene::SceneError;
use crate::limits::LimitError;
use crate::ode::IntegratorError;

/// Why a simulation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Params(#[from] ParamsError),
    #[error("sensor bead {bead} is outside the chain (expected 1..={n})")]
    SensorOutOfRange { bead: usize, n: usize },
    #[error("contact {contact} is outside the chain (expected 1..={max})")]
    ContactOutOfRange { contact: usize, max: usize },
    #[error("sample time {value} µs at index {index} is {problem}")]
    BadTime {
        index: usize,
        value: f64,
        problem: &'static str,
    },
    #[error("invalid settings: {0}")]
    Settings(String),
    /// A request beyond one of the [`limits`](crate::limits).
    #[error(transparent)]
    Limit(#[from] LimitError),
    #[error("integration failed at t = {t_us:.4} µs near bead {bead}: {source}")]
    Integration {
        t_us: f64,
        bead: usize,
        #[source]
        source: IntegratorError,
    },
}
