//! `granfit plot`: the paper's validation figures for one experiment (Figs. 2c, 2d, 3/4 and the
//! fit's residuals), as SVG and PNG.

use super::{corrected, failure, input_error, Failure, RecordingOptions};
use granfit::chain::law::Law;
use granfit::estimate::parameters::describe;
use granfit::estimate::{fit_experiment, FitSettings};
use granfit::figures::{
    default_models, default_sensors, save_all, validation_figures, FigureError,
};
use granfit::io::load_manifest;
use granfit::Params;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Experiment manifest (TOML) with recordings.
    manifest: PathBuf,
    /// Output folder (default: plots-<name> in the current folder).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Use this α instead of fitting (needs --gamma; no ±sd band then).
    #[arg(long, requires = "gamma")]
    alpha: Option<f64>,
    /// Use this γ instead of fitting (needs --alpha).
    #[arg(long, allow_hyphen_values = true, requires = "alpha")]
    gamma: Option<f64>,
    /// Sensors for the force-against-time figures (default: the second and the second-to-last
    /// recorded sensor, as the paper's Fig. 3 shows beads 16 and 56).
    #[arg(long, value_delimiter = ',')]
    sensors: Option<Vec<usize>>,
    /// Extra (α, γ) models for the force-against-time figures, `A,G;A,G` (default: α = 1 and
    /// α = 1.4 at the fitted γ, beside the fit — the paper's Fig. 4c comparison).
    #[arg(long, allow_hyphen_values = true)]
    compare: Option<String>,
    /// Dissipation law of the fit (default laplacian; see `granfit fit --law`). --alpha/--gamma
    /// and --compare are the paper's law's (α, γ).
    #[arg(long, value_enum, ignore_case = true, default_value = "laplacian")]
    law: Law,
    #[command(flatten)]
    recording: RecordingOptions,
}

fn parse_models(text: &str) -> Result<Vec<Params>, Failure> {
    text.split(';')
        .filter(|s| !s.trim().is_empty())
        .map(|pair| {
            let v: Vec<&str> = pair.split(',').collect();
            let num = |s: &str| s.trim().parse::<f64>().ok().filter(|x| x.is_finite());
            match (
                v.len(),
                v.first().and_then(|s| num(s)),
                v.get(1).and_then(|s| num(s)),
            ) {
                (2, Some(a), Some(g)) if a > 0.0 => Ok(Params::new(a, g)),
                _ => Err(input_error(format!(
                    "--compare: '{pair}' is not an (α, γ) pair (expected e.g. 1.4,-6 with α > 0)"
                ))),
            }
        })
        .collect()
}

pub fn run(a: Args) -> Result<(), Failure> {
    let exp = load_manifest(&a.manifest).map_err(|e| input_error(e.to_string()))?;
    if exp.traces.is_none() {
        return Err(input_error(format!(
            "{}: no recordings to plot",
            a.manifest.display()
        )));
    }
    let (best, cov, exp) = match (a.alpha, a.gamma) {
        (Some(al), Some(g)) => {
            let p = Params::new(al, g);
            p.validate().map_err(|e| input_error(e.to_string()))?;
            (p, None, exp)
        }
        (Some(_), _) | (_, Some(_)) if a.law != Law::Laplacian => {
            return Err(input_error(format!(
                "--alpha/--gamma plot the paper's law; with --law {} the fit gives the parameters",
                a.law
            )))
        }
        _ => {
            let settings = FitSettings {
                law: a.law,
                ..a.recording.fit_settings()?
            };
            let fit = fit_experiment(&exp, &settings)
                .map_err(|e| failure(format!("{}: fit failed: {e}", a.manifest.display())))?;
            // Plot the recording as the fit read it: baselines removed, time moved by the fitted trigger offset.
            let cov = fit.uncertainty.as_ref().map(|u| u.covariance);
            (fit.params(), cov, corrected(&exp, &fit))
        }
    };
    let sensors = a.sensors.unwrap_or_else(|| default_sensors(&exp));
    let mut models = match &a.compare {
        Some(t) => parse_models(t)?,
        None => default_models(best),
    };
    models.push(best);
    let out = a
        .out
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
        describe(&best)
    };
    println!(
        "{}: {} figures at {at} → {}",
        exp.name,
        figures.len(),
        out.display()
    );
    Ok(())
}
