"""Does the platform stay inside the anchors' frame? (a plant honesty check of every run)

The platform's box is the axis-aligned box of its attachment points b_i in the platform frame
(8 corners, some equal for a flat platform); at a pose q its corners are c + R corner. The
anchors' frame is the axis-aligned box of the anchors a_i in the base frame,
[min_i a_ij, max_i a_ij] per axis j, with one exception: a side on which the platform's box
already lies outside at the home pose is open (a suspended robot's platform hangs below all
anchors: its frame is open below). A run whose platform box leaves the frame ends with the
status ``left-frame`` at the first sample outside.
"""

from __future__ import annotations

import itertools

import numpy as np

from cdpr_sym.robot import RobotSpec
from cdpr_sym.tension.problem import rotations

__all__ = ["AXES", "FrameBox", "frame_box"]

AXES = ("x", "y", "z")


class FrameBox:
    """The anchors' frame of one robot and the platform's box (module docstring).

    Attributes
    ----------
    lo, hi : numpy.ndarray
        The frame's bounds per axis [m] (-inf / inf on open sides), shape (3,).
    corners : numpy.ndarray
        The platform box's corners in the platform frame, shape (8, 3).
    """

    def __init__(self, spec: RobotSpec) -> None:
        b = spec.attachments
        self.corners = np.array(list(itertools.product(*zip(b.min(0), b.max(0), strict=True))))
        self._mid = 0.5 * (b.min(0) + b.max(0))
        self._half = 0.5 * (b.max(0) - b.min(0))
        lo, hi = spec.anchors.min(0), spec.anchors.max(0)
        home = self.extent(spec.home[None])
        self.lo = np.where(home[0, 0] < lo, -np.inf, lo)
        self.hi = np.where(home[0, 1] > hi, np.inf, hi)
        radius = float(np.linalg.norm(self.corners, axis=1).max())
        self._sure = ((self.lo + radius).tolist(), (self.hi - radius).tolist())

    def extent(self, q: np.ndarray) -> np.ndarray:
        """Lowest and highest corner per axis at poses q (N, 6+): shape (N, 2, 3), as
        c + R m -+ |R| h with m and h the box's centre and half sizes (exact for a box)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        rot = rotations(q[:, 3:6])
        centre = q[:, 0:3] + rot @ self._mid
        half = np.abs(rot) @ self._half
        return np.stack([centre - half, centre + half], axis=1)

    def inside(self, q: np.ndarray) -> bool:
        """Whether the box at the one pose q (6+,) is inside the frame (NaN: inside).

        A point c farther than the box's circumscribed radius from every side is inside at
        any orientation; only nearer ones are checked corner by corner."""
        if all(lo <= float(c) <= hi for c, lo, hi in zip(q[:3], *self._sure, strict=True)):
            return True
        lo, hi = self.extent(q[None, :6])[0]
        return not (np.any(lo < self.lo) or np.any(hi > self.hi))

    def first_exit(self, q: np.ndarray) -> tuple[int, str] | None:
        """(index of the first pose whose box leaves the frame, what left), or None.

        A NaN pose counts as inside (divergence is reported by the loops)."""
        ext = self.extent(q)
        with np.errstate(invalid="ignore"):
            below = ext[:, 0, :] < self.lo
            above = ext[:, 1, :] > self.hi
        out = np.flatnonzero((below | above).any(axis=1))
        if out.size == 0:
            return None
        k = int(out[0])
        j = int(np.flatnonzero(below[k] | above[k])[0])
        if below[k, j]:
            what = f"{AXES[j]} = {ext[k, 0, j]:.6g} m < {self.lo[j]:.6g} m"
        else:
            what = f"{AXES[j]} = {ext[k, 1, j]:.6g} m > {self.hi[j]:.6g} m"
        return k, f"the platform's box left the anchors' frame: its corner at {what}"


def frame_box(spec: RobotSpec) -> FrameBox:
    """The :class:`FrameBox` of ``spec``."""
    return FrameBox(spec)
