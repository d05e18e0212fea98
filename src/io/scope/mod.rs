//! Oscilloscope files as they come: the manifest's `[traces]` table.
//!
//! Instead of `traces = "file.csv"` (granfit's own layout, [`super::traces`]), a manifest may
//! describe the file a scope wrote, and the loader turns it into the same
//! [`Traces`](crate::io::traces::Traces): time in µs, forces in N, one column per sensor bead
//! in the file's column order, times strictly increasing. The table's keys and defaults are
//! documented in `docs/manifest.md` ("Oscilloscope files as they come") and on the fields of
//! [`ScopeFormat`]. A force is `n_per_v · (value − offset)`; a time is the time column's value,
//! or `time_start + k · time_increment` (k the time column's value, Rigol's `Sequence`, or the
//! data row's number with `time_column = "index"`), converted from `time_unit` to µs, plus
//! `time_offset_us`.
//!
//! **Columns.** A column is found by its header name first (exact, then ignoring ASCII case),
//! then, for a number, by its 1-based position (so Keysight's header `x-axis,1,2` maps `"1"` to
//! its channel 1, the second column). Keys of `[traces.n_per_v]` and `[traces.offset]` are keys
//! of `[traces.columns]` (written the same way), or, without `[traces.columns]`, header names.
//!
//! **Header row.** Without `skip_lines`, the header is the row before the first data row (a
//! row whose first non-empty field is a number) that names the most of the columns the table
//! refers to by name, the last such row on a tie; so metadata lines before it (Tektronix'
//! `Model,MDO3024`, `Firmware Version,…`) need no counting. With `skip_lines`, it is the first
//! non-blank row after those lines.
//!
//! **Rows.** Blank rows are skipped, and so are the rows directly after the header in which no
//! mapped cell (time and sensor columns) is a number: units rows (Keysight's `second,Volt,Volt`,
//! Rigol's `Sequence,Volt,Volt,…`). Cells of columns that are not mapped are ignored, so rows may
//! be shorter or longer than the header (Rigol's trailing empty fields). Numbers may use
//! scientific notation; lines may end in CRLF; a UTF-8 BOM is ignored. A time in s or ms is
//! converted by moving the decimal exponent, so `2.0e-07` s is exactly the `f64` nearest to 0.2
//! µs, as if the file said `0.2` in µs; forces without calibration and offset are the file's
//! numbers exactly.
//!
//! Not supported: binary formats, several files per experiment, per-channel time bases.
//!
//! Inside, each file importing only from those listed before it: `spec` holds what the table
//! says ([`ScopeFormat`] and its parts); `format` reads the `[traces]` table into a
//! [`ScopeFormat`] and writes it back; `source` is the CSV text as the readers see it (records,
//! lines, numbers); `columns` finds the header row and the columns the table names; `rows` reads
//! the data rows; `read` turns the file's bytes into [`Traces`](crate::io::traces::Traces)
//! through them.

mod columns;
mod format;
mod read;
mod rows;
mod source;
mod spec;

pub(super) use format::traces_table;
pub use read::{load_scope, parse_scope};
pub use spec::{ColumnKey, ScopeFormat, TimeParam, TimeUnit, ROW_INDEX, TRACES_KEYS};
