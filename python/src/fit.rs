//! `granfit.fit`, `granfit.table`, `granfit.FitResult` and `granfit.Table`: the options of
//! `granfit fit` and `granfit table` as keyword arguments (`crate::options`), for every
//! dissipation law (`law=`, `tau0_us=`, `tau_bounds_us=`).

use crate::experiment::Experiment;
use crate::law::require_alpha_gamma;
use crate::options::{call_options, check_kwargs, FIT_OPTIONS};
use crate::{error, finite, finite_opt, json_loads, run_released};
use granfit::estimate::batch::{fit_loaded, BatchOptions, EntryError, Protocol};
use granfit::estimate::report::{table_text, write_table_csv, ExperimentEntry, PooledEntry};
use granfit::estimate::{
    fit_experiment, fit_paper_protocol, fit_pooled, FitReport, FitSettings, PaperProtocol,
};
use granfit::io::{discover, load_paths, same_file, LoadError};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

/// One fitted experiment (or a pooled fit): the estimates as attributes, everything the CLI's
/// ``--json`` reports through ``to_dict()``.
#[pyclass(frozen, module = "granfit")]
pub struct FitResult {
    report: FitReport,
    /// The manifest's path (None for a pooled fit).
    path: Option<PathBuf>,
    paper: Option<PaperProtocol>,
    /// Experiments pooled (a pooled fit).
    pooled_n: Option<usize>,
}

impl FitResult {
    /// One experiment's fit (no paper protocol), read from the manifest at `path`.
    pub(crate) fn single(report: FitReport, path: PathBuf) -> Self {
        FitResult {
            report,
            path: Some(path),
            paper: None,
            pooled_n: None,
        }
    }

    /// Whether the law has γ (and so α: the dashpot's is 1), as the fit JSON writes them.
    fn has_gamma(&self) -> bool {
        self.report.law_estimate("gamma").is_some()
    }

    fn json(&self) -> Result<String, String> {
        let r = match (&self.path, self.pooled_n) {
            (_, Some(n)) => serde_json::to_string(&PooledEntry {
                report: &self.report,
                n,
            }),
            (Some(path), None) => serde_json::to_string(&ExperimentEntry {
                path,
                report: &self.report,
                paper: self.paper.as_ref(),
            }),
            (None, None) => serde_json::to_string(&self.report),
        };
        r.map_err(|e| format!("cannot write the report as JSON: {e}"))
    }
}

#[pymethods]
impl FitResult {
    /// The experiment's name (``a+b+…`` for a pooled fit).
    #[getter]
    fn name(&self) -> &str {
        &self.report.name
    }
    /// The manifest's path (None for a pooled fit).
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.path.clone()
    }
    /// The material's name.
    #[getter]
    fn material(&self) -> &str {
        &self.report.material
    }
    /// The dissipation law fitted (``"laplacian"`` by default).
    #[getter]
    fn law(&self) -> &'static str {
        self.report.law.name()
    }
    /// The law's parameters and their standard deviations, as ``granfit compare --json``
    /// writes them: ``{name: value, name_std: sd or None}`` for each of the law's parameters
    /// (``alpha``, ``gamma`` for the paper's law; ``gamma`` for the dashpot; ``tau_us`` for
    /// Kuwabara–Kono).
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, e) in &self.report.law_estimates {
            d.set_item(*name, finite(e.value))?;
            d.set_item(format!("{name}_std"), finite_opt(e.std))?;
        }
        Ok(d)
    }
    /// The estimate of α (the dashpot's fixed α = 1; None for Kuwabara–Kono, which has none).
    #[getter]
    fn alpha(&self) -> Option<f64> {
        self.has_gamma().then_some(self.report.alpha().value)
    }
    /// The estimate of γ (None for Kuwabara–Kono, which has none).
    #[getter]
    fn gamma(&self) -> Option<f64> {
        self.has_gamma().then_some(self.report.gamma().value)
    }
    /// The standard deviation of α̂ (None if it could not be computed, or α is not fitted).
    #[getter]
    fn alpha_std(&self) -> Option<f64> {
        finite_opt(self.report.alpha().std).filter(|_| self.has_gamma())
    }
    /// The standard deviation of γ̂ (None if it could not be computed, or the law has no γ).
    #[getter]
    fn gamma_std(&self) -> Option<f64> {
        finite_opt(self.report.gamma().std).filter(|_| self.has_gamma())
    }
    /// Kuwabara–Kono's viscous time τ̂ (µs; None for the other laws).
    #[getter]
    fn tau_us(&self) -> Option<f64> {
        self.report.law_estimate("tau_us").map(|e| e.value)
    }
    /// The standard deviation of τ̂ (µs; None for the other laws or if it could not be
    /// computed).
    #[getter]
    fn tau_us_std(&self) -> Option<f64> {
        self.report
            .law_estimate("tau_us")
            .and_then(|e| finite_opt(e.std))
    }
    /// The correlation of α̂ and γ̂ (None if it could not be computed).
    #[getter]
    fn correlation(&self) -> Option<f64> {
        finite(self.report.correlation)
    }
    /// Whether the optimiser converged.
    #[getter]
    fn converged(&self) -> bool {
        self.report.converged
    }
    /// Why it stopped: ``converged``, ``max_iterations`` or ``stalled``.
    #[getter]
    fn status(&self) -> String {
        serde_json::to_value(self.report.status)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default()
    }
    /// Optimiser iterations (all starts).
    #[getter]
    fn iterations(&self) -> u64 {
        self.report.iterations
    }
    /// Simulations run.
    #[getter]
    fn simulations(&self) -> usize {
        self.report.simulations
    }
    /// The library's wall time of the fit (s), as the CLI's ``seconds``.
    #[getter]
    fn seconds(&self) -> f64 {
        self.report.seconds
    }
    /// The sensor beads fitted.
    #[getter]
    fn sensors(&self) -> Vec<usize> {
        self.report.sensors.clone()
    }
    /// The paper's D (Eq. 2) at the fit (None if not computed).
    #[getter]
    #[allow(non_snake_case)]
    fn D(&self) -> Option<f64> {
        self.report.metrics.first().and_then(|m| finite(m.d))
    }
    /// The fitted trigger offset t₀ (µs; None without ``fit_trigger``).
    #[getter]
    fn trigger_offset_us(&self) -> Option<f64> {
        self.report.trigger_offset().map(|t| t.value)
    }
    /// The standard deviation of t₀ (µs; None without ``fit_trigger``).
    #[getter]
    fn trigger_offset_std_us(&self) -> Option<f64> {
        self.report.trigger_offset().and_then(|t| finite_opt(t.std))
    }
    /// The impact velocity (m/s): fitted, or held at the manifest's (of the first experiment
    /// of a pooled fit).
    #[getter]
    fn impact_velocity_m_s(&self) -> Option<f64> {
        self.report.nuisances.first().map(|n| n.velocity_m_s.value)
    }
    /// The standard deviation of the impact velocity (m/s; None when held).
    #[getter]
    fn impact_velocity_std_m_s(&self) -> Option<f64> {
        self.report
            .nuisances
            .first()
            .and_then(|n| finite_opt(n.velocity_m_s.std))
    }
    /// Sensor gains, ``{bead: gain}`` (1 for ideal sensors).
    #[getter]
    fn gains(&self) -> std::collections::BTreeMap<usize, f64> {
        self.report
            .nuisances
            .first()
            .map(|n| n.gains.iter().map(|(b, e)| (*b, e.value)).collect())
            .unwrap_or_default()
    }
    /// Standard deviations of the gains, ``{bead: sd or None}`` (None when held).
    #[getter]
    fn gains_std(&self) -> std::collections::BTreeMap<usize, Option<f64>> {
        self.report
            .nuisances
            .first()
            .map(|n| {
                n.gains
                    .iter()
                    .map(|(b, e)| (*b, finite_opt(e.std)))
                    .collect()
            })
            .unwrap_or_default()
    }
    /// The sensors' RC time constant (µs; None for ideal sensors).
    #[getter]
    fn rc_us(&self) -> Option<f64> {
        self.report
            .nuisances
            .first()
            .and_then(|n| n.rc_us.as_ref().map(|e| e.value))
    }
    /// The standard deviation of the RC (µs; None when held or absent).
    #[getter]
    fn rc_std_us(&self) -> Option<f64> {
        self.report
            .nuisances
            .first()
            .and_then(|n| n.rc_us.as_ref().and_then(|e| finite_opt(e.std)))
    }
    /// The names of the fitted parameters, in the order of ``covariance``.
    #[getter]
    fn parameter_names(&self) -> Vec<String> {
        self.report
            .parameters
            .iter()
            .map(|p| p.name.clone())
            .collect()
    }
    /// The covariance of every fitted parameter (numpy, ``parameter_names`` order; None if it
    /// could not be computed).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        let u = self.report.uncertainty.as_ref()?;
        let n = u.full_covariance.len();
        if u.full_covariance.iter().flatten().any(|v| !v.is_finite()) {
            return None;
        }
        let a = Array2::from_shape_fn((n, n), |(i, j)| u.full_covariance[i][j]);
        Some(a.into_pyarray(py))
    }
    /// The paper's per-sensor protocol (``protocol="paper"``) as a dict, else None.
    #[getter]
    fn paper<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        match &self.paper {
            Some(p) => {
                let s = serde_json::to_string(p).map_err(|e| error(e.to_string()))?;
                Ok(Some(json_loads(py, &s)?))
            }
            None => Ok(None),
        }
    }
    /// The uncertainty budget ``{alpha: {statistical, velocity, gains, rc, trigger, numerical,
    /// total}, gamma: {...}}`` (as in ``to_dict()``), or None.
    #[getter]
    fn budget<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = serde_json::to_string(&self.report.budget).map_err(|e| error(e.to_string()))?;
        json_loads(py, &s)
    }
    /// The goodness of fit ``{sensors: [...], reduced_chi2, verdict, explains}`` (as in
    /// ``to_dict()``), or None.
    #[getter]
    fn goodness_of_fit<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = serde_json::to_string(&self.report.goodness_of_fit)
            .map_err(|e| error(e.to_string()))?;
        json_loads(py, &s)
    }
    /// The report as the CLI's ``granfit fit --json`` writes it for this experiment (an entry
    /// of ``experiments``; a pooled fit: the ``pooled`` object of its material). Missing
    /// numbers are None.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.json().map_err(error)?;
        json_loads(py, &s)
    }
    /// ``to_dict()`` as a JSON string.
    fn to_json(&self) -> PyResult<String> {
        self.json().map_err(error)
    }
    fn __repr__(&self) -> String {
        let r = &self.report;
        let sd = |x: Option<f64>| finite_opt(x).map_or("?".to_string(), |v| format!("{v:.4}"));
        let params: Vec<String> = r
            .law_estimates
            .iter()
            .map(|(n, e)| format!("{n} = {:.4} ± {}", e.value, sd(e.std)))
            .collect();
        format!(
            "<granfit.FitResult {} ({}): {}, {}>",
            r.name,
            r.law.name(),
            params.join(", "),
            self.status()
        )
    }
}

/// One target of `fit`/`table`: an experiment already loaded, or a manifest to load.
pub(crate) enum Input {
    Loaded(Arc<granfit::io::Experiment>),
    Path(PathBuf),
}

/// The targets: an Experiment, a path (a folder: every manifest in it), or a list of them.
/// `single`: whether one result (not a list) is asked for.
pub(crate) fn inputs(target: &Bound<'_, PyAny>) -> PyResult<(Vec<Input>, bool)> {
    let one = |x: &Bound<'_, PyAny>| -> PyResult<Input> {
        if let Ok(e) = x.downcast::<Experiment>() {
            return Ok(Input::Loaded(e.get().inner.clone()));
        }
        x.extract::<PathBuf>().map(Input::Path).map_err(|_| {
            PyTypeError::new_err(format!(
                "expected a granfit.Experiment, a path (str or os.PathLike) or a list of them, got {}",
                x.get_type().name().map(|n| n.to_string()).unwrap_or_default()
            ))
        })
    };
    if target.is_instance_of::<PyList>() || target.is_instance_of::<PyTuple>() {
        let items = target
            .try_iter()?
            .map(|x| one(&x?))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok((items, false));
    }
    match one(target)? {
        Input::Path(p) if p.is_dir() => Ok((vec![Input::Path(p)], false)),
        i => Ok((vec![i], true)),
    }
}

pub(crate) type Loaded = Vec<(PathBuf, Result<Arc<granfit::io::Experiment>, LoadError>)>;

/// Loads the inputs' manifests (in parallel), keeping the order.
pub(crate) fn load_inputs(inputs: Vec<Input>) -> Loaded {
    let mut out = Vec::new();
    for i in inputs {
        match i {
            Input::Loaded(e) => out.push((e.manifest_path.clone(), Ok(e))),
            Input::Path(p) => match discover(std::slice::from_ref(&p)) {
                Err(e) => out.push((p, Err(e))),
                Ok(files) => out.extend(
                    load_paths(&files)
                        .into_iter()
                        .map(|(f, r)| (f, r.map(Arc::new))),
                ),
            },
        }
    }
    out
}

/// One experiment's fit, and the paper's protocol when asked for (as `granfit fit` runs them).
fn fit_one(
    exp: &granfit::io::Experiment,
    settings: &FitSettings,
    paper: bool,
) -> Result<(FitReport, Option<PaperProtocol>), String> {
    let label = |e: &dyn std::fmt::Display| format!("{}: {e}", exp.manifest_path.display());
    let report = fit_experiment(exp, settings).map_err(|e| label(&e))?;
    let protocol = if paper {
        let s = FitSettings {
            trigger_start_us: settings.fit_trigger.then(|| report.trigger_values_us()),
            ..settings.clone()
        };
        Some(fit_paper_protocol(exp, &s, Some(report.params())).map_err(|e| label(&e))?)
    } else {
        None
    };
    Ok((report, protocol))
}

/// Fits one experiment, or many in parallel, with the options of ``granfit fit``.
///
/// ``target``: a ``granfit.Experiment``, a manifest path (str or os.PathLike), a folder (every
/// ``*.toml`` in it) or a list of experiments and paths. One experiment gives one
/// ``FitResult``; a folder or a list gives a list of them, fitted in parallel by the library's
/// thread pool. The GIL is released while fitting, so Python threads can fit side by side.
///
/// Keyword arguments (the CLI's flags, ``_`` for ``-``; defaults as the CLI's):
///     sensors: beads to fit, e.g. ``[9, 24]`` (default: every recorded sensor).
///     law: the dissipation law fitted, ``"laplacian"`` (default, the paper's: α, γ),
///         ``"contact"`` (α, γ), ``"dashpot"`` (α = 1: γ) or ``"kuwabara-kono"`` (τ, µs).
///     tau0_us: start τ (µs) with ``law="kuwabara-kono"`` (default: the start scan).
///     tau_bounds_us: ``(lo, hi)``, bounds of τ in µs with ``law="kuwabara-kono"`` (default
///         (0, 10)).
///     solver: ``"gn"`` (bounded Gauss–Newton, default) or ``"lbfgs"``.
///     alpha0, gamma0: the start, both or neither (default: the deterministic start scan);
///         ``gamma0`` alone for the dashpot.
///     bounds: ``(alpha_lo, alpha_hi, gamma_lo, gamma_hi)`` (default (0.5, 3, -50, -1e-6)).
///     window_us: shortest comparison window per sensor, µs (default 100).
///     weights: ``(wd, ws)``, weights of the peak and shape residuals (default (1, 20)).
///     rtol: integrator tolerance while iterating (default 1e-6).
///     final_rtol: tolerance of the polish and the reported point (default min(1e-7, rtol)).
///     max_iterations: most optimiser iterations (default 30).
///     covariance: ``"hac"`` (default) or ``"white"``.
///     baseline: ``"pre-pulse"`` (default) or ``"none"``.
///     fit_trigger: also fit a trigger offset t₀ per experiment (default False).
///     trigger_bound_us: t₀ within ±this µs, with fit_trigger (default 5).
///     fix: nuisance groups held at the manifest's values: ``["velocity", "gains", "rc"]`` or
///         ``"velocity,gains"`` (default: none).
///     free: nuisance groups fitted without a prior (default: none).
///     shared_gains: in a pooled fit, one gain per sensor bead (default False).
///     numerical_budget: ``"auto"`` (default), ``"always"`` or ``"never"``.
///     protocol: ``"joint"`` (default) or ``"paper"``: also the paper's per-sensor protocol
///         (``result.paper``, and ``"paper"`` in ``to_dict()``).
///     pooled: fit one (α, γ) shared by all the experiments given (one material; started
///         from their joint fits) and return that one ``FitResult`` (its ``to_dict()`` is the
///         CLI's ``pooled`` object) (default False).
///     errors: ``"raise"`` (default: the first bad file or failed fit raises GranfitError)
///         or ``"return"`` (a list holds a GranfitError in place of that result).
///
/// The result's ``law``, ``params`` (the law's parameters and their sd), ``tau_us`` and
/// ``tau_us_std`` (Kuwabara–Kono) say what was fitted; ``protocol="paper"`` and ``pooled``
/// need a law with α and γ.
///
/// Raises GranfitError for a file that does not load (the message names the file, line and
/// key), a bad option value (an unknown law, a start of another law's parameter) or a failed
/// fit; TypeError for an argument of the wrong type or an unknown keyword.
#[pyfunction]
#[pyo3(signature = (target, **options))]
#[pyo3(
    text_signature = "(target, *, sensors=None, law='laplacian', tau0_us=None, tau_bounds_us=None, solver='gn', alpha0=None, gamma0=None, bounds=None, window_us=None, weights=None, rtol=None, final_rtol=None, max_iterations=None, covariance='hac', baseline='pre-pulse', fit_trigger=False, trigger_bound_us=None, fix=None, free=None, shared_gains=False, numerical_budget='auto', protocol='joint', pooled=False, errors='raise')"
)]
pub fn fit(
    py: Python<'_>,
    target: &Bound<'_, PyAny>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyObject> {
    let mut allowed = FIT_OPTIONS.to_vec();
    allowed.extend(["protocol", "pooled", "errors"]);
    let opts = call_options(&check_kwargs(options, &allowed, "fit")?)?;
    let (inputs, single) = inputs(target)?;
    let settings = opts.settings.clone();
    let paper = opts.protocol == Protocol::Paper;
    if paper || opts.pooled {
        require_alpha_gamma(
            settings.law,
            "protocol='paper' and pooled=True combine (alpha, gamma) fits",
        )
        .map_err(error)?;
    }
    if opts.pooled {
        let report = run_released(py, move || {
            let loaded = load_inputs(inputs);
            let exps = loaded
                .into_iter()
                .map(|(_, r)| r.map_err(|e| e.to_string()))
                .collect::<Result<Vec<_>, String>>()?;
            if let Some(e) = exps
                .iter()
                .find(|e| e.chain.material != exps[0].chain.material)
            {
                return Err(format!(
                    "pooled: {} is {} but {} is {} (pool one material at a time; granfit.table pools per material)",
                    e.name, e.chain.material.name, exps[0].name, exps[0].chain.material.name
                ));
            }
            let joint = exps
                .par_iter()
                .map(|e| fit_one(e, &settings, false).map(|r| r.0))
                .collect::<Result<Vec<_>, String>>()?;
            let refs: Vec<&granfit::io::Experiment> = exps.iter().map(|e| &**e).collect();
            let jrefs: Vec<&FitReport> = joint.iter().collect();
            let n = refs.len();
            fit_pooled(&refs, &settings, &jrefs)
                .map(|r| (r, n))
                .map_err(|e| format!("pooled fit: {e}"))
        })?;
        let r = FitResult {
            report: report.0,
            path: None,
            paper: None,
            pooled_n: Some(report.1),
        };
        return Ok(Py::new(py, r)?.into_any());
    }
    let results = run_released(py, move || {
        let fit = |(path, r): (PathBuf, Result<Arc<granfit::io::Experiment>, LoadError>)| {
            let exp: Arc<granfit::io::Experiment> = r.map_err(|e| e.to_string())?;
            let (report, paper) = fit_one(&exp, &settings, paper)?;
            Ok::<_, String>(FitResult {
                report,
                path: Some(path),
                paper,
                pooled_n: None,
            })
        };
        let loaded = load_inputs(inputs);
        Ok(if loaded.len() == 1 {
            // One experiment: fitted on this thread (Python threads give the parallelism).
            loaded.into_iter().map(fit).collect::<Vec<_>>()
        } else {
            loaded.into_par_iter().map(fit).collect::<Vec<_>>()
        })
    })?;
    if single {
        let r = results
            .into_iter()
            .next()
            .ok_or_else(|| error("no experiment"))?
            .map_err(error)?;
        return Ok(Py::new(py, r)?.into_any());
    }
    let list = PyList::empty(py);
    for r in results {
        match r {
            Ok(r) => list.append(Py::new(py, r)?)?,
            Err(e) if !opts.raise => list.append(error(e).value(py))?,
            Err(e) => return Err(error(e)),
        }
    }
    Ok(list.into_any().unbind())
}

/// The result of ``granfit.table``: Table I per material, as the CLI prints and writes it.
#[pyclass(frozen, module = "granfit")]
pub struct Table {
    json: String,
    /// The table as ``granfit table`` prints it.
    #[pyo3(get)]
    text: String,
    /// The fitted experiments (``FitResult``), in input order.
    #[pyo3(get)]
    results: Py<PyList>,
    /// Where the CSV was written (None if not asked for).
    #[pyo3(get)]
    csv: Option<PathBuf>,
}

#[pymethods]
impl Table {
    /// One dict per material: ``material, mass_g, young_gpa, poisson, alpha_mean, alpha_sd,
    /// gamma_mean, gamma_sd, n`` and ``pooled`` (the pooled fit) and ``paper`` when run.
    #[getter]
    fn rows<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_loads(py, &self.json)?.get_item("materials")
    }
    /// Files that could not be loaded or fitted: ``[{path, error}]`` (with ``errors="return"``).
    #[getter]
    fn errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_loads(py, &self.json)?.get_item("errors")
    }
    /// The whole document ``granfit fit --json`` writes for the same batch: ``experiments``,
    /// ``summary``, ``materials`` (with the pooled fits), ``errors``.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_loads(py, &self.json)
    }
    fn __str__(&self) -> String {
        self.text.clone()
    }
    fn __repr__(&self) -> String {
        self.text.clone()
    }
}

/// Fits experiments and builds the paper's Table I per material, as ``granfit table``.
///
/// ``target``: a folder (e.g. ``"data/paper"``), a manifest, an Experiment or a list of them.
/// Per material: m, E, ν, α ± sd and γ ± sd over the experiments' joint fits, n, and a pooled
/// fit with (α, γ) shared by all of them (skip it with ``no_pooled=True``); ``paper=True``
/// adds the paper's per-sensor protocol. ``csv``: also write the table's CSV there (never one
/// of the inputs; default: no file, unlike the CLI). ``errors``: ``"raise"`` (default: a file
/// that does not load or a failed fit raises GranfitError) or ``"return"`` (they are listed
/// in ``Table.errors``). Every other keyword argument is a fit option of ``granfit.fit``; the
/// table pools (α, γ) fits, so ``law`` must be ``"laplacian"`` (default) or ``"contact"``.
///
/// Returns a ``granfit.Table`` (``rows``, ``text``, ``results``, ``to_dict()``).
#[pyfunction]
#[pyo3(signature = (target, **options))]
#[pyo3(
    text_signature = "(target, *, csv=None, paper=False, no_pooled=False, errors='raise', sensors=None, law='laplacian', tau0_us=None, tau_bounds_us=None, solver='gn', alpha0=None, gamma0=None, bounds=None, window_us=None, weights=None, rtol=None, final_rtol=None, max_iterations=None, covariance='hac', baseline='pre-pulse', fit_trigger=False, trigger_bound_us=None, fix=None, free=None, shared_gains=False, numerical_budget='auto')"
)]
pub fn table(
    py: Python<'_>,
    target: &Bound<'_, PyAny>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Table> {
    let mut allowed = FIT_OPTIONS.to_vec();
    allowed.extend(["csv", "paper", "no_pooled", "errors"]);
    let opts = call_options(&check_kwargs(options, &allowed, "table")?)?;
    require_alpha_gamma(
        opts.settings.law,
        "table pools (alpha, gamma) fits per material",
    )
    .map_err(error)?;
    let (inputs, _) = inputs(target)?;
    let settings = opts.settings.clone();
    let (paper, pooled, raise, csv) = (opts.paper, !opts.no_pooled, opts.raise, opts.csv);
    let csv_out = csv.clone();
    let (json, text, fitted) = run_released(py, move || {
        let loaded = load_inputs(inputs);
        if let Some(c) = &csv {
            for (path, r) in &loaded {
                let traces = r.as_ref().ok().and_then(|e| e.traces_path.clone());
                if same_file(path, c) || traces.is_some_and(|t| same_file(&t, c)) {
                    return Err(format!(
                        "csv = {} is one of the inputs; granfit never overwrites its inputs",
                        c.display()
                    ));
                }
            }
        }
        if raise {
            if let Some((_, Err(e))) = loaded.iter().find(|(_, r)| r.is_err()) {
                return Err(e.to_string());
            }
        }
        // The batch takes experiments by value.
        let batch_input = loaded
            .into_iter()
            .map(|(p, r)| (p, r.map(Arc::unwrap_or_clone)))
            .collect();
        let result = fit_loaded(
            batch_input,
            &settings,
            &BatchOptions { paper, pooled },
            &|_| {},
        );
        if raise {
            for e in &result.entries {
                if let Err(EntryError::Fit(err)) = &e.result {
                    return Err(format!("{}: {err}", e.path.display()));
                }
            }
            for m in &result.materials {
                if let Some(Err(err)) = &m.pooled {
                    return Err(format!("pooled fit of {}: {err}", m.material.name));
                }
            }
        }
        let json = serde_json::to_string(&result.document())
            .map_err(|e| format!("cannot write JSON: {e}"))?;
        let rows = result.rows();
        let text = table_text(&rows);
        if let Some(c) = &csv {
            let cannot = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", c.display());
            let file = std::fs::File::create(c).map_err(|e| cannot(&e))?;
            write_table_csv(&rows, std::io::BufWriter::new(file)).map_err(|e| cannot(&e))?;
        }
        drop(rows);
        let fitted: Vec<FitResult> = result
            .entries
            .into_iter()
            .filter_map(|e| {
                let path = e.path;
                e.result.ok().map(|f| FitResult {
                    report: f.report,
                    path: Some(path),
                    paper: f.paper,
                    pooled_n: None,
                })
            })
            .collect();
        Ok((json, text, fitted))
    })?;
    let results = PyList::empty(py);
    for r in fitted {
        results.append(Py::new(py, r)?)?;
    }
    Ok(Table {
        json,
        text,
        results: results.unbind(),
        csv: csv_out,
    })
}
