//! `granfit simulate`: the simulator on a manifest's scene, written as a traces-layout CSV:
//! `time_us,bead_<n>,...`, with `--sensitivities` followed by one block per parameter of the
//! law (`d<name>_bead_<n>,...`: ∂F/∂α in N, ∂F/∂γ in N per unit γ, ∂F/∂τ in N per µs) and
//! `dvelocity_bead_<n>,...` (∂F/∂v_imp in N per m/s). With `--rc-us T` every force and
//! sensitivity column is what a sensor with an RC high-pass of time constant T µs reads
//! (filtered from t = 0 on the output grid; `Simulator::run_through_rc`). The options are the
//! library's (`granfit::options::simulate`).

use super::{failure, input_error, option_failure, Failure, Opts};
use granfit::chain::simulate::{SimError, Simulator};
use granfit::io::{load_manifest, same_file, simulation_csv};
use granfit::options::simulate::SimulateOptions;
use std::io::Write;
use std::path::PathBuf;

/// `granfit simulate`'s arguments: the manifest and the options of the library's table.
#[derive(clap::Args)]
pub struct Args {
    /// Experiment manifest (TOML).
    manifest: PathBuf,
    #[command(flatten)]
    options: Opts<SimulateOptions>,
}

/// Runs `granfit simulate`.
pub fn run(a: Args) -> Result<(), Failure> {
    let c = a.options.read()?;
    let (params, settings) = c.check().map_err(option_failure)?;
    let manifest = a.manifest.as_path();
    let exp = load_manifest(manifest).map_err(|e| input_error(e.to_string()))?;
    if let Some(out) = &c.out {
        if exp.files().iter().any(|p| same_file(p, out)) {
            return Err(input_error(format!(
                "--out {} is one of the inputs; granfit never overwrites its inputs",
                out.display()
            )));
        }
    }
    let what = format!("{}: ", manifest.display());
    let traces = exp.traces.as_ref();
    let times = c
        .times(traces.map(|t| t.time_us.as_slice()), &what)
        .map_err(option_failure)?;
    let req = c
        .request(
            traces.map(|t| t.beads.as_slice()),
            times,
            c.sensitivities,
            &what,
        )
        .map_err(option_failure)?;
    let mut sim = Simulator::new(&exp.scene(), settings).map_err(|e| match e {
        SimError::Limit(l) => input_error(l.as_flag().to_string()),
        e => input_error(e.to_string()),
    })?;
    sim.check_request(&req)
        .map_err(|e| input_error(format!("{what}{e}")))?;
    let result = match c.rc_us {
        Some(rc) => sim.run_through_rc(params, &req, rc),
        None => sim.run(params, &req),
    }
    .map_err(|e| failure(format!("{what}{e}")))?;
    let text = simulation_csv(&result).map_err(|e| failure(e.to_string()))?;
    match &c.out {
        Some(path) => granfit::io::files::write_atomic(path, text)
            .map_err(|e| failure(format!("cannot write {}: {e}", path.display()))),
        None => std::io::stdout()
            .write_all(text.as_bytes())
            .map_err(|e| failure(format!("cannot write to stdout: {e}"))),
    }
}
