"""PyBullet's ``calculateInverseKinematics``: damped least squares in Bullet, no obstacles.

Seeded with ``currentPositions = q_prev``; the joint limits are passed (they select Bullet's
null-space variant, which pulls towards ``restPoses = q_prev`` but treats the limits as soft);
no speed limits, no obstacles, no self-collision.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from .common import TIP_TOLERANCE, Peer, Problem, quiet_fds

MAX_ITERATIONS = 100


class PyBullet(Peer):
    name = "pybullet"
    library = "pybullet"
    uses = "joint limits as soft null-space targets; no speed limits, no obstacles"

    @classmethod
    def available(cls) -> str | None:
        try:
            import pybullet  # noqa: F401
        except ImportError as exc:
            return f"not installed ({exc})"
        return None

    def setup(self, problem: Problem) -> None:
        import pybullet as pb

        self.pb = pb
        self.p = problem
        self.client = pb.connect(pb.DIRECT)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "robot.urdf"
            path.write_text(problem.urdf, encoding="utf-8")
            with quiet_fds():  # Bullet warns about every link without inertia
                self.body = pb.loadURDF(str(path), useFixedBase=True, physicsClientId=self.client)
        by_name: dict[str, int] = {}
        links: dict[str, int] = {}
        for j in range(pb.getNumJoints(self.body, physicsClientId=self.client)):
            info = pb.getJointInfo(self.body, j, physicsClientId=self.client)
            by_name[info[1].decode()] = j
            links[info[12].decode()] = j
        self.joints = [by_name[n] for n in problem.joint_names]
        self.tip = links[problem.tip_link]
        movable = [
            j
            for j in range(pb.getNumJoints(self.body, physicsClientId=self.client))
            if pb.getJointInfo(self.body, j, physicsClientId=self.client)[2] != pb.JOINT_FIXED
        ]
        # calculateInverseKinematics works on the movable joints in index order
        self.order = [movable.index(j) for j in self.joints]
        self.lower = list(problem.lower)
        self.upper = list(problem.upper)
        self.ranges = list(problem.upper - problem.lower)

    def step(self, q_prev: np.ndarray, target: np.ndarray) -> np.ndarray:
        pb = self.pb
        seed = [float(v) for v in q_prev]
        out = pb.calculateInverseKinematics(
            self.body,
            self.tip,
            [float(v) for v in target],
            lowerLimits=self.lower,
            upperLimits=self.upper,
            jointRanges=self.ranges,
            restPoses=seed,
            currentPositions=seed,
            maxNumIterations=MAX_ITERATIONS,
            residualThreshold=TIP_TOLERANCE,
            physicsClientId=self.client,
        )
        return np.array(out, dtype=np.float64)[self.order]

    def close(self) -> None:
        if getattr(self, "client", None) is not None:
            self.pb.disconnect(physicsClientId=self.client)
            self.client = None


PEER = PyBullet
