//! Oscilloscope files as they come: the manifest's `[traces]` table.
//!
//! Instead of `traces = "file.csv"` (granfit's own layout, [`super::traces`]), a manifest may
//! describe the file a scope wrote, and the loader turns it into the same
//! [`Traces`](crate::io::traces::Traces): time in µs, forces in N, one column per sensor bead
//! in the file's column order, times strictly increasing.
//!
//! ```toml
//! [traces]
//! file = "scope.csv"        # required; relative to the manifest's folder
//! skip_lines = 0            # lines before the header row; default: found (see below)
//! header = true             # whether there is a header row; default true (false: columns
//!                           #   are named by 1-based numbers only)
//! delimiter = ","           # "," | ";" | "\t" (or "tab"); default: detected among them
//! decimal = "."             # "." | ","; default "." ("," needs a delimiter other than ",")
//! time_column = "TIME"      # header name, or 1-based number (integer or string), or "index"
//!                           #   (the row's number 0, 1, 2, … among the data rows); default:
//!                           #   the first column
//! time_unit = "s"           # s | ms | us (µs also accepted); default us
//! time_start = -1.0e-4      # with time_increment: time = time_start + k · time_increment,
//! time_increment = 2.0e-7   #   k the time column's value (Rigol's `Sequence`) or the row's
//!                           #   number ("index"); both in time_unit, either a number or the
//!                           #   name/number of a column holding it in a row between the
//!                           #   header and the data (Rigol: "Start", "Increment"); default:
//!                           #   none (the time column holds times); time_start defaults to 0
//! time_offset_us = 0        # added after the unit conversion (µs); default 0
//!
//! [traces.columns]          # column (header name, or 1-based number as a string) → bead
//! CH1 = 9                   #   default: every header `bead_<n>` is bead n
//! CH2 = 24
//!
//! [traces.n_per_v]          # calibration per column, N per unit of the file (N/V), > 0;
//! CH1 = 21.7                #   default 1: the column is in N
//!
//! [traces.offset]           # subtracted before the calibration, in the file's unit (V):
//! CH2 = 0.003               #   force = n_per_v · (value − offset); default 0
//! ```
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
//! **Errors** name the CSV file, its line and column, and the manifest key: a mapped column that
//! is missing (with the header's columns and a "did you mean"), a non-numeric or non-finite cell,
//! a row too short for a mapped column, times not strictly increasing, two keys naming one
//! column. In the manifest: an unknown key (with "did you mean"), a bad unit, delimiter or
//! decimal, a bead outside 1..=N or mapped twice, `n_per_v` ≤ 0 or for a column that is not
//! mapped, `time_start` without `time_increment`.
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
