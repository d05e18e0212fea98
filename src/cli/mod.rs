//! Subcommands of the `granfit` binary, and the failure type they share. The subcommands parse
//! arguments, call the library and print; nothing else.

pub mod fit;
pub mod plot;
pub mod profile;
pub mod scan;
pub mod simulate;
pub mod synth;
pub mod table;

use granfit::estimate::{FitReport, FitSettings};
use granfit::io::Experiment;
use granfit::signal::baseline::BaselineRule;

/// A failure with its exit code: 2 for bad input, 1 for anything else.
pub struct Failure {
    pub code: u8,
    pub message: String,
}

/// Bad input (exit code 2).
pub fn input_error(message: impl Into<String>) -> Failure {
    Failure {
        code: 2,
        message: message.into(),
    }
}

/// Any other failure (exit code 1).
pub fn failure(message: impl Into<String>) -> Failure {
    Failure {
        code: 1,
        message: message.into(),
    }
}

/// Whether two paths name the same file (so that no input is ever overwritten).
pub fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// The file `name` in the output folder `out`, unless it names one of `exp`'s inputs (the
/// manifest or its traces): then a bad-input failure, so that no input is ever overwritten.
pub fn output_file(
    exp: &Experiment,
    out: &std::path::Path,
    name: &str,
) -> Result<std::path::PathBuf, Failure> {
    let p = out.join(name);
    let inputs = std::iter::once(&exp.manifest_path).chain(exp.traces_path.as_ref());
    for i in inputs {
        if same_file(i, &p) {
            return Err(input_error(format!(
                "{} is an input; not overwriting it",
                p.display()
            )));
        }
    }
    Ok(p)
}

/// The options of `scan` and `plot` that decide how the recording is read: the baseline rule and
/// whether a trigger offset is fitted (as in `granfit fit`).
#[derive(clap::Args, Debug, Clone)]
pub struct RecordingOptions {
    /// Baseline correction: `pre-pulse` (default; each sensor's mean before its window) or
    /// `none`.
    #[arg(long, value_enum, ignore_case = true, default_value = "pre-pulse")]
    pub baseline: BaselineRule,
    /// Fit a trigger-time offset t0 beside (α, γ) (default off; real recordings should use it).
    #[arg(long)]
    pub fit_trigger: bool,
}

impl RecordingOptions {
    /// Fit settings with these options ([`FitSettings::for_recording`]).
    pub fn fit_settings(&self) -> Result<FitSettings, Failure> {
        Ok(FitSettings::for_recording(self.baseline, self.fit_trigger))
    }
}

/// The recording as the fit read it ([`FitReport::corrected`]).
pub fn corrected(exp: &Experiment, report: &FitReport) -> Experiment {
    report.corrected(exp)
}
