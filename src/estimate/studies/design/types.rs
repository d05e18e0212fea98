//! What a design is told ([`DesignSettings`], [`NoiseModel`], [`DesignTarget`]) and what a
//! prediction says ([`Prediction`]: each parameter's predicted sd, the budget, the correlation,
//! the identifiability).

use crate::chain::law::{LawParam, Params};
use crate::io::Experiment;
use crate::settings::SettingsError;
use serde::Serialize;

/// The recording's noise: AR(1) per sensor, independent between sensors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NoiseModel {
    /// Marginal sd of every sample (N); `None`: `frac` of the largest clean peak.
    pub sd_n: Option<f64>,
    /// The sd as a fraction of the largest clean peak over the sensors (default 0.01), when
    /// `sd_n` is not given.
    pub frac: f64,
    /// Lag-1 correlation of successive samples (default 0: white noise).
    pub rho: f64,
}

impl Default for NoiseModel {
    fn default() -> Self {
        NoiseModel {
            sd_n: None,
            frac: 0.01,
            rho: 0.0,
        }
    }
}

/// What a design is judged by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DesignTarget {
    /// The predicted sd of α (default).
    #[default]
    Alpha,
    /// The predicted sd of γ.
    Gamma,
    /// The determinant of the law parameters' predicted covariance (D-optimality).
    Det,
}

/// A design to predict; see each field for its default.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignSettings {
    /// The law's parameters assumed (their truth for the prediction).
    pub params: Params,
    /// The noise model (default 1 % of the peak, white).
    pub noise: NoiseModel,
    /// Sensor beads (default: the scene's recorded sensors, else 9,16,24,31,40,50,56,63).
    pub sensors: Option<Vec<usize>>,
    /// Last recorded time (µs; default: the recording's, else the farthest sensor's peak +
    /// 100 µs).
    pub until_us: Option<f64>,
    /// Sampling interval (µs; default 0.2).
    pub step_us: f64,
    /// Impact velocities of a campaign (m/s; default: the manifest's alone).
    pub velocities: Option<Vec<f64>>,
    /// Shots per velocity (default 1).
    pub shots: usize,
    /// The stated sd of the impact velocity (m/s; default: the manifest's
    /// `impact_velocity_sd_m_s`), scaled with the velocity for a campaign's others.
    pub velocity_sd_m_s: Option<f64>,
    /// The stated sd of the sensor gains (default: the manifest's `[sensors]` `gain_sd`).
    pub gain_sd: Option<f64>,
    /// Largest acceptable sd per law parameter: a prediction above it is warned of (default
    /// none).
    pub tolerances: Vec<(LawParam, f64)>,
}

impl DesignSettings {
    /// The default design at the law parameters `params`.
    pub fn at(params: Params) -> Self {
        DesignSettings {
            params,
            noise: NoiseModel::default(),
            sensors: None,
            until_us: None,
            step_us: 0.2,
            velocities: None,
            shots: 1,
            velocity_sd_m_s: None,
            gain_sd: None,
            tolerances: Vec::new(),
        }
    }

    /// The impact velocities of the design on `scene`: its campaign's, else the manifest's.
    pub(super) fn velocities_of(&self, scene: &Experiment) -> Vec<f64> {
        self.velocities
            .clone()
            .unwrap_or_else(|| vec![scene.chain.impact_velocity_m_s])
    }

    /// `scene` with the stated uncertainties this design overrides.
    pub(super) fn stated(&self, scene: &Experiment) -> Experiment {
        let mut e = scene.clone();
        if let Some(sd) = self.velocity_sd_m_s {
            e.impact_velocity_sd_m_s = Some(sd);
        }
        if let Some(sd) = self.gain_sd {
            e.calibration.gain_sd = Some(sd);
        }
        e
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), SettingsError> {
        use crate::settings::require;
        let n = &self.noise;
        if let Some(sd) = n.sd_n {
            require(sd.is_finite() && sd > 0.0, "noise_n", sd, "> 0")?;
        }
        require(
            n.frac.is_finite() && n.frac > 0.0,
            "noise_frac",
            n.frac,
            "> 0",
        )?;
        require(n.rho.abs() < 1.0, "noise_rho", n.rho, "in (-1, 1)")?;
        require(self.shots >= 1, "shots", self.shots, ">= 1")?;
        let s = self.step_us;
        require(s.is_finite() && s > 0.0, "step_us", s, "> 0")?;
        if let Some(sd) = self.velocity_sd_m_s {
            require(sd.is_finite() && sd > 0.0, "velocity_sd_m_s", sd, "> 0")?;
        }
        if let Some(sd) = self.gain_sd {
            require(sd > 0.0 && sd < 0.5, "gain_sd", sd, "in (0, 0.5)")?;
        }
        for (q, t) in &self.tolerances {
            require(
                t.is_finite() && *t > 0.0,
                "tolerance",
                format!("{}={t}", q.name()),
                "> 0",
            )?;
        }
        if let Some(v) = &self.velocities {
            let ok = !v.is_empty() && v.iter().all(|v| v.is_finite() && *v > 0.0);
            require(ok, "velocities", format!("{v:?}"), "positive velocities")?;
        }
        Ok(())
    }
}

/// One parameter's prediction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PredictedParameter {
    /// Its name (as the fit's report names it).
    pub name: String,
    /// Its assumed value.
    pub value: f64,
    /// The standard deviation the fit would report.
    pub predicted_std: f64,
}

/// How a law parameter's predicted sd splits (as the fit's uncertainty budget): with every
/// nuisance held, and the growth when each group is fitted too.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct PredictedBudget {
    /// Every nuisance held at its value.
    pub statistical: f64,
    /// Growth from the velocities.
    pub velocity: Option<f64>,
    /// Growth from the gains.
    pub gains: Option<f64>,
    /// Growth from the RC constants.
    pub rc: Option<f64>,
    /// Growth from the trigger offsets.
    pub trigger: Option<f64>,
    /// The full prediction.
    pub total: f64,
}

/// The eigen-decomposition of the information matrix `Cov⁻¹` in relative parameters (each
/// divided by its magnitude; trigger offsets per µs), weakest first (empty: not computed).
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Identifiability {
    /// The parameters, in the eigenvectors' order.
    pub names: Vec<String>,
    /// The eigenvalues, ascending (1/relative variance along each eigenvector).
    pub eigenvalues: Vec<f64>,
    /// The eigenvectors, one per eigenvalue.
    pub eigenvectors: Vec<Vec<f64>>,
    /// The weakest combination in words.
    pub weakest: String,
}

/// A predicted design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Prediction {
    /// The sensors.
    pub sensors: Vec<usize>,
    /// The impact velocities (m/s).
    pub velocities: Vec<f64>,
    /// Shots per velocity.
    pub shots: usize,
    /// The noise sd used per shot (N).
    pub noise_sd_n: Vec<f64>,
    /// Every fitted parameter (the law's, then each shot's nuisances).
    pub parameters: Vec<PredictedParameter>,
    /// The law parameters' budgets, in slot order.
    pub budget: Vec<(String, PredictedBudget)>,
    /// Correlation matrix of the parameters.
    pub correlation: Vec<Vec<f64>>,
    /// Identifiability.
    pub identifiability: Identifiability,
    /// Parameters whose predicted sd exceeds their range (practically unidentifiable).
    pub warnings: Vec<String>,
}

impl Prediction {
    /// The predicted sd of the law parameter `q`.
    pub fn std_of(&self, q: LawParam) -> Option<f64> {
        self.parameters
            .iter()
            .find(|p| p.name == q.name())
            .map(|p| p.predicted_std)
    }

    /// The value of `target` (smaller is better): an sd, or the determinant of the law
    /// parameters' covariance (from their sds and correlation).
    pub fn merit(&self, target: DesignTarget) -> f64 {
        // A one-parameter law's only parameter stands for either.
        let first = self.parameters.first().map(|p| p.predicted_std);
        let sd = |q| self.std_of(q).or(first).unwrap_or(f64::INFINITY);
        match target {
            DesignTarget::Alpha => sd(LawParam::Alpha),
            DesignTarget::Gamma => sd(LawParam::Gamma),
            DesignTarget::Det => {
                let (a, g) = (sd(LawParam::Alpha), sd(LawParam::Gamma));
                let r = self.correlation.first().and_then(|c| c.get(1)).copied();
                a * a * g * g * (1.0 - r.unwrap_or(0.0).powi(2))
            }
        }
    }
}
