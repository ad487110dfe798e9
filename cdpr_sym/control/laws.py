"""Control laws of the closed loop as casadi.Functions with one signature.

Every law maps the measured state and the reference to the wrench the cables must supply,
w_c = H^-T Q_cmd (DESIGN.md), and the wrench matrix W at the measured pose:

    (q, qd, q_ref, qd_ref, qdd_ref, theta, dt) -> (w_c, W, theta_next)

with theta the RNAC network's parameters (carried through unchanged by the other laws).

- ``rnac``: the RNAC acceleration u (eqs 51-59) through the controller's nominal model,
  Q_cmd = M^(q) u + C^(q, q') q' + G^(q) (the paper's "inaccurate model"), or Q_cmd = M_nom u
  with a constant diagonal M_nom when ``model="none"``;
- ``rnac-frozen``: the same with all learning rates 0 (what the adaptation adds);
- ``pd``: joint-space PD with gravity compensation from the nominal model (the paper's
  ref [9]), Q_cmd = diag(M^(home)) (k_p e + k_d e') + G^(q);
- ``ctc``: computed torque with the exact model, Q_cmd = M (q_m'' + k_d e' + k_p e) + C q' + G.

PD and CTC use the RNAC's fixed linear feedback, k_p = k1 + p_21/kappa and
k_d = k2 + p_22/kappa (u_CP's gains plus u_R's), so that the comparison isolates what the
network and the model add.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from cdpr_sym.control.rnac import RNAC, RNACGains
from cdpr_sym.model import CdprModel

CONTROLLERS = ["rnac", "pd", "ctc", "rnac-frozen"]
LAW_INPUTS = ["q", "qd", "q_ref", "qd_ref", "qdd_ref", "theta", "dt"]
LAW_OUTPUTS = ["w_c", "W", "theta_next"]


@dataclass
class ControlLaw:
    """A control law: its Function and the initial network parameters.

    Attributes
    ----------
    name : str
        One of :data:`CONTROLLERS`.
    function : casadi.Function
        ``(q, qd, q_ref, qd_ref, qdd_ref, theta, dt) -> (w_c, W, theta_next)``.
    theta0 : numpy.ndarray
        Initial network parameters (RNAC) or a one-element placeholder.
    rnac : RNAC or None
        The RNAC behind the law, for its parameter layout.
    """

    name: str
    function: ca.Function
    theta0: np.ndarray
    rnac: RNAC | None = None


def linear_gains(gains: RNACGains, P: np.ndarray) -> tuple[float, float]:
    """k_p = k1 + p_21/kappa and k_d = k2 + p_22/kappa: the RNAC's fixed linear feedback."""
    return gains.k1 + P[1, 0] / gains.kappa, gains.k2 + P[1, 1] / gains.kappa


def _terms(model: CdprModel, q: ca.SX, qd: ca.SX) -> dict[str, ca.SX]:
    """M, C q', G, H^-T and W of ``model`` at the symbols q, qd (its functions inlined)."""
    fn = model.functions
    p_inv = ca.inv(fn["euler_rate_matrix"](q))
    return {
        "M": fn["mass_matrix"](q),
        "C_qd": fn["coriolis_qd"](q, qd),
        "G": fn["gravity"](q),
        "H_inv_T": ca.diagcat(ca.SX.eye(3), p_inv.T),
        "W": fn["wrench_matrix"](q),
    }


def build_law(
    name: str,
    nominal: CdprModel,
    exact: CdprModel,
    gains: RNACGains,
    P: np.ndarray,
    *,
    model: str = "nominal",
    rbf_input: str = "error",
    seed: int = 0,
) -> ControlLaw:
    """The control law ``name`` for a robot.

    Parameters
    ----------
    name : str
        ``rnac``, ``rnac-frozen``, ``pd`` or ``ctc``.
    nominal : CdprModel
        The controller's model (possibly wrong: see ``simulate --mismatch``).
    exact : CdprModel
        The true model (used by ``ctc`` only).
    gains : RNACGains
        Design values.
    P : numpy.ndarray
        Solution of eq (60) for those gains.
    model : {"nominal", "none"}
        ``none``: the RNAC without a model, Q_cmd = M_nom u.
    rbf_input : {"error", "state"}
        The network's input: the error (eq 53) or [q_j, q_j'].
    seed : int
        Seed of the initial weights.
    """
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r} (expected one of {', '.join(CONTROLLERS)})")
    if rbf_input not in ("error", "state"):
        raise ValueError(f"rbf_input must be 'error' or 'state', got {rbf_input!r}")
    if model not in ("nominal", "none"):
        raise ValueError(f"model must be 'nominal' or 'none', got {model!r}")
    home = nominal.spec.home
    q, qd = ca.SX.sym("q", 6), ca.SX.sym("qd", 6)
    q_ref, qd_ref, qdd_ref = ca.SX.sym("q_ref", 6), ca.SX.sym("qd_ref", 6), ca.SX.sym("qdd_ref", 6)
    dt = ca.SX.sym("dt")
    nom = _terms(nominal, q, qd)
    mass_diag = ca.DM(np.diag(nominal.mass_matrix(home)))
    kp, kd = linear_gains(gains, P)
    rnac = None
    if name in ("rnac", "rnac-frozen"):
        law_gains = gains.frozen() if name == "rnac-frozen" else gains
        offset = np.stack([home, np.zeros(6)], axis=1) if rbf_input == "state" else None
        rnac = RNAC(P, law_gains, loops=6, centre_offset=offset, seed=seed)
        theta = ca.SX.sym("theta", rnac.theta.size)
        e = ca.horzcat(q_ref - q, qd_ref - qd).T
        x = e if rbf_input == "error" else ca.horzcat(q, qd).T
        u, theta_next, _ = rnac.step_function(e, x, qdd_ref, theta, dt)
        if model == "none":
            force = mass_diag * u
        else:
            force = nom["M"] @ u + nom["C_qd"] + nom["G"]
        theta0 = rnac.theta
    else:
        theta = ca.SX.sym("theta", 1)
        theta_next = theta
        theta0 = np.zeros(1)
        if name == "pd":
            force = mass_diag * (kp * (q_ref - q) + kd * (qd_ref - qd)) + nom["G"]
        else:
            ex = _terms(exact, q, qd)
            u = qdd_ref + kd * (qd_ref - qd) + kp * (q_ref - q)
            force = ex["M"] @ u + ex["C_qd"] + ex["G"]
    function = ca.Function(
        f"law_{name.replace('-', '_')}",
        [q, qd, q_ref, qd_ref, qdd_ref, theta, dt],
        [nom["H_inv_T"] @ force, nom["W"], theta_next],
        LAW_INPUTS,
        LAW_OUTPUTS,
        {"cse": True},
    )
    return ControlLaw(name, function, theta0, rnac)
