//! `granfit.scan`, `granfit.plot` and `granfit.ScanResult`: the paper's D/Δ maps with their
//! valleys and intersection, and the validation figures, as `granfit scan` and `granfit plot`
//! (`src/cli/scan.rs`, `src/cli/plot.rs`) compute and write them.

use crate::experiment::Experiment;
use crate::fit::FitResult;
use crate::law::{get_law, require_alpha_gamma};
use crate::options::{get_enum, get_f64, get_sensors, get_str, type_error};
use crate::{error, finite, json_loads, run_released};
use granfit::estimate::scan::{scan_experiment, Axis, ExperimentScan, ScanSettings};
use granfit::estimate::scan_maps::{estimate_summary, heatmap, write_grid_csv, write_valleys_csv};
use granfit::estimate::{fit_experiment, FitReport, FitSettings};
use granfit::figures::{default_models, default_sensors, save_all, validation_figures};
use granfit::io::{load_manifest, same_file};
use granfit::signal::baseline::BaselineRule;
use granfit::Params;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The experiment to scan or plot: a `granfit.Experiment`, or a manifest path to load.
enum Input {
    Loaded(Arc<granfit::io::Experiment>),
    Path(PathBuf),
}

fn input(function: &str, x: &Bound<'_, PyAny>) -> PyResult<Input> {
    if let Ok(e) = x.downcast::<Experiment>() {
        return Ok(Input::Loaded(e.get().inner.clone()));
    }
    x.extract::<PathBuf>().map(Input::Path).map_err(|_| {
        PyTypeError::new_err(format!(
            "{function}: expected a granfit.Experiment or a manifest path (str or os.PathLike), got {}",
            x.get_type().name().map(|n| n.to_string()).unwrap_or_default()
        ))
    })
}

impl Input {
    /// The experiment (loaded from its manifest if need be); runs without the GIL.
    fn experiment(self) -> Result<Arc<granfit::io::Experiment>, String> {
        match self {
            Input::Loaded(e) => Ok(e),
            Input::Path(p) => load_manifest(&p).map(Arc::new).map_err(|e| e.to_string()),
        }
    }
}

/// The options `scan` and `plot` share: the baseline rule and whether a trigger offset is fitted
/// (the CLI's `RecordingOptions`).
fn recording(baseline: Option<&Bound<'_, PyAny>>, fit_trigger: bool) -> PyResult<FitSettings> {
    let baseline = match baseline {
        Some(b) => get_enum::<BaselineRule>("baseline", b)?,
        None => BaselineRule::PrePulse,
    };
    Ok(FitSettings::for_recording(baseline, fit_trigger))
}

/// A grid axis: `"START:END:N"` (as on the command line) or a `(start, end, n)` sequence.
fn get_axis(key: &str, v: &Bound<'_, PyAny>) -> PyResult<Axis> {
    let expected = "a 'START:END:N' str or a (start, end, n) sequence";
    let text = if v.is_instance_of::<PyString>() {
        get_str(key, v)?
    } else if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = v.try_iter()?.collect::<PyResult<_>>()?;
        if items.len() != 3 {
            return Err(error(format!(
                "{key}: expected (start, end, n) (got {} values)",
                items.len()
            )));
        }
        let start = get_f64(key, &items[0])?;
        let end = get_f64(key, &items[1])?;
        let n = items[2]
            .extract::<i64>()
            .map_err(|_| type_error(key, "an int n", &items[2]))?;
        format!("{start}:{end}:{n}")
    } else {
        return Err(type_error(key, expected, v));
    };
    Axis::parse(&text).map_err(|e| error(format!("{key}: {e}")))
}

/// A bead number ≥ 1.
fn get_bead(key: &str, v: &Bound<'_, PyAny>) -> PyResult<usize> {
    if v.is_instance_of::<PyString>() {
        return Err(type_error(key, "a bead number (int >= 1)", v));
    }
    let b = v
        .extract::<i64>()
        .map_err(|_| type_error(key, "a bead number (int >= 1)", v))?;
    usize::try_from(b)
        .ok()
        .filter(|&b| b >= 1)
        .ok_or_else(|| error(format!("{key} = {b} (expected a bead number >= 1)")))
}

/// An output directory.
fn get_dir(key: &str, v: &Bound<'_, PyAny>) -> PyResult<PathBuf> {
    v.extract::<PathBuf>()
        .map_err(|_| type_error(key, "a path (str or os.PathLike)", v))
}

/// Writes the scan's files into `out` as `granfit scan` does (never over an input): grid.csv,
/// valleys.csv, estimate.json, and a heatmap per map (SVG and PNG). The paths written.
fn write_outputs(
    exp: &granfit::io::Experiment,
    out: &Path,
    scan: &ExperimentScan,
    fit: &FitReport,
    summary: &serde_json::Value,
) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let inputs: Vec<PathBuf> = [Some(exp.manifest_path.clone()), exp.traces_path.clone()]
        .into_iter()
        .flatten()
        .collect();
    let output = |name: &str| -> Result<PathBuf, String> {
        let p = out.join(name);
        if inputs.iter().any(|i| same_file(i, &p)) {
            return Err(format!("{} is an input; not overwriting it", p.display()));
        }
        Ok(p)
    };
    let cannot = |p: &Path, e: &dyn std::fmt::Display| format!("cannot write {}: {e}", p.display());
    let mut written = Vec::new();
    for name in ["grid.csv", "valleys.csv"] {
        let p = output(name)?;
        let file = BufWriter::new(std::fs::File::create(&p).map_err(|e| cannot(&p, &e))?);
        let r = if name == "grid.csv" {
            write_grid_csv(scan, file)
        } else {
            write_valleys_csv(scan, file)
        };
        r.map_err(|e| cannot(&p, &e))?;
        written.push(p);
    }
    let p = output("estimate.json")?;
    std::fs::write(&p, format!("{summary:#}\n")).map_err(|e| cannot(&p, &e))?;
    written.push(p);
    let at = (fit.alpha().value, fit.gamma().value);
    for (k, name) in scan.grid.names.iter().enumerate() {
        let fig = heatmap(scan, k, at);
        for ext in ["svg", "png"] {
            let p = output(&format!("{name}.{ext}"))?;
            fig.save(&p).map_err(|e| e.to_string())?;
            written.push(p);
        }
    }
    Ok(written)
}

/// A map (γ rows × α columns) as an array.
fn map_array(m: &[Vec<f64>]) -> Array2<f64> {
    let cols = m.first().map_or(0, |r| r.len());
    Array2::from_shape_fn((m.len(), cols), |(i, j)| m[i][j])
}

/// A valley as an (n × 3) array of (α, γ_min(α), value there).
fn valley_array(v: &[(f64, f64, f64)]) -> Array2<f64> {
    Array2::from_shape_fn((v.len(), 3), |(i, j)| match j {
        0 => v[i].0,
        1 => v[i].1,
        _ => v[i].2,
    })
}

/// The result of ``granfit.scan``: the maps of D (Eq. 2) and Δ_n (Eq. 3) on the (α, γ) grid,
/// their valleys, the paper's estimate (the valleys' intersections averaged over the sensors)
/// and the derivative-based fit beside it; ``to_dict()`` is the CLI's ``estimate.json``.
#[pyclass(frozen, module = "granfit")]
pub struct ScanResult {
    scan: ExperimentScan,
    fit: Py<FitResult>,
    summary: serde_json::Value,
    written: Vec<PathBuf>,
    out: Option<PathBuf>,
}

#[pymethods]
impl ScanResult {
    /// The experiment's name.
    #[getter]
    fn name(&self) -> &str {
        &self.scan.name
    }
    /// The paper's estimate of α: the sensors' valley intersections averaged.
    #[getter]
    fn alpha(&self) -> Option<f64> {
        finite(self.scan.alpha)
    }
    /// The paper's estimate of γ.
    #[getter]
    fn gamma(&self) -> Option<f64> {
        finite(self.scan.gamma)
    }
    /// Grid spacing in α (the resolution of the paper's estimate).
    #[getter]
    fn alpha_step(&self) -> f64 {
        self.scan.alpha_step
    }
    /// Grid spacing in γ.
    #[getter]
    fn gamma_step(&self) -> f64 {
        self.scan.gamma_step
    }
    /// The α grid values (1-D array; the maps' columns).
    #[getter]
    fn alpha_axis<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from(self.scan.grid.alpha.clone()).into_pyarray(py)
    }
    /// The γ grid values (1-D array; the maps' rows).
    #[getter]
    fn gamma_axis<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from(self.scan.grid.gamma.clone()).into_pyarray(py)
    }
    /// The maps' names: ``"D"``, then ``"delta_bead_<n>"`` per scanned sensor.
    #[getter]
    fn map_names(&self) -> Vec<String> {
        self.scan.grid.names.clone()
    }
    /// The map of D (γ rows × α columns); NaN where a grid point failed to simulate.
    #[getter]
    #[allow(non_snake_case)]
    fn D<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        map_array(&self.scan.grid.maps[0]).into_pyarray(py)
    }
    /// The maps of Δ_n by sensor bead (γ rows × α columns each); NaN where a point failed.
    #[getter]
    fn delta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, m) in self
            .scan
            .grid
            .names
            .iter()
            .zip(&self.scan.grid.maps)
            .skip(1)
        {
            let bead: usize = name
                .trim_start_matches("delta_bead_")
                .parse()
                .map_err(|_| error(format!("unexpected map name {name}")))?;
            d.set_item(bead, map_array(m).into_pyarray(py))?;
        }
        Ok(d)
    }
    /// The valley of D: an (n × 3) array of (α, γ_min(α), D there), as valleys.csv.
    #[getter]
    fn valley_d<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        valley_array(&self.scan.valley_d).into_pyarray(py)
    }
    /// Per scanned sensor: ``{"bead", "alpha", "gamma", "crossed", "valley"}`` — the
    /// intersection of its Δ valley with the D valley, whether they truly cross on the grid,
    /// and the Δ valley as an (n × 3) array of (α, γ_min(α), Δ_n there).
    #[getter]
    fn sensors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for s in &self.scan.sensors {
            let d = PyDict::new(py);
            d.set_item("bead", s.bead)?;
            d.set_item("alpha", finite(s.alpha))?;
            d.set_item("gamma", finite(s.gamma))?;
            d.set_item("crossed", s.crossed)?;
            d.set_item("valley", valley_array(&s.valley).into_pyarray(py))?;
            list.append(d)?;
        }
        Ok(list)
    }
    /// The derivative-based fit the grid is centred on (a ``granfit.FitResult``).
    #[getter]
    fn fit(&self, py: Python<'_>) -> Py<FitResult> {
        self.fit.clone_ref(py)
    }
    /// Grid points whose simulation failed.
    #[getter]
    fn failed_points(&self) -> usize {
        self.scan.grid.failures
    }
    /// Seconds the grid took.
    #[getter]
    fn seconds(&self) -> f64 {
        self.summary["seconds"].as_f64().unwrap_or(0.0)
    }
    /// The output folder (None when ``out`` was not given: nothing was written).
    #[getter]
    fn out(&self) -> Option<PathBuf> {
        self.out.clone()
    }
    /// The files written into ``out`` (empty without ``out``).
    #[getter]
    fn files(&self) -> Vec<PathBuf> {
        self.written.clone()
    }
    /// The CLI's ``estimate.json``: name, paper_estimate, fit, grid, seconds.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_loads(py, &self.to_json())
    }
    /// ``to_dict()`` as JSON text.
    fn to_json(&self) -> String {
        self.summary.to_string()
    }
    fn __repr__(&self) -> String {
        let g = &self.scan.grid;
        format!(
            "ScanResult(name={:?}, grid={}x{}, alpha={:.4}, gamma={:.4}, alpha_step={:.4}, gamma_step={:.4})",
            self.scan.name,
            g.alpha.len(),
            g.gamma.len(),
            self.scan.alpha,
            self.scan.gamma,
            self.scan.alpha_step,
            self.scan.gamma_step
        )
    }
}

/// Maps D and Δ_n on an (α, γ) grid, as ``granfit scan``: the paper's valley-intersection
/// estimate beside the derivative-based fit.
///
/// The experiment is fitted first (the grid's default centre and the estimate shown beside
/// the paper's); the maps compare the model with the recording as the fit read it (baselines
/// removed, time moved by the fitted trigger offset). Grid points are simulated in parallel by
/// the library's thread pool; the GIL is released throughout.
///
/// Arguments (the CLI's flags, ``_`` for ``-``; defaults as the CLI's):
///     exp_or_path: a ``granfit.Experiment`` or a manifest path (str or os.PathLike).
///     alpha: α grid, ``"START:END:N"`` or ``(start, end, n)`` (default: the fitted α ± 0.5,
///         41 points).
///     gamma: γ grid, likewise (default: the fitted γ × [1.4, 0.6], 41 points).
///     sensor: map Δ_n of this sensor bead only (default: four recorded sensors spread along
///         the chain, the paper's protocol).
///     out: write grid.csv, valleys.csv, estimate.json and a heatmap per map (SVG and PNG)
///         into this folder (created if missing; never over an input). Default: write nothing.
///     rtol: simulator tolerance per grid point (default 1e-7).
///     baseline: ``"pre-pulse"`` (default) or ``"none"``.
///     fit_trigger: also fit a trigger offset t₀ (default False).
///     law: the dissipation law whose (α, γ) plane is mapped and fitted: ``"laplacian"``
///         (default) or ``"contact"`` (the one-parameter laws have no plane: use
///         ``granfit.profile``).
///
/// Returns a ``granfit.ScanResult``. Raises GranfitError for a file that does not load, a bad
/// value (an axis, a sensor not recorded, rtol), a failed fit or scan; TypeError for an
/// argument of the wrong type.
#[pyfunction]
#[pyo3(signature = (exp_or_path, *, alpha = None, gamma = None, sensor = None, out = None, rtol = None, baseline = None, fit_trigger = false, law = None))]
#[pyo3(
    text_signature = "(exp_or_path, *, alpha=None, gamma=None, sensor=None, out=None, rtol=1e-7, baseline='pre-pulse', fit_trigger=False, law='laplacian')"
)]
#[allow(clippy::too_many_arguments)]
pub fn scan(
    py: Python<'_>,
    exp_or_path: &Bound<'_, PyAny>,
    alpha: Option<&Bound<'_, PyAny>>,
    gamma: Option<&Bound<'_, PyAny>>,
    sensor: Option<&Bound<'_, PyAny>>,
    out: Option<&Bound<'_, PyAny>>,
    rtol: Option<&Bound<'_, PyAny>>,
    baseline: Option<&Bound<'_, PyAny>>,
    fit_trigger: bool,
    law: Option<&Bound<'_, PyAny>>,
) -> PyResult<ScanResult> {
    let input = input("scan", exp_or_path)?;
    let law = law
        .map(|l| get_law("law", l))
        .transpose()?
        .unwrap_or_default();
    require_alpha_gamma(
        law,
        "scan maps the (alpha, gamma) plane (for one parameter use granfit.profile)",
    )
    .map_err(error)?;
    let alpha = alpha.map(|v| get_axis("alpha", v)).transpose()?;
    let gamma = gamma.map(|v| get_axis("gamma", v)).transpose()?;
    let sensor = sensor.map(|v| get_bead("sensor", v)).transpose()?;
    let out = out.map(|v| get_dir("out", v)).transpose()?;
    let rtol = match rtol {
        Some(v) => get_f64("rtol", v)?,
        None => ScanSettings::default().rtol,
    };
    if !(rtol.is_finite() && rtol > 0.0 && rtol < 1.0) {
        return Err(error(format!("rtol = {rtol} (expected 0 < rtol < 1)")));
    }
    let settings = FitSettings {
        law,
        ..recording(baseline, fit_trigger)?
    };
    let out_dir = out.clone();
    let (scan, fit, path, summary, written) = run_released(py, move || {
        let exp = input.experiment()?;
        let path = exp.manifest_path.clone();
        let fit = fit_experiment(&exp, &settings)
            .map_err(|e| format!("{}: fit failed: {e}", path.display()))?;
        let corrected = fit.corrected(&exp);
        let (alpha_around, gamma_around) = Axis::around(fit.params());
        let alpha = alpha.unwrap_or(alpha_around);
        let gamma = gamma.unwrap_or(gamma_around);
        let scan_settings = ScanSettings {
            sensors: sensor.map(|b| vec![b]),
            rtol,
            law,
            ..Default::default()
        };
        let started = std::time::Instant::now();
        let scan = scan_experiment(&corrected, &alpha, &gamma, &scan_settings, &|| {})
            .map_err(|e| e.to_string())?;
        let seconds = started.elapsed().as_secs_f64();
        let summary = estimate_summary(&scan, &fit, (&alpha, &gamma), seconds);
        let written = match &out {
            Some(dir) => write_outputs(&corrected, dir, &scan, &fit, &summary)?,
            None => Vec::new(),
        };
        Ok((scan, fit, path, summary, written))
    })?;
    Ok(ScanResult {
        scan,
        fit: Py::new(py, FitResult::single(fit, path))?,
        summary,
        written,
        out: out_dir,
    })
}

/// Extra (α, γ) models: `"A,G;A,G"` (as on the command line) or a sequence of (α, γ) pairs.
fn get_models(v: &Bound<'_, PyAny>) -> PyResult<Vec<Params>> {
    let bad = |pair: &str| {
        error(format!(
            "compare: '{pair}' is not an (α, γ) pair (expected e.g. 1.4,-6 with α > 0)"
        ))
    };
    let pairs: Vec<(f64, f64)> = if v.is_instance_of::<PyString>() {
        let text = get_str("compare", v)?;
        text.split(';')
            .filter(|s| !s.trim().is_empty())
            .map(|pair| {
                let f: Vec<&str> = pair.split(',').collect();
                let num = |s: &str| s.trim().parse::<f64>().ok();
                match (
                    f.len(),
                    f.first().and_then(|s| num(s)),
                    f.get(1).and_then(|s| num(s)),
                ) {
                    (2, Some(a), Some(g)) => Ok((a, g)),
                    _ => Err(bad(pair)),
                }
            })
            .collect::<PyResult<_>>()?
    } else {
        v.extract::<Vec<(f64, f64)>>().map_err(|_| {
            type_error(
                "compare",
                "an 'A,G;A,G' str or a sequence of (alpha, gamma) pairs",
                v,
            )
        })?
    };
    pairs
        .into_iter()
        .map(|(a, g)| {
            if a.is_finite() && g.is_finite() && a > 0.0 {
                Ok(Params::new(a, g))
            } else {
                Err(bad(&format!("{a},{g}")))
            }
        })
        .collect()
}

/// Writes the paper's validation figures of one experiment, as ``granfit plot``: force maxima
/// along the chain (Fig. 2c), pulse velocity against force (Fig. 2d), force against time
/// beside models (Figs. 3, 4) and the fit's residuals, each as SVG and PNG.
///
/// Arguments (the CLI's flags, ``_`` for ``-``; defaults as the CLI's):
///     exp_or_path: a ``granfit.Experiment`` or a manifest path (str or os.PathLike).
///     out: the output folder (created if missing).
///     alpha, gamma: draw at this (α, γ) instead of fitting (both or neither; no ±sd band
///         then).
///     sensors: sensor beads of the force-against-time figures, e.g. ``[16, 56]`` or
///         ``"16,56"`` (default: the second and the second-to-last recorded sensor).
///     compare: extra (α, γ) models for those figures, ``[(1.0, -6.0), (1.4, -6.0)]`` or
///         ``"1,-6;1.4,-6"`` (default: α = 1 and α = 1.4 at the fitted γ).
///     baseline: ``"pre-pulse"`` (default) or ``"none"``.
///     fit_trigger: also fit a trigger offset t₀ (default False).
///
/// Returns the paths written (pathlib.Path), in order. Raises GranfitError for a file that
/// does not load, no recordings, a sensor not recorded, a bad value or a failed fit; TypeError
/// for an argument of the wrong type. The GIL is released while it works.
#[pyfunction]
#[pyo3(signature = (exp_or_path, out, *, alpha = None, gamma = None, sensors = None, compare = None, baseline = None, fit_trigger = false))]
#[pyo3(
    text_signature = "(exp_or_path, out, *, alpha=None, gamma=None, sensors=None, compare=None, baseline='pre-pulse', fit_trigger=False)"
)]
#[allow(clippy::too_many_arguments)]
pub fn plot(
    py: Python<'_>,
    exp_or_path: &Bound<'_, PyAny>,
    out: &Bound<'_, PyAny>,
    alpha: Option<&Bound<'_, PyAny>>,
    gamma: Option<&Bound<'_, PyAny>>,
    sensors: Option<&Bound<'_, PyAny>>,
    compare: Option<&Bound<'_, PyAny>>,
    baseline: Option<&Bound<'_, PyAny>>,
    fit_trigger: bool,
) -> PyResult<Vec<PathBuf>> {
    let input = input("plot", exp_or_path)?;
    let out = get_dir("out", out)?;
    let given = match (alpha, gamma) {
        (Some(a), Some(g)) => Some(Params::new(get_f64("alpha", a)?, get_f64("gamma", g)?)),
        (None, None) => None,
        _ => return Err(error("alpha and gamma go together (give both or neither)")),
    };
    let sensors = sensors.map(get_sensors).transpose()?;
    let compare = compare.map(get_models).transpose()?;
    let settings = recording(baseline, fit_trigger)?;
    run_released(py, move || {
        let exp = input.experiment()?;
        let path = exp.manifest_path.clone();
        if exp.traces.is_none() {
            return Err(format!("{}: no recordings to plot", path.display()));
        }
        let (best, cov, exp) = match given {
            Some(p) => {
                p.validate().map_err(|e| e.to_string())?;
                (p, None, (*exp).clone())
            }
            None => {
                let fit = fit_experiment(&exp, &settings)
                    .map_err(|e| format!("{}: fit failed: {e}", path.display()))?;
                let cov = fit.uncertainty.as_ref().map(|u| u.covariance);
                (fit.params(), cov, fit.corrected(&exp))
            }
        };
        let sensors = sensors.unwrap_or_else(|| default_sensors(&exp));
        let mut models = compare.unwrap_or_else(|| default_models(best));
        models.push(best);
        std::fs::create_dir_all(&out)
            .map_err(|e| format!("cannot create {}: {e}", out.display()))?;
        let figures =
            validation_figures(&exp, best, cov, &sensors, &models).map_err(|e| e.to_string())?;
        save_all(&out, &figures).map_err(|e| e.to_string())
    })
}
