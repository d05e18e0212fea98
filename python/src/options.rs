//! Keyword arguments from the library's option tables (`granfit::options`): every function
//! reads its keywords through [`Command::apply`] over its command's table, so an option is
//! defined once, in the library. A keyword is converted by its [`Kind`] (a wrong type is a
//! `TypeError` naming it), stored by the table's setter, and the table's rules (`requires`,
//! `conflicts`, `required_unless`) are checked over the keywords given (`None`: not given; a
//! switch: given when `True`). [`describe`] gives `_granfit._options(command)`, from which the
//! package builds each function's signature and docstring.

use crate::error;
use granfit::chain::law::Law;
use granfit::io::did_you_mean;
use granfit::options::choices::{choice_names, find_choice, Choice, ChoiceDoc};
use granfit::options::{
    parse_text, spell, Front, Kind, OptionDef, OptionError, Options, Spelling, Value,
};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use std::path::PathBuf;

/// A parameter of a Python function that no option table has: a positional argument (the
/// target) or a Python-only keyword (`errors=`).
pub(crate) struct Param {
    /// The name.
    pub name: &'static str,
    /// Positional (before the keywords) or keyword-only.
    pub positional: bool,
    /// The default as Python shows it (`None`: required; `Some("None")`: Python's None).
    pub default: Option<&'static str>,
    /// Its Python type, for the docstring.
    pub ty: &'static str,
    /// What it is (the docstring's line).
    pub help: &'static str,
}

/// A Python function over a command's option table.
pub(crate) struct Command<T> {
    /// The function's name (in messages: `fit() got an unexpected keyword argument …`).
    pub name: &'static str,
    /// The command's options.
    pub table: Options<T>,
    /// The function's parameters that the table does not have.
    pub params: &'static [Param],
    /// Options of the table also taken by position, after the positional parameters.
    pub positional: Vec<&'static str>,
}

/// The keywords of a call that the table does not convert: the Python-only keywords and the
/// options the caller converts itself (`custom` of [`Command::apply`]).
pub(crate) struct Call<'py> {
    extra: Vec<(&'static str, Bound<'py, PyAny>)>,
}

impl<'py> Call<'py> {
    /// The value given for `name` (a Python-only keyword or a custom option), if any.
    pub fn get(&self, name: &str) -> Option<&Bound<'py, PyAny>> {
        self.extra.iter().find(|(n, _)| *n == name).map(|(_, v)| v)
    }
}

/// A `TypeError` for keyword `name` whose value is not `expected`.
pub(crate) fn type_error(name: &str, expected: &str, v: &Bound<'_, PyAny>) -> PyErr {
    let ty = v
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_default();
    PyTypeError::new_err(format!("{name}: expected {expected}, got {ty}"))
}

/// The message of an option error with option names as Python keywords.
pub(crate) fn message(e: &OptionError) -> String {
    e.render(Spelling::Python)
}

/// An option error as a `GranfitError`.
pub(crate) fn option_error(e: OptionError) -> PyErr {
    error(message(&e))
}

/// The message of `e` with each option name written as a keyword argument (`law=`) and the
/// command line's commands as the package's functions (`granfit fit` → `granfit.fit`): for a
/// message about a keyword that belongs to another function.
pub(crate) fn as_keywords(e: &OptionError) -> String {
    let OptionError::Invalid(m) = e else {
        return message(e);
    };
    let mut out = String::with_capacity(m.len());
    for (i, part) in m.split('`').enumerate() {
        out.push_str(part);
        if i % 2 == 1 {
            out.push('=');
        }
    }
    out.replace("granfit ", "granfit.")
}

impl<T> Command<T> {
    /// Every keyword the function takes: the table's (of Python) and the Python-only ones.
    fn keywords(&self) -> Vec<&'static str> {
        let mut names: Vec<&'static str> = self.table.of(Front::Python).map(|d| d.name).collect();
        names.extend(self.params.iter().filter(|p| !p.positional).map(|p| p.name));
        names
    }

    /// The option `name` of the table (of Python).
    fn def(&self, name: &str) -> Option<&OptionDef<T>> {
        self.table.of(Front::Python).find(|d| d.name == name)
    }

    /// Reads a call: `positional` (the values of [`Command::positional`], in order) and the
    /// keywords. Each option is converted by its kind and stored into `target`; the
    /// Python-only keywords and the options named in `custom` are returned unconverted (an
    /// option of `custom` counts as given for the rules). Unknown keywords are a `TypeError`
    /// with a "did you mean"; then every value is converted (a wrong type is a `TypeError`)
    /// before any is stored, and the table's rules are checked last.
    pub fn apply<'py>(
        &self,
        target: &mut T,
        positional: &[Bound<'py, PyAny>],
        kwargs: Option<&Bound<'py, PyDict>>,
        custom: &[&'static str],
    ) -> PyResult<Call<'py>> {
        let n_params = self.params.iter().filter(|p| p.positional).count();
        if positional.len() > self.positional.len() {
            return Err(PyTypeError::new_err(format!(
                "{}() takes from {} to {} positional arguments but {} were given",
                self.name,
                n_params,
                n_params + self.positional.len(),
                n_params + positional.len()
            )));
        }
        let mut given: Vec<(&'static str, Bound<'py, PyAny>)> = self
            .positional
            .iter()
            .zip(positional)
            .map(|(n, v)| (*n, v.clone()))
            .collect();
        let keywords = self.keywords();
        if let Some(k) = kwargs {
            for (key, value) in k.iter() {
                let key: String = key.extract()?;
                let Some(name) = keywords.iter().find(|n| **n == key) else {
                    let hint = did_you_mean(&key, &keywords)
                        .map(|s| format!(" (did you mean '{s}'?)"))
                        .unwrap_or_default();
                    return Err(PyTypeError::new_err(format!(
                        "{}() got an unexpected keyword argument '{key}'{hint}",
                        self.name
                    )));
                };
                if given.iter().any(|(n, _)| n == name) {
                    return Err(PyTypeError::new_err(format!(
                        "{}() got multiple values for argument '{key}'",
                        self.name
                    )));
                }
                given.push((name, value));
            }
        }
        given.retain(|(_, v)| !v.is_none());
        let mut extra = Vec::new();
        let mut values = Vec::new();
        let mut present: Vec<&'static str> = Vec::new();
        for (name, v) in given {
            match self.def(name) {
                Some(def) if !custom.contains(&name) => {
                    let value = to_value(def.name, def.kind, &v)?;
                    if value != Value::Switch(false) {
                        present.push(name);
                    }
                    values.push((def, value));
                }
                Some(_) => {
                    present.push(name);
                    extra.push((name, v));
                }
                None => extra.push((name, v)),
            }
        }
        // Stored in the table's order, so that the first error is the same whatever the order
        // of the keywords.
        values.sort_by_key(|(def, _)| self.table.iter().position(|d| d.name == def.name));
        for (def, value) in values {
            def.set(target, value).map_err(option_error)?;
        }
        check_rules(&self.table, &present).map_err(error)?;
        Ok(Call { extra })
    }

    /// Converts `v` as option `name` and stores it into `target` (an option of `custom`).
    pub fn set(&self, target: &mut T, name: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
        let def = self
            .def(name)
            .unwrap_or_else(|| panic!("option {name} is not in the table of {}", self.name));
        let value = to_value(def.name, def.kind, v)?;
        def.set(target, value).map_err(option_error)
    }
}

/// The table's rules over the options `given`, worded for Python: a switch is given as
/// `name=True`, options that need each other go together.
fn check_rules<T>(table: &Options<T>, given: &[&str]) -> Result<(), String> {
    let has = |n: &str| given.contains(&n);
    let switch = |n: &str| table.get(n).is_some_and(|d| d.kind == Kind::Switch);
    let keyword = |n: &str| {
        if switch(n) {
            format!("{n}=True")
        } else {
            n.to_string()
        }
    };
    for d in table.iter() {
        if has(d.name) {
            if let Some(r) = d.requires.iter().find(|r| !has(r)) {
                let mutual = table.get(r).is_some_and(|o| o.requires.contains(&d.name));
                return Err(if mutual {
                    format!("{} and {r} go together (give both or neither)", d.name)
                } else {
                    format!("{} needs {}", d.name, keyword(r))
                });
            }
            if let Some(c) = d.conflicts.iter().find(|c| has(c)) {
                return Err(if switch(d.name) {
                    format!("{c} cannot be used with {}", keyword(d.name))
                } else {
                    format!("{} cannot be used with {}", d.name, keyword(c))
                });
            }
        } else if !d.required_unless.is_empty() && !d.required_unless.iter().any(|n| has(n)) {
            let others: Vec<String> = d
                .required_unless
                .iter()
                .map(|n| {
                    if switch(n) {
                        keyword(n)
                    } else {
                        format!("{n}=")
                    }
                })
                .collect();
            return Err(format!(
                "{} is required (or {})",
                d.name,
                others.join(", or ")
            ));
        }
    }
    Ok(())
}

/// The choice `s` names for option `name`, else a `GranfitError`: the library's, with a "did
/// you mean" and the names there are (a law: "is not a dissipation law").
fn choice(name: &str, docs: &[ChoiceDoc], s: &str) -> PyResult<usize> {
    find_choice(name, docs, s).map_err(|m| {
        if docs != Law::docs() {
            return error(spell(&m, Spelling::Python));
        }
        let names = choice_names(docs);
        let hint = did_you_mean(s.trim(), &names)
            .map(|h| format!(" (did you mean '{h}'?)"))
            .unwrap_or_default();
        error(format!(
            "{name} = '{s}' is not a dissipation law{hint}; expected one of: {}",
            names.join(", ")
        ))
    })
}

/// A list of names: one comma-separated str (as on the command line) or a sequence of str.
fn names(name: &str, v: &Bound<'_, PyAny>) -> PyResult<Vec<String>> {
    if let Ok(s) = v.downcast::<PyString>() {
        let s = s.to_cow()?;
        return Ok(s
            .split(',')
            .map(|x| x.trim().to_string())
            .filter(|x| !x.is_empty())
            .collect());
    }
    v.extract::<Vec<String>>()
        .map_err(|_| type_error(name, "a str or a sequence of str", v))
}

/// A number, not a str.
fn number(name: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    if v.is_instance_of::<PyString>() {
        return Err(type_error(name, "a number", v));
    }
    v.extract::<f64>()
        .map_err(|_| type_error(name, "a number", v))
}

/// A number as the command line writes it (Rust's shortest round-trip form).
fn text_of(x: f64) -> String {
    x.to_string()
}

/// The items of a list or tuple, if `v` is one.
fn items<'py>(v: &Bound<'py, PyAny>) -> PyResult<Option<Vec<Bound<'py, PyAny>>>> {
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        return Ok(Some(v.try_iter()?.collect::<PyResult<Vec<_>>>()?));
    }
    Ok(None)
}

/// The value of option `name` of `kind` from a Python object (see the module docs; a str is
/// read as the command line reads it where the kind allows one).
pub(crate) fn to_value(name: &str, kind: Kind, v: &Bound<'_, PyAny>) -> PyResult<Value> {
    let is_str = v.is_instance_of::<PyString>();
    Ok(match kind {
        Kind::Switch => Value::Switch(
            v.extract::<bool>()
                .map_err(|_| type_error(name, "True or False", v))?,
        ),
        Kind::Number => Value::Number(number(name, v)?),
        Kind::Count => count(name, v)?,
        Kind::Numbers(names) => {
            let expected = format!(
                "a sequence of {} numbers ({})",
                names.len(),
                names.join(", ")
            );
            if is_str {
                return Err(type_error(name, &expected, v));
            }
            Value::Numbers(
                v.extract::<Vec<f64>>()
                    .map_err(|_| type_error(name, &expected, v))?,
            )
        }
        Kind::Choice(docs) => {
            let s = v
                .downcast::<PyString>()
                .map_err(|_| type_error(name, "a str", v))?;
            Value::Choice(choice(name, docs, &s.to_cow()?)?)
        }
        Kind::Choices(docs) => Value::Choices(
            names(name, v)?
                .iter()
                .map(|s| choice(name, docs, s))
                .collect::<PyResult<Vec<_>>>()?,
        ),
        Kind::Beads => {
            if let Ok(s) = v.downcast::<PyString>() {
                parse_text(name, kind, &s.to_cow()?).map_err(option_error)?
            } else {
                Value::Beads(v.extract::<Vec<usize>>().map_err(|_| {
                    type_error(name, "a sequence of bead numbers (int >= 1) or a str", v)
                })?)
            }
        }
        Kind::Names => Value::Names(names(name, v)?),
        Kind::Series => Value::Numbers(series(name, v)?),
        Kind::Grid => grid(name, v)?,
        Kind::Path => Value::Path(
            v.extract::<PathBuf>()
                .map_err(|_| type_error(name, "a path (str or os.PathLike)", v))?,
        ),
        Kind::Text => text(name, v)?,
    })
}

/// A [`Kind::Count`] value: an int ≥ 0 (not a str).
fn count(name: &str, v: &Bound<'_, PyAny>) -> PyResult<Value> {
    let expected = "an int >= 0";
    if v.is_instance_of::<PyString>() {
        return Err(type_error(name, expected, v));
    }
    let n = v
        .extract::<i64>()
        .map_err(|_| type_error(name, expected, v))?;
    let n = u64::try_from(n).map_err(|_| {
        error(format!(
            "{name} = {n} is not allowed (expected a whole number >= 0)"
        ))
    })?;
    Ok(Value::Count(n))
}

/// A [`Kind::Grid`] value: a `START:END:N` str or a `(start, end, n)` sequence.
fn grid(name: &str, v: &Bound<'_, PyAny>) -> PyResult<Value> {
    let expected = "a 'START:END:N' str or a (start, end, n) sequence";
    if let Ok(s) = v.downcast::<PyString>() {
        return Ok(Value::Text(s.to_cow()?.to_string()));
    }
    let Some(xs) = items(v)? else {
        return Err(type_error(name, expected, v));
    };
    if xs.len() != 3 {
        return Err(error(format!(
            "{name}: expected (start, end, n) (got {} values)",
            xs.len()
        )));
    }
    let n = xs[2]
        .extract::<i64>()
        .map_err(|_| type_error(name, "an int n", &xs[2]))?;
    Ok(Value::Text(format!(
        "{}:{}:{n}",
        text_of(number(name, &xs[0])?),
        text_of(number(name, &xs[1])?)
    )))
}

/// A [`Kind::Text`] value: a str, or rows of numbers written as the command line writes them
/// (`A,B;C,D`).
fn text(name: &str, v: &Bound<'_, PyAny>) -> PyResult<Value> {
    let expected = "a str or a sequence of number tuples";
    if let Ok(s) = v.downcast::<PyString>() {
        return Ok(Value::Text(s.to_cow()?.to_string()));
    }
    let Some(rows) = items(v)? else {
        return Err(type_error(name, expected, v));
    };
    let rows = rows
        .iter()
        .map(|r| {
            let xs = items(r)?.ok_or_else(|| type_error(name, expected, r))?;
            let xs = xs
                .iter()
                .map(|x| number(name, x).map(text_of))
                .collect::<PyResult<Vec<_>>>()?;
            Ok(xs.join(","))
        })
        .collect::<PyResult<Vec<_>>>()?;
    Ok(Value::Text(rows.join(";")))
}

/// A 1-D array-like of numbers (not a str).
fn series(name: &str, v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let expected = "a 1-D array or sequence of numbers";
    if v.is_instance_of::<PyString>() {
        return Err(type_error(name, expected, v));
    }
    let np = v.py().import("numpy")?;
    let arr = np
        .call_method1("asarray", (v, "float64"))
        .map_err(|e| PyTypeError::new_err(format!("{name}: expected {expected} ({e})")))?;
    let arr: numpy::PyReadonlyArray1<f64> = arr.extract().map_err(|_| {
        error(format!(
            "{name}: expected a 1-D array (got {} dimensions)",
            arr.getattr("ndim")
                .and_then(|n| n.extract::<usize>())
                .unwrap_or(0)
        ))
    })?;
    Ok(arr.as_array().to_vec())
}

/// The kind's name in `_options` (and the docstrings).
fn kind_name(kind: Kind) -> &'static str {
    match kind {
        Kind::Switch => "switch",
        Kind::Number => "number",
        Kind::Count => "count",
        Kind::Numbers(_) => "numbers",
        Kind::Choice(_) => "choice",
        Kind::Choices(_) => "choices",
        Kind::Beads => "beads",
        Kind::Names => "names",
        Kind::Series => "series",
        Kind::Grid => "grid",
        Kind::Path => "path",
        Kind::Text => "text",
    }
}

/// The Python type of a kind, for the docstrings.
fn kind_type(kind: Kind) -> &'static str {
    match kind {
        Kind::Switch => "bool",
        Kind::Number => "float",
        Kind::Count => "int",
        Kind::Numbers(_) => "tuple of float",
        Kind::Choice(_) => "str",
        Kind::Choices(_) | Kind::Names => "str or sequence of str",
        Kind::Beads => "sequence of int or str",
        Kind::Series => "array-like of float",
        Kind::Grid => "'START:END:N' or (start, end, n)",
        Kind::Path => "str or os.PathLike",
        Kind::Text => "str",
    }
}

/// Whether option `name` takes part in a rule of the table (then giving it is not the same as
/// not giving it, whatever its value).
fn in_rules<T>(table: &Options<T>, name: &str) -> bool {
    table.iter().any(|d| {
        let own = d.name == name
            && !(d.requires.is_empty() && d.conflicts.is_empty() && d.required_unless.is_empty());
        own || d.requires.contains(&name)
            || d.conflicts.contains(&name)
            || d.required_unless.contains(&name)
    })
}

/// The default a Python signature shows for `def`: a switch's `False`; the documented default
/// where giving it is the same as not giving it (the option stores a plain value, and no rule
/// depends on it); else `None` (not given: the library's rule, which the help states).
fn python_default<T: Default + PartialEq>(table: &Options<T>, def: &OptionDef<T>) -> Option<Value> {
    if def.kind == Kind::Switch {
        return Some(Value::Switch(false));
    }
    if in_rules(table, def.name) {
        return None;
    }
    let value = parse_text(def.name, def.kind, def.default.as_deref()?).ok()?;
    let mut t = T::default();
    def.set(&mut t, value.clone()).ok()?;
    (t == T::default()).then_some(value)
}

/// A value as a Python object.
fn py_value<'py>(py: Python<'py>, kind: Kind, v: Value) -> PyResult<Bound<'py, PyAny>> {
    let docs = match kind {
        Kind::Choice(d) | Kind::Choices(d) => d,
        _ => &[],
    };
    Ok(match v {
        Value::Switch(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(x) => x.into_pyobject(py)?.into_any(),
        Value::Count(n) => n.into_pyobject(py)?.into_any(),
        Value::Numbers(v) => PyTuple::new(py, v)?.into_any(),
        Value::Choice(i) => docs[i].name.into_pyobject(py)?.into_any(),
        Value::Choices(v) => PyList::new(py, v.iter().map(|&i| docs[i].name))?.into_any(),
        Value::Beads(v) => PyList::new(py, v)?.into_any(),
        Value::Names(v) => PyList::new(py, v)?.into_any(),
        Value::Path(p) => p
            .to_string_lossy()
            .into_owned()
            .into_pyobject(py)?
            .into_any(),
        Value::Text(s) => s.into_pyobject(py)?.into_any(),
    })
}

/// The function's parameters as `_granfit._options` lists them, in signature order: the
/// positional parameters, the table's options taken by position, the table's options of Python
/// and the Python-only keywords. Each is a dict: `name`, `kind` (a [`Kind`]'s name, or
/// `"python"`), `type` (the Python type), `positional`, `required`, `default` (the
/// signature's), `documented` (the table's default, what holds when the option is not given,
/// or None), `help`, `choices` (names, or None), `numbers` (what each number of a `numbers`
/// option is, or None), `requires`, `conflicts`.
pub(crate) fn describe<'py, T: Default + PartialEq>(
    py: Python<'py>,
    c: &Command<T>,
) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    let python = |p: &Param| -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("name", p.name)?;
        d.set_item("kind", "python")?;
        d.set_item("type", p.ty)?;
        d.set_item("positional", p.positional)?;
        d.set_item("required", p.default.is_none())?;
        let default = match p.default {
            Some("None") => py.None().into_bound(py),
            other => other.into_pyobject(py)?.into_any(),
        };
        d.set_item("default", &default)?;
        d.set_item("documented", &default)?;
        d.set_item("help", p.help)?;
        d.set_item("choices", py.None())?;
        d.set_item("numbers", py.None())?;
        d.set_item("requires", PyList::empty(py))?;
        d.set_item("conflicts", PyList::empty(py))?;
        Ok(d)
    };
    for p in c.params.iter().filter(|p| p.positional) {
        out.append(python(p)?)?;
    }
    let mut defs: Vec<&OptionDef<T>> = c.positional.iter().filter_map(|n| c.def(n)).collect();
    defs.extend(
        c.table
            .of(Front::Python)
            .filter(|d| !c.positional.contains(&d.name)),
    );
    for def in defs {
        let d = PyDict::new(py);
        d.set_item("name", def.name)?;
        d.set_item("kind", kind_name(def.kind))?;
        d.set_item("type", kind_type(def.kind))?;
        d.set_item("positional", c.positional.contains(&def.name))?;
        d.set_item("required", false)?;
        let default = match python_default(&c.table, def) {
            Some(v) => py_value(py, def.kind, v)?,
            None => py.None().into_bound(py),
        };
        d.set_item("default", default)?;
        let documented = match def.default.as_deref() {
            Some(text) => match parse_text(def.name, def.kind, text) {
                Ok(v) => py_value(py, def.kind, v)?,
                Err(_) => text.into_pyobject(py)?.into_any(),
            },
            None => py.None().into_bound(py),
        };
        d.set_item("documented", documented)?;
        d.set_item("help", spell(&def.help, Spelling::Python))?;
        let choices = match def.kind {
            Kind::Choice(docs) | Kind::Choices(docs) => Some(choice_names(docs)),
            _ => None,
        };
        d.set_item("choices", choices)?;
        let numbers = match def.kind {
            Kind::Numbers(names) => Some(names.to_vec()),
            _ => None,
        };
        d.set_item("numbers", numbers)?;
        d.set_item("requires", def.requires.to_vec())?;
        d.set_item("conflicts", def.conflicts.to_vec())?;
        out.append(d)?;
    }
    for p in c.params.iter().filter(|p| !p.positional) {
        out.append(python(p)?)?;
    }
    Ok(out)
}

/// `errors=` of `fit` and `table`: whether a bad file or a failed fit raises (`"raise"`, the
/// default) or is returned in its place (`"return"`).
pub(crate) const ERRORS: Param = Param {
    name: "errors",
    positional: false,
    default: Some("raise"),
    ty: "str",
    help: "\"raise\": the first file that does not load or fit that fails raises \
           GranfitError; \"return\": each is returned in place of its result.",
};

/// `executor=` of `fit`, `compare` and `profile`: handled by the Python layer
/// (`granfit/__init__.py`), which runs each experiment as a task on it.
pub(crate) const EXECUTOR: Param = Param {
    name: "executor",
    positional: false,
    default: Some("None"),
    ty: "concurrent.futures.Executor",
    help: "Any concurrent.futures.Executor (a ProcessPoolExecutor started with \"spawn\", a \
           Dask distributed.Client's get_executor(), an mpi4py MPIPoolExecutor): each \
           experiment of the target (a list, a folder or a campaign) is one task on it, with \
           the same options; the results come back in the target's order and equal the \
           serial ones. None: in this process, in parallel threads. Not with pooled=True.",
};

/// Whether `errors=` (of `call`) asks to raise.
pub(crate) fn raises(call: &Call<'_>) -> PyResult<bool> {
    let Some(v) = call.get(ERRORS.name) else {
        return Ok(true);
    };
    let s = v
        .downcast::<PyString>()
        .map_err(|_| type_error(ERRORS.name, "a str", v))?;
    match &*s.to_cow()? {
        "raise" => Ok(true),
        "return" => Ok(false),
        other => Err(error(format!(
            "{} = '{other}' is not allowed (expected 'raise' or 'return')",
            ERRORS.name
        ))),
    }
}
