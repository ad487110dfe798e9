"""The RNAC on a SISO plant phi'' = f(phi, phi') + u: the proof's Lyapunov function and the
H-infinity bound of eq (49), and the controller's equations against a numpy re-derivation."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_sym.control import RNAC, RNACGains
from cdpr_sym.robust import check_design, hinf_bound

DT = 1e-3


def paper_design(**changes) -> tuple[RNACGains, np.ndarray]:
    gains = RNACGains(**changes)
    design = check_design(
        gains.k1, gains.k2, gains.kappa, gains.rho2, gains.Q, lmi=False, rho_min=False
    )
    assert design.holds
    return gains, design.P


def phi_of(e: np.ndarray, rnac: RNAC) -> np.ndarray:
    """Phi_k = exp(-sum_i s_ik^2 (x_i - m_ik)^2) by numpy, from the controller's parameters."""
    _, m, s = rnac.split(rnac.theta)
    m, s = m.reshape(-1, 2), s.reshape(-1, 2)  # one loop: (l, n)
    return np.exp(-np.sum(s**2 * (e[None, :] - m) ** 2, axis=1))


def run_siso(rnac: RNAC, f, phi_m, seconds: float):
    """RK4 on phi'' = f(phi, phi', t) + u with u held over each period (ZOH).

    Returns the times, the errors e (N+1, 2), the weights before each step (N+1, l) and the
    value of f at each step (N,).
    """
    steps = int(round(seconds / DT))
    x = np.array([0.0, 0.0])
    errors, weights, fvals = [], [], []
    for k in range(steps + 1):
        t = k * DT
        r, rd, rdd = phi_m(t)
        e = np.array([r - x[0], rd - x[1]])
        errors.append(e)
        weights.append(rnac.weights[0].copy())
        if k == steps:
            break
        fvals.append(f(x, t))
        u = rnac.acceleration(x[:1], x[1:], [r], [rd], [rdd], DT)[0]

        def rhs(y, tt, u=u):
            return np.array([y[1], f(y, tt) + u])

        k1 = rhs(x, t)
        k2 = rhs(x + DT / 2 * k1, t + DT / 2)
        k3 = rhs(x + DT / 2 * k2, t + DT / 2)
        k4 = rhs(x + DT * k3, t + DT)
        x = x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.arange(steps + 1) * DT, np.array(errors), np.array(weights), np.array(fvals)


def reference(t: float) -> tuple[float, float, float]:
    return np.sin(t), np.cos(t), -np.sin(t)


@pytest.mark.parametrize(
    "network",
    [
        {},
        {"input_scale": (0.02, 0.3), "initial_weights": "paper"},
        {"neurons": 1, "constant": True},
    ],
)
def test_controller_equations_match_a_numpy_rederivation(network: dict) -> None:
    """u of eqs 51-59 and the Euler step of eqs 56-58, recomputed here from the closed forms;
    with the input scaled (the network sees e / s) and with one constant neuron (Phi = 1, its
    centre and width standing still, f^ = w: a pure integrator of e^T P B_m)."""
    gains, P = paper_design(**network)
    rnac = RNAC(P, gains, loops=1, seed=3)
    scale = np.asarray(gains.input_scale)
    if gains.constant:
        assert np.all(rnac.split(rnac.theta)[2] == 0)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, qd, r, rd, rdd = rng.normal(size=5) * 0.3
        e = np.array([r - q, rd - qd])
        w, m, s = (a.reshape(-1) for a in rnac.split(rnac.theta))
        mm, ss = m.reshape(-1, 2), s.reshape(-1, 2)
        diff = (e / scale)[None, :] - mm
        phi = np.exp(-np.sum(ss**2 * diff**2, axis=1))
        epb = P[1, 0] * e[0] + P[1, 1] * e[1]
        u_expected = -w @ phi + rdd + gains.k2 * e[1] + gains.k1 * e[0] + epb / gains.kappa
        aw = 2 * ss**2 * diff * (phi * w)[:, None]
        bw = -2 * ss * diff**2 * (phi * w)[:, None]
        w_next = w - DT * gains.eta1 * epb * phi
        m_next = m - DT * gains.eta2 * epb * aw.ravel()
        s_next = s - DT * gains.eta3 * epb * bw.ravel()
        u = rnac.acceleration(np.array([q]), np.array([qd]), [r], [rd], [rdd], DT)[0]
        assert u == pytest.approx(u_expected, rel=1e-13, abs=1e-15)
        w2, m2, s2 = (a.reshape(-1) for a in rnac.split(rnac.theta))
        np.testing.assert_allclose(w2, w_next, rtol=1e-13, atol=1e-16)
        np.testing.assert_allclose(m2, m_next, rtol=1e-13, atol=1e-16)
        np.testing.assert_allclose(s2, s_next, rtol=1e-13, atol=1e-16)
        if gains.constant:
            assert phi == pytest.approx([1.0]) and np.array_equal(m2, m) and np.array_equal(s2, s)


def test_lyapunov_function_does_not_increase_when_f_is_representable() -> None:
    """With f = w*^T Phi(e) (eps = 0) and the weight law (56) alone, the proof's
    V = 1/2 e^T P e + 1/(2 eta1) |w - w*|^2 has V' = -1/2 e^T Q e - (B^T P e)^2 / (2 rho^2) <= 0.
    Sampled at 1 ms with Euler updates and ZOH, V may rise by O(dt^2) per step only."""
    gains, P = paper_design(eta2=0.0, eta3=0.0, centre_span=1.0)
    rnac = RNAC(P, gains, loops=1, seed=1)
    w_star = np.array([0.5, -1.0, 2.0, 1.5, -0.5, 1.0, 0.3])

    def f(x, t):
        r, rd, _ = reference(t)
        return float(w_star @ phi_of(np.array([r - x[0], rd - x[1]]), rnac))

    _, errors, weights, _ = run_siso(rnac, f, reference, 20.0)
    wt = weights - w_star
    v = 0.5 * np.einsum("ki,ij,kj->k", errors, P, errors) + 0.5 / gains.eta1 * np.sum(wt**2, 1)
    rises = np.diff(v)
    assert v[-1] < 0.2 * v[0], f"V fell only from {v[0]:.4g} to {v[-1]:.4g}"
    # O(dt^2) discretisation: per-step rise bounded by 1e-6 * V(0) (dt^2 = 1e-6)
    assert rises.max() <= 1e-6 * v[0], f"V rose by {rises.max():.3g} in one step (V0 {v[0]:.3g})"


def test_hinf_bound_of_eq_49_holds_for_an_unrepresentable_f() -> None:
    """f = 2 sin(phi) + 0.5 phi' + 1 is not a network output: with w* = 0, eps = f and
    int e^T Q e <= e(0)^T P e(0) + (1/eta1) |w(0)|^2 + rho^2 int eps^2 (eq 49, learning rate
    in place of the paper's 1/kappa). The initial error is non-zero (reference sin(t) + 0.2)."""
    gains, P = paper_design(eta2=0.0, eta3=0.0)
    rnac = RNAC(P, gains, loops=1, seed=2)
    w0 = rnac.weights[0].copy()

    def ref(t):
        return np.sin(t) + 0.2, np.cos(t), -np.sin(t)

    def f(x, t):
        return 2.0 * np.sin(x[0]) + 0.5 * x[1] + 1.0

    _, errors, _, fvals = run_siso(rnac, f, ref, 20.0)
    e_q_e = np.einsum("ki,ij,kj->k", errors, gains.Q, errors)
    lhs = np.sum(0.5 * (e_q_e[1:] + e_q_e[:-1])) * DT
    bound = hinf_bound(P, errors[0], gains.rho2, float(np.sum(fvals**2) * DT), [w0], [gains.eta1])
    assert lhs <= bound.total, f"int e^T Q e = {lhs:.4g} > bound {bound.total:.4g}"
    assert bound.initial_error_term == pytest.approx(errors[0] @ P @ errors[0], rel=1e-12)


def test_learning_reduces_the_error_of_a_constant_disturbance() -> None:
    """f = -1.96 (20 % gravity error): the frozen network keeps a static error of
    1.96 / (k1 + p21/kappa); the learning one removes it."""
    gains, P = paper_design()
    static = 1.96 / (gains.k1 + P[1, 0] / gains.kappa)

    def f(x, t):
        return -1.96

    def ref(t):
        return 0.0, 0.0, 0.0

    _, e_learn, _, _ = run_siso(RNAC(P, gains, loops=1), f, ref, 20.0)
    _, e_frozen, _, _ = run_siso(RNAC(P, gains.frozen(), loops=1), f, ref, 20.0)
    assert e_frozen[-1, 0] == pytest.approx(static, rel=1e-3)
    assert abs(e_learn[-1, 0]) < 1e-3 * static, (e_learn[-1, 0], static)
