//! Subcommands of the `granfit` binary, the failure type they share, and the flags: every
//! option's flag is made from the library's table (`granfit::options`) — its help, value name,
//! parsing and constraints — and read back into the command's options struct ([`Opts`]). The
//! subcommands call the library and print; nothing else.

pub mod compare;
pub mod design;
pub mod fit;
pub mod plot;
pub mod profile;
pub mod sample;
pub mod scan;
pub mod simulate;
pub mod synth;
pub mod table;

use clap::builder::{PossibleValue, PossibleValuesParser};
use clap::parser::ValueSource;
use clap::{Arg, ArgAction, ArgMatches};
use granfit::io::Experiment;
use granfit::options::{
    find_choice, CommandOptions, Front, Kind, OptionDef, OptionError, Spelling, Value,
};
use std::path::{Path, PathBuf};

/// A failure with its exit code: 2 for bad input, 1 for anything else.
pub struct Failure {
    /// The exit code.
    pub code: u8,
    /// What went wrong.
    pub message: String,
}

/// Bad input (exit code 2).
pub fn input_error(message: impl Into<String>) -> Failure {
    Failure {
        code: 2,
        message: message.into(),
    }
}

/// Any other failure (exit code 1).
pub fn failure(message: impl Into<String>) -> Failure {
    Failure {
        code: 1,
        message: message.into(),
    }
}

/// An option error with its flags spelled: bad input (exit 2), or a failure (exit 1) when the
/// work failed rather than the options.
pub fn option_failure(e: OptionError) -> Failure {
    let message = e.render(Spelling::Cli);
    if e.is_bad_input() {
        input_error(message)
    } else {
        failure(message)
    }
}

/// Whether two paths name the same file (so that no input is ever overwritten).
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// The file `name` in the output folder `out`, unless it names one of `exp`'s inputs (the
/// manifest or its traces): then a bad-input failure, so that no input is ever overwritten.
pub fn output_file(exp: &Experiment, out: &Path, name: &str) -> Result<PathBuf, Failure> {
    let p = out.join(name);
    for i in exp.files() {
        if same_file(&i, &p) {
            return Err(input_error(format!(
                "{} is an input; not overwriting it",
                p.display()
            )));
        }
    }
    Ok(p)
}

/// A command's options from its flags: the flags are made from the library's table of `T`,
/// and [`Opts::read`] stores what was given.
#[derive(Debug, Clone)]
pub struct Opts<T> {
    matches: ArgMatches,
    _options: std::marker::PhantomData<T>,
}

impl<T: CommandOptions> Opts<T> {
    /// The options given, stored into `T`'s defaults by the table's setters.
    pub fn read(&self) -> Result<T, Failure> {
        let mut out = T::default();
        for def in T::options().of(Front::Cli) {
            if let Some(v) = value(&self.matches, def) {
                def.set(&mut out, v).map_err(option_failure)?;
            }
        }
        Ok(out)
    }
}

impl<T: CommandOptions> clap::FromArgMatches for Opts<T> {
    fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
        Ok(Opts {
            matches: m.clone(),
            _options: std::marker::PhantomData,
        })
    }

    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
        self.matches = m.clone();
        Ok(())
    }
}

impl<T: CommandOptions> clap::Args for Opts<T> {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        cmd.args(T::options().of(Front::Cli).map(arg))
    }

    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        Self::augment_args(cmd)
    }
}

/// The flag of one option (see the module docs).
fn arg<T>(def: &OptionDef<T>) -> Arg {
    let mut help = granfit::options::spell(&def.help, Spelling::Cli);
    if let Some(d) = &def.default {
        help.push_str(&format!(" [default: {d}]"));
    }
    let mut a = Arg::new(def.name)
        .long(def.name.replace('_', "-"))
        .help(help)
        .value_name(def.name.to_uppercase())
        .allow_hyphen_values(def.negative);
    a = match def.kind {
        Kind::Switch => a.action(ArgAction::SetTrue),
        Kind::Number => a.value_parser(clap::value_parser!(f64)),
        Kind::Count => a.value_parser(clap::value_parser!(u64)),
        Kind::Numbers(_) | Kind::Series => a
            .value_parser(clap::value_parser!(f64))
            .value_delimiter(',')
            .num_args(1),
        Kind::Choice(docs) => a.value_parser(choices(docs)).ignore_case(true),
        Kind::Choices(docs) => a
            .value_parser(choices(docs))
            .ignore_case(true)
            .value_delimiter(',')
            .action(ArgAction::Append),
        Kind::Beads => a
            .value_parser(clap::value_parser!(usize))
            .value_delimiter(',')
            .action(ArgAction::Append),
        Kind::Names => a.value_delimiter(',').action(ArgAction::Append),
        Kind::Path => a.value_parser(clap::value_parser!(PathBuf)),
        Kind::Text | Kind::Grid => a,
    };
    if !def.requires.is_empty() {
        a = def.requires.iter().fold(a, |a, r| a.requires(*r));
    }
    if !def.conflicts.is_empty() {
        a = a.conflicts_with_all(def.conflicts);
    }
    if !def.required_unless.is_empty() {
        a = a.required_unless_present_any(def.required_unless);
    }
    a
}

/// The possible values of a choice, with their aliases and help.
fn choices(docs: &'static [granfit::options::ChoiceDoc]) -> PossibleValuesParser {
    PossibleValuesParser::new(docs.iter().map(|d| {
        PossibleValue::new(d.name)
            .aliases(d.aliases.iter().copied())
            .help(d.help)
    }))
}

/// The value given on the command line for `def`, if any.
fn value<T>(m: &ArgMatches, def: &OptionDef<T>) -> Option<Value> {
    let id = def.name;
    if m.value_source(id) != Some(ValueSource::CommandLine) {
        return None;
    }
    let choice = |docs, s: &String| find_choice(id, docs, s).expect("clap checked the name");
    Some(match def.kind {
        Kind::Switch => Value::Switch(m.get_flag(id)),
        Kind::Number => Value::Number(*m.get_one::<f64>(id)?),
        Kind::Count => Value::Count(*m.get_one::<u64>(id)?),
        Kind::Numbers(_) | Kind::Series => {
            Value::Numbers(m.get_many::<f64>(id)?.copied().collect())
        }
        Kind::Choice(docs) => Value::Choice(choice(docs, m.get_one::<String>(id)?)),
        Kind::Choices(docs) => {
            Value::Choices(m.get_many::<String>(id)?.map(|s| choice(docs, s)).collect())
        }
        Kind::Beads => Value::Beads(m.get_many::<usize>(id)?.copied().collect()),
        Kind::Names => Value::Names(m.get_many::<String>(id)?.cloned().collect()),
        Kind::Path => Value::Path(m.get_one::<PathBuf>(id)?.clone()),
        Kind::Text | Kind::Grid => Value::Text(m.get_one::<String>(id)?.clone()),
    })
}
