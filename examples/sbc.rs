//! Simulation-based calibration of `granfit sample` (docs/posterior.md): replicates of a small
//! scene (20 steel beads, sensors 5, 10, 15, 1 % white noise) with (α, γ) drawn from
//! normal(1.8, 0.1) × normal(−5, 0.5), each recording's posterior sampled with those priors;
//! prints the share of central 90 % intervals that hold the truth and the χ² test of the rank
//! histograms (10 bins).
//!
//! `cargo run --release --example sbc -- [REPLICATES]` (default 100).

use granfit::estimate::posterior::calibration::{simulation_based_calibration, SbcSettings};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let replicates = match std::env::args().nth(1) {
        Some(a) => a.parse()?,
        None => 100,
    };
    let settings = SbcSettings {
        replicates,
        ..SbcSettings::default()
    };
    let started = Instant::now();
    let done = AtomicUsize::new(0);
    let tick = || {
        let n = done.fetch_add(1, Ordering::Relaxed) + 1;
        if n.is_multiple_of(10) {
            eprintln!(
                "{n}/{replicates} replicates, {:.0} s",
                started.elapsed().as_secs_f64()
            );
        }
    };
    let r = simulation_based_calibration(&settings, &tick)?;
    let cov = r.coverage();
    let chi2 = r.rank_chi2(10);
    let div: usize = r.replicates.iter().map(|x| x.divergences).sum();
    println!(
        "{replicates} replicates ({} chains × {} draws, {} tuning), {:.0} s",
        settings.sample.chains,
        settings.sample.draws,
        settings.sample.tune,
        started.elapsed().as_secs_f64()
    );
    for (p, name) in ["alpha", "gamma"].iter().enumerate() {
        println!(
            "{name:<6} 90 % interval holds the truth in {:.1} %; rank histogram χ² = {:.1} (9 dof), p = {:.3}",
            100.0 * cov[p],
            chi2[p].0,
            chi2[p].1
        );
    }
    println!("divergences over all replicates: {div}");
    Ok(())
}
