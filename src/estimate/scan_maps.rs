//! What `granfit scan` writes besides its summary: the maps as heatmaps with their valleys
//! ([`heatmap`]), and the grid and the valleys as CSV ([`write_grid_csv`],
//! [`write_valleys_csv`]).

use super::outcome::FitReport;
use super::scan::{Axis, ExperimentScan};
use crate::figures::{Heatmap, Series, Style};

/// Writes the grid as CSV: `alpha,gamma,<map names>`, one row per grid point (γ outer, α inner).
pub fn write_grid_csv<W: std::io::Write>(scan: &ExperimentScan, out: W) -> csv::Result<()> {
    let g = &scan.grid;
    let mut w = csv::Writer::from_writer(out);
    let mut header = vec!["alpha".to_string(), "gamma".to_string()];
    header.extend(g.names.iter().cloned());
    w.write_record(&header)?;
    for (i, gm) in g.gamma.iter().enumerate() {
        for (j, a) in g.alpha.iter().enumerate() {
            let mut row = vec![a.to_string(), gm.to_string()];
            row.extend(g.maps.iter().map(|m| m[i][j].to_string()));
            w.write_record(&row)?;
        }
    }
    w.flush()?;
    Ok(())
}

/// Writes the valleys as CSV: `map,alpha,gamma_min,value` for the D valley (`D`), then each
/// sensor's Δ valley (`delta_bead_<n>`).
pub fn write_valleys_csv<W: std::io::Write>(scan: &ExperimentScan, out: W) -> csv::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(["map", "alpha", "gamma_min", "value"])?;
    let sensors = scan
        .sensors
        .iter()
        .map(|e| (format!("delta_bead_{}", e.bead), &e.valley));
    for (name, valley) in std::iter::once(("D".to_string(), &scan.valley_d)).chain(sensors) {
        for (a, g, x) in valley {
            w.write_record([name.clone(), a.to_string(), g.to_string(), x.to_string()])?;
        }
    }
    w.flush()?;
    Ok(())
}

/// Map k of the scan (0: D; k ≥ 1: the (k−1)-th sensor's Δ_n) as a heatmap with the D
/// valley, the sensor's Δ valley, their intersection (or, for D, every Δ valley and the
/// paper's estimate) and the derivative-based fit `fit` = (α, γ) marked.
pub fn heatmap(scan: &ExperimentScan, k: usize, fit: (f64, f64)) -> Heatmap {
    let pts = |v: &[(f64, f64, f64)]| v.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>();
    let mut curves = vec![Series::new(
        "valley of D",
        pts(&scan.valley_d),
        Style::Line,
        1,
    )];
    let sensor = if k > 0 { scan.sensors.get(k - 1) } else { None };
    if let Some(s) = sensor {
        curves.push(Series::new(
            format!("valley of Δ_{}", s.bead),
            pts(&s.valley),
            Style::Dashed,
            7,
        ));
        curves.push(Series::new(
            "intersection",
            vec![(s.alpha, s.gamma)],
            Style::Points,
            3,
        ));
    } else {
        for (i, s) in scan.sensors.iter().enumerate() {
            let label = if i == 0 {
                "valleys of Δ_n (each sensor)"
            } else {
                ""
            };
            curves.push(Series::new(label, pts(&s.valley), Style::Dashed, 7));
        }
        curves.push(Series::new(
            "paper's estimate",
            vec![(scan.alpha, scan.gamma)],
            Style::Points,
            3,
        ));
    }
    curves.push(Series::new(
        "derivative-based fit",
        vec![fit],
        Style::Points,
        2,
    ));
    let title = match sensor {
        Some(s) => format!("{}: Δ_{} (Eq. 3)", scan.name, s.bead),
        None => format!("{}: D (Eq. 2)", scan.name),
    };
    Heatmap {
        title,
        x_label: "dissipation exponent α".into(),
        y_label: "dissipation prefactor γ (mm/ms² per (mm/ms)^α)".into(),
        x: scan.grid.alpha.clone(),
        y: scan.grid.gamma.clone(),
        z: scan.grid.maps[k].clone(),
        log_z: true,
        curves,
    }
}

/// The summary `granfit scan` writes as `estimate.json` (and the Python package returns): the
/// paper's estimate with each sensor's valley intersection, the derivative-based fit beside it,
/// the grid and the time taken.
pub fn estimate_summary(
    scan: &ExperimentScan,
    fit: &FitReport,
    (alpha, gamma): (&Axis, &Axis),
    seconds: f64,
) -> serde_json::Value {
    let (fa, fg) = (fit.alpha().value, fit.gamma().value);
    serde_json::json!({
        "name": scan.name,
        "paper_estimate": {"alpha": scan.alpha, "gamma": scan.gamma,
                           "alpha_step": scan.alpha_step, "gamma_step": scan.gamma_step,
                           "sensors": scan.sensors.iter().map(|s| serde_json::json!({
                               "bead": s.bead, "alpha": s.alpha, "gamma": s.gamma, "crossed": s.crossed}))
                               .collect::<Vec<_>>()},
        "fit": {"alpha": fa, "gamma": fg, "alpha_std": fit.alpha().std, "gamma_std": fit.gamma().std,
                "correlation": fit.correlation},
        "grid": {"alpha": alpha, "gamma": gamma, "failed_points": scan.grid.failures},
        "seconds": seconds,
    })
}
