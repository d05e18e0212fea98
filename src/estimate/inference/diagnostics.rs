//! What a fit says beyond (α̂, γ̂): the nuisances' estimates by experiment, the uncertainty
//! budget of α̂ and γ̂, and whether the model explains the recording (goodness of fit;
//! `docs/model.md` §8 and §10).
//!
//! # Budget
//! For α and for γ ([`Budget`]): `statistical`, the sandwich standard error with every nuisance
//! held at its estimate (the Jacobian's (α, γ) columns only, [`super::uncertainty::sandwich_subset`]);
//! per nuisance group (velocity, gains, rc, trigger) the growth of the error when that group is
//! estimated too, `sqrt(max(0, var(α | (α, γ) + group) − var_stat(α)))`; `total`, the full
//! sandwich's error (all parameters, priors included: the groups' growths need not add up to
//! it in quadrature when groups are correlated); `numerical`, how far α̂ moves when the optimum
//! is re-solved at a 10× tighter integrator tolerance (one Gauss–Newton step from it at
//! `final_rtol / 10`; [`UncertaintySettings::numerical_budget`]). For a law with one parameter
//! both lines are that parameter's.
//!
//! # Goodness of fit
//! Per sensor ([`SensorFit`]): the residual RMS in N (recording − model reading, over the
//! window), the noise sd σ_n of [`crate::signal::noise`] (from the pre-pulse samples), their
//! ratio, the residuals' lag-1 autocorrelation beside the noise's own ρ_n; a reduced χ²
//! `Σ (e/σ_n)² / (n − p)` over all windows. If the model explains the recording the ratio is 1
//! within the sampling error of two sd estimates: a sample sd of n AR(1) samples has relative
//! sd ≈ `sqrt(1/(2 n_eff))`, `n_eff = n (1 − ρ²)/(1 + ρ²)`; so the threshold is
//!
//! ```text
//! RMS/σ  >  1 + 4 · sqrt( 1/(2 n_eff,window) + 1/(2 n_eff,noise) )      (GOF_SIGMAS = 4)
//! ```
//!
//! (≈ 1.25 for white noise on a steel window and 200 pre-pulse samples, ≈ 1.5 for ρ = 0.8).
//! The verdict is "the model explains the recording" or "the model does not explain sensor(s)
//! …: RMS up to k× the noise". When a sensor's noise could only be estimated from the residuals
//! themselves (too few pre-pulse samples) its ratio is 1 by construction and it is not judged;
//! the verdict says so.

use super::uncertainty::{sandwich_subset, Block, UncertaintySettings};
use crate::estimate::arrow::ArrowJacobian;
use crate::estimate::objective::{Evaluation, Target};
use crate::estimate::parameters::{Estimate, NuisanceGroup, ParameterKind, ParameterLayout};
use crate::signal::noise::{NoiseEstimate, NoiseSource};
use nalgebra::DVector;
use serde::Serialize;

/// Standard deviations of the sampling error the goodness-of-fit threshold allows.
pub const GOF_SIGMAS: f64 = 4.0;

/// One experiment's nuisances as fitted (or held: `std` is `None` for a fixed value).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct NuisanceEstimates {
    /// The impact velocity (m/s).
    pub velocity_m_s: Estimate,
    /// Per fitted sensor: its bead and gain.
    pub gains: Vec<(usize, Estimate)>,
    /// The RC time constant (µs), when the reading has one.
    pub rc_us: Option<Estimate>,
}

/// The budget of one parameter's standard error (see the module docs). `None`: not computed
/// (a group the fit does not have, or a singular sub-problem).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize, Default)]
pub struct BudgetLine {
    /// The sandwich standard error with every nuisance held at its estimate.
    pub statistical: Option<f64>,
    /// The growth of the error when the impact velocities are estimated too.
    pub velocity: Option<f64>,
    /// The growth when the sensor gains are estimated too.
    pub gains: Option<f64>,
    /// The growth when the RC constants are estimated too.
    pub rc: Option<f64>,
    /// The growth when the trigger offsets are estimated too.
    pub trigger: Option<f64>,
    /// How far the estimate moves when re-solved at a 10× tighter integrator tolerance.
    pub numerical: Option<f64>,
    /// The full sandwich's standard error (every parameter, priors included).
    pub total: Option<f64>,
}

/// The uncertainty budget of α̂ and γ̂ (in the parameters' units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Budget {
    /// The budget of the first fitted law parameter (α̂ for the paper's law).
    pub alpha: BudgetLine,
    /// The budget of the second (γ̂ for the paper's law; the first again for a one-parameter
    /// law).
    pub gamma: BudgetLine,
}

/// How well one sensor's recording is explained.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct SensorFit {
    /// The experiment (its index in the fit).
    pub experiment: usize,
    /// The sensor bead.
    pub bead: usize,
    /// Residual RMS over the window (N).
    pub rms_n: f64,
    /// The noise sd σ_n (N).
    pub noise_n: f64,
    /// Where σ_n was estimated (pre-pulse samples, or the fit's residuals).
    pub noise_source: NoiseSource,
    /// `rms_n / noise_n`.
    pub ratio: f64,
    /// The ratio above which the sensor is not explained (see the module docs).
    pub threshold: f64,
    /// Lag-1 autocorrelation of the residuals over the window.
    pub autocorrelation: f64,
    /// Lag-1 autocorrelation ρ_n of the noise.
    pub noise_autocorrelation: f64,
}

/// The goodness of fit (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct GoodnessOfFit {
    /// Every sensor of every experiment.
    pub sensors: Vec<SensorFit>,
    /// `Σ (e/σ_n)² / (n − p)` over all windows (n samples, p fitted parameters).
    pub reduced_chi2: f64,
    /// The verdict in words (see the module docs).
    pub verdict: String,
    /// Whether every judged sensor is explained (its ratio at most its threshold).
    pub explains: bool,
}

/// Each experiment's nuisances at `x` with standard errors `std` (by entry).
pub fn nuisance_estimates(
    layout: &ParameterLayout,
    targets: &[Target],
    x: &DVector<f64>,
    std: Option<&[f64]>,
) -> Vec<NuisanceEstimates> {
    let est = |i: usize| Estimate {
        value: x[i],
        std: std.map(|s| s[i]),
        bound: layout[i].bound_side(x[i]),
    };
    let fixed = |v: f64| Estimate {
        value: v,
        std: None,
        bound: None,
    };
    targets
        .iter()
        .enumerate()
        .map(|(e, t)| {
            let m = layout.member(e);
            let reading = layout.reading(e, x);
            NuisanceEstimates {
                velocity_m_s: match m.velocity {
                    Some(i) => est(i),
                    None => fixed(t.stated.velocity_m_s),
                },
                gains: t
                    .sensors
                    .iter()
                    .enumerate()
                    .map(|(n, s)| {
                        let g = match m.gains.get(n).and_then(|v| v.parameter()) {
                            Some(i) => est(i),
                            None => fixed(reading.gain(n)),
                        };
                        (s.bead, g)
                    })
                    .collect(),
                rc_us: m.rc.map(|r| match r.parameter() {
                    Some(i) => est(i),
                    None => fixed(r.at(x)),
                }),
            }
        })
        .collect()
}

/// The budget of α̂ and γ̂ (see the module docs): `numerical` the moves of (α̂, γ̂) at the
/// tighter tolerance, `total` the full standard errors.
pub fn budget(
    layout: &ParameterLayout,
    jacobian: &ArrowJacobian,
    blocks: &[Vec<Block>],
    settings: &UncertaintySettings,
    numerical: Option<[f64; 2]>,
    total: Option<[f64; 2]>,
) -> Budget {
    // The first two law parameters (one, twice, for a one-parameter law).
    let [a, g] = layout.pair();
    let law_cols: Vec<usize> = if a == g { vec![a] } else { vec![a, g] };
    let pick = [0, law_cols.len() - 1];
    let sd_with = |extra: &[usize]| -> Option<[f64; 2]> {
        let mut cols = law_cols.clone();
        cols.extend_from_slice(extra);
        sandwich_subset(jacobian, blocks, settings, &cols, pick)
    };
    let stat = sd_with(&[]);
    let growth = |group: NuisanceGroup| -> Option<[f64; 2]> {
        let idx = layout.group(group);
        if idx.is_empty() {
            return None;
        }
        let (s, w) = (stat?, sd_with(&idx)?);
        Some([0, 1].map(|k| (w[k].powi(2) - s[k].powi(2)).max(0.0).sqrt()))
    };
    let (v, gn, rc, tr) = (
        growth(NuisanceGroup::Velocity),
        growth(NuisanceGroup::Gains),
        growth(NuisanceGroup::Rc),
        growth(NuisanceGroup::Trigger),
    );
    let line = |k: usize| BudgetLine {
        statistical: stat.map(|s| s[k]),
        velocity: v.map(|s| s[k]),
        gains: gn.map(|s| s[k]),
        rc: rc.map(|s| s[k]),
        trigger: tr.map(|s| s[k]),
        numerical: numerical.map(|s| s[k]),
        total: total.map(|s| s[k]),
    };
    Budget {
        alpha: line(0),
        gamma: line(1),
    }
}

/// Lag-1 autocorrelation of `e` about zero (0 for an empty or zero series).
fn lag1(e: &[f64]) -> f64 {
    let den: f64 = e.iter().map(|v| v * v).sum();
    if den > 0.0 {
        e.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / den
    } else {
        0.0
    }
}

/// Effective samples of a variance estimate from n AR(1) samples: `n (1 − ρ²)/(1 + ρ²)`.
fn variance_samples(n: usize, rho: f64) -> f64 {
    let r2 = rho.clamp(0.0, 0.97).powi(2);
    (n as f64 * (1.0 - r2) / (1.0 + r2)).max(1.0)
}

/// The goodness of fit of the members' evaluations `evals` (their targets `targets`), with
/// the noise `noise[e][n]` of each sensor and `n_params` fitted parameters.
pub fn goodness_of_fit(
    targets: &[Target],
    evals: &[&Evaluation],
    noise: &[Vec<NoiseEstimate>],
    n_params: usize,
) -> GoodnessOfFit {
    let mut sensors = Vec::new();
    let (mut chi2, mut n_total) = (0.0, 0usize);
    for (e, (t, ev)) in targets.iter().zip(evals).enumerate() {
        for (n, (s, model)) in t.sensors.iter().zip(&ev.readings).enumerate() {
            let res: Vec<f64> = s.force.iter().zip(model).map(|(y, f)| y - f).collect();
            let k = res.len();
            let rms = (res.iter().map(|v| v * v).sum::<f64>() / k as f64).sqrt();
            let nz = noise[e][n];
            let sd = nz.sd_n;
            let allowed = 1.0 / (2.0 * variance_samples(k, nz.rho))
                + if nz.source == NoiseSource::Residuals {
                    0.0
                } else {
                    1.0 / (2.0 * variance_samples(nz.samples, nz.rho))
                };
            chi2 += res.iter().map(|v| (v / sd).powi(2)).sum::<f64>();
            n_total += k;
            sensors.push(SensorFit {
                experiment: e,
                bead: s.bead,
                rms_n: rms,
                noise_n: sd,
                noise_source: nz.source,
                ratio: rms / sd,
                threshold: 1.0 + GOF_SIGMAS * allowed.sqrt(),
                autocorrelation: lag1(&res),
                noise_autocorrelation: nz.rho,
            });
        }
    }
    let reduced_chi2 = chi2 / (n_total as f64 - n_params as f64).max(1.0);
    let judged: Vec<&SensorFit> = sensors
        .iter()
        .filter(|s| s.noise_source != NoiseSource::Residuals)
        .collect();
    let bad: Vec<&SensorFit> = judged
        .iter()
        .copied()
        .filter(|s| s.ratio.is_nan() || s.ratio > s.threshold)
        .collect();
    let many = targets.len() > 1;
    let name = |s: &SensorFit| {
        if many {
            format!("{}:bead_{}", targets[s.experiment].name, s.bead)
        } else {
            format!("bead_{}", s.bead)
        }
    };
    let explains = bad.is_empty();
    let mut verdict = if explains {
        "the model explains the recording".to_string()
    } else {
        let worst = bad.iter().map(|s| s.ratio).fold(0.0, f64::max);
        format!(
            "the model does not explain sensor(s) {}: RMS up to {worst:.2}× the noise",
            bad.iter().map(|s| name(s)).collect::<Vec<_>>().join(", ")
        )
    };
    if judged.len() < sensors.len() {
        verdict.push_str(&format!(
            " ({} sensor(s) not judged: their noise is estimated from the residuals)",
            sensors.len() - judged.len()
        ));
    }
    GoodnessOfFit {
        sensors,
        reduced_chi2,
        verdict,
        explains,
    }
}

/// Whether the layout has a velocity, gain or RC parameter (anything but the law's parameters
/// and trigger offsets).
pub fn has_nuisances(layout: &ParameterLayout) -> bool {
    layout.iter().any(|p| {
        matches!(
            p.kind,
            ParameterKind::Velocity { .. } | ParameterKind::Gain { .. } | ParameterKind::Rc { .. }
        )
    })
}
