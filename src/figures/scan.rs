//! The maps of a D/Δ scan as heatmaps with their valleys, their intersections and the fit
//! ([`heatmap`]; the paper's Fig. 2a, b).

use super::{Heatmap, Series, Style};
use crate::estimate::studies::scan::ExperimentScan;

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
