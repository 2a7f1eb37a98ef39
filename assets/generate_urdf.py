#!/usr/bin/env python3
"""Write assets/go2_wx250s.urdf from the public figures tabulated in docs/ROBOT.md.

Why a generator rather than a hand-edited URDF: several bodies of the robot are
fused (trunk + arm base, calf + foot, gripper + bar + horn + fingers) and the root
link frame is moved to the fused trunk's centre of mass (Rapier's free root only
conserves momentum when the root frame sits at its COM). Those merges are
parallel-axis sums that are easy to get wrong by hand and easy to check here.

Only the standard library is used. Run: python3 assets/generate_urdf.py
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

# --------------------------------------------------------------------------
# Rigid-body algebra (SI units: kg, m, kg*m^2).
# An inertia is (mass, com[3], I[3x3] about the COM, in the link frame).
# --------------------------------------------------------------------------


def tensor(ixx, iyy, izz, ixy=0.0, ixz=0.0, iyz=0.0):
    return [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]


def body(mass, com, itensor):
    return (mass, list(com), itensor)


def shifted(b, offset):
    """The same body expressed in a frame whose origin is at -offset (pure translation)."""
    m, c, i = b
    return (m, [c[k] + offset[k] for k in range(3)], i)


def merge(*bodies):
    """Combined mass, COM and inertia about the combined COM (parallel-axis theorem)."""
    m = sum(b[0] for b in bodies)
    com = [sum(b[0] * b[1][k] for b in bodies) / m for k in range(3)]
    out = [[0.0] * 3 for _ in range(3)]
    for bm, bc, bi in bodies:
        d = [bc[k] - com[k] for k in range(3)]
        d2 = sum(x * x for x in d)
        for r in range(3):
            for s in range(3):
                out[r][s] += bi[r][s] + bm * ((d2 if r == s else 0.0) - d[r] * d[s])
    return (m, com, out)


def mirror_y(b):
    """Left -> right mirror of a body: y of the COM and the ixy, iyz products flip."""
    m, c, i = b
    return (
        m,
        [c[0], -c[1], c[2]],
        tensor(i[0][0], i[1][1], i[2][2], -i[0][1], i[0][2], -i[1][2]),
    )


# --------------------------------------------------------------------------
# Go2 (unitree_ros go2_description URDF, S3 in docs/ROBOT.md), link frames.
# --------------------------------------------------------------------------
TRUNK = body(
    6.921, (0.021112, 0.0, -0.005366), tensor(0.02448, 0.098077, 0.107, 0.00012166, 0.0014849, -3.12e-05)
)
HIP_FL = body(
    0.678, (-0.0054, 0.00194, -0.000105), tensor(0.00048, 0.000884, 0.000596, -3.01e-06, 1.11e-06, -1.42e-06)
)
THIGH_L = body(
    1.152, (-0.00374, -0.0223, -0.0327), tensor(0.00584, 0.0058, 0.00103, 8.72e-05, -0.000289, 0.000808)
)
CALF_L = body(
    0.154, (0.00548, -0.000975, -0.115), tensor(0.00108, 0.0011, 3.29e-05, 3.4e-07, 1.72e-05, 8.28e-06)
)
FOOT = body(0.04, (0.0, 0.0, -0.213), tensor(9.6e-06, 9.6e-06, 9.6e-06))
CALF_FOOT_L = merge(CALF_L, FOOT)

HIP_X, HIP_Y, THIGH_Y, LEG_LEN = 0.1934, 0.0465, 0.0955, 0.213
FOOT_RADIUS = 0.022
FOOT_CENTRE_IN_CALF = (-0.002, 0.0, -0.213)
LEG_LIMITS = {  # (lower, upper) rad; effort N*m; velocity rad/s
    "hip": ((-1.0472, 1.0472), 23.7, 30.1),
    "thigh_front": ((-1.5708, 3.4907), 23.7, 30.1),
    "thigh_rear": ((-0.5236, 4.5379), 23.7, 30.1),
    "calf": ((-2.7227, -0.83776), 45.43, 15.70),
}


def hip_body(leg):
    b = HIP_FL
    if leg[1] == "R":
        b = mirror_y(b)
    if leg[0] == "R":  # front -> rear: x of the COM and ixy, ixz flip
        m, c, i = b
        b = (m, [-c[0], c[1], c[2]], tensor(i[0][0], i[1][1], i[2][2], -i[0][1], -i[0][2], i[1][2]))
    return b


# --------------------------------------------------------------------------
# WX250s (interbotix wx250s.urdf.xacro, S6), tensors rotated into link frames (W3).
# --------------------------------------------------------------------------
ARM_MOUNT = (0.1181, 0.0, 0.057)  # arm base_link origin in the Go2 trunk frame (S11)
ARM_BASE = body(
    0.538736,
    (-0.0380446, 0.000613892, 0.0193354),
    tensor(0.0006921, 0.002115, 0.002524, 1.635e-05, -4.642e-05, 6.998e-07),
)
SHOULDER = body(
    0.480879,
    (2.23482e-05, 4.14609e-05, 0.0066287),
    tensor(0.0005557, 0.000379, 0.0005889, -2.2e-09, -1.2245e-06, -3.561e-07),
)
UPPER_ARM = body(
    0.430811,
    (0.0171605, 2.725e-07, 0.191323),
    tensor(0.003587, 0.003463, 0.0004566, 1e-10, -0.0004272, -2e-10),
)
UPPER_FOREARM = body(
    0.234589, (0.107963, 0.000115876, 0.0), tensor(3.971e-05, 0.0008878, 0.000888, 2.3528e-06, 0.0, 0.0)
)
LOWER_FOREARM = body(
    0.220991, (0.0374395, 0.00522252, 0.0), tensor(6.369e-05, 0.0001677, 0.0001834, 2.292e-05, 0.0, 0.0)
)
WRIST = body(
    0.084957,
    (0.04236, -1.0663e-05, 0.010577),
    tensor(2.822e-05, 3.082e-05, 3.152e-05, -1.91e-08, -2.5481e-06, 2.3e-09),
)
GRIPPER = body(
    0.072885, (0.021631, 2.516e-07, 0.01141), tensor(1.836e-05, 2.537e-05, 1.674e-05, 0.0, -4.34e-07, 0.0)
)
GRIPPER_BAR = body(
    0.034199,
    (0.009687, 8.177e-07, 0.004962),
    tensor(2.843e-05, 7.4125e-06, 2.86e-05, 8e-10, 1.3889e-06, -6e-10),
)
GRIPPER_HORN = body(
    0.00434, (0.000846, -1.6817e-06, 4.2e-05), tensor(1.1156e-06, 5.923e-07, 5.743e-07, 0.0, 4e-10, 3.195e-07)
)
FINGER = body(0.016246, (0.013816, 0.0, 0.0), tensor(1.5506e-06, 4.731e-06, 3.7467e-06, 4.56e-07, 0.0, 0.0))
EE_ARM_X, HORN_X, FINGERS_X, EE_GRIPPER_X = 0.043, 0.0055, 0.023, 0.027575
FINGER_OPENING = 0.015  # each finger at +-15 mm: the closed 30 mm gripper (fixed, not actuated)
# Gripper in the gripper_link frame: link + bar + horn + both fingers (dummy links dropped).
GRIPPER_FUSED = merge(
    GRIPPER,
    shifted(GRIPPER_BAR, (EE_ARM_X, 0, 0)),
    shifted(GRIPPER_HORN, (EE_ARM_X + HORN_X, 0, 0)),
    shifted(FINGER, (EE_ARM_X + FINGERS_X, FINGER_OPENING, 0)),
    shifted(FINGER, (EE_ARM_X + FINGERS_X, -FINGER_OPENING, 0)),
)
EE_IN_GRIPPER = (EE_ARM_X + FINGERS_X + EE_GRIPPER_X, 0.0, 0.0)  # 0.093575: between the pads

# The arm: (link, parent, origin in parent, axis, (lower, upper), effort, velocity, body).
# Efforts are the Dynamixel stall torques at 12 V (S10): XM430-W350 4.1 N*m, doubled on the
# shoulder and elbow (two servos each), XL430-W250 1.5 N*m on the wrist rotate; the
# firmware velocity limit is pi rad/s on every servo (S7).
ARM = [
    ("shoulder_link", "base", None, (0, 0, 1), (-3.14158, 3.14158), 4.1, math.pi, SHOULDER, "waist"),
    (
        "upper_arm_link",
        "shoulder_link",
        (0, 0, 0.03865),
        (0, 1, 0),
        (-1.884956, 1.989675),
        8.2,
        math.pi,
        UPPER_ARM,
        "shoulder",
    ),
    (
        "upper_forearm_link",
        "upper_arm_link",
        (0.04975, 0, 0.25),
        (0, 1, 0),
        (-2.146755, 1.605703),
        8.2,
        math.pi,
        UPPER_FOREARM,
        "elbow",
    ),
    (
        "lower_forearm_link",
        "upper_forearm_link",
        (0.175, 0, 0),
        (1, 0, 0),
        (-3.14158, 3.14158),
        4.1,
        math.pi,
        LOWER_FOREARM,
        "forearm_roll",
    ),
    (
        "wrist_link",
        "lower_forearm_link",
        (0.075, 0, 0),
        (0, 1, 0),
        (-1.745329, 2.146755),
        4.1,
        math.pi,
        WRIST,
        "wrist_angle",
    ),
    (
        "gripper_link",
        "wrist_link",
        (0.065, 0, 0),
        (1, 0, 0),
        (-3.14158, 3.14158),
        1.5,
        math.pi,
        GRIPPER_FUSED,
        "wrist_rotate",
    ),
]
ARM_SHOULDER_IN_BASE = (0.0, 0.0, 0.072)  # shoulder_link origin in the arm base_link

# Primitive collision boxes for the arm (size, centre) in each link frame, from the mesh bounds (W6).
ARM_BOXES = {
    "shoulder_link": [((0.1022, 0.1022, 0.0525), (0, 0, 0.0232))],
    "upper_arm_link": [((0.0754, 0.1082, 0.2829), (0.0233, 0, 0.1270))],
    "upper_forearm_link": [((0.1894, 0.0424, 0.0425), (0.0803, 0, 0))],
    "lower_forearm_link": [((0.0907, 0.0597, 0.0490), (0.0409, 0.0054, 0))],
    "wrist_link": [((0.0684, 0.0440, 0.0553), (0.0308, 0, 0.0076))],
    "gripper_link": [
        ((0.0430, 0.0400, 0.0553), (0.0215, 0, 0.0076)),
        ((0.0280, 0.1035, 0.0493), (EE_ARM_X + 0.0140, 0, 0.0106)),
        ((0.0553, 0.0160, 0.0290), (EE_ARM_X + FINGERS_X + 0.0155, FINGER_OPENING - 0.0030, 0)),
        ((0.0553, 0.0160, 0.0290), (EE_ARM_X + FINGERS_X + 0.0155, -FINGER_OPENING + 0.0030, 0)),
    ],
}

# --------------------------------------------------------------------------
# The root: Go2 trunk fused with the arm base_link, framed at the fused COM.
# --------------------------------------------------------------------------
ROOT_TRUNK_FRAME = merge(TRUNK, shifted(ARM_BASE, ARM_MOUNT))
ROOT_COM = ROOT_TRUNK_FRAME[1]  # Go2 trunk-frame position of the root link frame


def in_root(p):
    """A point given in the Go2 trunk frame, expressed in the root (COM-centred) frame."""
    return tuple(p[k] - ROOT_COM[k] for k in range(3))


def f(x):
    s = f"{x:.9g}"
    return "0" if s in ("-0", "0") else s


def vec(v):
    return " ".join(f(x) for x in v)


def inertial_xml(b, indent="    "):
    m, c, i = b
    return (
        f"{indent}<inertial>\n"
        f'{indent}  <origin xyz="{vec(c)}" rpy="0 0 0"/>\n'
        f'{indent}  <mass value="{f(m)}"/>\n'
        f'{indent}  <inertia ixx="{f(i[0][0])}" ixy="{f(i[0][1])}" ixz="{f(i[0][2])}" '
        f'iyy="{f(i[1][1])}" iyz="{f(i[1][2])}" izz="{f(i[2][2])}"/>\n'
        f"{indent}</inertial>\n"
    )


def shape_xml(kind, geometry, xyz, rpy=(0, 0, 0), indent="    "):
    origin = f'<origin xyz="{vec(xyz)}" rpy="{vec(rpy)}"/>'
    out = ""
    for tag in ("visual", "collision"):
        out += (
            f"{indent}<{tag}>\n{indent}  {origin}\n"
            f"{indent}  <geometry><{kind} {geometry}/></geometry>\n{indent}</{tag}>\n"
        )
    return out


def box(size, centre, rpy=(0, 0, 0)):
    return shape_xml("box", f'size="{vec(size)}"', centre, rpy)


def cylinder(radius, length, centre, rpy=(0, 0, 0)):
    return shape_xml("cylinder", f'radius="{f(radius)}" length="{f(length)}"', centre, rpy)


def sphere(radius, centre):
    return shape_xml("sphere", f'radius="{f(radius)}"', centre)


def link_xml(name, b, shapes):
    return f'  <link name="{name}">\n{inertial_xml(b)}{"".join(shapes)}  </link>\n'


def joint_xml(name, parent, child, xyz, axis, limits, effort, velocity):
    lo, hi = limits
    return (
        f'  <joint name="{name}" type="revolute">\n'
        f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
        f'    <origin xyz="{vec(xyz)}" rpy="0 0 0"/>\n    <axis xyz="{vec(axis)}"/>\n'
        f'    <limit lower="{f(lo)}" upper="{f(hi)}" effort="{f(effort)}" velocity="{f(velocity)}"/>\n'
        f"  </joint>\n"
    )


def generate() -> str:
    out = [
        '<?xml version="1.0"?>\n',
        "<!-- GENERATED by assets/generate_urdf.py from the figures in docs/ROBOT.md; do not edit. -->\n",
        "<!-- Unitree Go2 with an Interbotix WX250s 6-DoF arm. Units: m, kg, kg*m^2, rad, N*m, rad/s. -->\n",
        "<!-- The root link 'base' is the Go2 trunk fused with the arm base; its frame is the fused\n"
        f"     centre of mass, at {vec(ROOT_COM)} in the Go2 trunk frame (axes parallel). -->\n",
        '<robot name="go2_wx250s">\n',
        '  <mujoco><compiler fusestatic="false" discardvisual="false" balanceinertia="false"/></mujoco>\n',
    ]
    root_inertial = (ROOT_TRUNK_FRAME[0], (0.0, 0.0, 0.0), ROOT_TRUNK_FRAME[2])
    arm_base = tuple(ARM_MOUNT[k] for k in range(3))
    out.append(
        link_xml(
            "base",
            root_inertial,
            [
                box((0.3762, 0.0935, 0.114), in_root((0, 0, 0))),
                cylinder(0.05, 0.09, in_root((0.285, 0, 0.01))),
                sphere(0.047, in_root((0.293, 0, -0.06))),
                box(
                    (0.2335, 0.1531, 0.0716),
                    in_root(tuple(arm_base[k] + (-0.0402, 0, 0.0358)[k] for k in range(3))),
                ),
            ],
        )
    )
    for leg in ("FL", "FR", "RL", "RR"):
        sx = 1.0 if leg[0] == "F" else -1.0
        sy = 1.0 if leg[1] == "L" else -1.0
        thigh = THIGH_L if sy > 0 else mirror_y(THIGH_L)
        calf = CALF_FOOT_L if sy > 0 else mirror_y(CALF_FOOT_L)
        thigh_limits = LEG_LIMITS["thigh_front" if sx > 0 else "thigh_rear"]
        out.append(
            joint_xml(
                f"{leg}_hip_joint",
                "base",
                f"{leg}_hip",
                in_root((sx * HIP_X, sy * HIP_Y, 0)),
                (1, 0, 0),
                *LEG_LIMITS["hip"],
            )
        )
        out.append(
            link_xml(
                f"{leg}_hip",
                hip_body(leg),
                [
                    cylinder(0.046, 0.04, (0, sy * 0.08, 0), (math.pi / 2, 0, 0)),
                ],
            )
        )
        out.append(
            joint_xml(
                f"{leg}_thigh_joint",
                f"{leg}_hip",
                f"{leg}_thigh",
                (0, sy * THIGH_Y, 0),
                (0, 1, 0),
                *thigh_limits,
            )
        )
        out.append(
            link_xml(
                f"{leg}_thigh",
                thigh,
                [
                    box((0.213, 0.0245, 0.034), (0, 0, -0.1065), (0, math.pi / 2, 0)),
                ],
            )
        )
        out.append(
            joint_xml(
                f"{leg}_calf_joint",
                f"{leg}_thigh",
                f"{leg}_calf",
                (0, 0, -LEG_LEN),
                (0, 1, 0),
                *LEG_LIMITS["calf"],
            )
        )
        out.append(
            link_xml(
                f"{leg}_calf",
                calf,
                [
                    cylinder(0.013, 0.12, (0.01, 0, -0.06), (0, -0.2, 0)),
                    cylinder(0.011, 0.065, (0.02, 0, -0.148), (0, 0.05, 0)),
                    sphere(FOOT_RADIUS, FOOT_CENTRE_IN_CALF),
                ],
            )
        )
    for link, parent, xyz, axis, limits, effort, vel, b, joint in ARM:
        if xyz is None:  # the waist sits on the arm base, which is fused into the root
            xyz = in_root(tuple(ARM_MOUNT[k] + ARM_SHOULDER_IN_BASE[k] for k in range(3)))
        out.append(joint_xml(joint, parent, link, xyz, axis, limits, effort, vel))
        out.append(link_xml(link, b, [box(s, c) for s, c in ARM_BOXES[link]]))
    out.append(
        "  <!-- End-effector frame (ee_gripper_link of the WX250s: between the finger pads). -->\n"
        '  <link name="ee_gripper_link"/>\n'
        '  <joint name="ee_gripper" type="fixed">\n'
        '    <parent link="gripper_link"/>\n    <child link="ee_gripper_link"/>\n'
        f'    <origin xyz="{vec(EE_IN_GRIPPER)}" rpy="0 0 0"/>\n'
        "  </joint>\n"
    )
    out.append("</robot>\n")
    return "".join(out)


def main() -> int:
    target = Path(__file__).with_name("go2_wx250s.urdf")
    text = generate()
    if "--check" in sys.argv:
        if target.read_text() != text:
            print(f"{target} is stale: run python3 assets/generate_urdf.py", file=sys.stderr)
            return 1
        return 0
    tmp = target.with_suffix(".urdf.tmp")
    tmp.write_text(text)
    tmp.replace(target)
    total = ROOT_TRUNK_FRAME[0] + 4 * (HIP_FL[0] + THIGH_L[0] + CALF_FOOT_L[0]) + sum(a[7][0] for a in ARM)
    print(f"wrote {target}: total mass {total:.6f} kg, root COM offset {vec(ROOT_COM)} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
