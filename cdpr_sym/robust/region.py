"""Map of the (kappa, rho^2) plane: where the Riccati-like equation (60) is solvable.

For fixed k1, k2 and Q, each grid point is classified by the verified Hamiltonian solve of
:mod:`cdpr_sym.robust.riccati`; the paper's line ``2 rho^2 = kappa`` and the exact boundary
``rho^2 = rho_min^2(kappa) = 1 / (2/kappa + s_max)`` (:mod:`cdpr_sym.robust.attenuation`) are
drawn over it. matplotlib is imported only when plotting.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdpr_sym.errors import InputError
from cdpr_sym.robust.attenuation import rho2_min_bisection
from cdpr_sym.robust.equation import error_dynamics, riccati_beta, weight_matrix
from cdpr_sym.robust.riccati import solve_riccati

__all__ = ["RegionMap", "solvability_map", "plot_region"]

#: Class codes of :attr:`RegionMap.classes`.
UNSOLVABLE, SOLVABLE_BETA_NEGATIVE, SOLVABLE_CONDITION = 0, 1, 2


@dataclass(frozen=True)
class RegionMap:
    """Solvability of (60) on a logarithmic (kappa, rho^2) grid.

    Attributes
    ----------
    kappa : ndarray, shape (nk,)
    rho2 : ndarray, shape (nr,)
    classes : ndarray of int, shape (nr, nk)
        0 unsolvable, 1 solvable with ``2 rho^2 < kappa`` (paper's condition violated),
        2 solvable with ``2 rho^2 >= kappa``.
    boundary_rho2 : ndarray, shape (nk,) or None
        ``rho_min^2`` at each kappa (None when Q is not positive definite).
    s_max : float or None
        ``sup (1/rho^2 - 2/kappa)``, independent of kappa.
    """

    kappa: np.ndarray
    rho2: np.ndarray
    classes: np.ndarray
    boundary_rho2: np.ndarray | None
    s_max: float | None


def solvability_map(
    k1: float,
    k2: float,
    Q=None,
    *,
    kappa_range: tuple[float, float] = (1e-2, 1e2),
    rho2_range: tuple[float, float] = (1e-3, 1e2),
    n: int = 121,
    progress: Callable[[float], None] | None = None,
) -> RegionMap:
    """Classify a log-spaced ``n x n`` grid of (kappa, rho^2) by solving (60) at each point.

    Parameters
    ----------
    k1, k2 : float
        Gains of eq (52).
    Q : None, 4 numbers or 2 x 2 array
        Weighting matrix (identity by default).
    kappa_range, rho2_range : (float, float)
        Positive plot limits.
    n : int
        Grid points per axis.
    progress : callable, optional
        Called with the fraction of the grid done (e.g. a progress bar).

    Returns
    -------
    RegionMap
    """
    A, B = error_dynamics(k1, k2)
    Qm = weight_matrix(Q)
    for lo, hi in (kappa_range, rho2_range):
        if not (0 < lo < hi and np.isfinite(hi)):
            raise InputError(f"plot ranges must satisfy 0 < low < high, got {(lo, hi)}")
    kappa = np.geomspace(*kappa_range, n)
    rho2 = np.geomspace(*rho2_range, n)
    classes = np.zeros((n, n), dtype=int)
    for j, kap in enumerate(kappa):
        for i, r2 in enumerate(rho2):
            if solve_riccati(A, B, Qm, riccati_beta(kap, r2)).solvable:
                classes[i, j] = SOLVABLE_CONDITION if 2 * r2 >= kap else SOLVABLE_BETA_NEGATIVE
        if progress is not None:
            progress((j + 1) / n)
    rmin = rho2_min_bisection(A, B, Qm, 1.0)
    if rmin.s_max is None:
        return RegionMap(kappa, rho2, classes, None, None)
    boundary = 1.0 / (2.0 / kappa + rmin.s_max)
    return RegionMap(kappa, rho2, classes, boundary, rmin.s_max)


def plot_region(
    path: str | Path,
    k1: float,
    k2: float,
    Q=None,
    *,
    point: tuple[float, float] | None = None,
    n: int = 121,
    progress: Callable[[float], None] | None = None,
) -> Path:
    """Draw :func:`solvability_map` with the line ``2 rho^2 = kappa`` and the exact boundary.

    Parameters
    ----------
    path : str or Path
        Output image (format from the suffix, e.g. ``.png``).
    k1, k2, Q
        As in :func:`solvability_map`.
    point : (kappa, rho2), optional
        A design to mark (the one being checked).
    n : int
        Grid points per axis.
    progress : callable, optional
        Passed to :func:`solvability_map`.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    InputError
        If the file cannot be written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    m = solvability_map(k1, k2, Q, n=n, progress=progress)
    Qm = weight_matrix(Q)
    fig = Figure(figsize=(7.5, 5.6), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    cmap = ListedColormap(["#f4c7c3", "#b6d7f2", "#c9e8c1"])
    ax.pcolormesh(m.kappa, m.rho2, m.classes, cmap=cmap, vmin=-0.5, vmax=2.5, shading="nearest")
    ax.plot(m.kappa, m.kappa / 2, "k--", lw=1.5, label=r"paper's condition $2\rho^2 = \kappa$")
    if m.boundary_rho2 is not None:
        ax.plot(
            m.kappa,
            m.boundary_rho2,
            color="#1f3f99",
            lw=2,
            label=r"exact boundary $\rho^2_{min} = 1/(2/\kappa + s^*)$"
            + f", $s^* = {m.s_max:.4g}$",
        )
    if point is not None:
        ax.plot(
            *point,
            marker="*",
            ms=14,
            color="#d62728",
            ls="none",
            label=rf"design checked: $\kappa$ = {point[0]:g}, $\rho^2$ = {point[1]:g}",
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(m.kappa[0], m.kappa[-1])
    ax.set_ylim(m.rho2[0], m.rho2[-1])
    ax.set_xlabel(r"$\kappa$ (weight of $u_R = \kappa^{-1} B_m^T P e$, eq 59)")
    ax.set_ylabel(r"$\rho^2$ (attenuation level squared, eq 49)")
    q = ", ".join("[" + ", ".join(f"{v:g}" for v in row) + "]" for row in Qm)
    ax.set_title(
        f"Solvability of the Riccati-like equation (60): k1 = {k1:g}, k2 = {k2:g}, Q = [{q}]",
        fontsize=10,
    )
    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Patch(color=cmap(2), label=r"solvable, $2\rho^2 \geq \kappa$"),
        Patch(color=cmap(1), label=r"solvable although $2\rho^2 < \kappa$"),
        Patch(color=cmap(0), label="no P > 0 solves (60)"),
    ]
    ax.legend(handles=handles, loc="upper left", fontsize=8, framealpha=0.9)
    fig.tight_layout()
    path = Path(path)
    try:
        fig.savefig(path)
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot write the plot {str(path)!r}: {exc}") from None
    return path
