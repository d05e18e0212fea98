//! Fit benchmarks (`cargo bench --bench fit`), on the bundled synthetic data (data/paper):
//!
//! * `fit/steel-01_file_to_report`: load one 70-bead steel experiment (manifest + 2.8k-row
//!   CSV) and fit it jointly with standard errors — the target is a median ≤ 60 ms;
//! * `fit/ptfe-01_file_to_report`, `fit/brass-01_file_to_report`: the same for PTFE and brass;
//! * `fit/steel-01_fit_trigger`: steel-01 with the trigger offset fitted too (`--fit-trigger`);
//! * `fit/steel-01_velocity_gains_trigger`: steel-01 stating a 2 % velocity sd and
//!   `gain_sd = 0.03`: the impact velocity, 8 gains and the trigger offset fitted with (α, γ)
//!   (target ≤ 3× `steel-01_file_to_report` and ≤ 100 ms);
//! * `compare/steel-01_four_laws`: `granfit compare` of steel-01 — the four dissipation laws
//!   fitted (in parallel) and ranked — target ≤ 0.5 s;
//! * `table/paper_30`: what `granfit table data/paper` computes — the 30 experiments loaded and
//!   fitted in parallel, Table I and a pooled fit per material — target ≤ 1.5 s wall;
//! * `table/paper_30_results` against `table/baseline/paper_30_joint`: the 30 joint fits with
//!   every result written to a `--results` folder, against the same without (target: ≤ 5 %
//!   more).

use criterion::{criterion_group, criterion_main, Criterion};
use granfit::estimate::studies::batch::{fit_stored, run_batch, BatchOptions};
use granfit::estimate::studies::compare::{compare_experiment, CompareSettings};
use granfit::estimate::studies::results::ResultStore;
use granfit::estimate::ParameterSettings;
use granfit::estimate::{fit_experiment, FitSettings};
use granfit::io::load_manifest;
use granfit::io::load_paths;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/paper")
}

fn bench(c: &mut Criterion) {
    let dir = data();
    if !dir.is_dir() {
        eprintln!(
            "data/paper is missing: nothing to benchmark (run `granfit synth data/paper --paper`)"
        );
        return;
    }
    let settings = FitSettings::default();
    let mut g = c.benchmark_group("fit");
    g.sample_size(40).measurement_time(Duration::from_secs(8));
    for name in ["steel-01", "ptfe-01", "brass-01"] {
        let m = dir.join(format!("{name}.toml"));
        g.bench_function(format!("{name}_file_to_report"), |b| {
            b.iter(|| {
                let e = load_manifest(&m).unwrap();
                let r = fit_experiment(&e, &settings).unwrap();
                assert!(r.alpha().std.is_some());
                r
            })
        });
    }
    let trigger = FitSettings {
        parameters: ParameterSettings {
            fit_trigger: true,
            ..Default::default()
        },
        ..FitSettings::default()
    };
    let m = dir.join("steel-01.toml");
    g.bench_function("steel-01_fit_trigger", |b| {
        b.iter(|| {
            let e = load_manifest(&m).unwrap();
            let r = fit_experiment(&e, &trigger).unwrap();
            assert!(r.trigger_offset().is_some_and(|t| t.std.is_some()));
            r
        })
    });
    let nuisances = FitSettings {
        parameters: ParameterSettings {
            fit_trigger: true,
            ..Default::default()
        },
        ..FitSettings::default()
    };
    g.bench_function("steel-01_velocity_gains_trigger", |b| {
        b.iter(|| {
            let mut e = load_manifest(&m).unwrap();
            e.impact_velocity_sd_m_s = Some(0.02 * e.chain.impact_velocity_m_s);
            e.calibration.gain_sd = Some(0.03);
            let r = fit_experiment(&e, &nuisances).unwrap();
            assert_eq!(r.parameters.len(), 2 + 1 + 1 + 8);
            assert!(r.nuisances[0].velocity_m_s.std.is_some());
            r
        })
    });
    g.finish();
    let mut g = c.benchmark_group("compare");
    g.sample_size(20).measurement_time(Duration::from_secs(10));
    let laws = CompareSettings::default();
    g.bench_function("steel-01_four_laws", |b| {
        b.iter(|| {
            let e = load_manifest(&m).unwrap();
            let c = compare_experiment(&e, &laws);
            assert_eq!(c.laws.len(), 4);
            assert!(c.laws.iter().all(|l| l.fit.is_ok()));
            c
        })
    });
    g.finish();
    let mut g = c.benchmark_group("table");
    g.sample_size(10).measurement_time(Duration::from_secs(15));
    let opts = BatchOptions {
        paper: false,
        pooled: true,
    };
    g.bench_function("paper_30", |b| {
        b.iter(|| {
            let r = run_batch(std::slice::from_ref(&dir), &settings, &opts, &|_| {});
            assert_eq!(r.entries.len(), 30);
            assert_eq!(r.rows().len(), 3);
            r
        })
    });
    let joint = BatchOptions {
        paper: false,
        pooled: false,
    };
    let store = ResultStore {
        dir: std::env::temp_dir().join(format!("granfit-bench-results-{}", std::process::id())),
        resume: false,
    };
    let table = |store: Option<&ResultStore>| {
        let loaded = load_paths(std::slice::from_ref(&dir));
        let r = fit_stored(loaded, &settings, &joint, store, &|_| {});
        assert_eq!(r.fit_errors() + r.load_errors(), 0);
        r
    };
    g.bench_function("paper_30_results", |b| b.iter(|| table(Some(&store))));
    g.bench_function("baseline/paper_30_joint", |b| b.iter(|| table(None)));
    g.finish();
    let _ = std::fs::remove_dir_all(&store.dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
