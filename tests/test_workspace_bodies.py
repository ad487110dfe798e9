"""Robot-file bodies (cdpr_sym/bodies.py): the platform body and obstacles, validated like every
other key (InputError naming file and key path), carried into Interference.from_spec, and kept
by RobotSpec.to_dict (the sweep re-validates specs through it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cdpr_sym.bodies import load_obstacles
from cdpr_sym.errors import InputError
from cdpr_sym.interference import Interference, Polyhedron, Sphere
from cdpr_sym.robot import builtin_path, load_robot, parse_robot
from cdpr_sym.sweep.perturb import validate_spec

BASE = builtin_path("ipanema1").read_text()
BODY = '[platform.body]\nshape = "box"\ncentre = [0, 0, 0.01]\nsize = [0.12, 0.12, 0.04]\n'
OBST = (
    '[[obstacles]]\nname = "pillar"\nshape = "sphere"\ncentre = [1.0, 0.5, 0.5]\nradius = 0.2\n'
    '[[obstacles]]\nshape = "hull"\npoints = [[0,0,0],[0.3,0,0],[0,0.3,0],[0,0,0.3]]\n'
    '[[obstacles]]\nname = "table"\nshape = "box"\nsize = [1, 1, 0.1]\n'
)


def robot(extra: str, platform_extra: str = "") -> str:
    text = BASE.replace("[platform]\n", "[platform]\n" + platform_extra, 1)
    if extra and not extra.startswith("["):  # a top-level key goes before the first table
        return extra + text
    return text + "\n" + extra


def test_bodies_are_read_and_carried_into_interference() -> None:
    spec = parse_robot(robot(BODY + OBST + "[cable]\ndiameter = 0.004\n"), "r.toml")
    assert spec.platform_body.shape == "box"
    np.testing.assert_array_equal(spec.platform_body.size, [0.12, 0.12, 0.04])
    assert [b.name for b in spec.obstacles] == ["pillar", "obstacle 2", "table"]
    checker = Interference.from_spec(spec)
    np.testing.assert_array_equal(checker.diameters, np.full(8, 0.004))
    assert checker.platform.name == "platform"
    kinds = [type(o) for o in checker.obstacles]
    assert kinds == [Sphere, Polyhedron, Polyhedron]
    # the box's face planes: |x| <= 0.06, |y| <= 0.06, -0.01 <= z <= 0.03 (independent check)
    inside = np.array([0.059, -0.059, 0.029])
    outside = np.array([0.061, 0.0, 0.0])
    for point, expected in ((inside, True), (outside, False)):
        poly = checker.platform
        assert bool(np.all(poly.normals @ point <= poly.offsets + 1e-12)) is expected
    # round trip through to_dict and the validator (what the sweep does)
    again = validate_spec(spec)
    assert again.digest() == spec.digest()
    assert [b.to_dict() for b in again.obstacles] == [b.to_dict() for b in spec.obstacles]


def test_sphere_obstacle_blocks_the_cable_through_it() -> None:
    """A sphere on cable 1's segment (its midpoint at home) interferes with cable 1 only."""
    spec = load_robot("ipanema1")
    p = spec.home[:3] + spec.attachments[0]
    mid = 0.5 * (spec.anchors[0] + p)
    text = robot(f'[[obstacles]]\nshape = "sphere"\ncentre = {mid.tolist()}\nradius = 0.01\n')
    checker = Interference.from_spec(parse_robot(text, "r.toml"))
    free, contacts = checker.check(spec.home)
    assert not free[0]
    assert [(c.kind, c.first, c.second) for c in contacts[0]] == [
        ("cable-obstacle", 1, "obstacle 1")
    ]


@pytest.mark.parametrize(
    ("extra", "platform_extra", "message"),
    [
        ("", 'body = { shape = "sphere", radius = 1 }\n', "platform.body.shape: expected one of"),
        ("", 'body = { shape = "box" }\n', "platform.body.size: missing"),
        ("", 'body = { shape = "box", size = [1, 0, 1] }\n', "platform.body.size: expected 3"),
        ("", 'body = { shape = "box", size = [1, 1] }\n', "platform.body.size: expected 3 numbers"),
        ("", 'body = { shape = "box", size = [1, 1, 1], radius = 2 }\n', "platform.body.radius"),
        (
            "",
            'body = { shape = "hull", points = [[0,0,0],[1,0,0],[0,1,0],[1,1,0]] }\n',
            "platform.body.points: the points span no volume",
        ),
        (
            "",
            'body = { shape = "hull", points = [[0,0,0],[1,0,0]] }\n',
            "platform.body.points: expected 4 to",
        ),
        (
            "",
            'body = { shape = "hull", points = [[0,0,0],[1,0,0],[0,1,0],[0,0,"a"]] }\n',
            "platform.body.points[3][2]: expected a number",
        ),
        ("", "body = 3\n", "platform.body: expected a table"),
        ("", 'body = { shape = "box", size = [1, 1, 1], nam = "x" }\n', "platform.body.nam"),
        ("obstacles = 3\n", "", "obstacles: expected an array of tables"),
        (
            '[[obstacles]]\nshape = "sphere"\ncentre = [0, 0, 0]\n',
            "",
            "obstacles[1].radius: missing",
        ),
        (
            '[[obstacles]]\nshape = "sphere"\ncentre = [0, 0, 0]\nradius = -1\n',
            "",
            "obstacles[1].radius: expected a radius > 0",
        ),
        (
            '[[obstacles]]\nshape = "sphere"\ncentre = [0, 0, nan]\nradius = 1\n',
            "",
            "obstacles[1].centre[2]: expected a finite number",
        ),
        ('[[obstacles]]\nshape = "cone"\n', "", "obstacles[1].shape: expected one of"),
        ("[[obstacles]]\nradius = 1\n", "", "obstacles[1].shape: missing required key"),
        (
            '[[obstacles]]\nname = "platform"\nshape = "box"\nsize = [1, 1, 1]\n',
            "",
            "obstacles[1].name: 'platform' names the platform body",
        ),
        (
            '[[obstacles]]\nname = "a"\nshape = "box"\nsize = [1, 1, 1]\n' * 2,
            "",
            "obstacles[2].name: 'a' is also obstacles[1]'s name",
        ),
        (
            '[[obstacles]]\nname = 7\nshape = "box"\nsize = [1, 1, 1]\n',
            "",
            "obstacles[1].name: expected a non-blank string",
        ),
    ],
)
def test_bad_bodies_name_file_and_key(extra: str, platform_extra: str, message: str) -> None:
    with pytest.raises(InputError) as info:
        parse_robot(robot(extra, platform_extra), "r.toml")
    assert str(info.value).startswith("r.toml: ") and message in str(info.value), info.value


def test_obstacles_file(tmp_path: Path) -> None:
    path = tmp_path / "obst.toml"
    path.write_text(OBST)
    bodies = load_obstacles(path)
    assert [b.shape for b in bodies] == ["sphere", "hull", "box"]
    path.write_text('[[obstacles]]\nshape = "box"\nsize = [1, 1]\n')
    with pytest.raises(InputError, match=r"obst.toml: obstacles\[1\].size: expected 3 numbers"):
        load_obstacles(path)
    path.write_text('name = "x"\n')
    with pytest.raises(InputError, match="obst.toml: name: unknown key"):
        load_obstacles(path)
    with pytest.raises(InputError, match="no such obstacles file"):
        load_obstacles(tmp_path / "none.toml")


def test_mutated_bodies_give_input_errors_naming_the_key() -> None:
    """Seeded mutations of the body tables (types, NaN, huge, negative, missing, extra keys,
    wrong lengths): every file parses, or is refused with an InputError naming the file and a
    key path inside the mutated table; no other exception, no warning."""
    import random
    import warnings

    rng = random.Random(20261216)
    values = [True, "x", [], [1, 2], [[0, 0, 0]] * 3, float("nan"), float("inf"), -1.0, 0, 1e300]
    values += [{"a": 1}, [1.0, 2.0, 3.0], [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]]
    keys = ["shape", "centre", "size", "radius", "points", "name", "colour"]
    shapes = ["sphere", "box", "hull", "cone", 3]
    bases = [
        {"shape": "hull", "points": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]},
        {"shape": "box", "centre": [0.0, 0.0, 0.0], "size": [1.0, 1.0, 1.0]},
    ]
    accepted = 0
    for case in range(80):
        table = dict(bases[(case // 2) % 2])
        for _ in range(rng.randint(1, 3)):
            key = rng.choice(keys)
            if rng.random() < 0.2:
                table.pop(key, None)
            else:
                table[key] = rng.choice(shapes) if key == "shape" else rng.choice(values)
        text = ", ".join(f"{k} = {toml_value(v)}" for k, v in table.items())
        where, doc = (
            ("platform.body", robot("", f"body = {{ {text} }}\n"))
            if case % 2
            else ("obstacles[1]", "obstacles = [{ " + text + " }]\n" + BASE)
        )
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                parse_robot(doc, "r.toml")
                accepted += 1
            except InputError as exc:
                assert str(exc).startswith(f"r.toml: {where}"), (table, exc)
    assert 0 < accepted < 40  # both outcomes are exercised


def toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, float) and value != value:
        return "nan"
    if isinstance(value, float) and value in (float("inf"), -float("inf")):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return repr(value)
