"""The type stubs name everything the extension defines, and the docs
are there: every public function, class and method has a docstring."""

from __future__ import annotations

import ast
import inspect
import pathlib

import mgail
from mgail import _mgail

STUBS = pathlib.Path(mgail.__file__).with_name("_mgail.pyi")


def test_stubs_cover_the_extension() -> None:
    tree = ast.parse(STUBS.read_text())
    stubbed = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    stubbed |= {t.id for n in tree.body if isinstance(n, ast.AnnAssign) for t in [n.target] if isinstance(t, ast.Name)}
    defined = {name for name in dir(_mgail) if not name.startswith("_")} | {"__version__"}
    assert defined - stubbed - {"__version__"} == set()
    assert stubbed - defined - {"_Path", "_F64", "_EnvSource"} == set()


def test_public_api_has_docstrings() -> None:
    for name in mgail.__all__:
        obj = getattr(mgail, name)
        if callable(obj):
            assert inspect.getdoc(obj), name
        if inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if not attr.startswith("_") and callable(member):
                    assert inspect.getdoc(member), f"{name}.{attr}"
