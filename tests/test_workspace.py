"""Workspaces: the fast grid evaluation against per-pose references, outputs, the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import linprog

from cdpr_sym.cli import main
from cdpr_sym.robot import load_robot
from cdpr_sym.tension import TensionSolver, problem, structure, workspace


def grid(spec, n: int = 7):  # noqa: ANN001, ANN201
    lo, hi = spec.anchors.min(axis=0), spec.anchors.max(axis=0)
    lo[2] = min(lo[2], 0.0)  # suspended robots: from the floor up to the anchors
    pad = 0.1 * (hi - lo)
    return [np.linspace(lo[k] - pad[k], hi[k] + pad[k], n) for k in range(3)]


@pytest.mark.parametrize("name", ["ipanema2", "cogiro"])
def test_wrench_feasible_matches_lp_and_reference(name: str) -> None:
    """Every grid pose: inside iff scipy linprog finds f with W f = H^-T G within the limits,
    and iff the cvxpy + Clarabel reference says optimal."""
    spec = load_robot(name)
    x, y, z = grid(spec)
    res = workspace.compute(spec, x, y, z, orientation=[0.05, -0.05, 0.1], processes=1)
    assert res.poses == 343 and 0 < res.count < 343
    poses = workspace.grid_poses(x, y, z, [0.05, -0.05, 0.1])
    np.testing.assert_allclose(res.points, poses[:, :3])
    w_mat = problem.wrench_matrices(spec, poses)
    w_c = problem.static_wrench(spec, poses)
    bounds = list(zip(spec.fmin, spec.fmax, strict=True))
    lp = np.array(
        [
            linprog(np.zeros(spec.num_cables), A_eq=w, b_eq=b, bounds=bounds).status == 0
            for w, b in zip(w_mat, w_c, strict=True)
        ]
    )
    np.testing.assert_array_equal(res.inside, lp)
    ref = TensionSolver(spec, method="reference").solve(poses)
    np.testing.assert_array_equal(res.inside, ref.optimal)


def test_wrench_closure_matches_lp() -> None:
    spec = load_robot("ipanema1")
    x, y, z = grid(spec, 6)
    res = workspace.compute(spec, x, y, z, criterion="wrench-closure", processes=1)
    poses = workspace.grid_poses(x, y, z, [0, 0, 0])
    lp = [structure.wrench_closure_lp(w) for w in problem.wrench_matrices(spec, poses)]
    np.testing.assert_array_equal(res.inside, lp)
    assert 0 < res.count < res.poses


def test_processes_give_the_same_answer() -> None:
    spec = load_robot("ipanema2")
    x = np.linspace(-4, 4, 41)
    y = np.linspace(-3, 3, 31)
    z = np.array([2.0, 3.0, 4.0])
    fractions = []
    one = workspace.compute(spec, x, y, z, processes=1, progress=fractions.append)
    two = workspace.compute(spec, x, y, z, processes=2)
    np.testing.assert_array_equal(one.inside, two.inside)
    assert fractions[-1] == 1.0 and fractions == sorted(fractions)


def test_cli_json_csv_png(capsys: pytest.CaptureFixture, tmp_path: Path) -> None:
    out, png = tmp_path / "ws.csv", tmp_path / "ws.png"
    argv = ["workspace", "ipanema2", "--x", "-4", "4", "9", "--y", "-3", "3", "7"]
    argv += ["--z", "2", "4", "3", "--json", "--out", str(out), "--plot", str(png)]
    status = main(argv)
    text, err = capsys.readouterr()
    assert status == 0, err
    doc = json.loads(text)
    assert list(doc)[:3] == ["command", "robot", "status"]
    assert doc["robot"] == "ipanema2" and doc["criteria"] == ["wrench-feasible"]
    assert doc["grid"] == {"x": [-4.0, 4.0, 9], "y": [-3.0, 3.0, 7], "z": [2.0, 4.0, 3]} | {
        "auto": False
    }
    assert doc["files"] == [str(out), str(png)]
    assert doc["poses"] == 189
    spec = load_robot("ipanema2")
    expected = workspace.compute(
        spec, np.linspace(-4, 4, 9), np.linspace(-3, 3, 7), np.linspace(2, 4, 3), processes=1
    )
    assert doc["inside"] == expected.count
    assert doc["fraction"] == pytest.approx(expected.count / 189)
    lines = out.read_text().splitlines()
    assert lines[0] == "x,y,z,inside" and len(lines) == 190
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    np.testing.assert_array_equal(rows[:, :3], expected.points)
    np.testing.assert_array_equal(rows[:, 3].astype(bool), expected.inside)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_text_and_closure(capsys: pytest.CaptureFixture) -> None:
    argv = ["workspace", "ipanema1", "--x", "-1", "1", "3", "--y", "0", "0", "1"]
    argv += ["--z", "1", "1", "1", "--criterion", "wrench-closure"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "ipanema1 workspace, wrench-closure: 3 of 3 positions inside" in text


@pytest.mark.parametrize(
    ("axis", "message"),
    [
        (["0", "1", "0"], "--x: N must be an integer >= 1"),
        (["1", "0", "3"], "--x: expected MIN <= MAX"),
        (["0", "1", "1"], "--x: N = 1 needs MIN = MAX"),
        (["0", "1", "2.5"], "--x: N must be an integer"),
        (["a", "1", "2"], "--x: expected a number"),
    ],
)
def test_cli_bad_axis_exits_2(axis: list[str], message: str, capsys: pytest.CaptureFixture) -> None:
    argv = ["workspace", "ipanema1", "--x", *axis, "--y", "0", "0", "1", "--z", "1", "1", "1"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
