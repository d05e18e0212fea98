//! Reading an oscilloscope's CSV file: the bytes (lines to skip, delimiter, decimal comma,
//! numbers with exact unit shifting) and the steps from them to [`Traces`].

use super::columns::{read_header, Layout, Ref};
use super::rows::Rows;
use super::ScopeFormat;
use crate::io::error::{LoadError, LoadErrorKind};
use crate::io::fields::{field_text, line_at};
use crate::io::files::read_file;
use crate::io::traces::Traces;
use std::path::Path;

/// The CSV text being read: its file (for messages), its bytes (after a BOM), where the
/// records start (after `skip_lines`), and whether numbers have a decimal comma.
pub(super) struct Source<'a> {
    pub path: &'a Path,
    pub bytes: &'a [u8],
    pub base: usize,
    pub comma: bool,
}

impl Source<'_> {
    /// An error about this file.
    pub fn error(&self, kind: LoadErrorKind) -> LoadError {
        LoadError::new(self.path, kind)
    }

    /// 1-based line of the record `r`.
    pub fn line(&self, r: &csv::ByteRecord) -> usize {
        let pos = r
            .position()
            .and_then(|p| usize::try_from(p.byte()).ok())
            .unwrap_or(0);
        line_at(self.bytes, self.base + pos)
    }

    /// The text of field `col` of `r` (empty when the row is shorter).
    pub fn text<'r>(&self, r: &'r csv::ByteRecord, col: usize) -> Result<&'r str, LoadError> {
        let line = self.line(r);
        field_text(r.get(col).unwrap_or(&[]), self.path, || Some(line), col + 1)
    }

    /// `text` as a number (see [`number`]).
    pub fn number(&self, text: &str) -> Option<f64> {
        number(text, self.comma)
    }

    /// The CSV reader's error `e`, at its line.
    pub fn csv_error(&self, e: csv::Error) -> LoadError {
        let line = e
            .position()
            .and_then(|p| usize::try_from(p.byte()).ok())
            .map(|offset| line_at(self.bytes, self.base + offset));
        self.error(LoadErrorKind::CsvSyntax {
            message: e.to_string(),
        })
        .at_line(line)
    }

    /// The next record into `record`; `false` at the end.
    pub fn next(
        &self,
        reader: &mut csv::Reader<&[u8]>,
        record: &mut csv::ByteRecord,
    ) -> Result<bool, LoadError> {
        reader
            .read_byte_record(record)
            .map_err(|e| self.csv_error(e))
    }
}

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
pub(super) fn shifted(text: &str, value: f64, exp: i32, comma: bool) -> f64 {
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
pub(super) fn blank(r: &csv::ByteRecord) -> bool {
    r.iter().all(|f| f.is_empty())
}

/// Parses an oscilloscope's CSV bytes (the content of `path`, used in messages) described by
/// `format`, for a chain of `n_beads` beads.
pub fn parse_scope(
    bytes: &[u8],
    path: &Path,
    format: &ScopeFormat,
    n_beads: usize,
) -> Result<Traces, LoadError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(LoadError::new(path, LoadErrorKind::EmptyCsv));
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
    let src = Source {
        path,
        bytes,
        base,
        comma,
    };
    let refs = Ref::all(format);
    let (header, buffered) = read_header(&src, &mut reader, format, &refs)?;
    let layout = Layout::resolve(&src, format, &refs, &header, n_beads)?;
    let mut rows = Rows::new(&src, format, &header, layout);
    for r in &buffered {
        rows.row(r)?;
    }
    let mut record = csv::ByteRecord::new();
    while src.next(&mut reader, &mut record)? {
        rows.row(&record)?;
    }
    rows.into_traces()
}

/// Reads and parses an oscilloscope's CSV file (see [`parse_scope`]).
pub fn load_scope(path: &Path, format: &ScopeFormat, n_beads: usize) -> Result<Traces, LoadError> {
    let bytes = read_file(path)?;
    parse_scope(&bytes, path, format, n_beads)
}
