//! Chains of the No-U-Turn sampler (nuts-rs, the sampler of PyMC's nutpie) on a [`Density`]:
//! each chain tunes (step size and a diagonal mass matrix on top of the Laplace whitening) for
//! `tune` iterations and then keeps `draws`, in parallel over chains (rayon). A chain's random
//! stream is seeded from the run's seed and its index, so the same seed gives the same draws
//! whatever the number of threads.

use super::density::{Counters, Density};
use nalgebra::DVector;
use nuts_rs::rand::SeedableRng;
use nuts_rs::{Chain, CpuMath, DiagNutsSettings, Settings};
use rayon::prelude::*;

/// The first step size in the whitened coordinates (NUTS' adapted step on a standard normal of
/// a few to a few tens of dimensions is 0.5–1).
const INITIAL_STEP: f64 = 0.5;

/// How many iterations, how deep, from which seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainSettings {
    /// Chains.
    pub chains: usize,
    /// Kept draws per chain.
    pub draws: usize,
    /// Tuning iterations per chain (not kept).
    pub tune: usize,
    /// Largest tree depth (a trajectory has fewer than 2^depth leapfrog steps).
    pub max_depth: u64,
    /// The run's seed.
    pub seed: u64,
}

/// What one chain kept.
#[derive(Debug, Clone, Default)]
pub struct ChainDraws {
    /// The kept draws, in x (the parameter vector), one per draw.
    pub draws: Vec<DVector<f64>>,
    /// The Hamiltonian's energy at each kept draw (for E-BFMI).
    pub energy: Vec<f64>,
    /// Tree depth of each kept draw.
    pub depth: Vec<u64>,
    /// Whether each kept draw's trajectory diverged.
    pub diverging: Vec<bool>,
    /// Kept draws whose trajectory diverged.
    pub divergences: usize,
    /// Kept draws whose tree reached the largest depth.
    pub max_depth_hits: usize,
    /// The step size after tuning.
    pub step_size: f64,
    /// The density's evaluations (gradients), tuning included.
    pub counters: Counters,
}

impl ChainDraws {
    /// The mean tree depth of the kept draws (0 without draws).
    pub fn mean_depth(&self) -> f64 {
        self.depth.iter().sum::<u64>() as f64 / self.depth.len().max(1) as f64
    }
}

/// A chain that could not run (its start, or an unrecoverable sampler error).
#[derive(Debug, thiserror::Error)]
#[error("chain {chain}: {message}")]
pub struct ChainError {
    /// The chain's index.
    pub chain: usize,
    /// What went wrong.
    pub message: String,
}

/// Runs the chains: `make(c)` builds chain c's density and start (in z); `tick(c)` is called
/// after each of its iterations (for a progress bar).
pub fn run_chains<M, T>(
    settings: &ChainSettings,
    make: M,
    tick: T,
) -> Result<Vec<ChainDraws>, ChainError>
where
    M: Fn(usize) -> Result<(Density, Vec<f64>), String> + Sync,
    T: Fn(usize) + Sync,
{
    (0..settings.chains)
        .into_par_iter()
        .map(|c| run_chain(settings, c, &make, &tick))
        .collect()
}

fn run_chain<M, T>(
    s: &ChainSettings,
    c: usize,
    make: &M,
    tick: &T,
) -> Result<ChainDraws, ChainError>
where
    M: Fn(usize) -> Result<(Density, Vec<f64>), String> + Sync,
    T: Fn(usize) + Sync,
{
    let fail = |message: String| ChainError { chain: c, message };
    let (density, start) = make(c).map_err(fail)?;
    let coords = density.coords.clone();
    let counters = density.counters.clone();
    let mut nuts = DiagNutsSettings {
        num_tune: s.tune as u64,
        num_draws: s.draws as u64,
        maxdepth: s.max_depth,
        num_chains: s.chains,
        seed: s.seed,
        ..DiagNutsSettings::default()
    };
    nuts.store_divergences = false;
    // The coordinates are whitened: a standard normal's step, not nuts-rs' generic 0.1.
    nuts.adapt_options.step_size_settings.initial_step = INITIAL_STEP;
    let mut rng = nuts_rs::rand::rngs::ChaCha8Rng::seed_from_u64(chain_seed(s.seed, c));
    let mut chain = nuts.new_chain(c as u64, CpuMath::new(density), &mut rng);
    chain
        .set_position(&start)
        .map_err(|e| fail(format!("cannot start at the fit's optimum: {e}")))?;
    let mut out = ChainDraws {
        draws: Vec::with_capacity(s.draws),
        ..ChainDraws::default()
    };
    for _ in 0..s.tune + s.draws {
        let (z, _, stats, progress) = chain
            .expanded_draw()
            .map_err(|e| fail(format!("the sampler stopped: {e}")))?;
        tick(c);
        if progress.tuning {
            continue;
        }
        out.step_size = progress.step_size;
        out.draws.push(coords.map(&z).x);
        out.energy.push(stats.point.energy);
        out.depth.push(stats.depth);
        out.divergences += usize::from(progress.diverging);
        out.diverging.push(progress.diverging);
        out.max_depth_hits += usize::from(stats.maxdepth_reached);
    }
    out.counters = counters.lock().unwrap_or_else(|p| p.into_inner()).clone();
    Ok(out)
}

/// Chain c's seed: the run's seed and c mixed (SplitMix64), so chains are independent streams.
fn chain_seed(seed: u64, c: usize) -> u64 {
    let mut z = seed ^ (c as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
