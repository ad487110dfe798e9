"""Robot files: built-in robots load, malformed files are refused with the key path."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cdpr_sym.errors import InputError
from cdpr_sym.robot import builtin_names, builtin_path, load_robot, parse_robot


def test_builtin_robots_are_the_four_real_ones() -> None:
    assert builtin_names() == ["caroca", "cogiro", "ipanema1", "ipanema2"]


@pytest.mark.parametrize("name", ["caroca", "cogiro", "ipanema1", "ipanema2"])
def test_builtin_robot_keeps_its_sources(name: str) -> None:
    text = builtin_path(name).read_text()
    assert "Source of the figures" in text
    spec = load_robot(name)
    assert spec.name == name and spec.num_cables == 8
    assert spec.source == f"builtin:{name}"


def test_cogiro_values_as_in_the_file() -> None:
    spec = load_robot("cogiro")
    assert spec.mass == 91.058
    np.testing.assert_array_equal(spec.com, [-0.034, -0.013, 0.264])
    np.testing.assert_array_equal(spec.fmin, np.full(8, 100.0))
    np.testing.assert_array_equal(spec.fmax, np.full(8, 5000.0))
    np.testing.assert_array_equal(spec.anchors[6], [7.4461, -5.2539, 5.3874])
    assert spec.winch is not None and spec.winch.radius == 0.0675


def test_defaults_and_per_cable_limits(tmp_path: Path) -> None:
    text = builtin_path("ipanema1").read_text()
    text = text.replace("gravity = [0.0, 0.0, -9.81]\n", "")
    text = text.replace("com = [0.0, 0.0, 0.0]\n", "")
    text = text.replace(
        "anchor = [2.0, 1.5, 2.0]\n", "anchor = [2.0, 1.5, 2.0]\nfmin = 5.0\nfmax = 300\n"
    )
    spec = parse_robot(text, "x.toml")
    np.testing.assert_array_equal(spec.gravity, [0, 0, -9.81])
    np.testing.assert_array_equal(spec.com, [0, 0, 0])
    assert spec.fmin[1] == 5.0 and spec.fmax[1] == 300.0
    assert spec.fmin[0] == 0.0 and spec.fmax[0] == 720.0


def test_digest_ignores_comments_and_formatting() -> None:
    text = builtin_path("ipanema1").read_text()
    a = parse_robot(text)
    b = parse_robot("# another comment\n" + text.replace("mass = 25.0", "mass = 25"))
    c = parse_robot(text.replace("mass = 25.0", "mass = 25.5"))
    assert a.digest() == b.digest() != c.digest()


def test_unknown_name_lists_the_builtins() -> None:
    with pytest.raises(InputError, match="caroca, cogiro, ipanema1, ipanema2"):
        load_robot("ipanema3")


def _mutate(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


BASE = builtin_path("ipanema1").read_text()
CABLE = "[[cables]]\nanchor = [-2.0, -1.5, 0.0]\nattachment = [-0.06, -0.06, 0.0]\n"

# (id, mutated file text, the key path and words the message must contain)
MALFORMED = [
    ("toml-syntax", BASE + "\nmass = = 3\n", "not valid TOML"),
    ("missing-name", _mutate(BASE, 'name = "ipanema1"\n', ""), "name: missing required key"),
    ("bad-name", _mutate(BASE, 'name = "ipanema1"', 'name = "IPAnema-1"'), "name: expected a name"),
    ("name-type", _mutate(BASE, 'name = "ipanema1"', "name = 3"), "name: expected a string"),
    (
        "unknown-top",
        BASE.replace("[platform]", "colour = 'red'\n[platform]"),
        "colour: unknown key",
    ),
    (
        "unknown-platform",
        _mutate(BASE, "mass = 25.0", "mass = 25.0\nmas = 3"),
        "platform.mas: unknown key",
    ),
    ("missing-mass", _mutate(BASE, "mass = 25.0\n", ""), "platform.mass: missing required key"),
    ("mass-zero", _mutate(BASE, "mass = 25.0", "mass = 0.0"), "platform.mass: expected a mass > 0"),
    (
        "mass-string",
        _mutate(BASE, "mass = 25.0", 'mass = "25"'),
        "platform.mass: expected a number",
    ),
    (
        "mass-nan",
        _mutate(BASE, "mass = 25.0", "mass = nan"),
        "platform.mass: expected a finite number",
    ),
    (
        "mass-bool",
        _mutate(BASE, "mass = 25.0", "mass = true"),
        "platform.mass: expected a number, got a boolean",
    ),
    (
        "inertia-asym",
        _mutate(BASE, "[[14.0, 0.0, 0.0]", "[[14.0, 1.0, 0.0]"),
        "platform.inertia: expected a symmetric",
    ),
    (
        "inertia-not-pd",
        _mutate(BASE, "[[14.0, 0.0, 0.0]", "[[-14.0, 0.0, 0.0]"),
        "platform.inertia: expected a positive definite",
    ),
    (
        "inertia-triangle",
        _mutate(BASE, "[0.0, 0.0, 14.0]]", "[0.0, 0.0, 30.0]]"),
        "triangle inequality",
    ),
    (
        "inertia-rows",
        _mutate(BASE, ", [0.0, 0.0, 14.0]]", "]"),
        "platform.inertia: expected a 3x3 matrix",
    ),
    (
        "inertia-row-len",
        _mutate(BASE, "[0.0, 0.0, 14.0]]", "[0.0, 14.0]]"),
        "platform.inertia[2]: expected 3 numbers, got 2",
    ),
    (
        "home-len",
        _mutate(BASE, "home = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]", "home = [0.0, 0.0, 1.0]"),
        "platform.home: expected 6 numbers, got 3",
    ),
    (
        "com-inf",
        _mutate(BASE, "com = [0.0, 0.0, 0.0]", "com = [0.0, inf, 0.0]"),
        "platform.com[1]: expected a finite number",
    ),
    (
        "gravity-type",
        _mutate(BASE, "gravity = [0.0, 0.0, -9.81]", 'gravity = "down"'),
        "gravity: expected 3 numbers",
    ),
    (
        "fmin-negative",
        _mutate(BASE, "fmin = 0.0", "fmin = -1.0"),
        "limits.fmin: expected fmin >= 0",
    ),
    (
        "fmin-ge-fmax",
        _mutate(BASE, "fmax = 720.0", "fmax = 0.0"),
        "limits.fmax: expected fmax > fmin",
    ),
    ("missing-fmax", _mutate(BASE, "fmax = 720.0\n", ""), "limits.fmax: missing required key"),
    (
        "cable-fmax",
        _mutate(
            BASE, "attachment = [0.06, 0.06, 0.0]", "attachment = [0.06, 0.06, 0.0]\nfmax = -2"
        ),
        "cables[2].fmax: expected fmax > fmin",
    ),
    (
        "anchor-len",
        _mutate(BASE, "anchor = [2.0, -1.5, 2.0]", "anchor = [2.0, -1.5]"),
        "cables[3].anchor: expected 3 numbers, got 2",
    ),
    (
        "missing-attachment",
        _mutate(BASE, "attachment = [-0.06, -0.06, 0.0]\n", ""),
        "cables[4].attachment: missing required key",
    ),
    (
        "cable-unknown",
        _mutate(BASE, "anchor = [2.0, -1.5, 2.0]", "anchor = [2.0, -1.5, 2.0]\nlength = 3"),
        "cables[3].length: unknown key",
    ),
    (
        "too-few-cables",
        BASE[: BASE.index("[[cables]]\nanchor = [-2.0, 1.5, 0.0]")],
        "cables: expected at least 6 cables",
    ),
    ("duplicate-cable", BASE + CABLE, "cables[9]: same anchor and attachment as cables[8]"),
    (
        "winch-radius",
        BASE + "[winch]\ninertia = 0.1\ndamping = 0.0\nradius = 0.0\n",
        "winch.radius: expected a radius > 0",
    ),
    (
        "cables-type",
        _mutate(BASE, 'name = "ipanema1"', 'name = "ipanema1"\ncables = 3').split("[[cables]]")[0],
        "cables: expected an array of tables",
    ),
]


@pytest.mark.parametrize(("case", "text", "message"), MALFORMED, ids=[m[0] for m in MALFORMED])
def test_malformed_file_is_refused_by_the_cli(
    tmp_path: Path, capsys: pytest.CaptureFixture, case: str, text: str, message: str
) -> None:
    """Exit status 2, the file and key path in one line on stderr, no traceback."""
    from cdpr_sym.cli import main

    path = tmp_path / f"{case}.toml"
    path.write_text(text)
    status = main(["eval", str(path), "--json"])
    out, err = capsys.readouterr()
    assert status == 2, err
    assert str(path) in err and message in err, err
    assert "Traceback" not in err and out == ""
    assert len(err.strip().splitlines()) == 1


def test_no_traceback_from_the_console_script(tmp_path: Path) -> None:
    """The installed entry point (a real process) shows the message and no traceback."""
    path = tmp_path / "bad.toml"
    path.write_text(_mutate(BASE, "mass = 25.0", "mass = -1.0"))
    proc = subprocess.run(
        [sys.executable, "-m", "cdpr_sym", "show", str(path)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert "platform.mass: expected a mass > 0" in proc.stderr
    assert "Traceback" not in proc.stderr
