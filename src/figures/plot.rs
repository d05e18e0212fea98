//! `granfit plot` and Python's `granfit.plot` as one library call ([`plot_figures`]): the
//! experiment fitted with the options' settings (or taken at the α, γ given), its [`View`], and
//! the validation figures of it.

use super::paper::{default_models, default_sensors, validation_figures, FigureError};
use super::view::View;
use super::Figure;
use crate::estimate::fit::{fit_experiment, FitError, FitReport};
use crate::io::Experiment;
use crate::options::scan::PlotOptions;
use crate::options::OptionError;

/// Why the figures of an experiment could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotFailure {
    /// An option the command cannot use.
    #[error(transparent)]
    Options(#[from] OptionError),
    /// The experiment has no recordings.
    #[error("{0}: no recordings to plot")]
    NoRecordings(String),
    /// The fit failed.
    #[error("{name}: fit failed: {source}")]
    Fit {
        /// The experiment's manifest (or name).
        name: String,
        /// Why.
        #[source]
        source: FitError,
    },
    /// A figure could not be built.
    #[error(transparent)]
    Figure(#[from] FigureError),
}

/// The figures of one experiment, with the fit they draw.
#[derive(Debug, Clone)]
pub struct Plotted {
    /// The figures by file stem ([`validation_figures`]).
    pub figures: Vec<(String, Figure)>,
    /// The fit (`None` when the options gave α and γ).
    pub fit: Option<FitReport>,
    /// The model's parameters, as the command prints them.
    pub at: String,
}

/// The validation figures of `exp` under `options`: fitted with its settings (the nuisances
/// the manifest states, the options' trigger and baseline) unless `options` gives α and γ; the
/// comparison models (`compare`, default [`default_models`]) with the same nuisances; at the
/// sensors `options.sensors` (default [`default_sensors`]).
pub fn plot_figures(exp: &Experiment, options: &PlotOptions) -> Result<Plotted, PlotFailure> {
    let fixed = options.fixed()?;
    let extra = options.models()?;
    let name = exp.manifest_path.display().to_string();
    if exp.traces.is_none() {
        return Err(PlotFailure::NoRecordings(name));
    }
    let fit = match fixed {
        Some(p) => Err(p),
        None => {
            let mut settings = options.recording.fit_settings();
            settings.parameters.law = options.law;
            Ok(fit_experiment(exp, &settings)
                .map_err(|source| PlotFailure::Fit { name, source })?)
        }
    };
    // A fit's view, or the given parameters' with the stated nuisances.
    let view = match &fit {
        Ok(f) => View::of_fit(exp, f),
        Err(p) => View::stated(exp, *p),
    };
    let best = view.readout.params;
    let sensors = options
        .sensors
        .clone()
        .unwrap_or_else(|| default_sensors(&view.exp));
    let mut models = extra.unwrap_or_else(|| default_models(best));
    models.push(best);
    let figures = validation_figures(&view, &sensors, &models)?;
    let at = if best.law().n_params() > 1 {
        best.label_with(4)
    } else {
        best.describe()
    };
    drop(view);
    Ok(Plotted {
        figures,
        fit: fit.ok(),
        at,
    })
}
