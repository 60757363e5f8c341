"""The module's face: every public name has a type stub and a docstring,
and the objects print and draw themselves."""

import ast
import inspect
import pathlib

import tissue
import tissue._tissue as native

STUBS = pathlib.Path(tissue.__file__).with_name("_tissue.pyi")


def stub_names():
    tree = ast.parse(STUBS.read_text())
    names, members = set(), {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            names.add(node.name)
            members[node.name] = {
                n.name for n in node.body if isinstance(n, ast.FunctionDef)
            }
        elif isinstance(node, ast.FunctionDef):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            names.add(node.target.id)
    return names, members


def public(obj):
    return {n for n in dir(obj) if not n.startswith("_")}


def test_every_public_name_has_a_stub_and_a_docstring():
    names, members = stub_names()
    assert public(native) - {"tissue"} <= names, public(native) - names
    for name in public(native):
        obj = getattr(native, name)
        if inspect.isclass(obj) or callable(obj):
            assert (obj.__doc__ or "").strip(), f"{name} has no docstring"
        if inspect.isclass(obj) and not issubclass(obj, Exception):
            missing = public(obj) - members[name]
            assert not missing, f"{name}: no stub for {sorted(missing)}"
            for m in public(obj):
                assert (getattr(obj, m).__doc__ or "").strip(), f"{name}.{m} has no docstring"
    assert set(tissue.__all__) == public(native) | {"__version__"} - {"tissue"}


def test_objects_print_and_draw_themselves():
    scene = tissue.Scene.default({"model.n_cells": 64, "run.duration": 2})
    assert repr(scene).startswith("Scene(avm, n_cells=64")
    sim = tissue.Simulation(scene)
    sim.run(2)
    assert repr(sim) == "Simulation(avm, n_cells=64, t=2, steps=200, relaxed=true)"
    png = sim._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10000
    assert sim.snapshot()._repr_png_() == png
    assert scene == tissue.Scene.from_toml(scene.to_toml())
