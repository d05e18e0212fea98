//! `granfit synth`: synthetic experiments (manifest + traces CSV + truth file) for one scene,
//! or the paper's whole programme with `--paper`. The options and the work are the library's
//! (`granfit::options::synth`; the model is in `granfit::io::synth`).

use super::{option_failure, Failure, Opts};
use granfit::options::synth::SynthOptions;
use std::path::PathBuf;

/// `granfit synth`'s arguments: the output folder and the options of the library's table.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder (created if missing). Writes NAME.toml, NAME.csv and NAME.truth.json.
    out_dir: PathBuf,
    #[command(flatten)]
    options: Opts<SynthOptions>,
}

/// Runs `granfit synth`: one line per experiment written.
pub fn run(a: Args) -> Result<(), Failure> {
    let c = a.options.read()?;
    c.run(&a.out_dir, None, &mut |paths, _, truth, s| {
        println!(
            "{}: {} samples to {} µs, {} sensors, σ = {:.4} N ({}% of {:.3} N), seed {}",
            paths.manifest.display(),
            truth.samples,
            truth.record_us,
            truth.sensors.len(),
            truth.noise_sigma_n,
            100.0 * s.noise_frac,
            truth.clean_peak_n,
            truth.seed
        );
    })
    .map_err(option_failure)?;
    Ok(())
}
