"""The grid path of the cable-cable test: is every cable pair clear at each pose?

:meth:`cdpr_sym.interference.Interference.free` answers only yes or no, for many poses, so it
skips what :func:`cdpr_sym.interference.segment_distance` returns besides the distance and
works on coordinate planes (3, N, K) instead of (N, K, 3) vectors: the same closest points of
two segments (the clamped parameters s, t of the infinite lines, then t clamped and s
recomputed; the same guards for parallel lines and points), so the same verdicts, without
einsum over a last axis of length 3 and without square roots. The vector between the two
anchors, w = a_i - a_j, does not depend on the pose and is computed once.
"""

from __future__ import annotations

import numpy as np

__all__ = ["pairs_clear"]

#: The guards of :func:`cdpr_sym.interference.segment_distance`.
TINY = 1e-300
PARALLEL_RTOL = 1e-14
#: Bound on the rounding of the expanded squared distance, relative to |w|^2 + |u|^2 + |v|^2
#: (about 20 roundings of terms of that size; 1e-13 leaves a factor of 4 or more).
EXPANSION_RTOL = 1e-13


def _dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Dot products over the leading coordinate axis (3 planes: no strided reduction)."""
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]


def pairs_clear(
    anchors: np.ndarray,
    points: np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
    limit: np.ndarray,
) -> np.ndarray:
    """Whether the segments a_i -> p_i and a_j -> p_j are farther apart than ``limit``.

    The squared distance |w + s u - t v|^2 is first taken from its expansion in the dot
    products already at hand; it is accurate to :data:`EXPANSION_RTOL` times the squared
    size of the pair, so a pair whose expanded value clears the limit by more is clear, and
    only the others (near contact) are recomputed from the vector itself.

    Parameters
    ----------
    anchors : numpy.ndarray
        (3, m) anchors, coordinate-major.
    points : numpy.ndarray
        (3, N, m) attachment points in the base frame, coordinate-major.
    i, j : numpy.ndarray
        (K,) cable indices of the pairs.
    limit : numpy.ndarray
        (K,) least clearing distance of each pair [m] (>= 0).

    Returns
    -------
    numpy.ndarray
        (N,) bool: every pair is farther apart than its limit.
    """
    rel = points - anchors[:, None, :]  # (3, N, m): the cable vectors p - a
    length2 = _dot(rel, rel)  # (N, m)
    u, v = rel[:, :, i], rel[:, :, j]  # (3, N, K)
    w = (anchors[:, i] - anchors[:, j])[:, None, :]  # (3, 1, K), pose-independent
    ww = _dot(w, w)  # (1, K)
    a, c = length2[:, i], length2[:, j]
    b, d, e = _dot(u, v), _dot(u, w), _dot(v, w)
    den = a * c - b * b
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(den > PARALLEL_RTOL * a * c + TINY, (b * e - c * d) / den, 0.0)
        np.clip(s, 0.0, 1.0, out=s)
        t = np.where(c > TINY, (b * s + e) / c, 0.0)
        low, high, point = t < 0, t > 1, c <= TINY
        if low.any() or high.any() or point.any():
            inv_a = np.where(a > TINY, 1.0 / a, 0.0)
            s = np.where(low | point, np.clip(-d * inv_a, 0, 1), s)
            s = np.where(high, np.clip((b - d) * inv_a, 0, 1), s)
            t = np.where(point, 0.0, np.clip(t, 0.0, 1.0))
    # |w + s u - t v|^2 expanded
    dist = ww + s * (s * a + 2 * (d - t * b)) + t * (t * c - 2 * e)
    size2 = ww + a + c
    limit2 = (limit * limit)[None, :]
    near = dist <= limit2 + EXPANSION_RTOL * size2
    if near.any():
        n, k = np.nonzero(near)
        exact = 0.0
        for x in range(3):
            diff = w[x, 0, k] + s[n, k] * u[x, n, k] - t[n, k] * v[x, n, k]
            exact = exact + diff * diff
        dist[n, k] = exact
    return np.all(dist > limit2, axis=1)
