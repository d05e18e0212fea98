//! What `granfit scan` writes besides its figures: the grid and the valleys as CSV
//! ([`write_grid_csv`], [`write_valleys_csv`]) and the summary ([`estimate_summary`]);
//! `docs/model.md` §11.

use super::scan::{Axis, ExperimentScan};
use crate::estimate::fit::FitReport;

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
