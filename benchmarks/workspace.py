"""Workspace per pose on IPAnema 2 over CASPR's grid: python benchmarks/workspace.py

Grid: x -4..4, y -3..3 step 0.1 m, z = 2, 3, 4 m, orientation 0 (14,823 poses), the static
wrench-feasible criterion (gravity held with 0 <= f <= 200 N) and wrench closure. Rows:

* fast, 1 process / all cores: :func:`cdpr_sym.tension.workspace.compute` (wall time of the
  whole call: grid, W(q), w_c, the dual active-set solver, the pool);
* C ``ipanema2_tension`` at rest, one batch call (single core);
* per-pose references on a random subset of the grid: cvxpy + Clarabel, and LP feasibility
  (scipy linprog, HiGHS).

CASPR's paper reports 6 to 31 ms per pose for this grid (not measured here). Before timing,
the run checks that the fast verdicts equal the reference, LP and C verdicts on the subset
(C on the whole grid) and prints the result. Target: <= 10 us per pose.

Options: --subset N (default 500), --repeat R (best of R, default 3).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import linprog

from cdpr_sym.robot import load_robot
from cdpr_sym.tension import TensionSolver, problem, workspace
from cdpr_sym.tension.csolver import CTension


def best_of(repeat: int, fun):  # noqa: ANN001, ANN201
    best, out = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fun()
        best = min(best, time.perf_counter() - start)
    return best, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--subset", type=int, default=500)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    spec = load_robot("ipanema2")
    x = np.round(np.linspace(-4, 4, 81), 12)
    y = np.round(np.linspace(-3, 3, 61), 12)
    z = np.array([2.0, 3.0, 4.0])
    poses = workspace.grid_poses(x, y, z, [0, 0, 0])
    n = poses.shape[0]
    cores = os.cpu_count() or 1

    rows = []
    results = {}
    for criterion in workspace.CRITERIA:
        for procs in (1, cores):
            t, res = best_of(
                args.repeat,
                lambda c=criterion, p=procs: workspace.compute(
                    spec, x, y, z, criterion=c, processes=p
                ),
            )
            results[(criterion, procs)] = res
            rows.append(
                (criterion, f"fast, {procs} process{'es' if procs > 1 else ''}", t / n, res)
            )
    assert np.array_equal(
        results[("wrench-feasible", 1)].inside, results[("wrench-feasible", cores)].inside
    )
    feasible = results[("wrench-feasible", 1)].inside

    with tempfile.TemporaryDirectory() as tmp:
        ctension = CTension(spec, folder=Path(tmp))
        t_c, c_out = best_of(args.repeat, lambda: ctension.solve(poses, None, None, None))
    assert np.array_equal(c_out[0] == 0, feasible), "C and numpy verdicts differ"
    rows.append(("wrench-feasible", "C ipanema2_tension at rest, 1 core", t_c / n, None))

    rng = np.random.default_rng(0)
    sub = rng.choice(n, size=min(args.subset, n), replace=False)
    ref = TensionSolver(spec, method="reference")
    t_ref, ref_res = best_of(1, lambda: ref.solve(poses[sub]))
    assert np.array_equal(ref_res.optimal, feasible[sub]), "reference verdicts differ"
    w_mat = problem.wrench_matrices(spec, poses[sub])
    w_c = problem.static_wrench(spec, poses[sub])
    bounds = list(zip(spec.fmin, spec.fmax, strict=True))

    def lp_all() -> np.ndarray:
        return np.array(
            [
                linprog(np.zeros(8), A_eq=w, b_eq=b, bounds=bounds, method="highs").status == 0
                for w, b in zip(w_mat, w_c, strict=True)
            ]
        )

    t_lp, lp = best_of(1, lp_all)
    assert np.array_equal(lp, feasible[sub]), "LP verdicts differ"
    rows.append(
        (
            "wrench-feasible",
            f"reference cvxpy + Clarabel ({sub.size} poses)",
            t_ref / sub.size,
            None,
        )
    )
    rows.append(
        ("wrench-feasible", f"LP feasibility, HiGHS ({sub.size} poses)", t_lp / sub.size, None)
    )
    print(
        f"  {n} poses: {int(feasible.sum())} wrench-feasible "
        f"({100 * feasible.mean():.2f} %), {results[('wrench-closure', 1)].count} wrench-closure; "
        f"verdicts equal: fast = C on all, fast = reference = LP on {sub.size}",
        file=sys.stderr,
    )

    t_base = t_ref / sub.size
    print(
        "\nWorkspace of IPAnema 2 on CASPR's grid (x -4..4, y -3..3 step 0.1, z = 2, 3, 4: "
        f"{n} poses), microseconds per pose; ratio = reference per pose / method\n"
    )
    print("| criterion | method | us/pose | ratio |\n|---|---|---|---|")
    for criterion, label, t, _ in rows:
        print(f"| {criterion} | {label} | {1e6 * t:.2f} | {t_base / t:.0f}x |")
    print("| wrench-feasible | CASPR (paper, not measured) | 6000 to 31000 | - |")


if __name__ == "__main__":
    main()
