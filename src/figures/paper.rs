//! The paper's validation figures of one experiment (the model document, `docs/model.md`,
//! gives the model they compare with), drawn from a [`View`]: the recording as the fit read it
//! and the model as its sensors read it — gain × RC high-pass of the force at the fitted impact
//! velocity and trigger offset (§8) — so that each figure shows what the fit compared.
//!
//! - [`peak_profile`]: F_m(n) along the chain, the recorded peaks calibrated by the gains
//!   against the model with its ±1 sd band from the full covariance (the paper's Fig. 2c);
//! - [`velocity_vs_force`]: pulse velocity between successive sensors against F_m, log–log,
//!   with the fitted slope and the 1/6 line (Fig. 2d);
//! - [`traces_vs_models`]: force against time at one sensor, the recording against what the
//!   sensor reads of several models (Figs. 3 and 4);
//! - [`residuals`]: recording minus model at every sensor — for a fit, the fit's residuals;
//! - [`validation_figures`]: all of them, as `granfit plot` writes them ([`save_all`]).
//!
//! Recorded peaks and their times come from the objective's unbiased estimator
//! ([`crate::estimate::objective::find_pulse`]); the error bar of a recorded peak is the noise σ
//! (from the samples before the first pulse) propagated through the estimator's weights, and
//! the gain's sd where the gain was fitted.

pub use super::view::FigureError;
use super::view::{band_factor, model_peaks, peak_band, traces, View};
use super::{Figure, Legend, PlotError, Series, Style};
use crate::chain::law::{Law, LawParam, Params};
use crate::estimate::fit::Readout;
use crate::io::Experiment;
use crate::signal::noise::{ar1_noise, NoiseSource};
use crate::signal::pulse::{find_pulse, PeakRule, Pulse};
use crate::signal::stats::{mean_std, slope};
use std::path::{Path, PathBuf};

/// The first pulse of every recorded sensor.
pub fn recorded_pulses(
    exp: &Experiment,
    rule: &PeakRule,
) -> Result<Vec<(usize, Pulse)>, FigureError> {
    let tr = traces(exp)?;
    tr.iter()
        .map(|(bead, col)| {
            find_pulse(&tr.time_us, col, rule)
                .map(|p| (bead, p))
                .map_err(|e| FigureError::Pulse {
                    name: exp.name.clone(),
                    bead,
                    message: e.to_string(),
                })
        })
        .collect()
}

/// Noise σ (N) of a recording: each sensor's sample standard deviation before 3 rise times
/// ahead of its first peak ([`ar1_noise`], the fit's pre-pulse estimate; sensors with fewer than
/// 10 such samples are left out), pooled over sensors; 0 when none has enough.
pub fn noise_std(exp: &Experiment, pulses: &[(usize, Pulse)]) -> Result<f64, FigureError> {
    let tr = traces(exp)?;
    let (mut ss, mut dof) = (0.0, 0.0);
    for (bead, p) in pulses {
        let col = tr.column(*bead).unwrap_or(&[]);
        let t_quiet = p.peak.time_us - 3.0 * p.rise_time_us;
        let quiet = tr.time_us.partition_point(|&t| t < t_quiet).min(col.len());
        if quiet < 10 {
            continue;
        }
        if let Some(e) = ar1_noise(&col[..quiet], NoiseSource::PrePulse) {
            ss += e.sd_n.powi(2) * (e.samples - 1) as f64;
            dof += (e.samples - 1) as f64;
        }
    }
    Ok(if dof > 0.0 { (ss / dof).sqrt() } else { 0.0 })
}

/// F_m(n) along the chain (Fig. 2c): the recorded peaks calibrated by the sensors' gains (the
/// fitted ones, else the stated: peak / g_n), with error bars of the noise and each fitted
/// gain's sd; the peaks a calibrated sensor reads of the model at every bead; and, for a fit
/// with standard errors, the model's ±1 sd band from the full covariance ([`peak_band`]), drawn
/// exaggerated by a stated factor where it would be thinner than 2 % of the axis.
pub fn peak_profile(view: &View) -> Result<Figure, FigureError> {
    let exp = &view.exp;
    let rule = PeakRule::default();
    let pulses = recorded_pulses(exp, &rule)?;
    let noise = noise_std(exp, &pulses)?;
    let mut sim = view.simulator()?;
    let line = model_peaks(view, &mut sim, &view.readout)?;
    let calibrated: Vec<(f64, f64, f64)> = pulses
        .iter()
        .map(|(b, p)| {
            let g = view.readout.gain(*b);
            let sd_g = view
                .readout
                .gains
                .iter()
                .find(|(q, _)| q == b)
                .map_or(0.0, |(_, n)| n.std());
            let noise_sd = noise * p.peak.weights.iter().map(|w| w * w).sum::<f64>().sqrt();
            let value = p.peak.value / g;
            let bar = ((noise_sd / g).powi(2) + (value * sd_g / g).powi(2)).sqrt();
            (*b as f64, value, bar)
        })
        .collect();
    let mut series = Vec::new();
    if let Some(sd) = peak_band(view, &mut sim)? {
        let top = line
            .iter()
            .map(|p| p.1)
            .chain(calibrated.iter().map(|p| p.1 + p.2))
            .fold(0.0, f64::max);
        // Visible where the sensors are.
        let (first, last) = (
            pulses.first().map_or(1, |p| p.0),
            pulses.last().map_or(1, |p| p.0),
        );
        let k = band_factor(&sd[first - 1..last.max(first)], top);
        let label = if k > 1.0 {
            format!("model ± 1 sd, band drawn × {k} (full covariance)")
        } else {
            "model ± 1 sd (full covariance)".to_string()
        };
        let lo = line
            .iter()
            .zip(&sd)
            .map(|(p, s)| (p.0, p.1 - k * s))
            .collect();
        let hi = line.iter().zip(&sd).map(|(p, s)| p.1 + k * s).collect();
        series.push(Series::new(label, lo, Style::Band(hi), 2));
    }
    let label = match view.readout.params.law() {
        Law::Laplacian => format!("model {}", view.readout.params.label_with(3)),
        _ => model_label(&view.readout.params),
    };
    series.push(Series::new(label, line, Style::Line, 0));
    let fitted_gains = view.readout.gains.iter().any(|(_, g)| g.fitted.is_some());
    series.push(Series::new(
        if fitted_gains {
            "recording / fitted gain (peak ± 1 sd)"
        } else {
            "recording (peak ± 1 sd)"
        },
        calibrated.iter().map(|p| (p.0, p.1)).collect(),
        Style::ErrorBars(calibrated.iter().map(|p| p.2).collect()),
        1,
    ));
    let (title, subtitle) = conditions(view, format!("{}: force maxima along the chain", exp.name));
    Ok(Figure {
        title,
        subtitle,
        x_label: "bead n".into(),
        y_label: "peak force F_m (N)".into(),
        series,
        ..Default::default()
    })
}

/// A figure's title and subtitle: `title` with `(v_imp = 1.3 m/s)` when the model has nothing
/// but the law fitted, else `title` and the nuisances as the subtitle ([`Readout::describe`]:
/// `v 1.316 m/s fitted (1.30 stated), 8 gains 0.90–1.05 fitted, …`).
pub fn conditions(view: &View, title: String) -> (String, String) {
    if view.readout.any_fitted() || view.readout.rc_us.is_some() {
        (title, view.readout.describe())
    } else {
        let v = view.readout.velocity_m_s.value;
        (format!("{title} (v_imp = {v} m/s)"), String::new())
    }
}

/// (F_m in N, V in m/s) points, and the log–log slope when there are at least two.
pub type VelocityPoints = (Vec<(f64, f64)>, Option<f64>);

/// Pulse velocity between successive sensors (m/s) against the mean of their peak forces (N,
/// calibrated by the gains as in [`peak_profile`]), and the least-squares slope of log V
/// against log F_m.
pub fn pulse_velocities(view: &View) -> Result<VelocityPoints, FigureError> {
    let exp = &view.exp;
    let mut pulses = recorded_pulses(exp, &PeakRule::default())?;
    for (b, p) in pulses.iter_mut() {
        p.peak.value /= view.readout.gain(*b);
    }
    let two_r = 2.0 * exp.chain.radius_mm;
    let mut pts = Vec::new();
    for w in pulses.windows(2) {
        let ((b0, p0), (b1, p1)) = (&w[0], &w[1]);
        let dt = p1.peak.time_us - p0.peak.time_us;
        if dt > 0.0 && b1 > b0 {
            let v = (b1 - b0) as f64 * two_r / dt * 1e3; // mm/µs → m/s
            pts.push((0.5 * (p0.peak.value + p1.peak.value), v));
        }
    }
    let logs: Vec<(f64, f64)> = pts
        .iter()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0)
        .map(|p| (p.0.ln(), p.1.ln()))
        .collect();
    let slope = slope(&logs);
    Ok((pts, slope))
}

/// Velocity against force, log–log (Fig. 2d), with the fitted power law and the 1/6 line.
pub fn velocity_vs_force(view: &View) -> Result<Figure, FigureError> {
    let exp = &view.exp;
    let (pts, slope) = pulse_velocities(view)?;
    let (mx, _) = mean_std(pts.iter().map(|p| p.0.ln()));
    let (my, _) = mean_std(pts.iter().map(|p| p.1.ln()));
    let (fmin, fmax) = pts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
        (a.min(p.0), b.max(p.0))
    });
    let line = |s: f64| {
        vec![
            (fmin, (my + s * (fmin.ln() - mx)).exp()),
            (fmax, (my + s * (fmax.ln() - mx)).exp()),
        ]
    };
    let mut series = vec![Series::new(
        "recording (successive sensors)",
        pts.clone(),
        Style::Points,
        1,
    )];
    if let Some(s) = slope {
        series.push(Series::new(
            format!("fit: V ∝ F_m^{s:.3}"),
            line(s),
            Style::Line,
            0,
        ));
    }
    series.push(Series::new("slope 1/6", line(1.0 / 6.0), Style::Dashed, 7));
    Ok(Figure {
        title: format!("{}: pulse velocity against force", exp.name),
        x_label: "peak force F_m (N)".into(),
        y_label: "pulse velocity V (m/s)".into(),
        log_x: true,
        log_y: true,
        series,
        legend: Legend::LowerRight,
        ..Default::default()
    })
}

/// Force against time at sensor `bead` over its pulse: the recording and what the sensor reads
/// of each of `models` — each a readout with its own law parameters and nuisances (the
/// comparison models of `granfit plot` re-use the fit's) — (Figs. 3, 4; the span covers the
/// pulse and 150 µs after it, where PTFE shows its secondary pulse).
pub fn traces_vs_models(
    view: &View,
    bead: usize,
    models: &[Readout],
) -> Result<Figure, FigureError> {
    let exp = &view.exp;
    let tr = traces(exp)?;
    let col = tr.column(bead).ok_or_else(|| FigureError::NoSensor {
        name: exp.name.clone(),
        bead,
    })?;
    let pulse =
        find_pulse(&tr.time_us, col, &PeakRule::default()).map_err(|e| FigureError::Pulse {
            name: exp.name.clone(),
            bead,
            message: e.to_string(),
        })?;
    let (from_us, to_us) = (
        pulse.peak.time_us - 8.0 * pulse.rise_time_us,
        pulse.peak.time_us + 8.0 * pulse.rise_time_us + 150.0,
    );
    // From the first sample, where the sensor is at rest, so that the high-pass starts there.
    let last = tr.time_us.partition_point(|&t| t <= to_us);
    let times = &tr.time_us[..last];
    let shown = times.partition_point(|&t| t < from_us);
    let mut series = vec![Series::new(
        "recording",
        (shown..last).map(|i| (tr.time_us[i], col[i])).collect(),
        Style::Dots,
        7,
    )];
    let mut sim = view.simulator()?;
    for (k, r) in models.iter().enumerate() {
        let shift = r.t0_us() - view.readout.t0_us();
        let at: Vec<f64> = times.iter().map(|t| t + shift).collect();
        let out = view.read(&mut sim, r, &[bead], &at)?;
        let pts = (shown..last).map(|i| (times[i], out[(i, 0)])).collect();
        series.push(Series::new(model_label(&r.params), pts, Style::Line, k));
    }
    let (title, subtitle) = conditions(view, format!("{}: force at bead {bead}", exp.name));
    Ok(Figure {
        title,
        subtitle,
        x_label: "time after impact (µs)".into(),
        y_label: "force as the sensor reads it (N)".into(),
        series,
        ..Default::default()
    })
}

/// A model's legend: `model (α, γ) = (1.81, -5.58)` for the paper's law, else the law and its
/// parameters (`kuwabara-kono τ = 0.180 µs`; [`Params::label`]).
pub fn model_label(p: &Params) -> String {
    match p.law() {
        Law::Laplacian => format!("model {}", p.label()),
        law => format!("{law} {}", p.label()),
    }
}

/// Recording minus model, every sensor; sensor k is shifted up by k × 8σ (σ: the noise level)
/// so that the traces do not overlap. For a fit, the fit's own residuals: each sensor's window
/// with the model reading at the fit ([`crate::estimate::FitReport::windows`]); at given parameters, the whole
/// record against what the sensors read of the model ([`View::read`]).
pub fn residuals(view: &View) -> Result<Figure, FigureError> {
    let exp = &view.exp;
    let tr = traces(exp)?;
    let pulses = recorded_pulses(exp, &PeakRule::default())?;
    let noise = noise_std(exp, &pulses)?;
    let step = if noise > 0.0 { 8.0 * noise } else { 1.0 };
    let per_sensor: Vec<(usize, Vec<(f64, f64)>)> = match view.fit.and_then(|f| f.windows.first()) {
        Some(windows) => {
            let t0 = view.readout.t0_us();
            windows
                .iter()
                .map(|w| {
                    let t = w.times_us.iter().map(|t| t + t0);
                    (w.bead, t.zip(w.residuals()).collect())
                })
                .collect()
        }
        None => {
            let mut sim = view.simulator()?;
            let out = view.read(&mut sim, &view.readout, &tr.beads, &tr.time_us)?;
            tr.iter()
                .enumerate()
                .map(|(j, (bead, col))| {
                    let model = out.column(j);
                    let r = tr.time_us.iter().zip(col).zip(model.iter());
                    (bead, r.map(|((t, y), f)| (*t, y - f)).collect())
                })
                .collect()
        }
    };
    let series = per_sensor
        .into_iter()
        .enumerate()
        .map(|(j, (bead, pts))| {
            let shift = j as f64 * step;
            let pts = pts.into_iter().map(|(t, r)| (t, r + shift)).collect();
            Series::new(format!("bead {bead} (+{shift:.3} N)"), pts, Style::Line, j)
        })
        .collect();
    let p = &view.readout.params;
    let at = match p.law() {
        Law::Laplacian => p.label_with(3),
        _ => model_label(p),
    };
    let title = match view.fit {
        Some(_) => format!(
            "{}: residuals of the fit at {at}, each sensor's window",
            exp.name
        ),
        None => format!("{}: residuals at {at}", exp.name),
    };
    let (title, subtitle) = conditions(view, title);
    Ok(Figure {
        title,
        subtitle,
        x_label: "time after impact (µs)".into(),
        y_label: "recording − model as read, shifted per sensor (N)".into(),
        series,
        // The traces climb to the right: the upper left is free.
        legend: Legend::UpperLeft,
        ..Default::default()
    })
}

/// The sensors `granfit plot` shows force against time at by default: the second and the
/// second-to-last recorded sensor (the paper's Fig. 3 shows beads 16 and 56 of 9 … 63).
pub fn default_sensors(exp: &Experiment) -> Vec<usize> {
    let b = exp.sensors();
    if b.is_empty() {
        return vec![];
    }
    let pick = |i: usize| b[i.min(b.len() - 1)];
    let mut s = vec![pick(1), pick(b.len().saturating_sub(2))];
    s.dedup();
    s
}

/// The models `granfit plot` compares the recording with by default, besides `best`: for the
/// paper's law α = 1 and α = 1.4 at `best`'s γ (the paper's Fig. 4c comparison); none for the
/// other laws (`granfit compare` draws every law's best fit).
pub fn default_models(best: Params) -> Vec<Params> {
    match best.law() {
        Law::Laplacian => {
            let gamma = best.value(LawParam::Gamma);
            vec![Params::new(1.0, gamma), Params::new(1.4, gamma)]
        }
        _ => Vec::new(),
    }
}

/// The validation figures of `view`, by file stem: `peaks_along_chain`, `velocity_vs_force`,
/// `residuals`, and `force_bead_<n>` for each of `sensors` with the recording against what the
/// sensor reads of each of `models` (at the view's nuisances).
pub fn validation_figures(
    view: &View,
    sensors: &[usize],
    models: &[Params],
) -> Result<Vec<(String, Figure)>, FigureError> {
    let mut figures = vec![
        ("peaks_along_chain".to_string(), peak_profile(view)?),
        ("velocity_vs_force".to_string(), velocity_vs_force(view)?),
        ("residuals".to_string(), residuals(view)?),
    ];
    let readouts: Vec<Readout> = models.iter().map(|p| view.readout.at(*p)).collect();
    for &b in sensors {
        figures.push((
            format!("force_bead_{b}"),
            traces_vs_models(view, b, &readouts)?,
        ));
    }
    Ok(figures)
}

/// Writes each figure as `<stem>.svg` and `<stem>.png` in `dir` (which must exist); the paths
/// written, in order.
pub fn save_all(dir: &Path, figures: &[(String, Figure)]) -> Result<Vec<PathBuf>, PlotError> {
    let mut written = Vec::new();
    for (stem, fig) in figures {
        for ext in ["svg", "png"] {
            let p = dir.join(format!("{stem}.{ext}"));
            fig.save(&p)?;
            written.push(p);
        }
    }
    Ok(written)
}
