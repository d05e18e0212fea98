//! Posterior benchmarks (`cargo bench --features bench --bench sample`), on the benchmark
//! recording: 70 steel beads, a wall, the paper's 8 sensors, 2800 samples every 0.2 µs, 1 %
//! white noise, at (1.74, −4.9) and 1.55 m/s stated to 0.03 m/s, gains stated to 3 % (11
//! parameters: α, γ, the velocity, 8 gains):
//!
//! * `sample/baseline/forward_sensitivity_solve`: one simulation with the α, γ and velocity
//!   sensitivities at the fit's tolerance (what one density evaluation solves);
//! * `sample/one_density_evaluation`: the log posterior and its gradient at the fit;
//! * `sample/chains_2x100`: `granfit sample` with 2 chains × 100 draws after 100 tuning
//!   iterations, fit included.
//!
//! The whole 4 × 1000 (+1000) run is timed as a process (docs/benchmarks.md).

use criterion::{criterion_group, criterion_main, Criterion};
use granfit::chain::law::Params;
use granfit::chain::material::Material;
use granfit::chain::simulate::{SimSettings, Simulator};
use granfit::estimate::fit::{fit_experiment, Evaluator, FitProblem, Member};
use granfit::estimate::posterior::density::{Counters, Density};
use granfit::estimate::posterior::transform::Coordinates;
use granfit::estimate::posterior::{sample_experiments, SampleSettings};
use granfit::estimate::{FitSettings, Target};
use granfit::io::synth::{synthesize, SynthSettings, SynthSpec};
use nalgebra::DMatrix;
use nuts_rs::CpuLogpFunc;
use std::sync::{Arc, Mutex};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let params = Params::new(1.74, -4.9);
    let spec = SynthSpec::paper("bench", Material::steel(), 1.55);
    let synth = SynthSettings {
        velocity_error: 0.02,
        velocity_sd_m_s: Some(0.03),
        gain_sd: 0.03,
        gain_sd_stated: Some(0.03),
        seed: 7,
        ..SynthSettings::default()
    };
    let (exp, _) = synthesize(&spec, params, &synth).expect("synthesis");
    let settings = FitSettings::default();
    let fit = fit_experiment(&exp, &settings).expect("fit");
    let mut target = Target::new(&exp, &settings.objective).unwrap();
    target.use_sample_likelihood(&fit.noise[0]).unwrap();
    let mut g = c.benchmark_group("sample");
    g.sample_size(20).measurement_time(Duration::from_secs(8));
    let mut sim = Simulator::new(&exp.scene(), SimSettings::default()).unwrap();
    let mut req = target.request.clone();
    req.velocity_sensitivity = true;
    g.bench_function("baseline/forward_sensitivity_solve", |b| {
        b.iter(|| sim.simulate(params, &req, settings.solver.rtol).unwrap())
    });
    let problem = FitProblem::new(
        vec![Member {
            target: target.clone(),
            evaluator: Box::new(Simulator::new(&exp.scene(), SimSettings::default()).unwrap()),
        }],
        fit.parameters.clone(),
    );
    let n = fit.parameters.len();
    let bounds: Vec<(f64, f64)> = fit.parameters.iter().map(|p| p.bounds).collect();
    let cov = DMatrix::from_fn(n, n, |i, j| {
        let s = fit.uncertainty.as_ref().map_or(1e-3, |u| u.full_std[i]);
        if i == j {
            s * s
        } else {
            0.0
        }
    });
    let mut density = Density {
        problem,
        coords: Coordinates::new(&fit.x, &cov, &bounds),
        law_priors: Vec::new(),
        rtol: settings.solver.rtol,
        counters: Arc::new(Mutex::new(Counters::default())),
    };
    let mut grad = vec![0.0; n];
    let mut k = 0u64;
    g.bench_function("one_density_evaluation", |b| {
        b.iter(|| {
            // A new point each time (the problem caches the last one).
            k += 1;
            let mut z = vec![0.0; n];
            z[0] = 1e-3 * (k % 97) as f64;
            density.logp(&z, &mut grad).unwrap()
        })
    });
    let short = SampleSettings {
        chains: 2,
        draws: 100,
        tune: 100,
        ..SampleSettings::default()
    };
    g.sample_size(10).measurement_time(Duration::from_secs(30));
    g.bench_function("chains_2x100", |b| {
        b.iter(|| sample_experiments(&[&exp], &settings, &short, &|_| ()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
