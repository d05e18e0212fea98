//! Oscilloscope files as they come: the manifest's `[traces]` table.
//!
//! Instead of `traces = "file.csv"` (granfit's own layout, [`super::traces`]), a manifest may
//! describe the file a scope wrote, and the loader turns it into the same [`Traces`]: time in
//! µs, forces in N, one column per sensor bead in the file's column order, times strictly
//! increasing.
//!
//! ```toml
//! [traces]
//! file = "scope.csv"        # required; relative to the manifest's folder
//! skip_lines = 0            # lines before the header row; default: found (see below)
//! header = true             # whether there is a header row; default true (false: columns
//!                           #   are named by 1-based numbers only)
//! delimiter = ","           # "," | ";" | "\t" (or "tab"); default: detected among them
//! decimal = "."             # "." | ","; default "." ("," needs a delimiter other than ",")
//! time_column = "TIME"      # header name, or 1-based number (integer or string), or "index"
//!                           #   (the row's number 0, 1, 2, … among the data rows); default:
//!                           #   the first column
//! time_unit = "s"           # s | ms | us (µs also accepted); default us
//! time_start = -1.0e-4      # with time_increment: time = time_start + k · time_increment,
//! time_increment = 2.0e-7   #   k the time column's value (Rigol's `Sequence`) or the row's
//!                           #   number ("index"); both in time_unit, either a number or the
//!                           #   name/number of a column holding it in a row between the
//!                           #   header and the data (Rigol: "Start", "Increment"); default:
//!                           #   none (the time column holds times); time_start defaults to 0
//! time_offset_us = 0        # added after the unit conversion (µs); default 0
//!
//! [traces.columns]          # column (header name, or 1-based number as a string) → bead
//! CH1 = 9                   #   default: every header `bead_<n>` is bead n
//! CH2 = 24
//!
//! [traces.n_per_v]          # calibration per column, N per unit of the file (N/V), > 0;
//! CH1 = 21.7                #   default 1: the column is in N
//!
//! [traces.offset]           # subtracted before the calibration, in the file's unit (V):
//! CH2 = 0.003               #   force = n_per_v · (value − offset); default 0
//! ```
//!
//! **Columns.** A column is found by its header name first (exact, then ignoring ASCII case),
//! then, for a number, by its 1-based position (so Keysight's header `x-axis,1,2` maps `"1"` to
//! its channel 1, the second column). Keys of `[traces.n_per_v]` and `[traces.offset]` are keys
//! of `[traces.columns]` (written the same way), or, without `[traces.columns]`, header names.
//!
//! **Header row.** Without `skip_lines`, the header is the row before the first data row (a
//! row whose first non-empty field is a number) that names the most of the columns the table
//! refers to by name, the last such row on a tie; so metadata lines before it (Tektronix'
//! `Model,MDO3024`, `Firmware Version,…`) need no counting. With `skip_lines`, it is the first
//! non-blank row after those lines.
//!
//! **Rows.** Blank rows are skipped, and so are the rows directly after the header in which no
//! mapped cell (time and sensor columns) is a number: units rows (Keysight's `second,Volt,Volt`,
//! Rigol's `Sequence,Volt,Volt,…`). Cells of columns that are not mapped are ignored, so rows may
//! be shorter or longer than the header (Rigol's trailing empty fields). Numbers may use
//! scientific notation; lines may end in CRLF; a UTF-8 BOM is ignored. A time in s or ms is
//! converted by moving the decimal exponent, so `2.0e-07` s is exactly the `f64` nearest to 0.2
//! µs, as if the file said `0.2` in µs; forces without calibration and offset are the file's
//! numbers exactly.
//!
//! **Errors** name the CSV file, its line and column, and the manifest key: a mapped column that
//! is missing (with the header's columns and a "did you mean"), a non-numeric or non-finite cell,
//! a row too short for a mapped column, times not strictly increasing, two keys naming one
//! column. In the manifest: an unknown key (with "did you mean"), a bad unit, delimiter or
//! decimal, a bead outside 1..=N or mapped twice, `n_per_v` ≤ 0 or for a column that is not
//! mapped, `time_start` without `time_increment`.
//!
//! Not supported: binary formats, several files per experiment, per-channel time bases.

use super::error::{quote, LoadError, LoadErrorKind};
use super::suggest::did_you_mean;
use super::table::Table;
use super::traces::{field_text, line_at, parse_bead_name, Traces};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Keys allowed in the `[traces]` table.
pub const TRACES_KEYS: &[&str] = &[
    "file",
    "skip_lines",
    "header",
    "delimiter",
    "decimal",
    "time_column",
    "time_unit",
    "time_start",
    "time_increment",
    "time_offset_us",
    "columns",
    "n_per_v",
    "offset",
];

/// `time_column = "index"`: the time is the data row's number (with `time_increment`).
pub const ROW_INDEX: &str = "index";

/// The unit of a file's time column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeUnit {
    /// Seconds.
    S,
    /// Milliseconds.
    Ms,
    /// Microseconds (the default, granfit's unit).
    #[default]
    Us,
}

impl TimeUnit {
    /// The names the manifest accepts (`µs` is also taken for `us`).
    pub const NAMES: &'static [&'static str] = &["s", "ms", "us"];

    /// The unit named `name`.
    pub fn parse(name: &str) -> Option<TimeUnit> {
        match name.trim() {
            "s" => Some(TimeUnit::S),
            "ms" => Some(TimeUnit::Ms),
            "us" | "µs" | "μs" => Some(TimeUnit::Us),
            _ => None,
        }
    }

    /// The manifest's name of the unit.
    pub fn name(self) -> &'static str {
        match self {
            TimeUnit::S => "s",
            TimeUnit::Ms => "ms",
            TimeUnit::Us => "us",
        }
    }

    /// The power of ten from this unit to µs.
    pub fn exponent_to_us(self) -> i32 {
        match self {
            TimeUnit::S => 6,
            TimeUnit::Ms => 3,
            TimeUnit::Us => 0,
        }
    }

    fn expected(self) -> &'static str {
        match self {
            TimeUnit::S => "a time in s",
            TimeUnit::Ms => "a time in ms",
            TimeUnit::Us => "a time in µs",
        }
    }
}

/// A column as the manifest names it.
#[derive(Debug, Clone, PartialEq)]
pub enum ColumnKey {
    /// A string: a header name, or a 1-based number, or [`ROW_INDEX`] for the time column.
    Name(String),
    /// An integer: a 1-based column number.
    Number(usize),
}

/// `time_start` / `time_increment`: a number, or the column that holds it.
#[derive(Debug, Clone, PartialEq)]
pub enum TimeParam {
    /// The value, in `time_unit`.
    Value(f64),
    /// A column whose first number between the header and the data is the value.
    Column(String),
}

/// How to read an oscilloscope's CSV file (the `[traces]` table without `file`); every field
/// is as written in the manifest (`None` or empty: the documented default).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ScopeFormat {
    pub skip_lines: Option<usize>,
    pub header: Option<bool>,
    pub delimiter: Option<char>,
    pub decimal: Option<char>,
    pub time_column: Option<ColumnKey>,
    pub time_unit: Option<TimeUnit>,
    pub time_start: Option<TimeParam>,
    pub time_increment: Option<TimeParam>,
    pub time_offset_us: Option<f64>,
    /// Column → sensor bead (empty: every `bead_<n>` header).
    pub columns: BTreeMap<String, usize>,
    /// Column → N per unit of the file.
    pub n_per_v: BTreeMap<String, f64>,
    /// Column → offset in the file's unit.
    pub offset: BTreeMap<String, f64>,
}

/// A key as TOML writes it: bare when it can be, else a quoted string.
fn toml_key(k: &str) -> String {
    let bare = !k.is_empty()
        && k.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    if bare {
        k.to_string()
    } else {
        toml::Value::String(k.to_string()).to_string()
    }
}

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

    fn unit(&self) -> TimeUnit {
        self.time_unit.unwrap_or_default()
    }
}

fn is_number_ref(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}

/// Reads the `[traces]` table: the file and, when the table says more than `file`, the format.
pub(super) fn traces_table(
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
    let invalid = |key: &str, value: String, expected: &'static str| {
        t.error(
            key,
            LoadErrorKind::InvalidValue {
                key: t.qualified(key),
                value,
                expected,
            },
        )
    };
    let mut f = ScopeFormat {
        skip_lines: t.count("skip_lines", "a number of lines, an integer >= 0")?,
        header: t.boolean("header", "true or false")?,
        ..ScopeFormat::default()
    };
    const DELIMITER_EXPECTED: &str = "one of \",\", \";\", \"\\t\" (or \"tab\")";
    match t.get("delimiter") {
        None => {}
        Some(toml::Value::String(d)) => {
            f.delimiter = Some(match d.as_str() {
                "," => ',',
                ";" => ';',
                "\t" | "tab" => '\t',
                _ => return Err(invalid("delimiter", quote(d), DELIMITER_EXPECTED)),
            })
        }
        Some(v) => return Err(t.wrong_type("delimiter", v, DELIMITER_EXPECTED)),
    }
    if let Some(d) = t.string("decimal", "\".\" or \",\"")? {
        f.decimal =
            Some(match d {
                "." => '.',
                "," if f.delimiter != Some(',') => ',',
                "," => return Err(invalid(
                    "decimal",
                    quote(d),
                    "\".\" with delimiter \",\" (a decimal comma needs delimiter \";\" or \"\\t\")",
                )),
                _ => return Err(invalid("decimal", quote(d), "\".\" or \",\"")),
            });
    }
    const COLUMN_EXPECTED: &str =
        "a header name, a 1-based column number, or \"index\" (the row's number)";
    f.time_column = match t.get("time_column") {
        None => None,
        Some(toml::Value::Integer(i)) => match usize::try_from(*i) {
            Ok(n) if n >= 1 => Some(ColumnKey::Number(n)),
            _ => return Err(t.not_physical("time_column", i.to_string(), "a column number >= 1")),
        },
        Some(toml::Value::String(_)) => t
            .string("time_column", COLUMN_EXPECTED)?
            .map(|s| ColumnKey::Name(s.trim().to_string())),
        Some(v) => return Err(t.wrong_type("time_column", v, COLUMN_EXPECTED)),
    };
    if let Some(u) = t.string("time_unit", "one of s, ms, us")? {
        f.time_unit = Some(TimeUnit::parse(u).ok_or_else(|| {
            let hint = did_you_mean(u, TimeUnit::NAMES)
                .map(|s| format!(" (did you mean \"{s}\"?)"))
                .unwrap_or_default();
            invalid(
                "time_unit",
                format!("{}{hint}", quote(u)),
                "one of s, ms, us",
            )
        })?);
    }
    const PARAM_EXPECTED: &str = "a number (in time_unit) or the name of the column holding it";
    let param = |key: &str| -> Result<Option<TimeParam>, LoadError> {
        match t.get(key) {
            None => Ok(None),
            Some(toml::Value::Integer(i)) => Ok(Some(TimeParam::Value(*i as f64))),
            Some(toml::Value::Float(x)) => Ok(Some(TimeParam::Value(*x))),
            Some(toml::Value::String(_)) => Ok(t
                .string(key, PARAM_EXPECTED)?
                .map(|s| TimeParam::Column(s.trim().to_string()))),
            Some(v) => Err(t.wrong_type(key, v, PARAM_EXPECTED)),
        }
    };
    f.time_start = param("time_start")?;
    f.time_increment = param("time_increment")?;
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
        return Err(invalid(
            "time_start",
            "given".into(),
            "given with `time_increment` (time = time_start + k · time_increment)",
        ));
    }
    if f.time_column == Some(ColumnKey::Name(ROW_INDEX.into())) && f.time_increment.is_none() {
        return Err(invalid(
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

    // ---- [traces.columns] ----
    if let Some(c) = t.subtable("columns", "a [traces.columns] table: column = bead")? {
        let mut first: BTreeMap<usize, String> = BTreeMap::new();
        for (key, value) in c.entries() {
            const BEAD_EXPECTED: &str = "a sensor bead, an integer in 1..=N";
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
            f.columns.insert(key.trim().to_string(), bead);
        }
        if f.columns.is_empty() {
            return Err(c.header_error(LoadErrorKind::InvalidValue {
                key: t.qualified("columns"),
                value: "{}".into(),
                expected: "at least one column = bead",
            }));
        }
    }

    // ---- [traces.n_per_v], [traces.offset] ----
    for name in ["n_per_v", "offset"] {
        let Some(c) = t.subtable(name, "a table: column = number")? else {
            continue;
        };
        for (key, value) in c.entries() {
            let x = match value {
                toml::Value::Float(x) => *x,
                toml::Value::Integer(i) => *i as f64,
                v => return Err(c.wrong_type(key, v, "a number")),
            };
            let ok = if name == "n_per_v" {
                x.is_finite() && x > 0.0
            } else {
                x.is_finite()
            };
            if !ok {
                let expected = if name == "n_per_v" {
                    "a finite calibration > 0 (N per unit of the file)"
                } else {
                    "a finite offset (in the file's unit)"
                };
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
            let map = if name == "n_per_v" {
                &mut f.n_per_v
            } else {
                &mut f.offset
            };
            map.insert(column, x);
        }
    }

    // ---- without a header row, columns are numbers ----
    if f.header == Some(false) {
        const NUMBERED: &str =
            "a 1-based column number: the file has no header row (header = false)";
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
            return Err(c.error(
                k,
                LoadErrorKind::InvalidValue {
                    key: c.qualified(k),
                    value: quote(k),
                    expected: NUMBERED,
                },
            ));
        }
        if let Some(ColumnKey::Name(n)) = &f.time_column {
            if n != ROW_INDEX && !is_number_ref(n) {
                return Err(invalid("time_column", quote(n), NUMBERED));
            }
        }
        for (key, p) in [
            ("time_start", &f.time_start),
            ("time_increment", &f.time_increment),
        ] {
            if let Some(TimeParam::Column(c)) = p {
                if !is_number_ref(c) {
                    return Err(invalid(key, quote(c), NUMBERED));
                }
            }
        }
    }
    Ok((Some(file), Some(f)))
}

// ------------------------------------------------------------------ reading the file

/// Byte offset after the first `k` lines (a line ends with `\n`, `\r\n` or a lone `\r`).
fn skip_lines(bytes: &[u8], k: usize) -> usize {
    let mut seen = 0;
    let mut i = 0;
    while seen < k && i < bytes.len() {
        match bytes[i] {
            b'\n' => seen += 1,
            b'\r' if bytes.get(i + 1) != Some(&b'\n') => seen += 1,
            _ => {}
        }
        i += 1;
    }
    i
}

/// The delimiter among `,` `;` tab that the most lines hold (`,` on a tie; never `,` with a
/// decimal comma).
fn detect_delimiter(bytes: &[u8], decimal_comma: bool) -> u8 {
    let candidates: &[u8] = if decimal_comma { b";\t" } else { b",;\t" };
    let mut counts = vec![0usize; candidates.len()];
    for line in bytes.split(|&b| b == b'\n' || b == b'\r') {
        for (c, n) in candidates.iter().zip(counts.iter_mut()) {
            if line.contains(c) {
                *n += 1;
            }
        }
    }
    let mut best = 0;
    for (i, &n) in counts.iter().enumerate() {
        if n > counts[best] {
            best = i;
        }
    }
    candidates[best]
}

/// `text` as a number, with a decimal comma when `comma`.
fn number(text: &str, comma: bool) -> Option<f64> {
    if comma {
        text.replace(',', ".").parse().ok()
    } else {
        text.parse().ok()
    }
}

/// The `f64` nearest to the decimal number `text` times 10^`exp` (by moving the exponent, so
/// that `2e-7` s is exactly the `f64` of `0.2` µs); `value` is `text` parsed.
fn shifted(text: &str, value: f64, exp: i32, comma: bool) -> f64 {
    if exp == 0 {
        return value;
    }
    let text = if comma {
        text.replace(',', ".")
    } else {
        text.to_string()
    };
    let (mantissa, e) = match text.find(['e', 'E']) {
        Some(i) => (&text[..i], text[i + 1..].parse::<i64>().ok()),
        None => (text.as_str(), Some(0)),
    };
    e.and_then(|e| e.checked_add(i64::from(exp)))
        .and_then(|e| format!("{mantissa}e{e}").parse::<f64>().ok())
        .unwrap_or(value * 10f64.powi(exp))
}

/// Whether a record is only blank space.
fn blank(r: &csv::ByteRecord) -> bool {
    r.iter().all(|f| f.is_empty())
}

/// One sensor column of the file.
struct Sensor {
    col: usize,
    bead: usize,
    name: String,
    scale: Option<f64>,
    offset: Option<f64>,
}

/// Where a column reference is used in the manifest (for messages) and what it says.
struct Ref {
    key: String,
    column: String,
    /// A column number only (the default time column, an integer `time_column`), never a name.
    by_index: bool,
}

/// A time parameter waiting for its column's value.
struct Pending {
    key: &'static str,
    col: usize,
    name: String,
    value: Option<f64>,
}

/// What the data rows turn into.
struct Rows<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    base: usize,
    comma: bool,
    unit: TimeUnit,
    /// `None`: the row's number.
    time_col: Option<usize>,
    time_name: String,
    start: Option<TimeParam>,
    increment: Option<TimeParam>,
    pending: Vec<Pending>,
    offset_us: Option<f64>,
    sensors: Vec<Sensor>,
    names: Vec<String>,
    time_us: Vec<f64>,
    forces: Vec<Vec<f64>>,
    previous: Option<(f64, usize)>,
}

impl Rows<'_> {
    fn line(&self, r: &csv::ByteRecord) -> usize {
        let pos = r
            .position()
            .and_then(|p| usize::try_from(p.byte()).ok())
            .unwrap_or(0);
        line_at(self.bytes, self.base + pos)
    }

    fn name(&self, col: usize) -> String {
        self.names
            .get(col)
            .cloned()
            .unwrap_or_else(|| format!("column {}", col + 1))
    }

    fn needed(&self) -> impl Iterator<Item = usize> + '_ {
        self.time_col
            .into_iter()
            .chain(self.sensors.iter().map(|s| s.col))
    }

    fn text<'r>(&self, r: &'r csv::ByteRecord, col: usize) -> Result<&'r str, LoadError> {
        let line = self.line(r);
        field_text(r.get(col).unwrap_or(&[]), self.path, || Some(line), col + 1)
    }

    fn value(
        &self,
        r: &csv::ByteRecord,
        col: usize,
        expected: &'static str,
    ) -> Result<(f64, String), LoadError> {
        let text = self.text(r, col)?;
        let at = |kind| {
            LoadError::new(self.path, kind)
                .at(Some(self.line(r)), Some(col + 1))
                .in_column(self.name(col))
        };
        let v = number(text, self.comma).ok_or_else(|| {
            at(LoadErrorKind::NotANumber {
                cell: quote(text),
                expected,
            })
        })?;
        if !v.is_finite() {
            return Err(at(LoadErrorKind::NonFinite {
                cell: quote(text),
                expected,
            }));
        }
        Ok((v, text.to_string()))
    }

    fn row(&mut self, r: &csv::ByteRecord) -> Result<(), LoadError> {
        if blank(r) {
            return Ok(());
        }
        let first = self.time_us.is_empty();
        if first {
            for i in 0..self.pending.len() {
                let col = self.pending[i].col;
                if self.pending[i].value.is_none() {
                    let v = self.text(r, col).ok().and_then(|t| number(t, self.comma));
                    self.pending[i].value = v.filter(|v| v.is_finite());
                }
            }
            // A units row: no mapped cell is a number.
            let any_number = self.needed().any(|c| {
                r.get(c)
                    .and_then(|f| std::str::from_utf8(f).ok())
                    .and_then(|t| number(t, self.comma))
                    .is_some()
            });
            if !any_number {
                return Ok(());
            }
            if let Some(p) = self.pending.iter().find(|p| p.value.is_none()) {
                return Err(LoadError::new(
                    self.path,
                    LoadErrorKind::MissingTimeParameter {
                        key: format!("traces.{}", p.key),
                        column: p.name.clone(),
                    },
                )
                .at_line(Some(self.line(r))));
            }
        }
        if let Some(missing) = self.needed().filter(|&c| c >= r.len()).min() {
            return Err(LoadError::new(
                self.path,
                LoadErrorKind::ShortRow {
                    found: r.len(),
                    needed: missing + 1,
                    column: self.name(missing),
                },
            )
            .at(Some(self.line(r)), Some(r.len() + 1)));
        }
        let param = |p: &Option<TimeParam>, key: &str, default: f64| match p {
            None => default,
            Some(TimeParam::Value(v)) => *v,
            Some(TimeParam::Column(_)) => self
                .pending
                .iter()
                .find(|q| q.key == key)
                .and_then(|q| q.value)
                .unwrap_or(default),
        };
        let increment = self
            .increment
            .as_ref()
            .map(|_| param(&self.increment, "time_increment", 1.0));
        let start = param(&self.start, "time_start", 0.0);
        let (t_us, cell) = match (self.time_col, increment) {
            (Some(c), None) => {
                let (v, text) = self.value(r, c, self.unit.expected())?;
                (
                    shifted(&text, v, self.unit.exponent_to_us(), self.comma),
                    text,
                )
            }
            (Some(c), Some(inc)) => {
                let (k, text) = self.value(r, c, "a sample number")?;
                let t = (start + k * inc) * 10f64.powi(self.unit.exponent_to_us());
                (t, text)
            }
            (None, inc) => {
                let k = self.time_us.len() as f64;
                let t = (start + k * inc.unwrap_or(1.0)) * 10f64.powi(self.unit.exponent_to_us());
                (t, k.to_string())
            }
        };
        let t_us = match self.offset_us {
            Some(o) => t_us + o,
            None => t_us,
        };
        let line = self.line(r);
        let time_col = self.time_col.map(|c| c + 1);
        let at = |kind| {
            LoadError::new(self.path, kind)
                .at(Some(line), time_col)
                .in_column(self.time_name.clone())
        };
        if !t_us.is_finite() {
            return Err(at(LoadErrorKind::NonFinite {
                cell: quote(&cell),
                expected: "a finite time in µs after conversion",
            }));
        }
        if let Some((prev, prev_line)) = self.previous {
            if t_us <= prev {
                return Err(at(LoadErrorKind::TimeNotIncreasing {
                    time: t_us,
                    previous: prev,
                    previous_line: prev_line,
                }));
            }
        }
        self.previous = Some((t_us, line));
        for k in 0..self.sensors.len() {
            let s = &self.sensors[k];
            let expected = if s.scale.is_some() || s.offset.is_some() {
                "a number (the column's unit, e.g. V)"
            } else {
                "a force in N"
            };
            let (v, text) = self.value(r, s.col, expected)?;
            let force = match (s.scale, s.offset) {
                (None, None) => v,
                (scale, offset) => (v - offset.unwrap_or(0.0)) * scale.unwrap_or(1.0),
            };
            if !force.is_finite() {
                return Err(LoadError::new(
                    self.path,
                    LoadErrorKind::NonFinite {
                        cell: quote(&text),
                        expected: "a finite force in N after calibration",
                    },
                )
                .at(Some(line), Some(s.col + 1))
                .in_column(s.name.clone()));
            }
            self.forces[k].push(force);
        }
        self.time_us.push(t_us);
        Ok(())
    }
}

/// Parses an oscilloscope's CSV bytes (the content of `path`, used in messages) described by
/// `format`, for a chain of `n_beads` beads.
pub fn parse_scope(
    bytes: &[u8],
    path: &Path,
    format: &ScopeFormat,
    n_beads: usize,
) -> Result<Traces, LoadError> {
    let err = |kind| LoadError::new(path, kind);
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(err(LoadErrorKind::EmptyCsv));
    }
    let comma = format.decimal == Some(',');
    let base = skip_lines(bytes, format.skip_lines.unwrap_or(0));
    let body = bytes.get(base..).unwrap_or(&[]);
    let delimiter = match format.delimiter {
        Some(d) => u8::try_from(d).unwrap_or(b','),
        None => detect_delimiter(body, comma),
    };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .delimiter(delimiter)
        .from_reader(body);
    let line_of = |r: &csv::ByteRecord| {
        let pos = r
            .position()
            .and_then(|p| usize::try_from(p.byte()).ok())
            .unwrap_or(0);
        line_at(bytes, base + pos)
    };
    let csv_err = |e: csv::Error| {
        let line = e
            .position()
            .and_then(|p| usize::try_from(p.byte()).ok())
            .map(|offset| line_at(bytes, base + offset));
        err(LoadErrorKind::CsvSyntax {
            message: e.to_string(),
        })
        .at_line(line)
    };

    // ---- the columns the manifest refers to ----
    let mut refs: Vec<Ref> = Vec::new();
    let time_ref = match &format.time_column {
        None => Some(("1".to_string(), true)),
        Some(ColumnKey::Number(n)) => Some((n.to_string(), true)),
        Some(ColumnKey::Name(n)) if n == ROW_INDEX => None,
        Some(ColumnKey::Name(n)) => Some((n.clone(), false)),
    };
    if let Some((c, by_index)) = &time_ref {
        refs.push(Ref {
            key: "traces.time_column".into(),
            column: c.clone(),
            by_index: *by_index,
        });
    }
    for (key, p) in [
        ("time_start", &format.time_start),
        ("time_increment", &format.time_increment),
    ] {
        if let Some(TimeParam::Column(c)) = p {
            refs.push(Ref {
                key: format!("traces.{key}"),
                column: c.clone(),
                by_index: false,
            });
        }
    }
    for c in format.columns.keys() {
        refs.push(Ref {
            key: format!("traces.columns.{}", toml_key(c)),
            column: c.clone(),
            by_index: false,
        });
    }
    let auto_beads = format.columns.is_empty();
    if auto_beads {
        for (name, map) in [("n_per_v", &format.n_per_v), ("offset", &format.offset)] {
            for c in map.keys() {
                refs.push(Ref {
                    key: format!("traces.{name}.{}", toml_key(c)),
                    column: c.clone(),
                    by_index: false,
                });
            }
        }
    }

    // ---- the header ----
    let text_of = |r: &csv::ByteRecord, i: usize| -> Result<String, LoadError> {
        let line = line_of(r);
        Ok(field_text(r.get(i).unwrap_or(&[]), path, || Some(line), i + 1)?.to_string())
    };
    let names_of = |r: &csv::ByteRecord| -> Result<Vec<String>, LoadError> {
        (0..r.len()).map(|i| text_of(r, i)).collect()
    };
    let mut record = csv::ByteRecord::new();
    let mut buffered: Vec<csv::ByteRecord> = Vec::new();
    let mut header: Option<(Vec<String>, usize)> = None;
    if format.header != Some(false) {
        if format.skip_lines.is_some() {
            loop {
                if !reader.read_byte_record(&mut record).map_err(csv_err)? {
                    return Err(err(LoadErrorKind::EmptyCsv));
                }
                if !blank(&record) {
                    break;
                }
            }
            header = Some((names_of(&record)?, line_of(&record)));
        } else {
            // The best-scoring row before the first data row.
            let mut best: Option<(usize, Vec<String>, usize)> = None;
            while reader.read_byte_record(&mut record).map_err(csv_err)? {
                if blank(&record) {
                    continue;
                }
                let names = names_of(&record)?;
                let first_number = names
                    .iter()
                    .find(|n| !n.is_empty())
                    .is_some_and(|n| number(n, comma).is_some());
                if first_number && best.is_some() {
                    buffered.push(record.clone());
                    break;
                }
                let found = |c: &str| {
                    names.iter().any(|n| n == c) || names.iter().any(|n| n.eq_ignore_ascii_case(c))
                };
                let resolvable = refs.iter().all(|r| {
                    (!r.by_index && found(&r.column))
                        || (is_number_ref(&r.column)
                            && r.column.parse::<usize>().is_ok_and(|k| k <= names.len()))
                });
                let beads = names
                    .iter()
                    .filter(|n| parse_bead_name(n).is_some())
                    .count();
                if resolvable && !(auto_beads && beads == 0) && !first_number {
                    let score = refs
                        .iter()
                        .filter(|r| !r.by_index && found(&r.column))
                        .count()
                        + beads;
                    if best.as_ref().is_none_or(|(s, _, _)| score >= *s) {
                        best = Some((score, names, line_of(&record)));
                        buffered.clear();
                        continue;
                    }
                }
                if best.is_some() {
                    buffered.push(record.clone());
                }
            }
            let Some((_, names, line)) = best else {
                let mut columns: Vec<String> = refs
                    .iter()
                    .filter(|r| !r.by_index && !is_number_ref(&r.column))
                    .map(|r| r.column.clone())
                    .collect();
                if auto_beads {
                    columns.push("bead_<n>".into());
                }
                return Err(err(LoadErrorKind::HeaderNotFound { columns }));
            };
            header = Some((names, line));
        }
    }
    let header_line = header.as_ref().map(|(_, l)| *l);
    let names: Vec<String> = header.map(|(n, _)| n).unwrap_or_default();

    // ---- resolving the columns ----
    let resolve = |r: &Ref| -> Result<usize, LoadError> {
        if format.header == Some(false) {
            return Ok(r.column.parse::<usize>().unwrap_or(1).saturating_sub(1));
        }
        if !r.by_index {
            if let Some(i) = names.iter().position(|n| *n == r.column) {
                return Ok(i);
            }
            if let Some(i) = names.iter().position(|n| n.eq_ignore_ascii_case(&r.column)) {
                return Ok(i);
            }
        }
        if is_number_ref(&r.column) {
            if let Ok(k) = r.column.parse::<usize>() {
                if (1..=names.len()).contains(&k) {
                    return Ok(k - 1);
                }
            }
        }
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        Err(err(LoadErrorKind::MissingColumn {
            key: r.key.clone(),
            column: r.column.clone(),
            available: names.clone(),
            suggestion: did_you_mean(&r.column, &refs).map(str::to_string),
        })
        .at_line(header_line))
    };
    let name_of = |c: usize| {
        names
            .get(c)
            .cloned()
            .unwrap_or_else(|| format!("column {}", c + 1))
    };
    let mut used: BTreeMap<usize, String> = BTreeMap::new();
    let mut claim = |col: usize, key: &str| -> Result<(), LoadError> {
        if let Some(first) = used.get(&col) {
            return Err(err(LoadErrorKind::ColumnMappedTwice {
                key: key.to_string(),
                first: first.clone(),
                column: name_of(col),
            })
            .at(header_line, Some(col + 1)));
        }
        used.insert(col, key.to_string());
        Ok(())
    };
    let time_col = match &time_ref {
        Some(_) => {
            let c = resolve(&refs[0])?;
            claim(c, "traces.time_column")?;
            Some(c)
        }
        None => None,
    };
    let mut pending = Vec::new();
    for r in refs.iter().filter(|r| r.key.starts_with("traces.time_")) {
        if r.key == "traces.time_column" {
            continue;
        }
        let col = resolve(r)?;
        pending.push(Pending {
            key: if r.key == "traces.time_start" {
                "time_start"
            } else {
                "time_increment"
            },
            col,
            name: name_of(col),
            value: None,
        });
    }
    let mut sensors: Vec<Sensor> = Vec::new();
    if auto_beads {
        let mut first_col: BTreeMap<usize, usize> = BTreeMap::new();
        for (i, name) in names.iter().enumerate() {
            if Some(i) == time_col {
                continue;
            }
            let Some(bead) = parse_bead_name(name) else {
                continue;
            };
            let at = |kind| {
                err(kind)
                    .at(header_line, Some(i + 1))
                    .in_column(name.as_str())
            };
            if let Some(&first) = first_col.get(&bead) {
                return Err(at(LoadErrorKind::DuplicateColumn {
                    name: name.clone(),
                    first,
                }));
            }
            if bead == 0 || bead > n_beads {
                return Err(at(LoadErrorKind::SensorOutOfRange { bead, n_beads }));
            }
            first_col.insert(bead, i + 1);
            sensors.push(Sensor {
                col: i,
                bead,
                name: name.clone(),
                scale: None,
                offset: None,
            });
        }
        if sensors.is_empty() {
            return Err(err(LoadErrorKind::NoSensorColumns).at_line(header_line));
        }
        for r in refs.iter().filter(|r| !r.key.starts_with("traces.time_")) {
            let col = resolve(r)?;
            let Some(s) = sensors.iter_mut().find(|s| s.col == col) else {
                let mapped: Vec<String> = sensors.iter().map(|s| s.name.clone()).collect();
                return Err(err(LoadErrorKind::UnmappedColumn {
                    key: r.key.clone(),
                    column: r.column.clone(),
                    mapped,
                    suggestion: None,
                })
                .at_line(header_line));
            };
            if r.key.starts_with("traces.n_per_v.") {
                s.scale = format.n_per_v.get(&r.column).copied();
            } else {
                s.offset = format.offset.get(&r.column).copied();
            }
        }
    } else {
        for r in refs.iter().filter(|r| r.key.starts_with("traces.columns.")) {
            let col = resolve(r)?;
            claim(col, &r.key)?;
            sensors.push(Sensor {
                col,
                bead: format.columns[&r.column],
                name: name_of(col),
                scale: format.n_per_v.get(&r.column).copied(),
                offset: format.offset.get(&r.column).copied(),
            });
        }
    }
    sensors.sort_by_key(|s| s.col);

    // ---- the data ----
    let time_name = match time_col {
        Some(c) => name_of(c),
        None => ROW_INDEX.to_string(),
    };
    let mut rows = Rows {
        path,
        bytes,
        base,
        comma,
        unit: format.unit(),
        time_col,
        time_name,
        start: format.time_start.clone(),
        increment: format.time_increment.clone(),
        pending,
        offset_us: format.time_offset_us,
        forces: vec![Vec::new(); sensors.len()],
        sensors,
        names,
        time_us: Vec::new(),
        previous: None,
    };
    for r in &buffered {
        rows.row(r)?;
    }
    while reader.read_byte_record(&mut record).map_err(csv_err)? {
        rows.row(&record)?;
    }
    if rows.time_us.is_empty() {
        return Err(err(LoadErrorKind::NoData));
    }
    Ok(Traces {
        time_us: rows.time_us,
        beads: rows.sensors.iter().map(|s| s.bead).collect(),
        forces: rows.forces,
    })
}

/// Reads and parses an oscilloscope's CSV file (see [`parse_scope`]).
pub fn load_scope(path: &Path, format: &ScopeFormat, n_beads: usize) -> Result<Traces, LoadError> {
    let bytes = super::load::read_file(path)?;
    parse_scope(&bytes, path, format, n_beads)
}
