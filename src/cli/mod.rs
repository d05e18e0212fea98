//! Subcommands of the `granfit` binary, and the failure type they share.

pub mod fit;
pub mod plot;
pub mod scan;
pub mod simulate;
pub mod synth;
pub mod table;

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

/// The options of `scan` and `plot` that decide how the recording is read: the baseline rule and
/// whether a trigger offset is fitted (as in `granfit fit`).
#[derive(clap::Args, Debug, Clone)]
pub struct RecordingOptions {
    /// Baseline correction: `pre-pulse` (default; each sensor's mean before its window) or
    /// `none`.
    #[arg(long, default_value = "pre-pulse")]
    pub baseline: String,
    /// Fit a trigger-time offset t0 beside (α, γ) (default off; real recordings should use it).
    #[arg(long)]
    pub fit_trigger: bool,
}

impl RecordingOptions {
    /// Fit settings with these options.
    pub fn fit_settings(&self) -> Result<granfit::fit::FitSettings, Failure> {
        let mut s = granfit::fit::FitSettings::default();
        s.objective.baseline = self.baseline.parse().map_err(input_error)?;
        s.fit_trigger = self.fit_trigger;
        Ok(s)
    }
}

/// The recording as the fit read it: each sensor's estimated baseline subtracted and the time
/// axis moved by the fitted trigger offset (model time = file time + t0), so that plots and
/// scans compare it with the model directly.
pub fn corrected(
    exp: &granfit::experiment::Experiment,
    report: &granfit::fit::FitReport,
) -> granfit::experiment::Experiment {
    let mut e = exp.clone();
    if let Some(tr) = e.traces.as_mut() {
        let t0 = report.trigger_values_us().first().copied().unwrap_or(0.0);
        for t in tr.time_us.iter_mut() {
            *t += t0;
        }
        if let Some(bases) = report.baselines.first() {
            for b in bases {
                if let Some(j) = tr.beads.iter().position(|&x| x == b.bead) {
                    for f in tr.forces[j].iter_mut() {
                        *f -= b.value_n;
                    }
                }
            }
        }
    }
    e
}
