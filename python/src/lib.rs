//! `granfit` for Python: a thin layer over the Rust library (PyO3 + numpy).
//!
//! Every entry point releases the GIL while the library works (`Python::allow_threads`), so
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
mod experiment;
mod fit;
mod law;
mod options;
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
    m.add_function(wrap_pyfunction!(compare::profile, m)?)?;
    m.add_function(wrap_pyfunction!(synth::synth, m)?)?;
    m.add_function(wrap_pyfunction!(scan::scan, m)?)?;
    m.add_function(wrap_pyfunction!(scan::plot, m)?)?;
    Ok(())
}
