//! Synthetic experiments: a scene and θ = (α, γ) in, a realistic recording out.
//!
//! [`synthesize`] simulates the clean sensor forces of a [`SynthSpec`] at [`Params`], then
//! degrades them the way a recording chain would, and returns the [`Experiment`] (manifest +
//! traces, loadable by [`crate::experiment::load_manifest`] once [`write`]n) together with the
//! [`Truth`]: every parameter and every random draw that made it.
//!
//! # The recording model
//!
//! For sensor bead `n` (gain `g_n`, baseline `b_n`) and recorded time `t` (the file's `time_us`):
//!
//! ```text
//! t_true        = t + trigger_offset_us                      (µs after the striker's first contact)
//! F_file(t; n)  = round_r( g_n · F_clean(t_true; n) + b_n + σ · ε(t; n) )
//! g_n           ~ N(1, gain_sd)            (redrawn if ≤ 0)
//! b_n           ~ N(baseline_n, baseline_sd_n)
//! ε(t; n)       ~ N(0, 1), independent for every sample and sensor (white)
//! σ             = noise_frac · max over sensors and samples of F_clean   (one σ per experiment)
//! round_r(x)    = x rounded to the nearest multiple of resolution_n (r = 0: no rounding)
//! ```
//!
//! * **Trigger offset.** `trigger_offset_us` is the true time of the recorder's zero: a positive
//!   offset is a late trigger, so every pulse appears `trigger_offset_us` *earlier* in the file
//!   than in a simulation read at the file's times. Samples at `t_true ≤ 0` read 0 N (the chain is
//!   at rest before impact) plus baseline and noise.
//! * **Noise level.** σ is a single level for the whole experiment, as an oscilloscope's noise
//!   floor is: `noise_frac` of the largest clean peak over all sensors (the first sensor's, on the
//!   paper's dissipative chains), so later, smaller pulses have a lower signal-to-noise ratio.
//!   The gain does not scale σ (the noise is the recorder's, added after the sensor).
//! * **Record length.** The recorded grid is `0, step_us, …, record_us`. By default `record_us`
//!   is the time, on the file's axis, of the first pulse peak at the farthest sensor (the largest
//!   bead index) plus [`TAIL_US`] = 100 µs, rounded up to the grid; the peak is found by
//!   simulating.
//! * **Determinism.** Every random stream is a [`StdRng`] seeded from the experiment's `seed`
//!   with a tag and the sensor's bead (see [`stream_seed`]): the gain and baseline of a sensor
//!   come from one stream, its noise from another, so the same seed gives the same bytes, and
//!   e.g. switching on a gain error does not change the noise. [`seed_from_name`] derives a
//!   per-experiment seed from a base seed and a name (the paper programme's seeds). StdRng is
//!   reproducible for a given version of `rand` (0.8 here).
//!
//! # Files ([`write`])
//!
//! In the output folder, for an experiment named `NAME`: `NAME.toml` (the manifest),
//! `NAME.csv` (the traces) and `NAME.truth.json` (the [`Truth`], JSON). The truth file is JSON,
//! not TOML, so that a folder of synthetic experiments is still a folder of manifests: the
//! loader takes every `*.toml` in a folder as a manifest.

use crate::experiment::{Experiment, LoadError, Traces};
use crate::material::{Material, PAPER_RADIUS_MM};
use crate::model::Params;
use crate::scene::Scene;
use crate::simulate::{Request, SimError, SimSettings, Simulator};
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The paper's impact velocities (m/s), one per experiment of a material.
pub const PAPER_VELOCITIES: [f64; 10] =
    [1.77, 1.77, 1.55, 1.55, 1.40, 1.40, 1.04, 1.04, 0.79, 0.79];
/// The paper's sensor beads.
pub const PAPER_SENSORS: [usize; 8] = [9, 16, 24, 31, 40, 50, 56, 63];
/// The paper's chain length.
pub const PAPER_BEADS: usize = 70;
/// The paper's Table I fits: (material preset, α, γ).
pub const PAPER_TABLE_I: [(&str, f64, f64); 3] = [
    ("steel", 1.81, -5.58),
    ("ptfe", 1.68, -1.56),
    ("brass", 1.85, -6.84),
];
/// Recorded time after the farthest sensor's pulse peak in the default record length (µs).
pub const TAIL_US: f64 = 100.0;
/// Suffix of the truth file beside `NAME.toml`: `NAME.truth.json`.
pub const TRUTH_SUFFIX: &str = ".truth.json";

/// What to synthesise: the chain (as a manifest describes it) and the sensor beads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SynthSpec {
    /// Experiment name: the files' stem. Letters, digits, `-`, `_` and `.` (not first).
    pub name: String,
    /// The chain's material (the striker's too).
    pub material: Material,
    /// N, the chain without the striker.
    pub beads: usize,
    /// Bead radius (mm).
    pub radius_mm: f64,
    /// Rigid wall after bead N.
    pub wall: bool,
    /// Striker speed (m/s).
    pub impact_velocity_m_s: f64,
    /// Sensor beads (1..=N), in column order.
    pub sensors: Vec<usize>,
}

impl SynthSpec {
    /// The paper's set-up: 70 beads of radius 2.38 mm, a wall, sensors at [`PAPER_SENSORS`].
    pub fn paper(name: &str, material: Material, impact_velocity_m_s: f64) -> Self {
        SynthSpec {
            name: name.to_string(),
            material,
            beads: PAPER_BEADS,
            radius_mm: PAPER_RADIUS_MM,
            wall: true,
            impact_velocity_m_s,
            sensors: PAPER_SENSORS.to_vec(),
        }
    }

    /// The chain of an experiment (its traces are ignored), recorded at `sensors`.
    pub fn from_experiment(exp: &Experiment, name: &str, sensors: Vec<usize>) -> Self {
        SynthSpec {
            name: name.to_string(),
            material: exp.material.clone(),
            beads: exp.beads,
            radius_mm: exp.radius_mm,
            wall: exp.wall,
            impact_velocity_m_s: exp.impact_velocity_m_s,
            sensors,
        }
    }

    /// The scene to simulate.
    pub fn scene(&self) -> Scene {
        Scene::uniform(
            self.material.clone(),
            self.beads,
            self.radius_mm,
            self.wall,
            self.impact_velocity_m_s,
        )
    }

    /// Checks the name, the scene and the sensors.
    pub fn validate(&self) -> Result<(), SynthError> {
        validate_name(&self.name)?;
        self.scene().validate().map_err(SimError::from)?;
        if self.sensors.is_empty() {
            return Err(invalid("sensors", "[]", "at least one sensor bead"));
        }
        let mut seen = std::collections::HashSet::new();
        for &b in &self.sensors {
            if b < 1 || b > self.beads {
                return Err(SynthError::Invalid {
                    field: "sensors",
                    value: b.to_string(),
                    expected: format!("a bead in 1..={}", self.beads),
                });
            }
            if !seen.insert(b) {
                return Err(invalid("sensors", &b.to_string(), "distinct sensor beads"));
            }
        }
        Ok(())
    }
}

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
        }
    }
}

impl SynthSettings {
    /// Checks every field; the error names the field and its value.
    pub fn validate(&self) -> Result<(), SynthError> {
        let s = self;
        let check = |ok: bool, field: &'static str, v: f64, expected: &str| {
            if ok {
                Ok(())
            } else {
                Err(invalid(field, &v.to_string(), expected))
            }
        };
        check(
            s.step_us.is_finite() && s.step_us > 0.0 && s.step_us <= 1e4,
            "step_us",
            s.step_us,
            "a sampling interval in (0, 10000] µs",
        )?;
        if let Some(r) = s.record_us {
            check(
                r.is_finite() && r >= s.step_us && r / s.step_us <= 1e8,
                "record_us",
                r,
                "a record length of at least one step and at most 1e8 steps (µs)",
            )?;
        }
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
        )?;
        check(
            s.rtol.is_finite() && s.rtol > 0.0 && s.rtol < 1e-3,
            "rtol",
            s.rtol,
            "a relative tolerance in (0, 1e-3)",
        )?;
        Ok(())
    }
}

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
    /// The manifest's and the traces' file names (beside the truth file).
    pub manifest: String,
    pub traces: String,
    /// The parameters of the clean signal.
    pub alpha: f64,
    pub gamma: f64,
    /// The chain (as in the manifest).
    pub material: Material,
    pub beads: usize,
    pub radius_mm: f64,
    pub wall: bool,
    pub impact_velocity_m_s: f64,
    /// The settings as given (`record_us` may be `null`: the default length).
    pub settings: SynthSettings,
    /// The seed of this experiment's random streams (= `settings.seed`).
    pub seed: u64,
    /// The realised record length (µs, file axis) and number of samples per sensor.
    pub record_us: f64,
    pub samples: usize,
    /// The largest clean force over all sensors and samples (N): σ's reference.
    pub clean_peak_n: f64,
    /// The white-noise standard deviation (N).
    pub noise_sigma_n: f64,
    /// `t_true_us = time_us + trigger_offset_us`.
    pub time_convention: String,
    /// `F = round(gain · F_clean(t_true) + baseline + N(0, σ²), resolution)`.
    pub signal_model: String,
    /// Per sensor, in column order.
    pub sensors: Vec<SensorTruth>,
}

impl Truth {
    /// The parameters of the clean signal.
    pub fn params(&self) -> Params {
        Params::new(self.alpha, self.gamma)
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

/// Why a synthetic experiment could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error("{field} = {value} is not allowed (expected {expected})")]
    Invalid {
        field: &'static str,
        value: String,
        expected: String,
    },
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(
        "no pulse reached sensor bead {bead} within {until_us} µs (weak or over-damped chain?)"
    )]
    NoPulse { bead: usize, until_us: f64 },
    #[error(
        "the default record would end at {record_us} µs: the trigger offset {offset_us} µs is \
         later than the last pulse; give the record length (record_us, --record-us) explicitly"
    )]
    EmptyRecord { record_us: f64, offset_us: f64 },
    #[error("{} exists; refusing to overwrite it (use force)", .0.display())]
    Exists(PathBuf),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Load(#[from] LoadError),
    #[error("{}: not a truth file: {message}", path.display())]
    BadTruth { path: PathBuf, message: String },
}

fn invalid(field: &'static str, value: &str, expected: &str) -> SynthError {
    SynthError::Invalid {
        field,
        value: value.to_string(),
        expected: expected.to_string(),
    }
}

fn validate_name(name: &str) -> Result<(), SynthError> {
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

/// SplitMix64's output function: a bijective 64-bit mixer.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Tag of the per-sensor gain-and-baseline stream.
pub const STREAM_CALIBRATION: u64 = 1;
/// Tag of the per-sensor noise stream.
pub const STREAM_NOISE: u64 = 2;

/// The seed of random stream `tag` of sensor `bead` in an experiment seeded with `seed`.
pub fn stream_seed(seed: u64, tag: u64, bead: usize) -> u64 {
    mix(mix(mix(seed) ^ tag) ^ bead as u64)
}

/// A per-experiment seed from a base seed and the experiment's name (FNV-1a of the name,
/// mixed with the base): the paper programme's seeds. Kept below 2^53 so that any JSON reader
/// reads the truth file's seed exactly.
pub fn seed_from_name(base: u64, name: &str) -> u64 {
    let mut h: u64 = 0xCBF2_9CE4_8422_2325;
    for b in name.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    }
    mix(h ^ mix(base)) >> 11
}

/// Index of the first pulse's peak in `f`: the running maximum up to the first sample that falls
/// below half of it, once the maximum exceeds `threshold`. `None` if the trace never drops so.
pub fn first_pulse_peak(f: &[f64], threshold: f64) -> Option<usize> {
    let (mut m, mut im) = (f64::NEG_INFINITY, 0);
    for (i, &x) in f.iter().enumerate() {
        if x > m {
            m = x;
            im = i;
        } else if m > threshold && x < 0.5 * m {
            return Some(im);
        }
    }
    None
}

/// Longest simulated time when looking for the farthest sensor's pulse (µs).
const MAX_SEARCH_US: f64 = 1e7;

/// True time (µs) of the first pulse peak at sensor `bead`, found by simulating on a grid of
/// `grid_us` over growing horizons. The peak counts once it exceeds 1% of the largest force at
/// any of `sensors` so far.
fn pulse_arrival_us(
    sim: &mut Simulator,
    params: Params,
    sensors: &[usize],
    bead: usize,
    grid_us: f64,
) -> Result<f64, SynthError> {
    let j = sensors.iter().position(|&b| b == bead).unwrap_or(0);
    let mut until = 200.0;
    loop {
        let req = Request::grid(sensors.to_vec(), until, grid_us, false);
        let s = sim.run(params, &req)?;
        let overall = s.force.max();
        let col: Vec<f64> = s.force.column(j).iter().copied().collect();
        if let Some(i) = first_pulse_peak(&col, 0.01 * overall) {
            return Ok(s.times_us[i]);
        }
        if until >= MAX_SEARCH_US {
            return Err(SynthError::NoPulse {
                bead,
                until_us: until,
            });
        }
        until = (until * 2.0).min(MAX_SEARCH_US);
    }
}

/// Rounds to a multiple of `res` (none for 0), writing k/10^d exactly for decimal resolutions
/// so that the files print `12.3456`, never `12.345600000000001`; never returns −0.
fn quantize(x: f64, res: f64) -> f64 {
    if res <= 0.0 {
        return x + 0.0;
    }
    let inv = 1.0 / res;
    let q = if inv >= 1.0 && (inv - inv.round()).abs() < 1e-9 * inv {
        let inv = inv.round();
        (x * inv).round() / inv
    } else {
        (x / res).round() * res
    };
    q + 0.0
}

/// Simulates `spec` at `params` and degrades the signal per `settings` (module documentation).
/// The experiment's `manifest_path` is `NAME.toml` and its `traces_path` `NAME.csv`, both
/// relative: [`write`] places them in a folder.
pub fn synthesize(
    spec: &SynthSpec,
    params: Params,
    settings: &SynthSettings,
) -> Result<(Experiment, Truth), SynthError> {
    spec.validate()?;
    settings.validate()?;
    params.validate().map_err(SimError::from)?;
    let s = settings;
    let sim_settings = SimSettings {
        rtol: s.rtol,
        ..SimSettings::default()
    };
    let mut sim = Simulator::new(&spec.scene(), sim_settings)?;

    let record_us = match s.record_us {
        Some(r) => r,
        None => {
            let farthest = spec.sensors.iter().copied().max().unwrap_or(1);
            let grid = s.step_us.min(1.0);
            let arrival = pulse_arrival_us(&mut sim, params, &spec.sensors, farthest, grid)?;
            let end = arrival - s.trigger_offset_us + TAIL_US;
            let n = (end / s.step_us - 1e-9).ceil();
            let r = (n * s.step_us * 1e9).round() / 1e9;
            if r < s.step_us {
                return Err(SynthError::EmptyRecord {
                    record_us: r,
                    offset_us: s.trigger_offset_us,
                });
            }
            r
        }
    };

    let grid = Request::grid(spec.sensors.clone(), record_us, s.step_us, false);
    let time_us = grid.times_us.clone();
    let req = Request {
        times_us: time_us.iter().map(|t| t + s.trigger_offset_us).collect(),
        ..grid
    };
    let clean = sim.run(params, &req)?;
    let clean_peak = clean.force.max().max(0.0);
    let sigma = s.noise_frac * clean_peak;

    let mut forces = Vec::with_capacity(spec.sensors.len());
    let mut sensors = Vec::with_capacity(spec.sensors.len());
    for (j, &bead) in spec.sensors.iter().enumerate() {
        let col: Vec<f64> = clean.force.column(j).iter().copied().collect();
        let mut cal = StdRng::seed_from_u64(stream_seed(s.seed, STREAM_CALIBRATION, bead));
        let gain = loop {
            let z: f64 = StandardNormal.sample(&mut cal);
            let g = 1.0 + s.gain_sd * z;
            if g > 0.0 {
                break g;
            }
        };
        let zb: f64 = StandardNormal.sample(&mut cal);
        let baseline = s.baseline_n + s.baseline_sd_n * zb;
        let mut noise = StdRng::seed_from_u64(stream_seed(s.seed, STREAM_NOISE, bead));
        let recorded: Vec<f64> = col
            .iter()
            .map(|&c| {
                let e: f64 = StandardNormal.sample(&mut noise);
                quantize(gain * c + baseline + sigma * e, s.resolution_n)
            })
            .collect();
        let i_peak = first_pulse_peak(&col, 0.01 * clean_peak).unwrap_or_else(|| {
            col.iter()
                .enumerate()
                .fold(0, |best, (i, &x)| if x > col[best] { i } else { best })
        });
        sensors.push(SensorTruth {
            bead,
            gain,
            baseline_n: baseline,
            clean_peak_n: col.get(i_peak).copied().unwrap_or(0.0),
            clean_peak_time_us: time_us.get(i_peak).copied().unwrap_or(0.0),
        });
        forces.push(recorded);
    }

    let manifest = format!("{}.toml", spec.name);
    let traces_file = format!("{}.csv", spec.name);
    let traces = Traces {
        time_us: time_us.clone(),
        beads: spec.sensors.clone(),
        forces,
    };
    let experiment = Experiment {
        name: spec.name.clone(),
        manifest_path: PathBuf::from(&manifest),
        material: spec.material.clone(),
        beads: spec.beads,
        radius_mm: spec.radius_mm,
        wall: spec.wall,
        impact_velocity_m_s: spec.impact_velocity_m_s,
        traces_path: Some(PathBuf::from(&traces_file)),
        traces: Some(traces),
    };
    let truth = Truth {
        granfit_version: env!("CARGO_PKG_VERSION").to_string(),
        name: spec.name.clone(),
        manifest,
        traces: traces_file,
        alpha: params.alpha,
        gamma: params.gamma,
        material: spec.material.clone(),
        beads: spec.beads,
        radius_mm: spec.radius_mm,
        wall: spec.wall,
        impact_velocity_m_s: spec.impact_velocity_m_s,
        settings: *s,
        seed: s.seed,
        record_us,
        samples: time_us.len(),
        clean_peak_n: clean_peak,
        noise_sigma_n: sigma,
        time_convention: "t_true_us = time_us + trigger_offset_us".to_string(),
        signal_model: "F = round(gain * F_clean(t_true) + baseline_n + N(0, noise_sigma_n^2), \
                       resolution_n); noise white, independent per sample and sensor"
            .to_string(),
        sensors,
    };
    Ok((experiment, truth))
}

/// Where [`write`] puts experiment `name` in `dir`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutputPaths {
    pub manifest: PathBuf,
    pub traces: PathBuf,
    pub truth: PathBuf,
}

impl OutputPaths {
    /// `dir/NAME.toml`, `dir/NAME.csv`, `dir/NAME.truth.json`.
    pub fn new(dir: &Path, name: &str) -> Self {
        OutputPaths {
            manifest: dir.join(format!("{name}.toml")),
            traces: dir.join(format!("{name}.csv")),
            truth: dir.join(format!("{name}{TRUTH_SUFFIX}")),
        }
    }

    /// The three paths.
    pub fn all(&self) -> [&Path; 3] {
        [&self.manifest, &self.traces, &self.truth]
    }

    /// The first of the three that exists.
    pub fn existing(&self) -> Option<&Path> {
        self.all().into_iter().find(|p| p.exists())
    }
}

/// Writes a synthetic experiment into `dir` (created if missing): manifest, traces and truth
/// (see [`OutputPaths`]). Refuses, before writing anything, if any of the three exists, unless
/// `force`.
pub fn write(
    dir: &Path,
    exp: &Experiment,
    truth: &Truth,
    force: bool,
) -> Result<OutputPaths, SynthError> {
    validate_name(&exp.name)?;
    let paths = OutputPaths::new(dir, &exp.name);
    if !force {
        if let Some(p) = paths.existing() {
            return Err(SynthError::Exists(p.to_path_buf()));
        }
    }
    std::fs::create_dir_all(dir).map_err(|source| SynthError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut e = exp.clone();
    e.manifest_path = paths.manifest.clone();
    e.traces_path = Some(paths.traces.clone());
    e.save()?;
    let mut t = truth.clone();
    t.manifest = format!("{}.toml", exp.name);
    t.traces = format!("{}.csv", exp.name);
    std::fs::write(&paths.truth, t.to_json()).map_err(|source| SynthError::Io {
        path: paths.truth.clone(),
        source,
    })?;
    Ok(paths)
}

/// One experiment of the paper's programme.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperExperiment {
    pub spec: SynthSpec,
    pub params: Params,
    /// [`seed_from_name`] of the base seed and the name.
    pub seed: u64,
}

/// The paper's programme: for steel, PTFE and brass (in that order) ten experiments at
/// [`PAPER_VELOCITIES`], named `steel-01` … `brass-10`, on the paper's chain, at the Table I
/// parameters, seeded by [`seed_from_name`]`(base_seed, name)`.
pub fn paper_programme(base_seed: u64) -> Vec<PaperExperiment> {
    let mut out = Vec::new();
    for (material, alpha, gamma) in PAPER_TABLE_I {
        let m = Material::preset(material).expect("Table I names presets");
        for (i, &v) in PAPER_VELOCITIES.iter().enumerate() {
            let name = format!("{material}-{:02}", i + 1);
            out.push(PaperExperiment {
                seed: seed_from_name(base_seed, &name),
                spec: SynthSpec::paper(&name, m.clone(), v),
                params: Params::new(alpha, gamma),
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantize_prints_short() {
        for x in [12.345_678_9, -0.000_04, 23.456_75, 1e-9, -3.3] {
            let q = quantize(x, 1e-4);
            let s = q.to_string();
            let decimals = s.split('.').nth(1).map_or(0, str::len);
            assert!(decimals <= 4, "{x} -> {s}");
            assert!((q - x).abs() <= 0.5e-4 + 1e-12);
            assert!(!s.starts_with("-0") || s.len() > 2, "{s}");
        }
        assert_eq!(quantize(-0.00001, 1e-4).to_string(), "0");
        assert_eq!(quantize(1.23456, 0.0), 1.23456);
        assert!((quantize(1.26, 0.25) - 1.25).abs() < 1e-15);
    }

    #[test]
    fn first_pulse() {
        let f = [0.0, 0.1, 1.0, 3.0, 2.0, 1.0, 0.5, 4.0, 5.0];
        assert_eq!(first_pulse_peak(&f, 0.5), Some(3));
        assert_eq!(first_pulse_peak(&f, 10.0), None);
        assert_eq!(first_pulse_peak(&[0.0, 1.0, 2.0], 0.5), None);
    }

    #[test]
    fn seeds_differ() {
        assert_ne!(seed_from_name(1, "steel-01"), seed_from_name(1, "steel-02"));
        assert_ne!(seed_from_name(1, "steel-01"), seed_from_name(2, "steel-01"));
        assert_ne!(
            stream_seed(1, STREAM_NOISE, 9),
            stream_seed(1, STREAM_NOISE, 16)
        );
        assert_ne!(
            stream_seed(1, STREAM_NOISE, 9),
            stream_seed(1, STREAM_CALIBRATION, 9)
        );
    }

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
    fn programme() {
        let p = paper_programme(1);
        assert_eq!(p.len(), 30);
        assert_eq!(p[0].spec.name, "steel-01");
        assert_eq!(p[29].spec.name, "brass-10");
        assert_eq!(p[10].params, Params::new(1.68, -1.56));
        assert_eq!(p[19].spec.impact_velocity_m_s, 0.79);
    }
}
