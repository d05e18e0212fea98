//! The option tables are the one definition of every command's options: the command line's
//! help shows every flag of them, the documented defaults are the library's, the CLI reference
//! (`docs/cli.md`) names every flag, and bad values name the option in each front end's spelling.

use granfit::options::compare::CompareOptions;
use granfit::options::design::DesignOptions;
use granfit::options::fit::{parse_default, FitCommand, TableCommand};
use granfit::options::law::LawOptions;
use granfit::options::profile::ProfileOptions;
use granfit::options::sample::SampleOptions;
use granfit::options::scan::{PlotOptions, ScanOptions};
use granfit::options::simulate::SimulateOptions;
use granfit::options::synth::SynthOptions;
use granfit::options::{CommandOptions, Front, Kind, OptionDef, Options, Spelling, Value};
use std::path::Path;
use std::process::Command;

/// The flags of `T`'s command-line options.
fn flags<T: CommandOptions>() -> Vec<String> {
    T::options().of(Front::Cli).map(OptionDef::flag).collect()
}

/// `granfit <command> --help`.
fn help(command: &str) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_granfit"))
        .args([command, "--help"])
        .output()
        .expect("run granfit");
    assert!(out.status.success());
    String::from_utf8(out.stdout).unwrap()
}

/// Every table's names are unique, documented, and its defaults parse as its kind.
fn check_table<T: CommandOptions>() {
    let opts: Options<T> = T::options();
    let names = opts.names();
    for (i, n) in names.iter().enumerate() {
        assert!(!names[..i].contains(n), "{}: {n} twice", T::COMMAND);
    }
    for def in opts.iter() {
        assert!(
            def.help.len() > 10,
            "{}: {} has no help",
            T::COMMAND,
            def.name
        );
        if let Some(v) = parse_default(def) {
            assert!(v.is_ok(), "{}: default of {}: {v:?}", T::COMMAND, def.name);
        }
        for r in def
            .requires
            .iter()
            .chain(def.conflicts)
            .chain(def.required_unless)
        {
            assert!(names.contains(r), "{}: {} names {r}", T::COMMAND, def.name);
        }
        if let Kind::Choice(docs) | Kind::Choices(docs) = def.kind {
            assert!(!docs.is_empty());
        }
    }
}

/// Every command: the help lists every flag of its table, and docs/cli.md names each.
#[test]
fn every_flag_is_in_the_help_and_the_reference() {
    let reference =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/cli.md")).unwrap();
    let commands: [(&str, Vec<String>); 10] = [
        (FitCommand::COMMAND, flags::<FitCommand>()),
        (TableCommand::COMMAND, flags::<TableCommand>()),
        (CompareOptions::COMMAND, flags::<CompareOptions>()),
        (ProfileOptions::COMMAND, flags::<ProfileOptions>()),
        (SimulateOptions::COMMAND, flags::<SimulateOptions>()),
        (SynthOptions::COMMAND, flags::<SynthOptions>()),
        (ScanOptions::COMMAND, flags::<ScanOptions>()),
        (PlotOptions::COMMAND, flags::<PlotOptions>()),
        (DesignOptions::COMMAND, flags::<DesignOptions>()),
        (SampleOptions::COMMAND, flags::<SampleOptions>()),
    ];
    for (command, flags) in commands {
        let text = help(command);
        for f in flags {
            assert!(
                text.contains(&format!("{f} ")) || text.contains(&format!("{f}\n")),
                "granfit {command} --help lacks {f}"
            );
            assert!(
                reference.contains(&f),
                "docs/cli.md lacks {f} of granfit {command}"
            );
        }
    }
    check_table::<FitCommand>();
    check_table::<TableCommand>();
    check_table::<CompareOptions>();
    check_table::<ProfileOptions>();
    check_table::<SimulateOptions>();
    check_table::<SynthOptions>();
    check_table::<ScanOptions>();
    check_table::<PlotOptions>();
    check_table::<DesignOptions>();
    check_table::<SampleOptions>();
}

/// Every documented default, given, changes nothing the command would do.
#[test]
fn documented_defaults_change_nothing() {
    fn same<T: CommandOptions, R: PartialEq + std::fmt::Debug>(
        base: impl Fn() -> T,
        out: impl Fn(&T) -> R,
    ) {
        let opts = T::options();
        for def in opts.iter() {
            let Some(v) = parse_default(def) else {
                continue;
            };
            // The options it needs (switches, or a name) are given on both sides.
            let with_needs = || {
                let mut t = base();
                for r in def.requires {
                    let kind = opts.iter().find(|d| d.name == *r).map(|d| &d.kind);
                    let v = match kind {
                        Some(Kind::Text) => Value::Text("needed".into()),
                        _ => Value::Switch(true),
                    };
                    opts.set(&mut t, r, v).unwrap();
                }
                t
            };
            let want = out(&with_needs());
            let mut t = with_needs();
            def.set(&mut t, v.unwrap()).unwrap();
            assert_eq!(out(&t), want, "{}: default of {}", T::COMMAND, def.name);
        }
    }
    same(CompareOptions::default, |c| {
        c.settings().map(|s| s.fit).ok()
    });
    same(ProfileOptions::default, |c| c.settings().ok());
    same(DesignOptions::default, |c| c.settings().ok());
    same(SampleOptions::default, |c| c.settings().ok());
    same(SimulateOptions::default, |c| {
        let mut c = c.clone();
        c.law.values = [Some(1.8), Some(-5.0), None];
        (c.check().ok(), c.step_us)
    });
    same(ScanOptions::default, |c| (c.check().ok(), c.settings()));
    same(
        || SynthOptions {
            material: Some(granfit::options::choices::Preset::Steel),
            velocity: Some(1.5),
            law: LawOptions {
                values: [Some(1.8), Some(-5.0), None],
                ..Default::default()
            },
            ..Default::default()
        },
        |c| c.jobs(None).map(|(j, _)| j).ok(),
    );
}

/// Errors name the option as each front end spells it.
#[test]
fn errors_name_the_option() {
    let opts = FitCommand::options();
    let mut c = FitCommand::default();
    opts.set(&mut c, "fix", granfit::options::Value::Choices(vec![1]))
        .unwrap();
    opts.set(&mut c, "free", granfit::options::Value::Choices(vec![1]))
        .unwrap();
    let e = c.fit.settings().unwrap_err();
    assert_eq!(
        e.render(Spelling::Cli),
        "--fix and --free both name gains (expected each group in at most one)"
    );
    assert_eq!(
        e.render(Spelling::Python),
        "fix and free both name gains (expected each group in at most one)"
    );
    let mut s = SimulateOptions::default();
    s.law.law = granfit::Law::Dashpot;
    s.law.values = [Some(1.0), Some(-2.0), None];
    assert_eq!(
        s.check().unwrap_err().render(Spelling::Cli),
        "--alpha is not a parameter of law dashpot (expected --gamma)"
    );
    let mut s = SynthOptions::default();
    s.settings.noise_frac = -1.0;
    assert!(s
        .settings()
        .unwrap_err()
        .render(Spelling::Cli)
        .starts_with("--noise -1 is not allowed"));
}
