//! `granfit compare`: every dissipation law fitted to every experiment, ranked by BIC with
//! Akaike weights, per experiment and over the batch (`granfit::estimate::compare`). Text or
//! one JSON document on stdout; `--out DIR` also writes each experiment's figures (the
//! recording against each law's best fit at two sensors, and the residuals).
//!
//! Exit codes as `granfit fit`: 2 when some input was bad (the others are still compared), 1
//! when some fit failed.

use super::{failure, input_error, option_failure, Failure, Opts};
use granfit::estimate::report::pm;
use granfit::estimate::studies::compare::{compare_experiment, summarize, Comparison};
use granfit::estimate::studies::results::inputs_hash;
use granfit::figures::compare::comparison_figures;
use granfit::figures::save_all;
use granfit::io::load_paths;
use granfit::options::compare::CompareOptions;
use std::io::Write;
use std::path::{Path, PathBuf};

/// `granfit compare`'s arguments: the manifests and the options of the library's table.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Manifests, or folders of manifests (every *.toml directly inside).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    #[command(flatten)]
    pub options: Opts<CompareOptions>,
}

/// `--out DIR` must be a folder and none of the inputs.
fn check_out(paths: &[PathBuf], dir: &Path) -> Result<(), Failure> {
    let clash = paths.iter().any(|p| super::same_file(p, dir));
    if clash || dir.is_file() {
        return Err(input_error(format!(
            "--out {} is a file or one of the inputs (expected a folder for the figures)",
            dir.display()
        )));
    }
    Ok(())
}

/// Runs `granfit compare`.
pub fn run(a: Args) -> Result<(), Failure> {
    let c = a.options.read()?;
    let settings = c.settings().map_err(option_failure)?;
    if let Some(dir) = &c.out {
        check_out(&a.paths, dir)?;
    }
    let mut loaded = load_paths(&a.paths);
    if let Some(shard) = c.results.shard().map_err(option_failure)? {
        loaded = shard.select(loaded);
    }
    let store = c.results.store();
    if let Some(s) = &store {
        s.remove_stale();
    }
    let described = format!("{settings:?}");
    let (mut bad, mut reused) = (0, 0);
    let mut experiments = Vec::new();
    let mut compared = Vec::new();
    let total = loaded.len();
    for (path, exp) in loaded {
        match exp {
            Ok(e) if e.traces.is_some() => {
                let stored = store.as_ref().map(|s| (s, inputs_hash(&e, &described)));
                let resumed = stored
                    .as_ref()
                    .and_then(|(s, hash)| s.resume_comparison(&path, hash));
                reused += usize::from(resumed.is_some());
                let cmp = match resumed {
                    Some(cmp) => cmp,
                    None => {
                        let cmp = compare_experiment(&e, &settings);
                        if let Some((s, hash)) = &stored {
                            s.save_comparison(&path, hash, &cmp)
                                .map_err(|e| failure(e.to_string()))?;
                        }
                        cmp
                    }
                };
                compared.push(cmp);
                experiments.push(e);
            }
            Ok(_) => {
                eprintln!(
                    "granfit: {}: no recordings to compare (expected `traces`)",
                    path.display()
                );
                bad += 1;
            }
            Err(e) => {
                eprintln!("granfit: {e}");
                bad += 1;
            }
        }
    }
    if let Some(s) = &store {
        eprintln!(
            "granfit: {reused} of {total} results reused from {}",
            s.dir.display()
        );
    }
    let comparison = summarize(compared, &settings.laws);
    if let Some(dir) = &c.out {
        write_figures(dir, &experiments, &comparison)?;
    }
    let text = if c.json {
        let mut s = serde_json::to_string_pretty(&comparison)
            .map_err(|e| failure(format!("cannot write JSON: {e}")))?;
        s.push('\n');
        s
    } else {
        text_report(&comparison)
    };
    std::io::stdout()
        .write_all(text.as_bytes())
        .map_err(|e| failure(format!("cannot write to stdout: {e}")))?;
    let failed: usize = comparison
        .experiments
        .iter()
        .flat_map(|e| &e.laws)
        .filter(|l| l.fit.is_err())
        .count();
    for e in &comparison.experiments {
        for l in e.laws.iter() {
            if let Err(err) = &l.fit {
                eprintln!("granfit: {}: law {}: {err}", e.name, l.law);
            }
        }
    }
    if bad > 0 {
        Err(input_error(format!("{bad} inputs could not be compared")))
    } else if failed > 0 {
        Err(failure(format!("{failed} fits failed")))
    } else {
        Ok(())
    }
}

/// Each experiment's figures ([`comparison_figures`]): the recording as the best law's fit
/// read it, every law's best fit as its sensors read it.
fn write_figures(
    dir: &std::path::Path,
    experiments: &[granfit::io::Experiment],
    comparison: &Comparison,
) -> Result<(), Failure> {
    std::fs::create_dir_all(dir)
        .map_err(|e| input_error(format!("cannot create {}: {e}", dir.display())))?;
    for (exp, c) in experiments.iter().zip(&comparison.experiments) {
        let Some(figures) = comparison_figures(exp, c).map_err(|e| failure(e.to_string()))? else {
            continue;
        };
        let written = save_all(dir, &figures).map_err(|e| failure(e.to_string()))?;
        for p in written {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// Per experiment, one line per law; then the batch's totals.
fn text_report(c: &Comparison) -> String {
    let mut s = String::new();
    for e in &c.experiments {
        s.push_str(&format!(
            "{} (n = {}, n_eff = {:.0}, ρ = {:.3})\n",
            e.name, e.samples, e.n_eff, e.rho
        ));
        s.push_str(&format!(
            "  {:<14} {:<42} {:>10} {:>11} {:>11} {:>9} {:>7}\n",
            "law", "parameters ± sd", "cost", "AIC", "BIC", "ΔBIC", "w_AIC"
        ));
        for l in &e.laws {
            let params = match &l.fit {
                Ok(r) => r
                    .law_estimates
                    .iter()
                    .map(|(p, est)| format!("{p} {}", pm(est.value, est.std, 4)))
                    .collect::<Vec<_>>()
                    .join(", "),
                Err(_) => "(fit failed)".into(),
            };
            let cost = l.fit.as_ref().map_or(f64::NAN, |r| r.cost);
            let mark = if Some(l.law) == e.best { " best" } else { "" };
            s.push_str(&format!(
                "  {:<14} {:<42} {:>10.4e} {:>11.1} {:>11.1} {:>9.1} {:>7.3}{mark}\n",
                l.law.name(),
                params,
                cost,
                l.aic,
                l.bic,
                l.delta_bic,
                l.akaike_weight
            ));
        }
        s.push('\n');
    }
    s.push_str(&format!(
        "summary over {} experiments: best law by BIC {}\n",
        c.experiments.len(),
        c.best.map_or("–", |l| l.name())
    ));
    s.push_str(&format!(
        "  {:<14} {:>12} {:>12} {:>7} {:>5}\n",
        "law", "ΣAIC", "ΣBIC", "w_AIC", "wins"
    ));
    for t in &c.totals {
        s.push_str(&format!(
            "  {:<14} {:>12.1} {:>12.1} {:>7.3} {:>5}\n",
            t.law.name(),
            t.aic,
            t.bic,
            t.akaike_weight,
            t.wins
        ));
    }
    s
}
