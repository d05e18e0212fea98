//! What a `[traces]` table says ([`ScopeFormat`] and its parts: [`TimeUnit`], [`ColumnKey`],
//! [`TimeParam`]), the table's keys, and how a column reference is written: the types every
//! step of reading an oscilloscope's file shares.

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

    /// What a cell of the time column in this unit is expected to hold (for messages).
    pub(super) fn expected(self) -> &'static str {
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
    /// `skip_lines`: lines before the header row (default: the header row is found).
    pub skip_lines: Option<usize>,
    /// `header`: whether there is a header row (default true; false: columns are named by
    /// 1-based numbers only).
    pub header: Option<bool>,
    /// `delimiter`: `,`, `;` or tab (default: detected among them).
    pub delimiter: Option<char>,
    /// `decimal`: `.` or `,` (default `.`).
    pub decimal: Option<char>,
    /// `time_column` (default: the first column).
    pub time_column: Option<ColumnKey>,
    /// `time_unit` (default µs).
    pub time_unit: Option<TimeUnit>,
    /// `time_start`, in `time_unit`: time = time_start + k · time_increment (default 0 when
    /// `time_increment` is given).
    pub time_start: Option<TimeParam>,
    /// `time_increment`, in `time_unit` (default none: the time column holds times).
    pub time_increment: Option<TimeParam>,
    /// `time_offset_us`: added to every time after the unit conversion (µs; default 0).
    pub time_offset_us: Option<f64>,
    /// Column → sensor bead (empty: every `bead_<n>` header).
    pub columns: BTreeMap<String, usize>,
    /// Column → N per unit of the file.
    pub n_per_v: BTreeMap<String, f64>,
    /// Column → offset in the file's unit.
    pub offset: BTreeMap<String, f64>,
}

impl ScopeFormat {
    /// The time unit, or the default (µs).
    pub(super) fn unit(&self) -> TimeUnit {
        self.time_unit.unwrap_or_default()
    }
}

/// A key as TOML writes it: bare when it can be, else a quoted string.
pub(super) fn toml_key(k: &str) -> String {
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
pub(super) fn is_number_ref(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}
