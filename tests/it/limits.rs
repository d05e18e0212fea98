//! Oversized or degenerate requests are refused before any work (issue 12, item 4): the binary
//! exits 2 within a second naming the flag and its value, and the library returns the typed
//! [`LimitError`]; a request exactly at a limit is accepted.

use granfit::chain::simulate::{Request, SimError, SimSettings, Simulator};
use granfit::estimate::studies::scan::{scan_experiment, Axis, ExperimentScanError, ScanSettings};
use granfit::estimate::FitSettings;
use granfit::estimate::SolverSettings;
use granfit::io::load_manifest;
use granfit::io::synth::{SynthError, SynthSettings, SynthSpec};
use granfit::limits::{self, LimitError, MAX_VALUES};
use granfit::{Params, Scene};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn manifest() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/paper/steel-01.toml")
}

/// Runs the binary; exit code, stderr and how long it took.
fn granfit(args: &[&str]) -> (i32, String, Duration) {
    let start = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_granfit"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        start.elapsed(),
    )
}

fn refused(args: &[&str], needles: &[&str]) {
    let (code, err, took) = granfit(args);
    assert_eq!(code, 2, "{args:?}: exit {code}, stderr {err}");
    assert!(took < Duration::from_secs(1), "{args:?} took {took:?}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: {n:?} not in {err}");
    }
}

#[test]
fn cli_refuses_oversized_requests_at_once() {
    let m = manifest();
    let m = m.to_str().unwrap();
    let out = std::env::temp_dir().join(format!("granfit-limits-{}", std::process::id()));
    let out_csv = out.with_extension("csv");
    let o = out_csv.to_str().unwrap();
    let sim = [
        "simulate", m, "--alpha", "1.74", "--gamma", "-4.9", "--out", o,
    ];
    let with = |extra: &[&'static str]| -> Vec<String> {
        sim.iter()
            .map(|s| s.to_string())
            .chain(extra.iter().map(|s| s.to_string()))
            .collect()
    };
    let run = |extra: &[&'static str], needles: &[&str]| {
        let args = with(extra);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        refused(&args, needles);
    };
    run(
        &["--sensors", "9,16,24", "--until-us", "1e12"],
        &[
            "--until-us 1e12",
            "--step-us 0.2",
            "5.000e12 samples × 3 columns",
            "1e8 values",
        ],
    );
    run(
        &["--sensors", "9", "--until-us", "1e300"],
        &["--until-us 1e300", "at most 1e8 values"],
    );
    run(
        &[
            "--sensors",
            "9",
            "--until-us",
            "1e3",
            "--step-us",
            "1e-6",
            "--sensitivities",
        ],
        &["--step-us 1e-6", "× 4 columns"],
    );
    run(&["--rtol", "1e-300"], &["--rtol 1e-300", "1e-14"]);
    run(&["--rtol", "NaN"], &["--rtol NaN"]);

    let dir = out.with_extension("synth");
    let d = dir.to_str().unwrap();
    let synth = |extra: &[&str], needles: &[&str]| {
        let mut args = vec![
            "synth",
            d,
            "--material",
            "steel",
            "--velocity",
            "1",
            "--alpha",
            "1.74",
            "--gamma",
            "-4.9",
        ];
        args.extend_from_slice(extra);
        refused(&args, needles);
    };
    synth(&["--step-us", "1e-9"], &["--step-us 1e-9", "0.001 µs"]);
    synth(
        &["--step-us", "0.001", "--record-us", "1e5"],
        &[
            "--record-us 100000 with --step-us 0.001",
            "at most 1e8 values",
        ],
    );
    synth(&["--beads", "100000000"], &["--beads 100000000", "1000000"]);
    synth(&["--rtol", "1e-15"], &["--rtol 1e-15"]);

    refused(&["fit", m, "--rtol", "1e-300"], &["--rtol 1e-300", "1e-14"]);
    refused(
        &["fit", m, "--final-rtol", "1e-15"],
        &["--final-rtol 1e-15"],
    );
    refused(
        &["fit", m, "--max-iterations", "100000"],
        &["--max-iterations 100000", "at most 1000"],
    );
    let scan_out = out.with_extension("scan");
    let s = scan_out.to_str().unwrap();
    refused(
        &[
            "scan",
            m,
            "--alpha",
            "1:2:100000",
            "--gamma",
            "-6:-4:100000",
            "--out",
            s,
        ],
        &[
            "--alpha 1:2:100000 --gamma -6:-4:100000",
            "1.000e10 grid points",
            "100000",
        ],
    );
    refused(
        &["scan", m, "--gamma", "-6:-4:100000", "--out", s],
        &["--gamma -6:-4:100000", "4100000 grid points"],
    );
    refused(
        &["scan", m, "--rtol", "1e-20", "--out", s],
        &["--rtol 1e-20"],
    );
    assert!(!scan_out.exists(), "a refused scan made its folder");
    assert!(!dir.exists(), "a refused synth made its folder");
    assert!(!out_csv.exists(), "a refused simulation wrote its output");
}

#[test]
fn library_returns_typed_errors() {
    // Grids: refused before allocation.
    let e = Request::try_grid(vec![9, 16, 24], 1e12, 0.2, false).unwrap_err();
    assert!(
        matches!(
            &e,
            SimError::Limit(LimitError::TooManyValues { columns: 3, .. })
        ),
        "{e:?}"
    );
    let e = Request::try_grid(vec![9], 1e300, 0.2, true).unwrap_err();
    assert!(matches!(
        &e,
        SimError::Limit(LimitError::TooManyValues { columns: 3, .. })
    ));
    // Exactly at the limit: 1e8 samples of one sensor (0..=99_999_999 µs every 1 µs) passes the
    // check (not built here: 800 MB); one more is refused.
    assert!(limits::check_values("x", MAX_VALUES as f64, 1).is_ok());
    assert_eq!(limits::grid_samples(99_999_999.0, 1.0), MAX_VALUES as f64);
    assert!(limits::check_values("x", limits::grid_samples(1e8, 1.0), 1).is_err());
    let ok = Request::try_grid(vec![9], 1000.0, 0.2, false).unwrap();
    assert_eq!(ok.times_us.len(), 5001);
    assert_eq!(ok, Request::grid(vec![9], 1000.0, 0.2, false));

    // Tolerances.
    let scene = Scene::paper(granfit::chain::material::Material::steel(), 70, 1.0);
    let tight = SimSettings {
        rtol: 1e-300,
        ..Default::default()
    };
    assert!(matches!(
        Simulator::new(&scene, tight),
        Err(SimError::Limit(LimitError::Rtol { .. }))
    ));
    let at = SimSettings {
        rtol: limits::MIN_RTOL,
        ..Default::default()
    };
    assert!(Simulator::new(&scene, at).is_ok());

    // A request of too many values, built by hand, is refused by check_request.
    let sim = Simulator::new(&scene, SimSettings::default()).unwrap();
    let big = Request {
        sensors: (1..=70).collect(),
        times_us: (0..2_000_000).map(|i| i as f64).collect(),
        sensitivities: true,
        velocity_sensitivity: true,
        contacts: vec![],
    };
    assert!(matches!(
        sim.check_request(&big),
        Err(SimError::Limit(LimitError::TooManyValues {
            columns: 280,
            ..
        }))
    ));

    // Fit settings.
    let fit = FitSettings {
        solver: SolverSettings {
            rtol: 1e-300,
            ..Default::default()
        },
        ..Default::default()
    };
    assert!(matches!(
        fit.solver.check_limits(),
        Err(LimitError::Rtol { .. })
    ));
    assert!(fit.validate().is_err());
    let fit = FitSettings {
        solver: SolverSettings {
            max_iterations: limits::MAX_ITERATIONS + 1,
            ..Default::default()
        },
        ..Default::default()
    };
    assert!(matches!(
        fit.solver.check_limits(),
        Err(LimitError::Iterations { .. })
    ));
    let fit = FitSettings {
        solver: SolverSettings {
            max_iterations: limits::MAX_ITERATIONS,
            rtol: 1e-6,
            final_rtol: limits::MIN_RTOL,
            ..Default::default()
        },
        ..Default::default()
    };
    assert!(fit.validate().is_ok());

    // Scan grid: refused before any simulation.
    let exp = load_manifest(&manifest()).unwrap();
    let (a, g) = (Axis::new(1.0, 2.0, 100_000), Axis::new(-6.0, -4.0, 100_000));
    let e = scan_experiment(&exp, &a, &g, &ScanSettings::default(), &|| {}).unwrap_err();
    assert!(
        matches!(e, ExperimentScanError::Limit(LimitError::ScanPoints { .. })),
        "{e:?}"
    );
    assert!(Axis::check_grid(&Axis::new(1.0, 2.0, 100), &Axis::new(-6.0, -4.0, 1000)).is_ok());
    assert!(Axis::check_grid(&Axis::new(1.0, 2.0, 101), &Axis::new(-6.0, -4.0, 1000)).is_err());

    // Synthesis.
    let s = SynthSettings {
        step_us: 1e-9,
        ..Default::default()
    };
    assert!(matches!(
        s.validate(),
        Err(SynthError::Limit(LimitError::Step { .. }))
    ));
    let at = SynthSettings {
        step_us: limits::MIN_STEP_US,
        ..Default::default()
    };
    assert!(at.validate().is_ok());
    let mut spec = SynthSpec::paper("x", granfit::chain::material::Material::steel(), 1.0);
    spec.chain.beads = limits::MAX_BEADS + 1;
    assert!(matches!(
        spec.validate(),
        Err(SynthError::Limit(LimitError::Beads { .. }))
    ));
    let s = SynthSettings {
        step_us: 0.001,
        record_us: Some(1e5),
        ..Default::default()
    };
    let spec = SynthSpec::paper("x", granfit::chain::material::Material::steel(), 1.0);
    let e = granfit::io::synth::synthesize(&spec, Params::new(1.74, -4.9), &s).unwrap_err();
    assert!(
        matches!(
            e,
            SynthError::Limit(LimitError::TooManyValues { columns: 8, .. })
        ),
        "{e:?}"
    );
}
