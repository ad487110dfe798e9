"""Interference (cdpr_sym.interference) against brute force: sampled segment distances, dense
sampling of motions, and hand-built geometry with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_sym.errors import InputError
from cdpr_sym.interference import (
    CONTINUOUS_EPS,
    Interference,
    Polyhedron,
    Sphere,
    box,
    segment_distance,
)
from cdpr_sym.robot import RobotSpec, load_robot


def brute_distance(p0, p1, q0, q1, n=601) -> float:  # noqa: ANN001
    s = np.linspace(0, 1, n)[:, None]
    a = p0 + s * (p1 - p0)
    b = q0 + s * (q1 - q0)
    return float(np.min(np.linalg.norm(a[:, None] - b[None], axis=2)))


def test_segment_distance_against_sampling() -> None:
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(60, 4, 3))
    # degenerate cases: parallel, collinear overlapping, a zero-length segment, touching ends
    pts[0] = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    pts[1] = [[0, 0, 0], [2, 0, 0], [1, 0, 0], [3, 0, 0]]
    pts[2] = [[0, 0, 0], [0, 0, 0], [1, 1, 1], [2, 0, 1]]
    pts[3] = [[0, 0, 0], [1, 0, 0], [1, 0, 0], [1, 5, 0]]
    pts[4] = [[0, 0, 0], [2, 0, 0], [1.5, 1, 0], [1.5, 1, 0]]
    d, s, t = segment_distance(pts[:, 0], pts[:, 1], pts[:, 2], pts[:, 3])
    for k in range(len(pts)):
        ref = brute_distance(*pts[k])
        seg = np.linalg.norm(pts[k, 1] - pts[k, 0]) + np.linalg.norm(pts[k, 3] - pts[k, 2])
        # the sampled minimum is above the exact one by at most the sampling step
        assert d[k] <= ref + 1e-12
        assert ref - d[k] <= seg / 600
        closest = np.linalg.norm(
            pts[k, 0] + s[k] * (pts[k, 1] - pts[k, 0]) - pts[k, 2] - t[k] * (pts[k, 3] - pts[k, 2])
        )
        assert closest == pytest.approx(d[k], abs=1e-12)
    assert d[0] == pytest.approx(1.0) and d[1] == 0.0 and d[3] == 0.0
    assert d[4] == pytest.approx(1.0) and s[4] == pytest.approx(0.75)


def crossing_robot(diameter: float = 0.0) -> tuple[RobotSpec, float]:
    """Six cables; cables 1 and 2 run from anchors on opposite sides to attachments that swap
    sides as the platform moves along y: they cross at y = 0 only."""
    anchors = np.array(
        [[-2.0, 0.0, 2.0], [2.0, 0.0, 2.0], [0, -2, 2.0], [0, 2, 2.0], [-2, -2, 0], [2, 2, 0]]
    )
    attachments = np.array(
        [[0.2, 0.0, 0.0], [-0.2, 0.0, 0.1], [0, -0.1, 0], [0, 0.1, 0], [0, 0, -0.1], [0, 0, -0.1]]
    )
    spec = RobotSpec(
        name="crossing",
        description="test",
        gravity=np.array([0, 0, -9.81]),
        mass=10.0,
        com=np.zeros(3),
        inertia=np.eye(3),
        home=np.array([0, 0, 1.0, 0, 0, 0]),
        anchors=anchors,
        attachments=attachments,
        fmin=np.zeros(6),
        fmax=np.full(6, 100.0),
    )
    return spec, diameter


def test_cable_cable_crossing_is_found_at_the_pose_and_named() -> None:
    spec, _ = crossing_robot()
    checker = Interference(spec)
    # cable 1 ends at x = +0.2, cable 2 at x = -0.2 (z 0.1 higher): they cross in the y = 0
    # plane; moving the platform in y takes cable 1 out of that plane
    free, contacts = checker.check(np.array([[0, 0.0, 1, 0, 0, 0], [0, 0.3, 1, 0, 0, 0]]))
    assert list(free) == [False, True]
    pair = [c for c in contacts[0] if c.kind == "cable-cable"]
    assert [(c.first, c.second) for c in pair] == [(1, 2)]
    assert "cable 1 and cable 2" in pair[0].describe()


def test_crossing_between_samples_is_not_missed() -> None:
    spec, _ = crossing_robot()
    checker = Interference(spec)
    # two samples on either side of y = 0, 0.4 m apart: both free, the crossing is between
    t = np.array([0.0, 1.0])
    q = np.array([[0, -0.2, 1, 0, 0, 0.05], [0, 0.2, 1, 0, 0, -0.05]])
    assert checker.free(q).all()
    ok, events = checker.along(t, q, resolution=0.5)
    assert not ok
    first = events[0]
    assert (first[1].kind, first[1].first, first[1].second) == ("cable-cable", 1, 2)
    # brute force: dense poses locate the crossing where the clearance changes sign
    s = np.linspace(0, 1, 20001)
    cl = checker.cable_clearances(q[0] + s[:, None] * (q[1] - q[0]))[:, 0]
    assert cl.min() < 1e-4 and first[0] == pytest.approx(s[np.argmin(cl)], abs=1e-3)


def test_continuous_verdict_matches_dense_sampling_on_random_motions() -> None:
    spec, _ = crossing_robot()
    checker = Interference(spec, diameters=0.005)
    rng = np.random.default_rng(7)
    verdicts = []
    for _ in range(30):
        q0, q1 = spec.home + np.hstack(
            [rng.uniform(-0.3, 0.3, (2, 3)), rng.uniform(-0.3, 0.3, (2, 3))]
        )
        ok, events = checker.along(np.array([0.0, 1.0]), np.vstack([q0, q1]), resolution=0.05)
        s = np.linspace(0, 1, 4001)[:, None]
        dense = checker.cable_clearances(q0 + s * (q1 - q0))
        brute_ok = bool(np.all(dense > 0))
        ends_free = bool(checker.free(np.vstack([q0, q1])).all())
        verdicts.append((brute_ok, ends_free))
        if not brute_ok:
            assert not ok  # every contact the dense sampling sees is found
        elif not ok:
            # along is finer than the dense step: then the dense clearance gets close to 0
            assert dense.min() < 1e-3, events
    # the sample covers free motions and contacts between free end poses
    assert any(b for b, _ in verdicts) and any(not b and e for b, e in verdicts)


def test_diameters_make_near_pairs_interfere() -> None:
    spec, _ = crossing_robot()
    q = np.array([0, 0.01, 1, 0, 0, 0])
    clear = Interference(spec).cable_clearances(q)[0, 0]
    assert clear > 0
    # equal diameters d: clearance = distance - d
    assert Interference(spec, diameters=clear * 1.01).check(q)[0][0] == np.False_
    assert Interference(spec, diameters=clear * 0.99).cable_clearances(q)[0, 0] > 0


def test_platform_body_cable_running_through_it() -> None:
    spec, _ = crossing_robot()
    plate = box("platform", [0, 0, 0.05], [0.5, 0.3, 0.1])
    checker = Interference(spec, platform=plate)
    free, contacts = checker.check(spec.home)
    kinds = {(c.kind, c.first) for c in contacts[0]}
    # cables 5 and 6 come from floor anchors to attachments under the plate: outside it;
    # cable 1 (attachment x = 0.2 at z = 0) leaves towards x = -2 through the plate
    assert ("cable-platform", 1) in kinds
    assert ("cable-platform", 5) not in kinds and ("cable-platform", 6) not in kinds
    assert not free[0]


def test_sphere_and_box_obstacles_exact_at_the_boundary() -> None:
    spec = load_robot("ipanema1")
    q = spec.home
    p = Interference(spec).points(q)[0]
    mid = 0.5 * (spec.anchors[0] + p[0])
    r = 0.05
    # a sphere centred at distance r + 1e-6 from cable 1's axis, on the side away from the rest
    axis = (p[0] - spec.anchors[0]) / np.linalg.norm(p[0] - spec.anchors[0])
    side = np.cross(axis, [0, 0, 1.0])
    side /= np.linalg.norm(side)
    for gap, hit in ((1e-6, False), (-1e-6, True)):
        sph = Sphere("ball", mid + (r + gap) * side, r)
        free, contacts = Interference(spec, obstacles=[sph]).check(q)
        mine = [c for c in contacts[0] if c.first == 1 and c.second == "ball"]
        assert bool(mine) == hit
    cube = box("crate", mid, [0.1, 0.1, 0.1])
    _, contacts = Interference(spec, obstacles=[cube]).check(q)
    assert any(c.first == 1 and c.second == "crate" for c in contacts[0])
    far = box("crate", [10, 10, 10], [0.1, 0.1, 0.1])
    assert Interference(spec, obstacles=[far]).free(q).all()


def test_bad_input() -> None:
    spec = load_robot("ipanema1")
    with pytest.raises(InputError, match="diameters"):
        Interference(spec, diameters=-1.0)
    with pytest.raises(InputError, match="one plane"):
        Polyhedron.hull("flat", [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    with pytest.raises(InputError, match="strictly increasing"):
        Interference(spec).along(np.array([0.0, 0.0]), np.vstack([spec.home, spec.home]))
    assert CONTINUOUS_EPS == 1e-7


@pytest.mark.parametrize("name", ["ipanema1", "ipanema2", "cogiro"])
def test_free_equals_the_clearances_of_check(name: str) -> None:
    """The grid path (cdpr_sym.clearance) gives the verdicts of cable_clearances > 0 on random
    poses, many of them near contact (diameters drawn around the pairs' distances)."""
    spec = load_robot(name)
    rng = np.random.default_rng(7)
    n = 3000
    lo, hi = spec.anchors.min(axis=0), spec.anchors.max(axis=0)
    q = np.column_stack([rng.uniform(lo, hi, size=(n, 3)), rng.uniform(-2, 2, size=(n, 3))])
    dist = Interference(spec).cable_clearances(q)
    for diameter in (0.0, float(np.quantile(dist[dist < np.inf], 0.02))):
        checker = Interference(spec, diameters=diameter)
        ref = np.all(checker.cable_clearances(q) > 0, axis=1)
        assert 0 < ref.sum() <= n
        np.testing.assert_array_equal(checker.free(q), ref)
        np.testing.assert_array_equal(checker.free(q), checker.check(q)[0])
    # exactly crossing cables with zero diameter: contact, also on the grid path
    cross, _ = crossing_robot()
    q0 = np.array([0, 0, 1.0, 0, 0, 0])
    assert not Interference(cross).free(q0)[0]
