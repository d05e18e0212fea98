//! How a fit ended ([`FitStatus`]: every status comes with a result) and why one could not be
//! done ([`FitError`]).

use super::problem::{is_simulation_failure, FitProblem};
use crate::chain::simulate::SimError;
use crate::estimate::objective::ObjectiveError;
use crate::settings::SettingsError;
use nalgebra::DVector;
use serde::Serialize;

/// Why a fit stopped (kept apart from errors: every status comes with a result).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitStatus {
    /// The last step was below the tolerances at the final integrator tolerance.
    Converged,
    /// `max_iterations` reached first.
    MaxIterations,
    /// No trial point along the step decreased the objective (at the final tolerance).
    Stalled,
}

impl std::fmt::Display for FitStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FitStatus::Converged => "converged",
            FitStatus::MaxIterations => "max iterations",
            FitStatus::Stalled => "stalled (no decrease along the step)",
        })
    }
}

/// Why a fit could not be done (a fit that ran reports a [`FitStatus`] instead).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// A setting the fit cannot use.
    #[error("invalid fit settings: {0}")]
    Settings(#[from] SettingsError),
    /// A recording that cannot be made a target.
    #[error(transparent)]
    Objective(#[from] ObjectiveError),
    /// A scene that cannot be simulated.
    #[error("cannot simulate the experiment's scene: {0}")]
    Scene(SimError),
    /// No start could be simulated (the message of the failed simulation).
    #[error("no starting point could be simulated: {0}")]
    Start(String),
    /// The optimiser failed (its message).
    #[error("the optimiser failed: {0}")]
    Solver(String),
    /// A fit that failed in another process, read back from its result (its message as it
    /// was written).
    #[error("{0}")]
    Elsewhere(String),
}

impl FitError {
    /// An error of an optimiser run: a simulation that failed where no step can be shortened
    /// (the start) is [`FitError::Start`], anything else [`FitError::Solver`].
    pub fn from_optimiser(e: argmin::core::Error) -> Self {
        if is_simulation_failure(&e) {
            FitError::Start(e.to_string())
        } else {
            FitError::Solver(e.to_string())
        }
    }
}

/// Where one optimiser run ended: the problem back, the end point, how the run ended and its
/// iterations (polish included). Every optimiser returns one ([`super::SolverKind::run`]).
pub struct SolverRun {
    /// The problem (its members and counters).
    pub problem: FitProblem,
    /// The end point.
    pub x: DVector<f64>,
    /// How the run ended.
    pub status: FitStatus,
    /// Iterations, polish included.
    pub iterations: u64,
}
