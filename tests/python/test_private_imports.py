"""No module of stepreach imports a private (underscore) name of another: every name one module
uses of another is public there. A private *module* (``_chunks``, ``_io``, the compiled
``_stepreach_ffi``) is the package's own and may be imported as a module."""

import ast
import pathlib

import pytest

import stepreach

PKG = pathlib.Path(stepreach.__file__).parent
FILES = sorted(p for p in PKG.rglob("*.py"))
MODULE_NAMES = {p.stem for p in PKG.rglob("*.py")} | {p.name for p in PKG.rglob("*") if p.is_dir()}


def private_imports(path):
    """(module, name) of each ``from X import _name`` in path whose _name is not a module."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            for a in node.names:
                if (
                    a.name.startswith("_")
                    and not a.name.startswith("__")
                    and a.name not in MODULE_NAMES
                ):
                    out.append((node.module, a.name))
    return out


def test_the_check_sees_a_private_import(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("from .models import _x\nfrom . import _chunks\nfrom .a import b as _b\n")
    assert private_imports(f) == [("models", "_x")]


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(PKG)))
def test_no_private_name_of_another_module_is_imported(path):
    assert private_imports(path) == []
