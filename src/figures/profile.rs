//! The figure of one profile likelihood (`granfit profile --out`): ΔΦ against the held value,
//! the calibrated threshold ΔΦ*, the profile 95 % interval where the profile crosses it, the
//! Wald interval θ̂ ± 1.96 sd, and the parabola `½ (θ − θ̂)² / s_H²` that both coincide for
//! (docs/model.md §7, "Profile likelihood"; [`crate::estimate::profile()`]).

use super::chart::{Figure, Legend, Series, Style};
use crate::chain::law::LawParam;
use crate::estimate::profile::ParameterProfile;

/// The symbol of a law parameter and its unit in parentheses (empty for a pure number), from
/// the law parameter table ([`LawParam::spec`]); a name not in it is its own symbol.
pub fn parameter_symbol(name: &str) -> (&str, String) {
    match LawParam::of_name(name) {
        Some(q) => {
            let s = q.spec();
            let unit = if s.unit.is_empty() {
                String::new()
            } else {
                format!(" ({})", s.unit)
            };
            (s.symbol, unit)
        }
        None => (name, String::new()),
    }
}

/// The profile figure of `p`, titled with the experiment `name`: ΔΦ/ΔΦ* (the threshold at 1)
/// against θ − θ̂, so that the axes read in round numbers whatever θ's scale; the intervals'
/// values are in the legend.
pub fn profile_figure(p: &ParameterProfile, name: &str) -> Figure {
    let thr = p.threshold;
    let e = p.estimate;
    let pts: Vec<(f64, f64)> = p
        .points
        .iter()
        .map(|q| (q.value - e, q.delta / thr))
        .collect();
    let (x0, x1) = pts
        .iter()
        .fold((p.wald[0] - e, p.wald[1] - e), |(a, b), &(x, _)| {
            (a.min(x), b.max(x))
        });
    let top = pts.iter().map(|q| q.1).fold(1.0, f64::max);
    let n = 80;
    // ½ (θ − θ̂)² / s_H² over ΔΦ* = ((θ − θ̂) / (z s))².
    let parabola: Vec<(f64, f64)> = (0..=n)
        .map(|k| x0 + (x1 - x0) * k as f64 / n as f64)
        .map(|x| (x, 0.5 * (x / p.hessian_std).powi(2) / thr))
        .filter(|q| q.1 <= top)
        .collect();
    let d = decimals(p.std);
    let side = |v: Option<f64>| v.map_or("open".to_string(), |v| format!("{v:.d$}"));
    let mut series = vec![
        Series::new(
            format!("Wald 95 %: [{:.d$}, {:.d$}]", p.wald[0], p.wald[1]),
            vec![(p.wald[0] - e, 0.0), (p.wald[1] - e, 0.0)],
            Style::Band(vec![1.0, 1.0]),
            2,
        ),
        Series::new("quadratic model of Φ", parabola, Style::Dashed, 7),
        Series::new("profile (re-fitted)", pts.clone(), Style::Line, 0),
        Series::new("", pts, Style::Points, 0),
        Series::new(
            format!("threshold ΔΦ* = {}", short(thr)),
            vec![(x0, 1.0), (x1, 1.0)],
            Style::Dashed,
            3,
        ),
        // Headroom for the legend above the profile's arms (a one-point line draws nothing).
        Series::new("", vec![(0.0, 1.65 * top)], Style::Dashed, 7),
    ];
    let label = format!(
        "profile 95 %: [{}, {}]",
        side(p.interval[0]),
        side(p.interval[1])
    );
    let mut labelled = false;
    for v in p.interval.iter().flatten() {
        let l = if labelled { "" } else { label.as_str() };
        labelled = true;
        series.push(Series::new(
            l,
            vec![(v - e, 0.0), (v - e, top)],
            Style::Line,
            1,
        ));
    }
    let (sym, unit) = parameter_symbol(p.name);
    Figure {
        title: format!(
            "{name}: profile of {sym} (fit {sym} = {e:.d$} ± {:.d$})",
            p.std
        ),
        x_label: format!("{sym} − fitted {sym}{unit}"),
        y_label: "ΔΦ / ΔΦ*  (objective above the fit)".into(),
        series,
        legend: Legend::UpperRight,
        ..Default::default()
    }
}

/// Decimals that show `sd` to two significant figures.
pub fn decimals(sd: f64) -> usize {
    if sd.is_finite() && sd > 0.0 {
        (1.0 - sd.log10().floor()).clamp(0.0, 10.0) as usize
    } else {
        4
    }
}

/// A number to 3 significant figures.
fn short(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e4) {
        format!("{v:.2e}")
    } else {
        format!("{v:.3}")
    }
}
