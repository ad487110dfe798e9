"""Boundaries by bisection: inside-intervals along grid lines, and the volume they enclose.

Along each line of a grid (parallel to z by default) the pose test is sampled at the grid
points; every change between two neighbouring samples is then located by bisection to within
``tol`` [m], so the interval ends are precise to ``tol`` and not quantised to the grid. What the
samples cannot see: an inside (or outside) piece of a line shorter than the sample spacing that
lies between two samples of the other kind.

Volume: the lines stand at the centres of the cells of an x-y grid of spacing (dx, dy); the
volume is the sum over lines of (total inside length) dx dy (the midpoint rule). Its error
estimate is the difference with the same rule on the grid of every other line (spacing 2 dx,
2 dy): the rule is first order where the boundary crosses cells, so the difference bounds the
finer result's error up to a factor of about 1 (a second-order region would give a smaller
error than estimated). Interval-end errors add at most 2 tol x (inside area).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np

from cdpr_sym.errors import InputError

__all__ = ["LineIntervals", "intervals_along_z", "bisect_segments"]

#: Bisection steps are capped at this many (2^-60 of the step is below double precision).
MAX_STEPS = 60


def bisect_segments(
    test: Callable[[np.ndarray], np.ndarray],
    start: np.ndarray,
    end: np.ndarray,
    orientation: np.ndarray,
    tol: float,
) -> np.ndarray:
    """Positions of the change on segments start -> end (K, 3) whose start is inside and end
    outside (or the reverse: only a change matters), each to within ``tol`` [m]."""
    a = np.array(start, dtype=float)
    b = np.array(end, dtype=float)
    if not len(a):
        return a
    inside_a = test(_poses(a, orientation))
    steps = 0
    while steps < MAX_STEPS and np.max(np.linalg.norm(b - a, axis=1)) > 2 * tol:
        mid = 0.5 * (a + b)
        inside_m = test(_poses(mid, orientation))
        same = inside_m == inside_a
        a = np.where(same[:, None], mid, a)
        b = np.where(same[:, None], b, mid)
        steps += 1
    return 0.5 * (a + b)


def _poses(points: np.ndarray, orientation: np.ndarray) -> np.ndarray:
    poses = np.empty((len(points), 6))
    poses[:, 0:3] = points
    poses[:, 3:6] = orientation
    return poses


@dataclasses.dataclass(frozen=True)
class LineIntervals:
    """Inside-intervals along z-lines at the cell centres of an x-y grid.

    Attributes
    ----------
    x, y : numpy.ndarray
        Line positions (cell centres) [m].
    dx, dy : float
        Cell sizes [m].
    intervals : list of list of numpy.ndarray
        ``intervals[i][j]`` is an (n, 2) array of [z_start, z_end] inside-intervals of the
        line at (x[i], y[j]).
    tol : float
        Accuracy of the interval ends [m].
    coarse_volume : float or None
        The midpoint-rule volume on the grid of half as many cells along x and y (its own
        lines, at its cell centres), for the error estimate; None for a single line.
    """

    x: np.ndarray
    y: np.ndarray
    dx: float
    dy: float
    intervals: list[list[np.ndarray]]
    tol: float
    coarse_volume: float | None = None

    def lengths(self) -> np.ndarray:
        """(nx, ny) inside length of each line [m]."""
        return np.array(
            [[float(np.sum(iv[:, 1] - iv[:, 0])) for iv in row] for row in self.intervals]
        )

    def volume(self) -> tuple[float, float]:
        """(volume [m^3], error estimate [m^3]) by the midpoint rule (module docstring)."""
        fine = float(self.lengths().sum() * self.dx * self.dy)
        area = float(np.count_nonzero(self.lengths()) * self.dx * self.dy)
        if self.coarse_volume is None:
            return fine, math.inf
        return fine, abs(fine - self.coarse_volume) + 2 * self.tol * area


def intervals_along_z(
    test: Callable[[np.ndarray], np.ndarray],
    x_range: tuple[float, float, int],
    y_range: tuple[float, float, int],
    z_range: tuple[float, float, int],
    orientation: Sequence[float] = (0.0, 0.0, 0.0),
    tol: float = 1e-6,
    progress: Callable[[float], None] | None = None,
) -> LineIntervals:
    """Inside-intervals of the pose test along z at one orientation.

    Parameters
    ----------
    test : callable
        Poses (N, 6) -> (N,) bool, e.g. a :class:`~cdpr_sym.workspace.criteria.PoseTest`.
    x_range, y_range : (float, float, int)
        (min, max, n): n cells across [min, max]; lines stand at the cell centres.
    z_range : (float, float, int)
        (min, max, n): n >= 2 samples along each line, then bisection.
    orientation : sequence of 3 floats
        theta, phi, psi of every pose.
    tol : float
        Accuracy of the interval ends [m] (default 1e-6).
    """
    (x0, x1, nx), (y0, y1, ny), (z0, z1, nz) = x_range, y_range, z_range
    for name, lo, hi, n, least in (
        ("x", x0, x1, nx, 1),
        ("y", y0, y1, ny, 1),
        ("z", z0, z1, nz, 2),
    ):
        if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
            raise InputError(f"{name}: expected finite MIN < MAX, got {lo:g} and {hi:g}")
        if int(n) != n or n < least:
            raise InputError(f"{name}: expected an integer number of points >= {least}")
    if not (math.isfinite(tol) and tol > 0):
        raise InputError(f"tol: expected a number > 0, got {tol!r}")
    nx, ny, nz = int(nx), int(ny), int(nz)
    rot = np.asarray(orientation, dtype=float)
    zs = np.linspace(z0, z1, nz)

    def lines(n_x: int, n_y: int, report: bool) -> tuple[np.ndarray, np.ndarray, list]:
        dx, dy = (x1 - x0) / n_x, (y1 - y0) / n_y
        xs = x0 + dx * (np.arange(n_x) + 0.5)
        ys = y0 + dy * (np.arange(n_y) + 0.5)
        rows = []
        for i, xv in enumerate(xs):
            rows.append(_row(test, xv, ys, zs, rot, tol))
            if report and progress is not None:
                progress((i + 1) / n_x)
        return xs, ys, rows

    xs, ys, rows = lines(nx, ny, True)
    coarse = None
    if nx >= 2 and ny >= 2:
        cx, cy = nx // 2, ny // 2
        _, _, crow = lines(cx, cy, False)
        total = sum(float(np.sum(iv[:, 1] - iv[:, 0])) for row in crow for iv in row)
        coarse = total * (x1 - x0) / cx * (y1 - y0) / cy
    return LineIntervals(xs, ys, (x1 - x0) / nx, (y1 - y0) / ny, rows, tol, coarse)


def _row(
    test: Callable[[np.ndarray], np.ndarray],
    xv: float,
    ys: np.ndarray,
    zs: np.ndarray,
    rot: np.ndarray,
    tol: float,
) -> list[np.ndarray]:
    """The inside-intervals of the z-lines at (xv, ys[j])."""
    ny, nz = len(ys), len(zs)
    gy, gz = np.meshgrid(ys, zs, indexing="ij")
    pts = np.column_stack([np.full(gy.size, xv), gy.ravel(), gz.ravel()])
    inside = np.asarray(test(_poses(pts, rot))).reshape(ny, nz)
    change = np.nonzero(inside[:, 1:] != inside[:, :-1])
    starts = np.column_stack([np.full(len(change[0]), xv), ys[change[0]], zs[change[1]]])
    ends = starts.copy()
    ends[:, 2] = zs[change[1] + 1]
    where = bisect_segments(test, starts, ends, rot, tol)[:, 2] if len(starts) else []
    row = []
    for j in range(ny):
        cuts = [float(z) for jj, z in zip(change[0], where, strict=True) if jj == j]
        edges = ([zs[0]] if inside[j, 0] else []) + cuts + ([zs[-1]] if inside[j, -1] else [])
        row.append(np.array(edges, dtype=float).reshape(-1, 2))
    return row
