"""Static workspaces on a grid of positions at one orientation.

Criteria:

``wrench-feasible``
    The platform at rest is held against gravity with every tension within its limits: there
    is f with W(q) f = H^-T G(q) and fmin <= f <= fmax (paper eqs 11-13). Decided by the fast
    dual active-set solver (:mod:`cdpr_sym.tension.fast`), which is exact up to a violation
    tolerance of 1e-9 fmax, each feasible verdict checked by the acceptance test of
    :func:`~cdpr_sym.tension.problem.check_solution`; badly scaled limits are refused
    (:func:`~cdpr_sym.tension.problem.check_scale`).
``wrench-closure``
    The cables positively span the wrench space: rank W = 6 and some f with
    1 <= f_i <= CLOSURE_RATIO = 1e6 has W f = 0 (a tension ratio of at most 1e6,
    :func:`cdpr_sym.tension.structure.wrench_closure`, each verdict checked by its
    certificate); independent of the limits and of gravity.

The poses are evaluated in chunks, on all cores (a ``multiprocessing`` pool of
``os.cpu_count()`` processes) when there are enough of them.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from cdpr_sym.errors import InputError
from cdpr_sym.robot import RobotSpec
from cdpr_sym.tension.problem import OPTIMAL, check_scale, static_wrench, wrench_matrices
from cdpr_sym.tension.solver import TensionSolver
from cdpr_sym.tension.structure import wrench_closure

CRITERIA = ("wrench-feasible", "wrench-closure")

#: Poses per chunk in this process; with a pool, about four tasks per worker of at least this.
CHUNK = 2048
#: Below this many poses the default is to evaluate in this process.
MIN_POOL_POSES = 8192


@dataclasses.dataclass
class WorkspaceResult:
    """The workspace on a grid.

    Attributes
    ----------
    points : numpy.ndarray
        (N, 3) positions x, y, z (x varies slowest, z fastest).
    inside : numpy.ndarray
        (N,) bool: the pose satisfies the criterion.
    criterion : str
        The criterion.
    orientation : numpy.ndarray
        (3,) theta, phi, psi of every pose.
    seconds : float
        Wall time of the evaluation.
    """

    points: np.ndarray
    inside: np.ndarray
    criterion: str
    orientation: np.ndarray
    seconds: float

    @property
    def poses(self) -> int:
        return int(self.inside.size)

    @property
    def count(self) -> int:
        return int(np.sum(self.inside))

    @property
    def fraction(self) -> float:
        return self.count / self.poses if self.poses else 0.0


def grid_axis(bounds: tuple[float, float, int], name: str) -> np.ndarray:
    """numpy.linspace(MIN, MAX, N) with the checks of the command line."""
    lo, hi, n = bounds
    if int(n) != n or n < 1:
        raise InputError(f"--{name}: N must be an integer >= 1, got {n}")
    if hi < lo:
        raise InputError(f"--{name}: expected MIN <= MAX, got {lo:g} > {hi:g}")
    if n == 1 and hi != lo:
        raise InputError(f"--{name}: N = 1 needs MIN = MAX, got {lo:g} and {hi:g}")
    return np.linspace(lo, hi, int(n))


def grid_poses(x: np.ndarray, y: np.ndarray, z: np.ndarray, orientation: np.ndarray) -> np.ndarray:
    """All poses of the grid x * y * z at one orientation, shape (N, 6)."""
    gx, gy, gz = np.meshgrid(x, y, z, indexing="ij")
    poses = np.empty((gx.size, 6))
    poses[:, 0], poses[:, 1], poses[:, 2] = gx.ravel(), gy.ravel(), gz.ravel()
    poses[:, 3:6] = np.asarray(orientation, dtype=float)
    return poses


def evaluate(spec: RobotSpec, poses: np.ndarray, criterion: str) -> np.ndarray:
    """The criterion at each pose (N, 6), in this process; boolean array (N,).

    Every pose counted inside has passed an explicit check: wrench-feasible poses the
    acceptance test of :class:`~cdpr_sym.tension.solver.TensionSolver` (bounds, then
    |W f - w_c| <= RES_RTOL max(|w_c|, m g)), wrench-closure poses
    :func:`~cdpr_sym.tension.structure.closure_certificate`. A pose no solver could decide
    (not converged) counts as outside.
    """
    w_mat = wrench_matrices(spec, poses)
    if criterion == "wrench-closure":
        return wrench_closure(w_mat)
    if criterion != "wrench-feasible":
        raise InputError(f"unknown criterion {criterion!r} (expected {', '.join(CRITERIA)})")
    result = TensionSolver(spec).solve_matrices(w_mat, static_wrench(spec, poses))
    return result.status == OPTIMAL


def _task(args: tuple[RobotSpec, np.ndarray, str]) -> np.ndarray:
    return evaluate(*args)


def compute(
    spec: RobotSpec,
    x: np.ndarray,
    y: np.ndarray,
    z: np.ndarray,
    orientation: Any = (0.0, 0.0, 0.0),
    criterion: str = "wrench-feasible",
    *,
    processes: int | None = None,
    progress: Any = None,
) -> WorkspaceResult:
    """The workspace of ``spec`` on the grid x * y * z at one orientation.

    Parameters
    ----------
    spec : RobotSpec
        The robot.
    x, y, z : numpy.ndarray
        Grid coordinates [m].
    orientation : sequence of 3 floats
        theta, phi, psi [rad] of every pose.
    criterion : str
        ``wrench-feasible`` (default) or ``wrench-closure``.
    processes : int, optional
        Worker processes (default ``os.cpu_count()`` from :data:`MIN_POOL_POSES` poses on,
        else 1; 1 evaluates in this process).
    progress : callable, optional
        Called with the fraction done as chunks finish (e.g.
        :class:`cdpr_sym.cli.common.ProgressBar`).
    """
    if criterion not in CRITERIA:
        raise InputError(f"unknown criterion {criterion!r} (expected {', '.join(CRITERIA)})")
    if criterion == "wrench-feasible":
        check_scale(spec)
    orientation = np.asarray(orientation, dtype=float).ravel()
    start = time.perf_counter()
    poses = grid_poses(x, y, z, orientation)
    n = poses.shape[0]
    workers = processes if processes is not None else (os.cpu_count() or 1)
    if processes is None and n < MIN_POOL_POSES:
        workers = 1  # a pool costs tens of milliseconds: not worth it for small grids
    size = CHUNK if workers == 1 else int(np.clip(-(-n // (4 * workers)), CHUNK, 8 * CHUNK))
    chunks = [poses[i : i + size] for i in range(0, n, size)]
    workers = max(1, min(workers, len(chunks)))
    parts: list[np.ndarray] = []
    done = 0
    if workers == 1:
        for chunk in chunks:
            parts.append(evaluate(spec, chunk, criterion))
            done += chunk.shape[0]
            if progress is not None:
                progress(done / n)
    else:
        from cdpr_sym.pools import pool_context

        ctx = pool_context(preload=["cdpr_sym.tension.workspace"])
        with ctx.Pool(workers) as pool:
            for part in pool.imap(_task, [(spec, c, criterion) for c in chunks]):
                parts.append(part)
                done += part.size
                if progress is not None:
                    progress(done / n)
    inside = np.concatenate(parts) if parts else np.zeros(0, dtype=bool)
    return WorkspaceResult(
        poses[:, 0:3].copy(), inside, criterion, orientation, time.perf_counter() - start
    )


def write_csv(path: str | Path, result: WorkspaceResult) -> None:
    """Rows ``x,y,z,inside`` (inside 1 or 0) with a header."""
    path = Path(path)
    try:
        with path.open("w", encoding="utf-8") as handle:
            handle.write("x,y,z,inside\n")
            for (px, py, pz), ins in zip(result.points, result.inside, strict=True):
                handle.write(f"{float(px)!r},{float(py)!r},{float(pz)!r},{int(ins)}\n")
    except OSError as exc:
        raise InputError(f"{path}: cannot write the CSV: {exc.strerror}") from None


def plot_png(path: str | Path, result: WorkspaceResult, title: str = "") -> None:
    """A 3D scatter of the poses inside (and, faintly, those outside) to a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    pts = result.points
    inside = result.inside
    if np.any(~inside):
        out = pts[~inside]
        ax.scatter(out[:, 0], out[:, 1], out[:, 2], s=2, c="0.8", alpha=0.15, label="outside")
    if np.any(inside):
        ins = pts[inside]
        ax.scatter(*ins.T, s=4, c=ins[:, 2], cmap="viridis", label="inside")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    pct = 100 * result.fraction
    ax.set_title(title or f"{result.criterion}: {result.count}/{result.poses} poses ({pct:.1f} %)")
    ax.legend(loc="upper left")
    try:
        fig.savefig(path, dpi=110)
    except OSError as exc:
        raise InputError(f"{path}: cannot write the PNG: {exc.strerror}") from None
    finally:
        plt.close(fig)
