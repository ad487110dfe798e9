"""Reference trajectories of the closed-loop experiments (the shapes of the paper's Figs 6-11).

- ``step-x`` ... ``step-psi``: a step of 0.05 m or 0.05 rad from the home pose at t = 0, the
  platform starting at rest at home (Figs 8-11);
- ``track-xy``: a smooth periodic path in x and y, x = a sin(w t), y = (a/2) sin(2 w t) (a
  figure eight, a = 0.1 m, period 10 s; Figs 6-7), the other coordinates held at home;
- a user trajectory from a CSV file (the ``tension --trajectory`` format), interpolated
  linearly between samples.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

STEP_SIZE = 0.05
STEP_COORDINATES = ["x", "y", "z", "theta", "phi", "psi"]
TRACK_AMPLITUDE = 0.1
TRACK_PERIOD = 10.0
SCENARIOS = [f"step-{c}" for c in STEP_COORDINATES] + ["track-xy"]

Reference = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Scenario:
    """A named reference q_m(t) with its derivatives, and a default duration [s]."""

    name: str
    reference: Reference
    duration: float


def make_scenario(name: str, home: np.ndarray) -> Scenario:
    """The built-in scenario ``name`` around the pose ``home``.

    Raises
    ------
    ValueError
        Unknown name (the message lists the scenarios).
    """
    home = np.asarray(home, dtype=float)
    zeros = np.zeros(6)
    if name.startswith("step-") and name[5:] in STEP_COORDINATES:
        target = home.copy()
        target[STEP_COORDINATES.index(name[5:])] += STEP_SIZE
        return Scenario(name, lambda t: (target, zeros, zeros), 20.0)
    if name == "track-xy":
        a, w = TRACK_AMPLITUDE, 2 * np.pi / TRACK_PERIOD

        def track(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            q, qd, qdd = home.copy(), np.zeros(6), np.zeros(6)
            s, c, s2, c2 = np.sin(w * t), np.cos(w * t), np.sin(2 * w * t), np.cos(2 * w * t)
            q[0] += a * s
            qd[0] = a * w * c
            qdd[0] = -a * w**2 * s
            q[1] += a / 2 * s2
            qd[1] = a * w * c2
            qdd[1] = -2 * a * w**2 * s2
            return q, qd, qdd

        return Scenario(name, track, 2 * TRACK_PERIOD)
    raise ValueError(f"unknown scenario {name!r} (expected one of: {', '.join(SCENARIOS)})")


def sampled_scenario(
    name: str, t: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray
) -> Scenario:
    """A reference from samples (t, q, q', q'') interpolated linearly; held after the end."""
    t = np.asarray(t, dtype=float)

    def reference(time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        time = time + t[0]
        k = int(np.clip(np.searchsorted(t, time, side="right") - 1, 0, len(t) - 1))
        if k >= len(t) - 1:
            return q[-1], np.zeros(6), np.zeros(6)
        a = (time - t[k]) / (t[k + 1] - t[k])
        return (
            (1 - a) * q[k] + a * q[k + 1],
            (1 - a) * qd[k] + a * qd[k + 1],
            (1 - a) * qdd[k] + a * qdd[k + 1],
        )

    return Scenario(name, reference, float(t[-1] - t[0]))
