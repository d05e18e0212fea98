//! `granfit.Experiment`, `granfit.Scene`, `granfit.load` and `granfit.load_dir`.

use crate::{error, finite_opt, json_loads, run_released};
use granfit::chain::material::{Material, PAPER_RADIUS_MM};
use granfit::io::synth::PAPER_BEADS;
use granfit::io::{is_campaign, load_manifest, load_paths, ChainSpec, Crystal};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;

/// One experiment: a manifest (the chain, its material, the impact) and its recordings.
///
/// Made by ``granfit.load(path)`` or ``granfit.load_dir(folder)``; read-only. The recordings
/// are numpy arrays: ``time_us`` (samples), ``forces`` (samples × sensors, N) and ``sensors``
/// (the sensor bead of each column). Pass it to ``granfit.simulate`` (at its times and
/// sensors) or ``granfit.fit``.
#[pyclass(frozen, module = "granfit")]
pub struct Experiment {
    pub inner: Arc<granfit::io::Experiment>,
}

impl Experiment {
    pub fn new(exp: granfit::io::Experiment) -> Self {
        Experiment {
            inner: Arc::new(exp),
        }
    }
}

/// A crystal's keys as a dict (its serde form).
fn crystal_dict<'py>(py: Python<'py>, c: &Crystal) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(c).map_err(|e| error(e.to_string()))?;
    json_loads(py, &text)
}

/// A material's properties as a dict.
fn material_dict<'py>(py: Python<'py>, m: &Material) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", &m.name)?;
    d.set_item("mass_g", m.mass_g)?;
    d.set_item("young_gpa", m.young_gpa)?;
    d.set_item("poisson", m.poisson)?;
    d.set_item("reference_radius_mm", m.reference_radius_mm)?;
    Ok(d)
}

#[pymethods]
impl Experiment {
    /// Pickling (``pickle``, ``concurrent.futures``, Dask): the experiment as its manifest and
    /// traces text, read back exactly.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let state =
            serde_json::to_string(&self.inner.to_state()).map_err(|e| error(e.to_string()))?;
        let from_state = py
            .import("granfit._granfit")?
            .getattr("_experiment_from_state")?;
        Ok((from_state, (state,)))
    }

    /// The manifest's ``name``, or its file stem.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }
    /// The manifest's path, as given to the loader.
    #[getter]
    fn path(&self) -> PathBuf {
        self.inner.manifest_path.clone()
    }
    /// The traces file (resolved against the manifest's folder), or None.
    #[getter]
    fn traces_path(&self) -> Option<PathBuf> {
        self.inner.traces_path.clone()
    }
    /// The material's name (``steel``, ``ptfe``, ``brass`` or the manifest's own).
    #[getter]
    fn material(&self) -> &str {
        &self.inner.chain.material.name
    }
    /// The material's properties: ``{name, mass_g, young_gpa, poisson, reference_radius_mm}``.
    #[getter]
    fn material_properties<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        material_dict(py, &self.inner.chain.material)
    }
    /// N, the number of chain beads (the striker not counted).
    #[getter]
    fn beads(&self) -> usize {
        self.inner.chain.beads
    }
    /// Bead radius (mm).
    #[getter]
    fn radius_mm(&self) -> f64 {
        self.inner.chain.radius_mm
    }
    /// Whether a rigid wall follows bead N.
    #[getter]
    fn wall(&self) -> bool {
        self.inner.chain.wall
    }
    /// The stated impact velocity (m/s).
    #[getter]
    fn impact_velocity_m_s(&self) -> f64 {
        self.inner.chain.impact_velocity_m_s
    }
    /// The stated standard uncertainty of the impact velocity (m/s), or None (exact).
    #[getter]
    fn impact_velocity_sd_m_s(&self) -> Option<f64> {
        finite_opt(self.inner.impact_velocity_sd_m_s)
    }
    /// The sensor bead of each recorded column (int array; empty without traces).
    #[getter]
    fn sensors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let s: Vec<i64> = self.inner.sensors().iter().map(|&b| b as i64).collect();
        s.into_pyarray(py)
    }
    /// Sample times (µs after the striker's first contact; a new array on each access).
    #[getter]
    fn time_us<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let t = self
            .inner
            .traces
            .as_ref()
            .map_or_else(Vec::new, |t| t.time_us.clone());
        t.into_pyarray(py)
    }
    /// Recorded forces (N), samples × sensors (columns in the order of ``sensors``; a new
    /// array on each access).
    #[getter]
    fn forces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let a = match &self.inner.traces {
            Some(t) => {
                Array2::from_shape_fn((t.n_samples(), t.n_sensors()), |(i, j)| t.forces[j][i])
            }
            None => Array2::zeros((0, 0)),
        };
        a.into_pyarray(py)
    }
    /// What the manifest adds for any crystal: ``{pattern, striker, wall_contact,
    /// precompression_n, tilt_deg}`` as far as it states them (``{}``: the uniform chain).
    #[getter]
    fn crystal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crystal_dict(py, &self.inner.crystal)
    }
    /// The chain of this experiment as a ``granfit.Scene`` (to simulate elsewhere; a crystal's
    /// pattern, striker, wall and static load are kept).
    fn scene(&self) -> Scene {
        Scene {
            chain: self.inner.chain.clone(),
            crystal: self.inner.crystal.clone(),
        }
    }
    fn __repr__(&self) -> String {
        let e = &self.inner;
        format!(
            "<granfit.Experiment {:?}: {} beads of {}, v = {} m/s, {} sensors, {} samples>",
            e.name,
            e.chain.beads,
            e.chain.material.name,
            e.chain.impact_velocity_m_s,
            e.sensors().len(),
            e.traces.as_ref().map_or(0, |t| t.n_samples())
        )
    }
}

/// A uniform chain to simulate: ``beads`` identical beads struck by one more of them.
///
/// ``Scene(material="steel", beads=70, impact_velocity_m_s=1.55, wall=True, radius_mm=2.38)``.
/// ``material`` is a preset (``steel``, ``ptfe``/``teflon``, ``brass``: the paper's Table I);
/// ``mass_g`` (mass of one bead of radius 2.38 mm), ``young_gpa`` and ``poisson`` override
/// the preset's values, or, with a name that is not a preset, define a custom material (then
/// all three are required). Beads of another radius keep the material's density.
/// Defaults: material "steel", 70 beads, a wall, radius 2.38 mm.
#[pyclass(frozen, module = "granfit")]
pub struct Scene {
    pub chain: ChainSpec,
    /// The crystal's keys (default: the uniform chain; an experiment's own with
    /// ``Experiment.scene()``).
    pub crystal: Crystal,
}

impl Scene {
    /// The scene to simulate ([`Crystal::scene`]).
    pub fn simulated(&self) -> granfit::chain::scene::Scene {
        self.crystal.scene(&self.chain)
    }
}

#[pymethods]
impl Scene {
    #[new]
    #[pyo3(signature = (material = "steel", beads = PAPER_BEADS, *, impact_velocity_m_s, wall = true, radius_mm = PAPER_RADIUS_MM, mass_g = None, young_gpa = None, poisson = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        material: &str,
        beads: usize,
        impact_velocity_m_s: f64,
        wall: bool,
        radius_mm: f64,
        mass_g: Option<f64>,
        young_gpa: Option<f64>,
        poisson: Option<f64>,
    ) -> PyResult<Self> {
        let mut m = match (Material::preset(material), mass_g, young_gpa, poisson) {
            (Ok(m), _, _, _) => m,
            (Err(_), Some(ms), Some(e), Some(nu)) => Material::custom(material, ms, e, nu),
            (Err(e), _, _, _) => {
                return Err(error(format!(
                    "{e}; or give mass_g, young_gpa and poisson for a custom material"
                )))
            }
        };
        if let Some(v) = mass_g {
            m.mass_g = v;
        }
        if let Some(v) = young_gpa {
            m.young_gpa = v;
        }
        if let Some(v) = poisson {
            m.poisson = v;
        }
        let chain = ChainSpec {
            material: m,
            beads,
            radius_mm,
            wall,
            impact_velocity_m_s,
        };
        chain.scene().validate().map_err(|e| error(e.to_string()))?;
        Ok(Scene {
            chain,
            crystal: Crystal::default(),
        })
    }
    /// The material's name.
    #[getter]
    fn material(&self) -> &str {
        &self.chain.material.name
    }
    /// The material's properties: ``{name, mass_g, young_gpa, poisson, reference_radius_mm}``.
    #[getter]
    fn material_properties<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        material_dict(py, &self.chain.material)
    }
    /// N, the number of chain beads (the striker not counted).
    #[getter]
    fn beads(&self) -> usize {
        self.chain.beads
    }
    /// Bead radius (mm).
    #[getter]
    fn radius_mm(&self) -> f64 {
        self.chain.radius_mm
    }
    /// Whether a rigid wall follows bead N.
    #[getter]
    fn wall(&self) -> bool {
        self.chain.wall
    }
    /// Striker speed at first contact (m/s).
    #[getter]
    fn impact_velocity_m_s(&self) -> f64 {
        self.chain.impact_velocity_m_s
    }
    /// The crystal's keys, as ``Experiment.crystal`` (``{}`` for a uniform chain).
    #[getter]
    fn crystal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crystal_dict(py, &self.crystal)
    }
    fn __repr__(&self) -> String {
        let c = &self.chain;
        format!(
            "granfit.Scene(material={:?}, beads={}, impact_velocity_m_s={}, wall={}, radius_mm={})",
            c.material.name,
            c.beads,
            c.impact_velocity_m_s,
            if c.wall { "True" } else { "False" },
            c.radius_mm
        )
    }
}

/// Loads one experiment: the manifest at ``path`` (str or os.PathLike) and the traces it
/// names; or one shot of a campaign, ``"campaign.toml#NAME"``. A campaign file itself gives
/// the list of its shots' experiments.
///
/// Raises GranfitError (naming the file and, where it applies, the line, column and key) if
/// the manifest or its traces do not load (for a campaign: the first shot that does not).
#[pyfunction]
pub fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyObject> {
    if is_campaign(&path) {
        let list = load_dir(py, &path.into_pyobject(py)?.into_any())?;
        return Ok(list.into_pyobject(py)?.into_any().unbind());
    }
    let exp = run_released(py, move || load_manifest(&path).map_err(|e| e.to_string()))?;
    Ok(Experiment::new(exp).into_pyobject(py)?.into_any().unbind())
}

/// An experiment from its pickled state (``Experiment.__reduce__``).
#[pyfunction]
pub fn _experiment_from_state(state: &str) -> PyResult<Experiment> {
    let state: granfit::io::ExperimentState =
        serde_json::from_str(state).map_err(|e| error(e.to_string()))?;
    granfit::io::Experiment::from_state(&state)
        .map(Experiment::new)
        .map_err(|e| error(e.to_string()))
}

/// Loads every manifest (``*.toml``, sorted by name) in a folder, in parallel; also takes a
/// list of files and folders. Returns a list of ``Experiment``.
///
/// Raises GranfitError for the first file that does not load (its message names the file).
#[pyfunction]
pub fn load_dir(py: Python<'_>, path: &Bound<'_, PyAny>) -> PyResult<Vec<Experiment>> {
    let paths: Vec<PathBuf> = match path.extract::<PathBuf>() {
        Ok(p) => vec![p],
        Err(_) => path.extract::<Vec<PathBuf>>().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(
                "load_dir: expected a path (str or os.PathLike) or a list of paths",
            )
        })?,
    };
    let loaded = run_released(py, move || {
        load_paths(&paths)
            .into_iter()
            .map(|(_, r)| r.map_err(|e| e.to_string()))
            .collect::<Result<Vec<_>, String>>()
    })?;
    Ok(loaded.into_iter().map(Experiment::new).collect())
}
