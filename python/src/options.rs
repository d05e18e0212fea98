//! The options of `granfit fit` and `granfit table` as keyword arguments of `granfit.fit`,
//! `granfit.table`, `granfit.compare` and `granfit.profile`, mapped onto `FitSettings`
//! exactly as the CLI maps its flags (`src/cli/fit.rs`, `FitOptions::settings`), and the
//! argument readers the other modules share.

use crate::error;
use crate::law::get_law;
use granfit::chain::law::Law;
use granfit::estimate::batch::Protocol;
use granfit::estimate::objective::{ObjectiveSettings, Weights, WindowRule};
use granfit::estimate::settings::{NuisanceGroup, NuisanceMode};
use granfit::estimate::uncertainty::{CovarianceMethod, UncertaintySettings};
use granfit::estimate::{Bounds, FitSettings, NumericalBudget, SolverKind};
use granfit::io::did_you_mean;
use granfit::signal::baseline::BaselineRule;
use granfit::Params;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::path::PathBuf;

/// The options `granfit fit` and `granfit table` share (the CLI's flag names, `_` for `-`).
pub(crate) const FIT_OPTIONS: [&str; 21] = [
    "sensors",
    "law",
    "tau0_us",
    "tau_bounds_us",
    "solver",
    "alpha0",
    "gamma0",
    "bounds",
    "window_us",
    "weights",
    "rtol",
    "final_rtol",
    "max_iterations",
    "covariance",
    "baseline",
    "fit_trigger",
    "trigger_bound_us",
    "fix",
    "free",
    "shared_gains",
    "numerical_budget",
];

/// A TypeError for option `key` whose value is not `expected`.
pub(crate) fn type_error(key: &str, expected: &str, v: &Bound<'_, PyAny>) -> PyErr {
    let ty = v
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_default();
    PyTypeError::new_err(format!("{key}: expected {expected}, got {ty}"))
}

pub(crate) fn get_f64(key: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    if v.is_instance_of::<PyString>() {
        return Err(type_error(key, "a number", v));
    }
    v.extract::<f64>()
        .map_err(|_| type_error(key, "a number", v))
}

fn get_bool(key: &str, v: &Bound<'_, PyAny>) -> PyResult<bool> {
    v.extract::<bool>()
        .map_err(|_| type_error(key, "True or False", v))
}

pub(crate) fn get_str(key: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    v.extract::<String>()
        .map_err(|_| type_error(key, "a str", v))
}

fn get_floats(key: &str, v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if v.is_instance_of::<PyString>() {
        return Err(type_error(key, "a sequence of numbers", v));
    }
    v.extract::<Vec<f64>>()
        .map_err(|_| type_error(key, "a sequence of numbers", v))
}

/// Exactly as many numbers as `names` lists (comma separated, in parentheses), else the error
/// "`key` takes N numbers `names` (got M)".
fn get_floats_n(key: &str, v: &Bound<'_, PyAny>, names: &str) -> PyResult<Vec<f64>> {
    let b = get_floats(key, v)?;
    let n = names.split(',').count();
    if b.len() != n {
        return Err(error(format!(
            "{key} takes {n} numbers {names} (got {})",
            b.len()
        )));
    }
    Ok(b)
}

/// A list of names: a sequence of str, or one comma-separated str (as on the command line).
pub(crate) fn get_names(key: &str, v: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    if let Ok(s) = v.extract::<String>() {
        return Ok(s
            .split(',')
            .map(|x| x.trim().to_string())
            .filter(|x| !x.is_empty())
            .collect());
    }
    v.extract::<Vec<String>>()
        .map_err(|_| type_error(key, "a str or a sequence of str", v))
}

/// Sensor beads: a sequence of int, or a comma-separated str.
pub(crate) fn get_sensors(v: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
    if let Ok(s) = v.extract::<String>() {
        return s
            .split(',')
            .map(|x| {
                x.trim()
                    .parse::<usize>()
                    .map_err(|_| error(format!("sensors: '{x}' is not a bead number")))
            })
            .collect();
    }
    v.extract::<Vec<usize>>()
        .map_err(|_| type_error("sensors", "a sequence of bead numbers (int >= 1)", v))
}

/// A value of a CLI value enum, by its command-line name (case-insensitive).
pub(crate) fn get_enum<E: clap::ValueEnum>(key: &str, v: &Bound<'_, PyAny>) -> PyResult<E> {
    let s = get_str(key, v)?;
    E::from_str(&s, true).map_err(|_| {
        let names: Vec<String> = E::value_variants()
            .iter()
            .filter_map(|x| x.to_possible_value().map(|p| p.get_name().to_string()))
            .collect();
        error(format!(
            "{key} = '{s}' is not allowed (expected one of: {})",
            names.join(", ")
        ))
    })
}

/// The start the options give for `law` (`alpha0`/`gamma0`, `tau0_us`), if any: as the CLI's
/// `FitOptions::start` (a start of another law's parameters is an error).
fn law_start(
    law: Law,
    alpha0: Option<f64>,
    gamma0: Option<f64>,
    tau0: Option<f64>,
) -> PyResult<Option<Params>> {
    let kk = law == Law::KuwabaraKono;
    if tau0.is_some() && !kk {
        return Err(error(format!(
            "tau0_us is a start of law kuwabara-kono (the law is {law})"
        )));
    }
    if kk && (alpha0.is_some() || gamma0.is_some()) {
        return Err(error(
            "alpha0/gamma0 start laws with alpha and gamma; kuwabara-kono starts with tau0_us",
        ));
    }
    if matches!(law, Law::Laplacian | Law::Contact) && alpha0.is_some() != gamma0.is_some() {
        return Err(error(
            "alpha0 and gamma0 go together (give both or neither)",
        ));
    }
    if law == Law::Dashpot && alpha0.is_some() {
        return Err(error(
            "alpha0 is not a parameter of law dashpot (α = 1; it starts with gamma0)",
        ));
    }
    let theta = match (law, alpha0, gamma0, tau0) {
        (Law::Laplacian | Law::Contact, Some(a), Some(g), _) => vec![a, g],
        (Law::Dashpot, _, Some(g), _) => vec![g],
        (Law::KuwabaraKono, _, _, Some(t)) => vec![t],
        _ => return Ok(None),
    };
    Params::of_law(law, &theta)
        .map(Some)
        .map_err(|e| error(e.to_string()))
}

/// The keyword arguments of a call, checked against `allowed`: an unknown one is a TypeError
/// with a "did you mean".
pub(crate) fn check_kwargs<'py>(
    kwargs: Option<&Bound<'py, PyDict>>,
    allowed: &[&str],
    function: &str,
) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
    let mut out = Vec::new();
    if let Some(k) = kwargs {
        for (key, value) in k.iter() {
            let key: String = key.extract()?;
            if !allowed.contains(&key.as_str()) {
                let hint = did_you_mean(&key, allowed)
                    .map(|s| format!(" (did you mean '{s}'?)"))
                    .unwrap_or_default();
                return Err(PyTypeError::new_err(format!(
                    "{function}() got an unexpected keyword argument '{key}'{hint}"
                )));
            }
            if !value.is_none() {
                out.push((key, value));
            }
        }
    }
    Ok(out)
}

/// What a call of `fit` or `table` asks for besides the fit settings.
pub(crate) struct CallOptions {
    pub settings: FitSettings,
    pub protocol: Protocol,
    pub pooled: bool,
    pub raise: bool,
    pub csv: Option<PathBuf>,
    pub paper: bool,
    pub no_pooled: bool,
}

/// The fit settings the options describe, exactly as `granfit fit` builds them from its flags
/// (defaults for anything not given).
pub(crate) fn call_options(opts: &[(String, Bound<'_, PyAny>)]) -> PyResult<CallOptions> {
    let d = FitSettings::default();
    let mut s = d.clone();
    let (mut alpha0, mut gamma0, mut tau0) = (None, None, None);
    let mut tau_bounds = None;
    let (mut fix, mut free) = (Vec::new(), Vec::new());
    let (mut rtol, mut final_rtol, mut trigger_bound) = (None, None, None);
    let mut c = CallOptions {
        settings: d.clone(),
        protocol: Protocol::Joint,
        pooled: false,
        raise: true,
        csv: None,
        paper: false,
        no_pooled: false,
    };
    for (key, v) in opts {
        let key = key.as_str();
        match key {
            "sensors" => s.sensors = Some(get_sensors(v)?),
            "law" => s.law = get_law(key, v)?,
            "tau0_us" => tau0 = Some(get_f64(key, v)?),
            "tau_bounds_us" => {
                let b = get_floats_n(key, v, "(lo, hi) in µs")?;
                tau_bounds = Some((b[0], b[1]));
            }
            "solver" => s.solver = get_enum::<SolverKind>(key, v)?,
            "alpha0" => alpha0 = Some(get_f64(key, v)?),
            "gamma0" => gamma0 = Some(get_f64(key, v)?),
            "bounds" => {
                let b = get_floats_n(key, v, "(alpha_lo, alpha_hi, gamma_lo, gamma_hi)")?;
                s.bounds = Bounds {
                    alpha: (b[0], b[1]),
                    gamma: (b[2], b[3]),
                    ..Bounds::default()
                };
            }
            "window_us" => {
                s.objective = ObjectiveSettings {
                    window: WindowRule {
                        min_length_us: get_f64(key, v)?,
                        ..s.objective.window
                    },
                    ..s.objective
                }
            }
            "weights" => {
                let w = get_floats_n(key, v, "(wd, ws)")?;
                s.objective.weights = Weights {
                    peaks: w[0],
                    shapes: w[1],
                };
            }
            "rtol" => rtol = Some(get_f64(key, v)?),
            "final_rtol" => final_rtol = Some(get_f64(key, v)?),
            "max_iterations" => {
                s.max_iterations = v
                    .extract::<u64>()
                    .map_err(|_| type_error(key, "an int >= 1", v))?
            }
            "covariance" => {
                s.uncertainty = UncertaintySettings {
                    method: get_enum::<CovarianceMethod>(key, v)?,
                    ..s.uncertainty
                }
            }
            "baseline" => s.objective.baseline = get_enum::<BaselineRule>(key, v)?,
            "fit_trigger" => s.fit_trigger = get_bool(key, v)?,
            "trigger_bound_us" => trigger_bound = Some(get_f64(key, v)?),
            "fix" | "free" => {
                let groups = get_names(key, v)?
                    .iter()
                    .map(|g| {
                        <NuisanceGroup as clap::ValueEnum>::from_str(g, true).map_err(|_| {
                            error(format!(
                                "{key}: unknown nuisance group '{g}' (expected velocity, gains or rc)"
                            ))
                        })
                    })
                    .collect::<PyResult<Vec<_>>>()?;
                if key == "fix" {
                    fix = groups
                } else {
                    free = groups
                }
            }
            "shared_gains" => s.shared_gains = get_bool(key, v)?,
            "numerical_budget" => s.numerical_budget = get_enum::<NumericalBudget>(key, v)?,
            "protocol" => c.protocol = get_enum::<Protocol>(key, v)?,
            "pooled" => c.pooled = get_bool(key, v)?,
            "errors" => {
                c.raise = match get_str(key, v)?.as_str() {
                    "raise" => true,
                    "return" => false,
                    other => {
                        return Err(error(format!(
                            "errors = '{other}' is not allowed (expected 'raise' or 'return')"
                        )))
                    }
                }
            }
            "csv" => {
                c.csv = Some(
                    v.extract::<PathBuf>()
                        .map_err(|_| type_error(key, "a path", v))?,
                )
            }
            "paper" => c.paper = get_bool(key, v)?,
            "no_pooled" => c.no_pooled = get_bool(key, v)?,
            _ => unreachable!("checked by check_kwargs()"),
        }
    }
    if let Some(t) = tau_bounds {
        s.bounds.tau_us = t;
    }
    s.start = law_start(s.law, alpha0, gamma0, tau0)?;
    s.rtol = rtol.unwrap_or(d.rtol);
    s.final_rtol = final_rtol.unwrap_or(d.final_rtol.min(s.rtol));
    s.trigger_bounds_us = match trigger_bound {
        None => d.trigger_bounds_us,
        Some(_) if !s.fit_trigger => {
            return Err(error("trigger_bound_us needs fit_trigger=True"));
        }
        Some(b) if b.is_finite() && b > 0.0 => (-b, b),
        Some(b) => {
            return Err(error(format!(
                "trigger_bound_us = {b} (expected a bound > 0 µs)"
            )))
        }
    };
    if let Some(g) = fix.iter().find(|g| free.contains(g)) {
        return Err(error(format!(
            "fix and free both name {g:?} (expected each group in at most one)"
        )));
    }
    let mode = |g: NuisanceGroup| {
        if fix.contains(&g) {
            NuisanceMode::Fixed
        } else if free.contains(&g) {
            NuisanceMode::Free
        } else {
            NuisanceMode::Manifest
        }
    };
    s.velocity = mode(NuisanceGroup::Velocity);
    s.gains = mode(NuisanceGroup::Gains);
    s.rc = mode(NuisanceGroup::Rc);
    s.validate().map_err(|e| error(e.to_string()))?;
    c.settings = s;
    Ok(c)
}
