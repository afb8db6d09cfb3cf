"""A sensor's frames fed into a planning run."""

from __future__ import annotations

import numpy as np

from vofabrik._jit import jit
from vofabrik.errors import InvalidInputError
from vofabrik.planning.arrays import with_cloud
from vofabrik.planning.run import Run
from vofabrik.safety import configuration as safety
from vofabrik.scene.sensed import Sensor


class Sensing:
    """A sensor's frames fed into a run: before each step the frame in effect at the step's
    start replaces the previous frame's spheres in ``run.arr`` (the scene's own arrays are kept;
    only the sensed spheres and the grid over the static spheres are rebuilt, on a new frame)."""

    def __init__(self, run: Run, sensor: Sensor) -> None:
        self.run = run
        self.sensor = sensor
        self.current = -1
        self.pending = (-1, 0.0)
        self.step_frames: list[int] = []
        self.update_times: list[float] = []

    def update(self, t: float) -> None:
        """Use the frame in effect at ``t`` [s] for the next step."""
        t0 = jit.clock()
        k = self.sensor.index_at(t)
        if k != self.current:
            run = self.run
            run.arr = with_cloud(run.scene, run.scene_arr, self.sensor.frame(k).cloud)
            self.current = k
        self.pending = (k, jit.clock() - t0)

    def commit(self) -> None:
        """The step planned after the last :meth:`update` was taken."""
        self.step_frames.append(self.pending[0])
        self.update_times.append(self.pending[1])

    def validate_start(self) -> None:
        """Raise :class:`InvalidInputError` (field ``sensor``) if the start meets frame 0."""
        run = self.run
        r, c, a = run.robot, run.robot.capsules, run.arr
        d = safety.clearance(
            r.origins,
            r.axes,
            c.frame,
            c.a,
            c.b,
            c.radius,
            r.self_check,
            run.scene.start,
            a.centers,
            a.radii,
            np.inf,
        )[0]
        if d < run.scene.margin:
            raise InvalidInputError(
                "sensor",
                f"frame {self.current}",
                f"the start is in collision with the sensed cloud: clearance {d:.4f} m is below "
                f"the margin {run.scene.margin} m",
            )

    def record(self, steps: int) -> dict:
        """The trajectory's record: settings, the frames used (with SHA-256), frame per step.

        ``steps``: the steps in the trajectory (a Ctrl-C between a step's record and its
        :meth:`commit` leaves the last one uncommitted: it is committed here)."""
        if len(self.step_frames) == steps - 1:
            self.commit()
        used = sorted(set(self.step_frames) | ({self.current} if self.current >= 0 else set()))
        return self.sensor.describe() | {
            "rule": "each step uses the latest frame taken at or before its start time",
            "frames": [self.sensor.frame(k).record() for k in used],
            "step_frames": list(self.step_frames),
            "update_times": list(self.update_times),
        }
