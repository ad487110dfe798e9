"""The top-level Python API: lazy attributes, dir(), and a cheap import."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import cdpr_sym

LAZY = sorted(cdpr_sym._LAZY)


def test_dir_lists_every_lazy_name_and_all() -> None:
    names = dir(cdpr_sym)
    assert set(LAZY) <= set(names)
    assert set(cdpr_sym.__all__) <= set(names)
    assert "importlib" not in names and "Any" not in names


@pytest.mark.parametrize("name", LAZY)
def test_lazy_attribute_is_the_named_object(name: str) -> None:
    import importlib

    module, attribute = cdpr_sym._LAZY[name]
    expected = importlib.import_module(module)
    if attribute is not None:
        expected = getattr(expected, attribute)
    assert getattr(cdpr_sym, name) is expected


def test_unknown_attribute_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        cdpr_sym.nope  # noqa: B018


def test_import_is_cheap() -> None:
    code = (
        "import sys, cdpr_sym; print(sorted({'casadi', 'cvxpy', 'matplotlib'} & set(sys.modules)))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


PACKAGE = Path(cdpr_sym.__file__).parent


def _imported_modules(source: str, package: list[str]) -> list[str]:
    """Every module an import statement (or ``importlib.import_module("...")``) in the
    ``source`` of a module of ``package`` (its dotted parts) names, relative imports
    resolved."""
    tree = ast.parse(source)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            found.append(module)
            found += [f"{module}.{alias.name}" for alias in node.names]
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            found.append(node.args[0].value)
    return found


def _is_cli(module: str) -> bool:
    return module == "cdpr_sym.cli" or module.startswith("cdpr_sym.cli.")


def test_the_import_scanner_sees_every_form() -> None:
    # The scanner itself, on the forms a module of cdpr_sym.report could use to reach the CLI.
    forms = {
        "import cdpr_sym.cli.common": True,
        "from cdpr_sym.cli import common": True,
        "from cdpr_sym import cli": True,
        "from ..cli.common import ProgressBar": True,
        "from .. import cli": True,
        "importlib.import_module('cdpr_sym.cli.report_cmd')": True,
        "from cdpr_sym.jsonout import to_jsonable": False,
        "from ..client import x": False,
    }
    for source, expected in forms.items():
        found = _imported_modules(source, ["cdpr_sym", "report"])
        assert any(map(_is_cli, found)) is expected, source


def test_nothing_below_the_cli_imports_it() -> None:
    # The CLI sits on top (DESIGN.md): the library, the report included, never imports it.
    # __main__ is the entry point `python -m cdpr_sym`, part of the CLI.
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        if rel.parts[0] == "cli" or rel.as_posix() == "__main__.py":
            continue
        package = ["cdpr_sym", *rel.parts[:-1]]  # an __init__.py's package is its folder
        found = _imported_modules(path.read_text(encoding="utf-8"), package)
        offenders += [f"{rel}: {m}" for m in found if _is_cli(m)]
    assert offenders == []
    assert len(list(PACKAGE.rglob("*.py"))) > 50  # the walk saw the package
