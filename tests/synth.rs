//! Synthetic experiments (`granfit::synth`, `granfit synth`): determinism, fidelity to the
//! truth, white noise, no overwriting, and the bundled `data/paper/` programme.

use granfit::io::synth::{
    paper_programme, synthesize, write, OutputPaths, SynthError, SynthSettings, SynthSpec, Truth,
    PAPER_SENSORS, PAPER_TABLE_I, PAPER_VELOCITIES,
};
use granfit::io::{load_manifest, load_paths, ChainSpec};
use granfit::material::Material;
use granfit::{Params, Request, SimSettings, Simulator};
use std::path::{Path, PathBuf};
use std::process::Command;

const STEEL: Params = Params {
    alpha: 1.81,
    gamma: -5.58,
};

/// A fresh, empty folder under cargo's temporary folder for tests, removed when dropped.
struct Tmp(PathBuf);

impl std::ops::Deref for Tmp {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn tmp(tag: &str) -> Tmp {
    let d =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("synth-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Tmp(d)
}

fn bundled() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/paper")
}

fn make(dir: &Path, spec: &SynthSpec, p: Params, s: &SynthSettings) -> (OutputPaths, Truth) {
    let (exp, truth) = synthesize(spec, p, s).unwrap();
    (write(dir, &exp, &truth, false).unwrap(), truth)
}

/// A written experiment against its truth: per sensor, the recording minus the gain times the
/// clean signal (simulated at the truth's parameters and true times): baseline + noise.
struct Residuals {
    truth: Truth,
    /// `offset[k][i]` = recorded − gain·clean (baseline + noise).
    offset: Vec<Vec<f64>>,
    clean: Vec<Vec<f64>>,
    recorded: Vec<Vec<f64>>,
}

fn residuals(manifest: &Path) -> Residuals {
    let exp = load_manifest(manifest).unwrap();
    let truth = Truth::load(&Truth::path_for_manifest(manifest)).unwrap();
    let tr = exp.traces.clone().unwrap();
    let req = Request {
        sensors: tr.beads.clone(),
        times_us: tr
            .time_us
            .iter()
            .map(|t| t + truth.settings.trigger_offset_us)
            .collect(),
        sensitivities: false,
        velocity_sensitivity: false,
        contacts: vec![],
    };
    let settings = SimSettings {
        rtol: truth.settings.rtol,
        ..Default::default()
    };
    let sim = Simulator::new(&exp.scene(), settings)
        .unwrap()
        .run(truth.params(), &req)
        .unwrap();
    let mut offset = Vec::new();
    let mut clean = Vec::new();
    for (k, (bead, rec)) in tr.iter().enumerate() {
        let st = &truth.sensors[k];
        assert_eq!(st.bead, bead);
        let c: Vec<f64> = sim.force.column(k).iter().copied().collect();
        offset.push(rec.iter().zip(&c).map(|(r, c)| r - st.gain * c).collect());
        clean.push(c);
    }
    Residuals {
        truth,
        offset,
        clean,
        recorded: tr.forces,
    }
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

fn std_dev(x: &[f64]) -> f64 {
    let m = mean(x);
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// Lag-k autocorrelation.
fn autocorr(x: &[f64], lag: usize) -> f64 {
    let m = mean(x);
    let den: f64 = x.iter().map(|v| (v - m).powi(2)).sum();
    let num: f64 = x.windows(lag + 1).map(|w| (w[0] - m) * (w[lag] - m)).sum();
    num / den
}

fn corr(x: &[f64], y: &[f64]) -> f64 {
    let (mx, my) = (mean(x), mean(y));
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    sxy / (sxx * syy).sqrt()
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn realistic() -> SynthSettings {
    SynthSettings {
        gain_sd: 0.03,
        baseline_n: 0.25,
        baseline_sd_n: 0.1,
        trigger_offset_us: 3.4,
        seed: 7,
        ..Default::default()
    }
}

#[test]
fn same_seed_same_bytes_other_seed_other_noise() {
    let spec = SynthSpec::paper("steel-x", Material::steel(), 1.55);
    let s = realistic();
    let (det_a, det_b) = (tmp("det-a"), tmp("det-b"));
    let (a, ta) = make(&det_a, &spec, STEEL, &s);
    let (b, tb) = make(&det_b, &spec, STEEL, &s);
    for (pa, pb) in a.all().into_iter().zip(b.all()) {
        assert_eq!(bytes(pa), bytes(pb), "{} differs", pa.display());
    }
    assert_eq!(ta, tb);

    let other = SynthSettings { seed: 8, ..s };
    let det_c = tmp("det-c");
    let (c, tc) = make(&det_c, &spec, STEEL, &other);
    assert_ne!(bytes(&a.traces), bytes(&c.traces));
    assert_eq!(bytes(&a.manifest), bytes(&c.manifest));
    assert_eq!(tc.samples, ta.samples);
    assert_eq!(tc.noise_sigma_n, ta.noise_sigma_n);
    for (x, y) in ta.sensors.iter().zip(&tc.sensors) {
        assert_ne!(x.gain, y.gain);
        assert_ne!(x.baseline_n, y.baseline_n);
    }
    // The noise itself differs, sample by sample: the two noise series are uncorrelated.
    let (ra, rc) = (residuals(&a.manifest), residuals(&c.manifest));
    for (x, y) in ra.offset.iter().zip(&rc.offset) {
        assert!(corr(x, y).abs() < 0.1, "noise of seeds 7 and 8 correlates");
        assert!(x.iter().zip(y).filter(|(p, q)| p == q).count() < x.len() / 20);
    }

    // Switching the gain error off leaves the noise stream as it was.
    let plain = SynthSettings {
        gain_sd: 0.0,
        baseline_sd_n: 0.0,
        ..s
    };
    let det_d = tmp("det-d");
    let (d, _) = make(&det_d, &spec, STEEL, &plain);
    let rd = residuals(&d.manifest);
    for (x, y) in ra.offset.iter().zip(&rd.offset) {
        let (mx, my) = (mean(x), mean(y));
        let worst = x
            .iter()
            .zip(y)
            .map(|(p, q)| ((p - mx) - (q - my)).abs())
            .fold(0.0, f64::max);
        assert!(worst < 2e-4, "noise changed with the gain setting: {worst}");
    }
}

#[test]
fn reproduces_the_clean_signal_within_the_noise() {
    let dir = tmp("fidelity");
    let spec = SynthSpec::paper("steel-f", Material::steel(), 1.77);
    let s = realistic();
    let (paths, truth) = make(&dir, &spec, STEEL, &s);
    let r = residuals(&paths.manifest);
    assert_eq!(r.truth, truth);
    let sigma = truth.noise_sigma_n;
    let clean_peak = r.clean.iter().flatten().copied().fold(0.0, f64::max);
    assert!((truth.clean_peak_n - clean_peak).abs() < 1e-9 * clean_peak);
    assert!((sigma - 0.01 * clean_peak).abs() < 1e-12);

    let mut pooled = Vec::new();
    for (k, off) in r.offset.iter().enumerate() {
        let st = &truth.sensors[k];
        let n = off.len() as f64;
        // Mean of recorded − gain·clean is the sensor's baseline.
        let m = mean(off);
        assert!(
            (m - st.baseline_n).abs() < 5.0 * sigma / n.sqrt(),
            "bead {}: mean {m} vs baseline {}",
            st.bead,
            st.baseline_n
        );
        // The slope of the recording on the clean signal is the sensor's gain.
        let (rec, c) = (&r.recorded[k], &r.clean[k]);
        let (mc, mr) = (mean(c), mean(rec));
        let sxx: f64 = c.iter().map(|x| (x - mc).powi(2)).sum();
        let slope = c
            .iter()
            .zip(rec)
            .map(|(x, y)| (x - mc) * (y - mr))
            .sum::<f64>()
            / sxx;
        let se = sigma / sxx.sqrt();
        assert!(
            (slope - st.gain).abs() < 5.0 * se,
            "bead {}: slope {slope} vs gain {} (se {se})",
            st.bead,
            st.gain
        );
        pooled.extend(off.iter().map(|v| v - st.baseline_n));
    }
    assert!(truth.sensors.iter().any(|s| (s.gain - 1.0).abs() > 0.01));
    let ratio = std_dev(&pooled) / sigma;
    assert!((ratio - 1.0).abs() < 0.05, "residual std / σ = {ratio}");
    assert!(mean(&pooled).abs() < 4.0 * sigma / (pooled.len() as f64).sqrt());
    // Gaussian: 4.55% beyond 2σ, 0.27% beyond 3σ.
    let beyond = |c: f64| pooled.iter().filter(|v| v.abs() > c * sigma).count() as f64;
    let nn = pooled.len() as f64;
    assert!((beyond(2.0) / nn - 0.0455).abs() < 0.006);
    assert!((beyond(3.0) / nn - 0.0027).abs() < 0.0015);
}

#[test]
fn noise_is_white() {
    let dir = tmp("white");
    let spec = SynthSpec::paper("steel-w", Material::steel(), 1.04);
    let s = SynthSettings {
        seed: 11,
        ..realistic()
    };
    let (paths, truth) = make(&dir, &spec, STEEL, &s);
    let r = residuals(&paths.manifest);
    let noise: Vec<Vec<f64>> = r
        .offset
        .iter()
        .zip(&truth.sensors)
        .map(|(o, st)| o.iter().map(|v| v - st.baseline_n).collect())
        .collect();
    for lag in 1..=5 {
        let rho: Vec<f64> = noise.iter().map(|x| autocorr(x, lag)).collect();
        let pooled = mean(&rho);
        assert!(pooled.abs() < 0.05, "lag {lag}: mean ρ = {pooled}");
        for (k, r) in rho.iter().enumerate() {
            assert!(r.abs() < 0.1, "lag {lag}, sensor {k}: ρ = {r}");
        }
    }
    // Independent between sensors too.
    for i in 0..noise.len() {
        for j in i + 1..noise.len() {
            let c = corr(&noise[i], &noise[j]);
            assert!(c.abs() < 0.1, "sensors {i} and {j}: correlation {c}");
        }
    }
}

#[test]
fn clean_signal_is_the_papers_reference() {
    // The reference figures of the model document, `docs/model.md`: steel, (1.81, -5.58), 1.77 m/s.
    let peaks = [51.43, 44.73, 38.53, 34.07, 29.36, 25.15, 23.03, 20.87];
    let times = [63.0, 111.0, 166.0, 216.0, 281.0, 356.0, 402.0, 456.0];
    let spec = SynthSpec::paper("ref", Material::steel(), 1.77);
    let (_, truth) = synthesize(&spec, STEEL, &SynthSettings::default()).unwrap();
    for (k, st) in truth.sensors.iter().enumerate() {
        assert_eq!(st.bead, PAPER_SENSORS[k]);
        assert!((st.clean_peak_n - peaks[k]).abs() < 0.01, "{st:?}");
        assert!((st.clean_peak_time_us - times[k]).abs() <= 0.6, "{st:?}");
    }
    assert!((truth.clean_peak_n - 51.43).abs() < 0.01);
}

#[test]
fn default_record_is_last_pulse_plus_100_us() {
    let spec = SynthSpec::paper("len", Material::brass(), 1.40);
    let p = Params::new(1.85, -6.84);
    let (exp, t0) = synthesize(&spec, p, &SynthSettings::default()).unwrap();
    let last = t0.sensors.last().unwrap();
    assert_eq!(last.bead, 63);
    let want = last.clean_peak_time_us + 100.0;
    assert!(
        (t0.record_us - want).abs() < 0.2 + 1e-9,
        "{} vs {want}",
        t0.record_us
    );
    let times = &exp.traces.as_ref().unwrap().time_us;
    assert_eq!(*times.last().unwrap(), t0.record_us);
    assert_eq!(times.len(), t0.samples);
    assert_eq!(times[1], 0.2);
    assert!(t0.settings.record_us.is_none());

    // A late trigger: every pulse appears earlier in the file, and the record is shorter.
    let late = SynthSettings {
        trigger_offset_us: 5.0,
        ..Default::default()
    };
    let (_, t5) = synthesize(&spec, p, &late).unwrap();
    for (a, b) in t0.sensors.iter().zip(&t5.sensors) {
        assert!((a.clean_peak_time_us - 5.0 - b.clean_peak_time_us).abs() < 0.2 + 1e-9);
    }
    assert!((t0.record_us - 5.0 - t5.record_us).abs() < 0.2 + 1e-9);

    // An explicit length on a coarser grid.
    let fixed = SynthSettings {
        step_us: 0.5,
        record_us: Some(300.0),
        ..Default::default()
    };
    let (exp, t) = synthesize(&spec, p, &fixed).unwrap();
    assert_eq!(t.samples, 601);
    let tr = exp.traces.unwrap();
    assert_eq!(tr.time_us[3], 1.5);
    assert_eq!(*tr.time_us.last().unwrap(), 300.0);
}

#[test]
fn refuses_to_overwrite_without_force() {
    let dir = tmp("overwrite");
    let spec = SynthSpec::paper("steel-o", Material::steel(), 0.79);
    let (exp, truth) = synthesize(&spec, STEEL, &SynthSettings::default()).unwrap();
    let paths = write(&dir, &exp, &truth, false).unwrap();
    let before: Vec<Vec<u8>> = paths.all().iter().map(|p| bytes(p)).collect();

    let other = SynthSettings {
        seed: 99,
        ..Default::default()
    };
    let (exp2, truth2) = synthesize(&spec, STEEL, &other).unwrap();
    match write(&dir, &exp2, &truth2, false) {
        Err(SynthError::Exists(p)) => assert_eq!(p, paths.manifest),
        other => panic!("expected Exists, got {other:?}"),
    }
    let after: Vec<Vec<u8>> = paths.all().iter().map(|p| bytes(p)).collect();
    assert_eq!(before, after, "a refused write changed a file");

    write(&dir, &exp2, &truth2, true).unwrap();
    assert_ne!(bytes(&paths.traces), before[1]);
    assert_eq!(Truth::load(&paths.truth).unwrap().seed, 99);

    // Any one of the three files blocks the write, and nothing is written.
    let lone = tmp("overwrite-lone");
    std::fs::write(lone.join("steel-o.truth.json"), "{}").unwrap();
    assert!(matches!(
        write(&lone, &exp, &truth, false),
        Err(SynthError::Exists(_))
    ));
    assert!(!lone.join("steel-o.toml").exists());
    assert!(!lone.join("steel-o.csv").exists());
}

#[test]
fn settings_and_specs_are_validated() {
    let ok = SynthSettings::default();
    ok.validate().unwrap();
    let bad: Vec<(&str, SynthSettings)> = vec![
        ("step_us", SynthSettings { step_us: 0.0, ..ok }),
        (
            "step_us",
            SynthSettings {
                step_us: f64::NAN,
                ..ok
            },
        ),
        (
            "record_us",
            SynthSettings {
                record_us: Some(-1.0),
                ..ok
            },
        ),
        (
            "record_us",
            SynthSettings {
                record_us: Some(0.1),
                ..ok
            },
        ),
        (
            "noise_frac",
            SynthSettings {
                noise_frac: -0.01,
                ..ok
            },
        ),
        (
            "noise_frac",
            SynthSettings {
                noise_frac: 1.0,
                ..ok
            },
        ),
        (
            "gain_sd",
            SynthSettings {
                gain_sd: -0.1,
                ..ok
            },
        ),
        ("gain_sd", SynthSettings { gain_sd: 0.5, ..ok }),
        (
            "baseline_n",
            SynthSettings {
                baseline_n: f64::INFINITY,
                ..ok
            },
        ),
        (
            "baseline_sd_n",
            SynthSettings {
                baseline_sd_n: -1.0,
                ..ok
            },
        ),
        (
            "trigger_offset_us",
            SynthSettings {
                trigger_offset_us: f64::NAN,
                ..ok
            },
        ),
        (
            "resolution_n",
            SynthSettings {
                resolution_n: -1e-4,
                ..ok
            },
        ),
        ("rtol", SynthSettings { rtol: 0.0, ..ok }),
    ];
    for (field, s) in bad {
        match s.validate() {
            Err(SynthError::Invalid { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: expected Invalid, got {other:?}"),
        }
        let spec = SynthSpec::paper("v", Material::steel(), 1.0);
        assert!(synthesize(&spec, STEEL, &s).is_err());
    }
    let spec = SynthSpec::paper("v", Material::steel(), 1.0);
    let bad_specs = [
        SynthSpec {
            sensors: vec![9, 71],
            ..spec.clone()
        },
        SynthSpec {
            sensors: vec![9, 9],
            ..spec.clone()
        },
        SynthSpec {
            sensors: vec![],
            ..spec.clone()
        },
        SynthSpec {
            name: "../evil".into(),
            ..spec.clone()
        },
        SynthSpec {
            chain: ChainSpec {
                impact_velocity_m_s: -1.0,
                ..spec.chain.clone()
            },
            ..spec.clone()
        },
    ];
    for s in bad_specs {
        assert!(synthesize(&s, STEEL, &ok).is_err(), "{s:?}");
    }
    assert!(synthesize(&spec, Params::new(0.0, -1.0), &ok).is_err());
}

fn granfit(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_granfit"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cli_writes_refuses_and_rejects_bad_values() {
    let dir = tmp("cli");
    let d = dir.to_str().unwrap();
    let base = [
        "synth",
        d,
        "--material",
        "steel",
        "--beads",
        "30",
        "--sensors",
        "5,10,20",
        "--velocity",
        "1.2",
        "--alpha",
        "1.5",
        "--gamma",
        "-4",
        "--name",
        "c1",
        "--gain-sd",
        "0.02",
        "--baseline-sd-n",
        "0.01",
        "--baseline-n",
        "-0.1",
        "--trigger-offset-us",
        "-2",
    ];
    let (code, out, err) = granfit(&base);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("c1.toml"), "{out}");
    let exp = load_manifest(&dir.join("c1.toml")).unwrap();
    assert_eq!(exp.chain.beads, 30);
    assert_eq!(exp.sensors(), &[5, 10, 20]);
    let truth = Truth::load(&dir.join("c1.truth.json")).unwrap();
    assert_eq!((truth.alpha, truth.gamma), (1.5, -4.0));
    assert_eq!(truth.settings.baseline_n, -0.1);
    assert_eq!(truth.settings.trigger_offset_us, -2.0);
    let csv = bytes(&dir.join("c1.csv"));

    // Again: refused, exit 2, nothing changed; with --force: written.
    let (code, _, err) = granfit(&[&base[..], &["--seed", "5"]].concat());
    assert_eq!(code, 2);
    assert!(err.contains("exists") && err.contains("--force"), "{err}");
    assert_eq!(bytes(&dir.join("c1.csv")), csv);
    let (code, _, err) = granfit(&[&base[..], &["--seed", "5", "--force"]].concat());
    assert_eq!(code, 0, "{err}");
    assert_ne!(bytes(&dir.join("c1.csv")), csv);

    // Defaults: 70 beads, the paper's sensors, a name from material and velocity.
    let (code, _, err) = granfit(&[
        "synth",
        d,
        "--material",
        "brass",
        "--velocity",
        "1.04",
        "--alpha",
        "1.85",
        "--gamma",
        "-6.84",
    ]);
    assert_eq!(code, 0, "{err}");
    let exp = load_manifest(&dir.join("brass-1p04.toml")).unwrap();
    assert_eq!((exp.chain.beads, exp.chain.wall), (70, true));
    assert_eq!(exp.sensors(), &PAPER_SENSORS);

    // From a scene manifest; the scene file itself is never an output.
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenes/steel-70.toml");
    let s = scene.to_str().unwrap();
    let (code, _, err) = granfit(&[
        "synth",
        d,
        "--scene",
        s,
        "--alpha",
        "1.81",
        "--gamma",
        "-5.58",
        "--name",
        "fromscene",
        "--sensors",
        "9,63",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        load_manifest(&dir.join("fromscene.toml"))
            .unwrap()
            .chain
            .impact_velocity_m_s,
        1.77
    );
    let scenes = scene.parent().unwrap().to_str().unwrap();
    let (code, _, err) = granfit(&[
        "synth", scenes, "--scene", s, "--alpha", "1.81", "--gamma", "-5.58", "--name", "steel-70",
        "--force",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("input"), "{err}");

    // Bad values: exit 2, the message names the value.
    let cases: &[(&[&str], &str)] = &[
        (&["--noise", "-0.1"], "--noise -0.1"),
        (&["--step-us", "0"], "--step-us 0"),
        (&["--gain-sd", "0.9"], "--gain-sd 0.9"),
        (&["--record-us", "-5"], "--record-us -5"),
        (&["--resolution-n", "-1"], "--resolution-n -1"),
        (&["--rtol", "2"], "--rtol 2"),
        (&["--sensors", "5,99"], "--sensors 99"),
        (&["--sensors", "5,5"], "--sensors 5"),
        (&["--baseline-sd-n", "-1"], "--baseline-sd-n -1"),
        (&["--trigger-offset-us", "inf"], "--trigger-offset-us inf"),
        (&["--radius-mm", "-2"], "--radius-mm -2"),
        (&["--beads", "0"], "--beads 0"),
        (&["--name", "a/b"], "--name \"a/b\""),
    ];
    for (extra, needle) in cases {
        let minimal = [
            "synth",
            d,
            "--material",
            "steel",
            "--velocity",
            "1",
            "--alpha",
            "1.5",
            "--gamma",
            "-3",
            "--force",
        ];
        let args = [&minimal[..], extra].concat();
        let (code, _, err) = granfit(&args);
        assert_eq!(code, 2, "{extra:?}: {err}");
        assert!(err.contains(needle), "{extra:?}: {err}");
    }
    let single = |m: &str, v: &str, a: &str, g: &str| {
        granfit(&[
            "synth",
            d,
            "--material",
            m,
            "--velocity",
            v,
            "--alpha",
            a,
            "--gamma",
            g,
            "--force",
        ])
    };
    for ((code, _, err), needle) in [
        (single("wood", "1", "1.5", "-3"), "wood"),
        (single("steel", "-1", "1.5", "-3"), "--velocity -1"),
        (single("steel", "0", "1.5", "-3"), "--velocity 0"),
        (single("steel", "1", "0", "-3"), "alpha"),
        (single("steel", "1", "1.5", "nan"), "gamma"),
    ] {
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(needle), "{needle}: {err}");
    }
    // --paper takes no scene options.
    let (code, _, _) = granfit(&["synth", d, "--paper", "--alpha", "1"]);
    assert_eq!(code, 2);
}

#[test]
fn paper_programme_is_the_papers() {
    let p = paper_programme(1);
    assert_eq!(p.len(), 30);
    for (i, e) in p.iter().enumerate() {
        let (material, alpha, gamma) = PAPER_TABLE_I[i / 10];
        assert_eq!(e.spec.name, format!("{material}-{:02}", i % 10 + 1));
        assert_eq!(e.spec.chain.material.name, material);
        assert_eq!(e.params, Params::new(alpha, gamma));
        assert_eq!(e.spec.chain.impact_velocity_m_s, PAPER_VELOCITIES[i % 10]);
        assert_eq!(e.spec.chain.beads, 70);
        assert!(e.spec.chain.wall);
        assert_eq!(e.spec.sensors, PAPER_SENSORS);
    }
    let mut seeds: Vec<u64> = p.iter().map(|e| e.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    assert_eq!(seeds.len(), 30, "seeds must differ between experiments");
    assert_eq!(paper_programme(1), p, "seeds are deterministic");
    assert_ne!(paper_programme(2)[0].seed, p[0].seed);
}

#[test]
fn bundled_data_loads_and_matches_its_truth() {
    let dir = bundled();
    let loaded = load_paths(std::slice::from_ref(&dir));
    assert_eq!(loaded.len(), 30, "data/paper should hold 30 manifests");
    let programme = paper_programme(1);
    let mut total = 0u64;
    let mut names: Vec<&str> = Vec::new();
    for (path, exp) in &loaded {
        let exp = exp
            .as_ref()
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let want = programme
            .iter()
            .find(|p| p.spec.name == exp.name)
            .unwrap_or_else(|| panic!("{}: not in the paper's programme", path.display()));
        names.push(&want.spec.name);
        let truth = Truth::load(&Truth::path_for_manifest(path)).unwrap();
        assert_eq!(truth.name, exp.name);
        assert_eq!(truth.params(), want.params);
        assert_eq!(truth.seed, want.seed);
        assert_eq!(
            truth.settings,
            SynthSettings {
                seed: want.seed,
                ..Default::default()
            }
        );
        assert_eq!(
            exp.chain.impact_velocity_m_s,
            want.spec.chain.impact_velocity_m_s
        );
        assert_eq!(exp.chain.material, want.spec.chain.material);
        assert_eq!((exp.chain.beads, exp.chain.wall), (70, true));
        let tr = exp.traces.as_ref().unwrap();
        assert_eq!(tr.beads, PAPER_SENSORS);
        assert_eq!(tr.n_samples(), truth.samples);
        assert_eq!(*tr.time_us.last().unwrap(), truth.record_us);
        let last = truth.sensors.last().unwrap();
        assert!((truth.record_us - last.clean_peak_time_us - 100.0).abs() < 0.2 + 1e-9);
        for p in OutputPaths::new(&dir, &exp.name).all() {
            total += std::fs::metadata(p).unwrap().len();
        }
    }
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), 30, "every experiment of the programme, once");
    assert!(total < 15_000_000, "data/paper is {total} bytes");

    // One of them, simulated at its truth, leaves white noise of the stated σ.
    for name in ["steel-01", "ptfe-10"] {
        let r = residuals(&dir.join(format!("{name}.toml")));
        let noise: Vec<f64> = r.offset.concat();
        let ratio = std_dev(&noise) / r.truth.noise_sigma_n;
        assert!(
            (ratio - 1.0).abs() < 0.05,
            "{name}: residual std / σ = {ratio}"
        );
        assert!(mean(&noise).abs() < 4.0 * r.truth.noise_sigma_n / (noise.len() as f64).sqrt());
        let rho = mean(&r.offset.iter().map(|x| autocorr(x, 1)).collect::<Vec<_>>());
        assert!(rho.abs() < 0.05, "{name}: ρ1 = {rho}");
    }
}

#[test]
fn bundled_data_is_what_the_command_makes() {
    // `granfit synth data/paper --paper` remakes the files; the clean signal may move by
    // rounding-level amounts as the simulator evolves, so allow one quantum (1e-4 N).
    let dir = bundled();
    for e in paper_programme(1)
        .into_iter()
        .filter(|e| e.spec.name == "brass-07")
    {
        let s = SynthSettings {
            seed: e.seed,
            ..Default::default()
        };
        let (exp, truth) = synthesize(&e.spec, e.params, &s).unwrap();
        let on_disk = load_manifest(&dir.join("brass-07.toml")).unwrap();
        let (a, b) = (exp.traces.unwrap(), on_disk.traces.unwrap());
        assert_eq!(a.time_us, b.time_us);
        for (x, y) in a.forces.iter().zip(&b.forces) {
            let worst = x
                .iter()
                .zip(y)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max);
            assert!(
                worst <= 1.0001e-4,
                "brass-07 differs by {worst} N: regenerate data/paper"
            );
        }
        let t = Truth::load(&dir.join("brass-07.truth.json")).unwrap();
        assert_eq!(t.sensors.len(), truth.sensors.len());
        let rel = (t.noise_sigma_n - truth.noise_sigma_n).abs() / truth.noise_sigma_n;
        assert!(
            rel < 1e-6,
            "brass-07 σ {} on disk, {} now: regenerate data/paper",
            t.noise_sigma_n,
            truth.noise_sigma_n
        );
    }
}
