"""An independent SymPy derivation of the platform model (no CasADi, no cdpr_sym.symbolic).

Derived from first principles, as a reader would check the paper:

- R = Rz(psi) Ry(phi) Rx(theta) from the three elementary rotations (eq 4 as eq 21 implies);
- P from the angular velocity itself: [omega]x = R' R^T with R' = sum_k dR/d(angle_k) rate_k,
  and P = d omega / d[theta', phi', psi'] (eq 21);
- the J row of a cable from its length rate: l' = S . (c' + omega x R b), and the row is the
  gradient of l' with respect to the twist [c'; omega] (eqs 7-10);
- M, C q' and G from the Lagrangian of the rigid body with its centre of mass at R r_c from c:
  T = 1/2 m |c' + omega x R r_c|^2 + 1/2 omega^T R I_c R^T omega, V = -m g . (c + R r_c);
  M = d^2 T / dq'^2, C q' = (d(M q')/dq) q' - dT/dq (Lagrange's equations), G = dV/dq.

The robot's parameters (mass, CoM, inertia, gravity, anchor, attachment) are symbols, so the
expressions are derived and lambdified once per process and then evaluated for any robot.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import sympy as sp


def _rx(a: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


def _ry(a: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def _rz(a: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def _vee(skew: sp.Matrix) -> sp.Matrix:
    """The vector w of a skew-symmetric matrix [w]x (averaging the two copies of each entry)."""
    return sp.Matrix(
        [
            (skew[2, 1] - skew[1, 2]) / 2,
            (skew[0, 2] - skew[2, 0]) / 2,
            (skew[1, 0] - skew[0, 1]) / 2,
        ]
    )


def _reduce_trig(expr: sp.Expr, angles: list[sp.Symbol]) -> sp.Expr:
    """Shorten a polynomial in sines and cosines with cos^2 = 1 - sin^2 (an identity, so the
    result is exact whatever it looks like; fast, unlike ``trigsimp``).

    Every power cos(a)^k, k >= 2, is rewritten until cosines appear at most linearly, which is
    the remainder of the polynomial modulo sin^2 + cos^2 - 1: terms that cancel then vanish.
    """
    out = sp.expand(expr)
    for a in angles:
        cos_a, sin_a = sp.cos(a), sp.sin(a)

        def is_high_power(e: sp.Expr, c: sp.Expr = cos_a) -> bool:
            return e.is_Pow and e.base == c and e.exp.is_Integer and e.exp >= 2

        def lower(e: sp.Expr, c: sp.Expr = cos_a, s: sp.Expr = sin_a) -> sp.Expr:
            return c ** (e.exp - 2) * (1 - s**2)

        while out.has(cos_a) and any(is_high_power(e) for e in sp.preorder_traversal(out)):
            out = sp.expand(out.replace(is_high_power, lower))
    return sp.factor_terms(out)


@dataclass(frozen=True)
class SymbolicModel:
    """The SymPy expressions of the model, in terms of symbols.

    Attributes
    ----------
    q, qd : sympy.Matrix
        Pose [x, y, z, theta, phi, psi] and its rates, 6 x 1.
    mass : sympy.Expr
        Platform mass m (a symbol, or a number for :func:`derive_for`).
    com : sympy.Matrix
        Centre of mass r_c in the platform frame, 3 x 1.
    inertia : sympy.Matrix
        Symmetric inertia about the CoM in platform axes (symbols I_xx ... I_yz), 3 x 3.
    gravity : sympy.Matrix
        Gravity vector g, 3 x 1.
    anchor, attachment : sympy.Matrix
        One cable's a and b, 3 x 1.
    R, P : sympy.Matrix
        Rotation and Euler-rate matrix (P trigonometrically simplified).
    omega : sympy.Matrix
        Angular velocity P [theta', phi', psi'] in the base frame.
    length : sympy.Expr
        Length |c - a + R b| of the cable.
    jacobian_row : sympy.Matrix
        1 x 6 row of J for that cable.
    T, V : sympy.Expr
        Kinetic and potential energy.
    M : sympy.Matrix
        Mass matrix, 6 x 6.
    C_qd : sympy.Matrix
        Coriolis and centrifugal vector C(q, q') q', 6 x 1.
    G : sympy.Matrix
        Gravity vector dV/dq, 6 x 1.
    """

    q: sp.Matrix
    qd: sp.Matrix
    mass: sp.Expr
    com: sp.Matrix
    inertia: sp.Matrix
    gravity: sp.Matrix
    anchor: sp.Matrix
    attachment: sp.Matrix
    R: sp.Matrix
    P: sp.Matrix
    omega: sp.Matrix
    length: sp.Expr
    jacobian_row: sp.Matrix
    T: sp.Expr
    V: sp.Expr
    M: sp.Matrix
    C_qd: sp.Matrix
    G: sp.Matrix

    def parameters(self) -> list[sp.Symbol]:
        """The robot-parameter symbols, in the order :func:`parameter_values` fills them."""
        inertia = [self.inertia[i, j] for i, j in _INERTIA_INDICES]
        return [self.mass, *self.com, *inertia, *self.gravity]

    def substitutions(self, spec: object) -> dict[sp.Symbol, float]:
        """Symbol -> value of a robot's mass, CoM, inertia and gravity (a ``RobotSpec``)."""
        return dict(zip(self.parameters(), parameter_values(spec), strict=True))


_INERTIA_INDICES = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]


def parameter_values(spec: object) -> list[float]:
    """[m, r_c (3), I_xx, I_yy, I_zz, I_xy, I_xz, I_yz, g (3)] of a ``RobotSpec``."""
    inertia = np.asarray(spec.inertia, dtype=float)  # type: ignore[attr-defined]
    return [
        float(spec.mass),  # type: ignore[attr-defined]
        *map(float, spec.com),  # type: ignore[attr-defined]
        *(float(inertia[i, j]) for i, j in _INERTIA_INDICES),
        *map(float, spec.gravity),  # type: ignore[attr-defined]
    ]


def derive_for(spec: object) -> SymbolicModel:
    """The derivation with one robot's mass, CoM, inertia and gravity as numbers from the start
    (shorter expressions to print than substituting into :func:`derive`'s; not lambdified)."""
    return derive(tuple(parameter_values(spec)))


def _number(value: float) -> sp.Expr:
    return sp.Integer(0) if value == 0 else sp.Float(value)


@functools.cache
def derive(values: tuple[float, ...] | None = None) -> SymbolicModel:
    """Derive the model symbolically (cached: done once per process, about 2 s).

    Parameters
    ----------
    values : tuple of float, optional
        The 13 numbers of :func:`parameter_values` to use instead of the parameter symbols.
    """
    x, y, z, theta, phi, psi = sp.symbols("x y z theta phi psi", real=True)
    q = sp.Matrix([x, y, z, theta, phi, psi])
    qd = sp.Matrix(sp.symbols("xd yd zd thetad phid psid", real=True))
    angles, rates = q[3:6, 0], qd[3:6, 0]

    rot = _rz(psi) * _ry(phi) * _rx(theta)
    rot_dot = sp.zeros(3, 3)
    for angle, rate in zip(angles, rates, strict=True):
        rot_dot += rot.diff(angle) * rate
    omega_raw = _vee(rot_dot * rot.T)
    p_mat = omega_raw.jacobian(rates).applyfunc(lambda e: _reduce_trig(e, angles))
    omega = p_mat * sp.Matrix(rates)

    # One cable, with symbolic anchor and attachment.
    anchor = sp.Matrix(sp.symbols("a_x a_y a_z", real=True))
    attachment = sp.Matrix(sp.symbols("b_x b_y b_z", real=True))
    centre = q[0:3, 0]
    cable = sp.Matrix(centre) - anchor + rot * attachment
    length = sp.sqrt(cable.dot(cable))
    unit = cable / length
    v_sym = sp.Matrix(sp.symbols("v_x v_y v_z", real=True))
    w_sym = sp.Matrix(sp.symbols("w_x w_y w_z", real=True))
    length_rate = unit.dot(v_sym + w_sym.cross(rot * attachment))
    jac_row = sp.Matrix([length_rate]).jacobian(sp.Matrix([*v_sym, *w_sym]))

    # Rigid body with the centre of mass offset.
    if values is None:
        mass: sp.Expr = sp.Symbol("m", positive=True)
        com = sp.Matrix(sp.symbols("r_x r_y r_z", real=True))
        ixx, iyy, izz, ixy, ixz, iyz = sp.symbols("I_xx I_yy I_zz I_xy I_xz I_yz", real=True)
        gravity = sp.Matrix(sp.symbols("g_x g_y g_z", real=True))
    else:
        nums = [_number(v) for v in values]
        mass, com = nums[0], sp.Matrix(nums[1:4])
        ixx, iyy, izz, ixy, ixz, iyz = nums[4:10]
        gravity = sp.Matrix(nums[10:13])
    inertia = sp.Matrix([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    rho = rot * com
    v_com = sp.Matrix(qd[0:3, 0]) + omega.cross(rho)
    kinetic = sp.Rational(1, 2) * mass * v_com.dot(v_com) + sp.Rational(1, 2) * omega.dot(
        rot * inertia * rot.T * omega
    )
    potential = -mass * gravity.dot(sp.Matrix(centre) + rho)
    mass_mat = sp.hessian(kinetic, list(qd))
    momentum = sp.Matrix([kinetic.diff(v) for v in qd])  # dT/dq' = M q'
    momentum_rate = momentum.jacobian(q) * qd  # its time derivative, less the M q'' part
    dt_dq = sp.Matrix([kinetic.diff(v) for v in q])
    c_qd = momentum_rate - dt_dq
    grav = sp.Matrix([potential.diff(v) for v in q])
    return SymbolicModel(
        q=q,
        qd=qd,
        mass=mass,
        com=com,
        inertia=inertia,
        gravity=gravity,
        anchor=anchor,
        attachment=attachment,
        R=rot,
        P=p_mat,
        omega=omega,
        length=length,
        jacobian_row=jac_row,
        T=kinetic,
        V=potential,
        M=mass_mat,
        C_qd=c_qd,
        G=grav,
    )


@dataclass(frozen=True)
class NumericSympyModel:
    """Numpy functions lambdified from :func:`derive` (generic in the robot parameters).

    Each takes the pose (and rates) followed by the parameter list of
    :func:`parameter_values` where it needs it; use :class:`SympyReference` for one robot.
    """

    rotation: Callable[..., np.ndarray]
    euler_rate_matrix: Callable[..., np.ndarray]
    length: Callable[..., float]
    jacobian_row: Callable[..., np.ndarray]
    mass_matrix: Callable[..., np.ndarray]
    coriolis_qd: Callable[..., np.ndarray]
    gravity: Callable[..., np.ndarray]
    kinetic_energy: Callable[..., float]
    potential_energy: Callable[..., float]


@functools.cache
def lambdified() -> NumericSympyModel:
    """Lambdify the derivation once per process (with common subexpressions)."""
    s = derive()
    q, qd = list(s.q), list(s.qd)
    params = s.parameters()
    cable = [*s.anchor, *s.attachment]

    def fn(args: list, expr: object) -> Callable[..., np.ndarray]:
        return sp.lambdify(args, expr, modules="numpy", cse=True)

    return NumericSympyModel(
        rotation=fn([q], s.R),
        euler_rate_matrix=fn([q], s.P),
        length=fn([q, cable], s.length),
        jacobian_row=fn([q, cable], s.jacobian_row),
        mass_matrix=fn([q, params], s.M),
        coriolis_qd=fn([q, qd, params], s.C_qd),
        gravity=fn([q, params], s.G),
        kinetic_energy=fn([q, qd, params], s.T),
        potential_energy=fn([q, params], s.V),
    )


class SympyReference:
    """The SymPy model evaluated for one robot (a ``RobotSpec``).

    Parameters
    ----------
    spec : RobotSpec
        The robot whose mass, CoM, inertia, gravity, anchors and attachments are used.
    """

    def __init__(self, spec: object) -> None:
        self.spec = spec
        self.params = parameter_values(spec)
        self.cables = [
            [*map(float, a), *map(float, b)]
            for a, b in zip(spec.anchors, spec.attachments, strict=True)  # type: ignore[attr-defined]
        ]
        self.fns = lambdified()

    def rotation(self, q: np.ndarray) -> np.ndarray:
        """R(q), 3 x 3."""
        return np.asarray(self.fns.rotation(list(q)), dtype=float)

    def euler_rate_matrix(self, q: np.ndarray) -> np.ndarray:
        """P(q), 3 x 3."""
        return np.asarray(self.fns.euler_rate_matrix(list(q)), dtype=float)

    def lengths(self, q: np.ndarray) -> np.ndarray:
        """Cable lengths, shape (m,)."""
        return np.array([float(self.fns.length(list(q), c)) for c in self.cables])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """J(q), m x 6, one derived row per cable."""
        return np.vstack([np.asarray(self.fns.jacobian_row(list(q), c)) for c in self.cables])

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), 6 x 6."""
        return np.asarray(self.fns.mass_matrix(list(q), self.params), dtype=float)

    def coriolis_qd(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, q') q', shape (6,)."""
        return np.asarray(self.fns.coriolis_qd(list(q), list(qd), self.params), float).ravel()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q), shape (6,)."""
        return np.asarray(self.fns.gravity(list(q), self.params), dtype=float).ravel()

    def energy(self, q: np.ndarray, qd: np.ndarray) -> float:
        """T + V."""
        return float(
            self.fns.kinetic_energy(list(q), list(qd), self.params)
            + self.fns.potential_energy(list(q), self.params)
        )
