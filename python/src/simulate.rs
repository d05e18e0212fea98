//! `granfit.simulate` and `granfit.Simulation`.

use crate::experiment::{Experiment, Scene};
use crate::law::{get_law, law_params};
use crate::{error, run_released};
use granfit::chain::law::Law;
use granfit::chain::simulate::{Request, SimSettings, SimStats, Simulator};
use granfit::io::Traces;
use nalgebra::DMatrix;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use std::time::Instant;

/// The result of ``granfit.simulate``: sensor forces at the requested times, and their
/// derivatives when asked for. Arrays are times × sensors (columns in the order of
/// ``sensors``); forces in N, ∂F/∂α in N, ∂F/∂γ in N per unit γ, ∂F/∂v in N per m/s.
#[pyclass(frozen, module = "granfit")]
pub struct Simulation {
    /// Sample times (µs), 1-D.
    #[pyo3(get)]
    time_us: Py<PyArray1<f64>>,
    /// The sensor bead of each column (int array).
    #[pyo3(get)]
    sensors: Py<PyArray1<i64>>,
    /// Force (N), times × sensors.
    #[pyo3(get)]
    force: Py<PyArray2<f64>>,
    law: Law,
    /// ∂F/∂θ for each of the law's parameters: ``{name: array}`` in the order of the law's
    /// parameters (``alpha``, ``gamma``, ``tau_us``; ∂F/∂τ in N per µs), times × sensors; None
    /// unless ``sensitivities=True``.
    #[pyo3(get)]
    dforce_dtheta: Option<Py<PyDict>>,
    /// ∂F/∂α (N), times × sensors; None unless ``sensitivities=True`` and the law has α
    /// (laplacian, contact).
    #[pyo3(get)]
    dforce_dalpha: Option<Py<PyArray2<f64>>>,
    /// ∂F/∂γ (N per unit γ), times × sensors; None unless ``sensitivities=True`` and the law
    /// has γ (laplacian, contact, dashpot).
    #[pyo3(get)]
    dforce_dgamma: Option<Py<PyArray2<f64>>>,
    /// ∂F/∂v_imp (N per m/s), times × sensors; None unless ``velocity_sensitivity=True``.
    #[pyo3(get)]
    dforce_dvelocity: Option<Py<PyArray2<f64>>>,
    /// The parameters simulated: ``{law, <the law's parameters>, impact_velocity_m_s, rc_us,
    /// rtol}`` (e.g. ``alpha`` and ``gamma`` for the paper's law, ``tau_us`` for
    /// Kuwabara–Kono).
    #[pyo3(get)]
    params: Py<PyDict>,
    /// Integrator counters and the library's own wall time: ``{accepted, rejected, vetoed,
    /// rhs_evals, bead_evals, window_changes, seconds}``.
    #[pyo3(get)]
    stats: Py<PyDict>,
}

#[pymethods]
impl Simulation {
    /// The dissipation law simulated (``"laplacian"``, ``"contact"``, ``"dashpot"`` or
    /// ``"kuwabara-kono"``).
    #[getter]
    fn law(&self) -> &'static str {
        self.law.name()
    }
    fn __repr__(&self, py: Python<'_>) -> String {
        let f = self.force.bind(py);
        let (n, m) = (f.shape()[0], f.shape()[1]);
        format!(
            "<granfit.Simulation ({}): {n} times × {m} sensors{}>",
            self.law.name(),
            if self.dforce_dtheta.is_some() {
                ", with sensitivities"
            } else {
                ""
            }
        )
    }
}

/// A column-major matrix as a C-ordered (times × sensors) array.
fn to_array(m: &DMatrix<f64>) -> Array2<f64> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)])
}

/// Sample times from a 1-D array-like of numbers.
pub fn times_from(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if obj.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(
            "times_us: expected a 1-D array or sequence of numbers, got a str",
        ));
    }
    let np = py.import("numpy")?;
    let arr = np.call_method1("asarray", (obj, "float64")).map_err(|e| {
        PyTypeError::new_err(format!(
            "times_us: expected a 1-D array or sequence of numbers ({e})"
        ))
    })?;
    let arr: PyReadonlyArray1<f64> = arr.extract().map_err(|_| {
        error(format!(
            "times_us: expected a 1-D array of times (got {} dimensions)",
            arr.getattr("ndim")
                .and_then(|n| n.extract::<usize>())
                .unwrap_or(0)
        ))
    })?;
    Ok(arr.as_array().to_vec())
}

/// The integrator's counters and the library's wall time, as ``Simulation.stats``.
fn stats_dict<'py>(py: Python<'py>, st: &SimStats, seconds: f64) -> PyResult<Bound<'py, PyDict>> {
    let stats = PyDict::new(py);
    stats.set_item("accepted", st.accepted)?;
    stats.set_item("rejected", st.rejected)?;
    stats.set_item("vetoed", st.vetoed)?;
    stats.set_item("rhs_evals", st.rhs_evals)?;
    stats.set_item("bead_evals", st.bead_evals)?;
    stats.set_item("window_changes", st.window_changes)?;
    stats.set_item("seconds", seconds)?;
    Ok(stats)
}

/// ∂F/∂θ by the law's parameter names (None when not computed).
fn theta_dict(py: Python<'_>, law: Law, dtheta: Vec<Array2<f64>>) -> PyResult<Option<Py<PyDict>>> {
    if dtheta.is_empty() {
        return Ok(None);
    }
    let d = PyDict::new(py);
    for (name, a) in law.param_names().iter().zip(dtheta) {
        d.set_item(*name, a.into_pyarray(py))?;
    }
    Ok(Some(d.unbind()))
}

/// The sample times: ``times_us``, a grid to ``until_us``, or the recording's.
fn sample_times(
    py: Python<'_>,
    times_us: Option<&Bound<'_, PyAny>>,
    until_us: Option<f64>,
    step_us: f64,
    traces: Option<&Traces>,
    label: &str,
) -> PyResult<Vec<f64>> {
    Ok(match (times_us, until_us) {
        (Some(_), Some(_)) => return Err(error("give times_us or until_us, not both")),
        (Some(t), None) => times_from(py, t)?,
        (None, Some(until)) => {
            if !(step_us.is_finite() && step_us > 0.0) {
                return Err(error(format!(
                    "step_us = {step_us} (expected a finite interval > 0 µs)"
                )));
            }
            if !(until.is_finite() && until > 0.0) {
                return Err(error(format!(
                    "until_us = {until} (expected a finite time > 0 µs)"
                )));
            }
            Request::grid(vec![], until, step_us, false).times_us
        }
        (None, None) => match traces {
            Some(t) => t.time_us.clone(),
            None => {
                return Err(error(format!(
                    "{label}no recording to take the times from; give times_us= or until_us="
                )))
            }
        },
    })
}

/// Simulates a chain with a dissipation law: an experiment at its recording's times and
/// sensors, or a scene at the given ones.
///
/// Arguments:
///     target: a ``granfit.Experiment`` (default times and sensors: its recording's) or a
///         ``granfit.Scene`` (give ``sensors`` and ``times_us``, or ``until_us``). A crystal's
///         pattern, striker, wall and static load are simulated as its manifest states them.
///     alpha: dissipation exponent α > 0 (laws laplacian and contact; default None).
///     gamma: dissipation prefactor γ (mm/ms² per (mm/ms)^α); γ < 0 dissipates (laws
///         laplacian, contact and dashpot; default None).
///     law: the dissipation law, ``"laplacian"`` (default, the paper's Eq. 1: alpha, gamma),
///         ``"contact"`` (alpha, gamma), ``"dashpot"`` (α = 1: gamma) or ``"kuwabara-kono"``
///         (tau_us). Each of the law's parameters must be given, and no other (as the CLI's
///         ``--law``).
///     tau_us: Kuwabara–Kono's viscous time τ ≥ 0 in µs (law kuwabara-kono; default None).
///     sensitivities: also compute ∂F/∂θ for each of the law's parameters
///         (``dforce_dtheta``; ``dforce_dalpha``/``dforce_dgamma`` for the laws with them)
///         (default False).
///     sensors: sensor beads 1..N (default: the experiment's recorded sensors).
///     times_us: sample times in µs, strictly increasing (default: the experiment's).
///     rtol: integrator relative tolerance (default 3e-9, as ``granfit simulate``).
///     velocity: impact velocity in m/s (default: the experiment's or scene's).
///     rc_us: read the sensors through a first-order RC high-pass of this time constant (µs),
///         from t = 0; the sensitivities are filtered alike (default: ideal sensors).
///     velocity_sensitivity: also compute ∂F/∂v_imp (implies ``sensitivities``; default
///         False).
///     until_us, step_us: instead of ``times_us``, sample every ``step_us`` (default 0.2) µs
///         from 0 to ``until_us``.
///
/// Returns a ``granfit.Simulation`` (numpy arrays, times × sensors). The sensors read the
/// elastic Hertz force of every law. Raises GranfitError for an unknown law, a missing or
/// foreign law parameter, bad values (α ≤ 0, a sensor outside the chain, unsorted times…) or a
/// failed integration (the message says at what time and near which bead); TypeError for a
/// wrong argument type. The GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (target, alpha = None, gamma = None, *, law = None, tau_us = None, sensitivities = false, sensors = None, times_us = None, rtol = None, velocity = None, rc_us = None, velocity_sensitivity = false, until_us = None, step_us = 0.2))]
#[pyo3(
    text_signature = "(target, alpha=None, gamma=None, *, law='laplacian', tau_us=None, sensitivities=False, sensors=None, times_us=None, rtol=None, velocity=None, rc_us=None, velocity_sensitivity=False, until_us=None, step_us=0.2)"
)]
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    py: Python<'_>,
    target: &Bound<'_, PyAny>,
    alpha: Option<f64>,
    gamma: Option<f64>,
    law: Option<&Bound<'_, PyAny>>,
    tau_us: Option<f64>,
    sensitivities: bool,
    sensors: Option<Vec<usize>>,
    times_us: Option<&Bound<'_, PyAny>>,
    rtol: Option<f64>,
    velocity: Option<f64>,
    rc_us: Option<f64>,
    velocity_sensitivity: bool,
    until_us: Option<f64>,
    step_us: f64,
) -> PyResult<Simulation> {
    let law = match law {
        Some(l) => get_law("law", l)?,
        None => Law::Laplacian,
    };
    let params = law_params(law, alpha, gamma, tau_us).map_err(error)?;
    let (scene, label, exp) = if let Ok(e) = target.downcast::<Experiment>() {
        let e = e.get().inner.clone();
        (
            e.scene(),
            format!("{}: ", e.manifest_path.display()),
            Some(e),
        )
    } else if let Ok(s) = target.downcast::<Scene>() {
        (s.get().simulated(), String::new(), None)
    } else {
        return Err(PyTypeError::new_err(format!(
            "simulate: expected a granfit.Experiment or granfit.Scene, got {}",
            target.get_type().name()?
        )));
    };
    let traces = exp.as_ref().and_then(|e| e.traces.as_ref());
    let times = sample_times(py, times_us, until_us, step_us, traces, &label)?;
    let sensors = match sensors {
        Some(s) => s,
        None => match traces {
            Some(t) => t.beads.clone(),
            None => {
                return Err(error(format!(
                    "{label}no recording to take the sensors from; give sensors="
                )))
            }
        },
    };
    let settings = SimSettings {
        rtol: rtol.unwrap_or(SimSettings::default().rtol),
        ..Default::default()
    };
    let req = Request {
        sensors: sensors.clone(),
        times_us: times,
        sensitivities: sensitivities || velocity_sensitivity,
        velocity_sensitivity,
        contacts: vec![],
    };
    let (run, seconds, v) = run_released(py, move || {
        let started = Instant::now();
        if let Some(rc) = rc_us {
            if !(rc.is_finite() && rc > 0.0) {
                return Err(format!(
                    "rc_us = {rc} (expected a finite time constant > 0 µs)"
                ));
            }
        }
        let mut sim = Simulator::new(&scene, settings).map_err(|e| format!("{label}{e}"))?;
        if let Some(v) = velocity {
            sim.set_impact_velocity(v)
                .map_err(|e| format!("velocity: {e}"))?;
        }
        sim.check_request(&req).map_err(|e| format!("{label}{e}"))?;
        let run = match rc_us {
            Some(rc) => sim.run_through_rc(params, &req, rc),
            None => sim.run(params, &req),
        }
        .map_err(|e| format!("{label}{e}"))?;
        let seconds = started.elapsed().as_secs_f64();
        let out = (
            Array1::from(run.times_us.clone()),
            to_array(&run.force),
            run.dforce_dalpha.as_ref().map(to_array),
            run.dforce_dgamma.as_ref().map(to_array),
            run.dforce_dvelocity.as_ref().map(to_array),
            run.dforce_dtheta.iter().map(to_array).collect::<Vec<_>>(),
            run.stats,
        );
        Ok((out, seconds, sim.impact_velocity()))
    })?;
    let (t, f, da, dg, dv, dtheta, st) = run;
    let stats = stats_dict(py, &st, seconds)?;
    let p = PyDict::new(py);
    p.set_item("law", law.name())?;
    for (name, value) in law.param_names().iter().zip(params.theta()) {
        p.set_item(*name, value)?;
    }
    p.set_item("impact_velocity_m_s", v)?;
    p.set_item("rc_us", rc_us)?;
    p.set_item("rtol", settings.rtol)?;
    let sensors: Vec<i64> = sensors.iter().map(|&b| b as i64).collect();
    let dforce_dtheta = theta_dict(py, law, dtheta)?;
    Ok(Simulation {
        law,
        dforce_dtheta,
        time_us: t.into_pyarray(py).unbind(),
        sensors: sensors.into_pyarray(py).unbind(),
        force: f.into_pyarray(py).unbind(),
        dforce_dalpha: da.map(|a| a.into_pyarray(py).unbind()),
        dforce_dgamma: dg.map(|a| a.into_pyarray(py).unbind()),
        dforce_dvelocity: dv.map(|a| a.into_pyarray(py).unbind()),
        params: p.unbind(),
        stats: stats.unbind(),
    })
}
