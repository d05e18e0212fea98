//! `granfit fit`: fit (α, γ) to experiments, a readable table or one JSON document on stdout.
//!
//! Real recordings: `--fit-trigger` fits a trigger offset t₀ per experiment beside (α, γ)
//! (`--trigger-bound-us`, default ±5 µs), and `--baseline pre-pulse` (the default) subtracts
//! each sensor's pre-pulse mean; the JSON then has `trigger_offset_us`, `trigger_offset_std_us`,
//! `baseline_n` and `notes`.
//!
//! Exit codes: 0 when every experiment was fitted; 2 when some input was bad (a manifest or
//! traces file that does not load, a bad option) — the other experiments are still fitted and
//! reported; 1 when some fit failed (and no input was bad).

use super::{input_error, Failure};
use granfit::estimate::batch::{fit_loaded, BatchOptions, BatchResult, EntryError, Protocol};
use granfit::estimate::objective::{ObjectiveSettings, Weights, WindowRule};
use granfit::estimate::report::{pm, table_text};
use granfit::estimate::uncertainty::{CovarianceMethod, UncertaintySettings};
use granfit::estimate::{BoundSide, Bounds, FitSettings, FitStatus, SolverKind};
use granfit::experiment::{load_paths, Experiment, LoadError};
use granfit::signal::baseline::BaselineRule;
use granfit::Params;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

/// Options shared by `granfit fit` and `granfit table`.
#[derive(clap::Args, Debug, Clone)]
pub struct FitOptions {
    /// Manifests, or folders of manifests (every *.toml directly inside).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Sensor beads to fit, comma separated (default: every recorded sensor).
    #[arg(long, value_delimiter = ',')]
    pub sensors: Option<Vec<usize>>,
    /// Optimiser: gn (bounded Gauss-Newton with a line search) or lbfgs.
    #[arg(long, value_enum, ignore_case = true, default_value = "gn")]
    pub solver: SolverKind,
    /// Start α (with --gamma0; default: the deterministic start scan).
    #[arg(long, allow_hyphen_values = true, requires = "gamma0")]
    pub alpha0: Option<f64>,
    /// Start γ (with --alpha0).
    #[arg(long, allow_hyphen_values = true, requires = "alpha0")]
    pub gamma0: Option<f64>,
    /// Bounds ALPHA_LO,ALPHA_HI,GAMMA_LO,GAMMA_HI (default 0.5,3,-50,-1e-6).
    #[arg(long, allow_hyphen_values = true, value_delimiter = ',', num_args = 1)]
    pub bounds: Option<Vec<f64>>,
    /// Shortest comparison window T per sensor, µs (default 100; slower pulses get 10 rise
    /// times).
    #[arg(long)]
    pub window_us: Option<f64>,
    /// Weights of the peak (D) and shape (Δ) residuals, WD,WS (default 1,20).
    #[arg(long, value_delimiter = ',', num_args = 1)]
    pub weights: Option<Vec<f64>>,
    /// Integrator tolerance while iterating (default 1e-6).
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Integrator tolerance of the polish and the reported point (default 1e-7).
    #[arg(long)]
    pub final_rtol: Option<f64>,
    /// Most optimiser iterations (default 30).
    #[arg(long)]
    pub max_iterations: Option<u64>,
    /// Residual covariance for the standard errors: hac (AR(1)-prewhitened Newey-West,
    /// Andrews' bandwidth) or white (independent samples).
    #[arg(long, value_enum, ignore_case = true, default_value = "hac")]
    pub covariance: CovarianceMethod,
    /// Baseline correction per sensor: pre-pulse (subtract the mean of the samples before the
    /// window, t_peak - 3 rise times; at least 20 of them, else the baseline is taken as 0 and
    /// the report says so) or none.
    #[arg(long, value_enum, ignore_case = true, default_value = "pre-pulse")]
    pub baseline: BaselineRule,
    /// Also fit a trigger offset t0 per experiment (µs; the model is compared at t_file + t0).
    /// Real recordings should use it: their t = 0 is rarely exactly the striker's first contact,
    /// and 0.5 µs off biases α by many standard errors. Off by default (synthetic data have a
    /// perfect time axis).
    #[arg(long)]
    pub fit_trigger: bool,
    /// Bounds of the trigger offset with --fit-trigger: t0 in [-B, B] µs (default 5).
    #[arg(long, requires = "fit_trigger")]
    pub trigger_bound_us: Option<f64>,
}

impl FitOptions {
    /// The fit settings these options describe (defaults for anything not given).
    pub fn settings(&self) -> Result<FitSettings, Failure> {
        let d = FitSettings::default();
        let bounds = match &self.bounds {
            None => d.bounds,
            Some(v) if v.len() == 4 => Bounds {
                alpha: (v[0], v[1]),
                gamma: (v[2], v[3]),
            },
            Some(v) => {
                return Err(input_error(format!(
                    "--bounds takes 4 numbers ALPHA_LO,ALPHA_HI,GAMMA_LO,GAMMA_HI (got {})",
                    v.len()
                )))
            }
        };
        let weights = match &self.weights {
            None => Weights::default(),
            Some(v) if v.len() == 2 => Weights {
                peaks: v[0],
                shapes: v[1],
            },
            Some(v) => {
                return Err(input_error(format!(
                    "--weights takes 2 numbers WD,WS (got {})",
                    v.len()
                )))
            }
        };
        let trigger_bounds_us = match self.trigger_bound_us {
            None => d.trigger_bounds_us,
            Some(b) if b.is_finite() && b > 0.0 => (-b, b),
            Some(b) => {
                return Err(input_error(format!(
                    "--trigger-bound-us {b} (expected a bound > 0 µs)"
                )))
            }
        };
        let s = FitSettings {
            sensors: self.sensors.clone(),
            solver: self.solver,
            start: match (self.alpha0, self.gamma0) {
                (Some(a), Some(g)) => Some(Params::new(a, g)),
                _ => None,
            },
            bounds,
            objective: ObjectiveSettings {
                window: WindowRule {
                    min_length_us: self.window_us.unwrap_or(d.objective.window.min_length_us),
                    ..d.objective.window
                },
                weights,
                baseline: self.baseline,
                ..d.objective
            },
            rtol: self.rtol.unwrap_or(d.rtol),
            final_rtol: self
                .final_rtol
                .unwrap_or(d.final_rtol.min(self.rtol.unwrap_or(d.rtol))),
            max_iterations: self.max_iterations.unwrap_or(d.max_iterations),
            uncertainty: UncertaintySettings {
                method: self.covariance,
                ..d.uncertainty
            },
            fit_trigger: self.fit_trigger,
            trigger_bounds_us,
            ..d
        };
        s.validate().map_err(|e| input_error(e.to_string()))?;
        Ok(s)
    }

    /// Loads the manifests and fits them (see [`FitOptions::fit_loaded`]).
    pub fn run(&self, opts: &BatchOptions) -> Result<BatchResult, Failure> {
        let settings = self.settings()?;
        Ok(self.fit_loaded(load_paths(&self.paths), &settings, opts))
    }

    /// Fits the loaded manifests with a progress bar on stderr when it is a terminal.
    pub fn fit_loaded(
        &self,
        loaded: Vec<(PathBuf, Result<Experiment, LoadError>)>,
        settings: &FitSettings,
        opts: &BatchOptions,
    ) -> BatchResult {
        let show = std::io::stderr().is_terminal();
        let bar = show.then(|| {
            let b = indicatif::ProgressBar::new(loaded.len() as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} fitting [{bar:30}] {pos}/{len} {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            b
        });
        let progress = |name: &str| {
            if let Some(b) = &bar {
                b.set_message(name.to_string());
                b.inc(1);
            }
        };
        let result = fit_loaded(loaded, settings, opts, &progress);
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        result
    }
}

/// The exit status of a batch: errors on stderr, and the code (2 for bad input, 1 for failed
/// fits).
pub fn report_errors(result: &BatchResult) -> Result<(), Failure> {
    for e in &result.entries {
        if let Err(err) = &e.result {
            match err {
                // The loader's messages start with the file.
                EntryError::Load(le) => eprintln!("granfit: {le}"),
                EntryError::Fit(fe) => eprintln!("granfit: {}: {fe}", e.path.display()),
            }
        }
    }
    for m in &result.materials {
        if let Some(Err(err)) = &m.pooled {
            eprintln!("granfit: pooled fit of {}: {err}", m.material.name);
        }
    }
    let (bad, failed) = (result.load_errors(), result.fit_errors());
    let total = result.entries.len();
    if bad > 0 {
        Err(Failure {
            code: 2,
            message: format!(
                "{bad} of {total} inputs could not be loaded{}",
                if failed > 0 {
                    format!(", {failed} fits failed")
                } else {
                    String::new()
                }
            ),
        })
    } else if failed > 0 {
        Err(Failure {
            code: 1,
            message: format!("{failed} fits failed"),
        })
    } else {
        Ok(())
    }
}

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub fit: FitOptions,
    /// One JSON document on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// joint: all sensors in one fit per experiment; paper (alias both): also the paper's
    /// protocol beside it (one fit per sensor at four sensors spread along the chain,
    /// averaged; each started from the joint fit, which is always done).
    #[arg(long, value_enum, ignore_case = true, default_value = "joint")]
    pub protocol: Protocol,
    /// Also fit one (α, γ) shared by all experiments of each material.
    #[arg(long)]
    pub pooled: bool,
}

pub fn run(a: Args) -> Result<(), Failure> {
    let paper = a.protocol == Protocol::Paper;
    let opts = BatchOptions {
        paper,
        pooled: a.pooled,
    };
    let result = a.fit.run(&opts)?;
    let text = if a.json {
        let mut s = serde_json::to_string_pretty(&result.document())
            .map_err(|e| super::failure(format!("cannot write JSON: {e}")))?;
        s.push('\n');
        s
    } else {
        text_report(&result, paper)
    };
    std::io::stdout()
        .write_all(text.as_bytes())
        .map_err(|e| super::failure(format!("cannot write to stdout: {e}")))?;
    report_errors(&result)
}

/// The readable report: one line per experiment (with the trigger offset t₀ when fitted),
/// notes on the inputs, then per-material summaries.
pub fn text_report(result: &BatchResult, paper: bool) -> String {
    let fitted = || result.entries.iter().filter_map(|e| e.result.as_ref().ok());
    let trigger = fitted().any(|f| !f.report.trigger_offsets.is_empty());
    let mut s = format!(
        "{:<14} {:<6} {:>17} {:>19} {:>6}",
        "experiment", "mat.", "α ± sd", "γ ± sd", "corr"
    );
    if trigger {
        s.push_str(&format!(" {:>18}", "t0 ± sd (µs)"));
    }
    s.push_str(&format!(
        " {:>8} {:>10} {:>4} {:>5} {:>7}\n",
        "D", "status", "it", "sims", "ms"
    ));
    let flag = |b: Option<BoundSide>| match b {
        Some(BoundSide::Lower) => "↓",
        Some(BoundSide::Upper) => "↑",
        None => "",
    };
    let mut notes = Vec::new();
    for f in fitted() {
        let r = &f.report;
        s.push_str(&format!(
            "{:<14} {:<6} {:>16}{:1} {:>18}{:1} {:>6.3}",
            r.name,
            r.material,
            pm(r.alpha.value, r.alpha.std, 4),
            flag(r.alpha.bound),
            pm(r.gamma.value, r.gamma.std, 4),
            flag(r.gamma.bound),
            r.correlation,
        ));
        if trigger {
            match r.trigger_offset() {
                Some(t) => s.push_str(&format!(
                    " {:>17}{:1}",
                    pm(t.value, t.std, 4),
                    flag(t.bound)
                )),
                None => s.push_str(&format!(" {:>18}", "–")),
            }
        }
        s.push_str(&format!(
            " {:>8.5} {:>10} {:>4} {:>5} {:>7.1}\n",
            r.metrics.first().map_or(f64::NAN, |m| m.d),
            match r.status {
                FitStatus::Converged => "converged",
                FitStatus::MaxIterations => "max-iter",
                FitStatus::Stalled => "stalled",
            },
            r.iterations,
            r.simulations,
            r.seconds * 1e3
        ));
        if let (true, Some(p)) = (paper, &f.paper) {
            s.push_str(&format!(
                "{:<14} {:<6} {:>17} {:>19}   (paper protocol: sensors {:?})\n",
                "",
                "",
                pm(p.alpha, Some(p.alpha_std), 4),
                pm(p.gamma, Some(p.gamma_std), 4),
                p.sensors
            ));
        }
        notes.extend(r.notes().into_iter().map(|n| format!("{}: {n}", r.name)));
    }
    if fitted().any(|f| {
        let r = &f.report;
        r.alpha.bound.is_some()
            || r.gamma.bound.is_some()
            || r.trigger_offsets.iter().any(|t| t.bound.is_some())
    }) {
        s.push_str("↓/↑: the estimate is on its lower/upper bound; its sd is one-sided\n");
    }
    for n in notes {
        s.push_str(&format!("note: {n}\n"));
    }
    s.push('\n');
    s.push_str(&table_text(&result.rows()));
    s
}
