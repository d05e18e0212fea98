//! Reading an oscilloscope's CSV file: the bytes (lines to skip, the delimiter) and the steps
//! from them to [`Traces`]: the header and columns (`columns`), then the data rows (`rows`).

use super::columns::{read_header, Layout, Ref};
use super::rows::Rows;
use super::source::Source;
use super::spec::ScopeFormat;
use crate::io::error::{LoadError, LoadErrorKind};
use crate::io::files::read_file;
use crate::io::traces::Traces;
use std::path::Path;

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
