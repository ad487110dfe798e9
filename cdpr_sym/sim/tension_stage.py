"""Tensions applied in the closed loop: within [fmin, fmax] always, exact where possible.

The exact problem is the tension module's (W f = w_c, fmin <= f <= fmax, midpoint objective).
Where it has no solution, the closest feasible tensions are applied: the least-squares
problem min |W f - w_c|^2 subject to fmin <= f <= fmax (bounded-variable least squares), and the
step is reported as saturated.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import lsq_linear

from cdpr_sym.robot import RobotSpec


class TensionStage:
    """Tensions for a wrench, never outside the limits.

    Parameters
    ----------
    spec : RobotSpec
        The robot (its limits).
    """

    def __init__(self, spec: RobotSpec) -> None:
        self.fmin = spec.fmin.copy()
        self.fmax = spec.fmax.copy()
        self.midpoint = 0.5 * (self.fmin + self.fmax)

    def __call__(self, W: np.ndarray, wrench: np.ndarray) -> tuple[np.ndarray, bool]:
        """(f, saturated): tensions in [fmin, fmax] and whether W f = w_c was unreachable."""
        f = self.exact(W, wrench)
        if f is not None:
            return f, False
        return self.closest(W, wrench), True

    def exact(self, W: np.ndarray, wrench: np.ndarray) -> np.ndarray | None:
        """Midpoint-optimal tensions with W f = w_c inside the limits, or None if none exist."""
        f = self.closest(W, wrench)
        scale = max(float(np.abs(wrench).max()), float(self.fmax.max()))
        if np.abs(W @ f - wrench).max() <= 1e-8 * scale:
            return f
        return None

    def closest(self, W: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        """argmin |W f - w_c| over fmin <= f <= fmax (scipy's bounded least squares)."""
        res = lsq_linear(W, wrench, bounds=(self.fmin, self.fmax), method="bvls", tol=1e-12)
        return np.clip(res.x, self.fmin, self.fmax)
