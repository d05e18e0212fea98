//! The figures of `granfit compare`: a recording against each law's best fit at two sensors, and
//! the residuals of every law there (`docs/model.md` §13, "Comparing dissipation laws").

use super::paper::{simulator, traces, traces_vs_models, FigureError};
use super::{Figure, Series, Style};
use crate::chain::law::Params;
use crate::chain::simulate::Request;
use crate::io::Experiment;

/// The figures of one experiment, by file stem: `<name>-compare-bead_<n>` (the recording and
/// every law's model at sensor n) for each of `sensors`, and `<name>-compare-residuals`
/// (recording − model per law and sensor as a running mean, each law shifted up by 10 × the
/// largest such rms so that they do not overlap). `exp` is the recording as the fit read it
/// ([`crate::estimate::FitReport::corrected`]); `models` the laws' best fits.
pub fn compare_figures(
    exp: &Experiment,
    models: &[Params],
    sensors: &[usize],
) -> Result<Vec<(String, Figure)>, FigureError> {
    let mut out = Vec::new();
    for &b in sensors {
        let mut fig = traces_vs_models(exp, b, models)?;
        fig.title = format!("{}: force at bead {b}, every law's best fit", exp.name);
        // Every model by its law (the paper's too).
        for (s, p) in fig.series.iter_mut().skip(1).zip(models) {
            s.label = law_label(p);
        }
        out.push((format!("{}-compare-bead_{b}", exp.name), fig));
    }
    out.push((
        format!("{}-compare-residuals", exp.name),
        residuals_by_law(exp, models, sensors)?,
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

/// Recording − model for each law at each of `sensors` over the whole record (running mean).
fn residuals_by_law(
    exp: &Experiment,
    models: &[Params],
    sensors: &[usize],
) -> Result<Figure, FigureError> {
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
    let mut sim = simulator(exp)?;
    let req = Request {
        sensors: sensors.to_vec(),
        times_us: tr.time_us.clone(),
        sensitivities: false,
        velocity_sensitivity: false,
        contacts: vec![],
    };
    let mut per_law = Vec::new();
    for p in models {
        let run = sim
            .run(*p, &req)
            .map_err(|source| FigureError::Simulation {
                name: exp.name.clone(),
                source,
            })?;
        let res: Vec<Vec<f64>> = cols
            .iter()
            .enumerate()
            .map(|(j, (_, y))| {
                let r: Vec<f64> = y
                    .iter()
                    .zip(run.force.column(j).iter())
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
    for (k, (p, res)) in models.iter().zip(&per_law).enumerate() {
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
