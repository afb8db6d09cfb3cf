"""What every peer adapter shares: the problem it is given, the interface, the reference path."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vofabrik.scene.scene import Scene

#: Each peer stops iterating within a step once the tip is this close to the step's target [m].
TIP_TOLERANCE = 1e-4
#: Largest change of any joint in one solver iteration [rad] (the per-iteration cap without
#: which linearised collision constraints let the arm cut through walls).
ITERATION_CAP = 0.01
#: Extra clearance the peers with collision constraints are asked to keep beyond the scene's
#: margin [m], for what happens between their iterations and along the step's straight motion.
EXTRA_CLEARANCE = 0.005
#: Numerical slack [rad]: a peer's output beyond a joint limit by less than this is clipped back
#: (QP solvers meet their bounds to about 1e-9); anything more stays and is judged.
LIMIT_SLACK = 1e-6


@dataclass
class Problem:
    """Everything an adapter is given, in plain arrays (JSON-able for the placo subprocess).

    Attributes:
        scene: Scene name.
        urdf: The robot's URDF text.
        base_link, tip_link: The chain's ends in the URDF.
        joint_names: Moving joints, in the order of ``q``.
        lower, upper: Joint limits [rad].
        velocity: Joint speed limits [rad/s] (``inf`` where unbounded).
        time_step: Seconds per step of the reference path [s].
        margin: Clearance the check requires [m].
        start: Start configuration [rad].
        centers, radii: The obstacles as the scene's covering spheres [m].
        path: The reference tip path: one target per step [m], ``(k, 3)``.
    """

    scene: str
    urdf: str
    base_link: str
    tip_link: str
    joint_names: list[str]
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    time_step: float
    margin: float
    start: np.ndarray
    centers: np.ndarray
    radii: np.ndarray
    path: np.ndarray

    @property
    def n(self) -> int:
        return len(self.joint_names)

    @property
    def step_budget(self) -> np.ndarray:
        """Largest change of each joint over one step [rad] (its speed limit times the step)."""
        v = self.velocity * self.time_step * (1.0 - 1e-6)
        return np.where(np.isfinite(v), v, np.inf)

    def clip(self, q: np.ndarray) -> np.ndarray:
        """``q`` with excursions beyond the limits smaller than :data:`LIMIT_SLACK` removed."""
        q = np.array(q, dtype=np.float64)
        low = (q < self.lower) & (q > self.lower - LIMIT_SLACK)
        high = (q > self.upper) & (q < self.upper + LIMIT_SLACK)
        q[low] = self.lower[low]
        q[high] = self.upper[high]
        return q

    def to_json(self) -> str:
        d: dict[str, Any] = {}
        for k, v in self.__dict__.items():
            if isinstance(v, np.ndarray):
                d[k] = [x if math.isfinite(x) else None for x in v.reshape(-1).tolist()]
                d[k + "__shape"] = list(v.shape)
            else:
                d[k] = v
        return json.dumps(d)

    @classmethod
    def from_json(cls, text: str) -> Problem:
        d = json.loads(text)
        out: dict[str, Any] = {}
        for k in cls.__dataclass_fields__:
            v = d[k]
            if k + "__shape" in d:
                a = np.array([np.inf if x is None else x for x in v], dtype=np.float64)
                v = a.reshape(d[k + "__shape"])
            out[k] = v
        return cls(**out)


def reference_path(scene: Scene) -> np.ndarray:
    """The tip's straight segments from the start to each goal in turn, one point per step.

    Each segment is cut into the fewest equal steps of at most ``max_speed * time_step``; the
    last point of each segment is the goal itself.
    """
    step = scene.max_speed * scene.time_step
    tip = scene.robot.forward_kinematics(np.asarray(scene.start))[-1]
    points = []
    for goal in scene.goals:
        d = float(np.linalg.norm(goal - tip))
        k = max(1, math.ceil(d / step - 1e-9))
        for i in range(1, k + 1):
            points.append(tip + (goal - tip) * (i / k))
        tip = np.array(goal, dtype=np.float64)
    return np.array(points)


def problem_for(scene: Scene) -> Problem:
    robot = scene.robot
    s = scene.spheres
    return Problem(
        scene=scene.name,
        urdf=robot.urdf,
        base_link=robot.base_link,
        tip_link=robot.tip_link,
        joint_names=list(robot.joint_names),
        lower=np.array(robot.lower, dtype=np.float64),
        upper=np.array(robot.upper, dtype=np.float64),
        velocity=np.array(robot.velocity, dtype=np.float64),
        time_step=float(scene.time_step),
        margin=float(scene.margin),
        start=np.array(scene.start, dtype=np.float64),
        centers=np.array(s.centers, dtype=np.float64).reshape(-1, 3),
        radii=np.array(s.radii, dtype=np.float64),
        path=reference_path(scene),
    )


class Peer:
    """One peer IK solver. Subclasses set ``name``, ``library`` and implement the methods.

    ``setup`` is not timed; ``step`` is, call by call. ``run`` (used by the runner) calls
    ``step`` once per point of the reference path, each seeded with the previous output.
    """

    name = "peer"
    #: The distribution whose version is reported.
    library = ""
    #: What the peer is configured to respect: a short note for the table.
    uses = ""

    @classmethod
    def available(cls) -> str | None:
        """None when the peer can run here, else why not (a one-line reason)."""
        return None

    def setup(self, problem: Problem) -> None:
        raise NotImplementedError

    def step(self, q_prev: np.ndarray, target: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def close(self) -> None:
        """Release what ``setup`` took (a simulator connection, a subprocess)."""

    def run(self, problem: Problem, steps: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Positions ``(k + 1, n)`` (row 0 the start) and the wall time of each step [s]."""
        import time

        path = problem.path if steps is None else problem.path[:steps]
        q = problem.start.copy()
        out = [q.copy()]
        times = []
        for target in path:
            t0 = time.perf_counter()
            q_new = self.step(q, np.asarray(target, dtype=np.float64))
            times.append(time.perf_counter() - t0)
            q = problem.clip(q_new)
            out.append(q.copy())
        return np.array(out), np.array(times)


class quiet_fds:
    """Silence what C code writes to the process's stdout and stderr (PyBullet's URDF warnings)."""

    def __enter__(self) -> quiet_fds:
        import os
        import sys

        sys.stdout.flush()
        sys.stderr.flush()
        self.saved = [os.dup(1), os.dup(2)]
        self.null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(self.null, 1)
        os.dup2(self.null, 2)
        return self

    def __exit__(self, *exc: object) -> None:
        import os

        os.dup2(self.saved[0], 1)
        os.dup2(self.saved[1], 2)
        for fd in [*self.saved, self.null]:
            os.close(fd)
