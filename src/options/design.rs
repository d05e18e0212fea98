//! The options of `granfit design` ([`DesignOptions`]): the law's assumed parameters, the
//! noise model, what is recorded, a campaign's velocities and repeats, the sensor choice, and
//! the fit options of `granfit fit` (its `sensors` are the design's); [`DesignOptions::settings`]
//! makes the fit's and the design's settings.

use super::choices::Choice;
use super::fit::{fit_options, json_option, FitOptions};
use super::law::{law_options, LawOptions};
use super::simulate::DEFAULT_STEP_US;
use super::{CommandOptions, Front, Kind, OptionDef, OptionError, Options};
use crate::chain::law::{LawParam, Params};
use crate::estimate::studies::design::{DesignSettings, DesignTarget, NoiseModel, SensorSearch};
use crate::estimate::FitSettings;
use std::path::PathBuf;

/// The options of `granfit design` (`granfit.design`) as given.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignOptions {
    /// The fit options (`law` among them; their `sensors` are the design's).
    pub fit: FitOptions,
    /// `alpha`, `gamma`, `tau_us` (the law is the fit's `law`).
    pub values: LawOptions,
    /// `noise_n`.
    pub noise_n: Option<f64>,
    /// `noise_frac`.
    pub noise_frac: f64,
    /// `noise_rho`.
    pub noise_rho: f64,
    /// `until_us`.
    pub until_us: Option<f64>,
    /// `step_us`.
    pub step_us: f64,
    /// `velocities`.
    pub velocities: Option<Vec<f64>>,
    /// `shots`.
    pub shots: usize,
    /// `choose_sensors`.
    pub choose_sensors: Option<usize>,
    /// `candidates`.
    pub candidates: Option<Vec<usize>>,
    /// `target`.
    pub target: DesignTarget,
    /// `velocity_sd_m_s`.
    pub velocity_sd_m_s: Option<f64>,
    /// `gain_sd`.
    pub gain_sd: Option<f64>,
    /// `tolerance`: per law parameter, the largest acceptable predicted sd.
    pub tolerance: Vec<(LawParam, f64)>,
    /// `json`.
    pub json: bool,
    /// `out`.
    pub out: Option<PathBuf>,
}

impl Default for DesignOptions {
    fn default() -> Self {
        let n = NoiseModel::default();
        DesignOptions {
            fit: FitOptions::default(),
            values: LawOptions::default(),
            noise_n: None,
            noise_frac: n.frac,
            noise_rho: n.rho,
            until_us: None,
            step_us: DEFAULT_STEP_US,
            velocities: None,
            shots: 1,
            choose_sensors: None,
            candidates: None,
            target: DesignTarget::default(),
            velocity_sd_m_s: None,
            gain_sd: None,
            tolerance: Vec::new(),
            json: false,
            out: None,
        }
    }
}

impl CommandOptions for DesignOptions {
    const COMMAND: &'static str = "design";

    /// The options of `granfit design`.
    fn options() -> Options<Self> {
        // The law's values; the law itself is the fit options' `law`.
        let mut defs: Vec<OptionDef<Self>> = law_options(|c: &mut Self| &mut c.values)
            .into_iter()
            .filter(|d| d.name != "law")
            .collect();
        defs.extend(noise_and_record_options());
        defs.extend(choice_and_output_options());
        // The fit options; `sensors` there is the design's (recorded and fitted).
        defs.extend(
            fit_options(|c: &mut Self| &mut c.fit)
                .into_iter()
                .map(|mut d| {
                    if d.name == "sensors" {
                        d.help = "Sensor beads recorded and fitted, comma separated (default: the \
                          recording's, else 9,16,24,31,40,50,56,63)."
                            .into();
                    }
                    d
                }),
        );
        Options::new(defs)
    }
}

impl DesignOptions {
    /// The sensor search `choose_sensors`, `candidates` and `target` ask for, if any.
    pub fn search(&self) -> Option<SensorSearch> {
        self.choose_sensors.map(|k| SensorSearch {
            k,
            candidates: self.candidates.clone(),
            target: self.target,
        })
    }

    /// The fit settings and the design, checked. Without values the law's parameters are at
    /// their typical values ([`Params::typical`]).
    pub fn settings(&self) -> Result<(FitSettings, DesignSettings), OptionError> {
        let settings = self.fit.settings()?;
        let law = LawOptions {
            law: self.fit.law,
            values: self.values.values,
        };
        let params = if law.values.iter().all(Option::is_none) {
            Params::typical(law.law)
        } else {
            law.params()?
        };
        let d = DesignSettings {
            params,
            noise: NoiseModel {
                sd_n: self.noise_n,
                frac: self.noise_frac,
                rho: self.noise_rho,
            },
            sensors: self.fit.sensors.clone(),
            until_us: self.until_us,
            step_us: self.step_us,
            velocities: self.velocities.clone(),
            shots: self.shots,
            velocity_sd_m_s: self.velocity_sd_m_s,
            gain_sd: self.gain_sd,
            tolerances: self.tolerance.clone(),
        };
        d.validate()
            .map_err(|e| OptionError::invalid(e.to_string()))?;
        Ok((settings, d))
    }
}

/// `NAME=SD,…` of `tolerance`, each NAME a law parameter (with a "did you mean").
fn parse_tolerances(text: &str) -> Result<Vec<(LawParam, f64)>, OptionError> {
    let bad = |m: String| OptionError::invalid(format!("`tolerance` {m}"));
    text.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|item| {
            let (name, sd) = item
                .split_once('=')
                .ok_or_else(|| bad(format!("{item:?}: expected NAME=SD")))?;
            let q = LawParam::of_name(name.trim()).ok_or_else(|| {
                let hint = crate::io::did_you_mean(name.trim(), &LawParam::names())
                    .map_or(String::new(), |h| format!("; did you mean {h}?"));
                bad(format!(
                    "{name:?} is not a law parameter (expected alpha, gamma or tau_us{hint})"
                ))
            })?;
            let sd: f64 = sd
                .trim()
                .parse()
                .map_err(|_| bad(format!("{item:?}: {sd:?} is not a number")))?;
            Ok((q, sd))
        })
        .collect()
}

/// `noise_n`, `noise_frac`, `noise_rho`, `until_us`, `step_us`, `velocities`, `shots`.
fn noise_and_record_options() -> Vec<OptionDef<DesignOptions>> {
    let n = NoiseModel::default();
    vec![
        OptionDef::new(
            "noise_n",
            Kind::Number,
            "Noise sd of every sample, N (default: `noise_frac` of the largest clean peak).",
            |c: &mut DesignOptions, v| {
                c.noise_n = Some(v.number());
                Ok(())
            },
        ),
        OptionDef::new(
            "noise_frac",
            Kind::Number,
            "Noise sd as a fraction of the largest clean peak over the sensors, when \
             `noise_n` is not given.",
            |c: &mut DesignOptions, v| {
                c.noise_frac = v.number();
                Ok(())
            },
        )
        .default(n.frac.to_string()),
        OptionDef::new(
            "noise_rho",
            Kind::Number,
            "Lag-1 correlation of successive noise samples (AR(1); 0 is white noise).",
            |c: &mut DesignOptions, v| {
                c.noise_rho = v.number();
                Ok(())
            },
        )
        .default(n.rho.to_string())
        .negative(),
        OptionDef::new(
            "until_us",
            Kind::Number,
            "Last recorded time in µs (default: the recording's, else the farthest \
             sensor's pulse peak + 100 µs).",
            |c: &mut DesignOptions, v| {
                c.until_us = Some(v.number());
                Ok(())
            },
        ),
        OptionDef::new(
            "step_us",
            Kind::Number,
            "Sampling interval in µs.",
            |c: &mut DesignOptions, v| {
                c.step_us = v.number();
                Ok(())
            },
        )
        .default(DEFAULT_STEP_US.to_string()),
        OptionDef::new(
            "velocities",
            Kind::Series,
            "Impact velocities of a campaign in m/s, comma separated: the prediction for \
             each, and for the campaign that pools them (default: the manifest's).",
            |c: &mut DesignOptions, v| {
                c.velocities = Some(v.numbers());
                Ok(())
            },
        ),
        OptionDef::new(
            "shots",
            Kind::Count,
            "Shots per velocity of the campaign.",
            |c: &mut DesignOptions, v| {
                c.shots = usize::try_from(v.count()).unwrap_or(usize::MAX);
                Ok(())
            },
        )
        .default("1"),
    ]
}

/// `choose_sensors`, `candidates`, `target`, `velocity_sd_m_s`, `gain_sd`, `tolerance`, `json`,
/// `out`.
fn choice_and_output_options() -> Vec<OptionDef<DesignOptions>> {
    vec![
        OptionDef::new(
            "choose_sensors",
            Kind::Count,
            "Choose this many sensor beads among `candidates` that minimise the predicted \
             `target` (greedy, then exchanges), and report the design there (default: \
             predict the given sensors).",
            |c: &mut DesignOptions, v| {
                c.choose_sensors = Some(usize::try_from(v.count()).unwrap_or(usize::MAX));
                Ok(())
            },
        ),
        OptionDef::new(
            "candidates",
            Kind::Beads,
            "Beads `choose_sensors` chooses from, comma separated (default: every bead).",
            |c: &mut DesignOptions, v| {
                c.candidates = Some(v.beads());
                Ok(())
            },
        )
        .requires(&["choose_sensors"]),
        OptionDef::new(
            "target",
            Kind::Choice(DesignTarget::docs()),
            "What `choose_sensors` minimises: alpha or gamma (its predicted sd), or det \
             (the determinant of their predicted covariance, D-optimality).",
            |c: &mut DesignOptions, v| {
                c.target = v.choice();
                Ok(())
            },
        )
        .default(DesignTarget::default().choice_name()),
        OptionDef::new(
            "velocity_sd_m_s",
            Kind::Number,
            "Stated sd of the impact velocity, m/s, instead of the manifest's \
             impact_velocity_sd_m_s (a prior on the fitted velocity; scaled with the \
             velocity for a campaign's others).",
            |c: &mut DesignOptions, v| {
                c.velocity_sd_m_s = Some(v.number());
                Ok(())
            },
        ),
        OptionDef::new(
            "gain_sd",
            Kind::Number,
            "Stated sd of the sensor gains instead of the manifest's [sensors] gain_sd (a \
             prior on each fitted gain).",
            |c: &mut DesignOptions, v| {
                c.gain_sd = Some(v.number());
                Ok(())
            },
        ),
        OptionDef::new(
            "tolerance",
            Kind::Text,
            "Largest acceptable predicted sd per law parameter, NAME=SD comma separated \
             (alpha=0.01,gamma=0.05): a prediction above it is warned of, as one above the \
             parameter's range is (default: none).",
            |c: &mut DesignOptions, v| {
                c.tolerance = parse_tolerances(&v.text())?;
                Ok(())
            },
        ),
        json_option(|c: &mut DesignOptions| &mut c.json),
        OptionDef::new(
            "out",
            Kind::Path,
            "Also write, into this folder, the figures design-sensors (the predicted sd \
             with one more sensor at each bead), design-velocity (against the impact \
             velocity: the campaign's, else 9 from 0.6 to 1.4 times the manifest's) and \
             design-budget (.svg and .png), and design.json (default: no files).",
            |c: &mut DesignOptions, v| {
                c.out = Some(v.path());
                Ok(())
            },
        )
        .only(Front::Cli),
    ]
}
