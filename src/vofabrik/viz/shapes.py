"""What to draw, as plain arrays: the arm's links, the obstacles' surfaces, the tip path.

Shared by the matplotlib figures, the animation and the browser viewer; needs numpy only. All
lengths in metres, in the robot's base frame.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from vofabrik.geometry.cover import rpy_matrix
from vofabrik.goal import quaternion_from_matrix
from vofabrik.robot.model import Robot
from vofabrik.scene.obstacles import Box, Capsule, Mesh, Obstacle, PointCloud, Sphere
from vofabrik.scene.scene import Scene
from vofabrik.trajectory import GoalStatus, Trajectory

#: Colours (RGB, 0-255) shared by every view.
ARM_RGB = (235, 120, 20)
JOINT_RGB = (90, 50, 10)
OBSTACLE_RGB = (120, 140, 170)
TIP_PATH_RGB = (30, 110, 220)
GOAL_RGB = {
    None: (40, 90, 230),
    GoalStatus.REACHED: (30, 170, 60),
    GoalStatus.BLOCKED: (220, 40, 40),
    GoalStatus.UNREACHABLE: (130, 130, 130),
    GoalStatus.OUT_OF_STEPS: (240, 160, 0),
    GoalStatus.SKIPPED: (190, 190, 190),
}


def rgb01(rgb: tuple[int, int, int]) -> tuple[float, float, float]:
    """An RGB triple 0-255 as 0-1 floats (matplotlib's convention)."""
    return (rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0)


@dataclass(frozen=True, eq=False)
class ArmPose:
    """The arm in one configuration.

    Attributes:
        points: Joint origins, then the tip [m], ``(n + 1, 3)``.
        a: First end of each link capsule [m], ``(m, 3)``.
        b: Second end of each link capsule [m], ``(m, 3)``.
        radius: Capsule radii [m], ``(m,)``.
    """

    points: np.ndarray
    a: np.ndarray
    b: np.ndarray
    radius: np.ndarray

    @property
    def n_links(self) -> int:
        """Number of link capsules ``m``."""
        return int(self.radius.shape[0])


def arm_pose(robot: Robot, q: np.ndarray) -> ArmPose:
    """The arm's joint points and link capsules for configuration ``q`` ``(n,)`` [rad]."""
    q = np.asarray(q, dtype=np.float64)
    a, b, r = robot.capsules_world(q)
    return ArmPose(robot.forward_kinematics(q), a, b, r)


@dataclass(frozen=True, eq=False)
class ObstacleShape:
    """The drawable surface of one obstacle.

    Attributes:
        index: Index of the obstacle in its scene.
        kind: The obstacle's kind (``sphere``, ``box``, ``capsule``, ``points``, ``mesh``).
        vertices: Surface vertices at time 0 [m], ``(v, 3)``; for ``points``, the points.
        faces: Triangles, indices into ``vertices``, ``(f, 3)``; empty for ``points``.
        edges: Outline segments worth drawing (a box's 12 edges), ``(e, 2)``; often empty.
        velocity: Constant velocity [m/s], ``(3,)``.
        point_radius: Radius of each point of a ``points`` obstacle [m]; 0 otherwise.
    """

    index: int
    kind: str
    vertices: np.ndarray
    faces: np.ndarray
    edges: np.ndarray
    velocity: np.ndarray
    point_radius: float = 0.0

    def at(self, t: float) -> np.ndarray:
        """Vertices at time ``t`` [s], ``(v, 3)``."""
        return self.vertices + t * self.velocity

    @property
    def moving(self) -> bool:
        return bool(np.any(self.velocity != 0.0))


def lathe(profile: np.ndarray, segments: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A surface of revolution about +z.

    Args:
        profile: ``(k, 2)`` pairs ``(z, r)`` [m] from bottom to top; an end with ``r = 0`` is a
            pole (a single vertex).
        segments: Vertices round each ring.

    Returns:
        Vertices ``(v, 3)`` and triangles ``(f, 3)``.
    """
    ang = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    cos, sin = np.cos(ang), np.sin(ang)
    verts: list[np.ndarray] = []
    rings: list[list[int]] = []
    for z, r in profile:
        start = sum(len(v) for v in verts)
        if r <= 0.0:
            verts.append(np.array([[0.0, 0.0, z]]))
            rings.append([start] * segments)
        else:
            verts.append(np.column_stack([r * cos, r * sin, np.full(segments, z)]))
            rings.append(list(range(start, start + segments)))
    faces: list[tuple[int, int, int]] = []
    for lo, hi in itertools.pairwise(rings):
        for s in range(segments):
            t = (s + 1) % segments
            if lo[s] != lo[t]:
                faces.append((lo[s], lo[t], hi[t]))
            if hi[s] != hi[t]:
                faces.append((lo[s], hi[t], hi[s]))
    return np.concatenate(verts), np.array(faces, dtype=np.int64).reshape(-1, 3)


def capsule_mesh(
    length: float, radius: float, segments: int = 16, rings: int = 4
) -> tuple[np.ndarray, np.ndarray]:
    """A capsule along +z from ``z = 0`` to ``z = length`` [m] with ``radius`` [m].

    ``length = 0`` gives a sphere about the origin. Returns vertices ``(v, 3)``, faces ``(f, 3)``.
    """
    lower = [
        (-radius * math.cos(t), radius * math.sin(t))
        for t in np.linspace(0, math.pi / 2, rings + 1)
    ]
    upper = [
        (length + radius * math.sin(t), radius * math.cos(t))
        for t in np.linspace(0, math.pi / 2, rings + 1)
    ]
    if length <= 0.0:
        upper = upper[1:]
    return lathe(np.array(lower + upper), segments)


def sphere_mesh(
    center: np.ndarray, radius: float, segments: int = 16, rings: int = 4
) -> tuple[np.ndarray, np.ndarray]:
    """A sphere about ``center`` ``(3,)`` [m]; vertices ``(v, 3)`` and faces ``(f, 3)``."""
    v, f = capsule_mesh(0.0, radius, segments, rings)
    return v + np.asarray(center, dtype=np.float64), f


def rotation_z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation ``(3, 3)`` taking +z onto the unit vector along ``direction`` ``(3,)``."""
    d = np.asarray(direction, dtype=np.float64)
    n = float(np.linalg.norm(d))
    if n < 1e-15:
        return np.eye(3)
    z = d / n
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def quaternion_wxyz(rot: np.ndarray) -> np.ndarray:
    """The unit quaternion ``(w, x, y, z)`` ``(4,)``, w >= 0, of a rotation matrix ``(3, 3)``."""
    return quaternion_from_matrix(rot)


_BOX_CORNERS = np.array([[i, j, k] for i in (-0.5, 0.5) for j in (-0.5, 0.5) for k in (-0.5, 0.5)])
_BOX_FACES = np.array(
    [
        [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # -x, +x
        [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # -y, +y
        [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # -z, +z
    ],
    dtype=np.int64,
)  # fmt: skip
_BOX_EDGES = np.array(
    [[a, b] for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1],
    dtype=np.int64,
)


def box_mesh(
    center: np.ndarray, size: np.ndarray, rot: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A box: centre ``(3,)`` [m], sides ``(3,)`` [m], rotation ``(3, 3)``.

    Returns vertices ``(8, 3)``, triangles ``(12, 3)`` and edges ``(12, 2)``.
    """
    r = np.eye(3) if rot is None else np.asarray(rot, dtype=np.float64)
    v = (_BOX_CORNERS * np.asarray(size, dtype=np.float64)) @ r.T + np.asarray(center, float)
    return v, _BOX_FACES.copy(), _BOX_EDGES.copy()


def obstacle_shape(ob: Obstacle, index: int = 0) -> ObstacleShape:
    """The drawable surface of an obstacle (the shape itself, not its sphere cover)."""
    none = np.zeros((0, 2), dtype=np.int64)
    if isinstance(ob, Sphere):
        v, f = sphere_mesh(ob.center, float(ob.radius))
        return ObstacleShape(index, ob.kind, v, f, none, ob.velocity)
    if isinstance(ob, Box):
        v, f, e = box_mesh(ob.center, ob.size, rpy_matrix(ob.rpy))
        return ObstacleShape(index, ob.kind, v, f, e, ob.velocity)
    if isinstance(ob, Capsule):
        axis = np.asarray(ob.b) - np.asarray(ob.a)
        v, f = capsule_mesh(float(np.linalg.norm(axis)), float(ob.radius))
        v = v @ rotation_z_to(axis).T + np.asarray(ob.a)
        return ObstacleShape(index, ob.kind, v, f, none, ob.velocity)
    if isinstance(ob, PointCloud):
        pts = np.array(ob.points, dtype=np.float64)
        return ObstacleShape(
            index,
            ob.kind,
            pts,
            np.zeros((0, 3), dtype=np.int64),
            none,
            ob.velocity,
            float(ob.radius),
        )
    if isinstance(ob, Mesh):
        return ObstacleShape(
            index, ob.kind, np.array(ob.vertices), np.array(ob.faces), none, ob.velocity
        )
    # an obstacle kind this module does not know: draw its covering spheres
    centres, radii = ob.spheres()
    parts = [sphere_mesh(c, float(r), 8, 2) for c, r in zip(centres, radii)]
    offsets = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
    v = np.concatenate([p[0] for p in parts]) if parts else np.zeros((0, 3))
    f = (
        np.concatenate([p[1] + o for p, o in zip(parts, offsets)])
        if parts
        else np.zeros((0, 3), dtype=np.int64)
    )
    return ObstacleShape(index, ob.kind or "spheres", v, f, none, ob.velocity)


def scene_shapes(scene: Scene) -> tuple[ObstacleShape, ...]:
    """One :class:`ObstacleShape` per obstacle of ``scene``, in order."""
    return tuple(obstacle_shape(ob, i) for i, ob in enumerate(scene.obstacles))


def tip_path(robot: Robot, positions: np.ndarray) -> np.ndarray:
    """Tip positions [m] ``(k, 3)`` of configurations ``(k, n)`` [rad].

    One configuration at a time, with the kernel the planner has compiled already: the batch
    form's parallel kernel takes far longer to compile than such a path takes to compute."""
    pos = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1, robot.n_joints)
    return np.array([robot.tip(q) for q in pos]).reshape(-1, 3)


def goal_statuses(scene: Scene, trajectory: Trajectory | None) -> list[GoalStatus | None]:
    """The status of each goal of ``scene`` in ``trajectory`` (``None`` when not planned)."""
    out: list[GoalStatus | None] = [None] * len(scene.goals)
    if trajectory is not None:
        for i, g in enumerate(trajectory.goals[: len(out)]):
            out[i] = g.status
    return out


def scene_bounds(
    scene: Scene, trajectory: Trajectory | None = None, pad: float = 0.05
) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned box ``(lo, hi)``, each ``(3,)`` [m], holding the arm, obstacles and goals."""
    pts = [scene.goals.reshape(-1, 3)]
    qs = scene.start[None, :] if trajectory is None else trajectory.positions
    for q in qs[:: max(1, len(qs) // 50)]:
        pts.append(arm_pose(scene.robot, q).points)
    pts.append(arm_pose(scene.robot, qs[-1]).points)
    t_end = float(trajectory.times[-1]) if trajectory is not None else 0.0
    for s in scene_shapes(scene):
        pts += [s.at(0.0), s.at(t_end)]
    allp = np.concatenate([p for p in pts if len(p)])
    return allp.min(axis=0) - pad, allp.max(axis=0) + pad


def obstacle_clearance(scene: Scene, trajectory: Trajectory) -> np.ndarray:
    """Per row, the smallest distance [m] between the arm's link capsules and the obstacles'
    covering spheres (where moving ones are at the row's time), ``(k,)``; ``inf`` without
    obstacles.

    Unlike the planner's step clearance, this leaves out the arm's distance to its own links. The
    spheres cover the shapes, so this is a lower bound of the distance to the shapes themselves.
    """
    s = scene.spheres
    k = len(trajectory.positions)
    out = np.full(k, np.inf)
    if len(s.radii) == 0:
        return out
    for row in range(k):
        a, b, rad = scene.robot.capsules_world(trajectory.positions[row])
        c = s.at(float(trajectory.times[row]))
        ab = b - a  # (m, 3)
        w = c[None, :, :] - a[:, None, :]  # (m, s, 3)
        den = np.maximum(np.einsum("mi,mi->m", ab, ab), 1e-30)
        t = np.clip(np.einsum("msi,mi->ms", w, ab) / den[:, None], 0.0, 1.0)
        gap = np.linalg.norm(w - t[:, :, None] * ab[:, None, :], axis=2)
        out[row] = float(np.min(gap - rad[:, None] - s.radii[None, :]))
    return out
