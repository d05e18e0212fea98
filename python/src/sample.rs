//! `granfit.sample`: the posterior of the law's parameters and the nuisances of one experiment
//! (or, with `pooled=True`, of several), sampled with NUTS; the keywords are the options of
//! `granfit sample` (`SampleOptions::options`).

use crate::fit::{inputs, load_inputs};
use crate::options::{option_error, Command, Param};
use crate::{json_loads, run_released};
use granfit::estimate::posterior::{sample_experiments, SampleReport};
use granfit::options::sample::SampleOptions;
use granfit::options::CommandOptions;
use numpy::{IntoPyArray, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;

/// The experiments of `sample`.
const TARGET: Param = Param {
    name: "target",
    positional: true,
    default: None,
    ty: "Experiment, path or list",
    help: "A granfit.Experiment or a manifest path (str or os.PathLike); several (a list, a \
           folder, a campaign) with pooled=True.",
};

/// `granfit.sample` over the options of `granfit sample`.
pub(crate) fn sample_command() -> Command<SampleOptions> {
    Command {
        name: "sample",
        table: SampleOptions::options(),
        params: &[TARGET],
        positional: vec![],
    }
}

/// A `chains × draws` array of `value(chain, draw)`.
fn grid<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    r: &SampleReport,
    value: impl Fn(usize, usize) -> T,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    let (c, d) = (r.chains.len(), r.settings.draws);
    let flat: Vec<T> = (0..c)
        .flat_map(|i| (0..d).map(move |j| (i, j)))
        .map(|(i, j)| value(i, j))
        .collect();
    flat.into_pyarray(py)
        .reshape([c, d])
        .map_err(|e| crate::error(e.to_string()))
}

/// Samples the posterior of the law's parameters and every fitted nuisance of ``target`` (one
/// experiment, or several sharing the law's parameters with ``pooled=True``): the ``granfit
/// sample --json`` document (``parameters`` with mean, sd, q05, q50, q95, rhat, ess_bulk,
/// ess_tail, laplace_mean, laplace_std, fit_estimate, fit_std; ``divergences``, ``chains``,
/// ``draws``, ``warnings``, ``seconds``) with ``posterior`` (per parameter a numpy array of
/// shape (chains, draws)) and ``sample_stats`` (``diverging``, ``energy``, ``tree_depth``,
/// same shape): ``arviz.from_dict(posterior=r["posterior"], sample_stats=r["sample_stats"])``
/// makes an InferenceData. Raises GranfitError for a file that does not load, a bad option or
/// prior, or a fit or chain that fails; TypeError for a wrong argument type. The GIL is
/// released.
#[pyfunction]
#[pyo3(signature = (target, **options))]
pub fn sample<'py>(
    py: Python<'py>,
    target: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut c = SampleOptions::default();
    sample_command().apply(&mut c, &[], options, &[])?;
    let (fit, settings) = c.settings().map_err(option_error)?;
    let (inputs, _) = inputs(target)?;
    let pooled = c.pooled;
    let report = run_released(py, move || {
        let loaded = load_inputs(inputs);
        let mut exps = Vec::with_capacity(loaded.len());
        for (path, e) in loaded {
            exps.push(e.map_err(|e| format!("{}: {e}", path.display()))?);
        }
        if exps.len() != 1 && !pooled {
            return Err(format!(
                "sample: {} experiments given: one, or several with pooled=True",
                exps.len()
            ));
        }
        let refs: Vec<&granfit::io::Experiment> = exps.iter().map(Arc::as_ref).collect();
        sample_experiments(&refs, &fit, &settings, &|_| ()).map_err(|e| e.to_string())
    })?;
    let doc = json_loads(py, &report.document().to_string())?;
    let posterior = PyDict::new(py);
    for (i, p) in report.parameters.iter().enumerate() {
        posterior.set_item(&p.name, grid(py, &report, |c, d| report.chains[c].draws[d][i])?)?;
    }
    let stats = PyDict::new(py);
    stats.set_item("diverging", grid(py, &report, |c, d| report.chains[c].diverging[d])?)?;
    stats.set_item("energy", grid(py, &report, |c, d| report.chains[c].energy[d])?)?;
    stats.set_item(
        "tree_depth",
        grid(py, &report, |c, d| report.chains[c].depth[d] as i64)?,
    )?;
    doc.set_item("posterior", posterior)?;
    doc.set_item("sample_stats", stats)?;
    Ok(doc)
}
