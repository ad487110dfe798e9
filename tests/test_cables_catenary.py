"""Irvine's elastic catenary against independent references: the closed-form equations in
mpmath, a cable of 200 lumped masses on axial springs (scipy), the straight limits, and the
equilibrium of the forward and inverse problems."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_sym.cables import irvine
from cdpr_sym.cables.catenary import CatenaryCables, cable_inverse_function
from cdpr_sym.errors import InputError
from cdpr_sym.robot import load_robot
from cdpr_sym.tension.solver import TensionSolver
from verification.cable_references import LumpedCable, irvine_span

INVERSE = cable_inverse_function()
#: (h, v, tau, w, EA): rising and falling cables, heavy and light, deep sag (V V0 < 0)
CASES = [
    (8.0, 3.0, 400.0, 5.0, 2e5),
    (8.0, -3.0, 150.0, 10.0, 5e4),
    (3.0, 1.0, 300.0, 0.1, 1e5),
    (10.0, 0.5, 200.0, 8.0, 1e5),
]


def _inverse(h, v, tau, w, EA):  # noqa: ANN001, ANN202, N803
    return [float(a) for a in INVERSE(h, v, tau, w, EA)]


@pytest.mark.parametrize("case", CASES)
def test_inverse_satisfies_the_closed_form_irvine_equations(case) -> None:
    h, v, tau, w, EA = case
    H, V, L0, res = _inverse(*case)
    assert res <= 1e-12
    x, z = irvine_span(H, V, L0, w, EA)  # mpmath, 40 digits
    chord = np.hypot(h, v)
    assert abs(x - h) <= 1e-12 * chord and abs(z - v) <= 1e-12 * chord
    assert abs(np.hypot(H, V) - tau) <= 1e-12 * tau
    assert H > 0


def test_span_formula_equals_closed_form_including_opposite_signs() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        H = rng.uniform(5, 500)
        V = rng.uniform(-300, 300)
        L0, w, EA = rng.uniform(1, 15), rng.uniform(0.05, 20), rng.uniform(1e4, 1e6)
        x, z = (float(a) for a in irvine.span(H, V, L0, w, EA))
        xr, zr = irvine_span(H, V, L0, w, EA)
        assert abs(x - xr) <= 1e-11 * L0 and abs(z - zr) <= 1e-11 * L0


@pytest.mark.parametrize("case", CASES[:3])
def test_catenary_against_200_lumped_masses(case) -> None:
    """End forces (ends fixed, Newton on the nodes) and unstretched length (hanging chain,
    fsolve) of the discretised cable agree to 1e-4 (discretisation error O(1/N^2))."""
    h, v, tau, w, EA = case
    H, V, L0, _ = _inverse(*case)
    chord = np.hypot(h, v)
    force = LumpedCable(L0, w, EA, 200).end_force_between(
        np.array([h, v]), tau * np.array([h, v]) / chord
    )
    assert np.max(np.abs(force - [H, V])) <= 1e-4 * tau
    length, end_force = LumpedCable.unstretched_length(h, v, tau, w, EA, 200)
    assert abs(length - L0) <= 1e-4 * L0
    assert np.max(np.abs(end_force - [H, V])) <= 1e-4 * tau


def test_small_mass_per_length_recovers_the_elastic_straight_cable() -> None:
    """L0 and the end force approach the straight elastic cable at first order in w."""
    h, v, tau, EA = 6.0, 2.0, 300.0, 1e5
    chord = np.hypot(h, v)
    straight = chord / (1 + tau / EA)
    errors = []
    for w in (1.0, 0.1, 0.01, 0.001):
        H, V, L0, _ = _inverse(h, v, tau, w, EA)
        errors.append(max(abs(L0 - straight) / straight, abs(H - tau * h / chord) / tau))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 8) & (ratios < 12))  # first order in w
    assert errors[-1] < 1e-4


def test_large_EA_recovers_the_ideal_cable() -> None:
    """With a light cable, L0 -> the chord as EA grows, at first order in tau / EA."""
    h, v, tau, w = 6.0, 2.0, 300.0, 1e-6
    chord = np.hypot(h, v)
    errors = [abs(_inverse(h, v, tau, w, ea)[2] - chord) / chord for ea in (1e4, 1e5, 1e6)]
    assert errors[0] == pytest.approx(tau / 1e4, rel=0.05)
    assert errors[1] / errors[2] == pytest.approx(10, rel=0.05)


@pytest.fixture(scope="module")
def cogiro():
    spec = load_robot("cogiro")
    q = spec.home + np.array([0.3, -0.2, 0.1, 0.05, -0.03, 0.1])
    f = TensionSolver(spec).solve(q).tensions
    return CatenaryCables(spec, EA=2e5, mass_per_length=0.5), q, f


def test_pose_inverse_is_the_per_cable_inverse(cogiro) -> None:
    cables, q, f = cogiro
    state = cables.inverse(q, f)
    assert state.residual <= 1e-9
    assert np.allclose(state.tensions, f, rtol=1e-12)
    # the directions at the platform are the catenary tangents, not the chords
    assert np.all(np.abs(state.directions[:, 2]) > 0)
    assert state.wrench_error > 1e-3  # f was computed for the chords


def test_inverse_with_equilibrium_and_forward_problem(cogiro) -> None:
    cables, q, f = cogiro
    held = cables.inverse_equilibrium(q, f)
    assert held.residual <= 1e-9 and held.wrench_error <= 1e-9
    # the forward problem from 5 cm / 0.05 rad away finds the same pose
    found = cables.forward(held.l0, q0=q + 0.05)
    assert found.residual <= 1e-9 and found.wrench_error <= 1e-9
    assert np.max(np.abs(found.q - q)) <= 1e-9
    assert np.allclose(found.H, held.H, rtol=1e-8)


def test_catenary_needs_mass_per_length_and_gravity() -> None:
    spec = load_robot("ipanema1")
    with pytest.raises(InputError, match="mass_per_length"):
        CatenaryCables(spec, EA=1e5)
    with pytest.raises(InputError, match="gravity"):
        CatenaryCables(spec.replace(gravity=np.zeros(3)), EA=1e5, mass_per_length=0.1)


def test_a_failed_cable_inverse_reports_its_residual() -> None:
    """80 N of cable cannot hang 10 m with 60 N at the platform from a straight start: the
    generated function's residual says so (the caller raises NoSolution)."""
    from cdpr_sym.errors import NoSolution

    assert _inverse(10.0, 0.5, 60.0, 8.0, 1e5)[3] > 1e-3
    spec = load_robot("ipanema1")
    cables = CatenaryCables(spec, EA=1e5, mass_per_length=200.0)
    with pytest.raises(NoSolution, match="residual"):
        cables.inverse(spec.home, np.full(8, 5.0))
