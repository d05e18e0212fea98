//! Campaign files: a shots table over shared `[defaults]` loads as the same experiments as one
//! manifest per shot (and fits the same), `campaign.toml#NAME` names one shot, `granfit synth
//! --campaign` writes one that loads back exactly, and every malformed campaign gives an error
//! naming the file with its line and column while the other shots still load.

use granfit::chain::material::Material;
use granfit::estimate::{fit_experiment, FitSettings};
use granfit::io::campaign::{shot_path, write_campaign};
use granfit::io::synth::{synthesize, SynthSettings, SynthSpec};
use granfit::io::*;
use granfit::Params;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};

fn tmpdir(tag: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::SeqCst);
    let dir =
        std::env::temp_dir().join(format!("granfit-campaign-{}-{tag}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(dir: &Path, name: &str, content: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, content).unwrap();
    p
}

/// Three synthetic shots of a 30-bead steel chain (velocities 1.0, 1.2, 1.4 m/s) with their
/// traces in `dir`: `s1.csv` … `s3.csv`.
fn shots(dir: &Path) -> Vec<Experiment> {
    [1.0, 1.2, 1.4]
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let name = format!("s{}", i + 1);
            let spec = SynthSpec {
                name: name.clone(),
                chain: ChainSpec::new(Material::steel(), 30, v),
                sensors: vec![5, 12, 20],
            };
            let settings = SynthSettings {
                noise_frac: 0.01,
                seed: 11 + i as u64,
                ..Default::default()
            };
            let (mut exp, _) = synthesize(&spec, Params::new(1.7, -5.0), &settings).unwrap();
            exp.impact_velocity_sd_m_s = Some(0.02);
            exp.traces_path = Some(dir.join(format!("{name}.csv")));
            exp.traces
                .as_ref()
                .unwrap()
                .write_csv(exp.traces_path.as_ref().unwrap())
                .unwrap();
            exp
        })
        .collect()
}

const DEFAULTS: &str = "name = \"c\"\nshots = \"shots.csv\"\n\n[defaults]\nmaterial = \"steel\"\nbeads = 30\nimpact_velocity_sd_m_s = 0.02\n\n[defaults.sensors]\ngain_sd = 0.02\n";

/// The same shots, once as a campaign and once as one manifest each, load as the same
/// experiments and fit to the same estimates (to the last bit).
#[test]
fn a_campaign_is_its_shots_manifests() {
    let dir = tmpdir("same");
    let exps = shots(&dir);
    let campaign = write(&dir, "c.toml", DEFAULTS);
    write(
        &dir,
        "shots.csv",
        "name,traces,impact_velocity_m_s\ns1,s1.csv,1.0\ns2,s2.csv,1.2\ns3,s3.csv,1.4\n",
    );
    let loaded = load_paths(std::slice::from_ref(&campaign));
    assert_eq!(loaded.len(), 3);
    for ((path, r), e) in loaded.iter().zip(&exps) {
        assert_eq!(*path, shot_path(&campaign, &e.name));
        let shot = r.as_ref().unwrap();
        // The same shot as its own manifest, with the same keys.
        let manifest = write(
            &dir,
            &format!("{}.toml", e.name),
            &format!(
                "name = \"{}\"\nmaterial = \"steel\"\nbeads = 30\nimpact_velocity_m_s = {}\n\
                 impact_velocity_sd_m_s = 0.02\ntraces = \"{}.csv\"\n\n[sensors]\ngain_sd = 0.02\n",
                e.name, e.chain.impact_velocity_m_s, e.name
            ),
        );
        let single = load_manifest(&manifest).unwrap();
        assert_eq!(shot.name, single.name);
        assert_eq!(shot.chain, single.chain);
        assert_eq!(shot.crystal, single.crystal);
        assert_eq!(shot.calibration, single.calibration);
        assert_eq!(shot.impact_velocity_sd_m_s, Some(0.02));
        assert_eq!(shot.traces, single.traces);
        assert_eq!(shot.traces_path, single.traces_path);
        assert_eq!(shot.manifest_path, shot_path(&campaign, &e.name));
        assert_eq!(shot.manifest_file(), campaign);
        let settings = FitSettings::default();
        let (a, b) = (
            fit_experiment(shot, &settings).unwrap(),
            fit_experiment(&single, &settings).unwrap(),
        );
        assert_eq!(a.alpha().value.to_bits(), b.alpha().value.to_bits());
        assert_eq!(a.gamma().std, b.gamma().std);
        // One shot by name.
        let named = load_manifest(&shot_path(&campaign, &e.name)).unwrap();
        assert_eq!(&named, shot);
    }
}

/// `write_campaign` writes shots that load back exactly, sharing their set-up in [defaults].
#[test]
fn a_written_campaign_loads_back() {
    let dir = tmpdir("write");
    let mut exps = shots(&dir);
    for e in &mut exps {
        e.calibration.gain_sd = Some(0.03);
    }
    let path = dir.join("lab.toml");
    let shots_path = write_campaign(&path, "lab", &exps).unwrap();
    assert_eq!(shots_path, dir.join("lab.shots.csv"));
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.contains("[defaults]") && text.contains("gain_sd = 0.03"),
        "{text}"
    );
    let loaded = load_paths(std::slice::from_ref(&path));
    assert_eq!(loaded.len(), exps.len());
    for ((_, r), e) in loaded.into_iter().zip(&exps) {
        let mut got = r.unwrap();
        got.manifest_path = e.manifest_path.clone();
        assert_eq!(&got, e);
    }
    // Shots with another set-up are refused.
    let mut other = shots(&tmpdir("write-other"));
    other[1].chain.beads = 31;
    let e = write_campaign(&dir.join("bad.toml"), "bad", &other).unwrap_err();
    assert!(
        e.to_string().contains("shot \"s2\" has another set-up"),
        "{e}"
    );
}

/// A `[traces]` scope mapping in the defaults takes each row's `traces` as its `file`.
#[test]
fn a_scope_mapping_is_shared() {
    let dir = tmpdir("scope");
    write(
        &dir,
        "r1.csv",
        "t,CH1,CH2\n0,0,0\n2e-7,0.5,0\n4e-7,1.0,0.25\n",
    );
    write(
        &dir,
        "r2.csv",
        "t,CH1,CH2\n0,0,0\n2e-7,0.25,0\n4e-7,0.5,0.5\n",
    );
    let campaign = write(
        &dir,
        "c.toml",
        "shots = \"shots.csv\"\n[defaults]\nmaterial = \"steel\"\nbeads = 30\n\
         [defaults.traces]\ntime_column = \"t\"\ntime_unit = \"s\"\n\
         [defaults.traces.columns]\nCH1 = 5\nCH2 = 12\n[defaults.traces.n_per_v]\nCH1 = 10\nCH2 = 10\n",
    );
    write(
        &dir,
        "shots.csv",
        "name,traces,impact_velocity_m_s\na,r1.csv,1.1\nb,r2.csv,1.3\n",
    );
    let loaded = load_paths(&[campaign]);
    let a = loaded[0].1.as_ref().unwrap();
    let b = loaded[1].1.as_ref().unwrap();
    let (ta, tb) = (a.traces.as_ref().unwrap(), b.traces.as_ref().unwrap());
    assert_eq!(ta.beads, vec![5, 12]);
    assert!((ta.time_us[1] - 0.2).abs() < 1e-12);
    assert_eq!(ta.forces[0][2], 10.0);
    assert_eq!(tb.forces[1][2], 5.0);
    assert_eq!(b.chain.impact_velocity_m_s, 1.3);
}

/// Errors: the header stops the campaign; a bad row stops only its shot, pointing at its
/// line and column; an error in [defaults] points at the campaign file's line.
#[test]
fn malformed_campaigns_name_the_line() {
    let dir = tmpdir("errors");
    shots(&dir);
    let campaign = write(&dir, "c.toml", DEFAULTS);
    let shots_csv = dir.join("shots.csv");
    let set_shots = |text: &str| std::fs::write(&shots_csv, text).unwrap();
    let shots_name = shots_csv.display().to_string();

    // An unknown column: the whole campaign, with a suggestion.
    set_shots("name,traces,impact_velocity\ns1,s1.csv,1.0\n");
    let loaded = load_paths(std::slice::from_ref(&campaign));
    assert_eq!(loaded.len(), 1);
    let e = loaded[0].1.as_ref().unwrap_err();
    assert!(matches!(e.kind, LoadErrorKind::UnknownColumn { .. }));
    assert_eq!((e.line, e.column), (Some(1), Some(3)));
    let m = e.to_string();
    assert!(m.starts_with(&format!("{shots_name}:1:3")), "{m}");
    assert!(m.contains("did you mean `impact_velocity_m_s`"), "{m}");

    // No `name` column.
    set_shots("traces,impact_velocity_m_s\ns1.csv,1.0\n");
    let e = load_paths(std::slice::from_ref(&campaign))
        .remove(0)
        .1
        .unwrap_err();
    assert!(matches!(e.kind, LoadErrorKind::NoNameColumn), "{e}");

    // Bad rows: each is its shot's error; the others load.
    set_shots(
        "name,traces,impact_velocity_m_s\n\
         s1,s1.csv,1.0\n\
         s2,s2.csv,fast\n\
         s1,s3.csv,1.4\n\
         s4,missing.csv,1.4\n\
         s5,s3.csv\n\
         s6,s3.csv,-1\n\
         s7,s3.csv,1.4\n",
    );
    let loaded = load_paths(std::slice::from_ref(&campaign));
    assert_eq!(loaded.len(), 7);
    let err = |i: usize| loaded[i].1.as_ref().unwrap_err();
    assert!(loaded[0].1.is_ok() && loaded[6].1.is_ok());
    let e = err(1);
    assert!(matches!(e.kind, LoadErrorKind::NotANumber { .. }));
    assert_eq!(
        (e.path(), e.line, e.column),
        (shots_csv.as_path(), Some(3), Some(3))
    );
    assert_eq!(e.column_name.as_deref(), Some("impact_velocity_m_s"));
    let e = err(2);
    assert!(
        matches!(&e.kind, LoadErrorKind::DuplicateShot { first_line: 2, .. }),
        "{e}"
    );
    assert_eq!((e.line, e.column), (Some(4), Some(1)));
    let e = err(3);
    assert!(
        matches!(e.kind, LoadErrorKind::TracesNotFound { .. }),
        "{e}"
    );
    assert_eq!(
        (e.path(), e.line, e.column),
        (shots_csv.as_path(), Some(5), Some(2))
    );
    assert!(e.to_string().contains("(traces)"), "{e}");
    let e = err(4);
    assert!(
        matches!(
            e.kind,
            LoadErrorKind::RowLength {
                found: 2,
                expected: 3
            }
        ),
        "{e}"
    );
    assert_eq!(e.line, Some(6));
    // A value the manifest refuses, set by the row: the row's cell.
    let e = err(5);
    assert!(matches!(e.kind, LoadErrorKind::NotPhysical { .. }), "{e}");
    assert_eq!(
        (e.path(), e.line, e.column),
        (shots_csv.as_path(), Some(7), Some(3))
    );

    // An error in [defaults]: the campaign file's line, for every shot.
    set_shots("name,traces,impact_velocity_m_s\ns1,s1.csv,1.0\n");
    std::fs::write(
        &campaign,
        DEFAULTS.replace("gain_sd = 0.02", "gain_sdd = 0.02"),
    )
    .unwrap();
    let e = load_paths(std::slice::from_ref(&campaign))
        .remove(0)
        .1
        .unwrap_err();
    assert_eq!((e.path(), e.line), (campaign.as_path(), Some(10)), "{e}");
    assert!(e.to_string().contains("did you mean `gain_sd`"), "{e}");
    // A key no shot gives: the row's line.
    std::fs::write(&campaign, DEFAULTS.replace("beads = 30\n", "")).unwrap();
    let e = load_paths(std::slice::from_ref(&campaign))
        .remove(0)
        .1
        .unwrap_err();
    assert!(
        matches!(&e.kind, LoadErrorKind::MissingKey { key, .. } if key == "beads"),
        "{e}"
    );
    assert_eq!((e.path(), e.line), (shots_csv.as_path(), Some(2)));
    // The campaign file's own keys.
    std::fs::write(&campaign, DEFAULTS.replace("shots =", "shot =")).unwrap();
    let e = load_paths(std::slice::from_ref(&campaign))
        .remove(0)
        .1
        .unwrap_err();
    assert!(e.to_string().contains("did you mean `shots`"), "{e}");
    std::fs::write(&campaign, DEFAULTS.replace("shots.csv", "nowhere.csv")).unwrap();
    let e = load_paths(std::slice::from_ref(&campaign))
        .remove(0)
        .1
        .unwrap_err();
    assert!(matches!(e.kind, LoadErrorKind::NotFound), "{e}");
    assert!(e.path().ends_with("nowhere.csv"));
}

/// One shot: `campaign.toml#NAME`; a campaign of several shots given where one experiment is
/// expected says how to name one; an unknown name gets a suggestion.
#[test]
fn one_shot_by_name() {
    let dir = tmpdir("named");
    shots(&dir);
    let campaign = write(&dir, "c.toml", DEFAULTS);
    write(
        &dir,
        "shots.csv",
        "name,traces,impact_velocity_m_s\nfirst,s1.csv,1.0\nsecond,s2.csv,1.2\n",
    );
    let e = load_manifest(&campaign).unwrap_err();
    assert!(matches!(e.kind, LoadErrorKind::ShotNeeded { .. }), "{e}");
    assert!(e.to_string().contains("first, second"), "{e}");
    let second = load_manifest(&shot_path(&campaign, "second")).unwrap();
    assert_eq!(second.chain.impact_velocity_m_s, 1.2);
    let e = load_manifest(&shot_path(&campaign, "secnd")).unwrap_err();
    assert!(e.to_string().contains("did you mean \"second\""), "{e}");
    // load_paths takes a shot's path too.
    let loaded = load_paths(&[shot_path(&campaign, "first")]);
    assert_eq!(loaded.len(), 1);
    assert_eq!(loaded[0].1.as_ref().unwrap().name, "first");
}

fn granfit(args: &[&str], cwd: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_granfit"))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap()
}

/// `granfit synth --campaign` writes a campaign (no manifest per shot) that `granfit fit`
/// fits shot by shot; a bad row is reported with its line (exit code 2) and the rest is fitted;
/// `simulate` takes one shot by name.
#[test]
fn the_cli_takes_campaigns() {
    let dir = tmpdir("cli");
    let out = granfit(
        &[
            "synth",
            "lab",
            "--material",
            "steel",
            "--beads",
            "30",
            "--sensors",
            "5,12,20",
            "--alpha",
            "1.7",
            "--gamma",
            "-5",
            "--velocities",
            "1.0,1.4",
            "--repeats",
            "2",
            "--campaign",
            "run",
            "--velocity-sd-m-s",
            "0.02",
        ],
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lab = dir.join("lab");
    let mut files: Vec<String> = std::fs::read_dir(&lab)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(
        files,
        [
            "run-001.csv",
            "run-001.truth.json",
            "run-002.csv",
            "run-002.truth.json",
            "run-003.csv",
            "run-003.truth.json",
            "run-004.csv",
            "run-004.truth.json",
            "run.shots.csv",
            "run.toml",
        ]
    );
    let table = std::fs::read_to_string(lab.join("run.shots.csv")).unwrap();
    assert_eq!(
        table,
        "name,traces,impact_velocity_m_s,impact_velocity_sd_m_s\n\
         run-001,run-001.csv,1,0.02\nrun-002,run-002.csv,1,0.02\n\
         run-003,run-003.csv,1.4,0.02\nrun-004,run-004.csv,1.4,0.02\n"
    );
    // The repeats are different recordings.
    let t1 = std::fs::read_to_string(lab.join("run-001.csv")).unwrap();
    let t2 = std::fs::read_to_string(lab.join("run-002.csv")).unwrap();
    assert_ne!(t1, t2);
    let out = granfit(&["fit", "lab/run.toml"], &dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    for n in 1..=4 {
        assert!(text.contains(&format!("run-00{n} ")), "{text}");
    }
    // A bad row: its error with the line, the other shots fitted, exit code 2.
    std::fs::write(
        lab.join("run.shots.csv"),
        format!("{table}run-005,run-009.csv,1.2,0.02\n"),
    )
    .unwrap();
    let out = granfit(&["fit", "lab/run.toml"], &dir);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("run.shots.csv:6:2 (traces): traces file \"run-009.csv\" not found"),
        "{err}"
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("run-004 "));
    let out = granfit(
        &[
            "simulate",
            "lab/run.toml#run-003",
            "--alpha",
            "1.7",
            "--gamma",
            "-5",
        ],
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("time_us,bead_5,bead_12,bead_20\n"));
}

/// An experiment's state (what Python pickles) gives it back exactly: a campaign's shot, a
/// scope recording and a crystal.
#[test]
fn experiment_state_round_trips() {
    let dir = tmpdir("state");
    shots(&dir);
    let campaign = write(&dir, "c.toml", DEFAULTS);
    write(
        &dir,
        "shots.csv",
        "name,traces,impact_velocity_m_s\ns1,s1.csv,1.0\n",
    );
    write(&dir, "r1.csv", "t,CH1\n0,0\n2e-7,0.5\n4e-7,1.0\n");
    let scope = write(
        &dir,
        "scope.toml",
        "material = \"brass\"\nbeads = 12\nimpact_velocity_m_s = 0.9\nprecompression_n = 2.5\n\
         [traces]\nfile = \"r1.csv\"\ntime_unit = \"s\"\n[traces.columns]\nCH1 = 7\n\
         [striker]\nradius_mm = 3.0\n[sensors]\nrc_us = 900\n",
    );
    let scene = write(
        &dir,
        "scene.toml",
        "material = \"steel\"\nbeads = 5\nimpact_velocity_m_s = 1.1\nwall = false\n",
    );
    for path in [shot_path(&campaign, "s1"), scope, scene] {
        let e = load_manifest(&path).unwrap();
        let state = e.to_state();
        let json = serde_json::to_string(&state).unwrap();
        let back: ExperimentState = serde_json::from_str(&json).unwrap();
        assert_eq!(
            Experiment::from_state(&back).unwrap(),
            e,
            "{}",
            path.display()
        );
    }
}
