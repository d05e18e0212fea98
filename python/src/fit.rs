//! `granfit.fit`, `granfit.table`, `granfit.FitResult` and `granfit.Table`: the keywords are
//! the options of `granfit fit` and `granfit table` (`FitCommand::options`,
//! `TableCommand::options`), read by `crate::options`; `errors=` is Python's own.

use crate::experiment::Experiment;
use crate::options::{option_error, raises, Command, Param, ERRORS, EXECUTOR};
use crate::{error, finite, finite_opt, json_loads, object_dir, run_released};
use granfit::chain::law::LawParam;
use granfit::estimate::report::PooledEntry;
use granfit::estimate::studies::batch::{
    fit_loaded, BatchOptions, EntryError, ExperimentEntry, Protocol,
};
use granfit::estimate::studies::table::{table_text, write_table_csv};
use granfit::estimate::{
    fit_experiment, fit_paper_protocol, fit_pooled, FitReport, FitSettings, PaperProtocol,
};
use granfit::io::{discover, load_paths, same_file, LoadError};
use granfit::options::fit::{FitCommand, TableCommand};
use granfit::options::CommandOptions;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::exceptions::{PyAttributeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

/// The target of `fit`, `table`, `compare` and `profile`.
pub(crate) const TARGET: Param = Param {
    name: "target",
    positional: true,
    default: None,
    ty: "Experiment, path or list of them",
    help: "A granfit.Experiment, a manifest path (str or os.PathLike), a folder (every *.toml \
           in it) or a list of them.",
};

/// `granfit.fit` over the options of `granfit fit`.
pub(crate) fn fit_command() -> Command<FitCommand> {
    Command {
        name: "fit",
        table: FitCommand::options(),
        params: &[TARGET, ERRORS, EXECUTOR],
        positional: vec![],
    }
}

/// `granfit.table` over the options of `granfit table`.
pub(crate) fn table_command() -> Command<TableCommand> {
    Command {
        name: "table",
        table: TableCommand::options(),
        params: &[TARGET, ERRORS],
        positional: vec![],
    }
}

/// One fitted experiment (or a pooled fit): the estimates as attributes, everything
/// ``granfit fit --json`` reports through ``to_dict()``. Each law parameter (``alpha``,
/// ``gamma``, ``tau_us``) is an attribute, with ``<name>_std``, as the JSON writes it (the
/// dashpot's α is its fixed 1; None for a parameter the fit does not report).
#[pyclass(frozen, module = "granfit")]
pub struct FitResult {
    report: FitReport,
    /// The manifest's path (None for a pooled fit).
    path: Option<PathBuf>,
    paper: Option<PaperProtocol>,
    /// Experiments pooled (a pooled fit).
    pooled_n: Option<usize>,
    /// Each law parameter's attributes (`<name>`, `<name>_std`) as the fit's JSON writes them.
    law_values: Vec<(String, Option<f64>)>,
}

impl FitResult {
    /// A fit read from the manifest at `path` (None: pooled, of `pooled_n` experiments).
    pub(crate) fn new(
        report: FitReport,
        path: Option<PathBuf>,
        paper: Option<PaperProtocol>,
        pooled_n: Option<usize>,
    ) -> Self {
        let mut r = FitResult {
            report,
            path,
            paper,
            pooled_n,
            law_values: Vec::new(),
        };
        r.law_values = r.law_attributes();
        r
    }

    /// One experiment's fit (no paper protocol), read from the manifest at `path`.
    pub(crate) fn single(report: FitReport, path: PathBuf) -> Self {
        FitResult::new(report, Some(path), None, None)
    }

    /// `<name>` and `<name>_std` of every law parameter, read from the report's JSON (the
    /// library decides which it writes); None where it writes none.
    fn law_attributes(&self) -> Vec<(String, Option<f64>)> {
        let json = serde_json::to_value(&self.report).unwrap_or_default();
        let read = |key: String| {
            let v = json.get(&key).and_then(|v| v.as_f64());
            (key, v)
        };
        LawParam::ALL
            .into_iter()
            .flat_map(|p| [read(p.name().to_string()), read(p.std_key())])
            .collect()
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

/// A fit from its pickled state (``FitResult.__reduce__``).
#[pyfunction]
pub fn _fit_result_from_state(
    record: &[u8],
    path: Option<PathBuf>,
    pooled_n: Option<usize>,
) -> PyResult<FitResult> {
    let (report, paper) = granfit::estimate::studies::results::decode_report(record)
        .map_err(|e| error(format!("cannot read a pickled FitResult: {e}")))?;
    Ok(FitResult::new(report, path, paper, pooled_n))
}

#[pymethods]
impl FitResult {
    /// Pickling (``pickle``, ``concurrent.futures``, Dask): the whole report in its lossless
    /// binary form, read back exactly.
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(
        Bound<'py, PyAny>,
        (
            Bound<'py, pyo3::types::PyBytes>,
            Option<PathBuf>,
            Option<usize>,
        ),
    )> {
        let record =
            granfit::estimate::studies::results::encode_report(&self.report, self.paper.as_ref())
                .map_err(error)?;
        let from_state = py
            .import("granfit._granfit")?
            .getattr("_fit_result_from_state")?;
        let bytes = pyo3::types::PyBytes::new(py, &record);
        Ok((from_state, (bytes, self.path.clone(), self.pooled_n)))
    }

    /// A law parameter's estimate (``alpha``, ``gamma``, ``tau_us``) or its standard deviation
    /// (``alpha_std``, …): None if the fit has none.
    fn __getattr__(&self, name: &str) -> PyResult<Option<f64>> {
        match self.law_values.iter().find(|(n, _)| n == name) {
            Some((_, v)) => Ok(v.and_then(finite)),
            None => Err(PyAttributeError::new_err(format!(
                "'granfit.FitResult' object has no attribute '{name}'"
            ))),
        }
    }
    fn __dir__(slf: &Bound<'_, Self>) -> PyResult<Vec<String>> {
        let mut names = object_dir(slf.as_any())?;
        names.extend(slf.get().law_values.iter().map(|(n, _)| n.clone()));
        names.sort();
        Ok(names)
    }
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
    /// writes them: ``{name: value, name_std: sd or None}`` for each of the law's parameters.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (p, e) in &self.report.law_estimates {
            d.set_item(p.name(), finite(e.value))?;
            d.set_item(p.std_key(), finite_opt(e.std))?;
        }
        Ok(d)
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
            .map(|(p, e)| format!("{p} = {:.4} ± {}", e.value, sd(e.std)))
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
        // A folder or a campaign names many experiments.
        Input::Path(p) if p.is_dir() || granfit::io::is_campaign(&p) => {
            Ok((vec![Input::Path(p)], false))
        }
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

/// One experiment's fit, and the paper's protocol when asked for (each per-sensor fit started
/// from the joint fit, its trigger offset too).
fn fit_one(
    exp: &granfit::io::Experiment,
    settings: &FitSettings,
    paper: bool,
) -> Result<(FitReport, Option<PaperProtocol>), String> {
    let label = |e: &dyn std::fmt::Display| format!("{}: {e}", exp.manifest_path.display());
    let report = fit_experiment(exp, settings).map_err(|e| label(&e))?;
    let protocol = if paper {
        let mut s = settings.clone();
        s.start.trigger_us = settings
            .parameters
            .fit_trigger
            .then(|| report.trigger_values_us());
        Some(fit_paper_protocol(exp, &s, Some(report.params())).map_err(|e| label(&e))?)
    } else {
        None
    };
    Ok((report, protocol))
}

/// Fits one experiment, or many in parallel, with the options of ``granfit fit``.
///
/// One experiment gives one ``FitResult``; a folder, a campaign or a list gives a list of them, fitted in
/// parallel by the library's thread pool. The GIL is released while fitting, so Python threads
/// can fit side by side. ``pooled=True`` fits one (α, γ) shared by all the experiments given
/// (one material; started from their joint fits) and returns that one ``FitResult`` (its
/// ``to_dict()`` is the CLI's ``pooled`` object); ``protocol="paper"`` adds the paper's
/// per-sensor protocol (``result.paper``). Both need a law with α and γ.
///
/// Raises GranfitError for a file that does not load (the message names the file, line and
/// key), a bad option value or a failed fit; TypeError for an argument of the wrong type or an
/// unknown keyword.
#[pyfunction]
#[pyo3(signature = (target, **options))]
pub fn fit(
    py: Python<'_>,
    target: &Bound<'_, PyAny>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyObject> {
    let mut c = FitCommand::default();
    let call = fit_command().apply(&mut c, &[], options, &[])?;
    let raise = raises(&call)?;
    c.check().map_err(option_error)?;
    let settings = c.fit.settings().map_err(option_error)?;
    let (inputs, single) = inputs(target)?;
    let paper = c.protocol == Protocol::Paper;
    if c.pooled {
        let (report, n) = run_released(py, move || {
            let exps = load_inputs(inputs)
                .into_iter()
                .map(|(_, r)| r.map_err(|e| e.to_string()))
                .collect::<Result<Vec<_>, String>>()?;
            if let Some(e) = exps
                .iter()
                .find(|e| e.chain.material != exps[0].chain.material)
            {
                return Err(format!(
                    "pooled: {} is {} but {} is {} (pool one material at a time; granfit.table \
                     pools per material)",
                    e.name, e.chain.material.name, exps[0].name, exps[0].chain.material.name
                ));
            }
            let joint = exps
                .par_iter()
                .map(|e| fit_one(e, &settings, false).map(|r| r.0))
                .collect::<Result<Vec<_>, String>>()?;
            let refs: Vec<&granfit::io::Experiment> = exps.iter().map(|e| &**e).collect();
            let jrefs: Vec<&FitReport> = joint.iter().collect();
            fit_pooled(&refs, &settings, &jrefs)
                .map(|r| (r, refs.len()))
                .map_err(|e| format!("pooled fit: {e}"))
        })?;
        return Ok(Py::new(py, FitResult::new(report, None, None, Some(n)))?.into_any());
    }
    let results = run_released(py, move || {
        let fit = |(path, r): (PathBuf, Result<Arc<granfit::io::Experiment>, LoadError>)| {
            let exp = r.map_err(|e| e.to_string())?;
            let (report, paper) = fit_one(&exp, &settings, paper)?;
            Ok::<_, String>(FitResult::new(report, Some(path), paper, None))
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
            Err(e) if !raise => list.append(error(e).value(py))?,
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
/// Per material: m, E, ν, α ± sd and γ ± sd over the experiments' joint fits, n, and a pooled
/// fit with (α, γ) shared by all of them. ``csv`` also writes the table's CSV (the command
/// line writes one by default; Python only when asked). The other keywords are the fit
/// options of ``granfit.fit``; the table pools (α, γ) fits, so ``law`` must be a law with α
/// and γ. With ``errors="return"`` the files that do not load or fit are listed in
/// ``Table.errors``.
///
/// Returns a ``granfit.Table`` (``rows``, ``text``, ``results``, ``to_dict()``).
#[pyfunction]
#[pyo3(signature = (target, **options))]
pub fn table(
    py: Python<'_>,
    target: &Bound<'_, PyAny>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Table> {
    let mut c = TableCommand::default();
    let call = table_command().apply(&mut c, &[], options, &[])?;
    let raise = raises(&call)?;
    c.check().map_err(option_error)?;
    let settings = c.fit.settings().map_err(option_error)?;
    let (inputs, _) = inputs(target)?;
    let batch = BatchOptions {
        paper: c.paper,
        pooled: !c.no_pooled,
    };
    let csv = c.csv.clone();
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
        let result = fit_loaded(batch_input, &settings, &batch, &|_| {});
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
            let mut bytes = Vec::new();
            write_table_csv(&rows, &mut bytes).map_err(|e| cannot(&e))?;
            granfit::io::files::write_atomic(c, bytes).map_err(|e| cannot(&e))?;
        }
        drop(rows);
        let fitted: Vec<FitResult> = result
            .entries
            .into_iter()
            .filter_map(|e| {
                let path = e.path;
                e.result
                    .ok()
                    .map(|f| FitResult::new(f.report, Some(path), f.paper, None))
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
        csv: c.csv,
    })
}
