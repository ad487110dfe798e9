"""Sensing (cdpr_sym.sim.sensing): the velocity estimator against its transfer function (gain,
phase, lag, noise) and the delay, measured on generated signals."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_sym.errors import InputError
from cdpr_sym.sim.sensing import Delay, FilteredDerivative, noise_gain


def run(tau: float, dt: float, q: np.ndarray) -> np.ndarray:
    est = FilteredDerivative(tau, dt, q[0])
    return np.array([est.update(x) for x in q[1:]])


@pytest.mark.parametrize("omega", [0.5, 5.0, 40.0])
def test_sinusoid_gain_and_phase_equal_the_transfer_function(omega: float) -> None:
    tau, dt = 0.02, 1e-3
    t = np.arange(0, 40, dt)
    v = run(tau, dt, np.sin(omega * t)[:, None])[:, 0]
    # steady state: fit v = a sin + b cos over the last 20 s
    k = t[1:] > 20
    basis = np.column_stack([np.sin(omega * t[1:][k]), np.cos(omega * t[1:][k])])
    a, b = np.linalg.lstsq(basis, v[k], rcond=None)[0]
    h = FilteredDerivative(tau, dt, np.zeros(1)).response(np.array([omega]))[0]
    # the response to sin(w t) is |H| sin(w t + arg H) = |H| cos(arg H) sin + |H| sin(arg H) cos
    assert a == pytest.approx(abs(h) * np.cos(np.angle(h)), abs=1e-6 * abs(h))
    assert b == pytest.approx(abs(h) * np.sin(np.angle(h)), abs=1e-6 * abs(h))
    assert np.hypot(a, b) == pytest.approx(abs(h), rel=1e-5)
    # and H tends to the continuous s / (tau s + 1) as dt -> 0
    cont = 1j * omega / (1j * omega * tau + 1)
    assert abs(h - cont) <= 0.05 * abs(cont)


def test_ramp_lag_and_white_noise_level() -> None:
    tau, dt = 0.05, 1e-3
    t = np.arange(0, 1, dt)
    v = run(tau, dt, (0.3 * t)[:, None])[:, 0]
    alpha = dt / (tau + dt)
    np.testing.assert_allclose(v, 0.3 * (1 - (1 - alpha) ** np.arange(1, t.size + 0)), rtol=1e-12)
    rng = np.random.default_rng(0)
    sigma = 1e-4
    noise = sigma * rng.normal(size=(200_000, 1))
    est = run(tau, dt, noise)[1000:, 0]
    # sample std within 1 % (200,000 correlated samples: about 20 time constants' worth each)
    assert est.std() == pytest.approx(sigma * noise_gain(tau, dt), rel=0.01)


def test_delay_and_bad_input() -> None:
    d = Delay(2, np.zeros(1))
    out = [float(d(np.array([k]))[0]) for k in range(1, 6)]
    assert out == [0.0, 0.0, 1.0, 2.0, 3.0]
    assert float(Delay(0, np.zeros(1))(np.array([7.0]))[0]) == 7.0
    with pytest.raises(InputError, match="delay"):
        Delay(-1, np.zeros(1))
    with pytest.raises(InputError, match="tau"):
        FilteredDerivative(-1.0, 1e-3, np.zeros(1))
