"""cdpr-sym: CasADi symbolic modelling, code generation and verification for cable-driven
parallel robots, with the robust neuro-adaptive controller (RNAC) of Barhaghtalab et al. 2016.
"""

from __future__ import annotations

__version__ = "0.1.0"

from cdpr_sym.errors import CdprError, InputError, NoSolution  # noqa: E402
from cdpr_sym.robot import RobotSpec, builtin_names, load_robot, parse_robot  # noqa: E402

__all__ = [
    "CdprError",
    "InputError",
    "NoSolution",
    "RobotSpec",
    "builtin_names",
    "load_robot",
    "parse_robot",
    "CdprModel",
]


def __getattr__(name: str):
    # CdprModel imports casadi: load it on first use so `cdpr-sym robots` starts fast.
    if name == "CdprModel":
        from cdpr_sym.model import CdprModel

        return CdprModel
    raise AttributeError(name)
