//! One synthetic experiment, printed as a summary: `cargo run --release --example synth_one`.
//!
//! Synthesises the paper's steel chain struck at 1.77 m/s at Table I's (α, γ) = (1.81, −5.58)
//! with 1% white noise and a 2% gain error, and prints each sensor's truth; pass a folder to
//! also write the three files there (`cargo run --example synth_one -- /tmp/synth`).

use granfit::chain::material::Material;
use granfit::io::synth::{synthesize, write, SynthSettings, SynthSpec};
use granfit::Params;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let spec = SynthSpec::paper("steel-example", Material::steel(), 1.77);
    let settings = SynthSettings {
        gain_sd: 0.02,
        ..Default::default()
    };
    let (exp, truth) = synthesize(&spec, Params::new(1.81, -5.58), &settings)?;
    println!(
        "{}: {} samples to {} µs, σ = {:.4} N ({:.3} N peak)",
        truth.name, truth.samples, truth.record_us, truth.noise_sigma_n, truth.clean_peak_n
    );
    println!("bead  gain     clean peak (N)  at (µs)");
    for s in &truth.sensors {
        println!(
            "{:>4}  {:.4}  {:>14.4}  {:>7.1}",
            s.bead, s.gain, s.clean_peak_n, s.clean_peak_time_us
        );
    }
    if let Some(dir) = std::env::args_os().nth(1) {
        let paths = write(std::path::Path::new(&dir), &exp, &truth, false)?;
        println!("wrote {}", paths.manifest.display());
    }
    Ok(())
}
