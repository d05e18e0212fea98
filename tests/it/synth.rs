//! Synthetic experiments (`granfit::io::synth`, `granfit synth`): determinism, fidelity to the
//! truth, white noise, no overwriting, and the bundled `data/paper/` programme.

use crate::reference;

use granfit::chain::material::Material;
use granfit::io::synth::{
    paper_programme, synthesize, write, OutputPaths, SynthError, SynthSettings, SynthSpec, Truth,
    PAPER_SENSORS, PAPER_TABLE_I, PAPER_VELOCITIES,
};
use granfit::io::{load_manifest, load_paths, ChainSpec};
use granfit::LawParam;
use granfit::{Params, Request, SimSettings, Simulator};
use std::path::{Path, PathBuf};
use std::process::Command;

const STEEL: Params = Params::new(1.81, -5.58);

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
    // The reference figures (tests/reference): steel, (1.81, -5.58), 1.77 m/s.
    let peaks = reference::DISSIPATIVE_PEAKS_N;
    let times = reference::DISSIPATIVE_PEAK_TIMES_US;
    let spec = SynthSpec::paper("ref", Material::steel(), 1.77);
    let (_, truth) = synthesize(&spec, STEEL, &SynthSettings::default()).unwrap();
    for (k, st) in truth.sensors.iter().enumerate() {
        assert_eq!(st.bead, PAPER_SENSORS[k]);
        assert!((st.clean_peak_n - peaks[k]).abs() < 0.01, "{st:?}");
        assert!((st.clean_peak_time_us - times[k]).abs() <= 0.6, "{st:?}");
    }
    assert!((truth.clean_peak_n - peaks[0]).abs() < 0.01);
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

// ---- Lab-recording impairments: velocity error, sensor RC, AR(1) noise, stated uncertainties.

/// Every impairment at once, with its stated values.
fn lab() -> SynthSettings {
    SynthSettings {
        velocity_error: 0.03,
        velocity_sd_m_s: Some(0.04),
        rc_us: Some(1000.0),
        rc_stated_us: Some(900.0),
        rc_sd_us: Some(200.0),
        noise_rho: 0.5,
        gain_sd_stated: Some(0.03),
        seed: 21,
        ..realistic()
    }
}

/// The clean signals of `spec` at the true velocity `v` (m/s), sampled at `times_us` (true
/// times): the simulator's forces, column by column.
fn clean_at(spec: &SynthSpec, p: Params, v: f64, times_us: &[f64], rtol: f64) -> Vec<Vec<f64>> {
    let mut scene = spec.scene();
    scene.impact_velocity_m_s = v;
    let req = Request {
        sensors: spec.sensors.clone(),
        times_us: times_us.to_vec(),
        sensitivities: false,
        velocity_sensitivity: false,
        contacts: vec![],
    };
    let settings = SimSettings {
        rtol,
        ..Default::default()
    };
    let sim = Simulator::new(&scene, settings)
        .unwrap()
        .run(p, &req)
        .unwrap();
    (0..spec.sensors.len())
        .map(|j| sim.force.column(j).iter().copied().collect())
        .collect()
}

#[test]
fn impairments_are_recorded_in_the_truth_and_the_manifest() {
    let spec = SynthSpec::paper("steel-lab", Material::steel(), 1.55);
    let s = lab();
    let (exp, truth) = synthesize(&spec, STEEL, &s).unwrap();
    // The manifest states v_stated and the stated uncertainties.
    assert_eq!(exp.chain.impact_velocity_m_s, 1.55);
    assert_eq!(exp.impact_velocity_sd_m_s, Some(0.04));
    assert_eq!(exp.calibration.gain_sd, Some(0.03));
    assert_eq!(exp.calibration.rc_us, Some(900.0));
    assert_eq!(exp.calibration.rc_sd_us, Some(200.0));
    assert!(exp.calibration.per_bead.is_empty());
    // The truth: v_true and v_stated, the true RC, ρ, the settings, gains, baselines.
    assert_eq!(truth.impact_velocity_stated_m_s, Some(1.55));
    assert_eq!(truth.impact_velocity_true_m_s, Some(1.55 * 1.03));
    assert_eq!(truth.true_velocity(), 1.55 * 1.03);
    assert_eq!(truth.rc_us, Some(1000.0));
    assert_eq!(truth.noise_rho, 0.5);
    assert_eq!(truth.settings, s);
    assert_eq!(truth.settings.trigger_offset_us, 3.4);
    assert!(truth.sensors.iter().any(|x| (x.gain - 1.0).abs() > 0.01));
    assert!(truth
        .sensors
        .iter()
        .any(|x| (x.baseline_n - 0.25).abs() > 0.01));
    assert!(
        truth.signal_model.contains("AR(1)"),
        "{}",
        truth.signal_model
    );
    // Written and read back: the JSON has the keys, the truth is the same, the bytes are
    // deterministic per seed.
    let (da, db) = (tmp("lab-a"), tmp("lab-b"));
    let (a, ta) = make(&da, &spec, STEEL, &s);
    let (b, _) = make(&db, &spec, STEEL, &s);
    for (pa, pb) in a.all().into_iter().zip(b.all()) {
        assert_eq!(bytes(pa), bytes(pb), "{} differs", pa.display());
    }
    let json: serde_json::Value =
        serde_json::from_slice(&bytes(&a.truth)).expect("the truth file is JSON");
    for key in [
        "impact_velocity_true_m_s",
        "impact_velocity_stated_m_s",
        "impact_velocity_m_s",
        "rc_us",
        "noise_rho",
    ] {
        assert!(json.get(key).is_some(), "truth lacks {key}");
    }
    for key in [
        "velocity_error",
        "velocity_sd_m_s",
        "rc_us",
        "rc_stated_us",
        "rc_sd_us",
        "noise_rho",
        "gain_sd",
        "gain_sd_stated",
        "trigger_offset_us",
        "baseline_n",
        "baseline_sd_n",
    ] {
        assert!(
            json["settings"].get(key).is_some(),
            "truth settings lack {key}"
        );
    }
    assert_eq!(Truth::load(&a.truth).unwrap(), ta);
    // Another seed: other noise and gains, the same stated values.
    let (_, other) = synthesize(&spec, STEEL, &SynthSettings { seed: 22, ..s }).unwrap();
    assert_ne!(other.sensors[0].gain, truth.sensors[0].gain);

    // The recording is gain × HP(F at v_true) + baseline + noise of σ.
    let loaded = load_manifest(&a.manifest).unwrap();
    let tr = loaded.traces.unwrap();
    let t_true: Vec<f64> = std::iter::once(0.0)
        .chain(tr.time_us.iter().map(|t| t + s.trigger_offset_us))
        .collect();
    let clean = clean_at(&spec, STEEL, truth.true_velocity(), &t_true, s.rtol);
    let mut pooled = Vec::new();
    for (k, col) in clean.into_iter().enumerate() {
        let mut y = col;
        granfit::signal::highpass::filter_in_place(&t_true, 1000.0, &mut y);
        let st = &truth.sensors[k];
        pooled.extend(
            tr.forces[k]
                .iter()
                .zip(&y[1..])
                .map(|(r, c)| r - st.gain * c - st.baseline_n),
        );
    }
    let ratio = std_dev(&pooled) / truth.noise_sigma_n;
    assert!((ratio - 1.0).abs() < 0.05, "residual sd / σ = {ratio}");
}

/// The manifest written by synth states the uncertainties and loads with them.
#[test]
fn stated_uncertainties_round_trip_through_the_manifest() {
    let dir = tmp("lab-round-trip");
    let spec = SynthSpec::paper("steel-rt", Material::steel(), 1.55);
    let (paths, _) = make(&dir, &spec, STEEL, &lab());
    let exp = load_manifest(&paths.manifest).unwrap();
    assert_eq!(exp.impact_velocity_sd_m_s, Some(0.04));
    assert_eq!(exp.calibration.gain_sd, Some(0.03));
    assert_eq!(exp.calibration.rc_us, Some(900.0));
    assert_eq!(exp.calibration.rc_sd_us, Some(200.0));
    // Without the stated values the manifest has none of the keys.
    let (plain, _) = make(
        &dir,
        &SynthSpec::paper("plain", Material::steel(), 1.55),
        STEEL,
        &SynthSettings::default(),
    );
    let text = std::fs::read_to_string(&plain.manifest).unwrap();
    assert!(!text.contains("sensors") && !text.contains("_sd"), "{text}");
}

/// AR(1) noise: the marginal sd is σ and the lag-1 autocorrelation ρ, within 4 standard errors
/// of the estimates for n samples (sd: σ sqrt((1 + ρ²) / (2n(1 − ρ²))); lag-1:
/// sqrt((1 − ρ²)/n)); isolated exactly as the difference of two recordings with the same seed,
/// with and without noise (resolution 0).
#[test]
fn ar1_noise_has_the_stated_sd_and_correlation() {
    let spec = SynthSpec::paper("steel-ar", Material::steel(), 1.77);
    for rho in [0.6, -0.4, 0.9] {
        let s = SynthSettings {
            noise_rho: rho,
            resolution_n: 0.0,
            gain_sd: 0.03,
            seed: 5,
            ..Default::default()
        };
        let (noisy, truth) = synthesize(&spec, STEEL, &s).unwrap();
        let (clean, _) = synthesize(
            &spec,
            STEEL,
            &SynthSettings {
                noise_frac: 0.0,
                ..s
            },
        )
        .unwrap();
        let (a, b) = (noisy.traces.unwrap(), clean.traces.unwrap());
        let e: Vec<Vec<f64>> = a
            .forces
            .iter()
            .zip(&b.forces)
            .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p - q).collect())
            .collect();
        let n = e.iter().map(Vec::len).sum::<usize>() as f64;
        let sigma = truth.noise_sigma_n;
        // Pooled over the sensors (independent streams): marginal sd and lag-1 correlation.
        let var: f64 = e.iter().flatten().map(|v| v * v).sum::<f64>() / n;
        let lag1: f64 = e
            .iter()
            .map(|x| x.windows(2).map(|w| w[0] * w[1]).sum::<f64>())
            .sum::<f64>()
            / e.iter()
                .map(|x| x.iter().map(|v| v * v).sum::<f64>())
                .sum::<f64>();
        let se_sd = (1.0 + rho * rho) / (2.0 * n * (1.0 - rho * rho));
        let se_sd = se_sd.sqrt();
        let se_rho = ((1.0 - rho * rho) / n).sqrt();
        let sd_ratio = var.sqrt() / sigma;
        assert!(
            (sd_ratio - 1.0).abs() < 4.0 * se_sd,
            "ρ {rho}: sd / σ = {sd_ratio} (se {se_sd:.4})"
        );
        assert!(
            (lag1 - rho).abs() < 4.0 * se_rho + 4.0 / n,
            "ρ {rho}: lag-1 {lag1} (se {se_rho:.4})"
        );
        // Lag 2 follows the AR(1) law ρ².
        let lag2: f64 = e
            .iter()
            .map(|x| x.windows(3).map(|w| w[0] * w[2]).sum::<f64>())
            .sum::<f64>()
            / (var * n);
        assert!(
            (lag2 - rho * rho).abs() < 6.0 * ((1.0 + rho * rho) / n).sqrt(),
            "ρ {rho}: lag-2 {lag2}"
        );
    }
}

/// ρ = 0 is exactly today's white noise (the same draws, the same bytes).
#[test]
fn white_noise_is_the_ar1_default() {
    let spec = SynthSpec::paper("steel-w0", Material::steel(), 1.04);
    let s = realistic();
    let (a, ta) = synthesize(&spec, STEEL, &s).unwrap();
    let (b, tb) = synthesize(
        &spec,
        STEEL,
        &SynthSettings {
            noise_rho: 0.0,
            ..s
        },
    )
    .unwrap();
    assert_eq!(a.traces, b.traces);
    assert_eq!(ta, tb);
}

/// The RC high-pass: the pulse loses a little of its peak and leaves a negative tail of about
/// −(pulse area)/τ, decaying over τ (measured at bead 9, 10 µs after its pulse: −0.68 N
/// against −area/τ = −0.76 N, the difference being the decay e^{−(t−s)/τ} and the small force
/// still on the bead; exactly F − z, z the convolution); on the synth's 0.2 µs nodes the filter
/// agrees with one on a 10× finer grid within half the files' 1e-4 N resolution (measured
/// 2e-5 N).
#[test]
fn rc_leaves_a_negative_tail_of_area_over_tau() {
    let spec = SynthSpec::paper("steel-rc", Material::steel(), 1.77);
    let tau = 1000.0;
    let plain = SynthSettings {
        noise_frac: 0.0,
        resolution_n: 0.0,
        ..Default::default()
    };
    let rc = SynthSettings {
        rc_us: Some(tau),
        ..plain
    };
    let (e0, _) = synthesize(&spec, STEEL, &plain).unwrap();
    let (e1, t1) = synthesize(&spec, STEEL, &rc).unwrap();
    assert_eq!(t1.rc_us, Some(tau));
    assert_eq!(
        e1.calibration.rc_us,
        Some(tau),
        "stated RC defaults to the true one"
    );
    let (f, y, t) = (
        e0.traces.as_ref().unwrap(),
        e1.traces.as_ref().unwrap(),
        &e0.traces.as_ref().unwrap().time_us,
    );
    // Bead 9: the first pulse, then its tail before any reflection comes back.
    let (f9, y9) = (&f.forces[0], &y.forces[0]);
    let peak = f9.iter().copied().fold(0.0, f64::max);
    let i_peak = f9.iter().position(|&x| x == peak).unwrap();
    let i_end = i_peak + f9[i_peak..].iter().position(|&x| x < 1e-3 * peak).unwrap();
    let i_tail = i_end + 50; // 10 µs later
    let area: f64 = (1..=i_tail)
        .map(|i| 0.5 * (f9[i] + f9[i - 1]) * (t[i] - t[i - 1]))
        .sum();
    // y = F − z with τ z′ + z = F: after the pulse z ≈ area/τ (decaying over τ); exactly,
    // z(t) = (1/τ) ∫₀ᵗ e^{−(t−s)/τ} F(s) ds (trapezoid here, independent of the recursion).
    let z: f64 = (1..=i_tail)
        .map(|i| {
            let w = |k: usize| (-(t[i_tail] - t[k]) / tau).exp() * f9[k];
            0.5 * (w(i) + w(i - 1)) * (t[i] - t[i - 1])
        })
        .sum::<f64>()
        / tau;
    let exact = f9[i_tail] - z;
    assert!(y9[i_tail] < 0.0, "tail {}", y9[i_tail]);
    assert!(
        (y9[i_tail] - exact).abs() < 1e-3 * z,
        "tail {} vs F − z = {exact}",
        y9[i_tail]
    );
    let about = -area / tau;
    assert!(
        (y9[i_tail] / about - 1.0).abs() < 0.15,
        "tail {} vs −area/τ = {about}",
        y9[i_tail]
    );
    let peak_rc = y9.iter().copied().fold(0.0, f64::max);
    let loss = 1.0 - peak_rc / peak;
    assert!(loss > 0.0 && loss < 0.02, "peak loss {loss}");
    // The filter on a 10× finer grid from t = 0.
    let fine: Vec<f64> = (0..=10 * (t.len() - 1)).map(|i| i as f64 * 0.02).collect();
    let mut fine_f = clean_at(&spec, STEEL, 1.77, &fine, plain.rtol)[0].clone();
    granfit::signal::highpass::filter_in_place(&fine, tau, &mut fine_f);
    let worst = (0..t.len())
        .map(|i| (fine_f[10 * i] - y9[i]).abs())
        .fold(0.0, f64::max);
    assert!(worst < 5e-5, "0.2 µs nodes vs 0.02 µs: {worst} N");
}

/// A velocity error scales the force as v^{6/5} (exactly for γ = 0 by the Hertz scaling,
/// about so with the paper's dissipation: within 1 % over the first four sensors); the
/// manifest keeps the stated velocity.
#[test]
fn a_velocity_error_scales_the_peaks() {
    let e = 0.03;
    let want = (1.0_f64 + e).powf(1.2);
    // Measured: γ = 0 within 6e-5 (the grid maximum), the paper's steel 0.3–0.5 % below
    // (dissipation grows faster than v^{6/5}).
    for (p, tol) in [(Params::new(1.5, 0.0), 2e-4), (STEEL, 1e-2)] {
        let spec = SynthSpec::paper("steel-v", Material::steel(), 1.55);
        let s = SynthSettings {
            noise_frac: 0.0,
            resolution_n: 0.0,
            record_us: Some(300.0),
            ..Default::default()
        };
        let (_, t0) = synthesize(&spec, p, &s).unwrap();
        let (exp, t1) = synthesize(
            &spec,
            p,
            &SynthSettings {
                velocity_error: e,
                ..s
            },
        )
        .unwrap();
        assert_eq!(exp.chain.impact_velocity_m_s, 1.55);
        for (a, b) in t0.sensors.iter().zip(&t1.sensors).take(4) {
            let ratio = b.clean_peak_n / a.clean_peak_n;
            assert!(
                (ratio / want - 1.0).abs() < tol,
                "γ {}: bead {}: peak ratio {ratio} vs (1 + E)^(6/5) = {want}",
                p.value(LawParam::Gamma),
                a.bead
            );
        }
    }
}

/// With the defaults the recording model is today's: `granfit synth --paper` remakes
/// `data/paper` byte for byte (brass-07 here; all three files). A failure means either that a
/// default changed the recording, or that the simulator moved at rounding level — then
/// regenerate data/paper. The bundled files were made with the vectorised power of the law
/// (`fastpow`, on CPUs with FMA); on a CPU without it the power is the standard library's, a
/// few ulp apart, so there the files must agree token for token, numbers within one step of
/// the recorded resolution (1e-4 N) plus rounding.
#[test]
fn plain_settings_remake_the_bundled_files_byte_for_byte() {
    let dir = tmp("bytes");
    let e = paper_programme(1)
        .into_iter()
        .find(|e| e.spec.name == "brass-07")
        .unwrap();
    let s = e.settings(&SynthSettings::default());
    assert!(s.is_plain());
    let (paths, _) = make(&dir, &e.spec, e.params, &s);
    let on_disk = OutputPaths::new(&bundled(), "brass-07");
    let exact =
        granfit::chain::law::fastpow::Pow::new(e.params.value(LawParam::Alpha)).is_vectorised();
    for (a, b) in paths.all().into_iter().zip(on_disk.all()) {
        if exact {
            assert!(
                bytes(a) == bytes(b),
                "{} differs from {}",
                a.display(),
                b.display()
            );
        } else {
            assert_same_up_to_rounding(&bytes(a), &bytes(b), 1e-4);
        }
    }
}

/// Two texts with the same words and punctuation whose numbers differ by at most `step`
/// (plus 1e-12 relative).
fn assert_same_up_to_rounding(a: &[u8], b: &[u8], step: f64) {
    let tokens = |t: &[u8]| -> Vec<String> {
        String::from_utf8_lossy(t)
            .split(|c: char| c.is_whitespace() || ",:=[]{}\"".contains(c))
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect()
    };
    let (ta, tb) = (tokens(a), tokens(b));
    assert_eq!(ta.len(), tb.len());
    for (x, y) in ta.iter().zip(&tb) {
        match (x.parse::<f64>(), y.parse::<f64>()) {
            (Ok(u), Ok(v)) => assert!(
                (u - v).abs() <= step * (1.0 + 1e-9) + 1e-12 * v.abs(),
                "{x} against {y}"
            ),
            _ => assert_eq!(x, y),
        }
    }
}

#[test]
fn impairment_values_are_validated() {
    let ok = lab();
    ok.validate().unwrap();
    let bad: Vec<(&str, SynthSettings)> = vec![
        (
            "velocity_error",
            SynthSettings {
                velocity_error: -1.0,
                ..ok
            },
        ),
        (
            "velocity_error",
            SynthSettings {
                velocity_error: f64::NAN,
                ..ok
            },
        ),
        (
            "velocity_sd_m_s",
            SynthSettings {
                velocity_sd_m_s: Some(0.0),
                ..ok
            },
        ),
        (
            "rc_us",
            SynthSettings {
                rc_us: Some(0.0),
                ..ok
            },
        ),
        (
            "rc_us",
            SynthSettings {
                rc_us: Some(-5.0),
                ..ok
            },
        ),
        (
            "rc_stated_us",
            SynthSettings {
                rc_stated_us: Some(f64::INFINITY),
                ..ok
            },
        ),
        (
            "rc_sd_us",
            SynthSettings {
                rc_sd_us: Some(-1.0),
                ..ok
            },
        ),
        (
            "rc_sd_us",
            SynthSettings {
                rc_us: None,
                rc_stated_us: None,
                ..ok
            },
        ),
        (
            "noise_rho",
            SynthSettings {
                noise_rho: 1.0,
                ..ok
            },
        ),
        (
            "noise_rho",
            SynthSettings {
                noise_rho: -1.2,
                ..ok
            },
        ),
        (
            "gain_sd_stated",
            SynthSettings {
                gain_sd_stated: Some(0.5),
                ..ok
            },
        ),
        (
            "gain_sd_stated",
            SynthSettings {
                gain_sd_stated: Some(0.0),
                ..ok
            },
        ),
    ];
    for (field, s) in bad {
        match s.validate() {
            Err(SynthError::Invalid { field: f, .. }) => assert_eq!(f, field, "{s:?}"),
            other => panic!("{field}: expected Invalid, got {other:?}"),
        }
    }
    // The stated velocity uncertainty must be below the stated velocity.
    let spec = SynthSpec::paper("v", Material::steel(), 1.0);
    match synthesize(
        &spec,
        STEEL,
        &SynthSettings {
            velocity_sd_m_s: Some(1.0),
            ..ok
        },
    ) {
        Err(SynthError::Invalid { field, .. }) => assert_eq!(field, "velocity_sd_m_s"),
        other => panic!("expected Invalid, got {:?}", other.map(|_| ())),
    }
}

#[test]
fn cli_impairments_are_written_and_bad_values_name_their_flag() {
    let dir = tmp("cli-lab");
    let d = dir.to_str().unwrap();
    let minimal = [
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
        "-3",
        "--force",
    ];
    let lab_flags = [
        "--velocity-error",
        "0.02",
        "--velocity-sd-m-s",
        "0.03",
        "--rc-us",
        "1000",
        "--rc-stated-us",
        "950",
        "--rc-sd-us",
        "100",
        "--noise-rho",
        "0.4",
        "--gain-sd",
        "0.03",
        "--gain-sd-stated",
        "0.03",
        "--name",
        "lab",
    ];
    let (code, _, err) = granfit(&[&minimal[..], &lab_flags[..]].concat());
    assert_eq!(code, 0, "{err}");
    let truth = Truth::load(&dir.join("lab.truth.json")).unwrap();
    assert_eq!(truth.impact_velocity_true_m_s, Some(1.2 * 1.02));
    assert_eq!(truth.impact_velocity_stated_m_s, Some(1.2));
    assert_eq!(truth.rc_us, Some(1000.0));
    assert_eq!(truth.noise_rho, 0.4);
    assert_eq!(truth.settings.rc_stated_us, Some(950.0));
    assert_eq!(truth.settings.rc_sd_us, Some(100.0));
    assert_eq!(truth.settings.velocity_sd_m_s, Some(0.03));
    assert_eq!(truth.settings.gain_sd_stated, Some(0.03));
    let cases: &[(&[&str], &str)] = &[
        (&["--velocity-error", "-1"], "--velocity-error -1"),
        (&["--velocity-error", "-2"], "--velocity-error -2"),
        (&["--velocity-sd-m-s", "0"], "--velocity-sd-m-s 0"),
        (&["--velocity-sd-m-s", "5"], "--velocity-sd-m-s 5"),
        (&["--rc-us", "0"], "--rc-us 0"),
        (&["--rc-us", "-100"], "--rc-us -100"),
        (&["--rc-stated-us", "0"], "--rc-stated-us 0"),
        (&["--rc-sd-us", "50"], "--rc-sd-us 50"),
        (&["--rc-us", "100", "--rc-sd-us", "-5"], "--rc-sd-us -5"),
        (&["--noise-rho", "1"], "--noise-rho 1"),
        (&["--noise-rho", "-1.5"], "--noise-rho -1.5"),
        (&["--gain-sd-stated", "0.5"], "--gain-sd-stated 0.5"),
        (&["--gain-sd-stated", "-0.1"], "--gain-sd-stated -0.1"),
    ];
    for (extra, needle) in cases {
        let args = [&minimal[..], extra].concat();
        let (code, _, err) = granfit(&args);
        assert_eq!(code, 2, "{extra:?}: {err}");
        assert!(err.contains(needle), "{extra:?}: {err}");
    }
}
