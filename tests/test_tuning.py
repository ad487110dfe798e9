"""Tuning rules (cdpr_sym.control.tuning) against their derivations: the RNAC's own step
function linearised numerically, scipy's Riccati solver, and the pole polynomials."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from cdpr_sym.control.rnac import RNAC, RNACGains
from cdpr_sym.control.tuning import (
    PidGains,
    bandwidth_gains,
    phi0_norm2,
    rnac_equivalent_pid,
    rnac_gains_for_bandwidth,
)
from cdpr_sym.errors import InputError


def riccati_P(g: RNACGains) -> np.ndarray:
    """Eq (60) A^T P + P A + Q - beta P B B^T P = 0 by scipy (beta > 0: a standard CARE)."""
    a = np.array([[0.0, 1.0], [-g.k1, -g.k2]])
    b = np.array([[0.0], [1.0]])
    beta = 2 / g.kappa - 1 / g.rho2
    assert beta > 0
    return solve_continuous_are(a, b, g.Q, np.array([[1.0 / beta]]))


def linearised_rnac(g: RNACGains, P: np.ndarray) -> np.ndarray:
    """Eigenvalues of the RNAC loop on the double integrator e'' = -u (q_m'' = 0), states
    [e, e', w], linearised at 0 by central differences of the RNAC's own step function."""
    rnac = RNAC(P, g, loops=1)
    theta0 = rnac.theta.copy()
    nl = g.neurons
    theta0[:nl] = 0.0  # w = 0
    dt = 1e-3

    def rhs(z: np.ndarray) -> np.ndarray:
        e = z[:2].reshape(2, 1)
        theta = theta0.copy()
        theta[:nl] = z[2:]
        u, theta_next, _ = rnac.step_function(e, e, 0.0, theta, dt)
        w_rate = (np.array(theta_next).ravel()[:nl] - z[2:]) / dt
        return np.concatenate([[z[1], -float(u)], w_rate])

    n = 2 + nl
    jac = np.empty((n, n))
    for c in range(n):
        h = np.zeros(n)
        h[c] = 1e-6
        jac[:, c] = (rhs(h) - rhs(-h)) / 2e-6
    return np.linalg.eigvals(jac)


def test_paper_design_equivalent_pid_values() -> None:
    g = RNACGains()
    P = riccati_P(g)
    np.testing.assert_allclose(P, [[1.26186954, 0.26186954], [0.26186954, 0.26186954]], atol=1e-8)
    assert phi0_norm2(g) == pytest.approx(1 + 2 * math.exp(-4) + 2 * math.exp(-16), rel=1e-14)
    pid = rnac_equivalent_pid(g, P)
    assert (pid.kp, pid.kd, pid.ki) == pytest.approx((8.64794, 4.21870, 5.42924), rel=1e-5)


@pytest.mark.parametrize("gains", [RNACGains(), RNACGains(k1=4.0, k2=3.0, eta1=5.0, kappa=0.15)])
def test_equivalent_pid_has_the_poles_of_the_linearised_rnac(gains: RNACGains) -> None:
    P = riccati_P(gains)
    eig = linearised_rnac(gains, P)
    moving = eig[np.abs(eig) > 1e-6]
    assert len(moving) == 3  # the other weight directions do not move (zero eigenvalues)
    expected = rnac_equivalent_pid(gains, P).poles()
    got = moving[np.lexsort((moving.imag, moving.real))]
    np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("omega", [2.0, 10.0, 30.0])
def test_equal_bandwidth_rules(omega: float) -> None:
    pd = bandwidth_gains(omega, integral=False)
    pid = bandwidth_gains(omega, integral=True)
    np.testing.assert_allclose(np.poly([-omega] * 2), [1, pd.kd, pd.kp], rtol=1e-12)
    np.testing.assert_allclose(np.poly([-omega] * 3), [1, pid.kd, pid.kp, pid.ki], rtol=1e-12)
    g = rnac_gains_for_bandwidth(omega)
    P = riccati_P(g)  # scipy, not the project's solver
    assert g.k1 + P[1, 0] / g.kappa == pytest.approx(pd.kp, rel=1e-8)
    assert g.k2 + P[1, 1] / g.kappa == pytest.approx(pd.kd, rel=1e-8)
    assert g.kappa == RNACGains().kappa and g.eta1 == RNACGains().eta1


def test_bad_bandwidth() -> None:
    with pytest.raises(InputError, match="omega"):
        bandwidth_gains(0.0, integral=True)
    assert PidGains(1.0, 2.0).poles() == pytest.approx([-1.0, -1.0], abs=1e-6)
