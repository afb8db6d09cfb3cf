"""The independent check of a trajectory, with FCL (through ``coal``) and Pinocchio.

Nothing here is shared with the solver: link poses come from Pinocchio's forward kinematics of
the robot's URDF, link shapes are the URDF's own collision shapes (cylinders stay cylinders and
meshes stay the meshes, loaded by Pinocchio from the files the robot's were resolved to, not our
capsules), obstacles keep their own shapes (boxes stay boxes; a point cloud is its points), and
every distance is FCL's. The link pairs checked against each other are those on frames two or
more apart, less the robot's allowed collisions (its SRDF's, or the sampled ones), by name. The
motion between two points is sampled at sub-steps spaced so that no point of the arm moves more
than ``resolution`` between samples, by a bound computed here.

Install with ``pip install "vofabrik[check]"``.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vofabrik.errors import InvalidInputError, VofabrikError
from vofabrik.scene.obstacles import Box, Capsule, Mesh, Obstacle, PointCloud, Sphere
from vofabrik.scene.scene import Scene
from vofabrik.scene.sensed import Sensor
from vofabrik.trajectory import GoalStatus, Trajectory

#: Default most configurations :func:`check` samples in one trajectory.
MAX_SAMPLES = 1_000_000
#: :func:`check` reports its progress after this many configurations.
PROGRESS_EVERY = 256


class ViolationKind(enum.Enum):
    LIMIT = "limit"
    VELOCITY = "velocity"
    COLLISION = "collision"
    SELF_COLLISION = "self_collision"
    TIMING = "timing"
    START = "start"
    GOAL = "goal"
    SENSOR = "sensor"


@dataclass(frozen=True)
class Violation:
    """One failed check: what, where (point index; a fraction for sub-steps) and the detail."""

    kind: ViolationKind
    at: float
    detail: str


@dataclass(frozen=True)
class CheckReport:
    """Result of :func:`check`.

    Attributes:
        ok: True when every check holds (no violation, every goal reached).
        points: Trajectory points checked.
        samples: Configurations checked, sub-steps included.
        distance_queries: FCL distance calls made.
        min_obstacle_clearance: Smallest FCL distance from the arm to an obstacle [m] (``inf``
            when none came within the broad-phase reach).
        min_self_clearance: Smallest FCL distance between non-adjacent links that are not an
            allowed pair [m].
        margin: The scene's margin [m]; a clearance below it is a violation.
        goals_reached: Per goal, whether the tip came within the tolerance (measured here).
        violations: The failed checks (the first 50 of each kind).
        angle_errors: Per goal with a direction or orientation, the tip's angle error [rad] at
            the point that reached it (else the smallest along the trajectory), from Pinocchio's
            frames (the last link's direction, the tip frame's rotation); None for the others.
            Empty when no goal has one.
    """

    ok: bool
    points: int
    samples: int
    distance_queries: int
    min_obstacle_clearance: float
    min_self_clearance: float
    margin: float
    goals_reached: tuple[bool, ...]
    violations: tuple[Violation, ...] = field(default=())
    angle_errors: tuple[float | None, ...] = field(default=())

    def summary(self) -> str:
        verdict = "PASS" if self.ok else "FAIL"
        lines = [
            f"{verdict}: {self.points} points, {self.samples} configurations checked "
            f"({self.distance_queries} FCL distance queries)",
            f"  min clearance to obstacles {self.min_obstacle_clearance:.4f} m, to itself "
            f"{self.min_self_clearance:.4f} m (margin {self.margin} m)",
            f"  goals reached: {sum(self.goals_reached)}/{len(self.goals_reached)}",
        ]
        if self.angle_errors:
            errs = ", ".join("-" if e is None else f"{e:.4f}" for e in self.angle_errors)
            lines.append(f"  goal angle errors [rad]: {errs}")
        lines += [f"  {v.kind.value} at point {v.at:g}: {v.detail}" for v in self.violations[:20]]
        return "\n".join(lines)


def _import():
    try:
        import coal
        import pinocchio as pin
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise VofabrikError(
            f"the independent check needs coal and pinocchio ({exc}); "
            'install them with pip install "vofabrik[check]"'
        ) from None
    return coal, pin


class _Obstacles:
    """Obstacles as FCL shapes, with bounding spheres for a broad phase."""

    def __init__(self, coal, obstacles: tuple[Obstacle, ...], label: str = "obstacles"):
        self.coal = coal
        self.label = label
        self.shapes: list = []  # (geometry, transform at t=0, velocity, owner)
        self.centres: list[np.ndarray] = []
        self.radii: list[float] = []
        for i, ob in enumerate(obstacles):
            for geom, R, p, bound in self._shapes(ob):
                self.shapes.append((geom, R, p, np.asarray(ob.velocity, float), i))
                self.centres.append(p)
                self.radii.append(bound)
        self.c = np.array(self.centres).reshape(-1, 3)
        self.r = np.array(self.radii)
        self.v = np.array([s[3] for s in self.shapes]).reshape(-1, 3)
        #: each static shape's FCL placement, made once (None for a moving shape)
        self.fixed = [
            None if np.any(s[3] != 0.0) else coal.Transform3s(s[1], s[2]) for s in self.shapes
        ]

    def _shapes(self, ob: Obstacle):
        coal = self.coal
        eye = np.eye(3)
        if isinstance(ob, Sphere):
            yield coal.Sphere(float(ob.radius)), eye, np.array(ob.center), float(ob.radius)
        elif isinstance(ob, Box):
            sx, sy, sz = (float(v) for v in ob.size)
            yield (
                coal.Box(sx, sy, sz),
                ob.rotation,
                np.array(ob.center),
                0.5 * float(np.linalg.norm(ob.size)),
            )
        elif isinstance(ob, Capsule):
            d = ob.b - ob.a
            length = float(np.linalg.norm(d))
            yield (
                coal.Capsule(float(ob.radius), length),
                _z_to(d),
                (ob.a + ob.b) / 2.0,
                length / 2.0 + float(ob.radius),
            )
        elif isinstance(ob, PointCloud):
            for p in ob.points:
                yield coal.Sphere(max(float(ob.radius), 1e-9)), eye, np.array(p), float(ob.radius)
        elif isinstance(ob, Mesh):
            m = coal.BVHModelOBBRSS()
            m.beginModel(len(ob.faces), len(ob.vertices))
            for v in ob.vertices:
                m.addVertex(np.asarray(v, dtype=np.float64))
            for f in ob.faces:
                m.addTriangle(*(np.asarray(ob.vertices[k], dtype=np.float64) for k in f))
            m.endModel()
            lo, hi = ob.vertices.min(axis=0), ob.vertices.max(axis=0)
            yield m, eye, np.zeros(3), float(np.linalg.norm(np.maximum(abs(lo), abs(hi))))
        else:  # pragma: no cover
            raise VofabrikError(f"the check does not know obstacle type {type(ob).__name__}")


def _sensor_frames(sensor: Sensor | None, trajectory: Trajectory, add) -> list[int] | None:
    """The frame in effect at each step's start (from the frames' times), checked against the
    trajectory's record; None when there is no sensor."""
    rec = trajectory.meta.get("sensor")
    if sensor is None:
        if rec is not None:
            raise VofabrikError(
                "the trajectory was planned with sensed frames (meta.sensor): pass the same "
                "sensor (check(..., sensor=...)) or a scene that has it"
            )
        return None
    T = trajectory.times
    frames = [sensor.index_at(float(t)) for t in T[:-1]]
    if not isinstance(rec, dict):
        add(ViolationKind.SENSOR, 0, "the trajectory has no record of the sensed frames")
        return frames
    recorded = rec.get("step_frames")
    if not isinstance(recorded, list) or len(recorded) != len(frames):
        add(ViolationKind.SENSOR, 0, f"step_frames: expected {len(frames)} frame indices")
    else:
        for k, (want, got) in enumerate(zip(frames, recorded)):
            if want != got:
                add(
                    ViolationKind.SENSOR,
                    k,
                    f"the step from t={T[k]:g} s used frame {got!r}; frame {want} was in effect",
                )
    digests = {}
    for item in rec.get("frames", []) if isinstance(rec.get("frames"), list) else []:
        if isinstance(item, dict) and "index" in item:
            digests[item["index"]] = item.get("sha256")
    for k in sorted(set(frames)):
        got = digests.get(k)
        if got != sensor.frame(k).digest:
            add(
                ViolationKind.SENSOR,
                frames.index(k),
                f"frame {k}: "
                + ("not recorded" if got is None else "its points differ from those planned with"),
            )
    return frames


def _z_to(d: np.ndarray) -> np.ndarray:
    """A rotation taking +z to the direction of ``d``."""
    n = float(np.linalg.norm(d))
    if n < 1e-15:
        return np.eye(3)
    u = d / n
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, u)
    s, c = float(np.linalg.norm(v)), float(z @ u)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = v / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def _with_mesh_files(urdf: str, files: dict[str, str], links: set[str]) -> str:
    """The URDF text for Pinocchio: each collision mesh's file name replaced by the file it
    resolved to when the robot was loaded (so Pinocchio reads the same files, whatever their
    URI), and the collision shapes of links off the chain (never checked) dropped."""
    if not files:
        return urdf
    from lxml import etree

    root = etree.fromstring(urdf.encode("utf-8"))
    for link in root.iterfind("link"):
        for col in link.findall("collision"):
            if link.get("name") not in links:
                link.remove(col)
                continue
            for mesh in col.iterfind("geometry/mesh"):
                name = mesh.get("filename")
                if name in files:
                    mesh.set("filename", files[name])
    return etree.tostring(root, encoding="unicode")


class _Arm:
    """The robot in Pinocchio, with its URDF collision geometry."""

    def __init__(self, coal, pin, scene: Scene):
        robot = scene.robot
        if not robot.urdf:
            raise VofabrikError("the robot carries no URDF text; build it with Robot.from_urdf")
        self.pin = pin
        self.coal = coal
        text = _with_mesh_files(robot.urdf, dict(robot.mesh_paths), set(robot.link_frames))
        try:
            self.model = pin.buildModelFromXML(text)
            self.geom = pin.buildGeomFromUrdfString(self.model, text, pin.GeometryType.COLLISION)
        except (ValueError, RuntimeError) as exc:  # urdfdom is stricter than our reader
            msg = " ".join(str(exc).split())
            raise VofabrikError(
                f"the independent check cannot read the robot's URDF with Pinocchio: {msg}"
            ) from None
        self.data = self.model.createData()
        self.gdata = pin.GeometryData(self.geom)
        self.idx = []
        for name in robot.joint_names:
            jm = self.model.joints[self.model.getJointId(name)]
            self.idx.append((jm.idx_q, jm.nq))
        base = self.model.frames[self.model.getFrameId(robot.base_link)]
        self.base_inv = None
        self.frame_of: list[int] = []
        self.link_of: list[str] = []
        self.objects: list[int] = []
        for k, go in enumerate(self.geom.geometryObjects):
            link = self.model.frames[go.parentFrame].name
            if link in robot.link_frames:
                self.objects.append(k)
                self.frame_of.append(robot.link_frames[link])
                self.link_of.append(link)
        self.base_frame_id = self.model.getFrameId(robot.base_link)
        del base
        self.joint_ids = [self.model.getJointId(n) for n in robot.joint_names]
        self.tip_frame_id = self.model.getFrameId(robot.tip_link)

    def set(self, q: np.ndarray) -> None:
        pin = self.pin
        qp = pin.neutral(self.model)
        for (iq, nq), angle in zip(self.idx, q):
            if nq == 2:
                qp[iq : iq + 2] = [np.cos(angle), np.sin(angle)]
            else:
                qp[iq] = angle
        pin.forwardKinematics(self.model, self.data, qp)
        pin.updateFramePlacements(self.model, self.data)
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata)
        self.base_inv = self.data.oMf[self.base_frame_id].inverse()

    def placements(self) -> list[tuple[np.ndarray, np.ndarray]]:
        out = []
        for k in self.objects:
            M = self.base_inv * self.gdata.oMg[k]
            out.append((np.array(M.rotation), np.array(M.translation)))
        return out

    def joint_points(self) -> np.ndarray:
        pts = [np.array((self.base_inv * self.data.oMi[j]).translation) for j in self.joint_ids]
        pts.append(np.array((self.base_inv * self.data.oMf[self.tip_frame_id]).translation))
        return np.array(pts)

    def tip_rotation(self) -> np.ndarray:
        """The tip frame's rotation in the base frame ``(3, 3)`` (after :meth:`set`)."""
        return np.array((self.base_inv * self.data.oMf[self.tip_frame_id]).rotation)

    def bounds(self) -> np.ndarray:
        """Bounding-sphere radius of each geometry object (about its placement origin)."""
        out = []
        for k in self.objects:
            g = self.geom.geometryObjects[k].geometry
            g.computeLocalAABB()
            lo, hi = np.array(g.aabb_local.min_), np.array(g.aabb_local.max_)
            out.append(float(np.linalg.norm(np.maximum(abs(lo), abs(hi)))))
        return np.array(out)


def check(
    scene: Scene,
    trajectory: Trajectory,
    *,
    resolution: float | None = None,
    reach: float = 0.1,
    max_samples: int = MAX_SAMPLES,
    sensor: Sensor | None = None,
    progress: Callable[[int, int | None], None] | None = None,
) -> CheckReport:
    """Check ``trajectory`` against ``scene`` independently of the solver.

    Checks: the first point is the scene's start at time 0; times increase by the scene's time
    step; every configuration is inside the joint limits exactly; each joint's change per step is
    within its velocity limit times the step; at every point and at sub-steps of the straight
    joint-space motion between points (moving obstacles at their position at that time), FCL's
    distance from each link to each obstacle and between non-adjacent links is at least the
    margin; the tip comes within the tolerance of each goal, in order.

    Args:
        scene: The scene the trajectory was planned in.
        trajectory: The trajectory.
        resolution: Largest motion of any point of the arm between sampled configurations [m];
            default a quarter of the margin (1 mm when the margin is 0).
        reach: Pairs whose bounding spheres are farther apart than ``margin + reach`` [m] are
            clear by more than the margin and skipped.
        max_samples: Refuse (``VofabrikError``) a trajectory that needs more configurations
            than this to check at ``resolution``, rather than run without bound.
        sensor: The sensed frames the trajectory was planned with (default the scene's
            ``sensor``). The check works out the frame in effect at each step's start time from
            the frames' own times, requires the trajectory's record (``meta["sensor"]``) to name
            the same frame with the same SHA-256 of its points, and checks the step's motion,
            both ends included, against the frame's raw points (FCL spheres of the cloud's
            ``radius`` about each point, not our voxel spheres) besides the scene's obstacles.
        progress: Called with the configurations checked so far and their total, every
            :data:`PROGRESS_EVERY` of them and at the end.
    """
    if resolution is not None and not (np.isfinite(resolution) and resolution > 0):
        raise InvalidInputError("resolution", resolution, "must be finite and > 0")
    if not (np.isfinite(reach) and reach >= 0):
        raise InvalidInputError("reach", reach, "must be finite and >= 0")
    coal, pin = _import()
    robot = scene.robot
    res = resolution if resolution is not None else (scene.margin / 4.0 or 0.001)
    if tuple(trajectory.joint_names) != tuple(robot.joint_names):
        raise VofabrikError(
            f"trajectory joints {list(trajectory.joint_names)} differ from the scene's robot "
            f"{list(robot.joint_names)}"
        )
    found = _Violations()
    _check_points(scene, trajectory, found.add)
    sensor = sensor if sensor is not None else scene.sensor
    step_frames = _sensor_frames(sensor, trajectory, found.add)
    sampler = _Sampler(coal, pin, scene, reach, found.add, progress)
    Q, T = trajectory.positions, trajectory.times
    sets = _FrameSets(coal, sampler.obs, sensor, step_frames, T)
    n_subs = _sub_steps(sampler, Q, T, res)
    total = len(Q) + sum(n - 1 for n in n_subs)
    if not total <= max_samples:
        raise VofabrikError(
            f"checking this trajectory at {res} m resolution needs {total:.3g} configurations, "
            f"more than max_samples={max_samples} (is some link geometry far from its joint?)"
        )
    sampler.total = int(total)
    arm = sampler.arm
    tips, dirs, rots = [], [], []
    for k in range(len(Q)):
        arm.set(Q[k])
        pts_k = arm.joint_points()
        tips.append(pts_k[-1])
        dirs.append(pts_k[-1] - pts_k[-2])
        rots.append(arm.tip_rotation())
        sampler.sample(Q[k], T[k], k, sets.at(k, within=False))
        if k == len(Q) - 1:
            break
        n_sub = int(n_subs[k])
        within = sets.at(k, within=True)
        for s in range(1, n_sub):
            u = s / n_sub
            sampler.sample(
                Q[k] + u * (Q[k + 1] - Q[k]), T[k] + u * (T[k + 1] - T[k]), k + u, within
            )
    if progress is not None:
        progress(sampler.samples, int(total))
    reached, angles = _goals(scene, trajectory, np.array(tips), dirs, rots, found.add)
    return CheckReport(
        ok=not found.items,
        points=len(Q),
        samples=int(sampler.samples),
        distance_queries=int(sampler.queries),
        min_obstacle_clearance=float(sampler.lowest_obs),
        min_self_clearance=float(sampler.lowest_self),
        margin=scene.margin,
        goals_reached=tuple(reached),
        violations=tuple(found.items),
        angle_errors=tuple(angles) if scene.orientations else (),
    )


#: How :func:`check` records a violation: ``add(kind, at, detail)``.
_Add = Callable[[ViolationKind, float, str], None]


class _Violations:
    """The violations found, the first 50 of each kind."""

    def __init__(self) -> None:
        self.items: list[Violation] = []

    def add(self, kind: ViolationKind, at: float, detail: str) -> None:
        if sum(v.kind is kind for v in self.items) < 50:
            self.items.append(Violation(kind, at, detail))


def _check_points(scene: Scene, trajectory: Trajectory, add: _Add) -> None:
    """The start, the timing, the joint limits and the joint speeds of the trajectory."""
    robot = scene.robot
    Q, T = trajectory.positions, trajectory.times
    if not np.array_equal(Q[0], scene.start) or T[0] != 0.0:
        add(ViolationKind.START, 0, "the first point is not the scene's start at time 0")
    dt = np.diff(T)
    if np.any(np.abs(dt - scene.time_step) > 1e-9):
        k = int(np.argmax(np.abs(dt - scene.time_step)))
        add(ViolationKind.TIMING, k + 1, f"time step {dt[k]} s, expected {scene.time_step} s")
    for k, q in enumerate(Q):
        bad = np.flatnonzero((q < robot.lower) | (q > robot.upper))
        for j in bad[:3]:
            add(
                ViolationKind.LIMIT,
                k,
                f"{robot.joint_names[j]} = {q[j]!r} outside "
                f"[{robot.lower[j]!r}, {robot.upper[j]!r}]",
            )
    for k in range(1, len(Q)):
        step = np.abs(Q[k] - Q[k - 1])
        allowed = robot.velocity * (T[k] - T[k - 1]) * (1 + 1e-9)
        for j in np.flatnonzero(step > allowed)[:3]:
            add(
                ViolationKind.VELOCITY,
                k,
                f"{robot.joint_names[j]} moved {step[j]:.6f} rad "
                f"in {T[k] - T[k - 1]} s, limit {robot.velocity[j]} rad/s",
            )


class _FrameSets:
    """The obstacle sets for each trajectory point: the scene's, and a sensor's frames."""

    def __init__(
        self,
        coal: Any,
        obs: _Obstacles,
        sensor: Sensor | None,
        step_frames: list[int] | None,
        times: np.ndarray,
    ) -> None:
        self.coal, self.obs, self.sensor, self.step_frames, self.times = (
            coal, obs, sensor, step_frames, times
        )  # fmt: skip
        self.frames: dict[int, _Obstacles] = {}

    def frame(self, k: int) -> _Obstacles:
        if k not in self.frames:
            assert self.sensor is not None
            cloud = self.sensor.frame(k).cloud
            self.frames[k] = _Obstacles(self.coal, (cloud,), f"sensor frame {k}")
        return self.frames[k]

    def at(self, point: int, within: bool) -> list[_Obstacles]:
        """The obstacles for trajectory point ``point`` (or the step from it, ``within``)."""
        step_frames = self.step_frames
        if step_frames is None:
            return [self.obs]
        ks = {step_frames[point]} if within else set()
        if not within:  # the end of the step before and the start of the step after
            ks |= {step_frames[i] for i in (point - 1, point) if 0 <= i < len(step_frames)}
        if not ks:  # a trajectory of its start only
            assert self.sensor is not None
            ks = {self.sensor.index_at(float(self.times[point]))}
        return [self.obs, *(self.frame(k) for k in sorted(ks))]


class _Sampler:
    """FCL distances of the arm at sampled configurations: to the obstacles and between links."""

    def __init__(
        self,
        coal: Any,
        pin: Any,
        scene: Scene,
        reach: float,
        add: _Add,
        progress: Callable[[int, int | None], None] | None,
    ) -> None:
        self.coal, self.scene, self.reach, self.add, self.progress = (
            coal,
            scene,
            reach,
            add,
            progress,
        )
        robot = scene.robot
        arm = _Arm(coal, pin, scene)
        self.arm = arm
        self.obs = _Obstacles(coal, scene.obstacles)
        self.bounds = arm.bounds()
        self.frames = np.array(arm.frame_of)
        allowed = {a.key for a in robot.allowed_collisions}
        frames = self.frames
        self.pairs = [
            (i, k)
            for i in range(len(frames))
            for k in range(i + 1, len(frames))
            if abs(int(frames[i]) - int(frames[k])) >= 2
            and frozenset((arm.link_of[i], arm.link_of[k])) not in allowed
        ]
        self.link_geom = [arm.geom.geometryObjects[k].geometry for k in arm.objects]
        self.link_name = [
            arm.model.frames[arm.geom.geometryObjects[k].parentFrame].name for k in arm.objects
        ]
        self.pair_i = np.array([i for i, _ in self.pairs], dtype=np.int64)
        self.pair_k = np.array([k for _, k in self.pairs], dtype=np.int64)
        self.req = coal.DistanceRequest()
        self.result = coal.DistanceResult()  # one result, cleared before each query
        self.queries, self.samples, self.total = 0, 0, 0
        self.lowest_obs, self.lowest_self = np.inf, np.inf

    def distance(self, g1: Any, tf1: Any, g2: Any, tf2: Any) -> float:
        self.result.clear()
        return float(self.coal.distance(g1, tf1, g2, tf2, self.req, self.result))

    def sample(self, q: np.ndarray, t: float, at: float, sets: list[_Obstacles]) -> None:
        """Check the arm at ``q`` and time ``t`` [s] (trajectory point ``at``) against ``sets``."""
        self.arm.set(q)
        place = self.arm.placements()
        self.samples += 1
        if self.progress is not None and self.samples % PROGRESS_EVERY == 0:
            self.progress(self.samples, int(self.total))
        tfs: list[Any] = [None] * len(place)  # the links' FCL placements, made when first asked
        for obs in sets:
            self.obstacle_distances(place, tfs, obs, t, at)
        self.self_distances(place, tfs, at)

    def link_tf(self, place: list, tfs: list, i: int) -> Any:
        if tfs[i] is None:
            tfs[i] = self.coal.Transform3s(*place[i])
        return tfs[i]

    def obstacle_distances(
        self, place: list, tfs: list, obs: _Obstacles, t: float, at: float
    ) -> None:
        if not len(obs.r):
            return
        margin = self.scene.margin
        centres = obs.c + t * obs.v
        ends = np.array([p for _, p in place]).reshape(-1, 3)
        # every link's bounding sphere against every obstacle's at once; FCL for the close pairs
        d = centres[None, :, :] - ends[:, None, :]
        gap = np.sqrt(np.add.reduce(d * d, axis=2)) - obs.r[None, :] - self.bounds[:, None]
        links, shapes = np.nonzero(gap < margin + self.reach)
        lowest = np.inf
        for gi, si in zip(links.tolist(), shapes.tolist()):
            shape, Ro, po, _, owner = obs.shapes[si]
            tf = obs.fixed[si]
            if tf is None:
                tf = self.coal.Transform3s(Ro, po + t * obs.v[si])
            dist = self.distance(self.link_geom[gi], self.link_tf(place, tfs, gi), shape, tf)
            lowest = min(lowest, dist)
            if dist < margin:
                self.add(
                    ViolationKind.COLLISION,
                    at,
                    f"{self.link_name[gi]} to {obs.label}[{owner}]: {dist:.5f} m < margin "
                    f"{margin} m",
                )
        self.queries += len(links)
        self.lowest_obs = min(self.lowest_obs, lowest)

    def self_distances(self, place: list, tfs: list, at: float) -> None:
        if not len(self.pairs):
            return
        margin, bounds = self.scene.margin, self.bounds
        ends = np.array([p for _, p in place]).reshape(-1, 3)
        # the pairs' bounding spheres at once; FCL for those that can come within the margin
        d = ends[self.pair_i] - ends[self.pair_k]
        gap = np.sqrt(np.add.reduce(d * d, axis=1)) - bounds[self.pair_i] - bounds[self.pair_k]
        close = np.flatnonzero(gap <= margin + self.reach).tolist()
        lowest = np.inf
        geom, arm = self.link_geom, self.arm
        for n in close:
            i, k = self.pairs[n]
            dist = self.distance(
                geom[i], self.link_tf(place, tfs, i), geom[k], self.link_tf(place, tfs, k)
            )
            lowest = min(lowest, dist)
            if dist < margin:
                self.add(
                    ViolationKind.SELF_COLLISION,
                    at,
                    f"links {arm.link_of[i]!r} and "
                    f"{arm.link_of[k]!r}: {dist:.5f} m < margin {margin} m",
                )
        self.queries += len(close)
        self.lowest_self = min(self.lowest_self, lowest)

    def lever(self, q: np.ndarray) -> np.ndarray:
        """Per joint, the farthest any point of the arm beyond it is from it at ``q`` [m]."""
        arm, frames, bounds = self.arm, self.frames, self.bounds
        n = self.scene.robot.n_joints
        arm.set(q)
        pts = arm.joint_points()
        place = arm.placements()
        ends = np.array([p for _, p in place]).reshape(-1, 3)
        out = np.zeros(n)
        for j in range(n):
            down = np.flatnonzero(frames >= j + 1)
            far = np.linalg.norm(pts[j + 1 :] - pts[j], axis=1).max(initial=0.0)
            if down.size:
                far = max(
                    far, float((np.linalg.norm(ends[down] - pts[j], axis=1) + bounds[down]).max())
                )
            out[j] = far
        return out


def _sub_steps(sampler: _Sampler, Q: np.ndarray, T: np.ndarray, res: float) -> list[float]:
    """Per step, the sub-steps that keep every point's motion within ``res`` [m]."""
    speed = float(np.linalg.norm(sampler.obs.v, axis=1).max(initial=0.0))
    levers = [sampler.lever(q) for q in Q]
    n_subs = []
    for k in range(len(Q) - 1):
        lev = np.maximum(levers[k], levers[k + 1])
        move = float(np.abs(Q[k + 1] - Q[k]) @ lev) + speed * (T[k + 1] - T[k])
        steps = move / res
        n_subs.append(max(1.0, math.ceil(steps)) if math.isfinite(steps) else math.inf)
    return n_subs


def _goals(
    scene: Scene, trajectory: Trajectory, tips_a: np.ndarray, dirs: list, rots: list, add: _Add
) -> tuple[list[bool], list[float | None]]:
    """Whether the tip reaches each goal in order (and the angle errors of oriented goals)."""
    last = len(trajectory.positions) - 1
    reached = []
    cursor = 0
    angles: list[float | None] = []
    for gi, goal in enumerate(scene.goals):
        d = np.linalg.norm(tips_a[cursor:] - goal, axis=1)
        ok = d <= scene.tolerance
        spec = scene.goal(gi)
        ang = None
        if spec is not None:
            ang = _angle_errors(spec, dirs[cursor:], rots[cursor:])
            ok &= ang <= spec.angle_tolerance
        hit = np.flatnonzero(ok)
        if ang is not None:
            angles.append(float(ang[hit[0]] if hit.size else ang.min()))
        else:
            angles.append(None)
        if hit.size:
            cursor += int(hit[0])
            reached.append(True)
        else:
            reached.append(False)
            what = "" if ang is None else f", angle error {ang.min():.4f} rad at best"
            add(
                ViolationKind.GOAL,
                last,
                f"goal {gi} {goal.tolist()} not reached (closest {d.min():.4f} m{what})",
            )
    claimed = [g.status is GoalStatus.REACHED for g in trajectory.goals]
    for gi, (c, r) in enumerate(zip(claimed, reached)):
        if c and not r:
            add(ViolationKind.GOAL, last, f"goal {gi} claimed reached but is not")
    return reached, angles


def _angle_errors(spec: Any, dirs: list, rots: list) -> np.ndarray:
    """Angle error [rad] of each point's tip (last-link direction ``dirs``, rotation ``rots``)
    to an oriented goal, computed here from its direction or quaternion (not the solver's)."""
    out = []
    if spec.direction is not None:
        want = np.asarray(spec.direction, dtype=np.float64)
        for v in dirs:
            out.append(math.atan2(float(np.linalg.norm(np.cross(v, want))), float(v @ want)))
    else:
        w, x, y, z = (float(c) for c in spec.orientation)
        Rg = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
        for R in rots:
            c = (float(np.trace(Rg.T @ R)) - 1.0) / 2.0
            out.append(math.acos(min(1.0, max(-1.0, c))))
    return np.array(out)
