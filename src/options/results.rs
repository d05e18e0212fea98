//! The options of a batch that survive a crash and spread over a cluster: `results`, `resume`
//! and `shard` (`granfit fit`, `granfit table`), read into [`ResultsOptions`].

use super::{Front, Kind, OptionDef, OptionError};
use crate::estimate::studies::results::{ResultStore, Shard};
use std::path::PathBuf;

/// `results`, `resume`, `shard` as given.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct ResultsOptions {
    /// `results`: the results folder.
    pub results: Option<PathBuf>,
    /// `resume`: reuse the results in it.
    pub resume: bool,
    /// `shard`: `K/N`.
    pub shard: Option<String>,
}

impl ResultsOptions {
    /// The results folder, if any.
    pub fn store(&self) -> Option<ResultStore> {
        self.results.as_ref().map(|dir| ResultStore {
            dir: dir.clone(),
            resume: self.resume,
        })
    }

    /// The slice of the batch to fit, if any (checked).
    pub fn shard(&self) -> Result<Option<Shard>, OptionError> {
        self.shard
            .as_deref()
            .map(|s| Shard::parse(s).map_err(|e| OptionError::invalid(format!("`shard` {e}"))))
            .transpose()
    }
}

/// The options `results`, `resume` and `shard` of the [`ResultsOptions`] at `get`.
pub fn results_options<T: 'static>(
    get: impl Fn(&mut T) -> &mut ResultsOptions + Copy + Send + Sync + 'static,
) -> Vec<OptionDef<T>> {
    vec![
        OptionDef::new(
            "results",
            Kind::Path,
            "Write each experiment's result into this folder as soon as it is fitted: \
             <name>-<hash>.json, the object --json prints for it with the hash of its inputs \
             (manifest, recording, settings, version) and the whole report, written atomically \
             (default: none).",
            move |t, v| {
                get(t).results = Some(v.path());
                Ok(())
            },
        )
        .only(Front::Cli),
        OptionDef::new(
            "resume",
            Kind::Switch,
            "Reuse every result in `results` whose inputs hash matches and fit only the rest; \
             the output is built as a clean run builds it.",
            move |t, v| {
                get(t).resume = v.switch();
                Ok(())
            },
        )
        .requires(&["results"])
        .only(Front::Cli),
        OptionDef::new(
            "shard",
            Kind::Text,
            "Fit only the K-th of N deterministic slices of the experiments (K/N; the \
             experiments at positions K−1, K−1+N, … of the loaded list), e.g. one task of a \
             SLURM job array writing into a shared `results` folder (default: all).",
            move |t, v| {
                let text = v.text();
                Shard::parse(&text).map_err(|e| OptionError::invalid(format!("`shard` {e}")))?;
                get(t).shard = Some(text);
                Ok(())
            },
        )
        .only(Front::Cli),
    ]
}
