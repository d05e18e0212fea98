//! Oscilloscope files as they come: the manifest's `[traces]` table.
//!
//! Instead of `traces = "file.csv"` (granfit's own layout, [`super::traces`]), a manifest may
//! describe the file a scope wrote, and the loader turns it into the same
//! [`Traces`](super::Traces): time in µs, forces in N, one column per sensor bead in the file's
//! column order, times strictly increasing.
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
//!
//! Inside: `format` reads the `[traces]` table into a [`ScopeFormat`] and writes it back;
//! `read` turns the file's bytes into [`Traces`](super::Traces) through `columns` (the header
//! row and the columns the table names) and `rows` (the data rows).

mod columns;
mod format;
mod read;
mod rows;

pub(super) use format::traces_table;
pub use read::{load_scope, parse_scope};

use std::collections::BTreeMap;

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

impl ScopeFormat {
    fn unit(&self) -> TimeUnit {
        self.time_unit.unwrap_or_default()
    }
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

/// Whether a column reference is a 1-based number (ASCII digits only).
fn is_number_ref(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}
