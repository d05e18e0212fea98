//! Reading experiments: one manifest, or every manifest named by files and folders.
//!
//! The one loader every command uses: [`load_paths`] (what `granfit fit` and `granfit table`
//! load), [`load_manifest`] for a single file and [`discover`] for the list of manifests.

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

/// Loads one experiment: the manifest at `path` and the traces it names.
pub fn load_manifest(path: &Path) -> Result<Experiment, LoadError> {
    let bytes = read_file(path)?;
    let manifest = parse_manifest(&bytes, path)?;
    Experiment::from_manifest(manifest, path).map_err(|e| {
        // A manifest error found with the traces: point at its table in the manifest.
        match (&e.kind, e.line, manifest_text(&bytes, path)) {
            (LoadErrorKind::SensorNotRecorded { key, .. }, None, Ok(text)) if e.path == path => {
                let (line, col) = Document { text, path }.locate(None, key).unzip();
                e.at(line, col)
            }
            _ => e,
        }
    })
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
        } else if p.exists() {
            found.push(p.clone());
        } else {
            return Err(LoadError::new(p, LoadErrorKind::NotFound));
        }
    }
    Ok(found)
}

/// Loads every manifest named by `paths` (see [`discover`]), each independently and in
/// parallel: one entry per manifest, in the order [`discover`] gives, or one `Err` entry for a
/// path that names none (in its place among the others).
pub fn load_paths(paths: &[PathBuf]) -> Vec<(PathBuf, Result<Experiment, LoadError>)> {
    let mut files: Vec<(PathBuf, Option<LoadError>)> = Vec::new();
    for p in paths {
        match discover(std::slice::from_ref(p)) {
            Ok(found) => files.extend(found.into_iter().map(|f| (f, None))),
            Err(e) => files.push((p.clone(), Some(e))),
        }
    }
    files
        .into_par_iter()
        .map(|(f, err)| {
            let r = match err {
                Some(e) => Err(e),
                None => load_manifest(&f),
            };
            (f, r)
        })
        .collect()
}

/// Whether two paths name the same file (so that no input is ever overwritten): the same
/// canonical path, or, when either cannot be resolved (it does not exist yet), the same path.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}
