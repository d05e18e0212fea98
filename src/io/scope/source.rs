//! The CSV text of an oscilloscope's file as the readers see it ([`Source`]): its records'
//! lines and fields, its numbers (decimal comma, exact unit shifting) and blank records.

use crate::io::error::{LoadError, LoadErrorKind};
use crate::io::fields::{field_text, line_at};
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
