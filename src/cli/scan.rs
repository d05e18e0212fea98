//! `granfit scan`: the paper's D/Δ maps, their valleys and intersection, beside the fit.

use super::{failure, input_error, option_failure, Failure, Opts};
use granfit::estimate::fit_experiment;
use granfit::estimate::studies::scan::{scan_experiment, Axis};
use granfit::estimate::studies::scan_files::estimate_summary;
use granfit::figures::scan::{write_scan, ScanFilesError};
use granfit::io::load_manifest;
use granfit::options::scan::ScanOptions;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;

/// `granfit scan`'s arguments: the manifest and the options of the library's table.
#[derive(clap::Args)]
pub struct Args {
    /// Experiment manifest (TOML) with recordings.
    manifest: PathBuf,
    #[command(flatten)]
    options: Opts<ScanOptions>,
}

/// Runs `granfit scan`.
pub fn run(a: Args) -> Result<(), Failure> {
    let c = a.options.read()?;
    let (alpha, gamma) = c.check().map_err(option_failure)?;
    let exp = load_manifest(&a.manifest).map_err(|e| input_error(e.to_string()))?;
    // The derivative-based fit: reported beside the paper's estimate, and the default grid's
    // centre.
    let mut fit_settings = c.recording.fit_settings();
    fit_settings.parameters.law = c.law;
    let fit = fit_experiment(&exp, &fit_settings)
        .map_err(|e| failure(format!("{}: fit failed: {e}", a.manifest.display())))?;
    // The maps compare the model with the recording as the fit read it (baselines removed,
    // time moved by the fitted trigger offset).
    let exp = fit.corrected(&exp);
    let (alpha_around, gamma_around) = Axis::around(fit.params());
    let alpha = alpha.unwrap_or(alpha_around);
    let gamma = gamma.unwrap_or(gamma_around);
    let settings = c.settings();
    let out = c
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("scan-{}", exp.name)));
    std::fs::create_dir_all(&out)
        .map_err(|e| failure(format!("cannot create {}: {e}", out.display())))?;
    let bar = ProgressBar::new((alpha.n * gamma.n) as u64);
    if std::io::stderr().is_terminal() {
        bar.set_style(
            ProgressStyle::with_template("scan {bar:40} {pos}/{len} points ({eta})")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
    } else {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    let started = std::time::Instant::now();
    let scan = scan_experiment(&exp, &alpha, &gamma, &settings, &|| bar.inc(1))
        .map_err(|e| input_error(e.to_string()))?;
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    let summary = estimate_summary(&scan, &fit, (&alpha, &gamma), seconds);
    write_scan(&exp, &out, &scan, &fit, &summary).map_err(|e| match e {
        ScanFilesError::Input(_) => input_error(e.to_string()),
        e => failure(e.to_string()),
    })?;
    println!(
        "{}: {}×{} scan in {seconds:.2} s → {}",
        scan.name,
        alpha.n,
        gamma.n,
        out.display()
    );
    println!("  sensor  α (intersection)  γ (intersection)  valleys cross");
    for s in &scan.sensors {
        println!(
            "  {:6}  {:17.4}  {:17.4}  {}",
            s.bead, s.alpha, s.gamma, s.crossed
        );
    }
    println!(
        "  paper's estimate (mean of sensors): α = {:.4}, γ = {:.4}  (grid steps {:.4}, {:.4})",
        scan.alpha, scan.gamma, scan.alpha_step, scan.gamma_step
    );
    let (fa, fg) = (fit.alpha().value, fit.gamma().value);
    let std = |s: Option<f64>| s.map_or("—".to_string(), |v| format!("{v:.4}"));
    println!(
        "  derivative-based fit:                α = {fa:.4} ± {}, γ = {fg:.4} ± {}",
        std(fit.alpha().std),
        std(fit.gamma().std)
    );
    Ok(())
}
