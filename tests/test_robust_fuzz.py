"""A grid of H-infinity designs, every answer checked independently (issue 11, item 4).

Before the fix, ``cdpr-sym hinf --k1 1e6 --k2 1.6`` said "no" (U2 U1^-1 not symmetric) for a
feasible design, and 2,753 of the 6,561 designs of the full grid below were such wrong "no"s
(none was a wrong "yes").

The grid: k1, k2 log-spaced over 1e-3..1e10, kappa over 1e-3..1e3 and rho^2 = kappa/2 x
factor, the factors giving beta = 2/kappa - 1/rho^2 < 0, = 0 (factor 1, exactly) and > 0;
Q = I. The default run is a sub-grid (a few seconds); ``CDPR_SYM_FUZZ=full`` runs all
9 x 9 x 9 x 9 = 6,561 designs.

The truth, written here from the problem and sharing no code with cdpr_sym.robust: A_m is
Hurwitz (k1, k2 > 0); for beta >= 0 a stabilising P > 0 exists (LQR / Lyapunov with Q > 0 and
(A_m, B_m) controllable); for beta < 0 it exists iff ``|beta| ||(sI - A_m)^-1 B_m||_inf^2 < 1``
(bounded-real lemma), with the H-infinity norm in closed form. Designs within 1e-6 (relative)
of that boundary are not judged.

Every "holds" is checked again here: the residual of (60) recomputed with numpy, entry by
entry, within 1e-9 of the size of its terms; P symmetric; P > 0 (p11 > 0, p22 > 0, p12^2 <
p11 p22 in correlation form); the closed loop Hurwitz by Routh (k1 + beta p12 > 0, k2 + beta
p22 > 0). Every "no" is confirmed by the truth and by scipy's solve_continuous_are (it fails,
or its P misses one of the same checks with the looser residual tolerance 1e-6) and, for
every third "no" (every tenth in the full run), by the LMI (cvxpy + Clarabel) not being
feasible.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
import scipy.linalg

from cdpr_sym.robust import check_design, error_dynamics, riccati_beta, solve_lmi, solve_riccati

FULL = os.environ.get("CDPR_SYM_FUZZ", "").strip().lower() == "full"
GAINS = np.logspace(-3, 10, 9) if FULL else np.array([1e-3, 1.0, 1e3, 1e6, 1e10])
KAPPAS = np.logspace(-3, 3, 9) if FULL else np.array([1e-2, 0.1, 10.0])
FACTORS = [1e-3, 0.1, 0.5, 0.9, 1.0, 1.1, 2.0, 10.0, 1e3] if FULL else [0.1, 0.9, 1.0, 1.1, 10.0]
#: Residual tolerances (componentwise, relative to the terms of 60).
HOLDS_RTOL = 1e-9
CONFIRM_RTOL = 1e-6
BOUNDARY_RTOL = 1e-6


def hinf_norm_sq(k1: float, k2: float) -> float:
    """``||(sI - A_m)^-1 B_m||_inf^2`` for Q = I: ``(1 + u) / ((k1 - u)^2 + k2^2 u)`` at
    u = w^2 is largest at u = 0 or at ``u = sqrt((1 + k1)^2 - k2^2) - 1`` when positive."""

    def gain(u: float) -> float:
        return (1.0 + u) / ((k1 - u) ** 2 + k2**2 * u)

    peak = [0.0]
    disc = (1.0 + k1) ** 2 - k2**2
    if disc > 1.0:
        peak.append(math.sqrt(disc) - 1.0)
    return max(gain(u) for u in peak)


def solvable_truth(k1: float, k2: float, beta: float) -> bool | None:
    """Whether (60) has a stabilising P > 0 (None: within BOUNDARY_RTOL of the boundary)."""
    if beta >= 0:
        return True
    v = hinf_norm_sq(k1, k2) * -beta
    if abs(v - 1.0) < BOUNDARY_RTOL:
        return None
    return v < 1.0


def check_p(P: np.ndarray, k1: float, k2: float, beta: float, rtol: float) -> list[str]:
    """This file's own checks of a claimed solution of (60) (Q = I); returns the failures."""
    A = np.array([[0.0, 1.0], [-k1, -k2]])
    B = np.array([[0.0], [1.0]])
    Q = np.eye(2)
    if not np.all(np.isfinite(P)):
        return ["non-finite"]
    bad = []
    R = P @ A + A.T @ P + Q - beta * (P @ B) @ (B.T @ P)
    aP, aA, aPB = np.abs(P), np.abs(A), np.abs(P @ B)
    S = aP @ aA + aA.T @ aP + np.abs(Q) + abs(beta) * aPB @ aPB.T
    if not np.all(np.abs(R) <= rtol * S):
        bad.append(f"residual {np.max(np.abs(R) / np.where(S > 0, S, 1)):.3g}")
    if not np.array_equal(P, P.T):
        bad.append("asymmetric")
    p11, p12, p22 = P[0, 0], 0.5 * (P[0, 1] + P[1, 0]), P[1, 1]
    if not (p11 > 0 and p22 > 0 and abs(p12 / math.sqrt(p11) / math.sqrt(p22)) < 1.0):
        bad.append("not positive definite")
    if not (k1 + beta * p12 > 0 and k2 + beta * p22 > 0):
        bad.append("closed loop not Hurwitz")
    return bad


def scipy_finds_solution(k1: float, k2: float, beta: float) -> bool:
    """scipy's CARE (R = 1/beta) returns a P that passes check_p at CONFIRM_RTOL."""
    if beta == 0:
        A, _ = error_dynamics(k1, k2)
        P = scipy.linalg.solve_continuous_lyapunov(A.T, -np.eye(2))
    else:
        A, B = error_dynamics(k1, k2)
        try:
            P = scipy.linalg.solve_continuous_are(A, B, np.eye(2), np.array([[1.0 / beta]]))
        except (ValueError, np.linalg.LinAlgError):
            return False
    return not check_p(0.5 * (P + P.T), k1, k2, beta, CONFIRM_RTOL)


def designs():
    for k1 in GAINS:
        for k2 in GAINS:
            for kappa in KAPPAS:
                for factor in FACTORS:
                    yield float(k1), float(k2), float(kappa), float(kappa / 2 * factor)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # scipy's own, in the references
def test_design_grid_every_answer_checked() -> None:
    counts = {"holds": 0, "no": 0, "boundary": 0, "wrong yes": 0, "wrong no": 0, "lmi": 0}
    failures = []
    for k1, k2, kappa, rho2 in designs():
        beta = riccati_beta(kappa, rho2)
        A, B = error_dynamics(k1, k2)
        sol = solve_riccati(A, B, np.eye(2), beta)
        design = check_design(k1, k2, kappa, rho2, lmi=False, rho_min=False)
        assert design.holds == sol.solvable  # A_m Hurwitz and Q = I > 0 on the whole grid
        truth = solvable_truth(k1, k2, beta)
        label = f"k1={k1:g} k2={k2:g} kappa={kappa:g} rho2={rho2:g} beta={beta:g}"
        if truth is None:
            counts["boundary"] += 1
            continue
        if sol.solvable:
            counts["holds"] += 1
            if not truth:
                counts["wrong yes"] += 1
                failures.append(f"wrong yes: {label}")
            bad = check_p(sol.P, k1, k2, beta, HOLDS_RTOL)
            if bad:
                failures.append(f"holds but {bad}: {label} ({sol.method})")
            continue
        counts["no"] += 1
        if truth:
            counts["wrong no"] += 1
            failures.append(f"wrong no: {label}: {sol.reason}")
            continue
        if scipy_finds_solution(k1, k2, beta):
            failures.append(f"no, but scipy finds a verified P: {label}")
        if counts["no"] % (10 if FULL else 3) == 1:
            counts["lmi"] += 1
            lmi = solve_lmi(A, B, np.eye(2), beta)
            if lmi.feasible:
                failures.append(f"no, but the LMI is feasible: {label}")
    print(counts)
    assert not failures, f"{len(failures)} failures, first: {failures[:5]}; counts {counts}"
    assert counts["wrong yes"] == counts["wrong no"] == 0
    # the grid really exercises both answers and the beta = 0 boundary
    assert counts["holds"] > 100 and counts["no"] > 20
