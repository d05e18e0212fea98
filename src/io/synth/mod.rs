//! Synthetic experiments: a scene and θ = (α, γ) in, a realistic recording out.
//!
//! [`synthesize`] simulates the clean sensor forces of a [`SynthSpec`] at [`Params`], then
//! degrades them the way a recording chain would, and returns the [`Experiment`] (manifest +
//! traces, loadable by [`crate::io::load_manifest`] once [`write()`]n) together with the
//! [`Truth`]: every parameter and every random draw that made it.
//!
//! # The recording model
//!
//! (Its settings on the command line: `docs/cli.md`, "`granfit synth`".)
//!
//! For sensor bead `n` (gain `g_n`, baseline `b_n`) and recorded time `t` (the file's `time_us`):
//!
//! ```text
//! t_true        = t + trigger_offset_us                      (µs after the striker's first contact)
//! F_file(t; n)  = round_r( g_n · y_n(t_true) + b_n + e_k(n) )   (sample k at time t)
//! y_n           = HP_τ(F_clean(·; n)), or F_clean(·; n) without rc_us
//! F_clean       simulated at v_true = v_stated · (1 + velocity_error)
//! g_n           ~ N(1, gain_sd)            (redrawn if ≤ 0)
//! b_n           ~ N(baseline_n, baseline_sd_n)
//! e_0 = σ w_0,  e_k = ρ e_{k−1} + sqrt(1 − ρ²) σ w_k,   w ~ N(0, 1) independent, ρ = noise_rho
//! σ             = noise_frac · max over sensors and samples of F_clean   (one σ per experiment)
//! round_r(x)    = x rounded to the nearest multiple of resolution_n (r = 0: no rounding)
//! ```
//!
//! With the defaults (no velocity error, no RC, ρ = 0) this is the plain model: white noise
//! `e_k = σ w_k`, ideal sensors, the stated velocity; the manifest and the truth file then hold
//! no key of those impairments.
//!
//! * **Impact velocity.** The manifest states `v_stated` (the spec's `impact_velocity_m_s`);
//!   the chain is simulated at `v_true` (no rebuild: [`Simulator::set_impact_velocity`]).
//!   `velocity_sd_m_s` is written into the manifest as `impact_velocity_sd_m_s`.
//! * **Sensor RC.** `HP_τ` is the piezo's first-order high-pass `τ y′ + y = τ F′`, `y(0) = 0`
//!   ([`Simulator::run_through_rc`], exact for a force linear between nodes), run from t = 0 on
//!   the simulation's nodes (the samples' true times, preceded by a `step_us` grid from 0 when
//!   the record starts late), before gains, baselines and noise. The manifest states
//!   `[sensors] rc_us` = `rc_stated_us` (default: the true `rc_us`) and `rc_sd_us`.
//! * **Gains.** The true gains are drawn with `gain_sd`; the manifest states `[sensors]
//!   gain_sd` = `gain_sd_stated` (the fit's prior), independently.
//! * **Noise.** AR(1) with lag-1 correlation ρ, started stationary, so its marginal standard
//!   deviation is σ whatever ρ; ρ = 0 is white noise, `e_k = σ w_k` exactly.
//!
//! * **Trigger offset.** `trigger_offset_us` is the true time of the recorder's zero: a positive
//!   offset is a late trigger, so every pulse appears `trigger_offset_us` *earlier* in the file
//!   than in a simulation read at the file's times. Samples at `t_true ≤ 0` read 0 N (the chain is
//!   at rest before impact; under a static load, its static force) plus baseline and noise.
//! * **Noise level.** σ is a single level for the whole experiment, as an oscilloscope's noise
//!   floor is: `noise_frac` of the largest clean peak over all sensors (the first sensor's, on the
//!   paper's dissipative chains), so later, smaller pulses have a lower signal-to-noise ratio.
//!   The gain does not scale σ (the noise is the recorder's, added after the sensor).
//! * **Record length.** The recorded grid is `0, step_us, …, record_us`. By default `record_us`
//!   is the time, on the file's axis, of the first pulse peak at the farthest sensor (the largest
//!   bead index) plus [`TAIL_US`] = 100 µs, rounded up to the grid; the peak is found by
//!   simulating.
//! * **Truth.** The truth file records every setting (those of the impairments only when set),
//!   the realised gains and baselines, and `impact_velocity_true_m_s`,
//!   `impact_velocity_stated_m_s` (when they differ), the true `rc_us` and `noise_rho` (when
//!   set).
//! * **Determinism.** Every random stream is a [`StdRng`] seeded from the experiment's `seed`
//!   with a tag and the sensor's bead (see [`stream_seed`]): the gain and baseline of a sensor
//!   come from one stream, its noise from another, so the same seed gives the same bytes, and
//!   e.g. switching on a gain error does not change the noise. [`seed_from_name`] derives a
//!   per-experiment seed from a base seed and a name (the paper programme's seeds). StdRng is
//!   reproducible for a given version of `rand` (0.8 here).
//!
//! # Files ([`write()`])
//!
//! In the output folder, for an experiment named `NAME`: `NAME.toml` (the manifest),
//! `NAME.csv` (the traces) and `NAME.truth.json` (the [`Truth`], JSON). The truth file is JSON,
//! not TOML, so that a folder of synthetic experiments is still a folder of manifests: the
//! loader takes every `*.toml` in a folder as a manifest.

mod paper;
mod seed;
mod spec;
mod truth;

pub use paper::{PAPER_BEADS, PAPER_SENSORS, PAPER_TABLE_I, PAPER_VELOCITIES};
pub use seed::{seed_from_name, stream_seed, STREAM_CALIBRATION, STREAM_NOISE};
pub use spec::{SynthError, SynthSettings, SynthSpec, TAIL_US};
pub use truth::{SensorTruth, Truth, TRUTH_SUFFIX};

use crate::chain::material::Material;
use crate::chain::model::{LawParam, Params};
use crate::chain::simulate::{Request, SimError, SimSettings, Simulator};
use crate::io::{same_file, Crystal, Experiment, SensorCalibration, Traces};
use crate::signal::pulse::first_pulse_peak;
use nalgebra::DMatrix;
use rand::rngs::StdRng;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use spec::validate_name;
use std::path::{Path, PathBuf};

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
        let req =
            Request::try_grid(sensors.to_vec(), until, grid_us, false).map_err(|e| match e {
                SimError::Limit(l) => SynthError::Limit(l.with_what(format!(
                    "the pulse search to {until} µs every {grid_us} µs (step_us = {grid_us})"
                ))),
                e => SynthError::Sim(e),
            })?;
        let s = sim.run(params, &req)?;
        // The wave only: a static load's reading (at t = 0) taken off.
        let wave =
            &s.force - DMatrix::from_fn(s.force.nrows(), s.force.ncols(), |_, c| s.force[(0, c)]);
        let overall = wave.max();
        let col: Vec<f64> = wave.column(j).iter().copied().collect();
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
/// relative: [`write()`] places them in a folder. The uniform chain:
/// [`synthesize_crystal`] with [`Crystal::default`].
pub fn synthesize(
    spec: &SynthSpec,
    params: Params,
    settings: &SynthSettings,
) -> Result<(Experiment, Truth), SynthError> {
    synthesize_crystal(spec, &Crystal::default(), params, settings)
}

/// [`synthesize`] for any crystal: the scene is `crystal`'s ([`Crystal::scene`] of the spec's
/// chain), and the experiment and the truth keep it (pattern, striker, wall contact, static
/// load), so its manifest states every key.
pub fn synthesize_crystal(
    spec: &SynthSpec,
    crystal: &Crystal,
    params: Params,
    settings: &SynthSettings,
) -> Result<(Experiment, Truth), SynthError> {
    let s = settings;
    let (mut sim, v_true) = simulator(spec, crystal, params, s)?;
    let record_us = match s.record_us {
        Some(r) => r,
        None => default_record_us(&mut sim, params, spec, s)?,
    };
    let grid = record_grid(spec, record_us, s)?;
    let time_us = grid.times_us.clone();
    let req = Request {
        times_us: time_us.iter().map(|t| t + s.trigger_offset_us).collect(),
        ..grid
    };
    let clean = sim.run(params, &req)?;
    let clean_peak = clean.force.max().max(0.0);
    let noise_std = s.noise_frac * clean_peak;
    // What the sensors read before gains, baselines and noise: the clean force, or with an RC
    // its high-pass from t = 0.
    let reading = match s.rc_us {
        Some(tau) => sim.run_through_rc(params, &req, tau)?.force,
        None => clean.force.clone(),
    };
    let (forces, sensors): (Vec<Vec<f64>>, Vec<SensorTruth>) = spec
        .sensors
        .iter()
        .enumerate()
        .map(|(j, &bead)| {
            let col: Vec<f64> = clean.force.column(j).iter().copied().collect();
            let read: Vec<f64> = reading.column(j).iter().copied().collect();
            record_sensor(&col, &read, &time_us, bead, noise_std, clean_peak, s)
        })
        .unzip();
    let recorded = Recorded {
        record_us,
        samples: time_us.len(),
        clean_peak_n: clean_peak,
        noise_sigma_n: noise_std,
        v_true,
        sensors,
    };
    let experiment = synthetic_experiment(spec, crystal, s, time_us, forces);
    Ok((experiment, truth(spec, crystal, params, s, recorded)))
}

/// The simulator of `spec`'s chain in `crystal` at the true impact velocity (returned with
/// it), after every check of the spec, the settings and the parameters.
fn simulator(
    spec: &SynthSpec,
    crystal: &Crystal,
    params: Params,
    s: &SynthSettings,
) -> Result<(Simulator, f64), SynthError> {
    spec.validate()?;
    let scene = crystal.scene(&spec.chain);
    scene.validate().map_err(SimError::from)?;
    let v_stated = spec.chain.impact_velocity_m_s;
    s.validate_for(v_stated)?;
    params.validate().map_err(SimError::from)?;
    let sim_settings = SimSettings {
        rtol: s.rtol,
        ..SimSettings::default()
    };
    let mut sim = Simulator::new(&scene, sim_settings)?;
    let v_true = s.true_velocity(v_stated);
    if v_true != v_stated {
        sim.set_impact_velocity(v_true)?;
    }
    Ok((sim, v_true))
}

/// The recorded grid `0, step_us, …, record_us` at the spec's sensors, bounded (samples ×
/// sensors) before it is built.
fn record_grid(spec: &SynthSpec, record_us: f64, s: &SynthSettings) -> Result<Request, SynthError> {
    Request::try_grid(spec.sensors.clone(), record_us, s.step_us, false).map_err(|e| match e {
        SimError::Limit(l) => SynthError::Limit(l.with_what(format!(
            "record_us = {} with step_us = {}",
            crate::limits::show(record_us),
            crate::limits::show(s.step_us)
        ))),
        e => SynthError::Sim(e),
    })
}

/// What a synthesis recorded besides the forces, for its [`Truth`].
struct Recorded {
    record_us: f64,
    samples: usize,
    clean_peak_n: f64,
    noise_sigma_n: f64,
    /// The impact velocity simulated (m/s).
    v_true: f64,
    sensors: Vec<SensorTruth>,
}

/// The synthetic experiment: `NAME.toml` stating the spec's chain, `crystal` and the
/// settings' stated uncertainties and RC, with the traces `forces` at `time_us` as `NAME.csv`.
fn synthetic_experiment(
    spec: &SynthSpec,
    crystal: &Crystal,
    s: &SynthSettings,
    time_us: Vec<f64>,
    forces: Vec<Vec<f64>>,
) -> Experiment {
    Experiment {
        name: spec.name.clone(),
        manifest_path: PathBuf::from(format!("{}.toml", spec.name)),
        chain: spec.chain.clone(),
        crystal: crystal.clone(),
        impact_velocity_sd_m_s: s.velocity_sd_m_s,
        calibration: SensorCalibration {
            gain_sd: s.gain_sd_stated,
            rc_us: s.stated_rc_us(),
            rc_sd_us: s.rc_sd_us,
            per_bead: Default::default(),
        },
        traces_path: Some(PathBuf::from(format!("{}.csv", spec.name))),
        traces: Some(Traces {
            time_us,
            beads: spec.sensors.clone(),
            forces,
        }),
    }
}

/// The truth of a synthesis of `spec` in `crystal` at `params` with settings `s`.
fn truth(
    spec: &SynthSpec,
    crystal: &Crystal,
    params: Params,
    s: &SynthSettings,
    recorded: Recorded,
) -> Truth {
    let (v_true, v_stated) = (recorded.v_true, spec.chain.impact_velocity_m_s);
    Truth {
        granfit_version: env!("CARGO_PKG_VERSION").to_string(),
        name: spec.name.clone(),
        manifest: format!("{}.toml", spec.name),
        traces: format!("{}.csv", spec.name),
        alpha: params.value(LawParam::Alpha),
        gamma: params.value(LawParam::Gamma),
        law: params.law(),
        tau_us: params.value(LawParam::Tau),
        chain: spec.chain.clone(),
        crystal: crystal.clone(),
        settings: *s,
        seed: s.seed,
        record_us: recorded.record_us,
        samples: recorded.samples,
        clean_peak_n: recorded.clean_peak_n,
        noise_sigma_n: recorded.noise_sigma_n,
        time_convention: "t_true_us = time_us + trigger_offset_us".to_string(),
        signal_model: signal_model(s),
        impact_velocity_true_m_s: (v_true != v_stated).then_some(v_true),
        impact_velocity_stated_m_s: (v_true != v_stated).then_some(v_stated),
        rc_us: s.rc_us,
        noise_rho: s.noise_rho,
        sensors: recorded.sensors,
    }
}

/// The truth file's `signal_model`: the plain model, or the one with the lab-recording
/// impairments.
fn signal_model(s: &SynthSettings) -> String {
    if s.is_plain() {
        "F = round(gain * F_clean(t_true) + baseline_n + N(0, noise_sigma_n^2), \
         resolution_n); noise white, independent per sample and sensor"
            .to_string()
    } else {
        "F = round(gain * HP_rc(F_clean)(t_true) + baseline_n + e, resolution_n); F_clean \
         simulated at impact_velocity_true_m_s; HP_rc the first-order high-pass of time \
         constant rc_us from t_true = 0 (identity without rc_us); e AR(1) per sensor, \
         e_k = noise_rho e_(k-1) + sqrt(1 - noise_rho^2) noise_sigma_n w_k, stationary, \
         marginal sd noise_sigma_n"
            .to_string()
    }
}

/// The default record length (µs, file axis): the farthest sensor's first pulse peak plus
/// [`TAIL_US`], rounded up to the grid.
fn default_record_us(
    sim: &mut Simulator,
    params: Params,
    spec: &SynthSpec,
    s: &SynthSettings,
) -> Result<f64, SynthError> {
    let farthest = spec.sensors.iter().copied().max().unwrap_or(1);
    let grid = s.step_us.min(1.0);
    let arrival = pulse_arrival_us(sim, params, &spec.sensors, farthest, grid)?;
    let end = arrival - s.trigger_offset_us + TAIL_US;
    let n = (end / s.step_us - 1e-9).ceil();
    let r = (n * s.step_us * 1e9).round() / 1e9;
    if r < s.step_us {
        return Err(SynthError::EmptyRecord {
            record_us: r,
            offset_us: s.trigger_offset_us,
        });
    }
    Ok(r)
}

/// Sensor `bead`'s recording from its clean force `col` and its reading `read` (the same, or
/// high-passed; both sampled at the file's times `time_us`) degraded per the recording model:
/// its gain and baseline drawn from its calibration stream, its (AR(1)) noise of marginal
/// standard deviation `noise_std` from its noise stream; and what it was made of.
fn record_sensor(
    col: &[f64],
    read: &[f64],
    time_us: &[f64],
    bead: usize,
    noise_std: f64,
    clean_peak: f64,
    s: &SynthSettings,
) -> (Vec<f64>, SensorTruth) {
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
    // AR(1), stationary from the first sample; ρ = 0 gives exactly the white noise σ w_k.
    let rho = s.noise_rho;
    let innovation = (1.0 - rho * rho).sqrt();
    let mut e_prev: Option<f64> = None;
    let recorded: Vec<f64> = read
        .iter()
        .map(|&c| {
            let w: f64 = StandardNormal.sample(&mut noise);
            let e = match e_prev {
                None => noise_std * w,
                Some(p) if rho != 0.0 => rho * p + innovation * (noise_std * w),
                Some(_) => noise_std * w,
            };
            e_prev = Some(e);
            quantize(gain * c + baseline + e, s.resolution_n)
        })
        .collect();
    let i_peak = first_pulse_peak(col, 0.01 * clean_peak).unwrap_or_else(|| {
        col.iter()
            .enumerate()
            .fold(0, |best, (i, &x)| if x > col[best] { i } else { best })
    });
    let truth = SensorTruth {
        bead,
        gain,
        baseline_n: baseline,
        clean_peak_n: col.get(i_peak).copied().unwrap_or(0.0),
        clean_peak_time_us: time_us.get(i_peak).copied().unwrap_or(0.0),
    };
    (recorded, truth)
}

/// Where [`write()`] puts experiment `name` in `dir`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OutputPaths {
    /// `dir/NAME.toml`.
    pub manifest: PathBuf,
    /// `dir/NAME.csv`.
    pub traces: PathBuf,
    /// `dir/NAME.truth.json`.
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

/// Why a set of synthetic experiments cannot be written into a folder (found before any is).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OutputConflict {
    /// An output would overwrite this input.
    Input(PathBuf),
    /// This output exists (and overwriting was not asked for).
    Exists(PathBuf),
}

/// Checks that experiments `names` can all be written into `dir` (see [`OutputPaths`]): no
/// output is one of `inputs` (even with `force`), and, unless `force`, none exists yet.
pub fn check_outputs<'n>(
    dir: &Path,
    names: impl IntoIterator<Item = &'n str>,
    extra: &[&Path],
    inputs: &[PathBuf],
    force: bool,
) -> Result<(), OutputConflict> {
    for p in extra {
        if inputs.iter().any(|i| same_file(i, p)) {
            return Err(OutputConflict::Input(p.to_path_buf()));
        }
        if !force && p.exists() {
            return Err(OutputConflict::Exists(p.to_path_buf()));
        }
    }
    for name in names {
        let paths = OutputPaths::new(dir, name);
        if let Some(p) = paths
            .all()
            .into_iter()
            .find(|p| inputs.iter().any(|i| same_file(i, p)))
        {
            return Err(OutputConflict::Input(p.to_path_buf()));
        }
        if !force {
            if let Some(p) = paths.existing() {
                return Err(OutputConflict::Exists(p.to_path_buf()));
            }
        }
    }
    Ok(())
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
    crate::io::files::write_atomic(&paths.truth, t.to_json()).map_err(|source| SynthError::Io {
        path: paths.truth.clone(),
        source,
    })?;
    Ok(paths)
}

/// Writes one shot of a campaign (the campaign file `campaign`, written afterwards by [`crate::io::campaign::write_campaign`]) into `dir`: its traces and truth, no
/// manifest. Returns the paths (`manifest` is the shot's `campaign.toml#NAME`) and the
/// experiment as the campaign file will give it back.
pub fn write_shot(
    dir: &Path,
    campaign: &Path,
    exp: &Experiment,
    truth: &Truth,
    force: bool,
) -> Result<(OutputPaths, Experiment), SynthError> {
    validate_name(&exp.name)?;
    let mut paths = OutputPaths::new(dir, &exp.name);
    paths.manifest = crate::io::campaign::shot_path(campaign, &exp.name);
    if !force {
        if let Some(p) = [&paths.traces, &paths.truth]
            .into_iter()
            .find(|p| p.exists())
        {
            return Err(SynthError::Exists(p.to_path_buf()));
        }
    }
    std::fs::create_dir_all(dir).map_err(|source| SynthError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut e = exp.clone();
    e.manifest_path = campaign.to_path_buf();
    e.traces_path = Some(paths.traces.clone());
    if let Some(t) = &e.traces {
        t.write_csv(&paths.traces)?;
    }
    let mut t = truth.clone();
    t.manifest = format!("{}#{}", file_name(campaign), exp.name);
    t.traces = format!("{}.csv", exp.name);
    write_text(&paths.truth, &t.to_json())?;
    Ok((paths, e))
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
}

fn write_text(path: &Path, text: &str) -> Result<(), SynthError> {
    crate::io::files::write_atomic(path, text).map_err(|source| SynthError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// One experiment of the paper's programme.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperExperiment {
    /// The paper's chain of one material at one of [`PAPER_VELOCITIES`], named
    /// `<material>-<nn>`.
    pub spec: SynthSpec,
    /// The material's Table I (α, γ).
    pub params: Params,
    /// [`seed_from_name`] of the base seed and the name.
    pub seed: u64,
}

impl PaperExperiment {
    /// `base` with this experiment's seed.
    pub fn settings(&self, base: &SynthSettings) -> SynthSettings {
        SynthSettings {
            seed: self.seed,
            ..*base
        }
    }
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
    fn programme() {
        let p = paper_programme(1);
        assert_eq!(p.len(), 30);
        assert_eq!(p[0].spec.name, "steel-01");
        assert_eq!(p[29].spec.name, "brass-10");
        assert_eq!(p[10].params, Params::new(1.68, -1.56));
        assert_eq!(p[19].spec.chain.impact_velocity_m_s, 0.79);
    }
}
