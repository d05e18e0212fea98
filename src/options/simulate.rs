//! The options of `granfit simulate` ([`SimulateOptions`]): the law and its parameters, the
//! tolerance, what is recorded (sensors and times) and how the sensors read (an RC high-pass),
//! checked by [`SimulateOptions::check`]; [`SimulateOptions::request`] builds the request once the
//! recording's sensors and times (if any) are known.

use super::law::{law_options, LawOptions};
use super::{CommandOptions, Front, Kind, OptionDef, OptionError, Options};
use crate::chain::law::Params;
use crate::chain::simulate::{Request, SimSettings};
use crate::limits;

/// The default sampling interval of `until_us` grids (µs).
pub const DEFAULT_STEP_US: f64 = 0.2;
use std::path::PathBuf;

/// The options of `granfit simulate` (`granfit.simulate`) as given.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulateOptions {
    /// `law`, `alpha`, `gamma`, `tau_us`.
    pub law: LawOptions,
    /// `out` (command line: the CSV; default stdout).
    pub out: Option<PathBuf>,
    /// `rtol`.
    pub rtol: Option<f64>,
    /// `sensors`.
    pub sensors: Option<Vec<usize>>,
    /// `until_us`.
    pub until_us: Option<f64>,
    /// `step_us`.
    pub step_us: f64,
    /// `times_us` (Python: the sample times).
    pub times_us: Option<Vec<f64>>,
    /// `sensitivities`.
    pub sensitivities: bool,
    /// `velocity_sensitivity`.
    pub velocity_sensitivity: bool,
    /// `rc_us`.
    pub rc_us: Option<f64>,
    /// `velocity`.
    pub velocity: Option<f64>,
}

impl Default for SimulateOptions {
    fn default() -> Self {
        SimulateOptions {
            law: LawOptions::default(),
            out: None,
            rtol: None,
            sensors: None,
            until_us: None,
            step_us: DEFAULT_STEP_US,
            times_us: None,
            sensitivities: false,
            velocity_sensitivity: false,
            rc_us: None,
            velocity: None,
        }
    }
}

impl CommandOptions for SimulateOptions {
    const COMMAND: &'static str = "simulate";

    /// The options of `granfit simulate`.
    fn options() -> Options<Self> {
        let mut defs = law_options(|c: &mut Self| &mut c.law);
        defs.extend([
            OptionDef::new(
                "out",
                Kind::Path,
                "Output CSV (default: stdout). Never one of the inputs.",
                |c: &mut Self, v| {
                    c.out = Some(v.path());
                    Ok(())
                },
            )
            .only(Front::Cli),
            OptionDef::new(
                "rtol",
                Kind::Number,
                "Integrator relative tolerance.",
                |c: &mut Self, v| {
                    c.rtol = Some(v.number());
                    Ok(())
                },
            )
            .default(SimSettings::default().rtol.to_string()),
        ]);
        defs.extend(sampling_options());
        defs.extend([
            OptionDef::new(
                "sensitivities",
                Kind::Switch,
                "Also compute ∂F/∂θ for each of the law's parameters (on the command line also \
                 ∂F/∂v_imp: columns dalpha_bead_<n>, dgamma_bead_<n>, dvelocity_bead_<n>; N, N \
                 per unit γ, N per m/s).",
                |c: &mut Self, v| {
                    c.sensitivities = v.switch();
                    Ok(())
                },
            ),
            OptionDef::new(
                "velocity_sensitivity",
                Kind::Switch,
                "Also compute ∂F/∂v_imp (implies `sensitivities`).",
                |c: &mut Self, v| {
                    c.velocity_sensitivity = v.switch();
                    Ok(())
                },
            )
            .only(Front::Python),
            OptionDef::new(
                "rc_us",
                Kind::Number,
                "Read the sensors through a first-order RC high-pass of this time constant, µs \
                 (τ y′ + y = τ F′ from t = 0; the sensitivities are filtered alike). Default: \
                 ideal sensors.",
                |c: &mut Self, v| {
                    c.rc_us = Some(v.number());
                    Ok(())
                },
            )
            .negative(),
            OptionDef::new(
                "velocity",
                Kind::Number,
                "Impact velocity in m/s (default: the experiment's or scene's).",
                |c: &mut Self, v| {
                    c.velocity = Some(v.number());
                    Ok(())
                },
            )
            .only(Front::Python),
        ]);
        Options::new(defs)
    }
}

/// `sensors`, `until_us`, `step_us` and `times_us`: where and when the forces are sampled.
fn sampling_options() -> Vec<OptionDef<SimulateOptions>> {
    vec![
        OptionDef::new(
            "sensors",
            Kind::Beads,
            "Sensor beads, comma separated (default: the recording's).",
            |c: &mut SimulateOptions, v| {
                c.sensors = Some(v.beads());
                Ok(())
            },
        ),
        OptionDef::new(
            "until_us",
            Kind::Number,
            "Last sample time in µs, sampling every `step_us` from 0 (default: the \
             recording's times).",
            |c: &mut SimulateOptions, v| {
                c.until_us = Some(v.number());
                Ok(())
            },
        ),
        OptionDef::new(
            "step_us",
            Kind::Number,
            "Sampling interval in µs with `until_us`.",
            |c: &mut SimulateOptions, v| {
                c.step_us = v.number();
                Ok(())
            },
        )
        .default(DEFAULT_STEP_US.to_string()),
        OptionDef::new(
            "times_us",
            Kind::Series,
            "Sample times in µs, strictly increasing (default: the recording's).",
            |c: &mut SimulateOptions, v| {
                c.times_us = Some(v.numbers());
                Ok(())
            },
        )
        .only(Front::Python),
    ]
}

impl SimulateOptions {
    /// The law's parameters and the simulator's settings, after checking the values that do not
    /// depend on the scene (`rc_us` > 0, `rtol` within the limits).
    pub fn check(&self) -> Result<(Params, SimSettings), OptionError> {
        if let Some(rc) = self.rc_us {
            if !(rc.is_finite() && rc > 0.0) {
                return Err(OptionError::invalid(format!(
                    "`rc_us` {rc} is not allowed (expected a finite time constant > 0 µs)"
                )));
            }
        }
        if let Some(r) = self.rtol {
            limits::check_rtol("rtol", r, 1.0).map_err(OptionError::Limit)?;
        }
        let params = self.law.params()?;
        let settings = SimSettings {
            rtol: self.rtol.unwrap_or(SimSettings::default().rtol),
            ..Default::default()
        };
        Ok((params, settings))
    }

    /// The sample times: `times_us`, else every `step_us` to `until_us`, else the recording's
    /// (`recorded`); `what` names the target in the error when there is none.
    pub fn times(&self, recorded: Option<&[f64]>, what: &str) -> Result<Vec<f64>, OptionError> {
        if let Some(t) = &self.times_us {
            if self.until_us.is_some() {
                return Err(OptionError::invalid(
                    "give `times_us` or `until_us`, not both",
                ));
            }
            return Ok(t.clone());
        }
        match (self.until_us, recorded) {
            (Some(until), _) => self.grid(until),
            (None, Some(t)) => Ok(t.to_vec()),
            (None, None) => Err(OptionError::invalid(format!(
                "{what}no recording to take the times from; give `sensors` and `until_us` to \
                 choose what to record"
            ))),
        }
    }

    /// Every `step_us` from 0 to `until`, bounded by the limits before it is built.
    fn grid(&self, until: f64) -> Result<Vec<f64>, OptionError> {
        let step = self.step_us;
        if !(step.is_finite() && step > 0.0) {
            return Err(OptionError::invalid(format!(
                "`step_us` {step} (expected a finite interval > 0 µs)"
            )));
        }
        if !(until.is_finite() && until > 0.0) {
            return Err(OptionError::invalid(format!(
                "`until_us` {until} (expected a finite time > 0 µs)"
            )));
        }
        // Force (and up to 3 sensitivities) per sensor.
        let sensors = self.sensors.as_ref().map_or(1, Vec::len);
        let columns = sensors * if self.sensitivities { 4 } else { 1 };
        limits::check_values(
            format!(
                "`until_us` {} with `step_us` {}",
                limits::show(until),
                limits::show(step)
            ),
            limits::grid_samples(until, step),
            columns,
        )
        .map_err(|e| OptionError::invalid(e.to_string()))?;
        Request::try_grid(vec![], until, step, false)
            .map(|r| r.times_us)
            .map_err(|e| OptionError::invalid(e.to_string()))
    }

    /// The request: `sensors` (else the recording's, `recorded`), at `times`, with the
    /// sensitivities asked for (`velocity`: also ∂F/∂v_imp).
    pub fn request(
        &self,
        recorded: Option<&[usize]>,
        times_us: Vec<f64>,
        velocity: bool,
        what: &str,
    ) -> Result<Request, OptionError> {
        let sensors = match (&self.sensors, recorded) {
            (Some(s), _) => s.clone(),
            (None, Some(r)) => r.to_vec(),
            (None, None) => {
                return Err(OptionError::invalid(format!(
                    "{what}no recording to take the sensors from; give `sensors`"
                )))
            }
        };
        Ok(Request {
            sensors,
            times_us,
            sensitivities: self.sensitivities || velocity,
            velocity_sensitivity: velocity,
            contacts: vec![],
        })
    }
}
