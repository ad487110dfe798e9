"""Finite-difference and identity checks on a model (anything with CdprModel's methods).

Each function takes the model and one state and returns ``(value, reference)``: two arrays that
must agree. :mod:`verification.checks` turns them into relative errors.

- :func:`length_rate`: L' by central differences of the lengths along q' vs J H q' (eq 9).
- :func:`mass_matrix_rate`: M' by central differences along q' vs C + C^T (the Christoffel C
  has M' - 2C skew-symmetric, which is the same statement).
- :func:`power_balance`: dE/dt by central differences along the motion vs the power of the
  applied wrench t . (W f + w_ext), with E = T + V: ties the sign of W to the energy.
- :func:`length_jacobian`: dL/dq by the model's automatic differentiation vs J H.
- :func:`coriolis_product`: C(q, q') q' vs the model's C_qd.
- :func:`wrench_matrix`: W vs -J^T.
- :func:`equation_of_motion`: M q'' + C q' + G vs H^T (W f + w_ext) with q'' the model's forward
  dynamics.
- :func:`energy_drift`: T + V along an RK4 run of the free motion (f = 0, w_ext = 0).
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Central-difference step, in units of the state (m, rad, s): the truncation error is
#: O(h^2) ~ 1e-10 and the rounding error O(eps / h) ~ 1e-11, both relative.
FD_STEP = 1e-5
#: RK4 step [s] and number of steps of the energy check (0.1 s of motion).
RK4_STEP = 1e-3
RK4_STEPS = 100


def length_rate(model: Any, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(L(q + h q') - L(q - h q')) / 2h and J(q) H(q) q'."""
    h = FD_STEP
    fd = (model.lengths(q + h * qd) - model.lengths(q - h * qd)) / (2 * h)
    return fd, model.jacobian(q) @ model.twist_map(q) @ qd


def mass_matrix_rate(model: Any, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(M(q + h q') - M(q - h q')) / 2h and C + C^T."""
    h = FD_STEP
    fd = (model.mass_matrix(q + h * qd) - model.mass_matrix(q - h * qd)) / (2 * h)
    c = model.coriolis(q, qd)
    return fd, c + c.T


def power_balance(
    model: Any, q: np.ndarray, qd: np.ndarray, f: np.ndarray, w_ext: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """dE/dt along (q', q'') by central differences, t . (W f + w_ext), and the gross power.

    The net power can nearly cancel (cables pulling against each other), so the error is
    measured against the gross power sum_i |f_i (W^T t)_i| + sum_j |t_j w_ext_j|, the third
    item.
    """
    h = FD_STEP
    qdd = model.forward_dynamics(q, qd, f, w_ext)
    fd = (model.energy(q + h * qd, qd + h * qdd) - model.energy(q - h * qd, qd - h * qdd)) / (2 * h)
    twist = model.twist_map(q) @ qd
    cable_powers = f * (model.wrench_matrix(q).T @ twist)
    external = twist * w_ext
    power = float(cable_powers.sum() + external.sum())
    gross = float(np.abs(cable_powers).sum() + np.abs(external).sum())
    return np.array([fd]), np.array([power]), gross


def length_jacobian(model: Any, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dL/dq (the model's ``length_jacobian`` Function) and J H."""
    dl_dq = np.array(model.functions["length_jacobian"](q))
    return dl_dq, model.jacobian(q) @ model.twist_map(q)


def coriolis_product(model: Any, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """C(q, q') q' from the matrix, and the model's C_qd."""
    return model.coriolis(q, qd) @ qd, model.coriolis_qd(q, qd)


def wrench_matrix(model: Any, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """W and -J^T."""
    return model.wrench_matrix(q), -model.jacobian(q).T


def equation_of_motion(
    model: Any, q: np.ndarray, qd: np.ndarray, f: np.ndarray, w_ext: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """M q'' + C q' + G with q'' from forward_dynamics, and H^T (W f + w_ext)."""
    qdd = model.forward_dynamics(q, qd, f, w_ext)
    lhs = model.mass_matrix(q) @ qdd + model.coriolis_qd(q, qd) + model.gravity(q)
    rhs = model.twist_map(q).T @ (model.wrench_matrix(q) @ f + w_ext)
    return lhs, rhs


def energy_drift(model: Any, q: np.ndarray, qd: np.ndarray) -> tuple[float, float]:
    """Largest |E(t) - E(0)| over an RK4 run of the free motion, and the largest kinetic
    energy T(t) on the run (the scale the drift is measured against).

    Free motion: no cable tension and no external wrench, under the robot's gravity, so
    E = T + V is conserved exactly by the equations of motion; RK4 adds a truncation error
    O(dt^4) per unit time.
    """
    m = len(model.lengths(q))
    zero_f, zero_w = np.zeros(m), np.zeros(6)

    def rhs(state: np.ndarray) -> np.ndarray:
        return np.concatenate(
            [state[6:], model.forward_dynamics(state[:6], state[6:], zero_f, zero_w)]
        )

    state = np.concatenate([q, qd])
    e0 = model.energy(q, qd)
    drift, t_max = 0.0, 0.0
    dt = RK4_STEP
    for _ in range(RK4_STEPS):
        k1 = rhs(state)
        k2 = rhs(state + dt / 2 * k1)
        k3 = rhs(state + dt / 2 * k2)
        k4 = rhs(state + dt * k3)
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        energy = model.energy(state[:6], state[6:])
        kinetic = float(np.array(model.functions["kinetic_energy"](state[:6], state[6:])).item())
        drift = max(drift, abs(energy - e0))
        t_max = max(t_max, kinetic)
    return drift, t_max
