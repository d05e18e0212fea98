//! The options of `granfit synth` ([`SynthOptions`]): the chain (a preset material, or a
//! manifest's scene), the law and its parameters, what is recorded, and the impairments of a
//! lab recording; [`SynthOptions::settings`] makes the [`SynthSettings`], [`SynthOptions::jobs`]
//! the experiments to make (one, or the paper's programme), and [`SynthOptions::run`] makes and
//! writes them without ever overwriting an input (or, without `force`, any file).

use super::choices::{Choice, Preset};
use super::law::{law_options, LawOptions};
use super::{CommandOptions, Kind, OptionDef, OptionError, Options};
use crate::chain::law::Params;
use crate::chain::material::PAPER_RADIUS_MM;
use crate::chain::simulate::SimError;
use crate::io::campaign::write_campaign;
use crate::io::synth::{
    check_outputs, paper_programme, seed_from_name, synthesize_crystal, write, write_shot,
    OutputConflict, OutputPaths, SynthError, SynthSettings, SynthSpec, Truth, PAPER_BEADS,
    PAPER_SENSORS,
};
use crate::io::{load_manifest, ChainSpec, Crystal, Experiment};
use std::path::{Path, PathBuf};

/// The options `paper` cannot be given with: those that describe one experiment.
const SINGLE: &[&str] = &[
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

/// The options of `granfit synth` (`granfit.synth`) as given.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SynthOptions {
    /// `paper`.
    pub paper: bool,
    /// `scene`: the manifest whose chain is made.
    pub scene: Option<PathBuf>,
    /// `material`.
    pub material: Option<Preset>,
    /// `beads`.
    pub beads: Option<usize>,
    /// `radius_mm`.
    pub radius_mm: Option<f64>,
    /// `no_wall`.
    pub no_wall: bool,
    /// `velocity`.
    pub velocity: Option<f64>,
    /// `law`, `alpha`, `gamma`, `tau_us`.
    pub law: LawOptions,
    /// `sensors`.
    pub sensors: Option<Vec<usize>>,
    /// `name`.
    pub name: Option<String>,
    /// `campaign`: write the experiments as one campaign of this name.
    pub campaign: Option<String>,
    /// `velocities`: the campaign's impact velocities (m/s).
    pub velocities: Option<Vec<f64>>,
    /// `repeats`: shots per velocity of the campaign.
    pub repeats: Option<usize>,
    /// The recording and its impairments (`step_us` … `gain_sd_stated`, `seed`).
    pub settings: SynthSettings,
    /// `force`.
    pub force: bool,
}

/// One experiment to make: its spec, the law's parameters, the settings and its crystal.
pub type Job = (SynthSpec, Params, SynthSettings, Crystal);

/// A number option of the recording's settings at `get`.
fn setting<T: 'static>(
    name: &'static str,
    help: &'static str,
    get: fn(&mut T) -> &mut f64,
) -> OptionDef<T> {
    OptionDef::new(name, Kind::Number, help, move |t, v| {
        *get(t) = v.number();
        Ok(())
    })
    .negative()
}

/// An optional number option of the recording's settings at `get`.
fn stated<T: 'static>(
    name: &'static str,
    help: &'static str,
    get: fn(&mut T) -> &mut Option<f64>,
) -> OptionDef<T> {
    OptionDef::new(name, Kind::Number, help, move |t, v| {
        *get(t) = Some(v.number());
        Ok(())
    })
    .negative()
}

impl CommandOptions for SynthOptions {
    const COMMAND: &'static str = "synth";

    /// The options of `granfit synth`.
    fn options() -> Options<Self> {
        let mut defs = chain_options();
        defs.extend(law_options(|c: &mut Self| &mut c.law));
        defs.extend(recording_options());
        defs.extend(campaign_options());
        defs.extend(sampling_options());
        defs.extend(impairment_options());
        Options::new(defs)
    }
}

/// `paper` … `velocity`: the chain and its impact.
fn chain_options() -> Vec<OptionDef<SynthOptions>> {
    vec![
        OptionDef::new(
            "paper",
            Kind::Switch,
            "Make the paper's programme instead of one experiment: steel, PTFE and brass, \
             ten each at 1.77, 1.77, 1.55, 1.55, 1.40, 1.40, 1.04, 1.04, 0.79, 0.79 m/s, 70 \
             beads, a wall, sensors 9,16,24,31,40,50,56,63, at Table I's (α, γ); named \
             steel-01 … brass-10, each seeded from `seed` and its name.",
            |c: &mut SynthOptions, v| {
                c.paper = v.switch();
                Ok(())
            },
        )
        .conflicts(SINGLE),
        OptionDef::new(
            "scene",
            Kind::Path,
            "Take the chain (material or pattern, beads, radius, wall, striker, static load, \
             impact velocity) from this manifest (default: none; give `material` instead); \
             the experiment's manifest keeps every one of those keys (`radius_mm` and \
             `velocity` override the manifest's). Its traces are ignored.",
            |c: &mut SynthOptions, v| {
                c.scene = Some(v.path());
                Ok(())
            },
        )
        .conflicts(&["material", "beads", "no_wall"]),
        OptionDef::new(
            "material",
            Kind::Choice(Preset::docs()),
            "Material preset (required without `paper` or `scene`).",
            |c: &mut SynthOptions, v| {
                c.material = Some(v.choice());
                Ok(())
            },
        )
        .required_unless(&["paper", "scene"]),
        OptionDef::new(
            "beads",
            Kind::Count,
            "Chain length N, the striker not counted.",
            |c: &mut SynthOptions, v| {
                c.beads = Some(usize::try_from(v.count()).unwrap_or(usize::MAX));
                Ok(())
            },
        )
        .default(PAPER_BEADS.to_string()),
        OptionDef::new(
            "radius_mm",
            Kind::Number,
            "Bead radius in mm.",
            |c: &mut SynthOptions, v| {
                c.radius_mm = Some(v.number());
                Ok(())
            },
        )
        .default(PAPER_RADIUS_MM.to_string())
        .negative(),
        OptionDef::new(
            "no_wall",
            Kind::Switch,
            "No rigid wall after bead N (default: a wall).",
            |c: &mut SynthOptions, v| {
                c.no_wall = v.switch();
                Ok(())
            },
        ),
        OptionDef::new(
            "velocity",
            Kind::Number,
            "Impact velocity in m/s (required without `paper`; default with `scene`: the \
             manifest's).",
            |c: &mut SynthOptions, v| {
                c.velocity = Some(v.number());
                Ok(())
            },
        )
        .required_unless(&["paper", "scene", "velocities"])
        .negative(),
    ]
}

/// `campaign`, `velocities`, `repeats`: a campaign instead of one experiment.
fn campaign_options() -> Vec<OptionDef<SynthOptions>> {
    vec![
        OptionDef::new(
            "campaign",
            Kind::Text,
            "Make a campaign of this name instead of one experiment: a shot per velocity of \
             `velocities` (default: `velocity`) and repeat, named NAME-001, NAME-002, …, each \
             seeded from `seed` and its name; writes each shot's traces and truth, NAME.toml \
             (the shared set-up in [defaults]) and NAME.shots.csv (a row per shot) — no \
             manifest per shot (default: none).",
            |c: &mut SynthOptions, v| {
                c.campaign = Some(v.text());
                Ok(())
            },
        )
        .conflicts(&["paper"]),
        OptionDef::new(
            "velocities",
            Kind::Series,
            "The campaign's impact velocities in m/s, comma separated (default: `velocity`).",
            |c: &mut SynthOptions, v| {
                c.velocities = Some(v.numbers());
                Ok(())
            },
        )
        .requires(&["campaign"]),
        OptionDef::new(
            "repeats",
            Kind::Count,
            "Shots per velocity of the campaign.",
            |c: &mut SynthOptions, v| {
                c.repeats = Some(usize::try_from(v.count()).unwrap_or(usize::MAX));
                Ok(())
            },
        )
        .default("1".to_string())
        .requires(&["campaign"]),
    ]
}

/// `sensors`, `name`: what is recorded and what it is called.
fn recording_options() -> Vec<OptionDef<SynthOptions>> {
    vec![
        OptionDef::new(
            "sensors",
            Kind::Beads,
            "Sensor beads, comma separated.",
            |c: &mut SynthOptions, v| {
                c.sensors = Some(v.beads());
                Ok(())
            },
        )
        .default(
            PAPER_SENSORS
                .iter()
                .map(|b| b.to_string())
                .collect::<Vec<_>>()
                .join(","),
        ),
        OptionDef::new(
            "name",
            Kind::Text,
            "Experiment name, the files' stem (default: the material and the velocity, e.g. \
             steel-1p77).",
            |c: &mut SynthOptions, v| {
                c.name = Some(v.text());
                Ok(())
            },
        )
        .conflicts(&["campaign"]),
    ]
}

/// `step_us` … `rtol`: the sampling and the clean recording's noise.
fn sampling_options() -> Vec<OptionDef<SynthOptions>> {
    let d = SynthSettings::default();
    vec![
        setting(
            "step_us",
            "Sampling interval in µs.",
            |c: &mut SynthOptions| &mut c.settings.step_us,
        )
        .default(d.step_us.to_string()),
        stated(
            "record_us",
            "Last recorded time in µs (default: the farthest sensor's pulse peak + 100 µs).",
            |c: &mut SynthOptions| &mut c.settings.record_us,
        ),
        setting(
            "noise",
            "White-noise σ as a fraction of the largest clean peak over all sensors.",
            |c: &mut SynthOptions| &mut c.settings.noise_frac,
        )
        .default(d.noise_frac.to_string()),
        setting(
            "gain_sd",
            "Per-sensor gain error: each trace is multiplied by a draw of N(1, gain_sd).",
            |c: &mut SynthOptions| &mut c.settings.gain_sd,
        )
        .default(d.gain_sd.to_string()),
        setting(
            "baseline_n",
            "Baseline offset added to every sensor, N.",
            |c: &mut SynthOptions| &mut c.settings.baseline_n,
        )
        .default(d.baseline_n.to_string()),
        setting(
            "baseline_sd_n",
            "Per-sensor spread of the baseline: offsets drawn from N(baseline_n, \
             baseline_sd_n), N.",
            |c: &mut SynthOptions| &mut c.settings.baseline_sd_n,
        )
        .default(d.baseline_sd_n.to_string()),
        setting(
            "trigger_offset_us",
            "Trigger-time offset in µs: the true time of the file's t = 0, so t_true = \
             time_us + offset; a positive offset shows every pulse that much earlier.",
            |c: &mut SynthOptions| &mut c.settings.trigger_offset_us,
        )
        .default(d.trigger_offset_us.to_string()),
        setting(
            "resolution_n",
            "Forces are rounded to a multiple of this, N; 0 keeps full precision.",
            |c: &mut SynthOptions| &mut c.settings.resolution_n,
        )
        .default(d.resolution_n.to_string()),
        setting(
            "rtol",
            "Relative tolerance of the clean simulation.",
            |c: &mut SynthOptions| &mut c.settings.rtol,
        )
        .default(d.rtol.to_string()),
    ]
}

/// `velocity_error` … `force`: a lab's errors and what was stated of them, the seed, overwriting.
fn impairment_options() -> Vec<OptionDef<SynthOptions>> {
    let d = SynthSettings::default();
    vec![
        setting(
            "velocity_error",
            "Relative error of the stated impact velocity: the chain is simulated at v·(1 + \
             E) while the manifest states v (`velocity` or the scene's); in (-1, 1].",
            |c: &mut SynthOptions| &mut c.settings.velocity_error,
        )
        .default(d.velocity_error.to_string()),
        stated(
            "velocity_sd_m_s",
            "Stated standard uncertainty of the impact velocity, written into the manifest \
             as `impact_velocity_sd_m_s`, m/s; in (0, v) (default: not written).",
            |c: &mut SynthOptions| &mut c.settings.velocity_sd_m_s,
        ),
        stated(
            "rc_us",
            "RC time constant of the sensors' first-order high-pass, µs: the clean force is \
             filtered from t = 0 before gains, baselines and noise (default: ideal sensors).",
            |c: &mut SynthOptions| &mut c.settings.rc_us,
        ),
        stated(
            "rc_stated_us",
            "RC stated in the manifest (`[sensors] rc_us`), µs (default: `rc_us`, the true \
             one).",
            |c: &mut SynthOptions| &mut c.settings.rc_stated_us,
        ),
        stated(
            "rc_sd_us",
            "Stated standard uncertainty of the RC (`[sensors] rc_sd_us`), µs; needs \
             `rc_us` or `rc_stated_us` (default: not written).",
            |c: &mut SynthOptions| &mut c.settings.rc_sd_us,
        ),
        setting(
            "noise_rho",
            "Lag-1 correlation ρ of AR(1) noise, e_k = ρ e_(k-1) + sqrt(1-ρ²) σ w_k \
             (stationary, marginal sd σ as `noise` sets it); |ρ| < 1 (0: white noise).",
            |c: &mut SynthOptions| &mut c.settings.noise_rho,
        )
        .default(d.noise_rho.to_string()),
        stated(
            "gain_sd_stated",
            "Stated calibration uncertainty of the gains (`[sensors] gain_sd`), in (0, 0.5); \
             the true spread is `gain_sd` (default: not written).",
            |c: &mut SynthOptions| &mut c.settings.gain_sd_stated,
        ),
        OptionDef::new(
            "seed",
            Kind::Count,
            "Random seed; with `paper` the base from which each experiment's seed is \
             derived by name.",
            |c: &mut SynthOptions, v| {
                c.settings.seed = v.count();
                Ok(())
            },
        )
        .default(d.seed.to_string()),
        OptionDef::new(
            "force",
            Kind::Switch,
            "Overwrite existing output files (default: refuse, before writing anything).",
            |c: &mut SynthOptions, v| {
                c.force = v.switch();
                Ok(())
            },
        ),
    ]
}

impl SynthOptions {
    /// The recording's settings, checked.
    pub fn settings(&self) -> Result<SynthSettings, OptionError> {
        self.settings.validate().map_err(|e| synth_error(e, ""))?;
        Ok(self.settings)
    }

    /// The experiments to make: the paper's programme, or one experiment of the chain `given`
    /// (a chain handed over by a caller), else of `scene`'s manifest, else of `material`; with
    /// the manifest read for it (an input never to overwrite), if any.
    pub fn jobs(
        &self,
        given: Option<(ChainSpec, Crystal)>,
    ) -> Result<(Vec<Job>, Option<PathBuf>), OptionError> {
        let settings = self.settings()?;
        if self.paper {
            let jobs = paper_programme(self.settings.seed)
                .into_iter()
                .map(|p| {
                    let s = p.settings(&settings);
                    (p.spec, p.params, s, Crystal::default())
                })
                .collect();
            return Ok((jobs, None));
        }
        let (spec, crystal, input) = self.single_spec(given)?;
        let params = self.law.params()?;
        spec.validate().map_err(|e| synth_error(e, ""))?;
        let Some(campaign) = &self.campaign else {
            return Ok((vec![(spec, params, settings, crystal)], input));
        };
        let velocities = self
            .velocities
            .clone()
            .unwrap_or_else(|| vec![spec.chain.impact_velocity_m_s]);
        if let Some(v) = velocities.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(OptionError::invalid(format!(
                "`velocities` {v} is not physical (expected finite speeds > 0 m/s)"
            )));
        }
        let repeats = self.repeats.unwrap_or(1);
        if repeats == 0 || velocities.is_empty() {
            return Err(OptionError::invalid(
                "a campaign needs at least one shot (`velocities` and `repeats` ≥ 1)",
            ));
        }
        let mut jobs = Vec::new();
        for &v in &velocities {
            for _ in 0..repeats {
                let mut shot = spec.clone();
                shot.name = format!("{campaign}-{:03}", jobs.len() + 1);
                shot.chain.impact_velocity_m_s = v;
                let s = SynthSettings {
                    seed: seed_from_name(settings.seed, &shot.name),
                    ..settings
                };
                jobs.push((shot, params, s, crystal.clone()));
            }
        }
        Ok((jobs, input))
    }

    /// The spec of one experiment, its crystal and the manifest read for it.
    fn single_spec(
        &self,
        given: Option<(ChainSpec, Crystal)>,
    ) -> Result<(SynthSpec, Crystal, Option<PathBuf>), OptionError> {
        let sensors = self
            .sensors
            .clone()
            .unwrap_or_else(|| PAPER_SENSORS.to_vec());
        let (mut spec, crystal, input) = match (given, &self.scene) {
            (Some((chain, crystal)), _) => (new_spec(chain, sensors), crystal, None),
            (None, Some(path)) => {
                let exp = load_manifest(path).map_err(|e| OptionError::invalid(e.to_string()))?;
                let spec = SynthSpec::from_experiment(&exp, "", sensors);
                (spec, exp.crystal, Some(path.clone()))
            }
            (None, None) => {
                let material = self.material.ok_or_else(|| {
                    OptionError::invalid("`material` is required (or `scene`, or `paper`)")
                })?;
                let chain = ChainSpec {
                    material: material.material(),
                    beads: self.beads.unwrap_or(PAPER_BEADS),
                    radius_mm: self.radius_mm.unwrap_or(PAPER_RADIUS_MM),
                    wall: !self.no_wall,
                    impact_velocity_m_s: f64::NAN,
                };
                (new_spec(chain, sensors), Crystal::default(), None)
            }
        };
        if let Some(r) = self.radius_mm {
            if !(r.is_finite() && r > 0.0) {
                return Err(OptionError::invalid(format!(
                    "`radius_mm` {r} is not physical (expected a finite radius > 0 mm)"
                )));
            }
            spec.chain.radius_mm = r;
        }
        if let Some(v) = self
            .velocity
            .or_else(|| self.velocities.as_ref().and_then(|v| v.first().copied()))
        {
            spec.chain.impact_velocity_m_s = v;
        }
        let v = spec.chain.impact_velocity_m_s;
        if v.is_nan() {
            return Err(OptionError::invalid(
                "`velocity` is required (or `scene`, or `paper`)",
            ));
        }
        if !(v.is_finite() && v > 0.0) {
            return Err(OptionError::invalid(format!(
                "`velocity` {v} is not physical (expected a finite speed > 0 m/s)"
            )));
        }
        if spec.chain.beads == 0 {
            return Err(OptionError::invalid(
                "`beads` 0 is not allowed (expected at least 1 bead)",
            ));
        }
        spec.name = self.name.clone().unwrap_or_else(|| spec.default_name());
        Ok((spec, crystal, input))
    }

    /// Makes and writes the experiments of [`SynthOptions::jobs`] into `out_dir`, every output
    /// checked before any is written; `written` hears of each experiment as it is written.
    pub fn run(
        &self,
        out_dir: &Path,
        given: Option<(ChainSpec, Crystal)>,
        written: &mut dyn FnMut(&OutputPaths, &Experiment, &Truth, &SynthSettings),
    ) -> Result<Vec<PathBuf>, OptionError> {
        let (jobs, input) = self.jobs(given)?;
        let inputs: Vec<PathBuf> = input.into_iter().collect();
        let names = jobs.iter().map(|(spec, _, _, _)| spec.name.as_str());
        let campaign = self.campaign.as_ref().map(|c| {
            let toml = out_dir.join(format!("{c}.toml"));
            let shots = out_dir.join(format!("{c}.shots.csv"));
            (c, toml, shots)
        });
        let extra: Vec<&Path> = campaign
            .iter()
            .flat_map(|(_, t, s)| [t.as_path(), s.as_path()])
            .collect();
        check_outputs(out_dir, names, &extra, &inputs, self.force).map_err(|c| match c {
            OutputConflict::Input(p) => OptionError::invalid(format!(
                "{} is an input (`scene`); granfit never overwrites its inputs",
                p.display()
            )),
            OutputConflict::Exists(p) => OptionError::invalid(format!(
                "{} exists; refusing to overwrite it (use `force`)",
                p.display()
            )),
        })?;
        let mut manifests = Vec::new();
        let mut shots = Vec::new();
        for (spec, params, s, crystal) in &jobs {
            let context = format!("{}: ", spec.name);
            let (exp, truth) = synthesize_crystal(spec, crystal, *params, s)
                .map_err(|e| synth_error(e, &context))?;
            let Some((_, toml, _)) = &campaign else {
                let paths = write(out_dir, &exp, &truth, self.force)
                    .map_err(|e| synth_error(e, &context))?;
                written(&paths, &exp, &truth, s);
                manifests.push(paths.manifest);
                continue;
            };
            let (paths, shot) = write_shot(out_dir, toml, &exp, &truth, self.force)
                .map_err(|e| synth_error(e, &context))?;
            written(&paths, &shot, &truth, s);
            shots.push(shot);
        }
        if let Some((name, toml, _)) = &campaign {
            write_campaign(toml, name, &shots).map_err(|e| OptionError::invalid(e.to_string()))?;
            manifests.push(toml.clone());
        }
        Ok(manifests)
    }
}

/// A spec of `chain` recorded at `sensors`, named later.
fn new_spec(chain: ChainSpec, sensors: Vec<usize>) -> SynthSpec {
    SynthSpec {
        name: String::new(),
        chain,
        sensors,
    }
}

/// The option that sets a [`SynthSettings`] / [`SynthSpec`] field.
fn option_of(field: &str) -> &str {
    match field {
        "noise_frac" => "noise",
        f => f,
    }
}

/// A limit error named by the options: `step_us` → `` `step_us` ``, `record_us = R with step_us
/// = S` → `` `record_us` R with `step_us` S ``.
fn limit_message(l: &crate::limits::LimitError) -> String {
    let what = l
        .what()
        .replace("record_us = ", "`record_us` ")
        .replace("step_us = ", "`step_us` ");
    let plain = l
        .what()
        .bytes()
        .all(|b| b.is_ascii_lowercase() || b == b'_');
    if what != l.what() {
        l.clone().with_what(what).to_string()
    } else if plain {
        l.clone().with_what(format!("`{}`", l.what())).to_string()
    } else {
        l.to_string()
    }
}

/// A synthesis error as an option error: a bad value names its option and is the input's
/// fault ([`OptionError::Invalid`]), as are a refused overwrite, an empty record and a scene
/// or parameters the simulator refuses; anything else failed ([`OptionError::Failed`]).
/// `context` (the experiment) goes first.
fn synth_error(e: SynthError, context: &str) -> OptionError {
    match e {
        SynthError::Invalid {
            field,
            value,
            expected,
        } => OptionError::invalid(format!(
            "{context}`{}` {value} is not allowed (expected {expected})",
            option_of(field)
        )),
        SynthError::Limit(l) | SynthError::Sim(SimError::Limit(l)) => {
            OptionError::invalid(format!("{context}{}", limit_message(&l)))
        }
        e @ (SynthError::Exists(_)
        | SynthError::EmptyRecord { .. }
        | SynthError::Sim(SimError::Scene(_) | SimError::Params(_))) => {
            OptionError::invalid(format!("{context}{e}"))
        }
        e => OptionError::Failed(format!("{context}{e}")),
    }
}
