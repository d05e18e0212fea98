//! `granfit.simulate` and `granfit.Simulation`. The keywords are the options of `granfit
//! simulate` (`SimulateOptions::options`, with its Python-only `times_us`, `velocity` and
//! `velocity_sensitivity`); the default law's parameters may also be given by position.

use crate::experiment::{Experiment, Scene};
use crate::options::{option_error, Command, Param};
use crate::{object_dir, run_released};
use granfit::chain::law::{Law, LawParam};
use granfit::chain::simulate::{SimStats, Simulator};
use granfit::options::simulate::SimulateOptions;
use granfit::options::CommandOptions;
use nalgebra::DMatrix;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyAttributeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::time::Instant;

/// `granfit.simulate` over the options of `granfit simulate`; the default law's parameters
/// (α, γ of the paper's law) are also its second and third positional arguments.
pub(crate) fn simulate_command() -> Command<SimulateOptions> {
    Command {
        name: "simulate",
        table: SimulateOptions::options(),
        params: &[Param {
            name: "target",
            positional: true,
            default: None,
            ty: "Experiment or Scene",
            help: "A granfit.Experiment (default times and sensors: its recording's) or a \
                   granfit.Scene (give sensors and times_us, or until_us). A crystal's pattern, \
                   striker, wall and static load are simulated as its manifest states them.",
        }],
        positional: Law::default().params().iter().map(|p| p.name()).collect(),
    }
}

/// The result of ``granfit.simulate``: sensor forces at the requested times, and their
/// derivatives when asked for. Arrays are times × sensors (columns in the order of
/// ``sensors``); forces in N, ∂F/∂v in N per m/s. ``dforce_d<name>`` is ∂F/∂θ of each law
/// parameter (``dforce_dalpha`` in N, ``dforce_dgamma`` in N per unit γ, ``dforce_dtau_us``
/// in N per µs): None unless ``sensitivities=True`` and the law has it.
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
    /// parameters, times × sensors; None unless ``sensitivities=True``.
    #[pyo3(get)]
    dforce_dtheta: Option<Py<PyDict>>,
    /// ∂F/∂v_imp (N per m/s), times × sensors; None unless ``velocity_sensitivity=True``.
    #[pyo3(get)]
    dforce_dvelocity: Option<Py<PyArray2<f64>>>,
    /// The parameters simulated: ``{law, <the law's parameters>, impact_velocity_m_s, rc_us,
    /// rtol}``.
    #[pyo3(get)]
    params: Py<PyDict>,
    /// Integrator counters and the library's own wall time: ``{accepted, rejected, vetoed,
    /// rhs_evals, bead_evals, window_changes, seconds}``.
    #[pyo3(get)]
    stats: Py<PyDict>,
}

/// The attribute of ∂F/∂θ for law parameter `p`.
fn sensitivity_name(p: LawParam) -> String {
    format!("dforce_d{}", p.name())
}

#[pymethods]
impl Simulation {
    /// ``dforce_d<name>``: ∂F/∂θ of the law parameter ``<name>`` (None unless computed and the
    /// law has it).
    fn __getattr__(&self, py: Python<'_>, name: &str) -> PyResult<Option<PyObject>> {
        let Some(p) = LawParam::ALL
            .into_iter()
            .find(|p| sensitivity_name(*p) == name)
        else {
            return Err(PyAttributeError::new_err(format!(
                "'granfit.Simulation' object has no attribute '{name}'"
            )));
        };
        match &self.dforce_dtheta {
            Some(d) => Ok(d.bind(py).get_item(p.name())?.map(|a| a.unbind())),
            None => Ok(None),
        }
    }
    fn __dir__(slf: &Bound<'_, Self>) -> PyResult<Vec<String>> {
        let mut names = object_dir(slf.as_any())?;
        names.extend(LawParam::ALL.into_iter().map(sensitivity_name));
        names.sort();
        Ok(names)
    }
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
    for (p, a) in law.params().iter().zip(dtheta) {
        d.set_item(p.name(), a.into_pyarray(py))?;
    }
    Ok(Some(d.unbind()))
}

/// Simulates a chain with a dissipation law: an experiment at its recording's times and
/// sensors, or a scene at the given ones. Each of the law's parameters must be given, and no
/// other; the paper's (α, γ) may also be given by position.
///
/// Returns a ``granfit.Simulation`` (numpy arrays, times × sensors). The sensors read the
/// elastic Hertz force of every law. Raises GranfitError for an unknown law, a missing or
/// foreign law parameter, bad values (α ≤ 0, a sensor outside the chain, unsorted times…) or a
/// failed integration (the message says at what time and near which bead); TypeError for a
/// wrong argument type. The GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (target, *args, **options))]
pub fn simulate(
    py: Python<'_>,
    target: &Bound<'_, PyAny>,
    args: &Bound<'_, PyTuple>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<Simulation> {
    let mut o = SimulateOptions::default();
    let positional: Vec<Bound<'_, PyAny>> = args.iter().collect();
    simulate_command().apply(&mut o, &positional, options, &[])?;
    let (params, settings) = o.check().map_err(option_error)?;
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
    let times = o
        .times(traces.map(|t| t.time_us.as_slice()), &label)
        .map_err(option_error)?;
    let req = o
        .request(
            traces.map(|t| t.beads.as_slice()),
            times,
            o.velocity_sensitivity,
            &label,
        )
        .map_err(option_error)?;
    let sensors: Vec<i64> = req.sensors.iter().map(|&b| b as i64).collect();
    let (rc_us, velocity) = (o.rc_us, o.velocity);
    let (run, seconds, v) = run_released(py, move || {
        let started = Instant::now();
        let mut sim = Simulator::new(&scene, settings).map_err(|e| format!("{label}{e}"))?;
        if let Some(v) = velocity {
            sim.set_impact_velocity(v)
                .map_err(|e| format!("{label}{e}"))?;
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
            run.dforce_dvelocity.as_ref().map(to_array),
            run.dforce_dtheta.iter().map(to_array).collect::<Vec<_>>(),
            run.stats,
        );
        Ok((out, seconds, sim.impact_velocity()))
    })?;
    let (t, f, dv, dtheta, st) = run;
    let stats = stats_dict(py, &st, seconds)?;
    let p = PyDict::new(py);
    let law = params.law();
    p.set_item("law", law.name())?;
    for (param, value) in params.iter() {
        p.set_item(param.name(), value)?;
    }
    p.set_item("impact_velocity_m_s", v)?;
    p.set_item("rc_us", rc_us)?;
    p.set_item("rtol", settings.rtol)?;
    Ok(Simulation {
        law,
        dforce_dtheta: theta_dict(py, law, dtheta)?,
        time_us: t.into_pyarray(py).unbind(),
        sensors: sensors.into_pyarray(py).unbind(),
        force: f.into_pyarray(py).unbind(),
        dforce_dvelocity: dv.map(|a| a.into_pyarray(py).unbind()),
        params: p.unbind(),
        stats: stats.unbind(),
    })
}
