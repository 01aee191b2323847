"""The package surface: the stubs describe the runtime API, the module docstring's example runs."""

import ast
import doctest
import inspect
import pathlib

import rrs3

STUBS = pathlib.Path(rrs3.__file__).with_name("_rrs3.pyi")


def stub_tree():
    return ast.parse(STUBS.read_text())


def test_stubs_and_typed_marker_are_installed():
    assert STUBS.exists()
    assert STUBS.with_name("py.typed").exists()


def test_every_public_name_is_in_the_stubs():
    names = set()
    for node in stub_tree().body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            names.add(node.target.id)
    assert set(rrs3.__all__) <= names, set(rrs3.__all__) - names


def test_stub_signatures_match_the_functions():
    stubs = {n.name: n for n in stub_tree().body if isinstance(n, ast.FunctionDef)}
    for name in ("ik", "fk", "velocity", "inverse_dynamics", "trajectory", "simulate", "export_mjcf"):
        runtime = list(inspect.signature(getattr(rrs3, name)).parameters)
        a = stubs[name].args
        stub = [p.arg for p in a.posonlyargs + a.args + a.kwonlyargs]
        assert runtime == stub, (name, runtime, stub)


def test_module_docstring_example():
    failures, tried = doctest.testmod(rrs3, verbose=False)
    assert tried > 0 and failures == 0
