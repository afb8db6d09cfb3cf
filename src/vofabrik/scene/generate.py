"""Cavity-inspection scenes from a seed: a snake arm, a wall with an opening, a closed cavity.

Two kinds of scene, both in the base frame (the arm's base at the origin, straight along +x):

* ``coil``: the arm starts as a compact coil in front of the wall, its tip foremost and pointing
  at the opening; goals in front of the opening, through it, then three points in the cavity.
* ``straight``: the arm starts straight (``q = 0``), threaded through an on-axis opening; three
  off-axis goals in the cavity.

The front wall is a grid of spheres (:attr:`Layout.sphere_radius`) in the plane ``x = wall_x``
with a square opening; the cavity behind it is closed by side, top, bottom and back walls of the
same spheres, their inner surfaces at ``|y|, |z| = half`` and ``x = back_x``. A few extra spheres
stand inside the cavity, off the tip's straight path. Every draw comes from one
``numpy.random.Generator`` seeded by ``(seed, kind)``: the same arguments give the same scene.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vofabrik.errors import InvalidInputError
from vofabrik.robot.model import Robot
from vofabrik.robot.robots import snake_urdf
from vofabrik.scene.obstacles import Sphere
from vofabrik.scene.scene import Scene, start_clearance, validate_start


class Kind(enum.Enum):
    """The start of a cavity scene."""

    COIL = "coil"
    STRAIGHT = "straight"


#: Radius of the wall spheres [m].
WALL_SPHERE = 0.08
#: Largest spacing of the wall spheres' centres [m]: below ``√2 ·`` :data:`WALL_SPHERE` no gap
#: between four neighbours lets anything through.
WALL_SPACING = 0.105
#: Clearance a cavity goal keeps from every sphere beyond the tip's radius and the margin [m].
GOAL_ROOM = 0.02
#: Smallest distance between non-adjacent links of a coiled start [m].
COIL_SELF_CLEARANCE = 0.03
#: A coiled start lies within this distance of the x axis in y and in z [m] (a compact coil,
#: in front of the wall's 0.6 m half width).
COIL_SPAN = 0.5
#: How close a coiled start's joints come to their limits [rad].
LIMIT_GAP = 0.08
#: Snakes drawn at most for one coil scene when the arm is not given.
DRAWN_SNAKES = 10
#: Tip speed [m/s], time step [s] and goal tolerance [m] of every generated scene.
MAX_SPEED, TIME_STEP, TOLERANCE = 0.1, 0.2, 0.005


@dataclass(frozen=True)
class Snake:
    """A snake arm: joint 1 a yaw at the base, then pitch and yaw alternating.

    Attributes:
        n_joints: Revolute joints.
        link_length: Length of every link [m].
        radius: Radius of every link's cylinder [m].
        limit: Symmetric joint limit [rad].
        velocity: Joint speed limit [rad/s].
    """

    n_joints: int
    link_length: float
    radius: float
    limit: float
    velocity: float = 2.0

    def __post_init__(self) -> None:
        n = self.n_joints
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 4 <= n <= 100:
            raise InvalidInputError("snake.n_joints", n, "expected an integer from 4 to 100")
        object.__setattr__(self, "n_joints", int(n))
        _number("snake.link_length", self.link_length, 0.02, 1.0)
        _number("snake.radius", self.radius, 0.002, 0.45 * float(self.link_length))
        _number("snake.limit", self.limit, math.radians(5.0), math.radians(90.0))
        _number("snake.velocity", self.velocity, 1e-3, 100.0)

    @classmethod
    def drawn(cls, rng: np.random.Generator) -> Snake:
        """A snake of 12-30 joints reaching 1.8-2.45 m, links 0.07-0.16 m, limits 40-65°
        (50-65° below 16 joints)."""
        n = int(rng.integers(12, 31))
        length = round(float(np.clip(rng.uniform(1.8, 2.45) / n, 0.07, 0.16)), 3)
        radius = round(float(np.clip(length * rng.uniform(0.2, 0.25), 0.015, 0.035)), 3)
        # short stiff snakes (few joints, small limits) rarely fold into a compact coil
        limit = math.radians(round(float(rng.uniform(50.0 if n < 16 else 40.0, 65.0))))
        return cls(n, length, radius, limit)

    @property
    def reach(self) -> float:
        """Length of the straight arm [m]."""
        return self.n_joints * self.link_length

    @property
    def name(self) -> str:
        """File stem, e.g. ``snake19_L120_r30_lim60`` (lengths in mm, the limit in degrees)."""
        return (
            f"snake{self.n_joints}_L{round(self.link_length * 1000)}"
            f"_r{round(self.radius * 1000)}_lim{round(math.degrees(self.limit))}"
        )

    def urdf(self) -> str:
        """The arm's URDF text (see :func:`vofabrik.robot.robots.snake_urdf`)."""
        return snake_urdf(
            self.n_joints,
            self.link_length,
            self.radius,
            self.limit,
            self.velocity,
            name=f"snake{self.n_joints}",
        )

    def robot(self) -> Robot:
        return Robot.from_urdf_string(self.urdf())


@dataclass(frozen=True)
class Layout:
    """The wall, its opening and the cavity [m].

    Attributes:
        wall_x: The front wall's sphere centres' x.
        opening: Clear width of the square opening, between sphere surfaces.
        opening_center: The opening's centre ``(y, z)``.
        half: The cavity's inner half width: its side walls' surfaces at ``|y|, |z| = half``.
        back_x: The back wall's inner surface.
        wall_half: The front wall spans ``|y|, |z| <= wall_half`` (sphere centres).
        sphere_radius: Radius of the wall spheres.
        spacing: Largest spacing of neighbouring wall sphere centres.
    """

    wall_x: float
    opening: float
    opening_center: tuple[float, float]
    half: float
    back_x: float
    wall_half: float = 0.6
    sphere_radius: float = WALL_SPHERE
    spacing: float = WALL_SPACING

    def spheres(self) -> np.ndarray:
        """Centres of the wall and cavity spheres, ``(m, 3)``, without repeats."""
        return _unique_rows(np.concatenate([self._front(), self._cavity()]))

    def _front(self) -> np.ndarray:
        r, h = self.sphere_radius, self.wall_half
        lo = [c - self.opening / 2.0 - r for c in self.opening_center]
        hi = [c + self.opening / 2.0 + r for c in self.opening_center]
        axes = [
            np.unique(
                np.concatenate(
                    [
                        _grid(-h, lo[i], self.spacing),
                        _grid(lo[i], hi[i], self.spacing),
                        _grid(hi[i], h, self.spacing),
                    ]
                ).round(9)
            )
            for i in range(2)
        ]
        y, z = np.meshgrid(axes[0], axes[1], indexing="ij")
        y, z = y.ravel(), z.ravel()
        eps = 1e-9
        hole = (y > lo[0] + eps) & (y < hi[0] - eps) & (z > lo[1] + eps) & (z < hi[1] - eps)
        y, z = y[~hole], z[~hole]
        return np.column_stack([np.full(len(y), self.wall_x), y, z])

    def _cavity(self) -> np.ndarray:
        r = self.sphere_radius
        s = self.half + r
        xs = _grid(self.wall_x, self.back_x + r, self.spacing)[1:]
        side = _grid(-s, s, self.spacing)
        out = []
        for x in xs:
            for u in side:
                out += [(x, s, u), (x, -s, u), (x, u, s), (x, u, -s)]
        out += [(self.back_x + r, y, z) for y in side for z in side]
        return np.array(out, dtype=np.float64)


def _grid(lo: float, hi: float, spacing: float) -> np.ndarray:
    """Evenly spaced points from ``lo`` to ``hi``, both included, no farther apart than spacing."""
    k = max(1, math.ceil((hi - lo) / spacing - 1e-9))
    return np.linspace(lo, hi, k + 1)


def _unique_rows(p: np.ndarray, decimals: int = 5) -> np.ndarray:
    """``p`` rounded to ``decimals``, repeated rows dropped, first occurrences in order."""
    p = np.round(p, decimals) + 0.0  # + 0.0 turns -0.0 into 0.0
    _, first = np.unique(p, axis=0, return_index=True)
    return p[np.sort(first)]


def _number(field: str, value: object, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidInputError(field, value, "expected a number")
    v = float(value)
    if not math.isfinite(v) or not lo <= v <= hi:
        raise InvalidInputError(field, value, f"must be finite, from {lo:g} to {hi:g}")
    return v


def _range(field: str, value: object, lo: float, hi: float) -> tuple[float, float]:
    """A number (a range of one value) or a pair ``(low, high)`` within ``[lo, hi]``."""
    if isinstance(value, (tuple, list)):
        if len(value) != 2:
            raise InvalidInputError(field, value, "expected a number or a pair (low, high)")
        a, b = (_number(f"{field}[{i}]", v, lo, hi) for i, v in enumerate(value))
        if a > b:
            raise InvalidInputError(field, value, "low must not exceed high")
        return a, b
    v = _number(field, value, lo, hi)
    return v, v


def _draw(rng: np.random.Generator, span: tuple[float, float]) -> float:
    return span[0] if span[0] == span[1] else float(rng.uniform(*span))


# ---- the start ---------------------------------------------------------------------------------


def _self_clearance(robot: Robot, q: np.ndarray) -> float:
    """Smallest distance between the arm's non-adjacent links at ``q`` [m]."""
    probe = Scene(robot=robot, start=q, goals=np.zeros((1, 3)))
    return start_clearance(probe)[0]


def _rotations(axis: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Homogeneous rotations about unit ``axis`` by each angle of ``theta`` ``(...)``,
    ``(..., 4, 4)`` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    c, s = np.cos(theta)[..., None, None], np.sin(theta)[..., None, None]
    r = np.zeros((*np.shape(theta), 4, 4))
    r[..., :3, :3] = np.eye(3) + s * k + (1.0 - c) * (k @ k)
    r[..., 3, 3] = 1.0
    return r


def _frames(robot: Robot, qs: np.ndarray, start: int = 0, frame: np.ndarray | None = None):
    """Link frames of configurations ``qs`` ``(..., n)``: ``(..., n + 2 - start, 4, 4)``.

    Frame ``j + 1`` is joint ``j``'s child link, the last one the tip; from joint ``start`` on,
    given the frame before it (``frame``, default the base's identity). Plain numpy: a batch in
    one thread costs less here than the compiled, parallel forward kinematics.
    """
    t = np.broadcast_to(np.eye(4) if frame is None else frame, (*qs.shape[:-1], 4, 4))
    out = [t]
    for j in range(start, robot.n_joints):
        t = t @ robot.origins[j] @ _rotations(robot.axes[j], qs[..., j])
        out.append(t)
    out.append(t @ robot.origins[-1])
    return np.stack(out, axis=-3)


def _aim_tail(robot: Robot, qs: np.ndarray, top: np.ndarray, tail: int) -> np.ndarray:
    """``qs`` ``(m, n)`` with the last ``tail`` joints turned, one at a time, to point the last
    link along +x: each joint takes the best of 21 values in ``[-top, top]``; two passes."""
    qs = qs.copy()
    n = robot.n_joints
    for _ in range(2):
        for j in range(n - tail, n):
            before = _frames(robot, qs)[:, j]
            cand = np.linspace(-top[j], top[j], 21)
            trial = np.repeat(qs[:, None, :], len(cand), axis=1)
            trial[:, :, j] = cand
            f = _frames(robot, trial, j, before[:, None])
            d = f[..., -1, :3, 3] - f[..., -2, :3, 3]
            best = np.argmax(d[..., 0] / np.linalg.norm(d, axis=-1), axis=1)
            qs[:, j] = cand[best]
    return qs


def _coil_start(
    robot: Robot,
    rng: np.random.Generator,
    tip_x: tuple[float, float],
    off_centre: float,
    tries: int,
) -> np.ndarray:
    """A compact coil with its tip foremost, pointing along +x, at ``x`` within ``tip_x``.

    Most joints sit :data:`LIMIT_GAP` from a limit, most of them turning the same way (a coil);
    the last four aim the tip. Accepted when: no joint behind the base plane, none farther than
    :data:`COIL_SPAN` from the axis in y or z, the tip ahead of every joint by 3 cm, the last
    link within 14° of +x, the tip within ``off_centre`` of the axis, and non-adjacent links
    :data:`COIL_SELF_CLEARANCE` apart. Candidates are drawn in
    batches of 256 and the first that passes, in drawing order, is taken.
    """
    n = robot.n_joints
    top = np.maximum(robot.upper - LIMIT_GAP, 0.0)
    tail = min(4, n - 2)
    body = n - tail
    batch = 256
    for _ in range(max(1, math.ceil(tries / batch))):
        sign = np.where(rng.random((batch, 1)) < 0.5, 1.0, -1.0)
        full = rng.random((batch, body)) < 0.7
        flip = np.where(rng.random((batch, body)) < 0.15, -1.0, 1.0)
        qs = rng.uniform(-1.0, 1.0, (batch, n)) * top
        qs[:, :body] = np.where(full, sign * flip * top[:body], qs[:, :body])
        qs[:, body:] = 0.0
        p = _frames(robot, qs)[:, 1:, :3, 3]
        keep = p[:, : body + 1, 0].min(axis=1) >= 0.0
        qs = _aim_tail(robot, qs[keep], top, tail)
        p = _frames(robot, qs)[:, 1:, :3, 3]
        d = p[:, -1] - p[:, -2]
        ok = (
            (p[:, :, 0].min(axis=1) >= 0.0)
            & (p[:, -1, 0] >= tip_x[0])
            & (p[:, -1, 0] <= tip_x[1])
            & (p[:, :-1, 0].max(axis=1) <= p[:, -1, 0] - 0.03)
            & (d[:, 0] >= math.cos(math.radians(14.0)) * np.linalg.norm(d, axis=1))
            & (np.abs(p[:, -1, 1:]).max(axis=1) <= off_centre)
            & (np.abs(p[:, :, 1:]).max(axis=(1, 2)) <= COIL_SPAN)
        )
        for q in qs[ok]:
            q = np.round(q, 10)
            if _self_clearance(robot, q) >= COIL_SELF_CLEARANCE:
                return q
    raise InvalidInputError(
        "tries", tries, "no coiled start found in this many tries; try another seed or snake"
    )


# ---- goals and extra spheres --------------------------------------------------------------------


def _path_distance(x: np.ndarray, path: np.ndarray) -> float:
    """Distance from point ``x`` to the polyline ``path`` ``(k, 3)`` [m]."""
    a, b = path[:-1], path[1:]
    d = b - a
    t = np.einsum("ij,ij->i", x - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
    t = np.clip(t, 0.0, 1.0)
    return float(np.linalg.norm(a + t[:, None] * d - x, axis=1).min(initial=np.inf))


@dataclass(frozen=True)
class _Room:
    """Where the cavity goals and extras may go [m]."""

    x: tuple[float, float]
    span: float
    off_axis: float
    via: np.ndarray
    budget: float
    back: float
    half: float


def _cavity_goals(rng: np.random.Generator, room: _Room, count: int) -> np.ndarray:
    """``count`` goals in ``room``, each reachable through the opening and 8 cm from the last."""
    out: list[np.ndarray] = []
    for _ in range(10_000):
        g = np.array([rng.uniform(*room.x), *rng.uniform(-room.span, room.span, 2)])
        if math.hypot(g[1], g[2]) < room.off_axis:
            continue
        if float(np.linalg.norm(room.via)) + float(np.linalg.norm(g - room.via)) > room.budget:
            continue
        if out and float(np.linalg.norm(g - out[-1])) < 0.08:
            continue
        out.append(np.round(g, 4))
        if len(out) == count:
            return np.array(out)
    raise InvalidInputError("room", room, "no cavity goals fit; widen the cavity or the snake")


def _extras(
    rng: np.random.Generator,
    count: int,
    radius: tuple[float, float],
    room: _Room,
    path: np.ndarray,
    arm: np.ndarray,
    keep: float,
) -> list[tuple[np.ndarray, float]]:
    """Up to ``count`` spheres in ``room``, ``keep`` [m] beyond their radius off the tip's path
    and off the start arm's joints ``arm``, and 10 cm apart from each other."""
    out: list[tuple[np.ndarray, float]] = []
    for _ in range(2_000):
        if len(out) == count:
            break
        r = round(_draw(rng, radius), 4)
        x = rng.uniform(room.x[0] - 0.1, min(room.x[1] + 0.3, room.back - r - 0.05))
        side = min(0.3, room.half - r - 0.05)
        c = np.round([x, *rng.uniform(-side, side, 2)], 4)
        if _path_distance(c, path) < r + keep:
            continue
        if np.linalg.norm(arm - c, axis=1).min() < r + keep + 0.03:
            continue
        if any(float(np.linalg.norm(c - c2)) < r + r2 + 0.1 for c2, r2 in out):
            continue
        out.append((c, r))
    return out


# ---- the scene ---------------------------------------------------------------------------------


def _kind(kind: object) -> Kind:
    try:
        return kind if isinstance(kind, Kind) else Kind(kind)
    except ValueError:
        raise InvalidInputError("kind", kind, "expected 'coil' or 'straight'") from None


def _seed(seed: object) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidInputError("seed", seed, "expected an integer >= 0")
    return int(seed)


def _fits(
    arm: Snake,
    width: tuple[float, float],
    opening: object,
    off: float,
    inner: float,
    walls: tuple[float, float],
    m: float,
) -> None:
    """Raise unless the snake passes the opening and reaches well beyond the wall."""
    clear_w = 2.0 * (arm.radius + m) + 0.04
    if width[0] < clear_w:
        raise InvalidInputError(
            "opening", opening, f"must be at least {clear_w:.3f} m for this snake (radius, margin)"
        )
    if width[1] / 2.0 + off + WALL_SPHERE > inner:
        raise InvalidInputError("opening", opening, f"does not fit the cavity's half {inner} m")
    if arm.reach < walls[1] + 0.6:
        raise InvalidInputError(
            "snake", arm, f"reach {arm.reach:.2f} m is too short for a wall at {walls[1]} m"
        )


def cavity_scene(
    kind: str | Kind,
    seed: int,
    *,
    snake: Snake | None = None,
    wall_x: float | Sequence[float] = (0.65, 0.95),
    opening: float | Sequence[float] = (0.17, 0.26),
    off_centre: float = 0.12,
    half: float = 0.4,
    depth: float | None = None,
    extras: int | Sequence[int] = (0, 4),
    extra_radius: float | Sequence[float] = (0.04, 0.07),
    margin: float = 0.01,
    tries: int = 5_000,
) -> Scene:
    """A cavity-inspection scene drawn from ``seed``.

    Args:
        kind: ``"coil"`` or ``"straight"`` (see the module's docstring).
        seed: Seed of the scene's ``numpy.random.Generator`` (with the kind).
        snake: The arm; default one drawn from the seed (:meth:`Snake.drawn`).
        wall_x: The front wall's x [m], or a range to draw it from. For a coil, the wall stands
            0.23-0.26 m ahead of the coil's tip, which is drawn to fit.
        opening: Clear width of the square opening [m], or a range.
        off_centre: For a coil, the largest offset of the opening's centre from the axis [m]
            (it is drawn near the coil's tip); a straight start's opening is on the axis.
        half: The cavity's inner half width [m].
        depth: The back wall's inner surface [m] behind the front wall; default: 0.25 m beyond
            the straight arm's tip for a straight start, ``min(1.6, reach + 0.3 - wall_x)`` for a
            coil.
        extras: Extra spheres in the cavity, or a range ``(low, high)`` of counts.
        extra_radius: Their radius [m], or a range.
        margin: The scene's clearance margin [m].
        tries: Coils drawn at most before giving up on a drawn snake, which is then replaced
            by another, up to :data:`DRAWN_SNAKES` of them; a given snake gets the same total,
            ``tries ×`` :data:`DRAWN_SNAKES`.

    Returns:
        The scene; ``scene.meta["generator"]`` records the arguments and the layout, and
        ``scene.robot_ref`` is ``robots/<snake name>.urdf`` (what :func:`write_scene` writes).

    Raises:
        InvalidInputError: an argument out of range (named), or a layout with no room for the
            goals or the coil.
    """
    k = _kind(kind)
    s = _seed(seed)
    if snake is not None and not isinstance(snake, Snake):
        raise InvalidInputError("snake", snake, "expected a vofabrik.scene.generate.Snake")
    walls = _range("wall_x", wall_x, 0.2, 5.0)
    width = _range("opening", opening, 0.05, 1.0)
    off = _number("off_centre", off_centre, 0.0, 0.3)
    inner = _number("half", half, 0.2, 1.5)
    m = _number("margin", margin, 0.0, 0.1)
    counts = _range("extras", extras, 0, 20)
    if any(int(c) != c for c in counts):
        raise InvalidInputError("extras", extras, "expected whole counts")
    radii = _range("extra_radius", extra_radius, 0.005, 0.2)
    if isinstance(tries, bool) or not isinstance(tries, int) or tries < 1:
        raise InvalidInputError("tries", tries, "expected a positive integer")
    rng = np.random.default_rng([s, list(Kind).index(k)])
    arm = snake if snake is not None else Snake.drawn(rng)
    _fits(arm, width, opening, off, inner, walls, m)
    robot = arm.robot()
    w = round(_draw(rng, width), 4)
    if k is Kind.COIL:
        gap = rng.uniform(0.23, 0.26)
        window = (walls[0] - gap, walls[1] - gap)
        budget = tries if snake is None else tries * DRAWN_SNAKES
        for _ in range(DRAWN_SNAKES):
            try:
                q = _coil_start(robot, rng, window, off, budget)
                break
            except InvalidInputError:
                if snake is not None:
                    raise
                arm = Snake.drawn(rng)  # a drawn snake that does not coil: draw another
                _fits(arm, width, opening, off, inner, walls, m)
                robot = arm.robot()
        else:
            raise InvalidInputError("seed", s, f"none of {DRAWN_SNAKES} drawn snakes coiled")
        tip = robot.tip(q)
        wx = round(float(tip[0] + gap), 4)
        centre = np.clip(tip[1:] + rng.uniform(-0.05, 0.05, 2), -off, off).round(4)
        back = wx + (depth if depth is not None else min(1.6, arm.reach + 0.3 - wx))
        lead = [
            np.array([wx - 0.2, *centre]),
            np.array([wx + 0.35, *centre]),
        ]
        off_axis = 0.0
    else:
        q = np.zeros(robot.n_joints)
        wx = round(_draw(rng, walls), 4)
        centre = np.zeros(2)
        back = wx + (depth if depth is not None else arm.reach + 0.25 - wx)
        lead = []
        off_axis = 0.08
    keep = arm.radius + m + GOAL_ROOM
    back = round(float(back), 4)
    if back < wx + 0.6 or (k is Kind.STRAIGHT and back < arm.reach + arm.radius + m + 0.02):
        raise InvalidInputError("depth", depth, "leaves no room for the arm in the cavity")
    layout = Layout(wx, w, (float(centre[0]), float(centre[1])), inner, back)
    room = _Room(
        x=(wx + 0.3, min(wx + 1.1, back - 0.2)),
        span=min(0.25, inner - keep - 0.05),
        off_axis=off_axis,
        via=np.array([wx, *centre]),
        budget=0.85 * arm.reach,
        back=back,
        half=inner,
    )
    goals = np.concatenate([np.array(lead).reshape(-1, 3), _cavity_goals(rng, room, 3)])
    tip0 = robot.tip(q)
    path = np.concatenate([tip0[None, :], goals])
    n_extra = int(rng.integers(int(counts[0]), int(counts[1]) + 1))
    extra = _extras(rng, n_extra, radii, room, path, robot.forward_kinematics(q), keep)
    obstacles = [Sphere(c, WALL_SPHERE) for c in layout.spheres()]
    obstacles += [Sphere(c, r) for c, r in extra]
    meta: dict[str, Any] = {
        "kind": k.value,
        "seed": s,
        "snake": arm,
        "layout": layout,
        "extras": len(extra),
    }
    scene = Scene(
        robot=robot,
        start=np.round(q, 10),
        goals=np.round(goals, 4),
        obstacles=tuple(obstacles),
        time_step=TIME_STEP,
        max_speed=MAX_SPEED,
        tolerance=TOLERANCE,
        margin=m,
        name=f"gen_{s}_{k.value}_n{arm.n_joints}",
        robot_ref=f"robots/{arm.name}.urdf",
        meta={"generator": meta},
    )
    validate_start(scene)
    _check_goals(scene, keep)
    return scene


def goal_clearance(scene: Scene) -> np.ndarray:
    """Per goal, its distance to the nearest obstacle sphere's surface [m], ``(k,)``."""
    s = scene.spheres
    d = np.linalg.norm(scene.goals[:, None, :] - s.centers[None, :, :], axis=2) - s.radii
    return d.min(axis=1, initial=np.inf)


def _check_goals(scene: Scene, keep: float) -> None:
    bad = np.flatnonzero(goal_clearance(scene) <= keep)
    if bad.size:
        i = int(bad[0])
        raise InvalidInputError(
            f"goals[{i}]", scene.goals[i].tolist(), f"within {keep:.3f} m of an obstacle"
        )


def coil_self_clearance(scene: Scene) -> float:
    """Smallest distance between non-adjacent links at the scene's start [m]."""
    return _self_clearance(scene.robot, scene.start)


# ---- files ---------------------------------------------------------------------------------------


def _fmt(x: float, decimals: int) -> str:
    """``x`` in fixed-point notation (YAML reads ``1e-05`` as a string), trailing zeros cut."""
    s = f"{round(float(x), decimals) + 0.0:.{decimals}f}".rstrip("0")
    return s + "0" if s.endswith(".") else s


def _vec(v: Sequence[float] | np.ndarray, decimals: int = 5) -> str:
    return "[" + ", ".join(_fmt(x, decimals) for x in v) + "]"


def scene_yaml(scene: Scene) -> str:
    """The scene file's text (the project's scene format; the robot as ``scene.robot_ref``)."""
    gen = scene.meta.get("generator")
    lines = []
    if gen is not None:
        lay: Layout = gen["layout"]
        lines += [
            f"# generated by vofabrik.scene.generate.cavity_scene({gen['kind']!r}, {gen['seed']})",
            f"# front wall x={_fmt(lay.wall_x, 4)} (sphere centres), opening "
            f"{_fmt(lay.opening, 4)} m square at y={_fmt(lay.opening_center[0], 4)} "
            f"z={_fmt(lay.opening_center[1], 4)}; cavity inner y,z in +-{_fmt(lay.half, 3)}, "
            f"x up to {_fmt(lay.back_x, 4)}; {gen['extras']} extra spheres",
        ]
    robot = scene.robot
    start = ", ".join(f"{j}: {_fmt(v, 10)}" for j, v in zip(robot.joint_names, scene.start))
    lines += [
        f"name: {scene.name}",
        f"robot: {scene.robot_ref}",
        f"tip_link: {robot.tip_link}",
        f"start: {{{start}}}",
        "obstacles:",
    ]
    s = scene.spheres
    for c, r in zip(s.centers, s.radii):
        lines.append(f"  - {{center: {_vec(c)}, radius: {_fmt(r, 5)}}}")
    lines += [
        "goals: [" + ", ".join(_vec(g, 4) for g in scene.goals) + "]",
        f"time_step: {_fmt(scene.time_step, 6)}",
        f"max_speed: {_fmt(scene.max_speed, 6)}",
        f"tolerance: {_fmt(scene.tolerance, 6)}",
        f"margin: {_fmt(scene.margin, 6)}",
        "",
    ]
    return "\n".join(lines)


def write_scene(scene: Scene, folder: str | Path, stem: str | None = None) -> Path:
    """Write ``folder/<stem>.yaml`` and the arm's URDF at ``folder/<scene.robot_ref>``.

    Args:
        scene: A scene from :func:`cavity_scene` (any scene whose ``robot_ref`` is a relative
            ``.urdf`` path).
        folder: Output folder (created).
        stem: File stem; default the scene's name.

    Returns:
        The scene file's path.
    """
    ref = Path(scene.robot_ref)
    if ref.is_absolute() or ref.suffix != ".urdf" or ".." in ref.parts:
        raise InvalidInputError("scene.robot_ref", scene.robot_ref, "expected robots/NAME.urdf")
    out = Path(folder)
    (out / ref).parent.mkdir(parents=True, exist_ok=True)
    urdf = out / ref
    if not urdf.exists() or urdf.read_text(encoding="utf-8") != scene.robot.urdf:
        urdf.write_text(scene.robot.urdf, encoding="utf-8")
    path = out / f"{stem or scene.name}.yaml"
    path.write_text(scene_yaml(scene), encoding="utf-8")
    return path
