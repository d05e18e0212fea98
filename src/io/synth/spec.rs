//! What to synthesise ([`SynthSpec`]: the chain and its sensors), how to degrade the clean
//! signal ([`SynthSettings`]; the recording model of the [module](super) documentation), and
//! why it could not be done ([`SynthError`]).
//!
//! The settings' field names are also the truth file's JSON keys and, with `-` for `_`, the
//! `granfit synth` flags (`noise_frac` is `--noise`).

use super::paper::{PAPER_BEADS, PAPER_SENSORS};
use crate::chain::material::Material;
use crate::chain::scene::Scene;
use crate::chain::simulate::SimError;
use crate::io::{ChainSpec, Experiment, LoadError};
use crate::limits::{self, LimitError};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// What to synthesise: the chain (as a manifest describes it) and the sensor beads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthSpec {
    /// Experiment name: the files' stem. Letters, digits, `-`, `_` and `.` (not first).
    pub name: String,
    /// The chain and its impact.
    #[serde(flatten)]
    pub chain: ChainSpec,
    /// Sensor beads (1..=N), in column order.
    pub sensors: Vec<usize>,
}

impl SynthSpec {
    /// The paper's set-up: 70 beads of radius 2.38 mm, a wall, sensors at [`PAPER_SENSORS`].
    pub fn paper(name: &str, material: Material, impact_velocity_m_s: f64) -> Self {
        SynthSpec {
            name: name.to_string(),
            chain: ChainSpec::new(material, PAPER_BEADS, impact_velocity_m_s),
            sensors: PAPER_SENSORS.to_vec(),
        }
    }

    /// The chain of an experiment (its traces are ignored), recorded at `sensors`.
    pub fn from_experiment(exp: &Experiment, name: &str, sensors: Vec<usize>) -> Self {
        SynthSpec {
            name: name.to_string(),
            chain: exp.chain.clone(),
            sensors,
        }
    }

    /// The scene to simulate: see [`ChainSpec::scene`].
    pub fn scene(&self) -> Scene {
        self.chain.scene()
    }

    /// The name `granfit synth` gives an experiment without `--name`:
    /// `<material>-<velocity with '.' as 'p'>`, e.g. `steel-1p77` (`synth-…` for a material
    /// without a usable name).
    pub fn default_name(&self) -> String {
        let material: String = self
            .chain
            .material
            .name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let material = if material.is_empty() {
            "synth".to_string()
        } else {
            material
        };
        format!(
            "{material}-{}",
            self.chain.impact_velocity_m_s.to_string().replace('.', "p")
        )
    }

    /// Checks the name, the scene and the sensors.
    pub fn validate(&self) -> Result<(), SynthError> {
        validate_name(&self.name)?;
        // Bounded before the scene (a bead each) is built.
        limits::check_beads("beads", self.chain.beads)?;
        self.scene().validate().map_err(SimError::from)?;
        if self.sensors.is_empty() {
            return Err(invalid("sensors", "[]", "at least one sensor bead"));
        }
        let beads = self.chain.beads;
        let mut seen = std::collections::HashSet::new();
        for &b in &self.sensors {
            if b < 1 || b > beads {
                return Err(SynthError::Invalid {
                    field: "sensors",
                    value: b.to_string(),
                    expected: format!("a bead in 1..={beads}"),
                });
            }
            if !seen.insert(b) {
                return Err(invalid("sensors", &b.to_string(), "distinct sensor beads"));
            }
        }
        Ok(())
    }
}

/// Recorded time after the farthest sensor's pulse peak in the default record length (µs).
pub const TAIL_US: f64 = 100.0;

/// How to degrade the clean signal; see the module documentation for the model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SynthSettings {
    /// Sampling interval (µs; default 0.2).
    pub step_us: f64,
    /// Last recorded time (µs, file axis; default `None`: the farthest sensor's pulse peak plus
    /// [`TAIL_US`], found by simulating).
    pub record_us: Option<f64>,
    /// White-noise σ as a fraction of the largest clean peak over all sensors (default 0.01).
    pub noise_frac: f64,
    /// Standard deviation of the per-sensor gain, drawn from N(1, gain_sd) (default 0).
    pub gain_sd: f64,
    /// Mean baseline offset added to every sensor (N; default 0).
    pub baseline_n: f64,
    /// Spread of the per-sensor baseline, drawn from N(baseline_n, baseline_sd_n) (N; default 0).
    pub baseline_sd_n: f64,
    /// True time of the recorder's zero (µs; default 0): `t_true = time_us + trigger_offset_us`.
    pub trigger_offset_us: f64,
    /// Forces are rounded to a multiple of this (N; default 1e-4, the files' precision; 0: none).
    pub resolution_n: f64,
    /// Relative tolerance of the clean simulation (default 1e-10, tighter than a fit needs).
    pub rtol: f64,
    /// Seed of every random draw (default 1).
    pub seed: u64,
    /// Relative error of the stated impact velocity (default 0): the chain is simulated at
    /// `v_true = v_stated · (1 + velocity_error)` while the manifest states the spec's
    /// `v_stated`. In (−1, 1].
    #[serde(default, skip_serializing_if = "is_zero")]
    pub velocity_error: f64,
    /// Stated standard uncertainty of the impact velocity, written into the manifest as
    /// `impact_velocity_sd_m_s` (m/s; default none: not written). In (0, v_stated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_sd_m_s: Option<f64>,
    /// True RC time constant of the sensors' first-order high-pass (µs; default none: ideal
    /// sensors). The clean force goes through it (from t = 0) before gains, baselines and noise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rc_us: Option<f64>,
    /// RC stated in the manifest as `[sensors] rc_us` (µs; default: `rc_us`, the true one;
    /// none without it). May differ from the true RC, or be stated for ideal sensors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rc_stated_us: Option<f64>,
    /// Stated standard uncertainty of the RC, `[sensors] rc_sd_us` (µs; default none: not
    /// written). Needs a stated RC.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rc_sd_us: Option<f64>,
    /// Lag-1 correlation ρ of the AR(1) noise `e_k = ρ e_{k−1} + sqrt(1 − ρ²) σ w_k`, started
    /// stationary (`e_0 = σ w_0`), so its marginal standard deviation is σ (default 0: white).
    /// |ρ| < 1.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub noise_rho: f64,
    /// Stated calibration uncertainty of every sensor's gain, `[sensors] gain_sd` (default
    /// none: not written; the true gain spread is `gain_sd`). In (0, 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gain_sd_stated: Option<f64>,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl Default for SynthSettings {
    fn default() -> Self {
        SynthSettings {
            step_us: 0.2,
            record_us: None,
            noise_frac: 0.01,
            gain_sd: 0.0,
            baseline_n: 0.0,
            baseline_sd_n: 0.0,
            trigger_offset_us: 0.0,
            resolution_n: 1e-4,
            rtol: 1e-10,
            seed: 1,
            velocity_error: 0.0,
            velocity_sd_m_s: None,
            rc_us: None,
            rc_stated_us: None,
            rc_sd_us: None,
            noise_rho: 0.0,
            gain_sd_stated: None,
        }
    }
}

impl SynthSettings {
    /// Checks every field; the error names the field and its value.
    pub fn validate(&self) -> Result<(), SynthError> {
        self.validate_grid()?;
        self.validate_degradation()?;
        self.validate_solver()?;
        self.validate_lab()
    }

    /// The sampling interval and the record length.
    fn validate_grid(&self) -> Result<(), SynthError> {
        let s = self;
        check(
            s.step_us.is_finite() && s.step_us > 0.0 && s.step_us <= 1e4,
            "step_us",
            s.step_us,
            "a sampling interval in (0, 10000] µs",
        )?;
        limits::check_step_us("step_us", s.step_us)?;
        if let Some(r) = s.record_us {
            check(
                r.is_finite() && r >= s.step_us && r / s.step_us <= 1e8,
                "record_us",
                r,
                "a record length of at least one step and at most 1e8 steps (µs)",
            )?;
        }
        Ok(())
    }

    /// The noise level, gains, baselines, trigger offset and resolution.
    fn validate_degradation(&self) -> Result<(), SynthError> {
        let s = self;
        check(
            s.noise_frac.is_finite() && (0.0..1.0).contains(&s.noise_frac),
            "noise_frac",
            s.noise_frac,
            "a fraction of the peak in [0, 1)",
        )?;
        check(
            s.gain_sd.is_finite() && (0.0..=0.2).contains(&s.gain_sd),
            "gain_sd",
            s.gain_sd,
            "a gain standard deviation in [0, 0.2]",
        )?;
        check(
            s.baseline_n.is_finite(),
            "baseline_n",
            s.baseline_n,
            "a finite offset in N",
        )?;
        check(
            s.baseline_sd_n.is_finite() && s.baseline_sd_n >= 0.0,
            "baseline_sd_n",
            s.baseline_sd_n,
            "a finite standard deviation ≥ 0 N",
        )?;
        check(
            s.trigger_offset_us.is_finite() && s.trigger_offset_us.abs() <= 1e7,
            "trigger_offset_us",
            s.trigger_offset_us,
            "a finite offset, |offset| ≤ 1e7 µs",
        )?;
        check(
            s.resolution_n.is_finite() && s.resolution_n >= 0.0,
            "resolution_n",
            s.resolution_n,
            "a finite resolution ≥ 0 N",
        )
    }

    /// The clean simulation's tolerance.
    fn validate_solver(&self) -> Result<(), SynthError> {
        let s = self;
        check(
            s.rtol.is_finite() && s.rtol > 0.0 && s.rtol < 1e-3,
            "rtol",
            s.rtol,
            "a relative tolerance in (0, 1e-3)",
        )?;
        limits::check_rtol("rtol", s.rtol, 1e-3)?;
        Ok(())
    }

    /// The lab-recording impairments and the stated uncertainties: velocity error, RC, AR(1)
    /// noise, stated gain spread.
    fn validate_lab(&self) -> Result<(), SynthError> {
        let s = self;
        check(
            s.velocity_error.is_finite() && s.velocity_error > -1.0 && s.velocity_error <= 1.0,
            "velocity_error",
            s.velocity_error,
            "a relative error in (-1, 1]",
        )?;
        if let Some(sd) = s.velocity_sd_m_s {
            check(
                sd.is_finite() && sd > 0.0,
                "velocity_sd_m_s",
                sd,
                "a finite standard uncertainty > 0 m/s",
            )?;
        }
        let positive_time = |field: &'static str, v: Option<f64>| match v {
            Some(t) => check(
                t.is_finite() && t > 0.0 && t <= 1e9,
                field,
                t,
                "a finite time constant in (0, 1e9] µs",
            ),
            None => Ok(()),
        };
        positive_time("rc_us", s.rc_us)?;
        positive_time("rc_stated_us", s.rc_stated_us)?;
        positive_time("rc_sd_us", s.rc_sd_us)?;
        if let (Some(sd), None) = (s.rc_sd_us, s.stated_rc_us()) {
            return Err(invalid(
                "rc_sd_us",
                &sd.to_string(),
                "a stated RC as well (rc_us or rc_stated_us)",
            ));
        }
        check(
            s.noise_rho.is_finite() && s.noise_rho.abs() < 1.0,
            "noise_rho",
            s.noise_rho,
            "a lag-1 correlation with |rho| < 1",
        )?;
        if let Some(g) = s.gain_sd_stated {
            check(
                g.is_finite() && g > 0.0 && g < 0.5,
                "gain_sd_stated",
                g,
                "a stated gain standard deviation in (0, 0.5)",
            )?;
        }
        Ok(())
    }

    /// Checks the settings that depend on the chain: the stated velocity uncertainty must be
    /// below the stated velocity `v_stated_m_s` (as the loader requires).
    pub fn validate_for(&self, v_stated_m_s: f64) -> Result<(), SynthError> {
        self.validate()?;
        if let Some(sd) = self.velocity_sd_m_s {
            if sd >= v_stated_m_s {
                return Err(invalid(
                    "velocity_sd_m_s",
                    &sd.to_string(),
                    &format!("an uncertainty below the stated velocity {v_stated_m_s} m/s"),
                ));
            }
        }
        Ok(())
    }

    /// The RC the manifest states: `rc_stated_us`, else the true `rc_us`, else none.
    pub fn stated_rc_us(&self) -> Option<f64> {
        self.rc_stated_us.or(self.rc_us)
    }

    /// The impact velocity simulated for a stated one: `v_stated · (1 + velocity_error)`.
    pub fn true_velocity(&self, v_stated_m_s: f64) -> f64 {
        if self.velocity_error == 0.0 {
            v_stated_m_s
        } else {
            v_stated_m_s * (1.0 + self.velocity_error)
        }
    }

    /// Whether none of the lab-recording impairments (velocity error, RC, AR(1) noise) and none
    /// of the stated uncertainties is on: the recording model and the files are then exactly
    /// those of the plain model (white noise, ideal sensors, the stated velocity).
    pub fn is_plain(&self) -> bool {
        let d = SynthSettings::default();
        self.velocity_error == 0.0
            && self.velocity_sd_m_s.is_none()
            && self.rc_us.is_none()
            && self.rc_stated_us.is_none()
            && self.rc_sd_us.is_none()
            && self.noise_rho == d.noise_rho
            && self.gain_sd_stated.is_none()
    }
}

/// Why a synthetic experiment could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A spec or settings value outside its range.
    #[error("{field} = {value} is not allowed (expected {expected})")]
    Invalid {
        /// The spec's or the settings' field (`sensors`, `noise_frac`, …).
        field: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        expected: String,
    },
    /// The simulation of the clean signal failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A size beyond the [`limits`](crate::limits) (sampling interval, samples × sensors,
    /// tolerance, beads), refused before any work.
    #[error(transparent)]
    Limit(#[from] LimitError),
    /// For the default record length: the farthest sensor shows no pulse (a peak above 1 % of
    /// the largest force at the sensors) in a simulation of up to 10⁷ µs.
    #[error(
        "no pulse reached sensor bead {bead} within {until_us} µs (weak or over-damped chain?)"
    )]
    NoPulse {
        /// The sensor bead searched (the farthest).
        bead: usize,
        /// How far the search simulated (µs).
        until_us: f64,
    },
    /// The default record length is under one sampling step: the trigger offset is about as
    /// late as the farthest sensor's pulse peak plus [`TAIL_US`], or later.
    #[error(
        "the default record would end at {record_us} µs: the trigger offset {offset_us} µs is \
         later than the last pulse; give the record length (record_us, --record-us) explicitly"
    )]
    EmptyRecord {
        /// The default length, the farthest sensor's pulse peak minus the offset plus the tail,
        /// rounded to the grid (µs, file axis; < `step_us`).
        record_us: f64,
        /// `trigger_offset_us` (µs).
        offset_us: f64,
    },
    /// An output file exists and `force` is off.
    #[error("{} exists; refusing to overwrite it (use force)", .0.display())]
    Exists(PathBuf),
    /// A file or folder could not be read, created or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The manifest or the traces could not be written.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// A truth file's JSON does not parse as a `Truth`.
    #[error("{}: not a truth file: {message}", path.display())]
    BadTruth {
        /// The truth file.
        path: PathBuf,
        /// serde_json's message.
        message: String,
    },
}

/// `Ok` when `ok`, else the [`SynthError::Invalid`] of `field` = `v`.
fn check(ok: bool, field: &'static str, v: f64, expected: &str) -> Result<(), SynthError> {
    if ok {
        Ok(())
    } else {
        Err(invalid(field, &v.to_string(), expected))
    }
}

pub(super) fn invalid(field: &'static str, value: &str, expected: &str) -> SynthError {
    SynthError::Invalid {
        field,
        value: value.to_string(),
        expected: expected.to_string(),
    }
}

pub(super) fn validate_name(name: &str) -> Result<(), SynthError> {
    let ok_char = |c: char| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.');
    let ok = !name.is_empty()
        && name.len() <= 200
        && name.chars().all(ok_char)
        && !name.starts_with('.');
    if ok {
        Ok(())
    } else {
        Err(invalid(
            "name",
            &format!("{name:?}"),
            "a file stem of letters, digits, '-', '_' and '.', not starting with '.'",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        for ok in ["steel-01", "a", "x_1.2"] {
            assert!(validate_name(ok).is_ok(), "{ok}");
        }
        for bad in ["", ".hidden", "a/b", "a b", "..", "é"] {
            assert!(validate_name(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn default_names() {
        let spec = SynthSpec::paper("", Material::steel(), 1.77);
        assert_eq!(spec.default_name(), "steel-1p77");
    }
}
