//! Scan benchmark: a 41 × 41 D/Δ scan of one 70-bead steel experiment (the bundled
//! `data/paper/steel-03`), around its fit as `granfit scan` lays the grid by default.
//! `cargo bench --bench scan`.

use criterion::{criterion_group, criterion_main, Criterion};
use granfit::estimate::studies::scan::{scan_experiment, Axis, ScanSettings};
use granfit::io::load_manifest;
use std::path::Path;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/paper/steel-03.toml");
    let exp = load_manifest(&path).unwrap();
    let alpha = Axis::new(1.3, 2.3, 41);
    let gamma = Axis::new(-7.8, -3.3, 41);
    let mut g = c.benchmark_group("scan");
    g.sample_size(10).measurement_time(Duration::from_secs(25));
    g.bench_function("41x41_steel_70", |b| {
        b.iter(|| scan_experiment(&exp, &alpha, &gamma, &ScanSettings::default(), &|| {}).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
