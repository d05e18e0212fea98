//! One posterior run ([`sample_experiments`]): the D + Δ fit, the sample likelihood's targets,
//! the Laplace approximation of the posterior (its mode by Gauss–Newton from the fit, its
//! covariance the inverse of `JᵀJ` plus the priors' curvature there), the sampler's
//! coordinates, the chains, and their summary and diagnostics ([`SampleReport`]).

use super::chains::{run_chains, ChainDraws, ChainError, ChainSettings};
use super::density::{Counters, Density};
use super::diagnostics::{
    e_bfmi, ess_bulk, ess_tail, quantile, rhat, ESS_MIN_PER_CHAIN, E_BFMI_MIN, RHAT_MAX,
};
use super::prior::{LawPrior, PriorError};
use super::transform::Coordinates;
use super::SampleSettings;
use crate::chain::law::LawParam;
use crate::chain::scene::Scene;
use crate::chain::simulate::{SimSettings, Simulator};
use crate::estimate::fit::{
    fit_members, Evaluator, FitError, FitProblem, FitReport, FitSettings, Member,
};
use crate::estimate::objective::{ObjectiveError, Target};
use crate::estimate::parameters::{ParameterKind, ParameterLayout};
use crate::io::Experiment;
use crate::signal::stats::mean_std;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Why a posterior could not be sampled.
#[derive(Debug, thiserror::Error)]
pub enum SampleError {
    /// The settings are invalid.
    #[error("invalid sampler settings: {0}")]
    Settings(String),
    /// A prior does not parse or names no fitted parameter.
    #[error(transparent)]
    Prior(#[from] PriorError),
    /// The fit the sampler starts from failed (or its settings are invalid).
    #[error(transparent)]
    Fit(#[from] FitError),
    /// A target could not be built or put in the sample likelihood.
    #[error(transparent)]
    Objective(#[from] ObjectiveError),
    /// The Laplace approximation failed (a singular Hessian, or a failed solve at the mode).
    #[error("the Laplace approximation: {0}")]
    Laplace(String),
    /// A chain could not run.
    #[error(transparent)]
    Chain(#[from] ChainError),
    /// The posterior-predictive solves failed ([`super::predictive::predictive_bands`]).
    #[error("the posterior predictive: {0}")]
    Predictive(String),
}

/// One parameter's posterior summary beside the Laplace approximation and the fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ParameterSummary {
    /// The parameter's name (as the fit's JSON names it).
    pub name: String,
    /// Posterior mean.
    pub mean: f64,
    /// Posterior sd.
    pub sd: f64,
    /// 5 % quantile.
    pub q05: f64,
    /// Median.
    pub q50: f64,
    /// 95 % quantile.
    pub q95: f64,
    /// Rank-normalised split R̂.
    pub rhat: f64,
    /// Bulk effective sample size.
    pub ess_bulk: f64,
    /// Tail effective sample size.
    pub ess_tail: f64,
    /// The posterior's mode (the Laplace approximation's mean).
    pub laplace_mean: f64,
    /// The Laplace approximation's sd (inverse Hessian of −log posterior at the mode).
    pub laplace_std: f64,
    /// The D + Δ fit's estimate.
    pub fit_estimate: f64,
    /// The D + Δ fit's sd (its sandwich; NaN without one).
    pub fit_std: f64,
    /// The prior (law parameters; the nuisances' are the manifest's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prior: Option<LawPrior>,
}

/// A sampled posterior (see the module docs).
#[derive(Debug, Clone)]
pub struct SampleReport {
    /// The D + Δ fit it started from.
    pub fit: FitReport,
    /// The parameters sampled, in the fit's order.
    pub parameters: ParameterLayout,
    /// Each experiment's target in the sample likelihood.
    pub targets: Vec<Target>,
    /// Per parameter: its summary.
    pub summary: Vec<ParameterSummary>,
    /// Per chain: its draws and statistics.
    pub chains: Vec<ChainDraws>,
    /// The Laplace approximation's mode and covariance.
    pub laplace: (DVector<f64>, DMatrix<f64>),
    /// Per chain: E-BFMI.
    pub e_bfmi: Vec<f64>,
    /// A line per diagnostic that fails its usual threshold.
    pub warnings: Vec<String>,
    /// What was asked.
    pub settings: SampleSettings,
    /// The integrator tolerance of every density evaluation.
    pub rtol: f64,
    /// Wall time (s), fit included.
    pub seconds: f64,
}

impl SampleReport {
    /// Kept draws that diverged, over all chains.
    pub fn divergences(&self) -> usize {
        self.chains.iter().map(|c| c.divergences).sum()
    }

    /// Parameter `i`'s draws, a vector per chain.
    pub fn parameter_draws(&self, i: usize) -> Vec<Vec<f64>> {
        self.chains
            .iter()
            .map(|c| c.draws.iter().map(|x| x[i]).collect())
            .collect()
    }

    /// Density evaluations (each one forward + sensitivity solve per shot), over all chains.
    pub fn evaluations(&self) -> usize {
        self.chains.iter().map(|c| c.counters.evaluations).sum()
    }
}

/// Samples the posterior of the law's parameters (and every fitted nuisance) shared by `exps`
/// (one experiment, or a pooled campaign): see the module docs. `tick(c)` is called after each
/// of chain c's iterations.
pub fn sample_experiments(
    exps: &[&Experiment],
    fit_settings: &FitSettings,
    settings: &SampleSettings,
    tick: &(dyn Fn(usize) + Sync),
) -> Result<SampleReport, SampleError> {
    let scenes: Vec<_> = exps.iter().map(|e| e.scene()).collect();
    let make = simulators(&scenes);
    sample_with(exps, &make, fit_settings, settings, tick)
}

/// An evaluator factory of the simulators of `scenes` (one per experiment).
pub(super) fn simulators(
    scenes: &[Scene],
) -> impl Fn(usize) -> Result<Box<dyn Evaluator>, String> + Sync + '_ {
    |e| {
        let sim = Simulator::new(&scenes[e], SimSettings::default()).map_err(|e| e.to_string())?;
        Ok(Box::new(sim) as Box<dyn Evaluator>)
    }
}

/// One member per target, each with the evaluator `make` builds for it.
pub(super) fn members_of(targets: &[Target], make: &MakeEvaluator) -> Result<Vec<Member>, String> {
    targets
        .iter()
        .enumerate()
        .map(|(e, t)| {
            Ok(Member {
                target: t.clone(),
                evaluator: make(e)?,
            })
        })
        .collect()
}

/// What simulates experiment e's scene (a fresh one per call: each chain has its own).
pub type MakeEvaluator<'a> = dyn Fn(usize) -> Result<Box<dyn Evaluator>, String> + Sync + 'a;

/// [`sample_experiments`] with the evaluators `make` builds (the simulator, or a stand-in in
/// tests).
pub fn sample_with(
    exps: &[&Experiment],
    make: &MakeEvaluator,
    fit_settings: &FitSettings,
    settings: &SampleSettings,
    tick: &(dyn Fn(usize) + Sync),
) -> Result<SampleReport, SampleError> {
    let started = Instant::now();
    settings.validate()?;
    let mut targets = Vec::with_capacity(exps.len());
    let mut members = Vec::with_capacity(exps.len());
    for (e, exp) in exps.iter().enumerate() {
        let target = Target::new(exp, &fit_settings.objective)?;
        members.push(Member {
            target: target.clone(),
            evaluator: make(e).map_err(|m| SampleError::Fit(FitError::Solver(m)))?,
        });
        targets.push(target);
    }
    let names: Vec<&str> = exps.iter().map(|e| e.name.as_str()).collect();
    let material = exps
        .first()
        .map(|e| e.chain.material.name.clone())
        .unwrap_or_default();
    let fit = fit_members(names.join("+"), material, members, fit_settings, started)?;
    let layout = fit.parameters.clone();
    let law_priors = law_prior_entries(&layout, &settings.priors)?;
    for (t, noise) in targets.iter_mut().zip(&fit.noise) {
        t.use_sample_likelihood(noise)?;
    }
    let rtol = settings.rtol.unwrap_or(fit_settings.solver.rtol);
    let make_problem = || -> Result<FitProblem, String> {
        Ok(FitProblem::new(members_of(&targets, make)?, layout.clone())
            .with_structure(fit_settings.solver.structure))
    };
    let problem = make_problem().map_err(SampleError::Laplace)?;
    let (mode, cov) = laplace(&problem, &fit.x, &law_priors, rtol)?;
    drop(problem);
    let bounds: Vec<(f64, f64)> = layout.iter().map(|p| p.bounds).collect();
    let coords = Coordinates::new(&mode, &cov, &bounds);
    let chain_settings = ChainSettings {
        chains: settings.chains,
        draws: settings.draws,
        tune: settings.tune,
        max_depth: settings.max_depth,
        seed: settings.seed,
    };
    let start = coords.z_of(&layout.clip(&fit.x));
    let make = |c: usize| -> Result<(Density, Vec<f64>), String> {
        let density = Density {
            problem: make_problem()?,
            coords: coords.clone(),
            law_priors: law_priors.clone(),
            rtol,
            counters: Arc::new(Mutex::new(Counters::default())),
        };
        // Each chain starts at the fit's optimum, moved by `start_jitter` Laplace sds.
        let mut rng = rand::rngs::StdRng::seed_from_u64(settings.seed.wrapping_add(c as u64));
        let z = start
            .iter()
            .map(|z| z + settings.start_jitter * rng.sample::<f64, _>(StandardNormal))
            .collect();
        Ok((density, z))
    };
    let chains = run_chains(&chain_settings, make, tick)?;
    let e_bfmi: Vec<f64> = chains.iter().map(|c| e_bfmi(&c.energy)).collect();
    let mut report = SampleReport {
        summary: Vec::new(),
        parameters: layout,
        targets,
        chains,
        laplace: (mode, cov),
        e_bfmi,
        warnings: Vec::new(),
        settings: settings.clone(),
        rtol,
        seconds: 0.0,
        fit,
    };
    report.summary = summarise(&report, &law_priors);
    report.warnings = warnings(&report);
    report.seconds = started.elapsed().as_secs_f64();
    Ok(report)
}

/// `(parameter index, prior)` of each stated law prior (a prior on a held parameter is an error).
fn law_prior_entries(
    layout: &ParameterLayout,
    priors: &[(LawParam, LawPrior)],
) -> Result<Vec<(usize, LawPrior)>, SampleError> {
    priors
        .iter()
        .map(|&(p, prior)| {
            layout
                .index_of(ParameterKind::Law(p))
                .map(|i| (i, prior))
                .ok_or_else(|| {
                    SampleError::Settings(format!(
                        "a prior on `{}`, which the fit holds (not a fitted parameter)",
                        p.name()
                    ))
                })
        })
        .collect()
}

/// Largest Gauss–Newton iterations of the Laplace mode.
const LAPLACE_ITERATIONS: usize = 30;

/// The mode of the posterior (Gauss–Newton on `½‖r‖² − Σ log p(θ_i)` from `x0`, each step
/// clipped to the bounds and halved while it does not descend) and the inverse of its
/// Gauss–Newton Hessian there.
fn laplace(
    problem: &FitProblem,
    x0: &DVector<f64>,
    priors: &[(usize, LawPrior)],
    rtol: f64,
) -> Result<(DVector<f64>, DMatrix<f64>), SampleError> {
    let layout = problem.layout();
    let objective = |x: &DVector<f64>| -> Result<(f64, DVector<f64>, DMatrix<f64>), String> {
        let p = problem.point(x, rtol).map_err(|e| e.to_string())?;
        let mut cost = p.cost;
        let mut g = p.gradient();
        let mut h = p.normal().to_dense();
        for &(i, prior) in priors {
            let (l, d) = prior.log_density(x[i]);
            cost -= l;
            g[i] -= d;
            h[(i, i)] += prior.curvature();
        }
        Ok((cost, g, h))
    };
    let mut x = layout.clip(x0);
    let (mut cost, mut g, mut h) = objective(&x).map_err(SampleError::Laplace)?;
    for _ in 0..LAPLACE_ITERATIONS {
        let Some(step) = h.clone().cholesky().map(|c| c.solve(&g)) else {
            return Err(SampleError::Laplace(
                "the Hessian is singular (a parameter the data do not determine)".into(),
            ));
        };
        let mut t = 1.0;
        let mut moved = false;
        for _ in 0..12 {
            let trial = layout.clip(&(&x - &step * t));
            if let Ok((c, tg, th)) = objective(&trial) {
                if c <= cost {
                    moved = (&trial - &x)
                        .iter()
                        .zip(h.diagonal().iter())
                        .any(|(d, hh)| {
                            // A step above 1e-6 of a Laplace sd.
                            d.abs() * hh.sqrt() > 1e-6
                        });
                    (x, cost, g, h) = (trial, c, tg, th);
                    break;
                }
            }
            t *= 0.5;
        }
        if !moved {
            break;
        }
    }
    let cov = h
        .clone()
        .cholesky()
        .map(|c| c.inverse())
        .ok_or_else(|| SampleError::Laplace("the Hessian at the mode is singular".into()))?;
    Ok((x, cov))
}

/// Every parameter's summary.
fn summarise(r: &SampleReport, priors: &[(usize, LawPrior)]) -> Vec<ParameterSummary> {
    let fit_std = r.fit.uncertainty.as_ref().map(|u| u.full_std.clone());
    (0..r.parameters.len())
        .map(|i| {
            let chains = r.parameter_draws(i);
            let all = chains.concat();
            let (mean, sd) = mean_std(all.iter().copied());
            let prior = match r.parameters[i].kind {
                ParameterKind::Law(_) => Some(
                    priors
                        .iter()
                        .find(|(j, _)| *j == i)
                        .map_or(LawPrior::Uniform, |(_, p)| *p),
                ),
                _ => None,
            };
            ParameterSummary {
                name: r.parameters[i].name.clone(),
                mean,
                sd,
                q05: quantile(&all, 0.05),
                q50: quantile(&all, 0.5),
                q95: quantile(&all, 0.95),
                rhat: rhat(&chains),
                ess_bulk: ess_bulk(&chains),
                ess_tail: ess_tail(&chains),
                laplace_mean: r.laplace.0[i],
                laplace_std: r.laplace.1[(i, i)].sqrt(),
                fit_estimate: r.fit.x[i],
                fit_std: fit_std.as_ref().map_or(f64::NAN, |s| s[i]),
                prior,
            }
        })
        .collect()
}

/// A line per diagnostic that fails its usual threshold.
fn warnings(r: &SampleReport) -> Vec<String> {
    let mut w = Vec::new();
    let chains = r.chains.len();
    let min_ess = ESS_MIN_PER_CHAIN * chains as f64;
    for p in &r.summary {
        if chains > 1 && (p.rhat > RHAT_MAX || p.rhat.is_nan()) {
            w.push(format!(
                "R̂ of {} is {:.3} (above {RHAT_MAX}): the chains disagree; run longer (--draws, --tune)",
                p.name, p.rhat
            ));
        }
        for (what, ess) in [("bulk", p.ess_bulk), ("tail", p.ess_tail)] {
            if ess < min_ess || ess.is_nan() {
                w.push(format!(
                    "{what} ESS of {} is {ess:.0} (below {min_ess:.0}, {ESS_MIN_PER_CHAIN} per chain): \
                     its {} are uncertain; run longer",
                    p.name,
                    if what == "bulk" { "mean and sd" } else { "5 % and 95 % quantiles" }
                ));
            }
        }
    }
    let div = r.divergences();
    if div > 0 {
        let failed: usize = r.chains.iter().map(|c| c.counters.failed).sum();
        w.push(format!(
            "{div} divergent transitions after tuning ({failed} failed density evaluations): the \
             draws may miss part of the posterior"
        ));
    }
    let deep: usize = r.chains.iter().map(|c| c.max_depth_hits).sum();
    if deep > 0 {
        w.push(format!(
            "{deep} draws reached the largest tree depth {} (--max-depth): the sampler is \
             inefficient there",
            r.settings.max_depth
        ));
    }
    for (c, e) in r.e_bfmi.iter().enumerate() {
        if *e < E_BFMI_MIN {
            w.push(format!(
                "E-BFMI of chain {c} is {e:.2} (below {E_BFMI_MIN}): the energy is poorly explored"
            ));
        }
    }
    w
}
