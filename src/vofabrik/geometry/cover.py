"""Sphere covers: every shape becomes a set of spheres whose union contains it (conservative)."""

from __future__ import annotations

import numpy as np

from vofabrik.geometry.voxel import voxel_centres

#: Half the diagonal of a unit cube, ``√3 / 2``.
HALF_DIAGONAL = float(np.sqrt(3.0) / 2.0)


def segment_spheres(
    a: np.ndarray, b: np.ndarray, radius: float, spacing: float
) -> tuple[np.ndarray, np.ndarray]:
    """Spheres covering the capsule ``a``-``b`` of ``radius``: centres ``(k, 3)``, radii ``(k,)``.

    Centres are spread evenly along the segment, at most ``spacing`` apart; each radius is
    ``√(radius² + (gap/2)²)`` so the union covers the capsule exactly or more.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    length = float(np.linalg.norm(b - a))
    k = max(1, int(np.ceil(length / spacing))) if length > 0 else 0
    if k == 0:
        return a[None, :].copy(), np.array([radius], dtype=np.float64)
    s = np.linspace(0.0, 1.0, k + 1)
    centres = a[None, :] + s[:, None] * (b - a)[None, :]
    gap = length / k
    return centres, np.full(k + 1, np.hypot(radius, gap / 2.0))


def box_spheres(
    centre: np.ndarray, size: np.ndarray, rotation: np.ndarray, cell: float
) -> tuple[np.ndarray, np.ndarray]:
    """Spheres covering a box: one per cell of a grid of at most ``cell`` [m] a side.

    Args:
        centre: Box centre ``(3,)`` [m]. size: Side lengths ``(3,)`` [m].
        rotation: Box orientation ``(3, 3)``. cell: Largest cell side [m].

    Returns:
        Centres ``(k, 3)`` [m] and radii ``(k,)`` [m]; each sphere circumscribes its cell.
    """
    size = np.asarray(size, dtype=np.float64)
    counts = np.maximum(1, np.ceil(size / cell - 1e-9)).astype(int)
    step = size / counts
    axes = [(np.arange(n) + 0.5) * s - L / 2.0 for n, s, L in zip(counts, step, size)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    centres = grid @ np.asarray(rotation).T + np.asarray(centre)[None, :]
    radius = 0.5 * float(np.linalg.norm(step))
    return centres, np.full(len(centres), radius)


def voxel_spheres(points: np.ndarray, radius: float, voxel: float) -> tuple[np.ndarray, np.ndarray]:
    """Spheres covering balls of ``radius`` about each point, downsampled to a voxel grid.

    Points in the same voxel of side ``voxel`` [m] merge into one sphere at their voxel's centre
    with radius ``radius + voxel·√3/2`` (plus ``1e-9·voxel`` for rounding), so every original
    ball stays covered. Voxels come in sorted order of their indices (deterministic); compiled
    (:mod:`vofabrik.geometry.voxel`).
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0 or voxel <= 0:
        return pts.copy(), np.full(len(pts), float(radius))
    centres = voxel_centres(pts, voxel)
    return centres, np.full(len(centres), voxel_radius(radius, voxel))


def voxel_radius(radius: float, voxel: float) -> float:
    """The radius [m] of :func:`voxel_spheres`' spheres for balls of ``radius`` about each point
    and voxels of side ``voxel`` [m]: ``radius + voxel·(√3/2 + 1e-9)``."""
    return float(radius) + voxel * (HALF_DIAGONAL + 1e-9)


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """Rotation ``(3, 3)`` from roll, pitch, yaw [rad] (URDF convention: ``Rz(y) Ry(p) Rx(r)``)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )
