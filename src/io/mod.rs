//! Input and output: experiment files and synthetic experiments.
//!
//! This module owns the on-disk format of an experiment — a TOML *manifest* (chain, material,
//! impact velocity; see [`manifest`]) and, beside it, an optional *traces* CSV of force
//! recordings at sensor beads (see [`traces`]) — and turns them into an [`Experiment`]
//! ([`load`]). It owns their validation: every problem is a [`LoadError`] ([`error`]) whose
//! message starts with the file (and, for CSV, the line, the column and its name) and says what
//! was expected; unknown keys get a "did you mean". Nothing here panics on any input. It also
//! writes both files ([`Experiment::save`], [`Manifest::to_toml_string`], [`Traces::write_csv`])
//! so that a write → load round trip is exact, and makes synthetic experiments ([`synth`], whose
//! docs state the recording model).
//!
//! Units are the files' units: time in µs, force in N, speed in m/s, radius in mm.
//!
//! The modules, each importing only from those before it in this list:
//!
//! - [`error`], `suggest`: what the loader reports; `numbers`: `{}`-exact writing and
//!   `str::parse`-exact reading of numbers, fast;
//! - `table`: reading a TOML table with those errors (what a new manifest table is built on);
//!   [`files`]: reading a file whole, writing one atomically; `fields`: the CSV fields, lines and `bead_<n>` names both
//!   traces readers share;
//! - [`traces`]: granfit's traces CSV; [`calibration`]: the `[sensors]` table; [`chain`]: the
//!   chain a manifest describes, and the one constructor of its
//!   [`Scene`](crate::chain::scene::Scene);
//! - [`scope`]: oscilloscope files as they come (a `[traces]` table);
//! - [`manifest`]: the manifest file;
//! - [`experiment`]: an experiment (chain + recordings) and its conversion to and from a
//!   manifest;
//! - [`campaign`]: a campaign file (shared `[defaults]` and a shots table);
//! - [`load`]: reading files and folders of manifests and campaigns;
//! - [`synth`]: synthetic experiments.

pub mod calibration;
pub mod campaign;
pub mod chain;
pub mod error;
pub mod experiment;
mod fields;
pub mod files;
pub mod load;
pub mod manifest;
mod numbers;
pub mod scope;
mod suggest;
pub mod synth;
mod table;
pub mod traces;

pub use crate::limits::MAX_BEADS;
pub use calibration::{BeadCalibration, SensorCalibration};
pub use campaign::{load_campaign, shot_path, Campaign};
pub use chain::{ChainSpec, Crystal, Striker};
pub use error::{LoadError, LoadErrorDetails, LoadErrorKind, TracesError};
pub use experiment::{Experiment, ExperimentState};
pub use load::{discover, is_campaign, load_manifest, load_paths, parse_manifest, same_file};
pub use manifest::{Manifest, MaterialSpec};
pub use scope::{load_scope, parse_scope, ColumnKey, ScopeFormat, TimeParam, TimeUnit};
pub use suggest::{did_you_mean, levenshtein};
pub use traces::{load_traces, simulation_csv, Traces};
