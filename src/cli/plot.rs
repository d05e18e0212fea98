//! `granfit plot`: the paper's validation figures for one experiment (Figs. 2c, 2d, 3/4 and the
//! fit's residuals), as SVG and PNG.

use super::{failure, input_error, option_failure, Failure, Opts};
use granfit::estimate::fit_experiment;
use granfit::figures::{
    default_models, default_sensors, save_all, validation_figures, FigureError,
};
use granfit::io::load_manifest;
use granfit::options::scan::PlotOptions;
use std::path::PathBuf;

/// `granfit plot`'s arguments: the manifest and the options of the library's table.
#[derive(clap::Args)]
pub struct Args {
    /// Experiment manifest (TOML) with recordings.
    manifest: PathBuf,
    #[command(flatten)]
    options: Opts<PlotOptions>,
}

/// Runs `granfit plot`.
pub fn run(a: Args) -> Result<(), Failure> {
    let c = a.options.read()?;
    let fixed = c.fixed().map_err(option_failure)?;
    let extra = c.models().map_err(option_failure)?;
    let exp = load_manifest(&a.manifest).map_err(|e| input_error(e.to_string()))?;
    if exp.traces.is_none() {
        return Err(input_error(format!(
            "{}: no recordings to plot",
            a.manifest.display()
        )));
    }
    let (best, cov, exp) = match fixed {
        Some(p) => (p, None, exp),
        None => {
            let mut settings = c.recording.fit_settings();
            settings.parameters.law = c.law;
            let fit = fit_experiment(&exp, &settings)
                .map_err(|e| failure(format!("{}: fit failed: {e}", a.manifest.display())))?;
            // Plot the recording as the fit read it: baselines removed, time moved by the
            // fitted trigger offset.
            let cov = fit.uncertainty.as_ref().map(|u| u.covariance);
            (fit.params(), cov, fit.corrected(&exp))
        }
    };
    let sensors = c.sensors.clone().unwrap_or_else(|| default_sensors(&exp));
    let mut models = extra.unwrap_or_else(|| default_models(best));
    models.push(best);
    let out = c
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("plots-{}", exp.name)));
    std::fs::create_dir_all(&out)
        .map_err(|e| failure(format!("cannot create {}: {e}", out.display())))?;
    let figures = validation_figures(&exp, best, cov, &sensors, &models).map_err(|e| match e {
        FigureError::NoSensor { .. } => input_error(e.to_string()),
        e => failure(e.to_string()),
    })?;
    save_all(&out, &figures).map_err(|e| failure(e.to_string()))?;
    let at = if best.law().n_params() > 1 {
        best.label_with(4)
    } else {
        best.describe()
    };
    println!(
        "{}: {} figures at {at} → {}",
        exp.name,
        figures.len(),
        out.display()
    );
    Ok(())
}
