"""The robot as a MuJoCo model (MJCF): the exporter, and the model ``verification/`` checks.

Layout:

- ``<worldbody>`` holds one site per anchor a_i (``anchor1`` ...) and the ``platform`` body;
- the platform body starts at the home pose (``pos`` = c, ``quat`` = R(home) as [w, x, y, z]),
  so that MuJoCo's initial state ``qpos0`` is the home pose. It has a free joint, an
  ``<inertial>`` with the mass, ``pos`` = CoM (platform frame) and ``fullinertia`` = the
  inertia about the CoM in platform axes, and one site per attachment b_i (``attachment1`` ...)
  in the platform frame;
- one spatial tendon per cable (``cable1`` ...) from its anchor site to its attachment site,
  whose length is the cable length |l_i|;
- one ``<general>`` actuator per cable on its tendon, gear 1;
- gravity is the robot's, contacts are disabled (there are no geoms).

Sign convention of the tension actuators: MuJoCo's tendon actuators push and pull. An
actuator force u on a tendon adds the generalised force ten_J^T u (ten_J = d length / d qvel),
so u > 0 lengthens the tendon (pushes). A cable of tension f >= 0 pulls its attachment towards
its anchor, so **u = ctrl = -f**: the actuators take the negated tensions. Their ranges say
so: ``ctrlrange`` and ``forcerange`` are [-fmax_i, -fmin_i] (limited), i.e. the tension
f = -ctrl lies in [fmin_i, fmax_i]; MuJoCo clamps a control outside it.

Free joint conventions (checked in tests/test_verification_engines.py): qpos = [c; quaternion
(w, x, y, z)], qvel = [c' (world frame); omega_body = R^T omega_world].
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import TYPE_CHECKING

import numpy as np

from cdpr_sym.interop.rotations import matrix_ours, quaternion
from cdpr_sym.interop.xmltree import vector_text

if TYPE_CHECKING:
    from cdpr_sym.robot import RobotSpec

SIGN_NOTE = (
    " Tension actuators: ctrl = -f (tension f >= 0; MuJoCo's tendon actuators push for ctrl > 0)."
    " ctrlrange = forcerange = [-fmax, -fmin]. "
)


def mjcf(spec: RobotSpec) -> str:
    """The MJCF (XML text) of a robot.

    Parameters
    ----------
    spec : RobotSpec
        The robot.

    Returns
    -------
    str
        The ``<mujoco>`` document (see the module docstring for its layout and sign
        convention).
    """
    inertia = np.asarray(spec.inertia, dtype=float)
    home = np.asarray(spec.home, dtype=float)
    root = ET.Element("mujoco", model=spec.name)
    root.append(ET.Comment(f" cdpr-sym robot {spec.name}. " + SIGN_NOTE))
    ET.SubElement(root, "compiler", angle="radian")
    option = ET.SubElement(root, "option", gravity=vector_text(spec.gravity))
    ET.SubElement(option, "flag", contact="disable")
    world = ET.SubElement(root, "worldbody")
    for i, a in enumerate(spec.anchors, start=1):
        ET.SubElement(world, "site", name=f"anchor{i}", pos=vector_text(a))
    body = ET.SubElement(
        world,
        "body",
        name="platform",
        pos=vector_text(home[0:3]),
        quat=vector_text(quaternion(matrix_ours(home[3:6]))),
    )
    ET.SubElement(body, "freejoint", name="platform")
    full = [
        inertia[0, 0],
        inertia[1, 1],
        inertia[2, 2],
        inertia[0, 1],
        inertia[0, 2],
        inertia[1, 2],
    ]
    ET.SubElement(
        body,
        "inertial",
        pos=vector_text(spec.com),
        mass=repr(float(spec.mass)),
        fullinertia=vector_text(full),
    )
    for i, b in enumerate(spec.attachments, start=1):
        ET.SubElement(body, "site", name=f"attachment{i}", pos=vector_text(b))
    tendon = ET.SubElement(root, "tendon")
    m = len(spec.anchors)
    for i in range(1, m + 1):
        spatial = ET.SubElement(tendon, "spatial", name=f"cable{i}")
        ET.SubElement(spatial, "site", site=f"anchor{i}")
        ET.SubElement(spatial, "site", site=f"attachment{i}")
    actuator = ET.SubElement(root, "actuator")
    for i, (lo, hi) in enumerate(zip(spec.fmin, spec.fmax, strict=True), start=1):
        limits = vector_text([-hi, -lo])
        ET.SubElement(
            actuator,
            "general",
            name=f"cable{i}",
            tendon=f"cable{i}",
            gear="1",
            ctrllimited="true",
            ctrlrange=limits,
            forcelimited="true",
            forcerange=limits,
        )
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"
