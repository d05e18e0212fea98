//! The loader's error type: a file, an optional position in it, and what is wrong.

use std::fmt;
use std::path::{Path, PathBuf};

/// Why an experiment (manifest or traces) could not be loaded or written.
///
/// `Display` is a complete message that starts with the file: `path: message`, or with a
/// position `path:line: message`, `path:line:column (column_name): message` (line and column are
/// 1-based; for CSV files the column counts fields).
///
/// The details are boxed (so that `Result<_, LoadError>` stays one pointer wide) and reached
/// through `Deref`: `e.path`, `e.line`, `e.column`, `e.column_name`, `e.kind`.
#[derive(Debug)]
pub struct LoadError(Box<LoadErrorDetails>);

/// The content of a [`LoadError`].
#[derive(Debug)]
pub struct LoadErrorDetails {
    /// The file (or folder) the error is about.
    pub path: PathBuf,
    /// 1-based line in the file, when known.
    pub line: Option<usize>,
    /// 1-based column: the field number in a CSV file, the character column in a manifest.
    pub column: Option<usize>,
    /// Name of the CSV column (its header), when known.
    pub column_name: Option<String>,
    /// What is wrong.
    pub kind: LoadErrorKind,
}

impl std::ops::Deref for LoadError {
    type Target = LoadErrorDetails;
    fn deref(&self) -> &LoadErrorDetails {
        &self.0
    }
}

impl LoadError {
    /// An error about `path` as a whole.
    pub fn new(path: impl Into<PathBuf>, kind: LoadErrorKind) -> Self {
        LoadError(Box::new(LoadErrorDetails {
            path: path.into(),
            line: None,
            column: None,
            column_name: None,
            kind,
        }))
    }

    /// Sets the 1-based line.
    pub fn at_line(mut self, line: Option<usize>) -> Self {
        self.0.line = line;
        self
    }

    /// Sets the 1-based line and column.
    pub fn at(mut self, line: Option<usize>, column: Option<usize>) -> Self {
        self.0.line = line;
        self.0.column = column;
        self
    }

    /// Sets the CSV column's name.
    pub fn in_column(mut self, name: impl Into<String>) -> Self {
        self.0.column_name = Some(name.into());
        self
    }

    /// The file the error is about.
    pub fn path(&self) -> &Path {
        &self.0.path
    }

    /// What is wrong.
    pub fn kind(&self) -> &LoadErrorKind {
        &self.0.kind
    }

    /// The details, unboxed.
    pub fn into_details(self) -> LoadErrorDetails {
        *self.0
    }
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(col) = self.column {
                write!(f, ":{col}")?;
            }
        }
        if let Some(name) = &self.column_name {
            write!(f, " ({name})")?;
        }
        write!(f, ": {}", self.kind)
    }
}

impl std::error::Error for LoadError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        std::error::Error::source(&self.kind)
    }
}

/// What is wrong with a manifest, a traces file or a folder of manifests.
#[derive(Debug, thiserror::Error)]
pub enum LoadErrorKind {
    // ---- files and folders ----
    /// The file or folder does not exist.
    #[error("no such file or folder")]
    NotFound,
    /// The file exists but could not be read.
    #[error("cannot read: {0}")]
    Io(#[source] std::io::Error),
    /// The file could not be written.
    #[error("cannot write: {0}")]
    Write(#[source] std::io::Error),
    /// A folder holds no `*.toml` manifest.
    #[error("the folder holds no *.toml manifest")]
    NoManifests,
    /// The manifest names a traces file that does not exist (`resolved` is where it was looked
    /// for: the path relative to the manifest's folder).
    #[error("traces file \"{given}\" not found (looked for {})", resolved.display())]
    TracesNotFound { given: String, resolved: PathBuf },
    /// A NUL byte: the file is binary, not text.
    #[error("contains a NUL byte: this looks like a binary file (expected UTF-8 text)")]
    Binary,
    /// Bytes that are not UTF-8.
    #[error("invalid UTF-8 (byte 0x{byte:02x}): expected UTF-8 text")]
    InvalidUtf8 { byte: u8 },

    // ---- manifest ----
    /// Not TOML; `message` is the toml crate's own message (with its line and column).
    #[error("not valid TOML: {message}")]
    Toml {
        line: Option<usize>,
        column: Option<usize>,
        message: String,
    },
    /// A required key is absent.
    #[error("missing key `{key}` (expected {expected})")]
    MissingKey { key: String, expected: &'static str },
    /// A key has a value of the wrong TOML type.
    #[error("`{key}` = {value} has the wrong type: expected {expected}, found {found}")]
    WrongType {
        key: String,
        value: String,
        expected: &'static str,
        found: &'static str,
    },
    /// A key the manifest format does not know.
    #[error("{}", unknown_key_message(key, section.as_deref(), suggestion.as_deref(), expected, *material_key))]
    UnknownKey {
        key: String,
        /// `None` at the top level, `Some("material")` inside `[material]`.
        section: Option<String>,
        /// The closest allowed key, when close enough to be a typo.
        suggestion: Option<String>,
        /// The keys allowed there.
        expected: &'static [&'static str],
        /// The key belongs in the `[material]` table (found at the top level).
        material_key: bool,
    },
    /// `material = "..."` names no preset.
    #[error("unknown material preset \"{name}\"{} (expected one of: {}; or a [material] table)",
        suggestion.as_ref().map(|s| format!(" (did you mean \"{s}\"?)")).unwrap_or_default(),
        valid.join(", "))]
    UnknownPreset {
        name: String,
        suggestion: Option<String>,
        valid: &'static [&'static str],
    },
    /// Both `material = "..."` and a `[material]` table.
    #[error(
        "both `material = \"...\"` and a [material] table are given (expected exactly one of them)"
    )]
    MaterialBoth,
    /// Neither `material = "..."` nor a `[material]` table.
    #[error("no material: expected `material = \"<preset>\"` (one of: {}) or a [material] table with mass_g, young_gpa and poisson", crate::chain::material::PRESET_NAMES.join(", "))]
    MaterialMissing,
    /// A number outside its physical range.
    #[error("`{key}` = {value} is not physical (expected {expected})")]
    NotPhysical {
        key: String,
        value: String,
        expected: &'static str,
    },
    /// A value of the right type that is still unusable (an empty name or path).
    #[error("`{key}` = {value} is invalid (expected {expected})")]
    InvalidValue {
        key: String,
        value: String,
        expected: &'static str,
    },

    /// A bead number (a `[sensors.bead_<n>]` table, a `[traces.columns]` value) outside the chain.
    #[error("`{key}` names bead {bead}, which is not in the chain (expected a sensor bead in 1..={n_beads}; bead 0 is the striker)")]
    BeadOutOfRange {
        key: String,
        bead: i64,
        n_beads: usize,
    },
    /// A `[sensors.<name>]` table whose name is not `bead_<n>`.
    #[error("[{key}] is not a sensor table (expected [sensors.bead_<n>] with n a sensor bead in 1..={n_beads})")]
    BadSensorTable { key: String, n_beads: usize },
    /// Two `[sensors]` tables for the same bead (`bead_9` and `bead_09`).
    #[error("[{key}] is bead {bead} again (already [{first}]; expected one table per sensor)")]
    DuplicateSensorTable {
        key: String,
        first: String,
        bead: usize,
    },
    /// A `[sensors.bead_<n>]` table for a bead the traces do not record.
    #[error("[{key}]: bead {bead} is not recorded (the traces record bead{} {}; expected a table per recorded sensor)",
        if recorded.len() == 1 { "" } else { "s" },
        recorded.iter().map(|b| b.to_string()).collect::<Vec<_>>().join(", "))]
    SensorNotRecorded {
        key: String,
        bead: usize,
        recorded: Vec<usize>,
    },
    /// A sensor bead mapped to two columns of an oscilloscope file.
    #[error("`{key}` = {bead}: bead {bead} is already mapped by `{first}` (expected each sensor bead once)")]
    BeadMappedTwice {
        key: String,
        first: String,
        bead: usize,
    },
    /// A `[traces.n_per_v]` / `[traces.offset]` entry for a column `[traces.columns]` does not map.
    #[error("`{key}`: column {} is not mapped in [traces.columns] (mapped: {}){}",
        quote(column), mapped.join(", "),
        suggestion.as_ref().map(|s| format!(" (did you mean {}?)", quote(s))).unwrap_or_default())]
    UnmappedColumn {
        key: String,
        column: String,
        mapped: Vec<String>,
        suggestion: Option<String>,
    },

    // ---- oscilloscope files ([traces] table) ----
    /// A column the manifest's `[traces]` table names is not in the file's header.
    #[error("no column {} (named by `{key}` in the manifest); the header has {}{}",
        quote(column), available.iter().map(|c| quote(c)).collect::<Vec<_>>().join(", "),
        suggestion.as_ref().map(|s| format!(" (did you mean {}?)", quote(s))).unwrap_or_default())]
    MissingColumn {
        key: String,
        column: String,
        available: Vec<String>,
        suggestion: Option<String>,
    },
    /// No line of the file holds every column the `[traces]` table names by header.
    #[error("no header row names the columns {} (expected a row with them before the data; or set `traces.skip_lines`)",
        columns.iter().map(|c| quote(c)).collect::<Vec<_>>().join(", "))]
    HeaderNotFound { columns: Vec<String> },
    /// Two keys of the `[traces]` table name the same column.
    #[error(
        "`{key}` and `{first}` both name column {} (expected one use per column)",
        quote(column)
    )]
    ColumnMappedTwice {
        key: String,
        first: String,
        column: String,
    },
    /// A data row too short to hold a mapped column.
    #[error("the row has {found} field{} (expected at least {needed}: {} is field {needed})",
        if *found == 1 { "" } else { "s" }, quote(column))]
    ShortRow {
        found: usize,
        needed: usize,
        column: String,
    },
    /// `time_start` / `time_increment` name a column that holds no number before the data.
    #[error("column {} holds no number for `{key}` (expected it in a row between the header and the first sample, as in Rigol's units row)", quote(column))]
    MissingTimeParameter { key: String, column: String },

    // ---- traces CSV ----
    /// Nothing (or only blank space) in the CSV file.
    #[error("the traces file is empty (expected a header `time_us,bead_<n>,...` and data rows)")]
    EmptyCsv,
    /// A header but no data rows.
    #[error("the traces file has a header but no data rows (expected one row per sample)")]
    NoData,
    /// The first header field is not `time_us`.
    #[error("the first column is {found} (expected `time_us`, the time in µs)")]
    BadFirstColumn { found: String },
    /// The header has `time_us` only.
    #[error("no sensor columns (expected `time_us,bead_<n>,...` with at least one `bead_<n>`)")]
    NoSensorColumns,
    /// A header field that is not `bead_<n>` with n a positive integer.
    #[error("{found} is not a sensor column (expected `bead_<n>` with n a positive integer)")]
    BadColumnName { found: String },
    /// The same sensor twice.
    #[error("duplicate column {name} (already column {first})")]
    DuplicateColumn { name: String, first: usize },
    /// A sensor bead that is not in the chain.
    #[error(
        "sensor bead {bead} is not in the chain (expected 1..={n_beads}; bead 0 is the striker)"
    )]
    SensorOutOfRange { bead: usize, n_beads: usize },
    /// A cell that does not parse as a number.
    #[error("{cell} is not a number (expected {expected})")]
    NotANumber {
        cell: String,
        expected: &'static str,
    },
    /// NaN or ±infinity.
    #[error("{cell} is not finite (expected {expected})")]
    NonFinite {
        cell: String,
        expected: &'static str,
    },
    /// A row with more or fewer fields than the header.
    #[error("the row has {found} fields (expected {expected}, as many as the header)")]
    RowLength { found: usize, expected: usize },
    /// Time not strictly increasing.
    #[error("time {time} µs is not after the previous sample's {previous} µs on line {previous_line} (expected strictly increasing times)")]
    TimeNotIncreasing {
        time: f64,
        previous: f64,
        previous_line: usize,
    },
    /// A CSV syntax error reported by the csv crate.
    #[error("malformed CSV: {message}")]
    CsvSyntax { message: String },
    /// Traces that cannot be written (the loader would reject them).
    #[error("cannot write traces: {0}")]
    InvalidTraces(#[source] TracesError),
}

/// Why a `Traces` value (`io::traces`) is not a valid set of recordings (checked before writing).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TracesError {
    #[error("no samples")]
    NoSamples,
    #[error("no sensor columns")]
    NoSensors,
    #[error("{beads} sensor beads but {columns} force columns")]
    ColumnCount { beads: usize, columns: usize },
    #[error("column bead_{bead} has {len} samples, time_us has {expected}")]
    ColumnLength {
        bead: usize,
        len: usize,
        expected: usize,
    },
    #[error("sensor bead 0 is the striker (expected a bead >= 1)")]
    ZeroBead,
    #[error("sensor bead {0} appears twice")]
    DuplicateBead(usize),
    #[error("sample {index} of {column} is {value} (expected a finite number)")]
    NonFinite {
        column: String,
        index: usize,
        value: f64,
    },
    #[error("time_us[{index}] = {time} is not after time_us[{}] (expected strictly increasing times)", index.saturating_sub(1))]
    TimeNotIncreasing { index: usize, time: f64 },
}

fn unknown_key_message(
    key: &str,
    section: Option<&str>,
    suggestion: Option<&str>,
    expected: &[&str],
    material_key: bool,
) -> String {
    let mut m = format!("unknown key `{key}`");
    if let Some(s) = section {
        m.push_str(&format!(" in [{s}]"));
    }
    if material_key {
        m.push_str(" at the top level: it belongs in a [material] table (given instead of `material = \"<preset>\"`)");
    } else if let Some(s) = suggestion {
        m.push_str(&format!(" (did you mean `{s}`?)"));
    } else {
        m.push_str(&format!(" (expected one of: {})", expected.join(", ")));
    }
    m
}

/// A cell or value quoted for a message: at most 40 characters, control characters escaped.
pub(crate) fn quote(text: &str) -> String {
    const MAX: usize = 40;
    if text.chars().count() > MAX {
        let head: String = text.chars().take(MAX).collect();
        format!("{head:?}…")
    } else {
        format!("{text:?}")
    }
}
