//! Grid scans of the objectives over (α, γ) and the paper's valley-intersection estimate
//! (`docs/model.md` §11).
//!
//! The paper (Fig. 2a, b) maps D(α, γ) (Eq. 2) and Δ_n(α, γ) (Eq. 3) on a grid; each map has a
//! valley of minima, neither alone fixes both parameters, and the estimate for a sensor is the
//! intersection of the two valleys; the experiment's estimate is the average over four
//! sensors. This module owns the grid evaluation (parallel, forward-only simulations through a
//! caller-supplied closure), the valley extraction and the intersection; D and Δ_n themselves
//! are [`crate::estimate::objective::PaperMetrics`]'. The files a scan writes are built by
//! [`super::scan_files`], its figures by `crate::figures::scan` (feature `figures`).

use super::protocol::spread_sensors;
use crate::chain::law::{Law, LawParam, Params};
use crate::chain::simulate::{SimError, SimSettings, Simulator};
use crate::estimate::objective::{ObjectiveError, ObjectiveSettings, Target};
use crate::io::Experiment;
use crate::limits::{self, LimitError};
use crate::signal::stats::parabola_vertex;
use rayon::prelude::*;
use serde::Serialize;

/// An inclusive, evenly spaced axis `start:end:n`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Axis {
    /// The first value.
    pub start: f64,
    /// The last value (above or below `start`).
    pub end: f64,
    /// Number of values, at least 2.
    pub n: usize,
}

/// Why an axis or a scan is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScanError {
    /// An axis text that is not `START:END:N`.
    #[error("axis '{text}': {problem} (expected START:END:N with N ≥ 2, e.g. 1.0:2.5:41)")]
    Axis {
        /// The text given.
        text: String,
        /// What is wrong with it.
        problem: String,
    },
    /// No grid point could be evaluated (the first point's error).
    #[error("every grid point failed to simulate (first error: {0})")]
    AllFailed(String),
}

impl Axis {
    /// The axis of `n` values from `start` to `end` (unchecked; [`Axis::parse`] checks).
    pub fn new(start: f64, end: f64, n: usize) -> Self {
        Axis { start, end, n }
    }

    /// Parses `START:END:N`.
    pub fn parse(text: &str) -> Result<Self, ScanError> {
        let bad = |problem: &str| ScanError::Axis {
            text: text.to_string(),
            problem: problem.to_string(),
        };
        let parts: Vec<&str> = text.split(':').collect();
        if parts.len() != 3 {
            return Err(bad("not three fields"));
        }
        let start: f64 = parts[0]
            .trim()
            .parse()
            .map_err(|_| bad("START is not a number"))?;
        let end: f64 = parts[1]
            .trim()
            .parse()
            .map_err(|_| bad("END is not a number"))?;
        let n: usize = parts[2]
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if !(start.is_finite() && end.is_finite()) {
            return Err(bad("START and END must be finite"));
        }
        if n < 2 {
            return Err(bad("N must be at least 2"));
        }
        if start == end {
            return Err(bad("START equals END"));
        }
        Ok(Axis { start, end, n })
    }

    /// The grid values.
    pub fn values(&self) -> Vec<f64> {
        (0..self.n)
            .map(|i| self.start + (self.end - self.start) * i as f64 / (self.n - 1) as f64)
            .collect()
    }

    /// The default grids around a fit `p`: α ± 0.5 (α ≥ 0.05) and γ × [1.4, 0.6], 41 points
    /// each.
    pub fn around(p: Params) -> (Axis, Axis) {
        let (alpha, gamma) = (p.value(LawParam::Alpha), p.value(LawParam::Gamma));
        (
            Axis::new((alpha - 0.5).max(0.05), alpha + 0.5, 41),
            Axis::new(1.4 * gamma, 0.6 * gamma, 41),
        )
    }

    /// Checks that the grid `alpha × gamma` has at most
    /// [`MAX_SCAN_POINTS`](crate::limits::MAX_SCAN_POINTS) points (one simulation each).
    pub fn check_grid(alpha: &Axis, gamma: &Axis) -> Result<(), LimitError> {
        limits::check_scan_points(
            format!(
                "a grid of {} α × {} γ points ({}:{}:{} × {}:{}:{})",
                alpha.n, gamma.n, alpha.start, alpha.end, alpha.n, gamma.start, gamma.end, gamma.n
            ),
            alpha.n,
            gamma.n,
        )
    }

    /// Grid spacing.
    pub fn step(&self) -> f64 {
        (self.end - self.start).abs() / (self.n - 1) as f64
    }
}

/// Values of several objectives on an (α, γ) grid: `maps[k][i][j]` is objective k at
/// (`alpha[j]`, `gamma[i]`); NaN where the simulation failed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Grid {
    /// The α values (the columns).
    pub alpha: Vec<f64>,
    /// The γ values (the rows; mm/ms² per (mm/ms)^α).
    pub gamma: Vec<f64>,
    /// The objectives' names, one per map.
    pub names: Vec<String>,
    /// One map per name, `maps[k][i][j]` at (`alpha[j]`, `gamma[i]`).
    pub maps: Vec<Vec<Vec<f64>>>,
    /// Grid points whose evaluation failed.
    pub failures: usize,
}

/// Evaluates `f(α, γ) -> [objective values]` (one value per name) on the grid, in parallel;
/// `progress` is called once per finished point.
pub fn evaluate<F, E>(
    alpha: &Axis,
    gamma: &Axis,
    names: Vec<String>,
    f: F,
    progress: &(dyn Fn() + Sync),
) -> Result<Grid, ScanError>
where
    F: Fn(f64, f64) -> Result<Vec<f64>, E> + Sync,
    E: std::fmt::Display,
{
    let (av, gv) = (alpha.values(), gamma.values());
    let points: Vec<(usize, usize)> = (0..gv.len())
        .flat_map(|i| (0..av.len()).map(move |j| (i, j)))
        .collect();
    let results: Vec<Result<Vec<f64>, String>> = points
        .par_iter()
        .map(|&(i, j)| {
            let r = f(av[j], gv[i]).map_err(|e| e.to_string());
            progress();
            r
        })
        .collect();
    let k = names.len();
    let mut maps = vec![vec![vec![f64::NAN; av.len()]; gv.len()]; k];
    let mut failures = 0;
    let mut first_error = None;
    for (&(i, j), r) in points.iter().zip(results) {
        match r {
            Ok(v) => {
                for (m, x) in v.into_iter().take(k).enumerate() {
                    maps[m][i][j] = x;
                }
            }
            Err(e) => {
                failures += 1;
                first_error.get_or_insert(e);
            }
        }
    }
    if failures == points.len() {
        return Err(ScanError::AllFailed(first_error.unwrap_or_default()));
    }
    Ok(Grid {
        alpha: av,
        gamma: gv,
        names,
        maps,
        failures,
    })
}

/// The valley of a map: for each α column, the γ of the smallest value, refined by the vertex
/// of the parabola through the minimum and its neighbours ([`parabola_vertex`]). Columns with
/// no finite value are skipped. Returns (α, γ_min(α), value there).
pub fn valley(alpha: &[f64], gamma: &[f64], map: &[Vec<f64>]) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::new();
    for (j, &a) in alpha.iter().enumerate() {
        let col: Vec<f64> = map.iter().map(|row| row[j]).collect();
        let best = col
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .min_by(|x, y| x.1.total_cmp(y.1));
        let Some((i, &v)) = best else { continue };
        let inside = i > 0 && i + 1 < col.len();
        let refined = inside
            .then(|| [col[i - 1], col[i], col[i + 1]])
            .filter(|y| y.iter().all(|v| v.is_finite()))
            .and_then(|y| parabola_vertex([gamma[i - 1], gamma[i], gamma[i + 1]], y));
        let (g, val) = refined.unwrap_or((gamma[i], v));
        out.push((a, g, val));
    }
    out
}

/// Where two valley curves γ₁(α), γ₂(α) (on the same α values) cross: linear interpolation of
/// the first sign change of γ₁ − γ₂, or, if they never cross, the α where they come closest.
/// Returns (α, γ) and whether it is a true crossing.
pub fn intersection(a: &[(f64, f64, f64)], b: &[(f64, f64, f64)]) -> Option<((f64, f64), bool)> {
    let pairs: Vec<(f64, f64, f64)> = a
        .iter()
        .filter_map(|&(al, g1, _)| b.iter().find(|p| p.0 == al).map(|&(_, g2, _)| (al, g1, g2)))
        .collect();
    if pairs.is_empty() {
        return None;
    }
    let mut crossings = Vec::new();
    for w in pairs.windows(2) {
        let (a0, g10, g20) = w[0];
        let (a1, g11, g21) = w[1];
        let (d0, d1) = (g10 - g20, g11 - g21);
        if d0 == 0.0 {
            crossings.push((a0, g10));
        } else if d0 * d1 < 0.0 {
            let t = d0 / (d0 - d1);
            crossings.push((a0 + t * (a1 - a0), g10 + t * (g11 - g10)));
        }
    }
    if let Some(&last) = pairs.last() {
        if last.1 == last.2 {
            crossings.push((last.0, last.1));
        }
    }
    if let Some(&c) = crossings.first() {
        return Some((c, true));
    }
    let closest = pairs
        .iter()
        .min_by(|x, y| (x.1 - x.2).abs().total_cmp(&(y.1 - y.2).abs()))?;
    Some(((closest.0, 0.5 * (closest.1 + closest.2)), false))
}

/// Sensors scanned by default, spread along the chain ([`spread_sensors`]; the paper's four).
pub const SCAN_SENSORS: usize = 4;

/// Settings of an experiment scan; see each field for its default.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanSettings {
    /// Sensors whose Δ_n is mapped and whose valley intersections are averaged (default: four
    /// recorded sensors spread along the chain, the paper's protocol).
    pub sensors: Option<Vec<usize>>,
    /// Objective (windows, peak estimator) — default [`ObjectiveSettings::default`].
    pub objective: ObjectiveSettings,
    /// Simulator tolerance of each grid point (default 1e-7: forces within ~5e-5 of the peak,
    /// well below the 1 % noise the maps resolve).
    pub rtol: f64,
    /// The dissipation law whose (α, γ) plane is mapped (default [`Law::Laplacian`]; a law
    /// with α and γ: the paper's or `contact`).
    pub law: Law,
}

impl Default for ScanSettings {
    fn default() -> Self {
        ScanSettings {
            sensors: None,
            objective: ObjectiveSettings::default(),
            rtol: 1e-7,
            law: Law::Laplacian,
        }
    }
}

/// Why an experiment scan failed.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentScanError {
    /// The recording cannot be made a target (or a scanned sensor is not recorded).
    #[error("{name}: {source}")]
    Objective {
        /// The experiment's name.
        name: String,
        /// Why.
        #[source]
        source: ObjectiveError,
    },
    /// The experiment's scene cannot be simulated.
    #[error("{name}: {source}")]
    Simulation {
        /// The experiment's name.
        name: String,
        /// Why.
        #[source]
        source: SimError,
    },
    /// The grid evaluation failed (every point).
    #[error("{name}: {source}")]
    Scan {
        /// The experiment's name.
        name: String,
        /// Why.
        #[source]
        source: ScanError,
    },
    /// The grid or the tolerance beyond the [`limits`], refused before any
    /// simulation.
    #[error(transparent)]
    Limit(#[from] LimitError),
}

/// One sensor's valley intersection.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensorEstimate {
    /// The sensor bead n.
    pub bead: usize,
    /// Curve of minima of Δ_n: (α, γ_min(α), Δ_n there).
    pub valley: Vec<(f64, f64, f64)>,
    /// α of the intersection with the D valley.
    pub alpha: f64,
    /// γ of the intersection.
    pub gamma: f64,
    /// Whether the valleys truly cross on the grid (else: where they come closest).
    pub crossed: bool,
}

/// Result of [`scan_experiment`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExperimentScan {
    /// The experiment's name.
    pub name: String,
    /// Maps: `D` first, then `delta_bead_<n>` for each scanned sensor.
    pub grid: Grid,
    /// Curve of minima of D.
    pub valley_d: Vec<(f64, f64, f64)>,
    /// Each scanned sensor with its valley intersection (one whose valley has no α in common
    /// with the D valley's is left out).
    pub sensors: Vec<SensorEstimate>,
    /// The paper's estimate of α: the intersections averaged over `sensors`.
    pub alpha: f64,
    /// The paper's estimate of γ, likewise.
    pub gamma: f64,
    /// Grid spacing in α (the resolution of the estimate).
    pub alpha_step: f64,
    /// Grid spacing in γ.
    pub gamma_step: f64,
}

/// Maps D and Δ_n of `exp` on the grid (forward-only simulations, in parallel), extracts the
/// valleys and their intersections, and averages them (the paper's estimate).
pub fn scan_experiment(
    exp: &Experiment,
    alpha: &Axis,
    gamma: &Axis,
    settings: &ScanSettings,
    progress: &(dyn Fn() + Sync),
) -> Result<ExperimentScan, ExperimentScanError> {
    Axis::check_grid(alpha, gamma)?;
    limits::check_rtol("rtol", settings.rtol, 1.0)?;
    let name = exp.name.clone();
    let objective = |source| ExperimentScanError::Objective {
        name: name.clone(),
        source,
    };
    // D over every recorded sensor (the paper's Eq. 2); Δ_n for the scanned ones.
    let every_sensor = ObjectiveSettings {
        sensors: None,
        ..settings.objective.clone()
    };
    let target = Target::new(exp, &every_sensor).map_err(objective)?;
    let recorded: Vec<usize> = target.sensors.iter().map(|s| s.bead).collect();
    let scanned = match &settings.sensors {
        Some(s) => {
            if let Some(&b) = s.iter().find(|b| !recorded.contains(b)) {
                return Err(objective(ObjectiveError::MissingSensor {
                    bead: b,
                    available: recorded,
                }));
            }
            s.clone()
        }
        None => spread_sensors(&recorded, SCAN_SENSORS),
    };
    let sim_settings = SimSettings {
        rtol: settings.rtol,
        ..Default::default()
    };
    let scene = exp.scene();
    // Validate once so grid points fail only for parameter-dependent reasons.
    Simulator::new(&scene, sim_settings).map_err(|source| ExperimentScanError::Simulation {
        name: name.clone(),
        source,
    })?;
    let req = target.forward_request();
    let mut names = vec!["D".to_string()];
    names.extend(scanned.iter().map(|b| format!("delta_bead_{b}")));
    let grid = evaluate(
        alpha,
        gamma,
        names,
        |a, g| -> Result<Vec<f64>, SimError> {
            let mut sim = Simulator::new(&scene, sim_settings)?;
            let p = Params::of_law(settings.law, &[a, g])?;
            let out = sim.run(p, &req)?;
            let m = target.paper_metrics(&out);
            let mut v = vec![m.d];
            for b in &scanned {
                v.push(m.delta.iter().find(|x| x.0 == *b).map_or(f64::NAN, |x| x.1));
            }
            Ok(v)
        },
        progress,
    )
    .map_err(|source| ExperimentScanError::Scan {
        name: name.clone(),
        source,
    })?;
    let valley_d = valley(&grid.alpha, &grid.gamma, &grid.maps[0]);
    let mut sensors = Vec::new();
    for (k, &bead) in scanned.iter().enumerate() {
        let v = valley(&grid.alpha, &grid.gamma, &grid.maps[k + 1]);
        if let Some(((a, g), crossed)) = intersection(&valley_d, &v) {
            sensors.push(SensorEstimate {
                bead,
                valley: v,
                alpha: a,
                gamma: g,
                crossed,
            });
        }
    }
    let n = sensors.len().max(1) as f64;
    Ok(ExperimentScan {
        name,
        alpha: sensors.iter().map(|s| s.alpha).sum::<f64>() / n,
        gamma: sensors.iter().map(|s| s.gamma).sum::<f64>() / n,
        grid,
        valley_d,
        sensors,
        alpha_step: alpha.step(),
        gamma_step: gamma.step(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_parsing() {
        let a = Axis::parse("1.0:2.0:11").unwrap();
        assert_eq!(a.values().len(), 11);
        assert!((a.step() - 0.1).abs() < 1e-12);
        for bad in ["1:2", "1:2:1", "a:2:3", "1:1:5", "1:2:x"] {
            assert!(Axis::parse(bad).is_err(), "{bad}");
        }
    }

    /// Two synthetic maps with straight valleys γ = -5.58 - (α - 1.8) and
    /// γ = -5.58 + 2(α - 1.8), which cross at (1.8, -5.58).
    #[test]
    fn valleys_and_their_intersection() {
        let alpha = Axis::new(1.0, 2.6, 33);
        let gamma = Axis::new(-8.0, -3.0, 51);
        let v1 = |a: f64| -5.58 - (a - 1.8);
        let v2 = |a: f64| -5.58 + 2.0 * (a - 1.8);
        let g = evaluate(
            &alpha,
            &gamma,
            vec!["D".into(), "delta".into()],
            |a, g| Ok::<_, String>(vec![(g - v1(a)).powi(2) + 0.01, (g - v2(a)).powi(2) + 0.02]),
            &|| {},
        )
        .unwrap();
        let c1 = valley(&g.alpha, &g.gamma, &g.maps[0]);
        let c2 = valley(&g.alpha, &g.gamma, &g.maps[1]);
        assert_eq!(c1.len(), 33);
        // A quadratic valley is recovered exactly by the parabola refinement.
        for &(a, gm, val) in &c1 {
            assert!((gm - v1(a)).abs() < 1e-9, "{a}: {gm} vs {}", v1(a));
            assert!((val - 0.01).abs() < 1e-9);
        }
        let ((a, gm), crossed) = intersection(&c1, &c2).unwrap();
        assert!(crossed);
        assert!(
            (a - 1.8).abs() < 1e-9 && (gm + 5.58).abs() < 1e-9,
            "{a} {gm}"
        );
    }

    #[test]
    fn failed_points_are_nan_and_counted() {
        let ax = Axis::new(0.0, 1.0, 3);
        let g = evaluate(
            &ax,
            &ax,
            vec!["f".into()],
            |a, _| if a > 0.9 { Err("boom") } else { Ok(vec![a]) },
            &|| {},
        )
        .unwrap();
        assert_eq!(g.failures, 3);
        assert!(g.maps[0][0][2].is_nan());
        let all = evaluate(
            &ax,
            &ax,
            vec!["f".into()],
            |_, _| Err::<Vec<f64>, _>("boom"),
            &|| {},
        );
        assert!(matches!(all, Err(ScanError::AllFailed(_))));
    }
}
