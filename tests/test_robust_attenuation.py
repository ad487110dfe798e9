"""rho_min against the bounded-real lemma, and the H-infinity bound (49) against simulation.

The reference H-infinity norm ``||Q^1/2 (sI - A_m)^-1 B_m||_inf`` is computed here by a
frequency sweep refined with scipy.optimize (no Hamiltonian, no SDP); by the bounded-real
lemma, rho_min^2 = 1 / (2/kappa + 1/||.||_inf^2).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize
from scipy.integrate import solve_ivp

from cdpr_sym.errors import InputError
from cdpr_sym.robust import (
    error_dynamics,
    hinf_bound,
    rho2_min_bisection,
    rho2_min_sdp,
    riccati_beta,
    solve_riccati,
)


def hinf_norm_sweep(A: np.ndarray, B: np.ndarray, Q: np.ndarray) -> float:
    """``max_w sigma_max(L^T (jw I - A)^-1 B)``, Q = L L^T: log sweep, then bounded refine."""
    L = np.linalg.cholesky(Q)

    def gain(w: float) -> float:
        G = np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B.astype(complex))
        return float(np.linalg.svd(L.T @ G, compute_uv=False)[0])

    ws = np.concatenate([[0.0], np.logspace(-4, 4, 4001)])
    g = np.array([gain(w) for w in ws])
    i = int(np.argmax(g))
    best = g[i]
    if 0 < i < len(ws) - 1:
        res = scipy.optimize.minimize_scalar(
            lambda lw: -gain(10.0**lw),
            bounds=(np.log10(ws[i - 1]) if i > 1 else -6.0, np.log10(ws[i + 1])),
            method="bounded",
            options={"xatol": 1e-12},
        )
        best = max(best, -res.fun)
    return best


CASES = [
    # k1, k2, Q: the paper (peak at w = 0), a resonant loop (peak at w > 0), a full Q
    (0.6, 1.6, np.eye(2)),
    (2.0, 0.3, np.eye(2)),
    (1.0, 0.5, np.array([[3.0, 1.2], [1.2, 0.8]])),
]


@pytest.mark.parametrize("k1, k2, Q", CASES)
@pytest.mark.parametrize("kappa", [0.1, 2.0])
def test_rho_min_against_bounded_real_lemma(k1, k2, Q, kappa):
    A, B = error_dynamics(k1, k2)
    g = hinf_norm_sweep(A, B, Q)
    ref = 1.0 / (2.0 / kappa + 1.0 / g**2)
    sdp = rho2_min_sdp(A, B, Q, kappa)
    bis = rho2_min_bisection(A, B, Q, kappa)
    assert sdp.rho2_min == pytest.approx(ref, rel=1e-6)
    assert bis.rho2_min == pytest.approx(ref, rel=1e-8)
    assert bis.hinf_norm == pytest.approx(g, rel=1e-6)
    assert sdp.rho_min == pytest.approx(np.sqrt(sdp.rho2_min), rel=1e-15)
    # the paper's condition 2 rho^2 >= kappa is sufficient, not necessary
    assert ref < kappa / 2


def test_paper_rho_min_closed_form():
    """Q = I, paper's gains: the gain peaks at w = 0 with value 1/k1, so
    rho_min^2 = 1/(2/kappa + k1^2) = 1/20.36."""
    A, B = error_dynamics(0.6, 1.6)
    assert hinf_norm_sweep(A, B, np.eye(2)) == pytest.approx(1 / 0.6, rel=1e-12)
    assert rho2_min_bisection(A, B, np.eye(2), 0.1).rho2_min == pytest.approx(1 / 20.36, rel=1e-9)


@pytest.mark.parametrize("k1, k2, Q", CASES)
def test_solvable_just_above_rho_min_and_not_below(k1, k2, Q):
    """Solvable between rho_min^2 and kappa/2 (violating 2 rho^2 >= kappa), unsolvable below."""
    kappa = 0.5
    A, B = error_dynamics(k1, k2)
    ref = 1.0 / (2.0 / kappa + 1.0 / hinf_norm_sweep(A, B, Q) ** 2)
    above = ref * (1 + 1e-4)
    assert 2 * above < kappa
    sol = solve_riccati(A, B, Q, riccati_beta(kappa, above))
    assert sol.solvable, sol.reason
    assert np.linalg.eigvalsh(sol.P).min() > 0
    assert not solve_riccati(A, B, Q, riccati_beta(kappa, ref * (1 - 1e-4))).solvable


def test_s_max_does_not_depend_on_kappa():
    A, B = error_dynamics(2.0, 0.3)
    s = [rho2_min_bisection(A, B, np.eye(2), k).s_max for k in (0.01, 1.0, 50.0)]
    assert s[0] == pytest.approx(s[1], rel=1e-8) and s[1] == pytest.approx(s[2], rel=1e-8)


def test_rho_min_not_posed_for_q_not_positive_definite():
    A, B = error_dynamics(0.6, 1.6)
    assert rho2_min_sdp(A, B, -np.eye(2), 0.1).rho2_min is None
    assert rho2_min_bisection(A, B, -np.eye(2), 0.1).rho2_min is None


def _simulate(k1, k2, Q, kappa, rho2, eta, e0, w0, phi, eps, T):
    """RNAC error loop of eqs (55), (56), (59) with a linear-in-parameters uncertainty
    f~ = w~^T phi(t) + eps(t): e' = A e - B (w~^T phi + eps + (1/kappa) B^T P e),
    w~' = eta (e^T P B) phi. Returns P and int e^T Q e, int eps^2 at T."""
    A, B = error_dynamics(k1, k2)
    P = solve_riccati(A, B, Q, riccati_beta(kappa, rho2)).P
    b = B[:, 0]
    p = len(w0)

    def f(t, y):
        e, w = y[:2], y[2 : 2 + p]
        ph, ep = phi(t), eps(t)
        r = float(e @ P @ b)
        de = A @ e - b * (w @ ph + ep + r / kappa)
        return np.concatenate([de, eta * r * ph, [e @ Q @ e, ep**2]])

    y0 = np.concatenate([e0, w0, [0.0, 0.0]])
    sol = solve_ivp(f, (0.0, T), y0, method="DOP853", rtol=1e-10, atol=1e-12)
    return P, sol.y[-2, -1], sol.y[-1, -1]


def test_hinf_bound_holds_in_simulation_paper_design():
    e0, w0, eta = np.array([0.5, -0.2]), np.array([1.0, -0.5]), 20.0
    P, energy, eps2 = _simulate(
        0.6,
        1.6,
        np.eye(2),
        0.1,
        0.1,
        eta,
        e0,
        w0,
        lambda t: np.array([1.0, np.sin(t)]),
        lambda t: 0.3 * np.sin(3 * t),
        60.0,
    )
    bound = hinf_bound(P, e0, 0.1, eps2, [w0], [eta])
    assert bound.initial_error_term == pytest.approx(e0 @ P @ e0, rel=1e-14)
    assert bound.parameter_term == pytest.approx(w0 @ w0 / eta, rel=1e-14)
    assert bound.approximation_term == pytest.approx(0.1 * eps2, rel=1e-14)
    assert energy <= bound.total
    assert energy > 0.5 * bound.total  # the bound is not vacuous here


def test_hinf_bound_needs_the_learning_rate_not_1_over_kappa():
    """kappa = 4 > eta = 0.5, e(0) = 0, eps = 0, constant regressor: the parameter error
    drains into int e^T Q e ~ |w~(0)|^2/eta = 8, above the paper's |w~(0)|^2/kappa = 1."""
    kappa, rho2, eta, w0 = 4.0, 1e3, 0.5, np.array([2.0])
    P, energy, eps2 = _simulate(
        0.6,
        1.6,
        np.eye(2),
        kappa,
        rho2,
        eta,
        np.zeros(2),
        w0,
        lambda t: np.array([1.0]),
        lambda t: 0.0,
        200.0,
    )
    corrected = hinf_bound(P, np.zeros(2), rho2, eps2, [w0], [eta]).total
    printed = float(w0 @ w0) / kappa
    assert energy <= corrected
    assert energy > 2 * printed


def test_hinf_bound_validation():
    P = np.eye(2)
    with pytest.raises(InputError):
        hinf_bound(P, [1.0], 0.1, 0.0)
    with pytest.raises(InputError):
        hinf_bound(P, [1.0, 0.0], 0.1, 0.0, [[1.0]], [])
    with pytest.raises(InputError):
        hinf_bound(P, [1.0, 0.0], 0.1, 0.0, [[1.0]], [0.0])
    with pytest.raises(InputError):
        hinf_bound(P, [1.0, 0.0], -0.1, 0.0)
