"""Cable kinematics: cable vectors, lengths, unit vectors and the Jacobian (paper eqs 3-10).

l_i = c - a_i + R b_i, S_i = l_i / |l_i|, J row i = [S_i^T, ((R b_i) x S_i)^T], so that
L' = J t with the twist t = [c'; omega] (base frame), and the wrench matrix W = -J^T.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from cdpr_sym.symbolic.rotation import rotation


def constant(value: np.ndarray | ca.SX) -> ca.SX | ca.DM:
    """A robot parameter inside an expression: numbers as casadi.DM, symbols unchanged (a
    parametric model passes SX parameters where a numeric one passes arrays)."""
    return value if isinstance(value, ca.SX) else ca.DM(value)


def _rows(matrix: np.ndarray | ca.SX) -> list:
    """The rows of an (m x 3) array or SX matrix, each a (3, 1) column."""
    if isinstance(matrix, ca.SX):
        return [matrix[i, :].T for i in range(matrix.shape[0])]
    return [ca.DM(row) for row in np.asarray(matrix, dtype=float)]


def cable_vectors(q: ca.SX, anchors: np.ndarray | ca.SX, attachments: np.ndarray | ca.SX) -> ca.SX:
    """Cable vectors l_i = c - a_i + R b_i (eq 3) as the rows of an (m x 3) matrix.

    Parameters
    ----------
    q : casadi.SX
        Pose [x, y, z, theta, phi, psi], shape (6, 1).
    anchors : numpy.ndarray or casadi.SX
        a_i in the base frame, shape (m, 3).
    attachments : numpy.ndarray or casadi.SX
        b_i in the platform frame, shape (m, 3).
    """
    c = q[0:3]
    rot = rotation(q[3:6])
    pairs = zip(_rows(anchors), _rows(attachments), strict=True)
    return ca.vertcat(*[(c - a + rot @ b).T for a, b in pairs])


def lengths(vectors: ca.SX) -> ca.SX:
    """Cable lengths |l_i| from the (m x 3) cable vectors, shape (m, 1)."""
    return ca.sqrt(ca.sum2(vectors**2))


def unit_vectors(vectors: ca.SX) -> ca.SX:
    """Unit vectors S_i = l_i / |l_i| (eq 8), as the rows of an (m x 3) matrix."""
    norms = lengths(vectors)
    return vectors / ca.repmat(norms, 1, 3)


def jacobian(q: ca.SX, attachments: np.ndarray | ca.SX, units: ca.SX) -> ca.SX:
    """Cable Jacobian J (m x 6), row i = [S_i^T, ((R b_i) x S_i)^T] (eq 10), with L' = J t."""
    rot = rotation(q[3:6])
    rows = []
    for i, b in enumerate(_rows(attachments)):
        s = units[i, :].T
        rb = rot @ b
        rows.append(ca.horzcat(s.T, ca.cross(rb, s).T))
    return ca.vertcat(*rows)
