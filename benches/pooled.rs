//! Pooled-fit benchmarks (`cargo bench --features bench --bench pooled`): campaigns of realistic
//! steel shots (70 beads, 8 sensors, 1 % noise, each shot's velocity 1 % off its stated value
//! with a stated sd of 0.03 m/s, gains drawn with sd 0.03 and stated so, a 1.5 µs trigger
//! offset; velocities 1.77, 1.55, 1.40, 1.04 m/s), synthesized in memory, fitted with
//! `--fit-trigger`: every shot's velocity, 8 gains and t₀ with the shared (α, γ) — 10
//! parameters per shot.
//!
//! * `pooled/separate_40`: the 40 shots fitted one by one (in parallel, as `granfit table`
//!   does);
//! * `pooled/pooled_40`: their pooled fit, started from the separate fits as `granfit table`
//!   starts it (target ≤ 3× `separate_40`);
//! * `pooled/pooled_400`: the pooled fit of 400 shots (target ≤ 12× `pooled_40`).

use criterion::{criterion_group, criterion_main, Criterion};
use granfit::chain::law::Params;
use granfit::chain::material::Material;
use granfit::estimate::studies::protocol::fit_pooled;
use granfit::estimate::{fit_experiment, FitReport, FitSettings, ParameterSettings};
use granfit::io::synth::{synthesize, SynthSettings, SynthSpec};
use granfit::io::Experiment;
use rayon::prelude::*;
use std::time::Duration;

/// `n` shots of the campaign described in the module docs.
fn campaign(n: usize) -> Vec<Experiment> {
    let velocities = [1.77, 1.55, 1.40, 1.04];
    (0..n)
        .into_par_iter()
        .map(|i| {
            let v = velocities[i % velocities.len()];
            let name = format!("shot-{:03}", i + 1);
            let spec = SynthSpec::paper(&name, Material::steel(), v);
            let settings = SynthSettings {
                gain_sd: 0.03,
                gain_sd_stated: Some(0.03),
                velocity_sd_m_s: Some(0.03),
                velocity_error: 0.01,
                trigger_offset_us: 1.5,
                seed: 7 + i as u64,
                ..SynthSettings::default()
            };
            synthesize(&spec, Params::new(1.5, -9.0), &settings)
                .expect("a valid shot")
                .0
        })
        .collect()
}

fn settings() -> FitSettings {
    FitSettings {
        parameters: ParameterSettings {
            fit_trigger: true,
            ..Default::default()
        },
        ..FitSettings::default()
    }
}

fn separate(exps: &[Experiment], s: &FitSettings) -> Vec<FitReport> {
    exps.par_iter()
        .map(|e| fit_experiment(e, s).expect("a separate fit"))
        .collect()
}

fn pooled(exps: &[Experiment], joint: &[FitReport], s: &FitSettings) -> FitReport {
    let e: Vec<&Experiment> = exps.iter().collect();
    let j: Vec<&FitReport> = joint.iter().collect();
    let r = fit_pooled(&e, s, &j).expect("the pooled fit");
    assert!(r.converged, "{:?}", r.status);
    assert_eq!(r.parameters.len(), 2 + 10 * exps.len());
    assert!(r.alpha().std.is_some());
    r
}

fn bench(c: &mut Criterion) {
    let s = settings();
    let exps_40 = campaign(40);
    let joint_40 = separate(&exps_40, &s);
    let mut g = c.benchmark_group("pooled");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("separate_40", |b| b.iter(|| separate(&exps_40, &s)));
    g.bench_function("pooled_40", |b| b.iter(|| pooled(&exps_40, &joint_40, &s)));
    let exps_400 = campaign(400);
    let joint_400 = separate(&exps_400, &s);
    g.sample_size(10).measurement_time(Duration::from_secs(120));
    g.bench_function("pooled_400", |b| {
        b.iter(|| pooled(&exps_400, &joint_400, &s))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
