//! Subcommands of the `granfit` binary, and the failure type they share. The subcommands parse
//! arguments, call the library and print; nothing else.

pub mod compare;
pub mod fit;
pub mod plot;
pub mod profile;
pub mod scan;
pub mod simulate;
pub mod synth;
pub mod table;

use granfit::chain::law::Law;
use granfit::estimate::{FitReport, FitSettings};
use granfit::io::Experiment;
use granfit::signal::baseline::BaselineRule;
use granfit::Params;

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

/// A dissipation law and its parameters on the command line (`simulate`, `synth`): `--law`
/// (default `laplacian`) with `--alpha`/`--gamma` (laplacian, contact), `--gamma` (dashpot) or
/// `--tau-us` (kuwabara-kono).
#[derive(clap::Args, Debug, Clone)]
pub struct LawArgs {
    /// Dissipation law: laplacian (the paper's Eq. 1), contact, dashpot (α = 1) or
    /// kuwabara-kono (viscoelastic Hertz contacts).
    #[arg(long, value_enum, ignore_case = true, default_value = "laplacian")]
    pub law: Law,
    /// Dissipation exponent α > 0 (laplacian, contact).
    #[arg(long, allow_hyphen_values = true)]
    pub alpha: Option<f64>,
    /// Dissipation prefactor γ, mm/ms² per (mm/ms)^α; < 0 dissipates (laplacian, contact,
    /// dashpot).
    #[arg(long, allow_hyphen_values = true)]
    pub gamma: Option<f64>,
    /// Kuwabara–Kono's viscous time τ ≥ 0 in µs (kuwabara-kono).
    #[arg(long, allow_hyphen_values = true)]
    pub tau_us: Option<f64>,
}

impl LawArgs {
    /// The law's parameters, each given exactly when the law has it (exit 2 otherwise).
    pub fn params(&self) -> Result<Params, Failure> {
        let given = [
            ("alpha", self.alpha),
            ("gamma", self.gamma),
            ("tau_us", self.tau_us),
        ];
        let names = self.law.param_names();
        let flag = |n: &str| format!("--{}", n.replace('_', "-"));
        if let Some((n, _)) = given
            .iter()
            .find(|(n, v)| v.is_some() && !names.contains(n))
        {
            return Err(input_error(format!(
                "{} is not a parameter of law {} (expected {})",
                flag(n),
                self.law,
                names
                    .iter()
                    .map(|n| flag(n))
                    .collect::<Vec<_>>()
                    .join(" and ")
            )));
        }
        let mut theta = Vec::new();
        for n in &names {
            match given.iter().find(|(m, _)| m == n).and_then(|(_, v)| *v) {
                Some(v) => theta.push(v),
                None => {
                    return Err(input_error(format!(
                        "law {} needs {} (expected {})",
                        self.law,
                        flag(n),
                        names
                            .iter()
                            .map(|n| flag(n))
                            .collect::<Vec<_>>()
                            .join(" and ")
                    )))
                }
            }
        }
        let p = Params::of_law(self.law, &theta).map_err(|e| input_error(e.to_string()))?;
        p.validate().map_err(|e| {
            let shown: Vec<String> = names
                .iter()
                .zip(&theta)
                .map(|(n, v)| format!("{} {v}", flag(n)))
                .collect();
            input_error(format!("{}: {e}", shown.join(" ")))
        })?;
        Ok(p)
    }
}
