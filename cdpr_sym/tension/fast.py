"""The fast tension solver: an exact dual active-set method, vectorised over a batch of poses.

The problem (paper eqs 11-15) for one pose is the strictly convex QP

    min_f 1/2 sum_i d_i (f_i - f0_i)^2   s.t.   W f = w,   lo_i <= f_i <= hi_i,

W of shape 6 x m with rank 6. It is solved by the dual active-set method of Goldfarb and Idnani
(Math. Programming 27, 1983), specialised to this structure:

* The six equalities are always active; an active inequality fixes one tension at a limit, so an
  active set A leaves the free cables F and the equality-constrained subproblem has the closed
  form  lambda = S_F^-1 (w - W_A f_A - W_F f0_F),  f_F = f0_F + D_F^-1 W_F^T lambda,  with the
  6 x 6 matrix S_F = W_F D_F^-1 W_F^T (the kernel form f = W^+ w + N z of eqs 14-15, written
  without forming N).
* Start: A empty, f = the equality-constrained minimum (the dual's unconstrained optimum).
* Repeat: pick the most violated limit p (violation > ``tol``; none: optimal). Its primal step
  direction is z = D_F^-1 (s_p e_p + W_F^T nu) with nu = -s_p S_F^-1 W_p / d_p (s_p = +1 for a
  lower, -1 for an upper limit), and the change of the active multipliers is
  r_j = s_j W_j^T nu. The step is t = min(t1, t2): t2 = -violation / (s_p z_p) makes p active,
  t1 = min_{r_j > 0} u_j / r_j drops the first active limit whose multiplier reaches zero.
* When z = 0 (1 - W_p^T S_F^-1 W_p / d_p <= 1e-10: p's limit is linearly dependent on the
  active ones) and no r_j > 0, the QP is infeasible, with a Farkas certificate: limit p and the
  active limits with r_j < 0 cannot hold together with W f = w. These are reported as the
  conflicting limits.

The active constraints stay linearly independent, so S_F is always invertible, and the method
ends after finitely many steps (the dual objective grows strictly at each one). At the end the
tensions are recomputed from the final active set by the closed form above (no drift from the
incremental updates). Every pose of the batch runs the same numpy operations on the subset of
poses still iterating.

Tolerances: a limit counts as violated when exceeded by more than ``tol`` * fscale
(fscale = the largest finite limit), so the verdict "feasible" means feasible within that
margin (default 1e-9 fscale); see :func:`solve_qp`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cdpr_sym.tension.problem import (
    INFEASIBLE,
    OPTIMAL,
    SINGULAR,
    check_solution,
    rank_deficient,
    row_scale,
)

#: Default tolerance on a limit violation, relative to the largest finite tension limit.
TOL = 1e-9
#: The tolerance of a second attempt on poses the first one left undecided (poses on the
#: boundary of the feasible set within rounding), far below the acceptance test's BOUND_RTOL.
RETRY_TOL = 1e-8
#: p is linearly dependent on the active limits when 1 - leverage_p <= DEPENDENT_TOL.
DEPENDENT_TOL = 1e-10


@dataclasses.dataclass
class QPSolution:
    """Result of :func:`solve_qp` for N problems.

    Attributes
    ----------
    f : numpy.ndarray
        (N, m) tensions; NaN unless optimal.
    status : numpy.ndarray
        (N,) :data:`OPTIMAL`, :data:`INFEASIBLE`, :data:`SINGULAR`, or -1 where the iteration
        limit was reached, the method broke down (a singular S_F, a dependent limit without
        a Farkas certificate) or the answer failed the acceptance test; the caller falls back
        to the reference solver.
    active : numpy.ndarray
        (N, m) int8: -1 at the lower limit, +1 at the upper limit (optimal rows); the
        conflicting limits (infeasible rows).
    iterations : numpy.ndarray
        (N,) active-set steps taken.
    """

    f: np.ndarray
    status: np.ndarray
    active: np.ndarray
    iterations: np.ndarray


def _solve(s_mat: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Batched solve of S x = b; rows with a singular S get NaN (the caller then gives up on
    them) instead of failing the whole batch."""
    try:
        return np.linalg.solve(s_mat, rhs[:, :, None])[:, :, 0]
    except np.linalg.LinAlgError:
        out = np.full(rhs.shape, np.nan)
        for i in range(rhs.shape[0]):
            try:
                out[i] = np.linalg.solve(s_mat[i], rhs[i])
            except np.linalg.LinAlgError:
                pass
        return out


def _rows2(value: np.ndarray | float, n: int, m: int) -> np.ndarray:
    """Limits, weights or reference as (1, m) when shared by all poses, else (n, m)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 2 and arr.shape[0] > 1:
        return np.broadcast_to(arr, (n, m)).copy()
    return np.broadcast_to(arr.reshape(-1)[-m:] if arr.ndim else arr, (1, m)).copy()


def _take(arr: np.ndarray, rows: np.ndarray) -> np.ndarray:
    return arr if arr.shape[0] == 1 else arr[rows]


def _at(arr: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    return arr[0, cols] if arr.shape[0] == 1 else arr[rows, cols]


class _Work:
    """The state of the poses still iterating (compacted as poses finish)."""

    def __init__(
        self,
        w_mat: np.ndarray,
        wrench: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        d: np.ndarray,
        f0: np.ndarray,
        idx: np.ndarray,
    ) -> None:
        k, _, m = w_mat.shape
        self.W, self.w, self.lo, self.hi, self.d, self.f0 = w_mat, wrench, lo, hi, d, f0
        self.dinv = 1.0 / d
        self.idx = idx
        # S_F = W_F D_F^-1 W_F^T, kept up to date by rank-one changes as limits come and go
        self.S = (w_mat * self.dinv[:, None, :]) @ w_mat.transpose(0, 2, 1)
        self.f = np.zeros((k, m))
        self.act = np.zeros((k, m), dtype=np.int8)
        self.u = np.zeros((k, m))
        self.p = np.full(k, -1, dtype=np.int64)
        self.sp = np.zeros(k)
        self.up = np.zeros(k)
        self.it = np.zeros(k, dtype=np.int64)
        self.alive = np.ones(k, dtype=bool)

    def retire(self, mask: np.ndarray) -> None:
        """Mark rows as finished; compact once a fifth of the rows are finished (copying
        every array at each step would cost more than computing on a few idle rows)."""
        if not np.any(mask):
            return
        self.alive &= ~mask
        if self.alive.size and np.count_nonzero(self.alive) < 0.8 * self.alive.size:
            self.keep(self.alive)

    def keep(self, mask: np.ndarray) -> None:
        for name in ("W", "w", "S", "f", "act", "u", "p", "sp", "up", "it", "idx", "alive"):
            setattr(self, name, getattr(self, name)[mask])
        for name in ("lo", "hi", "d", "f0", "dinv"):
            arr = getattr(self, name)
            if arr.shape[0] > 1:
                setattr(self, name, arr[mask])


def _per_pose(value: np.ndarray | float, n: int, m: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float), (n, m))


def solve_qp(
    w_mat: np.ndarray,
    wrench: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    weights: np.ndarray,
    reference: np.ndarray,
    *,
    tol: float = TOL,
    max_iter: int | None = None,
    wrench_floor: float | np.ndarray | None = None,
) -> QPSolution:
    """Solve min 1/2 sum d_i (f_i - f0_i)^2 s.t. W f = w, lo <= f <= hi for N poses at once.

    Parameters
    ----------
    w_mat : numpy.ndarray
        (N, 6, m) wrench matrices W (eq 12).
    wrench : numpy.ndarray
        (N, 6) required wrenches w.
    lo, hi : numpy.ndarray
        (m,) or (N, m) limits; ``hi`` may be ``inf``.
    weights, reference : numpy.ndarray
        (m,) or (N, m): d > 0 and f0.
    tol : float
        Violation tolerance relative to the largest finite limit.
    max_iter : int, optional
        Active-set steps per pose before giving up (default 20 m + 20).
    wrench_floor : float or numpy.ndarray, optional
        Scalar or (N,): the smallest wrench scale of the acceptance test
        (:func:`~cdpr_sym.tension.problem.check_solution`; e.g. the platform's weight;
        default fscale / SCALE_LIMIT).

    Returns
    -------
    QPSolution
        Rows with a NaN wrench or rank-deficient W (sigma_min <= 1e-7 sigma_max) are
        :data:`SINGULAR`. Every optimal row has passed
        :func:`~cdpr_sym.tension.problem.check_solution` (its tensions clipped onto the
        limits within BOUND_RTOL); a row that fails it is -1, like one that reached the
        iteration limit.
    """
    w_mat = np.asarray(w_mat, dtype=float)
    n, six, m = w_mat.shape
    if six != 6:
        raise ValueError(f"expected wrench matrices of shape (N, 6, m), got {w_mat.shape}")
    lo_r, hi_r = _rows2(lo, n, m), _rows2(hi, n, m)
    if lo_r.shape[0] != hi_r.shape[0]:
        lo_r, hi_r = np.broadcast_to(lo_r, (n, m)).copy(), np.broadcast_to(hi_r, (n, m)).copy()
    if not np.all(lo_r < hi_r):
        raise ValueError("expected lower limits below the upper limits")
    # each problem in its own units (a batch-wide scale would make one pose's verdict depend
    # on the limits of the others)
    fscale = row_scale(lo_r, hi_r)[:, None]
    lo_s = lo_r / fscale
    hi_s = hi_r / fscale
    d = _rows2(weights, n, m)
    d = d / d.mean(axis=1, keepdims=True)
    f0 = _rows2(reference, n, m) / fscale
    w_s = np.asarray(wrench, dtype=float).reshape(n, 6) / fscale
    max_iter = 20 * m + 20 if max_iter is None else max_iter

    status = np.full(n, OPTIMAL, dtype=np.int8)
    bad = ~np.all(np.isfinite(w_s), axis=1) | ~np.all(np.isfinite(w_mat), axis=(1, 2))
    ok = np.flatnonzero(~bad)
    bad[ok[rank_deficient(w_mat[ok])]] = True
    status[bad] = SINGULAR

    act_out = np.zeros((n, m), dtype=np.int8)  # +1: f >= lo active, -1: f <= hi active
    conflict = np.zeros((n, m), dtype=np.int8)
    iterations = np.zeros(n, dtype=np.int64)

    # Working arrays hold only the poses still iterating; rows leave as they finish.
    idx = np.flatnonzero(~bad)
    ws = _Work(
        w_mat[idx], w_s[idx], _take(lo_s, idx), _take(hi_s, idx), _take(d, idx), _take(f0, idx), idx
    )
    if idx.size:
        rhs = ws.w - np.einsum("nij,nj->ni", ws.W, np.broadcast_to(ws.f0, (idx.size, m)))
        lam = _solve(ws.S, rhs)
        ws.f = ws.f0 + ws.dinv * np.einsum("nij,ni->nj", ws.W, lam)
        broken = ~np.all(np.isfinite(lam), axis=1)
        status[ws.idx[broken]] = -1
        ws.keep(~broken)

    while np.any(ws.alive):
        k = ws.idx.size
        kr = np.arange(k)
        # -- choose the most violated limit for the poses without one ------------------------
        new = (ws.p < 0) & ws.alive
        if np.any(new):
            viol_lo = ws.lo - ws.f
            viol_hi = ws.f - ws.hi
            viol = np.maximum(viol_lo, viol_hi)
            viol[ws.act != 0] = -np.inf
            j = np.argmax(viol, axis=1)
            vmax = viol[kr, j]
            done = new & (vmax <= tol)
            choose = new & ~done
            ws.p[choose] = j[choose]
            lo_side = viol_lo[kr, j] >= viol_hi[kr, j]
            ws.sp[choose] = np.where(lo_side[choose], 1.0, -1.0)
            ws.up[choose] = 0.0
            if np.any(done):
                act_out[ws.idx[done]] = ws.act[done]
                ws.retire(done)
                if not np.any(ws.alive):
                    break
        over = (ws.it >= max_iter) & ws.alive
        if np.any(over):
            status[ws.idx[over]] = -1
            ws.retire(over)
            if not np.any(ws.alive):
                break
        alive = ws.alive
        kr = np.arange(ws.idx.size)
        ws.it += alive
        iterations[ws.idx[alive]] = ws.it[alive]

        # -- step direction (Goldfarb-Idnani) ----------------------------------------------------
        p, sp = ws.p, ws.sp
        w_p = ws.W[kr, :, p]
        x = _solve(ws.S, w_p)
        dinv_p = _at(ws.dinv, kr, p)
        nu = -(sp * dinv_p)[:, None] * x
        wt_nu = np.einsum("nij,ni->nj", ws.W, nu)
        free = ws.act == 0
        z = np.where(free, ws.dinv * wt_nu, 0.0)
        z[kr, p] += sp * dinv_p
        zn = sp * z[kr, p]
        dependent = zn <= DEPENDENT_TOL * dinv_p
        r = ws.act * wt_nu
        eps_r = 1e-12 * np.maximum(1.0, np.abs(r).max(axis=1))
        pos = r > eps_r[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(pos, ws.u / np.where(pos, r, 1.0), np.inf)
        kk = np.argmin(ratio, axis=1)
        t1 = ratio[kr, kk]
        bound_p = np.where(sp > 0, _at(ws.lo, kr, p), _at(ws.hi, kr, p))
        viol_p = sp * (bound_p - ws.f[kr, p])
        with np.errstate(divide="ignore", invalid="ignore"):
            t2 = np.where(dependent, np.inf, viol_p / np.where(dependent, 1.0, zn))

        # Farkas test when no active multiplier decreases (t1 = inf): with g = D z,
        # s_p e_p = sum_j r_j s_j e_j - W^T nu + g, so every f in the box with W f = w and
        # the active limits satisfied has s_p (f_p - x_p) <= g^T (f - x) <= bound.
        no_drop = ~np.isfinite(t1)
        g = ws.d * z
        with np.errstate(invalid="ignore"):
            gain = np.where(g > 0, g * (ws.hi - ws.f), np.where(g < 0, g * (ws.lo - ws.f), 0))
        bound = gain.sum(axis=1)
        infeasible = no_drop & (viol_p > bound)
        stuck = (no_drop & ~infeasible & dependent) | ~np.all(np.isfinite(x), axis=1)
        infeasible &= ~stuck & alive
        stuck &= alive
        if np.any(infeasible):
            rows = ws.idx[infeasible]
            status[rows] = INFEASIBLE
            neg = r[infeasible] < -eps_r[infeasible, None]
            conflict[rows] = np.where(neg, -ws.act[infeasible], 0)
            conflict[rows, p[infeasible]] = -sp[infeasible].astype(np.int8)
        if np.any(stuck):
            status[ws.idx[stuck]] = -1

        # -- the step: t = min(t1, t2); full step adds p, partial step drops kk ---------------
        step = alive & ~(infeasible | stuck)
        t = np.where(step, np.minimum(t1, t2), 0.0)
        # rows that do not step are finished (or retired before): their state is not read
        ws.f += t[:, None] * z
        ws.u -= t[:, None] * r
        ws.up += t
        full = step & (t2 <= t1)
        rows = np.flatnonzero(full)
        if rows.size:
            pa = p[rows]
            ws.act[rows, pa] = ws.sp[rows].astype(np.int8)
            ws.u[rows, pa] = ws.up[rows]
            ws.f[rows, pa] = bound_p[rows]
            wp = w_p[rows]
            ws.S[rows] -= dinv_p[rows, None, None] * (wp[:, :, None] * wp[:, None, :])
            ws.p[rows] = -1
        rows = np.flatnonzero(step & ~full)
        if rows.size:
            kd = kk[rows]
            ws.act[rows, kd] = 0
            ws.u[rows, kd] = 0.0
            wk = ws.W[rows, :, kd]
            ws.S[rows] += _at(ws.dinv, rows, kd)[:, None, None] * (wk[:, :, None] * wk[:, None, :])
        ws.retire(alive & ~step)

    # -- polish: the exact subproblem solution of the final active set ------------------------
    f = np.full((n, m), np.nan)
    good = np.flatnonzero(status == OPTIMAL)
    if good.size:
        wr = w_mat[good]
        ag = act_out[good]
        lo_g, hi_g, d_g, f0_g = (_take(v, good) for v in (lo_s, hi_s, d, f0))
        fixed = np.where(ag > 0, lo_g, np.where(ag < 0, hi_g, 0.0))
        free = ag == 0
        dinv_f = free / d_g
        base = np.where(free, f0_g, fixed)
        s_mat = (wr * dinv_f[:, None, :]) @ wr.transpose(0, 2, 1)
        rhs = w_s[good] - np.einsum("nij,nj->ni", wr, base)
        lam = _solve(s_mat, rhs)
        f[good] = base + dinv_f * np.einsum("nij,ni->nj", wr, lam)
        status[good[~np.all(np.isfinite(lam), axis=1)]] = -1
    # -- every optimal answer passes the common acceptance test (in scaled units) ----------
    good = np.flatnonzero(status == OPTIMAL)
    if good.size:
        floor = None
        if wrench_floor is not None:
            floor = np.broadcast_to(np.asarray(wrench_floor, dtype=float), (n,))[good]
            floor = floor / _take(fscale, good)[:, 0]
        fc, ok, _ = check_solution(
            w_mat[good], w_s[good], f[good], _take(lo_s, good), _take(hi_s, good), floor
        )
        f[good] = fc
        status[good[~ok]] = -1
    f[status != OPTIMAL] = np.nan
    active = np.where(status[:, None] == OPTIMAL, -act_out, conflict).astype(np.int8)
    return QPSolution(f * fscale, status, active, iterations)
