//! Oscilloscope files as they come (`[traces]` as a table): files written the way common scopes
//! export CSV, each loaded and compared with the native traces of the same numbers, and one test
//! per kind of bad input.

use granfit::io::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

fn tmpdir(tag: &str) -> PathBuf {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::SeqCst);
    let dir = std::env::temp_dir().join(format!("granfit-scope-{}-{tag}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const HEAD: &str = "material = \"steel\"\nbeads = 70\nimpact_velocity_m_s = 1.77\n";

/// The recording every file below holds: time in µs, forces in N at beads 9 and 24.
const TIMES_US: [f64; 6] = [-0.4, -0.2, 0.0, 0.2, 0.4, 0.6];
const F9: [f64; 6] = [0.0, 0.01, 1.5, 3.25, 2.0, 0.5];
const F24: [f64; 6] = [-0.002, 0.0, 0.0, 0.125, 0.75, 1.25];

/// The native traces of those numbers.
fn native() -> Traces {
    let mut csv = String::from("time_us,bead_9,bead_24\n");
    for i in 0..6 {
        csv.push_str(&format!("{},{},{}\n", TIMES_US[i], F9[i], F24[i]));
    }
    Traces::parse_csv(csv.as_bytes(), Path::new("native.csv"), 70).unwrap()
}

/// Writes `table` (the manifest's `[traces]` table and sub-tables) and `csv` as `scope.csv`;
/// loads the manifest.
fn load(table: &str, csv: &str) -> (PathBuf, Result<Experiment, LoadError>) {
    let dir = tmpdir("s");
    std::fs::write(dir.join("scope.csv"), csv).unwrap();
    let p = dir.join("m.toml");
    std::fs::write(
        &p,
        format!("{HEAD}\n[traces]\nfile = \"scope.csv\"\n{table}"),
    )
    .unwrap();
    let r = load_manifest(&p);
    (dir, r)
}

fn traces(table: &str, csv: &str) -> Traces {
    let (_, r) = load(table, csv);
    r.unwrap_or_else(|e| panic!("{e}")).traces.unwrap()
}

fn err(table: &str, csv: &str) -> (PathBuf, LoadError) {
    let (dir, r) = load(table, csv);
    (dir, r.expect_err("expected an error"))
}

/// Same beads, same samples; values within `rel` (0: bit-exact).
fn assert_same(t: &Traces, rel: f64) {
    let n = native();
    assert_eq!(t.beads, n.beads);
    assert!(t.validate().is_ok());
    let close = |a: &[f64], b: &[f64]| {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| (x - y).abs() <= rel * y.abs().max(1.0))
    };
    if rel == 0.0 {
        assert_eq!(t, &n);
    } else {
        assert!(close(&t.time_us, &n.time_us), "{:?}", t.time_us);
        for (a, b) in t.forces.iter().zip(&n.forces) {
            assert!(close(a, b), "{a:?} vs {b:?}");
        }
    }
}

fn assert_contains(e: &LoadError, parts: &[&str]) {
    let m = e.to_string();
    for p in parts {
        assert!(m.contains(p), "message {m:?} should contain {p:?}");
    }
}

// ---------------------------------------------------------------- the scopes' layouts

/// Tektronix (MDO/MSO): metadata lines, then `TIME,CH1,...`, time in s, scientific notation.
fn tektronix() -> String {
    let mut s = String::from(
        "Model,MDO3024\nFirmware Version,1.26\n,\nWaveform Type,ANALOG\nPoint Format,Y\n\
         Horizontal Units,s\nHorizontal Scale,4e-07\nSample Interval,2e-07\nRecord Length,6\n\
         Gating,0.0% to 100.0%\nProbe Attenuation,1,1,1,1\nVertical Units,V,V,V,V\n\
         Vertical Offset,0,0,0,0\nLabel,,,,\n,,,,\nTIME,CH1,CH2,CH3,CH4\n",
    );
    for i in 0..6 {
        s.push_str(&format!(
            "{:.7e},{:e},{:e},{:e},0.0\n",
            TIMES_US[i] * 1e-6,
            F9[i],
            0.5,
            F24[i]
        ));
    }
    s
}

#[test]
fn tektronix_style() {
    let csv = tektronix();
    assert!(csv.contains("-4.0000000e-7,"), "{csv}");
    let table = "time_unit = \"s\"\n[traces.columns]\nCH1 = 9\nCH3 = 24\n";
    // The header is found after the metadata; times convert exactly.
    assert_same(&traces(table, &csv), 0.0);
    // Counted by hand, the same.
    let counted = format!("skip_lines = 15\ntime_column = \"TIME\"\n{table}");
    assert_same(&traces(&counted, &csv), 0.0);
    // Columns by number (the header row is still the row before the data).
    let numbered = "time_unit = \"s\"\ntime_column = 1\n[traces.columns]\n\"2\" = 9\n\"4\" = 24\n";
    assert_same(&traces(numbered, &csv), 0.0);
}

/// Keysight / Agilent InfiniiVision: `x-axis,1,2`, a units row `second,Volt,Volt`, volts.
#[test]
fn keysight_style() {
    let mut csv = String::from("x-axis,1,2\nsecond,Volt,Volt\n");
    for i in 0..6 {
        csv.push_str(&format!(
            "{:.8E},{:E},{:E}\n",
            TIMES_US[i] * 1e-6,
            F9[i] / 21.7,
            F24[i] / 10.0 + 0.003
        ));
    }
    let table = "time_unit = \"s\"\n[traces.columns]\n\"1\" = 9\n\"2\" = 24\n\
                 [traces.n_per_v]\n\"1\" = 21.7\n\"2\" = 10\n[traces.offset]\n\"2\" = 0.003\n";
    let t = traces(table, &csv);
    assert_same(&t, 1e-12);
    // Keysight's "1" is the channel's header, not the first column.
    assert_eq!(t.column(9).unwrap()[3], 3.25f64 / 21.7 * 21.7);
}

/// Rigol (DS1000Z): `X,CH1,CH2,Start,Increment`, a units row holding Start and Increment, rows
/// with trailing empty fields; time = Start + X · Increment.
#[test]
fn rigol_style() {
    let mut csv =
        String::from("X,CH1,CH2,Start,Increment,\nSequence,Volt,Volt,-4.0e-07,2.0e-07,\n");
    for i in 0..6 {
        csv.push_str(&format!("{i},{:e},{:e},,\n", F9[i], F24[i]));
    }
    let table = "time_column = \"X\"\ntime_unit = \"s\"\ntime_start = \"Start\"\n\
                 time_increment = \"Increment\"\n[traces.columns]\nCH1 = 9\nCH2 = 24\n";
    assert_same(&traces(table, &csv), 1e-12);
    // The same with the numbers in the manifest and the row's number as time.
    let table = "time_column = \"index\"\ntime_unit = \"us\"\ntime_start = -0.4\n\
                 time_increment = 0.2\n[traces.columns]\nCH1 = 9\nCH2 = 24\n";
    assert_same(&traces(table, &csv), 1e-12);
}

/// Semicolons, CRLF, a decimal comma, time in ms (a spreadsheet's export).
#[test]
fn semicolon_crlf_decimal_comma() {
    let mut csv = String::from("\u{feff}Zeit;Kanal A;Kanal B\r\nms;V;V\r\n");
    for i in 0..6 {
        let row = format!("{};{};{}", TIMES_US[i] / 1000.0, F9[i], F24[i]).replace('.', ",");
        csv.push_str(&row);
        csv.push_str("\r\n");
    }
    let table = "delimiter = \";\"\ndecimal = \",\"\ntime_unit = \"ms\"\n\
                 [traces.columns]\n\"Kanal A\" = 9\n\"kanal b\" = 24\n";
    assert_same(&traces(table, &csv), 1e-12);
    // Detected delimiter, decimal point, trailing empty fields, case-insensitive names.
    let mut csv = String::from("TIME;CH1;CH2;\r\n");
    for i in 0..6 {
        csv.push_str(&format!(
            "{:e};{};{};\r\n",
            TIMES_US[i] * 1e-6,
            F9[i],
            F24[i]
        ));
    }
    let table = "time_unit = \"s\"\ntime_column = \"time\"\n[traces.columns]\nch1 = 9\nCH2 = 24\n";
    assert_same(&traces(table, &csv), 0.0);
}

/// Tabs, no header (columns by number), a time offset; and native `bead_<n>` headers with only
/// a unit.
#[test]
fn tabs_without_header_and_native_names() {
    let mut csv = String::new();
    for i in 0..6 {
        csv.push_str(&format!("{}\t{}\t{}\n", TIMES_US[i] + 10.0, F9[i], F24[i]));
    }
    let table = "header = false\ntime_offset_us = -10\n[traces.columns]\n\"2\" = 9\n\"3\" = 24\n";
    assert_same(&traces(table, &csv), 1e-12);

    let mut csv = String::from("time_ms,bead_9,bead_24\n");
    for i in 0..6 {
        csv.push_str(&format!("{},{},{}\n", TIMES_US[i] / 1000.0, F9[i], F24[i]));
    }
    assert_same(&traces("time_unit = \"ms\"\n", &csv), 1e-12);
}

#[test]
fn file_only_table_is_the_string_form() {
    let mut csv = String::from("time_us,bead_9,bead_24\n");
    for i in 0..6 {
        csv.push_str(&format!("{},{},{}\n", TIMES_US[i], F9[i], F24[i]));
    }
    let (_, r) = load("", &csv);
    let x = r.unwrap();
    assert_same(x.traces.as_ref().unwrap(), 0.0);
    let m = x.to_manifest();
    assert_eq!(m.traces_format, None);
    assert!(m.to_toml_string().contains("traces = \"scope.csv\"\n"));
}

#[test]
fn traces_table_round_trips_as_text() {
    let text = format!(
        "{HEAD}\n[traces]\nfile = \"data/scope 1.csv\"\nskip_lines = 3\ndelimiter = \"\\t\"\n\
         decimal = \",\"\ntime_column = 2\ntime_unit = \"ms\"\ntime_start = \"Start\"\n\
         time_increment = 0.0002\ntime_offset_us = 0.1\n[traces.columns]\n\"1\" = 9\n\"CH 2\" = 24\n\
         [traces.n_per_v]\n\"1\" = 21.7\n[traces.offset]\n\"CH 2\" = -0.003\n"
    );
    let path = Path::new("m.toml");
    let m = Manifest::from_toml_str(&text, path).unwrap();
    let f = m.traces_format.as_ref().unwrap();
    assert_eq!(f.skip_lines, Some(3));
    assert_eq!(f.delimiter, Some('\t'));
    assert_eq!(f.time_column, Some(ColumnKey::Number(2)));
    assert_eq!(f.time_unit, Some(TimeUnit::Ms));
    assert_eq!(f.time_start, Some(TimeParam::Column("Start".into())));
    assert_eq!(f.columns.get("CH 2"), Some(&24));
    let again = Manifest::from_toml_str(&m.to_toml_string(), path).unwrap();
    assert_eq!(again, m);
}

/// An experiment loaded from a scope file is saved in the native layout, never over the
/// recording.
#[test]
fn saving_never_overwrites_the_recording() {
    let csv = tektronix();
    let (dir, r) = load(
        "time_unit = \"s\"\n[traces.columns]\nCH1 = 9\nCH3 = 24\n",
        &csv,
    );
    let mut x = r.unwrap();
    let e = x.save().unwrap_err();
    assert!(matches!(e.kind, LoadErrorKind::Write(_)), "{e}");
    assert_eq!(std::fs::read_to_string(dir.join("scope.csv")).unwrap(), csv);
    x.manifest_path = dir.join("native.toml");
    x.traces_path = Some(Experiment::default_traces_path(&x.manifest_path));
    x.save().unwrap();
    let y = load_manifest(&dir.join("native.toml")).unwrap();
    assert_eq!(y, x);
    assert_same(y.traces.as_ref().unwrap(), 0.0);
}

// ---------------------------------------------------------------- errors

#[test]
fn missing_column_names_it_and_lists_the_header() {
    let csv = tektronix();
    let (dir, e) = err(
        "time_unit = \"s\"\nskip_lines = 15\n[traces.columns]\nCH1 = 9\nCH_3 = 24\n",
        &csv,
    );
    match &e.kind {
        LoadErrorKind::MissingColumn {
            key,
            column,
            available,
            suggestion,
        } => {
            assert_eq!(key, "traces.columns.CH_3");
            assert_eq!(column, "CH_3");
            assert_eq!(available, &["TIME", "CH1", "CH2", "CH3", "CH4"]);
            assert_eq!(suggestion.as_deref(), Some("CH3"));
        }
        k => panic!("expected MissingColumn, got {k:?}"),
    }
    assert_eq!(e.path, dir.join("scope.csv"));
    assert_eq!(e.line, Some(16));
    assert_contains(
        &e,
        &[
            "scope.csv:16: no column \"CH_3\" (named by `traces.columns.CH_3`",
            "\"TIME\", \"CH1\", \"CH2\", \"CH3\", \"CH4\"",
            "did you mean \"CH3\"?",
        ],
    );
    // The time column, by name; and a column number beyond the header.
    let (_, e) = err(
        "skip_lines = 15\ntime_column = \"Time_s\"\n[traces.columns]\nCH1 = 9\n",
        &csv,
    );
    assert!(
        matches!(&e.kind, LoadErrorKind::MissingColumn { key, .. } if key == "traces.time_column"),
        "{e}"
    );
    let (_, e) = err("skip_lines = 15\n[traces.columns]\n\"9\" = 9\n", &csv);
    assert!(
        matches!(&e.kind, LoadErrorKind::MissingColumn { .. }),
        "{e}"
    );
    // Without skip_lines, no row names the columns.
    let (_, e) = err("[traces.columns]\nCH7 = 9\n", &csv);
    assert!(
        matches!(&e.kind, LoadErrorKind::HeaderNotFound { columns } if columns == &["CH7"]),
        "{e}"
    );
    assert_contains(&e, &["skip_lines"]);
}

#[test]
fn bad_unit_delimiter_and_decimal() {
    let (dir, e) = err("time_unit = \"sec\"\n", "TIME,CH1\n0,1\n");
    assert!(
        matches!(&e.kind, LoadErrorKind::InvalidValue { key, .. } if key == "traces.time_unit"),
        "{e}"
    );
    assert_eq!(e.path, dir.join("m.toml"));
    assert_eq!(e.line, Some(7));
    assert_contains(&e, &["\"sec\"", "one of s, ms, us"]);
    let (_, e) = err("time_unit = \"mS\"\n", "");
    assert_contains(&e, &["did you mean \"ms\"?"]);
    let (_, e) = err("delimiter = \"|\"\n", "");
    assert!(
        matches!(&e.kind, LoadErrorKind::InvalidValue { key, .. } if key == "traces.delimiter"),
        "{e}"
    );
    let (_, e) = err("delimiter = \",\"\ndecimal = \",\"\n", "");
    assert!(
        matches!(&e.kind, LoadErrorKind::InvalidValue { key, .. } if key == "traces.decimal"),
        "{e}"
    );
    let (_, e) = err("time_start = 0\n", "");
    assert_contains(&e, &["time_increment"]);
    let (_, e) = err("time_column = \"index\"\n", "");
    assert_contains(&e, &["time_increment"]);
    let (_, e) = err("time_increment = 0\n", "");
    assert!(
        matches!(&e.kind, LoadErrorKind::NotPhysical { key, .. } if key == "traces.time_increment"),
        "{e}"
    );
}

#[test]
fn non_numeric_cell_has_line_and_column() {
    let csv = "x-axis,1,2\nsecond,Volt,Volt\n0,1,2\n1e-7,1,2\n2e-7,1,abc\n";
    let table = "time_unit = \"s\"\n[traces.columns]\n\"1\" = 9\n\"2\" = 24\n[traces.n_per_v]\n\"2\" = 10\n";
    let (dir, e) = err(table, csv);
    assert!(
        matches!(&e.kind, LoadErrorKind::NotANumber { cell, .. } if cell == "\"abc\""),
        "{e}"
    );
    assert_eq!(e.path, dir.join("scope.csv"));
    assert_eq!(
        (e.line, e.column, e.column_name.as_deref()),
        (Some(5), Some(3), Some("2"))
    );
    // A time that is not a number, after data rows.
    let (_, e) = err(table, "x-axis,1,2\n0,1,2\nsoon,1,2\n");
    assert_eq!((e.line, e.column), (Some(3), Some(1)));
    assert_contains(&e, &["a time in s"]);
    // A row too short for a mapped column.
    let (_, e) = err(table, "x-axis,1,2\n0,1,2\n1e-7,1\n");
    assert!(
        matches!(
            &e.kind,
            LoadErrorKind::ShortRow {
                found: 2,
                needed: 3,
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(e.line, Some(3));
    // Times not increasing after conversion; an empty file; a header only.
    let (_, e) = err(table, "x-axis,1,2\n0,1,2\n1e-7,1,2\n1e-7,1,2\n");
    assert!(
        matches!(
            &e.kind,
            LoadErrorKind::TimeNotIncreasing {
                previous_line: 3,
                ..
            }
        ),
        "{e}"
    );
    let (_, e) = err(table, "");
    assert!(matches!(&e.kind, LoadErrorKind::EmptyCsv), "{e}");
    let (_, e) = err(table, "x-axis,1,2\nsecond,Volt,Volt\n");
    assert!(matches!(&e.kind, LoadErrorKind::NoData), "{e}");
    // A Rigol file whose units row lacks the Increment.
    let (_, e) = err(
        "time_column = \"X\"\ntime_increment = \"Increment\"\n[traces.columns]\nCH1 = 9\n",
        "X,CH1,Increment\nSequence,Volt,\n0,1,\n",
    );
    assert!(
        matches!(&e.kind, LoadErrorKind::MissingTimeParameter { .. }),
        "{e}"
    );
}

#[test]
fn bead_mapped_twice_or_outside_the_chain() {
    let (dir, e) = err("[traces.columns]\nCH1 = 9\nCH2 = 9\n", "");
    assert!(
        matches!(&e.kind, LoadErrorKind::BeadMappedTwice { key, first, bead: 9 }
            if key == "traces.columns.CH2" && first == "traces.columns.CH1"),
        "{e}"
    );
    assert_eq!((e.path.clone(), e.line), (dir.join("m.toml"), Some(9)));
    let (_, e) = err("[traces.columns]\nCH1 = 71\n", "");
    assert!(
        matches!(
            &e.kind,
            LoadErrorKind::BeadOutOfRange {
                bead: 71,
                n_beads: 70,
                ..
            }
        ),
        "{e}"
    );
    let (_, e) = err("[traces.columns]\nCH1 = 0\n", "");
    assert!(
        matches!(&e.kind, LoadErrorKind::BeadOutOfRange { bead: 0, .. }),
        "{e}"
    );
    let (_, e) = err("[traces.columns]\nCH1 = \"bead_9\"\n", "");
    assert!(
        matches!(&e.kind, LoadErrorKind::WrongType { key, .. } if key == "traces.columns.CH1"),
        "{e}"
    );
    // Two keys for one column; a sensor on the time column.
    let csv = "TIME,CH1,CH2\n0,1,2\n";
    let (_, e) = err("[traces.columns]\nCH1 = 9\n\"2\" = 24\n", csv);
    assert!(
        matches!(&e.kind, LoadErrorKind::ColumnMappedTwice { .. }),
        "{e}"
    );
    let (_, e) = err("[traces.columns]\nTIME = 9\n", csv);
    assert!(
        matches!(&e.kind, LoadErrorKind::ColumnMappedTwice { first, .. } if first == "traces.time_column"),
        "{e}"
    );
}

#[test]
fn bad_calibration() {
    for v in ["0", "-21.7", "nan"] {
        let (_, e) = err(
            &format!("[traces.columns]\nCH1 = 9\n[traces.n_per_v]\nCH1 = {v}\n"),
            "",
        );
        assert!(
            matches!(&e.kind, LoadErrorKind::NotPhysical { key, .. } if key == "traces.n_per_v.CH1"),
            "{v}: {e}"
        );
        assert_eq!(e.line, Some(10));
    }
    let (_, e) = err(
        "[traces.columns]\nCH1 = 9\nCH2 = 24\n[traces.n_per_v]\nCH3 = 2\n",
        "",
    );
    match &e.kind {
        LoadErrorKind::UnmappedColumn {
            key,
            mapped,
            suggestion,
            ..
        } => {
            assert_eq!(key, "traces.n_per_v.CH3");
            assert_eq!(mapped, &["CH1", "CH2"]);
            assert!(suggestion.is_some());
        }
        k => panic!("expected UnmappedColumn, got {k:?}"),
    }
    assert_eq!(e.line, Some(11));
    // Without [traces.columns]: the calibration must name a bead_<n> column.
    let (_, e) = err("[traces.n_per_v]\nCH1 = 2\n", "time_us,bead_9,CH1\n0,1,2\n");
    assert!(
        matches!(&e.kind, LoadErrorKind::UnmappedColumn { .. }),
        "{e}"
    );
}

#[test]
fn unknown_keys_in_traces_tables() {
    let (p, e) = err("time_units = \"s\"\n", "");
    assert!(
        matches!(&e.kind, LoadErrorKind::UnknownKey { section: Some(s), suggestion: Some(g), .. }
            if s == "traces" && g == "time_unit"),
        "{e}"
    );
    assert_eq!((e.path.clone(), e.line), (p.join("m.toml"), Some(7)));
    assert_contains(
        &e,
        &["unknown key `time_units` in [traces] (did you mean `time_unit`?)"],
    );
    let (_, e) = err("skip = 3\n", "");
    assert_contains(&e, &["did you mean `skip_lines`?"]);
    let (_, e) = err("[traces.channels]\nCH1 = 9\n", "");
    assert_contains(&e, &["did you mean `columns`?"]);
    assert_eq!(e.line, Some(7));
    // `file` is required in the table form.
    let dir = tmpdir("nofile");
    let p = dir.join("m.toml");
    std::fs::write(&p, format!("{HEAD}[traces]\ntime_unit = \"s\"\n")).unwrap();
    let e = load_manifest(&p).unwrap_err();
    assert!(
        matches!(&e.kind, LoadErrorKind::MissingKey { key, .. } if key == "traces.file"),
        "{e}"
    );
}

/// `[sensors.bead_n]` must name a bead the scope file records.
#[test]
fn sensor_table_checked_against_scope_columns() {
    let csv = "TIME,CH1\n0,1\n1,2\n";
    let (dir, r) = load(
        "[traces.columns]\nCH1 = 9\n\n[sensors.bead_24]\ngain = 1.1\n",
        csv,
    );
    let e = r.unwrap_err();
    assert!(
        matches!(&e.kind, LoadErrorKind::SensorNotRecorded { bead: 24, .. }),
        "{e}"
    );
    assert_eq!((e.path.clone(), e.line), (dir.join("m.toml"), Some(10)));
    let (_, r) = load(
        "[traces.columns]\nCH1 = 9\n\n[sensors.bead_9]\ngain = 1.1\n",
        csv,
    );
    assert_eq!(r.unwrap().calibration.gain_prior(9), (1.1, None));
}
