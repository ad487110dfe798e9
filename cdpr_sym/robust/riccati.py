"""Solve the Riccati-like equation (60): several methods, one verification.

Equation (60), ``P A + A^T P + Q - beta P B B^T P = 0`` with ``beta = 2/kappa - 1/rho^2``, has
the Hamiltonian matrix

    H = [[A, -beta B B^T], [-Q, -A^T]].

If H has no eigenvalue on the imaginary axis, its n-dimensional stable invariant subspace
``span [U1; U2]`` gives the stabilising solution ``P = U2 U1^-1`` (``A - beta B B^T P``
Hurwitz) whenever U1 is invertible. The same construction covers

- ``beta > 0``: the LQR-type equation (always solvable for the controllable pair of eq 54
  and Q > 0, and then P > 0);
- ``beta = 0``: the Lyapunov equation ``P A + A^T P + Q = 0`` (H is block triangular);
- ``beta < 0``: the bounded-real equation ``P A + A^T P + Q + |beta| P B B^T P = 0``, solvable
  with P > 0 iff ``||Q^1/2 (sI - A)^-1 B||_inf < 1/sqrt(|beta|)`` (bounded-real lemma).

A single factorisation is not trusted to decide: a badly scaled design (k1 = 1e6 or 1e10, or
a slow pole beside a fast one) can make the subspace inaccurate, its eigenvalue count wrong or
``U2 U1^-1`` visibly asymmetric although a solution exists. The candidates, in this order,

1. ``hamiltonian``: the stable subspace of H with its off-diagonal blocks balanced by a scale
   c (``Q / c``, ``beta c``, ``P = c P_c``) and, when its residual is above rounding level, a
   few Newton (Kleinman) steps;
2. ``companion``: for the error dynamics of (54) (``A = [[0, 1], [-k1, -k2]]``, ``B = [0,
   1]^T``), the stabilising root of each entry of (60) in closed form (:func:`_companion`);
3. ``balanced-hamiltonian``: the same subspace after a diagonal similarity that balances
   rows and columns of H (``scipy.linalg.matrix_balance``), then Newton steps in balanced
   coordinates;
4. ``scipy-care``: ``scipy.linalg.solve_continuous_are`` with ``R = 1/beta`` (beta != 0; for
   beta < 0 scipy's result can be a non-solution, which the checks reject);
5. ``lyapunov``: for ``beta = 0``, the Lyapunov equation in balanced state coordinates;

are each symmetrised and verified on the original data, and the first that passes every
check is the answer (the stabilising solution is unique, so which method found it does not
matter beyond rounding). The checks, with their tolerances:

- residual: :func:`~cdpr_sym.robust.equation.componentwise_residual` ``<= rtol`` (1e-9), the
  residual of (60) entry by entry relative to the size of its terms (invariant under a change
  of state units; ``relative_residual``, the normwise one, is reported too);
- P = P^T > 0: P is symmetric by construction, and positive definite in its correlation form
  (:func:`~cdpr_sym.robust.equation.scaled_definiteness`, relative 1e-12);
- stabilising: every eigenvalue of ``A - beta B B^T P`` has ``Re < -1e-10 |lambda|``
  (:func:`~cdpr_sym.robust.equation.certified_hurwitz`).

"Not solvable" means no method produced a P that passes: ``reason`` gives the first method's
failure (eigenvalues on the axis, ...), ``attempts`` every method's.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from cdpr_sym.robust.equation import (
    certified_hurwitz,
    componentwise_residual,
    definiteness,
    eigenvalues,
    residual_scale,
    riccati_residual,
    riccati_scaling,
    scaled_definiteness,
)

__all__ = [
    "RiccatiSolution",
    "hamiltonian",
    "solve_riccati",
    "verify_solution",
    "RESIDUAL_RTOL",
    "AXIS_RTOL",
]

#: A solution's residual must satisfy ``componentwise_residual <= RESIDUAL_RTOL``.
RESIDUAL_RTOL = 1e-9
#: Hamiltonian eigenvalues with ``|Re| <= AXIS_RTOL * |H|_F`` count as on the imaginary axis
#: (the first method stops there; the others are still tried).
AXIS_RTOL = 1e-10
#: Newton steps are taken while the relative residual exceeds this (at most NEWTON_STEPS).
REFINE_RTOL = 1e-13
NEWTON_STEPS = 4


@dataclass(frozen=True)
class RiccatiSolution:
    """Outcome of :func:`solve_riccati` for eq (60).

    Attributes
    ----------
    solvable : bool
        A stabilising P = P^T > 0 was found and passed every check.
    P : ndarray or None
        That P (symmetric), ``None`` when not solvable.
    residual : ndarray or None
        ``P A + A^T P + Q - beta P B B^T P`` at the returned P.
    residual_norm : float or None
        Frobenius norm of ``residual``.
    relative_residual : float or None
        ``residual_norm`` divided by the size of the terms of (60).
    P_eigenvalues : ndarray or None
        Eigenvalues of P, ascending.
    closed_loop_eigenvalues : ndarray or None
        Eigenvalues of ``A - beta B B^T P`` (all in the open left half plane when solvable).
    hamiltonian_eigenvalues : ndarray
        Eigenvalues of H.
    beta : float
        The coefficient of the quadratic term.
    reason : str
        Why it is not solvable (empty when solvable): the first method's failure.
    candidate : ndarray or None
        The rejected stable-subspace candidate, if one was formed (for diagnosis only).
    method : str
        The method whose P passed the checks (empty when not solvable).
    componentwise_residual : float or None
        :func:`~cdpr_sym.robust.equation.componentwise_residual` at the returned P.
    attempts : tuple of str
        ``"method: outcome"`` for every method tried, in order.
    """

    solvable: bool
    P: np.ndarray | None
    residual: np.ndarray | None
    residual_norm: float | None
    relative_residual: float | None
    P_eigenvalues: np.ndarray | None
    closed_loop_eigenvalues: np.ndarray | None
    hamiltonian_eigenvalues: np.ndarray
    beta: float
    reason: str = ""
    candidate: np.ndarray | None = None
    method: str = ""
    componentwise_residual: float | None = None
    attempts: tuple[str, ...] = ()


def hamiltonian(A: np.ndarray, B: np.ndarray, Q: np.ndarray, beta: float) -> np.ndarray:
    """The Hamiltonian matrix ``[[A, -beta B B^T], [-Q, -A^T]]`` of eq (60)."""
    return np.block([[A, -beta * (B @ B.T)], [-Q, -A.T]])


def _sym(M: np.ndarray) -> np.ndarray:
    return 0.5 * M + 0.5 * M.T


def _relative(P, A, B, Q, beta) -> tuple[np.ndarray, float]:
    R = riccati_residual(P, A, B, Q, beta)
    return R, float(np.linalg.norm(R)) / residual_scale(P, A, B, Q, beta)


def _refine(P, A, B, Q, beta):
    """Newton (Kleinman) steps on (60) from a stabilising P: solve
    ``Acl^T D + D Acl = -Ric(P)``, ``Acl = A - beta B B^T P``; keep a step only if it lowers
    the (normwise) relative residual. Returns P, its residual and relative residual."""
    R, rel = _relative(P, A, B, Q, beta)
    for _ in range(NEWTON_STEPS):
        if not rel > REFINE_RTOL:
            break
        Acl = A - beta * (B @ (B.T @ P))
        if not np.all(np.linalg.eigvals(Acl).real < 0):
            break
        D = scipy.linalg.solve_continuous_lyapunov(Acl.T, -R)
        Pn = P + 0.5 * (D + D.T)
        Rn, reln = _relative(Pn, A, B, Q, beta)
        if not reln < rel:
            break
        P, R, rel = Pn, Rn, reln
    return P, R, rel


def _balancing(M: np.ndarray) -> np.ndarray:
    """The diagonal of a power-of-2 similarity that balances ``M`` (``D^-1 M D``)."""
    _, (scale, _) = scipy.linalg.matrix_balance(M, permute=False, separate=True)
    scale = np.asarray(scale, dtype=float)
    if not (np.all(np.isfinite(scale)) and np.all(scale > 0)):
        return np.ones(M.shape[0])  # exponents out of range: leave M as it is
    return scale


def _lyapunov(M: np.ndarray, C: np.ndarray) -> np.ndarray:
    """X with ``M^T X + X M = C``, solved in the coordinates that balance M (``X = T^-1 X_t
    T^-1``, ``M_t = T^-1 M T``)."""
    t = _balancing(M)
    Mt = M * (1.0 / t)[:, None] * t[None, :]
    Xt = scipy.linalg.solve_continuous_lyapunov(Mt.T, C * t[:, None] * t[None, :])
    return Xt / t[:, None] / t[None, :]


def _newton_balanced(P, A, B, Q, beta):
    """Newton steps as :func:`_refine`, with each Lyapunov solve balanced and progress
    measured by the componentwise residual (both invariant under state units)."""
    err = componentwise_residual(P, A, B, Q, beta)
    for _ in range(2 * NEWTON_STEPS):
        if not err > REFINE_RTOL:
            break
        Acl = A - beta * (B @ (B.T @ P))
        try:
            D = _lyapunov(Acl, -riccati_residual(P, A, B, Q, beta))
        except (ValueError, np.linalg.LinAlgError, scipy.linalg.LinAlgError):
            break
        Pn = P + _sym(D)
        errn = componentwise_residual(Pn, A, B, Q, beta)
        if not errn < err:
            break
        P, err = Pn, errn
    return P


def verify_solution(P, A, B, Q, beta, rtol: float = RESIDUAL_RTOL) -> list[str]:
    """The checks a solution of (60) must pass (see the module docstring); returns the
    failures, empty when P is a verified stabilising solution P = P^T > 0."""
    if not np.all(np.isfinite(P)):
        return ["P has non-finite entries"]
    problems = []
    if not np.array_equal(P, P.T):
        problems.append("P is not symmetric")
    cw = componentwise_residual(P, A, B, Q, beta)
    if not cw <= rtol:
        problems.append(f"relative residual {cw:.3g} > {rtol:g} (entry by entry)")
    if not scaled_definiteness(P):
        _, peig = definiteness(P)
        problems.append(
            "P is not positive definite (eigenvalues " + ", ".join(f"{v:.6g}" for v in peig) + ")"
        )
    K = beta * (B @ (B.T @ P))
    stable, _ = certified_hurwitz(A - K, np.abs(A) + np.abs(K))
    if not stable:
        problems.append("A - beta B B^T P is not Hurwitz")
    return problems


def _primary(A, B, Q, beta, n):
    """Method 1: the c-balanced Hamiltonian's stable subspace. Returns (H_eig, P or None,
    reason, raw candidate)."""
    c = riccati_scaling(A, Q, beta)
    H = hamiltonian(A, B, Q / c, beta * c)
    H_eig = np.linalg.eigvals(H)
    if not np.all(np.isfinite(H_eig)):
        return H_eig, None, "the Hamiltonian has non-finite entries", None
    axis_tol = AXIS_RTOL * max(float(np.linalg.norm(H)), 1.0)
    on_axis = np.abs(H_eig.real) <= axis_tol
    if np.any(on_axis):
        w = np.abs(H_eig[on_axis].imag).max()
        return (
            H_eig,
            None,
            "the Hamiltonian of (60) has eigenvalues on the imaginary axis "
            f"(at +-{w:.6g}j): no stabilising solution",
            None,
        )
    T, Z, sdim = scipy.linalg.schur(H, output="real", sort="lhp")
    if sdim != n:
        return H_eig, None, f"the Hamiltonian has {sdim} stable eigenvalues, not {n}", None
    U1, U2 = Z[:n, :n], Z[n:, :n]
    if np.linalg.cond(U1) > 1e12:
        return (
            H_eig,
            None,
            "the stable invariant subspace is not the graph of a matrix (U1 singular): "
            "no stabilising solution",
            None,
        )
    Praw = c * np.linalg.solve(U1.T, U2.T).T  # c U2 U1^-1
    P, _, _ = _refine(_sym(Praw), A, B, Q, beta)
    return H_eig, P, "", P


def _root(k: float, x: float) -> float | None:
    """``sqrt(k^2 + x)`` without overflow (k = 1e300), or None unless ``k^2 + x > 0``."""
    m = max(abs(k), np.sqrt(abs(x)))
    if not (m > 0 and np.isfinite(m)):
        return None
    inside = (k / m) ** 2 + (x / m) / m
    return float(m * np.sqrt(inside)) if inside > 0 else None


def _companion(A, B, Q, beta):
    """Method 2: the closed form for the error dynamics of (54), ``A = [[0, 1], [-k1, -k2]]``,
    ``B = [0, 1]^T`` (any symmetric Q). With P = [[a, b], [b, c]] the entries of (60) read

    - (1,1) ``beta b^2 + 2 k1 b - q11 = 0``,
    - (2,2) ``beta c^2 + 2 k2 c - (2 b + q22) = 0``,
    - (1,2) ``a = k2 b + k1 c - q12 + beta b c``,

    and ``A - beta B B^T P = [[0, 1], [-(k1 + beta b), -(k2 + beta c)]]`` is Hurwitz iff
    ``k1 + beta b = sqrt(d1) > 0`` and ``k2 + beta c = sqrt(d2) > 0`` with ``d1 = k1^2 + beta
    q11``, ``d2 = k2^2 + beta (2 b + q22)``: the stabilising roots, written without
    cancellation, are ``b = q11 / (sqrt(d1) + k1)`` and ``c = (2 b + q22) / (sqrt(d2) + k2)``.
    """
    if (
        A.shape != (2, 2)
        or B.shape != (2, 1)
        or not (A[0, 0] == 0 and A[0, 1] == 1 and B[0, 0] == 0 and B[1, 0] == 1)
    ):
        return None, "not posed (A, B are not the companion form of (54))"
    k1, k2 = -A[1, 0], -A[1, 1]
    q11, q12, q22 = Q[0, 0], 0.5 * (Q[0, 1] + Q[1, 0]), Q[1, 1]
    root1 = _root(k1, beta * q11)
    if root1 is None:
        return None, "no stabilising root of the (1,1) entry (k1^2 + beta q11 <= 0)"
    r1 = root1 + k1
    if r1 == 0:
        return None, "no stabilising root of the (1,1) entry"
    b = q11 / r1
    root2 = _root(k2, beta * (2 * b + q22))
    if root2 is None:
        return None, "no stabilising root of the (2,2) entry (k2^2 + beta (2 b + q22) <= 0)"
    r2 = root2 + k2
    if r2 == 0:
        return None, "no stabilising root of the (2,2) entry"
    c = (2 * b + q22) / r2
    a = k2 * b + k1 * c - q12 + beta * b * c
    return np.array([[a, b], [b, c]]), ""


def _balanced_hamiltonian(A, B, Q, beta, n):
    """Method 2: the stable subspace of the row/column-balanced Hamiltonian."""
    c = riccati_scaling(A, Q, beta)
    H = hamiltonian(A, B, Q / c, beta * c)
    s = _balancing(H)
    Hb = H * (1.0 / s)[:, None] * s[None, :]
    _, Z, sdim = scipy.linalg.schur(Hb, output="real", sort="lhp")
    if sdim != n:
        return None, f"{sdim} stable eigenvalues, not {n}"
    U1 = s[:n, None] * Z[:n, :n]
    U2 = s[n:, None] * Z[n:, :n]
    if np.linalg.cond(U1) > 1e14:
        return None, "U1 singular"
    return c * np.linalg.solve(U1.T, U2.T).T, ""


def _scipy_care(A, B, Q, beta):
    """Method 3: scipy's CARE with R = 1/beta."""
    if beta == 0:
        return None, "not posed (beta = 0)"
    try:
        P = scipy.linalg.solve_continuous_are(A, B, Q, np.array([[1.0 / beta]]))
    except (ValueError, np.linalg.LinAlgError, scipy.linalg.LinAlgError) as exc:
        return None, f"failed ({exc})"
    return P, ""


def _lyapunov_method(A, Q, beta):
    """Method 4 (beta = 0): ``A^T P + P A = -Q`` in balanced coordinates."""
    if beta != 0:
        return None, "not posed (beta != 0)"
    try:
        return _lyapunov(A, -Q), ""
    except (ValueError, np.linalg.LinAlgError, scipy.linalg.LinAlgError) as exc:
        return None, f"failed ({exc})"


def _unsolvable(H_eig, beta, reason, candidate=None, attempts=()) -> RiccatiSolution:
    return RiccatiSolution(
        solvable=False,
        P=None,
        residual=None,
        residual_norm=None,
        relative_residual=None,
        P_eigenvalues=None,
        closed_loop_eigenvalues=None,
        hamiltonian_eigenvalues=H_eig,
        beta=beta,
        reason=reason,
        candidate=candidate,
        attempts=tuple(attempts),
    )


def solve_riccati(
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    beta: float,
    *,
    rtol: float = RESIDUAL_RTOL,
) -> RiccatiSolution:
    """Stabilising solution of eq (60), verified (see the module docstring for the methods).

    Parameters
    ----------
    A : ndarray, shape (n, n)
        A_m of eq (54) (any square matrix).
    B : ndarray, shape (n, m)
        B_m of eq (54).
    Q : ndarray, shape (n, n)
        Symmetric weighting matrix.
    beta : float
        ``2/kappa - 1/rho^2``, of any sign.
    rtol : float
        Relative residual tolerance of the acceptance check.

    Returns
    -------
    RiccatiSolution
        ``solvable`` is True only if a candidate P passed all of :func:`verify_solution`'s
        checks (residual of (60) within ``rtol``, P = P^T > 0, ``A - beta B B^T P``
        Hurwitz); ``method`` names the method that found it. Otherwise ``reason`` says why
        the first method failed and ``attempts`` what every method gave.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    Q = np.asarray(Q, dtype=float)
    beta = float(beta)
    n = A.shape[0]
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(Q)) and np.isfinite(beta)):
        nan = np.full(2 * n, np.nan)
        return _unsolvable(nan, beta, "the Hamiltonian has non-finite entries")
    with np.errstate(all="ignore"), warnings.catch_warnings():
        # scipy warns when it perturbs a near-singular Lyapunov problem: the checks judge it
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            H_eig, P1, reason, candidate = _primary(A, B, Q, beta, n)
        except (ValueError, np.linalg.LinAlgError, scipy.linalg.LinAlgError) as exc:
            H_eig, P1, candidate = np.full(2 * n, np.nan), None, None
            reason = f"the Hamiltonian solve failed ({exc})"
        attempts: list[str] = []
        tries = [("hamiltonian", lambda: (P1, reason))]
        tries.append(("companion", lambda: _companion(A, B, Q, beta)))
        tries.append(("balanced-hamiltonian", lambda: _balanced_hamiltonian(A, B, Q, beta, n)))
        tries.append(("scipy-care", lambda: _scipy_care(A, B, Q, beta)))
        tries.append(("lyapunov", lambda: _lyapunov_method(A, Q, beta)))
        for method, make in tries:
            try:
                P, why = make()
            except (ValueError, np.linalg.LinAlgError, scipy.linalg.LinAlgError) as exc:
                P, why = None, f"failed ({exc})"
            if P is None:
                attempts.append(f"{method}: {why}")
                continue
            P = _sym(np.asarray(P, dtype=float))
            if method not in ("hamiltonian", "companion") and np.all(np.isfinite(P)):
                P = _newton_balanced(P, A, B, Q, beta)
            problems = verify_solution(P, A, B, Q, beta, rtol)
            if problems:
                attempts.append(f"{method}: candidate fails: " + "; ".join(problems))
                if method == "hamiltonian":
                    reason = "the stable-subspace candidate fails: " + "; ".join(problems)
                continue
            attempts.append(f"{method}: verified")
            R, rel = _relative(P, A, B, Q, beta)
            _, peig = definiteness(P)
            return RiccatiSolution(
                solvable=True,
                P=P,
                residual=R,
                residual_norm=float(np.linalg.norm(R)),
                relative_residual=rel,
                P_eigenvalues=peig,
                closed_loop_eigenvalues=eigenvalues(A - beta * (B @ (B.T @ P))),
                hamiltonian_eigenvalues=H_eig,
                beta=beta,
                method=method,
                componentwise_residual=componentwise_residual(P, A, B, Q, beta),
                attempts=tuple(attempts),
            )
    return _unsolvable(H_eig, beta, reason, candidate, attempts)
