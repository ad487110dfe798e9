"""Tensions along a trajectory: CSV in, CSV out, derivatives from samples.

Input CSV (DESIGN.md, issue 5): a header with the columns ``t,x,y,z,theta,phi,psi`` (any
order) and optionally the rates ``xd,yd,zd,thetad,phid,psid`` and the accelerations
``xdd,ydd,...,psidd`` (each group complete or absent); one sample per line, t strictly
increasing. A UTF-8 byte-order mark (as spreadsheet programs write) is accepted. Blank lines
are ignored; anything else malformed is an :class:`~cdpr_sym.errors.InputError` naming the
file and the line.

Derivatives, when a group is absent, come from the samples by second-order finite
differences on the (possibly non-uniform) time grid, :func:`numpy.gradient` with
``edge_order=2``: central three-point differences inside, one-sided three-point differences at
both ends, error O(h^2) for smooth motion. q' is the gradient of q; q'' is the gradient of q'
(given or computed). This needs at least three samples. The Euler angles are differentiated as
given, so they must be continuous (no 2 pi jumps).

Output CSV: ``t,status,f1,...,fm,residual`` with status ``optimal``, ``infeasible`` or
``singular``; tensions and residual are ``nan`` unless optimal. It is written atomically
(:func:`cdpr_sym.atomic.atomic_path`).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from cdpr_sym.atomic import atomic_path
from cdpr_sym.errors import InputError
from cdpr_sym.memory import check_memory
from cdpr_sym.tension.problem import INFEASIBLE, OPTIMAL, STATUS_NAMES, TensionResult

POSE = ("x", "y", "z", "theta", "phi", "psi")
RATES = tuple(c + "d" for c in POSE)
ACCELERATIONS = tuple(c + "dd" for c in POSE)
REQUIRED = ("t",) + POSE
#: Largest magnitude of a pose [m, rad], rate and acceleration in a trajectory (as the command
#: line's --q, --qd, --qdd): far beyond any robot, never near overflow.
POSE_BOUND, RATE_BOUND, ACCELERATION_BOUND = 1e6, 1e6, 1e9
_BOUND = {c: POSE_BOUND for c in POSE} | {c: RATE_BOUND for c in RATES}
_BOUND |= {c: ACCELERATION_BOUND for c in ACCELERATIONS} | {"t": 1e12}


@dataclasses.dataclass
class Trajectory:
    """Samples of a trajectory.

    Attributes
    ----------
    t : numpy.ndarray
        (N,) strictly increasing times [s].
    q : numpy.ndarray
        (N, 6) poses.
    qd, qdd : numpy.ndarray or None
        (N, 6) rates and accelerations, when the file had them.
    lines : numpy.ndarray
        (N,) the line number of each sample in its file (1 = the header).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray | None = None
    qdd: np.ndarray | None = None
    lines: np.ndarray | None = None


def read_csv(path: str | Path) -> Trajectory:
    """Read a trajectory CSV (see the module docstring).

    Raises
    ------
    InputError
        Missing file, bad header, wrong number of fields, a non-number, t not increasing.
    """
    path = Path(path)
    check_memory(_count_lines(path) * _BYTES_PER_LINE, f"reading the trajectory {path}")
    rows = _read_rows(path)
    first = next(rows, None)
    if first is None or not any(cell.strip() for cell in first[1]):
        raise InputError(f"{path}: line 1: expected a header starting t,x,y,z,theta,phi,psi")
    header = [cell.strip() for cell in first[1]]
    known = set(REQUIRED) | set(RATES) | set(ACCELERATIONS)
    for name in header:
        if name not in known:
            raise InputError(
                f"{path}: line 1: unknown column {_cut(name)!r} (expected t,x,y,z,theta,"
                "phi,psi and optionally xd..psid, xdd..psidd)"
            )
    for name in set(header):
        if header.count(name) > 1:
            raise InputError(f"{path}: line 1: column {name!r} appears twice")
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise InputError(f"{path}: line 1: missing column(s) {', '.join(missing)}")
    groups = {}
    for label, cols in (("rates", RATES), ("accelerations", ACCELERATIONS)):
        present = [c for c in cols if c in header]
        if present and len(present) < 6:
            absent = [c for c in cols if c not in header]
            raise InputError(
                f"{path}: line 1: the {label} columns must all be present or all absent "
                f"(missing {', '.join(absent)})"
            )
        groups[label] = bool(present)
    index = {name: i for i, name in enumerate(header)}
    values: list[list[float]] = []
    lines: list[int] = []
    for lineno, row in rows:
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            raise InputError(
                f"{path}: line {lineno}: expected {len(header)} fields, got {len(row)}"
            )
        parsed = []
        for name, cell in zip(header, row, strict=True):
            try:
                value = float(cell)
            except ValueError:
                raise InputError(
                    f"{path}: line {lineno}: column {name}: expected a number, got "
                    f"{_cut(cell.strip())!r}"
                ) from None
            if not math.isfinite(value):
                raise InputError(
                    f"{path}: line {lineno}: column {name}: expected a finite number, got "
                    f"{_cut(cell.strip())!r}"
                )
            if abs(value) > _BOUND[name]:
                raise InputError(
                    f"{path}: line {lineno}: column {name}: expected a magnitude at most "
                    f"{_BOUND[name]:g}, got {_cut(cell.strip())!r}"
                )
            parsed.append(value)
        values.append(parsed)
        lines.append(lineno)
    if not values:
        raise InputError(f"{path}: no samples after the header")
    data = np.array(values)
    t = data[:, index["t"]]
    for k in range(1, t.size):
        if not t[k] > t[k - 1]:
            raise InputError(
                f"{path}: line {lines[k]}: t = {t[k]:g} is not greater than the previous "
                f"t = {t[k - 1]:g} (t must increase strictly)"
            )
    q = data[:, [index[c] for c in POSE]]
    qd = data[:, [index[c] for c in RATES]] if groups["rates"] else None
    qdd = data[:, [index[c] for c in ACCELERATIONS]] if groups["accelerations"] else None
    if (qd is None or qdd is None) and t.size < 3:
        raise InputError(
            f"{path}: {t.size} sample(s): at least 3 are needed to compute the missing "
            "derivatives (or give the xd..psid and xdd..psidd columns)"
        )
    return Trajectory(t, q, qd, qdd, np.array(lines))


#: Memory per CSV line while reading [bytes]: up to 19 floats in a list (32 bytes each with
#: its pointer), the array (8 each), the line number, with room for the list overheads.
_BYTES_PER_LINE = 19 * 40 + 200


def _count_lines(path: Path) -> int:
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


def _cut(text: str, limit: int = 40) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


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


def derivatives(
    t: np.ndarray, q: np.ndarray, qd: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """q' and q'' from samples by second-order finite differences (:func:`numpy.gradient`,
    ``edge_order=2``); a given ``qd`` is differentiated for q'' instead of the computed one."""
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    if t.size < 3:
        raise InputError("at least 3 samples are needed to compute derivatives")
    # time steps near the smallest doubles overflow the difference quotients: that is
    # handled below (refused by name), so numpy's warning is not shown
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        rates = np.gradient(q, t, axis=0, edge_order=2) if qd is None else np.asarray(qd, float)
        acc = np.gradient(rates, t, axis=0, edge_order=2)
    for name, value, bound in (("q'", rates, RATE_BOUND), ("q''", acc, ACCELERATION_BOUND)):
        bad = np.flatnonzero(~np.all(np.abs(value) <= bound, axis=1))
        if bad.size:
            k = int(bad[0])
            raise InputError(
                f"the {name} computed from the samples is beyond {bound:g} (or not finite) at "
                f"sample {k + 1} (t = {t[k]:g}): are the time steps too small?"
            )
    return rates, acc


@dataclasses.dataclass
class TrajectoryResult:
    """Tensions along a trajectory: the times, the states used and the solver's result."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    result: TensionResult

    @property
    def infeasible(self) -> int:
        """Number of samples that are not optimal (infeasible or singular)."""
        return int(np.sum(self.result.status != OPTIMAL))

    @property
    def first_infeasible_t(self) -> float | None:
        """Time of the first sample that is not optimal, or None."""
        bad = np.flatnonzero(self.result.status != OPTIMAL)
        return float(self.t[bad[0]]) if bad.size else None

    def summary(self) -> str:
        """``N poses, K infeasible (first at t = ...)`` for stderr."""
        res = self.result
        n = len(res)
        inf = int(np.sum(res.status == INFEASIBLE))
        sing = int(np.sum(res.status != OPTIMAL)) - inf
        text = f"{n} poses, {inf} infeasible"
        if sing:
            text += f", {sing} singular"
        first = self.first_infeasible_t
        if first is not None:
            text += f" (first not optimal at t = {first:g} s)"
        return text


def solve_trajectory(
    solver: Any,
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray | None = None,
    qdd: np.ndarray | None = None,
    w_ext: np.ndarray | None = None,
    *,
    chunk: int = 2000,
    progress: Any = None,
) -> TrajectoryResult:
    """Tensions at every sample of a trajectory given as numpy arrays.

    Parameters
    ----------
    solver : TensionSolver
        The robot's solver (objective and method).
    t : numpy.ndarray
        (N,) strictly increasing times.
    q : numpy.ndarray
        (N, 6) poses.
    qd, qdd : numpy.ndarray, optional
        (N, 6) rates and accelerations; computed by :func:`derivatives` when absent.
    w_ext : numpy.ndarray, optional
        External wrench, (6,) for all samples or (N, 6).
    chunk : int
        Samples per solver call (the progress bar advances per chunk).
    progress : callable, optional
        Called with the fraction done after each chunk (e.g.
        :class:`cdpr_sym.cli.common.ProgressBar`).
    """
    t = np.asarray(t, dtype=float).ravel()
    q = np.asarray(q, dtype=float)
    if q.shape != (t.size, 6):
        raise InputError(f"q: expected shape ({t.size}, 6), got {q.shape}")
    if t.size > 1 and not np.all(np.diff(t) > 0):
        raise InputError("t: the times must increase strictly")
    if qd is None or qdd is None:
        rates, acc = derivatives(t, q, qd)
        qd = rates if qd is None else np.asarray(qd, dtype=float)
        qdd = acc if qdd is None else np.asarray(qdd, dtype=float)
    parts = []
    n = t.size
    we = None if w_ext is None else np.broadcast_to(np.asarray(w_ext, dtype=float), (n, 6))
    for start in range(0, n, chunk):
        sl = slice(start, min(n, start + chunk))
        parts.append(solver.solve(q[sl], qd[sl], qdd[sl], None if we is None else we[sl]))
        if progress is not None:
            progress(sl.stop / n)
    result = _concatenate(parts)
    return TrajectoryResult(t, q, np.asarray(qd), np.asarray(qdd), result)


def _concatenate(parts: list[TensionResult]) -> TensionResult:
    first = parts[0]
    reasons = None
    if any(p.singular_reason is not None for p in parts):
        reasons = np.concatenate(
            [
                p.singular_reason
                if p.singular_reason is not None
                else np.full(len(p), "", dtype=object)
                for p in parts
            ]
        )
    return TensionResult(
        status=np.concatenate([p.status for p in parts]),
        tensions=np.concatenate([p.tensions for p in parts]),
        residual=np.concatenate([p.residual for p in parts]),
        wrench=np.concatenate([p.wrench for p in parts]),
        active=np.concatenate([p.active for p in parts]),
        method=first.method,
        objective=first.objective,
        info={"fallback": sum(int(p.info.get("fallback", 0)) for p in parts)},
        singular_reason=reasons,
    )


def write_csv(path: str | Path, t: np.ndarray, result: TensionResult) -> None:
    """Write ``t,status,f1..fm,residual`` (floats in shortest round-trip form, ``nan`` where
    not optimal), atomically: the old file stays whole until the new one is complete."""
    path = Path(path)
    m = result.tensions.shape[1]
    with atomic_path(path, "out") as tmp, tmp.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(["t", "status"] + [f"f{i}" for i in range(1, m + 1)] + ["residual"])
        for k in range(len(result)):
            writer.writerow(
                [repr(float(t[k])), STATUS_NAMES[int(result.status[k])]]
                + [repr(float(v)) for v in result.tensions[k]]
                + [repr(float(result.residual[k]))]
            )
