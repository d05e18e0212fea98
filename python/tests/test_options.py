"""The keywords of every function come from the library's option tables
(`granfit._granfit._options`): the signatures, the docstrings and the type stubs show the same
keywords with the same defaults, and the keywords behave alike in every function."""

import ast
import inspect
import pathlib

import pytest

import granfit
from granfit import _granfit

STUBS = pathlib.Path(__file__).resolve().parents[1] / "granfit" / "__init__.pyi"
COMMANDS = ["fit", "table", "compare", "profile", "design", "simulate", "synth", "scan", "plot"]
MISSING = object()


def stub_overloads():
    """{function: [{parameter: default or MISSING}, ...]}, one dict per overload, and
    whether each overload takes **kwargs."""
    out = {}
    for node in ast.parse(STUBS.read_text()).body:
        if not isinstance(node, ast.FunctionDef):
            continue
        a = node.args
        positional = a.posonlyargs + a.args
        defaults = [MISSING] * (len(positional) - len(a.defaults)) + list(a.defaults)
        params = {}
        for arg, d in zip(positional, defaults):
            params[arg.arg] = d
        for arg, d in zip(a.kwonlyargs, a.kw_defaults):
            params[arg.arg] = MISSING if d is None else d
        params = {k: (v if v is MISSING else ast.literal_eval(v)) for k, v in params.items()}
        out.setdefault(node.name, []).append((params, a.kwarg is not None))
    return out


@pytest.mark.parametrize("command", COMMANDS)
def test_options_describe_every_parameter(command):
    params = _granfit._options(command)
    names = [p["name"] for p in params]
    assert len(names) == len(set(names)), names
    for p in params:
        assert p["help"], p["name"]
        assert "`" not in p["help"], (p["name"], p["help"])
        if p["kind"] in ("choice", "choices"):
            assert p["choices"], p["name"]
        if p["kind"] == "switch":
            assert p["default"] is False, p["name"]
        if p["kind"] == "choice" and p["default"] is not None:
            assert p["default"] in p["choices"], p["name"]


@pytest.mark.parametrize("command", COMMANDS)
def test_stub_lists_every_keyword_with_its_default(command):
    params = _granfit._options(command)
    overloads = stub_overloads()[command]
    # The overload that names the most parameters lists them all, with the same defaults.
    full, _ = max(overloads, key=lambda o: len(o[0]))
    for p in params:
        assert p["name"] in full, (command, p["name"])
        want = MISSING if p["required"] else p["default"]
        assert full[p["name"]] == want, (command, p["name"], full[p["name"]], want)
    # Nothing in any overload that the function lacks; a default shown is the function's.
    by_name = {p["name"]: p for p in params}
    for stub, _ in overloads:
        for name, default in stub.items():
            assert name in by_name, (command, name)
            p = by_name[name]
            if default is not MISSING:
                assert default == p["default"], (command, name, default, p["default"])


@pytest.mark.parametrize("command", COMMANDS)
def test_signature_and_docstring_are_the_table(command):
    params = _granfit._options(command)
    function = getattr(granfit, command)
    sig = inspect.signature(function)
    assert list(sig.parameters) == [p["name"] for p in params]
    for p in params:
        q = sig.parameters[p["name"]]
        if p["required"]:
            assert q.default is inspect.Parameter.empty, p["name"]
        else:
            assert q.default == p["default"], p["name"]
        positional = q.kind == inspect.Parameter.POSITIONAL_OR_KEYWORD
        assert positional == p["positional"], p["name"]
        assert f"    {p['name']}" in function.__doc__, p["name"]
    assert function.__name__ == command and function.__module__ == "granfit"
    assert "Parameters:" in function.__doc__


def test_cli_only_options_are_not_keywords():
    """`json` and `out` of fit/compare/profile are the command line's: Python returns the
    document (scan's `out` is Python's too)."""
    for command in ("fit", "compare", "profile", "simulate"):
        names = [p["name"] for p in _granfit._options(command)]
        assert "json" not in names and "out" not in names, command
    assert "out" in [p["name"] for p in _granfit._options("scan")]


@pytest.mark.parametrize("command", COMMANDS)
def test_unknown_keywords_are_type_errors_with_a_hint(command, tmp_path):
    params = _granfit._options(command)
    keyword = next(p["name"] for p in params if not p["positional"] and len(p["name"]) > 4)
    args = [tmp_path / "x.toml"] * sum(p["positional"] and p["required"] for p in params)
    with pytest.raises(TypeError, match=f"did you mean '{keyword}'"):
        getattr(granfit, command)(*args, **{keyword[:-1]: 1})
    with pytest.raises(TypeError, match=f"{command}\\(\\) got an unexpected keyword"):
        getattr(granfit, command)(*args, no_such_option=1)


def test_none_is_not_given(steel01):
    """A keyword given as None is the option not given: the same fit."""
    params = _granfit._options("fit")
    none = {p["name"]: None for p in params if not p["positional"]}
    a = granfit.fit(steel01, max_iterations=2, **{k: v for k, v in none.items()
                                                  if k != "max_iterations"})
    b = granfit.fit(steel01, max_iterations=2)
    assert (a.alpha, a.gamma) == (b.alpha, b.gamma)


def test_signature_defaults_equal_no_keyword(steel01):
    """Giving every default the signature shows is the same as giving none."""
    sig = inspect.signature(granfit.fit)
    shown = {k: q.default for k, q in sig.parameters.items()
             if q.default is not inspect.Parameter.empty}
    a = granfit.fit(steel01, **dict(shown, max_iterations=2))
    b = granfit.fit(steel01, max_iterations=2)
    assert (a.alpha, a.gamma, a.alpha_std) == (b.alpha, b.gamma, b.alpha_std)


def test_law_parameters_are_attributes(steel01):
    """Every law parameter of the library's table is an attribute of a fit (with its sd) and
    of a simulation (its ∂F/∂θ)."""
    r = granfit.fit(steel01, max_iterations=2)
    for name in ("alpha", "gamma", "tau_us"):
        assert name in dir(r) and name + "_std" in dir(r)
    assert r.tau_us is None and r.tau_us_std is None and r.alpha is not None
    with pytest.raises(AttributeError):
        r.beta
    scene = granfit.Scene("steel", 10, impact_velocity_m_s=1.0)
    s = granfit.simulate(scene, law="kuwabara-kono", tau_us=0.2, sensors=[3], until_us=50,
                         sensitivities=True)
    assert s.dforce_dtau_us is s.dforce_dtheta["tau_us"] or \
        (s.dforce_dtau_us == s.dforce_dtheta["tau_us"]).all()
    assert s.dforce_dalpha is None and s.dforce_dgamma is None
    assert "dforce_dtau_us" in dir(s)
    with pytest.raises(AttributeError):
        s.dforce_dbeta


def test_keyword_kinds(steel01, tmp_path):
    """Each kind of option reads its Python forms: a bead list as a str or a sequence, names
    as a str or a sequence, a wrong type as a TypeError naming the keyword."""
    a = granfit.fit(steel01, sensors="9,24", max_iterations=2, fix="velocity")
    b = granfit.fit(steel01, sensors=(9, 24), max_iterations=2, fix=["velocity"])
    assert a.sensors == b.sensors == [9, 24] and a.alpha == b.alpha
    with pytest.raises(TypeError, match="shared_gains"):
        granfit.fit(steel01, shared_gains=1)
    with pytest.raises(TypeError, match="weights"):
        granfit.fit(steel01, weights="1,20")
    with pytest.raises(granfit.GranfitError, match="max_iterations"):
        granfit.fit(steel01, max_iterations=-1)
    with pytest.raises(granfit.GranfitError, match="not allowed"):
        granfit.fit(steel01, covariance="black")
    with pytest.raises(granfit.GranfitError, match="errors"):
        granfit.fit([steel01], errors="ignore")
    with pytest.raises(TypeError, match="multiple values"):
        granfit.simulate(steel01, 1.8, alpha=1.8, gamma=-5.0)
    with pytest.raises(TypeError, match="positional"):
        granfit.simulate(steel01, 1.8, -5.0, 3.0)


def test_rules_are_worded_for_python(tmp_path):
    with pytest.raises(granfit.GranfitError, match="material is required"):
        granfit.synth(tmp_path, velocity=1.0, alpha=1.8, gamma=-5.0)
    with pytest.raises(granfit.GranfitError, match="material cannot be used with paper=True"):
        granfit.synth(tmp_path, paper=True, material="steel")
    with pytest.raises(granfit.GranfitError, match="scene cannot be used with material"):
        granfit.synth(tmp_path, scene=granfit.Scene("steel", 10, impact_velocity_m_s=1.0),
                      material="steel", alpha=1.8, gamma=-5.0)
    assert not any(tmp_path.iterdir())
