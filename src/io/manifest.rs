//! The manifest: the TOML file that describes one experiment (its chain, impact velocity,
//! traces file and sensors), read into a [`Manifest`] and written back
//! ([`Manifest::to_toml_string`]).
//!
//! The keys, their units and defaults are documented in `docs/manifest.md`, and each
//! [`Manifest`] field names its key. The crystal keys (`pattern`, `[materials.NAME]`,
//! `[striker]`, `[wall]`, `precompression_n`, `tilt_deg`) are the model document's
//! (`docs/model.md`, "Crystals: patterns, strikers, walls, static load"), their tables read in
//! [`super::chain`]; `[traces]` is read in [`super::scope`], `[sensors]` in
//! [`super::calibration`]. A manifest without `impact_velocity_sd_m_s`, `[sensors]` and a
//! `[traces]` table states an exact impact velocity, ideal sensors of gain 1 and traces in
//! granfit's own layout (or none). Unknown keys are errors. Integers are accepted where a number
//! is expected. Each table is read through one `Table` reader (`io/table.rs`: key checks, typed
//! values, positions in messages): a new table is its list of keys (like [`MATERIAL_KEYS`]) and
//! a function like `material_table`.

use super::calibration::{sensors_table, SensorCalibration};
use super::chain::{
    material_values, materials_tables, named_material, pattern, static_load, striker_table,
    wall_table,
};
pub use super::chain::{StrikerSpec, MATERIAL_KEYS};
use super::error::{LoadError, LoadErrorKind};
use super::scope::{traces_table, ScopeFormat};
use super::suggest::did_you_mean;
use super::table::{line_col, Document, Table};
use crate::chain::material::{Material, MaterialError, PAPER_RADIUS_MM, PRESET_NAMES};
use crate::chain::scene::WallContact;
use std::path::{Path, PathBuf};

pub use crate::limits::MAX_BEADS;

/// Keys allowed at the top level of a manifest.
pub const TOP_KEYS: &[&str] = &[
    "name",
    "material",
    "beads",
    "radius_mm",
    "wall",
    "impact_velocity_m_s",
    "impact_velocity_sd_m_s",
    "traces",
    "sensors",
    "pattern",
    "materials",
    "striker",
    "precompression_n",
    "tilt_deg",
];

/// Name of a `[material]` table without a `name`.
pub const DEFAULT_CUSTOM_NAME: &str = "custom";

/// How a manifest gives the material.
#[derive(Debug, Clone, PartialEq)]
pub enum MaterialSpec {
    /// `material = "steel"`: a preset of [`PRESET_NAMES`] (as written, case kept).
    Preset(String),
    /// A `[material]` table.
    Custom(Material),
    /// `pattern = [...]`: material names (presets or `[materials.NAME]` tables), bead 1 first,
    /// as written; resolved by [`Manifest::cell`].
    Pattern(Vec<String>),
}

impl MaterialSpec {
    /// The material this spec stands for (for a pattern, its first name as a preset: see
    /// [`Manifest::cell`] for names of `[materials.NAME]` tables).
    pub fn material(&self) -> Result<Material, MaterialError> {
        match self {
            MaterialSpec::Preset(name) => Material::preset(name),
            MaterialSpec::Custom(m) => Ok(m.clone()),
            MaterialSpec::Pattern(names) => Material::preset(names.first().map_or("", |n| n)),
        }
    }
}

/// A manifest's content, as written in the file (before defaults and path resolution).
#[derive(Debug, Clone, PartialEq)]
pub struct Manifest {
    /// `name` (default: the manifest's file stem).
    pub name: Option<String>,
    /// `material`, a `[material]` table or `pattern`.
    pub material: MaterialSpec,
    /// `beads`: N, the chain's beads without the striker, in 1..=[`MAX_BEADS`].
    pub beads: usize,
    /// `radius_mm`: the beads' radius (mm; default 2.38, the paper's).
    pub radius_mm: Option<f64>,
    /// `wall = true | false` (default true); `None` also when a `[wall]` table is given.
    pub wall: Option<bool>,
    /// `impact_velocity_m_s`: the striker's speed (m/s, finite, > 0).
    pub impact_velocity_m_s: f64,
    /// `impact_velocity_sd_m_s`: the stated speed's standard uncertainty (m/s).
    pub impact_velocity_sd_m_s: Option<f64>,
    /// The traces file (`traces = "..."` or `[traces] file = "..."`), as written: relative to the
    /// manifest's folder (or absolute).
    pub traces: Option<PathBuf>,
    /// How to read it when `[traces]` is a table with more than `file` (an oscilloscope's
    /// file); `None`: granfit's own layout.
    pub traces_format: Option<ScopeFormat>,
    /// The `[sensors]` table (default: none, ideal sensors).
    pub sensors: SensorCalibration,
    /// The `[materials.NAME]` tables, in file order: (NAME, material).
    pub materials: Vec<(String, Material)>,
    /// The `[striker]` table (default: none, a bead like bead 1).
    pub striker: Option<StrikerSpec>,
    /// A `[wall]` table given instead of `wall = true` (then `wall` is `None`).
    pub wall_contact: Option<WallContact>,
    /// `precompression_n`: static force pushing bead 1 toward the wall (N; default 0).
    pub precompression_n: Option<f64>,
    /// `tilt_deg`: the guide's tilt toward the wall, in [0, 90) degrees (default 0).
    pub tilt_deg: Option<f64>,
}

impl Manifest {
    /// Parses and validates manifest text; `path` is only used in messages.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Manifest, LoadError> {
        Parser {
            doc: Document { text, path },
        }
        .parse()
    }

    /// The manifest as TOML text, keys in the documented order; floats are written so that
    /// they parse back to the same `f64`. (What the loader rejects — an empty name, a
    /// non-physical value — is written as is, and rejected on loading.)
    pub fn to_toml_string(&self) -> String {
        let s = |v: &str| toml::Value::String(v.to_string()).to_string();
        let f = |v: f64| toml::Value::Float(v).to_string();
        let mut out = String::new();
        if let Some(name) = &self.name {
            out.push_str(&format!("name = {}\n", s(name)));
        }
        match &self.material {
            MaterialSpec::Preset(p) => out.push_str(&format!("material = {}\n", s(p))),
            MaterialSpec::Pattern(names) => {
                let names: Vec<String> = names.iter().map(|n| s(n)).collect();
                out.push_str(&format!("pattern = [{}]\n", names.join(", ")));
            }
            MaterialSpec::Custom(_) => {}
        }
        out.push_str(&format!("beads = {}\n", self.beads));
        if let Some(r) = self.radius_mm {
            out.push_str(&format!("radius_mm = {}\n", f(r)));
        }
        if let Some(w) = self.wall {
            out.push_str(&format!("wall = {w}\n"));
        }
        if let Some(x) = self.precompression_n {
            out.push_str(&format!("precompression_n = {}\n", f(x)));
        }
        if let Some(x) = self.tilt_deg {
            out.push_str(&format!("tilt_deg = {}\n", f(x)));
        }
        out.push_str(&format!(
            "impact_velocity_m_s = {}\n",
            f(self.impact_velocity_m_s)
        ));
        if let Some(sd) = self.impact_velocity_sd_m_s {
            out.push_str(&format!("impact_velocity_sd_m_s = {}\n", f(sd)));
        }
        match (&self.traces, &self.traces_format) {
            (Some(t), None) => {
                out.push_str(&format!("traces = {}\n", s(&t.to_string_lossy())));
            }
            (file, Some(format)) => out.push_str(&format.to_toml_string(file.as_deref())),
            (None, None) => {}
        }
        out.push_str(&self.sensors.to_toml_string());
        if let MaterialSpec::Custom(m) = &self.material {
            out.push_str("\n[material]\n");
            out.push_str(&material_keys_toml(m));
        }
        out.push_str(&self.crystal_tables_toml());
        out
    }

    /// The `[materials.NAME]`, `[striker]` and `[wall]` tables (empty when absent).
    fn crystal_tables_toml(&self) -> String {
        let s = |v: &str| toml::Value::String(v.to_string()).to_string();
        let mut out = String::new();
        for (name, m) in &self.materials {
            out.push_str(&format!("\n[materials.{}]\n", toml_key(name)));
            out.push_str(&material_keys_toml(m));
        }
        if let Some(st) = &self.striker {
            out.push_str("\n[striker]\n");
            if let Some(m) = &st.material {
                match preset_name(m) {
                    Some(p) => out.push_str(&format!("material = {}\n", s(p))),
                    None => out.push_str(&material_keys_toml(m)),
                }
            }
            if let Some(r) = st.radius_mm {
                out.push_str(&format!("radius_mm = {}\n", toml::Value::Float(r)));
            }
        }
        match &self.wall_contact {
            None | Some(WallContact::BeadLike) => {}
            Some(WallContact::Rigid) => out.push_str("\n[wall]\nrigid = true\n"),
            Some(WallContact::Flat(w)) => {
                out.push_str("\n[wall]\n");
                let preset = PRESET_NAMES.iter().find(|p| {
                    Material::preset(p)
                        .is_ok_and(|m| crate::chain::scene::WallMaterial::from(&m) == *w)
                });
                match preset {
                    Some(p) => out.push_str(&format!("material = {}\n", s(p))),
                    None => out.push_str(&format!(
                        "name = {}\nyoung_gpa = {}\npoisson = {}\n",
                        s(&w.name),
                        toml::Value::Float(w.young_gpa),
                        toml::Value::Float(w.poisson)
                    )),
                }
            }
        }
        out
    }

    /// The chain's cell, bead 1 first: the pattern's materials, or the one material.
    pub fn cell(&self) -> Result<Vec<Material>, MaterialError> {
        match &self.material {
            MaterialSpec::Pattern(names) => names
                .iter()
                .map(|n| {
                    named_material(n, &self.materials)
                        .ok_or_else(|| MaterialError::UnknownPreset { name: n.clone() })
                })
                .collect(),
            spec => Ok(vec![spec.material()?]),
        }
    }

    /// Writes [`Manifest::to_toml_string`] to `path` (atomically).
    pub fn write(&self, path: &Path) -> Result<(), LoadError> {
        super::files::write_atomic(path, self.to_toml_string())
            .map_err(|e| LoadError::new(path, LoadErrorKind::Write(e)))
    }
}

/// Reads a manifest: the top-level table, then the `[material]` table when one is given.
struct Parser<'a> {
    doc: Document<'a>,
}

impl Parser<'_> {
    /// Whether the text assigns `material = ...` at the top level and also opens a
    /// `[material]` table or sets a dotted `material.<key>` (used to explain a TOML error).
    fn has_material_string_and_table(&self) -> bool {
        let mut assigned = false;
        let mut table = false;
        let mut top = true;
        for raw in self.doc.text.lines() {
            let t = raw.trim();
            if let Some(rest) = t.strip_prefix('[') {
                let name = rest.trim_start_matches('[').split(']').next().unwrap_or("");
                let name = name.trim();
                table |= name == "material" || name.starts_with("material.");
                top = false;
                continue;
            }
            let Some((lhs, _)) = t.split_once('=') else {
                continue;
            };
            let lhs = lhs.trim();
            if top && lhs == "material" {
                assigned = true;
            }
            if top && lhs.starts_with("material.") {
                table = true;
            }
        }
        assigned && table
    }

    /// The TOML error of text that does not parse, explained for the common case of both
    /// `material = "..."` and a `[material]` table.
    fn toml_error(&self, e: &toml::de::Error) -> LoadError {
        let (line, column) = e.span().map(|s| line_col(self.doc.text, s.start)).unzip();
        // toml quotes the offending line: keep each line of its message short.
        let message = e
            .to_string()
            .trim_end()
            .lines()
            .map(|l| match l.char_indices().nth(120) {
                Some((cut, _)) => format!("{}…", &l[..cut]),
                None => l.to_string(),
            })
            .collect::<Vec<_>>()
            .join("\n");
        let both = (e.message().contains("duplicate key") || e.message().contains("extend"))
            && e.message().contains("`material`")
            && self.has_material_string_and_table();
        if both {
            LoadError::new(self.doc.path, LoadErrorKind::MaterialBoth).at(line, column)
        } else {
            LoadError::new(
                self.doc.path,
                LoadErrorKind::Toml {
                    line,
                    column,
                    message,
                },
            )
        }
    }

    /// The manifest: the TOML text, its top-level keys, then each key or table in turn (the
    /// first error found in this order is the one reported).
    fn parse(&self) -> Result<Manifest, LoadError> {
        let table: toml::Table = self.doc.text.parse().map_err(|e| self.toml_error(&e))?;
        let top = Table::top(self.doc, &table);
        top.check_keys(TOP_KEYS, MATERIAL_KEYS)?;
        let name = top
            .string("name", "a non-empty name string")?
            .map(str::to_string);
        let materials = materials_tables(&top)?;
        let material = chain_material(&top, &materials)?;
        let beads = bead_count(&top)?;
        let radius_mm = radius(&top)?;
        let (wall, wall_contact) = wall_support(&top, &materials)?;
        let (precompression_n, tilt_deg) = static_load(&top, wall.unwrap_or(true))?;
        let striker = match top.subtable(
            "striker",
            "a [striker] table (material or mass_g, young_gpa, poisson; radius_mm)",
        )? {
            Some(t) => Some(striker_table(&t, &materials)?),
            None => None,
        };
        let (v, sd) = impact_velocity(&top)?;
        let (traces, traces_format) = traces_file(&top, beads)?;
        let sensors = match top.subtable(
            "sensors",
            "a [sensors] table (gain_sd, rc_us, rc_sd_us, [sensors.bead_<n>])",
        )? {
            Some(t) => sensors_table(&t, beads)?,
            None => SensorCalibration::default(),
        };

        Ok(Manifest {
            name,
            material,
            beads,
            radius_mm,
            wall,
            impact_velocity_m_s: v,
            impact_velocity_sd_m_s: sd,
            traces,
            traces_format,
            sensors,
            materials,
            striker,
            wall_contact,
            precompression_n,
            tilt_deg,
        })
    }
}

/// The chain's material: `pattern = [...]`, or (not both) `material` / a `[material]` table.
fn chain_material(
    top: &Table,
    materials: &[(String, Material)],
) -> Result<MaterialSpec, LoadError> {
    match pattern(top, materials)? {
        Some(names) => {
            if top.get("material").is_some() {
                return Err(top.invalid_value(
                    "pattern",
                    "given with `material`".into(),
                    "either `pattern = [...]` or `material` / a [material] table, not both",
                ));
            }
            Ok(MaterialSpec::Pattern(names))
        }
        None => material(top),
    }
}

/// `beads`: N, required, an integer in 1..=[`MAX_BEADS`].
fn bead_count(top: &Table) -> Result<usize, LoadError> {
    const BEADS_EXPECTED: &str = "an integer number of beads in 1..=1000000";
    match top.get("beads") {
        None => Err(top.missing(
            "beads",
            "N, the number of chain beads without the striker (an integer >= 1)",
        )),
        Some(toml::Value::Integer(n)) => match usize::try_from(*n) {
            Ok(n) if (1..=MAX_BEADS).contains(&n) => Ok(n),
            _ => Err(top.not_physical("beads", n.to_string(), BEADS_EXPECTED)),
        },
        Some(v) => Err(top.wrong_type("beads", v, BEADS_EXPECTED)),
    }
}

/// `radius_mm`: optional, finite and > 0.
fn radius(top: &Table) -> Result<Option<f64>, LoadError> {
    let radius_mm = top.number("radius_mm", "a number (mm)")?;
    if let Some(r) = radius_mm {
        if !(r.is_finite() && r > 0.0) {
            return Err(top.not_physical("radius_mm", r.to_string(), "a finite radius > 0 mm"));
        }
    }
    Ok(radius_mm)
}

/// `wall = true | false`, or a `[wall]` table (then `wall` is `None`).
fn wall_support(
    top: &Table,
    materials: &[(String, Material)],
) -> Result<(Option<bool>, Option<WallContact>), LoadError> {
    Ok(match top.get("wall") {
        Some(toml::Value::Table(t)) => (None, Some(wall_table(&top.nested("wall", t), materials)?)),
        _ => (
            top.boolean("wall", "true or false, or a [wall] table")?,
            None,
        ),
    })
}

/// `impact_velocity_m_s` (required, finite, > 0) and `impact_velocity_sd_m_s` (optional, in
/// (0, the speed)).
fn impact_velocity(top: &Table) -> Result<(f64, Option<f64>), LoadError> {
    let v = top.required_number("impact_velocity_m_s", "the striker's speed, a number (m/s)")?;
    if !(v.is_finite() && v > 0.0) {
        return Err(top.not_physical(
            "impact_velocity_m_s",
            v.to_string(),
            "a finite speed > 0 m/s",
        ));
    }
    let sd = top.number(
        "impact_velocity_sd_m_s",
        "the striker speed's standard uncertainty, a number (m/s)",
    )?;
    if let Some(sd) = sd {
        if !(sd.is_finite() && sd > 0.0 && sd < v) {
            return Err(top.not_physical(
                "impact_velocity_sd_m_s",
                sd.to_string(),
                "a finite standard uncertainty > 0 m/s and smaller than impact_velocity_m_s",
            ));
        }
    }
    Ok((v, sd))
}

/// `traces = "file.csv"` (granfit's layout), or a `[traces]` table (an oscilloscope's file,
/// for a chain of `beads` beads).
fn traces_file(
    top: &Table,
    beads: usize,
) -> Result<(Option<PathBuf>, Option<ScopeFormat>), LoadError> {
    const TRACES_EXPECTED: &str =
        "a path to the traces CSV, relative to the manifest, or a [traces] table";
    match top.get("traces") {
        Some(toml::Value::Table(t)) => traces_table(&top.nested("traces", t), beads),
        Some(toml::Value::String(_)) | None => Ok((
            top.string("traces", TRACES_EXPECTED)?.map(PathBuf::from),
            None,
        )),
        Some(v) => Err(top.wrong_type("traces", v, TRACES_EXPECTED)),
    }
}

/// The top level's `material`: a preset name, or a `[material]` table.
fn material(top: &Table) -> Result<MaterialSpec, LoadError> {
    match top.get("material") {
        None => Err(top.whole(LoadErrorKind::MaterialMissing)),
        Some(toml::Value::String(p)) => {
            if Material::preset(p).is_err() {
                return Err(top.error(
                    "material",
                    LoadErrorKind::UnknownPreset {
                        name: p.clone(),
                        suggestion: did_you_mean(p, &PRESET_NAMES).map(str::to_string),
                        valid: &PRESET_NAMES,
                    },
                ));
            }
            Ok(MaterialSpec::Preset(p.clone()))
        }
        Some(toml::Value::Table(t)) => Ok(MaterialSpec::Custom(material_table(
            &top.nested("material", t),
        )?)),
        Some(v) => Err(top.wrong_type(
            "material",
            v,
            "a preset name string (steel, ptfe, brass) or a [material] table",
        )),
    }
}

/// The `[material]` table.
fn material_table(t: &Table) -> Result<Material, LoadError> {
    t.check_keys(MATERIAL_KEYS, &[])?;
    material_values(t, DEFAULT_CUSTOM_NAME)
}

/// The keys of a custom material, one a line (`reference_radius_mm` only when not 2.38).
fn material_keys_toml(m: &Material) -> String {
    let s = |v: &str| toml::Value::String(v.to_string()).to_string();
    let f = |v: f64| toml::Value::Float(v).to_string();
    let mut out = format!(
        "name = {}\nmass_g = {}\nyoung_gpa = {}\npoisson = {}\n",
        s(&m.name),
        f(m.mass_g),
        f(m.young_gpa),
        f(m.poisson)
    );
    if m.reference_radius_mm != PAPER_RADIUS_MM {
        out.push_str(&format!(
            "reference_radius_mm = {}\n",
            f(m.reference_radius_mm)
        ));
    }
    out
}

/// The preset `m` is exactly, if any.
pub(super) fn preset_name(m: &Material) -> Option<&'static str> {
    PRESET_NAMES
        .iter()
        .copied()
        .find(|p| Material::preset(p).is_ok_and(|x| x == *m))
}

/// `name` as a TOML key: bare when it can be, else quoted.
fn toml_key(name: &str) -> String {
    let bare = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if bare {
        name.to_string()
    } else {
        toml::Value::String(name.to_string()).to_string()
    }
}
