//! The work-precision figure of the simulator: error against run time, one curve per
//! integration method and run kind (forward, or with the sensitivities), one marker per
//! tolerance, labelled by its rtol.
//!
//! It takes plain measured rows ([`WorkPrecisionRow`]); the `work_precision` example measures
//! them on the benchmark scene (README, "Benchmarks") and writes `docs/work_precision.svg`
//! and `.png`. The error measure is that of the model document's accuracy statement
//! (`docs/model.md`): max |F − F_ref| over the record divided by the peak force, against a
//! tight reference solve.

use super::chart::{Figure, Legend, Note, Series, Style};
use super::render::PlotError;
use crate::ode::Method;
use std::path::{Path, PathBuf};

/// One measured point: a method at one tolerance, forward or with sensitivities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkPrecisionRow {
    /// The integration method.
    pub method: Method,
    /// Whether the run computed the sensitivities too.
    pub sensitivities: bool,
    /// The integrator's relative tolerance.
    pub rtol: f64,
    /// Median wall time of one run (ms).
    pub median_ms: f64,
    /// max |F − F_ref| / peak force.
    pub error: f64,
}

/// The method's name as the figure and the README spell it.
pub fn method_name(method: Method) -> &'static str {
    match method {
        Method::Dopri5 => "DOPRI5",
        Method::Dop853 => "DOP853",
    }
}

/// An rtol as a short label: `1e-8`, `3e-9`.
fn rtol_label(rtol: f64) -> String {
    format!("{rtol:.0e}")
}

/// The curves' order, palette colours and label placement: DOPRI5 blue, DOP853 red, with
/// sensitivities purple / orange and dashed; forward labels above the markers, the others below.
const KINDS: [(Method, bool, usize); 4] = [
    (Method::Dopri5, false, 0),
    (Method::Dopri5, true, 4),
    (Method::Dop853, false, 1),
    (Method::Dop853, true, 3),
];

/// The work-precision chart and the rtol labels of its markers.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkPrecisionFigure {
    /// The chart.
    pub figure: Figure,
    /// One rtol label per marker.
    pub notes: Vec<Note>,
}

impl WorkPrecisionFigure {
    /// Writes the figure to `path` (.svg or .png).
    pub fn save(&self, path: &Path) -> Result<(), PlotError> {
        self.figure.save_with_notes(path, &self.notes)
    }
}

/// The figure of `rows` (log–log: median ms against error / peak), titled `title`. Kinds
/// absent from `rows` are left out; each curve runs from the loosest tolerance to the
/// tightest.
pub fn work_precision(rows: &[WorkPrecisionRow], title: &str) -> WorkPrecisionFigure {
    let mut series = Vec::new();
    let mut notes = Vec::new();
    for (method, sens, color) in KINDS {
        let mut kind: Vec<&WorkPrecisionRow> = rows
            .iter()
            .filter(|r| r.method == method && r.sensitivities == sens)
            .collect();
        if kind.is_empty() {
            continue;
        }
        kind.sort_by(|a, b| b.rtol.total_cmp(&a.rtol));
        let pts: Vec<(f64, f64)> = kind.iter().map(|r| (r.median_ms, r.error)).collect();
        let what = if sens {
            "forward + sensitivities"
        } else {
            "forward"
        };
        let line = if sens { Style::Dashed } else { Style::Line };
        let label = format!("{}, {what}", method_name(method));
        series.push(Series::new(label, pts.clone(), line, color));
        series.push(Series::new("", pts, Style::Points, color));
        let offset = if sens { (6, 4) } else { (6, -18) };
        notes.extend(kind.iter().map(|r| Note {
            at: (r.median_ms, r.error),
            text: rtol_label(r.rtol),
            offset,
            color,
        }));
    }
    let figure = Figure {
        title: title.into(),
        x_label: "median run time (ms)".into(),
        y_label: "error: max |F − F_ref| / peak".into(),
        log_x: true,
        log_y: true,
        series,
        legend: Legend::UpperRight,
        ..Default::default()
    };
    WorkPrecisionFigure { figure, notes }
}

/// Writes the figure of `rows` as `work_precision.svg` and `work_precision.png` in `dir`
/// (created if missing) and returns the two paths.
pub fn save_work_precision(
    rows: &[WorkPrecisionRow],
    title: &str,
    dir: &Path,
) -> Result<[PathBuf; 2], PlotError> {
    std::fs::create_dir_all(dir).map_err(|e| PlotError::Draw {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let fig = work_precision(rows, title);
    let paths = ["svg", "png"].map(|ext| dir.join(format!("work_precision.{ext}")));
    for p in &paths {
        fig.save(p)?;
    }
    Ok(paths)
}
