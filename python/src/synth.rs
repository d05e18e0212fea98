//! `granfit.synth`: synthetic experiments, as `granfit synth` (`src/cli/synth.rs`).

use crate::experiment::{Experiment, Scene};
use crate::law::{get_law, law_params};
use crate::{error, run_released};
use granfit::chain::law::Law;
use granfit::chain::material::{Material, PAPER_RADIUS_MM};
use granfit::io::synth::{
    check_outputs, paper_programme, synthesize_crystal, write, OutputConflict, SynthError,
    SynthSettings, SynthSpec, PAPER_BEADS, PAPER_SENSORS,
};
use granfit::io::{load_manifest, ChainSpec, Crystal};
use granfit::Params;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use std::path::PathBuf;

/// The keyword name of a [`SynthSettings`] / [`SynthSpec`] field.
fn keyword(field: &str) -> &str {
    match field {
        "noise_frac" => "noise",
        f => f,
    }
}

fn message(e: SynthError, context: &str) -> String {
    match e {
        SynthError::Invalid {
            field,
            value,
            expected,
        } => format!(
            "{context}{} = {value} is not allowed (expected {expected})",
            keyword(field)
        ),
        e => format!("{context}{e}"),
    }
}

/// The chain given by `scene=`: a manifest to load, or an experiment's or a scene's chain and
/// crystal.
enum Given {
    Path(PathBuf),
    Chain(Box<(ChainSpec, Crystal)>),
}

/// One synthetic experiment's chain and truth as the keywords give them (without
/// ``paper``).
struct Single {
    given: Option<Given>,
    material: Option<Material>,
    beads: Option<usize>,
    radius_mm: Option<f64>,
    no_wall: bool,
    sensors: Option<Vec<usize>>,
    velocity: Option<f64>,
    name: Option<String>,
    law: Law,
    alpha: Option<f64>,
    gamma: Option<f64>,
    tau_us: Option<f64>,
}

/// What to synthesise: the spec, the truth, the settings and the crystal.
type Job = (SynthSpec, Params, SynthSettings, Crystal);

impl Single {
    /// The job, checked as ``granfit synth`` checks its flags, and the manifest read for it
    /// (an input never to overwrite), if any.
    fn job(self, settings: SynthSettings) -> Result<(Job, Option<PathBuf>), String> {
        let Single {
            given,
            material,
            beads,
            radius_mm,
            no_wall,
            sensors,
            velocity,
            name,
            law,
            alpha,
            gamma,
            tau_us,
        } = self;
        let sensors = sensors.unwrap_or_else(|| PAPER_SENSORS.to_vec());
        let mut input = None;
        let mut crystal = Crystal::default();
        let mut spec = match given {
            Some(Given::Path(path)) => {
                let exp = load_manifest(&path).map_err(|e| e.to_string())?;
                input = Some(path);
                crystal = exp.crystal.clone();
                SynthSpec::from_experiment(&exp, "", sensors)
            }
            Some(Given::Chain(given)) => {
                let (chain, c) = *given;
                crystal = c;
                SynthSpec {
                    name: String::new(),
                    chain,
                    sensors,
                }
            }
            None => {
                let material = material
                    .ok_or("material is required (or scene=, or paper=True)".to_string())?;
                SynthSpec {
                    name: String::new(),
                    chain: ChainSpec {
                        material,
                        beads: beads.unwrap_or(PAPER_BEADS),
                        radius_mm: radius_mm.unwrap_or(PAPER_RADIUS_MM),
                        wall: !no_wall,
                        impact_velocity_m_s: f64::NAN,
                    },
                    sensors,
                }
            }
        };
        if let Some(r) = radius_mm {
            if !(r.is_finite() && r > 0.0) {
                return Err(format!(
                    "radius_mm = {r} is not physical (expected a finite radius > 0 mm)"
                ));
            }
            spec.chain.radius_mm = r;
        }
        if let Some(v) = velocity {
            spec.chain.impact_velocity_m_s = v;
        }
        let v = spec.chain.impact_velocity_m_s;
        if v.is_nan() && velocity.is_none() {
            return Err("velocity is required (or scene=, or paper=True)".to_string());
        }
        if !(v.is_finite() && v > 0.0) {
            return Err(format!(
                "velocity = {v} is not physical (expected a finite speed > 0 m/s)"
            ));
        }
        if spec.chain.beads == 0 {
            return Err("beads = 0 is not allowed (expected at least 1 bead)".to_string());
        }
        if law == Law::Laplacian && alpha.is_none() && gamma.is_none() {
            return Err("alpha and gamma are required (or paper=True)".to_string());
        }
        let params = law_params(law, alpha, gamma, tau_us)?;
        spec.name = name.unwrap_or_else(|| spec.default_name());
        spec.validate().map_err(|e| message(e, ""))?;
        Ok(((spec, params, settings, crystal), input))
    }
}

/// Makes synthetic experiments, as ``granfit synth``: writes ``NAME.toml``, ``NAME.csv`` and
/// ``NAME.truth.json`` into ``out_dir`` (created if missing) and returns the manifest's path (pathlib.Path)
/// (``paper=True``: the list of the 30 manifests' paths).
///
/// The keyword arguments are the CLI's flags (``_`` for ``-``), with its defaults:
///     material: ``"steel"``, ``"ptfe"`` or ``"brass"`` (required without ``paper`` or
///         ``scene``).
///     scene: take the chain from a manifest path, a ``granfit.Experiment`` or a
///         ``granfit.Scene`` instead (``velocity`` defaults to its impact velocity); a
///         crystal's keys (pattern, materials, striker, wall, precompression_n, tilt_deg) are
///         simulated and kept in the manifest written.
///     velocity: impact velocity, m/s (required without ``paper`` or ``scene``).
///     alpha, gamma: the truth (required without ``paper`` for the default law; ``gamma``
///         alone for the dashpot).
///     law: the dissipation law of the truth, ``"laplacian"`` (default), ``"contact"``,
///         ``"dashpot"`` or ``"kuwabara-kono"``; each of its parameters must be given, and
///         no other (as the CLI's ``--law``).
///     tau_us: Kuwabara–Kono's viscous time τ ≥ 0 in µs (the truth of
///         ``law="kuwabara-kono"``; default None).
///     beads (70), radius_mm (2.38), no_wall (False), sensors ([9,16,24,31,40,50,56,63]),
///     name (default: material and velocity, e.g. ``steel-1p77``), step_us (0.2),
///     record_us (default: the farthest sensor's peak + 100 µs), noise (0.01, σ as a fraction
///     of the largest clean peak), gain_sd (0), baseline_n (0), baseline_sd_n (0),
///     trigger_offset_us (0), resolution_n (1e-4), rtol (1e-10), seed (1), force (False:
///     never overwrite), velocity_error (0), velocity_sd_m_s, rc_us, rc_stated_us, rc_sd_us,
///     noise_rho (0), gain_sd_stated: the lab impairments of the README's "Real recordings".
///     paper: the bundled programme (steel, PTFE, brass × ten velocities), seeded from
///         ``seed`` and each name.
///
/// Raises GranfitError for a bad value (naming the keyword) or an existing output (without
/// ``force``); nothing is written then.
#[pyfunction]
#[pyo3(signature = (out_dir, *, material = None, velocity = None, alpha = None, gamma = None, law = None, tau_us = None, scene = None, beads = None, radius_mm = None, no_wall = false, sensors = None, name = None, paper = false, step_us = 0.2, record_us = None, noise = 0.01, gain_sd = 0.0, baseline_n = 0.0, baseline_sd_n = 0.0, trigger_offset_us = 0.0, resolution_n = 1e-4, rtol = 1e-10, seed = 1, force = false, velocity_error = 0.0, velocity_sd_m_s = None, rc_us = None, rc_stated_us = None, rc_sd_us = None, noise_rho = 0.0, gain_sd_stated = None))]
#[allow(clippy::too_many_arguments)]
pub fn synth(
    py: Python<'_>,
    out_dir: PathBuf,
    material: Option<&str>,
    velocity: Option<f64>,
    alpha: Option<f64>,
    gamma: Option<f64>,
    law: Option<&Bound<'_, PyAny>>,
    tau_us: Option<f64>,
    scene: Option<&Bound<'_, PyAny>>,
    beads: Option<usize>,
    radius_mm: Option<f64>,
    no_wall: bool,
    sensors: Option<Vec<usize>>,
    name: Option<String>,
    paper: bool,
    step_us: f64,
    record_us: Option<f64>,
    noise: f64,
    gain_sd: f64,
    baseline_n: f64,
    baseline_sd_n: f64,
    trigger_offset_us: f64,
    resolution_n: f64,
    rtol: f64,
    seed: u64,
    force: bool,
    velocity_error: f64,
    velocity_sd_m_s: Option<f64>,
    rc_us: Option<f64>,
    rc_stated_us: Option<f64>,
    rc_sd_us: Option<f64>,
    noise_rho: f64,
    gain_sd_stated: Option<f64>,
) -> PyResult<PyObject> {
    let settings = SynthSettings {
        step_us,
        record_us,
        noise_frac: noise,
        gain_sd,
        baseline_n,
        baseline_sd_n,
        trigger_offset_us,
        resolution_n,
        rtol,
        seed,
        velocity_error,
        velocity_sd_m_s,
        rc_us,
        rc_stated_us,
        rc_sd_us,
        noise_rho,
        gain_sd_stated,
    };
    settings.validate().map_err(|e| error(message(e, "")))?;
    let law_given = law.is_some();
    let law = law.map(|l| get_law("law", l)).transpose()?;
    let given = match scene {
        None => None,
        Some(s) => Some(if let Ok(e) = s.downcast::<Experiment>() {
            let e = &e.get().inner;
            Given::Chain(Box::new((e.chain.clone(), e.crystal.clone())))
        } else if let Ok(sc) = s.downcast::<Scene>() {
            let sc = sc.get();
            Given::Chain(Box::new((sc.chain.clone(), sc.crystal.clone())))
        } else {
            Given::Path(s.extract::<PathBuf>().map_err(|_| {
                PyTypeError::new_err(
                    "scene: expected a manifest path, a granfit.Experiment or a granfit.Scene",
                )
            })?)
        }),
    };
    if paper {
        let conflicting = [
            ("material", material.is_some()),
            ("velocity", velocity.is_some()),
            ("alpha", alpha.is_some()),
            ("gamma", gamma.is_some()),
            ("law", law_given),
            ("tau_us", tau_us.is_some()),
            ("scene", given.is_some()),
            ("beads", beads.is_some()),
            ("radius_mm", radius_mm.is_some()),
            ("no_wall", no_wall),
            ("sensors", sensors.is_some()),
            ("name", name.is_some()),
        ];
        if let Some((k, _)) = conflicting.iter().find(|(_, on)| *on) {
            return Err(error(format!("{k} cannot be used with paper=True")));
        }
    } else if given.is_some() && (material.is_some() || beads.is_some() || no_wall) {
        return Err(error(
            "scene takes the chain from the manifest: give material, beads, radius_mm and no_wall only without it",
        ));
    }
    let material = material.map(Material::preset).transpose().map_err(|e| {
        error(format!(
            "material: {e}; for another chain, give scene= (a manifest or granfit.Scene)"
        ))
    })?;
    let single = Single {
        given,
        material,
        beads,
        radius_mm,
        no_wall,
        sensors,
        velocity,
        name,
        law: law.unwrap_or(Law::Laplacian),
        alpha,
        gamma,
        tau_us,
    };
    let out = run_released(py, move || {
        let mut inputs: Vec<PathBuf> = Vec::new();
        let jobs: Vec<Job> = if paper {
            paper_programme(seed)
                .into_iter()
                .map(|p| {
                    let s = p.settings(&settings);
                    (p.spec, p.params, s, Crystal::default())
                })
                .collect()
        } else {
            let (job, input) = single.job(settings)?;
            inputs.extend(input);
            vec![job]
        };
        let names = jobs.iter().map(|(spec, _, _, _)| spec.name.as_str());
        check_outputs(&out_dir, names, &inputs, force).map_err(|c| match c {
            OutputConflict::Input(p) => format!(
                "{} is an input (scene); granfit never overwrites its inputs",
                p.display()
            ),
            OutputConflict::Exists(p) => format!(
                "{} exists; refusing to overwrite it (use force=True)",
                p.display()
            ),
        })?;
        let mut written = Vec::new();
        for (spec, params, s, crystal) in &jobs {
            let context = format!("{}: ", spec.name);
            let (exp, truth) =
                synthesize_crystal(spec, crystal, *params, s).map_err(|e| message(e, &context))?;
            let paths = write(&out_dir, &exp, &truth, force).map_err(|e| message(e, &context))?;
            written.push(paths.manifest);
        }
        Ok(written)
    })?;
    if paper {
        Ok(out.into_pyobject(py)?.into_any().unbind())
    } else {
        let p = out
            .into_iter()
            .next()
            .ok_or_else(|| error("nothing written"))?;
        Ok(p.into_pyobject(py)?.into_any().unbind())
    }
}
