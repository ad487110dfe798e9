"""The platform as a Pinocchio model: a Translation joint, then a SphericalZYX joint.

Coordinates (checked numerically in tests/test_verification_engines.py):

- ``JointModelTranslation`` has q = v = [x, y, z] in the base frame (its parent is the world).
- ``JointModelSphericalZYX`` has q = [psi, phi, theta] with orientation
  Rz(q0) Ry(q1) Rx(q2), i.e. our R with the angles in reverse order. Its velocity variables
  are the time derivatives of those three angles (nq = nv = 3), and its motion subspace maps them
  to the body-frame angular velocity. So crba, rnea and the generalised gravity are expressed
  with respect to [x', y', z', psi', phi', theta'], and relate to ours by the permutation
  :data:`PERMUTATION` (its own inverse): ``M_ours = M_pin[perm][:, perm]``,
  ``G_ours = G_pin[perm]``.

The body is attached to the SphericalZYX joint with the robot's mass, its CoM (platform frame)
and its inertia about the CoM (platform axes): ``pin.Inertia(mass, com, inertia)`` takes exactly
those. The model's gravity is the robot's gravity vector.
"""

from __future__ import annotations

import numpy as np

try:
    import pinocchio as pin
except ImportError:  # pragma: no cover - exercised only where pin is absent
    pin = None

INSTALL = "pip install pin"
PERMUTATION = np.array([0, 1, 2, 5, 4, 3])


def available() -> bool:
    """Whether Pinocchio can be imported."""
    return pin is not None


class PinocchioReference:
    """Pinocchio's rigid-body algorithms on the platform of one robot.

    Parameters
    ----------
    spec : RobotSpec
        The robot (mass, com, inertia, gravity are used).
    """

    def __init__(self, spec: object) -> None:
        if pin is None:
            raise ImportError(f"Pinocchio is not installed ({INSTALL})")
        model = pin.Model()
        trans = model.addJoint(0, pin.JointModelTranslation(), pin.SE3.Identity(), "position")
        orient = model.addJoint(
            trans, pin.JointModelSphericalZYX(), pin.SE3.Identity(), "orientation"
        )
        inertia = pin.Inertia(
            float(spec.mass),  # type: ignore[attr-defined]
            np.asarray(spec.com, dtype=float),  # type: ignore[attr-defined]
            np.asarray(spec.inertia, dtype=float),  # type: ignore[attr-defined]
        )
        model.appendBodyToJoint(orient, inertia, pin.SE3.Identity())
        gravity = pin.Motion(np.asarray(spec.gravity, dtype=float), np.zeros(3))  # type: ignore[attr-defined]
        model.gravity = gravity
        self.model = model
        self.data = model.createData()

        # The same body on Translation + RZ + RY + RX: the same coordinates [x, y, z, psi,
        # phi, theta], and computeCoriolisMatrix is right for these 1-DOF joints (README).
        chain = pin.Model()
        parent = chain.addJoint(0, pin.JointModelTranslation(), pin.SE3.Identity(), "position")
        for axis, joint in (("z", pin.JointModelRZ()), ("y", pin.JointModelRY())):
            parent = chain.addJoint(parent, joint, pin.SE3.Identity(), f"rotation_{axis}")
        parent = chain.addJoint(parent, pin.JointModelRX(), pin.SE3.Identity(), "rotation_x")
        chain.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        chain.gravity = gravity
        self.chain = chain
        self.chain_data = chain.createData()

    @staticmethod
    def to_pin(vec: np.ndarray) -> np.ndarray:
        """Our [x, y, z, theta, phi, psi] (or rates) -> Pinocchio's [x, y, z, psi, phi, theta]."""
        return np.asarray(vec, dtype=float)[PERMUTATION]

    @staticmethod
    def from_pin(vec: np.ndarray) -> np.ndarray:
        """A Pinocchio generalised vector back to our ordering (the permutation is an
        involution)."""
        return np.asarray(vec, dtype=float)[PERMUTATION]

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) from crba (upper triangle filled to a symmetric matrix), our ordering."""
        m = pin.crba(self.model, self.data, self.to_pin(q))
        m = np.triu(m) + np.triu(m, 1).T
        return m[np.ix_(PERMUTATION, PERMUTATION)]

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q) from computeGeneralizedGravity, our ordering."""
        return self.from_pin(pin.computeGeneralizedGravity(self.model, self.data, self.to_pin(q)))

    def coriolis_qd(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, q') q' = rnea(q, q', 0) - G(q), our ordering."""
        qp, vp = self.to_pin(q), self.to_pin(qd)
        bias = pin.rnea(self.model, self.data, qp, vp, np.zeros(6))
        grav = pin.computeGeneralizedGravity(self.model, self.data, qp)
        return self.from_pin(bias - grav)

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, q') from computeCoriolisMatrix of the Translation + RZ + RY + RX chain, our
        ordering. (On the SphericalZYX joint it is wrong: see
        :meth:`spherical_coriolis_matrix`.)"""
        c = pin.computeCoriolisMatrix(self.chain, self.chain_data, self.to_pin(q), self.to_pin(qd))
        return np.asarray(c)[np.ix_(PERMUTATION, PERMUTATION)]

    def spherical_coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """computeCoriolisMatrix of the Translation + SphericalZYX model, our ordering.

        In Pinocchio 3.x-4.x its product with q' does not equal rnea(q, q', 0) - gravity for
        this joint (verification/README.md, "Pinocchio"); kept to document that finding.
        """
        c = pin.computeCoriolisMatrix(self.model, self.data, self.to_pin(q), self.to_pin(qd))
        return np.asarray(c)[np.ix_(PERMUTATION, PERMUTATION)]
