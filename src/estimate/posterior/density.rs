//! The log posterior density the sampler sees (`docs/model.md` §15), in its coordinates z
//! ([`super::transform`]): `log p(x | y) = −½‖r(x)‖² + Σ log p(θ_i) + log|dx/du|` + const, where
//! r holds every member's whitened sample residuals (the sample likelihood of each sensor's
//! window, [`crate::estimate::objective::Target::use_sample_likelihood`]) and the nuisances'
//! prior rows, and θ_i the law's parameters with their [`LawPrior`]s. Its gradient is
//! `−Jᵀr` from one forward + sensitivity solve per member ([`FitProblem::point`]).
//!
//! A simulation that fails, or a density or gradient that is not finite, is a recoverable
//! error: the sampler treats the step as a divergence.

use super::prior::LawPrior;
use super::transform::Coordinates;
use crate::estimate::fit::FitProblem;
use nalgebra::DVector;
use nuts_rs::{CpuLogpFunc, CpuMathError, LogpError};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// Why the density could not be evaluated at a point (recoverable: a divergence).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct DensityError(pub String);

impl LogpError for DensityError {
    fn is_recoverable(&self) -> bool {
        true
    }
}

/// The log posterior of a problem (see the module docs).
pub struct Density {
    /// The members (targets in the sample likelihood) and parameters.
    pub problem: FitProblem,
    /// The sampler's coordinates.
    pub coords: Coordinates,
    /// `(parameter index, prior)` of each law parameter with a non-uniform prior.
    pub law_priors: Vec<(usize, LawPrior)>,
    /// The integrator tolerance of each solve.
    pub rtol: f64,
    /// What the evaluations did (shared with whoever runs the chain).
    pub counters: Arc<Mutex<Counters>>,
}

/// A density's evaluations, and of them those that failed.
#[derive(Debug, Clone, Default)]
pub struct Counters {
    /// Evaluations (each one solve per member).
    pub evaluations: usize,
    /// Of which failed (a simulation, or a value that is not finite).
    pub failed: usize,
    /// The last failure's message.
    pub last_failure: Option<String>,
}

impl std::fmt::Debug for Density {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Density")
            .field("parameters", &self.coords.len())
            .field("rtol", &self.rtol)
            .finish_non_exhaustive()
    }
}

impl Density {
    /// `log p(x | y)` (up to a constant) and its gradient in x.
    pub fn at_x(&self, x: &DVector<f64>) -> Result<(f64, DVector<f64>), DensityError> {
        let point = self
            .problem
            .point(x, self.rtol)
            .map_err(|e| DensityError(e.to_string()))?;
        let mut lp = -point.cost;
        let mut g = -point.gradient();
        for &(i, prior) in &self.law_priors {
            let (l, d) = prior.log_density(x[i]);
            lp += l;
            g[i] += d;
        }
        Ok((lp, g))
    }

    fn logp_z(&mut self, z: &[f64], grad: &mut [f64]) -> Result<f64, DensityError> {
        let m = self.coords.map(z);
        let (lp, g) = self.at_x(&m.x)?;
        let gz = self.coords.gradient(&m, &g);
        let lp = lp + m.log_jacobian;
        if !lp.is_finite() || gz.iter().any(|v| !v.is_finite()) {
            return Err(DensityError(format!(
                "the log density or its gradient is not finite at {:?}",
                m.x.as_slice()
            )));
        }
        grad.copy_from_slice(gz.as_slice());
        Ok(lp)
    }
}

impl nuts_rs::HasDims for Density {
    fn dim_sizes(&self) -> HashMap<String, u64> {
        let n = self.coords.len() as u64;
        HashMap::from([
            ("unconstrained_parameter".to_string(), n),
            ("dim".to_string(), n),
        ])
    }
}

impl CpuLogpFunc for Density {
    type LogpError = DensityError;
    type FlowParameters = ();
    type ExpandedVector = Vec<f64>;

    fn dim(&self) -> usize {
        self.coords.len()
    }

    fn logp(&mut self, z: &[f64], grad: &mut [f64]) -> Result<f64, DensityError> {
        let r = self.logp_z(z, grad);
        let mut c = self.counters.lock().unwrap_or_else(|p| p.into_inner());
        c.evaluations += 1;
        if let Err(e) = &r {
            c.failed += 1;
            c.last_failure = Some(e.0.clone());
        }
        r
    }

    fn expand_vector<R: nuts_rs::rand::Rng + ?Sized>(
        &mut self,
        _rng: &mut R,
        z: &[f64],
    ) -> Result<Vec<f64>, CpuMathError> {
        Ok(z.to_vec())
    }
}
