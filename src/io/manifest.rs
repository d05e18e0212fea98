//! The manifest: the TOML file that describes one experiment.
//!
//! ```toml
//! name = "steel-01"            # optional; defaults to the file stem
//! material = "steel"           # a preset (steel | ptfe | brass), or a [material] table instead
//! beads = 70                   # N, the chain without the striker
//! radius_mm = 2.38             # optional, default 2.38
//! wall = true                  # optional, default true
//! impact_velocity_m_s = 1.77   # striker speed (the striker is bead 0, of the chain's material)
//! traces = "steel-01.csv"      # optional; relative to the manifest's folder
//!
//! [material]                   # only when no preset is named
//! name = "mysteel"             # optional, default "custom"
//! mass_g = 0.45                # mass of one bead of radius 2.38 mm (or reference_radius_mm)
//! young_gpa = 193
//! poisson = 0.30
//! reference_radius_mm = 2.38   # optional, default 2.38
//! ```
//! Unknown keys are errors. Integers are accepted where a number is expected.

use super::error::{quote, LoadError, LoadErrorKind};
use super::suggest::did_you_mean;
use crate::material::{Material, MaterialError, PAPER_RADIUS_MM, PRESET_NAMES};
use std::path::{Path, PathBuf};

/// The largest chain a manifest may describe (a guard against absurd allocations).
pub const MAX_BEADS: usize = 1_000_000;

/// Keys allowed at the top level of a manifest.
pub const TOP_KEYS: &[&str] = &[
    "name",
    "material",
    "beads",
    "radius_mm",
    "wall",
    "impact_velocity_m_s",
    "traces",
];

/// Keys allowed in the `[material]` table.
pub const MATERIAL_KEYS: &[&str] = &[
    "name",
    "mass_g",
    "young_gpa",
    "poisson",
    "reference_radius_mm",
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
}

impl MaterialSpec {
    /// The material this spec stands for.
    pub fn material(&self) -> Result<Material, MaterialError> {
        match self {
            MaterialSpec::Preset(name) => Material::preset(name),
            MaterialSpec::Custom(m) => Ok(m.clone()),
        }
    }
}

/// A manifest's content, as written in the file (before defaults and path resolution).
#[derive(Debug, Clone, PartialEq)]
pub struct Manifest {
    pub name: Option<String>,
    pub material: MaterialSpec,
    pub beads: usize,
    pub radius_mm: Option<f64>,
    pub wall: Option<bool>,
    pub impact_velocity_m_s: f64,
    /// As written: relative to the manifest's folder (or absolute).
    pub traces: Option<PathBuf>,
}

impl Manifest {
    /// Parses and validates manifest text; `path` is only used in messages.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Manifest, LoadError> {
        Parser { text, path }.parse()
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
        if let MaterialSpec::Preset(p) = &self.material {
            out.push_str(&format!("material = {}\n", s(p)));
        }
        out.push_str(&format!("beads = {}\n", self.beads));
        if let Some(r) = self.radius_mm {
            out.push_str(&format!("radius_mm = {}\n", f(r)));
        }
        if let Some(w) = self.wall {
            out.push_str(&format!("wall = {w}\n"));
        }
        out.push_str(&format!(
            "impact_velocity_m_s = {}\n",
            f(self.impact_velocity_m_s)
        ));
        if let Some(t) = &self.traces {
            out.push_str(&format!("traces = {}\n", s(&t.to_string_lossy())));
        }
        if let MaterialSpec::Custom(m) = &self.material {
            out.push_str("\n[material]\n");
            out.push_str(&format!("name = {}\n", s(&m.name)));
            out.push_str(&format!("mass_g = {}\n", f(m.mass_g)));
            out.push_str(&format!("young_gpa = {}\n", f(m.young_gpa)));
            out.push_str(&format!("poisson = {}\n", f(m.poisson)));
            if m.reference_radius_mm != PAPER_RADIUS_MM {
                out.push_str(&format!(
                    "reference_radius_mm = {}\n",
                    f(m.reference_radius_mm)
                ));
            }
        }
        out
    }

    /// Writes [`Manifest::to_toml_string`] to `path`.
    pub fn write(&self, path: &Path) -> Result<(), LoadError> {
        std::fs::write(path, self.to_toml_string())
            .map_err(|e| LoadError::new(path, LoadErrorKind::Write(e)))
    }
}

/// Name of a TOML value's type, for messages.
fn type_name(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a float",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a datetime",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
    }
}

/// A value shown in a message (one line, at most 40 characters).
fn show(v: &toml::Value) -> String {
    match v {
        toml::Value::Table(_) => "{...}".to_string(),
        toml::Value::String(s) => quote(s),
        other => {
            let text = other.to_string().replace('\n', " ");
            if text.chars().count() > 40 {
                format!("{}…", text.chars().take(40).collect::<String>())
            } else {
                text
            }
        }
    }
}

/// 1-based (line, column) of byte offset `offset` in `text` (column in characters).
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let mut line = 1;
    let mut line_start = 0;
    for (i, b) in text.bytes().enumerate().take(offset) {
        if b == b'\n' {
            line += 1;
            line_start = i + 1;
        }
    }
    let col = text
        .get(line_start..offset)
        .map(|s| s.chars().count())
        .unwrap_or(0);
    (line, col + 1)
}

struct Parser<'a> {
    text: &'a str,
    path: &'a Path,
}

impl Parser<'_> {
    /// Best-effort position of `key` in the text: the first line `key = ...` in the given
    /// section (`None` = top level), or `section.key = ...` at the top level, or the section's
    /// header for `key == section`. `None` when not found (e.g. unusual quoting).
    fn locate(&self, section: Option<&str>, key: &str) -> Option<(usize, usize)> {
        let mut current: Option<String> = None;
        let dotted = section.map(|s| format!("{s}.{key}"));
        for (i, raw) in self.text.lines().enumerate() {
            let trimmed = raw.trim_start();
            let indent = raw.chars().count() - trimmed.chars().count();
            if let Some(rest) = trimmed.strip_prefix('[') {
                let name = rest.split(']').next().unwrap_or("").trim().to_string();
                if section.is_none() && name == key {
                    return Some((i + 1, indent + 1));
                }
                current = Some(name);
                continue;
            }
            let lhs = match trimmed.split_once('=') {
                Some((lhs, _)) => lhs.trim(),
                None => continue,
            };
            let lhs = lhs.trim_matches('"').trim_matches('\'');
            let here = current.as_deref() == section && lhs == key;
            let dotted_here = current.is_none() && dotted.as_deref() == Some(lhs);
            if here || dotted_here {
                return Some((i + 1, indent + 1));
            }
        }
        None
    }

    /// Whether the text assigns `material = ...` at the top level and also opens a
    /// `[material]` table or sets a dotted `material.<key>` (used to explain a TOML error).
    fn has_material_string_and_table(&self) -> bool {
        let mut assigned = false;
        let mut table = false;
        let mut top = true;
        for raw in self.text.lines() {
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

    fn error(&self, section: Option<&str>, key: &str, kind: LoadErrorKind) -> LoadError {
        let (line, col) = self.locate(section, key).unzip();
        LoadError::new(self.path, kind).at(line, col)
    }

    fn qualified(section: Option<&str>, key: &str) -> String {
        match section {
            Some(s) => format!("{s}.{key}"),
            None => key.to_string(),
        }
    }

    fn wrong_type(
        &self,
        section: Option<&str>,
        key: &str,
        v: &toml::Value,
        expected: &'static str,
    ) -> LoadError {
        self.error(
            section,
            key,
            LoadErrorKind::WrongType {
                key: Self::qualified(section, key),
                value: show(v),
                expected,
                found: type_name(v),
            },
        )
    }

    fn check_keys(
        &self,
        table: &toml::Table,
        section: Option<&str>,
        allowed: &'static [&'static str],
    ) -> Result<(), LoadError> {
        for key in table.keys() {
            if allowed.contains(&key.as_str()) {
                continue;
            }
            let suggestion = did_you_mean(key, allowed).map(str::to_string);
            let material_key = section.is_none() && MATERIAL_KEYS.contains(&key.as_str());
            return Err(self.error(
                section,
                key,
                LoadErrorKind::UnknownKey {
                    key: key.clone(),
                    section: section.map(str::to_string),
                    suggestion,
                    expected: allowed,
                    material_key,
                },
            ));
        }
        Ok(())
    }

    fn number(
        &self,
        table: &toml::Table,
        section: Option<&str>,
        key: &str,
        expected: &'static str,
    ) -> Result<Option<f64>, LoadError> {
        match table.get(key) {
            None => Ok(None),
            Some(toml::Value::Float(x)) => Ok(Some(*x)),
            Some(toml::Value::Integer(i)) => Ok(Some(*i as f64)),
            Some(v) => Err(self.wrong_type(section, key, v, expected)),
        }
    }

    fn required_number(
        &self,
        table: &toml::Table,
        section: Option<&str>,
        key: &str,
        expected: &'static str,
    ) -> Result<f64, LoadError> {
        self.number(table, section, key, expected)?.ok_or_else(|| {
            let e = LoadError::new(
                self.path,
                LoadErrorKind::MissingKey {
                    key: Self::qualified(section, key),
                    expected,
                },
            );
            // Point at the [material] header for a key missing from it.
            match section.and_then(|s| self.locate(None, s)) {
                Some((line, col)) => e.at(Some(line), Some(col)),
                None => e,
            }
        })
    }

    fn string<'t>(
        &self,
        table: &'t toml::Table,
        section: Option<&str>,
        key: &str,
        expected: &'static str,
    ) -> Result<Option<&'t str>, LoadError> {
        match table.get(key) {
            None => Ok(None),
            Some(toml::Value::String(s)) => {
                if s.trim().is_empty() {
                    Err(self.error(
                        section,
                        key,
                        LoadErrorKind::InvalidValue {
                            key: Self::qualified(section, key),
                            value: quote(s),
                            expected,
                        },
                    ))
                } else {
                    Ok(Some(s.as_str()))
                }
            }
            Some(v) => Err(self.wrong_type(section, key, v, expected)),
        }
    }

    fn not_physical(
        &self,
        section: Option<&str>,
        key: &str,
        value: String,
        expected: &'static str,
    ) -> LoadError {
        self.error(
            section,
            key,
            LoadErrorKind::NotPhysical {
                key: Self::qualified(section, key),
                value,
                expected,
            },
        )
    }

    fn parse(&self) -> Result<Manifest, LoadError> {
        let table: toml::Table = self.text.parse().map_err(|e: toml::de::Error| {
            let (line, column) = e.span().map(|s| line_col(self.text, s.start)).unzip();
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
            let kind = if both {
                LoadErrorKind::MaterialBoth
            } else {
                LoadErrorKind::Toml {
                    line,
                    column,
                    message,
                }
            };
            let e = LoadError::new(self.path, kind);
            if both {
                e.at(line, column)
            } else {
                e
            }
        })?;
        self.check_keys(&table, None, TOP_KEYS)?;

        let name = self
            .string(&table, None, "name", "a non-empty name string")?
            .map(str::to_string);

        let material = match table.get("material") {
            None => {
                return Err(LoadError::new(self.path, LoadErrorKind::MaterialMissing));
            }
            Some(toml::Value::String(p)) => {
                if Material::preset(p).is_err() {
                    return Err(self.error(
                        None,
                        "material",
                        LoadErrorKind::UnknownPreset {
                            name: p.clone(),
                            suggestion: did_you_mean(p, &PRESET_NAMES).map(str::to_string),
                            valid: &PRESET_NAMES,
                        },
                    ));
                }
                MaterialSpec::Preset(p.clone())
            }
            Some(toml::Value::Table(t)) => MaterialSpec::Custom(self.material_table(t)?),
            Some(v) => {
                return Err(self.wrong_type(
                    None,
                    "material",
                    v,
                    "a preset name string (steel, ptfe, brass) or a [material] table",
                ))
            }
        };

        const BEADS_EXPECTED: &str = "an integer number of beads in 1..=1000000";
        let beads = match table.get("beads") {
            None => {
                return Err(LoadError::new(
                    self.path,
                    LoadErrorKind::MissingKey {
                        key: "beads".into(),
                        expected:
                            "N, the number of chain beads without the striker (an integer >= 1)",
                    },
                ))
            }
            Some(toml::Value::Integer(n)) => match usize::try_from(*n) {
                Ok(n) if (1..=MAX_BEADS).contains(&n) => n,
                _ => return Err(self.not_physical(None, "beads", n.to_string(), BEADS_EXPECTED)),
            },
            Some(v) => return Err(self.wrong_type(None, "beads", v, BEADS_EXPECTED)),
        };

        let radius_mm = self.number(&table, None, "radius_mm", "a number (mm)")?;
        if let Some(r) = radius_mm {
            if !(r.is_finite() && r > 0.0) {
                return Err(self.not_physical(
                    None,
                    "radius_mm",
                    r.to_string(),
                    "a finite radius > 0 mm",
                ));
            }
        }

        let wall = match table.get("wall") {
            None => None,
            Some(toml::Value::Boolean(b)) => Some(*b),
            Some(v) => return Err(self.wrong_type(None, "wall", v, "true or false")),
        };

        let v = self.required_number(
            &table,
            None,
            "impact_velocity_m_s",
            "the striker's speed, a number (m/s)",
        )?;
        if !(v.is_finite() && v > 0.0) {
            return Err(self.not_physical(
                None,
                "impact_velocity_m_s",
                v.to_string(),
                "a finite speed > 0 m/s",
            ));
        }

        let traces = self
            .string(
                &table,
                None,
                "traces",
                "a path to the traces CSV, relative to the manifest",
            )?
            .map(PathBuf::from);

        Ok(Manifest {
            name,
            material,
            beads,
            radius_mm,
            wall,
            impact_velocity_m_s: v,
            traces,
        })
    }

    fn material_table(&self, t: &toml::Table) -> Result<Material, LoadError> {
        let sec = Some("material");
        self.check_keys(t, sec, MATERIAL_KEYS)?;
        let name = self
            .string(t, sec, "name", "a non-empty name string")?
            .unwrap_or(DEFAULT_CUSTOM_NAME)
            .to_string();
        let mass_g = self.required_number(
            t,
            sec,
            "mass_g",
            "the mass (g) of one bead of radius 2.38 mm, a number",
        )?;
        let young_gpa =
            self.required_number(t, sec, "young_gpa", "Young's modulus (GPa), a number")?;
        let poisson = self.required_number(
            t,
            sec,
            "poisson",
            "the Poisson ratio, a number in (-1, 0.5)",
        )?;
        let reference_radius_mm = self
            .number(t, sec, "reference_radius_mm", "a number (mm)")?
            .unwrap_or(PAPER_RADIUS_MM);
        let m = Material {
            name,
            mass_g,
            young_gpa,
            poisson,
            reference_radius_mm,
        };
        match m.validate() {
            Ok(()) => Ok(m),
            Err(MaterialError::NotPhysical {
                field,
                value,
                expected,
                ..
            }) => Err(self.not_physical(sec, field, value.to_string(), expected)),
            Err(e @ MaterialError::UnknownPreset { .. }) => Err(LoadError::new(
                self.path,
                LoadErrorKind::InvalidValue {
                    key: "material".into(),
                    value: e.to_string(),
                    expected: "a physical material",
                },
            )),
        }
    }
}
