//! An experiment: the chain a manifest describes and, optionally, its recordings.
//!
//! [`Experiment::from_manifest`] applies the manifest's defaults and loads the traces it names;
//! [`Experiment::to_manifest_at`] and [`Experiment::save`] write it back so that loading gives
//! it again exactly.
//!
//! An experiment keeps its recordings in granfit's units, not how a scope wrote them: one
//! loaded through a `[traces]` table ([`super::scope`]) is written back with its traces in the
//! native layout. [`Experiment::save`] never overwrites a file that is not a native traces file
//! (an oscilloscope's recording): point `traces_path` at a new file first (e.g.
//! [`Experiment::default_traces_path`]).

use super::calibration::SensorCalibration;
use super::chain::{ChainSpec, Crystal, Striker};
use super::error::{LoadError, LoadErrorKind};
use super::manifest::{preset_name, Manifest, MaterialSpec, StrikerSpec};
use super::scope::load_scope;
use super::traces::{load_traces, Traces};
use crate::chain::material::{Material, PAPER_RADIUS_MM};
use crate::chain::scene::{Scene, Support};
use std::path::{Path, PathBuf};

/// An [`Experiment`] as text ([`Experiment::to_state`]): what moves it between processes
/// (Python's pickle).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExperimentState {
    /// Where the manifest is (as given to the loader).
    pub manifest_path: PathBuf,
    /// The manifest's text.
    pub manifest: String,
    /// The traces file (resolved).
    pub traces_path: Option<PathBuf>,
    /// The traces as granfit's CSV (numbers written exactly).
    pub traces: Option<String>,
}

/// One experiment: the chain, its material, the impact, and (optionally) the recordings.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// The manifest's `name`, or its file stem.
    pub name: String,
    /// Where the manifest is (as given to the loader; `campaign.toml#NAME` for a campaign's
    /// shot, see [`Experiment::manifest_file`]).
    pub manifest_path: PathBuf,
    /// The chain and its impact.
    pub chain: ChainSpec,
    /// What the manifest adds for any crystal: pattern, striker, wall contact, static load
    /// (default: the uniform chain).
    pub crystal: Crystal,
    /// Standard uncertainty of the stated impact velocity (`impact_velocity_sd_m_s`, m/s;
    /// default none: the velocity is taken as exact).
    pub impact_velocity_sd_m_s: Option<f64>,
    /// What the manifest states about its sensors (`[sensors]`; default: ideal sensors).
    pub calibration: SensorCalibration,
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
            chain: ChainSpec::new(material, beads, impact_velocity_m_s),
            crystal: Crystal::default(),
            impact_velocity_sd_m_s: None,
            calibration: SensorCalibration::default(),
            traces_path: None,
            traces: None,
        }
    }

    /// The scene to simulate: see [`Crystal::scene`] (for the uniform chain,
    /// [`ChainSpec::scene`]).
    pub fn scene(&self) -> Scene {
        self.crystal.scene(&self.chain)
    }

    /// The files it was loaded from: the manifest (for a campaign's shot, the campaign file)
    /// and, if it names one, the traces file.
    pub fn files(&self) -> Vec<PathBuf> {
        std::iter::once(self.manifest_file())
            .chain(self.traces_path.clone())
            .collect()
    }

    /// The manifest's file: `manifest_path`, or for a campaign's shot (`campaign.toml#NAME`)
    /// the campaign file.
    pub fn manifest_file(&self) -> PathBuf {
        super::files::split_shot_path(&self.manifest_path)
            .map_or_else(|| self.manifest_path.clone(), |(file, _)| file)
    }

    /// The sensor beads of the traces, in file order (empty without traces).
    pub fn sensors(&self) -> &[usize] {
        self.traces.as_ref().map_or(&[], |t| t.beads.as_slice())
    }

    /// Builds an experiment from a parsed manifest found at `manifest_path`: applies the
    /// defaults, resolves the traces path against the manifest's folder and loads the traces.
    pub fn from_manifest(manifest: Manifest, manifest_path: &Path) -> Result<Self, LoadError> {
        let cell = manifest.cell().map_err(|e| {
            LoadError::new(
                manifest_path,
                LoadErrorKind::InvalidValue {
                    key: "material".into(),
                    value: e.to_string(),
                    expected: "a known preset",
                },
            )
        })?;
        let material = cell[0].clone();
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
                Some(match &manifest.traces_format {
                    Some(format) => load_scope(resolved, format, manifest.beads)?,
                    None => load_traces(resolved, manifest.beads)?,
                })
            }
            _ => None,
        };
        if let Some(t) = &traces {
            if let Some(&bead) = manifest
                .sensors
                .per_bead
                .keys()
                .find(|b| !t.beads.contains(b))
            {
                let mut recorded = t.beads.clone();
                recorded.sort_unstable();
                return Err(LoadError::new(
                    manifest_path,
                    LoadErrorKind::SensorNotRecorded {
                        key: format!("sensors.bead_{bead}"),
                        bead,
                        recorded,
                    },
                ));
            }
        }
        let radius_mm = manifest.radius_mm.unwrap_or(PAPER_RADIUS_MM);
        let crystal = Crystal {
            pattern: match manifest.material {
                MaterialSpec::Pattern(_) => cell,
                _ => Vec::new(),
            },
            striker: manifest.striker.map(|s| Striker {
                material: s.material.unwrap_or_else(|| material.clone()),
                radius_mm: s.radius_mm.unwrap_or(radius_mm),
            }),
            support: Support {
                wall_contact: manifest.wall_contact.unwrap_or_default(),
                precompression_n: manifest.precompression_n.unwrap_or(0.0),
                tilt_deg: manifest.tilt_deg.unwrap_or(0.0),
            },
        };
        Ok(Experiment {
            name: manifest.name.unwrap_or_else(|| file_stem(manifest_path)),
            manifest_path: manifest_path.to_path_buf(),
            chain: ChainSpec {
                material,
                beads: manifest.beads,
                radius_mm,
                wall: manifest.wall.unwrap_or(true),
                impact_velocity_m_s: manifest.impact_velocity_m_s,
            },
            crystal,
            impact_velocity_sd_m_s: manifest.impact_velocity_sd_m_s,
            calibration: manifest.sensors,
            traces_path,
            traces,
        })
    }

    /// The experiment as text, for another process ([`Experiment::from_state`] gives it back
    /// exactly): its manifest as written at `manifest_path`, and its traces as granfit's CSV.
    pub fn to_state(&self) -> ExperimentState {
        ExperimentState {
            manifest_path: self.manifest_path.clone(),
            manifest: self.to_manifest_at(&self.manifest_path).to_toml_string(),
            traces_path: self.traces_path.clone(),
            traces: self.traces.as_ref().and_then(|t| t.to_csv_string().ok()),
        }
    }

    /// The experiment [`Experiment::to_state`] wrote, read without touching the disk.
    pub fn from_state(state: &ExperimentState) -> Result<Experiment, LoadError> {
        let path = &state.manifest_path;
        let mut manifest = Manifest::from_toml_str(&state.manifest, path)?;
        manifest.traces = None;
        manifest.traces_format = None;
        let beads = manifest.beads;
        let mut exp = Experiment::from_manifest(manifest, path)?;
        exp.traces_path = state.traces_path.clone();
        if let Some(csv) = &state.traces {
            let at = state.traces_path.as_deref().unwrap_or(path);
            exp.traces = Some(Traces::parse_csv(csv.as_bytes(), at, beads)?);
        }
        Ok(exp)
    }

    /// The manifest that, written at `manifest_path`, loads back as this experiment: the
    /// material as a preset when it is one exactly, else a `[material]` table; the traces path
    /// relative to `manifest_path`'s folder when it is inside it.
    pub fn to_manifest_at(&self, manifest_path: &Path) -> Manifest {
        let chain = &self.chain;
        let (material, materials) = if self.crystal.pattern.is_empty() {
            let spec = preset_name(&chain.material).map_or_else(
                || MaterialSpec::Custom(chain.material.clone()),
                |p| MaterialSpec::Preset(p.to_string()),
            );
            (spec, Vec::new())
        } else {
            pattern_names(&self.crystal.pattern)
        };
        let (crystal, support) = (&self.crystal, &self.crystal.support);
        let flat_wall = chain.wall && !support.wall_contact.is_bead_like();
        let dir = manifest_dir(manifest_path);
        let traces = self.traces_path.as_ref().map(|t| {
            t.strip_prefix(dir)
                .map_or_else(|_| t.clone(), Path::to_path_buf)
        });
        Manifest {
            name: Some(self.name.clone()),
            material,
            beads: chain.beads,
            radius_mm: Some(chain.radius_mm),
            wall: (!flat_wall).then_some(chain.wall),
            impact_velocity_m_s: chain.impact_velocity_m_s,
            impact_velocity_sd_m_s: self.impact_velocity_sd_m_s,
            traces,
            traces_format: None,
            sensors: self.calibration.clone(),
            materials,
            striker: crystal.striker.as_ref().map(|s| StrikerSpec {
                material: Some(s.material.clone()),
                radius_mm: Some(s.radius_mm),
            }),
            wall_contact: flat_wall.then(|| support.wall_contact.clone()),
            precompression_n: (support.precompression_n != 0.0).then_some(support.precompression_n),
            tilt_deg: (support.tilt_deg != 0.0).then_some(support.tilt_deg),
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
    /// Loading `manifest_path` afterwards gives back this experiment exactly. An existing file
    /// at `traces_path` that is not a native traces file (e.g. the oscilloscope recording the
    /// traces were loaded from) is never overwritten: that is an error.
    pub fn save(&mut self) -> Result<(), LoadError> {
        if let Some(t) = &self.traces {
            let path = self
                .traces_path
                .get_or_insert_with(|| Self::default_traces_path(&self.manifest_path));
            if !overwritable(path) {
                return Err(LoadError::new(
                    path.as_path(),
                    LoadErrorKind::Write(std::io::Error::other(
                        "the file is not a granfit traces file (its header is not `time_us,bead_<n>,...`): \
                         not overwriting it (set `traces_path` to a new file)",
                    )),
                ));
            }
            t.write_csv(path)?;
        }
        self.write_manifest(&self.manifest_path)
    }
}

/// Whether `save` may write traces to `path`: it does not exist, or its first non-blank line is
/// a native traces header.
fn overwritable(path: &Path) -> bool {
    use std::io::Read;
    let Ok(file) = std::fs::File::open(path) else {
        return !path.exists();
    };
    let mut head = Vec::new();
    if file.take(4096).read_to_end(&mut head).is_err() {
        return false;
    }
    let head = head.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&head);
    let text = String::from_utf8_lossy(head);
    match text.lines().map(str::trim).find(|l| !l.is_empty()) {
        None => true,
        Some(l) => l.trim_start_matches('"').starts_with("time_us"),
    }
}

/// A pattern as manifest names: presets by name, every other material as a `[materials.NAME]`
/// table (NAME its name, made unique and non-empty; equal materials share one table).
fn pattern_names(pattern: &[Material]) -> (MaterialSpec, Vec<(String, Material)>) {
    let mut materials: Vec<(String, Material)> = Vec::new();
    let names = pattern
        .iter()
        .map(|m| {
            if let Some(p) = preset_name(m) {
                return p.to_string();
            }
            if let Some((n, _)) = materials.iter().find(|(_, x)| x == m) {
                return n.clone();
            }
            let base = if m.name.trim().is_empty() || Material::preset(&m.name).is_ok() {
                format!("custom-{}", m.name.trim())
            } else {
                m.name.clone()
            };
            let mut name = base.clone();
            for i in 2.. {
                if !materials.iter().any(|(n, _)| *n == name) {
                    break;
                }
                name = format!("{base}-{i}");
            }
            materials.push((name.clone(), m.clone()));
            name
        })
        .collect();
    (MaterialSpec::Pattern(names), materials)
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
