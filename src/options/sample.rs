//! The options of `granfit sample` ([`SampleOptions`]): the chains, their length and seed, the
//! law parameters' priors, pooling, the output, and the fit options of `granfit fit` (the
//! sampler starts from that fit); [`SampleOptions::settings`] makes the fit's and the sampler's
//! settings.

use super::fit::{fit_options, json_option, FitOptions};
use super::{CommandOptions, Front, Kind, OptionDef, OptionError, Options};
use crate::estimate::posterior::{parse_priors, SampleSettings};
use crate::estimate::FitSettings;
use std::path::PathBuf;

/// The options of `granfit sample` (`granfit.sample`) as given.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleOptions {
    /// The fit options.
    pub fit: FitOptions,
    /// `chains`.
    pub chains: usize,
    /// `draws`.
    pub draws: usize,
    /// `tune`.
    pub tune: usize,
    /// `seed`.
    pub seed: u64,
    /// `max_depth`.
    pub max_depth: u64,
    /// `prior`: each `NAME=normal(MEAN,SD)` or `NAME=uniform`.
    pub prior: Vec<String>,
    /// `pooled`.
    pub pooled: bool,
    /// `json`.
    pub json: bool,
    /// `out`.
    pub out: Option<PathBuf>,
}

impl Default for SampleOptions {
    fn default() -> Self {
        let s = SampleSettings::default();
        SampleOptions {
            fit: FitOptions::default(),
            chains: s.chains,
            draws: s.draws,
            tune: s.tune,
            seed: s.seed,
            max_depth: s.max_depth,
            prior: Vec::new(),
            pooled: false,
            json: false,
            out: None,
        }
    }
}

/// A count option stored as `usize`.
fn count<T: 'static>(
    name: &'static str,
    help: &'static str,
    default: impl ToString,
    get: impl Fn(&mut T) -> &mut usize + Send + Sync + 'static,
) -> OptionDef<T> {
    OptionDef::new(name, Kind::Count, help, move |t, v| {
        *get(t) = usize::try_from(v.count()).unwrap_or(usize::MAX);
        Ok(())
    })
    .default(default.to_string())
}

/// `NAME=normal(MEAN,SD)` items of a list split at every comma, put back together (a comma
/// inside parentheses is an argument's).
fn rejoin(pieces: Vec<String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut depth = 0i32;
    for p in pieces {
        match out.last_mut() {
            Some(last) if depth > 0 => {
                last.push(',');
                last.push_str(&p);
            }
            _ => out.push(p.clone()),
        }
        depth += p.matches('(').count() as i32 - p.matches(')').count() as i32;
    }
    out
}

impl CommandOptions for SampleOptions {
    const COMMAND: &'static str = "sample";

    /// The options of `granfit sample`.
    fn options() -> Options<Self> {
        let s = SampleSettings::default();
        let mut defs = vec![
            count(
                "chains",
                "Chains, run in parallel (R̂ compares them).",
                s.chains,
                |c: &mut Self| &mut c.chains,
            ),
            count(
                "draws",
                "Draws kept per chain, after tuning (at least 10).",
                s.draws,
                |c: &mut Self| &mut c.draws,
            ),
            count(
                "tune",
                "Tuning iterations per chain (step size and mass matrix adapt; not kept).",
                s.tune,
                |c: &mut Self| &mut c.tune,
            ),
            OptionDef::new(
                "seed",
                Kind::Count,
                "Seed of the chains' random streams: the same seed gives the same draws.",
                |c: &mut Self, v| {
                    c.seed = v.count();
                    Ok(())
                },
            )
            .default(s.seed.to_string()),
            OptionDef::new(
                "max_depth",
                Kind::Count,
                "Largest NUTS tree depth (fewer than 2^depth leapfrog steps a draw).",
                |c: &mut Self, v| {
                    c.max_depth = v.count();
                    Ok(())
                },
            )
            .default(s.max_depth.to_string()),
            OptionDef::new(
                "prior",
                Kind::Names,
                "Prior of a law parameter, NAME=normal(MEAN,SD) or NAME=uniform, repeatable or \
                 comma separated (default: uniform within the fit's box; the nuisances' priors \
                 are the manifest's).",
                |c: &mut Self, v| {
                    c.prior.extend(rejoin(v.names()));
                    Ok(())
                },
            ),
            OptionDef::new(
                "pooled",
                Kind::Switch,
                "One posterior of the law's parameters shared by all the experiments given (each \
                 with its own nuisances); without it, exactly one experiment.",
                |c: &mut Self, v| {
                    c.pooled = v.switch();
                    Ok(())
                },
            ),
            json_option(|c: &mut Self| &mut c.json),
            OptionDef::new(
                "out",
                Kind::Path,
                "Also write, into this folder, draws.csv (a column per parameter, with chain and \
                 draw), sample.json, pair plots of the law's parameters with the fit's 2-sd \
                 ellipse and posterior-predictive bands at two sensors (SVG and PNG).",
                |c: &mut Self, v| {
                    c.out = Some(v.path());
                    Ok(())
                },
            )
            .only(Front::Cli),
        ];
        defs.extend(fit_options(|c: &mut Self| &mut c.fit));
        Options::new(defs)
    }
}

impl SampleOptions {
    /// The fit settings and the sampler's, checked (a bad prior or count is named by its
    /// option).
    pub fn settings(&self) -> Result<(FitSettings, SampleSettings), OptionError> {
        let fit = self.fit.settings()?;
        let priors = parse_priors(&self.prior, fit.law())
            .map_err(|e| OptionError::invalid(format!("`prior`: {e}")))?;
        let s = SampleSettings {
            chains: self.chains,
            draws: self.draws,
            tune: self.tune,
            seed: self.seed,
            max_depth: self.max_depth,
            priors,
            ..SampleSettings::default()
        };
        s.validate()
            .map_err(|e| OptionError::invalid(e.to_string()))?;
        Ok((fit, s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn priors_are_put_back_together_and_bad_counts_refused() {
        let pieces = ["alpha=normal(1.8", "0.1)", "gamma=uniform"]
            .map(String::from)
            .to_vec();
        assert_eq!(rejoin(pieces), ["alpha=normal(1.8,0.1)", "gamma=uniform"]);
        let mut o = SampleOptions {
            prior: vec!["alpha=normal(1.8,0.1)".into()],
            ..SampleOptions::default()
        };
        let (_, s) = o.settings().unwrap();
        assert_eq!(s.priors.len(), 1);
        o.draws = 0;
        let e = o.settings().unwrap_err().to_string();
        assert!(e.contains("draws"), "{e}");
        o.draws = 100;
        o.prior = vec!["alpah=normal(1,1)".into()];
        let e = o.settings().unwrap_err().to_string();
        assert!(e.contains("did you mean 'alpha'"), "{e}");
    }
}
