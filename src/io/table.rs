//! Reading the tables of a TOML file with the loader's errors.
//!
//! A [`Table`] is one table of a parsed document (the top level, `[material]`, or any nested
//! table such as `[sensors.bead_9]`) with the reads a manifest needs: [`Table::check_keys`]
//! (unknown keys are errors with a "did you mean"), typed values ([`Table::number`],
//! [`Table::string`], [`Table::boolean`], …) whose errors name the key with its section
//! (`material.poisson`) and point at its line, and [`Table::nested`] for a nested table. A new
//! manifest table is a list of its allowed keys and a function reading them from a `Table`.

use super::error::{quote, LoadError, LoadErrorKind};
use super::suggest::did_you_mean;
use std::path::Path;

/// Name of a TOML value's type, for messages.
pub(super) fn type_name(v: &toml::Value) -> &'static str {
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
pub(super) fn show(v: &toml::Value) -> String {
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
pub(super) fn line_col(text: &str, offset: usize) -> (usize, usize) {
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

/// A TOML document: its text (for positions in messages) and its file (the messages' start).
#[derive(Clone, Copy)]
pub(super) struct Document<'a> {
    pub text: &'a str,
    pub path: &'a Path,
}

impl Document<'_> {
    /// Best-effort position of `key` in the text: the first line `key = ...` in the given
    /// section (`None` = top level), or `section.key = ...` at the top level, or the header of
    /// the table `[key]` (top level) or `[section.key]`. `None` when not found (e.g. unusual quoting).
    pub fn locate(&self, section: Option<&str>, key: &str) -> Option<(usize, usize)> {
        let mut current: Option<String> = None;
        let dotted = section.map(|s| format!("{s}.{key}"));
        for (i, raw) in self.text.lines().enumerate() {
            let trimmed = raw.trim_start();
            let indent = raw.chars().count() - trimmed.chars().count();
            if let Some(rest) = trimmed.strip_prefix('[') {
                let name = rest.split(']').next().unwrap_or("").trim().to_string();
                if (section.is_none() && name == key) || dotted.as_deref() == Some(name.as_str()) {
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
}

/// One table of a [`Document`]: where it is (`None`: the top level) and what it holds.
#[derive(Clone)]
pub(super) struct Table<'a> {
    doc: Document<'a>,
    table: &'a toml::Table,
    section: Option<String>,
}

impl<'a> Table<'a> {
    /// The top level of `doc`, parsed as `table`.
    pub fn top(doc: Document<'a>, table: &'a toml::Table) -> Self {
        Table {
            doc,
            table,
            section: None,
        }
    }

    /// The table `t`, found at `key` in this one (`[key]`, or `[section.key]` when nested).
    pub fn nested(&self, key: &str, t: &'a toml::Table) -> Self {
        Table {
            doc: self.doc,
            table: t,
            section: Some(self.qualified(key)),
        }
    }

    /// The value at `key`.
    pub fn get(&self, key: &str) -> Option<&'a toml::Value> {
        self.table.get(key)
    }

    /// `key` with this table's section: `material.poisson`.
    pub fn qualified(&self, key: &str) -> String {
        match &self.section {
            Some(s) => format!("{s}.{key}"),
            None => key.to_string(),
        }
    }

    /// An error about the file as a whole (no position).
    pub fn whole(&self, kind: LoadErrorKind) -> LoadError {
        LoadError::new(self.doc.path, kind)
    }

    /// An error about `key`, at its position in the text when it can be found.
    pub fn error(&self, key: &str, kind: LoadErrorKind) -> LoadError {
        let (line, col) = self.doc.locate(self.section.as_deref(), key).unzip();
        LoadError::new(self.doc.path, kind).at(line, col)
    }

    /// `key` = `v` is not of the `expected` type.
    pub fn wrong_type(&self, key: &str, v: &toml::Value, expected: &'static str) -> LoadError {
        self.error(
            key,
            LoadErrorKind::WrongType {
                key: self.qualified(key),
                value: show(v),
                expected,
                found: type_name(v),
            },
        )
    }

    /// `key` = `value` is outside its physical range.
    pub fn not_physical(&self, key: &str, value: String, expected: &'static str) -> LoadError {
        self.error(
            key,
            LoadErrorKind::NotPhysical {
                key: self.qualified(key),
                value,
                expected,
            },
        )
    }

    /// `key` = `value` is not one of the values `expected` describes.
    pub fn invalid_value(&self, key: &str, value: String, expected: &'static str) -> LoadError {
        self.error(
            key,
            LoadErrorKind::InvalidValue {
                key: self.qualified(key),
                value,
                expected,
            },
        )
    }

    /// `key` is absent (pointing at this table's header, if it has one).
    pub fn missing(&self, key: &str, expected: &'static str) -> LoadError {
        self.header_error(LoadErrorKind::MissingKey {
            key: self.qualified(key),
            expected,
        })
    }

    /// Every key must be one of `allowed`; the first that is not is an error with the closest
    /// allowed key as a suggestion. At the top level, one of `material_keys` gets the hint that
    /// it belongs in a `[material]` table.
    pub fn check_keys(
        &self,
        allowed: &'static [&'static str],
        material_keys: &[&str],
    ) -> Result<(), LoadError> {
        for key in self.table.keys() {
            if allowed.contains(&key.as_str()) {
                continue;
            }
            let material_key = self.section.is_none() && material_keys.contains(&key.as_str());
            return Err(self.unknown_key(key, allowed, allowed, material_key));
        }
        Ok(())
    }

    /// `key` is not allowed here: an error suggesting the closest of `candidates` and listing
    /// `expected`.
    pub fn unknown_key(
        &self,
        key: &str,
        candidates: &[&str],
        expected: &'static [&'static str],
        material_key: bool,
    ) -> LoadError {
        let suggestion = did_you_mean(key, candidates).map(str::to_string);
        self.error(
            key,
            LoadErrorKind::UnknownKey {
                key: key.to_string(),
                section: self.section.clone(),
                suggestion,
                expected,
                material_key,
            },
        )
    }

    /// The keys and values of this table (in the key order of the parsed table).
    pub fn entries(&self) -> impl Iterator<Item = (&'a String, &'a toml::Value)> {
        self.table.iter()
    }

    /// An error about this table as a whole, at its `[section]` header when it can be found.
    pub fn header_error(&self, kind: LoadErrorKind) -> LoadError {
        let e = LoadError::new(self.doc.path, kind);
        match self
            .section
            .as_deref()
            .and_then(|s| self.doc.locate(None, s))
        {
            Some((line, col)) => e.at(Some(line), Some(col)),
            None => e,
        }
    }

    /// An optional integer ≥ 0.
    pub fn count(&self, key: &str, expected: &'static str) -> Result<Option<usize>, LoadError> {
        match self.get(key) {
            None => Ok(None),
            Some(toml::Value::Integer(i)) => usize::try_from(*i)
                .map(Some)
                .map_err(|_| self.not_physical(key, i.to_string(), expected)),
            Some(v) => Err(self.wrong_type(key, v, expected)),
        }
    }

    /// An optional sub-table at `key` (`[section.key]`).
    pub fn subtable(&self, key: &str, expected: &'static str) -> Result<Option<Self>, LoadError> {
        match self.get(key) {
            None => Ok(None),
            Some(toml::Value::Table(t)) => Ok(Some(self.nested(key, t))),
            Some(v) => Err(self.wrong_type(key, v, expected)),
        }
    }

    /// An optional number (an integer is taken as a float).
    pub fn number(&self, key: &str, expected: &'static str) -> Result<Option<f64>, LoadError> {
        match self.get(key) {
            None => Ok(None),
            Some(toml::Value::Float(x)) => Ok(Some(*x)),
            Some(toml::Value::Integer(i)) => Ok(Some(*i as f64)),
            Some(v) => Err(self.wrong_type(key, v, expected)),
        }
    }

    /// A required number.
    pub fn required_number(&self, key: &str, expected: &'static str) -> Result<f64, LoadError> {
        self.number(key, expected)?
            .ok_or_else(|| self.missing(key, expected))
    }

    /// An optional non-empty string.
    pub fn string(&self, key: &str, expected: &'static str) -> Result<Option<&'a str>, LoadError> {
        match self.get(key) {
            None => Ok(None),
            Some(toml::Value::String(s)) if s.trim().is_empty() => {
                Err(self.invalid_value(key, quote(s), expected))
            }
            Some(toml::Value::String(s)) => Ok(Some(s.as_str())),
            Some(v) => Err(self.wrong_type(key, v, expected)),
        }
    }

    /// An optional boolean.
    pub fn boolean(&self, key: &str, expected: &'static str) -> Result<Option<bool>, LoadError> {
        match self.get(key) {
            None => Ok(None),
            Some(toml::Value::Boolean(b)) => Ok(Some(*b)),
            Some(v) => Err(self.wrong_type(key, v, expected)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A nested table, as the next manifest tables (`[sensors.bead_9]`) will be: unknown keys
    /// get a suggestion and a position, values their qualified name.
    #[test]
    fn nested_tables() {
        let text = "[sensors]\ngain_sd = 0.01\n\n[sensors.bead_9]\ngainn = 1.02\n";
        let path = Path::new("m.toml");
        let parsed: toml::Table = text.parse().unwrap();
        let top = Table::top(Document { text, path }, &parsed);
        let Some(toml::Value::Table(s)) = top.get("sensors") else {
            panic!("no [sensors]")
        };
        let sensors = top.nested("sensors", s);
        assert_eq!(sensors.number("gain_sd", "a number").unwrap(), Some(0.01));
        let Some(toml::Value::Table(b)) = sensors.get("bead_9") else {
            panic!("no [sensors.bead_9]")
        };
        let bead = sensors.nested("bead_9", b);
        let e = bead.check_keys(&["gain", "gain_sd"], &[]).unwrap_err();
        assert_eq!(e.line, Some(5));
        let m = e.to_string();
        assert!(
            m.contains("[sensors.bead_9]") && m.contains("`gain`"),
            "{m}"
        );
        let e = bead.required_number("gain", "a number").unwrap_err();
        assert!(e.to_string().contains("sensors.bead_9.gain"), "{e}");
        assert_eq!(e.line, Some(4));
    }
}
