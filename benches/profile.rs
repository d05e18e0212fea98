//! Profile benchmark (`cargo bench --bench profile`): both profile likelihoods (α and γ, the
//! default 21-point grids, every other parameter re-fitted at each point) of the bundled
//! 70-bead experiment data/paper/steel-01, from the loaded experiment to the report — the
//! issue's target is a median ≤ 2 s.

use criterion::{criterion_group, criterion_main, Criterion};
use granfit::estimate::{profile, FitSettings, ProfileSettings};
use granfit::io::load_manifest;
use std::path::Path;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let m = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/paper/steel-01.toml");
    if !m.is_file() {
        eprintln!(
            "data/paper is missing: nothing to benchmark (run `granfit synth data/paper --paper`)"
        );
        return;
    }
    let exp = load_manifest(&m).unwrap();
    let (settings, grid) = (FitSettings::default(), ProfileSettings::default());
    let mut g = c.benchmark_group("profile");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("steel-01_alpha_gamma", |b| {
        b.iter(|| {
            let r = profile(&exp, &settings, &grid).unwrap();
            assert!(r
                .parameters
                .iter()
                .all(|p| p.interval.iter().all(Option::is_some)));
            r
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
