"""The extension's `.pyi` stub lists exactly the functions the extension has, with the same
parameters and defaults; the public API is documented."""

import ast
import inspect
from pathlib import Path

import flexsweep
from flexsweep import _flexsweep

STUB = Path(flexsweep.__file__).with_name("_flexsweep.pyi")


def stub_functions():
    tree = ast.parse(STUB.read_text())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            args = node.args.args
            defaults = [None] * (len(args) - len(node.args.defaults)) + [ast.literal_eval(d) for d in node.args.defaults]
            out[node.name] = [(a.arg, d) for a, d in zip(args, defaults)]
    return out


def test_the_stub_matches_the_extension():
    stubs = stub_functions()
    funcs = {n: f for n, f in vars(_flexsweep).items() if callable(f) and not isinstance(f, type) and not n.startswith("_")}
    assert set(stubs) == set(funcs)
    for name, f in funcs.items():
        sig = inspect.signature(f)
        got = [(p.name, None if p.default is inspect.Parameter.empty else p.default) for p in sig.parameters.values()]
        assert got == stubs[name], name


def test_the_stub_declares_the_exceptions():
    tree = ast.parse(STUB.read_text())
    classes = {n.name for n in tree.body if isinstance(n, ast.ClassDef)}
    for name in ["FlexsweepError", "SpecError", "ParameterError", "RefusedError", "BackendError"]:
        assert name in classes and issubclass(getattr(flexsweep, name), Exception)
        if name != "FlexsweepError":
            assert issubclass(getattr(flexsweep, name), flexsweep.FlexsweepError)


def test_every_public_name_is_documented():
    for name in flexsweep.__all__:
        obj = getattr(flexsweep, name)
        if name != "__version__":
            assert inspect.getdoc(obj), name
