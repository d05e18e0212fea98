//! Which dissipation law explains a recording best: every law of a list fitted to every
//! experiment, with information criteria (`granfit compare`; `docs/model.md` §13, "Comparing
//! dissipation laws").
//!
//! Each law is fitted with the same settings (nuisances, windows, weights), so the laws differ
//! only in their dissipation parameters. With `Φ̂` the fit's objective (½‖r‖²) and `n` the
//! samples it compares, the Gaussian log-likelihood with the residual variance profiled out
//! is `−(n/2) ln(2Φ̂/n)` up to a constant common to every law. The residuals of neighbouring
//! samples are correlated (the noise is coloured and the waveform misfit is smooth), so `n`
//! independent samples would overstate the evidence: the criteria count the *effective*
//! number of observations `n_eff = n (1 − ρ)/(1 + ρ)` (an AR(1) sequence of lag-1 correlation
//! ρ carries that many independent samples' worth of information about a mean), with ρ the lag-1
//! autocorrelation of the residuals of the best-fitting law (the smallest Φ̂), one ρ for every
//! law of an experiment so that their criteria stay comparable. Then, with k the number of
//! fitted parameters (law and nuisances),
//!
//! ```text
//! −2 ln L = n_eff ln(2Φ̂/n),   AIC = −2 ln L + 2k,   BIC = −2 ln L + k ln n_eff
//! ```
//!
//! The best law of an experiment has the smallest BIC; its Akaike weights are
//! `w_i = exp(−ΔAIC_i/2) / Σ_j exp(−ΔAIC_j/2)`. Over a batch, the criteria of each law are summed
//! over the experiments (independent recordings), giving the batch's best law and weights.

use crate::chain::law::Law;
use crate::estimate::fit::{fit_experiment, FitError, FitReport, FitSettings};
use crate::io::Experiment;
use crate::settings::SettingsError;
use rayon::prelude::*;
use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;

/// What `compare` fits; see each field for its default.
#[derive(Debug, Clone, PartialEq)]
pub struct CompareSettings {
    /// The laws to compare (default: all four, [`Law::ALL`]).
    pub laws: Vec<Law>,
    /// The fit of every law (its `law` is set per law; default [`FitSettings::default`]).
    pub fit: FitSettings,
}

impl Default for CompareSettings {
    fn default() -> Self {
        CompareSettings {
            laws: Law::ALL.to_vec(),
            fit: FitSettings::default(),
        }
    }
}

impl CompareSettings {
    /// The fit settings of `law`: the shared ones with that law.
    pub fn settings_of(&self, law: Law) -> FitSettings {
        let mut s = self.fit.clone();
        s.parameters.law = law;
        s
    }

    /// At least one law, none twice, and valid fit settings for each.
    pub fn validate(&self) -> Result<(), FitError> {
        if self.laws.is_empty() {
            let (name, item) = ("laws", "law");
            return Err(SettingsError::EmptyList { name, item }.into());
        }
        for (i, l) in self.laws.iter().enumerate() {
            if self.laws[..i].contains(l) {
                let item = l.to_string();
                return Err(SettingsError::Twice { name: "laws", item }.into());
            }
            let mut s = self.settings_of(*l);
            s.parameters.hold.clear();
            s.start.params = None;
            s.validate()?;
        }
        Ok(())
    }
}

/// One law's fit of one experiment and its criteria.
#[derive(Debug, Clone)]
pub struct LawFit {
    /// The law fitted.
    pub law: Law,
    /// The fit (or why there is none).
    pub fit: Result<FitReport, FitError>,
    /// Fitted parameters k (law and nuisances).
    pub k: usize,
    /// `−2 ln L = n_eff ln(2Φ̂/n)` (see the module docs; NaN without a fit).
    pub minus_two_log_l: f64,
    /// `AIC = −2 ln L + 2k` (NaN without a fit).
    pub aic: f64,
    /// `BIC = −2 ln L + k ln n_eff` (NaN without a fit).
    pub bic: f64,
    /// Akaike weight among the experiment's laws (0 without a fit).
    pub akaike_weight: f64,
    /// BIC − the experiment's best BIC (NaN without a fit, or when no law was fitted).
    pub delta_bic: f64,
}

/// Every law's fit of one experiment.
#[derive(Debug, Clone)]
pub struct ExperimentComparison {
    /// The experiment's name.
    pub name: String,
    /// Samples compared, n (of the best-fitting law's fit; 0 when no law was fitted).
    pub samples: usize,
    /// Effective observations `n_eff = n (1 − ρ)/(1 + ρ)`, at least 1 (see the module docs).
    pub n_eff: f64,
    /// The lag-1 residual autocorrelation ρ behind `n_eff` (clamped to [0, 0.99]; 0 without
    /// standard errors).
    pub rho: f64,
    /// Every law's fit, in the settings' order.
    pub laws: Vec<LawFit>,
    /// The law with the smallest BIC (`None` when no law could be fitted).
    pub best: Option<Law>,
}

/// One law's criteria summed over a batch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LawTotal {
    /// The law.
    pub law: Law,
    /// Its AIC summed over the experiments every law fitted.
    pub aic: f64,
    /// Its BIC summed over the same experiments.
    pub bic: f64,
    /// Akaike weight of the summed AIC (0 when no experiment was fitted by every law).
    pub akaike_weight: f64,
    /// Experiments this law is the best of (by BIC), over all experiments.
    pub wins: usize,
    /// Experiments it was fitted to.
    pub fitted: usize,
}

/// A batch's comparison: per experiment, and summed over the experiments every law fitted.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// Every experiment's comparison, in the batch's order.
    pub experiments: Vec<ExperimentComparison>,
    /// Per law, over the experiments where every law was fitted.
    pub totals: Vec<LawTotal>,
    /// The batch's best law (smallest summed BIC).
    pub best: Option<Law>,
}

/// Fits every law of `settings` to `exp` (in parallel) and ranks them (see the module docs).
pub fn compare_experiment(exp: &Experiment, settings: &CompareSettings) -> ExperimentComparison {
    let fits: Vec<(Law, Result<FitReport, FitError>)> = settings
        .laws
        .par_iter()
        .map(|&law| (law, fit_experiment(exp, &settings.settings_of(law))))
        .collect();
    rank(exp.name.clone(), fits)
}

/// The criteria of fits of one experiment (see the module docs).
pub fn rank(name: String, fits: Vec<(Law, Result<FitReport, FitError>)>) -> ExperimentComparison {
    let ok = || fits.iter().filter_map(|(_, f)| f.as_ref().ok());
    let best_fit = ok().min_by(|a, b| a.cost.total_cmp(&b.cost));
    let samples = best_fit.map_or(0, |r| r.samples);
    let rho = best_fit
        .and_then(|r| r.uncertainty.as_ref())
        .map_or(0.0, |u| u.rho)
        .clamp(0.0, 0.99);
    let n = samples as f64;
    let n_eff = (n * (1.0 - rho) / (1.0 + rho)).max(1.0);
    let mut laws: Vec<LawFit> = fits
        .into_iter()
        .map(|(law, fit)| {
            let (k, m2ll) = match &fit {
                Ok(r) if n > 0.0 && r.cost > 0.0 => {
                    (r.parameters.len(), n_eff * (2.0 * r.cost / n).ln())
                }
                Ok(r) => (r.parameters.len(), f64::NAN),
                Err(_) => (0, f64::NAN),
            };
            let kf = k as f64;
            LawFit {
                law,
                fit,
                k,
                minus_two_log_l: m2ll,
                aic: m2ll + 2.0 * kf,
                bic: m2ll + kf * n_eff.ln(),
                akaike_weight: 0.0,
                delta_bic: f64::NAN,
            }
        })
        .collect();
    let aics: Vec<f64> = laws.iter().map(|l| l.aic).collect();
    for (l, w) in laws.iter_mut().zip(akaike_weights(&aics)) {
        l.akaike_weight = w;
    }
    let best = argmin(laws.iter().map(|l| l.bic));
    if let Some(b) = best {
        let b_bic = laws[b].bic;
        for l in laws.iter_mut() {
            l.delta_bic = l.bic - b_bic;
        }
    }
    ExperimentComparison {
        name,
        samples,
        n_eff,
        rho,
        best: best.map(|b| laws[b].law),
        laws,
    }
}

/// Compares the laws on every experiment and sums the criteria over the batch.
pub fn compare(experiments: &[Experiment], settings: &CompareSettings) -> Comparison {
    summarize(
        experiments
            .iter()
            .map(|e| compare_experiment(e, settings))
            .collect(),
        &settings.laws,
    )
}

/// The batch totals of per-experiment comparisons (over the experiments every law fitted).
pub fn summarize(experiments: Vec<ExperimentComparison>, laws: &[Law]) -> Comparison {
    let complete: Vec<&ExperimentComparison> = experiments
        .iter()
        .filter(|e| e.laws.iter().all(|l| l.aic.is_finite()))
        .collect();
    let mut totals: Vec<LawTotal> = laws
        .iter()
        .map(|&law| {
            let of = |e: &ExperimentComparison| e.laws.iter().find(|l| l.law == law).cloned();
            let entries: Vec<LawFit> = complete.iter().filter_map(|e| of(e)).collect();
            LawTotal {
                law,
                aic: entries.iter().map(|l| l.aic).sum(),
                bic: entries.iter().map(|l| l.bic).sum(),
                akaike_weight: 0.0,
                wins: experiments.iter().filter(|e| e.best == Some(law)).count(),
                fitted: experiments
                    .iter()
                    .filter(|e| of(e).is_some_and(|l| l.fit.is_ok()))
                    .count(),
            }
        })
        .collect();
    let best = if complete.is_empty() {
        None
    } else {
        argmin(totals.iter().map(|t| t.bic)).map(|i| totals[i].law)
    };
    let aics: Vec<f64> = totals.iter().map(|t| t.aic).collect();
    for (t, w) in totals.iter_mut().zip(akaike_weights(&aics)) {
        t.akaike_weight = if complete.is_empty() { 0.0 } else { w };
    }
    Comparison {
        experiments,
        totals,
        best,
    }
}

/// Akaike weights of criteria values (NaN entries get weight 0).
pub fn akaike_weights(aic: &[f64]) -> Vec<f64> {
    let min = aic
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::INFINITY, f64::min);
    let raw: Vec<f64> = aic
        .iter()
        .map(|&a| {
            if a.is_finite() {
                (-(a - min) / 2.0).exp()
            } else {
                0.0
            }
        })
        .collect();
    let sum: f64 = raw.iter().sum();
    raw.iter()
        .map(|w| if sum > 0.0 { w / sum } else { 0.0 })
        .collect()
}

/// Index of the smallest finite value.
fn argmin(values: impl Iterator<Item = f64>) -> Option<usize> {
    values
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

// ---- JSON (`granfit compare --json`) ----

/// A number, or null when not finite.
fn num(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl Serialize for LawFit {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("law", self.law.name())?;
        let mut params = serde_json::Map::new();
        if let Ok(r) = &self.fit {
            for (param, e) in &r.law_estimates {
                params.insert(param.name().into(), serde_json::json!(num(e.value)));
                let sd = e.std.and_then(num);
                params.insert(param.std_key(), serde_json::json!(sd));
            }
        }
        m.serialize_entry("params", &params)?;
        let fit = self.fit.as_ref().ok();
        m.serialize_entry("cost", &fit.map(|r| r.cost))?;
        m.serialize_entry("aic", &num(self.aic))?;
        m.serialize_entry("bic", &num(self.bic))?;
        m.serialize_entry("delta_bic", &num(self.delta_bic))?;
        m.serialize_entry("akaike_weight", &self.akaike_weight)?;
        m.serialize_entry("k", &self.k)?;
        m.serialize_entry("converged", &fit.is_some_and(|r| r.converged))?;
        if let Err(e) = &self.fit {
            m.serialize_entry("error", &e.to_string())?;
        }
        m.end()
    }
}

impl Serialize for ExperimentComparison {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("name", &self.name)?;
        m.serialize_entry("best", &self.best.map(|l| l.name()))?;
        m.serialize_entry("samples", &self.samples)?;
        m.serialize_entry("n_eff", &self.n_eff)?;
        m.serialize_entry("rho", &self.rho)?;
        m.serialize_entry("laws", &self.laws)?;
        m.end()
    }
}

impl Serialize for Comparison {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("experiments", &self.experiments)?;
        let summary = serde_json::json!({
            "best": self.best.map(|l| l.name()),
            "experiments": self.experiments.len(),
            "laws": self.totals,
        });
        m.serialize_entry("summary", &summary)?;
        m.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn akaike_weights_sum_to_one_and_favour_the_smallest() {
        let w = akaike_weights(&[10.0, 12.0, f64::NAN, 20.0]);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(w[0] > w[1] && w[1] > w[3] && w[2] == 0.0);
        // ΔAIC = 2 is a factor e between the weights.
        assert!((w[0] / w[1] - std::f64::consts::E).abs() < 1e-12);
    }
}
