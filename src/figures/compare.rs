//! The figures of `granfit compare`: a recording against each law's best fit at two sensors, and
//! the residuals of every law there (`docs/model.md` §13, "Comparing dissipation laws").

use super::paper::{default_sensors, traces_vs_models, FigureError};
use super::view::traces;
use super::view::View;
use super::{Figure, Series, Style};
use crate::chain::law::Params;
use crate::estimate::fit::Readout;
use crate::estimate::studies::compare::ExperimentComparison;
use crate::io::Experiment;

/// The figures `granfit compare --out` writes for one experiment ([`compare_figures`] at its
/// default sensors): the recording as the best law's fit read it, and every law that was fitted
/// as its sensors read it. `None` when no law's fit succeeded.
pub fn comparison_figures(
    exp: &Experiment,
    c: &ExperimentComparison,
) -> Result<Option<Vec<(String, Figure)>>, FigureError> {
    let Some(reference) = c
        .laws
        .iter()
        .find(|l| Some(l.law) == c.best)
        .and_then(|l| l.fit.as_ref().ok())
    else {
        return Ok(None);
    };
    let view = View::of_fit(exp, reference);
    let models: Vec<Readout> = c
        .laws
        .iter()
        .filter_map(|l| l.fit.as_ref().ok())
        .map(|f| Readout::of_fit(f, exp))
        .collect();
    compare_figures(&view, &models, &default_sensors(&view.exp)).map(Some)
}

/// The figures of one experiment, by file stem: `<name>-compare-bead_<n>` (the recording and
/// every law's model at sensor n) for each of `sensors`, and `<name>-compare-residuals`
/// (recording − model per law and sensor as a running mean, each law shifted up by 10 × the
/// largest such rms so that they do not overlap). `view` is the best law's fit
/// ([`View::of_fit`]: the recording as it read it); `models` every law's best fit as its
/// sensors read it, each with its own fitted nuisances ([`Readout::of_fit`]).
pub fn compare_figures(
    view: &View,
    models: &[Readout],
    sensors: &[usize],
) -> Result<Vec<(String, Figure)>, FigureError> {
    let exp = &view.exp;
    let mut out = Vec::new();
    for &b in sensors {
        let mut fig = traces_vs_models(view, b, models)?;
        fig.title = format!(
            "{}: force at bead {b}, every law's best fit with its nuisances",
            exp.name
        );
        let best = view.readout.params.law();
        fig.subtitle = format!(
            "recording as the {best} fit read it: {}",
            view.readout.describe()
        );
        // Every model by its law (the paper's too).
        for (s, r) in fig.series.iter_mut().skip(1).zip(models) {
            s.label = law_label(&r.params);
        }
        out.push((format!("{}-compare-bead_{b}", exp.name), fig));
    }
    out.push((
        format!("{}-compare-residuals", exp.name),
        residuals_by_law(view, models, sensors)?,
    ));
    Ok(out)
}

/// A model's legend with its law: `laplacian (α, γ) = (1.81, -5.58)` ([`Params::label`]).
fn law_label(p: &Params) -> String {
    format!("{} {}", p.law(), p.label())
}

/// Samples of the centred running mean of the residuals (noise shrinks by its square root, so
/// that a law's systematic misfit stands out).
const RUNNING_MEAN: usize = 11;

/// Centred running mean of `r` over `RUNNING_MEAN` samples (shorter at the ends).
fn running_mean(r: &[f64]) -> Vec<f64> {
    let h = RUNNING_MEAN / 2;
    (0..r.len())
        .map(|i| {
            let (lo, hi) = (i.saturating_sub(h), (i + h + 1).min(r.len()));
            r[lo..hi].iter().sum::<f64>() / (hi - lo) as f64
        })
        .collect()
}

/// Recording − model for each law at each of `sensors` over the whole record (running mean),
/// each law's model as its sensors read it at its own trigger offset.
fn residuals_by_law(
    view: &View,
    models: &[Readout],
    sensors: &[usize],
) -> Result<Figure, FigureError> {
    let exp = &view.exp;
    let tr = traces(exp)?;
    let cols: Vec<(usize, &[f64])> = sensors
        .iter()
        .map(|&b| {
            tr.column(b)
                .map(|c| (b, c))
                .ok_or_else(|| FigureError::NoSensor {
                    name: exp.name.clone(),
                    bead: b,
                })
        })
        .collect::<Result<_, _>>()?;
    let mut sim = view.simulator()?;
    let mut per_law = Vec::new();
    for r in models {
        let shift = r.t0_us() - view.readout.t0_us();
        let at: Vec<f64> = tr.time_us.iter().map(|t| t + shift).collect();
        let run = view.read(&mut sim, r, sensors, &at)?;
        let res: Vec<Vec<f64>> = cols
            .iter()
            .enumerate()
            .map(|(j, (_, y))| {
                let r: Vec<f64> = y
                    .iter()
                    .zip(run.column(j).iter())
                    .map(|(y, f)| y - f)
                    .collect();
                running_mean(&r)
            })
            .collect();
        per_law.push(res);
    }
    let rms = per_law
        .iter()
        .flatten()
        .map(|r| (r.iter().map(|v| v * v).sum::<f64>() / r.len().max(1) as f64).sqrt())
        .fold(0.0, f64::max);
    let step = if rms > 0.0 { 10.0 * rms } else { 1.0 };
    let mut series = Vec::new();
    for (k, (r, res)) in models.iter().zip(&per_law).enumerate() {
        let p = &r.params;
        let shift = k as f64 * step;
        for ((bead, _), r) in cols.iter().zip(res) {
            let pts = tr
                .time_us
                .iter()
                .zip(r)
                .map(|(t, v)| (*t, v + shift))
                .collect();
            let style = if *bead == cols[0].0 {
                Style::Line
            } else {
                Style::Dashed
            };
            // One legend entry per law (the second sensor dashed, unlabelled).
            let label = if *bead == cols[0].0 {
                format!("{} (+{shift:.3} N)", law_label(p))
            } else {
                String::new()
            };
            series.push(Series::new(label, pts, style, k));
        }
    }
    let beads: Vec<String> = cols.iter().map(|(b, _)| b.to_string()).collect();
    Ok(Figure {
        title: format!(
            "{}: residuals, {RUNNING_MEAN}-sample running mean (bead {}: solid, {}: dashed)",
            exp.name,
            beads[0],
            beads.get(1).map_or("–", String::as_str)
        ),
        x_label: "time after impact (µs)".into(),
        y_label: "recording − model, shifted per law (N)".into(),
        series,
        ..Default::default()
    })
}
