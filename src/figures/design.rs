//! The figures of a design (`granfit design --out`; docs/model.md §14): the predicted sd of
//! the law's parameters against the position of one more sensor along the chain
//! ([`sensor_figure`]), against the impact velocity ([`velocity_figure`]), and the budget of
//! each as shares of its predicted variance ([`budget_figure`]).

use super::chart::{Figure, Legend, Series, Style};
use super::profile::parameter_symbol;
use crate::estimate::studies::design::Prediction;

/// The predicted sd of each law parameter (relative to the design's own) with one more sensor
/// at each bead of `sweep` (`(bead, sds)`), the design's sensors marked.
pub fn sensor_figure(name: &str, p: &Prediction, sweep: &[(usize, Vec<f64>)]) -> Figure {
    let mut series = Vec::new();
    for (k, (param, b)) in p.budget.iter().enumerate() {
        let (sym, _) = parameter_symbol(param);
        let pts: Vec<(f64, f64)> = sweep
            .iter()
            .filter(|(_, s)| s[k].is_finite())
            .map(|(bead, s)| (*bead as f64, s[k] / b.total))
            .collect();
        series.push(Series::new(
            format!("sd {sym}, one more sensor"),
            pts,
            Style::Line,
            k,
        ));
    }
    let marks: Vec<(f64, f64)> = p.sensors.iter().map(|&b| (b as f64, 1.0)).collect();
    series.push(Series::new(
        "the design's sensors (sd 1)",
        marks,
        Style::Points,
        3,
    ));
    Figure {
        title: format!("{name}: where one more sensor helps"),
        subtitle: format!(
            "sensors {}; noise sd {:.3} N",
            p.sensors
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(","),
            p.noise_sd_n.first().copied().unwrap_or(f64::NAN)
        ),
        x_label: "bead of the added sensor".into(),
        y_label: "predicted sd / the design's".into(),
        series,
        legend: Legend::LowerRight,
        ..Default::default()
    }
}

/// The predicted sd of each law parameter against the impact velocity (one shot each).
pub fn velocity_figure(name: &str, each: &[Prediction]) -> Figure {
    let n_law = each.first().map_or(0, |p| p.budget.len());
    let series = (0..n_law)
        .map(|k| {
            let (sym, unit) = parameter_symbol(&each[0].parameters[k].name);
            let pts = each
                .iter()
                .map(|p| (p.velocities[0], p.parameters[k].predicted_std))
                .collect();
            Series::new(format!("sd {sym}{unit}"), pts, Style::Line, k)
        })
        .collect();
    Figure {
        title: format!("{name}: predicted sd against the impact velocity"),
        x_label: "impact velocity (m/s)".into(),
        y_label: "predicted sd".into(),
        log_y: true,
        series,
        ..Default::default()
    }
}

/// Each law parameter's predicted variance split into shares (one bar each): with every
/// nuisance held, the growth from each group, and what the groups add together.
pub fn budget_figure(name: &str, p: &Prediction) -> Figure {
    let mut series = Vec::new();
    let names = [
        "statistical",
        "velocity",
        "gains",
        "RC",
        "trigger",
        "together",
    ];
    let mut shares: Vec<[f64; 6]> = Vec::new();
    for (_, b) in &p.budget {
        let t2 = b.total * b.total;
        let sq = |v: Option<f64>| v.map_or(0.0, |v| v * v / t2);
        let mut s = [
            b.statistical * b.statistical / t2,
            sq(b.velocity),
            sq(b.gains),
            sq(b.rc),
            sq(b.trigger),
            0.0,
        ];
        s[5] = (1.0 - s[..5].iter().sum::<f64>()).max(0.0);
        shares.push(s);
    }
    for (g, label) in names.iter().enumerate() {
        let mut labelled = false;
        for (k, s) in shares.iter().enumerate() {
            if s[g] <= 0.0 {
                continue;
            }
            let lo: f64 = s[..g].iter().sum();
            let x = k as f64;
            let l = if labelled { "" } else { *label };
            labelled = true;
            series.push(Series::new(
                l,
                vec![(x - 0.3, lo), (x + 0.3, lo)],
                Style::Band(vec![lo + s[g], lo + s[g]]),
                g,
            ));
        }
    }
    let params: Vec<String> = p
        .budget
        .iter()
        .map(|(n, b)| format!("{} sd {:.2e}", parameter_symbol(n).0, b.total))
        .collect();
    Figure {
        title: format!("{name}: where the predicted variance comes from"),
        subtitle: format!("bars at 0, 1, …: {}", params.join("; ")),
        x_label: "law parameter".into(),
        y_label: "share of the predicted variance".into(),
        series,
        legend: Legend::UpperRight,
        ..Default::default()
    }
}
