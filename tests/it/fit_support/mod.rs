//! Shared helpers of the fit tests (tests/fit_*.rs): synthetic experiments from
//! `granfit::io::synth`, and noise replicates of one clean recording.
#![allow(dead_code)]

pub mod lab;

use granfit::chain::material::Material;
use granfit::io::synth::{synthesize, SynthSettings, SynthSpec, Truth};
use granfit::io::Experiment;
use granfit::Params;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// A synthetic paper-style experiment (70 beads, wall, sensors 9…63, 0.2 µs) with white noise of
/// `noise_frac` of its largest clean peak.
pub fn synth(
    name: &str,
    material: Material,
    v: f64,
    p: Params,
    noise_frac: f64,
    seed: u64,
) -> (Experiment, Truth) {
    synth_spec(SynthSpec::paper(name, material, v), p, noise_frac, seed)
}

pub fn synth_spec(spec: SynthSpec, p: Params, noise_frac: f64, seed: u64) -> (Experiment, Truth) {
    let settings = SynthSettings {
        noise_frac,
        seed,
        resolution_n: 0.0,
        ..Default::default()
    };
    synthesize(&spec, p, &settings).expect("synthesis")
}

/// A recording with real-recording defects: a trigger offset (µs; `t_true = time_us +
/// offset`) and a per-sensor baseline of mean `baseline_sigmas` and spread `spread_sigmas`
/// noise levels, white noise of `noise_frac` of the largest clean peak (σ; the baseline is in
/// units of 1 % of that peak when `noise_frac` is 0, for clean recordings to add noise to).
#[allow(clippy::too_many_arguments)]
pub fn recording(
    name: &str,
    material: Material,
    v: f64,
    p: Params,
    noise_frac: f64,
    offset_us: f64,
    baseline_sigmas: f64,
    spread_sigmas: f64,
    seed: u64,
) -> (Experiment, Truth) {
    let spec = SynthSpec::paper(name, material, v);
    let clean = SynthSettings {
        noise_frac: 0.0,
        resolution_n: 0.0,
        ..Default::default()
    };
    let peak = synthesize(&spec, p, &clean)
        .expect("synthesis")
        .1
        .clean_peak_n;
    let sigma = if noise_frac > 0.0 { noise_frac } else { 0.01 } * peak;
    let settings = SynthSettings {
        noise_frac,
        seed,
        resolution_n: 0.0,
        trigger_offset_us: offset_us,
        baseline_n: baseline_sigmas * sigma,
        baseline_sd_n: spread_sigmas * sigma,
        ..Default::default()
    };
    synthesize(&spec, p, &settings).expect("synthesis")
}

/// Noise of one replicate: white (`rho = 0`) or AR(1) with lag-1 correlation `rho`, of
/// marginal standard deviation `sigma`, independent per sensor.
pub fn add_noise(clean: &Experiment, sigma: f64, rho: f64, seed: u64) -> Experiment {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let nd = Normal::new(0.0, 1.0).unwrap();
    let mut e = clean.clone();
    let tr = e.traces.as_mut().expect("traces");
    let innov = sigma * (1.0 - rho * rho).sqrt();
    for col in &mut tr.forces {
        let mut x = sigma * nd.sample(&mut rng);
        for v in col.iter_mut() {
            *v += x;
            x = rho * x + innov * nd.sample(&mut rng);
        }
    }
    e
}

/// The calibration bands of every coverage test: the truth within ±1 sd in 60–76 % and within
/// ±2 sd in 90–98 % of the replicates (68.3 % and 95.4 % nominal, about ±2.4 binomial sd of 200
/// replicates).
pub fn assert_coverage(name: &str, within_1: f64, within_2: f64) {
    assert!(
        (0.60..=0.76).contains(&within_1),
        "{name}: {within_1:.3} within 1 sd"
    );
    assert!(
        (0.90..=0.98).contains(&within_2),
        "{name}: {within_2:.3} within 2 sd"
    );
}

/// |a − b| ≤ tol, with a message.
pub fn assert_close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got}, want {want} ± {tol} (off by {:.3e})",
        got - want
    );
}
