"""The LMI form of eq (60) (cvxpy + Clarabel) against the Hamiltonian and scipy solutions."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from cdpr_sym.robust import error_dynamics, solve_lmi, solve_riccati

# Relative agreement LMI vs Riccati: the LMI's strictness margin (Q -> (1 + 1e-6) Q) moves
# its extremal point by about that much times the conditioning of the problem.
RTOL = 1e-4

CASES = [
    (0.6, 1.6, np.eye(2), 10.0, "X = P^-1"),
    (0.6, 1.6, np.array([[2, 0.3], [0.3, 0.5]]), 3.0, "X = P^-1"),
    (0.6, 1.6, np.eye(2), 0.0, "X = P^-1"),
    (2.0, 0.3, np.array([[1, -0.4], [-0.4, 2]]), 0.0, "X = P^-1"),
    (0.6, 1.6, np.eye(2), -0.2, "bounded-real"),
    (2.0, 0.3, np.eye(2), -0.02, "bounded-real"),
]


@pytest.mark.parametrize("k1, k2, Q, beta, form", CASES)
def test_lmi_extremal_P_is_the_riccati_P(k1, k2, Q, beta, form):
    A, B = error_dynamics(k1, k2)
    lmi = solve_lmi(A, B, Q, beta)
    assert lmi.feasible is True, lmi.status
    assert lmi.form == form and lmi.solver == "CLARABEL"
    ric = solve_riccati(A, B, Q, beta)
    assert ric.solvable
    rel = np.linalg.norm(lmi.P - ric.P) / np.linalg.norm(ric.P)
    assert rel < RTOL
    # an independent reference where scipy is valid (it is wrong for unsolvable beta < 0)
    if beta != 0:
        ref = scipy.linalg.solve_continuous_are(A, B, Q, np.array([[1.0 / beta]]))
    else:
        ref = scipy.linalg.solve_continuous_lyapunov(A.T, -Q)
    assert np.linalg.norm(lmi.P - ref) / np.linalg.norm(ref) < RTOL


@pytest.mark.parametrize("k1, k2, Q, beta, form", CASES)
def test_lmi_point_satisfies_the_strict_riccati_inequality(k1, k2, Q, beta, form):
    """Recompute Ric(P) = P A + A^T P + Q - beta P B B^T P at the LMI's P with numpy: it
    must be negative definite (the LMI is the strict inequality) and P > 0."""
    A, B = error_dynamics(k1, k2)
    lmi = solve_lmi(A, B, Q, beta)
    P = lmi.P
    ric = P @ A + A.T @ P + Q - beta * P @ B @ B.T @ P
    assert np.linalg.eigvalsh(ric).max() < 0
    assert np.linalg.eigvalsh(P).min() > 0
    assert lmi.max_ric_eigenvalue < 0


@pytest.mark.parametrize("beta", [-0.5, -10.0])
def test_lmi_infeasible_beyond_the_bounded_real_limit(beta):
    """Paper's A_m, Q = I: solvable only for beta > -k1^2 = -0.36."""
    A, B = error_dynamics(0.6, 1.6)
    lmi = solve_lmi(A, B, np.eye(2), beta)
    assert lmi.feasible is False
    assert lmi.P is None
    assert lmi.form == "bounded-real"
    assert not solve_riccati(A, B, np.eye(2), beta).solvable


@pytest.mark.parametrize(
    "k1, k2, Q, beta",
    [
        (0.6, 1.6, np.eye(2), 2e9),  # kappa = 1e-9
        (0.6, 1.6, 1e8 * np.eye(2), 10.0),
        (0.6, 1.6, 1e-8 * np.eye(2), 10.0),
        (1e6, 1e3, np.eye(2), 10.0),
    ],
)
def test_badly_scaled_designs_stay_feasible(k1, k2, Q, beta):
    """The scale-free margin and the invariant rescaling keep extreme designs feasible."""
    A, B = error_dynamics(k1, k2)
    lmi = solve_lmi(A, B, Q, beta)
    ric = solve_riccati(A, B, Q, beta)
    assert ric.solvable and lmi.feasible is True, lmi.status
    assert np.linalg.norm(lmi.P - ric.P) / np.linalg.norm(ric.P) < 1e-3
    ref = scipy.linalg.solve_continuous_are(A, B, Q, np.array([[1.0 / beta]]))
    assert np.linalg.norm(ric.P - ref) / np.linalg.norm(ref) < 1e-8


def test_lmi_not_posed_for_q_not_positive_definite():
    A, B = error_dynamics(0.6, 1.6)
    lmi = solve_lmi(A, B, -np.eye(2), 10.0)
    assert lmi.feasible is None
    assert "not positive definite" in lmi.status
