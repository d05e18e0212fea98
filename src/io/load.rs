//! Reading experiments: one manifest, or every manifest named by files and folders.
//!
//! The one loader every command uses: [`load_paths`] (what `granfit fit` and `granfit table`
//! load), [`load_manifest`] for a single file and [`discover`] for the list of manifests. A
//! campaign file ([`super::campaign`]) stands for its shots wherever a manifest is taken: its
//! every shot in [`load_paths`], one shot (`campaign.toml#NAME`) in [`load_manifest`].

use super::campaign::{is_campaign_text, split_shot_path, Campaign, Loaded};
use super::error::{LoadError, LoadErrorKind};
use super::experiment::Experiment;
use super::files::read_file;
use super::manifest::Manifest;
use super::table::{line_col, Document};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Manifest bytes as text: UTF-8 without NUL bytes (a BOM is dropped).
fn manifest_text<'a>(bytes: &'a [u8], path: &Path) -> Result<&'a str, LoadError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        let valid = std::str::from_utf8(bytes.get(..at).unwrap_or(&[])).unwrap_or("");
        let (line, col) = line_col(valid, at);
        let byte = bytes.get(at).copied().unwrap_or(0);
        LoadError::new(path, LoadErrorKind::InvalidUtf8 { byte }).at(Some(line), Some(col))
    })?;
    if let Some(at) = text.find('\0') {
        let (line, col) = line_col(text, at);
        return Err(LoadError::new(path, LoadErrorKind::Binary).at(Some(line), Some(col)));
    }
    Ok(text)
}

/// Parses manifest bytes (the content of `path`, used in messages and to resolve the traces).
pub fn parse_manifest(bytes: &[u8], path: &Path) -> Result<Manifest, LoadError> {
    Manifest::from_toml_str(manifest_text(bytes, path)?, path)
}

/// What a file named as an experiment holds.
enum Named {
    /// One experiment (a manifest, or a campaign's one shot).
    One(Box<Result<Experiment, LoadError>>),
    /// A campaign file.
    Campaign(Campaign),
}

/// Reads the file at `path`: a manifest and its traces, a campaign, or one shot of a campaign
/// (`campaign.toml#NAME`).
fn read_named(path: &Path) -> Result<Named, LoadError> {
    if let Some((campaign, name)) = split_shot_path(path) {
        let bytes = read_file(&campaign)?;
        let text = manifest_text(&bytes, &campaign)?;
        let shot = Campaign::parse(text, &campaign)?.load_named(&name);
        return Ok(Named::One(Box::new(shot)));
    }
    let bytes = read_file(path)?;
    let text = manifest_text(&bytes, path)?;
    if is_campaign_text(text) {
        return Campaign::parse(text, path).map(Named::Campaign);
    }
    let manifest = Manifest::from_toml_str(text, path)?;
    Ok(Named::One(Box::new(
        Experiment::from_manifest(manifest, path).map_err(|e| {
            // A manifest error found with the traces: point at its table in the manifest.
            match &e.kind {
                LoadErrorKind::SensorNotRecorded { key, .. }
                    if e.line.is_none() && e.path == path =>
                {
                    let (line, col) = Document { text, path }.locate(None, key).unzip();
                    e.at(line, col)
                }
                _ => e,
            }
        }),
    )))
}

/// Whether `path` is a campaign file (not one shot of it): TOML with `shots` or `[defaults]`.
pub fn is_campaign(path: &Path) -> bool {
    split_shot_path(path).is_none()
        && read_file(path)
            .ok()
            .is_some_and(|b| manifest_text(&b, path).is_ok_and(is_campaign_text))
}

/// Loads one experiment: the manifest at `path` and the traces it names; or one shot of a
/// campaign, `campaign.toml#NAME` (a campaign file alone when it has one shot).
pub fn load_manifest(path: &Path) -> Result<Experiment, LoadError> {
    match read_named(path)? {
        Named::One(r) => *r,
        Named::Campaign(c) => match c.names().as_slice() {
            [one] => {
                let one = one.to_string();
                c.load_named(&one)
            }
            names => Err(LoadError::new(
                path,
                LoadErrorKind::ShotNeeded {
                    shots: names.iter().map(|n| n.to_string()).collect(),
                },
            )),
        },
    }
}

/// The manifests named by `paths`: a file is taken as is (whatever its extension); a folder
/// gives every `*.toml` file directly in it (not recursive), sorted by name. Errors for a path
/// that does not exist, a folder that cannot be read or holds no manifest.
pub fn discover(paths: &[PathBuf]) -> Result<Vec<PathBuf>, LoadError> {
    let mut found = Vec::new();
    for p in paths {
        if p.is_dir() {
            let entries =
                std::fs::read_dir(p).map_err(|e| LoadError::new(p, LoadErrorKind::Io(e)))?;
            let mut in_dir = Vec::new();
            for entry in entries {
                let entry = entry.map_err(|e| LoadError::new(p, LoadErrorKind::Io(e)))?;
                let path = entry.path();
                let is_toml = path
                    .extension()
                    .is_some_and(|x| x.eq_ignore_ascii_case("toml"));
                if is_toml && path.is_file() {
                    in_dir.push(path);
                }
            }
            if in_dir.is_empty() {
                return Err(LoadError::new(p, LoadErrorKind::NoManifests));
            }
            in_dir.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
            found.extend(in_dir);
        } else if p.exists() || split_shot_path(p).is_some() {
            found.push(p.clone());
        } else {
            return Err(LoadError::new(p, LoadErrorKind::NotFound));
        }
    }
    Ok(found)
}

/// Loads every manifest named by `paths` (see [`discover`]), each independently and in
/// parallel: one entry per manifest, in the order [`discover`] gives, or one `Err` entry for a
/// path that names none (in its place among the others). A campaign file gives one entry per
/// shot (`campaign.toml#NAME`, in its table's order), or one `Err` entry when the campaign
/// itself cannot be read; `campaign.toml#NAME` gives that shot.
pub fn load_paths(paths: &[PathBuf]) -> Loaded {
    let mut files: Vec<(PathBuf, Option<LoadError>)> = Vec::new();
    for p in paths {
        match discover(std::slice::from_ref(p)) {
            Ok(found) => files.extend(found.into_iter().map(|f| (f, None))),
            Err(e) => files.push((p.clone(), Some(e))),
        }
    }
    files
        .into_par_iter()
        .flat_map_iter(|(f, err)| match err {
            Some(e) => vec![(f, Err(e))],
            None => load_file(f),
        })
        .collect()
}

/// One named file: a manifest (one entry) or a campaign (one entry per shot).
fn load_file(f: PathBuf) -> Loaded {
    match read_named(&f) {
        Ok(Named::One(r)) => vec![(f, *r)],
        Ok(Named::Campaign(c)) => c.load_all(),
        Err(e) => vec![(f, Err(e))],
    }
}

/// Whether two paths name the same file (so that no input is ever overwritten): the same
/// canonical path, or, when either cannot be resolved (it does not exist yet), the same path.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}
