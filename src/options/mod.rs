//! The options of every command, defined once: each command's options are a plain struct with
//! a table of [`OptionDef`]s — name, kind of value, documented default, help, constraints and
//! the setter that stores a value — and a `settings()` that turns them into the library's
//! settings, with an [`OptionError`] that names the option. The command line builds its flags
//! (help, parsing, completion) from these tables and the Python package its keyword arguments,
//! so that an option is one entry here plus its test (their references: `docs/cli.md`,
//! `docs/python.md`).
//!
//! A name is the Python keyword (`window_us`) and, with `-` for `_`, the flag (`--window-us`);
//! errors write option names between backticks, which each front end spells its own way
//! ([`Spelling`]).
//!
//! | command | options |
//! |---|---|
//! | `fit`, `table`, `compare` | [`fit::FitOptions`] ([`fit::fit_options`]), with [`fit::FitCommand`], [`fit::TableCommand`], [`compare::CompareOptions`] |
//! | `profile` | [`profile::ProfileOptions`] |
//! | `sample` | [`sample::SampleOptions`] |
//! | `simulate` | [`simulate::SimulateOptions`] |
//! | `synth` | [`synth::SynthOptions`] |
//! | `scan`, `plot` | [`scan::ScanOptions`], [`scan::PlotOptions`] |

pub mod choices;
pub mod compare;
pub mod design;
pub mod fit;
pub mod law;
pub mod profile;
pub mod results;
pub mod sample;
pub mod scan;
pub mod simulate;
pub mod synth;

pub use choices::{choice_names, find_choice, Choice, ChoiceDoc};

use crate::limits::LimitError;
use crate::settings::SettingsError;
use std::borrow::Cow;
use std::path::PathBuf;

/// What kind of value an option takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A switch: present or not (Python: `True`/`False`).
    Switch,
    /// A number (Python: `float` or `int`).
    Number,
    /// A whole number ≥ 0 (Python: `int`).
    Count,
    /// Exactly as many numbers as names, comma separated (Python: a sequence); the names say
    /// what each is (`WD`, `WS`).
    Numbers(&'static [&'static str]),
    /// One of a set of names (case-insensitive; aliases allowed).
    Choice(&'static [ChoiceDoc]),
    /// Names of a set, comma separated (Python: a str or a sequence of str).
    Choices(&'static [ChoiceDoc]),
    /// Sensor bead numbers, comma separated (Python: a sequence of int or a str).
    Beads,
    /// Names, comma separated (Python: a str or a sequence of str), checked by the setter.
    Names,
    /// Numbers of any count, comma separated (Python: a sequence or a numpy array).
    Series,
    /// A grid `START:END:N` (Python: that str or a tuple `(start, end, n)`).
    Grid,
    /// A path.
    Path,
    /// Free text the option's setter parses (a grid `A0:A1:N`, a list of names).
    Text,
}

/// Which front ends have an option (most have both).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Front {
    /// The command line and Python.
    Both,
    /// The command line only (`--json`, `--out`: Python returns the document).
    Cli,
    /// Python only (`errors=`, `times_us=`).
    Python,
}

/// A value as a front end read it, checked against the option's [`Kind`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Value {
    /// [`Kind::Switch`].
    Switch(bool),
    /// [`Kind::Number`].
    Number(f64),
    /// [`Kind::Count`].
    Count(u64),
    /// [`Kind::Numbers`], as many as its names.
    Numbers(Vec<f64>),
    /// [`Kind::Choice`]: the index of the choice in its list.
    Choice(usize),
    /// [`Kind::Choices`]: the indices of the choices.
    Choices(Vec<usize>),
    /// [`Kind::Beads`].
    Beads(Vec<usize>),
    /// [`Kind::Names`].
    Names(Vec<String>),
    /// [`Kind::Path`].
    Path(PathBuf),
    /// [`Kind::Text`], [`Kind::Grid`].
    Text(String),
}

impl Value {
    /// The number (a count converts).
    pub fn number(&self) -> f64 {
        match self {
            Value::Number(x) => *x,
            Value::Count(n) => *n as f64,
            other => panic!("not a number: {other:?}"),
        }
    }

    /// The count.
    pub fn count(&self) -> u64 {
        match self {
            Value::Count(n) => *n,
            other => panic!("not a count: {other:?}"),
        }
    }

    /// The switch.
    pub fn switch(&self) -> bool {
        match self {
            Value::Switch(b) => *b,
            other => panic!("not a switch: {other:?}"),
        }
    }

    /// The numbers.
    pub fn numbers(self) -> Vec<f64> {
        match self {
            Value::Numbers(v) => v,
            other => panic!("not numbers: {other:?}"),
        }
    }

    /// The chosen value of a [`Choice`] type.
    pub fn choice<C: Choice>(&self) -> C {
        match self {
            Value::Choice(i) => C::all()[*i],
            other => panic!("not a choice: {other:?}"),
        }
    }

    /// The chosen values of a [`Choice`] type.
    pub fn choices<C: Choice>(&self) -> Vec<C> {
        match self {
            Value::Choices(v) => v.iter().map(|&i| C::all()[i]).collect(),
            other => panic!("not choices: {other:?}"),
        }
    }

    /// The bead numbers.
    pub fn beads(self) -> Vec<usize> {
        match self {
            Value::Beads(v) => v,
            other => panic!("not beads: {other:?}"),
        }
    }

    /// The path.
    pub fn path(self) -> PathBuf {
        match self {
            Value::Path(p) => p,
            other => panic!("not a path: {other:?}"),
        }
    }

    /// The names.
    pub fn names(self) -> Vec<String> {
        match self {
            Value::Names(v) => v,
            other => panic!("not names: {other:?}"),
        }
    }

    /// The text.
    pub fn text(self) -> String {
        match self {
            Value::Text(s) => s,
            other => panic!("not text: {other:?}"),
        }
    }
}

/// Stores a value into a command's options.
type Setter<T> = Box<dyn Fn(&mut T, Value) -> Result<(), OptionError> + Send + Sync>;

/// One option: everything the front ends show and how it is stored (see the module docs).
pub struct OptionDef<T> {
    /// The name: the Python keyword; the flag with `-` for `_`.
    pub name: &'static str,
    /// The kind of value.
    pub kind: Kind,
    /// The default as the help shows it (`1,20`; `None`: no default, or one the help states).
    pub default: Option<Cow<'static, str>>,
    /// What the option does (its first sentence is the short help).
    pub help: Cow<'static, str>,
    /// Options it needs (`trigger_bound_us` needs `fit_trigger`).
    pub requires: &'static [&'static str],
    /// Options it cannot be given with.
    pub conflicts: &'static [&'static str],
    /// Options one of which must be given if this one is not (a required option otherwise).
    pub required_unless: &'static [&'static str],
    /// A number may be negative on the command line (`--gamma -5`).
    pub negative: bool,
    /// The front ends that have it.
    pub front: Front,
    set: Setter<T>,
}

impl<T> OptionDef<T> {
    /// An option of both front ends without default, constraints or negative numbers.
    pub fn new(
        name: &'static str,
        kind: Kind,
        help: impl Into<Cow<'static, str>>,
        set: impl Fn(&mut T, Value) -> Result<(), OptionError> + Send + Sync + 'static,
    ) -> Self {
        OptionDef {
            name,
            kind,
            default: None,
            help: help.into(),
            requires: &[],
            conflicts: &[],
            required_unless: &[],
            negative: false,
            front: Front::Both,
            set: Box::new(set),
        }
    }

    /// With a documented default.
    pub fn default(mut self, text: impl Into<Cow<'static, str>>) -> Self {
        self.default = Some(text.into());
        self
    }

    /// Needing `names`.
    pub fn requires(mut self, names: &'static [&'static str]) -> Self {
        self.requires = names;
        self
    }

    /// Not with `names`.
    pub fn conflicts(mut self, names: &'static [&'static str]) -> Self {
        self.conflicts = names;
        self
    }

    /// Required unless one of `names` is given.
    pub fn required_unless(mut self, names: &'static [&'static str]) -> Self {
        self.required_unless = names;
        self
    }

    /// Accepting negative numbers on the command line.
    pub fn negative(mut self) -> Self {
        self.negative = true;
        self
    }

    /// Only in `front`.
    pub fn only(mut self, front: Front) -> Self {
        self.front = front;
        self
    }

    /// Stores `value` (of the option's kind) into `target`.
    pub fn set(&self, target: &mut T, value: Value) -> Result<(), OptionError> {
        (self.set)(target, value)
    }

    /// The option's description without its setter.
    pub fn doc(&self) -> OptionDoc {
        OptionDoc {
            name: self.name,
            kind: self.kind,
            default: self.default.clone(),
            help: self.help.clone(),
            requires: self.requires,
            front: self.front,
        }
    }

    /// The flag: `--` and the name with `-` for `_`.
    pub fn flag(&self) -> String {
        flag(self.name)
    }
}

/// An option's description (what [`OptionDef::doc`] gives the front ends and the docs).
#[derive(Debug, Clone, PartialEq)]
pub struct OptionDoc {
    /// The name.
    pub name: &'static str,
    /// The kind of value.
    pub kind: Kind,
    /// The documented default.
    pub default: Option<Cow<'static, str>>,
    /// The help.
    pub help: Cow<'static, str>,
    /// Options it needs.
    pub requires: &'static [&'static str],
    /// The front ends that have it.
    pub front: Front,
}

/// A command's options struct: the defaults of every option, and its table.
pub trait CommandOptions: Default + Sized + 'static {
    /// The command's name (`fit`, `synth`).
    const COMMAND: &'static str;
    /// The command's table.
    fn options() -> Options<Self>;
}

/// A command's options: its table, applied to its options struct `T`.
pub struct Options<T> {
    defs: Vec<OptionDef<T>>,
}

impl<T> Options<T> {
    /// The table `defs`.
    pub fn new(defs: Vec<OptionDef<T>>) -> Self {
        Options { defs }
    }

    /// Every option.
    pub fn iter(&self) -> std::slice::Iter<'_, OptionDef<T>> {
        self.defs.iter()
    }

    /// The options of `front` (and of both).
    pub fn of(&self, front: Front) -> impl Iterator<Item = &OptionDef<T>> {
        self.defs
            .iter()
            .filter(move |d| d.front == Front::Both || d.front == front)
    }

    /// The option called `name`.
    pub fn get(&self, name: &str) -> Option<&OptionDef<T>> {
        self.defs.iter().find(|d| d.name == name)
    }

    /// Every option's name.
    pub fn names(&self) -> Vec<&'static str> {
        self.defs.iter().map(|d| d.name).collect()
    }

    /// Every option's description.
    pub fn docs(&self) -> Vec<OptionDoc> {
        self.defs.iter().map(OptionDef::doc).collect()
    }

    /// Stores the value of option `name` (which must be in the table).
    pub fn set(&self, target: &mut T, name: &str, value: Value) -> Result<(), OptionError> {
        let def = self
            .get(name)
            .unwrap_or_else(|| panic!("option {name} is not in the table"));
        def.set(target, value)
    }

    /// The `requires`, `conflicts` and `required_unless` rules over the options `given`.
    pub fn check_rules(&self, given: &[&str]) -> Result<(), OptionError> {
        let has = |n: &&str| given.contains(n);
        for d in self.defs.iter() {
            if has(&d.name) {
                if let Some(r) = d.requires.iter().find(|r| !has(r)) {
                    return Err(OptionError::invalid(format!("`{}` needs `{r}`", d.name)));
                }
                if let Some(c) = d.conflicts.iter().find(|c| has(c)) {
                    return Err(OptionError::invalid(format!(
                        "`{}` cannot be used with `{c}`",
                        d.name
                    )));
                }
            } else if !d.required_unless.is_empty() && !d.required_unless.iter().any(has) {
                let others: Vec<String> =
                    d.required_unless.iter().map(|n| format!("`{n}`")).collect();
                return Err(OptionError::invalid(format!(
                    "`{}` is required (unless {} is given)",
                    d.name,
                    others.join(" or ")
                )));
            }
        }
        Ok(())
    }
}

/// The flag of an option name: `--` and the name with `-` for `_`.
pub fn flag(name: &str) -> String {
    format!("--{}", name.replace('_', "-"))
}

/// How a front end spells an option in a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spelling {
    /// `--window-us`.
    Cli,
    /// `window_us`.
    Python,
}

/// Why options cannot be used: a rule of the options themselves (names between backticks), a
/// size beyond the limits, or settings the library refuses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptionError {
    /// A rule of the options: a wrong count of numbers, options that go together, a value
    /// outside what an option allows. Option names are written between backticks.
    #[error("{}", spell(.0, Spelling::Python))]
    Invalid(String),
    /// A size beyond the limits of [`crate::limits`] (what it names is the option).
    #[error(transparent)]
    Limit(LimitError),
    /// Fit settings the library refuses (`invalid fit settings: …`).
    #[error("invalid fit settings: {0}")]
    Settings(SettingsError),
    /// The work the options asked for failed, through no fault of theirs (a simulation that
    /// did not integrate, a file that could not be written).
    #[error("{0}")]
    Failed(String),
}

impl OptionError {
    /// An [`OptionError::Invalid`] with `message` (option names between backticks).
    pub fn invalid(message: impl Into<String>) -> Self {
        OptionError::Invalid(message.into())
    }

    /// Whether the options are at fault (bad input: exit code 2 on the command line), rather
    /// than the work they asked for ([`OptionError::Failed`]).
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, OptionError::Failed(_))
    }

    /// The message with option names as the front end spells them (a limit names the flag on
    /// the command line, the keyword in Python).
    pub fn render(&self, s: Spelling) -> String {
        match (self, s) {
            (OptionError::Invalid(m), s) => spell(m, s),
            (OptionError::Limit(l), Spelling::Cli) => l.clone().as_flag().to_string(),
            (e, _) => e.to_string(),
        }
    }
}

impl From<SettingsError> for OptionError {
    fn from(e: SettingsError) -> Self {
        match e {
            SettingsError::Limit(l) => OptionError::Limit(l),
            e => OptionError::Settings(e),
        }
    }
}

/// `message` with every `` `name` `` spelled for `s`.
pub fn spell(message: &str, s: Spelling) -> String {
    let mut out = String::with_capacity(message.len());
    let mut parts = message.split('`');
    if let Some(first) = parts.next() {
        out.push_str(first);
    }
    for (i, part) in parts.enumerate() {
        if i % 2 == 0 {
            match s {
                Spelling::Cli => out.push_str(&flag(part)),
                Spelling::Python => out.push_str(part),
            }
        } else {
            out.push_str(part);
        }
    }
    out
}

/// Exactly `n` numbers for option `name` (of `names`, e.g. `WD,WS`), else the error
/// "`name` takes N numbers NAMES (got M)".
pub fn exactly(name: &str, v: Vec<f64>, names: &[&str]) -> Result<Vec<f64>, OptionError> {
    if v.len() == names.len() {
        Ok(v)
    } else {
        Err(OptionError::invalid(format!(
            "`{name}` takes {} numbers {} (got {})",
            names.len(),
            names.join(","),
            v.len()
        )))
    }
}

/// The value of option `name` of `kind` written as text, as the command line writes it:
/// numbers and bead lists comma separated, choices by name (case-insensitive).
pub fn parse_text(name: &str, kind: Kind, text: &str) -> Result<Value, OptionError> {
    let number = |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| OptionError::invalid(format!("`{name}`: '{s}' is not a number")))
    };
    let list = |s: &str| -> Vec<String> {
        s.split(',')
            .map(|x| x.trim().to_string())
            .filter(|x| !x.is_empty())
            .collect()
    };
    Ok(match kind {
        Kind::Switch => Value::Switch(match text.trim() {
            "true" | "" => true,
            "false" => false,
            other => {
                return Err(OptionError::invalid(format!(
                    "`{name}`: '{other}' is not true or false"
                )))
            }
        }),
        Kind::Number => Value::Number(number(text)?),
        Kind::Count => Value::Count(text.trim().parse::<u64>().map_err(|_| {
            OptionError::invalid(format!("`{name}`: '{text}' is not a whole number >= 0"))
        })?),
        Kind::Names => Value::Names(list(text)),
        Kind::Numbers(_) | Kind::Series => Value::Numbers(
            text.split(',')
                .map(number)
                .collect::<Result<Vec<f64>, _>>()?,
        ),
        Kind::Choice(docs) => {
            Value::Choice(choices::find_choice(name, docs, text).map_err(OptionError::Invalid)?)
        }
        Kind::Choices(docs) => Value::Choices(
            list(text)
                .iter()
                .map(|s| choices::find_choice(name, docs, s).map_err(OptionError::Invalid))
                .collect::<Result<Vec<usize>, _>>()?,
        ),
        Kind::Beads => Value::Beads(
            list(text)
                .iter()
                .map(|s| {
                    s.parse::<usize>().map_err(|_| {
                        OptionError::invalid(format!("`{name}`: '{s}' is not a bead number"))
                    })
                })
                .collect::<Result<Vec<usize>, _>>()?,
        ),
        Kind::Path => Value::Path(PathBuf::from(text)),
        Kind::Text | Kind::Grid => Value::Text(text.to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_spelled_per_front_end() {
        let m = "`alpha0` and `gamma0` go together";
        assert_eq!(spell(m, Spelling::Cli), "--alpha0 and --gamma0 go together");
        assert_eq!(spell(m, Spelling::Python), "alpha0 and gamma0 go together");
        assert_eq!(
            spell("`tau_bounds_us` takes 2", Spelling::Cli),
            "--tau-bounds-us takes 2"
        );
    }
}
