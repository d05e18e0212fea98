//! The figures of a posterior (`granfit sample --out`; docs/posterior.md): the draws of the
//! law's first two parameters with the D + Δ fit's and the Laplace approximation's 2-sd ellipses
//! over them ([`pair_figure`]), and posterior-predictive bands on a recorded trace
//! ([`predictive_figure`]).

use super::chart::{Figure, Legend, Series, Style};
use super::profile::parameter_symbol;
use crate::estimate::posterior::predictive::PredictiveBand;
use crate::estimate::posterior::SampleReport;
use nalgebra::Matrix2;

/// Most draws a pair plot shows (thinned evenly).
const PAIR_DRAWS: usize = 4000;

/// The points of the `k`-sd ellipse of covariance `c` about `m`.
fn ellipse(m: (f64, f64), c: Matrix2<f64>, k: f64) -> Vec<(f64, f64)> {
    let l = c.cholesky().map(|l| l.l()).unwrap_or_else(|| {
        Matrix2::new(
            c[(0, 0)].max(0.0).sqrt(),
            0.0,
            0.0,
            c[(1, 1)].max(0.0).sqrt(),
        )
    });
    (0..=120)
        .map(|i| {
            let t = i as f64 / 120.0 * std::f64::consts::TAU;
            let v = l * nalgebra::Vector2::new(t.cos(), t.sin()) * k;
            (m.0 + v[0], m.1 + v[1])
        })
        .collect()
}

/// The draws of parameters 0 and 1 (the law's first two), with the fit's and the Laplace
/// approximation's 2-sd ellipses (`None` with fewer than two parameters).
pub fn pair_figure(r: &SampleReport) -> Option<Figure> {
    if r.parameters.len() < 2 {
        return None;
    }
    let (a, b) = (r.parameter_draws(0).concat(), r.parameter_draws(1).concat());
    let step = (a.len() / PAIR_DRAWS).max(1);
    let pts: Vec<(f64, f64)> = a
        .iter()
        .zip(&b)
        .step_by(step)
        .map(|(x, y)| (*x, *y))
        .collect();
    let mut series = vec![Series::new(
        format!("posterior draws ({} shown)", pts.len()),
        pts,
        Style::Dots,
        0,
    )];
    let (m, c) = &r.laplace;
    let lap = Matrix2::new(c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]);
    series.push(Series::new(
        "Laplace approximation, 2 sd",
        ellipse((m[0], m[1]), lap, 2.0),
        Style::Dashed,
        2,
    ));
    if let Some(u) = &r.fit.uncertainty {
        let fc = &u.full_covariance;
        let cov = Matrix2::new(fc[0][0], fc[0][1], fc[1][0], fc[1][1]);
        series.push(Series::new(
            "D + Δ fit, 2 sd",
            ellipse((r.fit.x[0], r.fit.x[1]), cov, 2.0),
            Style::Line,
            1,
        ));
    }
    let (sa, ua) = parameter_symbol(&r.parameters[0].name);
    let (sb, ub) = parameter_symbol(&r.parameters[1].name);
    let s = &r.summary;
    Some(Figure {
        title: format!("{}: the posterior of {sa} and {sb}", r.fit.name),
        subtitle: format!(
            "{} chains × {} draws; posterior sd {:.2e}, {:.2e}; R-hat {:.3}, {:.3}",
            r.settings.chains, r.settings.draws, s[0].sd, s[1].sd, s[0].rhat, s[1].rhat
        ),
        x_label: format!("{sa}{ua}"),
        y_label: format!("{sb}{ub}"),
        series,
        legend: Legend::UpperRight,
        ..Default::default()
    })
}

/// One sensor's recording with the posterior's 5–95 % bands of the model reading and of a new
/// recording (reading plus noise).
pub fn predictive_figure(name: &str, b: &PredictiveBand) -> Figure {
    let t = &b.times_us;
    let pts = |v: &[f64]| -> Vec<(f64, f64)> { t.iter().copied().zip(v.iter().copied()).collect() };
    Figure {
        title: format!("{name}: posterior predictive at bead {}", b.bead),
        subtitle: "bands: 5–95 % over the posterior draws".into(),
        x_label: "time (µs, the file's axis)".into(),
        y_label: "force (N)".into(),
        series: vec![
            Series::new(
                "a new recording (reading + noise)",
                pts(&b.predictive[0]),
                Style::Band(b.predictive[1].clone()),
                4,
            ),
            Series::new(
                "the model reading",
                pts(&b.reading[0]),
                Style::Band(b.reading[2].clone()),
                2,
            ),
            Series::new("recorded", pts(&b.recorded), Style::Dots, 0),
            Series::new(
                "posterior median reading",
                pts(&b.reading[1]),
                Style::Line,
                1,
            ),
        ],
        legend: Legend::UpperRight,
        ..Default::default()
    }
}
