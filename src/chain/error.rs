//! Why a simulation failed ([`SimError`]): a bad scene, parameters, request or settings, a
//! request beyond the [`limits`](crate::limits), or the integrator's failure.

use super::model::ParamsError;
use super::scene::SceneError;
use crate::limits::LimitError;
use crate::ode::IntegratorError;

/// Why a simulation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The scene is not physical (or its impact velocity is not).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A parameter value the law cannot use, or θ of the wrong length.
    #[error(transparent)]
    Params(#[from] ParamsError),
    /// A requested sensor bead outside 1..=N.
    #[error("sensor bead {bead} is outside the chain (expected 1..={n})")]
    SensorOutOfRange {
        /// The bead requested.
        bead: usize,
        /// N, the chain's beads (the striker not counted).
        n: usize,
    },
    /// A requested contact outside 1..=N (1..=N + 1 with a wall).
    #[error("contact {contact} is outside the chain (expected 1..={max})")]
    ContactOutOfRange {
        /// The contact requested.
        contact: usize,
        /// The last contact: N + 1 with a wall, N without.
        max: usize,
    },
    /// A sample time that is not finite or not after the one before it.
    #[error("sample time {value} µs at index {index} is {problem}")]
    BadTime {
        /// 0-based index in the request's times.
        index: usize,
        /// The time (µs).
        value: f64,
        /// What is wrong with it.
        problem: &'static str,
    },
    /// Settings, a sample grid or an RC time constant out of range (the message says which).
    #[error("invalid settings: {0}")]
    Settings(String),
    /// A request beyond one of the [`limits`](crate::limits).
    #[error(transparent)]
    Limit(#[from] LimitError),
    #[error("integration failed at t = {t_us:.4} µs near bead {bead}: {source}")]
    /// The integrator failed (step too small, non-finite state, too many steps).
    Integration {
        /// When (µs after the striker's first contact).
        t_us: f64,
        /// The bead of the failing state component (0, the striker, when the failure names
        /// no component).
        bead: usize,
        /// The integrator's error (its time in ms).
        #[source]
        source: IntegratorError,
    },
}
