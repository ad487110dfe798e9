"""verification/paper_audit.py: its findings (against hand-computed values) and the committed
reports/paper_audit.md (regenerated and compared)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from verification.paper_audit import exact_riccati_solutions, render, run_audit

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def findings():
    return run_audit()


def test_exact_solutions_of_60():
    """SymPy closed form vs hand values: Q = I, beta = 10 has 4 real solutions, one P > 0;
    Q = -I, beta = 10 has none; Q = I, beta = 0 is the Lyapunov P = [[11/6, 5/6], [5/6, 5/6]]."""
    sols = exact_riccati_solutions(0.6, 1.6, np.eye(2), 10.0)
    assert len(sols) == 4
    pd = [np.array(S.evalf(), float) for S in sols]
    pd = [P for P in pd if np.linalg.eigvalsh(P).min() > 0]
    b = (np.sqrt(259.0) - 3) / 50
    np.testing.assert_allclose(pd, [[[(47 + np.sqrt(259.0)) / 50, b], [b, b]]], rtol=1e-14)
    assert exact_riccati_solutions(0.6, 1.6, -np.eye(2), 10.0) == []
    (L,) = exact_riccati_solutions(0.6, 1.6, np.eye(2), 0.0)
    assert [[str(x) for x in row] for row in L.tolist()] == [["11/6", "5/6"], ["5/6", "5/6"]]


def test_findings(findings):
    f = findings
    assert f["beta"] == 10.0
    assert f["cond_margin"] == pytest.approx(0.1, rel=1e-15)
    assert f["disc_q61"] == pytest.approx(1.44 - 40.0, rel=1e-14)
    assert not f["design_q61"].holds
    np.testing.assert_allclose(f["audit_q61"].residual, [[-8.36, -6.36], [-6.36, -8.36]])
    np.testing.assert_allclose(f["audit_qI"].implied_Q, [[7.36, 6.36], [6.36, 7.36]])
    assert f["lyap_dev"] == pytest.approx(1 / 30, rel=1e-12)
    np.testing.assert_allclose(f["lyap_residual_p62"], 0.04 * np.ones((2, 2)), atol=1e-14)
    assert f["ham_vs_exact"] < 1e-13
    assert f["lmi_vs_ham"] < 1e-4
    assert f["rho2_min"] == pytest.approx(1 / 20.36, rel=1e-6)
    assert f["rho2_min_bis"] == pytest.approx(1 / 20.36, rel=1e-9)
    assert f["example"].solvable and 2 * f["example_rho2"] < 0.1
    assert not f["bad"].solvable
    np.testing.assert_allclose(f["gain_p62"], [8.0, 8.0])
    np.testing.assert_allclose(f["gain_qI"], [10 * (np.sqrt(259.0) - 3) / 50] * 2, rtol=1e-12)
    assert f["coef_printed"] / f["coef_right"] == pytest.approx(200.0)


def test_committed_report_is_current(findings):
    """reports/paper_audit.md is what the script writes now (regenerate it when this fails:
    python verification/paper_audit.py)."""
    committed = (ROOT / "reports" / "paper_audit.md").read_text(encoding="utf-8")
    assert committed == render(findings)
