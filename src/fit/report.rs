//! The JSON document of `granfit fit --json` and the Table-I rows of `granfit table`.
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
//! With `--fit-trigger` each experiment also has `trigger_offset_us` and
//! `trigger_offset_std_us` (and a pooled fit `trigger_offsets_us`, one per experiment); every
//! experiment has `baseline_n` (`bead_<n>` keys: the baseline subtracted, N) and `notes`
//! (e.g. a sensor whose baseline could not be estimated and was taken as 0).
//!
//! Non-finite numbers (a missing standard error) are written as `null`.

use super::protocol::{PaperProtocol, Summary};
use super::{BoundSide, FitReport, FitStatus};
use crate::material::Material;
use serde::Serialize;
use std::collections::BTreeMap;

/// One experiment's entry.
#[derive(Debug, Clone, Serialize)]
pub struct ExperimentJson {
    /// The manifest's name.
    pub name: String,
    pub path: String,
    pub material: String,
    pub alpha: f64,
    pub gamma: f64,
    pub alpha_std: Option<f64>,
    pub gamma_std: Option<f64>,
    pub correlation: f64,
    /// The bound α ended on ("lower"/"upper"), if any: its std is then one-sided.
    pub alpha_bound: Option<BoundSide>,
    pub gamma_bound: Option<BoundSide>,
    /// The paper's Eq. (2), unbiased peaks.
    #[serde(rename = "D")]
    pub d: f64,
    /// Eq. (2) with raw sample maxima.
    #[serde(rename = "D_raw")]
    pub d_raw: f64,
    /// The paper's Eq. (3) per sensor (µs⁻¹), `bead_<n>` keys.
    pub delta: BTreeMap<String, f64>,
    pub converged: bool,
    pub status: FitStatus,
    pub iterations: u64,
    pub simulations: usize,
    pub failed_simulations: usize,
    pub seconds: f64,
    pub cost: f64,
    /// Objective over its white-noise floor (≈ 1 when the model fits down to the noise).
    pub cost_ratio: f64,
    pub sensors: Vec<usize>,
    pub samples: usize,
    pub start: [f64; 2],
    pub starts: usize,
    /// HAC details: bandwidth (samples), lag-1 autocorrelation of the residuals, and the
    /// white-noise standard errors the HAC ones widen.
    pub hac_bandwidth_samples: Option<f64>,
    pub residual_rho: Option<f64>,
    pub alpha_std_white: Option<f64>,
    pub gamma_std_white: Option<f64>,
    /// The fitted trigger offset t₀ (µs; the model is compared as `F(t_file + t₀)`), its
    /// standard error and the bound it ended on: only with `--fit-trigger`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trigger_offset_us: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trigger_offset_std_us: Option<Option<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trigger_offset_bound: Option<Option<BoundSide>>,
    /// The baseline subtracted from each sensor (N; 0 where it was not estimated), `bead_<n>`
    /// keys.
    pub baseline_n: BTreeMap<String, f64>,
    /// What the fit had to assume about the inputs (e.g. a baseline taken as 0).
    pub notes: Vec<String>,
    /// The paper's per-sensor protocol, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paper: Option<PaperJson>,
}

/// The paper's per-sensor protocol of one experiment.
#[derive(Debug, Clone, Serialize)]
pub struct PaperJson {
    pub sensors: Vec<usize>,
    pub alpha: f64,
    pub alpha_sd: f64,
    pub gamma: f64,
    pub gamma_sd: f64,
    pub per_sensor: Vec<SensorFitJson>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SensorFitJson {
    pub bead: usize,
    pub alpha: f64,
    pub gamma: f64,
    pub alpha_std: Option<f64>,
    pub gamma_std: Option<f64>,
    pub converged: bool,
}

impl PaperJson {
    pub fn new(p: &PaperProtocol) -> Self {
        PaperJson {
            sensors: p.sensors.clone(),
            alpha: p.alpha,
            alpha_sd: p.alpha_sd,
            gamma: p.gamma,
            gamma_sd: p.gamma_sd,
            per_sensor: p
                .fits
                .iter()
                .map(|f| SensorFitJson {
                    bead: f.sensors.first().copied().unwrap_or(0),
                    alpha: f.alpha.value,
                    gamma: f.gamma.value,
                    alpha_std: f.alpha.std,
                    gamma_std: f.gamma.std,
                    converged: f.converged,
                })
                .collect(),
        }
    }
}

impl ExperimentJson {
    pub fn new(path: &str, r: &FitReport, paper: Option<&PaperProtocol>) -> Self {
        let m = r.metrics.first();
        let u = r.uncertainty.as_ref();
        ExperimentJson {
            name: r.name.clone(),
            path: path.to_string(),
            material: r.material.clone(),
            alpha: r.alpha.value,
            gamma: r.gamma.value,
            alpha_std: r.alpha.std,
            gamma_std: r.gamma.std,
            correlation: r.correlation,
            alpha_bound: r.alpha.bound,
            gamma_bound: r.gamma.bound,
            d: m.map_or(f64::NAN, |m| m.d),
            d_raw: m.map_or(f64::NAN, |m| m.d_raw),
            delta: m
                .map(|m| {
                    m.delta
                        .iter()
                        .map(|(b, v)| (format!("bead_{b}"), *v))
                        .collect()
                })
                .unwrap_or_default(),
            converged: r.converged,
            status: r.status,
            iterations: r.iterations,
            simulations: r.simulations,
            failed_simulations: r.failed_simulations,
            seconds: r.seconds,
            cost: r.cost,
            cost_ratio: r.cost_ratio,
            sensors: r.sensors.clone(),
            samples: r.samples,
            start: [r.start.alpha, r.start.gamma],
            starts: r.starts,
            hac_bandwidth_samples: u.map(|u| u.bandwidth_samples),
            residual_rho: u.map(|u| u.rho),
            alpha_std_white: u.map(|u| u.white_std[0]),
            gamma_std_white: u.map(|u| u.white_std[1]),
            trigger_offset_us: r.trigger_offset().map(|t| t.value),
            trigger_offset_std_us: r.trigger_offset().map(|t| t.std),
            trigger_offset_bound: r.trigger_offset().map(|t| t.bound),
            baseline_n: r
                .baselines
                .first()
                .map(|b| {
                    b.iter()
                        .map(|b| (format!("bead_{}", b.bead), b.value_n))
                        .collect()
                })
                .unwrap_or_default(),
            notes: r.notes(),
            paper: paper.map(PaperJson::new),
        }
    }
}

/// A pooled fit's entry.
#[derive(Debug, Clone, Serialize)]
pub struct PooledJson {
    pub alpha: f64,
    pub gamma: f64,
    pub alpha_std: Option<f64>,
    pub gamma_std: Option<f64>,
    pub correlation: f64,
    pub alpha_bound: Option<BoundSide>,
    pub gamma_bound: Option<BoundSide>,
    pub converged: bool,
    pub iterations: u64,
    pub simulations: usize,
    pub seconds: f64,
    /// Experiments pooled.
    pub n: usize,
    /// With `--fit-trigger`: each experiment's own trigger offset (µs) and its standard error.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub trigger_offsets_us: Vec<f64>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub trigger_offsets_std_us: Vec<Option<f64>>,
}

impl PooledJson {
    pub fn new(r: &FitReport, n: usize) -> Self {
        PooledJson {
            alpha: r.alpha.value,
            gamma: r.gamma.value,
            alpha_std: r.alpha.std,
            gamma_std: r.gamma.std,
            correlation: r.correlation,
            alpha_bound: r.alpha.bound,
            gamma_bound: r.gamma.bound,
            converged: r.converged,
            iterations: r.iterations,
            simulations: r.simulations,
            seconds: r.seconds,
            n,
            trigger_offsets_us: r.trigger_values_us(),
            trigger_offsets_std_us: r.trigger_offsets.iter().map(|t| t.std).collect(),
        }
    }
}

/// One material's row: Table I's columns, the pooled fit and (optionally) the paper's
/// per-sensor protocol.
#[derive(Debug, Clone, Serialize)]
pub struct MaterialRow {
    pub material: String,
    pub mass_g: f64,
    pub young_gpa: f64,
    pub poisson: f64,
    /// Mean ± sd over the experiments' joint fits.
    #[serde(flatten)]
    pub summary: Summary,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pooled: Option<PooledJson>,
    /// Mean ± sd over experiments of the paper's per-sensor averages.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paper: Option<Summary>,
}

impl MaterialRow {
    pub fn new(m: &Material, summary: Summary) -> Self {
        MaterialRow {
            material: m.name.clone(),
            mass_g: m.mass_g,
            young_gpa: m.young_gpa,
            poisson: m.poisson,
            summary,
            pooled: None,
            paper: None,
        }
    }
}

/// A file that could not be loaded or fitted.
#[derive(Debug, Clone, Serialize)]
pub struct ErrorJson {
    pub path: String,
    pub error: String,
}

/// The whole `granfit fit --json` document.
#[derive(Debug, Clone, Serialize)]
pub struct FitDocument {
    pub experiments: Vec<ExperimentJson>,
    /// Mean ± sd over all fitted experiments (see `materials` for one per material).
    pub summary: Summary,
    pub materials: Vec<MaterialRow>,
    pub errors: Vec<ErrorJson>,
}

/// `±` formatting helper: `value ± sd` with `digits` decimals, `–` for a missing sd.
pub fn pm(value: f64, sd: Option<f64>, digits: usize) -> String {
    match sd.filter(|s| s.is_finite()) {
        Some(s) => format!("{value:.digits$} ± {s:.digits$}"),
        None => format!("{value:.digits$} ± –"),
    }
}

/// Table-I rows as CSV text (header included).
pub fn table_csv(rows: &[MaterialRow]) -> String {
    let mut s = String::from(
        "material,mass_g,young_gpa,poisson,alpha_mean,alpha_sd,gamma_mean,gamma_sd,n,\
         pooled_alpha,pooled_alpha_std,pooled_gamma,pooled_gamma_std,\
         paper_alpha_mean,paper_alpha_sd,paper_gamma_mean,paper_gamma_sd\n",
    );
    let f = |v: Option<f64>| {
        v.filter(|x| x.is_finite())
            .map_or(String::new(), |x| x.to_string())
    };
    for r in rows {
        let sm = &r.summary;
        let p = r.pooled.as_ref();
        let pp = r.paper.as_ref();
        let cols = [
            r.material.clone(),
            r.mass_g.to_string(),
            r.young_gpa.to_string(),
            r.poisson.to_string(),
            f(Some(sm.alpha_mean)),
            f(Some(sm.alpha_sd)),
            f(Some(sm.gamma_mean)),
            f(Some(sm.gamma_sd)),
            sm.n.to_string(),
            f(p.map(|p| p.alpha)),
            f(p.and_then(|p| p.alpha_std)),
            f(p.map(|p| p.gamma)),
            f(p.and_then(|p| p.gamma_std)),
            f(pp.map(|p| p.alpha_mean)),
            f(pp.map(|p| p.alpha_sd)),
            f(pp.map(|p| p.gamma_mean)),
            f(pp.map(|p| p.gamma_sd)),
        ];
        s.push_str(&cols.join(","));
        s.push('\n');
    }
    s
}

/// Table-I rows as a readable text table.
pub fn table_text(rows: &[MaterialRow]) -> String {
    let paper = rows.iter().any(|r| r.paper.is_some());
    let pooled = rows.iter().any(|r| r.pooled.is_some());
    let mut s = format!(
        "{:<9} {:>7} {:>7} {:>5}  {:>19} {:>19} {:>3}",
        "material", "m (g)", "E (GPa)", "ν", "α ± sd", "γ ± sd", "n"
    );
    if pooled {
        s.push_str(&format!(
            "  {:>19} {:>19}",
            "pooled α ± se", "pooled γ ± se"
        ));
    }
    if paper {
        s.push_str(&format!("  {:>19} {:>19}", "paper α ± sd", "paper γ ± sd"));
    }
    s.push('\n');
    for r in rows {
        let sm = &r.summary;
        s.push_str(&format!(
            "{:<9} {:>7} {:>7} {:>5}  {:>19} {:>19} {:>3}",
            r.material,
            r.mass_g,
            r.young_gpa,
            r.poisson,
            pm(sm.alpha_mean, Some(sm.alpha_sd), 4),
            pm(sm.gamma_mean, Some(sm.gamma_sd), 4),
            sm.n
        ));
        if pooled {
            match &r.pooled {
                Some(p) => s.push_str(&format!(
                    "  {:>19} {:>19}",
                    pm(p.alpha, p.alpha_std, 4),
                    pm(p.gamma, p.gamma_std, 4)
                )),
                None => s.push_str(&format!("  {:>19} {:>19}", "–", "–")),
            }
        }
        if paper {
            match &r.paper {
                Some(p) => s.push_str(&format!(
                    "  {:>19} {:>19}",
                    pm(p.alpha_mean, Some(p.alpha_sd), 4),
                    pm(p.gamma_mean, Some(p.gamma_sd), 4)
                )),
                None => s.push_str(&format!("  {:>19} {:>19}", "–", "–")),
            }
        }
        s.push('\n');
    }
    s
}
