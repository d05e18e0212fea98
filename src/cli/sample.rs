//! `granfit sample`: the posterior of the law's parameters and every fitted nuisance of one
//! experiment (or, with `--pooled`, of several sharing the law's parameters), sampled with NUTS
//! (`granfit::estimate::posterior`): a summary beside the Laplace approximation and the fit,
//! the diagnostics' warnings, `--json`, and with `--out DIR` the draws and figures.
//!
//! Exit codes: 2 for bad input (a manifest that does not load, a bad prior or count, several
//! manifests without `--pooled`, an output that would overwrite an input), 1 when the fit or a
//! chain fails.

use super::{failure, input_error, option_failure, output_file, Failure, Opts};
use granfit::estimate::posterior::predictive::predictive_bands;
use granfit::estimate::posterior::{sample_experiments, SampleError, SampleReport};
use granfit::estimate::FitError;
use granfit::figures::posterior::{pair_figure, predictive_figure};
use granfit::figures::profile::decimals;
use granfit::io::{load_paths, Experiment};
use granfit::options::sample::SampleOptions;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

/// `granfit sample`'s arguments: the manifests and the options of the library's table.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Experiment manifests (TOML) with recordings: one, or several (folders, campaign files)
    /// with --pooled.
    #[arg(required = true)]
    manifests: Vec<PathBuf>,
    #[command(flatten)]
    options: Opts<SampleOptions>,
}

/// A library error as a CLI failure: bad settings are bad input (exit 2).
fn sample_failure(what: &str, e: SampleError) -> Failure {
    match e {
        SampleError::Settings(_) | SampleError::Prior(_) => input_error(e.to_string()),
        SampleError::Fit(FitError::Settings(m)) => input_error(m.to_string()),
        e => failure(format!("{what}: {e}")),
    }
}

/// Runs `granfit sample`.
pub fn run(a: Args) -> Result<(), Failure> {
    let c = a.options.read()?;
    let (fit, settings) = c.settings().map_err(option_failure)?;
    let exps = load_paths(&a.manifests)
        .into_iter()
        .map(|(_, r)| r.map_err(|e| input_error(e.to_string())))
        .collect::<Result<Vec<Experiment>, Failure>>()?;
    if exps.len() > 1 && !c.pooled {
        return Err(input_error(format!(
            "{} experiments given: sample one, or give --pooled for one posterior shared by all",
            exps.len()
        )));
    }
    let refs: Vec<&Experiment> = exps.iter().collect();
    let bars = progress_bars(settings.chains, (settings.tune + settings.draws) as u64);
    let tick = |chain: usize| {
        if let Some((_, bars)) = &bars {
            bars[chain].inc(1);
        }
    };
    let what = a
        .manifests
        .iter()
        .map(|m| m.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    let report = sample_experiments(&refs, &fit, &settings, &tick);
    if let Some((m, bars)) = bars {
        bars.iter().for_each(|b| b.finish_and_clear());
        let _ = m.clear();
    }
    let report = report.map_err(|e| sample_failure(&what, e))?;
    let doc = format!("{:#}\n", report.document());
    if let Some(out) = &c.out {
        write_outputs(&refs, out, &report, &doc)?;
    }
    let text = if c.json { doc } else { text_report(&report) };
    std::io::stdout()
        .write_all(text.as_bytes())
        .map_err(|e| failure(format!("cannot write to stdout: {e}")))
}

/// A bar per chain on a terminal (stderr), none otherwise.
fn progress_bars(
    chains: usize,
    len: u64,
) -> Option<(indicatif::MultiProgress, Vec<indicatif::ProgressBar>)> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let m = indicatif::MultiProgress::new();
    let style = indicatif::ProgressStyle::with_template(
        "chain {prefix} [{bar:30}] {pos}/{len} {per_sec} eta {eta}",
    )
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
    .progress_chars("=> ");
    let bars = (0..chains)
        .map(|c| {
            let b = m.add(indicatif::ProgressBar::new(len));
            b.set_style(style.clone());
            b.set_prefix(c.to_string());
            b
        })
        .collect();
    Some((m, bars))
}

/// Most nuisance lines the text report shows (the JSON and draws.csv have all).
const TEXT_NUISANCES: usize = 12;

/// The summary: a line per parameter, then the diagnostics and warnings.
pub fn text_report(r: &SampleReport) -> String {
    let s = &r.settings;
    let mut out = format!(
        "{} ({} law): {} chains × {} draws ({} tuning), seed {}, {:.1} s ({} density evaluations; \
         fit {:.2} s)\n",
        r.fit.name,
        r.fit.law,
        s.chains,
        s.draws,
        s.tune,
        s.seed,
        r.seconds,
        r.evaluations(),
        r.fit.seconds
    );
    out.push_str(&format!(
        "{:<14} {:>22} {:>12} {:>12} {:>12} {:>6} {:>6} {:>6} {:>22} {:>22}\n",
        "param",
        "mean ± sd",
        "5 %",
        "50 %",
        "95 %",
        "R̂",
        "ESS b",
        "ESS t",
        "Laplace",
        "fit (D + Δ)"
    ));
    let mut nuisances = 0;
    for p in &r.summary {
        if p.prior.is_none() {
            nuisances += 1;
            if nuisances > TEXT_NUISANCES {
                continue;
            }
        }
        let d = decimals(p.sd);
        let pm = |m: f64, s: f64| {
            if s.is_finite() {
                format!("{m:.d$} ± {s:.d$}")
            } else {
                format!("{m:.d$}")
            }
        };
        out.push_str(&format!(
            "{:<14} {:>22} {:>12.d$} {:>12.d$} {:>12.d$} {:>6.3} {:>6.0} {:>6.0} {:>22} {:>22}\n",
            p.name,
            pm(p.mean, p.sd),
            p.q05,
            p.q50,
            p.q95,
            p.rhat,
            p.ess_bulk,
            p.ess_tail,
            pm(p.laplace_mean, p.laplace_std),
            pm(p.fit_estimate, p.fit_std),
        ));
    }
    if nuisances > TEXT_NUISANCES {
        out.push_str(&format!(
            "… and {} more nuisances (--json or --out for all)\n",
            nuisances - TEXT_NUISANCES
        ));
    }
    let depth: Vec<String> = r
        .chains
        .iter()
        .map(|c| {
            format!(
                "{:.1}",
                c.depth.iter().sum::<u64>() as f64 / c.depth.len().max(1) as f64
            )
        })
        .collect();
    let bfmi: Vec<String> = r.e_bfmi.iter().map(|e| format!("{e:.2}")).collect();
    out.push_str(&format!(
        "divergences {}, mean tree depth {}, E-BFMI {}\n",
        r.divergences(),
        depth.join("/"),
        bfmi.join("/")
    ));
    for w in &r.warnings {
        out.push_str(&format!("warning: {w}\n"));
    }
    out
}

/// Writes the draws and the JSON into `out` (never over an input).
fn write_outputs(
    exps: &[&Experiment],
    out: &Path,
    report: &SampleReport,
    json: &str,
) -> Result<(), Failure> {
    std::fs::create_dir_all(out)
        .map_err(|e| failure(format!("cannot create {}: {e}", out.display())))?;
    // Never over any shot's inputs.
    let path = |name: &str| -> Result<PathBuf, Failure> {
        let mut p = out.join(name);
        for e in exps {
            p = output_file(e, out, name)?;
        }
        Ok(p)
    };
    let write = |name: &str, text: &str| -> Result<(), Failure> {
        let p = path(name)?;
        granfit::io::files::write_atomic(&p, text)
            .map_err(|e| failure(format!("cannot write {}: {e}", p.display())))
    };
    write("sample.json", json)?;
    write("draws.csv", &report.draws_csv())?;
    let save = |name: &str, fig: &granfit::figures::Figure| -> Result<(), Failure> {
        for ext in ["svg", "png"] {
            let p = path(&format!("{name}.{ext}"))?;
            fig.save(&p).map_err(|e| failure(e.to_string()))?;
        }
        Ok(())
    };
    if let Some(fig) = pair_figure(report) {
        save("posterior-pair", &fig)?;
    }
    // Two sensors: the first and the last of the first shot.
    let n = report.targets.first().map_or(0, |t| t.sensors.len());
    let sensors: Vec<usize> = if n > 1 { vec![0, n - 1] } else { vec![0] };
    let bands = predictive_bands(report, exps, &sensors, PREDICTIVE_DRAWS)
        .map_err(|e| failure(e.to_string()))?;
    for b in bands.iter().filter(|b| b.member == 0) {
        save(
            &format!("posterior-predictive-{}", b.bead),
            &predictive_figure(&report.fit.name, b),
        )?;
    }
    Ok(())
}

/// Draws the predictive bands are computed at (a forward solve each).
const PREDICTIVE_DRAWS: usize = 200;
