//! Simulation-based calibration of the sampler (Talts, Betancourt, Simpson, Vehtari & Gelman
//! 2018): for each replicate the law's parameters are drawn from their priors, a recording is
//! synthesised at them (`crate::io::synth`: the model, then white noise), its posterior is
//! sampled with the same priors, and the truth's rank among (thinned) draws is kept. If the
//! sampler and the likelihood are right, every rank is uniform and each central 90 % credible
//! interval holds the truth in 90 % of the replicates ([`SbcResult`]: coverage and a χ² test of
//! the rank histogram).

use super::diagnostics::{normal_cdf, quantile};
use super::prior::LawPrior;
use super::run::{sample_experiments, SampleError};
use super::SampleSettings;
use crate::chain::law::{LawParam, Params};
use crate::chain::material::Material;
use crate::estimate::fit::FitSettings;
use crate::io::synth::{synthesize, SynthSettings, SynthSpec};
use crate::io::ChainSpec;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rayon::prelude::*;

/// What a calibration runs.
#[derive(Debug, Clone)]
pub struct SbcSettings {
    /// Replicates (default 100).
    pub replicates: usize,
    /// Beads of the chain (default 20).
    pub beads: usize,
    /// Sensor beads (default 5, 10, 15).
    pub sensors: Vec<usize>,
    /// Impact velocity (m/s; default 1.4).
    pub velocity_m_s: f64,
    /// White noise sd as a fraction of the largest clean peak (default 0.01).
    pub noise_frac: f64,
    /// The priors of α and γ the truths are drawn from and the posterior uses (default
    /// normal(1.8, 0.1) and normal(−5, 0.5)).
    pub alpha_prior: (f64, f64),
    /// See `alpha_prior`.
    pub gamma_prior: (f64, f64),
    /// The sampler's settings (its priors are replaced by the two above).
    pub sample: SampleSettings,
    /// Draws the rank is taken among (thinned evenly from all chains; default 99, so ranks
    /// 0…99).
    pub rank_draws: usize,
    /// The first replicate's seed (default 1).
    pub seed: u64,
}

impl Default for SbcSettings {
    fn default() -> Self {
        SbcSettings {
            replicates: 100,
            beads: 20,
            sensors: vec![5, 10, 15],
            velocity_m_s: 1.4,
            noise_frac: 0.01,
            alpha_prior: (1.8, 0.1),
            gamma_prior: (-5.0, 0.5),
            sample: SampleSettings {
                chains: 2,
                draws: 300,
                tune: 300,
                ..SampleSettings::default()
            },
            rank_draws: 99,
            seed: 1,
        }
    }
}

/// One replicate: the truth, its rank among the thinned draws, and whether each central 90 %
/// interval held it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SbcReplicate {
    /// (α, γ) drawn from the priors.
    pub truth: [f64; 2],
    /// Ranks of α and γ among `rank_draws` draws (0…rank_draws).
    pub rank: [usize; 2],
    /// Whether [q05, q95] of all draws held the truth.
    pub covered: [bool; 2],
    /// Divergences after tuning.
    pub divergences: usize,
}

/// A calibration's replicates.
#[derive(Debug, Clone)]
pub struct SbcResult {
    /// Every replicate.
    pub replicates: Vec<SbcReplicate>,
    /// Draws each rank is among.
    pub rank_draws: usize,
}

impl SbcResult {
    /// The share of replicates whose 90 % interval held the truth, for α and γ.
    pub fn coverage(&self) -> [f64; 2] {
        let n = self.replicates.len() as f64;
        [0, 1].map(|p| self.replicates.iter().filter(|r| r.covered[p]).count() as f64 / n)
    }

    /// The χ² statistic and p-value (Wilson–Hilferty) of each parameter's rank histogram in
    /// `bins` equal bins against the uniform.
    pub fn rank_chi2(&self, bins: usize) -> [(f64, f64); 2] {
        let n = self.replicates.len() as f64;
        let width = (self.rank_draws + 1) as f64 / bins as f64;
        [0, 1].map(|p| {
            let mut counts = vec![0.0; bins];
            for r in &self.replicates {
                let b = ((r.rank[p] as f64 / width) as usize).min(bins - 1);
                counts[b] += 1.0;
            }
            let e = n / bins as f64;
            let x2: f64 = counts.iter().map(|c| (c - e).powi(2) / e).sum();
            (x2, chi2_upper_tail(x2, (bins - 1) as f64))
        })
    }
}

/// `P(χ²_k > x)` by the Wilson–Hilferty cube-root normal approximation (absolute error below
/// 0.01 for k ≥ 3 at the p-values a test reads).
pub fn chi2_upper_tail(x: f64, k: f64) -> f64 {
    let v = 2.0 / (9.0 * k);
    let z = ((x / k).cbrt() - (1.0 - v)) / v.sqrt();
    1.0 - normal_cdf(z)
}

/// Runs the calibration (replicates in parallel; `tick()` after each).
pub fn simulation_based_calibration(
    s: &SbcSettings,
    tick: &(dyn Fn() + Sync),
) -> Result<SbcResult, SampleError> {
    let replicates = (0..s.replicates)
        .into_par_iter()
        .map(|i| {
            let r = replicate(s, s.seed + i as u64);
            tick();
            r
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(SbcResult {
        replicates,
        rank_draws: s.rank_draws,
    })
}

fn replicate(s: &SbcSettings, seed: u64) -> Result<SbcReplicate, SampleError> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut draw = |(m, sd): (f64, f64)| m + sd * rng.sample::<f64, _>(StandardNormal);
    let truth = [draw(s.alpha_prior), draw(s.gamma_prior)];
    let spec = SynthSpec {
        name: format!("sbc-{seed}"),
        chain: ChainSpec::new(Material::steel(), s.beads, s.velocity_m_s),
        sensors: s.sensors.clone(),
    };
    let synth = SynthSettings {
        noise_frac: s.noise_frac,
        resolution_n: 0.0,
        seed,
        ..SynthSettings::default()
    };
    let (exp, _) = synthesize(&spec, Params::new(truth[0], truth[1]), &synth)
        .map_err(|e| SampleError::Settings(format!("synthesis: {e}")))?;
    let normal = |(mean, sd): (f64, f64)| LawPrior::Normal { mean, sd };
    let settings = SampleSettings {
        priors: vec![
            (LawParam::Alpha, normal(s.alpha_prior)),
            (LawParam::Gamma, normal(s.gamma_prior)),
        ],
        seed,
        ..s.sample.clone()
    };
    let r = sample_experiments(&[&exp], &FitSettings::default(), &settings, &|_| ())?;
    let mut rank = [0; 2];
    let mut covered = [false; 2];
    for p in 0..2 {
        let all = r.parameter_draws(p).concat();
        let step = all.len() as f64 / s.rank_draws as f64;
        rank[p] = (0..s.rank_draws)
            .filter(|&k| all[(k as f64 * step) as usize] < truth[p])
            .count();
        covered[p] = (quantile(&all, 0.05)..=quantile(&all, 0.95)).contains(&truth[p]);
    }
    Ok(SbcReplicate {
        truth,
        rank,
        covered,
        divergences: r.divergences(),
    })
}
