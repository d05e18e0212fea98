//! Fits one experiment and prints α ± sd, γ ± sd and the paper's D and Δ_n.
//!
//! ```sh
//! cargo run --release --example fit_one                       # data/paper/steel-01.toml
//! cargo run --release --example fit_one -- data/paper/ptfe-03.toml
//! ```
//!
//! Without the bundled data it fits a synthetic steel experiment made on the spot.

use granfit::experiment::load_manifest;
use granfit::fit::{fit_experiment, FitSettings};
use granfit::material::Material;
use granfit::synth::{synthesize, SynthSettings, SynthSpec, Truth};
use granfit::Params;
use std::path::{Path, PathBuf};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path: PathBuf = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("data/paper/steel-01.toml"));
    let (exp, truth) = if path.exists() {
        let exp = load_manifest(&path)?;
        let truth = Truth::load(&path.with_extension("truth.json")).ok();
        (exp, truth.map(|t| Params::new(t.alpha, t.gamma)))
    } else {
        eprintln!(
            "{} not found: fitting a synthetic steel experiment",
            path.display()
        );
        let p = Params::new(1.81, -5.58);
        let spec = SynthSpec::paper("synthetic-steel", Material::steel(), 1.55);
        let (exp, _) = synthesize(&spec, p, &SynthSettings::default())?;
        (exp, Some(p))
    };
    let r = fit_experiment(&exp, &FitSettings::default())?;
    let sd = |s: Option<f64>| s.map_or("–".to_string(), |v| format!("{v:.4}"));
    println!(
        "{} ({}, {} sensors, {} samples)",
        r.name,
        r.material,
        r.sensors.len(),
        r.samples
    );
    println!("  alpha = {:.4} ± {}", r.alpha.value, sd(r.alpha.std));
    println!(
        "  gamma = {:.4} ± {}   (correlation {:.3})",
        r.gamma.value,
        sd(r.gamma.std),
        r.correlation
    );
    if let Some(t) = truth {
        println!("  truth: alpha {}, gamma {}", t.alpha, t.gamma);
    }
    let m = &r.metrics[0];
    println!("  D = {:.5} (raw maxima: {:.5})", m.d, m.d_raw);
    for (bead, d) in &m.delta {
        println!("  Delta_{bead} = {d:.3e} /µs");
    }
    println!(
        "  {} after {} iterations, {} simulations, {:.1} ms; objective / noise floor = {:.3}",
        r.status,
        r.iterations,
        r.simulations,
        r.seconds * 1e3,
        r.cost_ratio
    );
    Ok(())
}
