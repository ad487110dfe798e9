"""The top-level Python API: lazy attributes, dir(), and a cheap import."""

from __future__ import annotations

import subprocess
import sys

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
