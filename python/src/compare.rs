//! `granfit.compare` and `granfit.profile`: which dissipation law explains a recording and the
//! profile likelihoods of a law's parameters, each returned as the command line's JSON document
//! (a dict). The keywords are the options of `granfit compare` and `granfit profile`
//! (`CompareOptions::options`, `ProfileOptions::options`): the fit options and their own.

use crate::fit::{inputs, load_inputs, Input, TARGET};
use crate::options::{as_keywords, option_error, Command, EXECUTOR};
use crate::{error, json_loads, run_released};
use granfit::chain::law::Law;
use granfit::estimate::studies::compare::{compare_experiment, summarize};
use granfit::estimate::studies::profile as profile_of;
use granfit::estimate::studies::results::{decode_comparison, encode_comparison};
use granfit::io::Experiment;
use granfit::options::compare::CompareOptions;
use granfit::options::profile::ProfileOptions;
use granfit::options::CommandOptions;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use rayon::prelude::*;
use std::sync::Arc;

/// `granfit.compare` over the options of `granfit compare`.
pub(crate) fn compare_command() -> Command<CompareOptions> {
    Command {
        name: "compare",
        table: CompareOptions::options(),
        params: &[TARGET, EXECUTOR],
        positional: vec![],
    }
}

/// `granfit.profile` over the options of `granfit profile`.
pub(crate) fn profile_command() -> Command<ProfileOptions> {
    Command {
        name: "profile",
        table: ProfileOptions::options(),
        params: &[TARGET, EXECUTOR],
        positional: vec![],
    }
}

/// Fits every dissipation law of ``laws`` to every experiment and ranks them, as ``granfit
/// compare --json``: per experiment each law's parameters ± sd, cost, AIC, BIC (with the
/// effective number of observations n_eff of autocorrelated residuals) and Akaike weight, the
/// best law by BIC; over the batch the summed criteria and the best law. Every experiment needs
/// recordings. The fit options are those of ``granfit.fit``, the same for every law (its
/// ``law`` is not one: each law of ``laws`` is fitted).
///
/// Returns the document as a dict: ``{"experiments": [{"name", "best", "samples", "n_eff",
/// "rho", "laws": [{"law", "params": {"alpha": …, "alpha_std": …, …}, "cost", "aic", "bic",
/// "delta_bic", "akaike_weight", "k", "converged"}, …]}, …], "summary": {"best",
/// "experiments", "laws": [...]}}``. A law whose fit fails has null criteria and an
/// ``"error"``. Raises GranfitError for a file that does not load, an experiment without
/// recordings, an unknown law or a bad option; TypeError for a wrong argument type. The laws
/// (and the experiments) are fitted in parallel; the GIL is released.
#[pyfunction]
#[pyo3(signature = (target, **options))]
pub fn compare<'py>(
    py: Python<'py>,
    target: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let settings = compare_settings(options)?;
    let (inputs, _) = inputs(target)?;
    let json = run_released(py, move || {
        let experiments = loaded_with_traces(inputs)?;
        let compared = experiments
            .par_iter()
            .map(|e| compare_experiment(e, &settings))
            .collect();
        let comparison = summarize(compared, &settings.laws);
        serde_json::to_string(&comparison).map_err(|e| format!("cannot write JSON: {e}"))
    })?;
    json_loads(py, &json)
}

/// The settings of `compare`'s keywords.
fn compare_settings(
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<granfit::estimate::studies::compare::CompareSettings> {
    let mut c = CompareOptions::default();
    compare_command().apply(&mut c, &[], options, &[])?;
    c.settings().map_err(|e| {
        if c.fit.law != Law::default() {
            // The fit's law is a keyword of granfit.fit, not of compare.
            error(as_keywords(&e))
        } else {
            option_error(e)
        }
    })
}

/// The experiments of `inputs`, each with recordings.
fn loaded_with_traces(inputs: Vec<Input>) -> Result<Vec<Arc<Experiment>>, String> {
    let mut experiments = Vec::new();
    for (path, r) in load_inputs(inputs) {
        let e = r.map_err(|e| e.to_string())?;
        if e.traces.is_none() {
            return Err(format!(
                "{}: no recordings to compare (expected `traces`)",
                path.display()
            ));
        }
        experiments.push(e);
    }
    Ok(experiments)
}

/// One experiment's comparison (``executor=``'s task of ``compare``), in its lossless binary
/// form for ``_compare_combine``.
#[pyfunction]
#[pyo3(signature = (target, **options))]
pub fn _compare_one<'py>(
    py: Python<'py>,
    target: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyBytes>> {
    let settings = compare_settings(options)?;
    let (inputs, _) = inputs(target)?;
    let bytes = run_released(py, move || {
        let experiments = loaded_with_traces(inputs)?;
        match experiments.as_slice() {
            [e] => encode_comparison(&compare_experiment(e, &settings)),
            _ => Err("_compare_one: expected one experiment".to_string()),
        }
    })?;
    Ok(PyBytes::new(py, &bytes))
}

/// ``compare``'s document of comparisons ``_compare_one`` made, in their order: what
/// ``compare`` of all of them at once returns.
#[pyfunction]
#[pyo3(signature = (records, **options))]
pub fn _compare_combine<'py>(
    py: Python<'py>,
    records: Vec<Vec<u8>>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let settings = compare_settings(options)?;
    let compared = records
        .iter()
        .map(|r| decode_comparison(r))
        .collect::<Result<Vec<_>, _>>()
        .map_err(error)?;
    let comparison = summarize(compared, &settings.laws);
    let json = serde_json::to_string(&comparison).map_err(|e| error(e.to_string()))?;
    json_loads(py, &json)
}

/// Profile likelihoods of one experiment's law parameters, as ``granfit profile --json``: for
/// each parameter the objective over a grid around the estimate, re-fitting every other
/// parameter (nuisances included) at each point; the 95 % interval where the profile crosses
/// its threshold (calibrated to the sandwich scale of the reported sd) beside the Wald
/// interval from the sd. ``target`` is one experiment (a ``granfit.Experiment`` or a manifest
/// path) with recordings; the other keywords are the fit options of ``granfit.fit``.
///
/// Returns the document as a dict: ``{"name", "law", "converged", "parameters": [{"name",
/// "estimate", "std", "interval_95": [lo, hi], "wald_95": [lo, hi], "threshold",
/// "hessian_std", "cost_at_estimate", "profile": [[value, cost], …], "notes"}, …]}`` (an
/// interval side is None where the profile reached a bound before its threshold). Raises
/// GranfitError for a file that does not load, an unknown or foreign parameter name (with a
/// "did you mean"), a bad option or a failed fit; TypeError for a wrong argument type. The
/// two sides of every profile are walked in parallel; the GIL is released.
#[pyfunction]
#[pyo3(signature = (target, **options))]
pub fn profile<'py>(
    py: Python<'py>,
    target: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut c = ProfileOptions::default();
    profile_command().apply(&mut c, &[], options, &[])?;
    let (settings, grid) = c.settings().map_err(option_error)?;
    let input = match inputs(target)? {
        (mut v, true) if v.len() == 1 => v.remove(0),
        _ => {
            return Err(PyTypeError::new_err(
                "profile: expected one granfit.Experiment or manifest path (not a folder, a \
                 campaign or a list; one shot of a campaign is \"campaign.toml#NAME\")",
            ))
        }
    };
    let path = match &input {
        Input::Loaded(e) => e.manifest_path.clone(),
        Input::Path(p) => p.clone(),
    };
    let json = run_released(py, move || {
        let (_, exp) = load_inputs(vec![input])
            .into_iter()
            .next()
            .ok_or("no experiment")?;
        let exp = exp.map_err(|e| e.to_string())?;
        let report =
            profile_of(&exp, &settings, &grid).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(report.document().to_string())
    })?;
    json_loads(py, &json)
}
