//! `granfit synth`: synthetic experiments (manifest + traces CSV + truth file) for one scene,
//! or the paper's whole programme with `--paper`. The model is in [`granfit::io::synth`].

use super::{failure, input_error, Failure};
use granfit::chain::material::{Material, PAPER_RADIUS_MM};
use granfit::io::synth::{
    check_outputs, paper_programme, synthesize_crystal, write, OutputConflict, SynthError,
    SynthSettings, SynthSpec, PAPER_BEADS, PAPER_SENSORS,
};
use granfit::io::{load_manifest, ChainSpec, Crystal};
use granfit::Params;
use std::path::PathBuf;

const SINGLE: [&str; 12] = [
    "scene",
    "material",
    "beads",
    "radius_mm",
    "no_wall",
    "velocity",
    "law",
    "alpha",
    "gamma",
    "tau_us",
    "sensors",
    "name",
];

#[derive(clap::Args)]
pub struct Args {
    /// Output folder (created if missing). Writes NAME.toml, NAME.csv and NAME.truth.json.
    out_dir: PathBuf,
    /// Make the paper's programme instead of one experiment: steel, PTFE and brass, ten each at
    /// 1.77, 1.77, 1.55, 1.55, 1.40, 1.40, 1.04, 1.04, 0.79, 0.79 m/s, 70 beads, a wall, sensors
    /// 9,16,24,31,40,50,56,63, at Table I's (α, γ); named steel-01 … brass-10, each seeded from
    /// --seed and its name.
    #[arg(long, conflicts_with_all = SINGLE)]
    paper: bool,
    /// Take the chain (material or pattern, beads, radius, wall, striker, static load, impact
    /// velocity) from this manifest (default: none; give --material instead); the experiment's
    /// manifest keeps every one of those keys. Its traces are ignored.
    #[arg(long, conflicts_with_all = ["material", "beads", "radius_mm", "no_wall"])]
    scene: Option<PathBuf>,
    /// Material preset (required without --paper or --scene).
    #[arg(long, value_enum, ignore_case = true, required_unless_present_any = ["paper", "scene"])]
    material: Option<Preset>,
    /// Chain length N, the striker not counted (default 70).
    #[arg(long)]
    beads: Option<usize>,
    /// Bead radius in mm (default 2.38).
    #[arg(long, allow_hyphen_values = true)]
    radius_mm: Option<f64>,
    /// No rigid wall after bead N (default: a wall).
    #[arg(long)]
    no_wall: bool,
    /// Impact velocity in m/s (required without --paper; default with --scene: the manifest's).
    #[arg(long, allow_hyphen_values = true, required_unless_present_any = ["paper", "scene"])]
    velocity: Option<f64>,
    /// The dissipation law and its parameters (required without --paper: --alpha and --gamma
    /// for the default law).
    #[command(flatten)]
    law: super::LawArgs,
    /// Sensor beads, comma separated (default 9,16,24,31,40,50,56,63).
    #[arg(long, value_delimiter = ',')]
    sensors: Option<Vec<usize>>,
    /// Experiment name, the files' stem (default: the material and the velocity, e.g.
    /// steel-1p77).
    #[arg(long)]
    name: Option<String>,
    /// Sampling interval in µs (default 0.2).
    #[arg(
        long,
        default_value_t = 0.2,
        hide_default_value = true,
        allow_hyphen_values = true
    )]
    step_us: f64,
    /// Last recorded time in µs (default: the farthest sensor's pulse peak + 100 µs).
    #[arg(long, allow_hyphen_values = true)]
    record_us: Option<f64>,
    /// White-noise σ as a fraction of the largest clean peak over all sensors (default 0.01).
    #[arg(
        long,
        default_value_t = 0.01,
        hide_default_value = true,
        allow_hyphen_values = true
    )]
    noise: f64,
    /// Per-sensor gain error: each trace is multiplied by a draw of N(1, gain_sd) (default 0).
    #[arg(
        long,
        default_value_t = 0.0,
        hide_default_value = true,
        allow_hyphen_values = true
    )]
    gain_sd: f64,
    /// Baseline offset added to every sensor, N (default 0).
    #[arg(
        long,
        default_value_t = 0.0,
        hide_default_value = true,
        allow_hyphen_values = true
    )]
    baseline_n: f64,
    /// Per-sensor spread of the baseline: offsets drawn from N(baseline_n, baseline_sd_n), N
    /// (default 0).
    #[arg(
        long,
        default_value_t = 0.0,
        hide_default_value = true,
        allow_hyphen_values = true
    )]
    baseline_sd_n: f64,
    /// Trigger-time offset in µs: the true time of the file's t = 0, so t_true = time_us +
    /// offset; a positive offset shows every pulse that much earlier (default 0).
    #[arg(
        long,
        default_value_t = 0.0,
        hide_default_value = true,
        allow_hyphen_values = true
    )]
    trigger_offset_us: f64,
    /// Forces are rounded to a multiple of this, N; 0 keeps full precision (default 1e-4).
    #[arg(
        long,
        default_value_t = 1e-4,
        hide_default_value = true,
        allow_hyphen_values = true
    )]
    resolution_n: f64,
    /// Relative tolerance of the clean simulation (default 1e-10).
    #[arg(
        long,
        default_value_t = 1e-10,
        hide_default_value = true,
        allow_hyphen_values = true
    )]
    rtol: f64,
    /// Relative error of the stated impact velocity: the chain is simulated at v·(1 + E) while
    /// the manifest states v (--velocity or the scene's); in (-1, 1] (default 0).
    #[arg(
        long,
        default_value_t = 0.0,
        hide_default_value = true,
        allow_hyphen_values = true
    )]
    velocity_error: f64,
    /// Stated standard uncertainty of the impact velocity, written into the manifest as
    /// `impact_velocity_sd_m_s`, m/s; in (0, v) (default: not written).
    #[arg(long, allow_hyphen_values = true)]
    velocity_sd_m_s: Option<f64>,
    /// RC time constant of the sensors' first-order high-pass, µs: the clean force is filtered
    /// from t = 0 before gains, baselines and noise (default: ideal sensors).
    #[arg(long, allow_hyphen_values = true)]
    rc_us: Option<f64>,
    /// RC stated in the manifest (`[sensors] rc_us`), µs (default: --rc-us, the true one).
    #[arg(long, allow_hyphen_values = true)]
    rc_stated_us: Option<f64>,
    /// Stated standard uncertainty of the RC (`[sensors] rc_sd_us`), µs; needs --rc-us or
    /// --rc-stated-us (default: not written).
    #[arg(long, allow_hyphen_values = true)]
    rc_sd_us: Option<f64>,
    /// Lag-1 correlation ρ of AR(1) noise, e_k = ρ e_(k-1) + sqrt(1-ρ²) σ w_k (stationary,
    /// marginal sd σ as --noise sets it); |ρ| < 1 (default 0: white noise).
    #[arg(
        long,
        default_value_t = 0.0,
        hide_default_value = true,
        allow_hyphen_values = true
    )]
    noise_rho: f64,
    /// Stated calibration uncertainty of the gains (`[sensors] gain_sd`), in (0, 0.5); the true
    /// spread is --gain-sd (default: not written).
    #[arg(long, allow_hyphen_values = true)]
    gain_sd_stated: Option<f64>,
    /// Random seed; with --paper the base from which each experiment's seed is derived by name
    /// (default 1).
    #[arg(long, default_value_t = 1, hide_default_value = true)]
    seed: u64,
    /// Overwrite existing output files (default: refuse, before writing anything).
    #[arg(long)]
    force: bool,
}

/// The material presets `--material` accepts (those of [`Material::preset`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Preset {
    Steel,
    #[value(alias = "teflon")]
    Ptfe,
    Brass,
}

impl Preset {
    fn material(self) -> Material {
        match self {
            Preset::Steel => Material::steel(),
            Preset::Ptfe => Material::ptfe(),
            Preset::Brass => Material::brass(),
        }
    }
}

/// The command-line flag of a [`SynthSettings`] / [`SynthSpec`] field.
fn flag(field: &str) -> String {
    match field {
        "noise_frac" => "--noise".to_string(),
        f => format!("--{}", f.replace('_', "-")),
    }
}

/// A limit error named by the flags: `step_us` → `--step-us`, `record_us = R with step_us = S`
/// → `--record-us R with --step-us S`.
fn limit_flags(l: granfit::limits::LimitError) -> granfit::limits::LimitError {
    let what = l
        .what()
        .replace("record_us = ", "--record-us ")
        .replace("step_us = ", "--step-us ");
    if what != l.what() {
        l.with_what(what)
    } else {
        l.as_flag()
    }
}

/// A library error as a CLI failure: bad values (exit 2) name the flag.
fn synth_failure(e: SynthError, context: &str) -> Failure {
    match e {
        SynthError::Invalid {
            field,
            value,
            expected,
        } => input_error(format!(
            "{context}{} {value} is not allowed (expected {expected})",
            flag(field)
        )),
        SynthError::Limit(l) => input_error(format!("{context}{}", limit_flags(l))),
        SynthError::Sim(granfit::chain::simulate::SimError::Limit(l)) => {
            input_error(format!("{context}{}", limit_flags(l)))
        }
        e @ (SynthError::Exists(_) | SynthError::EmptyRecord { .. }) => {
            input_error(format!("{context}{e}"))
        }
        SynthError::Sim(e @ granfit::chain::simulate::SimError::Scene(_)) => {
            input_error(format!("{context}{e}"))
        }
        SynthError::Sim(e @ granfit::chain::simulate::SimError::Params(_)) => {
            input_error(format!("{context}{e}"))
        }
        e => failure(format!("{context}{e}")),
    }
}

pub fn run(a: Args) -> Result<(), Failure> {
    let settings = SynthSettings {
        step_us: a.step_us,
        record_us: a.record_us,
        noise_frac: a.noise,
        gain_sd: a.gain_sd,
        baseline_n: a.baseline_n,
        baseline_sd_n: a.baseline_sd_n,
        trigger_offset_us: a.trigger_offset_us,
        resolution_n: a.resolution_n,
        rtol: a.rtol,
        seed: a.seed,
        velocity_error: a.velocity_error,
        velocity_sd_m_s: a.velocity_sd_m_s,
        rc_us: a.rc_us,
        rc_stated_us: a.rc_stated_us,
        rc_sd_us: a.rc_sd_us,
        noise_rho: a.noise_rho,
        gain_sd_stated: a.gain_sd_stated,
    };
    settings.validate().map_err(|e| synth_failure(e, ""))?;
    let mut inputs: Vec<PathBuf> = Vec::new();
    let jobs: Vec<(SynthSpec, Params, SynthSettings, Crystal)> = if a.paper {
        paper_programme(a.seed)
            .into_iter()
            .map(|p| {
                let s = p.settings(&settings);
                (p.spec, p.params, s, Crystal::default())
            })
            .collect()
    } else {
        let (spec, crystal, input) = single_spec(&a)?;
        inputs.extend(input);
        let params = a.law.params()?;
        spec.validate().map_err(|e| synth_failure(e, ""))?;
        vec![(spec, params, settings, crystal)]
    };

    // Check every output before writing any.
    let names = jobs.iter().map(|(spec, _, _, _)| spec.name.as_str());
    check_outputs(&a.out_dir, names, &inputs, a.force).map_err(|c| match c {
        OutputConflict::Input(p) => input_error(format!(
            "{} is an input (--scene); granfit never overwrites its inputs",
            p.display()
        )),
        OutputConflict::Exists(p) => input_error(format!(
            "{} exists; refusing to overwrite it (use --force)",
            p.display()
        )),
    })?;

    for (spec, params, s, crystal) in &jobs {
        let context = format!("{}: ", spec.name);
        let (exp, truth) = synthesize_crystal(spec, crystal, *params, s)
            .map_err(|e| synth_failure(e, &context))?;
        let paths =
            write(&a.out_dir, &exp, &truth, a.force).map_err(|e| synth_failure(e, &context))?;
        println!(
            "{}: {} samples to {} µs, {} sensors, σ = {:.4} N ({}% of {:.3} N), seed {}",
            paths.manifest.display(),
            truth.samples,
            truth.record_us,
            truth.sensors.len(),
            truth.noise_sigma_n,
            100.0 * s.noise_frac,
            truth.clean_peak_n,
            truth.seed
        );
    }
    Ok(())
}

/// The spec of a single experiment from the flags, its crystal (the scene's; the uniform
/// chain without `--scene`); also the input file, if any.
fn single_spec(a: &Args) -> Result<(SynthSpec, Crystal, Option<PathBuf>), Failure> {
    let sensors = a.sensors.clone().unwrap_or_else(|| PAPER_SENSORS.to_vec());
    let mut crystal = Crystal::default();
    let (mut spec, input) = match &a.scene {
        Some(path) => {
            let exp = load_manifest(path).map_err(|e| input_error(e.to_string()))?;
            let spec = SynthSpec::from_experiment(&exp, "", sensors);
            crystal = exp.crystal;
            (spec, Some(path.clone()))
        }
        None => {
            // clap requires --material without --paper and --scene.
            let material = a.material.map_or_else(Material::steel, Preset::material);
            let spec = SynthSpec {
                name: String::new(),
                chain: ChainSpec {
                    material,
                    beads: a.beads.unwrap_or(PAPER_BEADS),
                    radius_mm: a.radius_mm.unwrap_or(PAPER_RADIUS_MM),
                    wall: !a.no_wall,
                    impact_velocity_m_s: f64::NAN,
                },
                sensors,
            };
            (spec, None)
        }
    };
    if let Some(v) = a.velocity {
        spec.chain.impact_velocity_m_s = v;
    }
    let v = spec.chain.impact_velocity_m_s;
    if !(v.is_finite() && v > 0.0) {
        return Err(input_error(format!(
            "--velocity {v} is not physical (expected a finite speed > 0 m/s)"
        )));
    }
    if let Some(r) = a.radius_mm {
        if !(r.is_finite() && r > 0.0) {
            return Err(input_error(format!(
                "--radius-mm {r} is not physical (expected a finite radius > 0 mm)"
            )));
        }
    }
    if spec.chain.beads == 0 {
        return Err(input_error(
            "--beads 0 is not allowed (expected at least 1 bead)",
        ));
    }
    spec.name = match &a.name {
        Some(n) => n.clone(),
        None => spec.default_name(),
    };
    Ok((spec, crystal, input))
}
