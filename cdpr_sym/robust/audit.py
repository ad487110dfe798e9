"""Audit a given P (from a paper, a colleague's code) against the Riccati-like equation (60).

For a candidate P the audit reports the residual ``R = P A + A^T P + Q - beta P B B^T P``, its
norm, P's symmetry and definiteness, and the weighting matrix that this P actually solves (60)
for,

    Q_implied = beta P B B^T P - P A - A^T P,

with its definiteness: a P > 0 is a valid design P for ``Q_implied`` whenever that matrix is
positive definite, even if it is not the Q that was claimed. The verdict ``satisfies`` needs
a symmetric, positive definite P and a residual within the relative tolerance.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cdpr_sym.robust.equation import (
    certified_hurwitz,
    definiteness,
    residual_scale,
    riccati_residual,
    weight_matrix,
)

__all__ = ["PAudit", "audit_P", "AUDIT_RTOL"]

#: Default relative residual tolerance of an audit (a P printed with 7 significant digits
#: passes; one rounded to 2 digits in general does not).
AUDIT_RTOL = 1e-6
#: Relative asymmetry ``|P - P^T|_max / |P|_max`` accepted as symmetric.
SYMMETRY_RTOL = 1e-12


@dataclass(frozen=True)
class PAudit:
    """Outcome of :func:`audit_P`.

    Attributes
    ----------
    P : ndarray
        The P audited, as given.
    residual : ndarray
        Left-hand side of (60) at P.
    residual_norm : float
        Frobenius norm of ``residual``.
    relative_residual : float
        ``residual_norm`` over the size of the terms of (60)
        (:func:`cdpr_sym.robust.equation.residual_scale`).
    symmetric : bool
    positive_definite : bool
        Of the symmetric part of P.
    P_eigenvalues : ndarray
        Eigenvalues of the symmetric part of P.
    implied_Q : ndarray
        ``beta P B B^T P - P A - A^T P``: the Q for which P solves (60) exactly.
    implied_Q_eigenvalues : ndarray
        Eigenvalues of the symmetric part of ``implied_Q``.
    implied_Q_positive_definite : bool
    stabilising : bool
        ``A - beta B B^T P`` is Hurwitz (P is then the stabilising solution for its Q).
    satisfies : bool
        Symmetric, positive definite and ``relative_residual <= rtol``.
    rtol : float
        The tolerance used.
    reasons : tuple of str
        Why ``satisfies`` is False (empty otherwise).
    """

    P: np.ndarray
    residual: np.ndarray
    residual_norm: float
    relative_residual: float
    symmetric: bool
    positive_definite: bool
    P_eigenvalues: np.ndarray
    implied_Q: np.ndarray
    implied_Q_eigenvalues: np.ndarray
    implied_Q_positive_definite: bool
    stabilising: bool
    satisfies: bool
    rtol: float
    reasons: tuple[str, ...]


def _scaled_audit(P, A, B, Q, beta):
    """The audit's numbers for a P so large that the terms of (60) overflow (P = 1e308 I).

    With ``s = max |P_ij|`` and ``P^ = P / s`` the terms of (60) divided by ``s^2`` are
    ``T1 = (P^ A + A^T P^) / s``, ``T2 = Q / s^2`` and ``T3 = beta P^ B B^T P^``, all finite:
    the relative residual ``|T1 + T2 - T3| / (|T1| + |T2| + |T3|)``, the definiteness of P and
    of the implied Q (``T3 - T1`` up to the factor s^2) and the stability of ``A - beta B B^T
    P`` (same signs as ``A / s - beta B B^T P^``) do not depend on that factor. The residual,
    its norm and the eigenvalues are reported multiplied back (inf where they overflow).
    """
    s = float(np.max(np.abs(P)))
    Ph = P / s
    T1 = (Ph @ A + A.T @ Ph) / s
    T2 = Q / s / s
    T3 = beta * ((Ph @ B) @ (B.T @ Ph))
    Rh = T1 + T2 - T3
    scale = max(
        float(np.linalg.norm(T1) + np.linalg.norm(T2) + np.linalg.norm(T3)),
        np.finfo(float).tiny,
    )
    rel = float(np.linalg.norm(Rh)) / scale
    pd, peig = definiteness(Ph)
    q_pd, qeig = definiteness(T3 - T1)
    K = beta * (B @ (B.T @ Ph))
    stabilising = certified_hurwitz(A / s - K, np.abs(A) / s + np.abs(K))[0]
    return (
        Rh * s * s,
        float(np.linalg.norm(Rh)) * s * s,
        rel,
        pd,
        peig * s,
        (T3 - T1) * s * s,
        q_pd,
        qeig * s * s,
        stabilising,
    )


def audit_P(
    P: Sequence[float] | np.ndarray,
    A: np.ndarray,
    B: np.ndarray,
    Q: np.ndarray,
    beta: float,
    *,
    rtol: float = AUDIT_RTOL,
) -> PAudit:
    """Check whether a given P solves eq (60) with P = P^T > 0.

    Parameters
    ----------
    P : 4 numbers ``p11 p12 p21 p22`` (row by row) or a 2 x 2 array
        The candidate; it is not symmetrised (an asymmetric P is reported as such).
    A, B : ndarray
        A_m and B_m of eq (54).
    Q : ndarray
        The weighting matrix P is claimed to solve (60) for.
    beta : float
        ``2/kappa - 1/rho^2``.
    rtol : float
        Relative residual tolerance.

    Returns
    -------
    PAudit

    Raises
    ------
    InputError
        If P does not have 4 finite entries.
    """
    P = weight_matrix(P, "P", symmetric=False)
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    Q = np.asarray(Q, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        R = riccati_residual(P, A, B, Q, beta)
        implied = -riccati_residual(P, A, B, np.zeros_like(Q), beta)
        rnorm = float(np.linalg.norm(R))
        rel = rnorm / residual_scale(P, A, B, Q, beta)
        direct = bool(np.all(np.isfinite(implied)) and np.isfinite(rnorm) and np.isfinite(rel))
        if direct:
            pd, peig = definiteness(P)
            q_pd, qeig = definiteness(implied)
            K = beta * (B @ (B.T @ P))
            stabilising = certified_hurwitz(A - K, np.abs(A) + np.abs(K))[0]
        else:
            R, rnorm, rel, pd, peig, implied, q_pd, qeig, stabilising = _scaled_audit(
                P, A, B, Q, beta
            )
    scale = float(np.max(np.abs(P)))
    symmetric = bool(np.max(np.abs(P - P.T)) <= SYMMETRY_RTOL * scale)
    reasons = []
    if not symmetric:
        reasons.append(f"P is not symmetric (p12 = {P[0, 1]:g}, p21 = {P[1, 0]:g})")
    if not pd:
        reasons.append(
            "P is not positive definite (eigenvalues " + ", ".join(f"{v:.6g}" for v in peig) + ")"
        )
    if not rel <= rtol:
        overflow = "" if np.isfinite(rnorm) else ", beyond the range of double precision"
        reasons.append(
            f"P does not solve (60): residual norm {rnorm:.6g}{overflow} "
            f"(relative {rel:.3g} > tolerance {rtol:g})"
        )
    return PAudit(
        P=P,
        residual=R,
        residual_norm=rnorm,
        relative_residual=rel,
        symmetric=symmetric,
        positive_definite=pd,
        P_eigenvalues=peig,
        implied_Q=implied,
        implied_Q_eigenvalues=qeig,
        implied_Q_positive_definite=q_pd,
        stabilising=stabilising,
        satisfies=not reasons,
        rtol=rtol,
        reasons=tuple(reasons),
    )
