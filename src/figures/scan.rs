//! The maps of a D/Δ scan as heatmaps with their valleys, their intersections and the fit
//! ([`heatmap`]; the paper's Fig. 2a, b, `docs/model.md` §11), and every file `granfit scan`
//! writes ([`write_scan`]).

use super::{Heatmap, Series, Style};
use crate::estimate::studies::scan::ExperimentScan;
use crate::estimate::studies::scan_files::{write_grid_csv, write_valleys_csv};
use crate::estimate::FitReport;
use crate::io::files::{commit, temp_path, write_atomic};
use crate::io::{same_file, Experiment};
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Why a scan's files could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ScanFilesError {
    /// A file that would overwrite one of the experiment's inputs (bad input).
    #[error("{} is an input; not overwriting it", .0.display())]
    Input(PathBuf),
    /// A file or folder that could not be written.
    #[error("cannot write {}: {message}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

/// Writes the scan's files into `out` (created if missing; never over one of `exp`'s inputs):
/// `grid.csv`, `valleys.csv`, `estimate.json` (`summary`) and a heatmap per map (SVG and PNG)
/// with the fit `fit` marked. Returns the paths written.
pub fn write_scan(
    exp: &Experiment,
    out: &Path,
    scan: &ExperimentScan,
    fit: &FitReport,
    summary: &serde_json::Value,
) -> Result<Vec<PathBuf>, ScanFilesError> {
    let cannot = |path: &Path, e: &dyn std::fmt::Display| ScanFilesError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(out).map_err(|e| cannot(out, &e))?;
    let inputs = exp.files();
    let output = |name: &str| -> Result<PathBuf, ScanFilesError> {
        let p = out.join(name);
        match inputs.iter().any(|i| same_file(i, &p)) {
            true => Err(ScanFilesError::Input(p)),
            false => Ok(p),
        }
    };
    let mut written = Vec::new();
    type Writer = fn(&ExperimentScan, BufWriter<std::fs::File>) -> csv::Result<()>;
    for (name, writer) in [
        ("grid.csv", write_grid_csv as Writer),
        ("valleys.csv", write_valleys_csv),
    ] {
        let p = output(name)?;
        let temp = temp_path(&p);
        let file = std::fs::File::create(&temp).map_err(|e| cannot(&p, &e))?;
        writer(scan, BufWriter::new(file)).map_err(|e| cannot(&p, &e))?;
        commit(&temp, &p).map_err(|e| cannot(&p, &e))?;
        written.push(p);
    }
    let p = output("estimate.json")?;
    write_atomic(&p, format!("{summary:#}\n")).map_err(|e| cannot(&p, &e))?;
    written.push(p);
    let at = (fit.alpha().value, fit.gamma().value);
    for (k, name) in scan.grid.names.iter().enumerate() {
        let fig = heatmap(scan, k, at);
        for ext in ["svg", "png"] {
            let p = output(&format!("{name}.{ext}"))?;
            fig.save(&p).map_err(|e| cannot(&p, &e))?;
            written.push(p);
        }
    }
    Ok(written)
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
