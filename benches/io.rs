//! File I/O benchmarks (issue 12, item 3): parse `data/paper/steel-01.csv` (2800 × 9 numbers)
//! from memory and from its file, write it, and `simulation_csv` of a 2800 × 8 simulation with
//! sensitivities (2800 × 33 numbers). Each is measured beside `baseline/…`, a copy of the code
//! before the fast path (csv records with `str::parse`, `to_string` per number and a
//! `Vec<String>` per row), in the same run. Group `process`: the whole `granfit simulate` of
//! steel-01 (its manifest and recording read, the forward solve at its 2800 × 8 samples, the
//! CSV written), beside `granfit --version` (the process start alone). `cargo bench --bench io`.

use criterion::{criterion_group, criterion_main, Criterion};
use granfit::chain::material::Material;
use granfit::io::{load_paths, load_traces, simulation_csv, Traces};
use granfit::*;
use std::hint::black_box;
use std::path::Path;

/// The old reading hot path: csv byte records, UTF-8 check and `str::parse` per field.
fn baseline_parse(bytes: &[u8]) -> Traces {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let mut record = csv::ByteRecord::new();
    reader.read_byte_record(&mut record).unwrap();
    let names: Vec<String> = record
        .iter()
        .map(|f| std::str::from_utf8(f).unwrap().to_string())
        .collect();
    let beads: Vec<usize> = names[1..]
        .iter()
        .map(|n| n.strip_prefix("bead_").unwrap().parse().unwrap())
        .collect();
    let mut time_us = Vec::new();
    let mut forces = vec![Vec::new(); beads.len()];
    while reader.read_byte_record(&mut record).unwrap() {
        for (i, field) in record.iter().enumerate() {
            let text = std::str::from_utf8(field).unwrap();
            let v: f64 = text.parse().unwrap();
            assert!(v.is_finite());
            if i == 0 {
                time_us.push(v);
            } else {
                forces[i - 1].push(v);
            }
        }
    }
    Traces {
        time_us,
        beads,
        forces,
    }
}

fn baseline_row(w: &mut csv::Writer<Vec<u8>>, fields: impl IntoIterator<Item = String>) {
    w.write_record(fields.into_iter().collect::<Vec<_>>())
        .unwrap();
}

fn baseline_writer() -> csv::Writer<Vec<u8>> {
    csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new())
}

/// The old writer of `Traces::to_csv_string`.
fn baseline_write(t: &Traces) -> String {
    let mut w = baseline_writer();
    let header =
        std::iter::once("time_us".to_string()).chain(t.beads.iter().map(|b| format!("bead_{b}")));
    baseline_row(&mut w, header);
    for (i, x) in t.time_us.iter().enumerate() {
        let forces = t.forces.iter().map(|c| c[i]);
        baseline_row(
            &mut w,
            std::iter::once(*x).chain(forces).map(|x| x.to_string()),
        );
    }
    String::from_utf8(w.into_inner().unwrap()).unwrap()
}

/// The old `simulation_csv` with sensitivities.
fn baseline_simulation_csv(sim: &Simulation) -> String {
    let mut w = baseline_writer();
    let named = |prefix: &'static str| sim.sensors.iter().map(move |b| format!("{prefix}bead_{b}"));
    let dv = sim.dforce_dvelocity.as_ref();
    let header = std::iter::once("time_us".to_string())
        .chain(named(""))
        .chain(named("dalpha_"))
        .chain(named("dgamma_"))
        .chain(dv.into_iter().flat_map(|_| named("dvelocity_")));
    baseline_row(&mut w, header);
    let (da, dg) = (
        sim.dforce_d(LawParam::Alpha).unwrap(),
        sim.dforce_d(LawParam::Gamma).unwrap(),
    );
    let blocks: Vec<_> = [&sim.force, da, dg].into_iter().chain(dv).collect();
    for (i, t) in sim.times_us.iter().enumerate() {
        let values = blocks
            .iter()
            .flat_map(|m| m.row(i).iter().copied().collect::<Vec<_>>());
        baseline_row(
            &mut w,
            std::iter::once(*t).chain(values).map(|x| x.to_string()),
        );
    }
    String::from_utf8(w.into_inner().unwrap()).unwrap()
}

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/paper/steel-01.csv");
    let bytes = std::fs::read(&path).unwrap();
    let traces = Traces::parse_csv(&bytes, &path, 70).unwrap();
    assert_eq!(baseline_parse(&bytes), traces);
    assert_eq!(baseline_write(&traces), traces.to_csv_string().unwrap());

    let scene = Scene::paper(Material::steel(), 70, 1.55);
    let req = Request::grid(vec![9, 16, 24, 31, 40, 50, 56, 63], 559.8, 0.2, true)
        .with_velocity_sensitivity(true);
    let sim = simulate(
        &scene,
        Params::new(1.74, -4.9),
        &req,
        SimSettings::default(),
    )
    .unwrap();
    assert_eq!(sim.times_us.len(), 2800);
    assert_eq!(baseline_simulation_csv(&sim), simulation_csv(&sim).unwrap());

    let mut g = c.benchmark_group("io_steel_01");
    g.sample_size(100);
    g.bench_function("parse_from_memory", |b| {
        b.iter(|| Traces::parse_csv(black_box(&bytes), &path, 70).unwrap())
    });
    g.bench_function("baseline/parse_from_memory", |b| {
        b.iter(|| baseline_parse(black_box(&bytes)))
    });
    g.bench_function("parse_from_file", |b| {
        b.iter(|| load_traces(black_box(&path), 70).unwrap())
    });
    g.bench_function("baseline/parse_from_file", |b| {
        b.iter(|| baseline_parse(&std::fs::read(black_box(&path)).unwrap()))
    });
    g.bench_function("write", |b| {
        b.iter(|| black_box(&traces).to_csv_string().unwrap())
    });
    g.bench_function("baseline/write", |b| {
        b.iter(|| baseline_write(black_box(&traces)))
    });
    g.bench_function("simulation_csv_2800x8_sensitivities", |b| {
        b.iter(|| simulation_csv(black_box(&sim)).unwrap())
    });
    g.bench_function("baseline/simulation_csv_2800x8_sensitivities", |b| {
        b.iter(|| baseline_simulation_csv(black_box(&sim)))
    });
    g.finish();

    // A 500-shot campaign (each shot a 2800 × 8 recording, all steel-01's), against the same
    // 500 shots as a folder of manifests.
    let dir = std::env::temp_dir().join(format!("granfit-bench-campaign-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("manifests")).unwrap();
    std::fs::copy(&path, dir.join("steel-01.csv")).unwrap();
    std::fs::copy(&path, dir.join("manifests/steel-01.csv")).unwrap();
    let mut shots = String::from("name,traces,impact_velocity_m_s\n");
    for i in 0..500 {
        let v = 1.0 + 0.001 * i as f64;
        shots.push_str(&format!("shot-{i:03},steel-01.csv,{v}\n"));
        std::fs::write(
            dir.join(format!("manifests/shot-{i:03}.toml")),
            format!(
                "name = \"shot-{i:03}\"\nmaterial = \"steel\"\nbeads = 70\n\
                 impact_velocity_m_s = {v}\ntraces = \"steel-01.csv\"\n"
            ),
        )
        .unwrap();
    }
    std::fs::write(dir.join("shots.csv"), shots).unwrap();
    let campaign = dir.join("campaign.toml");
    std::fs::write(
        &campaign,
        "shots = \"shots.csv\"\n[defaults]\nmaterial = \"steel\"\nbeads = 70\n",
    )
    .unwrap();
    let folder = dir.join("manifests");
    assert!(load_paths(std::slice::from_ref(&campaign))
        .iter()
        .all(|(_, r)| r.is_ok()));
    let mut g = c.benchmark_group("campaign_500");
    g.sample_size(10);
    g.bench_function("load", |b| {
        b.iter(|| load_paths(black_box(std::slice::from_ref(&campaign))))
    });
    g.bench_function("baseline/load_manifests", |b| {
        b.iter(|| load_paths(black_box(std::slice::from_ref(&folder))))
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);

    // The whole process, as a user runs it (issue 12: ≤ 5 ms).
    let exe = env!("CARGO_BIN_EXE_granfit");
    let manifest = path.with_extension("toml");
    let out = std::env::temp_dir().join(format!("granfit-bench-{}.csv", std::process::id()));
    let run = |args: &[&std::ffi::OsStr]| {
        let status = std::process::Command::new(exe).args(args).status().unwrap();
        assert!(status.success());
    };
    let simulate: Vec<&std::ffi::OsStr> = vec![
        "simulate".as_ref(),
        manifest.as_os_str(),
        "--alpha".as_ref(),
        "1.81".as_ref(),
        "--gamma".as_ref(),
        "-5.58".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ];
    let mut g = c.benchmark_group("process");
    g.sample_size(50);
    g.bench_function("simulate_steel_01", |b| b.iter(|| run(&simulate)));
    g.bench_function("baseline/version", |b| {
        b.iter(|| run(&["--version".as_ref()]))
    });
    g.finish();
    let _ = std::fs::remove_file(&out);
}

criterion_group!(benches, bench);
criterion_main!(benches);
