"""Solve the Riccati-like equation (60) through the stable invariant subspace of its Hamiltonian.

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

The off-diagonal blocks are balanced first (a similarity that leaves the eigenvalues
unchanged) and the subspace solution is polished by at most a few Newton (Kleinman) steps
when its residual is above rounding level, which keeps badly scaled designs (kappa = 1e-9,
Q = 1e8 I) accurate.

No answer is trusted unchecked: a candidate P is returned only after its residual, its symmetry,
its definiteness and the stability of ``A - beta B B^T P`` have been verified here (scipy's
``solve_continuous_are`` for instance returns a non-PSD "solution" without an error for some
unsolvable ``beta < 0`` cases).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from cdpr_sym.robust.equation import (
    definiteness,
    residual_scale,
    riccati_residual,
    riccati_scaling,
)

__all__ = ["RiccatiSolution", "hamiltonian", "solve_riccati", "RESIDUAL_RTOL", "AXIS_RTOL"]

#: A solution's residual must satisfy ``|R|_F <= RESIDUAL_RTOL * residual_scale``.
RESIDUAL_RTOL = 1e-9
#: Hamiltonian eigenvalues with ``|Re| <= AXIS_RTOL * |H|_F`` count as on the imaginary axis.
AXIS_RTOL = 1e-10
#: Largest acceptable asymmetry ``|U2 U1^-1 - (U2 U1^-1)^T|_F / |P|_F`` before symmetrising.
SYMMETRY_RTOL = 1e-3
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
        Why it is not solvable (empty when solvable).
    candidate : ndarray or None
        The rejected stable-subspace candidate, if one was formed (for diagnosis only).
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


def hamiltonian(A: np.ndarray, B: np.ndarray, Q: np.ndarray, beta: float) -> np.ndarray:
    """The Hamiltonian matrix ``[[A, -beta B B^T], [-Q, -A^T]]`` of eq (60)."""
    return np.block([[A, -beta * (B @ B.T)], [-Q, -A.T]])


def _unsolvable(H_eig: np.ndarray, beta: float, reason: str, candidate=None) -> RiccatiSolution:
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
    )


def _refine(P, A, B, Q, beta):
    """Newton (Kleinman) steps on (60) from a stabilising P: solve
    ``Acl^T D + D Acl = -Ric(P)``, ``Acl = A - beta B B^T P``; keep a step only if it lowers
    the residual. Returns P, its residual and relative residual."""
    R = riccati_residual(P, A, B, Q, beta)
    rel = float(np.linalg.norm(R)) / residual_scale(P, A, B, Q, beta)
    for _ in range(NEWTON_STEPS):
        if not rel > REFINE_RTOL:
            break
        Acl = A - beta * (B @ (B.T @ P))
        if not np.all(np.linalg.eigvals(Acl).real < 0):
            break
        D = scipy.linalg.solve_continuous_lyapunov(Acl.T, -R)
        Pn = P + 0.5 * (D + D.T)
        Rn = riccati_residual(Pn, A, B, Q, beta)
        reln = float(np.linalg.norm(Rn)) / residual_scale(Pn, A, B, Q, beta)
        if not reln < rel:
            break
        P, R, rel = Pn, Rn, reln
    return P, R, rel


def solve_riccati(
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    beta: float,
    *,
    rtol: float = RESIDUAL_RTOL,
) -> RiccatiSolution:
    """Stabilising solution of eq (60) by the Hamiltonian's stable invariant subspace.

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
        ``solvable`` is True only if the candidate P passed all of: ``|R|_F <= rtol *
        scale`` (eq 60's residual), near-symmetry before symmetrising, P > 0 (see
        :func:`cdpr_sym.robust.equation.definiteness`) and ``A - beta B B^T P`` Hurwitz.
        Otherwise ``reason`` says which check failed.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    Q = np.asarray(Q, dtype=float)
    n = A.shape[0]
    # Balance the blocks: the Hamiltonian of (Q / c, beta c) is similar to H (same
    # eigenvalues) and P = c P_c.
    c = riccati_scaling(A, Q, beta)
    H = hamiltonian(A, B, Q / c, beta * c)
    H_eig = np.linalg.eigvals(H)
    if not np.all(np.isfinite(H_eig)):
        return _unsolvable(H_eig, beta, "the Hamiltonian has non-finite entries")
    axis_tol = AXIS_RTOL * max(float(np.linalg.norm(H)), 1.0)
    on_axis = np.abs(H_eig.real) <= axis_tol
    if np.any(on_axis):
        w = np.abs(H_eig[on_axis].imag).max()
        return _unsolvable(
            H_eig,
            beta,
            "the Hamiltonian of (60) has eigenvalues on the imaginary axis "
            f"(at +-{w:.6g}j): no stabilising solution",
        )
    # Real Schur form ordered with the stable eigenvalues first.
    T, Z, sdim = scipy.linalg.schur(H, output="real", sort="lhp")
    if sdim != n:
        return _unsolvable(H_eig, beta, f"the Hamiltonian has {sdim} stable eigenvalues, not {n}")
    U1, U2 = Z[:n, :n], Z[n:, :n]
    if np.linalg.cond(U1) > 1e12:
        return _unsolvable(
            H_eig,
            beta,
            "the stable invariant subspace is not the graph of a matrix (U1 singular): "
            "no stabilising solution",
        )
    Praw = c * np.linalg.solve(U1.T, U2.T).T  # c U2 U1^-1
    Pnorm = max(float(np.linalg.norm(Praw)), np.finfo(float).tiny)
    asym = float(np.linalg.norm(Praw - Praw.T)) / Pnorm
    P = 0.5 * (Praw + Praw.T)
    P, R, rel = _refine(P, A, B, Q, beta)
    rnorm = float(np.linalg.norm(R))
    pd, peig = definiteness(P)
    cl_eig = np.linalg.eigvals(A - beta * (B @ (B.T @ P)))
    problems = []
    if asym > SYMMETRY_RTOL:
        problems.append(f"U2 U1^-1 is not symmetric (relative asymmetry {asym:.3g})")
    if not rel <= rtol:
        problems.append(f"relative residual {rel:.3g} > {rtol:g}")
    if not pd:
        problems.append(
            "P is not positive definite (eigenvalues " + ", ".join(f"{v:.6g}" for v in peig) + ")"
        )
    if not np.all(cl_eig.real < 0):
        problems.append("A - beta B B^T P is not Hurwitz")
    if problems:
        return _unsolvable(
            H_eig, beta, "the stable-subspace candidate fails: " + "; ".join(problems), P
        )
    return RiccatiSolution(
        solvable=True,
        P=P,
        residual=R,
        residual_norm=rnorm,
        relative_residual=rel,
        P_eigenvalues=peig,
        closed_loop_eigenvalues=cl_eig,
        hamiltonian_eigenvalues=H_eig,
        beta=beta,
    )
