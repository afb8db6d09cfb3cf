"""Hypothesis strategies for the robustness suites, and their settings profiles (one place).

* :func:`snake_specs` / :func:`snake_urdf`: random serial snakes, 3 to 60 revolute joints, each
  with a random unit axis, joint-origin offset and tilt, link length, radius, asymmetric limits
  (some continuous) and speed limit.
* :func:`scenes`: a random snake, a random valid start (inside the limits, clear by the margin),
  random sphere obstacles (static or moving; none closer than the margin to the start) and random
  goals (mostly made by forward kinematics of a nearby configuration, sometimes anywhere).

Profiles: ``ci`` (default; derandomized, so CI is deterministic) and ``soak`` (set
``VOFABRIK_SOAK=1``: many more examples, fresh randomness each run). Tests scale their example
counts with :func:`examples`.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, Phase, settings
from hypothesis import strategies as st

from vofabrik.robot.model import Robot
from vofabrik.scene import Scene, Sphere
from vofabrik.scene.scene import start_clearance

SOAK = os.environ.get("VOFABRIK_SOAK", "") not in ("", "0")
#: Multiplier of every example count in the soak run.
SOAK_FACTOR = int(os.environ.get("VOFABRIK_SOAK_FACTOR", "20"))

_COMMON = {
    "deadline": None,
    "suppress_health_check": [
        HealthCheck.too_slow,
        HealthCheck.filter_too_much,
        HealthCheck.function_scoped_fixture,  # capsys: read (and so emptied) after every call
    ],
    "print_blob": True,
}
# CI: no shrinking (a failure is reported at once, as found; the soak run shrinks)
_CI_PHASES = (Phase.explicit, Phase.generate)
settings.register_profile("ci", derandomize=True, database=None, phases=_CI_PHASES, **_COMMON)
settings.register_profile("soak", derandomize=False, **_COMMON)
PROFILE = "soak" if SOAK else "ci"


def examples(n: int) -> settings:
    """Settings for a test: the active profile with ``n`` examples (``n × SOAK_FACTOR`` in soak)."""
    return settings(settings.get_profile(PROFILE), max_examples=n * (SOAK_FACTOR if SOAK else 1))


# ---- snakes -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class JointSpec:
    """One joint and the link it moves."""

    axis: tuple[float, float, float]
    offset: tuple[float, float]  # (y, z) of the joint origin off the previous link's end [m]
    tilt: tuple[float, float, float]  # rpy of the joint origin [rad]
    length: float  # link length along the link's +x [m]
    radius: float  # link cylinder radius [m]
    lower: float  # -inf for a continuous joint [rad]
    upper: float
    velocity: float  # [rad/s]


@dataclass(frozen=True)
class SnakeSpec:
    joints: tuple[JointSpec, ...]

    @property
    def n(self) -> int:
        return len(self.joints)


def _unit(v: list[float]) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(a))
    if n < 1e-3:
        return (0.0, 0.0, 1.0)
    return tuple(float(x) for x in a / n)  # type: ignore[return-value]


_PRINCIPAL = st.sampled_from([(0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0)])
_AXES = st.one_of(
    _PRINCIPAL,
    st.lists(st.floats(-1, 1, allow_nan=False), min_size=3, max_size=3).map(_unit),
)


@st.composite
def joint_specs(draw: st.DrawFn, *, big: bool) -> JointSpec:
    length = draw(st.floats(0.04, 0.3 if big else 0.2))
    radius = draw(st.floats(0.004, 0.2 * length))
    if draw(st.integers(0, 9)) == 0:
        lower, upper = -math.inf, math.inf
    else:
        lower = -draw(st.floats(0.05, 2.5))
        upper = draw(st.floats(0.05, 2.5))
    offset = (draw(st.floats(-0.2, 0.2)) * length, draw(st.floats(-0.2, 0.2)) * length)
    tilt = tuple(draw(st.floats(-0.3, 0.3)) for _ in range(3))
    return JointSpec(
        axis=draw(_AXES),
        offset=offset,
        tilt=tilt,  # type: ignore[arg-type]
        length=length,
        radius=radius,
        lower=lower,
        upper=upper,
        velocity=draw(st.floats(0.3, 3.0)),
    )


@st.composite
def snake_specs(draw: st.DrawFn, min_joints: int = 3, max_joints: int = 60) -> SnakeSpec:
    n = draw(st.integers(min_joints, max_joints))
    return SnakeSpec(tuple(draw(joint_specs(big=n < 12)) for _ in range(n)))


def snake_urdf(spec: SnakeSpec, name: str = "random_snake") -> str:
    """URDF text of ``spec``: joint ``k`` at the end of link ``k - 1``, links cylinders along +x."""
    out = [f'<?xml version="1.0"?>\n<robot name="{name}">', '  <link name="base"/>']
    prev_len = 0.0
    for k, j in enumerate(spec.joints, start=1):
        parent = "base" if k == 1 else f"link_{k - 1}"
        x = prev_len
        y, z = j.offset if k > 1 else (0.0, 0.0)
        kind = "continuous" if math.isinf(j.lower) else "revolute"
        limit = (
            f'<limit effort="10" velocity="{j.velocity!r}"/>'
            if kind == "continuous"
            else f'<limit lower="{j.lower!r}" upper="{j.upper!r}" effort="10" '
            f'velocity="{j.velocity!r}"/>'
        )
        collision = [
            "    <collision>",
            f'      <origin xyz="{j.length / 2!r} 0 0" rpy="0 {math.pi / 2!r} 0"/>',
            f'      <geometry><cylinder radius="{j.radius!r}" length="{j.length!r}"/></geometry>',
            "    </collision>",
        ]
        out += [
            f'  <link name="link_{k}">',
            *(collision if j.radius > 0 else []),  # radius 0: a link without geometry
            "  </link>",
            f'  <joint name="joint_{k}" type="{kind}">',
            f'    <parent link="{parent}"/>',
            f'    <child link="link_{k}"/>',
            f'    <origin xyz="{x!r} {y!r} {z!r}" rpy="{" ".join(repr(a) for a in j.tilt)}"/>',
            f'    <axis xyz="{j.axis[0]!r} {j.axis[1]!r} {j.axis[2]!r}"/>',
            f"    {limit}",
            "  </joint>",
        ]
        prev_len = j.length
    out += [
        '  <link name="tip"/>',
        '  <joint name="tip_joint" type="fixed">',
        f'    <parent link="link_{spec.n}"/>',
        '    <child link="tip"/>',
        f'    <origin xyz="{prev_len!r} 0 0" rpy="0 0 0"/>',
        "  </joint>",
        "</robot>",
        "",
    ]
    return "\n".join(out)


def snake_robot(spec: SnakeSpec) -> Robot:
    return Robot.from_urdf_string(snake_urdf(spec))


# ---- configurations and scenes ----------------------------------------------------------------


def _span(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    lo = np.where(np.isfinite(robot.lower), robot.lower, -math.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, math.pi)
    return lo, hi


def config_near(robot: Robot, centre: np.ndarray, unit: np.ndarray, scale: float) -> np.ndarray:
    """``centre + scale × unit`` (``unit`` in [-1, 1]^n) clipped into the limits."""
    lo, hi = _span(robot)
    return np.clip(centre + scale * unit, lo, hi)


def _unit_vec(n: int) -> st.SearchStrategy[np.ndarray]:
    return st.lists(st.floats(-1.0, 1.0), min_size=n, max_size=n).map(np.array)


class SceneCase:
    """A generated scene and how it was made; its repr rebuilds it (``case_from_dict(...)``)."""

    def __init__(self, scene: Scene, spec: SnakeSpec | None, note: str):
        self.scene = scene
        self.spec = spec
        self.note = note

    def __repr__(self) -> str:
        if self.spec is None:
            return f"SceneCase({self.note!r})"
        return f"case_from_dict({case_to_dict(self)!r})"


@st.composite
def scenes(
    draw: st.DrawFn,
    *,
    min_joints: int = 3,
    max_joints: int = 60,
    max_spheres: int = 4,
    max_goals: int = 2,
    max_steps: int = 12,
    max_goal_distance: float = 0.12,
    moving: bool = True,
) -> SceneCase:
    """A random valid scene (the start is inside the limits and clear by the margin)."""
    spec = draw(snake_specs(min_joints, max_joints))
    robot = snake_robot(spec)
    n = robot.n_joints
    margin = draw(st.sampled_from([0.0, 0.005, 0.01, 0.02]))
    # the start: a random configuration, shrunk towards zero until it clears the margin
    start_dir = draw(_unit_vec(n))
    start_scale = draw(st.floats(0.0, 1.0)) * (1.0 if n < 12 else 6.0 / n)
    lo, hi = _span(robot)
    mid = np.clip(np.zeros(n), robot.lower, robot.upper)
    start = mid
    for shrink in (1.0, 0.5, 0.25, 0.1, 0.0):
        q = config_near(robot, mid, start_dir * (hi - lo) / 2, start_scale * shrink)
        q = np.clip(q, robot.lower, robot.upper)
        sc = Scene(robot, q, [[0.0, 0.0, 0.0]], margin=margin)
        if start_clearance(sc)[0] >= margin:
            start = q
            break
    else:
        from hypothesis import assume

        assume(False)
    pts = robot.forward_kinematics(start)
    tip = pts[-1]
    # goals: the tip of a configuration near the previous one, a short way off (a few steps),
    # or sometimes any point near the tip (perhaps out of reach)
    goals = []
    q_prev = start
    for _ in range(draw(st.integers(1, max_goals))):
        want = draw(st.floats(0.01, max_goal_distance))
        if draw(st.integers(0, 4)) == 0:
            goal = robot.forward_kinematics(q_prev)[-1] + np.array(draw(_unit_vec(3))) * want
        else:
            u = draw(_unit_vec(n))
            base_tip = robot.forward_kinematics(q_prev)[-1]
            q_goal = q_prev
            scale = 0.1
            for _ in range(3):  # the tip moves about linearly with the scale: aim at `want`
                q_goal = np.clip(config_near(robot, q_prev, u, scale), robot.lower, robot.upper)
                moved = float(np.linalg.norm(robot.forward_kinematics(q_goal)[-1] - base_tip))
                if moved < 1e-9:
                    break
                scale = min(scale * want / moved, 1.0)
            goal = robot.forward_kinematics(q_goal)[-1]
            q_prev = q_goal
        goals.append(goal)
    # spheres near the arm and the goals; any closer than the margin to the start is dropped
    obstacles = []
    anchors = np.vstack([pts, np.array(goals)])
    for _ in range(draw(st.integers(0, max_spheres))):
        anchor = anchors[draw(st.integers(0, len(anchors) - 1))]
        centre = anchor + np.array(draw(_unit_vec(3))) * draw(st.floats(0.0, 0.4))
        radius = draw(st.floats(0.005, 0.12))
        vel = np.zeros(3)
        if moving and draw(st.integers(0, 3)) == 0:
            vel = np.array(draw(_unit_vec(3))) * draw(st.floats(0.0, 0.08))
        obstacles.append(Sphere(centre, radius, vel))
    kept = []
    for ob in obstacles:
        trial = Scene(robot, start, [tip], (*kept, ob), margin=margin)
        if start_clearance(trial)[0] >= margin:
            kept.append(ob)
    scene = Scene(
        robot,
        start,
        np.array(goals),
        tuple(kept),
        time_step=draw(st.sampled_from([0.1, 0.2])),
        max_speed=draw(st.sampled_from([0.05, 0.1, 0.2])),
        tolerance=draw(st.sampled_from([0.002, 0.005, 0.01])),
        margin=margin,
        max_steps=max_steps,
        name="hypothesis",
    )
    return SceneCase(scene, spec, f"random snake n={n}")


# ---- regression cases: a generated scene as plain data, and back ------------------------------


def case_to_dict(case: SceneCase) -> dict:
    """Everything needed to rebuild ``case`` exactly (floats round-trip through ``repr``)."""
    s = case.scene
    assert case.spec is not None
    return {
        "note": case.note,
        "joints": [
            {
                "axis": list(j.axis),
                "offset": list(j.offset),
                "tilt": list(j.tilt),
                "length": j.length,
                "radius": j.radius,
                "lower": None if math.isinf(j.lower) else j.lower,
                "upper": None if math.isinf(j.upper) else j.upper,
                "velocity": j.velocity,
            }
            for j in case.spec.joints
        ],
        "start": s.start.tolist(),
        "goals": s.goals.tolist(),
        "spheres": [
            {
                "center": o.center.tolist(),
                "radius": float(o.radius),
                "velocity": o.velocity.tolist(),
            }
            for o in s.obstacles
        ],
        "time_step": s.time_step,
        "max_speed": s.max_speed,
        "tolerance": s.tolerance,
        "margin": s.margin,
        "max_steps": s.max_steps,
    }


def case_from_dict(d: dict) -> SceneCase:
    joints = tuple(
        JointSpec(
            axis=tuple(j["axis"]),
            offset=tuple(j["offset"]),
            tilt=tuple(j["tilt"]),
            length=j["length"],
            radius=j["radius"],
            lower=-math.inf if j["lower"] is None else j["lower"],
            upper=math.inf if j["upper"] is None else j["upper"],
            velocity=j["velocity"],
        )
        for j in d["joints"]
    )
    spec = SnakeSpec(joints)
    robot = snake_robot(spec)
    obstacles = tuple(Sphere(o["center"], o["radius"], o["velocity"]) for o in d["spheres"])
    scene = Scene(
        robot,
        np.array(d["start"]),
        np.array(d["goals"]),
        obstacles,
        time_step=d["time_step"],
        max_speed=d["max_speed"],
        tolerance=d["tolerance"],
        margin=d["margin"],
        max_steps=d["max_steps"],
        name="regression",
    )
    return SceneCase(scene, spec, d.get("note", "regression"))


REGRESSIONS = Path(__file__).parent / "regressions"


def regression(name: str) -> SceneCase:
    """A kept failing example, ``regressions/NAME.json``."""
    return case_from_dict(json.loads((REGRESSIONS / f"{name}.json").read_text(encoding="utf-8")))
