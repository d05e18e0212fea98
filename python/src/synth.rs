//! `granfit.synth`: synthetic experiments. The keywords are the options of `granfit synth`
//! (`SynthOptions::options`); `scene=` also takes a `granfit.Experiment` or `granfit.Scene`,
//! whose chain and crystal are made instead of a manifest's.

use crate::experiment::{Experiment, Scene};
use crate::options::{message, Command, Param};
use crate::run_released;
use granfit::options::synth::SynthOptions;
use granfit::options::CommandOptions;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The option of `granfit synth` that Python also gives as an object (an experiment or a
/// scene) instead of a manifest's path.
const SCENE: &str = "scene";

/// `granfit.synth` over the options of `granfit synth`.
pub(crate) fn synth_command() -> Command<SynthOptions> {
    Command {
        name: "synth",
        table: SynthOptions::options(),
        params: &[Param {
            name: "out_dir",
            positional: true,
            default: None,
            ty: "str or os.PathLike",
            help: "The folder to write into (created if missing).",
        }],
        positional: vec![],
    }
}

/// Makes synthetic experiments, as ``granfit synth``: writes ``NAME.toml``, ``NAME.csv`` and
/// ``NAME.truth.json`` into ``out_dir`` and returns the manifest's path (pathlib.Path;
/// ``paper=True``: the list of the 30 manifests' paths). ``scene`` is a manifest path, a
/// ``granfit.Experiment`` or a ``granfit.Scene``: its chain (a crystal's pattern, materials,
/// striker, wall, precompression_n, tilt_deg too) is simulated and kept in the manifest
/// written, and ``velocity`` defaults to its impact velocity. ``campaign=NAME`` makes a
/// campaign (a shot per ``velocities`` × ``repeats``) and returns the path of ``NAME.toml``.
///
/// Raises GranfitError for a bad value (naming the keyword) or an existing output (without
/// ``force``); nothing is written then. The GIL is released while it works.
#[pyfunction]
#[pyo3(signature = (out_dir, **options))]
pub fn synth(
    py: Python<'_>,
    out_dir: PathBuf,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyObject> {
    let cmd = synth_command();
    let mut o = SynthOptions::default();
    let call = cmd.apply(&mut o, &[], options, &[SCENE])?;
    let given = match call.get(SCENE) {
        None => None,
        Some(s) => {
            if let Ok(e) = s.downcast::<Experiment>() {
                let e = &e.get().inner;
                Some((e.chain.clone(), e.crystal.clone()))
            } else if let Ok(sc) = s.downcast::<Scene>() {
                let sc = sc.get();
                Some((sc.chain.clone(), sc.crystal.clone()))
            } else {
                cmd.set(&mut o, SCENE, s)?;
                None
            }
        }
    };
    let paper = o.paper;
    let written = run_released(py, move || {
        o.run(&out_dir, given, &mut |_, _, _, _| {})
            .map_err(|e| message(&e))
    })?;
    if paper {
        Ok(written.into_pyobject(py)?.into_any().unbind())
    } else {
        let p = written
            .into_iter()
            .next()
            .ok_or_else(|| crate::error("nothing written"))?;
        Ok(p.into_pyobject(py)?.into_any().unbind())
    }
}
