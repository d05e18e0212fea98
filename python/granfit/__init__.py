"""granfit: fit the dissipation law (the paper's (alpha, gamma), or contact, dashpot,
Kuwabara–Kono) of the dissipative Hertzian chain to force recordings of solitary waves in
granular chains.

A thin layer over the Rust library (numpy in and out)::

    import granfit
    exp = granfit.load("data/paper/steel-01.toml")
    sim = granfit.simulate(exp, alpha=1.81, gamma=-5.58, sensitivities=True)
    r = granfit.fit(exp)
    print(r.alpha, r.alpha_std, r.to_dict()["goodness_of_fit"]["verdict"])
    s = granfit.scan(exp, alpha="1.6:2.0:5", gamma=(-7.0, -4.5, 5))  # the paper's D/Δ maps
    granfit.plot(exp, "plots-steel-01")  # the paper's validation figures
    c = granfit.compare(exp)  # every law fitted and ranked by BIC (`granfit compare --json`)
    p = granfit.profile(exp, params="alpha")  # profile likelihood (`granfit profile --json`)
    k = granfit.fit(exp, law="kuwabara-kono")  # another law: k.law, k.params, k.tau_us

The keyword arguments of ``fit``, ``table``, ``compare``, ``profile``, ``simulate``,
``synth``, ``scan`` and ``plot`` are the options of the command-line commands of the same
names (``_`` for ``-``), defined once in the library: ``inspect.signature`` and ``help`` show
each with its default. Every library error raises ``granfit.GranfitError`` (a
``ValueError``) with the library's message (file, line, key); the GIL is released while
simulating and fitting.
"""

import inspect as _inspect
import os as _os
import textwrap as _textwrap

from . import _granfit
from ._granfit import (
    Experiment,
    FitResult,
    GranfitError,
    ScanResult,
    Scene,
    Simulation,
    Table,
    __version__,
    load,
    load_dir,
)

def _parameter(p):
    """An `inspect.Parameter` of an `_options` entry."""
    if p["positional"]:
        kind = _inspect.Parameter.POSITIONAL_OR_KEYWORD
    else:
        kind = _inspect.Parameter.KEYWORD_ONLY
    default = _inspect.Parameter.empty if p["required"] else p["default"]
    return _inspect.Parameter(p["name"], kind, default=default)


def _doc_line(p):
    """The docstring's lines of one parameter: name, type, default, help, choices."""
    head = f"{p['name']} ({p['type']}"
    if p["default"] is not None:
        head += f", default {p['default']!r}"
    elif p["documented"] is not None:
        # Not given (None): the library's default.
        head += f", default {p['documented']!r}"
    head += ")"
    text = p["help"]
    if p["choices"] and p["kind"] in ("choice", "choices"):
        text += " One of: " + ", ".join(p["choices"]) + "."
    if p["numbers"]:
        text += " Numbers: " + ", ".join(p["numbers"]) + "."
    body = _textwrap.fill(text, width=88, initial_indent="        ",
                          subsequent_indent="        ", break_on_hyphens=False)
    return f"    {head}:\n{body}"


# The functions that take `executor=`: each experiment of a list is one task.
_SPREAD = ("fit", "compare", "profile")

def _task(name, item, options):
    """One task of `executor=`: the extension's `name` on one experiment (module-level, so
    that every executor can pickle it); with ``errors="return"`` an error is the result."""
    try:
        return getattr(_granfit, name)(item, **options)
    except GranfitError as e:
        if options.get("errors") == "return":
            return e
        raise


def _experiments(target):
    """The experiments a target names, in order (paths — files, folders, campaigns — are
    loaded, experiments kept), and whether it names one experiment as such (an experiment or
    a manifest's path, not a list, a folder or a campaign)."""
    if isinstance(target, Experiment):
        return [target], True
    if not isinstance(target, (list, tuple)):
        if _os.path.isdir(target):
            return load_dir(target), False
        one = load(target)
        return (one, False) if isinstance(one, list) else ([one], True)
    out = []
    for item in target:
        out.extend([item] if isinstance(item, Experiment) else load_dir(item))
    return out, False


def _spread(name, executor, args, kwargs):
    """`name(target, **options)` with each experiment of the target a task on `executor`."""
    if args:
        target, rest = args[0], args[1:]
    else:
        target, rest = kwargs.pop("target"), ()
    if rest:
        raise TypeError(f"{name}: options are keywords")
    if kwargs.get("pooled"):
        raise GranfitError(
            f"{name}: executor= fits each experiment on its own; pooled=True needs them together"
        )
    task = "_compare_one" if name == "compare" else name
    experiments, single = _experiments(target)
    futures = [executor.submit(_task, task, e, kwargs) for e in experiments]
    results = [f.result() for f in futures]
    if name == "compare":
        return _granfit._compare_combine(results, **kwargs)
    return results[0] if single else results


def _public(name):
    """The public function `name`: the extension's, with the signature and the docstring of
    its command's options (`executor=` runs the functions of `_SPREAD` on an executor)."""
    ext = getattr(_granfit, name)
    params = _granfit._options(name)

    def function(*args, **kwargs):
        executor = kwargs.pop("executor", None) if name in _SPREAD else None
        if executor is None:
            return ext(*args, **kwargs)
        return _spread(name, executor, args, kwargs)

    function.__name__ = function.__qualname__ = name
    function.__module__ = __name__
    function.__signature__ = _inspect.Signature([_parameter(p) for p in params])
    summary = _inspect.cleandoc(ext.__doc__ or "")
    lines = [_doc_line(p) for p in params]
    function.__doc__ = summary + "\n\nParameters:\n" + "\n".join(lines) + "\n"
    return function


fit = _public("fit")
table = _public("table")
compare = _public("compare")
profile = _public("profile")
design = _public("design")
sample = _public("sample")
simulate = _public("simulate")
synth = _public("synth")
scan = _public("scan")
plot = _public("plot")

__all__ = [
    "Experiment",
    "FitResult",
    "GranfitError",
    "ScanResult",
    "Scene",
    "Simulation",
    "Table",
    "__version__",
    "compare",
    "design",
    "fit",
    "load",
    "load_dir",
    "plot",
    "profile",
    "sample",
    "scan",
    "simulate",
    "synth",
    "table",
]
