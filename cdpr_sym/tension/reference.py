"""Reference tension solvers: cvxpy + Clarabel (DPP), and Clarabel called directly.

Both solve the QP of :mod:`cdpr_sym.tension.problem` (paper eqs 11-15) one pose at a time in
scaled units x = f / fscale (fscale = the largest tension limit), so that the interior-point
tolerances (1e-12 on gap and feasibility, 1e-10 on infeasibility) apply to numbers of
order one:

    min_x 1/2 |sqrt(d) * x - sqrt(d) * x0|^2   s.t.   W x = w / fscale,   lo <= x <= hi.

:class:`ReferenceSolver` builds the cvxpy problem once per robot with Parameters W, w, sqrt(d),
sqrt(d) x0 (so it is DPP: re-solving skips cvxpy's canonicalisation) and re-solves it per pose.
:func:`solve_clarabel` builds Clarabel's own matrices per pose, skipping cvxpy altogether.
"""

from __future__ import annotations

import warnings

import numpy as np

from cdpr_sym.tension.problem import (
    INFEASIBLE,
    NOT_CONVERGED,
    OPTIMAL,
    SINGULAR,
    rank_deficient,
)

#: Clarabel's tolerances for the reference solutions. At 1e-10 a weakly active limit (tiny
#: multiplier) could stay 1e-6 fmax away from its bound; 1e-12 brings it within 1e-7 fmax.
CLARABEL_SETTINGS = {
    "tol_gap_abs": 1e-12,
    "tol_gap_rel": 1e-12,
    "tol_feas": 1e-12,
    "tol_infeas_abs": 1e-10,
    "tol_infeas_rel": 1e-10,
    "max_iter": 200,
}


def _limits_scale(lo: np.ndarray, hi: np.ndarray) -> float:
    scale = float(np.max(np.abs(np.concatenate([lo, hi]))))
    return scale if scale > 0 else 1.0


class ReferenceSolver:
    """cvxpy + Clarabel, the QP built once with Parameters (DPP) and re-solved per pose.

    Parameters
    ----------
    lo, hi : numpy.ndarray
        Tension limits, shape (m,), finite.
    """

    def __init__(self, lo: np.ndarray, hi: np.ndarray) -> None:
        import cvxpy as cp

        self.cp = cp
        self.lo = np.asarray(lo, dtype=float)
        self.hi = np.asarray(hi, dtype=float)
        if not (np.all(np.isfinite(self.lo)) and np.all(np.isfinite(self.hi))):
            raise ValueError("the reference solver needs finite limits")
        m = self.lo.size
        self.scale = _limits_scale(self.lo, self.hi)
        self.x = cp.Variable(m)
        self.w_mat = cp.Parameter((6, m))
        self.wrench = cp.Parameter(6)
        self.sqrt_d = cp.Parameter(m, nonneg=True)
        self.target = cp.Parameter(m)
        residual = cp.multiply(self.sqrt_d, self.x) - self.target
        objective = cp.Minimize(0.5 * cp.sum_squares(residual))
        constraints = [
            self.w_mat @ self.x == self.wrench,
            self.x >= self.lo / self.scale,
            self.x <= self.hi / self.scale,
        ]
        self.problem = cp.Problem(objective, constraints)
        if not self.problem.is_dpp():  # pragma: no cover - a guard on the formulation
            raise RuntimeError("the reference QP is not DPP")

    def solve_one(
        self, w_mat: np.ndarray, wrench: np.ndarray, weights: np.ndarray, reference: np.ndarray
    ) -> tuple[int, np.ndarray]:
        """Status and tensions (NaN unless optimal) of one pose."""
        cp = self.cp
        if not np.all(np.isfinite(wrench)) or rank_deficient(w_mat[None])[0]:
            return SINGULAR, np.full(self.lo.size, np.nan)
        d = np.asarray(weights, dtype=float)
        d = d / d.mean()
        sd = np.sqrt(d)
        self.w_mat.value = np.asarray(w_mat, dtype=float)
        self.wrench.value = np.asarray(wrench, dtype=float) / self.scale
        self.sqrt_d.value = sd
        self.target.value = sd * np.asarray(reference, dtype=float) / self.scale
        try:
            with warnings.catch_warnings():
                # OPTIMAL_INACCURATE ("AlmostSolved") is accepted as optimal; the tests bound
                # its distance to the exact solution.
                warnings.simplefilter("ignore", UserWarning)
                # cvxpy evaluates the objective at a diverged iterate as well (overflow)
                warnings.simplefilter("ignore", RuntimeWarning)
                self.problem.solve(solver=cp.CLARABEL, warm_start=False, **CLARABEL_SETTINGS)
        except cp.error.SolverError:
            return NOT_CONVERGED, np.full(self.lo.size, np.nan)
        if self.problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            # checked by the caller (check_solution), which clips within BOUND_RTOL
            return OPTIMAL, np.asarray(self.x.value, dtype=float) * self.scale
        if self.problem.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
            # Clarabel's infeasibility certificate (the inaccurate one at its reduced
            # tolerances); the property tests confirm these verdicts by an LP
            return INFEASIBLE, np.full(self.lo.size, np.nan)
        # user_limit, solver errors, ...: Clarabel reached no verdict
        return lp_decide(w_mat, wrench, self.lo, self.hi), np.full(self.lo.size, np.nan)

    def solve_batch(
        self, w_mat: np.ndarray, wrench: np.ndarray, weights: np.ndarray, reference: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Status (N,) and tensions (N, m) for N poses, one solve each."""
        n, _, m = w_mat.shape
        d = np.broadcast_to(weights, (n, m))
        f0 = np.broadcast_to(reference, (n, m))
        status = np.empty(n, dtype=np.int8)
        f = np.empty((n, m))
        for i in range(n):
            status[i], f[i] = self.solve_one(w_mat[i], wrench[i], d[i], f0[i])
        return status, f


def solve_clarabel(
    w_mat: np.ndarray,
    wrench: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    weights: np.ndarray,
    reference: np.ndarray,
) -> tuple[int, np.ndarray]:
    """One pose with Clarabel called directly: min 1/2 x^T P x + q^T x, A x + s = b, s in K.

    P = diag(d), q = -d x0, A = [W; I; -I], b = [w; hi; -lo] (scaled by fscale), K = zero cone
    (6) x nonnegative cone (2m). Returns the status and the tensions (NaN unless optimal):
    Solved / AlmostSolved are optimal (checked by the caller), (Almost)PrimalInfeasible
    infeasible; anything else (iteration limit, numerical error, ...) is decided by an LP
    (:func:`lp_decide`): infeasible or NOT_CONVERGED.
    """
    import clarabel
    from scipy import sparse

    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    m = lo.size
    if not np.all(np.isfinite(wrench)) or rank_deficient(np.asarray(w_mat)[None])[0]:
        return SINGULAR, np.full(m, np.nan)
    scale = _limits_scale(lo, hi)
    d = np.asarray(weights, dtype=float)
    d = d / d.mean()
    x0 = np.asarray(reference, dtype=float) / scale
    p_mat = sparse.diags(d, format="csc")
    q_vec = -d * x0
    eye = sparse.identity(m, format="csc")
    a_mat = sparse.vstack([sparse.csc_matrix(w_mat), eye, -eye], format="csc")
    b_vec = np.concatenate([np.asarray(wrench, dtype=float) / scale, hi / scale, -lo / scale])
    cones = [clarabel.ZeroConeT(6), clarabel.NonnegativeConeT(2 * m)]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    for key, value in CLARABEL_SETTINGS.items():
        setattr(settings, key, value)
    solution = clarabel.DefaultSolver(p_mat, q_vec, a_mat, b_vec, cones, settings).solve()
    name = str(solution.status)
    if name in ("Solved", "AlmostSolved"):
        return OPTIMAL, np.asarray(solution.x) * scale
    if name in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
        return INFEASIBLE, np.full(m, np.nan)
    return lp_decide(w_mat, wrench, lo, hi), np.full(m, np.nan)


def lp_decide(w_mat: np.ndarray, wrench: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> int:
    """The status of a pose Clarabel left undecided (iteration limit, numerical error).

    Near the boundary of the feasible set Clarabel's homogeneous embedding can stall. An LP
    (scipy.optimize.linprog, HiGHS, in units of fscale) gives the margin
    t* = max t s.t. W f = w, lo + t <= f <= hi - t: INFEASIBLE when t* < -TOL fscale (no f
    within the fast solver's violation tolerance TOL = 1e-9 fscale of the limits), else
    NOT_CONVERGED (feasible within that tolerance, but no optimum was found).
    """
    from scipy.optimize import linprog

    from cdpr_sym.tension.fast import TOL

    scale = _limits_scale(lo, hi)
    m = lo.size
    eye = np.eye(m)
    res = linprog(
        np.r_[np.zeros(m), -1.0],
        A_ub=np.block([[-eye, np.ones((m, 1))], [eye, np.ones((m, 1))]]),
        b_ub=np.r_[-lo, hi] / scale,
        A_eq=np.hstack([np.asarray(w_mat, dtype=float), np.zeros((6, 1))]),
        b_eq=np.asarray(wrench, dtype=float) / scale,
        bounds=[(None, None)] * (m + 1),
        method="highs",
        # at HiGHS's default 1e-7 the margin can be 1e-7 too optimistic; 1e-10 makes it
        # exact to about 1e-10, below TOL
        options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10},
    )
    if res.status == 2 or (res.status == 0 and res.x[-1] < -TOL):
        return INFEASIBLE
    return NOT_CONVERGED
