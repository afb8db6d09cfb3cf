"""Compiled forward kinematics on flat float64 arrays.

A chain of ``n`` revolute joints is stored as

* ``origins``: shape ``(n + 1, 4, 4)``. ``origins[j]`` is the fixed transform from the frame of the
  link before joint ``j`` (the base link for ``j = 0``) to joint ``j``'s frame; ``origins[n]`` takes
  the last link's frame to the tip frame. Fixed joints are already folded in.
* ``axes``: shape ``(n, 3)``, each joint's unit axis in its own frame.

Frames are numbered ``0`` (base link), ``j + 1`` (the child link of joint ``j``, after its rotation)
and ``n + 1`` (the tip). Joint ``j``'s origin is the origin of frame ``j + 1``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from vofabrik._jit.kernel import kernel


@njit(cache=True, inline="always")
def rotation_into(axis: np.ndarray, theta: float, r: np.ndarray) -> None:
    """Write the rotation about unit ``axis`` by ``theta`` [rad] into ``r`` ``(3, 3)``."""
    x, y, z = axis[0], axis[1], axis[2]
    c = np.cos(theta)
    s = np.sin(theta)
    v = 1.0 - c
    r[0, 0] = c + x * x * v
    r[0, 1] = x * y * v - z * s
    r[0, 2] = x * z * v + y * s
    r[1, 0] = y * x * v + z * s
    r[1, 1] = c + y * y * v
    r[1, 2] = y * z * v - x * s
    r[2, 0] = z * x * v - y * s
    r[2, 1] = z * y * v + x * s
    r[2, 2] = c + z * z * v


@njit(cache=True, inline="always")
def rotation(axis: np.ndarray, theta: float) -> np.ndarray:
    """Rotation matrix, shape ``(3, 3)``, about unit ``axis`` by ``theta`` [rad] (Rodrigues)."""
    r = np.empty((3, 3))
    rotation_into(axis, theta, r)
    return r


@kernel
def compose_joint(
    frame: np.ndarray, origin: np.ndarray, axis: np.ndarray, theta: float, out: np.ndarray
) -> None:
    """Write ``frame @ origin @ Rot(axis, theta)`` into ``out`` (all ``(4, 4)``).

    Scalar arithmetic without temporary arrays (the same operations, in the same order, as
    ``m = frame[:3, :3] @ origin[:3, :3]``, then ``m @ rotation(axis, theta)``).
    """
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = _rot_product(frame, origin)
    for i in range(3):
        out[i, 3] = (
            frame[i, 0] * origin[0, 3]
            + frame[i, 1] * origin[1, 3]
            + frame[i, 2] * origin[2, 3]
            + frame[i, 3]
        )
    x, y, z = axis[0], axis[1], axis[2]
    c = np.cos(theta)
    s = np.sin(theta)
    v = 1.0 - c
    r00 = c + x * x * v
    r01 = x * y * v - z * s
    r02 = x * z * v + y * s
    r10 = y * x * v + z * s
    r11 = c + y * y * v
    r12 = y * z * v - x * s
    r20 = z * x * v - y * s
    r21 = z * y * v + x * s
    r22 = c + z * z * v
    out[0, 0] = m00 * r00 + m01 * r10 + m02 * r20
    out[0, 1] = m00 * r01 + m01 * r11 + m02 * r21
    out[0, 2] = m00 * r02 + m01 * r12 + m02 * r22
    out[1, 0] = m10 * r00 + m11 * r10 + m12 * r20
    out[1, 1] = m10 * r01 + m11 * r11 + m12 * r21
    out[1, 2] = m10 * r02 + m11 * r12 + m12 * r22
    out[2, 0] = m20 * r00 + m21 * r10 + m22 * r20
    out[2, 1] = m20 * r01 + m21 * r11 + m22 * r21
    out[2, 2] = m20 * r02 + m21 * r12 + m22 * r22
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True, inline="always")
def _rot_product(a: np.ndarray, b: np.ndarray) -> tuple[float, ...]:
    """The nine entries of ``a[:3, :3] @ b[:3, :3]``, row by row (as scalars)."""
    return (
        a[0, 0] * b[0, 0] + a[0, 1] * b[1, 0] + a[0, 2] * b[2, 0],
        a[0, 0] * b[0, 1] + a[0, 1] * b[1, 1] + a[0, 2] * b[2, 1],
        a[0, 0] * b[0, 2] + a[0, 1] * b[1, 2] + a[0, 2] * b[2, 2],
        a[1, 0] * b[0, 0] + a[1, 1] * b[1, 0] + a[1, 2] * b[2, 0],
        a[1, 0] * b[0, 1] + a[1, 1] * b[1, 1] + a[1, 2] * b[2, 1],
        a[1, 0] * b[0, 2] + a[1, 1] * b[1, 2] + a[1, 2] * b[2, 2],
        a[2, 0] * b[0, 0] + a[2, 1] * b[1, 0] + a[2, 2] * b[2, 0],
        a[2, 0] * b[0, 1] + a[2, 1] * b[1, 1] + a[2, 2] * b[2, 1],
        a[2, 0] * b[0, 2] + a[2, 1] * b[1, 2] + a[2, 2] * b[2, 2],
    )


@njit(cache=True, inline="always")
def compose(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """Write the product of two rigid transforms ``a @ b`` into ``out`` (all ``(4, 4)``)."""
    for i in range(3):
        for k in range(4):
            out[i, k] = a[i, 0] * b[0, k] + a[i, 1] * b[1, k] + a[i, 2] * b[2, k]
        out[i, 3] += a[i, 3]
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True)
def frames(origins: np.ndarray, axes: np.ndarray, q: np.ndarray) -> np.ndarray:
    """All link frames in the base frame, shape ``(n + 2, 4, 4)`` (base, links 1..n, tip)."""
    out = np.empty((axes.shape[0] + 2, 4, 4))
    frames_into(origins, axes, q, out)
    return out


@kernel
def frames_into(origins: np.ndarray, axes: np.ndarray, q: np.ndarray, out: np.ndarray) -> None:
    """:func:`frames`, written into ``out`` ``(n + 2, 4, 4)``."""
    n = axes.shape[0]
    for r in range(4):
        for c in range(4):
            out[0, r, c] = 1.0 if r == c else 0.0
    for j in range(n):
        compose_joint(out[j], origins[j], axes[j], q[j], out[j + 1])
    compose(out[n], origins[n], out[n + 1])


@njit(cache=True)
def points(origins: np.ndarray, axes: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Joint origins then the tip, in the base frame [m], shape ``(n + 1, 3)``."""
    f = frames(origins, axes, q)
    out = np.empty((axes.shape[0] + 1, 3))
    origins_of(f, out)
    return out


@kernel
def origins_of(f: np.ndarray, out: np.ndarray) -> None:
    """The origins of frames ``f[1:]`` ``(n + 2, 4, 4)`` into ``out`` ``(n + 1, 3)``."""
    for j in range(out.shape[0]):
        for r in range(3):
            out[j, r] = f[j + 1, r, 3]


@njit(cache=True, parallel=True)
def points_batch(origins: np.ndarray, axes: np.ndarray, qs: np.ndarray) -> np.ndarray:
    """:func:`points` for many configurations: ``qs`` ``(m, n)`` gives ``(m, n + 1, 3)``."""
    m = qs.shape[0]
    n = axes.shape[0]
    out = np.empty((m, n + 1, 3))
    for i in prange(m):
        out[i] = points(origins, axes, qs[i])
    return out


@njit(cache=True)
def transform_points(frames_: np.ndarray, link: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Points fixed in link frames, moved to the base frame.

    Args:
        frames_: Link frames, shape ``(k, 4, 4)`` (from :func:`frames`).
        link: Frame index of each point, shape ``(m,)`` int64.
        local: Point coordinates in their frame [m], shape ``(m, 3)``.

    Returns:
        Base-frame coordinates [m], shape ``(m, 3)``.
    """
    out = np.empty((local.shape[0], 3))
    transform_points_into(frames_, link, local, out)
    return out


@kernel
def transform_points_into(
    frames_: np.ndarray, link: np.ndarray, local: np.ndarray, out: np.ndarray
) -> None:
    """:func:`transform_points`, written into ``out`` ``(m, 3)``."""
    for i in range(local.shape[0]):
        f = frames_[link[i]]
        for r in range(3):
            out[i, r] = (
                f[r, 0] * local[i, 0] + f[r, 1] * local[i, 1] + f[r, 2] * local[i, 2] + f[r, 3]
            )
