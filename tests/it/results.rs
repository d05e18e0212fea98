//! Results that survive a crash (`--results DIR`, `--resume`) and shards (`--shard K/N`): a
//! campaign fitted, killed with SIGKILL halfway and resumed re-fits only the unfinished shots,
//! leaves no partial file, and prints what an uninterrupted run prints; results of other inputs
//! are not reused; shards written into one folder make the whole campaign's output.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn tmpdir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("granfit-results-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn granfit(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granfit"))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap()
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

/// A campaign of `velocities` × `repeats` shots of a 40-bead steel chain in `dir/lab`.
fn campaign(dir: &Path, velocities: &str, repeats: &str) {
    ok(&granfit(
        &[
            "synth",
            "lab",
            "--material",
            "steel",
            "--beads",
            "40",
            "--sensors",
            "8,16,24,32",
            "--alpha",
            "1.74",
            "--gamma",
            "-4.9",
            "--velocities",
            velocities,
            "--repeats",
            repeats,
            "--campaign",
            "run",
            "--velocity-sd-m-s",
            "0.03",
            "--gain-sd",
            "0.02",
            "--gain-sd-stated",
            "0.02",
        ],
        dir,
    ));
}

/// The lines of a JSON document without its wall times (`"seconds"`), which differ between
/// any two runs.
fn without_times(json: &str) -> String {
    json.lines()
        .filter(|l| !l.trim_start().starts_with("\"seconds\""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Files in `dir` (recursively) whose name marks an unfinished write.
fn partial_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(partial_files(&p));
        } else if p
            .file_name()
            .unwrap()
            .to_string_lossy()
            .contains(".partial-")
        {
            out.push(p);
        }
    }
    out
}

fn json_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|r| r.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    let hidden = |p: &PathBuf| p.file_name().unwrap().to_string_lossy().starts_with('.');
    v.retain(|p| p.extension().is_some_and(|x| x == "json") && !hidden(p));
    v.sort();
    v
}

/// `reused` of the "granfit: K of N results reused" line on stderr.
fn reused(out: &Output) -> (usize, usize) {
    let err = String::from_utf8_lossy(&out.stderr);
    let line = err
        .lines()
        .find(|l| l.contains("results reused"))
        .unwrap_or_else(|| panic!("no reuse line in {err}"));
    let words: Vec<&str> = line.split_whitespace().collect();
    (words[1].parse().unwrap(), words[3].parse().unwrap())
}

/// The kill test: 60 shots, SIGKILL once a third of the results are written, then --resume.
#[test]
fn a_killed_campaign_resumes_where_it_stopped() {
    let dir = tmpdir("kill");
    campaign(&dir, "0.9,1.0,1.1,1.2,1.3,1.4,1.5,1.6,1.7,1.8,1.9,2.0", "5");
    let clean = ok(&granfit(
        &[
            "fit",
            "lab/run.toml",
            "--fit-trigger",
            "--json",
            "--results",
            "clean",
        ],
        &dir,
    ));
    assert_eq!(json_files(&dir.join("clean")).len(), 60);

    let mut child = Command::new(env!("CARGO_BIN_EXE_granfit"))
        .args([
            "fit",
            "lab/run.toml",
            "--fit-trigger",
            "--json",
            "--results",
            "res",
        ])
        .current_dir(&dir)
        .env("RAYON_NUM_THREADS", "1") // one shot at a time: a kill lands mid-campaign
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let res = dir.join("res");
    let start = Instant::now();
    while json_files(&res).len() < 20 && start.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let done = json_files(&res).len();
    assert!(
        (20..60).contains(&done),
        "killed after {done} of 60 results"
    );
    // At most the write under way is left, as a hidden temporary file (never a result);
    // the next run removes it once it is stale (aged here instead of waiting).
    let left = partial_files(&dir);
    assert!(left.len() <= 2, "{left:?}");
    for p in &left {
        assert!(p.file_name().unwrap().to_string_lossy().starts_with('.'));
        let f = std::fs::File::options().write(true).open(p).unwrap();
        f.set_modified(std::time::SystemTime::now() - Duration::from_secs(3600))
            .unwrap();
    }
    // Every result file left is whole: it parses and holds a result.
    for f in json_files(&res) {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
        assert!(v["result"]["alpha"].is_number(), "{}", f.display());
    }

    let out = granfit(
        &[
            "fit",
            "lab/run.toml",
            "--fit-trigger",
            "--json",
            "--results",
            "res",
            "--resume",
        ],
        &dir,
    );
    let resumed = ok(&out);
    // At least the results written before the kill are reused (one more may have been renamed
    // into place between the count and the kill), and only the rest is fitted.
    let (k, n) = reused(&out);
    assert_eq!(n, 60);
    assert!(
        (done..=done + 2).contains(&k),
        "reused {k}, {done} were written"
    );
    assert_eq!(json_files(&res).len(), 60);
    assert_eq!(without_times(&resumed), without_times(&clean));
    assert!(partial_files(&dir).is_empty());
    // A second resume fits nothing and prints the resumed run's output byte for byte.
    let again = granfit(
        &[
            "fit",
            "lab/run.toml",
            "--fit-trigger",
            "--json",
            "--results",
            "res",
            "--resume",
        ],
        &dir,
    );
    assert_eq!(reused(&again), (60, 60));
    assert_eq!(ok(&again), resumed);
}

/// A result is reused only for the same inputs: other settings, another recording, or
/// without --resume, the shot is fitted again.
#[test]
fn results_of_other_inputs_are_not_reused() {
    let dir = tmpdir("inputs");
    campaign(&dir, "1.2,1.5", "2");
    let first = granfit(&["fit", "lab/run.toml", "--results", "r"], &dir);
    ok(&first);
    assert_eq!(reused(&first), (0, 4));
    let same = granfit(&["fit", "lab/run.toml", "--results", "r", "--resume"], &dir);
    assert_eq!(reused(&same), (4, 4));
    assert_eq!(ok(&same), ok(&first));
    let other = granfit(
        &[
            "fit",
            "lab/run.toml",
            "--results",
            "r",
            "--resume",
            "--fit-trigger",
        ],
        &dir,
    );
    assert_eq!(reused(&other), (0, 4));
    // Another recording for one shot: that shot only.
    let traces = dir.join("lab/run-002.csv");
    let text = std::fs::read_to_string(&traces).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    let fields: Vec<&str> = lines[200].splitn(3, ',').collect();
    let edited = format!("{},0.5,{}", fields[0], fields[2]);
    assert_ne!(edited, lines[200]);
    lines[200] = &edited;
    std::fs::write(&traces, lines.join("\n") + "\n").unwrap();
    let one = granfit(
        &[
            "fit",
            "lab/run.toml",
            "--results",
            "r",
            "--resume",
            "--fit-trigger",
        ],
        &dir,
    );
    ok(&one);
    assert_eq!(reused(&one), (3, 4));
    let fresh = granfit(
        &["fit", "lab/run.toml", "--results", "r", "--fit-trigger"],
        &dir,
    );
    assert_eq!(reused(&fresh), (0, 4));
}

/// Shards: N jobs of --shard K/N into one folder, then one --resume run, print what one run
/// of the whole campaign prints (the table and its CSV), fitting nothing more.
#[test]
fn shards_make_the_whole_campaign() {
    let dir = tmpdir("shards");
    campaign(&dir, "1.1,1.3,1.5", "3");
    let whole = ok(&granfit(
        &["table", "lab/run.toml", "--csv", "whole.csv", "--no-pooled"],
        &dir,
    ));
    let mut fitted = 0;
    for k in 1..=4 {
        let shard = format!("{k}/4");
        let out = granfit(
            &[
                "table",
                "lab/run.toml",
                "--csv",
                "part.csv",
                "--no-pooled",
                "--results",
                "r",
                "--shard",
                &shard,
            ],
            &dir,
        );
        ok(&out);
        fitted += reused(&out).1;
    }
    assert_eq!(fitted, 9);
    let merged_out = granfit(
        &[
            "table",
            "lab/run.toml",
            "--csv",
            "merged.csv",
            "--no-pooled",
            "--results",
            "r",
            "--resume",
        ],
        &dir,
    );
    let merged = ok(&merged_out);
    assert_eq!(reused(&merged_out), (9, 9));
    assert_eq!(merged.replace("merged.csv", "whole.csv"), whole);
    assert_eq!(
        std::fs::read(dir.join("merged.csv")).unwrap(),
        std::fs::read(dir.join("whole.csv")).unwrap()
    );
    let bad = granfit(&["fit", "lab/run.toml", "--shard", "5/4"], &dir);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("expected K/N with 1 <= K <= N"));
}

/// A stored report is the report: every field, the windows and matrices too, bit for bit
/// (compared through `Debug`, which writes each number exactly); and a pooled table built
/// from resumed joint fits is the clean one.
#[test]
fn a_stored_report_is_the_report() {
    use granfit::estimate::studies::results::{inputs_hash, ResultStore};
    use granfit::estimate::FitSettings;
    let dir = tmpdir("lossless");
    campaign(&dir, "1.3", "1");
    let exp = granfit::io::load_manifest(&dir.join("lab/run.toml")).unwrap();
    let mut settings = FitSettings::default();
    settings.parameters.fit_trigger = true;
    let report = granfit::estimate::fit_experiment(&exp, &settings).unwrap();
    assert!(report.normal_equations.is_some() && !report.windows.is_empty());
    let store = ResultStore {
        dir: dir.join("r"),
        resume: true,
    };
    let hash = inputs_hash(&exp, "settings");
    store
        .save(&exp.manifest_path, &hash, &report, None)
        .unwrap();
    let (back, paper) = store.resume(&exp.manifest_path, &hash).unwrap();
    assert!(paper.is_none());
    assert_eq!(format!("{back:?}"), format!("{report:?}"));
    assert!(store.resume(&exp.manifest_path, "other").is_none());

    let dir = tmpdir("lossless-table");
    campaign(&dir, "1.2,1.5", "2");
    let args = ["table", "lab/run.toml", "--csv", "t.csv", "--results", "p"];
    let clean = ok(&granfit(&args, &dir));
    let resumed = granfit(&[&args[..], &["--resume"]].concat(), &dir);
    assert_eq!(reused(&resumed), (4, 4));
    assert_eq!(ok(&resumed), clean);
}

/// `granfit compare --results`: a resumed comparison prints the clean one's document byte for
/// byte, reusing every stored experiment.
#[test]
fn a_comparison_resumes() {
    let dir = tmpdir("compare");
    campaign(&dir, "1.2,1.5", "1");
    let args = [
        "compare",
        "lab/run.toml",
        "--laws",
        "laplacian,contact",
        "--json",
        "--results",
        "c",
    ];
    let first = granfit(&args, &dir);
    let clean = ok(&first);
    assert_eq!(reused(&first), (0, 2));
    let again = granfit(&[&args[..], &["--resume"]].concat(), &dir);
    assert_eq!(reused(&again), (2, 2));
    assert_eq!(ok(&again), clean);
}

/// `granfit profile --results` keeps a shot's profiles: `--resume` prints the same document
/// without re-fitting, other settings (another grid) profile again.
#[test]
fn a_profile_resumes() {
    let dir = tmpdir("profile");
    campaign(&dir, "1.4", "1");
    let shot = format!("lab/run.toml#{}", "run-001");
    let args = [
        "profile",
        shot.as_str(),
        "--params",
        "alpha",
        "--points",
        "4",
        "--json",
        "--results",
        "p",
    ];
    let first = granfit(&args, &dir);
    let clean = ok(&first);
    assert_eq!(reused(&first), (0, 1));
    let again = granfit(&[&args[..], &["--resume"]].concat(), &dir);
    assert_eq!(reused(&again), (1, 1));
    assert_eq!(ok(&again), clean);
    let other = granfit(
        &[&args[..], &["--resume", "--width-sd", "3"]].concat(),
        &dir,
    );
    assert_eq!(reused(&other), (0, 1));
    assert_ne!(ok(&other), clean);
}
