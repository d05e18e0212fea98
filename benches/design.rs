//! Design benchmarks (`cargo bench --features bench --bench design`), on the scene of the
//! bundled steel-01 (70 beads, a wall, 8 sensors, 2800 samples every 0.2 µs) at (1.74, −4.9):
//!
//! * `design/baseline/forward_sensitivity_solve`: one simulation of the scene with both
//!   sensitivities at the recording's times and sensors (the simulator's default tolerance);
//! * `design/one_evaluation`: `granfit design` of it — the predicted sd, budget,
//!   correlation and identifiability (target ≤ 2× the solve);
//! * `design/choose_4_of_70`: the 4 sensor beads of the 70 that minimise the predicted sd of α
//!   (target ≤ 0.5 s);
//! * `design/velocity_sweep_10`: the prediction at each of 10 impact velocities and for the
//!   campaign pooling them (target ≤ 0.5 s).

use criterion::{criterion_group, criterion_main, Criterion};
use granfit::chain::law::Params;
use granfit::chain::simulate::{Request, SimSettings, Simulator};
use granfit::estimate::studies::design::{
    choose_sensors, design_sensors, per_velocity, predict, predict_at, DesignSettings, DesignTarget,
};
use granfit::estimate::FitSettings;
use granfit::io::load_manifest;
use std::path::Path;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let m = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/paper/steel-01.toml");
    let Ok(scene) = load_manifest(&m) else {
        eprintln!("data/paper is missing: nothing to benchmark");
        return;
    };
    let params = Params::new(1.74, -4.9);
    let settings = FitSettings::default();
    let d = DesignSettings::at(params);
    let traces = scene.traces.as_ref().expect("a recording");
    let req = Request {
        sensors: traces.beads.clone(),
        times_us: traces.time_us.clone(),
        sensitivities: true,
        velocity_sensitivity: false,
        contacts: vec![],
    };
    let mut sim = Simulator::new(&scene.scene(), SimSettings::default()).unwrap();
    let mut g = c.benchmark_group("design");
    g.sample_size(20).measurement_time(Duration::from_secs(8));
    g.bench_function("baseline/forward_sensitivity_solve", |b| {
        b.iter(|| sim.run(params, &req).unwrap())
    });
    g.bench_function("one_evaluation", |b| {
        b.iter(|| predict(&scene, &settings, &d).unwrap())
    });
    let all: Vec<usize> = (1..=scene.chain.beads).collect();
    g.bench_function("choose_4_of_70", |b| {
        b.iter(|| choose_sensors(&scene, &settings, &d, 4, &all, DesignTarget::Alpha).unwrap())
    });
    let sweep = DesignSettings {
        velocities: Some((0..10).map(|k| 0.8 + 0.1 * k as f64).collect()),
        ..d.clone()
    };
    let sensors = design_sensors(&scene, &sweep);
    g.bench_function("velocity_sweep_10", |b| {
        b.iter(|| {
            let pooled = predict_at(&scene, &settings, &sweep, &sensors).unwrap();
            let each = per_velocity(&scene, &settings, &sweep, &sensors).unwrap();
            assert_eq!(each.len(), 10);
            (pooled, each)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
