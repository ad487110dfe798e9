"""Per-pose time of the tension solvers, 8, 12 and 16 cables: python benchmarks/tension.py

Methods, all on the same W(q) and w_c (random states, fixed seed):

* reference: cvxpy + Clarabel, the problem built once with Parameters (DPP), one solve a pose;
* clarabel: Clarabel called directly, its matrices built per pose;
* fast: the dual active-set solver in numpy, the whole batch in one call;
* C qp: the same solver in C (``<name>_tension_qp_batch``), the whole batch in one call;
* C full: ``<name>_tension_batch`` from q, q', q'', w_ext (W and w_c by CasADi-generated C).

Ratios are reference time / method time, measured in this run. Before timing, the run checks
that fast, C and the references agree (verdicts; tensions to 1e-6 fmax) and prints the result.

Options: --poses N (batch size of fast and C, default 10000), --reference-poses N (default 300),
--repeat R (best of R for the batch methods, default 5).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from cdpr_sym.model import CdprModel
from cdpr_sym.robot import RobotSpec, load_robot
from cdpr_sym.tension import TensionSolver
from cdpr_sym.tension.csolver import CTension
from cdpr_sym.tension.reference import solve_clarabel
from cdpr_sym.timing import best_time


def ring_robot(m: int) -> RobotSpec:
    """An IPAnema-2-sized robot with m cables: m/2 anchors on a top ring (z = 5 m) and m/2 on
    a bottom ring (z = 1 m), 9 m x 7 m; attachments on rings of 0.5 m, crossed (the top cables
    at z = -0.25 m, the bottom ones at +0.25 m) and turned 25 degrees against their anchors
    so that the cables also carry moments."""
    half = m // 2
    ang = 2 * np.pi * (np.arange(half) + 0.5) / half
    anchors, attachments = [], []
    for z_a, z_b, twist in ((5.0, -0.25, 0.44), (1.0, 0.25, -0.44)):
        for a in ang:
            anchors.append([4.5 * np.cos(a), 3.5 * np.sin(a), z_a])
            attachments.append([0.5 * np.cos(a + twist), 0.5 * np.sin(a + twist), z_b])
    return RobotSpec(
        name=f"ring{m}",
        description=f"benchmark robot, {m} cables on two rings",
        gravity=np.array([0.0, 0.0, -9.81]),
        mass=10.0,
        com=np.zeros(3),
        inertia=np.eye(3),
        home=np.array([0.0, 0.0, 3.0, 0.0, 0.0, 0.0]),
        anchors=np.array(anchors),
        attachments=np.array(attachments),
        fmin=np.full(m, 0.0),
        fmax=np.full(m, 200.0),
    )


def states(spec: RobotSpec, n: int, seed: int = 1):  # noqa: ANN201
    """The states of tests/test_tension_agreement.py: pose box around home, random rates,
    accelerations and external wrench."""
    rng = np.random.default_rng(seed)
    half = 0.5 * np.ptp(spec.anchors, axis=0)
    q = spec.home + np.hstack(
        [half * [0.6, 0.6, 0.35] * rng.uniform(-1, 1, (n, 3)), rng.uniform(-0.25, 0.25, (n, 3))]
    )
    weight = spec.mass * 9.81
    qd, qdd = rng.normal(0, 0.3, (n, 6)), rng.normal(0, 1.0, (n, 6))
    w_ext = np.hstack([rng.normal(0, 0.25 * weight, (n, 3)), rng.normal(0, 0.05 * weight, (n, 3))])
    return q, qd, qdd, w_ext


def bench(spec: RobotSpec, n: int, n_ref: int, repeat: int, folder: Path) -> list[tuple]:
    model = CdprModel(spec)
    fast = TensionSolver(model)
    ref = TensionSolver(model, method="reference")
    q, qd, qdd, w_ext = states(spec, n)
    w_mat, w_c = fast.cable_wrench(q, qd, qdd, w_ext)
    obj = fast.objective
    ctension = CTension(spec, model=model, folder=folder)
    fmax = float(spec.fmax.max())

    # -- correctness in the same run --------------------------------------------------------
    res_fast = fast.solve_matrices(w_mat, w_c)
    c_status, c_f, _, _ = ctension.solve_qp(
        w_mat, w_c, spec.fmin, spec.fmax, obj.weights, obj.reference
    )
    assert np.array_equal(c_status, res_fast.status), "C and numpy verdicts differ"
    ok = res_fast.optimal
    assert np.abs(c_f[ok] - res_fast.tensions[ok]).max() <= 1e-9 * fmax
    sub = slice(0, n_ref)
    res_ref = ref.solve_matrices(w_mat[sub], w_c[sub])
    assert np.array_equal(res_ref.status, res_fast.status[sub]), "reference verdicts differ"
    both = res_ref.optimal
    err = np.abs(res_ref.tensions[both] - res_fast.tensions[sub][both]).max()
    assert err <= 1e-6 * fmax, err
    for k in range(min(n_ref, 50)):
        st, f = solve_clarabel(w_mat[k], w_c[k], spec.fmin, spec.fmax, obj.weights, obj.reference)
        assert st == res_ref.status[k]
    print(
        f"  {spec.name}: {n} states, {int(ok.sum())} feasible; C = numpy on all, reference "
        f"= fast on {n_ref} (max |df| {err:.1e} N)",
        file=sys.stderr,
    )

    # -- timing -----------------------------------------------------------------------------
    t_ref = best_time(lambda: ref.solve_matrices(w_mat[sub], w_c[sub]), 1) / n_ref

    def clarabel_all() -> None:
        for k in range(n_ref):
            solve_clarabel(w_mat[k], w_c[k], spec.fmin, spec.fmax, obj.weights, obj.reference)

    t_cla = best_time(clarabel_all, 1) / n_ref
    t_fast = best_time(lambda: fast.solve_matrices(w_mat, w_c), repeat) / n
    t_cqp = (
        best_time(
            lambda: ctension.solve_qp(w_mat, w_c, spec.fmin, spec.fmax, obj.weights, obj.reference),
            repeat,
        )
        / n
    )
    t_full = best_time(lambda: ctension.solve(q, qd, qdd, w_ext, "midpoint"), repeat) / n
    t_wc = best_time(lambda: fast.cable_wrench(q, qd, qdd, w_ext), repeat) / n
    rows = [
        ("reference (cvxpy + Clarabel)", t_ref),
        ("Clarabel direct", t_cla),
        ("fast, numpy batch", t_fast),
        ("fast, C (QP only)", t_cqp),
        ("C <name>_tension (W, w_c and QP)", t_full),
    ]
    out = [(spec.name, spec.num_cables, label, t, f"{t_ref / t:.0f}x") for label, t in rows]
    out.append(
        (spec.name, spec.num_cables, "(W, w_c from states, CasADi map, not timed above)", t_wc, "-")
    )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=10000)
    parser.add_argument("--reference-poses", type=int, default=300)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    robots = [load_robot("ipanema2"), ring_robot(12), ring_robot(16)]
    table = []
    with tempfile.TemporaryDirectory() as tmp:
        for spec in robots:
            table += bench(spec, args.poses, args.reference_poses, args.repeat, Path(tmp))
    print(
        f"\nTension distribution, midpoint objective, microseconds per pose "
        f"(batch {args.poses}, reference on {args.reference_poses}); ratio = reference / method\n"
    )
    print("| robot | m | method | us/pose | ratio |\n|---|---|---|---|---|")
    for name, m, label, t, ratio in table:
        print(f"| {name} | {m} | {label} | {1e6 * t:.2f} | {ratio} |")


if __name__ == "__main__":
    main()
