//! Experiment files: the loader every command uses.
//!
//! This module owns the on-disk format of an experiment — a TOML *manifest* (chain, material,
//! impact velocity; see [`manifest`]) and, beside it, an optional *traces* CSV of force
//! recordings at sensor beads (see [`traces`]) — and turns them into an [`Experiment`]. It owns
//! their validation: every problem is a [`LoadError`] whose message starts with the file (and,
//! for CSV, the line, the column and its name) and says what was expected. Nothing here panics
//! on any input. It also writes both files ([`Experiment::save`], [`Manifest::to_toml_string`],
//! [`Traces::write_csv`]) so that a write → load round trip is exact.
//!
//! Units are the files' units: time in µs, force in N, speed in m/s, radius in mm.

pub mod error;
pub mod manifest;
mod suggest;
pub mod traces;

pub use error::{LoadError, LoadErrorDetails, LoadErrorKind, TracesError};
pub use manifest::{Manifest, MaterialSpec, MAX_BEADS};
pub use suggest::{did_you_mean, levenshtein};
pub use traces::{load_traces, Traces};

use crate::material::{Material, PAPER_RADIUS_MM};
use crate::scene::Scene;
use std::path::{Path, PathBuf};

/// One experiment: the chain, its material, the impact, and (optionally) the recordings.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// The manifest's `name`, or its file stem.
    pub name: String,
    /// Where the manifest is (as given to the loader).
    pub manifest_path: PathBuf,
    /// The chain's material (the striker's too).
    pub material: Material,
    /// N, the chain without the striker.
    pub beads: usize,
    /// Bead radius (mm).
    pub radius_mm: f64,
    /// Rigid wall after bead N.
    pub wall: bool,
    /// Striker speed (m/s).
    pub impact_velocity_m_s: f64,
    /// The traces file, resolved against the manifest's folder.
    pub traces_path: Option<PathBuf>,
    /// The recordings, loaded from `traces_path`.
    pub traces: Option<Traces>,
}

impl Experiment {
    /// An experiment with the manifest defaults (radius 2.38 mm, a wall) and no traces; its name
    /// is `manifest_path`'s file stem.
    pub fn new(
        manifest_path: impl Into<PathBuf>,
        material: Material,
        beads: usize,
        impact_velocity_m_s: f64,
    ) -> Self {
        let manifest_path = manifest_path.into();
        Experiment {
            name: file_stem(&manifest_path),
            manifest_path,
            material,
            beads,
            radius_mm: PAPER_RADIUS_MM,
            wall: true,
            impact_velocity_m_s,
            traces_path: None,
            traces: None,
        }
    }

    /// The scene to simulate: `beads` identical beads and a striker of the same material.
    pub fn scene(&self) -> Scene {
        Scene::uniform(
            self.material.clone(),
            self.beads,
            self.radius_mm,
            self.wall,
            self.impact_velocity_m_s,
        )
    }

    /// The sensor beads of the traces, in file order (empty without traces).
    pub fn sensors(&self) -> &[usize] {
        self.traces.as_ref().map_or(&[], |t| t.beads.as_slice())
    }

    /// Builds an experiment from a parsed manifest found at `manifest_path`: applies the
    /// defaults, resolves the traces path against the manifest's folder and loads the traces.
    pub fn from_manifest(manifest: Manifest, manifest_path: &Path) -> Result<Self, LoadError> {
        let material = manifest.material.material().map_err(|e| {
            LoadError::new(
                manifest_path,
                LoadErrorKind::InvalidValue {
                    key: "material".into(),
                    value: e.to_string(),
                    expected: "a known preset",
                },
            )
        })?;
        let traces_path = manifest
            .traces
            .as_ref()
            .map(|t| manifest_dir(manifest_path).join(t));
        let traces = match (&manifest.traces, &traces_path) {
            (Some(given), Some(resolved)) => {
                if !resolved.exists() {
                    return Err(LoadError::new(
                        manifest_path,
                        LoadErrorKind::TracesNotFound {
                            given: given.to_string_lossy().into_owned(),
                            resolved: resolved.clone(),
                        },
                    ));
                }
                Some(load_traces(resolved, manifest.beads)?)
            }
            _ => None,
        };
        Ok(Experiment {
            name: manifest.name.unwrap_or_else(|| file_stem(manifest_path)),
            manifest_path: manifest_path.to_path_buf(),
            material,
            beads: manifest.beads,
            radius_mm: manifest.radius_mm.unwrap_or(PAPER_RADIUS_MM),
            wall: manifest.wall.unwrap_or(true),
            impact_velocity_m_s: manifest.impact_velocity_m_s,
            traces_path,
            traces,
        })
    }

    /// The manifest that, written at `manifest_path`, loads back as this experiment: the
    /// material as a preset when it is one exactly, else a `[material]` table; the traces path
    /// relative to `manifest_path`'s folder when it is inside it.
    pub fn to_manifest_at(&self, manifest_path: &Path) -> Manifest {
        let material = crate::material::PRESET_NAMES
            .iter()
            .find(|p| Material::preset(p).is_ok_and(|m| m == self.material))
            .map_or_else(
                || MaterialSpec::Custom(self.material.clone()),
                |p| MaterialSpec::Preset(p.to_string()),
            );
        let dir = manifest_dir(manifest_path);
        let traces = self.traces_path.as_ref().map(|t| {
            t.strip_prefix(dir)
                .map_or_else(|_| t.clone(), Path::to_path_buf)
        });
        Manifest {
            name: Some(self.name.clone()),
            material,
            beads: self.beads,
            radius_mm: Some(self.radius_mm),
            wall: Some(self.wall),
            impact_velocity_m_s: self.impact_velocity_m_s,
            traces,
        }
    }

    /// [`Experiment::to_manifest_at`] its own `manifest_path`.
    pub fn to_manifest(&self) -> Manifest {
        self.to_manifest_at(&self.manifest_path)
    }

    /// Writes the manifest (only) to `path`; see [`Experiment::to_manifest_at`].
    pub fn write_manifest(&self, path: &Path) -> Result<(), LoadError> {
        self.to_manifest_at(path).write(path)
    }

    /// Where [`Experiment::save`] puts traces that have no `traces_path`: `<manifest stem>.csv`
    /// beside the manifest.
    pub fn default_traces_path(manifest_path: &Path) -> PathBuf {
        manifest_path.with_extension("csv")
    }

    /// Writes the manifest to `manifest_path` and, if there are traces, the traces CSV to
    /// `traces_path` (set to [`Experiment::default_traces_path`] first if it is `None`).
    /// Loading `manifest_path` afterwards gives back this experiment exactly.
    pub fn save(&mut self) -> Result<(), LoadError> {
        if let Some(t) = &self.traces {
            let path = self
                .traces_path
                .get_or_insert_with(|| Self::default_traces_path(&self.manifest_path));
            t.write_csv(path)?;
        }
        self.write_manifest(&self.manifest_path)
    }
}

/// The folder a manifest's relative paths are resolved against.
fn manifest_dir(manifest_path: &Path) -> &Path {
    manifest_path.parent().unwrap_or(Path::new(""))
}

fn file_stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "experiment".to_string())
}

/// Reads a whole file, mapping "not found" and other I/O errors.
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>, LoadError> {
    if path.is_dir() {
        return Err(LoadError::new(
            path,
            LoadErrorKind::Io(std::io::Error::other("is a folder, not a file")),
        ));
    }
    std::fs::read(path).map_err(|e| {
        let kind = if e.kind() == std::io::ErrorKind::NotFound {
            LoadErrorKind::NotFound
        } else {
            LoadErrorKind::Io(e)
        };
        LoadError::new(path, kind)
    })
}

/// Parses manifest bytes (the content of `path`, used in messages and to resolve the traces).
pub fn parse_manifest(bytes: &[u8], path: &Path) -> Result<Manifest, LoadError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        let valid = std::str::from_utf8(bytes.get(..at).unwrap_or(&[])).unwrap_or("");
        let (line, col) = manifest::line_col(valid, at);
        let byte = bytes.get(at).copied().unwrap_or(0);
        LoadError::new(path, LoadErrorKind::InvalidUtf8 { byte }).at(Some(line), Some(col))
    })?;
    if let Some(at) = text.find('\0') {
        let (line, col) = manifest::line_col(text, at);
        return Err(LoadError::new(path, LoadErrorKind::Binary).at(Some(line), Some(col)));
    }
    Manifest::from_toml_str(text, path)
}

/// Loads one experiment: the manifest at `path` and the traces it names.
pub fn load_manifest(path: &Path) -> Result<Experiment, LoadError> {
    let bytes = read_file(path)?;
    let manifest = parse_manifest(&bytes, path)?;
    Experiment::from_manifest(manifest, path)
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

/// Loads every manifest named by `paths` (see [`discover`]), each independently: one entry per
/// manifest, or one `Err` entry for a path that names none.
pub fn load_paths(paths: &[PathBuf]) -> Vec<(PathBuf, Result<Experiment, LoadError>)> {
    let mut out = Vec::new();
    for p in paths {
        match discover(std::slice::from_ref(p)) {
            Ok(manifests) => out.extend(manifests.into_iter().map(|m| {
                let r = load_manifest(&m);
                (m, r)
            })),
            Err(e) => out.push((p.clone(), Err(e))),
        }
    }
    out
}
