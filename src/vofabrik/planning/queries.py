"""What a planning run asks of the scene: the spheres near the arm (with a superset kept across
steps, see :mod:`vofabrik.planning.near`), the motion check and the tip's admissible velocities."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from vofabrik.geometry.distance import point_segment
from vofabrik.ik import seed
from vofabrik.planning import fast_step, tip_vo
from vofabrik.planning import near as near_
from vofabrik.planning.arrays import Arrays, arrays, interval_spheres
from vofabrik.planning.settings import BERTH, CANDIDATES, CANDIDATES_NO_BERTH, NEAR
from vofabrik.robot import kinematics
from vofabrik.robot.model import Robot
from vofabrik.safety import configuration as safety
from vofabrik.safety import motion as motion_check
from vofabrik.safety import motion_bounds
from vofabrik.scene.scene import Scene


def tip_gap(robot: Robot) -> float:
    """Distance from the tip to the surface of the capsules rigid with it [m] (inf: none)."""
    c = robot.capsules
    n = robot.n_joints
    rigid = np.flatnonzero(c.frame >= n)
    if len(rigid) == 0:
        return float("inf")
    q = np.zeros(n)  # any configuration: the tip frame is rigid with the last link's
    a, b, r = robot.capsules_world(q)
    tip = robot.forward_kinematics(q)[-1]
    gaps = [point_segment(tip, a[i], b[i]) - r[i] for i in rigid]
    return max(0.0, float(min(gaps)))


@dataclass(frozen=True)
class StepSetup:
    """What every IK try of one step shares: its start, range, obstacles and joint positions."""

    q: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    obs_c: np.ndarray
    obs_r: np.ndarray
    points: np.ndarray
    #: :func:`vofabrik.ik.seed.straight_line` of ``points`` (None: the chain is not straight).
    straight: tuple[np.ndarray, np.ndarray, float] | None = None


def vec_norm(x: np.ndarray) -> float:
    """``|x|`` of a 3-vector as ``sqrt((x0² + x1²) + x2²)``: the arithmetic of
    :func:`vofabrik.planning.fast_step.norm3` (a BLAS dot product may round otherwise)."""
    x0, x1, x2 = float(x[0]), float(x[1]), float(x[2])
    return math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)


@dataclass(frozen=True)
class NearCache:
    """A superset of the near spheres and where the capsules were (see
    :mod:`vofabrik.planning.near`)."""

    arr: Arrays
    ref_a: np.ndarray
    ref_b: np.ndarray
    superset: np.ndarray


@dataclass(frozen=True)
class NearSlices:
    """The step's near spheres (an index array) sliced out of the scene's arrays, once."""

    near: np.ndarray
    arr: Arrays
    centers: np.ndarray
    radii: np.ndarray
    velocities: np.ndarray


#: Placeholders for :meth:`Run.warm_start` before the chain has been straight.


class RunQueries:
    """State of one planning run and what its steps ask of the scene."""

    def __init__(self, scene: Scene, resolution: float, *, relieve: bool = False) -> None:
        self.scene = scene
        #: pick, among the IK variants that pass, the one least strained (see :meth:`strain`)
        self.relieve = relieve
        self.robot = scene.robot
        self.arr = arrays(scene)
        self.scene_arr = self.arr  # without sensed spheres (see Sensing)
        self.res = resolution
        self.inflate = scene.margin + resolution + 1e-6
        self.ts = scene.time_step
        vel = self.robot.velocity * self.ts * (1.0 - 1e-12)
        self.rate = np.where(np.isfinite(vel), vel, np.inf)
        self.need = scene.margin + resolution
        # the tip moves at most max_speed over a step, plus the scene's tolerance (its landing
        # error; a stricter 1 mm blocks the Float Arm bending round a sphere on its path)
        self.tip_step = scene.max_speed * self.ts + scene.tolerance
        self.tip_gap = tip_gap(scene.robot)
        # the tip keeps a wider berth than its own radius so that the link behind it can follow
        # it round a sphere: a fraction of that last link's length (on a snake, every link's)
        cm = self.arr.cm
        self.berth = BERTH * float(cm.extent[-1] - cm.link_radius[-1])
        self._slices: NearSlices | None = None
        self._near_cache: NearCache | None = None
        #: the arrays of the last direct near query (see :meth:`direct_near`)
        self._direct_arr: Arrays | None = None
        #: the last held step of a static scene: (arrays, q, target bytes, clearance, sub-steps)
        self._held: tuple[Arrays, bytes, float, int] | None = None
        #: the warm start's data (see :meth:`warm_start`): the last step that moved, (start,
        #: end); during a step from that end, its start; the last straight configuration and
        #: its line
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        self._prior: np.ndarray | None = None
        self._line: tuple[np.ndarray, tuple[np.ndarray, np.ndarray, float]] | None = None

    def tip(self, q: np.ndarray) -> np.ndarray:
        r = self.robot
        return kinematics.points(r.origins, r.axes, np.ascontiguousarray(q, dtype=np.float64))[-1]

    def sliced(self, near: np.ndarray) -> NearSlices:
        """The scene's arrays at ``near`` (kept for the last ``near`` asked, the step's)."""
        sl, a = self._slices, self.arr
        if sl is None or sl.near is not near or sl.arr is not a:
            c, r, v = safety.gather_spheres(near, a.centers, a.radii, a.velocities)
            sl = NearSlices(near, a, c, r, v)
            self._slices = sl
        return sl

    def range_for(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo = np.maximum(self.robot.lower, q - self.rate)
        hi = np.minimum(self.robot.upper, q + self.rate)
        return np.ascontiguousarray(lo), np.ascontiguousarray(hi)

    def obstacles(self, near: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Centres ``(k, 3)`` and radii ``(k,)`` [m] of the spheres ``near`` over the step from
        ``t``: themselves when static, moving ones covered along their sweep."""
        if len(self.arr.moving) == 0:
            sl = self.sliced(near)
            return sl.centers, sl.radii
        return interval_spheres(self.arr, near, t, t + self.ts)

    def near(self, q: np.ndarray, t: float, distance: float) -> np.ndarray:
        """Indices of the spheres within ``distance`` of the arm at ``q`` over the step."""
        r, c, a = self.robot, self.robot.capsules, self.arr
        return safety.near_spheres_grid(
            r.origins,
            r.axes,
            c.frame,
            c.a,
            c.b,
            c.radius,
            q,
            a.centers,
            a.radii,
            a.velocities,
            t,
            self.ts,
            distance,
            a.grid_geo,
            a.grid_start,
            a.grid_items,
            a.grid_cell,
            a.static_r_max,
            a.moving,
        )

    def direct_near(self) -> bool:
        """Whether the step's near spheres are better queried directly than through a new
        superset: the spheres changed since the kept superset was made (a sensor's new frame),
        and no direct query was made for these spheres yet. With a new frame every step a
        superset would never be used twice, and its wider query and the filter cost more than
        the direct query; a second step on the same frame makes one. The same array either way (see
        :mod:`vofabrik.planning.near`)."""
        cache = self._near_cache
        return cache is not None and cache.arr is not self.arr and self._direct_arr is not self.arr

    def step_near(self, q: np.ndarray, t: float) -> np.ndarray:
        """``near(q, t, NEAR)``, the same array, from a superset kept across steps when the
        scene is static (see :mod:`vofabrik.planning.near`; or directly, see
        :meth:`direct_near`)."""
        a = self.arr
        if len(a.moving):
            return self.near(q, t, NEAR)
        if self.direct_near():
            self._direct_arr = a
            return self.near(q, t, NEAR)
        r, c = self.robot, self.robot.capsules
        cache = self._near_cache
        if cache is None or cache.arr is not a:
            cache = None
        else:
            idx, valid = near_.filter_superset(
                r.origins, r.axes, c.frame, c.a, c.b, c.radius, q, a.centers, a.radii, NEAR,
                cache.ref_a, cache.ref_b, cache.superset, near_.PAD,
            )  # fmt: skip
            if valid:
                return idx
        ref_a, ref_b = near_.capsule_segments(r.origins, r.axes, c.frame, c.a, c.b, q)
        cache = NearCache(a, ref_a, ref_b, self.near(q, t, NEAR + near_.PAD))
        self._near_cache = cache
        return near_.filter_superset(
            r.origins, r.axes, c.frame, c.a, c.b, c.radius, q, a.centers, a.radii, NEAR,
            ref_a, ref_b, cache.superset, near_.PAD,
        )[0]  # fmt: skip

    def motion(
        self, q0: np.ndarray, q1: np.ndarray, t0: float, near: np.ndarray | None = None
    ) -> tuple[bool, float, int]:
        """Check ``q0 → q1`` over the step from ``t0``; spheres out of reach skipped.

        Returns ``(ok, clearance, checked)`` (:func:`vofabrik.safety.motion.motion_clearance`):
        the motion passes when ``ok``; the clearance is the smallest over the configurations
        checked (on a passing motion at least ``need``, or the margin from a start less clear).

        ``near``: the spheres within :data:`NEAR` of the arm at ``q0`` over the step, when known;
        used instead of a new query whenever the motion cannot bring any other sphere within
        the needed clearance.
        """
        r, c, a = self.robot, self.robot.capsules, self.arr
        t1 = t0 + self.ts
        static = len(a.moving) == 0
        # static spheres: every sphere within `need` of a capsule at q1, or within its travel
        # plus `need` at q0, lies within `bound + need` of the arm at q0 (the capsules' own
        # travel where the whole-arm bound is loose, as where base joints turn); when that fits
        # in NEAR the end check's verdict and the motion check's per-capsule lists (hence every
        # figure) come out the same from the step's near spheres
        bound, fits = motion_bounds.motion_reach(
            r.origins, r.axes, c.frame, c.a, c.b, c.radius, q0, q1, a.cm.reach, self.need,
            self.res, NEAR, static,
        )  # fmt: skip
        bound = float(bound)
        reuse = near is not None and bool(fits)
        sl = self.sliced(near) if reuse else None  # type: ignore[arg-type]
        # the end configuration first: one query that rejects most failing moves cheaply
        if sl is not None:
            end_c, end_r = sl.centers if static else sl.centers + t1 * sl.velocities, sl.radii
        else:
            end = self.near(q1, t1, self.need)
            end_c, end_r, end_v = safety.gather_spheres(end, a.centers, a.radii, a.velocities)
            if not static:
                end_c = end_c + t1 * end_v
        d_end = safety.clearance(
            r.origins, r.axes, c.frame, c.a, c.b, c.radius, r.self_check, q1, end_c, end_r, np.inf
        )[0]
        if d_end < self.need:
            return False, float(d_end), 1
        if sl is not None:
            idx_c, idx_r, idx_v = sl.centers, sl.radii, sl.velocities
        else:
            # static: each capsule's list (spheres within its travel plus `need`, at q0) lies
            # within `bound + need` of the arm at q0, the same lists as from a wider query
            reach = bound + self.need + 1e-9 if static else 2.0 * bound + self.need + self.res
            idx = self.near(q0, t0, reach)
            idx_c, idx_r, idx_v = safety.gather_spheres(idx, a.centers, a.radii, a.velocities)
        ok, d, n = motion_check.motion_clearance(
            r.origins,
            r.axes,
            c.frame,
            c.a,
            c.b,
            c.radius,
            r.self_check,
            q0,
            q1,
            t0,
            t0 + self.ts,
            idx_c,
            idx_r,
            idx_v,
            self.res,
            self.need,
            self.scene.margin,
        )
        return bool(ok), float(d), int(n)

    def velocities(
        self,
        tip: np.ndarray,
        goal: np.ndarray,
        t: float,
        near: np.ndarray | None = None,
        first: bool = False,
    ) -> np.ndarray:
        """The tip's admissible velocities towards ``goal`` (see :mod:`vofabrik.planning.tip_vo`).

        ``near``: the step's spheres within :data:`NEAR` of the arm; they hold every sphere the
        tip can meet in a step when the tip's reach over the step (plus its distance from the
        arm's capsules) is within :data:`NEAR`, and then only they are tested. ``first``: only
        the list's first row, when it keeps the berth
        (:func:`vofabrik.planning.tip_vo.first_velocity`).

        Within a step and a berth of ``goal``, the berth kept is at most the goal's own room
        (:meth:`goal_berth`).
        """
        gap = goal - tip
        dist = vec_norm(gap)
        speed = min(self.scene.max_speed, dist / self.ts)
        v_pref = gap / dist * speed if dist > 0 else np.zeros(3)
        a = self.arr
        berth = self.berth
        if dist <= self.berth + self.tip_step:
            berth = self.goal_berth(goal, t, near)
        inflate = a.cm.tip_radius + self.scene.margin + berth
        cs, vs, rs = a.centers, a.velocities, a.radii
        if near is not None and speed * self.ts + inflate + self.tip_gap <= NEAR:
            sl = self.sliced(near)
            cs, vs, rs = sl.centers, sl.velocities, sl.radii
        if len(a.moving):
            cs = cs + t * vs
        if first:
            return tip_vo.first_velocity(
                tip, v_pref, tip_vo.DIRECTIONS, tip_vo.SPEEDS, cs, vs, rs, inflate, self.ts
            )
        return tip_vo.choose_velocities(
            tip,
            v_pref,
            tip_vo.DIRECTIONS,
            tip_vo.SPEEDS,
            cs,
            vs,
            rs,
            inflate,
            self.ts,
            CANDIDATES,
            a.cm.tip_radius + self.scene.margin,
            CANDIDATES_NO_BERTH,
        )

    def goal_berth(self, goal: np.ndarray, t: float, near: np.ndarray | None) -> float:
        """The berth [m] the tip keeps near ``goal``: :attr:`berth`, but no more than the goal's
        room, its distance to the nearest sphere's surface less the tip's radius and the margin
        (at least 0). With the full berth a goal closer than that to a sphere could be reached
        only by the fall-back candidates that waive it, and the tip would circle it instead.

        ``near``: the step's near spheres; when the tip is within ``berth + tip_step`` of the
        goal, every sphere with less room than the berth lies within :data:`NEAR` of the arm.
        """
        a = self.arr
        hard = a.cm.tip_radius + self.scene.margin
        c, r, v = a.centers, a.radii, a.velocities
        if near is not None and 2.0 * self.berth + self.tip_step + hard <= NEAR:
            sl = self.sliced(near)
            c, r, v = sl.centers, sl.radii, sl.velocities
        if len(a.moving):
            c = c + t * v
        return float(fast_step.goal_berth(goal, c, r, hard, self.berth))

    def velocity_tries(
        self, tip: np.ndarray, goal: np.ndarray, t: float, near: np.ndarray
    ) -> Iterator[np.ndarray]:
        """The rows of :meth:`velocities`, in order; the whole list is made only when the first
        row (found by a scan that stops there) does not do."""
        head = self.velocities(tip, goal, t, near, first=True)
        if len(head):
            yield head[0]
        yield from self.velocities(tip, goal, t, near)[len(head) :]

    def setup(self, q: np.ndarray, t: float, near: np.ndarray) -> StepSetup:
        """What every IK try of the step from ``q`` at time ``t`` shares."""
        lo, hi = self.range_for(q)
        if len(self.arr.moving) == 0:  # static: the near spheres themselves
            sl = self.sliced(near)
            oc, orr = sl.centers, sl.radii
        else:
            oc, orr = interval_spheres(self.arr, near, t, t + self.ts)
        r = self.robot
        points = kinematics.points(r.origins, r.axes, np.ascontiguousarray(q, dtype=np.float64))
        return StepSetup(q, lo, hi, oc, orr, points, seed.straight_line(points))
