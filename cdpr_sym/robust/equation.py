"""The data of the RNAC's H-infinity condition: error dynamics (54) and Riccati-like equation (60).

Per controlled coordinate the tracking error e = [phi_m - phi, phi_m' - phi'] (eq 44) obeys
e' = A_m e - B_m (f~ + u_R) with (eq 54)

    A_m = [[0, 1], [-k1, -k2]],    B_m = [0, 1]^T,

and the robust term u_R = (1/kappa) B_m^T P e (eq 59) uses the P = P^T > 0 solving (eq 60)

    P A_m + A_m^T P + Q - (2/kappa) P B_m B_m^T P + (1/rho^2) P B_m B_m^T P = 0,

that is ``P A + A^T P + Q - beta P B B^T P = 0`` with ``beta = 2/kappa - 1/rho^2``.

This module holds the validated inputs and the residual of (60); the solvers are in
:mod:`cdpr_sym.robust.riccati` (Hamiltonian) and :mod:`cdpr_sym.robust.lmi` (SDP).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from cdpr_sym.errors import InputError

__all__ = [
    "error_dynamics",
    "riccati_beta",
    "weight_matrix",
    "require_symmetric",
    "riccati_residual",
    "residual_scale",
    "is_hurwitz",
    "definiteness",
    "riccati_scaling",
    "PD_RTOL",
]

#: Relative tolerance of every positive-definiteness test: the smallest eigenvalue must exceed
#: ``PD_RTOL`` times the largest eigenvalue magnitude (and be > 0).
PD_RTOL = 1e-12


def _finite(name: str, value: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{name} must be finite, got {value!r}")
    return x


def _positive(name: str, value: float) -> float:
    x = _finite(name, value)
    if x <= 0:
        raise InputError(f"{name} must be > 0, got {value!r}")
    return x


def error_dynamics(k1: float, k2: float) -> tuple[np.ndarray, np.ndarray]:
    """The tracking-error model ``(A_m, B_m)`` of eq (54).

    Parameters
    ----------
    k1, k2 : float
        Gains of the computed-torque part u_CP (eq 52); any finite values (a non-Hurwitz
        ``A_m`` is a valid question whose answer is "the design does not hold").

    Returns
    -------
    A_m : ndarray, shape (2, 2)
        ``[[0, 1], [-k1, -k2]]``.
    B_m : ndarray, shape (2, 1)
        ``[[0], [1]]``.

    Raises
    ------
    InputError
        If k1 or k2 is not a finite number.
    """
    k1 = _finite("k1", k1)
    k2 = _finite("k2", k2)
    return np.array([[0.0, 1.0], [-k1, -k2]]), np.array([[0.0], [1.0]])


def riccati_beta(kappa: float, rho2: float) -> float:
    """The coefficient ``beta = 2/kappa - 1/rho^2`` of the quadratic term of eq (60).

    Exactly zero on the paper's boundary ``2 rho^2 = kappa``.

    Parameters
    ----------
    kappa : float
        The weight of u_R = (1/kappa) B_m^T P e (eq 59), > 0.
    rho2 : float
        The squared attenuation level rho^2 of eqs (49)-(50), > 0.

    Returns
    -------
    float
        beta; ``beta >= 0`` is the paper's condition ``2 rho^2 >= kappa``.

    Raises
    ------
    InputError
        If kappa or rho2 is not a finite number > 0.
    """
    kappa = _positive("kappa", kappa)
    rho2 = _positive("rho2", rho2)
    if 2.0 * rho2 == kappa:
        return 0.0
    return 2.0 / kappa - 1.0 / rho2


def weight_matrix(
    Q: Sequence[float] | np.ndarray | None, name: str = "Q", *, symmetric: bool = True
) -> np.ndarray:
    """Validate the weighting matrix Q of eqs (49) and (60).

    Parameters
    ----------
    Q : None, 4 numbers ``q11 q12 q21 q22`` (row by row) or a 2 x 2 array
        ``None`` gives the identity.
    name : str
        The name used in error messages.
    symmetric : bool
        Require symmetry (to 1e-12 relative, see :func:`require_symmetric`): eq (60) has a
        symmetric solution P only for a symmetric Q. ``False`` is for a matrix under audit.

    Returns
    -------
    ndarray, shape (2, 2)
        The matrix as floats (symmetrised when ``symmetric``). Definiteness is *not*
        required here: a Q that is not positive definite is a valid design that does not
        hold (see :func:`definiteness`).

    Raises
    ------
    InputError
        If Q does not have 4 finite entries, or is not symmetric when ``symmetric``.
    """
    if Q is None:
        return np.eye(2)
    try:
        arr = np.asarray(Q, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be numbers, got {Q!r}") from None
    if arr.size != 4 or arr.ndim not in (1, 2) or (arr.ndim == 2 and arr.shape != (2, 2)):
        raise InputError(
            f"{name} must be a 2 x 2 matrix given as 4 numbers {name.lower()}11 "
            f"{name.lower()}12 {name.lower()}21 {name.lower()}22 (row by row), "
            f"got {arr.size} number(s)"
        )
    arr = arr.reshape(2, 2)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must have finite entries, got {arr.ravel().tolist()}")
    return require_symmetric(arr, name) if symmetric else arr


def require_symmetric(M: np.ndarray, name: str = "Q", rtol: float = 1e-12) -> np.ndarray:
    """Return ``M`` if it is symmetric to ``rtol`` (relative to its largest entry).

    Raises
    ------
    InputError
        If ``|M - M^T|_max > rtol * |M|_max``.
    """
    scale = float(np.max(np.abs(M))) if M.size else 0.0
    if float(np.max(np.abs(M - M.T))) > rtol * scale:
        raise InputError(
            f"{name} must be symmetric ({name} = {name}^T, a weighting matrix of eq 60), "
            f"got {name.lower()}12 = {M[0, 1]:g} and {name.lower()}21 = {M[1, 0]:g}"
        )
    return 0.5 * (M + M.T)


def riccati_residual(
    P: np.ndarray, A: np.ndarray, B: np.ndarray, Q: np.ndarray, beta: float
) -> np.ndarray:
    """The left-hand side of eq (60): ``P A + A^T P + Q - beta P B B^T P``.

    ``P`` is used as given (not symmetrised), so that an audit sees exactly what it was given.
    """
    P = np.asarray(P, dtype=float)
    PB = P @ B
    return P @ A + A.T @ P + Q - beta * (PB @ (B.T @ P))


def residual_scale(
    P: np.ndarray, A: np.ndarray, B: np.ndarray, Q: np.ndarray, beta: float
) -> float:
    """Size of the terms of eq (60), the reference for a relative residual.

    ``|P A + A^T P|_F + |Q|_F + |beta| |P B B^T P|_F`` (floored at the smallest normal
    double so that a relative residual is always defined).
    """
    P = np.asarray(P, dtype=float)
    PB = P @ B
    scale = (
        np.linalg.norm(P @ A + A.T @ P)
        + np.linalg.norm(Q)
        + abs(beta) * np.linalg.norm(PB @ (B.T @ P))
    )
    return max(float(scale), np.finfo(float).tiny)


def is_hurwitz(k1: float, k2: float) -> bool:
    """Whether ``A_m`` of eq (54) is Hurwitz.

    Its characteristic polynomial is ``s^2 + k2 s + k1`` (eq 46); by Routh-Hurwitz both roots
    have negative real parts if and only if ``k1 > 0`` and ``k2 > 0``.
    """
    return float(k1) > 0.0 and float(k2) > 0.0


def definiteness(M: np.ndarray, rtol: float = PD_RTOL) -> tuple[bool, np.ndarray]:
    """Positive definiteness of the symmetric part of ``M``.

    Parameters
    ----------
    M : ndarray, shape (n, n)
    rtol : float
        ``M`` is positive definite when its smallest eigenvalue is > 0 and
        > ``rtol`` times its largest eigenvalue magnitude.

    Returns
    -------
    positive_definite : bool
    eigenvalues : ndarray
        The eigenvalues of ``(M + M^T)/2``, ascending.
    """
    M = np.asarray(M, dtype=float)
    eig = np.linalg.eigvalsh(0.5 * (M + M.T))
    top = float(np.max(np.abs(eig))) if eig.size else 0.0
    return bool(eig[0] > 0.0 and eig[0] > rtol * top), eig


def riccati_scaling(A: np.ndarray, Q: np.ndarray, beta: float) -> float:
    """A scale c that leaves (60) invariant and balances its data: ``P = c P_c`` where
    ``P_c`` solves (60) for ``(Q / c, beta c)``.

    The product ``|Q| |beta|`` is invariant. When ``g = sqrt(|Q| |beta|) >= |A|`` both blocks
    are set to g (``c = sqrt(|Q| / |beta|)``); otherwise Q is brought to the size of A
    (``c = |Q| / |A|``), which keeps both blocks no larger than A without making either
    negligible beside it (spectral norms; c = 1 when Q = 0 or A = 0).
    """
    qn = float(np.linalg.norm(Q, 2))
    an = float(np.linalg.norm(A, 2))
    if qn == 0 or an == 0:
        return 1.0
    g = float(np.sqrt(qn * abs(beta)))
    if g >= an:
        return float(np.sqrt(qn / abs(beta)))
    return qn / an
