"""Audit of a given P: on P's that satisfy (60) and on P's that do not (the paper's eq 62)."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_sym.errors import InputError
from cdpr_sym.robust import audit_P, error_dynamics, riccati_beta

A, B = error_dynamics(0.6, 1.6)
BETA = riccati_beta(0.1, 0.1)  # 10, the paper's rho^2 = kappa = 0.1
P62 = [1.8, 0.8, 0.8, 0.8]

# The stabilising solution for Q = I, beta = 10, by hand from the entries of (60):
# 10 b^2 + 1.2 b - 1 = 0 -> b = (sqrt(259) - 3)/50; c = b; a = (47 + sqrt(259))/50.
B_EXACT = (np.sqrt(259.0) - 3.0) / 50.0
P_EXACT = np.array([[(47.0 + np.sqrt(259.0)) / 50.0, B_EXACT], [B_EXACT, B_EXACT]])


def test_audit_accepts_the_exact_solution():
    a = audit_P(P_EXACT, A, B, np.eye(2), BETA)
    assert a.satisfies and not a.reasons
    assert a.residual_norm < 1e-13
    assert a.symmetric and a.positive_definite and a.stabilising
    np.testing.assert_allclose(a.implied_Q, np.eye(2), atol=1e-13)
    assert a.implied_Q_positive_definite


def test_audit_accepts_a_non_stabilising_positive_definite_solution():
    """beta < 0: (60) can have several P > 0; here four, all satisfy it, one stabilises."""
    beta = -0.2
    # (1,1): 0.2 b^2 - 1.2 b + 1 = 0 -> b = 1 or 5; (2,2): 0.2 c^2 - 3.2 c + 2 b + 1 = 0
    sols = []
    for b in (1.0, 5.0):
        for c in np.roots([-beta, -3.2, 2 * b + 1]).real:
            a = 1.6 * b + 0.6 * c + beta * b * c
            P = np.array([[a, b], [b, c]])
            if np.linalg.eigvalsh(P).min() > 0:
                sols.append(P)
    assert len(sols) == 4
    audits = [audit_P(P, A, B, np.eye(2), beta) for P in sols]
    assert all(x.satisfies for x in audits)
    stab = [x.P for x in audits if x.stabilising]
    assert len(stab) == 1
    np.testing.assert_allclose(stab[0], [[2.0, 1.0], [1.0, 1.0]], atol=1e-12)


def test_audit_of_paper_P62_with_Q_identity():
    """By hand: P A + A^T P = [[-0.96, 0.04], [0.04, -0.96]], P B B^T P = 0.64 ones, so
    the residual with Q = I is [[-6.36] * 2] * 2 and the implied Q = [[7.36, 6.36], ...]."""
    a = audit_P(P62, A, B, np.eye(2), BETA)
    assert not a.satisfies
    np.testing.assert_allclose(a.residual, -6.36 * np.ones((2, 2)), atol=1e-12)
    assert a.residual_norm == pytest.approx(12.72, abs=1e-12)
    np.testing.assert_allclose(a.implied_Q, [[7.36, 6.36], [6.36, 7.36]], atol=1e-12)
    assert a.implied_Q_positive_definite
    np.testing.assert_allclose(a.implied_Q_eigenvalues, [1.0, 13.72], atol=1e-12)
    assert a.symmetric and a.positive_definite
    assert any("does not solve (60)" in r for r in a.reasons)


def test_audit_of_paper_P62_with_printed_Q61():
    a = audit_P(P62, A, B, -np.eye(2), BETA)
    assert not a.satisfies
    np.testing.assert_allclose(a.residual, [[-8.36, -6.36], [-6.36, -8.36]], atol=1e-12)


def test_P62_satisfies_60_for_the_Q_it_implies():
    a = audit_P(P62, A, B, np.array([[7.36, 6.36], [6.36, 7.36]]), BETA)
    assert a.satisfies
    assert a.residual_norm < 1e-12


def test_audit_rejects_asymmetric_and_indefinite_P():
    asym = audit_P([1.0, 0.5, 0.4, 1.0], A, B, np.eye(2), BETA)
    assert not asym.symmetric and not asym.satisfies
    neg = audit_P(-P_EXACT, A, B, np.eye(2), BETA)
    assert not neg.positive_definite and not neg.satisfies
    assert any("not positive definite" in r for r in neg.reasons)


def test_audit_tolerance_on_rounded_P():
    P4 = np.round(P_EXACT, 4)
    assert not audit_P(P4, A, B, np.eye(2), BETA).satisfies
    assert audit_P(P4, A, B, np.eye(2), BETA, rtol=1e-3).satisfies
    assert audit_P(np.round(P_EXACT, 12), A, B, np.eye(2), BETA).satisfies


def test_audit_input_errors():
    with pytest.raises(InputError, match="4 numbers"):
        audit_P([1.0, 0.0, 1.0], A, B, np.eye(2), BETA)
    with pytest.raises(InputError, match="finite"):
        audit_P([1.0, 0.0, 0.0, float("inf")], A, B, np.eye(2), BETA)
