//! Results that survive a crash: one file per fitted experiment, written as soon as its fit
//! ends, reused by a later run when its inputs are the same.
//!
//! A [`ResultStore`] is a folder (`--results DIR`). Each experiment's result is
//! `DIR/<name>-<hash of its path>.json`, written atomically ([`crate::io::files::write_atomic`]):
//! a JSON document with the granfit version, the hash of the fit's inputs ([`inputs_hash`]: the
//! experiment's manifest and recording as text, the fit's settings and what else the batch
//! computes, the version), the experiment's path, `result` — the object `granfit fit --json`
//! prints for it — and `record`, the whole report in its lossless binary form ([`super::record`], base64), from
//! which a resumed run ([`ResultStore::resume`]) rebuilds exactly what the fit returned. A file
//! whose hash or version differs, or that does not parse, is not reused (the experiment is fitted
//! again and its file replaced).

use super::compare::ExperimentComparison;
use super::profile::ProfileReport;
use super::protocol::PaperProtocol;
pub use super::record::{
    decode_comparison, decode_profile, decode_report, encode_comparison, encode_profile,
    encode_report,
};
use crate::estimate::fit::FitReport;
use crate::estimate::report::put_fit;
use crate::io::files::write_atomic;
use crate::io::Experiment;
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

/// A result file.
#[derive(Serialize)]
struct Document<'a, R: Serialize> {
    granfit_version: &'static str,
    inputs_hash: String,
    path: String,
    result: &'a R,
    record: String,
}

/// A fitted result on its way to the folder ([`ResultStore::save_all`]).
pub struct Stored {
    /// The entry's position in its batch.
    pub entry: usize,
    /// The experiment's path.
    pub path: PathBuf,
    /// Its inputs hash ([`inputs_hash`]).
    pub hash: String,
    /// Its joint fit.
    pub report: FitReport,
    /// The paper's protocol, when it was run.
    pub paper: Option<PaperProtocol>,
}

/// The part of a result file a resumed run reads.
#[derive(Deserialize)]
struct Written {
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

/// The hash of what a fit's result depends on: the experiment (its manifest as text, its
/// recording bit for bit), `settings` (a description of the fit's settings and what else is computed) and the
/// granfit version, as 16 hex digits.
pub fn inputs_hash(exp: &Experiment, settings: &str) -> String {
    let manifest = exp.to_manifest_at(&exp.manifest_path).to_toml_string();
    let mut h = FNV_OFFSET;
    for part in [
        env!("CARGO_PKG_VERSION"),
        settings,
        &exp.manifest_path.to_string_lossy(),
        &manifest,
    ] {
        h = fnv1a(h, part.as_bytes());
        h = fnv1a(h, &[0xff]);
    }
    // The recording: its times, sensor beads and forces, bit for bit (FNV's step on whole
    // 64-bit words).
    if let Some(t) = &exp.traces {
        let words = t
            .time_us
            .iter()
            .chain(t.forces.iter().flatten())
            .map(|x| x.to_bits())
            .chain(t.beads.iter().map(|&b| b as u64));
        for w in words {
            h = (h ^ w).wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

const BASE64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

/// Standard base64 (RFC 4648, with `=` padding).
fn base64(bytes: &[u8]) -> String {
    let mut out = Vec::with_capacity(bytes.len().div_ceil(3) * 4);
    let whole = bytes.len() / 3 * 3;
    for c in bytes[..whole].chunks_exact(3) {
        let n = (u32::from(c[0]) << 16) | (u32::from(c[1]) << 8) | u32::from(c[2]);
        out.extend_from_slice(&[
            BASE64[(n >> 18) as usize & 63],
            BASE64[(n >> 12) as usize & 63],
            BASE64[(n >> 6) as usize & 63],
            BASE64[n as usize & 63],
        ]);
    }
    for c in bytes[whole..].chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for (k, shift) in [18, 12, 6, 0].into_iter().enumerate() {
            out.push(if k <= c.len() {
                BASE64[(n >> shift) as usize & 63]
            } else {
                b'='
            });
        }
    }
    String::from_utf8(out).unwrap_or_default()
}

/// The bytes of [`base64`] text (`None` for anything else).
fn unbase64(text: &str) -> Option<Vec<u8>> {
    let s = text.as_bytes();
    if !s.len().is_multiple_of(4) {
        return None;
    }
    let mut table = [u8::MAX; 256];
    for (i, &c) in BASE64.iter().enumerate() {
        table[c as usize] = i as u8;
    }
    let value = |c: u8| match table[c as usize] {
        u8::MAX => None,
        v => Some(u32::from(v)),
    };
    let mut out = Vec::with_capacity(s.len() / 4 * 3);
    for q in s.chunks(4) {
        let pad = q.iter().rev().take_while(|&&c| c == b'=').count();
        if pad > 2 {
            return None;
        }
        let mut n = 0u32;
        for &c in &q[..4 - pad] {
            n = (n << 6) | value(c)?;
        }
        n <<= 6 * pad as u32;
        let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&bytes[..3 - pad]);
    }
    Some(out)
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
        let cbor = encode_report(report, paper).map_err(|m| encode_error(path, m))?;
        let entry = ExperimentEntry {
            path,
            report,
            paper,
        };
        self.write(&self.file(path), path, hash, &entry, &cbor)
    }

    /// Writes one experiment's comparison of laws (`granfit compare --results`), beside the
    /// fits as `<name>-<hash>.compare.json`.
    pub fn save_comparison(
        &self,
        path: &Path,
        hash: &str,
        c: &ExperimentComparison,
    ) -> Result<(), ResultsError> {
        let cbor = encode_comparison(c).map_err(|m| encode_error(path, m))?;
        self.write(&self.comparison_file(path), path, hash, c, &cbor)
    }

    /// The result file of a comparison.
    pub fn comparison_file(&self, path: &Path) -> PathBuf {
        self.file(path).with_extension("compare.json")
    }

    /// Writes one experiment's profiles (`granfit profile --results`), beside its fit as
    /// `<name>-<hash>.profile.json` (`result`: the `granfit profile --json` document).
    pub fn save_profile(
        &self,
        path: &Path,
        hash: &str,
        r: &ProfileReport,
    ) -> Result<(), ResultsError> {
        let cbor = encode_profile(r).map_err(|m| encode_error(path, m))?;
        self.write(&self.profile_file(path), path, hash, &r.document(), &cbor)
    }

    /// The result file of a profile.
    pub fn profile_file(&self, path: &Path) -> PathBuf {
        self.file(path).with_extension("profile.json")
    }

    /// The stored profiles of the experiment at `path`, as [`ResultStore::resume`].
    pub fn resume_profile(&self, path: &Path, hash: &str) -> Option<ProfileReport> {
        decode_profile(&self.read(&self.profile_file(path), hash)?).ok()
    }

    /// Writes a result document: `result` as `--json` prints it, `record` losslessly.
    fn write(
        &self,
        file: &Path,
        path: &Path,
        hash: &str,
        result: &impl Serialize,
        record: &[u8],
    ) -> Result<(), ResultsError> {
        let doc = Document {
            granfit_version: env!("CARGO_PKG_VERSION"),
            inputs_hash: hash.to_string(),
            path: path.display().to_string(),
            result,
            record: base64(record),
        };
        let mut text =
            serde_json::to_string_pretty(&doc).map_err(|e| encode_error(path, e.to_string()))?;
        text.push('\n');
        std::fs::create_dir_all(&self.dir).map_err(|source| ResultsError::Write {
            path: self.dir.clone(),
            source,
        })?;
        write_atomic(file, text).map_err(|source| ResultsError::Write {
            path: file.to_path_buf(),
            source,
        })
    }

    /// Writes every result `queue` brings, as it comes, until the queue is closed; returns the
    /// entries that could not be written, with why.
    pub fn save_all(&self, queue: std::sync::mpsc::Receiver<Stored>) -> Vec<(usize, ResultsError)> {
        queue
            .into_iter()
            .filter_map(|s| {
                self.save(&s.path, &s.hash, &s.report, s.paper.as_ref())
                    .err()
                    .map(|e| (s.entry, e))
            })
            .collect()
    }

    /// The stored result of the experiment at `path` when resuming and its file holds one for
    /// inputs hash `hash` (`None` otherwise: fit it).
    pub fn resume(&self, path: &Path, hash: &str) -> Option<(FitReport, Option<PaperProtocol>)> {
        decode_report(&self.read(&self.file(path), hash)?).ok()
    }

    /// The stored comparison of the experiment at `path`, as [`ResultStore::resume`].
    pub fn resume_comparison(&self, path: &Path, hash: &str) -> Option<ExperimentComparison> {
        decode_comparison(&self.read(&self.comparison_file(path), hash)?).ok()
    }

    /// The record of the result file `file` when resuming and it is of inputs hash `hash`.
    fn read(&self, file: &Path, hash: &str) -> Option<Vec<u8>> {
        if !self.resume {
            return None;
        }
        let text = std::fs::read(file).ok()?;
        let stored: Written = serde_json::from_slice(&text).ok()?;
        if stored.inputs_hash != hash || stored.granfit_version != env!("CARGO_PKG_VERSION") {
            return None;
        }
        unbase64(&stored.record)
    }
}

fn encode_error(path: &Path, message: String) -> ResultsError {
    ResultsError::Encode {
        path: path.to_path_buf(),
        message,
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

    /// Base64 round-trips every byte at every length, and gives RFC 4648's test vectors.
    #[test]
    fn base64_round_trips() {
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), coded);
            assert_eq!(unbase64(coded).unwrap(), plain.as_bytes());
        }
        let bytes: Vec<u8> = (0..=255).cycle().take(1000).collect();
        for n in 0..300 {
            assert_eq!(unbase64(&base64(&bytes[..n])).unwrap(), &bytes[..n]);
        }
        assert!(unbase64("abc").is_none() && unbase64("ab!=").is_none());
    }
}
