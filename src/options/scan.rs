//! The options of `granfit scan` ([`ScanOptions`]: the (α, γ) grid, the sensor, the law, the
//! tolerance, the output folder and how the recording is read) and of `granfit plot`
//! ([`PlotOptions`]: the output folder, fixed (α, γ) instead of a fit, the sensors and the
//! comparison models).

use super::fit::{recording_options, RecordingOptions};
use super::law::law_option;
use super::{CommandOptions, Front, Kind, OptionDef, OptionError, Options};
use crate::chain::law::{Law, LawParam, Params};
use crate::estimate::studies::scan::{Axis, ScanSettings};
use crate::limits;
use std::path::PathBuf;

/// The options of `granfit scan` (`granfit.scan`) as given.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanOptions {
    /// `alpha`: the α grid `START:END:N`.
    pub alpha: Option<String>,
    /// `gamma`: the γ grid.
    pub gamma: Option<String>,
    /// `sensor`.
    pub sensor: Option<usize>,
    /// `out`.
    pub out: Option<PathBuf>,
    /// `law`.
    pub law: Law,
    /// `rtol`.
    pub rtol: f64,
    /// `baseline`, `fit_trigger`.
    pub recording: RecordingOptions,
}

impl Default for ScanOptions {
    fn default() -> Self {
        ScanOptions {
            alpha: None,
            gamma: None,
            sensor: None,
            out: None,
            law: Law::default(),
            rtol: ScanSettings::default().rtol,
            recording: RecordingOptions::default(),
        }
    }
}

/// The grids a scan maps, checked: the given ones, `None` for the default grid around the fit.
pub type Grids = (Option<Axis>, Option<Axis>);

impl CommandOptions for ScanOptions {
    const COMMAND: &'static str = "scan";

    /// The options of `granfit scan`.
    fn options() -> Options<Self> {
        let mut defs = vec![
            OptionDef::new(
                "alpha",
                Kind::Grid,
                "α grid START:END:N (default: the fitted α ± 0.5, 41 points).",
                |c: &mut Self, v| {
                    c.alpha = Some(v.text());
                    Ok(())
                },
            ),
            OptionDef::new(
                "gamma",
                Kind::Grid,
                "γ grid START:END:N (default: the fitted γ × [1.4, 0.6], 41 points).",
                |c: &mut Self, v| {
                    c.gamma = Some(v.text());
                    Ok(())
                },
            )
            .negative(),
            OptionDef::new(
                "sensor",
                Kind::Count,
                "Map Δ_n of this sensor only (default: four recorded sensors spread along the \
                 chain).",
                |c: &mut Self, v| {
                    c.sensor = Some(usize::try_from(v.count()).unwrap_or(usize::MAX));
                    Ok(())
                },
            ),
            OptionDef::new(
                "out",
                Kind::Path,
                "Output folder for CSVs and figures (default: scan-<name> in the current folder; \
                 Python: none).",
                |c: &mut Self, v| {
                    c.out = Some(v.path());
                    Ok(())
                },
            ),
            law_option(|c: &mut Self| &mut c.law),
            OptionDef::new(
                "rtol",
                Kind::Number,
                "Simulator tolerance per grid point.",
                |c: &mut Self, v| {
                    c.rtol = v.number();
                    Ok(())
                },
            )
            .default(ScanSettings::default().rtol.to_string()),
        ];
        defs.extend(recording_options(|c: &mut Self| &mut c.recording));
        Options::new(defs)
    }
}

impl ScanOptions {
    /// The law (one with α and γ), the tolerance and the grids, checked before any work: the
    /// grid's size against the limits, with the default 41 points for a grid not given.
    pub fn check(&self) -> Result<Grids, OptionError> {
        if !self.law.is_alpha_gamma() {
            return Err(OptionError::invalid(format!(
                "`law` {}: scan maps the (alpha, gamma) plane, and this law has only {} \
                 (expected laplacian or contact; for one parameter use granfit profile)",
                self.law,
                self.law.param_names().join(", ")
            )));
        }
        let r = self.rtol;
        if !(r.is_finite() && r > 0.0 && r < 1.0) {
            return Err(OptionError::invalid(format!(
                "`rtol` {r} (expected 0 < rtol < 1)"
            )));
        }
        limits::check_rtol("rtol", r, 1.0).map_err(OptionError::Limit)?;
        let parse = |name: &str, s: &Option<String>| -> Result<Option<Axis>, OptionError> {
            s.as_deref()
                .map(|t| Axis::parse(t).map_err(|e| OptionError::invalid(format!("`{name}`: {e}"))))
                .transpose()
        };
        let (alpha, gamma) = (parse("alpha", &self.alpha)?, parse("gamma", &self.gamma)?);
        let default_n = Axis::around(Params::new(1.0, -1.0)).0;
        Axis::check_grid(
            alpha.as_ref().unwrap_or(&default_n),
            gamma.as_ref().unwrap_or(&default_n),
        )
        .map_err(|e| {
            let what = match (&self.alpha, &self.gamma) {
                (Some(x), Some(y)) => format!("`alpha` {x} `gamma` {y}"),
                (Some(x), None) => format!("`alpha` {x} (with the default 41 γ points)"),
                (None, Some(y)) => format!("`gamma` {y} (with the default 41 α points)"),
                (None, None) => "the default grid".to_string(),
            };
            OptionError::invalid(e.with_what(what).to_string())
        })?;
        Ok((alpha, gamma))
    }

    /// The scan's settings.
    pub fn settings(&self) -> ScanSettings {
        ScanSettings {
            sensors: self.sensor.map(|b| vec![b]),
            rtol: self.rtol,
            law: self.law,
            ..Default::default()
        }
    }
}

/// The options of `granfit plot` (`granfit.plot`) as given.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlotOptions {
    /// `out`.
    pub out: Option<PathBuf>,
    /// `alpha`, `gamma`: plot at these instead of fitting.
    pub at: [Option<f64>; 2],
    /// `sensors`.
    pub sensors: Option<Vec<usize>>,
    /// `compare`.
    pub compare: Option<String>,
    /// `law`.
    pub law: Law,
    /// `baseline`, `fit_trigger`.
    pub recording: RecordingOptions,
}

impl CommandOptions for PlotOptions {
    const COMMAND: &'static str = "plot";

    /// The options of `granfit plot`.
    fn options() -> Options<Self> {
        let mut defs = vec![
            OptionDef::new(
                "out",
                Kind::Path,
                "Output folder (default: plots-<name> in the current folder).",
                |c: &mut Self, v| {
                    c.out = Some(v.path());
                    Ok(())
                },
            )
            .only(Front::Cli),
            OptionDef::new(
                "alpha",
                Kind::Number,
                "Use this α instead of fitting (needs `gamma`; no ±sd band then).",
                |c: &mut Self, v| {
                    c.at[0] = Some(v.number());
                    Ok(())
                },
            )
            .requires(&["gamma"]),
            OptionDef::new(
                "gamma",
                Kind::Number,
                "Use this γ instead of fitting (needs `alpha`).",
                |c: &mut Self, v| {
                    c.at[1] = Some(v.number());
                    Ok(())
                },
            )
            .requires(&["alpha"])
            .negative(),
            OptionDef::new(
                "sensors",
                Kind::Beads,
                "Sensors for the force-against-time figures (default: the second and the \
                 second-to-last recorded sensor, as the paper's Fig. 3 shows beads 16 and 56).",
                |c: &mut Self, v| {
                    c.sensors = Some(v.beads());
                    Ok(())
                },
            ),
            OptionDef::new(
                "compare",
                Kind::Text,
                "Extra (α, γ) models for the force-against-time figures, `A,G;A,G` (default: α \
                 = 1 and α = 1.4 at the fitted γ, beside the fit — the paper's Fig. 4c \
                 comparison).",
                |c: &mut Self, v| {
                    c.compare = Some(v.text());
                    Ok(())
                },
            )
            .negative(),
            law_option(|c: &mut Self| &mut c.law),
        ];
        defs.extend(recording_options(|c: &mut Self| &mut c.recording));
        Options::new(defs)
    }
}

impl PlotOptions {
    /// The parameters to plot at instead of fitting, if given (both or neither; the paper's
    /// law's).
    pub fn fixed(&self) -> Result<Option<Params>, OptionError> {
        match self.at {
            [Some(a), Some(g)] => {
                let p = Params::new(a, g);
                p.validate()
                    .map_err(|e| OptionError::invalid(e.to_string()))?;
                if self.law != Law::Laplacian {
                    return Err(OptionError::invalid(format!(
                        "`alpha`/`gamma` plot the paper's law; with `law` {} the fit gives the \
                         parameters",
                        self.law
                    )));
                }
                Ok(Some(p))
            }
            [None, None] => Ok(None),
            _ => Err(OptionError::invalid(
                "`alpha` and `gamma` go together (give both or neither)",
            )),
        }
    }

    /// The comparison models of `compare`, if given.
    pub fn models(&self) -> Result<Option<Vec<Params>>, OptionError> {
        let Some(text) = &self.compare else {
            return Ok(None);
        };
        text.split(';')
            .filter(|s| !s.trim().is_empty())
            .map(|pair| {
                let v: Vec<&str> = pair.split(',').collect();
                let num = |s: &str| s.trim().parse::<f64>().ok().filter(|x| x.is_finite());
                match (
                    v.len(),
                    v.first().and_then(|s| num(s)),
                    v.get(1).and_then(|s| num(s)),
                ) {
                    (2, Some(a), Some(g)) if LawParam::Alpha.allows(a) => Ok(Params::new(a, g)),
                    _ => Err(OptionError::invalid(format!(
                        "`compare`: '{pair}' is not an (α, γ) pair (expected e.g. 1.4,-6 with α > \
                         0)"
                    ))),
                }
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }
}
