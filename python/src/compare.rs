//! `granfit.compare` and `granfit.profile`: which dissipation law explains a recording
//! (`granfit compare --json`, `granfit::estimate::compare`; `docs/model.md`, "Comparing laws")
//! and the profile likelihoods of a law's parameters (`granfit profile --json`,
//! `granfit::estimate::profile`), both returned as the CLI's JSON document (a dict). Every fit
//! option of `granfit.fit` applies (`crate::options`).

use crate::fit::{inputs, load_inputs, Input};
use crate::options::{call_options, check_kwargs, get_names, FIT_OPTIONS};
use crate::{error, json_loads, run_released};
use granfit::chain::law::Law;
use granfit::estimate::compare::{compare_experiment, summarize, CompareSettings};
use granfit::estimate::profile::{profile as profile_of, ProfileSettings};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

/// The laws of `laws=`: a comma-separated str or a sequence of names (None: all four).
fn get_laws(v: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Law>> {
    let Some(v) = v.filter(|v| !v.is_none()) else {
        return Ok(Law::ALL.to_vec());
    };
    let names = get_names("laws", v)?;
    if names.is_empty() {
        return Err(error(
            "laws: empty list (expected at least one law, or None for all four)",
        ));
    }
    names
        .iter()
        .map(|n| crate::law::law_of_name("laws", n).map_err(error))
        .collect()
}

/// Fits every dissipation law to every experiment and ranks them, as ``granfit compare
/// --json``: per experiment each law's parameters ± sd, cost, AIC, BIC (with the effective
/// number of observations n_eff of autocorrelated residuals) and Akaike weight, the best law
/// by BIC; over the batch the summed criteria and the best law.
///
/// Arguments:
///     target: a ``granfit.Experiment``, a manifest path, a folder (every ``*.toml`` in it) or
///         a list of them; each needs recordings.
///     laws: the laws to compare, a sequence of names or a comma-separated str (default None:
///         ``laplacian, contact, dashpot, kuwabara-kono``).
///     every other keyword: a fit option of ``granfit.fit`` (the same for every law; its
///         ``law`` is not one: each law of ``laws`` is fitted).
///
/// Returns the document as a dict: ``{"experiments": [{"name", "best", "samples", "n_eff",
/// "rho", "laws": [{"law", "params": {"alpha": …, "alpha_std": …, …}, "cost", "aic", "bic",
/// "delta_bic", "akaike_weight", "k", "converged"}, …]}, …], "summary": {"best",
/// "experiments", "laws": [...]}}``. A law whose fit fails has null criteria and an
/// ``"error"``. Raises GranfitError for a file that does not load, an experiment without
/// recordings, an unknown law or a bad option; TypeError for a wrong argument type. The laws
/// (and the experiments) are fitted in parallel; the GIL is released.
#[pyfunction]
#[pyo3(signature = (target, *, laws = None, **options))]
#[pyo3(
    text_signature = "(target, *, laws=None, sensors=None, solver='gn', alpha0=None, gamma0=None, bounds=None, tau_bounds_us=None, window_us=None, weights=None, rtol=None, final_rtol=None, max_iterations=None, covariance='hac', baseline='pre-pulse', fit_trigger=False, trigger_bound_us=None, fix=None, free=None, numerical_budget='auto')"
)]
pub fn compare<'py>(
    py: Python<'py>,
    target: &Bound<'py, PyAny>,
    laws: Option<&Bound<'py, PyAny>>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let laws = get_laws(laws)?;
    let opts = call_options(&check_kwargs(options, &FIT_OPTIONS, "compare")?)?;
    if opts.settings.law != Law::Laplacian {
        return Err(error(
            "compare fits every law of laws=; law= is for granfit.fit",
        ));
    }
    let settings = CompareSettings {
        laws,
        fit: opts.settings,
    };
    settings.validate().map_err(|e| error(e.to_string()))?;
    let (inputs, _) = inputs(target)?;
    let json = run_released(py, move || {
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
        let compared = experiments
            .par_iter()
            .map(|e| compare_experiment(e, &settings))
            .collect();
        let comparison = summarize(compared, &settings.laws);
        serde_json::to_string(&comparison).map_err(|e| format!("cannot write JSON: {e}"))
    })?;
    json_loads(py, &json)
}

/// Profile likelihoods of one experiment's law parameters, as ``granfit profile --json``:
/// for each parameter the objective over a grid around the estimate, re-fitting every other
/// parameter (nuisances included) at each point; the 95 % interval where the profile crosses
/// its threshold (calibrated to the sandwich scale of the reported sd) beside the Wald
/// interval from the sd.
///
/// Arguments:
///     target: a ``granfit.Experiment`` or a manifest path, with recordings.
///     params: the parameters to profile, a sequence of names or a comma-separated str:
///         ``alpha``, ``gamma``, ``tau_us`` (default None: every parameter of the law).
///     points: grid points on each side of the estimate (default 10: 21 in all, more where
///         the profile has not crossed its threshold at the grid's end).
///     width_sd: half-width of the grid in standard deviations of the estimate (default 4.0).
///     law: the dissipation law fitted (default ``"laplacian"``; see ``granfit.fit``).
///     every other keyword: a fit option of ``granfit.fit``.
///
/// Returns the document as a dict: ``{"name", "law", "converged", "parameters": [{"name",
/// "estimate", "std", "interval_95": [lo, hi], "wald_95": [lo, hi], "threshold",
/// "hessian_std", "cost_at_estimate", "profile": [[value, cost], …], "notes"}, …]}`` (an
/// interval side is None where the profile reached a bound before its threshold). Raises
/// GranfitError for a file that does not load, an unknown or foreign parameter name (with a
/// "did you mean"), a bad option or a failed fit; TypeError for a wrong argument type. The
/// two sides of every profile are walked in parallel; the GIL is released.
#[pyfunction]
#[pyo3(signature = (target, *, params = None, points = 10, width_sd = 4.0, **options))]
#[pyo3(
    text_signature = "(target, *, params=None, points=10, width_sd=4.0, law='laplacian', sensors=None, tau0_us=None, tau_bounds_us=None, solver='gn', alpha0=None, gamma0=None, bounds=None, window_us=None, weights=None, rtol=None, final_rtol=None, max_iterations=None, covariance='hac', baseline='pre-pulse', fit_trigger=False, trigger_bound_us=None, fix=None, free=None, numerical_budget='auto')"
)]
pub fn profile<'py>(
    py: Python<'py>,
    target: &Bound<'py, PyAny>,
    params: Option<&Bound<'py, PyAny>>,
    points: usize,
    width_sd: f64,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let names = params
        .filter(|p| !p.is_none())
        .map(|p| get_names("params", p))
        .transpose()?;
    let opts = call_options(&check_kwargs(options, &FIT_OPTIONS, "profile")?)?;
    let settings = opts.settings;
    let grid = ProfileSettings {
        params: names,
        width_sd,
        points_per_side: points,
        ..ProfileSettings::default()
    };
    let bad = |e: granfit::estimate::FitError| error(format!("params/points/width_sd: {e}"));
    grid.validate().map_err(bad)?;
    grid.resolve(settings.law, &[]).map_err(bad)?;
    let input = match inputs(target)? {
        (mut v, true) if v.len() == 1 => v.remove(0),
        _ => return Err(pyo3::exceptions::PyTypeError::new_err(
            "profile: expected one granfit.Experiment or manifest path (not a folder or a list)",
        )),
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
