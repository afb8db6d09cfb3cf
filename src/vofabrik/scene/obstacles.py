"""Obstacle shapes. Each turns into spheres that cover it, the form the planner works with."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from vofabrik.errors import InvalidInputError
from vofabrik.geometry.cover import box_spheres, rpy_matrix, segment_spheres, voxel_spheres

#: Default largest cell of a sphere cover [m].
DEFAULT_CELL = 0.05
#: Largest distance of an obstacle point from the base [m]: farther is surely a mistake (and
#: overflows the 64-bit indices of the planner's grids).
MAX_COORDINATE = 1e5
#: Most spheres one obstacle's cover may need (a finer cell or a bigger shape is refused, rather
#: than allocating without bound).
MAX_COVER = 1_000_000


def _ro(a: object, shape: tuple[int, ...] | None = None, name: str = "value") -> np.ndarray:
    try:
        out: np.ndarray = np.array(a, dtype=np.float64)
        if shape is not None:
            out = out.reshape(shape)
    except (TypeError, ValueError):
        want = "numbers" if shape is None else f"shape {shape}"
        raise InvalidInputError(name, a, f"expected {want}") from None
    if not np.all(np.isfinite(out)):
        raise InvalidInputError(name, a, "must be finite")
    out.setflags(write=False)
    return out


def _position(a: object, shape: tuple[int, ...] | None, name: str) -> np.ndarray:
    """:func:`_ro`, and every coordinate within :data:`MAX_COORDINATE` of the base."""
    out = _ro(a, shape, name)
    far = float(np.max(np.abs(out), initial=0.0))
    if far > MAX_COORDINATE:
        raise InvalidInputError(
            name, a if out.size <= 3 else far, f"must lie within {MAX_COORDINATE:g} m of the base"
        )
    return out


def _size(name: str, value: object, *, positive: bool = False) -> float:
    """A finite length >= 0 (> 0 when ``positive``)."""
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidInputError(name, value, "expected a number") from None
    if not np.isfinite(v) or v < 0 or (positive and v == 0):
        raise InvalidInputError(
            name, value, "must be finite and " + ("> 0" if positive else ">= 0")
        )
    return v


def _voxel_range(name: str, points: np.ndarray, voxel: float) -> None:
    """The voxel grid indexes points with 64-bit integers: refuse points beyond its range."""
    far = float(np.max(np.abs(points), initial=0.0))
    if not far / voxel < 2.0**52:
        raise InvalidInputError(
            name, far, f"a point this far from the origin is beyond the grid of voxel {voxel} m"
        )


def _cover_limit(name: str, value: object, count: float) -> None:
    if not count <= MAX_COVER:
        raise InvalidInputError(
            name,
            value,
            f"the sphere cover would need about {count:.3g} spheres (at most {MAX_COVER}); "
            "use a coarser cell / voxel or split the shape",
        )


class Obstacle:
    """Base of the obstacle shapes: ``spheres()`` gives centres ``(k, 3)`` and radii ``(k,)``."""

    kind: ClassVar[str] = ""

    def spheres(self) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    @property
    def velocity(self) -> np.ndarray:
        """Constant velocity [m/s] ``(3,)``; zero for static shapes."""
        return np.zeros(3)


@dataclass(frozen=True, eq=False)
class Sphere(Obstacle):
    """A sphere, static or moving at constant ``velocity`` [m/s] from ``center`` at time 0."""

    center: np.ndarray
    radius: float
    speed: np.ndarray = field(default_factory=lambda: np.zeros(3))
    kind: ClassVar[str] = "sphere"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _position(self.center, (3,), "center"))
        object.__setattr__(self, "radius", _size("radius", self.radius))
        object.__setattr__(self, "speed", _ro(self.speed, (3,), "velocity"))

    @property
    def velocity(self) -> np.ndarray:
        return np.array(self.speed)

    def spheres(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.center)[None, :], np.array([self.radius])


@dataclass(frozen=True, eq=False)
class Box(Obstacle):
    """A box: ``center`` [m], side lengths ``size`` [m], orientation ``rpy`` [rad]."""

    center: np.ndarray
    size: np.ndarray
    rpy: np.ndarray = field(default_factory=lambda: np.zeros(3))
    cell: float = DEFAULT_CELL
    kind: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        for name in ("center", "size", "rpy"):
            object.__setattr__(self, name, _ro(getattr(self, name), (3,), name))
        _position(np.abs(self.center) + 0.5 * self.size, (3,), "size")  # beyond its corners
        if np.any(self.size < 0):
            raise InvalidInputError("size", self.size.tolist(), "sides must be >= 0")
        object.__setattr__(self, "cell", _size("cell", self.cell, positive=True))
        counts = np.maximum(1.0, np.ceil(self.size / self.cell))
        _cover_limit("cell", self.cell, float(np.prod(counts)))

    @property
    def rotation(self) -> np.ndarray:
        return rpy_matrix(self.rpy)

    def spheres(self) -> tuple[np.ndarray, np.ndarray]:
        return box_spheres(self.center, self.size, self.rotation, self.cell)


@dataclass(frozen=True, eq=False)
class Capsule(Obstacle):
    """A capsule: the segment ``a``-``b`` [m] swept by a sphere of ``radius`` [m]."""

    a: np.ndarray
    b: np.ndarray
    radius: float
    cell: float = DEFAULT_CELL
    kind: ClassVar[str] = "capsule"

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", _position(self.a, (3,), "a"))
        object.__setattr__(self, "b", _position(self.b, (3,), "b"))
        object.__setattr__(self, "radius", _size("radius", self.radius))
        object.__setattr__(self, "cell", _size("cell", self.cell, positive=True))
        _cover_limit("cell", self.cell, float(np.linalg.norm(self.b - self.a)) / self.cell + 1)

    def spheres(self) -> tuple[np.ndarray, np.ndarray]:
        return segment_spheres(self.a, self.b, self.radius, self.cell)


@dataclass(frozen=True, eq=False)
class PointCloud(Obstacle):
    """Points ``(k, 3)`` [m], each a ball of ``radius`` [m], merged on a grid of ``voxel`` [m]."""

    points: np.ndarray
    radius: float = 0.0
    voxel: float = DEFAULT_CELL
    source: str | None = None
    kind: ClassVar[str] = "points"

    def __post_init__(self) -> None:
        try:
            pts = np.asarray(self.points, dtype=np.float64).reshape(-1, 3)
        except (TypeError, ValueError):
            raise InvalidInputError("points", self.points, "expected [[x, y, z], ...]") from None
        object.__setattr__(self, "points", _position(pts, None, "points"))
        object.__setattr__(self, "radius", _size("radius", self.radius))
        object.__setattr__(self, "voxel", _size("voxel", self.voxel, positive=True))
        _voxel_range("points", self.points, self.voxel)

    def spheres(self) -> tuple[np.ndarray, np.ndarray]:
        return voxel_spheres(self.points, self.radius, self.voxel)


@dataclass(frozen=True, eq=False)
class Mesh(Obstacle):
    """A triangle mesh (vertices ``(v, 3)`` [m], faces ``(f, 3)``), covered by voxel spheres."""

    vertices: np.ndarray
    faces: np.ndarray
    voxel: float = DEFAULT_CELL
    source: str | None = None
    kind: ClassVar[str] = "mesh"

    def __post_init__(self) -> None:
        try:
            verts = np.asarray(self.vertices, dtype=np.float64).reshape(-1, 3)
            faces = np.array(self.faces, dtype=np.int64).reshape(-1, 3)
        except (TypeError, ValueError):
            raise InvalidInputError(
                "faces", self.faces, "expected (v, 3) and (f, 3) arrays"
            ) from None
        object.__setattr__(self, "vertices", _position(verts, None, "vertices"))
        if faces.size and (faces.min() < 0 or faces.max() >= len(verts)):
            raise InvalidInputError(
                "faces", int(faces.max()), f"index outside {len(verts)} vertices"
            )
        faces.setflags(write=False)
        object.__setattr__(self, "faces", faces)
        object.__setattr__(self, "voxel", _size("voxel", self.voxel, positive=True))
        _voxel_range("vertices", self.vertices, self.voxel)
        # spheres() samples about (k + 1)² / 2 points per triangle, k = longest side / (voxel / 2)
        tri = self.vertices[faces]  # (f, 3, 3)
        longest = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1, initial=0.0)
        samples = float(np.sum((np.ceil(longest / (0.5 * self.voxel)) + 2.0) ** 2 / 2.0))
        _cover_limit("voxel", self.voxel, samples / 10)

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        voxel: float = DEFAULT_CELL,
        scale: float = 1.0,
        offset: object = (0.0, 0.0, 0.0),
    ) -> Mesh:
        """Load a mesh file that trimesh reads (STL, OBJ, PLY, ...)."""
        import trimesh

        m: Any = trimesh.load(str(path), force="mesh")
        v = np.asarray(m.vertices, dtype=np.float64) * scale + np.asarray(offset, float)
        return cls(v, np.asarray(m.faces), voxel, str(path))

    def spheres(self) -> tuple[np.ndarray, np.ndarray]:
        # sample every triangle densely enough (deterministic barycentric grid), then voxelise
        v = self.vertices
        pts = [v]
        for tri in self.faces:
            a, b, c = v[tri[0]], v[tri[1]], v[tri[2]]
            longest = max(np.linalg.norm(b - a), np.linalg.norm(c - b), np.linalg.norm(a - c))
            k = max(1, int(np.ceil(longest / (0.5 * self.voxel))))
            i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
            keep = i + j <= k
            s, t = i[keep] / k, j[keep] / k
            pts.append(a + s[:, None] * (b - a) + t[:, None] * (c - a))
        # sub-triangles have sides <= voxel/2, so every surface point lies within
        # (voxel/2)/sqrt(3) < 0.3 voxel of a sample: balls of 0.3 voxel about the samples cover it
        return voxel_spheres(np.concatenate(pts), 0.3 * self.voxel, self.voxel)
