"""Built-in robots: a parametric snake generator, ``float_arm`` (our model of Hibot's Float Arm)
and two industrial arms, ``panda`` (7 joints) and ``six_axis`` (6 joints, spherical wrist).

Hibot's real parameters are not public; ``float_arm`` follows the layout described in the
VO-FABRIK paper (19 revolute joints: a base yaw, then alternating pitch and yaw, each at the end of
the previous link) with dimensions of our choosing: 19 links of 0.15 m and radius 0.04 m, limits
±90° for joint 1 and ±45° for the others, 1 rad/s speed limits.

``panda`` has the Franka Emika Panda's published kinematics (its modified DH table), joint limits
and speed limits; ``six_axis`` the layout, limits and speeds of the ABB IRB 120 product
specification (shoulder 0.290 m high, upper arm 0.270 m, elbow offset 0.070 m, forearm 0.302 m,
wrist centre to flange 0.072 m; joints 5 and 6 share their origin at the wrist centre). Their
collision shapes are our own cylinders and spheres, not the vendors' meshes (see ``docs/arms.md``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np

from vofabrik.errors import InvalidInputError
from vofabrik.robot.arm_urdf import Joint, arm_urdf, dh_origin, segment, sphere
from vofabrik.robot.model import Robot

_AXIS = {"yaw": "0 0 1", "pitch": "0 1 0", "roll": "1 0 0"}

#: Joint pattern of the Float Arm: a yaw at the base, then pitch and yaw alternating.
FLOAT_ARM_JOINTS = 19


def float_arm_axes(n: int) -> list[str]:
    """Axis names of a Float-Arm-like snake: ``yaw``, then ``pitch``, ``yaw``, ``pitch``, ..."""
    return ["yaw"] + ["pitch" if k % 2 == 0 else "yaw" for k in range(n - 1)]


def _num(field: str, value: float, *, positive: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or (v <= 0.0 if positive else v < 0.0):
        raise InvalidInputError(
            field, value, "must be finite and " + ("> 0" if positive else ">= 0")
        )
    return v


def snake_urdf(
    n_joints: int,
    link_length: float = 0.15,
    link_radius: float = 0.04,
    limit: float | Sequence[float] = math.radians(45.0),
    velocity: float = 1.0,
    axes: Sequence[str] | None = None,
    name: str = "snake",
) -> str:
    """URDF text of a snake arm.

    Joint ``k`` (1-based) sits at the end of link ``k - 1`` (joint 1 at the base origin); link ``k``
    is a cylinder of ``link_length`` [m] and ``link_radius`` [m] along its frame's +x; the ``tip``
    link is at the end of the last link.

    Args:
        n_joints: Number of revolute joints (>= 1).
        link_length: Length of every link [m].
        link_radius: Radius of every link [m].
        limit: Symmetric joint limit [rad], one for all or one per joint.
        velocity: Joint speed limit [rad/s].
        axes: Per-joint axis name (``"yaw"``, ``"pitch"``, ``"roll"``); default
            :func:`float_arm_axes`.
        name: Robot name.
    """
    if int(n_joints) != n_joints or n_joints < 1:
        raise InvalidInputError("n_joints", n_joints, "must be a positive integer")
    n = int(n_joints)
    length = _num("link_length", link_length, positive=True)
    radius = _num("link_radius", link_radius)
    vel = _num("velocity", velocity, positive=True)
    limits = np.broadcast_to(np.asarray(limit, dtype=np.float64), (n,))
    if not np.all(np.isfinite(limits)) or np.any(limits < 0):
        raise InvalidInputError("limit", limit, "must be finite and >= 0")
    kinds = list(axes) if axes is not None else float_arm_axes(n)
    if len(kinds) != n or any(k not in _AXIS for k in kinds):
        raise InvalidInputError("axes", axes, f"need {n} names from {sorted(_AXIS)}")
    out = [f'<?xml version="1.0"?>\n<robot name="{name}">', '  <link name="base"/>']
    for k in range(1, n + 1):
        parent = "base" if k == 1 else f"link_{k - 1}"
        x = 0.0 if k == 1 else length
        lim = float(limits[k - 1])
        out += [
            f'  <link name="link_{k}">',
            "    <collision>",
            f'      <origin xyz="{length / 2!r} 0 0" rpy="0 {math.pi / 2!r} 0"/>',
            f'      <geometry><cylinder radius="{radius!r}" length="{length!r}"/></geometry>',
            "    </collision>",
            "  </link>",
            f'  <joint name="joint_{k}" type="revolute">',
            f'    <parent link="{parent}"/>',
            f'    <child link="link_{k}"/>',
            f'    <origin xyz="{x!r} 0 0" rpy="0 0 0"/>',
            f'    <axis xyz="{_AXIS[kinds[k - 1]]}"/>',
            f'    <limit lower="{-lim!r}" upper="{lim!r}" effort="10" velocity="{vel!r}"/>',
            "  </joint>",
        ]
    out += [
        '  <link name="tip"/>',
        '  <joint name="tip_joint" type="fixed">',
        f'    <parent link="link_{n}"/>',
        '    <child link="tip"/>',
        f'    <origin xyz="{length!r} 0 0" rpy="0 0 0"/>',
        "  </joint>",
        "</robot>",
        "",
    ]
    return "\n".join(out)


def snake(n_joints: int, **kwargs: object) -> Robot:
    """A snake :class:`Robot` (see :func:`snake_urdf` for the arguments), with home ``extended``."""
    robot = Robot.from_urdf_string(snake_urdf(n_joints, **kwargs))  # type: ignore[arg-type]
    return replace(robot, homes={"extended": np.zeros(robot.n_joints)})


def float_arm_urdf_text() -> str:
    """The Float Arm URDF as generated; the packaged file is this text."""
    limits = [math.radians(90.0)] + [math.radians(45.0)] * (FLOAT_ARM_JOINTS - 1)
    return snake_urdf(FLOAT_ARM_JOINTS, 0.15, 0.04, limits, 1.0, name="float_arm")


def float_arm_urdf_path() -> Path:
    """Path of the packaged ``float_arm.urdf``."""
    return Path(str(resources.files("vofabrik.robot") / "data" / "float_arm.urdf"))


#: The ``wrapped`` home of the Float Arm [rad]: a compact coil (every yaw joint after the first at
#: 0.59 rad, every pitch joint at 0.2 rad), the tip back beside the base and pointing along +x;
#: within limits, 7 cm between non-adjacent links (checked by the tests with FCL).
FLOAT_ARM_WRAPPED = (0.0, *(0.2 if k % 2 == 1 else 0.59 for k in range(1, FLOAT_ARM_JOINTS)))


def float_arm() -> Robot:
    """Our model of Hibot's 19-joint Float Arm, with homes ``extended`` and ``wrapped``."""
    robot = Robot.from_urdf(float_arm_urdf_path())
    homes = {"extended": np.zeros(robot.n_joints), "wrapped": np.array(FLOAT_ARM_WRAPPED)}
    return replace(robot, homes=homes)


def _data_path(name: str) -> Path:
    return Path(str(resources.files("vofabrik.robot") / "data" / name))


_PANDA_DH = (  # Franka Emika Panda, modified DH (α_{i-1}, a_{i-1}, d_i) [rad, m]
    (0.0, 0.0, 0.333),
    (-math.pi / 2, 0.0, 0.0),
    (math.pi / 2, 0.0, 0.316),
    (math.pi / 2, 0.0825, 0.0),
    (-math.pi / 2, -0.0825, 0.384),
    (math.pi / 2, 0.0, 0.0),
    (math.pi / 2, 0.088, 0.0),
)
#: Franka Emika Panda joint limits [rad] and speed limits [rad/s] (the data sheet's).
PANDA_LOWER = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)
PANDA_UPPER = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)
PANDA_VELOCITY = (2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100)
#: The Panda's flange: 0.107 m along the last joint's axis.
PANDA_FLANGE = 0.107
#: Franka's "ready" pose [rad].
PANDA_READY = (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)


def _panda_shapes() -> list:
    u = np.array([-0.0825, 0.384, 0.0]) / math.hypot(0.0825, 0.384)
    forearm = math.hypot(0.0825, 0.384)
    return [
        [segment((0, 0, 0), (0, 0, 0.14), 0.07)],  # base
        [segment((0, 0, -0.19), (0, 0, -0.07), 0.06), sphere((0, 0, 0), 0.07)],  # column, shoulder
        [segment((0, -0.08, 0), (0, -0.216, 0), 0.06)],  # upper arm
        [segment((0, 0, 0), (0.0825, 0, 0), 0.06)],  # elbow
        [segment(0.1 * u, (forearm - 0.1) * u, 0.055)],  # forearm
        [sphere((0, 0, 0), 0.04)],  # wrist centre
        [segment((0.05, 0, 0), (0.088, 0, 0), 0.04)],  # wrist offset
        [segment((0, 0, 0), (0, 0, PANDA_FLANGE), 0.03)],  # flange
    ]


def panda_urdf_text() -> str:
    """The ``panda`` URDF as generated from its tables; the packaged file is this text."""
    joints = []
    for k, (alpha, a, d) in enumerate(_PANDA_DH):
        xyz, rpy = dh_origin(alpha, a, d)
        joints.append(
            Joint(xyz, rpy, (0.0, 0.0, 1.0), PANDA_LOWER[k], PANDA_UPPER[k], PANDA_VELOCITY[k])  # type: ignore[arg-type]
        )
    return arm_urdf("panda", joints, _panda_shapes(), (0.0, 0.0, PANDA_FLANGE))


def panda_urdf_path() -> Path:
    """Path of the packaged ``panda.urdf``."""
    return _data_path("panda.urdf")


def panda() -> Robot:
    """A 7-joint arm with the Franka Emika Panda's kinematics and limits; home ``ready``."""
    robot = Robot.from_urdf(panda_urdf_path())
    return replace(robot, homes={"ready": np.array(PANDA_READY)})


_D = math.radians
#: ABB IRB 120 axis ranges [rad] and speeds [rad/s] (product specification).
SIX_AXIS_LOWER = (_D(-165), _D(-110), _D(-110), _D(-160), _D(-120), _D(-400))
SIX_AXIS_UPPER = (_D(165), _D(110), _D(70), _D(160), _D(120), _D(400))
SIX_AXIS_VELOCITY = (_D(250), _D(250), _D(250), _D(320), _D(320), _D(420))
#: Joint origins in the parent link's frame [m] and axes: shoulder height, upper arm, elbow
#: offset, forearm (to the wrist centre), joint 6 at the wrist centre too.
_SIX_AXIS_XYZ = ((0, 0, 0), (0, 0, 0.290), (0, 0, 0.270), (0, 0, 0.070), (0.302, 0, 0), (0, 0, 0))
_SIX_AXIS_AXES = ((0, 0, 1), (0, 1, 0), (0, 1, 0), (1, 0, 0), (0, 1, 0), (1, 0, 0))
#: Wrist centre to flange [m].
SIX_AXIS_FLANGE = 0.072


def _six_axis_shapes() -> list:
    return [
        [segment((0, 0, 0), (0, 0, 0.10), 0.09)],  # base
        [segment((0, 0, 0.10), (0, 0, 0.22), 0.07), sphere((0, 0, 0.29), 0.07)],  # column
        [segment((0, 0, 0.07), (0, 0, 0.20), 0.05)],  # upper arm
        [segment((0, 0, 0), (0, 0, 0.07), 0.06)],  # elbow
        [segment((0.07, 0, 0), (0.202, 0, 0), 0.045)],  # forearm
        [sphere((0, 0, 0), 0.04)],  # wrist centre
        [segment((0.045, 0, 0), (SIX_AXIS_FLANGE, 0, 0), 0.03)],  # flange
    ]


def six_axis_urdf_text() -> str:
    """The ``six_axis`` URDF as generated from its tables; the packaged file is this text."""
    joints = [
        Joint(
            tuple(map(float, _SIX_AXIS_XYZ[k])),  # type: ignore[arg-type]
            (0.0, 0.0, 0.0),
            tuple(map(float, _SIX_AXIS_AXES[k])),  # type: ignore[arg-type]
            SIX_AXIS_LOWER[k],
            SIX_AXIS_UPPER[k],
            SIX_AXIS_VELOCITY[k],
        )
        for k in range(6)
    ]
    return arm_urdf("six_axis", joints, _six_axis_shapes(), (SIX_AXIS_FLANGE, 0.0, 0.0))


def six_axis_urdf_path() -> Path:
    """Path of the packaged ``six_axis.urdf``."""
    return _data_path("six_axis.urdf")


def six_axis() -> Robot:
    """A 6-joint arm with a spherical wrist (ABB IRB 120 layout); homes ``zero`` and ``ready``.

    ``ready`` has the flange pointing down (joint 5 at 90°).
    """
    robot = Robot.from_urdf(six_axis_urdf_path())
    homes = {"zero": np.zeros(6), "ready": np.array([0.0, 0.0, 0.0, 0.0, math.pi / 2, 0.0])}
    return replace(robot, homes=homes)


BUILTIN = {"float_arm": float_arm, "panda": panda, "six_axis": six_axis}
