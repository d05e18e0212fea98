//! Many experiments at once: what `granfit fit` and `granfit table` run.
//!
//! Manifests are loaded with [`crate::io::load_paths`] (files, or folders of `*.toml`)
//! and fitted in parallel (rayon). A file that fails to load or to fit
//! is reported in its entry and does not stop the others. Then, per material: mean ± sd of the
//! joint fits (Table I), optionally the pooled fit (one (α, γ) for all its experiments, started
//! from the combination of their joint fits, [`super::protocol::fit_pooled`]) and the paper's
//! per-sensor protocol (each per-sensor fit started from the experiment's joint fit;
//! `docs/model.md` §11).

use super::protocol::{fit_paper_protocol, fit_pooled, summarize, PaperProtocol, Summary};
pub use super::results::ExperimentEntry;
use super::results::{inputs_hash, ResultStore, ResultsError, Stored};
use super::table::MaterialRow;
use crate::chain::material::{Material, PRESET_NAMES};
use crate::chain::model::Params;
use crate::estimate::fit::{fit_experiment, FitError, FitReport, FitSettings};
use crate::estimate::report::PooledEntry;
use crate::io::{load_paths, Experiment, LoadError};
use rayon::prelude::*;
use serde::Serialize;
use std::path::PathBuf;

/// Which protocol `granfit fit` runs (`--protocol`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Protocol {
    /// All sensors in one fit per experiment (default).
    #[default]
    Joint,
    /// Also the paper's protocol beside it (alias `both`).
    Paper,
}

/// What to compute besides the joint fits; see each field for its default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BatchOptions {
    /// The paper's per-sensor protocol per experiment (default false).
    pub paper: bool,
    /// A pooled fit per material (default false).
    pub pooled: bool,
}

/// Why one entry of a batch has no fit.
#[derive(Debug, thiserror::Error)]
pub enum EntryError {
    /// The manifest or its traces could not be loaded (bad input).
    #[error(transparent)]
    Load(#[from] LoadError),
    /// The fit could not be done.
    #[error("{0}")]
    Fit(#[from] FitError),
    /// The fit's result could not be written to the results folder.
    #[error(transparent)]
    Results(#[from] ResultsError),
}

/// One manifest of a batch.
#[derive(Debug)]
pub struct Entry {
    /// The manifest's path.
    pub path: PathBuf,
    /// Its fit, or why there is none.
    pub result: Result<Fitted, EntryError>,
}

/// A fitted experiment.
#[derive(Debug)]
pub struct Fitted {
    /// The experiment as loaded.
    pub experiment: Experiment,
    /// Its joint fit.
    pub report: FitReport,
    /// The paper's per-sensor protocol, when asked for ([`BatchOptions::paper`]).
    pub paper: Option<PaperProtocol>,
}

/// One material's results.
#[derive(Debug)]
pub struct MaterialResult {
    /// The material.
    pub material: Material,
    /// Indices into [`BatchResult::entries`] of its fitted experiments.
    pub entries: Vec<usize>,
    /// Mean ± sd of the joint fits' estimates (Table I).
    pub summary: Summary,
    /// The pooled fit, when asked for ([`BatchOptions::pooled`]), or why it failed.
    pub pooled: Option<Result<FitReport, FitError>>,
    /// Mean ± sd over the experiments of the paper's per-sensor averages, when asked for.
    pub paper: Option<Summary>,
}

/// Everything a batch produced.
#[derive(Debug)]
pub struct BatchResult {
    /// One per manifest, in the order [`load_paths`] returns them.
    pub entries: Vec<Entry>,
    /// One per material of the fitted experiments, presets first in Table I's order (steel,
    /// PTFE, brass), then the others by name.
    pub materials: Vec<MaterialResult>,
    /// Over all fitted experiments.
    pub summary: Summary,
    /// Entries whose result was read from a results folder instead of fitted
    /// ([`fit_stored`] resuming).
    pub reused: usize,
}

impl BatchResult {
    /// Entries whose file could not be loaded.
    pub fn load_errors(&self) -> usize {
        self.entries
            .iter()
            .filter(|e| matches!(e.result, Err(EntryError::Load(_))))
            .count()
    }

    /// Entries that loaded but could not be fitted (and failed pooled fits).
    pub fn fit_errors(&self) -> usize {
        self.entries
            .iter()
            .filter(|e| matches!(e.result, Err(EntryError::Fit(_) | EntryError::Results(_))))
            .count()
            + self
                .materials
                .iter()
                .filter(|m| matches!(m.pooled, Some(Err(_))))
                .count()
    }

    /// The Table-I rows.
    pub fn rows(&self) -> Vec<MaterialRow<'_>> {
        self.materials
            .iter()
            .map(|m| {
                let mut row = MaterialRow::new(&m.material, m.summary.clone());
                row.pooled = m
                    .pooled
                    .as_ref()
                    .and_then(|p| p.as_ref().ok())
                    .map(|report| PooledEntry {
                        report,
                        n: m.entries.len(),
                    });
                row.paper = m.paper.clone();
                row
            })
            .collect()
    }

    /// The `--json` document.
    pub fn document(&self) -> FitDocument<'_> {
        let mut experiments = Vec::new();
        let mut errors = Vec::new();
        for e in &self.entries {
            match &e.result {
                Ok(f) => experiments.push(ExperimentEntry {
                    path: &e.path,
                    report: &f.report,
                    paper: f.paper.as_ref(),
                }),
                Err(err) => errors.push(ErrorJson {
                    path: e.path.display().to_string(),
                    error: err.to_string(),
                }),
            }
        }
        for m in &self.materials {
            if let Some(Err(err)) = &m.pooled {
                errors.push(ErrorJson {
                    path: format!("pooled fit of {}", m.material.name),
                    error: err.to_string(),
                });
            }
        }
        FitDocument {
            experiments,
            summary: self.summary.clone(),
            materials: self.rows(),
            errors,
        }
    }
}

fn material_order(m: &Material) -> (usize, String) {
    let i = PRESET_NAMES
        .iter()
        .position(|p| Material::preset(p).is_ok_and(|x| x == *m))
        .unwrap_or(PRESET_NAMES.len());
    (i, m.name.clone())
}

/// Fits everything `paths` name (see the module docs). `progress` is called once per entry
/// (with the manifest's file stem; from any thread) when it is done.
pub fn run_batch(
    paths: &[PathBuf],
    settings: &FitSettings,
    opts: &BatchOptions,
    progress: &(dyn Fn(&str) + Sync),
) -> BatchResult {
    fit_loaded(load_paths(paths), settings, opts, progress)
}

/// [`run_batch`] on manifests already loaded (as [`load_paths`] returns them).
pub fn fit_loaded(
    loaded: Vec<(PathBuf, Result<Experiment, LoadError>)>,
    settings: &FitSettings,
    opts: &BatchOptions,
    progress: &(dyn Fn(&str) + Sync),
) -> BatchResult {
    fit_stored(loaded, settings, opts, None, progress)
}

/// [`fit_loaded`] writing each experiment's result into `store` as soon as it is fitted (and,
/// when resuming, reusing those it holds for the same inputs: [`BatchResult::reused`]).
pub fn fit_stored(
    loaded: Vec<(PathBuf, Result<Experiment, LoadError>)>,
    settings: &FitSettings,
    opts: &BatchOptions,
    store: Option<&ResultStore>,
    progress: &(dyn Fn(&str) + Sync),
) -> BatchResult {
    let described = format!("{settings:?} {opts:?}");
    if let Some(s) = store {
        s.remove_stale();
    }
    let reused = std::sync::atomic::AtomicUsize::new(0);
    // Results go to one writer thread as they are fitted, so that no fit waits on the disk.
    let (queue, written) = std::sync::mpsc::channel::<Stored>();
    let mut entries: Vec<Entry> = Vec::new();
    let failed = std::thread::scope(|scope| {
        let writer = store.map(|s| scope.spawn(move || s.save_all(written)));
        let queue = queue; // moved in, dropped when the fits are done
        entries = loaded
            .into_par_iter()
            .enumerate()
            .map(|(i, (path, r))| {
                let result = r.map_err(EntryError::from).and_then(|exp| {
                    let Some(store) = store else {
                        return fit_one(exp, settings, opts);
                    };
                    let hash = inputs_hash(&exp, &described);
                    if let Some((report, paper)) = store.resume(&path, &hash) {
                        reused.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        return Ok(Fitted {
                            experiment: exp,
                            report,
                            paper,
                        });
                    }
                    let fitted = fit_one(exp, settings, opts)?;
                    let stored = Stored {
                        entry: i,
                        path: path.clone(),
                        hash,
                        report: fitted.report.clone(),
                        paper: fitted.paper.clone(),
                    };
                    // The writer stops only when this queue is dropped.
                    let _ = queue.send(stored);
                    Ok(fitted)
                });
                let name = path
                    .file_stem()
                    .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
                progress(&name);
                Entry { path, result }
            })
            .collect();
        drop(queue);
        writer.map_or_else(Vec::new, |w| w.join().unwrap_or_default())
    });
    for (i, e) in failed {
        if let Some(entry) = entries.get_mut(i) {
            entry.result = Err(EntryError::Results(e));
        }
    }
    let mut result = summarize_batch(entries, settings, opts);
    result.reused = reused.into_inner();
    result
}

/// The joint fit of one experiment and, when asked for, the paper's protocol.
fn fit_one(
    exp: Experiment,
    settings: &FitSettings,
    opts: &BatchOptions,
) -> Result<Fitted, EntryError> {
    let report = fit_experiment(&exp, settings)?;
    let paper = if opts.paper {
        // Each per-sensor fit starts from the joint fit (its trigger offset too).
        let mut s = settings.clone();
        s.start.trigger_us = settings
            .parameters
            .fit_trigger
            .then(|| report.trigger_values_us());
        Some(fit_paper_protocol(&exp, &s, Some(report.params()))?)
    } else {
        None
    };
    Ok(Fitted {
        experiment: exp,
        report,
        paper,
    })
}

/// The per-material results of fitted entries.
fn summarize_batch(
    entries: Vec<Entry>,
    settings: &FitSettings,
    opts: &BatchOptions,
) -> BatchResult {
    // Group by material.
    let mut groups: Vec<(Material, Vec<usize>)> = Vec::new();
    for (i, e) in entries.iter().enumerate() {
        if let Ok(f) = &e.result {
            let m = &f.experiment.chain.material;
            match groups.iter_mut().find(|(g, _)| g == m) {
                Some((_, v)) => v.push(i),
                None => groups.push((m.clone(), vec![i])),
            }
        }
    }
    groups.sort_by_key(|(m, _)| material_order(m));
    let fitted = |i: &usize| entries[*i].result.as_ref().ok();
    let materials: Vec<MaterialResult> = groups
        .into_par_iter()
        .map(|(material, idx)| {
            let est: Vec<Params> = idx
                .iter()
                .filter_map(fitted)
                .map(|f| f.report.params())
                .collect();
            let summary = summarize(&est);
            let pooled = opts.pooled.then(|| {
                let fits: Vec<&Fitted> = idx.iter().filter_map(fitted).collect();
                let exps: Vec<&Experiment> = fits.iter().map(|f| &f.experiment).collect();
                let joint: Vec<&FitReport> = fits.iter().map(|f| &f.report).collect();
                fit_pooled(&exps, settings, &joint)
            });
            let paper = opts.paper.then(|| {
                let p: Vec<Params> = idx
                    .iter()
                    .filter_map(fitted)
                    .filter_map(|f| f.paper.as_ref())
                    .map(|p| Params::new(p.alpha, p.gamma))
                    .collect();
                summarize(&p)
            });
            MaterialResult {
                material,
                entries: idx,
                summary,
                pooled,
                paper,
            }
        })
        .collect();
    let all: Vec<Params> = entries
        .iter()
        .filter_map(|e| e.result.as_ref().ok())
        .map(|f| f.report.params())
        .collect();
    BatchResult {
        summary: summarize(&all),
        entries,
        materials,
        reused: 0,
    }
}

/// A file that could not be loaded or fitted, or a pooled fit that failed.
#[derive(Debug, Clone, Serialize)]
pub struct ErrorJson {
    /// The manifest's path, or `pooled fit of <material>`.
    pub path: String,
    /// The error message.
    pub error: String,
}

/// The whole `granfit fit --json` document.
#[derive(Debug, Clone, Serialize)]
pub struct FitDocument<'a> {
    /// Every fitted experiment.
    pub experiments: Vec<ExperimentEntry<'a>>,
    /// Mean ± standard deviation over all fitted experiments (see `materials` for one per
    /// material).
    pub summary: Summary,
    /// One Table-I row per material.
    pub materials: Vec<MaterialRow<'a>>,
    /// Every manifest that could not be loaded or fitted, and every failed pooled fit.
    pub errors: Vec<ErrorJson>,
}
