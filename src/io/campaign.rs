//! A campaign: many shots sharing one set-up, stated once.
//!
//! A campaign file is a TOML file with a `[defaults]` table — any manifest key or table
//! (`docs/manifest.md`): material, beads, wall, pattern, `[sensors]`, a `[traces]` scope mapping
//! without its `file`, priors … — and `shots = "shots.csv"`, a table with a header and one row
//! per shot. Its columns are `name` (required), `traces` (the recording, relative to the
//! campaign file; in a `[traces]` table's `file` when the defaults have one) and any of
//! [`SHOT_COLUMNS`], which override the default for that shot; an empty cell keeps the default.
//! Each shot is the manifest `[defaults]` + its row, loaded as a manifest found at the campaign
//! file (so every path is relative to it), and named `campaign.toml#NAME` ([`shot_path`]).
//!
//! Errors name the campaign file or the shots table with the line and column of what is wrong:
//! a header column that is not a manifest key (with a "did you mean") or a table without `name`
//! stops the whole campaign; a bad cell, a duplicate shot name or a missing recording is an
//! error of that shot only, and the other shots still load.

use super::error::{LoadError, LoadErrorKind};
use super::experiment::Experiment;
use super::fields::line_at;
use super::files::read_file;
use super::manifest::Manifest;
use super::suggest::did_you_mean;
use super::table::{Document, Table};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Keys allowed at the top level of a campaign file.
pub const CAMPAIGN_KEYS: &[&str] = &["name", "shots", "defaults"];

/// The columns a shots table may have: `name`, `traces` and the manifest's scalar keys.
pub const SHOT_COLUMNS: &[&str] = &[
    "name",
    "traces",
    "material",
    "beads",
    "radius_mm",
    "wall",
    "impact_velocity_m_s",
    "impact_velocity_sd_m_s",
    "precompression_n",
    "tilt_deg",
];

/// Experiments as the loader gives them: each named by its path (`campaign.toml#NAME` for a
/// shot), loaded or not.
pub type Loaded = Vec<(PathBuf, Result<Experiment, LoadError>)>;

pub use super::files::{shot_path, split_shot_path, SHOT_SEPARATOR};

/// Whether manifest-like text is a campaign file: TOML with a top-level `shots` key or a
/// `[defaults]` table (no manifest has either).
pub fn is_campaign_text(text: &str) -> bool {
    (text.contains("shots") || text.contains("defaults"))
        && text
            .parse::<toml::Table>()
            .is_ok_and(|t| t.contains_key("shots") || t.contains_key("defaults"))
}

/// One row of a shots table, before it is loaded.
struct Shot {
    /// The `name` cell.
    name: String,
    /// 1-based line of the row in the shots table.
    line: usize,
    /// The row's non-empty cells: (column index, column, value).
    cells: Vec<(usize, &'static str, toml::Value)>,
    /// Why the row cannot be loaded (a bad cell, a duplicate name).
    error: Option<LoadError>,
}

/// A parsed campaign: its file, its defaults and its shots.
pub struct Campaign {
    /// The campaign file.
    pub path: PathBuf,
    /// The campaign's text (for positions in messages).
    text: String,
    /// The shots table's path (resolved against the campaign's folder).
    pub shots_path: PathBuf,
    /// The `[defaults]` table.
    defaults: toml::Table,
    /// The rows.
    shots: Vec<Shot>,
}

impl Campaign {
    /// Reads the campaign file at `path` (already read as `text`) and its shots table.
    pub fn parse(text: &str, path: &Path) -> Result<Campaign, LoadError> {
        let parsed: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            let (line, column) = e
                .span()
                .map(|s| super::table::line_col(text, s.start))
                .unzip();
            LoadError::new(
                path,
                LoadErrorKind::Toml {
                    line,
                    column,
                    message: e.message().to_string(),
                },
            )
            .at(line, column)
        })?;
        let doc = Document { text, path };
        let top = Table::top(doc, &parsed);
        top.check_keys(CAMPAIGN_KEYS, &[])?;
        const SHOTS: &str = "the shots table, a CSV path relative to the campaign file";
        let shots = top
            .string("shots", SHOTS)?
            .ok_or_else(|| top.missing("shots", SHOTS))?;
        top.string("name", "the campaign's name, a non-empty string")?;
        let defaults = top
            .subtable("defaults", "a [defaults] table of manifest keys")?
            .map(|_| match parsed.get("defaults") {
                Some(toml::Value::Table(t)) => t.clone(),
                _ => toml::Table::new(),
            })
            .unwrap_or_default();
        if let Some(toml::Value::String(_)) = defaults.get("name") {
            let d = top.nested("defaults", &defaults);
            return Err(d.invalid_value(
                "name",
                "a name shared by every shot".into(),
                "each shot's name in the shots table's `name` column",
            ));
        }
        let shots_path = dir_of(path).join(shots);
        let bytes = read_file(&shots_path)?;
        let rows = read_shots(&bytes, &shots_path)?;
        Ok(Campaign {
            path: path.to_path_buf(),
            text: text.to_string(),
            shots_path,
            defaults,
            shots: rows,
        })
    }

    /// The shots' names, in the table's order.
    pub fn names(&self) -> Vec<&str> {
        self.shots.iter().map(|s| s.name.as_str()).collect()
    }

    /// Loads every shot (in parallel), in the table's order: `(campaign.toml#NAME, result)`;
    /// an error in the campaign file that every shot meets is one entry, `(campaign.toml, error)`.
    pub fn load_all(mut self) -> Loaded {
        let shots = std::mem::take(&mut self.shots);
        let mut loaded: Vec<_> = shots
            .into_par_iter()
            .map(|s| (shot_path(&self.path, &s.name), self.load_shot(s)))
            .collect();
        let message = |r: &Result<Experiment, LoadError>| match r {
            Err(e) if e.path == self.path => Some(e.to_string()),
            _ => None,
        };
        let first = loaded.first().and_then(|(_, r)| message(r));
        if first.is_some() && loaded.iter().all(|(_, r)| message(r) == first) {
            loaded.truncate(1);
            loaded[0].0 = self.path.clone();
        }
        loaded
    }

    /// Loads the shot called `name`.
    pub fn load_named(mut self, name: &str) -> Result<Experiment, LoadError> {
        match self.shots.iter().position(|s| s.name == name) {
            Some(i) => {
                let s = self.shots.swap_remove(i);
                self.load_shot(s)
            }
            None => {
                let names = self.names();
                Err(LoadError::new(
                    &self.path,
                    LoadErrorKind::NoSuchShot {
                        name: name.to_string(),
                        suggestion: did_you_mean(name, &names).map(str::to_string),
                        shots: names.iter().map(|n| n.to_string()).collect(),
                    },
                ))
            }
        }
    }

    /// The manifest of one shot: `[defaults]` with the row's cells set.
    fn shot_table(&self, shot: &Shot) -> toml::Table {
        let mut t = self.defaults.clone();
        t.insert("name".into(), toml::Value::String(shot.name.clone()));
        for (_, column, value) in &shot.cells {
            match (*column, t.get_mut("traces")) {
                ("traces", Some(toml::Value::Table(traces))) => {
                    traces.insert("file".into(), value.clone());
                }
                _ => {
                    t.insert(column.to_string(), value.clone());
                }
            }
        }
        t
    }

    fn load_shot(&self, mut shot: Shot) -> Result<Experiment, LoadError> {
        if let Some(e) = shot.error.take() {
            return Err(e);
        }
        let shot = &shot;
        let text = toml::to_string(&self.shot_table(shot)).map_err(|e| {
            LoadError::new(
                &self.shots_path,
                LoadErrorKind::InvalidValue {
                    key: "defaults".into(),
                    value: e.to_string(),
                    expected: "manifest keys and tables",
                },
            )
            .at_line(Some(shot.line))
        })?;
        let manifest = Manifest::from_toml_str(&text, &self.path)
            .map_err(|e| self.relocate(e, shot, Some(&text)))?;
        let mut exp = Experiment::from_manifest(manifest, &self.path)
            .map_err(|e| self.relocate(e, shot, None))?;
        exp.name = shot.name.clone();
        exp.manifest_path = shot_path(&self.path, &shot.name);
        Ok(exp)
    }

    /// An error found in a shot's manifest, moved to where its cause is written: the row's
    /// cell for a key the row sets, the `[defaults]` key in the campaign file otherwise, the
    /// row's line when it has no position.
    fn relocate(&self, e: LoadError, shot: &Shot, text: Option<&str>) -> LoadError {
        if e.path != self.path {
            return e; // about the recording itself
        }
        let cell = |key: &str| {
            shot.cells
                .iter()
                .find(|(_, c, _)| *c == key)
                .map(|(i, c, _)| (*i + 1, *c))
        };
        let (section, key) = match (e.line, text) {
            (Some(line), Some(text)) => key_at_line(text, line),
            _ => (None, None),
        };
        let in_defaults = |key: &str| {
            let doc = Document {
                text: &self.text,
                path: &self.path,
            };
            let section = match &section {
                Some(s) => format!("defaults.{s}"),
                None => "defaults".to_string(),
            };
            doc.locate(Some(&section), key)
        };
        let place = match (&e.kind, &key) {
            (LoadErrorKind::TracesNotFound { .. }, _) => Err(cell("traces")),
            (_, None) => Err(None),
            (_, Some(k)) => match (&section, cell(k)) {
                (None, Some(c)) => Err(Some(c)),
                _ => in_defaults(k).ok_or(None),
            },
        };
        let kind = e.into_details().kind;
        match place {
            Ok((line, col)) => LoadError::new(&self.path, kind).at(Some(line), Some(col)),
            Err(column) => {
                let out =
                    LoadError::new(&self.shots_path, kind).at(Some(shot.line), column.map(|c| c.0));
                match column {
                    Some((_, name)) => out.in_column(name),
                    None => out,
                }
            }
        }
    }
}

/// The section and key written on 1-based `line` of TOML `text`: `(section, key)` for a
/// `key = value` line, `(None, header)` for a `[header]` line.
fn key_at_line(text: &str, line: usize) -> (Option<String>, Option<String>) {
    let mut section = None;
    for (i, raw) in text.lines().enumerate().take(line) {
        let t = raw.trim();
        if let Some(rest) = t.strip_prefix('[') {
            let name = rest
                .trim_matches(|c| c == '[' || c == ']')
                .trim()
                .to_string();
            if i + 1 == line {
                return (None, Some(name));
            }
            section = Some(name);
        } else if i + 1 == line {
            let key = t
                .split_once('=')
                .map(|(k, _)| k.trim().trim_matches('"').trim_matches('\'').to_string());
            return (section, key);
        }
    }
    (section, None)
}

fn dir_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// What a column's cells hold.
fn expected_of(column: &str) -> &'static str {
    match column {
        "name" => "the shot's name, a non-empty string",
        "traces" => "the recording, a path relative to the campaign file",
        "material" => "a material preset or a [defaults.materials.NAME] name",
        "beads" => "the number of beads, an integer",
        "wall" => "true or false",
        "impact_velocity_m_s" => "the impact velocity in m/s, a number",
        "impact_velocity_sd_m_s" => "the impact velocity's sd in m/s, a number",
        "radius_mm" => "the bead radius in mm, a number",
        "precompression_n" => "the static force in N, a number",
        _ => "the guide's tilt in degrees, a number",
    }
}

/// A cell's value as the manifest key of its column takes it.
fn cell_value(column: &'static str, cell: &str) -> Result<toml::Value, LoadErrorKind> {
    let expected = expected_of(column);
    let quoted = || super::error::quote(cell);
    match column {
        "name" | "traces" | "material" => Ok(toml::Value::String(cell.to_string())),
        "beads" => {
            cell.parse::<i64>()
                .map(toml::Value::Integer)
                .map_err(|_| LoadErrorKind::NotANumber {
                    cell: quoted(),
                    expected,
                })
        }
        "wall" => match cell {
            "true" => Ok(toml::Value::Boolean(true)),
            "false" => Ok(toml::Value::Boolean(false)),
            _ => Err(LoadErrorKind::InvalidValue {
                key: "wall".into(),
                value: quoted(),
                expected,
            }),
        },
        _ => match cell.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(toml::Value::Float(x)),
            Ok(_) => Err(LoadErrorKind::NonFinite {
                cell: quoted(),
                expected,
            }),
            Err(_) => Err(LoadErrorKind::NotANumber {
                cell: quoted(),
                expected,
            }),
        },
    }
}

/// Reads a shots table: its header (every column one of [`SHOT_COLUMNS`], `name` among them)
/// and its rows.
fn read_shots(bytes: &[u8], path: &Path) -> Result<Vec<Shot>, LoadError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(bytes);
    let syntax = |e: csv::Error| {
        let line = e.position().map(|p| line_at(bytes, p.byte() as usize));
        LoadError::new(
            path,
            LoadErrorKind::CsvSyntax {
                message: e.to_string(),
            },
        )
        .at_line(line)
    };
    let mut records = reader.records();
    let header = match records.next() {
        Some(r) => r.map_err(syntax)?,
        None => return Err(LoadError::new(path, LoadErrorKind::NoShots)),
    };
    let header_line = header
        .position()
        .map_or(1, |p| line_at(bytes, p.byte() as usize));
    let columns = header_columns(&header, header_line, path)?;
    let Some(name_col) = columns.iter().position(|c| *c == "name") else {
        return Err(LoadError::new(path, LoadErrorKind::NoNameColumn).at_line(Some(header_line)));
    };
    let mut shots = Vec::new();
    let mut seen: HashMap<String, usize> = HashMap::new();
    for record in records {
        let record = record.map_err(syntax)?;
        let line = record
            .position()
            .map_or(0, |p| line_at(bytes, p.byte() as usize));
        if record.iter().all(str::is_empty) {
            continue;
        }
        shots.push(shot_of(&record, line, &columns, name_col, path, &mut seen));
    }
    if shots.is_empty() {
        return Err(LoadError::new(path, LoadErrorKind::NoShots));
    }
    Ok(shots)
}

/// The columns a shots table's header names (each one of [`SHOT_COLUMNS`], none twice).
fn header_columns(
    header: &csv::StringRecord,
    header_line: usize,
    path: &Path,
) -> Result<Vec<&'static str>, LoadError> {
    let mut columns: Vec<&'static str> = Vec::new();
    for (i, field) in header.iter().enumerate() {
        let Some(&c) = SHOT_COLUMNS.iter().find(|c| **c == field) else {
            return Err(LoadError::new(
                path,
                LoadErrorKind::UnknownColumn {
                    column: field.to_string(),
                    suggestion: did_you_mean(field, SHOT_COLUMNS).map(str::to_string),
                    expected: SHOT_COLUMNS,
                },
            )
            .at(Some(header_line), Some(i + 1)));
        };
        if let Some(first) = columns.iter().position(|x| *x == c) {
            return Err(LoadError::new(
                path,
                LoadErrorKind::DuplicateColumn {
                    name: field.to_string(),
                    first: first + 1,
                },
            )
            .at(Some(header_line), Some(i + 1)));
        }
        columns.push(c);
    }
    Ok(columns)
}

/// One row of a shots table at `line`: its name and cells, or the first thing wrong with it
/// (a row of the wrong length, a bad cell, no name, a name `seen` before).
fn shot_of(
    record: &csv::StringRecord,
    line: usize,
    columns: &[&'static str],
    name_col: usize,
    path: &Path,
    seen: &mut HashMap<String, usize>,
) -> Shot {
    let mut shot = Shot {
        name: record.get(name_col).unwrap_or("").to_string(),
        line,
        cells: Vec::new(),
        error: None,
    };
    if record.len() != columns.len() {
        shot.error = Some(
            LoadError::new(
                path,
                LoadErrorKind::RowLength {
                    found: record.len(),
                    expected: columns.len(),
                },
            )
            .at_line(Some(line)),
        );
    }
    for (i, (cell, column)) in record.iter().zip(columns).enumerate() {
        if cell.is_empty() || *column == "name" {
            continue;
        }
        match cell_value(column, cell) {
            Ok(v) => shot.cells.push((i, column, v)),
            Err(kind) if shot.error.is_none() => {
                shot.error = Some(
                    LoadError::new(path, kind)
                        .at(Some(line), Some(i + 1))
                        .in_column(*column),
                );
            }
            Err(_) => {}
        }
    }
    if shot.name.is_empty() {
        shot.name = format!("line-{line}");
        shot.error = Some(
            LoadError::new(
                path,
                LoadErrorKind::InvalidValue {
                    key: "name".into(),
                    value: "\"\"".into(),
                    expected: expected_of("name"),
                },
            )
            .at(Some(line), Some(name_col + 1))
            .in_column("name"),
        );
    } else if let Some(&first_line) = seen.get(&shot.name) {
        shot.error = Some(
            LoadError::new(
                path,
                LoadErrorKind::DuplicateShot {
                    name: shot.name.clone(),
                    first_line,
                },
            )
            .at(Some(line), Some(name_col + 1))
            .in_column("name"),
        );
    } else {
        seen.insert(shot.name.clone(), line);
    }
    shot
}

/// Loads a campaign file whole: one entry per shot (see [`Campaign::load_all`]), or the one
/// error that stops the campaign (its file, its shots table's header).
pub fn load_campaign(path: &Path) -> Result<Loaded, LoadError> {
    let bytes = read_file(path)?;
    let text = String::from_utf8_lossy(&bytes);
    Ok(Campaign::parse(&text, path)?.load_all())
}

/// The manifest keys a written campaign sets per shot (the rest are its `[defaults]`).
const WRITTEN_COLUMNS: &[&str] = &[
    "name",
    "traces",
    "impact_velocity_m_s",
    "impact_velocity_sd_m_s",
];

/// Writes a campaign file at `path` named `name`, with its shots table at `<stem>.shots.csv`
/// beside it, for `shots` (experiments whose traces are already written at their
/// `traces_path`): the `[defaults]` are the first shot's manifest without the keys of
/// `name,traces,impact_velocity_m_s,impact_velocity_sd_m_s`, which each row gives. Loading
/// `path` gives back every shot exactly. Every shot must share those defaults (an error
/// otherwise). Returns the shots table's path.
pub fn write_campaign(path: &Path, name: &str, shots: &[Experiment]) -> Result<PathBuf, LoadError> {
    let invalid = |value: String| {
        LoadError::new(
            path,
            LoadErrorKind::InvalidValue {
                key: "defaults".into(),
                value,
                expected: "shots that differ only in name, traces and impact velocity",
            },
        )
    };
    let defaults_of = |e: &Experiment| -> Result<toml::Table, LoadError> {
        let text = e.to_manifest_at(path).to_toml_string();
        let mut t: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| invalid(e.to_string()))?;
        for k in WRITTEN_COLUMNS {
            t.remove(*k);
        }
        Ok(t)
    };
    let first = shots
        .first()
        .ok_or_else(|| LoadError::new(path, LoadErrorKind::NoShots))?;
    let defaults = defaults_of(first)?;
    let with_sd = first.impact_velocity_sd_m_s.is_some();
    let stem = path
        .file_stem()
        .map_or_else(|| "campaign".into(), |s| s.to_string_lossy().into_owned());
    let shots_name = format!("{stem}.shots.csv");
    let dir = dir_of(path);
    let mut csv = String::from("name,traces,impact_velocity_m_s");
    if with_sd {
        csv.push_str(",impact_velocity_sd_m_s");
    }
    csv.push('\n');
    for e in shots {
        if defaults_of(e)? != defaults || e.impact_velocity_sd_m_s.is_some() != with_sd {
            return Err(invalid(format!("shot \"{}\" has another set-up", e.name)));
        }
        let traces = e.traces_path.as_ref().map(|t| {
            t.strip_prefix(dir)
                .map_or_else(|_| t.clone(), Path::to_path_buf)
        });
        let traces = traces
            .map(|t| t.to_string_lossy().into_owned())
            .unwrap_or_default();
        if [&e.name, &traces]
            .iter()
            .any(|s| s.contains([',', '"', '\n', '\r']))
        {
            return Err(invalid(format!(
                "shot \"{}\": a name or path with , or \"",
                e.name
            )));
        }
        csv.push_str(&format!(
            "{},{},{}",
            e.name, traces, e.chain.impact_velocity_m_s
        ));
        if let Some(sd) = e.impact_velocity_sd_m_s {
            csv.push_str(&format!(",{sd}"));
        }
        csv.push('\n');
    }
    let mut top = toml::Table::new();
    top.insert("name".into(), toml::Value::String(name.to_string()));
    top.insert("shots".into(), toml::Value::String(shots_name.clone()));
    top.insert("defaults".into(), toml::Value::Table(defaults));
    let text = toml::to_string(&top).map_err(|e| invalid(e.to_string()))?;
    let shots_path = dir.join(&shots_name);
    let write = |p: &Path, bytes: &str| {
        super::files::write_atomic(p, bytes).map_err(|e| LoadError::new(p, LoadErrorKind::Write(e)))
    };
    write(&shots_path, &csv)?;
    write(path, &text)?;
    Ok(shots_path)
}
