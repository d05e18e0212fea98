//! Building the nuisance parameters of a fit from what each experiment states
//! ([`crate::estimate::objective::Stated`]) and how the settings treat each group
//! ([`super::NuisanceMode`]): a stated sd makes a nuisance a parameter with that
//! Gaussian prior, `free` a parameter without one, `fixed` (or no sd) holds it at the stated
//! value (docs/model.md §8). One step per group: impact velocities (per experiment), sensor
//! gains (per sensor and experiment, or per bead when shared), the RC constant (shared when
//! every experiment states the same). [`ParameterLayout::for_members`] is the entry point.
//!
//! [`ParameterLayout::for_members`]: super::ParameterLayout::for_members

use super::entry::{MemberNuisances, Parameter, Prior, StepTolerance, Value};
use super::kinds::{NuisanceMode, ParameterKind};
use super::settings::ParameterSettings;
use crate::estimate::objective::Stated;
use crate::settings::SettingsError;

/// The parameters so far and each member's nuisances, group by group.
pub(crate) struct NuisanceBuilder<'a> {
    settings: &'a ParameterSettings,
    stated: &'a [Stated],
    parameters: Vec<Parameter>,
    members: Vec<MemberNuisances>,
}

/// An sd (or RC) a manifest may state: finite and > 0.
fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// `None`: held at the stated value; `Some(prior)`: a parameter, with that prior or none.
fn prior_of(mode: NuisanceMode, mean: f64, sd: Option<f64>) -> Option<Option<Prior>> {
    match (mode, sd) {
        (NuisanceMode::Fixed, _) | (NuisanceMode::Manifest, None) => None,
        (NuisanceMode::Free, _) => Some(None),
        (NuisanceMode::Manifest, Some(std)) => Some(Some(Prior { mean, std })),
    }
}

impl<'a> NuisanceBuilder<'a> {
    /// Starts from `parameters` (α, γ and the trigger offsets).
    pub(crate) fn new(
        settings: &'a ParameterSettings,
        parameters: Vec<Parameter>,
        stated: &'a [Stated],
    ) -> Self {
        let members = stated
            .iter()
            .map(|s| MemberNuisances {
                stated_velocity_m_s: s.velocity_m_s,
                ..Default::default()
            })
            .collect();
        NuisanceBuilder {
            settings,
            stated,
            parameters,
            members,
        }
    }

    /// The parameters and each member's nuisances.
    pub(crate) fn finish(self) -> (Vec<Parameter>, Vec<MemberNuisances>) {
        (self.parameters, self.members)
    }

    /// One impact velocity per experiment that states its sd (or with `free`), bounded to
    /// ±`velocity_bounds_rel` of the stated value.
    pub(crate) fn velocities(mut self) -> Result<Self, SettingsError> {
        let settings = self.settings;
        for (e, s) in self.stated.iter().enumerate() {
            let v = s.velocity_m_s;
            if let Some(sd) = s.velocity_sd_m_s.filter(|&sd| !positive(sd)) {
                return Err(SettingsError::Stated {
                    experiment: e,
                    name: "impact_velocity_sd_m_s".into(),
                    value: sd,
                });
            }
            let Some(prior) = prior_of(settings.velocity, v, s.velocity_sd_m_s) else {
                continue;
            };
            let r = settings.velocity_bounds_rel;
            self.members[e].velocity = Some(self.parameters.len());
            self.parameters.push(Parameter {
                name: format!("velocity[{e}]"),
                kind: ParameterKind::Velocity { experiment: e },
                bounds: (v * (1.0 - r), v * (1.0 + r)),
                step_tolerance: StepTolerance::Relative {
                    factor: settings.tolerances.velocity_rel,
                    floor: 1e-3,
                },
                prior,
                nominal: v,
            });
        }
        Ok(self)
    }

    /// Sensor gains: one per sensor and experiment, or with `shared_gains` one per bead shared
    /// by every experiment that records it (their stated priors must agree). Nothing when no
    /// experiment states a gain other than 1 or an sd (and gains are not free).
    pub(crate) fn gains(mut self) -> Result<Self, SettingsError> {
        let mode = self.settings.gains;
        let any_gain = self.stated.iter().any(|s| {
            s.gains
                .iter()
                .any(|g| g.1 != 1.0 || prior_of(mode, g.1, g.2).is_some())
        });
        if !any_gain {
            return Ok(self);
        }
        // (bead, entry, mean, sd) of each shared gain.
        let mut shared: Vec<(usize, usize, f64, Option<f64>)> = Vec::new();
        for (e, s) in self.stated.iter().enumerate() {
            for &(bead, mean, sd) in &s.gains {
                if let Some(sd) = sd.filter(|&sd| !positive(sd)) {
                    return Err(SettingsError::Stated {
                        experiment: e,
                        name: format!("gain_sd of bead {bead}"),
                        value: sd,
                    });
                }
                let value = match prior_of(mode, mean, sd) {
                    None => Value::Fixed(mean),
                    Some(prior) if self.settings.shared_gains => {
                        match shared.iter().find(|x| x.0 == bead) {
                            Some(&(_, i, m0, sd0)) => {
                                if m0 != mean || sd0 != sd {
                                    return Err(SettingsError::SharedGains {
                                        bead,
                                        experiment: e,
                                        mean,
                                        sd,
                                        mean0: m0,
                                        sd0,
                                    });
                                }
                                Value::Parameter(i)
                            }
                            None => {
                                shared.push((bead, self.parameters.len(), mean, sd));
                                self.push_gain(bead, None, prior, mean)
                            }
                        }
                    }
                    Some(prior) => self.push_gain(bead, Some(e), prior, mean),
                };
                self.members[e].gains.push(value);
            }
        }
        Ok(self)
    }

    /// A gain parameter of `bead` (of experiment `experiment`, or shared).
    fn push_gain(
        &mut self,
        bead: usize,
        experiment: Option<usize>,
        prior: Option<Prior>,
        mean: f64,
    ) -> Value {
        let (lo, hi) = self.settings.gain_bounds;
        self.parameters.push(Parameter {
            name: match experiment {
                Some(e) => format!("gain[{e}].bead_{bead}"),
                None => format!("gain.bead_{bead}"),
            },
            kind: ParameterKind::Gain { bead, experiment },
            bounds: (lo.min(mean), hi.max(mean)),
            step_tolerance: StepTolerance::Absolute(self.settings.tolerances.gain),
            prior,
            nominal: mean,
        });
        Value::Parameter(self.parameters.len() - 1)
    }

    /// The RC constant of every experiment that states one: held, or a parameter — shared by
    /// all experiments when they state the same RC and sd, else one per experiment.
    pub(crate) fn rc(mut self) -> Result<Self, SettingsError> {
        let settings = self.settings;
        let stated = self.stated;
        for (e, s) in stated.iter().enumerate() {
            for (name, v) in [("rc_us", s.rc_us), ("rc_sd_us", s.rc_sd_us)] {
                if let Some(v) = v.filter(|&v| !positive(v)) {
                    return Err(SettingsError::Stated {
                        experiment: e,
                        name: name.into(),
                        value: v,
                    });
                }
            }
            if settings.rc == NuisanceMode::Free && s.rc_us.is_none() {
                return Err(SettingsError::FreeRcWithoutStart(e));
            }
        }
        let agree = stated
            .windows(2)
            .all(|w| w[0].rc_us == w[1].rc_us && w[0].rc_sd_us == w[1].rc_sd_us);
        let shared = agree && stated.len() > 1;
        let mut shared_rc: Option<usize> = None;
        for (e, s) in stated.iter().enumerate() {
            let Some(rc) = s.rc_us else { continue };
            self.members[e].rc = Some(match (prior_of(settings.rc, rc, s.rc_sd_us), shared_rc) {
                (None, _) => Value::Fixed(rc),
                (Some(_), Some(i)) if shared => Value::Parameter(i),
                (Some(prior), _) => {
                    let experiment = (!shared).then_some(e);
                    let (lo, hi) = settings.rc_bounds_us;
                    self.parameters.push(Parameter {
                        name: match experiment {
                            Some(e) => format!("rc[{e}]"),
                            None => "rc".into(),
                        },
                        kind: ParameterKind::Rc { experiment },
                        bounds: (lo.min(rc), hi.max(rc)),
                        step_tolerance: StepTolerance::Relative {
                            factor: settings.tolerances.rc_rel,
                            floor: 1.0,
                        },
                        prior,
                        nominal: rc,
                    });
                    let i = self.parameters.len() - 1;
                    if experiment.is_none() {
                        shared_rc = Some(i);
                    }
                    Value::Parameter(i)
                }
            });
        }
        Ok(self)
    }
}
