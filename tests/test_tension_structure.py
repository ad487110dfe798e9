"""Structure of W: rank, kernel basis and W^+ (eqs 14-15), wrench closure for any m."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_sym.robot import RobotSpec, load_robot
from cdpr_sym.tension import problem, structure


def robot_with(m: int, seed: int) -> RobotSpec:
    """m anchors 2.5 m from (0, 0, 1) in random directions, attachments 0.3 m from c in
    random directions (seeds picked so that closure holds at some poses and not at others)."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(m, 3))
    v = rng.normal(size=(m, 3))
    return RobotSpec(
        name=f"r{m}",
        description="",
        gravity=np.array([0.0, 0.0, -9.81]),
        mass=10.0,
        com=np.zeros(3),
        inertia=np.eye(3),
        home=np.array([0.0, 0.0, 1.0, 0, 0, 0]),
        anchors=np.array([0, 0, 1.0]) + 2.5 * u / np.linalg.norm(u, axis=1, keepdims=True),
        attachments=0.3 * v / np.linalg.norm(v, axis=1, keepdims=True),
        fmin=np.full(m, 1.0),
        fmax=np.full(m, 500.0),
    )


SEEDS = {7: 105, 8: 36, 12: 2}


def poses(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.hstack(
        [rng.uniform([-0.5, -0.5, 0.5], [0.5, 0.5, 1.5], (n, 3)), rng.uniform(-0.4, 0.4, (n, 3))]
    )


def test_kernel_pseudo_inverse_and_decomposition() -> None:
    spec = load_robot("ipanema1")
    w_mat = problem.wrench_matrices(spec, poses(1, 0))[0]
    st = structure.analyse(w_mat)
    assert st.rank == 6 and not st.singular
    assert st.kernel.shape == (8, 2)
    np.testing.assert_allclose(w_mat @ st.kernel, 0.0, atol=1e-14)
    np.testing.assert_allclose(st.kernel.T @ st.kernel, np.eye(2), atol=1e-14)
    np.testing.assert_allclose(st.pseudo_inverse, np.linalg.pinv(w_mat), atol=1e-12)
    np.testing.assert_allclose(
        st.pseudo_inverse, w_mat.T @ np.linalg.inv(w_mat @ w_mat.T), atol=1e-12
    )  # the paper's K^+ = K^T (K K^T)^-1
    w = np.array([10.0, -5, 100, 1, 2, -3])
    fp = st.particular(w)
    np.testing.assert_allclose(w_mat @ fp, w, atol=1e-12)
    z = np.array([3.0, -7.0])
    np.testing.assert_allclose(w_mat @ (fp + st.kernel @ z), w, atol=1e-12)
    assert structure.rank(w_mat) == 6
    assert structure.kernel_basis(w_mat).shape == (8, 2)


def test_rank_deficient_matrix() -> None:
    w_mat = np.zeros((6, 8))
    w_mat[2] = 1.0
    w_mat[0, :4] = 1.0
    st = structure.analyse(w_mat)
    assert st.rank == 2 and st.singular
    assert st.kernel.shape == (8, 6)
    np.testing.assert_allclose(w_mat @ st.kernel, 0.0, atol=1e-14)
    assert structure.singular(w_mat[None])[0]
    assert not structure.wrench_closure_lp(w_mat)
    assert not structure.wrench_closure(w_mat[None])[0]


@pytest.mark.parametrize("m", [7, 8, 12])
def test_fast_closure_equals_lp(m: int) -> None:
    spec = robot_with(m, seed=SEEDS[m])
    w_mat = problem.wrench_matrices(spec, poses(150, 0))
    fast = structure.wrench_closure(w_mat)
    lp = np.array([structure.wrench_closure_lp(w) for w in w_mat])
    np.testing.assert_array_equal(fast, lp)
    assert 0 < lp.sum() < 150, lp.sum()


def test_same_sign_kernel_test_for_seven_cables() -> None:
    """For m = n + 1 = 7 the paper's test and positive spanning agree."""
    spec = robot_with(7, seed=SEEDS[7])
    w_mat = problem.wrench_matrices(spec, poses(200, 5))
    same = np.array([structure.same_sign_kernel(w) for w in w_mat])
    np.testing.assert_array_equal(same, structure.wrench_closure(w_mat))
    assert 0 < same.sum() < 200
    with pytest.raises(ValueError, match="7 cables"):
        structure.same_sign_kernel(np.ones((6, 8)))


def test_closure_of_the_fully_constrained_ipanema1_at_home() -> None:
    """IPAnema 1 at home: the symmetric W has W 1 = 0, so f = 1 > 0 is in the kernel."""
    spec = load_robot("ipanema1")
    w_mat = problem.wrench_matrices(spec, spec.home)
    np.testing.assert_allclose(w_mat[0] @ np.ones(8), 0.0, atol=1e-14)
    assert structure.wrench_closure(w_mat)[0]
    assert structure.wrench_closure_lp(w_mat[0])
    # a suspended robot is never wrench-closure: all cables pull upwards
    caroca = load_robot("caroca")
    assert not structure.wrench_closure(problem.wrench_matrices(caroca, caroca.home))[0]
