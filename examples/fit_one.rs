//! Fits one experiment and prints α ± sd, γ ± sd and the paper's D and Δ_n.
//!
//! ```sh
//! cargo run --release --example fit_one                       # data/paper/steel-01.toml
//! cargo run --release --example fit_one -- data/paper/ptfe-03.toml
//! cargo run --release --example fit_one -- my-recording.toml --fit-trigger   # real recordings
//! ```
//!
//! `--fit-trigger` also fits the recording's trigger offset t₀ (the model compared at
//! `t_file + t₀`); each sensor's baseline is estimated before its pulse and subtracted either way.
//!
//! Without the bundled data it fits a synthetic steel experiment made on the spot.

use granfit::chain::material::Material;
use granfit::estimate::{fit_experiment, FitSettings};
use granfit::io::load_manifest;
use granfit::io::synth::{synthesize, SynthSettings, SynthSpec, Truth};
use granfit::Params;
use std::path::{Path, PathBuf};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let fit_trigger = args.iter().any(|a| a == "--fit-trigger");
    let path: PathBuf = args
        .iter()
        .find(|a| !a.starts_with("--"))
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("data/paper/steel-01.toml"));
    let (exp, truth) = if path.exists() {
        let exp = load_manifest(&path)?;
        let truth = Truth::load(&path.with_extension("truth.json")).ok();
        (exp, truth.map(|t| t.params()))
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
    let mut settings = FitSettings::default();
    settings.parameters.fit_trigger = fit_trigger;
    let r = fit_experiment(&exp, &settings)?;
    let sd = |s: Option<f64>| s.map_or("–".to_string(), |v| format!("{v:.4}"));
    println!(
        "{} ({}, {} sensors, {} samples)",
        r.name,
        r.material,
        r.sensors.len(),
        r.samples
    );
    println!("  alpha = {:.4} ± {}", r.alpha().value, sd(r.alpha().std));
    println!(
        "  gamma = {:.4} ± {}   (correlation {:.3})",
        r.gamma().value,
        sd(r.gamma().std),
        r.correlation
    );
    if let Some(t) = r.trigger_offset() {
        println!("  trigger offset t0 = {:.4} ± {} µs", t.value, sd(t.std));
    }
    if let Some(t) = truth {
        let shown: Vec<String> = t.iter().map(|(p, v)| format!("{p} {v}")).collect();
        println!("  truth: {}", shown.join(", "));
    }
    let b = &r.baselines[0];
    println!(
        "  baselines (N): {}",
        b.iter()
            .map(|b| format!("{}: {:.4}", b.bead, b.value_n))
            .collect::<Vec<_>>()
            .join(", ")
    );
    for note in r.notes() {
        println!("  note: {note}");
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
