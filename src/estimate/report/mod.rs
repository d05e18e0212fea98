//! A fit's entry of the JSON document of `granfit fit --json` ([`put_fit`], [`FitReport`]'s
//! `Serialize`), a pooled fit's entry ([`PooledEntry`]), and the `value ± sd` text form
//! ([`pm`]). The batch document around them is `estimate::studies::batch`'s:
//!
//! ```json
//! {"experiments": [{"name": "steel-01", "alpha": 1.81, "gamma": -5.58, "alpha_std": 0.006,
//!                   "gamma_std": 0.006, "correlation": 0.8, "D": 0.002,
//!                   "delta": {"bead_9": 0.0005, ...}, "converged": true, "iterations": 5,
//!                   "simulations": 13, "seconds": 0.04, ...}],
//!  "summary": {"alpha_mean": 1.81, "alpha_sd": 0.004, "gamma_mean": -5.58, "gamma_sd": 0.01, "n": 10},
//!  "materials": [{"material": "steel", "alpha_mean": ..., "n": 10, "pooled": {...}}],
//!  "errors": [{"path": "...", "error": "..."}]}
//! ```
//!
//! Besides those, every experiment has `path` (in a batch), `material`, `law` (the
//! dissipation law fitted, `laplacian` by default; a law without α and γ, Kuwabara–Kono, writes
//! `tau_us` and `tau_us_std` instead of the α and γ keys), `<parameter>_bound`, `D_raw`,
//! `status`, `failed_simulations`, `cost`, `cost_ratio`, `sensors`, `samples`, `start` (the
//! law's parameters), `starts`, `hac_bandwidth_samples`, `residual_rho`, `alpha_std_white` and
//! `gamma_std_white`, and:
//!
//! - with `--fit-trigger`, `trigger_offset_us`, `trigger_offset_std_us` and
//!   `trigger_offset_bound`;
//! - `baseline_n` (`bead_<n>` keys: the baseline subtracted, N) and `notes` (e.g. a sensor whose
//!   baseline could not be estimated and was taken as 0);
//! - `impact_velocity_m_s` and `impact_velocity_std_m_s` (null when the velocity is held),
//!   `gains` and `gains_std` (`bead_<n>` keys; std null when held), `rc_us` and `rc_std_us` when
//!   the sensors have an RC;
//! - `noise_units` (whether the data rows were scaled to noise units: the fit has priors) and
//!   `noise` (`bead_<n>`: `{sd_n, rho, samples, source}`);
//! - `covariance` (`{names: [...], matrix: [[...]]}`, every fitted parameter, the names of
//!   [`crate::estimate::parameters::Parameter::name`]);
//! - `budget` (`{alpha: {statistical, velocity, gains, rc, trigger, numerical, total}, gamma:
//!   {...}}`, null for a group the fit does not have;
//!   [`crate::estimate::inference::diagnostics`]);
//! - `goodness_of_fit` (`{sensors: [{experiment, bead, rms_n, noise_n, noise_source, ratio,
//!   threshold, autocorrelation, noise_autocorrelation}], reduced_chi2, verdict, explains}`).
//!
//! A pooled fit's entry in `materials` ([`PooledEntry`]) has `trigger_offsets_us` (one per
//! experiment) instead of `trigger_offset_us`, and `nuisances`: the list of each experiment's
//! `{impact_velocity_m_s, impact_velocity_std_m_s, gains, gains_std, rc_us, rc_std_us}`.
//!
//! Non-finite numbers (a missing standard error) are written as `null`.
//!
//! The report types serialize themselves (serde): a [`FitReport`] is an experiment's entry,
//! the batch's `ExperimentEntry` adds its `path` and `paper`, [`PooledEntry`] is the pooled fit's
//! subset.

use crate::chain::law::LawParam;
use crate::estimate::fit::FitReport;
use crate::estimate::inference::NuisanceEstimates;
use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The parameters written as a pair for every law with γ: α and γ (the dashpot's α is its
/// held 1, with a null std).
const PAIR: [LawParam; 2] = [LawParam::Alpha, LawParam::Gamma];

/// Writes the `alpha`, `gamma`, `alpha_std`, `gamma_std` keys of a fit of a law with γ, then
/// `law` and, for Kuwabara–Kono, `tau_us` and `tau_us_std` (each parameter's
/// [`LawParam::name`] and [`LawParam::std_key`]).
pub fn put_estimates<M: SerializeMap>(m: &mut M, r: &FitReport) -> Result<(), M::Error> {
    if r.law.has(LawParam::Gamma) {
        for p in PAIR {
            m.serialize_entry(p.name(), &r.estimate(p).value)?;
        }
        for p in PAIR {
            m.serialize_entry(&p.std_key(), &r.estimate(p).std)?;
        }
    }
    m.serialize_entry("law", r.law.name())?;
    if let Some(t) = r.law_estimate(LawParam::Tau) {
        m.serialize_entry(LawParam::Tau.name(), &t.value)?;
        m.serialize_entry(&LawParam::Tau.std_key(), &t.std)?;
    }
    Ok(())
}

/// Writes the `correlation` and `<parameter>_bound` keys of a fit (a bound is
/// "lower"/"upper" or null; the std is one-sided on a bound).
fn put_correlation_bounds<M: SerializeMap>(m: &mut M, r: &FitReport) -> Result<(), M::Error> {
    m.serialize_entry("correlation", &r.correlation)?;
    if r.law.has(LawParam::Gamma) {
        for p in PAIR {
            m.serialize_entry(&format!("{}_bound", p.name()), &r.estimate(p).bound)?;
        }
    }
    if let Some(t) = r.law_estimate(LawParam::Tau) {
        m.serialize_entry(&format!("{}_bound", LawParam::Tau.name()), &t.bound)?;
    }
    Ok(())
}

/// Writes one experiment's nuisance keys (see the module docs).
fn put_nuisances<M: SerializeMap>(m: &mut M, n: &NuisanceEstimates) -> Result<(), M::Error> {
    m.serialize_entry("impact_velocity_m_s", &n.velocity_m_s.value)?;
    m.serialize_entry("impact_velocity_std_m_s", &n.velocity_m_s.std)?;
    let gains: BTreeMap<String, f64> = by_bead(n.gains.iter().map(|(b, e)| (*b, e.value)));
    let gains_std: BTreeMap<String, Option<f64>> = n
        .gains
        .iter()
        .map(|(b, e)| (format!("bead_{b}"), e.std))
        .collect();
    m.serialize_entry("gains", &gains)?;
    m.serialize_entry("gains_std", &gains_std)?;
    if let Some(rc) = &n.rc_us {
        m.serialize_entry("rc_us", &rc.value)?;
        m.serialize_entry("rc_std_us", &rc.std)?;
    }
    Ok(())
}

/// One experiment's nuisances as a JSON object.
struct NuisanceJson<'a>(&'a NuisanceEstimates);

impl Serialize for NuisanceJson<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(None)?;
        put_nuisances(&mut m, self.0)?;
        m.end()
    }
}

/// The full covariance with the parameters' names.
#[derive(Serialize)]
struct CovarianceJson<'a> {
    names: Vec<&'a str>,
    matrix: &'a [Vec<f64>],
}

/// `bead_<n>` keys.
fn by_bead(values: impl Iterator<Item = (usize, f64)>) -> BTreeMap<String, f64> {
    values.map(|(b, v)| (format!("bead_{b}"), v)).collect()
}

/// Writes an experiment's keys of a fit (see the module docs), with `path` after `name` when
/// given; the batch document adds `paper` after them
/// (`ExperimentEntry`, `estimate::studies::batch`).
pub fn put_fit<M: SerializeMap>(
    m: &mut M,
    r: &FitReport,
    path: Option<&Path>,
) -> Result<(), M::Error> {
    let metrics = r.metrics.first();
    let u = r.uncertainty.as_ref();
    m.serialize_entry("name", &r.name)?;
    if let Some(p) = path {
        m.serialize_entry("path", &p.display().to_string())?;
    }
    m.serialize_entry("material", &r.material)?;
    put_estimates(m, r)?;
    put_correlation_bounds(m, r)?;
    // The paper's Eq. (2) with unbiased peaks and with raw sample maxima; Eq. (3) per sensor.
    m.serialize_entry("D", &metrics.map_or(f64::NAN, |x| x.d))?;
    m.serialize_entry("D_raw", &metrics.map_or(f64::NAN, |x| x.d_raw))?;
    let delta = metrics.map(|x| by_bead(x.delta.iter().copied()));
    m.serialize_entry("delta", &delta.unwrap_or_default())?;
    m.serialize_entry("converged", &r.converged)?;
    m.serialize_entry("status", &r.status)?;
    m.serialize_entry("iterations", &r.iterations)?;
    m.serialize_entry("simulations", &r.simulations)?;
    m.serialize_entry("failed_simulations", &r.failed_simulations)?;
    m.serialize_entry("seconds", &r.seconds)?;
    m.serialize_entry("cost", &r.cost)?;
    m.serialize_entry("cost_ratio", &r.cost_ratio)?;
    m.serialize_entry("sensors", &r.sensors)?;
    m.serialize_entry("samples", &r.samples)?;
    m.serialize_entry("start", &r.start.theta())?;
    m.serialize_entry("starts", &r.starts)?;
    // HAC details and the white-noise standard errors the HAC ones widen.
    m.serialize_entry("hac_bandwidth_samples", &u.map(|u| u.bandwidth_samples))?;
    m.serialize_entry("residual_rho", &u.map(|u| u.rho))?;
    m.serialize_entry("alpha_std_white", &u.map(|u| u.white_std[0]))?;
    m.serialize_entry("gamma_std_white", &u.map(|u| u.white_std[1]))?;
    if let Some(t) = r.trigger_offset() {
        m.serialize_entry("trigger_offset_us", &t.value)?;
        m.serialize_entry("trigger_offset_std_us", &t.std)?;
        m.serialize_entry("trigger_offset_bound", &t.bound)?;
    }
    let baselines = r
        .baselines
        .first()
        .map(|b| by_bead(b.iter().map(|b| (b.bead, b.value_n))));
    m.serialize_entry("baseline_n", &baselines.unwrap_or_default())?;
    m.serialize_entry("notes", &r.notes())?;
    if let Some(n) = r.nuisances.first() {
        put_nuisances(m, n)?;
    }
    m.serialize_entry("noise_units", &r.noise_units)?;
    if let (Some(nz), Some(t)) = (r.noise.first(), r.nuisances.first()) {
        let by: BTreeMap<String, _> = t
            .gains
            .iter()
            .zip(nz)
            .map(|((b, _), n)| (format!("bead_{b}"), n))
            .collect();
        m.serialize_entry("noise", &by)?;
    }
    m.serialize_entry(
        "covariance",
        &u.map(|u| CovarianceJson {
            names: r.parameters.iter().map(|p| p.name.as_str()).collect(),
            matrix: &u.full_covariance,
        }),
    )?;
    m.serialize_entry("budget", &r.budget)?;
    m.serialize_entry("goodness_of_fit", &r.goodness_of_fit)
}

/// A fit serializes as an experiment's entry of the document, without `path` and `paper`.
impl Serialize for FitReport {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(None)?;
        put_fit(&mut m, self, None)?;
        m.end()
    }
}

/// A pooled fit's entry: its estimates with their standard errors, correlation and bounds,
/// `converged`, `iterations`, `simulations`, `seconds`, the number `n` of experiments pooled,
/// with `--fit-trigger` each experiment's own trigger offset (`trigger_offsets_us`, µs) and its
/// standard error (`trigger_offsets_std_us`), and each experiment's `nuisances`.
#[derive(Debug, Clone, Copy)]
pub struct PooledEntry<'a> {
    /// The pooled fit.
    pub report: &'a FitReport,
    /// Experiments pooled.
    pub n: usize,
}

impl Serialize for PooledEntry<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let r = self.report;
        let mut m = s.serialize_map(None)?;
        put_estimates(&mut m, r)?;
        put_correlation_bounds(&mut m, r)?;
        m.serialize_entry("converged", &r.converged)?;
        m.serialize_entry("iterations", &r.iterations)?;
        m.serialize_entry("simulations", &r.simulations)?;
        m.serialize_entry("seconds", &r.seconds)?;
        m.serialize_entry("n", &self.n)?;
        if !r.trigger_offsets.is_empty() {
            let std: Vec<Option<f64>> = r.trigger_offsets.iter().map(|t| t.std).collect();
            m.serialize_entry("trigger_offsets_us", &r.trigger_values_us())?;
            m.serialize_entry("trigger_offsets_std_us", &std)?;
        }
        let nuis: Vec<NuisanceJson> = r.nuisances.iter().map(NuisanceJson).collect();
        m.serialize_entry("nuisances", &nuis)?;
        m.end()
    }
}

/// `±` formatting helper: `value ± std` with `digits` decimals, `–` for a missing standard
/// deviation.
pub fn pm(value: f64, std: Option<f64>, digits: usize) -> String {
    match std.filter(|s| s.is_finite()) {
        Some(s) => format!("{value:.digits$} ± {s:.digits$}"),
        None => format!("{value:.digits$} ± –"),
    }
}
