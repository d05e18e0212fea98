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
    TracesNotFound {
        /// The `traces` value as the manifest gives it.
        given: String,
        /// `given` joined to the manifest's folder.
        resolved: PathBuf,
    },
    /// A NUL byte: the file is binary, not text.
    #[error("contains a NUL byte: this looks like a binary file (expected UTF-8 text)")]
    Binary,
    /// Bytes that are not UTF-8.
    #[error("invalid UTF-8 (byte 0x{byte:02x}): expected UTF-8 text")]
    InvalidUtf8 {
        /// The first byte that is not valid UTF-8.
        byte: u8,
    },

    // ---- manifest ----
    /// Not TOML; `message` is the toml crate's own message (with its line and column).
    #[error("not valid TOML: {message}")]
    Toml {
        /// 1-based line of the error's start, when toml gives a position.
        line: Option<usize>,
        /// 1-based character column of the error's start, when toml gives a position.
        column: Option<usize>,
        /// toml's message, each quoted line cut to 120 characters.
        message: String,
    },
    /// A required key is absent.
    #[error("missing key `{key}` (expected {expected})")]
    MissingKey {
        /// The key, qualified by its table (`material.mass_g`).
        key: String,
        /// What the key should hold.
        expected: &'static str,
    },
    /// A key has a value of the wrong TOML type.
    #[error("`{key}` = {value} has the wrong type: expected {expected}, found {found}")]
    WrongType {
        /// The key, qualified by its table.
        key: String,
        /// The value as written (one line, at most 40 characters).
        value: String,
        /// What the key should hold.
        expected: &'static str,
        /// The TOML type found (`a string`, `an integer`, …).
        found: &'static str,
    },
    /// A key the manifest format does not know.
    #[error("{}", unknown_key_message(key, section.as_deref(), suggestion.as_deref(), expected, *material_key))]
    UnknownKey {
        /// The key as written, not qualified.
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
        /// The name given.
        name: String,
        /// The closest preset name, when close enough to be a typo.
        suggestion: Option<String>,
        /// The preset names.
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
        /// The key, qualified by its table.
        key: String,
        /// The value as written.
        value: String,
        /// The range it must be in.
        expected: &'static str,
    },
    /// A value of the right type that is still unusable (an empty name or path).
    #[error("`{key}` = {value} is invalid (expected {expected})")]
    InvalidValue {
        /// The key, qualified by its table.
        key: String,
        /// The value as written, or why it is unusable.
        value: String,
        /// What the key should hold.
        expected: &'static str,
    },

    /// A bead number (a `[sensors.bead_<n>]` table, a `[traces.columns]` value) outside the chain.
    #[error("`{key}` names bead {bead}, which is not in the chain (expected a sensor bead in 1..={n_beads}; bead 0 is the striker)")]
    BeadOutOfRange {
        /// The key, qualified by its table (`traces.columns.CH1`, `sensors.bead_25`).
        key: String,
        /// The bead number given (as written: it may be 0 or negative).
        bead: i64,
        /// Beads in the chain, striker excluded (the manifest's `beads`).
        n_beads: usize,
    },
    /// A `[sensors.<name>]` table whose name is not `bead_<n>`.
    #[error("[{key}] is not a sensor table (expected [sensors.bead_<n>] with n a sensor bead in 1..={n_beads})")]
    BadSensorTable {
        /// The table's key, qualified (`sensors.<name>`).
        key: String,
        /// Beads in the chain, striker excluded.
        n_beads: usize,
    },
    /// Two `[sensors]` tables for the same bead (`bead_9` and `bead_09`).
    #[error("[{key}] is bead {bead} again (already [{first}]; expected one table per sensor)")]
    DuplicateSensorTable {
        /// The second table's key, qualified.
        key: String,
        /// The first table's key for the same bead, qualified.
        first: String,
        /// The bead both name.
        bead: usize,
    },
    /// A `[sensors.bead_<n>]` table for a bead the traces do not record.
    #[error("[{key}]: bead {bead} is not recorded (the traces record bead{} {}; expected a table per recorded sensor)",
        if recorded.len() == 1 { "" } else { "s" },
        recorded.iter().map(|b| b.to_string()).collect::<Vec<_>>().join(", "))]
    SensorNotRecorded {
        /// The table's key (`sensors.bead_<n>`).
        key: String,
        /// The bead the table names.
        bead: usize,
        /// The beads the traces record.
        recorded: Vec<usize>,
    },
    /// A sensor bead mapped to two columns of an oscilloscope file.
    #[error("`{key}` = {bead}: bead {bead} is already mapped by `{first}` (expected each sensor bead once)")]
    BeadMappedTwice {
        /// The second `[traces.columns]` key, qualified.
        key: String,
        /// The first key mapping the same bead, qualified.
        first: String,
        /// The bead both map.
        bead: usize,
    },
    /// A `[traces.n_per_v]` / `[traces.offset]` entry for a column `[traces.columns]` does not map.
    #[error("`{key}`: column {} is not mapped in [traces.columns] (mapped: {}){}",
        quote(column), mapped.join(", "),
        suggestion.as_ref().map(|s| format!(" (did you mean {}?)", quote(s))).unwrap_or_default())]
    UnmappedColumn {
        /// The entry's key, qualified (`traces.n_per_v.CH3`).
        key: String,
        /// The column the entry names.
        column: String,
        /// The columns that are mapped to sensors.
        mapped: Vec<String>,
        /// The closest mapped column, when close enough to be a typo.
        suggestion: Option<String>,
    },

    // ---- campaigns (a campaign file and its shots table) ----
    /// A shots table without rows (or without even a header).
    #[error(
        "the shots table has no shots (expected a header `name,traces,...` and one row per shot)"
    )]
    NoShots,
    /// A shots table whose header has no `name` column.
    #[error("the header has no `name` column (expected `name` and, e.g., `traces`, `impact_velocity_m_s`)")]
    NoNameColumn,
    /// A shots-table column that is not a manifest key a shot may set.
    #[error("unknown column {}{} (expected one of: {})", quote(column),
        suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default(),
        expected.join(", "))]
    UnknownColumn {
        /// The header field as written.
        column: String,
        /// The closest allowed column, when close enough to be a typo.
        suggestion: Option<String>,
        /// The columns allowed.
        expected: &'static [&'static str],
    },
    /// The same shot name twice in a shots table.
    #[error("shot \"{name}\" is already on line {first_line} (expected each shot name once)")]
    DuplicateShot {
        /// The name.
        name: String,
        /// The 1-based line of its first row.
        first_line: usize,
    },
    /// `campaign.toml#NAME` names no shot of the campaign.
    #[error("no shot \"{name}\" in the campaign{} (shots: {})",
        suggestion.as_ref().map(|s| format!(" (did you mean \"{s}\"?)")).unwrap_or_default(),
        list_names(shots))]
    NoSuchShot {
        /// The name asked for.
        name: String,
        /// The closest shot name, when close enough to be a typo.
        suggestion: Option<String>,
        /// The campaign's shots.
        shots: Vec<String>,
    },
    /// One experiment was asked for, and the file is a campaign of several.
    #[error("a campaign of {} shots: name one as <campaign file>#<name> (shots: {})", shots.len(), list_names(shots))]
    ShotNeeded {
        /// The campaign's shots.
        shots: Vec<String>,
    },

    // ---- oscilloscope files ([traces] table) ----
    /// A column the manifest's `[traces]` table names is not in the file's header.
    #[error("no column {} (named by `{key}` in the manifest); the header has {}{}",
        quote(column), available.iter().map(|c| quote(c)).collect::<Vec<_>>().join(", "),
        suggestion.as_ref().map(|s| format!(" (did you mean {}?)", quote(s))).unwrap_or_default())]
    MissingColumn {
        /// The manifest key naming the column, qualified (`traces.time_column`).
        key: String,
        /// The column as the manifest names it (a header name or a 1-based number).
        column: String,
        /// The header's column names.
        available: Vec<String>,
        /// The closest header name, when close enough to be a typo.
        suggestion: Option<String>,
    },
    /// No line of the file holds every column the `[traces]` table names by header.
    #[error("no header row names the columns {} (expected a row with them before the data; or set `traces.skip_lines`)",
        columns.iter().map(|c| quote(c)).collect::<Vec<_>>().join(", "))]
    HeaderNotFound {
        /// The column names the `[traces]` table uses.
        columns: Vec<String>,
    },
    /// Two keys of the `[traces]` table name the same column.
    #[error(
        "`{key}` and `{first}` both name column {} (expected one use per column)",
        quote(column)
    )]
    ColumnMappedTwice {
        /// The second key naming the column.
        key: String,
        /// The first key naming it.
        first: String,
        /// The column's header name (`column <n>`, 1-based, past the header's end).
        column: String,
    },
    /// A data row too short to hold a mapped column.
    #[error("the row has {found} field{} (expected at least {needed}: {} is field {needed})",
        if *found == 1 { "" } else { "s" }, quote(column))]
    ShortRow {
        /// Fields in the row.
        found: usize,
        /// Fields needed: the 1-based number of the first mapped column past the row's end.
        needed: usize,
        /// That column's header name.
        column: String,
    },
    /// `time_start` / `time_increment` name a column that holds no number before the data.
    #[error("column {} holds no number for `{key}` (expected it in a row between the header and the first sample, as in Rigol's units row)", quote(column))]
    MissingTimeParameter {
        /// The key (`traces.time_start` or `traces.time_increment`).
        key: String,
        /// The header name of the column it names.
        column: String,
    },

    // ---- traces CSV ----
    /// Nothing (or only blank space) in the CSV file.
    #[error("the traces file is empty (expected a header `time_us,bead_<n>,...` and data rows)")]
    EmptyCsv,
    /// A header but no data rows.
    #[error("the traces file has a header but no data rows (expected one row per sample)")]
    NoData,
    /// The first header field is not `time_us`.
    #[error("the first column is {found} (expected `time_us`, the time in µs)")]
    BadFirstColumn {
        /// The first header field, quoted.
        found: String,
    },
    /// The header has `time_us` only.
    #[error("no sensor columns (expected `time_us,bead_<n>,...` with at least one `bead_<n>`)")]
    NoSensorColumns,
    /// A header field that is not `bead_<n>` with n a positive integer.
    #[error("{found} is not a sensor column (expected `bead_<n>` with n a positive integer)")]
    BadColumnName {
        /// The header field, quoted.
        found: String,
    },
    /// The same sensor twice.
    #[error("duplicate column {name} (already column {first})")]
    DuplicateColumn {
        /// The column's header name.
        name: String,
        /// The 1-based field number of the first column for the same bead.
        first: usize,
    },
    /// A sensor bead that is not in the chain.
    #[error(
        "sensor bead {bead} is not in the chain (expected 1..={n_beads}; bead 0 is the striker)"
    )]
    SensorOutOfRange {
        /// The bead the column names.
        bead: usize,
        /// Beads in the chain, striker excluded (the manifest's `beads`).
        n_beads: usize,
    },
    /// A cell that does not parse as a number.
    #[error("{cell} is not a number (expected {expected})")]
    NotANumber {
        /// The cell's text, quoted (at most 40 characters).
        cell: String,
        /// What the cell should hold (a time in µs, a force in N, …).
        expected: &'static str,
    },
    /// NaN or ±infinity.
    #[error("{cell} is not finite (expected {expected})")]
    NonFinite {
        /// The cell's text, quoted (at most 40 characters).
        cell: String,
        /// What the cell should hold.
        expected: &'static str,
    },
    /// A row with more or fewer fields than the header.
    #[error("the row has {found} fields (expected {expected}, as many as the header)")]
    RowLength {
        /// Fields in the row.
        found: usize,
        /// Fields in the header.
        expected: usize,
    },
    /// Time not strictly increasing.
    #[error("time {time} µs is not after the previous sample's {previous} µs on line {previous_line} (expected strictly increasing times)")]
    TimeNotIncreasing {
        /// This row's time (µs).
        time: f64,
        /// The previous data row's time (µs).
        previous: f64,
        /// The previous data row's 1-based line (0 when unknown).
        previous_line: usize,
    },
    /// A CSV syntax error reported by the csv crate.
    #[error("malformed CSV: {message}")]
    CsvSyntax {
        /// The csv crate's message.
        message: String,
    },
    /// Traces that cannot be written (the loader would reject them).
    #[error("cannot write traces: {0}")]
    InvalidTraces(#[source] TracesError),
}

/// Why a `Traces` value (`io::traces`) is not a valid set of recordings (checked before writing).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TracesError {
    /// `time_us` is empty.
    #[error("no samples")]
    NoSamples,
    /// No sensor bead.
    #[error("no sensor columns")]
    NoSensors,
    /// As many sensor beads as force columns are needed.
    #[error("{beads} sensor beads but {columns} force columns")]
    ColumnCount {
        /// Sensor beads.
        beads: usize,
        /// Force columns.
        columns: usize,
    },
    /// A force column not as long as `time_us`.
    #[error("column bead_{bead} has {len} samples, time_us has {expected}")]
    ColumnLength {
        /// The column's bead.
        bead: usize,
        /// Its samples.
        len: usize,
        /// Samples in `time_us`.
        expected: usize,
    },
    /// Sensor bead 0, the striker.
    #[error("sensor bead 0 is the striker (expected a bead >= 1)")]
    ZeroBead,
    /// A sensor bead given twice.
    #[error("sensor bead {0} appears twice")]
    DuplicateBead(usize),
    /// NaN or ±infinity in a column.
    #[error("sample {index} of {column} is {value} (expected a finite number)")]
    NonFinite {
        /// The column's header (`time_us`, `bead_<n>`).
        column: String,
        /// 0-based sample index.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A time not after the one before it.
    #[error("time_us[{index}] = {time} is not after time_us[{}] (expected strictly increasing times)", index.saturating_sub(1))]
    TimeNotIncreasing {
        /// 0-based index of the sample (≥ 1).
        index: usize,
        /// Its time (µs).
        time: f64,
    },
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

/// Shot names for a message: the first eight, then how many more.
fn list_names(names: &[String]) -> String {
    const SHOWN: usize = 8;
    let mut s = names
        .iter()
        .take(SHOWN)
        .map(String::as_str)
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        s.push_str(&format!(", … {} more", names.len() - SHOWN));
    }
    s
}
