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

from cdpr_sym.tension.problem import INFEASIBLE, OPTIMAL, SINGULAR, rank_deficient

#: Default tolerance on a limit violation, relative to the largest finite tension limit.
TOL = 1e-9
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
        limit was reached (never observed; the caller falls back to the reference solver).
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

    Returns
    -------
    QPSolution
        Rows with a NaN wrench or rank-deficient W (sigma_min <= 1e-7 sigma_max) are
        :data:`SINGULAR`.
    """
    w_mat = np.asarray(w_mat, dtype=float)
    n, six, m = w_mat.shape
    if six != 6:
        raise ValueError(f"expected wrench matrices of shape (N, 6, m), got {w_mat.shape}")
    finite = [np.abs(v[np.isfinite(v)]) for v in (np.asarray(lo), np.asarray(hi))]
    fscale = max([float(v.max()) for v in finite if v.size] + [1e-300])
    if fscale == 1e-300:
        fscale = 1.0
    lo_s = _per_pose(lo, n, m) / fscale
    hi_s = _per_pose(hi, n, m) / fscale
    d = _per_pose(weights, n, m)
    d = d / d.mean(axis=1, keepdims=True)
    f0 = _per_pose(reference, n, m) / fscale
    w_s = np.asarray(wrench, dtype=float).reshape(n, 6) / fscale
    max_iter = 20 * m + 20 if max_iter is None else max_iter

    status = np.full(n, OPTIMAL, dtype=np.int8)
    bad = ~np.all(np.isfinite(w_s), axis=1) | ~np.all(np.isfinite(w_mat), axis=(1, 2))
    ok = np.flatnonzero(~bad)
    bad[ok[rank_deficient(w_mat[ok])]] = True
    status[bad] = SINGULAR

    f = np.full((n, m), np.nan)
    act = np.zeros((n, m), dtype=np.int8)  # +1: f >= lo active, -1: f <= hi active
    u = np.zeros((n, m))
    conflict = np.zeros((n, m), dtype=np.int8)
    iterations = np.zeros(n, dtype=np.int64)

    run = np.flatnonzero(~bad)
    if run.size:
        wr = w_mat[run]
        dinv = 1.0 / d[run]
        s_mat = (wr * dinv[:, None, :]) @ wr.transpose(0, 2, 1)
        rhs = w_s[run] - np.einsum("nij,nj->ni", wr, f0[run])
        lam = _solve(s_mat, rhs)
        f[run] = f0[run] + dinv * np.einsum("nij,ni->nj", wr, lam)
        broken = ~np.all(np.isfinite(lam), axis=1)
        status[run[broken]] = -1
        run = run[~broken]

    p = np.full(n, -1, dtype=np.int64)
    sp = np.zeros(n)
    up = np.zeros(n)
    while run.size:
        # -- choose a violated limit for the poses without one -------------------------------
        new = run[p[run] < 0]
        if new.size:
            fn = f[new]
            viol_lo = lo_s[new] - fn
            viol_hi = fn - hi_s[new]
            viol = np.maximum(viol_lo, viol_hi)
            viol[act[new] != 0] = -np.inf
            j = np.argmax(viol, axis=1)
            vmax = viol[np.arange(new.size), j]
            done = vmax <= tol
            rows = new[~done]
            jj = j[~done]
            p[rows] = jj
            sp[rows] = np.where(viol_lo[~done, jj] >= viol_hi[~done, jj], 1.0, -1.0)
            up[rows] = 0.0
            run = run[p[run] >= 0]
            if not run.size:
                break
        over = iterations[run] >= max_iter
        if np.any(over):
            status[run[over]] = -1
            run = run[~over]
            if not run.size:
                break
        iterations[run] += 1

        # -- step direction -----------------------------------------------------------------
        k_rows = np.arange(run.size)
        wr = w_mat[run]
        ar = act[run]
        dinv = 1.0 / d[run]
        dinv_f = dinv * (ar == 0)
        pr = p[run]
        spr = sp[run]
        s_mat = (wr * dinv_f[:, None, :]) @ wr.transpose(0, 2, 1)
        w_p = wr[k_rows, :, pr]
        x = _solve(s_mat, w_p)
        dinv_p = dinv[k_rows, pr]
        nu = -(spr * dinv_p)[:, None] * x
        wt_nu = np.einsum("nij,ni->nj", wr, nu)
        z = dinv_f * wt_nu
        z[k_rows, pr] += spr * dinv_p
        zn = spr * z[k_rows, pr]
        dependent = zn <= DEPENDENT_TOL * dinv_p
        r = ar * wt_nu
        eps_r = 1e-12 * np.maximum(1.0, np.abs(r).max(axis=1))
        pos = r > eps_r[:, None]
        ur = u[run]
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(pos, ur / np.where(pos, r, 1.0), np.inf)
        k = np.argmin(ratio, axis=1)
        t1 = ratio[k_rows, k]
        bound_p = np.where(spr > 0, lo_s[run, pr], hi_s[run, pr])
        viol_p = spr * (bound_p - f[run, pr])
        with np.errstate(divide="ignore", invalid="ignore"):
            t2 = np.where(dependent, np.inf, viol_p / np.where(dependent, 1.0, zn))

        # Farkas test when no active multiplier decreases (t1 = inf): with g = D z,
        # s_p e_p = sum_j r_j s_j e_j - W^T nu + g, so every f in the box with W f = w and
        # the active limits satisfied has s_p (f_p - f(x)_p) <= g^T (f - x) <= bound.
        no_drop = ~np.isfinite(t1)
        g = d[run] * z
        xr = f[run]
        with np.errstate(invalid="ignore"):
            gain = np.where(g > 0, g * (hi_s[run] - xr), np.where(g < 0, g * (lo_s[run] - xr), 0))
        bound = gain.sum(axis=1)
        infeasible = no_drop & (viol_p > bound)
        stuck = (no_drop & ~infeasible & dependent) | ~np.all(np.isfinite(x), axis=1)
        infeasible &= ~stuck
        if np.any(infeasible):
            rows = run[infeasible]
            status[rows] = INFEASIBLE
            neg = r[infeasible] < -eps_r[infeasible, None]
            conflict[rows] = np.where(neg, -ar[infeasible], 0)
            conflict[rows, pr[infeasible]] = -spr[infeasible].astype(np.int8)
        if np.any(stuck):
            status[run[stuck]] = -1
        infeasible = infeasible | stuck

        step = ~infeasible
        t = np.minimum(t1, t2)[step]
        rows = run[step]
        f[rows] += t[:, None] * z[step]
        u[rows] = ur[step] - t[:, None] * r[step]
        up[rows] += t
        full = (t2 <= t1)[step]
        add = rows[full]
        pa = pr[step][full]
        act[add, pa] = sp[add].astype(np.int8)
        u[add, pa] = up[add]
        f[add, pa] = bound_p[step][full]
        p[add] = -1
        drop = rows[~full]
        kd = k[step][~full]
        act[drop, kd] = 0
        u[drop, kd] = 0.0
        run = run[~infeasible]

    # -- polish: the exact subproblem solution of the final active set ------------------------
    good = np.flatnonzero(status == OPTIMAL)
    if good.size:
        wr = w_mat[good]
        ag = act[good]
        fixed = np.where(ag > 0, lo_s[good], np.where(ag < 0, hi_s[good], 0.0))
        free = ag == 0
        dinv_f = free / d[good]
        base = np.where(free, f0[good], fixed)
        s_mat = (wr * dinv_f[:, None, :]) @ wr.transpose(0, 2, 1)
        rhs = w_s[good] - np.einsum("nij,nj->ni", wr, base)
        lam = _solve(s_mat, rhs)
        f[good] = base + dinv_f * np.einsum("nij,ni->nj", wr, lam)
        status[good[~np.all(np.isfinite(lam), axis=1)]] = -1
    f[status != OPTIMAL] = np.nan
    active = np.where(status[:, None] == OPTIMAL, -act, conflict).astype(np.int8)
    return QPSolution(f * fscale, status, active, iterations)
