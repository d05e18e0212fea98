//! The CSV pieces both traces readers share (granfit's own layout, `io::traces`, and an
//! oscilloscope's, `io::scope`): a field's text, the line of a byte offset, and the
//! `bead_<n>` column names (also the names of the `[sensors.bead_<n>]` tables).

use super::error::{LoadError, LoadErrorKind};
use std::path::Path;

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
