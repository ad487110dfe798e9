"""The validator of robot definition files: walks a parsed TOML document and builds the
:class:`~cdpr_sym.robot.RobotSpec`, raising :class:`cdpr_sym.errors.InputError` with the file,
the key path (``cables[3].anchor``, cables numbered from 1) and what was expected.

Used by :func:`cdpr_sym.robot.parse_robot` (and by :mod:`cdpr_sym.bodies` for obstacles files).
"""

from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np

from cdpr_sym.bodies import obstacles, platform_body
from cdpr_sym.cable_models import cable_models
from cdpr_sym.errors import InputError
from cdpr_sym.messages import digits, join_key, quote_key, type_name
from cdpr_sym.robot import (
    _CABLE_KEYS,
    _LIMIT_KEYS,
    _PLATFORM_KEYS,
    _TOP_KEYS,
    _WINCH_KEYS,
    BOUNDS,
    MAX_NAME_LENGTH,
    MIN_FMAX,
    NAME_PATTERN,
    RobotSpec,
    Winch,
    _vec,
)


class _Validator:
    """Walks a parsed TOML document and raises an InputError naming file and key path."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, message: str) -> InputError:
        return InputError(f"{self.source}: {path}: {message}")

    # -- primitive checks ----------------------------------------------------------------

    def table(self, value: Any, path: str, allowed: set[str], required: set[str]) -> dict:
        if not isinstance(value, dict):
            raise self.fail(path, f"expected a table, got {type_name(value)}")
        for key in value:
            if key not in allowed:
                raise self.fail(
                    join_key(path, quote_key(key)),
                    f"unknown key (expected one of: {', '.join(sorted(allowed))})",
                )
        for key in sorted(required):
            if key not in value:
                raise self.fail(join_key(path, key), "missing required key")
        return value

    def number(self, value: Any, path: str, kind: str | None = None) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(path, f"expected a number, got {type_name(value)}")
        if isinstance(value, int) and abs(value) > sys.float_info.max:
            raise self.fail(
                path,
                f"expected a number within +-{sys.float_info.max:.4g} (a double), got an "
                f"integer of about {digits(value)} digits",
            )
        if not math.isfinite(value):
            raise self.fail(path, f"expected a finite number, got {value}")
        if kind is not None:
            bound, unit = BOUNDS[kind]
            if abs(value) > bound:
                raise self.fail(
                    path,
                    f"expected a {kind} of magnitude at most {bound:g} {unit} (a larger one "
                    f"is not a physical robot), got {float(value):g}",
                )
        return float(value)

    def vector(
        self, value: Any, path: str, n: int, kinds: str | tuple[str, ...] | None = None
    ) -> np.ndarray:
        if not isinstance(value, list):
            raise self.fail(path, f"expected {n} numbers, got {type_name(value)}")
        if len(value) != n:
            raise self.fail(path, f"expected {n} numbers, got {len(value)}")
        kinds = (kinds,) * n if kinds is None or isinstance(kinds, str) else kinds
        return np.array([self.number(v, f"{path}[{i}]", kinds[i]) for i, v in enumerate(value)])

    def matrix3(self, value: Any, path: str, kind: str | None = None) -> np.ndarray:
        if not isinstance(value, list) or len(value) != 3:
            got = len(value) if isinstance(value, list) else type_name(value)
            raise self.fail(path, f"expected a 3x3 matrix (3 rows of 3 numbers), got {got} rows")
        return np.array([self.vector(row, f"{path}[{i}]", 3, kind) for i, row in enumerate(value)])

    # -- the document ----------------------------------------------------------------------

    def robot(self, doc: dict) -> RobotSpec:
        self.table(doc, "", _TOP_KEYS, {"name", "platform", "limits", "cables"})
        name = doc["name"]
        if not isinstance(name, str):
            raise self.fail("name", f"expected a string, got {type_name(name)}")
        if len(name) > MAX_NAME_LENGTH:
            raise self.fail(
                "name",
                f"expected at most {MAX_NAME_LENGTH} characters (the name prefixes every "
                f"generated C symbol and file, e.g. lib<name>.so), got {len(name)}",
            )
        if not NAME_PATTERN.match(name):
            raise self.fail(
                "name",
                f"expected a name matching [a-z][a-z0-9_]* (it is the C symbol prefix), "
                f"got {name!r}",
            )
        description = doc.get("description", "")
        if not isinstance(description, str):
            raise self.fail("description", f"expected a string, got {type_name(description)}")
        gravity = (
            self.vector(doc["gravity"], "gravity", 3, "gravity")
            if "gravity" in doc
            else np.array([0.0, 0.0, -9.81])
        )

        plat = self.table(doc["platform"], "platform", _PLATFORM_KEYS, {"mass", "inertia"})
        mass = self.number(plat["mass"], "platform.mass", "mass")
        if mass <= 0:
            raise self.fail("platform.mass", f"expected a mass > 0, got {mass:g}")
        com = (
            self.vector(plat["com"], "platform.com", 3, "length") if "com" in plat else np.zeros(3)
        )
        inertia = self.matrix3(plat["inertia"], "platform.inertia", "inertia")
        self.check_inertia(inertia)
        home = (
            self.vector(plat["home"], "platform.home", 6, ("length",) * 3 + ("angle",) * 3)
            if "home" in plat
            else np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        )

        lim = self.table(doc["limits"], "limits", _LIMIT_KEYS, _LIMIT_KEYS)
        fmin = self.number(lim["fmin"], "limits.fmin", "force")
        fmax = self.number(lim["fmax"], "limits.fmax", "force")
        self.check_limits(fmin, fmax, "limits")

        winch = None
        if "winch" in doc:
            w = self.table(doc["winch"], "winch", _WINCH_KEYS, _WINCH_KEYS)
            winch = Winch(
                inertia=self.number(w["inertia"], "winch.inertia", "winch"),
                damping=self.number(w["damping"], "winch.damping", "winch"),
                radius=self.number(w["radius"], "winch.radius", "winch"),
            )
            if winch.inertia < 0:
                raise self.fail("winch.inertia", f"expected >= 0, got {winch.inertia:g}")
            if winch.damping < 0:
                raise self.fail("winch.damping", f"expected >= 0, got {winch.damping:g}")
            if winch.radius <= 0:
                raise self.fail("winch.radius", f"expected a radius > 0, got {winch.radius:g}")

        cables = doc["cables"]
        if not isinstance(cables, list):
            raise self.fail("cables", f"expected an array of tables, got {type_name(cables)}")
        if len(cables) < 6:
            raise self.fail(
                "cables", f"expected at least 6 cables for a 6-DOF platform, got {len(cables)}"
            )
        anchors, attachments, fmins, fmaxs = [], [], [], []
        for i, cable in enumerate(cables, start=1):
            path = f"cables[{i}]"
            self.table(cable, path, _CABLE_KEYS, {"anchor", "attachment"})
            anchors.append(self.vector(cable["anchor"], f"{path}.anchor", 3, "length"))
            attachments.append(self.vector(cable["attachment"], f"{path}.attachment", 3, "length"))
            lo = self.number(cable["fmin"], f"{path}.fmin", "force") if "fmin" in cable else fmin
            hi = self.number(cable["fmax"], f"{path}.fmax", "force") if "fmax" in cable else fmax
            self.check_limits(lo, hi, path)
            fmins.append(lo)
            fmaxs.append(hi)
        self.check_duplicates(anchors, attachments)
        return RobotSpec(
            name=name,
            description=description,
            gravity=gravity,
            mass=mass,
            com=com,
            inertia=inertia,
            home=home,
            anchors=np.array(anchors),
            attachments=np.array(attachments),
            fmin=np.array(fmins),
            fmax=np.array(fmaxs),
            winch=winch,
            source=self.source,
            cable_models=cable_models(self, doc),
            platform_body=platform_body(self, plat),
            obstacles=obstacles(self, doc),
        )

    def check_duplicates(self, anchors: list[np.ndarray], attachments: list[np.ndarray]) -> None:
        """Refuse two cables with the same anchor and attachment: one pass over a hash table
        of the six coordinates, O(m) (0.0 and -0.0 are the same coordinate)."""
        first: dict[tuple[float, ...], int] = {}
        for i, (a, b) in enumerate(zip(anchors, attachments, strict=True), start=1):
            key = (*(a + 0.0).tolist(), *(b + 0.0).tolist())
            j = first.setdefault(key, i)
            if j != i:
                raise self.fail(
                    f"cables[{i}]",
                    f"same anchor and attachment as cables[{j}] (a duplicated cable)",
                )

    def check_limits(self, fmin: float, fmax: float, path: str) -> None:
        if fmin < 0:
            raise self.fail(f"{path}.fmin", f"expected fmin >= 0 (cables only pull), got {fmin:g}")
        if fmin >= fmax:
            raise self.fail(f"{path}.fmax", f"expected fmax > fmin = {fmin:g}, got fmax = {fmax:g}")
        if fmax < MIN_FMAX:
            raise self.fail(
                f"{path}.fmax",
                f"expected fmax >= {MIN_FMAX:g} N (tension limits are solved in units of fmax; "
                f"below that they overflow), got {fmax:g}",
            )

    def check_inertia(self, inertia: np.ndarray) -> None:
        path = "platform.inertia"
        scale = float(np.abs(inertia).max())
        if scale == 0:
            raise self.fail(path, "expected a positive definite matrix, got zeros")
        unit = inertia / scale  # entries in [-1, 1]: no overflow below
        if np.abs(unit - unit.T).max() > 1e-9:
            raise self.fail(path, "expected a symmetric matrix (I[i][j] == I[j][i])")
        eig = np.linalg.eigvalsh(unit) * scale
        if eig[0] <= 1e-12 * scale:
            raise self.fail(
                path,
                "expected a positive definite matrix, got principal moments " + _vec(eig),
            )
        if eig[0] + eig[1] < eig[2] * (1 - 1e-9):
            raise self.fail(
                path,
                f"principal moments {_vec(eig)} violate the triangle inequality "
                f"I1 + I2 >= I3 (no rigid body has them)",
            )
