"""Pinocchio damped least squares: position-only Jacobian IK, no obstacles.

Per iteration ``dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`` with the tip's 3×6 linear Jacobian, each joint's
change capped at :data:`common.ITERATION_CAP`, the result clipped to the joint limits and the
step's total change to the joints' speed limits. This is the loop a user writes around
Pinocchio; Pinocchio itself has no notion of obstacles or of self-collision in IK.
"""

from __future__ import annotations

import numpy as np

from .common import ITERATION_CAP, TIP_TOLERANCE, Peer, Problem

DAMPING = 1e-2
MAX_ITERATIONS = 50


class PinocchioDLS(Peer):
    name = "pinocchio-dls"
    library = "pin"
    uses = "joint limits (clipped), speed limits (clipped); no obstacles, no self-collision"

    @classmethod
    def available(cls) -> str | None:
        try:
            import pinocchio  # noqa: F401
        except ImportError as exc:
            return f"pinocchio not importable ({exc})"
        return None

    def setup(self, problem: Problem) -> None:
        import pinocchio as pin

        self.pin = pin
        self.p = problem
        self.model = pin.buildModelFromXML(problem.urdf)
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(problem.tip_link)
        self.iq = []
        for name in problem.joint_names:
            j = self.model.joints[self.model.getJointId(name)]
            if j.nq != 1:
                raise ValueError(f"joint {name}: only 1-dof joints supported")
            self.iq.append(j.idx_q)
        self.iv = [self.model.joints[self.model.getJointId(n)].idx_v for n in problem.joint_names]

    def _tip(self, q: np.ndarray) -> np.ndarray:
        qp = self.pin.neutral(self.model)
        qp[self.iq] = q
        self.pin.forwardKinematics(self.model, self.data, qp)
        self.pin.updateFramePlacement(self.model, self.data, self.frame)
        self.qp = qp
        return np.array(self.data.oMf[self.frame].translation)

    def step(self, q_prev: np.ndarray, target: np.ndarray) -> np.ndarray:
        pin, p = self.pin, self.p
        lo = np.maximum(p.lower, q_prev - p.step_budget)
        hi = np.minimum(p.upper, q_prev + p.step_budget)
        q = q_prev.copy()
        eye = np.eye(3) * DAMPING**2
        for _ in range(MAX_ITERATIONS):
            e = target - self._tip(q)
            if float(np.linalg.norm(e)) < TIP_TOLERANCE:
                break
            J6 = pin.computeFrameJacobian(
                self.model, self.data, self.qp, self.frame, pin.LOCAL_WORLD_ALIGNED
            )
            J = J6[:3][:, self.iv]
            dq = J.T @ np.linalg.solve(J @ J.T + eye, e)
            big = float(np.max(np.abs(dq)))
            if big > ITERATION_CAP:
                dq *= ITERATION_CAP / big
            q = np.clip(q + dq, lo, hi)
        return q


PEER = PinocchioDLS
