"""The type stubs (granfit/__init__.pyi) name every public function and class of the
extension, and every keyword each function's signature documents."""

import ast
import inspect
import pathlib

import granfit

STUBS = pathlib.Path(__file__).resolve().parents[1] / "granfit" / "__init__.pyi"


def stub_functions():
    tree = ast.parse(STUBS.read_text())
    out, classes = {}, set()
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            a = node.args
            names = {x.arg for x in a.posonlyargs + a.args + a.kwonlyargs}
            if a.kwarg is not None:
                names.add("**")
            out.setdefault(node.name, set()).update(names)
        elif isinstance(node, ast.ClassDef):
            classes.add(node.name)
    return out, classes


def test_stubs_cover_the_public_api():
    functions, classes = stub_functions()
    for name in granfit.__all__:
        obj = getattr(granfit, name)
        if name.startswith("__"):
            continue
        if inspect.isclass(obj):
            assert name in classes, name
            continue
        assert name in functions, name
        documented = set(inspect.signature(obj).parameters) - {"options"}
        missing = documented - functions[name]
        if "**" in functions[name] and name != "fit":
            # `**fit_options`: the options of granfit.fit, which its stub names one by one.
            missing -= functions["fit"]
        assert not missing, (name, sorted(missing))
