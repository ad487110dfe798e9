"""The README's set-up commands match .ci/run, and its Python example runs and is right."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from cdpr_sym.robot import load_robot
from cdpr_sym.tension.solver import TensionSolver

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_readme_opens_with_the_two_commands_and_ci_runs_the_second() -> None:
    first_block = re.search(r"```sh\n(.*?)```", README, re.S).group(1).strip().splitlines()
    assert first_block == [
        "pip install '.[engines]' && cdpr-sym report --force",
        "pip install '.[test]' && python -m pytest",
    ]
    assert first_block[1] in (ROOT / ".ci" / "run").read_text()


def test_python_example_runs_and_its_answer_is_the_feasibility_boundary() -> None:
    """The example's z_max must separate feasible from infeasible heights, checked by the
    tension module's solver (an independent path: numpy W, w_c and the active-set QP)."""
    block = re.search(r"```python\n(.*?)```", README, re.S).group(1)
    done = subprocess.run(
        [sys.executable, "-c", block], capture_output=True, text=True, timeout=120, check=True
    )
    z_max = float(re.search(r"z = ([0-9.]+) m", done.stdout).group(1))
    assert "1.7935" in block and abs(z_max - 1.7935) < 5e-5, done.stdout
    solver = TensionSolver(load_robot("ipanema1"))
    q = np.zeros((2, 6))
    q[:, 2] = [z_max - 2e-3, z_max + 2e-3]
    result = solver.solve(q)
    names = [result.status_name(i) for i in range(2)]
    assert names == ["optimal", "infeasible"], names
