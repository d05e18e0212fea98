//! `granfit.scan`, `granfit.plot` and `granfit.ScanResult`: the paper's D/Δ maps with their
//! valleys and intersection, and the validation figures, as `granfit scan` and `granfit plot`
//! compute and write them. The keywords are the options of those commands
//! (`ScanOptions::options`, `PlotOptions::options`).

use crate::experiment::Experiment;
use crate::fit::FitResult;
use crate::options::{option_error, Command, Param};
use crate::{error, finite, json_loads, run_released};
use granfit::chain::law::LawParam;
use granfit::estimate::studies::scan::{scan_experiment, Axis, ExperimentScan};
use granfit::estimate::studies::scan_files::estimate_summary;
use granfit::estimate::{fit_experiment, FitReport};
use granfit::figures::scan::write_scan;
use granfit::figures::{plot_figures, save_all};
use granfit::io::load_manifest;
use granfit::options::scan::{PlotOptions, ScanOptions};
use granfit::options::CommandOptions;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The experiment of `scan` and `plot`.
const EXP_OR_PATH: Param = Param {
    name: "exp_or_path",
    positional: true,
    default: None,
    ty: "Experiment or path",
    help: "A granfit.Experiment or a manifest path (str or os.PathLike).",
};

/// `granfit.scan` over the options of `granfit scan`.
pub(crate) fn scan_command() -> Command<ScanOptions> {
    Command {
        name: "scan",
        table: ScanOptions::options(),
        params: &[EXP_OR_PATH],
        positional: vec![],
    }
}

/// `granfit.plot` over the options of `granfit plot` (its output folder is the second
/// positional argument).
pub(crate) fn plot_command() -> Command<PlotOptions> {
    Command {
        name: "plot",
        table: PlotOptions::options(),
        params: &[
            EXP_OR_PATH,
            Param {
                name: "out",
                positional: true,
                default: None,
                ty: "str or os.PathLike",
                help: "The output folder (created if missing).",
            },
        ],
        positional: vec![],
    }
}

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

/// Writes the scan's files into `out` as `granfit scan` does (never over an input): grid.csv,
/// valleys.csv, estimate.json, and a heatmap per map (SVG and PNG). The paths written.
fn write_outputs(
    exp: &granfit::io::Experiment,
    out: &Path,
    scan: &ExperimentScan,
    fit: &FitReport,
    summary: &serde_json::Value,
) -> Result<Vec<PathBuf>, String> {
    write_scan(exp, out, scan, fit, summary).map_err(|e| e.to_string())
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
            d.set_item(LawParam::Alpha.name(), finite(s.alpha))?;
            d.set_item(LawParam::Gamma.name(), finite(s.gamma))?;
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
/// the library's thread pool; the GIL is released throughout. Files (grid.csv, valleys.csv,
/// estimate.json and a heatmap per map, SVG and PNG) are written only with ``out`` (never over
/// an input).
///
/// Returns a ``granfit.ScanResult``. Raises GranfitError for a file that does not load, a bad
/// value (an axis, a sensor not recorded, rtol), a failed fit or scan; TypeError for an
/// argument of the wrong type.
#[pyfunction]
#[pyo3(signature = (exp_or_path, **options))]
pub fn scan(
    py: Python<'_>,
    exp_or_path: &Bound<'_, PyAny>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<ScanResult> {
    let input = input("scan", exp_or_path)?;
    let mut o = ScanOptions::default();
    scan_command().apply(&mut o, &[], options, &[])?;
    let (alpha, gamma) = o.check().map_err(option_error)?;
    let scan_settings = o.settings();
    let mut settings = o.recording.fit_settings();
    settings.parameters.law = o.law;
    let out = o.out.clone();
    let (scan, fit, path, summary, written) = run_released(py, move || {
        let exp = input.experiment()?;
        let path = exp.manifest_path.clone();
        let fit = fit_experiment(&exp, &settings)
            .map_err(|e| format!("{}: fit failed: {e}", path.display()))?;
        let corrected = fit.corrected(&exp);
        let (alpha_around, gamma_around) = Axis::around(fit.params());
        let alpha = alpha.unwrap_or(alpha_around);
        let gamma = gamma.unwrap_or(gamma_around);
        let started = std::time::Instant::now();
        let scan = scan_experiment(&corrected, &alpha, &gamma, &scan_settings, &|| {})
            .map_err(|e| e.to_string())?;
        let seconds = started.elapsed().as_secs_f64();
        let summary = estimate_summary(&scan, &fit, (&alpha, &gamma), seconds);
        let written = match &o.out {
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
        out,
    })
}

/// Writes the paper's validation figures of one experiment, as ``granfit plot``: force maxima
/// along the chain (Fig. 2c), pulse velocity against force (Fig. 2d), force against time
/// beside models (Figs. 3, 4) and the fit's residuals, each as SVG and PNG, into ``out``. The
/// model is drawn as the sensors read it (gain × RC high-pass of the force at the fitted
/// velocity and trigger offset). ``alpha`` and ``gamma`` draw at that (α, γ) with the stated
/// nuisances instead of fitting (no ±sd band then);
/// ``compare`` also takes a sequence of (α, γ) pairs.
///
/// Returns the paths written (pathlib.Path), in order. Raises GranfitError for a file that
/// does not load, no recordings, a sensor not recorded, a bad value or a failed fit; TypeError
/// for an argument of the wrong type. The GIL is released while it works.
#[pyfunction]
#[pyo3(signature = (exp_or_path, out, **options))]
pub fn plot(
    py: Python<'_>,
    exp_or_path: &Bound<'_, PyAny>,
    out: PathBuf,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Vec<PathBuf>> {
    let input = input("plot", exp_or_path)?;
    let mut o = PlotOptions::default();
    plot_command().apply(&mut o, &[], options, &[])?;
    o.fixed().map_err(option_error)?;
    o.models().map_err(option_error)?;
    run_released(py, move || {
        let exp = input.experiment()?;
        let plotted = plot_figures(&exp, &o).map_err(|e| e.to_string())?;
        std::fs::create_dir_all(&out)
            .map_err(|e| format!("cannot create {}: {e}", out.display()))?;
        let figures = plotted.figures;
        save_all(&out, &figures).map_err(|e| e.to_string())
    })
}
