"""``manifest.json``: what a codegen folder holds, and the key of the compile cache.

The manifest is deterministic (no time stamps, no absolute paths of the robot file): the same
robot, sizes, CasADi version, sources and compiler give the same bytes, and their SHA-256
(:func:`manifest_hash`) keys the compile cache. Layout (format 1)::

    {
      "format": 1,
      "generator": {"cdpr_sym": "0.1.0", "casadi": "3.8.2"},
      "robot": {"name": "ipanema1", "digest": "<sha256>", "cables": 8, "home": [...]},
      "rbf": {"inputs": 2, "neurons": 7},
      "storage": "dense, column-major",
      "files": {"source": "ipanema1.c", "header": "ipanema1.h", "example": "example.c",
                "library": "libipanema1.so" | null},
      "sha256": {"ipanema1.c": ..., "ipanema1.h": ..., "example.c": ...},
      "compiler": {"command", "path", "version", "flags", "libs", "command_line"} | null,
      "functions": {"jacobian": {"symbol": "ipanema1_jacobian",
                                 "batch_symbol": "ipanema1_jacobian_batch",
                                 "inputs": [{"name": "q", "shape": [6, 1]}],
                                 "outputs": [{"name": "J", "shape": [8, 6]}]}, ...}
    }
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path
from typing import Any

import casadi as ca

from cdpr_sym import __version__
from cdpr_sym.errors import InputError
from cdpr_sym.robot import RobotSpec

FORMAT = 1
MANIFEST = "manifest.json"


def describe_function(function: ca.Function) -> dict[str, Any]:
    """The manifest entry of one generated function: symbols, input and output names and
    shapes ([rows, cols])."""
    return {
        "symbol": function.name(),
        "batch_symbol": f"{function.name()}_batch",
        "inputs": [
            {"name": function.name_in(i), "shape": list(function.size_in(i))}
            for i in range(function.n_in())
        ],
        "outputs": [
            {"name": function.name_out(i), "shape": list(function.size_out(i))}
            for i in range(function.n_out())
        ],
    }


def make_manifest(
    spec: RobotSpec,
    functions: dict[str, ca.Function],
    *,
    rbf_inputs: int,
    rbf_neurons: int,
    files: dict[str, str | None],
    sha256: dict[str, str],
    compiler: dict[str, Any] | None,
) -> dict[str, Any]:
    """Assemble the manifest of a codegen folder (see the module docstring for the layout)."""
    return {
        "format": FORMAT,
        "generator": {"cdpr_sym": __version__, "casadi": ca.__version__},
        "robot": {
            "name": spec.name,
            "digest": spec.digest(),
            "cables": spec.num_cables,
            "home": [float(v) for v in spec.home],
        },
        "rbf": {"inputs": rbf_inputs, "neurons": rbf_neurons},
        "storage": "dense, column-major",
        "files": dict(files),
        "sha256": dict(sorted(sha256.items())),
        "compiler": compiler,
        "functions": {suffix: describe_function(f) for suffix, f in functions.items()},
    }


_NUMBER_LIST = re.compile(r"\[\s*(-?[0-9.eE+-]+(?:,\s*-?[0-9.eE+-]+)*)\s*\]")


def manifest_bytes(manifest: dict[str, Any]) -> bytes:
    """The exact bytes of ``manifest.json``: indented JSON with lists of numbers on one line."""
    text = json.dumps(manifest, indent=2)
    text = _NUMBER_LIST.sub(
        lambda m: "[" + ", ".join(v.strip() for v in m.group(1).split(",")) + "]", text
    )
    return (text + "\n").encode()


def manifest_hash(manifest: dict[str, Any]) -> str:
    """SHA-256 of ``manifest.json``'s bytes: the compile cache's key."""
    return hashlib.sha256(manifest_bytes(manifest)).hexdigest()


def read_manifest(folder: Path) -> dict[str, Any]:
    """Read and minimally validate ``folder/manifest.json``.

    Raises
    ------
    InputError
        The folder or the manifest is missing, not JSON, or not a format this version reads.
    """
    path = folder / MANIFEST
    if not folder.is_dir():
        raise InputError(f"{folder}: no such folder (expected the output of cdpr-sym codegen)")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{folder}: no {MANIFEST} (not a cdpr-sym codegen folder)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: cannot read the manifest: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise InputError(f"{path}: expected manifest format {FORMAT}, got {got!r}")
    for key in ("robot", "files", "functions"):
        if not isinstance(doc.get(key), dict):
            raise InputError(f"{path}: missing or malformed {key!r}")
    return doc
