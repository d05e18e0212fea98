//! The posterior sampler (`granfit::estimate::posterior`): on a linear-Gaussian model (the
//! simulation linear in (α, γ), so the posterior is exactly the Laplace approximation's normal)
//! the draws' mean and sd agree with it within Monte-Carlo error; on a 70-bead steel recording
//! with 1 % white noise the posterior mean is within 0.5 sd of the Laplace mode and the sd
//! within ±20 % of its sd; a failing simulation mid-chain is a divergence, never a panic or a
//! NaN; a pooled posterior over two shots; and a small simulation-based calibration.

use crate::fit_support::synth;
use granfit::chain::material::Material;
use granfit::chain::simulate::{Request, SimError, SimSettings, Simulation, Simulator};
use granfit::estimate::fit::Evaluator;
use granfit::estimate::posterior::{
    sample_experiments, sample_with, LawPrior, SampleReport, SampleSettings,
};
use granfit::estimate::{FitSettings, Target};
use granfit::io::Experiment;
use granfit::{LawParam, Params};
use std::sync::Arc;

const TRUTH: Params = Params::new(1.81, -5.58);

fn settings(chains: usize, draws: usize, tune: usize) -> SampleSettings {
    SampleSettings {
        chains,
        draws,
        tune,
        ..SampleSettings::default()
    }
}

/// The simulation linear in θ about `theta0`: `F(θ) = F(θ₀) + Σ (θ_i − θ₀_i) ∂F/∂θ_i(θ₀)`.
struct Linear {
    base: Arc<Simulation>,
    theta0: Params,
}

impl Evaluator for Linear {
    fn simulate(&mut self, p: Params, req: &Request, _rtol: f64) -> Result<Simulation, SimError> {
        assert_eq!(req.times_us, self.base.times_us, "the linear model's times");
        let mut s = (*self.base).clone();
        for (k, q) in [LawParam::Alpha, LawParam::Gamma].into_iter().enumerate() {
            let d = p.value(q) - self.theta0.value(q);
            s.force += &self.base.dforce_dtheta[k] * d;
        }
        if !req.sensitivities {
            s.dforce_dtheta.clear();
        }
        Ok(s)
    }
}

/// Each parameter's (mean − Laplace mean)/MC error and sd/Laplace sd − 1 over its MC error,
/// the MC errors from the bulk ESS: sd/√ESS and 1/√(2 ESS).
fn mc_z(r: &SampleReport, i: usize) -> (f64, f64) {
    let p = &r.summary[i];
    let z_mean = (p.mean - p.laplace_mean) / (p.laplace_std / p.ess_bulk.sqrt());
    let z_sd = (p.sd / p.laplace_std - 1.0) / (0.5 / p.ess_bulk).sqrt();
    (z_mean, z_sd)
}

#[test]
fn a_linear_gaussian_posterior_is_sampled_within_monte_carlo_error() {
    let (e, _) = synth("linear", Material::steel(), 1.40, TRUTH, 0.01, 11);
    let target = Target::new(&e, &FitSettings::default().objective).unwrap();
    let mut sim = Simulator::new(&e.scene(), SimSettings::default()).unwrap();
    let base = Arc::new(sim.run(TRUTH, &target.request).unwrap());
    let make = |_e: usize| -> Result<Box<dyn Evaluator>, String> {
        Ok(Box::new(Linear {
            base: base.clone(),
            theta0: TRUTH,
        }))
    };
    let r = sample_with(
        &[&e],
        &make,
        &FitSettings::default(),
        &settings(4, 1000, 500),
        &|_| (),
    )
    .unwrap();
    assert_eq!(r.divergences(), 0);
    for i in 0..2 {
        let (zm, zs) = mc_z(&r, i);
        let p = &r.summary[i];
        // 4 MC sds: a false alarm about once in 16 000 runs.
        assert!(
            zm.abs() < 4.0 && zs.abs() < 4.0,
            "{}: z {zm:.2}, {zs:.2}: {p:?}",
            p.name
        );
        assert!(p.rhat <= 1.01 && p.ess_bulk > 1000.0, "{p:?}");
    }
}

#[test]
fn a_steel_posterior_agrees_with_its_laplace_approximation() {
    let (e, _) = synth("steel", Material::steel(), 1.40, TRUTH, 0.01, 3);
    let r = sample_experiments(
        &[&e],
        &FitSettings::default(),
        &settings(4, 300, 200),
        &|_| (),
    )
    .unwrap();
    assert_eq!(r.divergences(), 0, "{:?}", r.warnings);
    for p in &r.summary {
        assert!(
            (p.mean - p.laplace_mean).abs() < 0.5 * p.laplace_std,
            "{}: mean {} vs Laplace {} ± {}",
            p.name,
            p.mean,
            p.laplace_mean,
            p.laplace_std
        );
        assert!((p.sd / p.laplace_std - 1.0).abs() < 0.2, "{p:?}");
        assert!(p.rhat <= 1.02, "{p:?}");
        assert!(p.fit_std.is_finite() && p.fit_estimate.is_finite());
        assert_eq!(p.prior, Some(LawPrior::Uniform));
    }
    let doc = r.document();
    assert_eq!(doc["parameters"][0]["name"], "alpha");
    assert_eq!(doc["chains"], 4);
    let csv = r.draws_csv();
    assert_eq!(csv.lines().count(), 1 + 4 * 300);
    assert!(csv.starts_with("chain,draw,alpha,gamma\n"));
}

/// The simulator, failing whenever α exceeds a threshold.
struct FailsAbove {
    inner: Simulator,
    alpha: f64,
}

impl Evaluator for FailsAbove {
    fn simulate(&mut self, p: Params, req: &Request, rtol: f64) -> Result<Simulation, SimError> {
        if p.value(LawParam::Alpha) > self.alpha {
            return Err(SimError::Settings("injected failure".into()));
        }
        self.inner.simulate(p, req, rtol)
    }
}

#[test]
fn a_simulation_failing_mid_chain_is_a_divergence_not_a_nan() {
    let (e, _) = synth("flaky", Material::steel(), 1.40, TRUTH, 0.01, 5);
    let plain = sample_experiments(
        &[&e],
        &FitSettings::default(),
        &settings(1, 20, 20),
        &|_| (),
    )
    .unwrap();
    // Fail half a posterior sd above the mode: many trajectories reach it.
    let wall = plain.summary[0].laplace_mean + 0.5 * plain.summary[0].laplace_std;
    let scene = e.scene();
    let make = |_e: usize| -> Result<Box<dyn Evaluator>, String> {
        Ok(Box::new(FailsAbove {
            inner: Simulator::new(&scene, SimSettings::default()).map_err(|e| e.to_string())?,
            alpha: wall,
        }))
    };
    let r = sample_with(
        &[&e],
        &make,
        &FitSettings::default(),
        &settings(2, 100, 100),
        &|_| (),
    )
    .unwrap();
    let failed: usize = r.chains.iter().map(|c| c.counters.failed).sum();
    assert!(failed > 0, "no evaluation failed");
    assert!(
        r.warnings.iter().any(|w| w.contains("divergent")),
        "{:?}",
        r.warnings
    );
    for c in &r.chains {
        for x in &c.draws {
            assert!(x.iter().all(|v| v.is_finite()) && x[0] <= wall);
        }
    }
    assert!(r
        .summary
        .iter()
        .all(|p| p.mean.is_finite() && p.sd.is_finite()));
}

#[test]
fn a_pooled_posterior_shares_the_law_between_shots() {
    let shots: Vec<Experiment> = [1.2, 1.6]
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            synth(
                &format!("shot{k}"),
                Material::steel(),
                v,
                TRUTH,
                0.01,
                20 + k as u64,
            )
            .0
        })
        .collect();
    let refs: Vec<&Experiment> = shots.iter().collect();
    let mut fit = FitSettings::default();
    fit.parameters.fit_trigger = true;
    let r = sample_experiments(&refs, &fit, &settings(2, 200, 200), &|_| ()).unwrap();
    // α, γ and one trigger offset per shot.
    assert_eq!(
        r.summary.len(),
        4,
        "{:?}",
        r.summary.iter().map(|p| &p.name).collect::<Vec<_>>()
    );
    assert_eq!(r.fit.name, "shot0+shot1");
    for p in &r.summary {
        assert!(
            (p.mean - p.laplace_mean).abs() < 0.5 * p.laplace_std,
            "{p:?}"
        );
        assert!((p.sd / p.laplace_std - 1.0).abs() < 0.25, "{p:?}");
    }
}

/// Simulation-based calibration, small: 40 replicates of the 20-bead, 3-sensor scene of
/// `examples/sbc.rs` (which runs 100: α 87 %, γ 90 %, rank χ² p 0.80, 0.62). The 90 % intervals
/// hold the truth in 90 % ± 3 binomial sd (76–100 % of 40), and each rank histogram (5 bins of
/// 8 expected) passes χ² at p > 0.001.
#[test]
fn credible_intervals_are_calibrated_over_prior_draws() {
    use granfit::estimate::posterior::calibration::{simulation_based_calibration, SbcSettings};
    let s = SbcSettings {
        replicates: 40,
        seed: 1000,
        sample: SampleSettings {
            chains: 2,
            draws: 150,
            tune: 150,
            ..SampleSettings::default()
        },
        ..SbcSettings::default()
    };
    let r = simulation_based_calibration(&s, &|| ()).unwrap();
    let cov = r.coverage();
    let chi2 = r.rank_chi2(5);
    for p in 0..2 {
        assert!((0.76..=1.0).contains(&cov[p]), "coverage {cov:?}");
        assert!(chi2[p].1 > 0.001, "rank χ² {chi2:?}");
    }
}

fn granfit(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_granfit"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn bad_sampler_input_is_exit_2_with_a_reason() {
    let m = concat!(env!("CARGO_MANIFEST_DIR"), "/data/paper/steel-01.toml");
    let m2 = concat!(env!("CARGO_MANIFEST_DIR"), "/data/paper/steel-02.toml");
    for (args, says) in [
        (
            vec!["sample", m, "--prior", "alpah=normal(1.8,0.1)"],
            "did you mean 'alpha'",
        ),
        (
            vec!["sample", m, "--prior", "alpha=normal(1.8)"],
            "MEAN and SD",
        ),
        (vec!["sample", m, "--draws", "0"], "--draws"),
        (vec!["sample", m, m2], "--pooled"),
    ] {
        let out = granfit(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}
