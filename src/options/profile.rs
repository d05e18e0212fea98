//! The options of `granfit profile` ([`ProfileOptions`]): the fit options, the parameters to
//! profile and the grid; [`ProfileOptions::settings`] makes the fit's and the grid's settings.

use super::fit::{fit_options, json_option, FitOptions};
use super::results::{results_options, ResultsOptions};
use super::{CommandOptions, Front, Kind, OptionDef, OptionError, Options};
use crate::estimate::studies::ProfileSettings;
use crate::estimate::FitSettings;
use std::path::PathBuf;

/// The options of `granfit profile` (`granfit.profile`) as given.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileOptions {
    /// The fit options.
    pub fit: FitOptions,
    /// `params` (`None`: every parameter of the law).
    pub params: Option<Vec<String>>,
    /// `points`.
    pub points: usize,
    /// `width_sd`.
    pub width_sd: f64,
    /// `json`.
    pub json: bool,
    /// `out`.
    pub out: Option<PathBuf>,
    /// `results`, `resume`.
    pub results: ResultsOptions,
}

impl Default for ProfileOptions {
    fn default() -> Self {
        let g = ProfileSettings::default();
        ProfileOptions {
            fit: FitOptions::default(),
            params: None,
            points: g.points_per_side,
            width_sd: g.width_sd,
            json: false,
            out: None,
            results: ResultsOptions::default(),
        }
    }
}

impl CommandOptions for ProfileOptions {
    const COMMAND: &'static str = "profile";

    /// The options of `granfit profile`.
    fn options() -> Options<Self> {
        let g = ProfileSettings::default();
        let mut defs = vec![
            OptionDef::new(
                "params",
                Kind::Names,
                "Parameters to profile, comma separated: alpha, gamma, tau_us (default: every \
                 parameter of the law).",
                |c: &mut Self, v| {
                    c.params = Some(v.names());
                    Ok(())
                },
            ),
            OptionDef::new(
                "points",
                Kind::Count,
                "Grid points on each side of the estimate (21 in all by default, more where the \
                 profile has not crossed its threshold at the grid's end).",
                |c: &mut Self, v| {
                    c.points = usize::try_from(v.count()).unwrap_or(usize::MAX);
                    Ok(())
                },
            )
            .default(g.points_per_side.to_string()),
            OptionDef::new(
                "width_sd",
                Kind::Number,
                "Half-width of the grid in standard deviations of the estimate.",
                |c: &mut Self, v| {
                    c.width_sd = v.number();
                    Ok(())
                },
            )
            .default(g.width_sd.to_string()),
            json_option(|c: &mut Self| &mut c.json),
            OptionDef::new(
                "out",
                Kind::Path,
                "Also write, into this folder, a figure per parameter (profile-<name>.svg and \
                 .png) and profile.json (default: no files).",
                |c: &mut Self, v| {
                    c.out = Some(v.path());
                    Ok(())
                },
            )
            .only(Front::Cli),
        ];
        // One experiment: its result can be kept and reused, there is nothing to shard.
        defs.extend(
            results_options(|c: &mut Self| &mut c.results)
                .into_iter()
                .filter(|d| d.name != "shard"),
        );
        defs.extend(fit_options(|c: &mut Self| &mut c.fit));
        Options::new(defs)
    }
}

impl ProfileOptions {
    /// The fit settings and the grid, checked (a bad grid or parameter name is named by the
    /// grid's options).
    pub fn settings(&self) -> Result<(FitSettings, ProfileSettings), OptionError> {
        let settings = self.fit.settings()?;
        let grid = ProfileSettings {
            params: self.params.clone(),
            width_sd: self.width_sd,
            points_per_side: self.points,
            ..ProfileSettings::default()
        };
        let bad = |e: &dyn std::fmt::Display| {
            OptionError::invalid(format!("`params`/`points`/`width_sd`: {e}"))
        };
        grid.validate()
            .map_err(|e| bad(&crate::estimate::FitError::from(e)))?;
        grid.resolve(settings.law(), &[]).map_err(|e| bad(&e))?;
        Ok((settings, grid))
    }
}
