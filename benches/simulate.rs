//! Simulator benchmarks on the scene: 70 steel beads with a wall, v_imp 1.55 m/s,
//! α 1.74, γ −4.9, sensors 9…63, 0–560 µs every 0.2 µs: forward, with ∂F/∂(α, γ), and with
//! ∂F/∂(α, γ, v_imp); and forward + sensitivities (θ, 2 slots) for each dissipation law at its
//! reference parameters (laplacian (1.74, −4.9), contact (1.5, −9), dashpot −5, kuwabara-kono
//! τ = 0.18 µs); a long dissipative chain: 1000 steel beads at (1.74, −4.9), sensor at the
//! last bead, 0–8000 µs every 0.2 µs (the horizon of the README's scaling table, by which the
//! decaying wave has not reached the last bead); and the stiff regime α < 1 (group `stiff`).
//! `cargo bench --bench simulate`.

use criterion::{criterion_group, criterion_main, Criterion};
use granfit::chain::law::Law;
use granfit::chain::material::Material;
use granfit::*;

fn scene_and_request(sens: bool, velocity: bool) -> (Scene, Request) {
    let scene = Scene::paper(Material::steel(), 70, 1.55);
    let req = Request::grid(vec![9, 16, 24, 31, 40, 50, 56, 63], 560.0, 0.2, sens)
        .with_velocity_sensitivity(velocity);
    (scene, req)
}

fn bench(c: &mut Criterion) {
    let p = Params::new(1.74, -4.9);
    let mut g = c.benchmark_group("simulate_70_steel");
    g.sample_size(60);
    for (name, sens, velocity) in [
        ("forward", false, false),
        ("forward+sensitivities", true, false),
        ("forward+sensitivities+velocity", true, true),
    ] {
        let (scene, req) = scene_and_request(sens, velocity);
        let mut sim = Simulator::new(&scene, SimSettings::default()).unwrap();
        g.bench_function(name, |b| b.iter(|| sim.run(p, &req).unwrap()));
    }
    g.finish();
    let mut g = c.benchmark_group("simulate_70_steel_laws");
    g.sample_size(30);
    let (scene, req) = scene_and_request(true, false);
    let mut sim = Simulator::new(&scene, SimSettings::default()).unwrap();
    for (law, theta) in [
        (Law::Laplacian, &[1.74, -4.9][..]),
        (Law::Contact, &[1.5, -9.0]),
        (Law::Dashpot, &[-5.0]),
        (Law::KuwabaraKono, &[0.18]),
    ] {
        let p = Params::of_law(law, theta).unwrap();
        g.bench_function(law.name(), |b| b.iter(|| sim.run(p, &req).unwrap()));
    }
    g.finish();
    let mut g = c.benchmark_group("simulate_long_chain");
    g.sample_size(10);
    let scene = Scene::paper(Material::steel(), 1000, 1.55);
    let req = Request::grid(vec![1000], 8000.0, 0.2, false);
    let mut sim = Simulator::new(&scene, SimSettings::default()).unwrap();
    g.bench_function("dissipative_1000", |b| b.iter(|| sim.run(p, &req).unwrap()));
    g.finish();
}

/// The stiff regime (issue 12): the benchmark scene at (0.5, −100) beside (1.74, −4.9) in the
/// same run (target ≤ 10×), and the 1000-bead 5 m/s cases (sensors 10, 500, 999, until
/// 3000 µs every 5 µs; target ≤ 2 s each), at default settings (the Rosenbrock–W path engages
/// by itself for α < 1).
fn stiff(c: &mut Criterion) {
    let mut g = c.benchmark_group("stiff");
    g.sample_size(10);
    let (scene, req) = scene_and_request(false, false);
    let mut sim = Simulator::new(&scene, SimSettings::default()).unwrap();
    for (name, a, gamma) in [
        ("70_steel_1.74_-4.9", 1.74, -4.9),
        ("70_steel_0.5_-100", 0.5, -100.0),
    ] {
        let p = Params::new(a, gamma);
        g.bench_function(name, |b| b.iter(|| sim.run(p, &req).unwrap()));
    }
    let long = Scene::paper(Material::steel(), 1000, 5.0);
    let req = Request::grid(vec![10, 500, 999], 3000.0, 5.0, false);
    let mut sim = Simulator::new(&long, SimSettings::default()).unwrap();
    for (name, a, gamma) in [
        ("1000_steel_5ms_0.5_-100", 0.5, -100.0),
        ("1000_steel_5ms_0.3_-5", 0.3, -5.0),
    ] {
        let p = Params::new(a, gamma);
        g.bench_function(name, |b| b.iter(|| sim.run(p, &req).unwrap()));
    }
    g.finish();
}

criterion_group!(benches, bench, stiff);
criterion_main!(benches);
