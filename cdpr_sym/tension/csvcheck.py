"""The checking reader of trajectory CSV files: cell by cell, with Python's ``csv`` and
``float``, every error naming the file, the line and the column.

:func:`cdpr_sym.tension.trajfile.read_csv` parses a well-formed file with pyarrow and hands
everything else to :func:`read_checked`, which decides: it accepts the same files (blank lines
ignored, a UTF-8 byte-order mark skipped, spaces around a number allowed, anything ``float``
reads) and gives the message for the first problem.
"""

from __future__ import annotations

import csv
import math
import os
import stat
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from cdpr_sym.errors import InputError
from cdpr_sym.tension.trajfile import BOUND, Trajectory, assemble, check_columns, cut


def read_checked(path: str | Path) -> Trajectory:
    """Read a trajectory CSV cell by cell (see the module docstring).

    Raises
    ------
    InputError
        Missing file, bad header, wrong number of fields, a non-number, a value that is not
        finite or beyond its bound, t not increasing, too few samples.
    """
    path = Path(path)
    rows = _read_rows(path)
    first = next(rows, None)
    if first is None or not any(cell.strip() for cell in first[1]):
        raise InputError(f"{path}: line 1: expected a header starting t,x,y,z,theta,phi,psi")
    header = [cell.strip() for cell in first[1]]
    check_columns(f"{path}: line 1", header)
    values: list[list[float]] = []
    lines: list[int] = []
    for lineno, row in rows:
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            raise InputError(
                f"{path}: line {lineno}: expected {len(header)} fields, got {len(row)}"
            )
        pairs = zip(header, row, strict=True)
        values.append([_number(path, lineno, name, cell) for name, cell in pairs])
        lines.append(lineno)
    if not values:
        raise InputError(f"{path}: no samples after the header")
    return assemble(path, header, np.array(values), np.array(lines))


def _number(path: Path, lineno: int, name: str, cell: str) -> float:
    where = f"{path}: line {lineno}: column {name}"
    try:
        value = float(cell)
    except ValueError:
        raise InputError(f"{where}: expected a number, got {cut(cell.strip())!r}") from None
    if not math.isfinite(value):
        raise InputError(f"{where}: expected a finite number, got {cut(cell.strip())!r}")
    if abs(value) > BOUND[name]:
        raise InputError(
            f"{where}: expected a magnitude at most {BOUND[name]:g}, got {cut(cell.strip())!r}"
        )
    return value


def count_lines(path: Path) -> int:
    """Lines of a file, counted in 1 MiB blocks (0 when it cannot be opened: the reader then
    names the error)."""
    count = 0
    try:
        with path.open("rb") as handle:
            if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
                return 0
            while block := handle.read(1 << 20):
                count += block.count(b"\n")
    except OSError:
        return 0
    return count + 1


def _read_rows(path: Path) -> Iterator[tuple[int, list[str]]]:
    """The rows of a CSV regular file with the line of each (a UTF-8 byte-order mark
    skipped); errors name the file and the line."""
    try:
        handle = path.open(newline="", encoding="utf-8-sig")
    except OSError as exc:
        raise InputError(f"{path}: cannot read the trajectory: {exc.strerror or exc}") from None
    with handle:
        if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
            raise InputError(f"{path}: not a regular file (a device, pipe or socket)")
        reader = csv.reader(handle)
        while True:
            try:
                row = next(reader)
            except StopIteration:
                return
            except csv.Error as exc:
                raise InputError(f"{path}: line {reader.line_num}: not valid CSV: {exc}") from None
            except UnicodeDecodeError as exc:
                raise InputError(
                    f"{path}: line {reader.line_num + 1}: not UTF-8 text ({exc.reason})"
                ) from None
            yield reader.line_num, row
