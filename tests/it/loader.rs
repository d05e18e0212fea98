//! The experiment loader: valid files, defaults, round trips, and one test per kind of bad input
//! (each checks the error variant and that the message names the file, the position and the
//! offending value).

use granfit::chain::material::Material;
use granfit::io::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

// ---------------------------------------------------------------- helpers

/// A fresh, empty folder under the system's temp dir.
fn tmpdir(tag: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::SeqCst);
    let dir = std::env::temp_dir().join(format!("granfit-loader-{}-{tag}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(dir: &Path, name: &str, content: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, content).unwrap();
    p
}

use crate::common;
use common::MANIFEST;

const CSV: &str = "time_us,bead_9,bead_16\n0,0,0\n0.2,1.5,0\n0.4,3.25,0.01\n";

/// Loads `text` as the manifest `m.toml` (with a valid `steel-01.csv` beside it).
fn manifest_err(text: impl AsRef<[u8]>) -> (PathBuf, LoadError) {
    let dir = tmpdir("m");
    write(&dir, "steel-01.csv", CSV);
    let p = write(&dir, "m.toml", text);
    let e = load_manifest(&p).expect_err("expected an error");
    (p, e)
}

/// A manifest with one line replaced (by its key) or appended.
fn manifest_with(key: &str, line: &str) -> String {
    let mut out: Vec<String> = MANIFEST
        .lines()
        .filter(|l| !l.starts_with(&format!("{key} ")))
        .map(str::to_string)
        .collect();
    if !line.is_empty() {
        out.push(line.to_string());
    }
    out.join("\n") + "\n"
}

/// Loads `csv` as `t.csv`, the traces of a 70-bead manifest.
fn csv_err(csv: impl AsRef<[u8]>) -> (PathBuf, LoadError) {
    let dir = tmpdir("c");
    let p = write(&dir, "t.csv", csv);
    write(
        &dir,
        "m.toml",
        manifest_with("traces", "traces = \"t.csv\""),
    );
    let e = load_manifest(&dir.join("m.toml")).expect_err("expected an error");
    assert_eq!(e.path, p, "a CSV error names the CSV file: {e}");
    (p, e)
}

fn msg(e: &LoadError) -> String {
    e.to_string()
}

/// The message starts with the file's path, then `suffix` (e.g. ":4:3 (bead_16): ").
fn assert_starts(e: &LoadError, path: &Path, suffix: &str) {
    let m = msg(e);
    let want = format!("{}{suffix}", path.display());
    assert!(
        m.starts_with(&want),
        "message {m:?} should start with {want:?}"
    );
}

fn assert_contains(e: &LoadError, parts: &[&str]) {
    let m = msg(e);
    for p in parts {
        assert!(m.contains(p), "message {m:?} should contain {p:?}");
    }
}

// ---------------------------------------------------------------- valid files

#[test]
fn valid_manifest_with_preset() {
    let dir = tmpdir("preset");
    write(&dir, "steel-01.csv", CSV);
    let p = write(&dir, "steel.toml", MANIFEST);
    let x = load_manifest(&p).unwrap();
    assert_eq!(x.name, "steel-01");
    assert_eq!(x.manifest_path, p);
    assert_eq!(x.chain.material, Material::steel());
    assert_eq!(x.chain.beads, 70);
    assert_eq!(x.chain.radius_mm, 2.38);
    assert!(x.chain.wall);
    assert_eq!(x.chain.impact_velocity_m_s, 1.77);
    assert_eq!(
        x.traces_path.as_deref(),
        Some(dir.join("steel-01.csv").as_path())
    );
    assert_eq!(x.sensors(), &[9, 16]);
    let t = x.traces.as_ref().unwrap();
    assert_eq!(t.n_samples(), 3);
    assert_eq!(t.n_sensors(), 2);
    assert_eq!(t.time_us, vec![0.0, 0.2, 0.4]);
    assert_eq!(t.column(9), Some(&[0.0, 1.5, 3.25][..]));
    assert_eq!(t.column(16), Some(&[0.0, 0.0, 0.01][..]));
    assert_eq!(t.column(10), None);
    let cols: Vec<usize> = t.iter().map(|(b, _)| b).collect();
    assert_eq!(cols, vec![9, 16]);
    let scene = x.scene();
    assert_eq!(scene.n_beads(), 70);
    assert!(scene.wall);
    assert_eq!(scene.impact_velocity_m_s, 1.77);
    scene.validate().unwrap();
}

#[test]
fn preset_names_are_case_insensitive() {
    let dir = tmpdir("case");
    let p = write(
        &dir,
        "b.toml",
        "material = \"Brass\"\nbeads = 5\nimpact_velocity_m_s = 1\n",
    );
    assert_eq!(load_manifest(&p).unwrap().chain.material, Material::brass());
}

#[test]
fn valid_manifest_with_material_table() {
    let dir = tmpdir("table");
    let p = write(
        &dir,
        "custom.toml",
        "beads = 12\nimpact_velocity_m_s = 0.79\nwall = false\nradius_mm = 3\n\n\
         [material]\nname = \"mysteel\"\nmass_g = 0.45\nyoung_gpa = 193\npoisson = 0.30\n",
    );
    let x = load_manifest(&p).unwrap();
    assert_eq!(
        x.chain.material,
        Material::custom("mysteel", 0.45, 193.0, 0.30)
    );
    assert_eq!(x.chain.beads, 12);
    assert_eq!(x.chain.radius_mm, 3.0);
    assert!(!x.chain.wall);
    assert_eq!(x.chain.impact_velocity_m_s, 0.79);
    x.scene().validate().unwrap();
}

#[test]
fn material_table_name_defaults_to_custom() {
    let dir = tmpdir("table-noname");
    let p = write(
        &dir,
        "c.toml",
        "beads = 2\nimpact_velocity_m_s = 1\n[material]\nmass_g = 1\nyoung_gpa = 2\npoisson = 0\n",
    );
    assert_eq!(load_manifest(&p).unwrap().chain.material.name, "custom");
}

#[test]
fn defaults_name_radius_wall_and_no_traces() {
    let dir = tmpdir("defaults");
    let p = write(
        &dir,
        "ptfe-07.toml",
        "material = \"ptfe\"\nbeads = 20\nimpact_velocity_m_s = 1.04\n",
    );
    let x = load_manifest(&p).unwrap();
    assert_eq!(x.name, "ptfe-07");
    assert_eq!(x.chain.radius_mm, 2.38);
    assert!(x.chain.wall);
    assert_eq!(x.traces_path, None);
    assert_eq!(x.traces, None);
    assert!(x.sensors().is_empty());
}

#[test]
fn uneven_sampling_is_accepted() {
    let dir = tmpdir("uneven");
    let p = write(
        &dir,
        "u.csv",
        "time_us,bead_3\n-1.5,0\n0,0.1\n0.2,1\n0.25,2\n7,0.5\n100.125,0\n",
    );
    let t = load_traces(&p, 5).unwrap();
    assert_eq!(t.time_us, vec![-1.5, 0.0, 0.2, 0.25, 7.0, 100.125]);
    assert_eq!(t.column(3).unwrap().len(), 6);
}

#[test]
fn csv_tolerates_bom_spaces_quotes_crlf_and_blank_lines() {
    let dir = tmpdir("lenient");
    let p = write(
        &dir,
        "l.csv",
        "\u{feff}time_us, bead_2 \r\n\r\n0,\"1.5\"\r\n  \r\n1e-1,2E1\r\n",
    );
    let t = load_traces(&p, 2).unwrap();
    assert_eq!(t.beads, vec![2]);
    assert_eq!(t.time_us, vec![0.0, 0.1]);
    assert_eq!(t.column(2).unwrap(), &[1.5, 20.0]);
}

// ---------------------------------------------------------------- round trips

fn awkward_traces() -> Traces {
    Traces {
        time_us: vec![0.0, 0.1 + 0.2, 1.0 / 3.0, 12.5, 1e7],
        beads: vec![40, 9, 63],
        forces: vec![
            vec![0.0, -1e-300, 5e-324, 66.11, -0.0],
            vec![f64::MAX, f64::MIN_POSITIVE, 1.0 / 7.0, 2.0f64.sqrt(), 1e22],
            vec![-3.0, 4.0, 51.43, 44.73, 123456789.12345679],
        ],
    }
}

#[test]
fn round_trip_manifest_and_traces_with_custom_material() {
    let dir = tmpdir("rt-custom");
    let mut x = Experiment::new(
        dir.join("gen-01.toml"),
        Material {
            name: "weird \"name\" \\ é".into(),
            mass_g: 0.1 + 0.2,
            young_gpa: 1.0 / 3.0,
            poisson: -0.25,
            reference_radius_mm: 3.175,
        },
        70,
        1.0 / 7.0,
    );
    x.name = "gen 01 — synthetic".into();
    x.chain.radius_mm = 2.38 * 1.1;
    x.chain.wall = false;
    x.traces = Some(awkward_traces());
    x.save().unwrap();
    assert_eq!(
        x.traces_path.as_deref(),
        Some(dir.join("gen-01.csv").as_path())
    );
    let text = std::fs::read_to_string(dir.join("gen-01.toml")).unwrap();
    assert!(text.contains("traces = \"gen-01.csv\""), "{text}");
    assert!(text.contains("[material]"), "{text}");
    let y = load_manifest(&dir.join("gen-01.toml")).unwrap();
    assert_eq!(y, x);
    // Bit-exact, including -0.0 (which == 0.0).
    let (a, b) = (x.traces.unwrap(), y.traces.unwrap());
    for (ca, cb) in a.forces.iter().zip(&b.forces) {
        let bits = |c: &Vec<f64>| c.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(ca), bits(cb));
    }
}

#[test]
fn round_trip_preset_manifest_without_traces() {
    let dir = tmpdir("rt-preset");
    let p = dir.join("b.toml");
    let x = Experiment::new(&p, Material::brass(), 9, 1.55);
    x.write_manifest(&p).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("material = \"brass\""), "{text}");
    assert!(!text.contains("traces"), "{text}");
    assert_eq!(load_manifest(&p).unwrap(), x);
}

#[test]
fn round_trip_manifest_text() {
    let path = Path::new("m.toml");
    let m = Manifest::from_toml_str(MANIFEST, path).unwrap();
    let again = Manifest::from_toml_str(&m.to_toml_string(), path).unwrap();
    assert_eq!(again, m);
    assert_eq!(m.material, MaterialSpec::Preset("steel".into()));
    assert_eq!(m.traces.as_deref(), Some(Path::new("steel-01.csv")));
}

#[test]
fn round_trip_traces_csv_text() {
    let t = awkward_traces();
    let text = t.to_csv_string().unwrap();
    assert!(
        text.starts_with("time_us,bead_40,bead_9,bead_63\n"),
        "{text}"
    );
    let back = Traces::parse_csv(text.as_bytes(), Path::new("x.csv"), 70).unwrap();
    assert_eq!(back, t);
    let dir = tmpdir("rt-csv");
    let p = dir.join("t.csv");
    t.write_csv(&p).unwrap();
    assert_eq!(load_traces(&p, 63).unwrap(), t);
}

#[test]
fn invalid_traces_are_not_written() {
    let dir = tmpdir("bad-write");
    let mut t = awkward_traces();
    t.forces[1].pop();
    let e = t.write_csv(&dir.join("t.csv")).unwrap_err();
    assert!(matches!(
        e.kind,
        LoadErrorKind::InvalidTraces(TracesError::ColumnLength { bead: 9, .. })
    ));
    let mut t = awkward_traces();
    t.time_us[2] = t.time_us[1];
    assert!(matches!(
        t.validate(),
        Err(TracesError::TimeNotIncreasing { index: 2, .. })
    ));
    let mut t = awkward_traces();
    t.forces[0][1] = f64::NAN;
    assert!(matches!(t.validate(), Err(TracesError::NonFinite { .. })));
    let mut t = awkward_traces();
    t.beads[1] = 40;
    assert!(matches!(t.validate(), Err(TracesError::DuplicateBead(40))));
    assert!(Traces::default().to_csv_string().is_err());
}

// ---------------------------------------------------------------- folders

#[test]
fn load_paths_folder_with_one_good_and_one_bad_manifest() {
    let dir = tmpdir("folder");
    write(&dir, "steel-01.csv", CSV);
    write(&dir, "b-good.toml", MANIFEST);
    write(&dir, "a-bad.toml", manifest_with("beads", "beads = 0"));
    write(&dir, "notes.txt", "not a manifest");
    std::fs::create_dir_all(dir.join("sub.toml")).unwrap(); // a folder, not a manifest
    let out = load_paths(std::slice::from_ref(&dir));
    assert_eq!(out.len(), 2, "{out:?}");
    assert_eq!(out[0].0, dir.join("a-bad.toml"));
    assert_eq!(out[1].0, dir.join("b-good.toml"));
    let e = out[0].1.as_ref().unwrap_err();
    assert!(matches!(e.kind, LoadErrorKind::NotPhysical { .. }), "{e}");
    assert_eq!(out[1].1.as_ref().unwrap().name, "steel-01");
    assert_eq!(
        discover(std::slice::from_ref(&dir)).unwrap(),
        vec![dir.join("a-bad.toml"), dir.join("b-good.toml")]
    );
}

#[test]
fn load_paths_mixes_files_and_reports_missing_paths() {
    let dir = tmpdir("mixed");
    write(&dir, "steel-01.csv", CSV);
    let good = write(&dir, "good.manifest", MANIFEST); // an explicit file: any extension
    let missing = dir.join("nope.toml");
    let out = load_paths(&[good.clone(), missing.clone()]);
    assert_eq!(out.len(), 2);
    assert_eq!(out[0].0, good);
    assert!(out[0].1.is_ok());
    assert_eq!(out[1].0, missing);
    let e = out[1].1.as_ref().unwrap_err();
    assert!(matches!(e.kind, LoadErrorKind::NotFound));
    assert!(discover(std::slice::from_ref(&missing)).is_err());
}

#[test]
fn discover_empty_folder_is_an_error() {
    let dir = tmpdir("empty");
    let e = discover(std::slice::from_ref(&dir)).unwrap_err();
    assert!(matches!(e.kind, LoadErrorKind::NoManifests));
    assert_starts(&e, &dir, ": ");
    assert_contains(&e, &["*.toml"]);
}

// ---------------------------------------------------------------- manifest errors

#[test]
fn missing_manifest_file() {
    let dir = tmpdir("missing");
    let p = dir.join("absent.toml");
    let e = load_manifest(&p).unwrap_err();
    assert!(matches!(e.kind, LoadErrorKind::NotFound));
    assert_starts(&e, &p, ": ");
    assert_contains(&e, &["absent.toml", "no such file"]);
}

#[test]
fn unreadable_manifest_a_folder() {
    let dir = tmpdir("unreadable");
    let p = dir.join("x.toml");
    std::fs::create_dir_all(&p).unwrap();
    let e = load_manifest(&p).unwrap_err();
    assert!(matches!(e.kind, LoadErrorKind::Io(_)), "{e}");
    assert_starts(&e, &p, ": cannot read");
}

#[test]
fn manifest_not_toml() {
    let (p, e) = manifest_err("material = \"steel\"\nbeads = 70 70\n");
    match &e.kind {
        LoadErrorKind::Toml { line, column, .. } => {
            assert_eq!(*line, Some(2));
            assert!(column.is_some());
        }
        k => panic!("expected Toml, got {k:?}"),
    }
    assert_starts(&e, &p, ": not valid TOML");
    assert_contains(&e, &["line 2", "column"]);
}

#[test]
fn manifest_binary_and_invalid_utf8() {
    let (p, e) = manifest_err("beads = 7\nmat\0erial = 1\n");
    assert!(matches!(e.kind, LoadErrorKind::Binary), "{e}");
    assert_starts(&e, &p, ":2:4: ");
    assert_contains(&e, &["NUL", "binary"]);

    let (p, e) = manifest_err(b"beads = 7\nname = \"\xc3\xa9\xff\"\n");
    assert!(
        matches!(e.kind, LoadErrorKind::InvalidUtf8 { byte: 0xff }),
        "{e}"
    );
    assert_starts(&e, &p, ":2:10: ");
    assert_contains(&e, &["UTF-8", "0xff"]);
}

#[test]
fn deeply_nested_toml_is_an_error_not_a_stack_overflow() {
    let (p, e) = manifest_err(format!("beads = {}", "[".repeat(100_000)));
    assert!(matches!(e.kind, LoadErrorKind::Toml { .. }), "{e}");
    assert_starts(&e, &p, ": not valid TOML");
    assert!(msg(&e).len() < 1000, "{}", msg(&e).len());
}

#[test]
fn missing_key() {
    let (p, e) = manifest_err(manifest_with("beads", ""));
    assert!(matches!(&e.kind, LoadErrorKind::MissingKey { key, .. } if key == "beads"));
    assert_starts(&e, &p, ": missing key `beads`");

    let (_, e) = manifest_err(manifest_with("impact_velocity_m_s", ""));
    assert!(
        matches!(&e.kind, LoadErrorKind::MissingKey { key, .. } if key == "impact_velocity_m_s")
    );
    assert_contains(&e, &["m.toml", "impact_velocity_m_s", "m/s"]);

    let (p, e) =
        manifest_err("beads = 3\nimpact_velocity_m_s = 1\n[material]\nmass_g = 1\npoisson = 0.3\n");
    assert!(
        matches!(&e.kind, LoadErrorKind::MissingKey { key, .. } if key == "material.young_gpa")
    );
    assert_starts(&e, &p, ":3:1: missing key `material.young_gpa`");
}

#[test]
fn mistyped_key() {
    let (p, e) = manifest_err(manifest_with("beads", "beads = \"seventy\""));
    assert!(matches!(
        &e.kind,
        LoadErrorKind::WrongType { key, found: "a string", .. } if key == "beads"
    ));
    assert_starts(&e, &p, ":7:1: `beads` = \"seventy\" has the wrong type");
    assert_contains(&e, &["expected an integer", "found a string"]);

    let (_, e) = manifest_err(manifest_with("beads", "beads = 70.5"));
    assert!(
        matches!(
            &e.kind,
            LoadErrorKind::WrongType {
                found: "a float",
                ..
            }
        ),
        "{e}"
    );

    let (_, e) = manifest_err(manifest_with("wall", "wall = \"yes\""));
    assert!(matches!(&e.kind, LoadErrorKind::WrongType { key, .. } if key == "wall"));
    assert_contains(&e, &["`wall`", "true or false"]);

    let (_, e) = manifest_err(manifest_with("radius_mm", "radius_mm = [2.38]"));
    assert!(
        matches!(
            &e.kind,
            LoadErrorKind::WrongType {
                found: "an array",
                ..
            }
        ),
        "{e}"
    );

    let (_, e) = manifest_err(manifest_with("traces", "traces = 5"));
    assert!(matches!(&e.kind, LoadErrorKind::WrongType { key, .. } if key == "traces"));

    let (_, e) = manifest_err(manifest_with("material", "material = 3"));
    assert!(matches!(&e.kind, LoadErrorKind::WrongType { key, .. } if key == "material"));
    assert_contains(&e, &["preset", "[material]"]);

    let (_, e) = manifest_err(manifest_with("name", "name = \"  \""));
    assert!(matches!(&e.kind, LoadErrorKind::InvalidValue { key, .. } if key == "name"));
}

#[test]
fn unknown_key_with_suggestion() {
    let (p, e) = manifest_err(manifest_with(
        "impact_velocity_m_s",
        "impact_velocity = 1.77",
    ));
    match &e.kind {
        LoadErrorKind::UnknownKey {
            key, suggestion, ..
        } => {
            assert_eq!(key, "impact_velocity");
            assert_eq!(suggestion.as_deref(), Some("impact_velocity_m_s"));
        }
        k => panic!("expected UnknownKey, got {k:?}"),
    }
    assert_starts(&e, &p, ":7:1: unknown key `impact_velocity`");
    assert_contains(&e, &["did you mean `impact_velocity_m_s`?"]);

    let (_, e) = manifest_err(manifest_with("beads", "bead = 70"));
    assert_contains(&e, &["did you mean `beads`?"]);
}

#[test]
fn unknown_key_without_suggestion_lists_keys() {
    let (_, e) = manifest_err(manifest_with("", "colour = \"red\""));
    assert!(matches!(
        &e.kind,
        LoadErrorKind::UnknownKey {
            suggestion: None,
            ..
        }
    ));
    assert_contains(
        &e,
        &[
            "unknown key `colour`",
            "expected one of: name, material, beads",
        ],
    );
}

#[test]
fn unknown_key_in_material_table() {
    let (p, e) = manifest_err(
        "beads = 3\nimpact_velocity_m_s = 1\n\n[material]\nmass_g = 1\nyoung_gp = 2\npoisson = 0.3\n",
    );
    assert!(matches!(
        &e.kind,
        LoadErrorKind::UnknownKey { section: Some(s), .. } if s == "material"
    ));
    assert_starts(&e, &p, ":6:1: unknown key `young_gp` in [material]");
    assert_contains(&e, &["did you mean `young_gpa`?"]);
}

#[test]
fn material_key_at_top_level() {
    let (p, e) = manifest_err(manifest_with("", "mass_g = 0.5"));
    assert!(matches!(
        &e.kind,
        LoadErrorKind::UnknownKey {
            material_key: true,
            ..
        }
    ));
    assert_starts(&e, &p, ":8:1: unknown key `mass_g`");
    assert_contains(&e, &["[material] table"]);
}

#[test]
fn unknown_material_preset() {
    let (p, e) = manifest_err(manifest_with("material", "material = \"wood\""));
    assert!(matches!(&e.kind, LoadErrorKind::UnknownPreset { name, .. } if name == "wood"));
    assert_starts(&e, &p, ":7:1: unknown material preset \"wood\"");
    assert_contains(&e, &["steel, ptfe, brass"]);

    let (_, e) = manifest_err(manifest_with("material", "material = \"stell\""));
    assert_contains(&e, &["did you mean \"steel\"?"]);
}

#[test]
fn both_material_preset_and_table() {
    let (p, e) = manifest_err(format!(
        "{MANIFEST}\n[material]\nmass_g = 0.45\nyoung_gpa = 193\npoisson = 0.3\n"
    ));
    assert!(matches!(e.kind, LoadErrorKind::MaterialBoth), "{e}");
    assert_starts(&e, &p, ":9:1: both");
    assert_contains(&e, &["exactly one"]);

    let (_, e) = manifest_err(manifest_with("", "material.mass_g = 0.45"));
    assert!(matches!(e.kind, LoadErrorKind::MaterialBoth), "{e}");
}

#[test]
fn neither_material_preset_nor_table() {
    let (p, e) = manifest_err(manifest_with("material", ""));
    assert!(matches!(e.kind, LoadErrorKind::MaterialMissing), "{e}");
    assert_starts(&e, &p, ": no material");
    assert_contains(&e, &["steel, ptfe, brass", "[material]"]);
}

/// `line` (replacing the line of `key`) gives NotPhysical naming `qualified` and `value`.
fn assert_not_physical(key: &str, line: &str, qualified: &str, value: &str, expected: &str) {
    let text = if key.starts_with("material.") {
        let mut t = manifest_with("material", "");
        t.push_str("[material]\n");
        for l in ["mass_g = 0.45", "young_gpa = 193", "poisson = 0.3"] {
            let k = l.split(' ').next().unwrap();
            t.push_str(if key.ends_with(k) { line } else { l });
            t.push('\n');
        }
        t
    } else {
        manifest_with(key, line)
    };
    let (p, e) = manifest_err(&text);
    match &e.kind {
        LoadErrorKind::NotPhysical {
            key: k, value: v, ..
        } => {
            assert_eq!(k, qualified, "{e}");
            assert_eq!(v, value, "{e}");
        }
        k => panic!("{line}: expected NotPhysical, got {k:?} ({e})"),
    }
    assert_starts(&e, &p, ":");
    assert_contains(
        &e,
        &[
            &format!("`{qualified}` = {value} is not physical"),
            expected,
        ],
    );
}

#[test]
fn non_physical_beads() {
    assert_not_physical("beads", "beads = 0", "beads", "0", "1..=1000000");
    assert_not_physical("beads", "beads = -3", "beads", "-3", "1..=1000000");
    assert_not_physical(
        "beads",
        "beads = 9223372036854775807",
        "beads",
        "9223372036854775807",
        "1..=1000000",
    );
}

#[test]
fn non_physical_radius() {
    assert_not_physical("radius_mm", "radius_mm = 0", "radius_mm", "0", "> 0 mm");
    assert_not_physical(
        "radius_mm",
        "radius_mm = -2.38",
        "radius_mm",
        "-2.38",
        "> 0 mm",
    );
    assert_not_physical("radius_mm", "radius_mm = nan", "radius_mm", "NaN", "finite");
    assert_not_physical("radius_mm", "radius_mm = inf", "radius_mm", "inf", "finite");
}

#[test]
fn non_physical_mass() {
    let q = "material.mass_g";
    assert_not_physical(q, "mass_g = 0", q, "0", "> 0 g");
    assert_not_physical(q, "mass_g = -0.45", q, "-0.45", "> 0 g");
}

#[test]
fn non_physical_young_modulus() {
    let q = "material.young_gpa";
    assert_not_physical(q, "young_gpa = 0", q, "0", "> 0 GPa");
    assert_not_physical(q, "young_gpa = -inf", q, "-inf", "> 0 GPa");
}

#[test]
fn non_physical_poisson_ratio() {
    let q = "material.poisson";
    assert_not_physical(q, "poisson = 0.5", q, "0.5", "(-1, 0.5)");
    assert_not_physical(q, "poisson = -1", q, "-1", "(-1, 0.5)");
    assert_not_physical(q, "poisson = 0.7", q, "0.7", "(-1, 0.5)");
}

#[test]
fn non_physical_impact_velocity() {
    let k = "impact_velocity_m_s";
    assert_not_physical(k, "impact_velocity_m_s = 0", k, "0", "> 0 m/s");
    assert_not_physical(k, "impact_velocity_m_s = -1.77", k, "-1.77", "> 0 m/s");
    assert_not_physical(k, "impact_velocity_m_s = nan", k, "NaN", "finite");
    assert_not_physical(k, "impact_velocity_m_s = inf", k, "inf", "finite");
}

#[test]
fn traces_named_but_missing() {
    let dir = tmpdir("no-traces");
    let p = write(
        &dir,
        "m.toml",
        manifest_with("traces", "traces = \"data/absent.csv\""),
    );
    let e = load_manifest(&p).unwrap_err();
    let resolved = dir.join("data/absent.csv");
    match &e.kind {
        LoadErrorKind::TracesNotFound { resolved: r, .. } => assert_eq!(r, &resolved),
        k => panic!("expected TracesNotFound, got {k:?}"),
    }
    assert_starts(&e, &p, ": traces file \"data/absent.csv\" not found");
    assert_contains(&e, &[&resolved.display().to_string()]);
}

// ---------------------------------------------------------------- CSV errors

#[test]
fn csv_empty_file() {
    for content in ["", " \n\r\n  "] {
        let (p, e) = csv_err(content);
        assert!(matches!(e.kind, LoadErrorKind::EmptyCsv), "{e}");
        assert_starts(&e, &p, ": the traces file is empty");
    }
}

#[test]
fn csv_header_only() {
    let (p, e) = csv_err("time_us,bead_9\n\n");
    assert!(matches!(e.kind, LoadErrorKind::NoData), "{e}");
    assert_starts(&e, &p, ": the traces file has a header but no data rows");
}

#[test]
fn csv_first_column_not_time() {
    let (p, e) = csv_err("t,bead_9\n0,1\n");
    assert!(matches!(&e.kind, LoadErrorKind::BadFirstColumn { found } if found == "\"t\""));
    assert_starts(
        &e,
        &p,
        ":1:1: the first column is \"t\" (expected `time_us`",
    );
}

#[test]
fn csv_no_sensor_columns() {
    let (p, e) = csv_err("time_us\n0\n");
    assert!(matches!(e.kind, LoadErrorKind::NoSensorColumns), "{e}");
    assert_starts(&e, &p, ":1: no sensor columns");
}

#[test]
fn csv_bad_column_name() {
    for (header, shown, col) in [
        ("time_us,bead_9,force", "\"force\"", 3),
        ("time_us,bead_x", "\"bead_x\"", 2),
        ("time_us,bead_", "\"bead_\"", 2),
        ("time_us,bead_-4", "\"bead_-4\"", 2),
        ("time_us,bead_+4", "\"bead_+4\"", 2),
        ("time_us,bead_4,", "\"\"", 3),
        ("time_us,bead_9,time_us", "\"time_us\"", 3),
    ] {
        let (p, e) = csv_err(format!("{header}\n0,1,2\n"));
        assert!(
            matches!(&e.kind, LoadErrorKind::BadColumnName { found } if found == shown),
            "{header}: {e}"
        );
        assert_starts(&e, &p, &format!(":1:{col}: {shown} is not a sensor column"));
        assert_contains(&e, &["bead_<n>", "positive integer"]);
    }
}

#[test]
fn csv_duplicate_columns() {
    let (p, e) = csv_err("time_us,bead_9,bead_16,bead_9\n0,1,2,3\n");
    assert!(
        matches!(&e.kind, LoadErrorKind::DuplicateColumn { first: 2, .. }),
        "{e}"
    );
    assert_starts(
        &e,
        &p,
        ":1:4 (bead_9): duplicate column bead_9 (already column 2)",
    );
    // Same bead, different spelling.
    let (_, e) = csv_err("time_us,bead_9,bead_09\n0,1,2\n");
    assert!(
        matches!(&e.kind, LoadErrorKind::DuplicateColumn { .. }),
        "{e}"
    );
}

#[test]
fn csv_sensor_outside_chain() {
    let (p, e) = csv_err("time_us,bead_9,bead_71\n0,1,2\n");
    assert!(matches!(
        e.kind,
        LoadErrorKind::SensorOutOfRange {
            bead: 71,
            n_beads: 70
        }
    ));
    assert_starts(
        &e,
        &p,
        ":1:3 (bead_71): sensor bead 71 is not in the chain (expected 1..=70",
    );

    let (_, e) = csv_err("time_us,bead_0\n0,1\n");
    assert!(
        matches!(e.kind, LoadErrorKind::SensorOutOfRange { bead: 0, .. }),
        "{e}"
    );
    assert_contains(&e, &["striker"]);
}

#[test]
fn csv_non_numeric_cell() {
    let (p, e) = csv_err("time_us,bead_9,bead_16\n0,0,0\n0.2,1,2\n0.4,3,abc\n");
    assert!(matches!(
        &e.kind,
        LoadErrorKind::NotANumber { cell, .. } if cell == "\"abc\""
    ));
    assert_eq!((e.line, e.column), (Some(4), Some(3)));
    assert_eq!(e.column_name.as_deref(), Some("bead_16"));
    assert_eq!(
        msg(&e),
        format!(
            "{}:4:3 (bead_16): \"abc\" is not a number (expected a force in N)",
            p.display()
        )
    );

    let (p, e) = csv_err("time_us,bead_9\n0,0\nx1,2\n");
    assert_starts(
        &e,
        &p,
        ":3:1 (time_us): \"x1\" is not a number (expected a time in µs)",
    );

    let (p, e) = csv_err("time_us,bead_9\n0,0\n1,\n");
    assert!(matches!(&e.kind, LoadErrorKind::NotANumber { cell, .. } if cell == "\"\""));
    assert_starts(&e, &p, ":3:2 (bead_9): \"\" is not a number");
}

#[test]
fn csv_non_finite_cells() {
    for (cell, col, name) in [
        ("NaN", 2, "bead_9"),
        ("inf", 2, "bead_9"),
        ("-infinity", 1, "time_us"),
    ] {
        let row = if col == 1 {
            format!("{cell},1")
        } else {
            format!("1,{cell}")
        };
        let (p, e) = csv_err(format!("time_us,bead_9\n0,0\n{row}\n"));
        assert!(
            matches!(&e.kind, LoadErrorKind::NonFinite { .. }),
            "{cell}: {e}"
        );
        assert_starts(
            &e,
            &p,
            &format!(":3:{col} ({name}): \"{cell}\" is not finite"),
        );
    }
}

#[test]
fn csv_short_and_long_rows() {
    let (p, e) = csv_err("time_us,bead_9,bead_16\n0,0,0\n1,2\n");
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
    assert_starts(&e, &p, ":3: the row has 2 fields (expected 3");

    let (p, e) = csv_err("time_us,bead_9,bead_16\n0,0,0\n1,2,3\n2,3,4,5\n");
    assert!(
        matches!(
            e.kind,
            LoadErrorKind::RowLength {
                found: 4,
                expected: 3
            }
        ),
        "{e}"
    );
    assert_starts(&e, &p, ":4:4: the row has 4 fields");
}

#[test]
fn csv_time_not_strictly_increasing() {
    let (p, e) = csv_err("time_us,bead_9\n0,0\n0.2,1\n0.2,2\n");
    assert!(
        matches!(
            e.kind,
            LoadErrorKind::TimeNotIncreasing {
                previous_line: 3,
                ..
            }
        ),
        "{e}"
    );
    assert_starts(
        &e,
        &p,
        ":4:1 (time_us): time 0.2 µs is not after the previous sample's 0.2 µs on line 3",
    );

    let (p, e) = csv_err("time_us,bead_9\n0,0\n0.2,1\n0.1,2\n");
    assert!(
        matches!(e.kind, LoadErrorKind::TimeNotIncreasing { .. }),
        "{e}"
    );
    assert_starts(&e, &p, ":4:1 (time_us): time 0.1 µs");
}

#[test]
fn csv_line_numbers_count_blank_lines_and_crlf() {
    let (p, e) = csv_err("time_us,bead_9\r\n0,1\r\n\r\n\r\n1,abc\r\n");
    assert_starts(&e, &p, ":5:2 (bead_9): \"abc\"");
    let (p, e) = csv_err("\n\ntime_us,bead_9\n0,1\n\n1,2\n\n1,3\n");
    assert_starts(
        &e,
        &p,
        ":8:1 (time_us): time 1 µs is not after the previous sample's 1 µs on line 6",
    );
    let (p, e) = csv_err("time_us,bead_9\n0,\"1\"\n \n1,x\n");
    assert_starts(&e, &p, ":4:2 (bead_9): \"x\"");
}

#[test]
fn csv_binary_content() {
    let (p, e) = csv_err(b"time_us,bead_9\n0,1\n1,\0\0\x01\n".as_slice());
    assert!(matches!(e.kind, LoadErrorKind::Binary), "{e}");
    assert_starts(&e, &p, ":3:2: contains a NUL byte");

    // A PNG header.
    let (p, e) = csv_err(b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR".as_slice());
    assert!(
        matches!(e.kind, LoadErrorKind::InvalidUtf8 { byte: 0x89 }),
        "{e}"
    );
    assert_starts(&e, &p, ":1:1: invalid UTF-8 (byte 0x89)");
}

#[test]
fn csv_invalid_utf8() {
    let (p, e) = csv_err(b"time_us,bead_9\n0,1\n1,2\xc3\x28\n".as_slice());
    assert!(
        matches!(e.kind, LoadErrorKind::InvalidUtf8 { byte: 0xc3 }),
        "{e}"
    );
    assert_starts(&e, &p, ":3:2: invalid UTF-8");
}

#[test]
fn csv_garbage_text() {
    let (p, e) = csv_err("lorem ipsum dolor sit amet\nconsectetur \"adipiscing\n");
    assert!(
        matches!(e.kind, LoadErrorKind::BadFirstColumn { .. }),
        "{e}"
    );
    assert_starts(
        &e,
        &p,
        ":1:1: the first column is \"lorem ipsum dolor sit amet\"",
    );
}

#[test]
fn long_cells_are_shortened_in_messages() {
    let long = "x".repeat(500);
    let (_, e) = csv_err(format!("time_us,bead_9\n0,{long}\n"));
    let m = msg(&e);
    assert!(m.len() < 200, "{m}");
    assert!(m.contains("…"), "{m}");
}

#[test]
fn error_source_and_path_accessor() {
    let dir = tmpdir("src");
    let p = dir.join("x.toml");
    std::fs::create_dir_all(&p).unwrap();
    let e = load_manifest(&p).unwrap_err();
    assert_eq!(e.path(), p.as_path());
    assert!(std::error::Error::source(&e).is_some());
}

// ---------------------------------------------------------------- [sensors] and the velocity sd

/// MANIFEST (sensors at beads 9 and 16) with `extra` appended.
fn with_sensors(extra: &str) -> String {
    format!("{MANIFEST}{extra}")
}

#[test]
fn manifest_without_new_keys_states_nothing() {
    let dir = tmpdir("no-new-keys");
    write(&dir, "steel-01.csv", CSV);
    let x = load_manifest(&write(&dir, "m.toml", MANIFEST)).unwrap();
    assert_eq!(x.impact_velocity_sd_m_s, None);
    assert!(x.calibration.is_ideal());
    assert_eq!(x.calibration, SensorCalibration::default());
    let m = Manifest::from_toml_str(MANIFEST, Path::new("m.toml")).unwrap();
    assert_eq!(m.traces_format, None);
    assert!(!m.to_toml_string().contains("sensors"));
}

#[test]
fn sensors_and_velocity_sd_are_read() {
    let dir = tmpdir("sensors");
    write(&dir, "steel-01.csv", CSV);
    let text = with_sensors(
        "impact_velocity_sd_m_s = 0.03\n\n[sensors]\ngain_sd = 0.03\nrc_us = 1000\nrc_sd_us = 200\n\n\
         [sensors.bead_9]\ngain = 1.02\ngain_sd = 0.01\n\n[sensors.bead_16]\ngain = 0.98\n",
    );
    // `impact_velocity_sd_m_s` must be a top-level key: put it before the tables.
    let text = text
        .replacen("impact_velocity_sd_m_s = 0.03\n", "", 1)
        .replacen(
            "impact_velocity_m_s = 1.77\n",
            "impact_velocity_m_s = 1.77\nimpact_velocity_sd_m_s = 0.03\n",
            1,
        );
    let x = load_manifest(&write(&dir, "m.toml", &text)).unwrap();
    assert_eq!(x.impact_velocity_sd_m_s, Some(0.03));
    let c = &x.calibration;
    assert_eq!(
        (c.gain_sd, c.rc_us, c.rc_sd_us),
        (Some(0.03), Some(1000.0), Some(200.0))
    );
    assert_eq!(
        c.per_bead.get(&9),
        Some(&BeadCalibration {
            gain: Some(1.02),
            gain_sd: Some(0.01)
        })
    );
    assert_eq!(c.gain_prior(9), (1.02, Some(0.01)));
    assert_eq!(c.gain_prior(16), (0.98, Some(0.03)));
    // An empty [sensors] table states nothing.
    let y = load_manifest(&write(&dir, "e.toml", with_sensors("[sensors]\n"))).unwrap();
    assert!(y.calibration.is_ideal());
}

#[test]
fn round_trip_sensors_and_velocity_sd() {
    let dir = tmpdir("rt-sensors");
    let mut x = Experiment::new(
        dir.join("s.toml"),
        Material::custom("odd", 0.1 + 0.2, 193.0, 0.3),
        70,
        1.0 / 3.0,
    );
    x.impact_velocity_sd_m_s = Some(0.01 / 3.0);
    x.calibration = SensorCalibration {
        gain_sd: Some(0.1 + 0.2),
        rc_us: Some(1000.0 / 7.0),
        rc_sd_us: Some(2.0f64.sqrt()),
        per_bead: [
            (
                9,
                BeadCalibration {
                    gain: Some(1.0 + 1e-15),
                    gain_sd: None,
                },
            ),
            (
                40,
                BeadCalibration {
                    gain: None,
                    gain_sd: Some(0.01),
                },
            ),
            (63, BeadCalibration::default()),
        ]
        .into_iter()
        .collect(),
    };
    x.traces = Some(awkward_traces());
    x.save().unwrap();
    let y = load_manifest(&dir.join("s.toml")).unwrap();
    assert_eq!(y, x);
    // Only the gain sd given: no other key is written.
    let mut z = Experiment::new(dir.join("g.toml"), Material::steel(), 9, 1.5);
    z.calibration.gain_sd = Some(0.05);
    z.write_manifest(&dir.join("g.toml")).unwrap();
    let text = std::fs::read_to_string(dir.join("g.toml")).unwrap();
    assert!(text.contains("[sensors]\ngain_sd = 0.05\n"), "{text}");
    assert!(!text.contains("rc_us"), "{text}");
    assert_eq!(load_manifest(&dir.join("g.toml")).unwrap(), z);
    // The manifest text, too.
    let m = z.to_manifest();
    assert_eq!(
        Manifest::from_toml_str(&m.to_toml_string(), Path::new("g.toml")).unwrap(),
        m
    );
}

/// `extra` appended to MANIFEST gives NotPhysical for `key` with `value`, at `line`.
fn assert_sensor_not_physical(extra: &str, key: &str, value: &str, expected: &str, line: usize) {
    let (p, e) = manifest_err(with_sensors(extra));
    match &e.kind {
        LoadErrorKind::NotPhysical {
            key: k, value: v, ..
        } => {
            assert_eq!((k.as_str(), v.as_str()), (key, value), "{e}")
        }
        k => panic!("{extra}: expected NotPhysical, got {k:?} ({e})"),
    }
    assert_starts(
        &e,
        &p,
        &format!(":{line}:1: `{key}` = {value} is not physical"),
    );
    assert_contains(&e, &[expected]);
}

#[test]
fn non_physical_sensor_values() {
    let g = "sensors.gain_sd";
    assert_sensor_not_physical("[sensors]\ngain_sd = 0\n", g, "0", "0 < gain_sd < 0.5", 9);
    assert_sensor_not_physical("[sensors]\ngain_sd = -0.03\n", g, "-0.03", "< 0.5", 9);
    assert_sensor_not_physical("[sensors]\ngain_sd = 0.5\n", g, "0.5", "< 0.5", 9);
    assert_sensor_not_physical("[sensors]\ngain_sd = nan\n", g, "NaN", "< 0.5", 9);
    let r = "sensors.rc_us";
    assert_sensor_not_physical("[sensors]\nrc_us = 0\n", r, "0", "> 0 µs", 9);
    assert_sensor_not_physical("[sensors]\nrc_us = -1000\n", r, "-1000", "> 0 µs", 9);
    let s = "sensors.rc_sd_us";
    assert_sensor_not_physical(
        "[sensors]\nrc_us = 1000\nrc_sd_us = 0\n",
        s,
        "0",
        "> 0 µs",
        10,
    );
    assert_sensor_not_physical(
        "[sensors]\nrc_us = 1000\nrc_sd_us = -5\n",
        s,
        "-5",
        "> 0 µs",
        10,
    );
    assert_sensor_not_physical(
        "[sensors]\nrc_us = 100\nrc_sd_us = 100\n",
        s,
        "100",
        "smaller than rc_us",
        10,
    );
    let b = "sensors.bead_9.gain";
    assert_sensor_not_physical("[sensors.bead_9]\ngain = 0\n", b, "0", "gain > 0", 9);
    assert_sensor_not_physical(
        "[sensors.bead_9]\ngain = -1.02\n",
        b,
        "-1.02",
        "gain > 0",
        9,
    );
    let b = "sensors.bead_9.gain_sd";
    assert_sensor_not_physical("[sensors.bead_9]\ngain_sd = 0.7\n", b, "0.7", "< 0.5", 9);
    assert_sensor_not_physical("[sensors.bead_9]\ngain_sd = 0\n", b, "0", "< 0.5", 9);
}

#[test]
fn non_physical_velocity_sd() {
    let k = "impact_velocity_sd_m_s";
    for (sd, shown, expected) in [
        ("0", "0", "> 0 m/s"),
        ("-0.03", "-0.03", "> 0 m/s"),
        ("1.77", "1.77", "smaller than impact_velocity_m_s"),
        ("2", "2", "smaller than impact_velocity_m_s"),
        ("inf", "inf", "finite"),
    ] {
        assert_not_physical(k, &format!("{k} = {sd}"), k, shown, expected);
    }
    let (_, e) = manifest_err(manifest_with("", &format!("{k} = \"0.03\"")));
    assert!(
        matches!(&e.kind, LoadErrorKind::WrongType { key, .. } if key == k),
        "{e}"
    );
}

#[test]
fn rc_sd_without_rc() {
    let (p, e) = manifest_err(with_sensors("[sensors]\nrc_sd_us = 200\n"));
    assert!(
        matches!(&e.kind, LoadErrorKind::InvalidValue { key, .. } if key == "sensors.rc_sd_us"),
        "{e}"
    );
    assert_starts(&e, &p, ":9:1: `sensors.rc_sd_us` = 200 is invalid");
    assert_contains(&e, &["rc_us"]);
}

#[test]
fn sensor_table_outside_the_chain() {
    for (table, bead) in [("bead_71", 71), ("bead_0", 0), ("bead_99999999", 99999999)] {
        let (p, e) = manifest_err(with_sensors(&format!("[sensors.{table}]\ngain = 1.01\n")));
        assert!(
            matches!(&e.kind, LoadErrorKind::BeadOutOfRange { bead: b, n_beads: 70, .. } if *b == bead),
            "{e}"
        );
        assert_starts(
            &e,
            &p,
            &format!(":8:1: `sensors.{table}` names bead {bead}"),
        );
        assert_contains(&e, &["1..=70"]);
    }
}

#[test]
fn sensor_table_for_a_bead_not_recorded() {
    let (p, e) = manifest_err(with_sensors(
        "[sensors]\ngain_sd = 0.02\n\n[sensors.bead_40]\ngain = 1.01\n",
    ));
    match &e.kind {
        LoadErrorKind::SensorNotRecorded {
            key,
            bead,
            recorded,
        } => {
            assert_eq!((key.as_str(), *bead), ("sensors.bead_40", 40));
            assert_eq!(recorded, &vec![9, 16]);
        }
        k => panic!("expected SensorNotRecorded, got {k:?}"),
    }
    assert_starts(&e, &p, ":11:1: [sensors.bead_40]: bead 40 is not recorded");
    assert_contains(&e, &["beads 9, 16"]);
    // Without traces, any bead of the chain is accepted.
    let dir = tmpdir("no-traces-sensors");
    let text = manifest_with("traces", "") + "[sensors.bead_40]\ngain = 1.01\n";
    let x = load_manifest(&write(&dir, "m.toml", text)).unwrap();
    assert_eq!(x.calibration.gain_prior(40), (1.01, None));
}

#[test]
fn malformed_sensor_tables() {
    for (table, line) in [
        ("bead_x", 8),
        ("bead_", 8),
        ("beads_9", 8),
        ("bead9", 8),
        ("sensor_9", 8),
    ] {
        let (p, e) = manifest_err(with_sensors(&format!("[sensors.{table}]\ngain = 1.01\n")));
        assert!(
            matches!(&e.kind, LoadErrorKind::BadSensorTable { key, .. } if key == &format!("sensors.{table}")),
            "{table}: {e}"
        );
        assert_starts(
            &e,
            &p,
            &format!(":{line}:1: [sensors.{table}] is not a sensor table"),
        );
        assert_contains(&e, &["[sensors.bead_<n>]"]);
    }
    // A bead key that is not a table.
    let (p, e) = manifest_err(with_sensors("[sensors]\nbead_9 = 1.02\n"));
    assert!(
        matches!(&e.kind, LoadErrorKind::WrongType { key, .. } if key == "sensors.bead_9"),
        "{e}"
    );
    assert_starts(&e, &p, ":9:1:");
    // The same bead twice.
    let (p, e) = manifest_err(with_sensors(
        "[sensors.bead_9]\ngain = 1\n[sensors.bead_09]\ngain = 1\n",
    ));
    assert!(
        matches!(&e.kind, LoadErrorKind::DuplicateSensorTable { bead: 9, .. }),
        "{e}"
    );
    assert_starts(&e, &p, ":");
    // [sensors] not a table.
    let (_, e) = manifest_err(manifest_with("", "sensors = 3"));
    assert!(
        matches!(&e.kind, LoadErrorKind::WrongType { key, .. } if key == "sensors"),
        "{e}"
    );
}

#[test]
fn unknown_keys_in_sensor_tables() {
    let (p, e) = manifest_err(with_sensors("[sensors]\ngain_sdd = 0.03\n"));
    assert!(
        matches!(&e.kind, LoadErrorKind::UnknownKey { section: Some(s), suggestion: Some(g), .. }
            if s == "sensors" && g == "gain_sd"),
        "{e}"
    );
    assert_starts(
        &e,
        &p,
        ":9:1: unknown key `gain_sdd` in [sensors] (did you mean `gain_sd`?)",
    );
    let (_, e) = manifest_err(with_sensors("[sensors]\nrc = 1000\n"));
    assert_contains(&e, &["did you mean `rc_us`?"]);
    let (_, e) = manifest_err(with_sensors("[sensors]\ncolour = 1\n"));
    assert_contains(
        &e,
        &["expected one of: gain_sd, rc_us, rc_sd_us, [sensors.bead_<n>]"],
    );
    let (p, e) = manifest_err(with_sensors("[sensors.bead_9]\ngian = 1.02\n"));
    assert_starts(
        &e,
        &p,
        ":9:1: unknown key `gian` in [sensors.bead_9] (did you mean `gain`?)",
    );
}
