"""Hand-typed CASPR and WireX files for the interop tests (layouts as in the public tools).

IPANEMA1_*: CASPR's IPAnema_1 model (data/model_config/models/SCDM/spatial_manipulators/
IPAnema_1) in CASPR's layout: the DOCTYPE line, joint limits, two cable sets.
ROTATED_*: a robot written for this test: rotated initial pose, CoM offset, inertia about the
joint, attachments relative to the CoM.
"""

from __future__ import annotations

IPANEMA1_BODIES = """<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE bodies_system SYSTEM "../../../../templates/bodies.dtd">
<bodies_system>
    <links display_range="-5 5 -4 4 -0.5 4" view_angle="-37 32">
      <link_rigid num="1" name="IPAnema 1 (Fraunhofer IPA)">
        <joint type="SPATIAL_EULER_XYZ" q_initial="0 0 1.0 0 0 0"
          q_min="-4.5 -3.5 0.0 -3.1416 -3.1416 -3.1416"
          q_max="4.5 3.5 3.5 3.1416 3.1416 3.1416"/>
        <physical>
          <mass>25.0</mass>
          <com_location>0.0 0.0 0.0</com_location>
          <end_location>0.0 0.0 0.0</end_location>
          <inertia ref="com">
            <Ixx>14.0</Ixx>
            <Iyy>14.0</Iyy>
            <Izz>14.0</Izz>
            <Ixy>0.0</Ixy>
            <Ixz>0.0</Ixz>
            <Iyz>0.0</Iyz>
          </inertia>
        </physical>
        <parent>
          <num>0</num>
          <location>0.0 0.0 0.0</location>
        </parent>
      </link_rigid>
    </links>
</bodies_system>
"""


def cable(name: str, fmin: str, fmax: str, anchor: str, attachment: str, ref: str = "joint") -> str:
    """One <cable_ideal> block in CASPR's layout."""
    return f"""    <cable_ideal name="{name}" attachment_reference="{ref}">
      <properties>
        <force_min>{fmin}</force_min>
        <force_max>{fmax}</force_max>
      </properties>
      <attachments>
        <attachment>
          <link>0</link>
          <location>{anchor}</location>
        </attachment>
        <attachment>
          <link>1</link>
          <location>{attachment}</location>
        </attachment>
      </attachments>
    </cable_ideal>
"""


_ORIGINAL = [
    ("-2.0 1.5 2.0", "-0.06 0.06 0.0"),
    ("2.0 1.5 2.0", "0.06 0.06 0.0"),
    ("2.0 -1.5 2.0", "0.06 -0.06 0.0"),
    ("-2.0 -1.5 2.0", "-0.06 -0.06 0.0"),
    ("-2.0 1.5 0.0", "-0.06 0.06 0.0"),
    ("2.0 1.5 0.0", "0.06 0.06 0.0"),
    ("2.0 -1.5 0.0", "0.06 -0.06 0.0"),
    ("-2.0 -1.5 0.0", "-0.06 -0.06 0.0"),
]
_IROS = [
    ("-2.0 3.0 5.0", "0.65 0.125 0.25", "720"),
    ("4.0 3.0 5.0", "-0.65 0.125 0.25", "720"),
    ("4.0 -1.5 5.0", "0.65 -0.125 0.25", "720"),
    ("-4.0 -3.0 5.0", "-0.65 -0.125 0.25", "720"),
    ("-4.0 3.0 1.0", "-0.75 0.10 0.75", "720"),
    ("4.0 3.0 1.0", "0.75 0.10 0.75", "200"),
    ("4.0 -3.0 1.0", "0.75 -0.10 0.75", "720"),
    ("-4.0 -3.0 1.0", "-0.75 -0.10 0.75", "720"),
]
IROS_SET = [(a, b, float(f)) for a, b, f in _IROS]

IPANEMA1_CABLES = (
    '<?xml version="1.0" encoding="utf-8"?>\n'
    '<!DOCTYPE cables SYSTEM "../../../../templates/cables.dtd">\n\n'
    '<cables default_cable_set="original">\n  <cable_set id="original">\n'
    + "".join(cable(f"cable {i}", "0.0", "720", a, b) for i, (a, b) in enumerate(_ORIGINAL, 1))
    + '  </cable_set>\n  <cable_set id="IROS_CASPR_2016">\n'
    + "".join(cable(f"cable {i}", "0.0", f, a, b) for i, (a, b, f) in enumerate(_IROS, 1))
    + "  </cable_set>\n</cables>\n"
)

# --- a rotated robot with a CoM offset (written for the tests) ------------------------------
ROTATED_Q = (0.1, -0.2, 1.5, 0.3, -0.2, 0.5)  # CASPR: x y z a b g, R = Rx(a) Ry(b) Rz(g)
ROTATED_COM = (0.02, -0.01, 0.1)
ROTATED_MASS = 12.0
ROTATED_I_JOINT = {"Ixx": 2.5, "Iyy": 2.1, "Izz": 1.8, "Ixy": 0.05, "Ixz": -0.02, "Iyz": 0.03}
ROTATED_ANCHORS = [
    (-2.1, 1.6, 3.0),
    (2.0, 1.5, 3.1),
    (2.2, -1.4, 2.9),
    (-1.9, -1.6, 3.0),
    (-2.0, 1.5, 0.1),
    (2.1, 1.6, 0.0),
    (1.9, -1.5, 0.2),
    (-2.0, -1.4, 0.0),
]
ROTATED_R_GA = [  # attachment locations relative to the CoM (attachment_reference="com")
    (-0.2, 0.15, 0.05),
    (0.2, 0.15, 0.05),
    (0.2, -0.15, 0.05),
    (-0.2, -0.15, 0.05),
    (-0.2, 0.15, -0.15),
    (0.2, 0.15, -0.15),
    (0.2, -0.15, -0.15),
    (-0.2, -0.15, -0.15),
]
ROTATED_FMIN, ROTATED_FMAX = 5.0, 600.0

ROTATED_BODIES = f"""<?xml version="1.0" encoding="utf-8"?>
<bodies_system>
  <links display_range="-3 3 -3 3 0 3" view_angle="-37 32">
    <link_rigid num="1" name="Rotated test platform">
      <joint type="SPATIAL_EULER_XYZ" q_initial="{" ".join(map(str, ROTATED_Q))}"/>
      <physical>
        <mass>{ROTATED_MASS}</mass>
        <com_location>{" ".join(map(str, ROTATED_COM))}</com_location>
        <end_location>0 0 0</end_location>
        <inertia ref="joint">
{"".join(f"          <{k}>{v}</{k}>{chr(10)}" for k, v in ROTATED_I_JOINT.items())}\
        </inertia>
      </physical>
      <parent>
        <num>0</num>
        <location>0 0 0</location>
      </parent>
    </link_rigid>
  </links>
</bodies_system>
"""

ROTATED_CABLES = (
    '<?xml version="1.0" encoding="utf-8"?>\n<cables default_cable_set="test">\n'
    '  <cable_set id="test">\n'
    + "".join(
        cable(
            f"cable {i}",
            str(ROTATED_FMIN),
            str(ROTATED_FMAX),
            " ".join(map(str, a)),
            " ".join(map(str, r)),
            ref="com",
        )
        for i, (a, r) in enumerate(zip(ROTATED_ANCHORS, ROTATED_R_GA, strict=True), 1)
    )
    + "  </cable_set>\n</cables>\n"
)


def wcrfx_chain(i: int, base: tuple, platform: tuple) -> str:
    """One <chain> in the layout WireLib's CRobotData::setXmlNode writes."""
    rot = 'a11="1" a21="0" a31="0" a12="0" a22="1" a32="0" a13="0" a23="0" a33="1"'
    return (
        f'      <chain id="{i}" winchtype="IPAnema-Winch">\n'
        f'        <base x="{base[0]}" y="{base[1]}" z="{base[2]}" {rot} radius="0.1" />\n'
        f'        <platform x="{platform[0]}" y="{platform[1]}" z="{platform[2]}" {rot} />\n'
        "      </chain>\n"
    )


WCRFX_IPANEMA = (
    '<?xml version="1.0" ?>\n<models version="0.32">\n'
    '    <robot name="IPAnema 1" id="" author="" description="" generator="Wirelib Model writer"'
    ' motionpattern="3R3T">\n    <geometry>\n'
    + "".join(
        wcrfx_chain(i, tuple(map(float, a.split())), tuple(map(float, b.split())))
        for i, (a, b) in enumerate(_ORIGINAL, 1)
    )
    + "    </geometry>\n"
    '    <platform name="default_platform" description="default_desc" mass="25" swing_angle="50">\n'
    '      <inertiatensor Ixx="14" Ixy="0" Ixz="0" Iyx="0" Iyy="14" Iyz="0"'
    ' Izx="0" Izy="0" Izz="14" />\n'
    '      <centerofgravity x="0" y="0" z="0" />\n'
    "    </platform>\n"
    '    <controller ipo_clock="4" />\n'
    "  </robot>\n"
    '  <cable name="Dyneema" elasticity="1e+11" radius="0.002" breaking_load="4000" damping="0"'
    ' weight="0.005" minimum_load="0" max_length="10" meter_cost="1" material="Dyneema" />\n'
    '  <winch name="IPAnema-Winch" description="">\n'
    '    <cable nr_cables="1" f_max="720" f_hold_max="1000" l_min="0" />\n'
    '    <motor motor_type="" inertia="0.001" gear_ratio="1" />\n'
    '    <drum r_drum="0.05" />\n'
    "  </winch>\n"
    "</models>\n"
)
