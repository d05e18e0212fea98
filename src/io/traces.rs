//! Traces: force recordings at sensor beads, read from and written to CSV.
//!
//! Layout: a header `time_us,bead_<n>,bead_<m>,...` (n = the sensor's bead index in the chain,
//! 1..=N), then one row per sample: the time in µs from the striker's first contact, then the
//! force in N at each sensor. Sampling may be uneven; times must be finite and strictly
//! increasing (they may be negative: pre-trigger samples).

use super::error::{quote, LoadError, LoadErrorKind, TracesError};
use crate::chain::simulate::Simulation;
use nalgebra::DMatrix;
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

/// Force recordings at a few sensor beads, on a common time base.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Traces {
    /// Sample times (µs after the striker's first contact), strictly increasing.
    pub time_us: Vec<f64>,
    /// Sensor bead of each column (1..=N), in file order.
    pub beads: Vec<usize>,
    /// `forces[k][i]`: force (N) at sensor `beads[k]` at `time_us[i]`.
    pub forces: Vec<Vec<f64>>,
}

const TIME_HEADER: &str = "time_us";
const TIME_EXPECTED: &str = "a time in µs";
const FORCE_EXPECTED: &str = "a force in N";

impl Traces {
    /// Number of samples (rows).
    pub fn n_samples(&self) -> usize {
        self.time_us.len()
    }

    /// Number of sensors (force columns).
    pub fn n_sensors(&self) -> usize {
        self.beads.len()
    }

    /// The recording at sensor bead `bead`, if there is one.
    pub fn column(&self, bead: usize) -> Option<&[f64]> {
        let k = self.beads.iter().position(|&b| b == bead)?;
        self.forces.get(k).map(Vec::as_slice)
    }

    /// The sensors in file order: `(bead, forces)`.
    pub fn iter(&self) -> impl Iterator<Item = (usize, &[f64])> + '_ {
        self.beads
            .iter()
            .zip(&self.forces)
            .map(|(&b, f)| (b, f.as_slice()))
    }

    /// Checks what the loader checks (except the chain length): at least one sample and one
    /// sensor, columns as long as `time_us`, distinct sensor beads ≥ 1, finite values, strictly
    /// increasing times.
    pub fn validate(&self) -> Result<(), TracesError> {
        if self.time_us.is_empty() {
            return Err(TracesError::NoSamples);
        }
        if self.beads.is_empty() {
            return Err(TracesError::NoSensors);
        }
        if self.beads.len() != self.forces.len() {
            return Err(TracesError::ColumnCount {
                beads: self.beads.len(),
                columns: self.forces.len(),
            });
        }
        let mut seen = std::collections::HashSet::new();
        for (bead, col) in self.iter() {
            if bead == 0 {
                return Err(TracesError::ZeroBead);
            }
            if !seen.insert(bead) {
                return Err(TracesError::DuplicateBead(bead));
            }
            if col.len() != self.time_us.len() {
                return Err(TracesError::ColumnLength {
                    bead,
                    len: col.len(),
                    expected: self.time_us.len(),
                });
            }
            if let Some((index, &value)) = col.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(TracesError::NonFinite {
                    column: format!("bead_{bead}"),
                    index,
                    value,
                });
            }
        }
        if let Some((index, &value)) = self
            .time_us
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(TracesError::NonFinite {
                column: TIME_HEADER.to_string(),
                index,
                value,
            });
        }
        for (i, w) in self.time_us.windows(2).enumerate() {
            if let [a, b] = w {
                if b <= a {
                    return Err(TracesError::TimeNotIncreasing {
                        index: i + 1,
                        time: *b,
                    });
                }
            }
        }
        Ok(())
    }

    /// The CSV text of valid traces (one `\n`-terminated line per row).
    fn render(&self) -> String {
        let mut w = csv_writer();
        let header =
            std::iter::once(TIME_HEADER.to_string()).chain(self.beads.iter().map(bead_column));
        write_row(&mut w, header);
        for (i, t) in self.time_us.iter().enumerate() {
            let forces = self
                .forces
                .iter()
                .map(|col| col.get(i).copied().unwrap_or(f64::NAN));
            write_row(&mut w, std::iter::once(*t).chain(forces).map(number));
        }
        into_text(w)
    }

    /// Writes the CSV layout the loader reads. Numbers are written with `{}` (the shortest
    /// representation that parses back to the same `f64`), so a write → load round trip is exact.
    /// Traces that fail [`Traces::validate`] are refused (`InvalidInput`).
    pub fn write_csv_to<W: Write>(&self, mut w: W) -> std::io::Result<()> {
        self.validate()
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
        w.write_all(self.render().as_bytes())?;
        w.flush()
    }

    /// The CSV text (see [`Traces::write_csv_to`]).
    pub fn to_csv_string(&self) -> Result<String, TracesError> {
        self.validate()?;
        Ok(self.render())
    }

    /// Writes the traces to a CSV file (see [`Traces::write_csv_to`]).
    pub fn write_csv(&self, path: &Path) -> Result<(), LoadError> {
        self.validate()
            .map_err(|e| LoadError::new(path, LoadErrorKind::InvalidTraces(e)))?;
        let file = std::fs::File::create(path)
            .map_err(|e| LoadError::new(path, LoadErrorKind::Write(e)))?;
        self.write_csv_to(std::io::BufWriter::new(file))
            .map_err(|e| LoadError::new(path, LoadErrorKind::Write(e)))
    }

    /// Parses CSV bytes (the content of `path`, which is only used in messages) for a chain of
    /// `n_beads` beads.
    pub fn parse_csv(bytes: &[u8], path: &Path, n_beads: usize) -> Result<Traces, LoadError> {
        parse(bytes, path, n_beads)
    }
}

/// Reads and parses a traces CSV for a chain of `n_beads` beads (sensors must be in 1..=n_beads).
pub fn load_traces(path: &Path, n_beads: usize) -> Result<Traces, LoadError> {
    let bytes = super::load::read_file(path)?;
    parse(&bytes, path, n_beads)
}

/// The traces layout of a simulation (`time_us,bead_<n>,...`), followed, when it has them, by
/// the sensitivities `dalpha_bead_<n>,...,dgamma_bead_<n>,...` (∂F/∂α and ∂F/∂γ, N per unit
/// parameter) and, when the simulation has it, `dvelocity_bead_<n>,...` (∂F/∂v, N per m/s):
/// what `granfit simulate` writes. Without sensitivities this is
/// [`Traces::to_csv_string`] of the simulated forces.
pub fn simulation_csv(sim: &Simulation) -> Result<String, TracesError> {
    let columns = |m: &DMatrix<f64>| -> Vec<Vec<f64>> {
        (0..m.ncols())
            .map(|j| m.column(j).iter().copied().collect())
            .collect()
    };
    let traces = Traces {
        time_us: sim.times_us.clone(),
        beads: sim.sensors.clone(),
        forces: columns(&sim.force),
    };
    let (Some(da), Some(dg)) = (&sim.dforce_dalpha, &sim.dforce_dgamma) else {
        return traces.to_csv_string();
    };
    let mut w = csv_writer();
    let named = |prefix: &'static str| {
        sim.sensors
            .iter()
            .map(move |b| format!("{prefix}{}", bead_column(b)))
    };
    let dv = sim.dforce_dvelocity.as_ref();
    let header = std::iter::once(TIME_HEADER.to_string())
        .chain(named(""))
        .chain(named("dalpha_"))
        .chain(named("dgamma_"))
        .chain(dv.into_iter().flat_map(|_| named("dvelocity_")));
    write_row(&mut w, header);
    let blocks: Vec<&DMatrix<f64>> = [&sim.force, da, dg].into_iter().chain(dv).collect();
    for (i, t) in sim.times_us.iter().enumerate() {
        let values = blocks
            .iter()
            .flat_map(|m| m.row(i).iter().copied().collect::<Vec<_>>());
        write_row(&mut w, std::iter::once(*t).chain(values).map(number));
    }
    Ok(into_text(w))
}

/// The header of sensor `bead`'s column.
fn bead_column(bead: &usize) -> String {
    format!("bead_{bead}")
}

/// A number as the files write it: `{}`, the shortest text that parses back to the same `f64`.
fn number(x: f64) -> String {
    x.to_string()
}

/// A CSV writer into memory; lines end with `\n`.
fn csv_writer() -> csv::Writer<Vec<u8>> {
    csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new())
}

fn write_row(w: &mut csv::Writer<Vec<u8>>, fields: impl IntoIterator<Item = String>) {
    // Writing to memory cannot fail, and every row of a file has as many fields as its header.
    w.write_record(fields.into_iter().collect::<Vec<_>>())
        .expect("writing CSV to memory");
}

fn into_text(w: csv::Writer<Vec<u8>>) -> String {
    let bytes = w.into_inner().expect("flushing CSV to memory");
    String::from_utf8(bytes).expect("numbers and column names are UTF-8")
}

/// A field's text, or an error if it is binary or not UTF-8.
pub(super) fn field_text<'a>(
    field: &'a [u8],
    path: &Path,
    line: impl Fn() -> Option<usize>,
    col: usize,
) -> Result<&'a str, LoadError> {
    if field.contains(&0) {
        return Err(LoadError::new(path, LoadErrorKind::Binary).at(line(), Some(col)));
    }
    std::str::from_utf8(field).map_err(|e| {
        let byte = field.get(e.valid_up_to()).copied().unwrap_or(0);
        LoadError::new(path, LoadErrorKind::InvalidUtf8 { byte }).at(line(), Some(col))
    })
}

/// Parses `bead_<n>`: `Some(n)` for ASCII digits after the prefix (n may be 0; range is checked
/// by the caller), `None` otherwise.
pub(super) fn parse_bead_name(name: &str) -> Option<usize> {
    let digits = name.strip_prefix("bead_")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// 1-based line of the record that starts at (or after blank lines from) byte `offset`.
/// A line ends with `\n`, `\r\n` or a lone `\r`.
pub(super) fn line_at(bytes: &[u8], offset: usize) -> usize {
    let mut start = offset.min(bytes.len());
    while let Some(b'\r' | b'\n') = bytes.get(start) {
        start += 1;
    }
    let head = bytes.get(..start).unwrap_or(bytes);
    let mut line = 1;
    let mut iter = head.iter().peekable();
    while let Some(&b) = iter.next() {
        match b {
            b'\n' => line += 1,
            b'\r' if iter.peek() != Some(&&b'\n') => line += 1,
            _ => {}
        }
    }
    line
}

fn parse(bytes: &[u8], path: &Path, n_beads: usize) -> Result<Traces, LoadError> {
    let err = |kind| LoadError::new(path, kind);
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(err(LoadErrorKind::EmptyCsv));
    }
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let mut record = csv::ByteRecord::new();
    // csv's own line numbers skip blank lines, so lines are counted here, from the byte offset
    // where a record starts (only when an error is reported).
    let line_of = |r: &csv::ByteRecord| {
        r.position()
            .and_then(|p| usize::try_from(p.byte()).ok())
            .map(|offset| line_at(bytes, offset))
    };
    let csv_err = |e: csv::Error| {
        let line = e
            .position()
            .and_then(|p| usize::try_from(p.byte()).ok())
            .map(|offset| line_at(bytes, offset));
        err(LoadErrorKind::CsvSyntax {
            message: e.to_string(),
        })
        .at_line(line)
    };

    // ---- header ----
    loop {
        if !reader.read_byte_record(&mut record).map_err(csv_err)? {
            return Err(err(LoadErrorKind::EmptyCsv));
        }
        // Lines of blank space before the header are skipped.
        if !(record.len() == 1 && record.get(0).is_some_and(|f| f.is_empty())) {
            break;
        }
    }
    let header_line = line_of(&record);
    let mut names: Vec<String> = Vec::with_capacity(record.len());
    let mut beads: Vec<usize> = Vec::new();
    let mut first_col: HashMap<usize, usize> = HashMap::new();
    for (i, field) in record.iter().enumerate() {
        let col = i + 1;
        let name = field_text(field, path, || header_line, col)?;
        let at = |kind| err(kind).at(header_line, Some(col));
        if col == 1 {
            if name != TIME_HEADER {
                return Err(at(LoadErrorKind::BadFirstColumn { found: quote(name) }));
            }
        } else {
            let Some(bead) = parse_bead_name(name) else {
                return Err(at(LoadErrorKind::BadColumnName { found: quote(name) }));
            };
            if let Some(&first) = first_col.get(&bead) {
                return Err(at(LoadErrorKind::DuplicateColumn {
                    name: name.to_string(),
                    first,
                })
                .in_column(name));
            }
            if bead == 0 || bead > n_beads {
                return Err(at(LoadErrorKind::SensorOutOfRange { bead, n_beads }).in_column(name));
            }
            first_col.insert(bead, col);
            beads.push(bead);
        }
        names.push(name.to_string());
    }
    if beads.is_empty() {
        return Err(err(LoadErrorKind::NoSensorColumns).at_line(header_line));
    }
    let n_fields = names.len();

    // ---- data ----
    let mut time_us = Vec::new();
    let mut forces: Vec<Vec<f64>> = vec![Vec::new(); beads.len()];
    let mut previous: Option<(f64, Option<usize>)> = None;
    while reader.read_byte_record(&mut record).map_err(csv_err)? {
        // A line of blank space only is skipped.
        if record.len() == 1 && record.get(0).is_some_and(|f| f.is_empty()) {
            continue;
        }
        if record.len() != n_fields {
            let line = line_of(&record);
            let column = (record.len() > n_fields).then_some(n_fields + 1);
            return Err(err(LoadErrorKind::RowLength {
                found: record.len(),
                expected: n_fields,
            })
            .at(line, column));
        }
        for (i, (field, name)) in record.iter().zip(&names).enumerate() {
            let col = i + 1;
            let at = |kind| {
                err(kind)
                    .at(line_of(&record), Some(col))
                    .in_column(name.as_str())
            };
            let text = field_text(field, path, || line_of(&record), col)?;
            let expected = if col == 1 {
                TIME_EXPECTED
            } else {
                FORCE_EXPECTED
            };
            let value: f64 = text.parse().map_err(|_| {
                at(LoadErrorKind::NotANumber {
                    cell: quote(text),
                    expected,
                })
            })?;
            if !value.is_finite() {
                return Err(at(LoadErrorKind::NonFinite {
                    cell: quote(text),
                    expected,
                }));
            }
            if col == 1 {
                if let Some((prev, prev_offset)) = previous {
                    if value <= prev {
                        return Err(at(LoadErrorKind::TimeNotIncreasing {
                            time: value,
                            previous: prev,
                            previous_line: prev_offset.map_or(0, |o| line_at(bytes, o)),
                        }));
                    }
                }
                let offset = record
                    .position()
                    .and_then(|p| usize::try_from(p.byte()).ok());
                previous = Some((value, offset));
                time_us.push(value);
            } else if let Some(column) = forces.get_mut(i - 1) {
                column.push(value);
            }
        }
    }
    if time_us.is_empty() {
        return Err(err(LoadErrorKind::NoData));
    }
    Ok(Traces {
        time_us,
        beads,
        forces,
    })
}
