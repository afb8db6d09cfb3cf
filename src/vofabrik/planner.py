"""The time-stepped VO-FABRIK planner.

Each step of ``time_step``: the tip's truncated velocity obstacle picks the admissible tip velocity
closest to the preferred one (towards the current goal at ``max_speed``); the IK phase
(:mod:`vofabrik.vo`) places the arm, each joint bounded by its limits and its speed limit over the
step; then the new configuration and the straight joint-space motion to it are checked at sub-steps
with the solver's own distance code (:mod:`vofabrik.safety`). On failure a shorter tip step is
tried, then the arm holds still (after checking that holding is safe against moving obstacles);
when even that fails, the run ends there. Every configuration returned is inside the limits and
clear by the margin, along the motion as well.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, fields

import numpy as np

from vofabrik import bridge as bridge_
from vofabrik import fallback as fallback_
from vofabrik import fast_step, jit, motion_check, safety, seed, tip_vo, vo, vo_orient
from vofabrik import goal as tipgoal
from vofabrik import near as near_
from vofabrik.diffik.search import Search, SearchSettings
from vofabrik.diffik.settings import DiffIKSettings
from vofabrik.diffik.stepper import DiffStepper
from vofabrik.errors import InvalidInputError
from vofabrik.geometry import frame as frame_
from vofabrik.geometry import grid
from vofabrik.geometry.cover import segment_spheres, voxel_radius
from vofabrik.geometry.distance import point_segment
from vofabrik.robot import kinematics
from vofabrik.robot.collision_model import CollisionModel
from vofabrik.robot.model import Robot
from vofabrik.scene.obstacles import PointCloud
from vofabrik.scene.scene import Scene, validate_start
from vofabrik.scene.sensed import Sensor
from vofabrik.trajectory import (
    GoalMethod,
    GoalRecord,
    GoalStatus,
    StepRecord,
    StepStatus,
    Trajectory,
)

#: Nodes after each joint that pull on it in the forward pass, and the tip's extra weights tried
#: in turn. Each is needed somewhere (measured on the Float Arm in free space): with weight 4 a
#: coiled arm uncoils to full reach while with 0 it stalls at 1.3 m; with 0 a straight arm
#: retracts along its own line at 2 cm a step, while with 4 (or 0.5) it does not move at all.
PULL_WINDOW = 4
TIP_WEIGHTS = (0.0, 4.0)
#: IK variants tried for each tip velocity and step length, in turn: (tip weight, relaxation of
#: the seed). A relaxation ``k > 0`` starts the iterations from ``q`` with joint ``j`` (of ``n``)
#: scaled by ``1 - k (j + 1) / n`` (the chain straightened towards its tip), ``k < 0`` likewise
#: ramped towards the base; clipped to the step's range. From ``q`` itself FABRIK's passes tighten
#: a coiled arm whose joints sit at their limits (measured on the wrapped Float Arm: the tip
#: stalls 0.14 m short of the point in front of the opening with every joint of the curl at its
#: limit); from a seed relaxed towards the tip it reaches that point, with the slack moved to a
#: curl by the base.
VARIANTS = ((0.0, 0.0), (4.0, 0.0), (0.0, 0.1), (4.0, 0.25), (0.0, -0.1), (4.0, -0.25))
#: Warm start: a step's IK without relaxation starts from a prediction instead of the step's
#: start when the prediction's tip is within this fraction of the tip's distance to the step's
#: target (0: never); see :meth:`_Run.warm_start` and ``docs/algorithm.md``.
WARM_RATIO = 0.2
#: Whether the warm start also tries the last step's motion repeated (off: only the scaled bend
#: of a straight chain's retraction). Measured in ``docs/algorithm.md``: on ``cavity-extended``
#: it nearly halves the IK iterations again (183 against 318) and puts the median step at one
#: iteration, but moves the joints more (smoothness 0.00179 against 0.00164 rad) and changes the
#: outcome of scenes the planner only just solves (sphere-on-path, the dropping blob of
#: ``tests/test_sensed.py``) with the ratio; so it is left off.
WARM_EXTRAPOLATE = False
#: Whether a step first tries the usual path in one compiled call (:mod:`vofabrik.fast_step`;
#: the same result, bit for bit, as without it).
FAST = True
#: Relative pull of every joint towards the straight chain (see ``vo.vo_forward_pass``).
REST = 0.0
#: Extra clearance the tip's VO keeps, as a fraction of the last link's length [m/m] (the
#: longest link's, 0.29 m, blocked the 6-joint arm's tip from swinging round a sphere that the
#: wrist clears easily; on a snake the two are the same length).
BERTH = 0.5
#: Tip-step fractions tried in turn when a step fails its check.
STEP_SCALES = (1.0, 0.5, 0.25)
#: A goal is blocked after this many steps without 1 mm of progress.
STALL_STEPS = 25
#: The IK of a step stops this close to the step's tip target [m] (the next step corrects the
#: rest; goals have their own tolerance).
STEP_TOLERANCE = 1e-3
#: FABRIK iterations per try of a step.
STEP_ITERATIONS = 30
#: A try of a step gives up after this many passes in a row that leave its best safe
#: configuration as it was, once it has one (the next variant or step length is tried; see
#: ``vo._iterate`` and ``docs/algorithm.md``).
STEP_STUCK = 15
#: Largest point motion between checked sub-steps [m].
RESOLUTION = 0.002
#: The IK phase considers the spheres within this distance of the arm at the step's start [m]
#: (a sphere farther away is still caught by the motion check, which prunes exactly).
NEAR = 0.3
#: Tip velocities tried per step (the truncated-VO choice first, then the next closest).
CANDIDATES = 6
#: Further tip velocities tried that waive the berth (in openings narrower than the berth).
CANDIDATES_NO_BERTH = 2
#: Weight of the orientation's pulls in an oriented step's IK (see ``vo_orient``).
ORIENT_WEIGHT = 4.0
#: Cell side of the grid over the static spheres [m].
GRID_CELL = 0.1
#: Largest gap between the spheres that cover a moving sphere's sweep over a step [m].
SWEEP_SPACING = 0.02
#: With ``relieve``: a variant replaces the first that passes only if it makes at least this
#: fraction of its progress towards the goal.
RELIEF_PROGRESS = 0.9
#: The step solvers :func:`plan` takes (``solver=``): differential IK first, VO-FABRIK where
#: it does better on a straight chain (``auto``); or either one alone.
SOLVERS = ("auto", "diffik", "vo-fabrik")
#: A differential-IK step that makes this share of the tip step it asked for is taken as it is.
ACCEPT = 0.5
#: Whether a differential-IK step aims where the tip's truncated VO points (else straight).
TIP_VO = True
#: With a sensor, the differential-IK step's extra berth as a share of the voxel side: a fresh
#: frame's cover can shift by up to a voxel where a point crosses a cell boundary.
SENSED_BERTH = 0.3
#: Steps without 1 mm of progress after which the stall search runs (once per goal).
SEARCH_AFTER = 8


@dataclass(frozen=True)
class _Arrays:
    """The scene as flat arrays for the kernels."""

    cm: CollisionModel
    centers: np.ndarray
    radii: np.ndarray
    velocities: np.ndarray
    moving: np.ndarray
    #: Grid over the static spheres (see :func:`vofabrik.geometry.grid.build`).
    grid_geo: np.ndarray
    grid_start: np.ndarray
    grid_items: np.ndarray
    grid_cell: float
    static_r_max: float
    #: Indices of the static spheres, ascending ``(s,)``, and their centres ``(s, 3)`` [m]
    #: (what :func:`_with_sensed` builds a frame's grid from).
    static: np.ndarray
    static_centers: np.ndarray


def _arrays(
    scene: Scene,
    sensed: tuple[np.ndarray, np.ndarray] | None = None,
    cm: CollisionModel | None = None,
) -> _Arrays:
    """The scene's spheres (and the static ``sensed`` centres, radii after them) as arrays."""
    s = scene.spheres if sensed is None else scene.spheres.plus_static(*sensed)
    centers = np.ascontiguousarray(s.centers)
    radii = np.ascontiguousarray(s.radii)
    static = np.flatnonzero(~np.asarray(s.moving, dtype=bool))
    static_centers = np.ascontiguousarray(centers[static])
    geo, start, items, cell = grid.build(static_centers, GRID_CELL)
    return _Arrays(
        cm=cm if cm is not None else CollisionModel.from_robot(scene.robot),
        centers=centers,
        radii=radii,
        velocities=np.ascontiguousarray(s.velocities),
        moving=np.flatnonzero(s.moving),
        grid_geo=geo,
        grid_start=start,
        grid_items=np.ascontiguousarray(static[items]),
        grid_cell=float(cell),
        static_r_max=float(radii[static].max()) if len(static) else 0.0,
        static=static,
        static_centers=static_centers,
    )


#: The fields :func:`_with_sensed` knows how to extend; with any other, it falls back to
#: :func:`_arrays` (slower, never stale).
_SENSED_FIELDS = (
    "cm centers radii velocities moving grid_geo grid_start grid_items grid_cell static_r_max "
    "static static_centers"
)
_FIELDS = " ".join(f.name for f in fields(_Arrays))


def _with_sensed(scene: Scene, base: _Arrays, centers: np.ndarray, radii: np.ndarray) -> _Arrays:
    """``base`` (the scene's arrays) with static spheres ``centers`` ``(k, 3)``, ``radii``
    ``(k,)`` [m] after its own; the same arrays as ``_arrays(scene, (centers, radii))``.

    Only what the frame changes is computed: the scene's arrays are copied with the frame's
    after them, and the grid over the static spheres is built in one compiled pass over the
    scene's static centres and the frame's (:func:`vofabrik.geometry.grid.build_pair`)."""
    if _FIELDS != _SENSED_FIELDS:
        return _arrays(scene, (centers, radii), base.cm)
    m, k = len(base.radii), len(radii)
    centers = np.ascontiguousarray(centers, dtype=np.float64).reshape(k, 3)
    all_c = np.concatenate([base.centers, centers])
    grid_ = grid.build_pair(base.static_centers, base.static, centers, m, GRID_CELL)
    all_r = np.concatenate([base.radii, radii])
    r_max = max(base.static_r_max, float(radii.max(initial=0.0)))
    if not len(base.moving):
        return _all_static(base, all_c, all_r, grid_, r_max)
    velocities = np.concatenate([base.velocities, np.zeros((k, 3))])
    static = np.concatenate([base.static, np.arange(m, m + k)])
    static_c = np.concatenate([base.static_centers, centers])
    return _appended(base, all_c, all_r, velocities, grid_, r_max, static, static_c)


def _appended(
    base: _Arrays,
    centers: np.ndarray,
    radii: np.ndarray,
    velocities: np.ndarray,
    grid_: tuple[np.ndarray, np.ndarray, np.ndarray, float],
    r_max: float,
    static: np.ndarray,
    static_centers: np.ndarray,
) -> _Arrays:
    """The arrays of ``base`` with a frame's spheres appended: all the centres ``(n, 3)``,
    radii ``(n,)`` [m] and velocities ``(n, 3)`` [m/s], the grid ``(geo, start, items, cell)``
    over the static ones, their largest radius, indices and centres; ``base``'s moving
    spheres and collision model."""
    geo, start, items, cell = grid_
    return _Arrays(
        cm=base.cm,
        centers=centers,
        radii=radii,
        velocities=velocities,
        moving=base.moving,
        grid_geo=geo,
        grid_start=start,
        grid_items=items,
        grid_cell=float(cell),
        static_r_max=r_max,
        static=static,
        static_centers=static_centers,
    )


def _all_static(
    base: _Arrays,
    centers: np.ndarray,
    radii: np.ndarray,
    grid_: tuple[np.ndarray, np.ndarray, np.ndarray, float],
    r_max: float,
) -> _Arrays:
    """:func:`_appended` for ``base`` without moving spheres: every sphere static, so their
    centres are the static centres, their velocities zero and their indices ``0 .. n-1``."""
    n = len(radii)
    global _ZEROS, _INDICES
    if len(_INDICES) < n:  # grown to the largest frame seen (a frame's zeros cost ~3 us)
        _ZEROS, _INDICES = np.zeros((2 * n, 3)), np.arange(2 * n)
    return _appended(base, centers, radii, _ZEROS[:n], grid_, r_max, _INDICES[:n], centers)


#: The velocities (all zero) and static indices (``0 .. n-1``) of all-static arrays: views of
#: these, which nothing writes to (the kernels only read a scene's arrays).
_ZEROS = np.zeros((0, 3))
_INDICES = np.arange(0)


def _interval_spheres(
    arr: _Arrays, near: np.ndarray, t0: float, t1: float
) -> tuple[np.ndarray, np.ndarray]:
    """Spheres (of ``near``) for the joint intervals over ``[t0, t1]``; moving ones swept."""
    if len(arr.moving) == 0:  # static scene: the spheres themselves
        return arr.centers[near], arr.radii[near]
    moving = np.isin(near, arr.moving)
    static = near[~moving]
    cs = [arr.centers[static]]
    rs = [arr.radii[static]]
    for i in near[moving]:
        a = arr.centers[i] + t0 * arr.velocities[i]
        b = arr.centers[i] + t1 * arr.velocities[i]
        c, r = segment_spheres(a, b, float(arr.radii[i]), SWEEP_SPACING)
        cs.append(c)
        rs.append(r)
    return np.ascontiguousarray(np.concatenate(cs)), np.ascontiguousarray(np.concatenate(rs))


def _tip_gap(robot: Robot) -> float:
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
class _StepSetup:
    """What every IK try of one step shares: its start, range, obstacles and joint positions."""

    q: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    obs_c: np.ndarray
    obs_r: np.ndarray
    points: np.ndarray
    #: :func:`vofabrik.seed.straight_line` of ``points`` (None: the chain is not straight).
    straight: tuple[np.ndarray, np.ndarray, float] | None = None


def _norm(x: np.ndarray) -> float:
    """``|x|`` of a 3-vector as ``sqrt((x0² + x1²) + x2²)``: the arithmetic of
    :func:`vofabrik.fast_step.norm3` (a BLAS dot product may round otherwise)."""
    x0, x1, x2 = float(x[0]), float(x[1]), float(x[2])
    return math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)


@dataclass(frozen=True)
class _NearCache:
    """A superset of the near spheres and where the capsules were (see :mod:`vofabrik.near`)."""

    arr: _Arrays
    ref_a: np.ndarray
    ref_b: np.ndarray
    superset: np.ndarray


@dataclass(frozen=True)
class _NearSlices:
    """The step's near spheres (an index array) sliced out of the scene's arrays, once."""

    near: np.ndarray
    arr: _Arrays
    centers: np.ndarray
    radii: np.ndarray
    velocities: np.ndarray


#: Placeholders for :meth:`_Run.warm_start` before the chain has been straight.
_EMPTY = np.empty(0)
_EMPTY3 = np.empty((0, 3))
_EMPTY_IDX = np.empty(0, dtype=np.int64)
_ZERO3 = np.zeros(3)


class _Run:
    """State of one planning run."""

    def __init__(self, scene: Scene, resolution: float, *, relieve: bool = False) -> None:
        self.scene = scene
        #: pick, among the IK variants that pass, the one least strained (see :meth:`strain`)
        self.relieve = relieve
        self.robot = scene.robot
        self.arr = _arrays(scene)
        self.scene_arr = self.arr  # without sensed spheres (see _Sensing)
        self.res = resolution
        self.inflate = scene.margin + resolution + 1e-6
        self.ts = scene.time_step
        vel = self.robot.velocity * self.ts * (1.0 - 1e-12)
        self.rate = np.where(np.isfinite(vel), vel, np.inf)
        self.need = scene.margin + resolution
        # the tip moves at most max_speed over a step, plus the scene's tolerance (its landing
        # error; a stricter 1 mm blocks the Float Arm bending round a sphere on its path)
        self.tip_step = scene.max_speed * self.ts + scene.tolerance
        self.tip_gap = _tip_gap(scene.robot)
        # the tip keeps a wider berth than its own radius so that the link behind it can follow
        # it round a sphere: a fraction of that last link's length (on a snake, every link's)
        cm = self.arr.cm
        self.berth = BERTH * float(cm.extent[-1] - cm.link_radius[-1])
        self._slices: _NearSlices | None = None
        self._fast_params = np.array(
            [
                self.ts, scene.max_speed, scene.margin, self.berth, self.tip_step, self.tip_gap,
                cm.tip_radius, self.inflate, self.need, self.res, NEAR, near_.PAD,
                STEP_TOLERANCE, REST, WARM_RATIO,
            ],
            dtype=np.float64,
        )  # fmt: skip
        self._fast_variants = np.array(VARIANTS, dtype=np.float64)
        self._fast_scales = np.array(STEP_SCALES, dtype=np.float64)
        self._fast_iters = np.array([STEP_ITERATIONS, PULL_WINDOW, STEP_STUCK], dtype=np.int64)
        self._near_cache: _NearCache | None = None
        #: the arrays of the last direct near query (see :meth:`direct_near`)
        self._direct_arr: _Arrays | None = None
        #: the last held step of a static scene: (arrays, q, target bytes, clearance, sub-steps)
        self._held: tuple[_Arrays, bytes, float, int] | None = None
        #: the warm start's data (see :meth:`warm_start`): the last step that moved, (start,
        #: end); during a step from that end, its start; the last straight configuration and
        #: its line
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        self._prior: np.ndarray | None = None
        self._line: tuple[np.ndarray, tuple[np.ndarray, np.ndarray, float]] | None = None

    def tip(self, q: np.ndarray) -> np.ndarray:
        r = self.robot
        return kinematics.points(r.origins, r.axes, np.ascontiguousarray(q, dtype=np.float64))[-1]

    def sliced(self, near: np.ndarray) -> _NearSlices:
        """The scene's arrays at ``near`` (kept for the last ``near`` asked, the step's)."""
        sl, a = self._slices, self.arr
        if sl is None or sl.near is not near or sl.arr is not a:
            c, r, v = safety.gather_spheres(near, a.centers, a.radii, a.velocities)
            sl = _NearSlices(near, a, c, r, v)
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
        return _interval_spheres(self.arr, near, t, t + self.ts)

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
        superset would never be used twice (its wider query and the filter: 183 against 131 us
        a step with the 10 000-point camera frames of ``benchmarks/sensed.py``); a second step
        on the same frame makes one. The same array either way (see :mod:`vofabrik.near`)."""
        cache = self._near_cache
        return cache is not None and cache.arr is not self.arr and self._direct_arr is not self.arr

    def step_near(self, q: np.ndarray, t: float) -> np.ndarray:
        """``near(q, t, NEAR)``, the same array, from a superset kept across steps when the
        scene is static (see :mod:`vofabrik.near`; or directly, see :meth:`direct_near`)."""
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
        cache = _NearCache(a, ref_a, ref_b, self.near(q, t, NEAR + near_.PAD))
        self._near_cache = cache
        return near_.filter_superset(
            r.origins, r.axes, c.frame, c.a, c.b, c.radius, q, a.centers, a.radii, NEAR,
            ref_a, ref_b, cache.superset, near_.PAD,
        )[0]  # fmt: skip

    def motion(
        self, q0: np.ndarray, q1: np.ndarray, t0: float, near: np.ndarray | None = None
    ) -> tuple[bool, float, int]:
        """Check ``q0 → q1`` over the step from ``t0``; spheres out of reach skipped.

        Returns ``(ok, clearance, checked)`` (:func:`vofabrik.motion_check.motion_clearance`):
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
        bound, fits = motion_check.motion_reach(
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
        """The tip's admissible velocities towards ``goal`` (see :mod:`vofabrik.tip_vo`).

        ``near``: the step's spheres within :data:`NEAR` of the arm; they hold every sphere the
        tip can meet in a step when the tip's reach over the step (plus its distance from the
        arm's capsules) is within :data:`NEAR`, and then only they are tested. ``first``: only
        the list's first row, when it keeps the berth (:func:`vofabrik.tip_vo.first_velocity`).

        Within a step and a berth of ``goal``, the berth kept is at most the goal's own room
        (:meth:`goal_berth`).
        """
        gap = goal - tip
        dist = _norm(gap)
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

    def setup(self, q: np.ndarray, t: float, near: np.ndarray) -> _StepSetup:
        """What every IK try of the step from ``q`` at time ``t`` shares."""
        lo, hi = self.range_for(q)
        if len(self.arr.moving) == 0:  # static: the near spheres themselves
            sl = self.sliced(near)
            oc, orr = sl.centers, sl.radii
        else:
            oc, orr = _interval_spheres(self.arr, near, t, t + self.ts)
        r = self.robot
        points = kinematics.points(r.origins, r.axes, np.ascontiguousarray(q, dtype=np.float64))
        return _StepSetup(q, lo, hi, oc, orr, points, seed.straight_line(points))

    def ik(self, st: _StepSetup, target: np.ndarray, tip_weight: float = 0.0, relax: float = 0.0):
        """One IK solve of the step towards ``target`` (see :data:`VARIANTS` for ``relax``)."""
        q, lo, hi, oc, orr = st.q, st.lo, st.hi, st.obs_c, st.obs_r
        r, cm = self.robot, self.arr.cm
        q_init = q
        if st.straight is not None and seed.target_on_line(st.straight, target):
            q_init = seed.straight_seed(r, q, lo, hi, seed.shortening(st.straight, target))
            self._line = (np.array(q, dtype=np.float64), st.straight)
        elif relax != 0.0:
            q_init = seed.relaxed(q, lo, hi, relax)
        elif self._prior is not None and (WARM_EXTRAPOLATE or self._line is not None):
            q_init = self.warm_start(st, self._prior, target)
        return vo.vo_solve(
            r.origins,
            r.axes,
            lo,
            hi,
            q,
            q_init,
            target,
            STEP_TOLERANCE,
            STEP_ITERATIONS,
            STEP_STUCK,
            PULL_WINDOW,
            tip_weight,
            REST,
            cm.item_start,
            cm.item_kind,
            cm.item_vec,
            cm.item_len,
            cm.item_rho,
            cm.extent,
            oc,
            orr,
            cm.cover_start,
            cm.cover_local,
            cm.cover_r,
            cm.cover_check,
            self.inflate,
            cm.link_radius,
        )

    def warm_start(self, st: _StepSetup, q_prev: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The IK's first chain for the step ``st`` towards ``target``, after a step from
        ``q_prev`` to ``st.q`` (:func:`vofabrik.seed.warm_guess`).

        The candidates: the last step's motion repeated (if :data:`WARM_EXTRAPOLATE`) and, when
        ``target`` lies on the line along which the chain was last straight, its bend scaled to
        the step's shortening. The one whose tip lies closest to ``target`` is taken if that is
        within :data:`WARM_RATIO` of the start's distance; otherwise ``st.q``. Deterministic (a
        function of the run so far); it sets only where FABRIK's passes begin, not the free
        pieces, range or checks of the step.
        """
        r = self.robot
        q_line, (base, u, length) = _EMPTY, (_ZERO3, _ZERO3, 0.0)
        if self._line is not None:
            q_line, (base, u, length) = self._line
            if not seed.on_line(base, u, length, st.points[-1]):
                # the tip has left the line: the retraction is over (a cheaper step from now on)
                self._line = None
                q_line, (base, u, length) = _EMPTY, (_ZERO3, _ZERO3, 0.0)
                if not WARM_EXTRAPOLATE:
                    return st.q
        return seed.warm_guess(
            r.origins,
            r.axes,
            q_prev,
            st.q,
            st.lo,
            st.hi,
            st.points[-1],
            target,
            WARM_RATIO,
            WARM_EXTRAPOLATE,
            q_line,
            base,
            u,
            length,
        )

    def strain(self, q: np.ndarray) -> float:
        """How far ``q`` is into its joint ranges: ``Σ ((q - mid) / half_range)²`` over the
        bounded joints."""
        r = self.robot
        half = 0.5 * (r.upper - r.lower)
        ok = np.isfinite(half) & (half > 0)
        z = (q[ok] - 0.5 * (r.upper[ok] + r.lower[ok])) / half[ok]
        return float(z @ z)

    def _least_strained(self, st, first, target, goal, dist, progress, t, near):
        """Of the IK variants towards ``target`` that pass the step's tests and make at least
        :data:`RELIEF_PROGRESS` of ``first``'s progress, the least strained (``first`` if none
        is less). The planner's slack then spreads over the chain instead of curling joints
        against their limits, which a later move along the chain's own line cannot undo."""
        best, best_s = first, self.strain(first[0])
        tip = st.points[-1]
        for w, k in VARIANTS:
            q_new, _, _, found = self.ik(st, target, tip_weight=w, relax=k)
            if not found or self.strain(q_new) >= best_s:
                continue
            new_tip = self.tip(q_new)
            if float(np.linalg.norm(new_tip - tip)) > self.tip_step:
                continue
            if dist - float(np.linalg.norm(goal - new_tip)) < RELIEF_PROGRESS * progress:
                continue
            ok, clear, sub = self.motion(st.q, q_new, t, near)
            if ok:
                resid = float(np.linalg.norm(new_tip - target))
                best, best_s = (q_new, resid, clear, sub), self.strain(q_new)
        return best

    def step(self, q: np.ndarray, goal: np.ndarray, t: float):
        """One planning step from ``q`` at time ``t``: (new q, status, figures) or None.

        In a static scene a step depends on ``q``, ``goal`` and the warm start's data (not on
        ``t``; a held step leaves that data as it was), so a step from the configuration where
        the last step held, towards the same goal, with the same spheres, holds again: it is not
        recomputed (0 iterations recorded, the same figures).
        """
        key = q.tobytes() + goal.tobytes()
        held = self._held
        if held is not None and held[0] is self.arr and held[1] == key:
            return q.copy(), StepStatus.HELD, 0, 0.0, held[2], held[3]
        out = self._step(q, goal, t)
        self._held = None
        if out is not None and out[1] is StepStatus.HELD and len(self.arr.moving) == 0:
            self._held = (self.arr, key, out[4], out[5])
        return out

    def _step(self, q: np.ndarray, goal: np.ndarray, t: float):
        """:meth:`step`, computed. When ``q`` is where the last step that moved ended (held
        steps in between leave it), the IK may start from a prediction (see
        :meth:`warm_start`)."""
        last = self._last
        warm = (
            WARM_RATIO > 0.0 and last is not None and (last[1] is q or np.array_equal(last[1], q))
        )
        self._prior = last[0] if warm else None  # type: ignore[index]
        try:
            out = self._solve_step(q, goal, t)
        finally:
            self._prior = None
        if out is None:
            self._last = None
        elif out[1] is not StepStatus.HELD:
            # the arrays themselves: the planner does not change a configuration once returned
            self._last = (q, out[0])
        return out

    def fast(self, q: np.ndarray, goal: np.ndarray, t: float):
        """``(step, tries)``: the step as :func:`vofabrik.fast_step.first_velocity_step`
        computes it when it goes the usual way (static scene, no relief, no extrapolating warm
        start, and the tip's first admissible velocity does at some step length and IK
        variant), else None; when the step left that way, the IK tries it made, in the order
        of :meth:`_solve_step`'s, as ``(tip target, the IK's result, rejected?)`` for the
        Python path to take instead of solving them again (rejected: the try fails the step's
        tests, as the Python path would find), else an empty tuple."""
        cache, a = self._near_cache, self.arr
        if not FAST or self.relieve or len(a.moving):
            return None, ()
        if WARM_EXTRAPOLATE and self._prior is not None:
            return None, ()  # the IK would start from the extrapolating warm start's guess
        line, warm = self._line, self._prior is not None and self._line is not None
        q_line, (base, u, length) = (_EMPTY, (_ZERO3, _ZERO3, 0.0)) if line is None else line
        have = cache is not None and cache.arr is a
        direct = self.direct_near()
        if cache is None or not have:
            cache = _NearCache(a, _EMPTY3, _EMPTY3, _EMPTY_IDX)
        r, c, cm = self.robot, self.robot.capsules, a.cm
        out = fast_step.first_velocity_step(
            r.origins, r.axes, r.lower, r.upper, self.rate, c.frame, c.a, c.b, c.radius,
            r.self_check, cm.item_start, cm.item_kind, cm.item_vec, cm.item_len, cm.item_rho,
            cm.extent, cm.cover_start, cm.cover_local, cm.cover_r, cm.cover_check, cm.link_radius,
            cm.reach,
            a.centers, a.radii, a.velocities, tip_vo.DIRECTIONS, tip_vo.SPEEDS,
            self._fast_params, self._fast_iters, self._fast_variants, self._fast_scales,
            q, goal, t, have, direct, cache.ref_a, cache.ref_b, cache.superset,
            a.grid_geo, a.grid_start, a.grid_items, a.grid_cell, a.static_r_max, a.moving,
            warm, _EMPTY if self._prior is None else self._prior, q_line, base, u, length,
        )  # fmt: skip
        if out[6]:  # a new superset: kept as step_near would keep it
            self._near_cache = _NearCache(a, out[7], out[8], out[9])
        if out[10]:  # the tip has left the line: as the first try's warm start, forget it
            self._line = None
        if out[0] != fast_step.MOVED:
            # (after a direct query step_near still sees direct_near: no superset); its IK
            # tries, if made, are the Python path's own first tries: handed over
            tq, tit, tfound, ttarget, trej = out[12:17]
            tries = tuple(
                (ttarget[k], (tq[k], tit[k], None, tfound[k]), bool(trej[k]))
                for k in range(int(out[11]))
            )
            return None, tries
        if direct:
            self._direct_arr = a
        status = StepStatus.MOVED if out[11] <= len(VARIANTS) else StepStatus.SHORTENED
        step = out[1], status, int(out[2]), float(out[3]), float(out[4]), int(out[5])
        return step, ()

    def _solve_step(self, q: np.ndarray, goal: np.ndarray, t: float):
        """The work of :meth:`_step`."""
        out, known = self.fast(q, goal, t)
        if out is not None:
            return out
        near = self.step_near(q, t)
        st = self.setup(q, t, near)
        tip = st.points[-1]
        dist = _norm(goal - tip)
        iters = 0
        tries = (
            (v, scale, w, k)
            for v in self.velocity_tries(tip, goal, t, near)
            for scale in STEP_SCALES
            for w, k in VARIANTS
        )
        for n_try, (v, scale, w, k) in enumerate(tries):
            target = tip + v * self.ts * scale
            if n_try < len(known) and np.array_equal(known[n_try][0], target):
                # the compiled step's try, the same solve (and, if rejected, the same tests)
                q_new, it, _, found = known[n_try][1]
                if known[n_try][2]:
                    iters += int(it)
                    continue
            else:
                q_new, it, _, found = self.ik(st, target, tip_weight=w, relax=k)
            iters += int(it)
            if not found:
                continue
            new_tip = self.tip(q_new)
            resid = _norm(new_tip - target)
            step_len = _norm(v) * self.ts * scale
            if _norm(new_tip - tip) > self.tip_step:
                continue  # the tip would outrun max_speed
            progress = dist - _norm(goal - new_tip)
            if progress < 0.1 * step_len and resid > 0.5 * step_len:
                continue  # neither progress nor the step the tip's VO asked for
            ok, clear, sub = self.motion(q, q_new, t, near)
            if ok:
                full = n_try < len(VARIANTS)
                status = StepStatus.MOVED if full else StepStatus.SHORTENED
                if self.relieve:
                    q_new, resid, clear, sub = self._least_strained(
                        st, (q_new, resid, clear, sub), target, goal, dist, progress, t, near
                    )
                return q_new, status, iters, resid, clear, sub
        ok, clear, sub = self.motion(q, q, t, near)
        if ok:
            return q.copy(), StepStatus.HELD, iters, 0.0, clear, sub
        # holding is unsafe (a moving obstacle comes): move the tip away from the nearest moving
        # sphere, or take any safe move the VO offers
        a = self.arr
        away = tip - tip  # zero
        if len(a.moving):
            c = a.centers[a.moving] + t * a.velocities[a.moving]
            k = int(np.argmin(np.linalg.norm(c - tip, axis=1)))
            away = tip - c[k]
        norm = float(np.linalg.norm(away))
        flee = tip + (away / norm if norm > 0 else away) * self.scene.max_speed * self.ts * 10
        for v in self.velocities(tip, flee, t, near):
            for scale in STEP_SCALES:
                q_new, it, _, found = self.ik(st, tip + v * self.ts * scale, TIP_WEIGHTS[0])
                iters += int(it)
                if found and float(np.linalg.norm(self.tip(q_new) - tip)) <= self.tip_step:
                    ok, clear, sub = self.motion(q, q_new, t, near)
                    if ok:
                        return q_new, StepStatus.SHORTENED, iters, 0.0, clear, sub
        return None


class _Stepper:
    """The planner's step towards a position goal, by the chosen solver (:data:`SOLVERS`).

    ``auto``: a differential-IK step (:mod:`vofabrik.diffik`) towards the tip's next point on
    the straight line to the goal; where it makes less than :data:`ACCEPT` of that step and the
    chain is straight (the tip's own line is then outside the Jacobian's range, and moving the
    tip back along it needs a bend first), the VO-FABRIK step too, and the one that gets closer
    to the goal is taken. Where no differential-IK step passes its check the arm holds (a
    static scene), or the VO-FABRIK step decides (moving spheres: holding may be unsafe).
    Each step's record names the solver that made it.
    """

    def __init__(
        self,
        run: _Run,
        solver: str,
        settings: DiffIKSettings | None = None,
        sensor: Sensor | None = None,
    ) -> None:
        self.run = run
        self.solver = solver
        use_diff = solver != "vo-fabrik"
        berth = run.scene.margin + (SENSED_BERTH * sensor.voxel if sensor is not None else 0.0)
        self.diff = DiffStepper(run, berth, settings) if use_diff else None
        #: the last held differential-IK step of a static scene: (arrays, key, clearance, subs)
        self._held: tuple[_Arrays, bytes, float, int] | None = None

    def step(self, q: np.ndarray, goal: np.ndarray, t: float):
        """``(q, status, iterations, residual, clearance, substeps, solver)`` or None (as
        :meth:`_Run.step`, with the solver's name)."""
        run = self.run
        if self.diff is None:
            out = run.step(q, goal, t)
            return None if out is None else (*out, "vo-fabrik")
        static = len(run.arr.moving) == 0
        key = q.tobytes() + goal.tobytes()
        held = self._held
        if static and held is not None and held[0] is run.arr and held[1] == key:
            return q.copy(), StepStatus.HELD, 0, 0.0, held[2], held[3], "diffik"
        self._held = None
        tip = run.tip(q)
        dist = _norm(goal - tip)
        want = min(run.scene.max_speed * run.ts, dist)
        target = tip + (goal - tip) * (want / dist) if dist > 0 else tip
        near = run.step_near(q, t)
        if TIP_VO and dist > 0:
            # the tip's truncated VO: the first candidate velocity that keeps the berth, which
            # steers the tip round a sphere on its line instead of into its front
            head = run.velocities(tip, goal, t, near, first=True)
            if len(head):
                target = tip + head[0] * run.ts
        found = self.diff.step(q, target, t, near=near)
        best = None
        if found is not None:
            new_tip = run.tip(found.q)
            status = StepStatus.SHORTENED if found.shortened else StepStatus.MOVED
            best = (
                found.q, status, found.iterations, _norm(new_tip - target), found.clearance,
                found.substeps, "diffik",
            )  # fmt: skip
            progress = dist - _norm(goal - new_tip)
            if progress >= ACCEPT * want or self.solver == "diffik":
                return best
        points = kinematics.points(run.robot.origins, run.robot.axes, q)
        if self.solver == "auto" and (not static or seed.straight_line(points) is not None):
            out = run.step(q, goal, t)
            if out is not None and out[1] is not StepStatus.HELD:
                if best is None or _norm(goal - run.tip(out[0])) < _norm(goal - run.tip(best[0])):
                    return (*out, "vo-fabrik")
            if best is None:
                return None if out is None else (*out, "vo-fabrik")
        if best is not None:
            return best
        if not static:
            out = run.step(q, goal, t)
            return None if out is None else (*out, "vo-fabrik")
        ok, clear, sub = run.motion(q, q, t, near)
        if not ok:
            # holding is unsafe (a sensor's new frame came closer than the check allows): the
            # VO-FABRIK step's fall-backs look for any safe move
            out = run.step(q, goal, t)
            return None if out is None else (*out, "vo-fabrik")
        self._held = (run.arr, key, clear, sub)
        return q.copy(), StepStatus.HELD, 0, 0.0, clear, sub, "diffik"


class _OrientedRun(_Run):
    """A run that also steers the tip's direction or orientation (see ``docs/orientation.md``)."""

    def __init__(self, scene: Scene, resolution: float) -> None:
        super().__init__(scene, resolution)
        self.axis, self.length = tipgoal.approach_axis(self.robot.origins)
        # the approach axis turns at most this much per step: its far end (the last joint)
        # then moves about as fast as the tip [rad]
        self.turn = scene.max_speed * self.ts / self.length if self.length > 0 else 0.0

    def pose(self, q: np.ndarray) -> tipgoal.TipPose:
        return tipgoal.tip_pose(self.robot.frames(q), self.axis)

    def turn_for(self, dist: float, ang: float) -> float:
        """How far this step turns the direction [rad]: in proportion to the tip's progress
        (so that both arrive together), at most :attr:`turn`."""
        nominal = self.scene.max_speed * self.ts
        if dist <= nominal:
            return self.turn
        return min(self.turn, ang * nominal / dist)

    def blend(
        self, pose: tipgoal.TipPose, spec: tipgoal.Goal, turn: float
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """This step's direction (and rotation) target: the goal's, turned to by ``turn``."""
        R = spec.rotation
        if R is None:
            d = tipgoal.goal_direction(spec, self.axis)
            assert d is not None
            return tipgoal.turn_towards(pose.direction, d, turn), None
        Rt = tipgoal.slerp_matrix(pose.rotation, R, turn)
        return Rt @ self.axis, Rt

    def ik_oriented(
        self, st: _StepSetup, kt: tipgoal.KernelTargets, tip_weight: float, relax: float
    ):
        """:meth:`ik` for an oriented step target (the kernel of :mod:`vofabrik.vo_orient`)."""
        q, lo, hi, oc, orr = st.q, st.lo, st.hi, st.obs_c, st.obs_r
        r, cm = self.robot, self.arr.cm
        q_init = q
        if seed.is_straight_retraction(st.points, kt.target):
            q_init = seed.straight_seed(r, q, lo, hi)
        elif relax != 0.0:
            q_init = seed.relaxed(q, lo, hi, relax)
        return vo_orient.oriented_solve(
            r.origins,
            r.axes,
            lo,
            hi,
            q,
            q_init,
            kt.target,
            kt.wrist,
            kt.roll_local,
            kt.roll_goal,
            STEP_TOLERANCE,
            STEP_ITERATIONS,
            PULL_WINDOW,
            tip_weight,
            ORIENT_WEIGHT,
            REST,
            cm.item_start,
            cm.item_kind,
            cm.item_vec,
            cm.item_len,
            cm.item_rho,
            cm.extent,
            oc,
            orr,
            cm.cover_start,
            cm.cover_local,
            cm.cover_r,
            cm.cover_check,
            self.inflate,
            cm.link_radius,
            10,
        )

    def step_oriented(self, q: np.ndarray, spec: tipgoal.Goal, t: float):
        """One step towards an oriented goal: (new q, status, figures, angle error) or None.

        The tip's VO picks the tip velocities as for a position goal; the direction (or
        orientation) target of the step is the current one turned towards the goal's by at most
        :attr:`turn`. A try is taken when it reduces ``distance + L_last × angle error`` (or
        follows the step's targets) and its motion checks clear; otherwise the position-only step
        (:meth:`step`) is taken, which moves the tip with a free direction, holds or flees.
        """
        pose = self.pose(q)
        tip, goal = pose.position, np.asarray(spec.position)
        L = self.length
        dist = float(np.linalg.norm(goal - tip))
        ang = tipgoal.angle_error(spec, pose)
        step_ang = min(ang, self.turn_for(dist, ang))
        d_t, R_t = self.blend(pose, spec, step_ang)
        near = self.step_near(q, t)
        st = self.setup(q, t, near)
        iters = 0
        tries = (
            (v, scale, w, k)
            for v in self.velocity_tries(tip, goal, t, near)
            for scale in STEP_SCALES
            for w, k in VARIANTS
        )
        for n_try, (v, scale, w, k) in enumerate(tries):
            target = tip + v * self.ts * scale
            kt = tipgoal.kernel_targets(target, d_t, R_t, self.axis, L)
            q_new, it, _, found = self.ik_oriented(st, kt, w, k)
            iters += int(it)
            if not found:
                continue
            new = self.pose(q_new)
            if float(np.linalg.norm(new.position - tip)) > self.tip_step:
                continue  # the tip would outrun max_speed
            new_ang = tipgoal.angle_error(spec, new)
            off = (
                tipgoal.angle_between(new.direction, d_t)
                if R_t is None
                else tipgoal.rotation_angle(new.rotation, R_t)
            )
            resid = float(np.linalg.norm(new.position - target))
            want = float(np.linalg.norm(v)) * self.ts * scale + L * step_ang
            progress = dist - float(np.linalg.norm(goal - new.position)) + L * (ang - new_ang)
            if progress < 0.1 * want and resid + L * off > 0.5 * want:
                continue  # neither progress nor the step's targets
            ok, clear, sub = self.motion(q, q_new, t, near)
            if ok:
                status = StepStatus.MOVED if n_try < len(VARIANTS) else StepStatus.SHORTENED
                return q_new, status, iters, resid, clear, sub, new_ang
        # no oriented step: the position-only step (which may move the tip, hold or flee)
        out = self.step(q, goal, t)
        if out is None:
            return None
        q_new, status, it, resid, clear, sub = out
        return (
            q_new,
            status,
            iters + it,
            resid,
            clear,
            sub,
            tipgoal.angle_error(spec, self.pose(q_new)),
        )


def oriented_problem(run: _OrientedRun, spec: tipgoal.Goal) -> str | None:
    """Why the oriented goal ``spec`` cannot be reached at all, or None.

    Besides :func:`goal_problem`: no approach axis, the last joint's place beyond reach or the
    last link inside an obstacle. (Whether the joint limits allow the direction is left to the
    planner: an IK that stalls proves nothing; a goal they forbid ends ``blocked``.)
    """
    scene = run.scene
    if run.length <= 0.0:
        return "the last link has length 0: no approach axis"
    d = tipgoal.goal_direction(spec, run.axis)
    assert d is not None
    goal = np.asarray(spec.position)
    wrist = goal - run.length * d
    first = scene.robot.origins[0, :3, 3]
    if np.linalg.norm(wrist - first) > scene.robot.reach - run.length + scene.tolerance:
        return "the last joint's place is beyond reach"
    a = run.scene_arr  # the scene's own obstacles: a sensed cloud may move off the goal
    static = np.ones(len(a.radii), dtype=bool)
    static[a.moving] = False
    if static.any():
        c = a.centers[static]
        u = np.clip((c - wrist) @ d / run.length, 0.0, 1.0)
        closest = wrist + u[:, None] * (run.length * d)
        gap = np.linalg.norm(c - closest, axis=1) - a.radii[static]
        if gap.min() < a.cm.tip_radius + scene.margin - scene.tolerance:
            return "the last link would be inside an obstacle"
    return None


def _oriented_record(
    run: _OrientedRun,
    spec: tipgoal.Goal,
    status: GoalStatus,
    steps: int,
    q: np.ndarray,
    reason: str = "",
    method: GoalMethod = GoalMethod.LOCAL,
) -> GoalRecord:
    pose = run.pose(q)
    return GoalRecord(
        tuple(spec.position.tolist()),
        status,
        steps,
        float(np.linalg.norm(pose.position - spec.position)),
        None if spec.direction is None else tuple(spec.direction.tolist()),
        None if spec.orientation is None else tuple(spec.orientation.tolist()),
        spec.angle_tolerance,
        tipgoal.angle_error(spec, pose),
        method=method,
        reason=reason,
    )


def _tip_detour(
    run: _Run,
    gi: int,
    q: np.ndarray,
    goal: np.ndarray,
    t: float,
    rrt: fallback_.RRT,
    sensing: _Sensing | None,
    tip_paths: list[dict],
) -> fallback_.Detour | str:
    """The global fallback's tip path from ``q`` at ``t`` to the tip position ``goal`` (goal
    ``gi``), its summary appended to ``tip_paths``: a :class:`~vofabrik.fallback.Detour` to
    follow, or the reason it failed (``"fallback: ..."``)."""
    now = None  # with a sensor: the run's spheres, the sensed ones too
    if sensing is not None:
        now = (run.arr.centers + t * run.arr.velocities, run.arr.radii)
    path = fallback_.plan_tip_path(run.scene, q, goal, t=t, rrt=rrt, spheres=now)
    tip_paths.append({"goal": gi, "time": t, **path.summary()})
    if path.found:
        return fallback_.Detour(path, rrt.waypoint_tolerance)
    return f"fallback: {path.reason}"


def _plan_oriented(
    run: _OrientedRun,
    gi: int,
    spec: tipgoal.Goal,
    q: np.ndarray,
    t: float,
    ended: bool,
    out: tuple[list, list, list],
    on_step: Callable[[StepRecord], None] | None,
    sensing: _Sensing | None = None,
    rrt: fallback_.RRT | None = None,
    tip_paths: list[dict] | None = None,
    bridge: bool = False,
) -> tuple[np.ndarray, float, bool, GoalRecord]:
    """Plan to the oriented goal ``gi`` from ``q`` at ``t``; appends to ``out`` (positions,
    times, steps). Returns the new ``q``, ``t``, whether the run ended, and the goal's record.

    With ``rrt``: when the steps stall with the tip away from the goal's position, a global tip
    path to that position is planned (its summary appended to ``tip_paths``) and followed with
    position steps up to its last waypoint but one; from there (heading for the goal itself)
    the oriented steps take over again. At most ``rrt.tries`` paths per goal. ``bridge``: the
    bridge fallback was asked for (it serves position goals only; the reason says so).
    """
    scene = run.scene
    positions, times, steps = out
    tip_paths = [] if tip_paths is None else tip_paths
    if ended:
        return q, t, True, _oriented_record(run, spec, GoalStatus.SKIPPED, 0, q)
    status, n_steps, reason = None, 0, ""
    method, detour, detours = GoalMethod.LOCAL, None, 0
    problem = goal_problem(scene, spec.position, run) or oriented_problem(run, spec)
    if problem:
        status, reason = GoalStatus.UNREACHABLE, problem
    best = np.inf
    since = 0
    while status is None:
        pose = run.pose(q)
        dist = float(np.linalg.norm(pose.position - spec.position))
        ang = tipgoal.angle_error(spec, pose)
        if dist <= scene.tolerance and ang <= spec.angle_tolerance:
            status = GoalStatus.REACHED
            break
        if n_steps >= scene.max_steps:
            status = GoalStatus.OUT_OF_STEPS
            break
        target = None
        if detour is not None:
            target = detour.target(pose.position)
            if detour.index >= len(detour.path.waypoints) - 1:  # heading for the goal itself
                detour, target, best, since = None, None, np.inf, 0
        err = dist + run.length * ang if detour is None else detour.remaining(pose.position)
        if err < best - 1e-3:
            best, since = err, 0
        elif since >= STALL_STEPS:
            if rrt is not None and detours < rrt.tries and dist > scene.tolerance:
                detours += 1
                found = _tip_detour(run, gi, q, spec.position, t, rrt, sensing, tip_paths)
                if not isinstance(found, str):
                    detour, method, best, since = found, GoalMethod.FALLBACK, np.inf, 0
                    continue
                reason = found
            elif bridge:
                reason = "stalled (the bridge fallback is for position goals)"
            status = GoalStatus.BLOCKED
            reason = reason or ("stalled" if detour is None else "stalled on the tip path")
            break
        if sensing is not None:
            sensing.update(t)
        t0 = jit.clock()
        if target is None:
            res = run.step_oriented(q, spec, t)
        else:
            moved = run.step(q, target, t)
            res = None if moved is None else (*moved, tipgoal.angle_error(spec, run.pose(moved[0])))
        elapsed = jit.clock() - t0
        if res is None:
            status, reason = GoalStatus.BLOCKED, "the arm could not stay clear"
            ended = True
            break
        q_new, st, iters, resid, clear, sub, new_ang = res
        t = t + scene.time_step
        rec = StepRecord(
            t,
            gi,
            st,
            elapsed,
            iters,
            resid,
            clear,
            float(np.max(np.abs(q_new - q))),
            sub,
            float(new_ang),
        )
        q = q_new
        positions.append(q.copy())
        times.append(t)
        steps.append(rec)
        if sensing is not None:
            sensing.commit()
        n_steps += 1
        since += 1
        if on_step is not None:
            on_step(rec)
    return q, t, ended, _oriented_record(run, spec, status, n_steps, q, reason, method)


def _with_cloud(scene: Scene, base: _Arrays, cloud: PointCloud) -> _Arrays:
    """:func:`_with_sensed` with ``cloud``'s voxel spheres (:meth:`PointCloud.spheres`), the same
    arrays; for a scene without moving spheres, in one compiled call from the points
    (:func:`vofabrik.geometry.frame.with_frame`: the cover, the concatenations and the grid)."""
    pts = np.ascontiguousarray(cloud.points, dtype=np.float64)
    if _FIELDS == _SENSED_FIELDS and not len(base.moving) and len(pts) and cloud.voxel > 0:
        r = voxel_radius(cloud.radius, cloud.voxel)
        ok, all_c, all_r, geo, start, items, cell = frame_.with_frame(
            pts, float(cloud.voxel), r, base.centers, base.radii, base.static_centers,
            base.static, GRID_CELL,
        )  # fmt: skip
        if ok:
            grid_ = (geo, start, items, cell)
            return _all_static(base, all_c, all_r, grid_, max(base.static_r_max, r))
    return _with_sensed(scene, base, *cloud.spheres())


class _Sensing:
    """A sensor's frames fed into a run: before each step the frame in effect at the step's
    start replaces the previous frame's spheres in ``run.arr`` (the scene's own arrays are kept;
    only the sensed spheres and the grid over the static spheres are rebuilt, on a new frame)."""

    def __init__(self, run: _Run, sensor: Sensor) -> None:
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
            run.arr = _with_cloud(run.scene, run.scene_arr, self.sensor.frame(k).cloud)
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


def goal_problem(scene: Scene, goal: np.ndarray, run: _Run) -> str | None:
    """Why ``goal`` cannot be reached at all, or None."""
    first = scene.robot.origins[0, :3, 3]
    if np.linalg.norm(goal - first) > scene.robot.reach + scene.tolerance:
        return "beyond reach"
    a = run.scene_arr  # the scene's own obstacles: a sensed cloud may move off the goal
    static = np.ones(len(a.radii), dtype=bool)
    static[a.moving] = False
    gap = np.linalg.norm(a.centers[static] - goal, axis=1) - a.radii[static]
    if gap.size and gap.min() < a.cm.tip_radius + scene.margin - scene.tolerance:
        return "inside an obstacle"
    return None


def plan(
    scene: Scene,
    *,
    resolution: float = RESOLUTION,
    on_step: Callable[[StepRecord], None] | None = None,
    fallback: bool | str | fallback_.RRT | bridge_.BridgeSettings | None = None,
    sensor: Sensor | None = None,
    solver: str = "auto",
    diffik: DiffIKSettings | None = None,
    search: bool | SearchSettings = True,
) -> Trajectory:
    """Plan the tip through the scene's goals, in order, with VO-FABRIK.

    Args:
        scene: The scene (its start must be clear by the margin).
        resolution: Largest point motion between checked sub-steps [m].
        on_step: Called after every step (for progress bars).
        fallback: When the local planner stalls at a goal, plan a global tip path
            (:mod:`vofabrik.fallback`) and follow its waypoints with the same VO-FABRIK steps:
            ``True`` or ``"rrt"`` (default settings), an :class:`~vofabrik.fallback.RRT`, or
            ``False``; or ``"bridge"`` (or a :class:`~vofabrik.bridge.BridgeSettings`): plan the
            arm back out of the passage from one of its homes, connect to that through joint
            space and thread the passage the way it came out (:mod:`vofabrik.bridge`); ``None``
            (default): as the scene says (``scene.fallback``). Every step either adds passes
            the planner's own checks.
        sensor: Sensed obstacles (default the scene's ``sensor``): before each step the frame in
            effect at its start time is voxelised into spheres and planned against, as static
            (see :mod:`vofabrik.scene.sensed`); the frames used are recorded in
            ``meta["sensor"]``, so :func:`vofabrik.check` can verify each step against its frame.
        solver: How a step towards a position goal is made (:data:`SOLVERS`): ``"auto"``
            (differential IK, with VO-FABRIK where the chain is straight and the differential
            step falls short), ``"diffik"`` or ``"vo-fabrik"`` alone. Goals with a direction or
            orientation and the fallbacks' own steps use VO-FABRIK.
        diffik: Settings of the differential-IK step (default :class:`DiffIKSettings`).
        search: When the local steps stall at a goal in a static scene, search a tree of
            differential-IK steps over tip targets for a way on (:mod:`vofabrik.diffik.search`;
            ``True``: default :class:`SearchSettings`; ``False``: never). Not with
            ``solver="vo-fabrik"``. Its work is bounded by a number of steps.

    Returns:
        The trajectory; every configuration in it is inside the joint limits and clear by the
        margin, also along the motion between consecutive points. If interrupted by
        ``KeyboardInterrupt``, the part planned so far is returned with ``partial=True``.

    Raises:
        InvalidInputError: the start is in collision (closer than the margin), or ``resolution``
            is not a positive finite number.
    """
    if not (isinstance(resolution, (int, float)) and math.isfinite(resolution) and resolution > 0):
        raise InvalidInputError("resolution", resolution, "must be a positive finite number [m]")
    if solver not in SOLVERS:
        raise InvalidInputError("solver", solver, f"expected one of {', '.join(SOLVERS)}")
    if diffik is not None and not isinstance(diffik, DiffIKSettings):
        raise InvalidInputError("diffik", diffik, "expected a DiffIKSettings")
    if not isinstance(search, (bool, SearchSettings)):
        raise InvalidInputError("search", search, "expected True, False or a SearchSettings")
    search_cfg = SearchSettings() if search is True else (search or None)
    if solver == "vo-fabrik":
        search_cfg = None
    validate_start(scene)
    choice = scene.fallback if fallback is None else fallback
    bridge_cfg = bridge_.settings(choice)
    rrt = None if bridge_cfg is not None else fallback_.settings(choice)
    tip_paths: list[dict] = []
    bridges: list[dict] = []
    searches: list[dict] = []
    search_left = search_cfg.plan_steps if search_cfg is not None else 0
    run = _OrientedRun(scene, resolution) if scene.orientations else _Run(scene, resolution)
    sensor = sensor if sensor is not None else scene.sensor
    stepper = _Stepper(run, solver, diffik, sensor)
    sensing = _Sensing(run, sensor) if sensor is not None else None
    if sensing is not None:
        sensing.update(0.0)
        sensing.validate_start()
    q = np.array(scene.start)
    tip0 = run.tip(q)
    t = 0.0
    positions = [q.copy()]
    times = [0.0]
    steps: list[StepRecord] = []
    goals: list[GoalRecord] = []
    ended = False
    partial = False

    def _push(q_new: np.ndarray, rec: StepRecord) -> np.ndarray:
        """Append a step to the trajectory; the new configuration."""
        positions.append(q_new.copy())
        times.append(rec.time)
        steps.append(rec)
        if on_step is not None:
            on_step(rec)
        return q_new

    try:
        for gi, goal in enumerate(scene.goals):
            spec = scene.goal(gi)
            if spec is not None and isinstance(run, _OrientedRun):
                q, t, ended, g_rec = _plan_oriented(
                    run,
                    gi,
                    spec,
                    q,
                    t,
                    ended,
                    (positions, times, steps),
                    on_step,
                    sensing,
                    rrt,
                    tip_paths,
                    bridge_cfg is not None,
                )
                goals.append(g_rec)
                continue
            if ended:
                goals.append(
                    GoalRecord(
                        tuple(goal.tolist()),
                        GoalStatus.SKIPPED,
                        0,
                        float(np.linalg.norm(run.tip(q) - goal)),
                    )
                )
                continue
            status, n_steps = None, 0
            method, reason, detour, detours = GoalMethod.LOCAL, "", None, 0
            problem = goal_problem(scene, goal, run)
            if problem:
                status, reason = GoalStatus.UNREACHABLE, problem
            best = np.inf
            since = 0
            bridged = False
            searched = False
            while status is None:
                dist = float(np.linalg.norm(run.tip(q) - goal))
                target = goal if detour is None else detour.target(run.tip(q))
                left = dist if detour is None else detour.remaining(run.tip(q))
                if dist <= scene.tolerance:
                    status = GoalStatus.REACHED
                    break
                if n_steps >= scene.max_steps:
                    status = GoalStatus.OUT_OF_STEPS
                    break
                if left < best - 1e-3:
                    best, since = left, 0
                elif (
                    since >= SEARCH_AFTER
                    and not searched
                    and detour is None
                    and search_cfg is not None
                    and search_left > 0
                    and stepper.diff is not None
                    and len(run.scene_arr.moving) == 0
                    and sensing is None
                ):
                    searched = True
                    t0 = jit.clock()
                    step_len = scene.max_speed * scene.time_step
                    searcher = Search(
                        stepper.diff, run.tip, step_len, scene.tolerance, search_cfg, search_left
                    )
                    sres = searcher.run(q, goal, t)
                    search_left -= sres.solved
                    elapsed = jit.clock() - t0
                    searches.append(
                        {"goal": gi, "time": t, "found": sres.found, "steps_solved": sres.solved,
                         "nodes": sres.nodes, "path": len(sres.path), "compute_time": elapsed}
                    )  # fmt: skip
                    for k, sstep in enumerate(sres.path):
                        t = t + scene.time_step
                        dq = float(np.max(np.abs(sstep.q - q)))
                        rec = StepRecord(
                            t, gi, StepStatus.SEARCHED, elapsed if k == 0 else 0.0,
                            sstep.iterations, sstep.residual, sstep.clearance, dq,
                            sstep.substeps, solver="diffik",
                        )  # fmt: skip
                        q = _push(sstep.q, rec)
                        n_steps += 1
                    if sres.found:
                        method, best, since = GoalMethod.SEARCH, np.inf, 0
                    continue
                elif since >= STALL_STEPS:
                    if rrt is not None and detours < rrt.tries:  # a global tip path from here
                        detours += 1
                        found = _tip_detour(run, gi, q, goal, t, rrt, sensing, tip_paths)
                        if not isinstance(found, str):
                            detour, method, best, since = found, GoalMethod.FALLBACK, np.inf, 0
                            continue
                        reason = found
                    if bridge_cfg is not None and sensing is not None:
                        reason = "bridge: it needs a static scene, and a sensor is attached"
                    elif bridge_cfg is not None and not bridged:  # back out, then thread in
                        bridged = True
                        retreat = [*scene.goals[:gi][::-1], tip0]
                        t0 = jit.clock()
                        res = bridge_.plan_bridge(run, q, goal, t, retreat, bridge_cfg)
                        elapsed = jit.clock() - t0
                        bridges.append({"goal": gi, "time": t, **res.summary(elapsed)})
                        if res.status is bridge_.BridgeStatus.FOUND:
                            for k, q_new in enumerate(res.path):
                                t = t + scene.time_step
                                dq = float(np.max(np.abs(q_new - q)))
                                cpu = elapsed if k == 0 else 0.0
                                clear, sub = float(res.clearances[k]), int(res.checked[k])
                                rec = StepRecord(
                                    t, gi, StepStatus.BRIDGED, cpu, 0, 0.0, clear, dq, sub
                                )
                                q = _push(q_new, rec)
                                n_steps += 1
                            method, best, since = GoalMethod.BRIDGE, np.inf, 0
                            continue
                        reason = f"bridge: {res.reason}"
                    status = GoalStatus.BLOCKED
                    reason = reason or ("stalled" if detour is None else "stalled on the tip path")
                    break
                if sensing is not None:
                    sensing.update(t)
                t0 = jit.clock()
                out = stepper.step(q, target, t)
                elapsed = jit.clock() - t0
                if out is None:
                    status = GoalStatus.BLOCKED
                    reason = "the arm could not stay clear"
                    ended = True
                    break
                q_new, st, iters, resid, clear, sub, used = out
                t = t + scene.time_step
                dq = float(np.max(np.abs(q_new - q)))
                rec = StepRecord(t, gi, st, elapsed, iters, resid, clear, dq, sub, solver=used)
                q = _push(q_new, rec)
                if sensing is not None:
                    sensing.commit()
                n_steps += 1
                since += 1
            goals.append(
                GoalRecord(
                    tuple(goal.tolist()),
                    status,
                    n_steps,
                    float(np.linalg.norm(run.tip(q) - goal)),
                    method=method,
                    reason=reason,
                )
            )
    except KeyboardInterrupt:
        partial = True
    meta = {
        "scene": scene.name,
        "robot": scene.robot_ref or scene.robot.name,
        "time_step": scene.time_step,
        "margin": scene.margin,
        "tolerance": scene.tolerance,
        "max_speed": scene.max_speed,
        "resolution": resolution,
        "solver": solver,
    }
    if rrt is not None:
        meta["fallback"] = {"method": "rrt", "seed": rrt.seed, "tip_paths": tip_paths}
    if sensing is not None:
        meta["sensor"] = sensing.record(len(steps))
    if bridge_cfg is not None:
        meta["fallback"] = {"method": "bridge", "seed": bridge_cfg.seed, "bridges": bridges}
    if searches:
        meta["search"] = searches
    return Trajectory(
        scene.robot.joint_names,
        np.array(positions),
        np.array(times),
        tuple(goals),
        tuple(steps),
        partial,
        meta,
    )
