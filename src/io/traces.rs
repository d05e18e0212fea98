//! Traces: force recordings at sensor beads, read from and written to CSV.
//!
//! Layout: a header `time_us,bead_<n>,bead_<m>,...` (n = the sensor's bead index in the chain,
//! 1..=N), then one row per sample: the time in µs from the striker's first contact, then the
//! force in N at each sensor. Sampling may be uneven; times must be finite and strictly
//! increasing (they may be negative: pre-trigger samples).

use super::error::{quote, LoadError, LoadErrorKind, TracesError};
use super::fields::{field_text, line_at, parse_bead_name};
use super::files::read_file;
use super::numbers::{parse_field_at, trim};
pub use super::numbers::{parse_finite, write_number};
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
        let columns: Vec<&[f64]> = self.forces.iter().map(Vec::as_slice).collect();
        let mut out = CsvText::with_capacity(self.time_us.len(), 1 + columns.len());
        out.header(&[("", &self.beads)]);
        for (i, &t) in self.time_us.iter().enumerate() {
            out.number(t);
            for col in &columns {
                out.comma();
                out.number(col.get(i).copied().unwrap_or(f64::NAN));
            }
            out.end_row();
        }
        out.into_string()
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

    /// Writes the traces to a CSV file (see [`Traces::write_csv_to`]), atomically
    /// ([`super::files::write_atomic`]).
    pub fn write_csv(&self, path: &Path) -> Result<(), LoadError> {
        self.validate()
            .map_err(|e| LoadError::new(path, LoadErrorKind::InvalidTraces(e)))?;
        super::files::write_atomic(path, self.render())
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
    let bytes = read_file(path)?;
    parse(&bytes, path, n_beads)
}

/// The traces layout of a simulation (`time_us,bead_<n>,...`), followed, when it has them, by
/// the sensitivities to the law's parameters, `d<name>_bead_<n>,...` per parameter in the law's
/// order (`dalpha_`, `dgamma_` for the paper's law; `dgamma_` for the dashpot; `dtau_us_` for
/// Kuwabara–Kono; N per unit parameter) and, when the simulation has it,
/// `dvelocity_bead_<n>,...` (∂F/∂v, N per m/s): what `granfit simulate` writes. Without
/// sensitivities this is [`Traces::to_csv_string`] of the simulated forces.
pub fn simulation_csv(sim: &Simulation) -> Result<String, TracesError> {
    if sim.dforce_dtheta.is_empty() {
        let traces = Traces {
            time_us: sim.times_us.clone(),
            beads: sim.sensors.clone(),
            forces: (0..sim.force.ncols())
                .map(|j| sim.force.column(j).iter().copied().collect())
                .collect(),
        };
        return traces.to_csv_string();
    }
    let dv = sim.dforce_dvelocity.as_ref();
    let blocks: Vec<&DMatrix<f64>> = std::iter::once(&sim.force)
        .chain(&sim.dforce_dtheta)
        .chain(dv)
        .collect();
    let mut prefixes = vec![String::new()];
    prefixes.extend(sim.law.param_names().iter().map(|n| format!("d{n}_")));
    prefixes.push("dvelocity_".into());
    let named: Vec<(&str, &[usize])> = prefixes
        .iter()
        .take(blocks.len())
        .map(|p| (p.as_str(), sim.sensors.as_slice()))
        .collect();
    let n_cols = 1 + blocks.iter().map(|m| m.ncols()).sum::<usize>();
    let mut out = CsvText::with_capacity(sim.times_us.len(), n_cols);
    out.header(&named);
    for (i, &t) in sim.times_us.iter().enumerate() {
        out.number(t);
        for m in &blocks {
            for j in 0..m.ncols() {
                out.comma();
                out.number(m[(i, j)]);
            }
        }
        out.end_row();
    }
    Ok(out.into_string())
}

/// CSV text built in one reused buffer: the writer of [`Traces`] and [`simulation_csv`]. The
/// fields are column names (`time_us`, `[prefix]bead_<n>`) and numbers, which never need
/// quoting; lines end with `\n`.
struct CsvText {
    buf: Vec<u8>,
}

impl CsvText {
    /// A buffer sized for `rows` rows of `cols` numbers (about 10 bytes each).
    fn with_capacity(rows: usize, cols: usize) -> Self {
        CsvText {
            buf: Vec::with_capacity(
                rows.saturating_add(1)
                    .saturating_mul(cols.saturating_mul(10)),
            ),
        }
    }

    /// The header: `time_us`, then `<prefix>bead_<n>` for each block's beads.
    fn header(&mut self, blocks: &[(&str, &[usize])]) {
        self.buf.extend_from_slice(TIME_HEADER.as_bytes());
        for (prefix, beads) in blocks {
            for b in *beads {
                self.buf.push(b',');
                self.buf.extend_from_slice(prefix.as_bytes());
                self.buf.extend_from_slice(b"bead_");
                self.buf.extend_from_slice(b.to_string().as_bytes());
            }
        }
        self.end_row();
    }

    fn comma(&mut self) {
        self.buf.push(b',');
    }

    fn end_row(&mut self) {
        self.buf.push(b'\n');
    }

    /// Appends `x` exactly as `{}` prints it ([`write_number`]).
    fn number(&mut self, x: f64) {
        write_number(&mut self.buf, x);
    }

    fn into_string(self) -> String {
        // Column names and numbers are ASCII.
        String::from_utf8(self.buf).expect("numbers and column names are UTF-8")
    }
}

/// The fast path of [`parse`]: a file of plain fields (no quotes, lines ending in `\n` or
/// `\r\n`) that is valid traces, read in one pass over the bytes without the csv reader.
/// `None` for anything else — any doubt at all — which the csv reader then reads, with its
/// exact errors; so a file reads the same either way. Lines of spaces and tabs are skipped.
fn parse_plain(bytes: &[u8], n_beads: usize) -> Option<Traces> {
    if bytes.contains(&b'"') {
        return None;
    }
    let mut pos = skip_blank_lines(bytes, 0);
    let header_len = bytes
        .get(pos..)?
        .iter()
        .position(|&b| b == b'\n')
        .unwrap_or(bytes.len() - pos);
    let header = bytes.get(pos..pos + header_len)?;
    let header = header.strip_suffix(b"\r").unwrap_or(header);
    if header.contains(&b'\r') {
        return None;
    }
    pos += header_len + 1;
    let mut fields = header.split(|&b| b == b',').map(trim);
    if fields.next()? != TIME_HEADER.as_bytes() {
        return None;
    }
    let mut beads = Vec::new();
    for f in fields {
        let bead = parse_bead_name(std::str::from_utf8(f).ok()?)?;
        if bead == 0 || bead > n_beads || beads.contains(&bead) {
            return None;
        }
        beads.push(bead);
    }
    if beads.is_empty() {
        return None;
    }
    // Rows of at least 7 bytes per number (a recording's `-0.1234,`): few reallocations.
    let rows = bytes.len() / (7 * (beads.len() + 1)) + 1;
    let mut time_us: Vec<f64> = Vec::with_capacity(rows);
    let mut forces: Vec<Vec<f64>> = vec![Vec::with_capacity(rows); beads.len()];
    loop {
        pos = skip_blank_lines(bytes, pos);
        if pos >= bytes.len() {
            break;
        }
        let t = parse_field_at(bytes, &mut pos)?;
        if time_us.last().is_some_and(|&prev| t <= prev) {
            return None;
        }
        time_us.push(t);
        for column in forces.iter_mut() {
            if bytes.get(pos) != Some(&b',') {
                return None;
            }
            pos += 1;
            column.push(parse_field_at(bytes, &mut pos)?);
        }
        pos += line_end(bytes, pos)?;
    }
    if time_us.is_empty() {
        return None;
    }
    Some(Traces {
        time_us,
        beads,
        forces,
    })
}

/// The length of the line ending at `bytes[pos]` (`\n` 1, `\r\n` 2, `\r` at the end of the
/// file 1, the end 0); `None` for anything else there.
fn line_end(bytes: &[u8], pos: usize) -> Option<usize> {
    match (bytes.get(pos), bytes.get(pos + 1)) {
        (None, _) => Some(0),
        (Some(b'\n'), _) => Some(1),
        (Some(b'\r'), Some(b'\n')) => Some(2),
        (Some(b'\r'), None) => Some(1),
        _ => None,
    }
}

/// The start of the first line from `pos` on that holds more than spaces and tabs (or the end).
fn skip_blank_lines(bytes: &[u8], mut pos: usize) -> usize {
    loop {
        let mut i = pos;
        while matches!(bytes.get(i), Some(b' ' | b'\t')) {
            i += 1;
        }
        match line_end(bytes, i) {
            Some(0) => return bytes.len(),
            Some(n) => pos = i + n,
            None => return pos,
        }
    }
}

fn parse(bytes: &[u8], path: &Path, n_beads: usize) -> Result<Traces, LoadError> {
    let err = |kind| LoadError::new(path, kind);
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(err(LoadErrorKind::EmptyCsv));
    }
    if let Some(traces) = parse_plain(bytes, n_beads) {
        return Ok(traces);
    }
    parse_with_reader(bytes, path, n_beads)
}

/// [`parse`] with the csv reader: every file [`parse_plain`] declines, and the exact error.
fn parse_with_reader(bytes: &[u8], path: &Path, n_beads: usize) -> Result<Traces, LoadError> {
    let file = CsvFile { bytes, path };
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let mut record = csv::ByteRecord::new();
    let (names, beads) = file.header(&mut reader, &mut record, n_beads)?;
    let (time_us, forces) = file.rows(&mut reader, &mut record, &names, beads.len())?;
    if time_us.is_empty() {
        return Err(file.error(LoadErrorKind::NoData));
    }
    Ok(Traces {
        time_us,
        beads,
        forces,
    })
}

/// A traces CSV read by the csv reader: its bytes (after a BOM) and its path, for messages.
struct CsvFile<'a> {
    bytes: &'a [u8],
    path: &'a Path,
}

/// Whether a record is a line of blank space only.
fn blank_record(r: &csv::ByteRecord) -> bool {
    r.len() == 1 && r.get(0).is_some_and(|f| f.is_empty())
}

impl CsvFile<'_> {
    fn error(&self, kind: LoadErrorKind) -> LoadError {
        LoadError::new(self.path, kind)
    }

    /// The line where record `r` starts. csv's own line numbers skip blank lines, so lines are
    /// counted here, from the record's byte offset (only when an error is reported).
    fn line_of(&self, r: &csv::ByteRecord) -> Option<usize> {
        r.position()
            .and_then(|p| usize::try_from(p.byte()).ok())
            .map(|offset| line_at(self.bytes, offset))
    }

    /// The csv reader's error `e`, at its line.
    fn csv_error(&self, e: csv::Error) -> LoadError {
        let line = e
            .position()
            .and_then(|p| usize::try_from(p.byte()).ok())
            .map(|offset| line_at(self.bytes, offset));
        self.error(LoadErrorKind::CsvSyntax {
            message: e.to_string(),
        })
        .at_line(line)
    }

    /// The next record into `record`; `false` at the end.
    fn next(
        &self,
        reader: &mut csv::Reader<&[u8]>,
        record: &mut csv::ByteRecord,
    ) -> Result<bool, LoadError> {
        reader
            .read_byte_record(record)
            .map_err(|e| self.csv_error(e))
    }

    /// The header row (after lines of blank space): its column names, and the sensor bead of
    /// each force column, checked (`time_us` first, then distinct `bead_<n>` in 1..=`n_beads`).
    fn header(
        &self,
        reader: &mut csv::Reader<&[u8]>,
        record: &mut csv::ByteRecord,
        n_beads: usize,
    ) -> Result<(Vec<String>, Vec<usize>), LoadError> {
        loop {
            if !self.next(reader, record)? {
                return Err(self.error(LoadErrorKind::EmptyCsv));
            }
            if !blank_record(record) {
                break;
            }
        }
        let header_line = self.line_of(record);
        let mut names: Vec<String> = Vec::with_capacity(record.len());
        let mut beads: Vec<usize> = Vec::new();
        let mut first_col: HashMap<usize, usize> = HashMap::new();
        for (i, field) in record.iter().enumerate() {
            let col = i + 1;
            let name = field_text(field, self.path, || header_line, col)?;
            let at = |kind| self.error(kind).at(header_line, Some(col));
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
                    return Err(
                        at(LoadErrorKind::SensorOutOfRange { bead, n_beads }).in_column(name)
                    );
                }
                first_col.insert(bead, col);
                beads.push(bead);
            }
            names.push(name.to_string());
        }
        if beads.is_empty() {
            return Err(self
                .error(LoadErrorKind::NoSensorColumns)
                .at_line(header_line));
        }
        Ok((names, beads))
    }

    /// The data rows after the header (`names`: its columns, time first): the times and the
    /// `n_sensors` force columns. Lines of blank space are skipped.
    fn rows(
        &self,
        reader: &mut csv::Reader<&[u8]>,
        record: &mut csv::ByteRecord,
        names: &[String],
        n_sensors: usize,
    ) -> Result<(Vec<f64>, Vec<Vec<f64>>), LoadError> {
        let n_fields = names.len();
        let mut time_us = Vec::new();
        let mut forces: Vec<Vec<f64>> = vec![Vec::new(); n_sensors];
        let mut previous: Option<(f64, Option<usize>)> = None;
        while self.next(reader, record)? {
            if blank_record(record) {
                continue;
            }
            if record.len() != n_fields {
                let line = self.line_of(record);
                let column = (record.len() > n_fields).then_some(n_fields + 1);
                return Err(self
                    .error(LoadErrorKind::RowLength {
                        found: record.len(),
                        expected: n_fields,
                    })
                    .at(line, column));
            }
            for (i, (field, name)) in record.iter().zip(names).enumerate() {
                // Fast path: a finite number, and for a force nothing else to check.
                let fast = parse_finite(field);
                if let (Some(value), Some(column)) = (fast, i.checked_sub(1)) {
                    if let Some(column) = forces.get_mut(column) {
                        column.push(value);
                    }
                    continue;
                }
                let value = self.cell(record, field, fast, i + 1, name)?;
                if i == 0 {
                    if let Some((prev, prev_offset)) = previous {
                        if value <= prev {
                            let kind = LoadErrorKind::TimeNotIncreasing {
                                time: value,
                                previous: prev,
                                previous_line: prev_offset.map_or(0, |o| line_at(self.bytes, o)),
                            };
                            return Err(self.cell_error(record, 1, name, kind));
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
        Ok((time_us, forces))
    }

    /// The error `kind` at cell `col` (1-based) of record `r`, in column `name`.
    fn cell_error(
        &self,
        r: &csv::ByteRecord,
        col: usize,
        name: &str,
        kind: LoadErrorKind,
    ) -> LoadError {
        self.error(kind)
            .at(self.line_of(r), Some(col))
            .in_column(name)
    }

    /// Cell `col` (1-based; 1 is the time) of record `r`, whose bytes are `field`, as a finite
    /// number (`fast`: the fast path's reading, if it had one); else the error, naming the cell.
    fn cell(
        &self,
        r: &csv::ByteRecord,
        field: &[u8],
        fast: Option<f64>,
        col: usize,
        name: &str,
    ) -> Result<f64, LoadError> {
        let text = field_text(field, self.path, || self.line_of(r), col)?;
        let expected = if col == 1 {
            TIME_EXPECTED
        } else {
            FORCE_EXPECTED
        };
        let value: f64 = fast.map_or_else(|| text.parse(), Ok).map_err(|_| {
            self.cell_error(
                r,
                col,
                name,
                LoadErrorKind::NotANumber {
                    cell: quote(text),
                    expected,
                },
            )
        })?;
        if !value.is_finite() {
            return Err(self.cell_error(
                r,
                col,
                name,
                LoadErrorKind::NonFinite {
                    cell: quote(text),
                    expected,
                },
            ));
        }
        Ok(value)
    }
}

#[cfg(test)]
mod tests {
    use super::{parse_plain, parse_with_reader};
    use std::path::Path;

    /// The one-pass reader and the csv reader read every plain file alike: line endings, blank
    /// lines, spaces and tabs, signs, exponents and long digit strings.
    #[test]
    fn fast_path_reads_as_the_csv_reader() {
        let files = [
            "time_us,bead_3,bead_1\n0,0.1328,-0.0644\n0.2,1,2\n",
            "time_us,bead_3,bead_1\r\n0,0.1328,-0.0644\r\n0.2,1,2",
            "time_us,bead_3,bead_1\r\n0,0.1328,-0.0644\r\n0.2,1,2\r",
            "\n  \ntime_us, bead_3 ,bead_1\n\n 0 , +0.5e-3 ,\t-7.\n \t \n.2,1E2,-0\n\n",
            "time_us,bead_2\n-1.5,123456789012345678901234567890\n1e-3,0.1000000000000000055511151231257827\n",
            "time_us,bead_2\n0,9007199254740993\n1,4.9e-324\n2,1797693134862315e293\n",
            "time_us,bead_2\n0,00012.5000\n1,-.5\n2,5.\n",
        ];
        let path = Path::new("t.csv");
        for f in files {
            let slow = parse_with_reader(f.as_bytes(), path, 3).unwrap();
            assert_eq!(parse_plain(f.as_bytes(), 3), Some(slow), "{f:?}");
        }
        // What the fast path declines, the csv reader reads or reports.
        let declined = [
            "time_us,bead_2\n0,1\r2\n",
            "time_us,bead_2\n0,1,\n",
            "time_us,bead_2\n0,\n",
            "time_us,bead_2\n0,1\n0,2\n",
            "time_us,bead_2\n0,inf\n",
            "time_us,bead_2\n0,1 2\n",
            "time_us,bead_2\n0\n",
            "time_us,bead_9\n0,1\n",
            "time_us,\"bead_2\"\n0,1\n",
        ];
        for f in declined {
            assert_eq!(parse_plain(f.as_bytes(), 3), None, "{f:?}");
        }
    }
}
