"""mink (MuJoCo-based differential IK) with its collision-avoidance limit.

The robot is loaded by MuJoCo from the URDF text; each obstacle sphere is added as a world geom.
Per iteration, mink's QP in ``Δq`` carries: the tip position task, the joint limits
(``ConfigurationLimit``), a velocity limit that caps each joint's change per iteration at
:data:`common.ITERATION_CAP` (``VelocityLimit`` at ``dt = cap / vmax``, so the iterations of one
step add up to at most the joint speed limit times the step), and ``CollisionAvoidanceLimit``
between every link geom and every obstacle sphere, and between non-adjacent links.

Trap: mink's collision bound is ``gain · (d - d_min) / dt`` on ``Δq`` while its velocity bound is
``dt · v_max``: at the small ``dt`` of a per-iteration cap the collision bound is ``1/dt`` times
too loose. We pass ``gain · dt`` so that the bound is ``gain · (d - d_min)`` per iteration.
"""

from __future__ import annotations

import numpy as np

from .common import EXTRA_CLEARANCE, ITERATION_CAP, TIP_TOLERANCE, Peer, Problem

#: Fraction of the remaining gap a geom pair may close per iteration.
GAIN = 0.5
#: Pairs farther apart than this are not constrained [m].
DETECTION = 0.10
DAMPING = 1e-3


def mujoco_model(problem: Problem, spheres: bool = True):
    """MuJoCo model: the URDF (fixed links kept as bodies) plus the spheres as world geoms."""
    import mujoco

    tag = problem.urdf.index(">", problem.urdf.index("<robot")) + 1
    urdf = (
        problem.urdf[:tag]
        + '\n  <mujoco><compiler fusestatic="false" discardvisual="false"/></mujoco>'
        + problem.urdf[tag:]
    )
    spec = mujoco.MjSpec.from_string(urdf)
    if spheres:
        for i, (c, r) in enumerate(zip(problem.centers, problem.radii)):
            g = spec.worldbody.add_geom()
            g.name = f"obstacle_{i}"
            g.type = mujoco.mjtGeom.mjGEOM_SPHERE
            g.size = [float(r), 0.0, 0.0]
            g.pos = [float(v) for v in c]
    return spec.compile()


class Mink(Peer):
    name = "mink"
    library = "mink"
    uses = "joint limits, per-iteration velocity cap, collision limit (obstacles and self)"
    #: Largest joint change per iteration [rad], the clearance asked beyond the margin [m], the
    #: collision limit's gain and detection distance [m] (a subclass may set others).
    iteration_cap = ITERATION_CAP
    extra_clearance = EXTRA_CLEARANCE
    gain = GAIN
    detection = DETECTION

    @classmethod
    def available(cls) -> str | None:
        try:
            import mink  # noqa: F401
            import mujoco  # noqa: F401
        except ImportError as exc:
            return f"not installed ({exc})"
        return None

    def setup(self, problem: Problem) -> None:
        import mink
        import mujoco

        self.mink = mink
        self.p = problem
        model = mujoco_model(problem)
        self.model = model
        self.qadr = np.array([model.joint(n).qposadr[0] for n in problem.joint_names])
        self.conf = mink.Configuration(model)
        self.task = mink.FrameTask(
            problem.tip_link, "body", position_cost=1.0, orientation_cost=0.0, lm_damping=1e-3
        )
        vmax = float(np.max(problem.velocity[np.isfinite(problem.velocity)], initial=1.0))
        self.dt = self.iteration_cap / vmax
        self.iterations = max(1, round(problem.time_step / self.dt))
        links = [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0]
        world = [g for g in range(model.ngeom) if model.geom_bodyid[g] == 0]
        pairs = [(links, links)] + ([(links, world)] if world else [])
        collision = mink.CollisionAvoidanceLimit(
            model,
            pairs,
            gain=self.gain * self.dt,
            minimum_distance_from_collisions=problem.margin + self.extra_clearance,
            collision_detection_distance=self.detection,
        )
        speeds = {
            n: float(v) * (1 - 1e-6)
            for n, v in zip(problem.joint_names, problem.velocity)
            if np.isfinite(v)
        }
        self.limits = [
            mink.ConfigurationLimit(model),
            mink.VelocityLimit(model, speeds),
            collision,
        ]
        self.tip_body = model.body(problem.tip_link).id
        self._mujoco = mujoco

    def step(self, q_prev: np.ndarray, target: np.ndarray) -> np.ndarray:
        mink = self.mink
        qpos = self.conf.q.copy()
        qpos[self.qadr] = q_prev
        self.conf.update(qpos)
        self.task.set_target(mink.SE3.from_translation(target))
        for _ in range(self.iterations):
            tip = self.conf.data.xpos[self.tip_body]
            if float(np.linalg.norm(tip - target)) < TIP_TOLERANCE:
                break
            try:
                v = mink.solve_ik(
                    self.conf, [self.task], self.dt, "daqp", DAMPING, limits=self.limits
                )
            except mink.NoSolutionFound:
                break  # the QP is infeasible: keep the last iterate
            self.conf.integrate_inplace(v, self.dt)
        return np.array(self.conf.q[self.qadr])


PEER = Mink
