//! The columns of an oscilloscope's file: the ones the `[traces]` table refers to, the header
//! row that names them, and where each is (time, time parameters, sensors).

use super::source::{blank, Source};
use super::spec::{is_number_ref, toml_key, ColumnKey, ScopeFormat, TimeParam, ROW_INDEX};
use crate::io::error::{LoadError, LoadErrorKind};
use crate::io::fields::parse_bead_name;
use crate::io::suggest::did_you_mean;
use std::collections::BTreeMap;

/// What a column reference is for.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Role {
    Time,
    Start,
    Increment,
    Bead,
    Scale,
    Offset,
}

impl Role {
    /// `time_start` or `time_increment`, or the time column.
    fn is_time(self) -> bool {
        matches!(self, Role::Time | Role::Start | Role::Increment)
    }
}

/// Where a column reference is used in the manifest (for messages) and what it says.
pub(super) struct Ref {
    role: Role,
    key: String,
    column: String,
    /// A column number only (the default time column, an integer `time_column`), never a name.
    by_index: bool,
}

impl Ref {
    fn new(role: Role, key: String, column: &str, by_index: bool) -> Ref {
        Ref {
            role,
            key,
            column: column.to_string(),
            by_index,
        }
    }

    /// The columns `format` refers to: the time column (unless the row's number), the time
    /// parameters' columns, `[traces.columns]`'s keys, or (without it) the keys of
    /// `[traces.n_per_v]` and `[traces.offset]`.
    pub fn all(format: &ScopeFormat) -> Vec<Ref> {
        let mut refs: Vec<Ref> = Vec::new();
        let time = match &format.time_column {
            None => Some(("1".to_string(), true)),
            Some(ColumnKey::Number(n)) => Some((n.to_string(), true)),
            Some(ColumnKey::Name(n)) if n == ROW_INDEX => None,
            Some(ColumnKey::Name(n)) => Some((n.clone(), false)),
        };
        if let Some((c, by_index)) = time {
            refs.push(Ref::new(
                Role::Time,
                "traces.time_column".into(),
                &c,
                by_index,
            ));
        }
        for (role, key, p) in [
            (Role::Start, "time_start", &format.time_start),
            (Role::Increment, "time_increment", &format.time_increment),
        ] {
            if let Some(TimeParam::Column(c)) = p {
                refs.push(Ref::new(role, format!("traces.{key}"), c, false));
            }
        }
        for c in format.columns.keys() {
            let key = format!("traces.columns.{}", toml_key(c));
            refs.push(Ref::new(Role::Bead, key, c, false));
        }
        if format.columns.is_empty() {
            for (role, name, map) in [
                (Role::Scale, "n_per_v", &format.n_per_v),
                (Role::Offset, "offset", &format.offset),
            ] {
                for c in map.keys() {
                    let key = format!("traces.{name}.{}", toml_key(c));
                    refs.push(Ref::new(role, key, c, false));
                }
            }
        }
        refs
    }
}

/// The header row: its names (empty without one) and its line.
#[derive(Default)]
pub(super) struct Header {
    pub names: Vec<String>,
    pub line: Option<usize>,
}

impl Header {
    /// Column `col`'s name (`column <n>` past the header).
    pub fn name(&self, col: usize) -> String {
        self.names
            .get(col)
            .cloned()
            .unwrap_or_else(|| format!("column {}", col + 1))
    }

    /// Whether a name is `c` (exactly, or else ignoring ASCII case).
    fn has(&self, c: &str) -> bool {
        self.names.iter().any(|n| n == c) || self.names.iter().any(|n| n.eq_ignore_ascii_case(c))
    }
}

/// The names of a record's fields.
fn names_of(src: &Source, r: &csv::ByteRecord) -> Result<Vec<String>, LoadError> {
    (0..r.len())
        .map(|i| Ok(src.text(r, i)?.to_string()))
        .collect()
}

/// The header row (none with `header = false`) and the records read past it that may be data.
pub(super) fn read_header(
    src: &Source,
    reader: &mut csv::Reader<&[u8]>,
    format: &ScopeFormat,
    refs: &[Ref],
) -> Result<(Header, Vec<csv::ByteRecord>), LoadError> {
    if format.header == Some(false) {
        return Ok((Header::default(), Vec::new()));
    }
    if format.skip_lines.is_some() {
        let mut record = csv::ByteRecord::new();
        loop {
            if !src.next(reader, &mut record)? {
                return Err(src.error(LoadErrorKind::EmptyCsv));
            }
            if !blank(&record) {
                break;
            }
        }
        let header = Header {
            names: names_of(src, &record)?,
            line: Some(src.line(&record)),
        };
        return Ok((header, Vec::new()));
    }
    find_header(src, reader, refs, format.columns.is_empty())
}

/// The best-scoring row before the first data row (see the module doc), and the rows after it.
fn find_header(
    src: &Source,
    reader: &mut csv::Reader<&[u8]>,
    refs: &[Ref],
    auto_beads: bool,
) -> Result<(Header, Vec<csv::ByteRecord>), LoadError> {
    let mut record = csv::ByteRecord::new();
    let mut buffered: Vec<csv::ByteRecord> = Vec::new();
    let mut best: Option<(usize, Header)> = None;
    while src.next(reader, &mut record)? {
        if blank(&record) {
            continue;
        }
        let row = Header {
            names: names_of(src, &record)?,
            line: Some(src.line(&record)),
        };
        let first_number = row
            .names
            .iter()
            .find(|n| !n.is_empty())
            .is_some_and(|n| src.number(n).is_some());
        if first_number && best.is_some() {
            buffered.push(record.clone());
            break;
        }
        if let Some(score) = header_score(&row, refs, auto_beads).filter(|_| !first_number) {
            if best.as_ref().is_none_or(|(s, _)| score >= *s) {
                best = Some((score, row));
                buffered.clear();
                continue;
            }
        }
        if best.is_some() {
            buffered.push(record.clone());
        }
    }
    match best {
        Some((_, header)) => Ok((header, buffered)),
        None => Err(header_not_found(src, refs, auto_beads)),
    }
}

/// How many of the columns `refs` names (and `bead_<n>` headers) `row` holds; `None` when it
/// cannot be the header (a reference it cannot resolve, no `bead_<n>` when they are needed).
fn header_score(row: &Header, refs: &[Ref], auto_beads: bool) -> Option<usize> {
    let resolvable = refs.iter().all(|r| {
        (!r.by_index && row.has(&r.column))
            || (is_number_ref(&r.column)
                && r.column
                    .parse::<usize>()
                    .is_ok_and(|k| k <= row.names.len()))
    });
    let beads = row
        .names
        .iter()
        .filter(|n| parse_bead_name(n).is_some())
        .count();
    if !resolvable || (auto_beads && beads == 0) {
        return None;
    }
    let named = refs
        .iter()
        .filter(|r| !r.by_index && row.has(&r.column))
        .count();
    Some(named + beads)
}

/// No row names the columns: the error lists the names looked for.
fn header_not_found(src: &Source, refs: &[Ref], auto_beads: bool) -> LoadError {
    let mut columns: Vec<String> = refs
        .iter()
        .filter(|r| !r.by_index && !is_number_ref(&r.column))
        .map(|r| r.column.clone())
        .collect();
    if auto_beads {
        columns.push("bead_<n>".into());
    }
    src.error(LoadErrorKind::HeaderNotFound { columns })
}

/// One sensor column of the file.
pub(super) struct Sensor {
    pub col: usize,
    pub bead: usize,
    pub name: String,
    pub scale: Option<f64>,
    pub offset: Option<f64>,
}

/// A time parameter waiting for its column's value.
pub(super) struct Pending {
    pub key: &'static str,
    pub col: usize,
    pub name: String,
    pub value: Option<f64>,
}

/// Where the columns are.
pub(super) struct Layout {
    /// `None`: the time is the row's number.
    pub time_col: Option<usize>,
    pub pending: Vec<Pending>,
    /// In column order.
    pub sensors: Vec<Sensor>,
}

/// Resolves references against a header, each column claimed by one key at most.
struct Resolver<'a> {
    src: &'a Source<'a>,
    header: &'a Header,
    numbered: bool,
    used: BTreeMap<usize, String>,
}

impl Resolver<'_> {
    /// The 0-based column `r` names: by header name (exact, then ignoring ASCII case), then by
    /// 1-based number; without a header row, its number.
    fn resolve(&self, r: &Ref) -> Result<usize, LoadError> {
        if self.numbered {
            return Ok(r.column.parse::<usize>().unwrap_or(1).saturating_sub(1));
        }
        let names = &self.header.names;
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
        Err(self
            .src
            .error(LoadErrorKind::MissingColumn {
                key: r.key.clone(),
                column: r.column.clone(),
                available: names.clone(),
                suggestion: did_you_mean(&r.column, &refs).map(str::to_string),
            })
            .at_line(self.header.line))
    }

    /// Column `col` is `key`'s; an error if another key has it.
    fn claim(&mut self, col: usize, key: &str) -> Result<(), LoadError> {
        if let Some(first) = self.used.get(&col) {
            return Err(self
                .src
                .error(LoadErrorKind::ColumnMappedTwice {
                    key: key.to_string(),
                    first: first.clone(),
                    column: self.header.name(col),
                })
                .at(self.header.line, Some(col + 1)));
        }
        self.used.insert(col, key.to_string());
        Ok(())
    }
}

impl Layout {
    /// Finds every column `refs` names in `header`, for a chain of `n_beads` beads.
    pub fn resolve(
        src: &Source,
        format: &ScopeFormat,
        refs: &[Ref],
        header: &Header,
        n_beads: usize,
    ) -> Result<Layout, LoadError> {
        let mut columns = Resolver {
            src,
            header,
            numbered: format.header == Some(false),
            used: BTreeMap::new(),
        };
        let time_col = match refs.iter().find(|r| r.role == Role::Time) {
            Some(r) => {
                let c = columns.resolve(r)?;
                columns.claim(c, "traces.time_column")?;
                Some(c)
            }
            None => None,
        };
        let mut pending = Vec::new();
        for r in refs
            .iter()
            .filter(|r| matches!(r.role, Role::Start | Role::Increment))
        {
            let col = columns.resolve(r)?;
            pending.push(Pending {
                key: if r.role == Role::Start {
                    "time_start"
                } else {
                    "time_increment"
                },
                col,
                name: header.name(col),
                value: None,
            });
        }
        let mut sensors = if format.columns.is_empty() {
            bead_headers(src, header, time_col, n_beads)?
        } else {
            mapped_sensors(&mut columns, format, refs)?
        };
        if format.columns.is_empty() {
            calibrate(&columns, format, refs, &mut sensors)?;
        }
        sensors.sort_by_key(|s| s.col);
        Ok(Layout {
            time_col,
            pending,
            sensors,
        })
    }
}

/// Without `[traces.columns]`: every `bead_<n>` header (but the time column) is bead n.
fn bead_headers(
    src: &Source,
    header: &Header,
    time_col: Option<usize>,
    n_beads: usize,
) -> Result<Vec<Sensor>, LoadError> {
    let mut sensors = Vec::new();
    let mut first_col: BTreeMap<usize, usize> = BTreeMap::new();
    for (i, name) in header.names.iter().enumerate() {
        if Some(i) == time_col {
            continue;
        }
        let Some(bead) = parse_bead_name(name) else {
            continue;
        };
        let at = |kind| {
            src.error(kind)
                .at(header.line, Some(i + 1))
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
        return Err(src
            .error(LoadErrorKind::NoSensorColumns)
            .at_line(header.line));
    }
    Ok(sensors)
}

/// Without `[traces.columns]`: the calibrations of `bead_<n>` columns, each for a sensor.
fn calibrate(
    columns: &Resolver,
    format: &ScopeFormat,
    refs: &[Ref],
    sensors: &mut [Sensor],
) -> Result<(), LoadError> {
    for r in refs.iter().filter(|r| !r.role.is_time()) {
        let col = columns.resolve(r)?;
        let Some(s) = sensors.iter_mut().find(|s| s.col == col) else {
            let mapped: Vec<String> = sensors.iter().map(|s| s.name.clone()).collect();
            return Err(columns
                .src
                .error(LoadErrorKind::UnmappedColumn {
                    key: r.key.clone(),
                    column: r.column.clone(),
                    mapped,
                    suggestion: None,
                })
                .at_line(columns.header.line));
        };
        if r.role == Role::Scale {
            s.scale = format.n_per_v.get(&r.column).copied();
        } else {
            s.offset = format.offset.get(&r.column).copied();
        }
    }
    Ok(())
}

/// With `[traces.columns]`: its columns, each claimed once, with their calibrations.
fn mapped_sensors(
    columns: &mut Resolver,
    format: &ScopeFormat,
    refs: &[Ref],
) -> Result<Vec<Sensor>, LoadError> {
    let mut sensors = Vec::new();
    for r in refs.iter().filter(|r| r.role == Role::Bead) {
        let col = columns.resolve(r)?;
        columns.claim(col, &r.key)?;
        sensors.push(Sensor {
            col,
            bead: format.columns[&r.column],
            name: columns.header.name(col),
            scale: format.n_per_v.get(&r.column).copied(),
            offset: format.offset.get(&r.column).copied(),
        });
    }
    Ok(sensors)
}
