"""The whole robot as a MuJoCo model: MuJoCo's tendon lengths, Jacobians and accelerations.

The MJCF is the one ``cdpr-sym export --format mjcf`` writes (:func:`cdpr_sym.interop.mjcf.mjcf`,
re-exported here as :func:`mjcf`; its docstring describes the layout): one implementation for
the exporter and for the checks. The tension actuators are limited to the negated tension
limits [-fmax, -fmin]; the checks draw tensions inside [fmin, fmax], so no control is clamped.

Conventions of the free joint (checked numerically in the tests): qpos = [c; quaternion
(w, x, y, z)], qvel = [c' (world frame); omega_body = R^T omega_world]. Hence, with
t = [c'; omega_world] our twist: qvel = blkdiag(I, R^T) t, and a tendon Jacobian ``ten_J``
(d length / d qvel) equals J blkdiag(I, R).

Cable tensions are applied through the tendon actuators with ``ctrl = -f``: an actuator force u
on a tendon gives the generalised force ten_J^T u, and a cable of tension f pulls its attachment
towards its anchor, i.e. against the tendon's lengthening, so u = -f. The external wrench
w_ext (force, moment about c, base frame) goes to ``xfrc_applied``, which MuJoCo applies at the
body's centre of mass: the moment is moved from c to the CoM, n_com = n_c + (c - p_com) x F.

Accelerations come from ``mj_forward`` (qacc): no time step or integrator is involved.
Euler rates map as omega_world = P theta', omega_body = R^T P theta', and the derivative
omega_world' = R omega_body' (the R' omega_body term is omega x omega = 0), so
theta'' = P^-1 (R omega_body' - P' theta').
"""

from __future__ import annotations

import numpy as np

from cdpr_sym.interop.mjcf import mjcf
from verification import frames

try:
    import mujoco
except ImportError:  # pragma: no cover - exercised only where mujoco is absent
    mujoco = None

INSTALL = "pip install mujoco"


def available() -> bool:
    """Whether MuJoCo can be imported."""
    return mujoco is not None


class MujocoReference:
    """MuJoCo's view of one robot: tendon lengths, tendon Jacobians and accelerations.

    Parameters
    ----------
    spec : RobotSpec
        The robot.
    """

    def __init__(self, spec: object) -> None:
        if mujoco is None:
            raise ImportError(f"MuJoCo is not installed ({INSTALL})")
        self.spec = spec
        self.model = mujoco.MjModel.from_xml_string(mjcf(spec))
        self.data = mujoco.MjData(self.model)
        self.body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "platform")

    def set_state(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Set qpos and qvel from our pose and Euler rates."""
        q = np.asarray(q, dtype=float)
        rot = frames.rotation(q)
        self.data.qpos[:] = np.concatenate([q[0:3], frames.quaternion(rot)])
        if qd is None:
            self.data.qvel[:] = 0.0
        else:
            qd = np.asarray(qd, dtype=float)
            omega_body = rot.T @ frames.euler_rate_matrix(q) @ qd[3:6]
            self.data.qvel[:] = np.concatenate([qd[0:3], omega_body])
        self.data.ctrl[:] = 0.0
        self.data.xfrc_applied[:] = 0.0

    def lengths(self, q: np.ndarray) -> np.ndarray:
        """Tendon lengths (mj_kinematics + mj_tendon through mj_fwdPosition)."""
        self.set_state(q)
        mujoco.mj_fwdPosition(self.model, self.data)
        return np.array(self.data.ten_length, dtype=float)

    def tendon_jacobian(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's tendon Jacobian d length / d qvel, m x 6 (free-joint coordinates)."""
        self.set_state(q)
        mujoco.mj_fwdPosition(self.model, self.data)
        return np.array(self.data.ten_J, dtype=float).reshape(self.model.ntendon, self.model.nv)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """The cable Jacobian in our twist coordinates: ten_J blkdiag(I, R^T)."""
        return self.tendon_jacobian(q) @ frames.block_twist(frames.rotation(q).T)

    def forward_dynamics(
        self, q: np.ndarray, qd: np.ndarray, f: np.ndarray, w_ext: np.ndarray | None = None
    ) -> np.ndarray:
        """Our q'' from MuJoCo's qacc under tensions ``f`` and the external wrench ``w_ext``."""
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        self.set_state(q, qd)
        self.data.ctrl[:] = -np.asarray(f, dtype=float)
        if w_ext is not None:
            mujoco.mj_kinematics(self.model, self.data)
            w = np.asarray(w_ext, dtype=float)
            p_com = self.data.xipos[self.body]
            torque = w[3:6] + np.cross(q[0:3] - p_com, w[0:3])
            self.data.xfrc_applied[self.body] = np.concatenate([w[0:3], torque])
        mujoco.mj_forward(self.model, self.data)
        acc = np.array(self.data.qacc, dtype=float)
        rot = frames.rotation(q)
        p_mat = frames.euler_rate_matrix(q)
        omega_world_dot = rot @ acc[3:6]
        rates_dd = np.linalg.solve(
            p_mat, omega_world_dot - frames.euler_rate_matrix_dot(q, qd) @ qd[3:6]
        )
        return np.concatenate([acc[0:3], rates_dd])
