//! `granfit plot`: the paper's validation figures for one experiment (Figs. 2c, 2d, 3/4 and the
//! fit's residuals), as SVG and PNG, drawn as the sensors read the fitted model
//! ([`granfit::figures::plot_figures`]).

use super::{failure, input_error, option_failure, Failure, Opts};
use granfit::figures::{plot_figures, save_all, FigureError, PlotFailure};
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
    c.fixed().map_err(option_failure)?;
    c.models().map_err(option_failure)?;
    let exp = load_manifest(&a.manifest).map_err(|e| input_error(e.to_string()))?;
    let plotted = plot_figures(&exp, &c).map_err(|e| match e {
        PlotFailure::Options(e) => option_failure(e),
        PlotFailure::NoRecordings(_) | PlotFailure::Figure(FigureError::NoSensor { .. }) => {
            input_error(e.to_string())
        }
        e => failure(e.to_string()),
    })?;
    let out = c
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("plots-{}", exp.name)));
    std::fs::create_dir_all(&out)
        .map_err(|e| failure(format!("cannot create {}: {e}", out.display())))?;
    save_all(&out, &plotted.figures).map_err(|e| failure(e.to_string()))?;
    println!(
        "{}: {} figures at {} → {}",
        exp.name,
        plotted.figures.len(),
        plotted.at,
        out.display()
    );
    Ok(())
}
