//! `granfit.design`: the standard deviations a fit would report on a recording of a scene
//! before it is recorded, returned as `granfit design --json`'s document (a dict). The keywords
//! are the options of `granfit design` (`DesignOptions::options`).

use crate::fit::{inputs, load_inputs, Input};
use crate::options::{option_error, Command, Param};
use crate::{json_loads, run_released};
use granfit::estimate::studies::design::{design_document, run_design};
use granfit::options::design::DesignOptions;
use granfit::options::CommandOptions;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The scene of `design` (its option `target` is what a sensor choice minimises).
const SCENE: Param = Param {
    name: "scene",
    positional: true,
    default: None,
    ty: "Experiment or path",
    help: "A granfit.Experiment or a manifest path (str or os.PathLike): the scene designed; its \
           recording, if any, gives the default sensors and record length.",
};

/// `granfit.design` over the options of `granfit design`.
pub(crate) fn design_command() -> Command<DesignOptions> {
    Command {
        name: "design",
        table: DesignOptions::options(),
        params: &[SCENE],
        positional: vec![],
    }
}

/// Predicts what ``granfit.fit`` would report on a recording of the scene of ``scene`` (one
/// experiment or manifest path; its recording, if any, gives the default sensors and record
/// length) at assumed law parameters and a noise model: as ``granfit design --json``,
/// ``{"parameters": [{"name", "value", "predicted_std", "budget"}, …], "correlation",
/// "identifiability": {"names", "eigenvalues", "eigenvectors", "weakest"}, "design":
/// {"sensors", "velocities", "shots", "noise_sd_n"}, "warnings"}``, with ``"per_velocity"`` for
/// several velocities and ``"choice"`` with ``choose_sensors``. Raises GranfitError for a file
/// that does not load, a bad option or a design that determines nothing; TypeError for a wrong
/// argument type. The GIL is released.
#[pyfunction]
#[pyo3(signature = (scene, **options))]
pub fn design<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    options: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut c = DesignOptions::default();
    design_command().apply(&mut c, &[], options, &[])?;
    let (settings, d) = c.settings().map_err(option_error)?;
    let input = match inputs(scene)? {
        (mut v, true) if v.len() == 1 => v.remove(0),
        _ => {
            return Err(PyTypeError::new_err(
                "design: expected one granfit.Experiment or manifest path (not a folder, a \
                 campaign or a list; one shot of a campaign is \"campaign.toml#NAME\")",
            ))
        }
    };
    let path = match &input {
        Input::Loaded(e) => e.manifest_path.clone(),
        Input::Path(p) => p.clone(),
    };
    let json = run_released(py, move || {
        let (_, scene) = load_inputs(vec![input])
            .into_iter()
            .next()
            .ok_or("no experiment")?;
        let scene = scene.map_err(|e| e.to_string())?;
        let run = run_design(&scene, &settings, &d, c.search().as_ref())
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(design_document(&run).to_string())
    })?;
    json_loads(py, &json)
}
