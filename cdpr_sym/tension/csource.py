"""The hand-written C99 of the dual active-set tension solver, ``SOLVER_C``.

Step for step the algorithm, tolerances and tie-breaks of :mod:`cdpr_sym.tension.fast`
(first index on ties), for any number of cables (the work memory is allocated per call), and
the acceptance test of :func:`cdpr_sym.tension.acceptance.check_solution` (``ct_accept``).
It expects ``CT_TOL``, ``CT_DEPENDENT_TOL`` and ``CT_RANK_RTOL`` to be defined. Included by
the robot's ``<name>_tension`` (:mod:`cdpr_sym.tension.csolver`, whose ``STATUS_CODES`` lists
what ``ct_qp`` returns) and by the closed loop of :mod:`cdpr_sym.sim.compiled`.
"""

from __future__ import annotations

SOLVER_C = r"""
/* ---- dual active-set tension solver (Goldfarb-Idnani on W f = w, lo <= f <= hi) ---------- */
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* In-place Cholesky factor (lower triangle) of the SPD 6x6 matrix s (row-major). 0 if PD. */
static int ct_chol_factor6(double *s) {
  int i, j, k;
  for (j = 0; j < 6; ++j) {
    double v = s[6 * j + j];
    for (k = 0; k < j; ++k) v -= s[6 * j + k] * s[6 * j + k];
    if (!(v > 0.0)) return -1;
    v = sqrt(v);
    s[6 * j + j] = v;
    for (i = j + 1; i < 6; ++i) {
      double a = s[6 * i + j];
      for (k = 0; k < j; ++k) a -= s[6 * i + k] * s[6 * j + k];
      s[6 * i + j] = a / v;
    }
  }
  return 0;
}

/* Cholesky solve of the SPD 6x6 system S x = b (S row-major, overwritten). 0 if S is PD. */
static void ct_chol_solve6(const double *s, const double *b, double *x);
static int ct_chol6(double *s, const double *b, double *x) {
  if (ct_chol_factor6(s) != 0) return -1;
  ct_chol_solve6(s, b, x);
  return 0;
}

/* x = S^-1 b from the Cholesky factor L (lower triangle of s, as ct_chol_factor6 leaves it). */
static void ct_chol_solve6(const double *s, const double *b, double *x) {
  int i, k;
  for (i = 0; i < 6; ++i) {
    double a = b[i];
    for (k = 0; k < i; ++k) a -= s[6 * i + k] * x[k];
    x[i] = a / s[6 * i + i];
  }
  for (i = 5; i >= 0; --i) {
    double a = x[i];
    for (k = i + 1; k < 6; ++k) a -= s[6 * k + i] * x[k];
    x[i] = a / s[6 * i + i];
  }
}

/* Smallest and largest eigenvalues of a symmetric 6x6 matrix (cyclic Jacobi). */
static void ct_eig_range6(const double *a_in, double *lmin, double *lmax) {
  double a[36];
  int sweep, p, q, k;
  memcpy(a, a_in, sizeof a);
  for (sweep = 0; sweep < 50; ++sweep) {
    double off = 0.0, diag = 0.0;
    for (p = 0; p < 6; ++p) {
      diag += a[7 * p] * a[7 * p];
      for (q = p + 1; q < 6; ++q) off += a[6 * p + q] * a[6 * p + q];
    }
    if (off <= 1e-34 * diag || off == 0.0) break;
    for (p = 0; p < 6; ++p) {
      for (q = p + 1; q < 6; ++q) {
        double apq = a[6 * p + q], theta, t, c, s;
        if (apq == 0.0) continue;
        theta = (a[6 * q + q] - a[6 * p + p]) / (2.0 * apq);
        t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
        c = 1.0 / sqrt(t * t + 1.0);
        s = t * c;
        for (k = 0; k < 6; ++k) {
          double akp = a[6 * k + p], akq = a[6 * k + q];
          a[6 * k + p] = c * akp - s * akq;
          a[6 * k + q] = s * akp + c * akq;
        }
        for (k = 0; k < 6; ++k) {
          double apk = a[6 * p + k], aqk = a[6 * q + k];
          a[6 * p + k] = c * apk - s * aqk;
          a[6 * q + k] = s * apk + c * aqk;
        }
      }
    }
  }
  *lmin = a[0];
  *lmax = a[0];
  for (p = 1; p < 6; ++p) {
    if (a[7 * p] < *lmin) *lmin = a[7 * p];
    if (a[7 * p] > *lmax) *lmax = a[7 * p];
  }
}

/* The acceptance test of check_solution (cdpr_sym/tension/problem.py): every f_j finite and
   within bound_tol of [lo_j, hi_j] (then clipped onto the limits, in place), and
   |W f - w| <= res_rtol max(|w|, floor). 1 when it passes. */
static int ct_accept(int m, const double *w_mat, const double *w, const double *lo,
                     const double *hi, double bound_tol, double res_rtol, double floor,
                     double *f) {
  double res2 = 0.0, w2 = 0.0, mag2 = 0.0, scale, res, tol, band;
  int i, j;
  for (j = 0; j < m; ++j) {
    if (!isfinite(f[j]) || f[j] < lo[j] - bound_tol || f[j] > hi[j] + bound_tol) return 0;
    f[j] = f[j] < lo[j] ? lo[j] : (f[j] > hi[j] ? hi[j] : f[j]);
  }
  for (i = 0; i < 6; ++i) {
    double a = -w[i], b = fabs(w[i]);
    for (j = 0; j < m; ++j) {
      a += w_mat[i + 6 * j] * f[j];
      b += fabs(w_mat[i + 6 * j] * f[j]);
    }
    res2 += a * a;
    w2 += w[i] * w[i];
    mag2 += b * b;
  }
  scale = sqrt(w2) > floor ? sqrt(w2) : floor;
  res = sqrt(res2);
  tol = res_rtol * scale;
  /* the double residual decides only farther from the tolerance than its rounding error (at
     most (m + 2) 2^-53 (sum_j |W_ij f_j| + |w_i|) per component, as check_solution); in that
     band it is computed again in long double */
  band = (m + 2) * 0x1p-53 * sqrt(mag2) + 4 * 0x1p-53 * res;
  if (fabs(res - tol) <= band) {
    long double r2 = 0.0L;
    for (i = 0; i < 6; ++i) {
      long double a = -(long double)w[i];
      for (j = 0; j < m; ++j) a += (long double)w_mat[i + 6 * j] * (long double)f[j];
      r2 += a * a;
    }
    res = (double)sqrtl(r2);
  }
  return res <= tol;
}

/* S = sum over free j of dinv_j W_j W_j^T: the lower triangle (each entry summed as
   (dinv_j w_rj) w_cj, in the order of j), mirrored onto the upper one. */
static void ct_gram(int m, const double *w, const double *dinv, const signed char *act,
                    double *s) {
  int j, r, c;
  memset(s, 0, 36 * sizeof(double));
  for (j = 0; j < m; ++j) {
    const double *wj = w + 6 * j;
    if (act[j] != 0) continue;
    for (r = 0; r < 6; ++r) {
      double a = dinv[j] * wj[r];
      for (c = 0; c <= r; ++c) s[6 * r + c] += a * wj[c];
    }
  }
  for (r = 0; r < 6; ++r)
    for (c = r + 1; c < 6; ++c) s[6 * r + c] = s[6 * c + r];
}

/* Work memory of ct_qp_work for m cables: 12 m doubles and 2 m flags, one allocation. */
static int ct_qp_work(int m, const double *w_mat, const double *wrench, const double *lo_in,
                      const double *hi_in, const double *d_in, const double *f0_in, double tol,
                      int max_iter, double *f_out, signed char *active_out, int *iter_out,
                      double *work, signed char *flags);

/* The QP for any m >= 6: allocates the work memory (heap; m is unbounded) and frees it.
   Status codes (CT_STATUS_DOC in csolver.py):
    0 optimal: f_out holds tensions within tol of the limits, W f = w by an exact solve;
    1 infeasible: a Farkas certificate (active_out: the conflicting limits);
    2 singular: a non-finite w or W, or rank W < 6;
   -1 not converged: iteration limit, a breakdown of the factorisation, or a pose on the
      boundary of the feasible set within rounding (the violated limit depends on the active
      ones but the Farkas bound cannot prove infeasibility); decide it another way;
   -2 invalid arguments: m < 6;
   -3 out of memory.
   f_out is NaN unless the status is 0. */
static int ct_qp(int m, const double *w_mat, const double *wrench, const double *lo_in,
                 const double *hi_in, const double *d_in, const double *f0_in, double tol,
                 int max_iter, double *f_out, signed char *active_out, int *iter_out) {
  double *work;
  signed char *flags;
  int j, status;
  if (iter_out) *iter_out = 0;
  if (m < 6) return -2;
  for (j = 0; j < m; ++j) {
    f_out[j] = NAN;
    if (active_out) active_out[j] = 0;
  }
  work = (double *)malloc(sizeof(double) * 12 * (size_t)m + 2 * (size_t)m);
  if (!work) return -3;
  flags = (signed char *)(work + 12 * (size_t)m);
  status = ct_qp_work(m, w_mat, wrench, lo_in, hi_in, d_in, f0_in, tol, max_iter, f_out,
                      active_out, iter_out, work, flags);
  free(work);
  if (status != 0)
    for (j = 0; j < m; ++j) f_out[j] = NAN;
  return status;
}

static int ct_qp_work(int m, const double *w_mat, const double *wrench, const double *lo_in,
                      const double *hi_in, const double *d_in, const double *f0_in, double tol,
                      int max_iter, double *f_out, signed char *active_out, int *iter_out,
                      double *work, signed char *flags) {
  double fscale = 0.0, dsum = 0.0, lmin, lmax;
  double *lo = work, *hi = work + m, *d = work + 2 * m, *dinv = work + 3 * m;
  double *f0 = work + 4 * m, *f = work + 5 * m, *u = work + 6 * m, *z = work + 7 * m;
  double *r = work + 8 * m, *wt_nu = work + 9 * m, *ones = work + 10 * m, *base = work + 11 * m;
  double w[6], s[36], rhs[6], lam[6], x[6], nu[6], chol[36];
  signed char *act = flags, *none = flags + m;
  int chol_ok = 0;
  int i, j, k, p = -1, it = 0;
  double sp = 0.0, up = 0.0;

  for (j = 0; j < m; ++j) {
    if (isfinite(lo_in[j]) && fabs(lo_in[j]) > fscale) fscale = fabs(lo_in[j]);
    if (isfinite(hi_in[j]) && fabs(hi_in[j]) > fscale) fscale = fabs(hi_in[j]);
  }
  if (!(fscale > 0.0)) fscale = 1.0;
  for (j = 0; j < m; ++j) dsum += d_in[j];
  for (j = 0; j < m; ++j) {
    lo[j] = lo_in[j] / fscale;
    hi[j] = hi_in[j] / fscale;
    d[j] = d_in[j] / (dsum / m);
    dinv[j] = 1.0 / d[j];
    f0[j] = f0_in[j] / fscale;
    act[j] = 0;
    u[j] = 0.0;
  }
  for (i = 0; i < 6; ++i) {
    w[i] = wrench[i] / fscale;
    if (!isfinite(w[i])) return 2;
  }
  for (i = 0; i < 6 * m; ++i)
    if (!isfinite(w_mat[i])) return 2;
  /* rank: eigenvalues of A = W W^T, after the sufficient test of rank_deficient():
     1 / tr A^-1 > 2 rtol^2 tr A (tr A^-1 = |L^-1|_F^2 from the Cholesky factor L) */
  {
    double trace = 0.0, inv_trace = 0.0;
    int clear = 0;
    for (j = 0; j < m; ++j) {
      none[j] = 0;
      ones[j] = 1.0;
    }
    ct_gram(m, w_mat, ones, none, s);
    for (i = 0; i < 6; ++i) trace += s[7 * i];
    memcpy(chol, s, sizeof chol);
    chol_ok = ct_chol_factor6(chol) == 0;
    if (chol_ok) {
      double linv[36];
      int c, r2;
      memset(linv, 0, sizeof linv);
      for (c = 0; c < 6; ++c) { /* column c of L^-1 by forward substitution */
        for (r2 = c; r2 < 6; ++r2) {
          double a = r2 == c ? 1.0 : 0.0;
          for (k = c; k < r2; ++k) a -= chol[6 * r2 + k] * linv[6 * k + c];
          linv[6 * r2 + c] = a / chol[7 * r2];
          inv_trace += linv[6 * r2 + c] * linv[6 * r2 + c];
        }
      }
      clear = inv_trace > 0.0 && 1.0 / inv_trace > 2.0 * CT_RANK_RTOL * CT_RANK_RTOL * trace;
    }
    if (!clear) {
      ct_eig_range6(s, &lmin, &lmax);
      if (lmin <= (CT_RANK_RTOL * CT_RANK_RTOL) * (lmax > 1e-300 ? lmax : 1e-300)) return 2;
    }
  }
  /* equality-constrained minimum; with equal weights (dinv all 1) its matrix is the one of
     the rank test, whose Cholesky factor is then used again (the same numbers) */
  for (i = 0; i < 6; ++i) {
    rhs[i] = w[i];
    for (j = 0; j < m; ++j) rhs[i] -= w_mat[i + 6 * j] * f0[j];
  }
  for (j = 0; j < m && dinv[j] == 1.0; ++j) {
  }
  if (j == m && chol_ok) {
    ct_chol_solve6(chol, rhs, lam);
  } else {
    ct_gram(m, w_mat, dinv, act, s);
    if (ct_chol6(s, rhs, lam) != 0) return -1;
  }
  for (j = 0; j < m; ++j) {
    double a = 0.0;
    for (i = 0; i < 6; ++i) a += w_mat[i + 6 * j] * lam[i];
    f[j] = f0[j] + dinv[j] * a;
  }

  for (;;) {
    double dinv_p, zn, rmax, eps_r, t1, t2, bound_p, viol_p, t;
    int dependent;
    if (p < 0) {
      double best = -INFINITY, vlo_best = 0.0, vhi_best = 0.0;
      int jb = 0;
      for (j = 0; j < m; ++j) {
        double vlo = lo[j] - f[j], vhi = f[j] - hi[j], v = vlo > vhi ? vlo : vhi;
        if (act[j] != 0) v = -INFINITY;
        if (v > best) {
          best = v;
          jb = j;
          vlo_best = vlo;
          vhi_best = vhi;
        }
      }
      if (!(best > tol)) break;
      p = jb;
      sp = vlo_best >= vhi_best ? 1.0 : -1.0;
      up = 0.0;
    }
    if (it >= max_iter) {
      if (iter_out) *iter_out = it;
      return -1;
    }
    ++it;
    ct_gram(m, w_mat, dinv, act, s);
    if (ct_chol6(s, w_mat + 6 * p, x) != 0) {
      if (iter_out) *iter_out = it;
      return -1;
    }
    dinv_p = dinv[p];
    for (i = 0; i < 6; ++i) nu[i] = -(sp * dinv_p) * x[i];
    rmax = 0.0;
    for (j = 0; j < m; ++j) {
      double a = 0.0;
      for (i = 0; i < 6; ++i) a += w_mat[i + 6 * j] * nu[i];
      wt_nu[j] = a;
      z[j] = act[j] == 0 ? dinv[j] * a : 0.0;
      r[j] = act[j] * a;
      if (fabs(r[j]) > rmax) rmax = fabs(r[j]);
    }
    z[p] += sp * dinv_p;
    zn = sp * z[p];
    dependent = zn <= CT_DEPENDENT_TOL * dinv_p;
    eps_r = 1e-12 * (rmax > 1.0 ? rmax : 1.0);
    t1 = INFINITY;
    k = -1;
    for (j = 0; j < m; ++j) {
      if (r[j] > eps_r) {
        double ratio = u[j] / r[j];
        if (ratio < t1 || k < 0) {
          t1 = ratio;
          k = j;
        }
      }
    }
    bound_p = sp > 0 ? lo[p] : hi[p];
    viol_p = sp * (bound_p - f[p]);
    t2 = dependent ? INFINITY : viol_p / zn;
    if (!isfinite(t1)) {
      double bound = 0.0;
      for (j = 0; j < m; ++j) {
        double g = d[j] * z[j];
        if (g > 0) bound += g * (hi[j] - f[j]);
        else if (g < 0) bound += g * (lo[j] - f[j]);
      }
      if (viol_p > bound) {
        double eps_neg = eps_r;
        if (active_out) {
          for (j = 0; j < m; ++j) active_out[j] = r[j] < -eps_neg ? (signed char)(-act[j]) : 0;
          active_out[p] = (signed char)(-sp);
        }
        if (iter_out) *iter_out = it;
        return 1;
      }
      if (dependent) {
        if (iter_out) *iter_out = it;
        return -1;
      }
    }
    t = t1 < t2 ? t1 : t2;
    for (j = 0; j < m; ++j) {
      f[j] += t * z[j];
      u[j] -= t * r[j];
    }
    up += t;
    if (t2 <= t1) {
      act[p] = (signed char)sp;
      u[p] = up;
      f[p] = bound_p;
      p = -1;
    } else {
      act[k] = 0;
      u[k] = 0.0;
    }
  }
  /* polish: exact solution of the final active set */
  {
    for (j = 0; j < m; ++j)
      base[j] = act[j] == 0 ? f0[j] : (act[j] > 0 ? lo[j] : hi[j]);
    ct_gram(m, w_mat, dinv, act, s);
    for (i = 0; i < 6; ++i) {
      rhs[i] = w[i];
      for (j = 0; j < m; ++j) rhs[i] -= w_mat[i + 6 * j] * base[j];
    }
    if (ct_chol6(s, rhs, lam) != 0) {
      if (iter_out) *iter_out = it;
      return -1;
    }
    for (j = 0; j < m; ++j) {
      double a = 0.0;
      if (act[j] == 0)
        for (i = 0; i < 6; ++i) a += w_mat[i + 6 * j] * lam[i];
      f_out[j] = (base[j] + dinv[j] * a) * fscale;
      if (active_out) active_out[j] = (signed char)(-act[j]);
    }
  }
  if (iter_out) *iter_out = it;
  return 0;
}
"""
