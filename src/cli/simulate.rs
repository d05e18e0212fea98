//! `granfit simulate`: the simulator on a manifest's scene, written as a traces-layout CSV:
//! `time_us,bead_<n>,...`, with `--sensitivities` followed by one block per parameter of the
//! law, `dalpha_bead_<n>,...` and `dgamma_bead_<n>,...` for the paper's law (`dgamma_` for
//! `--law dashpot`, `dtau_us_` for `--law kuwabara-kono`), and `dvelocity_bead_<n>,...` (∂F/∂α
//! in N, ∂F/∂γ in N per unit γ, ∂F/∂τ in N per µs, ∂F/∂v_imp in N per m/s). With `--rc-us T` every force and sensitivity column is what a sensor
//! with an RC high-pass of time constant T µs reads (filtered from t = 0 on the output grid;
//! [`granfit::chain::simulate::Simulator::run_through_rc`]).

use super::{failure, input_error, Failure};
use granfit::chain::simulate::{Request, SimError, SimSettings, Simulator};
use granfit::io::{load_manifest, same_file, simulation_csv};
use granfit::limits;
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Experiment manifest (TOML).
    manifest: PathBuf,
    #[command(flatten)]
    law: super::LawArgs,
    /// Output CSV (default: stdout). Never one of the inputs.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Integrator relative tolerance (default 3e-9).
    #[arg(long)]
    rtol: Option<f64>,
    /// Sensor beads, comma separated (default: the traces file's columns).
    #[arg(long, value_delimiter = ',')]
    sensors: Option<Vec<usize>>,
    /// Last sample time in µs (default: the traces file's times).
    #[arg(long)]
    until_us: Option<f64>,
    /// Sampling interval in µs with --until-us (default 0.2).
    #[arg(long, default_value_t = 0.2)]
    step_us: f64,
    /// Also write ∂F/∂α, ∂F/∂γ and ∂F/∂v_imp columns (`dalpha_bead_<n>`, `dgamma_bead_<n>`,
    /// `dvelocity_bead_<n>`; N, N per unit γ, N per m/s).
    #[arg(long)]
    sensitivities: bool,
    /// Read the sensors through a first-order RC high-pass of this time constant, µs (τ y′ + y =
    /// τ F′ from t = 0; the sensitivity columns are filtered alike). Default: ideal sensors.
    #[arg(long, allow_hyphen_values = true)]
    rc_us: Option<f64>,
}

pub fn run(a: Args) -> Result<(), Failure> {
    let Args {
        manifest,
        law,
        out,
        rtol,
        sensors,
        until_us,
        step_us,
        sensitivities,
        rc_us,
    } = a;
    if let Some(rc) = rc_us {
        if !(rc.is_finite() && rc > 0.0) {
            return Err(input_error(format!(
                "--rc-us {rc} is not allowed (expected a finite time constant > 0 µs)"
            )));
        }
    }
    if let Some(r) = rtol {
        limits::check_rtol("--rtol", r, 1.0).map_err(|e| input_error(e.to_string()))?;
    }
    let manifest = manifest.as_path();
    let out = out.as_deref();
    let params = law.params()?;
    let exp = load_manifest(manifest).map_err(|e| input_error(e.to_string()))?;
    if let Some(out) = out {
        if exp.files().into_iter().any(|p| same_file(p, out)) {
            return Err(input_error(format!(
                "--out {} is one of the inputs; granfit never overwrites its inputs",
                out.display()
            )));
        }
    }
    let (sensors, times_us) = match (&exp.traces, sensors, until_us) {
        (_, Some(s), Some(until)) => {
            if !(step_us.is_finite() && step_us > 0.0) {
                return Err(input_error(format!(
                    "--step-us {step_us} (expected a finite interval > 0 µs)"
                )));
            }
            if !(until.is_finite() && until > 0.0) {
                return Err(input_error(format!(
                    "--until-us {until} (expected a finite time > 0 µs)"
                )));
            }
            // Bounded before the grid is built: force (and 3 sensitivities) per sensor.
            let columns = s.len() * if sensitivities { 4 } else { 1 };
            limits::check_values(
                format!(
                    "--until-us {} with --step-us {}",
                    limits::show(until),
                    limits::show(step_us)
                ),
                limits::grid_samples(until, step_us),
                columns,
            )
            .map_err(|e| input_error(e.to_string()))?;
            let grid = Request::try_grid(vec![], until, step_us, false)
                .map_err(|e| input_error(e.to_string()))?;
            (s, grid.times_us)
        }
        (Some(tr), s, None) => (s.unwrap_or_else(|| tr.beads.clone()), tr.time_us.clone()),
        (None, _, _) => {
            return Err(input_error(format!(
                "{}: no traces file; give --sensors and --until-us to choose what to record",
                manifest.display()
            )))
        }
        (Some(_), None, Some(_)) => {
            return Err(input_error("--until-us needs --sensors as well"));
        }
    };
    let settings = SimSettings {
        rtol: rtol.unwrap_or(SimSettings::default().rtol),
        ..Default::default()
    };
    let req = Request {
        sensors,
        times_us,
        sensitivities,
        velocity_sensitivity: sensitivities,
        contacts: vec![],
    };
    let mut sim = Simulator::new(&exp.scene(), settings).map_err(|e| match e {
        SimError::Limit(l) => input_error(l.as_flag().to_string()),
        e => input_error(e.to_string()),
    })?;
    sim.check_request(&req)
        .map_err(|e| input_error(format!("{}: {e}", manifest.display())))?;
    let result = match rc_us {
        Some(rc) => sim.run_through_rc(params, &req, rc),
        None => sim.run(params, &req),
    }
    .map_err(|e| failure(format!("{}: {e}", manifest.display())))?;
    let text = simulation_csv(&result).map_err(|e| failure(e.to_string()))?;
    match out {
        Some(path) => std::fs::write(path, text)
            .map_err(|e| failure(format!("cannot write {}: {e}", path.display()))),
        None => std::io::stdout()
            .write_all(text.as_bytes())
            .map_err(|e| failure(format!("cannot write to stdout: {e}"))),
    }
}
