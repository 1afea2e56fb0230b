"""The type stubs match the module: the same classes, functions, methods and properties, the same
parameters with the same defaults; and everything public has a docstring."""

import ast
import inspect
from pathlib import Path

import pytest

import asperity

STUB = ast.parse((Path(__file__).resolve().parents[1] / "asperity" / "__init__.pyi").read_text())
CLASSES = {n.name: n for n in STUB.body if isinstance(n, ast.ClassDef)}
FUNCTIONS = {n.name: n for n in STUB.body if isinstance(n, ast.FunctionDef)}


def stub_parameters(fn):
    """(name, kind, default) of a stub's parameters, `self` left out."""
    a = fn.args
    out = []
    positional = a.posonlyargs + a.args
    defaults = [None] * (len(positional) - len(a.defaults)) + list(a.defaults)
    for arg, default in zip(positional, defaults):
        if arg.arg != "self":
            out.append((arg.arg, "positional", None if default is None else ast.literal_eval(default)))
    for arg, default in zip(a.kwonlyargs, a.kw_defaults):
        out.append((arg.arg, "keyword", None if default is None else ast.literal_eval(default)))
    return out


def runtime_parameters(obj):
    out = []
    for p in inspect.signature(obj).parameters.values():
        if p.name == "self":
            continue
        kind = "keyword" if p.kind is p.KEYWORD_ONLY else "positional"
        out.append((p.name, kind, None if p.default is p.empty else p.default))
    return out


def public(cls):
    return {n for n in vars(cls) if not n.startswith("_")}


def test_the_stub_names_what_the_module_exports():
    assert set(asperity.__all__) == set(CLASSES) | set(FUNCTIONS) | {"__version__"}


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_functions_match(name):
    fn = getattr(asperity, name)
    assert runtime_parameters(fn) == stub_parameters(FUNCTIONS[name])
    assert fn.__doc__ and fn.__doc__.strip()


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_classes_match(name):
    cls = getattr(asperity, name)
    assert cls.__doc__ and cls.__doc__.strip()
    members = {n.name: n for n in CLASSES[name].body if isinstance(n, ast.FunctionDef)}
    init = members.pop("__init__", None)
    if init is not None:
        assert runtime_parameters(cls) == stub_parameters(init)
    assert set(members) == public(cls), name
    for member, node in members.items():
        runtime = getattr(cls, member)
        assert runtime.__doc__ and runtime.__doc__.strip(), f"{name}.{member} has no docstring"
        is_property = any(isinstance(d, ast.Name) and d.id == "property" for d in node.decorator_list)
        assert is_property == (not callable(runtime)), f"{name}.{member}"
        if not is_property:
            assert runtime_parameters(runtime) == stub_parameters(node), f"{name}.{member}"
