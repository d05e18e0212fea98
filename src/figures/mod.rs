//! Figures: the paper's validation figures of one experiment, and their rendering.
//!
//! - [`view`]: what they draw ([`View`]): the recording as the fit read it and the model as its
//!   sensors read it;
//! - [`paper`]: the figures built from a view — force maxima
//!   along the chain (the paper's Fig. 2c), pulse velocity against force (Fig. 2d), force
//!   against time beside models (Figs. 3, 4), residuals — and the set `granfit plot` writes
//!   ([`validation_figures`], [`save_all`]);
//! - [`plot`]: `granfit plot` as one call ([`plot_figures`]);
//! - [`compare`]: a recording against every dissipation law's best fit (`granfit compare`);
//! - [`chart`]: line and scatter charts ([`Figure`], [`Series`], [`Style`]);
//! - [`heatmap`]: maps of a value on a grid ([`Heatmap`]; the paper's Fig. 2a, b);
//! - [`work_precision`](mod@work_precision): the simulator's work-precision figure (error against run time);
//! - [`profile`]: a profile likelihood with its threshold and both 95 % intervals
//!   ([`profile_figure`]);
//! - [`design`]: a design's predicted sd against one more sensor's position and the impact
//!   velocity, and its budget ([`design::sensor_figure`], [`design::velocity_figure`],
//!   [`design::budget_figure`]);
//! - [`scan`]: the maps of a D/Δ scan ([`scan::heatmap`]) and every file `granfit scan` writes
//!   ([`scan::write_scan`]);
//! - [`render`]: the output file (`.svg` or `.png`, by extension), font, palette and axes.
//!
//! The drawing modules take plain data; only [`view`], [`paper`] and [`compare`] know
//! experiments and the simulator.
//! The recorded peaks and the noise level they use are those of the model document,
//! `docs/model.md` (§7 "Peaks", §10 "Noise").

pub mod chart;
pub mod compare;
pub mod design;
pub mod heatmap;
pub mod paper;
pub mod plot;
pub mod posterior;
pub mod profile;
pub mod render;
pub mod scan;
pub mod view;
pub mod work_precision;

pub use chart::{Figure, Legend, Note, Series, Style};
pub use compare::compare_figures;
pub use heatmap::Heatmap;
pub use paper::{
    conditions, default_models, default_sensors, model_label, noise_std, peak_profile,
    pulse_velocities, recorded_pulses, residuals, save_all, traces_vs_models, validation_figures,
    velocity_vs_force, FigureError, VelocityPoints,
};
pub use plot::{plot_figures, PlotFailure, Plotted};
pub use profile::profile_figure;
pub use render::{color, PlotError};
pub use view::{band_factor, model_peaks, peak_band, View};
pub use work_precision::{
    save_work_precision, work_precision, WorkPrecisionFigure, WorkPrecisionRow,
};
