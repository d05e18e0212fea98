//! Results that survive a crash: one file per fitted experiment, written as soon as its fit
//! ends, reused by a later run when its inputs are the same.
//!
//! A [`ResultStore`] is a folder (`--results DIR`). Each experiment's result is
//! `DIR/<name>-<hash of its path>.json`, written atomically ([`crate::io::files::write_atomic`]):
//! a JSON document with the granfit version, the hash of the fit's inputs ([`inputs_hash`]: the
//! experiment's manifest and recording as text, the fit's settings and what else the batch
//! computes, the version), the experiment's path, `result` — the object `granfit fit --json`
//! prints for it — and `record`, the whole report in a lossless binary form (CBOR, hex), from
//! which a resumed run ([`ResultStore::resume`]) rebuilds exactly what the fit returned. A file
//! whose hash or version differs, or that does not parse, is not reused (the experiment is fitted
//! again and its file replaced).

use super::protocol::PaperProtocol;
use crate::chain::law::{Law, LawParam, Params};
use crate::estimate::fit::{FitReport, FitStatus, SensorWindow, SolverKind};
use crate::estimate::inference::{Budget, GoodnessOfFit, NuisanceEstimates, Uncertainty};
use crate::estimate::objective::PaperMetrics;
use crate::estimate::parameters::{Estimate, ParameterLayout};
use crate::estimate::report::put_fit;
use crate::io::files::write_atomic;
use crate::io::Experiment;
use crate::signal::baseline::Baseline;
use crate::signal::noise::NoiseEstimate;
use nalgebra::{DMatrix, DVector};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One experiment's entry of the document: its fit, the manifest's path and the paper's
/// protocol when it was run.
#[derive(Debug, Clone, Copy)]
pub struct ExperimentEntry<'a> {
    /// The manifest's path as given.
    pub path: &'a Path,
    /// The joint fit.
    pub report: &'a FitReport,
    /// The paper's protocol (the entry's `paper`), when it was run.
    pub paper: Option<&'a PaperProtocol>,
}

impl Serialize for ExperimentEntry<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(None)?;
        put_fit(&mut m, self.report, Some(self.path))?;
        if let Some(p) = self.paper {
            m.serialize_entry("paper", p)?;
        }
        m.end()
    }
}

/// Why a result could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    /// The folder or a file in it could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The result could not be encoded.
    #[error("cannot encode the result of {}: {message}", path.display())]
    Encode {
        /// The experiment's path.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

/// A results folder (`--results DIR`); `resume` (`--resume`) reuses the results in it whose
/// inputs are the same.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ResultStore {
    /// The folder (created when the first result is written).
    pub dir: PathBuf,
    /// Whether results already in it are reused (default false: every experiment is fitted and
    /// its file replaced).
    pub resume: bool,
}

/// The lossless form of a [`FitReport`]: every field, as it is.
#[derive(Serialize, Deserialize)]
#[serde(remote = "FitReport")]
struct FitReportDef {
    name: String,
    material: String,
    sensors: Vec<usize>,
    law: Law,
    law_estimates: Vec<(LawParam, Estimate)>,
    correlation: f64,
    uncertainty: Option<Uncertainty>,
    metrics: Vec<PaperMetrics>,
    cost: f64,
    status: FitStatus,
    converged: bool,
    solver: SolverKind,
    iterations: u64,
    simulations: usize,
    failed_simulations: usize,
    seconds: f64,
    start: Params,
    samples: usize,
    starts: usize,
    noise_floor: f64,
    cost_ratio: f64,
    trigger_offsets: Vec<Estimate>,
    trigger_start_us: Vec<f64>,
    baselines: Vec<Vec<Baseline>>,
    parameters: ParameterLayout,
    normal_equations: Option<(DMatrix<f64>, DVector<f64>)>,
    nuisances: Vec<NuisanceEstimates>,
    budget: Option<Budget>,
    goodness_of_fit: Option<GoodnessOfFit>,
    noise: Vec<Vec<NoiseEstimate>>,
    x: DVector<f64>,
    windows: Vec<Vec<SensorWindow>>,
    noise_units: bool,
}

/// A report in its lossless form.
#[derive(Serialize, Deserialize)]
struct Report(#[serde(with = "FitReportDef")] FitReport);

/// The lossless form of a [`PaperProtocol`].
#[derive(Serialize, Deserialize)]
struct Paper {
    name: String,
    sensors: Vec<usize>,
    fits: Vec<Report>,
    alpha: f64,
    alpha_std: f64,
    gamma: f64,
    gamma_std: f64,
    seconds: f64,
}

/// What a result file's `record` holds.
#[derive(Serialize, Deserialize)]
struct Record {
    report: Report,
    paper: Option<Paper>,
}

/// A result file.
#[derive(Serialize)]
struct Document<'a> {
    granfit_version: &'static str,
    inputs_hash: String,
    path: String,
    result: ExperimentEntry<'a>,
    record: String,
}

/// The part of a result file a resumed run reads.
#[derive(Deserialize)]
struct Stored {
    granfit_version: String,
    inputs_hash: String,
    record: String,
}

/// 64-bit FNV-1a of `bytes`, continuing from `h`.
fn fnv1a(mut h: u64, bytes: &[u8]) -> u64 {
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// The hash of what a fit's result depends on: the experiment (its manifest and recording, as
/// text), `settings` (a description of the fit's settings and what else is computed) and the
/// granfit version, as 16 hex digits.
pub fn inputs_hash(exp: &Experiment, settings: &str) -> String {
    let state = exp.to_state();
    let mut h = FNV_OFFSET;
    for part in [
        env!("CARGO_PKG_VERSION"),
        settings,
        &state.manifest_path.to_string_lossy(),
        &state.manifest,
        state.traces.as_deref().unwrap_or(""),
    ] {
        h = fnv1a(h, part.as_bytes());
        h = fnv1a(h, &[0xff]);
    }
    format!("{h:016x}")
}

fn hex(bytes: &[u8]) -> String {
    let mut s = String::with_capacity(2 * bytes.len());
    for b in bytes {
        s.push_str(&format!("{b:02x}"));
    }
    s
}

fn unhex(s: &str) -> Option<Vec<u8>> {
    let s = s.as_bytes();
    if !s.len().is_multiple_of(2) {
        return None;
    }
    s.chunks(2)
        .map(|p| {
            let d = |c: u8| (c as char).to_digit(16);
            Some((d(p[0])? * 16 + d(p[1])?) as u8)
        })
        .collect()
}

impl ResultStore {
    /// Removes what killed runs left in the folder: hidden temporary files
    /// (`.NAME.partial-PID-N.json`, [`crate::io::files::temp_path`]) older than ten seconds
    /// whose process is not running on this machine. Returns how many were removed.
    pub fn remove_stale(&self) -> usize {
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return 0;
        };
        let now = std::time::SystemTime::now();
        let mut removed = 0;
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let Some(pid) = name
                .strip_prefix('.')
                .and_then(|n| n.split(".partial-").nth(1))
                .and_then(|rest| rest.split('-').next())
                .and_then(|p| p.parse::<u32>().ok())
            else {
                continue;
            };
            let old = e
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| now.duration_since(t).ok())
                .is_some_and(|age| age.as_secs() >= 10);
            let running = pid == std::process::id()
                || Path::new(&format!("/proc/{pid}")).exists()
                || !Path::new("/proc/self").exists();
            if old && !running && std::fs::remove_file(e.path()).is_ok() {
                removed += 1;
            }
        }
        removed
    }

    /// The result file of the experiment at `path` (`campaign.toml#NAME` for a shot).
    pub fn file(&self, path: &Path) -> PathBuf {
        let text = path.to_string_lossy();
        let stem: String = text
            .rsplit(['/', '\\', '#'])
            .next()
            .unwrap_or("")
            .trim_end_matches(".toml")
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || "-_.".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let h = fnv1a(FNV_OFFSET, text.as_bytes());
        self.dir.join(format!("{stem}-{:08x}.json", h as u32))
    }

    /// Writes the result of the experiment at `path` (fitted with inputs hash `hash`): its joint
    /// fit and the paper's protocol when it was run.
    pub fn save(
        &self,
        path: &Path,
        hash: &str,
        report: &FitReport,
        paper: Option<&PaperProtocol>,
    ) -> Result<(), ResultsError> {
        let encode = |message: String| ResultsError::Encode {
            path: path.to_path_buf(),
            message,
        };
        let record = Record {
            report: Report(report.clone()),
            paper: paper.map(|p| Paper {
                name: p.name.clone(),
                sensors: p.sensors.clone(),
                fits: p.fits.iter().cloned().map(Report).collect(),
                alpha: p.alpha,
                alpha_std: p.alpha_std,
                gamma: p.gamma,
                gamma_std: p.gamma_std,
                seconds: p.seconds,
            }),
        };
        let mut cbor = Vec::new();
        ciborium::into_writer(&record, &mut cbor).map_err(|e| encode(e.to_string()))?;
        let doc = Document {
            granfit_version: env!("CARGO_PKG_VERSION"),
            inputs_hash: hash.to_string(),
            path: path.display().to_string(),
            result: ExperimentEntry {
                path,
                report,
                paper,
            },
            record: hex(&cbor),
        };
        let mut text = serde_json::to_string_pretty(&doc).map_err(|e| encode(e.to_string()))?;
        text.push('\n');
        std::fs::create_dir_all(&self.dir).map_err(|source| ResultsError::Write {
            path: self.dir.clone(),
            source,
        })?;
        let file = self.file(path);
        write_atomic(&file, text).map_err(|source| ResultsError::Write { path: file, source })
    }

    /// The stored result of the experiment at `path` when resuming and its file holds one for
    /// inputs hash `hash` (`None` otherwise: fit it).
    pub fn resume(&self, path: &Path, hash: &str) -> Option<(FitReport, Option<PaperProtocol>)> {
        if !self.resume {
            return None;
        }
        let text = std::fs::read(self.file(path)).ok()?;
        let stored: Stored = serde_json::from_slice(&text).ok()?;
        if stored.inputs_hash != hash || stored.granfit_version != env!("CARGO_PKG_VERSION") {
            return None;
        }
        let cbor = unhex(&stored.record)?;
        let record: Record = ciborium::from_reader(cbor.as_slice()).ok()?;
        let paper = record.paper.map(|p| PaperProtocol {
            name: p.name,
            sensors: p.sensors,
            fits: p.fits.into_iter().map(|r| r.0).collect(),
            alpha: p.alpha,
            alpha_std: p.alpha_std,
            gamma: p.gamma,
            gamma_std: p.gamma_std,
            seconds: p.seconds,
        });
        Some((record.report.0, paper))
    }
}

/// One of `count` deterministic slices of a batch (`--shard K/N`): the experiments whose
/// position in the loaded list (0-based) is `index − 1` modulo `count`, so that every slice
/// holds every velocity and material of a campaign written in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// K, in 1..=count.
    pub index: usize,
    /// N ≥ 1.
    pub count: usize,
}

impl Shard {
    /// Parses `K/N` (1 ≤ K ≤ N).
    pub fn parse(text: &str) -> Result<Shard, String> {
        let bad = || format!("{text:?} is not a shard (expected K/N with 1 <= K <= N, e.g. 3/8)");
        let (k, n) = text.trim().split_once('/').ok_or_else(bad)?;
        let (index, count) = (
            k.trim().parse::<usize>().map_err(|_| bad())?,
            n.trim().parse::<usize>().map_err(|_| bad())?,
        );
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// Whether the experiment at position `i` (0-based) is in this slice.
    pub fn keeps(&self, i: usize) -> bool {
        i % self.count == self.index - 1
    }

    /// The entries of `all` in this slice, in order.
    pub fn select<T>(&self, all: Vec<T>) -> Vec<T> {
        all.into_iter()
            .enumerate()
            .filter(|(i, _)| self.keeps(*i))
            .map(|(_, t)| t)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Shards partition any batch, each experiment in exactly one; bad texts are refused.
    #[test]
    fn shards_partition_a_batch() {
        for n in 1..=7 {
            let mut seen = vec![0; 23];
            for k in 1..=n {
                let s = Shard::parse(&format!("{k}/{n}")).unwrap();
                for i in s.select((0..23).collect()) {
                    seen[i] += 1;
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "{n}: {seen:?}");
        }
        for bad in ["0/3", "4/3", "3", "a/b", "1/0", ""] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    /// Hex encoding round-trips every byte.
    #[test]
    fn hex_round_trips() {
        let bytes: Vec<u8> = (0..=255).collect();
        assert_eq!(unhex(&hex(&bytes)).unwrap(), bytes);
        assert!(unhex("abc").is_none() && unhex("zz").is_none());
    }
}
