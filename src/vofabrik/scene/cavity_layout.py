"""The parts of a generated cavity-inspection scene (:mod:`vofabrik.scene.generate`): the snake arm
drawn, and the wall, opening and cavity of spheres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vofabrik.errors import InvalidInputError
from vofabrik.robot.model import Robot
from vofabrik.robot.robots import snake_urdf

#: Radius of the wall spheres [m].
WALL_SPHERE = 0.08


#: Largest spacing of the wall spheres' centres [m]: below ``√2 ·`` :data:`WALL_SPHERE` no gap
#: between four neighbours lets anything through.
WALL_SPACING = 0.105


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
        checked_number("snake.link_length", self.link_length, 0.02, 1.0)
        checked_number("snake.radius", self.radius, 0.002, 0.45 * float(self.link_length))
        checked_number("snake.limit", self.limit, math.radians(5.0), math.radians(90.0))
        checked_number("snake.velocity", self.velocity, 1e-3, 100.0)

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


def checked_number(field: str, value: object, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidInputError(field, value, "expected a number")
    v = float(value)
    if not math.isfinite(v) or not lo <= v <= hi:
        raise InvalidInputError(field, value, f"must be finite, from {lo:g} to {hi:g}")
    return v


def checked_range(field: str, value: object, lo: float, hi: float) -> tuple[float, float]:
    """A number (a range of one value) or a pair ``(low, high)`` within ``[lo, hi]``."""
    if isinstance(value, (tuple, list)):
        if len(value) != 2:
            raise InvalidInputError(field, value, "expected a number or a pair (low, high)")
        a, b = (checked_number(f"{field}[{i}]", v, lo, hi) for i, v in enumerate(value))
        if a > b:
            raise InvalidInputError(field, value, "low must not exceed high")
        return a, b
    v = checked_number(field, value, lo, hi)
    return v, v
