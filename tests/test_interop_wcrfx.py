"""WireX .wcrfx import/export: round trips, a file in WireLib's layout, what is refused."""

from __future__ import annotations

from pathlib import Path

import interop_samples as S
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cdpr_sym.cli import main
from cdpr_sym.interop import wcrfx
from cdpr_sym.interop.importer import import_robot
from cdpr_sym.robot import builtin_names, load_robot


def write(tmp: Path, name: str, text: str) -> Path:
    path = tmp / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("name", builtin_names())
def test_round_trip_toml_wcrfx_toml_is_exact(tmp_path: Path, name: str) -> None:
    spec = load_robot(name)
    back = import_robot([write(tmp_path, "r.wcrfx", wcrfx.write(spec))]).spec
    for key in ("anchors", "attachments", "com", "inertia", "fmin", "fmax", "gravity", "home"):
        assert np.array_equal(getattr(back, key), getattr(spec, key)), key
    assert back.mass == spec.mass


@pytest.mark.parametrize("seed", range(6))
def test_round_trip_rotated_home_within_1e12(tmp_path: Path, seed: int) -> None:
    rng = np.random.default_rng(seed)
    spec = load_robot("ipanema2")
    home = np.concatenate([rng.normal(size=3), rng.uniform([-3, -1.5, -3], [3, 1.5, 3])])
    spec = spec.replace(home=home)
    text = wcrfx.write(spec)
    back = import_robot([write(tmp_path, "r.wcrfx", text)]).spec
    assert np.abs(back.home - home).max() < 1e-12
    # <home> holds R = Rz(psi) Ry(phi) Rx(theta) as a_ij = R[i][j] (scipy's extrinsic xyz)
    root = __import__("xml.etree.ElementTree", fromlist=["x"]).fromstring(text)
    elem = root.find("robot/home")
    rot = np.array([[float(elem.get(f"a{i}{j}")) for j in (1, 2, 3)] for i in (1, 2, 3)])
    assert np.abs(rot - Rotation.from_euler("xyz", home[3:]).as_matrix()).max() < 1e-15


def test_wirelib_layout_imports_to_the_builtin_geometry(tmp_path: Path) -> None:
    out = tmp_path / "ipa.toml"
    src = write(tmp_path, "IPAnema.wcrfx", S.WCRFX_IPANEMA)
    assert main(["import", str(src), "--out", str(out)]) == 0
    spec, ref = load_robot(out), load_robot("ipanema1")
    for key in ("anchors", "attachments", "com", "inertia", "fmin", "fmax", "gravity"):
        assert np.array_equal(getattr(spec, key), getattr(ref, key)), key
    assert spec.mass == 25.0
    # no <home>: the centre of the anchors' bounding box, unrotated
    assert np.array_equal(spec.home, [0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    text = out.read_text()
    import hashlib

    assert hashlib.sha256(src.read_bytes()).hexdigest() in text
    assert "pulley radii" in text  # what was not used is said


def test_per_cable_limits_are_refused_on_export(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    toml = tmp_path / "p.toml"
    base = Path(__file__).parents[1] / "cdpr_sym" / "robots" / "ipanema1.toml"
    text = base.read_text().replace(
        "attachment = [-0.06, -0.06, 0.0]\n", "attachment = [-0.06, -0.06, 0.0]\nfmax = 500.0\n", 1
    )
    toml.write_text(text)
    assert load_robot(toml).fmax[3] == 500.0
    assert main(["export", str(toml), "--format", "wcrfx", "--out", str(tmp_path / "p.wcrfx")]) == 2
    err = capsys.readouterr().err
    assert "per-cable" in err and "Traceback" not in err
    assert not (tmp_path / "p.wcrfx").exists()


def test_export_json_lists_files_and_what_was_not_exported(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    import json

    out = tmp_path / "cogiro.wcrfx"
    assert main(["export", "cogiro", "--format", "wcrfx", "--out", str(out), "--json"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert doc["robot"] == "cogiro" and doc["status"] == "ok" and doc["format"] == "wcrfx"
    assert doc["files"] == [str(out)] and out.is_file()
    assert len(doc["not_exported"]) == 1 and "winch" in doc["not_exported"][0]
    assert "winch" in captured.err
    assert main(["export", "ipanema1", "--format", "wcrfx", "--out", str(out), "--json"]) == 2
    assert "--force" in capsys.readouterr().err
