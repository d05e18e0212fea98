//! `granfit profile`: profile likelihoods of the law's parameters of one experiment, with the
//! profile 95 % interval beside the Wald interval (`granfit::estimate::profile`); with
//! `--results DIR` kept in `DIR` and, with `--resume`, reused when its inputs are the same.
//!
//! Exit codes: 2 for bad input (a manifest that does not load, an unknown or foreign parameter
//! name, a bad option, an output that would overwrite an input), 1 when the fit fails.

use super::{failure, input_error, option_failure, output_file, Failure, Opts};
use granfit::estimate::studies::profile::{profile, ParameterProfile, ProfileReport};
use granfit::estimate::studies::results::inputs_hash;
use granfit::estimate::FitError;
use granfit::figures::profile::decimals;
use granfit::figures::profile_figure;
use granfit::io::{load_manifest, Experiment};
use granfit::options::profile::ProfileOptions;
use std::io::Write;
use std::path::{Path, PathBuf};

/// `granfit profile`'s arguments: the manifest and the options of the library's table.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Experiment manifest (TOML) with recordings.
    manifest: PathBuf,
    #[command(flatten)]
    options: Opts<ProfileOptions>,
}

/// A library error as a CLI failure: bad settings are bad input (exit 2).
fn fit_failure(what: &Path, e: FitError) -> Failure {
    match e {
        FitError::Settings(m) => input_error(m.to_string()),
        e => failure(format!("{}: {e}", what.display())),
    }
}

/// Runs `granfit profile`.
pub fn run(a: Args) -> Result<(), Failure> {
    let c = a.options.read()?;
    let (settings, grid) = c.settings().map_err(option_failure)?;
    let exp = load_manifest(&a.manifest).map_err(|e| input_error(e.to_string()))?;
    let store = c.results.store();
    if let Some(s) = &store {
        s.remove_stale();
    }
    let stored = store
        .as_ref()
        .map(|s| (s, inputs_hash(&exp, &format!("{settings:?} {grid:?}"))));
    let resumed = stored
        .as_ref()
        .and_then(|(s, hash)| s.resume_profile(&a.manifest, hash));
    let reused = usize::from(resumed.is_some());
    let report = match resumed {
        Some(r) => r,
        None => {
            let r = profile(&exp, &settings, &grid).map_err(|e| fit_failure(&a.manifest, e))?;
            if let Some((s, hash)) = &stored {
                s.save_profile(&a.manifest, hash, &r)
                    .map_err(|e| failure(e.to_string()))?;
            }
            r
        }
    };
    if let Some(s) = &store {
        eprintln!(
            "granfit: {reused} of 1 results reused from {}",
            s.dir.display()
        );
    }
    let mut doc = format!("{:#}\n", report.document());
    if let Some(out) = &c.out {
        write_outputs(&exp, out, &report, &doc)?;
    }
    if !c.json {
        doc = text_report(&report);
    }
    std::io::stdout()
        .write_all(doc.as_bytes())
        .map_err(|e| failure(format!("cannot write to stdout: {e}")))
}

/// One line per parameter: estimate ± sd, the profile interval, the Wald interval, ΔΦ*.
pub fn text_report(r: &ProfileReport) -> String {
    let f = &r.fit;
    let mut s = format!(
        "{} ({} law): Φ = {:.6e} at the fit, {}\n",
        f.name, f.law, f.cost, f.status
    );
    s.push_str(&format!(
        "{:<8} {:>22} {:>28} {:>28} {:>10} {:>6}\n",
        "param", "estimate ± sd", "profile 95 %", "Wald 95 %", "ΔΦ*", "points"
    ));
    for p in &r.parameters {
        s.push_str(&line(p));
    }
    for p in &r.parameters {
        for n in &p.notes {
            s.push_str(&format!("note: {}: {n}\n", p.name));
        }
    }
    if r.parameters.iter().any(|p| p.interval.contains(&None)) {
        s.push_str("open: the profile reached a bound (or a failed re-fit) before its threshold\n");
    }
    s
}

fn line(p: &ParameterProfile) -> String {
    let d = decimals(p.std);
    let side = |v: Option<f64>| v.map_or("open".to_string(), |v| format!("{v:.d$}"));
    let interval = format!("[{}, {}]", side(p.interval[0]), side(p.interval[1]));
    let wald = format!("[{:.d$}, {:.d$}]", p.wald[0], p.wald[1]);
    format!(
        "{:<8} {:>22} {:>28} {:>28} {:>10.3e} {:>6}\n",
        p.name,
        format!("{:.d$} ± {:.d$}", p.estimate, p.std),
        interval,
        wald,
        p.threshold,
        p.points.len()
    )
}

/// Writes the figures and the JSON into `out` (never over an input).
fn write_outputs(
    exp: &Experiment,
    out: &Path,
    report: &ProfileReport,
    json: &str,
) -> Result<(), Failure> {
    std::fs::create_dir_all(out)
        .map_err(|e| failure(format!("cannot create {}: {e}", out.display())))?;
    let output = |name: &str| output_file(exp, out, name);
    let p = output("profile.json")?;
    granfit::io::files::write_atomic(&p, json)
        .map_err(|e| failure(format!("cannot write {}: {e}", p.display())))?;
    for param in &report.parameters {
        let fig = profile_figure(param, &report.fit.name);
        for ext in ["svg", "png"] {
            let p = output(&format!("profile-{}.{ext}", param.name))?;
            fig.save(&p).map_err(|e| failure(e.to_string()))?;
        }
    }
    Ok(())
}
