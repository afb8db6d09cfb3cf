"""Occupied voxels of a point set, compiled: the fast core of the voxel sphere cover.

A point ``p`` lies in the voxel of integer index ``floor(p / voxel)``. The occupied voxels come out
in lexicographic order of their indices (x, then y, then z), each once: the same set and order as
``np.unique(np.floor(p / voxel), axis=0)``, in O(points + voxels of the bounding box) when that box
is small (a dense mark array) and O(points log points) otherwise (a sort).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: The dense mark array is used while the points' bounding box has at most this many voxels per
#: point (plus a constant); beyond, the keys are sorted instead.
DENSE_PER_POINT = 16
DENSE_MIN = 1 << 16
#: Largest number of voxels in the bounding box for the linear-key path (int64 headroom).
LINEAR_MAX = 2.0**62


@njit(cache=True)
def _key(p: np.ndarray, i: int, voxel: float, lo: np.ndarray, dims: np.ndarray) -> np.int64:
    """Linear key of point ``p[i]``'s voxel in the box of voxels from ``lo``, ``dims`` per axis."""
    k0 = np.int64(np.floor(p[i, 0] / voxel)) - lo[0]
    k1 = np.int64(np.floor(p[i, 1] / voxel)) - lo[1]
    k2 = np.int64(np.floor(p[i, 2] / voxel)) - lo[2]
    return (k0 * dims[1] + k1) * dims[2] + k2


@njit(cache=True)
def _keys(points: np.ndarray, voxel: float) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray]:
    """The occupied voxels of ``points`` ``(k, 3)`` [m] (``k >= 1``) as ascending linear keys
    over the points' bounding box of voxels: ``(ok, keys, lo, dims)``, ``lo`` the box's lowest
    voxel index and ``dims`` its voxels per axis (``ok`` False: too large a box, no keys).

    The box comes from the extreme coordinates (``floor(p / voxel)`` is monotone in ``p``): a
    first pass without divisions, which also brings a fresh frame's points into the cache."""
    n = points.shape[0]
    lo_p = points[0].copy()
    hi_p = points[0].copy()
    for i in range(1, n):
        for r in range(3):
            v = points[i, r]
            if v < lo_p[r]:
                lo_p[r] = v
            if v > hi_p[r]:
                hi_p[r] = v
    lo = np.empty(3, dtype=np.int64)
    hi = np.empty(3, dtype=np.int64)
    for r in range(3):
        lo[r] = np.int64(np.floor(lo_p[r] / voxel))
        hi[r] = np.int64(np.floor(hi_p[r] / voxel))
    span = 1.0
    for r in range(3):
        span *= float(hi[r] - lo[r]) + 1.0
    dims = hi - lo + 1
    if not span < LINEAR_MAX:
        return False, np.zeros(0, dtype=np.int64), lo, dims
    cells = dims[0] * dims[1] * dims[2]
    if cells <= DENSE_PER_POINT * n + DENSE_MIN:
        # without branches on the marks (a point's voxel seen before or not is a coin toss)
        mark = np.zeros(cells, dtype=np.uint8)
        count = 0
        for i in range(n):
            key = _key(points, i, voxel, lo, dims)
            count += 1 - mark[key]
            mark[key] = 1
        buf = np.empty(count + 1, dtype=np.int64)
        j = 0
        for k in range(cells):
            buf[j] = k
            j += mark[k]
        uniq = buf[:count]
    else:
        keys = np.empty(n, dtype=np.int64)
        for i in range(n):
            keys[i] = _key(points, i, voxel, lo, dims)
        srt = np.sort(keys)
        count = 1
        for i in range(1, n):
            if srt[i] != srt[i - 1]:
                count += 1
        uniq = np.empty(count, dtype=np.int64)
        uniq[0] = srt[0]
        j = 1
        for i in range(1, n):
            if srt[i] != srt[i - 1]:
                uniq[j] = srt[i]
                j += 1
    return True, uniq, lo, dims


@njit(cache=True)
def occupied(points: np.ndarray, voxel: float) -> tuple[bool, np.ndarray]:
    """Integer indices ``(v, 3)`` of the voxels that hold any of ``points`` ``(k, 3)`` [m].

    Returns ``(ok, voxels)``; ``ok`` is False (and ``voxels`` empty) when the points' bounding
    box spans more than :data:`LINEAR_MAX` voxels (no 64-bit linear keys). The caller keeps
    ``|p| / voxel`` below ``2**52`` (see ``obstacles._voxel_range``).
    """
    if points.shape[0] == 0:
        return True, np.zeros((0, 3), dtype=np.int64)
    ok, uniq, lo, dims = _keys(points, voxel)
    out = np.empty((uniq.shape[0], 3), dtype=np.int64)
    for j in range(uniq.shape[0]):
        k = uniq[j]
        out[j, 2] = k % dims[2] + lo[2]
        k //= dims[2]
        out[j, 1] = k % dims[1] + lo[1]
        out[j, 0] = k // dims[1] + lo[0]
    return ok, out


@njit(cache=True)
def centres(points: np.ndarray, voxel: float) -> tuple[bool, np.ndarray]:
    """Centres ``(v, 3)`` [m] of the voxels that hold any of ``points`` ``(k, 3)`` [m], in the
    order of :func:`occupied`: ``(index + 0.5) * voxel``, the same values as computing that from
    :func:`occupied`'s indices in numpy, without the intermediate arrays. ``ok`` as there."""
    if points.shape[0] == 0:
        return True, np.zeros((0, 3))
    ok, uniq, lo, dims = _keys(points, voxel)
    out = np.empty((uniq.shape[0], 3))
    for j in range(uniq.shape[0]):
        k = uniq[j]
        out[j, 2] = (float(k % dims[2] + lo[2]) + 0.5) * voxel
        k //= dims[2]
        out[j, 1] = (float(k % dims[1] + lo[1]) + 0.5) * voxel
        out[j, 0] = (float(k // dims[1] + lo[0]) + 0.5) * voxel
    return ok, out


def occupied_voxels(points: np.ndarray, voxel: float) -> np.ndarray:
    """:func:`occupied`, falling back to ``np.unique`` when the bounding box is astronomically
    large (points spread over more than ``2**62`` voxels)."""
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    ok, out = occupied(pts, float(voxel))
    if ok:
        return out
    return np.unique(np.floor(pts / voxel).astype(np.int64), axis=0)


def voxel_centres(points: np.ndarray, voxel: float) -> np.ndarray:
    """Centres ``(v, 3)`` [m] of the voxels that hold any of ``points`` ``(k, 3)`` [m]: the
    values and order of ``(occupied_voxels(points, voxel) + 0.5) * voxel`` (compiled in one pass
    over the voxels, the usual case; through :func:`occupied_voxels` for astronomical boxes)."""
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    ok, out = centres(pts, float(voxel))
    if ok:
        return out
    return (occupied_voxels(pts, voxel) + 0.5) * voxel
