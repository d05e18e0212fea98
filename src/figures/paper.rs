//! The paper's validation figures, built from an experiment and (fitted) parameters (the model
//! document, `docs/model.md`, gives the model they compare with).
//!
//! - [`peak_profile`]: F_m(n) along the chain, recording against the model with a ±1 standard-deviation band
//!   (the paper's Fig. 2c);
//! - [`velocity_vs_force`]: pulse velocity between successive sensors against F_m, log–log,
//!   with the fitted slope and the 1/6 line (Fig. 2d);
//! - [`traces_vs_models`]: force against time at one sensor, the recording against
//!   simulations for several (α, γ) (Figs. 3 and 4);
//! - [`residuals`]: recording minus model at every sensor;
//! - [`validation_figures`]: all of them, as `granfit plot` writes them ([`save_all`]).
//!
//! Recorded peaks and their times come from the objective's unbiased estimator
//! ([`crate::estimate::objective::find_pulse`]); the error bar of a recorded peak is the noise σ (from the
//! samples before the first pulse) propagated through the estimator's weights.

use super::{Figure, Legend, PlotError, Series, Style};
use crate::chain::law::{Law, LawParam, Params};
use crate::chain::simulate::{Request, SimError, SimSettings, Simulator};
use crate::io::{Experiment, Traces};
use crate::signal::noise::{ar1_noise, NoiseSource};
use crate::signal::pulse::{find_pulse, PeakRule, Pulse};
use crate::signal::stats::{mean_std, slope};
use std::path::{Path, PathBuf};

/// Why a figure could not be built.
#[derive(Debug, thiserror::Error)]
pub enum FigureError {
    /// The experiment has no traces.
    #[error("{name}: the experiment has no recordings")]
    NoTraces {
        /// The experiment's name.
        name: String,
    },
    /// A sensor asked for is not recorded.
    #[error("{name}: sensor bead {bead} is not recorded")]
    NoSensor {
        /// The experiment's name.
        name: String,
        /// The bead asked for.
        bead: usize,
    },
    /// A sensor's first pulse could not be located.
    #[error("{name}, bead {bead}: {message}")]
    Pulse {
        /// The experiment's name.
        name: String,
        /// The sensor bead.
        bead: usize,
        /// The pulse locator's message.
        message: String,
    },
    /// The scene could not be simulated.
    #[error("{name}: {source}")]
    Simulation {
        /// The experiment's name.
        name: String,
        /// Why.
        #[source]
        source: SimError,
    },
}

pub(super) fn traces(exp: &Experiment) -> Result<&Traces, FigureError> {
    exp.traces.as_ref().ok_or_else(|| FigureError::NoTraces {
        name: exp.name.clone(),
    })
}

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

/// ±1 standard-deviation points of a 2 × 2 covariance of the law's two parameters θ = (θ₀, θ₁)
/// (α, γ for the paper's law): θ̂ ± √λ_k e_k along its principal axes; for a one-parameter
/// law only `cov[0][0]` is used.
pub fn std_points(best: Params, cov: [[f64; 2]; 2]) -> Vec<Params> {
    let theta = best.theta();
    if theta.len() == 1 {
        let s = cov[0][0].max(0.0).sqrt();
        return [-1.0, 1.0]
            .iter()
            .map(|sign| best.with_theta(&[theta[0] + sign * s]))
            .collect();
    }
    let m = nalgebra::Matrix2::new(cov[0][0], cov[0][1], cov[1][0], cov[1][1]);
    let eig = m.symmetric_eigen();
    let mut out = Vec::new();
    for k in 0..2 {
        let l = eig.eigenvalues[k].max(0.0).sqrt();
        let e = eig.eigenvectors.column(k);
        for sign in [-1.0, 1.0] {
            out.push(best.with_theta(&[theta[0] + sign * l * e[0], theta[1] + sign * l * e[1]]));
        }
    }
    out
}

pub(super) fn simulator(exp: &Experiment) -> Result<Simulator, FigureError> {
    let settings = SimSettings {
        rtol: 1e-7,
        ..Default::default()
    };
    Simulator::new(&exp.scene(), settings).map_err(|source| FigureError::Simulation {
        name: exp.name.clone(),
        source,
    })
}

/// Peak force of every bead 1..=N, over the recording's time span stretched so that the pulse
/// reaches the last bead too (by the ratio of N to the farthest recorded sensor).
fn model_peaks(
    exp: &Experiment,
    sim: &mut Simulator,
    p: Params,
) -> Result<Vec<(f64, f64)>, FigureError> {
    let tr = traces(exp)?;
    let last = tr
        .beads
        .iter()
        .copied()
        .max()
        .unwrap_or(exp.chain.beads)
        .max(1);
    let until =
        tr.time_us.last().copied().unwrap_or(0.0) * (exp.chain.beads as f64 / last as f64).max(1.0);
    let req = Request::grid((1..=exp.chain.beads).collect(), until, 0.2, false);
    let out = sim.run(p, &req).map_err(|source| FigureError::Simulation {
        name: exp.name.clone(),
        source,
    })?;
    Ok((0..exp.chain.beads)
        .map(|j| ((j + 1) as f64, out.force.column(j).max()))
        .collect())
}

/// F_m(n) along the chain (Fig. 2c): the recorded peaks with error bars, the model at `best`,
/// and the band spanned by the models at the ±1 standard-deviation points of `cov` (if given).
pub fn peak_profile(
    exp: &Experiment,
    best: Params,
    cov: Option<[[f64; 2]; 2]>,
) -> Result<Figure, FigureError> {
    let rule = PeakRule::default();
    let pulses = recorded_pulses(exp, &rule)?;
    let noise = noise_std(exp, &pulses)?;
    let mut sim = simulator(exp)?;
    let fit = model_peaks(exp, &mut sim, best)?;
    let mut series = Vec::new();
    if let Some(cov) = cov {
        let mut lo: Vec<f64> = fit.iter().map(|p| p.1).collect();
        let mut hi = lo.clone();
        for q in std_points(best, cov) {
            for (k, (_, f)) in model_peaks(exp, &mut sim, q)?.into_iter().enumerate() {
                lo[k] = lo[k].min(f);
                hi[k] = hi[k].max(f);
            }
        }
        let pts = fit.iter().zip(&lo).map(|(p, l)| (p.0, *l)).collect();
        series.push(Series::new("model ± 1 sd", pts, Style::Band(hi), 0));
    }
    let label = match best.law() {
        Law::Laplacian => format!("model {}", best.label_with(3)),
        _ => model_label(&best),
    };
    series.push(Series::new(label, fit, Style::Line, 0));
    let bars = pulses
        .iter()
        .map(|(_, p)| noise * p.peak.weights.iter().map(|w| w * w).sum::<f64>().sqrt())
        .collect();
    let pts = pulses
        .iter()
        .map(|(b, p)| (*b as f64, p.peak.value))
        .collect();
    series.push(Series::new(
        "recording (peak ± 1 sd)",
        pts,
        Style::ErrorBars(bars),
        1,
    ));
    Ok(Figure {
        title: format!(
            "{}: force maxima along the chain (v_imp = {} m/s)",
            exp.name, exp.chain.impact_velocity_m_s
        ),
        x_label: "bead n".into(),
        y_label: "peak force F_m (N)".into(),
        series,
        ..Default::default()
    })
}

/// (F_m in N, V in m/s) points, and the log–log slope when there are at least two.
pub type VelocityPoints = (Vec<(f64, f64)>, Option<f64>);

/// Pulse velocity between successive sensors (m/s) against the mean of their peak forces (N),
/// and the least-squares slope of log V against log F_m.
pub fn pulse_velocities(exp: &Experiment) -> Result<VelocityPoints, FigureError> {
    let pulses = recorded_pulses(exp, &PeakRule::default())?;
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
pub fn velocity_vs_force(exp: &Experiment) -> Result<Figure, FigureError> {
    let (pts, slope) = pulse_velocities(exp)?;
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
    })
}

/// Force against time at sensor `bead` over its pulse: the recording and the model at each of
/// `models` (Figs. 3, 4; the span covers the pulse and 150 µs after it, where PTFE shows its
/// secondary pulse).
pub fn traces_vs_models(
    exp: &Experiment,
    bead: usize,
    models: &[Params],
) -> Result<Figure, FigureError> {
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
    let keep: Vec<usize> = (0..tr.time_us.len())
        .filter(|&i| tr.time_us[i] >= from_us && tr.time_us[i] <= to_us)
        .collect();
    let times: Vec<f64> = keep.iter().map(|&i| tr.time_us[i]).collect();
    let mut series = vec![Series::new(
        "recording",
        keep.iter().map(|&i| (tr.time_us[i], col[i])).collect(),
        Style::Dots,
        7,
    )];
    let mut sim = simulator(exp)?;
    for (k, p) in models.iter().enumerate() {
        let req = Request {
            sensors: vec![bead],
            times_us: times.clone(),
            sensitivities: false,
            velocity_sensitivity: false,
            contacts: vec![],
        };
        let out = sim
            .run(*p, &req)
            .map_err(|source| FigureError::Simulation {
                name: exp.name.clone(),
                source,
            })?;
        let pts = times
            .iter()
            .copied()
            .zip(out.force.column(0).iter().copied())
            .collect();
        series.push(Series::new(model_label(p), pts, Style::Line, k));
    }
    Ok(Figure {
        title: format!("{}: force at bead {bead}", exp.name),
        x_label: "time after impact (µs)".into(),
        y_label: "force (N)".into(),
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

/// Recording minus model at `best`, every sensor, over the whole record; sensor k is shifted
/// up by k × 8σ (σ: the noise level) so that the traces do not overlap.
pub fn residuals(exp: &Experiment, best: Params) -> Result<Figure, FigureError> {
    let tr = traces(exp)?;
    let mut sim = simulator(exp)?;
    let req = Request {
        sensors: tr.beads.clone(),
        times_us: tr.time_us.clone(),
        sensitivities: false,
        velocity_sensitivity: false,
        contacts: vec![],
    };
    let out = sim
        .run(best, &req)
        .map_err(|source| FigureError::Simulation {
            name: exp.name.clone(),
            source,
        })?;
    let pulses = recorded_pulses(exp, &PeakRule::default())?;
    let noise = noise_std(exp, &pulses)?;
    let step = if noise > 0.0 { 8.0 * noise } else { 1.0 };
    let series = tr
        .iter()
        .enumerate()
        .map(|(j, (bead, col))| {
            let shift = j as f64 * step;
            let pts = tr
                .time_us
                .iter()
                .zip(col)
                .zip(out.force.column(j).iter())
                .map(|((t, y), f)| (*t, y - f + shift))
                .collect();
            Series::new(format!("bead {bead} (+{shift:.3} N)"), pts, Style::Line, j)
        })
        .collect();
    Ok(Figure {
        title: match best.law() {
            Law::Laplacian => format!("{}: residuals at {}", exp.name, best.label_with(3)),
            _ => format!("{}: residuals at {}", exp.name, model_label(&best)),
        },
        x_label: "time after impact (µs)".into(),
        y_label: "recording − model, shifted per sensor (N)".into(),
        series,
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

/// The validation figures of `exp` at `best` (±1 standard-deviation band from `cov`, if given),
/// by file stem: `peaks_along_chain`, `velocity_vs_force`, `residuals`, and `force_bead_<n>` for
/// each of `sensors` with the recording against each of `models`.
pub fn validation_figures(
    exp: &Experiment,
    best: Params,
    cov: Option<[[f64; 2]; 2]>,
    sensors: &[usize],
    models: &[Params],
) -> Result<Vec<(String, Figure)>, FigureError> {
    let mut figures = vec![
        (
            "peaks_along_chain".to_string(),
            peak_profile(exp, best, cov)?,
        ),
        ("velocity_vs_force".to_string(), velocity_vs_force(exp)?),
        ("residuals".to_string(), residuals(exp, best)?),
    ];
    for &b in sensors {
        figures.push((format!("force_bead_{b}"), traces_vs_models(exp, b, models)?));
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
