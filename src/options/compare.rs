//! The options of `granfit compare` ([`CompareOptions`]): the fit options (the same for every
//! law) and the laws to compare; [`CompareOptions::settings`] makes the [`CompareSettings`].

use super::choices::Choice;
use super::fit::{fit_options, json_option, FitOptions};
use super::results::{results_options, ResultsOptions};
use super::{CommandOptions, Front, Kind, OptionDef, OptionError, Options};
use crate::chain::law::Law;
use crate::estimate::studies::compare::CompareSettings;
use std::path::PathBuf;

/// The options of `granfit compare` (`granfit.compare`) as given.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CompareOptions {
    /// The fit options (their `law` must stay the default: every law of `laws` is fitted).
    pub fit: FitOptions,
    /// `laws` (`None`: every law).
    pub laws: Option<Vec<Law>>,
    /// `json`.
    pub json: bool,
    /// `out`: the folder of the figures.
    pub out: Option<PathBuf>,
    /// `results`, `resume`, `shard`.
    pub results: ResultsOptions,
}

impl CommandOptions for CompareOptions {
    const COMMAND: &'static str = "compare";

    /// The options of `granfit compare`.
    fn options() -> Options<Self> {
        let mut defs = fit_options(|c: &mut Self| &mut c.fit);
        defs.extend([
            OptionDef::new(
                "laws",
                Kind::Choices(Law::docs()),
                "The laws to compare, comma separated (default: laplacian,contact,dashpot,\
                 kuwabara-kono).",
                |c: &mut Self, v| {
                    c.laws = Some(v.choices());
                    Ok(())
                },
            ),
            json_option(|c: &mut Self| &mut c.json),
            OptionDef::new(
                "out",
                Kind::Path,
                "Also write each experiment's comparison figures (SVG and PNG) into this folder \
                 (created if missing; default: no figures).",
                |c: &mut Self, v| {
                    c.out = Some(v.path());
                    Ok(())
                },
            )
            .only(Front::Cli),
        ]);
        defs.extend(results_options(|c: &mut Self| &mut c.results));
        Options::new(defs)
    }
}

impl CompareOptions {
    /// The comparison's settings, checked: every law of `laws` (default all four) with the
    /// fit options; `law` itself must not be given.
    pub fn settings(&self) -> Result<CompareSettings, OptionError> {
        if self.fit.law != Law::default() {
            return Err(OptionError::invalid(
                "compare fits every law of `laws`; `law` is for granfit fit",
            ));
        }
        let settings = CompareSettings {
            laws: self.laws.clone().unwrap_or_else(|| Law::ALL.to_vec()),
            fit: self.fit.settings()?,
        };
        settings
            .validate()
            .map_err(|e| OptionError::invalid(e.to_string()))?;
        Ok(settings)
    }
}
