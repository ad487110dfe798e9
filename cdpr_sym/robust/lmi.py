"""The LMI form of the Riccati-like equation (60), solved with cvxpy and Clarabel.

A P = P^T > 0 with ``Ric(P) = P A + A^T P + Q - beta P B B^T P <= 0`` exists exactly when (60)
has a stabilising solution (strict inequality), and the extremal point of the inequality's
feasible set is that solution. Two convex forms, as in issue 6:

- ``beta >= 0``, with ``X = P^-1`` and a Schur complement (needs Q > 0)::

      [[A X + X A^T - beta B B^T, X], [X, -Q^-1]] <= -delta I,   X >= delta I;

  every feasible X satisfies ``X <= P_s^-1`` (P_s the stabilising solution), so maximising
  ``trace X`` returns ``P_s^-1`` up to the margin.
- ``beta < 0``, the bounded-real form::

      [[P A + A^T P + Q, P B], [B^T P, -1/|beta|]] <= -delta I,   P >= delta I;

  every feasible P satisfies ``P >= P_s``, so minimising ``trace P`` returns ``P_s``.

The margin ``delta`` makes the inequalities strict. The point the solver returns is checked
here (eigenvalues of the LMI matrix and of X or P recomputed with numpy) before it is reported
as feasible. cvxpy is imported on first use only: its import takes longer than everything else
in ``cdpr-sym hinf`` together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cdpr_sym.robust.equation import definiteness

__all__ = ["LmiResult", "solve_lmi", "DEFAULT_SOLVER", "DEFAULT_MARGIN"]

#: The cvxpy solver used for every SDP of this package.
DEFAULT_SOLVER = "CLARABEL"
#: Strictness margin, relative to the size of the LMI's constant blocks.
DEFAULT_MARGIN = 1e-7

_SOLVED = ("optimal", "optimal_inaccurate")
_INFEASIBLE = ("infeasible", "infeasible_inaccurate")


@dataclass(frozen=True)
class LmiResult:
    """Outcome of :func:`solve_lmi`.

    Attributes
    ----------
    feasible : bool or None
        The strict LMI is feasible (verified at the returned point), infeasible (the solver
        proved it), or ``None`` when not applicable (Q not positive definite in the X form) or
        when the solver failed or its answer did not verify.
    P : ndarray or None
        The extremal P found (see the module docstring), ``None`` unless feasible.
    solver : str
        The cvxpy solver name.
    form : str
        ``"X = P^-1"`` (beta >= 0) or ``"bounded-real"`` (beta < 0).
    status : str
        The solver's status, or why the SDP was not posed.
    margin : float
        The absolute margin delta used.
    max_lmi_eigenvalue : float or None
        Largest eigenvalue of the LMI matrix at the returned point, recomputed with numpy.
    """

    feasible: bool | None
    P: np.ndarray | None
    solver: str
    form: str
    status: str
    margin: float
    max_lmi_eigenvalue: float | None = None


def _sym(M):
    return 0.5 * (M + M.T)


def solve_lmi(
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    beta: float,
    *,
    margin: float = DEFAULT_MARGIN,
    solver: str = DEFAULT_SOLVER,
) -> LmiResult:
    """Feasibility of the LMI form of eq (60) and its extremal P.

    Parameters
    ----------
    A, B, Q : ndarray
        A_m, B_m of eq (54) and the symmetric weighting matrix Q.
    beta : float
        ``2/kappa - 1/rho^2``.
    margin : float
        Strictness margin relative to the LMI's constant blocks: ``delta = margin *
        max(1, |beta|, |Q^-1|_2)`` (X form) or ``margin * max(1, |Q|_2, 1/|beta|)``
        (bounded-real form).
    solver : str
        cvxpy solver name.

    Returns
    -------
    LmiResult
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n, -1)
    m = B.shape[1]
    Q = np.asarray(Q, dtype=float)
    form = "X = P^-1" if beta >= 0 else "bounded-real"
    q_pd, _ = definiteness(Q)
    if beta >= 0 and not q_pd:
        return LmiResult(None, None, solver, form, "not posed: Q is not positive definite", 0.0)

    import cvxpy as cp

    BBt = B @ B.T
    if beta >= 0:
        Qinv = np.linalg.inv(Q)
        delta = margin * max(1.0, beta, float(np.linalg.norm(Qinv, 2)))
        X = cp.Variable((n, n), symmetric=True)
        lmi = cp.bmat([[A @ X + X @ A.T - beta * BBt, X], [X, -Qinv]])
        cons = [_sym(lmi) << -delta * np.eye(2 * n), X >> delta * np.eye(n)]
        problem = cp.Problem(cp.Maximize(cp.trace(X)), cons)
    else:
        delta = margin * max(1.0, float(np.linalg.norm(Q, 2)), 1.0 / abs(beta))
        Pv = cp.Variable((n, n), symmetric=True)
        lmi = cp.bmat([[Pv @ A + A.T @ Pv + Q, Pv @ B], [B.T @ Pv, -np.eye(m) / abs(beta)]])
        cons = [_sym(lmi) << -delta * np.eye(n + m), Pv >> delta * np.eye(n)]
        problem = cp.Problem(cp.Minimize(cp.trace(Pv)), cons)
    try:
        problem.solve(solver=solver)
    except cp.error.SolverError as exc:
        return LmiResult(None, None, solver, form, f"solver error: {exc}", delta)
    status = str(problem.status)
    if status in _INFEASIBLE:
        return LmiResult(False, None, solver, form, status, delta)
    if status not in _SOLVED:
        return LmiResult(None, None, solver, form, status, delta)

    # Check the solver's point independently of it.
    if beta >= 0:
        Xv = _sym(np.asarray(X.value, dtype=float))
        x_pd, _ = definiteness(Xv)
        if not x_pd:
            return LmiResult(None, None, solver, form, f"{status}, but X is not PD", delta)
        M = np.block([[A @ Xv + Xv @ A.T - beta * BBt, Xv], [Xv, -Qinv]])
        P = _sym(np.linalg.inv(Xv))
    else:
        P = _sym(np.asarray(Pv.value, dtype=float))
        M = np.block([[P @ A + A.T @ P + Q, P @ B], [B.T @ P, -np.eye(m) / abs(beta)]])
    top = float(np.linalg.eigvalsh(_sym(M))[-1])
    p_pd, _ = definiteness(P)
    if not (top < 0 and p_pd):
        return LmiResult(
            None, None, solver, form, f"{status}, but the point does not verify", delta, top
        )
    return LmiResult(True, P, solver, form, status, delta, top)
