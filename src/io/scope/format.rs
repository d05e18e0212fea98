//! The `[traces]` table: reading it into a [`ScopeFormat`] (with the loader's errors) and
//! writing it back.

use super::spec::{is_number_ref, toml_key, ColumnKey, ScopeFormat, TimeParam, TimeUnit};
use super::spec::{ROW_INDEX, TRACES_KEYS};
use crate::io::error::{quote, LoadError, LoadErrorKind};
use crate::io::suggest::did_you_mean;
use crate::io::table::Table;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

impl ScopeFormat {
    /// The `[traces]` table (with `file`) as TOML text; floats parse back to the same `f64`.
    pub fn to_toml_string(&self, file: Option<&Path>) -> String {
        let s = |v: &str| toml::Value::String(v.to_string()).to_string();
        let f = |v: f64| toml::Value::Float(v).to_string();
        let param = |p: &TimeParam| match p {
            TimeParam::Value(v) => f(*v),
            TimeParam::Column(c) => s(c),
        };
        let mut out = String::from("\n[traces]\n");
        if let Some(file) = file {
            out.push_str(&format!("file = {}\n", s(&file.to_string_lossy())));
        }
        if let Some(n) = self.skip_lines {
            out.push_str(&format!("skip_lines = {n}\n"));
        }
        if let Some(h) = self.header {
            out.push_str(&format!("header = {h}\n"));
        }
        if let Some(d) = self.delimiter {
            out.push_str(&format!("delimiter = {}\n", s(&d.to_string())));
        }
        if let Some(d) = self.decimal {
            out.push_str(&format!("decimal = {}\n", s(&d.to_string())));
        }
        match &self.time_column {
            Some(ColumnKey::Name(n)) => out.push_str(&format!("time_column = {}\n", s(n))),
            Some(ColumnKey::Number(n)) => out.push_str(&format!("time_column = {n}\n")),
            None => {}
        }
        if let Some(u) = self.time_unit {
            out.push_str(&format!("time_unit = {}\n", s(u.name())));
        }
        if let Some(p) = &self.time_start {
            out.push_str(&format!("time_start = {}\n", param(p)));
        }
        if let Some(p) = &self.time_increment {
            out.push_str(&format!("time_increment = {}\n", param(p)));
        }
        if let Some(o) = self.time_offset_us {
            out.push_str(&format!("time_offset_us = {}\n", f(o)));
        }
        if !self.columns.is_empty() {
            out.push_str("\n[traces.columns]\n");
            for (k, b) in &self.columns {
                out.push_str(&format!("{} = {b}\n", toml_key(k)));
            }
        }
        for (name, map) in [("n_per_v", &self.n_per_v), ("offset", &self.offset)] {
            if !map.is_empty() {
                out.push_str(&format!("\n[traces.{name}]\n"));
                for (k, v) in map {
                    out.push_str(&format!("{} = {}\n", toml_key(k), f(*v)));
                }
            }
        }
        out
    }
}

/// Reads the `[traces]` table: the file and, when the table says more than `file`, the format.
pub(in crate::io) fn traces_table(
    t: &Table,
    n_beads: usize,
) -> Result<(Option<PathBuf>, Option<ScopeFormat>), LoadError> {
    t.check_keys(TRACES_KEYS, &[])?;
    const FILE_EXPECTED: &str = "a path to the oscilloscope's CSV file, relative to the manifest";
    let file = t
        .string("file", FILE_EXPECTED)?
        .map(PathBuf::from)
        .ok_or_else(|| t.missing("file", FILE_EXPECTED))?;
    if t.entries().count() == 1 {
        return Ok((Some(file), None));
    }
    let mut f = ScopeFormat {
        skip_lines: t.count("skip_lines", "a number of lines, an integer >= 0")?,
        header: t.boolean("header", "true or false")?,
        delimiter: delimiter(t)?,
        ..ScopeFormat::default()
    };
    f.decimal = decimal(t, f.delimiter)?;
    f.time_column = time_column(t)?;
    f.time_unit = time_unit(t)?;
    time_base(t, &mut f)?;
    if let Some(c) = t.subtable("columns", "a [traces.columns] table: column = bead")? {
        f.columns = bead_columns(&c, t, n_beads)?;
    }
    calibrations(t, &mut f)?;
    if f.header == Some(false) {
        numbered_columns(t, &f)?;
    }
    Ok((Some(file), Some(f)))
}

/// `delimiter`.
fn delimiter(t: &Table) -> Result<Option<char>, LoadError> {
    const DELIMITER_EXPECTED: &str = "one of \",\", \";\", \"\\t\" (or \"tab\")";
    match t.get("delimiter") {
        None => Ok(None),
        Some(toml::Value::String(d)) => match d.as_str() {
            "," => Ok(Some(',')),
            ";" => Ok(Some(';')),
            "\t" | "tab" => Ok(Some('\t')),
            _ => Err(t.invalid_value("delimiter", quote(d), DELIMITER_EXPECTED)),
        },
        Some(v) => Err(t.wrong_type("delimiter", v, DELIMITER_EXPECTED)),
    }
}

/// `decimal` (a decimal comma needs a `delimiter` other than `,`).
fn decimal(t: &Table, delimiter: Option<char>) -> Result<Option<char>, LoadError> {
    let Some(d) = t.string("decimal", "\".\" or \",\"")? else {
        return Ok(None);
    };
    match d {
        "." => Ok(Some('.')),
        "," if delimiter != Some(',') => Ok(Some(',')),
        "," => Err(t.invalid_value(
            "decimal",
            quote(d),
            "\".\" with delimiter \",\" (a decimal comma needs delimiter \";\" or \"\\t\")",
        )),
        _ => Err(t.invalid_value("decimal", quote(d), "\".\" or \",\"")),
    }
}

/// `time_column`: a 1-based number (integer), or a string.
fn time_column(t: &Table) -> Result<Option<ColumnKey>, LoadError> {
    const COLUMN_EXPECTED: &str =
        "a header name, a 1-based column number, or \"index\" (the row's number)";
    match t.get("time_column") {
        None => Ok(None),
        Some(toml::Value::Integer(i)) => match usize::try_from(*i) {
            Ok(n) if n >= 1 => Ok(Some(ColumnKey::Number(n))),
            _ => Err(t.not_physical("time_column", i.to_string(), "a column number >= 1")),
        },
        Some(toml::Value::String(_)) => Ok(t
            .string("time_column", COLUMN_EXPECTED)?
            .map(|s| ColumnKey::Name(s.trim().to_string()))),
        Some(v) => Err(t.wrong_type("time_column", v, COLUMN_EXPECTED)),
    }
}

/// `time_unit`, with a "did you mean" for an unknown unit.
fn time_unit(t: &Table) -> Result<Option<TimeUnit>, LoadError> {
    let Some(u) = t.string("time_unit", "one of s, ms, us")? else {
        return Ok(None);
    };
    let unit = TimeUnit::parse(u).ok_or_else(|| {
        let hint = did_you_mean(u, TimeUnit::NAMES)
            .map(|s| format!(" (did you mean \"{s}\"?)"))
            .unwrap_or_default();
        t.invalid_value(
            "time_unit",
            format!("{}{hint}", quote(u)),
            "one of s, ms, us",
        )
    })?;
    Ok(Some(unit))
}

/// `time_start` or `time_increment`: a number, or the name of a column.
fn time_param(t: &Table, key: &str) -> Result<Option<TimeParam>, LoadError> {
    const PARAM_EXPECTED: &str = "a number (in time_unit) or the name of the column holding it";
    match t.get(key) {
        None => Ok(None),
        Some(toml::Value::Integer(i)) => Ok(Some(TimeParam::Value(*i as f64))),
        Some(toml::Value::Float(x)) => Ok(Some(TimeParam::Value(*x))),
        Some(toml::Value::String(_)) => Ok(t
            .string(key, PARAM_EXPECTED)?
            .map(|s| TimeParam::Column(s.trim().to_string()))),
        Some(v) => Err(t.wrong_type(key, v, PARAM_EXPECTED)),
    }
}

/// `time_start`, `time_increment`, `time_offset_us`, and what they need of each other and of
/// `time_column`.
fn time_base(t: &Table, f: &mut ScopeFormat) -> Result<(), LoadError> {
    f.time_start = time_param(t, "time_start")?;
    f.time_increment = time_param(t, "time_increment")?;
    if let Some(TimeParam::Value(x)) = f.time_start {
        if !x.is_finite() {
            return Err(t.not_physical("time_start", x.to_string(), "a finite time"));
        }
    }
    if let Some(TimeParam::Value(x)) = f.time_increment {
        if !(x.is_finite() && x > 0.0) {
            return Err(t.not_physical(
                "time_increment",
                x.to_string(),
                "a finite sample interval > 0",
            ));
        }
    }
    if f.time_start.is_some() && f.time_increment.is_none() {
        return Err(t.invalid_value(
            "time_start",
            "given".into(),
            "given with `time_increment` (time = time_start + k · time_increment)",
        ));
    }
    if f.time_column == Some(ColumnKey::Name(ROW_INDEX.into())) && f.time_increment.is_none() {
        return Err(t.invalid_value(
            "time_column",
            quote(ROW_INDEX),
            "\"index\" with `time_increment` (time = time_start + k · time_increment)",
        ));
    }
    f.time_offset_us = t.number("time_offset_us", "a number (µs)")?;
    if let Some(o) = f.time_offset_us {
        if !o.is_finite() {
            return Err(t.not_physical("time_offset_us", o.to_string(), "a finite time (µs)"));
        }
    }
    Ok(())
}

/// `[traces.columns]` (`c`, in the `[traces]` table `t`): column → bead, each bead in 1..=N
/// and mapped once, at least one entry.
fn bead_columns(
    c: &Table,
    t: &Table,
    n_beads: usize,
) -> Result<BTreeMap<String, usize>, LoadError> {
    const BEAD_EXPECTED: &str = "a sensor bead, an integer in 1..=N";
    let mut columns = BTreeMap::new();
    let mut first: BTreeMap<usize, String> = BTreeMap::new();
    for (key, value) in c.entries() {
        let toml::Value::Integer(i) = value else {
            return Err(c.wrong_type(key, value, BEAD_EXPECTED));
        };
        let bead = match usize::try_from(*i) {
            Ok(b) if (1..=n_beads).contains(&b) => b,
            _ => {
                return Err(c.error(
                    key,
                    LoadErrorKind::BeadOutOfRange {
                        key: c.qualified(key),
                        bead: *i,
                        n_beads,
                    },
                ))
            }
        };
        if let Some(prev) = first.get(&bead) {
            return Err(c.error(
                key,
                LoadErrorKind::BeadMappedTwice {
                    key: c.qualified(key),
                    first: prev.clone(),
                    bead,
                },
            ));
        }
        first.insert(bead, c.qualified(key));
        columns.insert(key.trim().to_string(), bead);
    }
    if columns.is_empty() {
        return Err(c.header_error(LoadErrorKind::InvalidValue {
            key: t.qualified("columns"),
            value: "{}".into(),
            expected: "at least one column = bead",
        }));
    }
    Ok(columns)
}

/// `[traces.n_per_v]` and `[traces.offset]`: column → number, for mapped columns only (when
/// `[traces.columns]` maps any).
fn calibrations(t: &Table, f: &mut ScopeFormat) -> Result<(), LoadError> {
    for (name, positive, expected) in [
        (
            "n_per_v",
            true,
            "a finite calibration > 0 (N per unit of the file)",
        ),
        ("offset", false, "a finite offset (in the file's unit)"),
    ] {
        let Some(c) = t.subtable(name, "a table: column = number")? else {
            continue;
        };
        for (key, value) in c.entries() {
            let x = match value {
                toml::Value::Float(x) => *x,
                toml::Value::Integer(i) => *i as f64,
                v => return Err(c.wrong_type(key, v, "a number")),
            };
            if !(x.is_finite() && (!positive || x > 0.0)) {
                return Err(c.not_physical(key, x.to_string(), expected));
            }
            let column = key.trim().to_string();
            if !f.columns.is_empty() && !f.columns.contains_key(&column) {
                let mapped: Vec<String> = f.columns.keys().cloned().collect();
                let refs: Vec<&str> = mapped.iter().map(String::as_str).collect();
                let suggestion = did_you_mean(&column, &refs).map(str::to_string);
                return Err(c.error(
                    key,
                    LoadErrorKind::UnmappedColumn {
                        key: c.qualified(key),
                        column,
                        mapped,
                        suggestion,
                    },
                ));
            }
            let map = if positive {
                &mut f.n_per_v
            } else {
                &mut f.offset
            };
            map.insert(column, x);
        }
    }
    Ok(())
}

/// Without a header row (`header = false`), every column the table names is a number.
fn numbered_columns(t: &Table, f: &ScopeFormat) -> Result<(), LoadError> {
    const NUMBERED: &str = "a 1-based column number: the file has no header row (header = false)";
    if f.columns.is_empty() {
        return Err(t.missing(
            "columns",
            "a [traces.columns] table of column numbers (header = false)",
        ));
    }
    if let (Some(k), Some(c)) = (
        f.columns.keys().find(|k| !is_number_ref(k)),
        t.subtable("columns", "a table")?,
    ) {
        return Err(c.invalid_value(k, quote(k), NUMBERED));
    }
    if let Some(ColumnKey::Name(n)) = &f.time_column {
        if n != ROW_INDEX && !is_number_ref(n) {
            return Err(t.invalid_value("time_column", quote(n), NUMBERED));
        }
    }
    for (key, p) in [
        ("time_start", &f.time_start),
        ("time_increment", &f.time_increment),
    ] {
        if let Some(TimeParam::Column(c)) = p {
            if !is_number_ref(c) {
                return Err(t.invalid_value(key, quote(c), NUMBERED));
            }
        }
    }
    Ok(())
}
