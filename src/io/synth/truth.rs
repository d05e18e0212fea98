//! The truth file: everything that made a synthetic experiment, written as `NAME.truth.json`
//! beside `NAME.toml` (JSON, not TOML, so that a folder of synthetic experiments is still a
//! folder of manifests).

use super::spec::{SynthError, SynthSettings};
use crate::chain::law::{Law, LawParam, Params};
use crate::io::{ChainSpec, Crystal};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Suffix of the truth file beside `NAME.toml`: `NAME.truth.json`.
pub const TRUTH_SUFFIX: &str = ".truth.json";

/// What one sensor's recording was made of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorTruth {
    /// Sensor bead.
    pub bead: usize,
    /// Realised gain g_n.
    pub gain: f64,
    /// Realised baseline offset b_n (N).
    pub baseline_n: f64,
    /// Peak of the clean signal's first pulse at this sensor (N, gain 1).
    pub clean_peak_n: f64,
    /// Time of that peak on the file's axis (µs; `time_us` of the sample).
    pub clean_peak_time_us: f64,
}

/// Everything that made a synthetic experiment: written as `NAME.truth.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Version of granfit that wrote it.
    pub granfit_version: String,
    /// Experiment name (the files' stem).
    pub name: String,
    /// The manifest's file name, `NAME.toml` (beside the truth file).
    pub manifest: String,
    /// The traces' file name, `NAME.csv` (beside the truth file).
    pub traces: String,
    /// α of the clean signal (for a law without α, the value its [`Params`] holds it at).
    pub alpha: f64,
    /// γ of the clean signal, mm/ms² per (mm/ms)^α (for a law without γ, the value its
    /// [`Params`] holds it at).
    pub gamma: f64,
    /// The dissipation law of the clean signal (absent: the paper's, `laplacian`).
    #[serde(default, skip_serializing_if = "is_laplacian")]
    pub law: Law,
    /// Kuwabara–Kono's τ (µs; absent: 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub tau_us: f64,
    /// The chain (as in the manifest; its fields are keys of the truth file itself).
    #[serde(flatten)]
    pub chain: ChainSpec,
    /// What the manifest adds for any crystal (absent: the uniform chain).
    #[serde(default, skip_serializing_if = "Crystal::is_uniform")]
    pub crystal: Crystal,
    /// The settings as given (`record_us` may be `null`: the default length).
    pub settings: SynthSettings,
    /// The seed of this experiment's random streams (= `settings.seed`).
    pub seed: u64,
    /// The realised record length (µs, file axis).
    pub record_us: f64,
    /// Samples per sensor.
    pub samples: usize,
    /// The largest clean force over all sensors and samples (N): σ's reference.
    pub clean_peak_n: f64,
    /// The noise's (marginal) standard deviation σ (N).
    pub noise_sigma_n: f64,
    /// `t_true_us = time_us + trigger_offset_us`.
    pub time_convention: String,
    /// `F = round(gain · F_clean(t_true) + baseline + N(0, σ²), resolution)`, or with the
    /// lab-recording impairments the model with the RC high-pass and AR(1) noise.
    pub signal_model: String,
    /// The impact velocity simulated (m/s), when it differs from the stated one
    /// (`settings.velocity_error` ≠ 0; absent: both are `impact_velocity_m_s`, the chain's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impact_velocity_true_m_s: Option<f64>,
    /// The impact velocity the manifest states (m/s), when it differs from the simulated one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impact_velocity_stated_m_s: Option<f64>,
    /// The true RC time constant of the sensors (µs; absent: ideal sensors). The stated one
    /// is in the manifest (`settings.rc_stated_us`, else this).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rc_us: Option<f64>,
    /// The noise's lag-1 correlation ρ (AR(1); absent: 0, white noise).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub noise_rho: f64,
    /// Per sensor, in column order.
    pub sensors: Vec<SensorTruth>,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn is_laplacian(l: &Law) -> bool {
    *l == Law::Laplacian
}

impl Truth {
    /// The impact velocity the chain was simulated at (m/s).
    pub fn true_velocity(&self) -> f64 {
        self.impact_velocity_true_m_s
            .unwrap_or(self.chain.impact_velocity_m_s)
    }

    /// The parameters of the clean signal.
    pub fn params(&self) -> Params {
        let theta: Vec<f64> = self
            .law
            .params()
            .iter()
            .map(|p| match p {
                LawParam::Alpha => self.alpha,
                LawParam::Gamma => self.gamma,
                LawParam::Tau => self.tau_us,
            })
            .collect();
        Params::of_law(self.law, &theta).expect("one value per parameter of the law")
    }

    /// The truth as pretty JSON (a trailing newline).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("a Truth always serialises");
        s.push('\n');
        s
    }

    /// Parses a truth file's text; `path` is only used in messages.
    pub fn from_json(text: &str, path: &Path) -> Result<Truth, SynthError> {
        serde_json::from_str(text).map_err(|e| SynthError::BadTruth {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    /// Reads a truth file.
    pub fn load(path: &Path) -> Result<Truth, SynthError> {
        let text = std::fs::read_to_string(path).map_err(|source| SynthError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json(&text, path)
    }

    /// The truth file of a manifest: `NAME.truth.json` beside `NAME.toml`.
    pub fn path_for_manifest(manifest: &Path) -> PathBuf {
        let stem = manifest
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        manifest.with_file_name(format!("{stem}{TRUTH_SUFFIX}"))
    }
}
