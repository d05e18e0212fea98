//! `granfit` for Python: a thin layer over the Rust library (PyO3 + numpy).
//!
//! Each function's keywords are the options of its command in the library's tables
//! (`granfit::options`), read by [`options`]; `_options(command)` describes them, and the
//! `granfit` package builds each function's signature and docstring from it. Every entry point
//! releases the GIL while the library works (`Python::allow_threads`), so
//! Python threads run simulations and fits side by side; a list of experiments is fitted in
//! parallel by the library's rayon pool. Every library error becomes a `granfit.GranfitError`
//! (a `ValueError`) carrying the library's message (file, line, key); a panic never crosses
//! into Python (it becomes a `GranfitError` too); an argument of the wrong type is a
//! `TypeError`. No NaN leaves: a missing number is `None`.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};

mod compare;
mod design;
mod experiment;
mod fit;
mod options;
mod sample;
mod scan;
mod simulate;
mod synth;

create_exception!(
    granfit,
    GranfitError,
    PyValueError,
    "Every error granfit reports: a file that does not load (the message names the file and, \
     where it applies, the line, column and key), a bad value, a failed simulation or fit. A \
     subclass of ValueError; an argument of the wrong type raises TypeError instead."
);

/// A `GranfitError` with `message`.
pub(crate) fn error(message: impl Into<String>) -> PyErr {
    GranfitError::new_err(message.into())
}

/// Runs `f` without the GIL, turning a panic into a `GranfitError` and an `Err(message)` into
/// a `GranfitError` with that message.
pub(crate) fn run_released<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> Result<T, String> + Send,
{
    let outcome = py.allow_threads(|| catch_unwind(AssertUnwindSafe(f)));
    match outcome {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(message)) => Err(error(message)),
        Err(panic) => Err(error(format!(
            "internal error (a bug in granfit, please report it): {}",
            panic_message(&*panic)
        ))),
    }
}

/// The text of a panic's payload.
fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic".to_string()
    }
}

/// A finite number, or `None` (no NaN leaves the library).
pub(crate) fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// A finite optional number, or `None`.
pub(crate) fn finite_opt(x: Option<f64>) -> Option<f64> {
    x.filter(|v| v.is_finite())
}

/// `object.__dir__(o)`: the attributes Python finds on `o` by itself.
pub(crate) fn object_dir(o: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    o.py()
        .import("builtins")?
        .getattr("object")?
        .call_method1("__dir__", (o,))?
        .extract()
}

/// The parameters of the function `command` (``fit``, ``table``, ``compare``, ``profile``,
/// ``design``, ``sample``, ``simulate``, ``synth``, ``scan``, ``plot``) in signature order, each a dict (see
/// `options::describe`): the package builds the signatures and docstrings from them.
#[pyfunction]
fn _options<'py>(py: Python<'py>, command: &str) -> PyResult<Bound<'py, pyo3::types::PyList>> {
    match command {
        "fit" => options::describe(py, &fit::fit_command()),
        "table" => options::describe(py, &fit::table_command()),
        "compare" => options::describe(py, &compare::compare_command()),
        "profile" => options::describe(py, &compare::profile_command()),
        "design" => options::describe(py, &design::design_command()),
        "sample" => options::describe(py, &sample::sample_command()),
        "simulate" => options::describe(py, &simulate::simulate_command()),
        "synth" => options::describe(py, &synth::synth_command()),
        "scan" => options::describe(py, &scan::scan_command()),
        "plot" => options::describe(py, &scan::plot_command()),
        other => Err(error(format!(
            "no command {other:?} (expected fit, table, compare, profile, design, sample, \
             simulate, synth, scan or plot)"
        ))),
    }
}

/// `json.loads(text)`.
pub(crate) fn json_loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// The `granfit` extension module (imported by the `granfit` package, which re-exports it).
#[pymodule]
fn _granfit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("GranfitError", m.py().get_type::<GranfitError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<experiment::Experiment>()?;
    m.add_function(wrap_pyfunction!(experiment::_experiment_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(fit::_fit_result_from_state, m)?)?;
    m.add_class::<experiment::Scene>()?;
    m.add_class::<simulate::Simulation>()?;
    m.add_class::<fit::FitResult>()?;
    m.add_class::<fit::Table>()?;
    m.add_class::<scan::ScanResult>()?;
    m.add_function(wrap_pyfunction!(experiment::load, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::load_dir, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(fit::fit, m)?)?;
    m.add_function(wrap_pyfunction!(fit::table, m)?)?;
    m.add_function(wrap_pyfunction!(compare::compare, m)?)?;
    m.add_function(wrap_pyfunction!(compare::_compare_one, m)?)?;
    m.add_function(wrap_pyfunction!(compare::_compare_combine, m)?)?;
    m.add_function(wrap_pyfunction!(compare::profile, m)?)?;
    m.add_function(wrap_pyfunction!(design::design, m)?)?;
    m.add_function(wrap_pyfunction!(sample::sample, m)?)?;
    m.add_function(wrap_pyfunction!(synth::synth, m)?)?;
    m.add_function(wrap_pyfunction!(scan::scan, m)?)?;
    m.add_function(wrap_pyfunction!(scan::plot, m)?)?;
    m.add_function(wrap_pyfunction!(_options, m)?)?;
    Ok(())
}
