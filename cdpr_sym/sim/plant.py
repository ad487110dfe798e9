"""The plant: the robot's true dynamics, integrated by fixed-step RK4 under zero-order hold.

Without drums, q'' = M^-1 (H^T W f - C q' - G) (eq 23). With the ``[winch]`` table acting
(NOTES.md, eqs 28-29 corrected), each drum obeys u_i = N_z theta_i'' + C theta_i' + r f_i with
l_i' = -r theta_i'. The controller commands the motor torque u_i = r f_cmd,i for the tension
f_cmd,i it wants, ignoring the drum, so the cable actually pulls with
f_i = f_cmd,i + (N_z / r^2) l_i'' + (C / r^2) l_i', and with D = dL/dq = J H the platform obeys

    (M + (N_z/r^2) D^T D) q'' = -D^T f_cmd - (N_z/r^2) D^T D' q' - (C/r^2) D^T D q' - C q' - G.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from cdpr_sym.model import CdprModel


class Plant:
    """RK4 step of the true dynamics as one casadi.Function.

    Parameters
    ----------
    model : CdprModel
        The true model (the robot file's values).
    winch : bool
        Let the drums' inertia and damping act (needs the robot's ``[winch]`` table).
    """

    def __init__(self, model: CdprModel, winch: bool = False) -> None:
        spec = model.spec
        if winch and spec.winch is None:
            raise ValueError(f"robot {spec.name} has no [winch] table")
        self.model = model
        self.winch = winch
        sym, ex = model.symbols, model.expressions
        q, qd, f = sym["q"], sym["qd"], sym["f"]
        if winch:
            assert spec.winch is not None
            k_n = spec.winch.inertia / spec.winch.radius**2
            k_c = spec.winch.damping / spec.winch.radius**2
            d = ex["dL_dq"]
            d_dot_qd = ca.jtimes(d @ qd, q, qd)
            mass = ex["M"] + k_n * d.T @ d
            rhs = -d.T @ f - k_n * d.T @ d_dot_qd - k_c * d.T @ (d @ qd) - ex["C_qd"] - ex["G"]
            qdd = ca.solve(mass, rhs)
        else:
            qdd = ca.substitute(ex["qdd"], sym["w_ext"], ca.DM.zeros(6))
        x = ca.vertcat(q, qd)
        ode = ca.Function("ode", [x, f], [ca.vertcat(qd, qdd)])
        dt = ca.SX.sym("dt")
        k1 = ode(x, f)
        k2 = ode(x + dt / 2 * k1, f)
        k3 = ode(x + dt / 2 * k2, f)
        k4 = ode(x + dt * k3, f)
        x_next = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.ode = ode
        self.step_function = ca.Function("rk4", [x, f, dt], [x_next], ["x", "f", "dt"], ["x_next"])

    def step(self, x: np.ndarray, f: np.ndarray, dt: float) -> np.ndarray:
        """State [q; q'] after one RK4 step of length dt with tensions f held constant."""
        return np.array(self.step_function(x, f, dt)).ravel()
