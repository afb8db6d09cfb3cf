"""A sensor frame's voxel spheres appended to a scene's, with the grid over both, in one
compiled call: what the planner does on each new frame (see
:func:`vofabrik.planning.arrays.with_cloud`).

The same arrays as the voxel cover (:func:`vofabrik.geometry.voxel.centres`), concatenated after
the scene's, and :func:`vofabrik.geometry.grid.build_pair` over the scene's static centres and
the frame's, bit for bit, without the intermediate arrays, the passes over the frame's centres
for their bounds (the voxel box gives them: its extreme voxels are occupied) and the calls
between. Frames whose voxel box is too large to mark are left to the caller.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik.geometry import grid, voxel


@njit(cache=True)
def with_frame(
    points: np.ndarray,
    size: float,
    radius: float,
    centers: np.ndarray,
    radii: np.ndarray,
    static_centers: np.ndarray,
    static: np.ndarray,
    cell: float,
) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """The scene's spheres with the voxel cover of ``points`` after them, and their grid.

    Args:
        points: The frame ``(k, 3)`` [m], ``k >= 1``, finite. size: The voxel side [m].
        radius: Each voxel sphere's radius [m]. centers, radii: The scene's spheres ``(m, 3)``,
            ``(m,)`` [m]. static_centers, static: The scene's static spheres' centres ``(s, 3)``
            [m] and indices ``(s,)`` (ascending). cell: The grid's cell side [m].

    Returns:
        ``(ok, all_centers (m + v, 3), all_radii (m + v,), geo, start, items, cell)``: the
        scene's spheres then the frame's ``v`` voxel spheres (in :func:`voxel.centres`' order),
        and the grid of :func:`grid.build_pair` over the static spheres and the frame's (items
        ``m + j`` for voxel ``j``). ``ok`` False (empty arrays): the voxel box is too large for
        marks; the caller takes the general path.
    """
    ok, lo, dims = voxel.box(points, size)
    if not ok or not voxel.markable(points, dims):
        e = np.zeros(0, dtype=np.int64)
        return False, np.zeros((0, 3)), np.zeros(0), np.zeros(6), e, e, cell
    mark, count = voxel.marks(points, size, lo, dims)
    m = centers.shape[0]
    out = np.empty((m + count + 1, 3))  # a spare row for the branch-free scan
    out[:m] = centers
    voxel.scan(mark, lo, dims, out[m:], size, 0.5)
    all_c = out[: m + count]
    all_r = np.empty(m + count)
    all_r[:m] = radii
    all_r[m:] = radius
    g_lo = np.full(3, np.inf)
    g_hi = np.full(3, -np.inf)
    grid.bounds(static_centers, g_lo, g_hi)
    for r in range(3):  # the frame's extreme centres: the box's first and last voxels
        g_lo[r] = min(g_lo[r], (float(lo[r]) + 0.5) * size)
        g_hi[r] = max(g_hi[r], (float(lo[r] + dims[r] - 1) + 0.5) * size)
    geo, start, items, used = grid.build_within(
        static_centers, static, all_c[m:], m, cell, g_lo, g_hi
    )
    return True, all_c, all_r, geo, start, items, used
