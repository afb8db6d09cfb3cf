"""Obstacle shapes. Each turns into spheres that cover it, the form the planner works with."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from vofabrik.geometry.cover import box_spheres, rpy_matrix, segment_spheres, voxel_spheres

#: Default largest cell of a sphere cover [m].
DEFAULT_CELL = 0.05


def _ro(a: object, shape: tuple[int, ...] | None = None) -> np.ndarray:
    out: np.ndarray = np.array(a, dtype=np.float64)
    if shape is not None:
        out = out.reshape(shape)
    out.setflags(write=False)
    return out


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
        object.__setattr__(self, "center", _ro(self.center, (3,)))
        object.__setattr__(self, "speed", _ro(self.speed, (3,)))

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
            object.__setattr__(self, name, _ro(getattr(self, name), (3,)))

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
        object.__setattr__(self, "a", _ro(self.a, (3,)))
        object.__setattr__(self, "b", _ro(self.b, (3,)))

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
        object.__setattr__(self, "points", _ro(np.asarray(self.points).reshape(-1, 3)))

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
        object.__setattr__(self, "vertices", _ro(np.asarray(self.vertices).reshape(-1, 3)))
        faces = np.array(self.faces, dtype=np.int64).reshape(-1, 3)
        faces.setflags(write=False)
        object.__setattr__(self, "faces", faces)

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
