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

The parts are in :mod:`.cavity_layout` (the arm and the walls), :mod:`.coil` (the coiled start)
and :mod:`.generated_file` (the scene file); their public names are importable from here too.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from vofabrik.errors import InvalidInputError
from vofabrik.robot.model import Robot
from vofabrik.scene.cavity_layout import WALL_SPACING as WALL_SPACING
from vofabrik.scene.cavity_layout import WALL_SPHERE, Layout, Snake, checked_number, checked_range
from vofabrik.scene.coil import COIL_SELF_CLEARANCE as COIL_SELF_CLEARANCE
from vofabrik.scene.coil import COIL_SPAN as COIL_SPAN
from vofabrik.scene.coil import LIMIT_GAP as LIMIT_GAP
from vofabrik.scene.coil import coil_self_clearance as coil_self_clearance
from vofabrik.scene.coil import coil_start
from vofabrik.scene.generated_file import scene_yaml as scene_yaml
from vofabrik.scene.generated_file import write_scene as write_scene
from vofabrik.scene.obstacles import Sphere
from vofabrik.scene.scene import Scene, validate_start


class Kind(enum.Enum):
    """The start of a cavity scene."""

    COIL = "coil"
    STRAIGHT = "straight"


#: Clearance a cavity goal keeps from every sphere beyond the tip's radius and the margin [m].
GOAL_ROOM = 0.02
#: Snakes drawn at most for one coil scene when the arm is not given.
DRAWN_SNAKES = 10
#: Tip speed [m/s], time step [s] and goal tolerance [m] of every generated scene.
MAX_SPEED, TIME_STEP, TOLERANCE = 0.1, 0.2, 0.005


def _draw(rng: np.random.Generator, span: tuple[float, float]) -> float:
    return span[0] if span[0] == span[1] else float(rng.uniform(*span))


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


class _Start(NamedTuple):
    """The arm and its start, and the front wall's place, of a scene being drawn."""

    arm: Snake
    robot: Robot
    q: np.ndarray
    wx: float  # the front wall's x [m]
    centre: np.ndarray  # the opening's centre (y, z) [m]
    back: float  # the back wall's inner surface [m]
    lead: list[np.ndarray]  # the goals before the cavity's
    off_axis: float  # the cavity goals' least distance from the axis [m]


def _coiled(
    rng: np.random.Generator,
    arm: Snake,
    given: bool,
    fits: Callable[[Snake], None],
    walls: tuple[float, float],
    off: float,
    depth: float | None,
    tries: int,
    s: int,
) -> _Start:
    """A coiled start in front of the wall (another drawn snake when a drawn one does not coil,
    unless the snake was ``given``); the opening near the coil's tip."""
    robot = arm.robot()
    gap = rng.uniform(0.23, 0.26)
    window = (walls[0] - gap, walls[1] - gap)
    budget = tries if not given else tries * DRAWN_SNAKES
    for _ in range(DRAWN_SNAKES):
        try:
            q = coil_start(robot, rng, window, off, budget)
            break
        except InvalidInputError:
            if given:
                raise
            arm = Snake.drawn(rng)  # a drawn snake that does not coil: draw another
            fits(arm)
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
    return _Start(arm, robot, q, wx, centre, back, lead, 0.0)


def _straight(
    rng: np.random.Generator, arm: Snake, walls: tuple[float, float], depth: float | None
) -> _Start:
    """A straight start (``q = 0``) through an on-axis opening."""
    robot = arm.robot()
    q = np.zeros(robot.n_joints)
    wx = round(_draw(rng, walls), 4)
    back = wx + (depth if depth is not None else arm.reach + 0.25 - wx)
    return _Start(arm, robot, q, wx, np.zeros(2), back, [], 0.08)


def _checked_extras(
    extras: object, extra_radius: object, tries: object
) -> tuple[tuple[float, float], tuple[float, float]]:
    """The extra spheres' count and radius ranges, checked (and ``tries``)."""
    counts = checked_range("extras", extras, 0, 20)
    if any(int(c) != c for c in counts):
        raise InvalidInputError("extras", extras, "expected whole counts")
    radii = checked_range("extra_radius", extra_radius, 0.005, 0.2)
    if isinstance(tries, bool) or not isinstance(tries, int) or tries < 1:
        raise InvalidInputError("tries", tries, "expected a positive integer")
    return counts, radii


def _drawn_scene(
    rng: np.random.Generator,
    k: Kind,
    s: int,
    st: _Start,
    layout: Layout,
    counts: tuple[float, float],
    radii: tuple[float, float],
    keep: float,
    m: float,
) -> Scene:
    """The scene of a drawn start and layout (its back wall at ``layout.back_x``): its goals
    (the lead's, then three in the cavity) and the extra spheres off the tip's path."""
    arm, robot, q, lead = st.arm, st.robot, st.q, st.lead
    wx, centre, back, inner = layout.wall_x, st.centre, layout.back_x, layout.half
    room = _Room(
        x=(wx + 0.3, min(wx + 1.1, back - 0.2)),
        span=min(0.25, inner - keep - 0.05),
        off_axis=st.off_axis,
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
    return scene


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
    walls = checked_range("wall_x", wall_x, 0.2, 5.0)
    width = checked_range("opening", opening, 0.05, 1.0)
    off = checked_number("off_centre", off_centre, 0.0, 0.3)
    inner = checked_number("half", half, 0.2, 1.5)
    m = checked_number("margin", margin, 0.0, 0.1)
    counts, radii = _checked_extras(extras, extra_radius, tries)
    rng = np.random.default_rng([s, list(Kind).index(k)])
    arm = snake if snake is not None else Snake.drawn(rng)

    def fits(a: Snake) -> None:
        _fits(a, width, opening, off, inner, walls, m)

    fits(arm)
    w = round(_draw(rng, width), 4)
    if k is Kind.COIL:
        st = _coiled(rng, arm, snake is not None, fits, walls, off, depth, tries, s)
    else:
        st = _straight(rng, arm, walls, depth)
    arm, wx, centre, back = st.arm, st.wx, st.centre, st.back
    keep = arm.radius + m + GOAL_ROOM
    back = round(float(back), 4)
    if back < wx + 0.6 or (k is Kind.STRAIGHT and back < arm.reach + arm.radius + m + 0.02):
        raise InvalidInputError("depth", depth, "leaves no room for the arm in the cavity")
    layout = Layout(wx, w, (float(centre[0]), float(centre[1])), inner, back)
    scene = _drawn_scene(rng, k, s, st, layout, counts, radii, keep, m)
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
