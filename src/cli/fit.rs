//! `granfit fit`: fit (α, γ) to experiments, a readable table or one JSON document on stdout.
//!
//! Real recordings: `--fit-trigger` fits a trigger offset t₀ per experiment beside (α, γ)
//! (`--trigger-bound-us`, default ±5 µs), and `--baseline pre-pulse` (the default) subtracts
//! each sensor's pre-pulse mean; the JSON then has `trigger_offset_us`, `trigger_offset_std_us`,
//! `baseline_n` and `notes`.
//!
//! Nuisances (issue 9): the manifest states what is known (`impact_velocity_sd_m_s`,
//! `[sensors] gain_sd`, `rc_us`, `rc_sd_us`); a stated uncertainty makes the nuisance a fitted
//! parameter with that prior, none holds it at the stated value. `--fix velocity,gains,rc`
//! holds the named groups at the manifest's values, `--free velocity,gains,rc` fits them
//! without a prior; `--shared-gains` makes a pooled fit share one gain per sensor bead. The
//! text report then shows each experiment's nuisances, the uncertainty budget of α and γ and
//! the goodness-of-fit verdict; the JSON has the keys of `granfit::estimate::report`.
//!
//! Exit codes: 0 when every experiment was fitted; 2 when some input was bad (a manifest or
//! traces file that does not load, a bad option) — the other experiments are still fitted and
//! reported; 1 when some fit failed (and no input was bad).

use super::{input_error, Failure};
use granfit::chain::law::Law;
use granfit::estimate::batch::{fit_loaded, BatchOptions, BatchResult, EntryError, Protocol};
use granfit::estimate::diagnostics::{has_nuisances, BudgetLine};
use granfit::estimate::objective::{ObjectiveSettings, Weights, WindowRule};
use granfit::estimate::report::{pm, table_text};
use granfit::estimate::settings::{NuisanceGroup, NuisanceMode};
use granfit::estimate::uncertainty::{CovarianceMethod, UncertaintySettings};
use granfit::estimate::{
    BoundSide, Bounds, FitReport, FitSettings, FitStatus, NumericalBudget, SolverKind,
};
use granfit::io::{load_paths, Experiment, LoadError};
use granfit::signal::baseline::BaselineRule;
use granfit::{LawParam, Params};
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
    /// Dissipation law: laplacian (the paper's Eq. 1: α, γ), contact (a power of each
    /// contact's compression rate: α, γ), dashpot (α = 1: γ) or kuwabara-kono (viscoelastic
    /// Hertz contacts: τ in µs).
    #[arg(long, value_enum, ignore_case = true, default_value = "laplacian")]
    pub law: Law,
    /// Start τ (µs) with --law kuwabara-kono (default: the start scan).
    #[arg(long)]
    pub tau0_us: Option<f64>,
    /// Bounds of τ with --law kuwabara-kono, LO,HI in µs (default 0,10).
    #[arg(long, value_delimiter = ',', num_args = 1)]
    pub tau_bounds_us: Option<Vec<f64>>,
    /// Optimiser: gn (bounded Gauss-Newton with a line search) or lbfgs.
    #[arg(long, value_enum, ignore_case = true, default_value = "gn")]
    pub solver: SolverKind,
    /// Start α (with --gamma0, for the laws with α; default: the deterministic start scan).
    #[arg(long, allow_hyphen_values = true)]
    pub alpha0: Option<f64>,
    /// Start γ (with --alpha0; alone for --law dashpot).
    #[arg(long, allow_hyphen_values = true)]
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
    /// Hold these nuisance groups at the manifest's values, comma separated: velocity, gains,
    /// rc (default: none; a group with a stated uncertainty is fitted with that prior, one
    /// without is held).
    #[arg(long, value_enum, value_delimiter = ',', ignore_case = true)]
    pub fix: Vec<NuisanceGroup>,
    /// Fit these nuisance groups without a prior, comma separated: velocity, gains, rc
    /// (default: none). Free gains lose the peak decay's information; free rc needs the
    /// manifest's rc_us as a start.
    #[arg(long, value_enum, value_delimiter = ',', ignore_case = true)]
    pub free: Vec<NuisanceGroup>,
    /// In a pooled fit (--pooled, granfit table), one gain per sensor bead shared by every
    /// experiment that records it (default: a gain per sensor per experiment).
    #[arg(long)]
    pub shared_gains: bool,
    /// When to compute the numerical part of the uncertainty budget (the optimum re-solved at
    /// a 10x tighter integrator tolerance; one extra simulation): auto (default: in fits with
    /// velocity, gain or RC parameters), always or never.
    #[arg(long, value_enum, ignore_case = true, default_value = "auto")]
    pub numerical_budget: NumericalBudget,
}

impl FitOptions {
    /// The fit settings these options describe (defaults for anything not given).
    pub fn settings(&self) -> Result<FitSettings, Failure> {
        let d = FitSettings::default();
        let bounds = match &self.bounds {
            None => d.bounds,
            Some(v) if v.len() == 4 => Bounds::default()
                .with(LawParam::Alpha, (v[0], v[1]))
                .with(LawParam::Gamma, (v[2], v[3])),
            Some(v) => {
                return Err(input_error(format!(
                    "--bounds takes 4 numbers ALPHA_LO,ALPHA_HI,GAMMA_LO,GAMMA_HI (got {})",
                    v.len()
                )))
            }
        };
        let bounds = match &self.tau_bounds_us {
            None => bounds,
            Some(v) if v.len() == 2 => bounds.with(LawParam::Tau, (v[0], v[1])),
            Some(v) => {
                return Err(input_error(format!(
                    "--tau-bounds-us takes 2 numbers LO,HI (got {})",
                    v.len()
                )))
            }
        };
        let start = self.start()?;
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
        if let Some(g) = self.fix.iter().find(|g| self.free.contains(g)) {
            return Err(input_error(format!(
                "--fix and --free both name {} (expected each group in at most one)",
                group_name(*g)
            )));
        }
        let mode = |g: NuisanceGroup| {
            if self.fix.contains(&g) {
                NuisanceMode::Fixed
            } else if self.free.contains(&g) {
                NuisanceMode::Free
            } else {
                NuisanceMode::Manifest
            }
        };
        let s = FitSettings {
            velocity: mode(NuisanceGroup::Velocity),
            gains: mode(NuisanceGroup::Gains),
            rc: mode(NuisanceGroup::Rc),
            shared_gains: self.shared_gains,
            numerical_budget: self.numerical_budget,
            sensors: self.sensors.clone(),
            solver: self.solver,
            law: self.law,
            start,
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
        s.check_limits()
            .map_err(|e| input_error(e.as_flag().to_string()))?;
        s.validate().map_err(|e| input_error(e.to_string()))?;
        Ok(s)
    }

    /// The start the options give for the law (`--alpha0`/`--gamma0`, `--tau0-us`), if any.
    fn start(&self) -> Result<Option<Params>, Failure> {
        let kk = self.law == Law::KuwabaraKono;
        if self.tau0_us.is_some() && !kk {
            return Err(input_error(format!(
                "--tau0-us is a start of --law kuwabara-kono (the law is {})",
                self.law
            )));
        }
        if kk && (self.alpha0.is_some() || self.gamma0.is_some()) {
            return Err(input_error(
                "--alpha0/--gamma0 start laws with α and γ; kuwabara-kono starts with --tau0-us",
            ));
        }
        let theta = match (self.law, self.alpha0, self.gamma0, self.tau0_us) {
            (Law::Laplacian | Law::Contact, Some(a), Some(g), _) => vec![a, g],
            (Law::Laplacian | Law::Contact, None, None, _) => return Ok(None),
            (Law::Laplacian | Law::Contact, ..) => {
                return Err(input_error(
                    "--alpha0 and --gamma0 go together (give both or neither)",
                ))
            }
            (Law::Dashpot, Some(_), ..) => {
                return Err(input_error(
                    "--alpha0: the dashpot's α is 1 (start it with --gamma0 alone)",
                ))
            }
            (Law::Dashpot, None, Some(g), _) => vec![g],
            (Law::KuwabaraKono, _, _, Some(t)) => vec![t],
            _ => return Ok(None),
        };
        Params::of_law(self.law, &theta)
            .map(Some)
            .map_err(|e| input_error(e.to_string()))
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
    require_alpha_gamma(a.fit.law, paper, a.pooled)?;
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

/// The paper's protocol and the pooled fits combine (α, γ): refused for a law without both.
pub fn require_alpha_gamma(law: Law, paper: bool, pooled: bool) -> Result<(), Failure> {
    if (paper || pooled) && law.param_names() != ["alpha", "gamma"] {
        return Err(input_error(format!(
            "--protocol paper and --pooled combine (alpha, gamma) fits; law {law} has {} \
             (expected --law laplacian or contact with them)",
            law.param_names().join(", ")
        )));
    }
    Ok(())
}

/// The readable report: one line per experiment (with the trigger offset t₀ when fitted),
/// notes on the inputs, then per-material summaries.
pub fn text_report(result: &BatchResult, paper: bool) -> String {
    let fitted = || result.entries.iter().filter_map(|e| e.result.as_ref().ok());
    let trigger = fitted().any(|f| !f.report.trigger_offsets.is_empty());
    let law = fitted().next().map_or(Law::Laplacian, |f| f.report.law);
    let (h1, h2) = law_headers(law);
    let mut s = format!(
        "{:<14} {:<6} {:>17} {:>19} {:>6}",
        "experiment", "mat.", h1, h2, "corr"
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
        let cell = |q: usize| match r.law_estimates.get(q) {
            Some((_, e)) => (pm(e.value, e.std, 4), flag(e.bound)),
            None => ("–".to_string(), ""),
        };
        let ((c1, f1), (c2, f2)) = (cell(0), cell(1));
        s.push_str(&format!(
            "{:<14} {:<6} {:>16}{:1} {:>18}{:1} {:>6.3}",
            r.name, r.material, c1, f1, c2, f2, r.correlation,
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
        r.alpha().bound.is_some()
            || r.gamma().bound.is_some()
            || r.trigger_offsets.iter().any(|t| t.bound.is_some())
    }) {
        s.push_str("↓/↑: the estimate is on its lower/upper bound; its sd is one-sided\n");
    }
    for f in fitted() {
        s.push_str(&nuisance_text(&f.report));
    }
    for n in notes {
        s.push_str(&format!("note: {n}\n"));
    }
    // The per-material summary is of (α, γ).
    if law.param_names() == ["alpha", "gamma"] {
        s.push('\n');
        s.push_str(&table_text(&result.rows()));
    }
    s
}

/// A law parameter's symbol in the text report.
fn symbol(name: &str) -> &'static str {
    match name {
        "alpha" => "α",
        "gamma" => "γ",
        _ => "τ (µs)",
    }
}

/// The column headers of the law's first two parameters.
fn law_headers(law: Law) -> (&'static str, &'static str) {
    match law {
        Law::Laplacian | Law::Contact => ("α ± sd", "γ ± sd"),
        Law::Dashpot => ("γ ± sd", ""),
        Law::KuwabaraKono => ("τ ± sd (µs)", ""),
    }
}

/// The name of a nuisance group on the command line.
fn group_name(g: NuisanceGroup) -> &'static str {
    match g {
        NuisanceGroup::Velocity => "velocity",
        NuisanceGroup::Gains => "gains",
        NuisanceGroup::Rc => "rc",
        NuisanceGroup::Trigger => "trigger",
    }
}

/// One experiment's nuisances, its uncertainty budget as a small table and the verdict; only
/// for a fit with velocity, gain or RC parameters, or one whose model does not explain the
/// recording (empty otherwise, so that plain fits print as before).
pub fn nuisance_text(r: &FitReport) -> String {
    let gof = r.goodness_of_fit.as_ref();
    let explains = gof.is_none_or(|g| g.explains);
    if !has_nuisances(&r.parameters) && explains {
        return String::new();
    }
    let mut s = format!("\n{}:\n", r.name);
    for (e, n) in r.nuisances.iter().enumerate() {
        let who = if r.nuisances.len() > 1 {
            format!("  [{e}] ")
        } else {
            "  ".to_string()
        };
        s.push_str(&format!(
            "{who}impact velocity {} m/s",
            pm(n.velocity_m_s.value, n.velocity_m_s.std, 4)
        ));
        if let Some(rc) = &n.rc_us {
            s.push_str(&format!(", RC {} µs", pm(rc.value, rc.std, 1)));
        }
        s.push('\n');
        if n.gains
            .iter()
            .any(|(_, g)| g.std.is_some() || g.value != 1.0)
        {
            let gains: Vec<String> = n
                .gains
                .iter()
                .map(|(b, g)| format!("{b}: {}", pm(g.value, g.std, 4)))
                .collect();
            s.push_str(&format!("{who}gains {}\n", gains.join(", ")));
        }
    }
    if let Some(b) = &r.budget {
        let cell = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.5}"));
        let row = |name: &str, l: &BudgetLine| {
            format!(
                "  {:<6} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
                name,
                cell(l.statistical),
                cell(l.velocity),
                cell(l.gains),
                cell(l.rc),
                cell(l.trigger),
                cell(l.numerical),
                cell(l.total)
            )
        };
        s.push_str(&format!(
            "  {:<6} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
            "budget",
            "statistic.",
            "+velocity",
            "+gains",
            "+rc",
            "+trigger",
            "numerical",
            "total sd"
        ));
        // The budget's two rows are the first two fitted law parameters (one for a
        // one-parameter law).
        let fitted: Vec<&str> = r
            .parameters
            .fitted_law()
            .map(|(q, _)| symbol(r.law.param_names()[q]))
            .collect();
        match fitted.as_slice() {
            [one] => s.push_str(&row(one, &b.alpha)),
            [a, g, ..] => {
                s.push_str(&row(a, &b.alpha));
                s.push_str(&row(g, &b.gamma));
            }
            [] => {}
        }
    }
    if let Some(g) = gof {
        s.push_str(&format!(
            "  {} (reduced χ² {:.2})\n",
            g.verdict, g.reduced_chi2
        ));
    }
    s
}
