"""Run metrics (cdpr_sym.sim.metrics) on signals whose metrics are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdpr_sym.sim.metrics import METRICS, orientation_error, run_metrics


def test_orientation_error_is_the_rotation_angle() -> None:
    rng = np.random.default_rng(0)
    a = rng.uniform(-1.2, 1.2, (500, 3))
    b = rng.uniform(-1.2, 1.2, (500, 3))
    b[:5] = a[:5]  # zero error
    b[5] = a[5] + [1e-9, 0, 0]  # tiny error: no cancellation
    ra = Rotation.from_euler("ZYX", a[:, ::-1])  # R = Rz(psi) Ry(phi) Rx(theta)
    rb = Rotation.from_euler("ZYX", b[:, ::-1])
    expected = (ra.inv() * rb).magnitude()
    got = orientation_error(a, b)
    np.testing.assert_allclose(got, expected, atol=1e-12)
    assert got[5] == pytest.approx(1e-9, rel=1e-6)


def test_metrics_of_a_known_run() -> None:
    dt = 0.01
    t = np.arange(0, 2 + dt / 2, dt)
    q_ref = np.zeros((t.size, 6))
    q = np.zeros((t.size, 6))
    q[:, 0] = 0.3 * np.sin(np.pi * t)  # |e_c| = 0.3 |sin(pi t)|: RMS 0.3 / sqrt(2)
    q[:, 5] = 0.2  # a constant yaw error of 0.2 rad
    f = np.outer(np.arange(t.size - 1), np.array([1.0, -2.0]))  # rates 1/dt and -2/dt
    sat = np.zeros(t.size - 1, dtype=bool)
    sat[:50] = True
    m = run_metrics(t, q_ref, q, f, sat, dt)
    assert set(m) == set(METRICS)
    assert m["position_rms"] == pytest.approx(0.3 / math.sqrt(2), rel=1e-4)
    assert m["position_max"] == pytest.approx(0.3, rel=1e-9)
    assert m["orientation_rms"] == pytest.approx(0.2, rel=1e-12)
    assert m["orientation_max"] == pytest.approx(0.2, rel=1e-12)
    tail = t >= 1.8
    assert m["steady_state_error"] == pytest.approx(np.mean(0.3 * np.abs(np.sin(np.pi * t[tail]))))
    assert m["tension_rate_rms"] == pytest.approx(math.sqrt((1 + 4) / 2) / dt, rel=1e-12)
    assert m["saturated_fraction"] == pytest.approx(50 / 200)
