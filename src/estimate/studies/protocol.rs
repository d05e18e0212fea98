//! The paper's protocol (`docs/model.md` §11), and better.
//!
//! * **The paper's way, per experiment** ([`fit_paper_protocol`]): one fit per sensor, at four
//!   sensors spread along the chain, averaged (the paper's "(α_j, γ_j) averaged over four
//!   sensors located throughout the bead chain").
//! * **Joint fit, per experiment** (the default; [`crate::estimate::fit_experiment`]): all
//!   sensors in one objective, with standard errors.
//! * **Across experiments** ([`summarize`]): mean ± standard deviation of the per-experiment
//!   estimates — the paper's Table I.
//! * **Pooled** ([`fit_pooled`]): one (α, γ) shared by all experiments of a material, fitted to
//!   all their recordings at once, with standard errors from the stacked sandwich.

use crate::chain::model::{LawParam, Params};
use crate::estimate::fit::{fit_experiment, fit_experiments, FitError, FitReport, FitSettings};
use crate::estimate::report::put_estimates;
use crate::io::Experiment;
use crate::signal::stats::mean_std;
use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;

/// `count` sensors spread along the chain out of `available`: the first, the last and evenly
/// spaced ones in between (all of them if there are no more than `count`; the middle one for
/// `count` = 1). The result is sorted by bead and has no repeats, whatever the order of
/// `available`. The one sensor-spreading rule of the crate (the paper's protocol and the
/// scans' default sensors).
pub fn spread_sensors(available: &[usize], count: usize) -> Vec<usize> {
    let mut s = available.to_vec();
    s.sort_unstable();
    s.dedup();
    if s.len() <= count {
        return s;
    }
    if count < 2 {
        return s
            .get(s.len() / 2)
            .into_iter()
            .copied()
            .take(count)
            .collect();
    }
    let n = s.len() - 1;
    let mut out: Vec<usize> = (0..count)
        .map(|i| s[((i * n) as f64 / (count - 1) as f64).round() as usize])
        .collect();
    out.dedup();
    out
}

/// Sensors per experiment in the paper's protocol.
pub const PAPER_SENSORS_PER_EXPERIMENT: usize = 4;

/// The paper's per-sensor protocol for one experiment (serialized as the `paper` entry of the
/// JSON document, [`crate::estimate::report`]).
#[derive(Debug, Clone)]
pub struct PaperProtocol {
    /// The experiment's name.
    pub name: String,
    /// The sensor beads fitted one by one ([`spread_sensors`]).
    pub sensors: Vec<usize>,
    /// One fit per sensor.
    pub fits: Vec<FitReport>,
    /// Mean of the per-sensor α̂.
    pub alpha: f64,
    /// Sample standard deviation of the per-sensor α̂ (NaN with one sensor).
    pub alpha_std: f64,
    /// Mean of the per-sensor γ̂.
    pub gamma: f64,
    /// Sample standard deviation of the per-sensor γ̂ (NaN with one sensor).
    pub gamma_std: f64,
    /// Wall time of the per-sensor fits (s).
    pub seconds: f64,
}

/// Fits each of four spread sensors (of `settings.objective.sensors`, or of all recorded ones) on its own
/// and averages. `start` (e.g. the joint fit) replaces the start scan of each fit.
pub fn fit_paper_protocol(
    exp: &Experiment,
    settings: &FitSettings,
    start: Option<Params>,
) -> Result<PaperProtocol, FitError> {
    let started = std::time::Instant::now();
    let available = settings
        .objective
        .sensors
        .clone()
        .unwrap_or_else(|| exp.sensors().to_vec());
    let sensors = spread_sensors(&available, PAPER_SENSORS_PER_EXPERIMENT);
    let mut fits = Vec::with_capacity(sensors.len());
    for &bead in &sensors {
        let mut s = settings.clone();
        s.objective.sensors = Some(vec![bead]);
        s.start.params = start
            .map(|p| settings.parameters.bounds.clip(p))
            .or(settings.start.params);
        fits.push(fit_experiment(exp, &s)?);
    }
    let (alpha, alpha_std) = mean_std(fits.iter().map(|f| f.alpha().value));
    let (gamma, gamma_std) = mean_std(fits.iter().map(|f| f.gamma().value));
    Ok(PaperProtocol {
        name: exp.name.clone(),
        sensors,
        fits,
        alpha,
        alpha_std,
        gamma,
        gamma_std,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Mean ± standard deviation of estimates over experiments (the paper's Table I; JSON keys
/// `alpha_mean`, `alpha_sd`, `gamma_mean`, `gamma_sd`, `n`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Mean of α̂.
    pub alpha_mean: f64,
    /// Sample standard deviation of α̂ (divisor n − 1; NaN for n < 2).
    #[serde(rename = "alpha_sd")]
    pub alpha_std: f64,
    /// Mean of γ̂.
    pub gamma_mean: f64,
    /// Sample standard deviation of γ̂ (divisor n − 1; NaN for n < 2).
    #[serde(rename = "gamma_sd")]
    pub gamma_std: f64,
    /// Number of experiments.
    pub n: usize,
}

/// Summary of `(α̂, γ̂)` pairs.
pub fn summarize(estimates: &[Params]) -> Summary {
    let (alpha_mean, alpha_std) = mean_std(estimates.iter().map(|p| p.value(LawParam::Alpha)));
    let (gamma_mean, gamma_std) = mean_std(estimates.iter().map(|p| p.value(LawParam::Gamma)));
    Summary {
        alpha_mean,
        alpha_std,
        gamma_mean,
        gamma_std,
        n: estimates.len(),
    }
}

/// The minimiser of the sum of the experiments' local quadratic models of Φ at their own fits
/// (`Σ_e H_e (θ − θ̂_e) + g_e = 0`, `H_e = JᵀJ`, `g_e = Jᵀr`): the pooled optimum to first
/// order, from the joint fits alone. `None` if a fit has no normal equations or the sum is
/// singular. See [`combine_with_triggers`] for fits with trigger offsets.
pub fn combine(fits: &[&FitReport]) -> Option<Params> {
    combine_with_triggers(fits).map(|(p, _)| p)
}

/// [`combine`], and each experiment's trigger offset at the combined (α, γ) when the fits have
/// them: a fit's quadratic model over (α, γ, t₀_e) is minimised over t₀_e first (its Schur
/// complement `H_θθ − H_θt H_tθ / H_tt` enters the sum), then
/// `t₀_e = t̂₀_e − (H_tθ (θ − θ̂_e) + g_t) / H_tt`.
pub fn combine_with_triggers(fits: &[&FitReport]) -> Option<(Params, Vec<f64>)> {
    use nalgebra::{Matrix2, Vector2};
    let mut h = Matrix2::zeros();
    let mut b = Vector2::zeros();
    let mut parts = Vec::with_capacity(fits.len());
    for f in fits {
        let (he, ge) = f.normal_equations.as_ref()?;
        let layout = &f.parameters;
        let (a, g) = (layout.alpha(), layout.gamma());
        let th = Vector2::new(f.alpha().value, f.gamma().value);
        let mut hr = Matrix2::new(he[(a, a)], he[(a, g)], he[(g, a)], he[(g, g)]);
        let mut gr = Vector2::new(ge[a], ge[g]);
        // A single experiment's fit has at most one trigger offset.
        let trig = layout.trigger(0).filter(|_| layout.len() == 3);
        if let Some(t) = trig {
            let htt = he[(t, t)];
            if htt.is_nan() || htt <= 0.0 {
                return None;
            }
            let hta = Vector2::new(he[(t, a)], he[(t, g)]);
            hr -= hta * hta.transpose() / htt;
            gr -= hta * ge[t] / htt;
        }
        h += hr;
        b += hr * th - gr;
        parts.push((th, trig));
    }
    let x = h.try_inverse()? * b;
    if !(x[0].is_finite() && x[1].is_finite()) {
        return None;
    }
    let mut t0 = Vec::new();
    for (f, (th, trig)) in fits.iter().zip(parts) {
        if let Some(t) = trig {
            let (he, ge) = f.normal_equations.as_ref()?;
            let (a, g) = (f.parameters.alpha(), f.parameters.gamma());
            let d = x - th;
            let v = f.trigger_offsets[0].value
                - (he[(t, a)] * d[0] + he[(t, g)] * d[1] + ge[t]) / he[(t, t)];
            t0.push(v);
        }
    }
    Some((Params::new(x[0], x[1]), t0))
}

/// One (α, γ) for all `exps` (of one material). With their joint fits `joint` (same order),
/// it starts from [`combine`] and iterates at `final_rtol` only (the start is already within a
/// fraction of a standard error: typically one simulation per experiment); without, it is an
/// ordinary fit of the stacked residuals (start scan, loop and polish).
///
/// With `fit_trigger` each experiment keeps its own trigger offset (the parameters are
/// (α, γ, t₀_1, …, t₀_E)), started from [`combine_with_triggers`].
pub fn fit_pooled(
    exps: &[&Experiment],
    settings: &FitSettings,
    joint: &[&FitReport],
) -> Result<FitReport, FitError> {
    let start = if joint.is_empty() {
        None
    } else {
        combine_with_triggers(joint).or_else(|| {
            let p: Vec<Params> = joint.iter().map(|f| f.params()).collect();
            let s = summarize(&p);
            let t0 = joint
                .iter()
                .filter_map(|f| f.trigger_offset().map(|t| t.value))
                .collect();
            Some((Params::new(s.alpha_mean, s.gamma_mean), t0))
        })
    };
    let s = match start {
        Some((p, t0)) => {
            let par = &settings.parameters;
            let (tl, th) = par.trigger_bounds_us;
            let t0: Vec<f64> = t0.iter().map(|v| v.clamp(tl, th)).collect();
            let mut s = settings.clone();
            s.start.params = Some(par.bounds.clip(p));
            s.start.trigger_us = (par.fit_trigger && t0.len() == exps.len()).then_some(t0);
            s.solver.rtol = settings.solver.final_rtol;
            s
        }
        None => settings.clone(),
    };
    fit_experiments(exps, &s)
}

/// The paper's protocol: `sensors`, `alpha`, `alpha_sd`, `gamma`, `gamma_sd` and
/// `per_sensor` (`bead`, `alpha`, `gamma`, `alpha_std`, `gamma_std`, `converged` per fit).
impl Serialize for PaperProtocol {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        /// One per-sensor fit.
        struct SensorFit<'a>(&'a FitReport);
        impl Serialize for SensorFit<'_> {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                let r = self.0;
                let mut m = s.serialize_map(None)?;
                m.serialize_entry("bead", &r.sensors.first().copied().unwrap_or(0))?;
                put_estimates(&mut m, r)?;
                m.serialize_entry("converged", &r.converged)?;
                m.end()
            }
        }
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("sensors", &self.sensors)?;
        m.serialize_entry("alpha", &self.alpha)?;
        m.serialize_entry("alpha_sd", &self.alpha_std)?;
        m.serialize_entry("gamma", &self.gamma)?;
        m.serialize_entry("gamma_sd", &self.gamma_std)?;
        let fits: Vec<SensorFit> = self.fits.iter().map(SensorFit).collect();
        m.serialize_entry("per_sensor", &fits)?;
        m.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread() {
        let s = [9, 16, 24, 31, 40, 50, 56, 63];
        assert_eq!(spread_sensors(&s, 4), vec![9, 24, 50, 63]);
        assert_eq!(spread_sensors(&[9, 16], 4), vec![9, 16]);
        assert_eq!(spread_sensors(&s, 2), vec![9, 63]);
    }
}
