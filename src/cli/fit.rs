//! `granfit fit`: fit a dissipation law to experiments, a readable table or one JSON document
//! on stdout. The options are the library's (`granfit::options::fit`).
//!
//! Real recordings: `--fit-trigger` fits a trigger offset t₀ per experiment, `--baseline
//! pre-pulse` (the default) subtracts each sensor's pre-pulse mean, and the manifest's stated
//! uncertainties (`impact_velocity_sd_m_s`, `[sensors] gain_sd`, `rc_us`, `rc_sd_us`) make the
//! nuisances fitted parameters with priors (`--fix`, `--free` override); the text report then
//! shows each experiment's nuisances, the uncertainty budget and the goodness-of-fit verdict.
//!
//! Exit codes: 0 when every experiment was fitted; 2 when some input was bad (a manifest or
//! traces file that does not load, a bad option) — the other experiments are still fitted and
//! reported; 1 when some fit failed (and no input was bad).

use super::{failure, option_failure, Failure, Opts};
use granfit::estimate::inference::{has_nuisances, BudgetLine};
use granfit::estimate::report::pm;
use granfit::estimate::studies::batch::{
    fit_stored, BatchOptions, BatchResult, EntryError, Protocol,
};
use granfit::estimate::studies::table::table_text;
use granfit::estimate::{BoundSide, FitReport, FitSettings, FitStatus};
use granfit::io::{load_paths, Experiment, LoadError};
use granfit::options::fit::FitCommand;
use granfit::options::results::ResultsOptions;
use granfit::Law;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

/// `granfit fit`'s arguments: the manifests and the options of the library's table.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Manifests, or folders of manifests (every *.toml directly inside).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    #[command(flatten)]
    pub options: Opts<FitCommand>,
}

/// Fits the loaded manifests with a progress bar on stderr when it is a terminal.
pub fn fit_with_progress(
    loaded: Vec<(PathBuf, Result<Experiment, LoadError>)>,
    settings: &FitSettings,
    opts: &BatchOptions,
    results: &ResultsOptions,
) -> Result<BatchResult, Failure> {
    let loaded = match results.shard().map_err(option_failure)? {
        Some(shard) => shard.select(loaded),
        None => loaded,
    };
    let store = results.store();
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
    let result = fit_stored(loaded, settings, opts, store.as_ref(), &progress);
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if let Some(s) = &store {
        eprintln!(
            "granfit: {} of {} results reused from {}",
            result.reused,
            result.entries.len(),
            s.dir.display()
        );
    }
    Ok(result)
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
                EntryError::Results(re) => eprintln!("granfit: {re}"),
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

/// Runs `granfit fit`.
pub fn run(a: Args) -> Result<(), Failure> {
    let c = a.options.read()?;
    c.check().map_err(option_failure)?;
    let settings = c.fit.settings().map_err(option_failure)?;
    let paper = c.protocol == Protocol::Paper;
    let opts = BatchOptions {
        paper,
        pooled: c.pooled,
    };
    let result = fit_with_progress(load_paths(&a.paths), &settings, &opts, &c.results)?;
    let text = if c.json {
        let mut s = serde_json::to_string_pretty(&result.document())
            .map_err(|e| failure(format!("cannot write JSON: {e}")))?;
        s.push('\n');
        s
    } else {
        text_report(&result, paper)
    };
    std::io::stdout()
        .write_all(text.as_bytes())
        .map_err(|e| failure(format!("cannot write to stdout: {e}")))?;
    report_errors(&result)
}

/// The readable report: one line per experiment (with the trigger offset t₀ when fitted),
/// notes on the inputs, then per-material summaries.
pub fn text_report(result: &BatchResult, paper: bool) -> String {
    let fitted = || result.entries.iter().filter_map(|e| e.result.as_ref().ok());
    let trigger = fitted().any(|f| !f.report.trigger_offsets.is_empty());
    let law = fitted().next().map_or(Law::Laplacian, |f| f.report.law);
    let header = |q: usize| law.params().get(q).map_or("", |p| p.spec().column);
    let (h1, h2) = (header(0), header(1));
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
        r.law_estimates.iter().any(|(_, e)| e.bound.is_some())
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
    if law.is_alpha_gamma() {
        s.push('\n');
        s.push_str(&table_text(&result.rows()));
    }
    s
}

/// One experiment's nuisances, its uncertainty budget as a small table and the verdict; only
/// for a fit with velocity, gain or RC parameters, or one whose model does not explain the
/// recording (empty otherwise: a plain fit prints its estimates, notes and table only).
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
            .map(|(q, _)| r.law.params()[q].spec().header)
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
