"""The JSON documents cdpr-sym prints: conversion of numpy values and compact formatting.

Rules every command's ``--json`` output follows (README, "JSON output"):

- matrices are lists of rows, vectors lists; a row is printed on one line;
- non-finite numbers are ``null`` (JSON has no NaN), never printed silently as a number;
- ``-0.0`` is printed as ``0.0``;
- rounding noise is removed array by array: in a vector or matrix, an entry whose magnitude is
  at most :data:`NOISE` (1e-12) times the largest magnitude of that array is printed as 0
  (double-precision arithmetic over the few hundred operations of a model evaluation leaves
  errors of a few 1e-14 relative, so such an entry is zero to the computation's accuracy);
  scalars are printed as they are, since a small scalar (a residual) is a result;
- floats are printed with the shortest repr that reads back to the same double.

>>> import numpy as np
>>> print(dumps({"M": np.array([[1.0, 3.9968e-13], [-0.0, 2.0]]), "residual": 4e-13}))
{
  "M": [
    [1.0, 0.0],
    [0.0, 2.0]
  ],
  "residual": 4e-13
}
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

__all__ = ["NOISE", "to_jsonable", "dumps", "error_document"]

#: Entries at most NOISE times their array's largest magnitude print as 0.
NOISE = 1e-12


def _clean_array(arr: np.ndarray) -> np.ndarray:
    arr = np.asarray(arr, dtype=float)
    finite = np.isfinite(arr)
    if arr.size and finite.any():
        scale = float(np.max(np.abs(arr[finite])))
        with np.errstate(invalid="ignore"):
            arr = np.where(finite & (np.abs(arr) <= NOISE * scale), 0.0, arr)
    return arr + 0.0  # -0.0 -> 0.0


def to_jsonable(value: Any) -> Any:
    """Convert numpy arrays and scalars (recursively) to JSON types under the rules above."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray) and value.dtype.kind == "f":
        return _plain(_clean_array(value).tolist())
    if isinstance(value, (list, tuple)):
        if value and all(isinstance(v, (float, np.floating)) for v in value):
            return _plain(_clean_array(np.asarray(value, dtype=float)).tolist())
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    return _plain(value)


def _plain(value: Any) -> Any:
    """Python scalars and lists for numpy ones; non-finite floats as None; no -0.0."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return to_jsonable(value)
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value) + 0.0
        return value if math.isfinite(value) else None
    return value


def _flat(value: Any) -> bool:
    return isinstance(value, list) and not any(isinstance(v, (list, dict)) for v in value)


def _encode(value: Any, indent: int) -> str:
    pad = "  " * indent
    inner = "  " * (indent + 1)
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [f"{inner}{json.dumps(k)}: {_encode(v, indent + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, list):
        if _flat(value):
            return "[" + ", ".join(json.dumps(v, allow_nan=False) for v in value) + "]"
        items = [inner + _encode(v, indent + 1) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"
    return json.dumps(value, allow_nan=False)


def dumps(document: Any) -> str:
    """One JSON document, indented, with every list of numbers (a vector, a matrix row) on
    one line; the values converted by :func:`to_jsonable` first."""
    return _encode(to_jsonable(document), 0)


def error_document(exit_code: int, message: str, command: str | None = None) -> dict[str, Any]:
    """The JSON document of an error: ``{"status": "error", "exit": N, "message": ...}``."""
    doc: dict[str, Any] = {"status": "error", "exit": int(exit_code), "message": message}
    if command is not None:
        doc["command"] = command
    return doc
