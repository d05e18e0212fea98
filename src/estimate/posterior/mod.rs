//! The posterior of a fit's parameters, sampled (`granfit sample`; `docs/model.md` §15,
//! `docs/posterior.md`): the sample likelihood of every recorded sample in the fit's windows
//! under each sensor's Gaussian AR(1) noise, the manifest's nuisance priors and the law
//! parameters' [`LawPrior`]s, explored by NUTS (nuts-rs) with the gradient from the forward
//! sensitivities, in coordinates without bounds and whitened by the Laplace approximation.
//!
//! | room | owns |
//! |---|---|
//! | [`prior`] | the law parameters' priors and their parsing |
//! | [`transform`] | the sampler's coordinates (bounds removed, Laplace whitening) |
//! | [`density`] | the log posterior and its gradient the sampler sees |
//! | [`chains`] | NUTS chains in parallel |
//! | [`diagnostics`] | R̂, bulk and tail ESS, E-BFMI, quantiles |
//! | [`run`] | one run: fit, Laplace approximation, chains, summary |
//! | [`predictive`] | posterior-predictive bands on the recorded traces |
//! | [`calibration`] | simulation-based calibration of the whole |
//! | `document` | its JSON document and draws CSV |

pub mod calibration;
pub mod chains;
pub mod density;
pub mod diagnostics;
mod document;
pub mod predictive;
pub mod prior;
pub mod run;
pub mod transform;

pub use prior::{parse_prior, parse_priors, LawPrior, PriorError};
pub use run::{
    sample_experiments, sample_with, MakeEvaluator, ParameterSummary, SampleError, SampleReport,
};

use crate::chain::law::LawParam;

/// What a posterior run draws (the CLI's and Python's options, `crate::options::sample`).
#[derive(Debug, Clone, PartialEq)]
pub struct SampleSettings {
    /// Chains, run in parallel (default 4).
    pub chains: usize,
    /// Kept draws per chain (default 1000; at least 10).
    pub draws: usize,
    /// Tuning iterations per chain, not kept (default 1000).
    pub tune: usize,
    /// The seed: the same seed gives the same draws (default 1).
    pub seed: u64,
    /// Largest tree depth (default 10: fewer than 1024 leapfrog steps a draw).
    pub max_depth: u64,
    /// Priors of law parameters (the others uniform within the fit's box; default none).
    pub priors: Vec<(LawParam, LawPrior)>,
    /// The integrator tolerance of each solve (`None`, the default: the fit's `rtol`).
    pub rtol: Option<f64>,
    /// Each chain starts at the fit's optimum moved by this many Laplace sds, drawn at random
    /// per coordinate (default 0.5), so that R̂ compares chains from different starts.
    pub start_jitter: f64,
}

impl Default for SampleSettings {
    fn default() -> Self {
        SampleSettings {
            chains: 4,
            draws: 1000,
            tune: 1000,
            seed: 1,
            max_depth: 10,
            priors: Vec::new(),
            rtol: None,
            start_jitter: 0.5,
        }
    }
}

/// Fewest kept draws a chain: the diagnostics split chains in halves of at least 5.
pub const MIN_DRAWS: usize = 10;

impl SampleSettings {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), SampleError> {
        let bad = |m: String| Err(SampleError::Settings(m));
        if self.chains == 0 {
            return bad("`chains` is 0 (expected at least 1; 4 is usual)".into());
        }
        if self.draws < MIN_DRAWS {
            return bad(format!(
                "`draws` is {} (expected at least {MIN_DRAWS} a chain; 1000 is usual)",
                self.draws
            ));
        }
        if !(1..=15).contains(&self.max_depth) {
            return bad(format!(
                "`max_depth` is {} (expected 1 to 15)",
                self.max_depth
            ));
        }
        if let Some(r) = self.rtol {
            if !(r > 0.0 && r < 1e-2) {
                return bad(format!("`rtol` is {r} (expected a tolerance in (0, 0.01))"));
            }
        }
        if !(self.start_jitter >= 0.0 && self.start_jitter.is_finite()) {
            return bad(format!(
                "`start_jitter` is {} (expected a finite number >= 0)",
                self.start_jitter
            ));
        }
        Ok(())
    }
}
