"""FABRIK kernels (Aristidou & Lasenby 2011), compiled.

Two solvers live here:

* :func:`fabrik_points` is plain FABRIK on node positions: a chain of points with fixed distances,
  any direction allowed at every node (the paper's background section).
* :func:`limited_solve` is FABRIK for a chain of revolute joints: the backward pass works on node
  positions as in plain FABRIK; the forward pass works in joint space, taking each joint's angle in
  closed form (the rotation about the joint axis that brings the next node closest to where the
  backward pass put it) and clamping it to the joint's admissible interval. Each forward pass ends
  in a configuration inside the bounds, exactly, whatever the number of iterations.

The admissible interval of a joint is passed in (``lo``, ``hi``); plain IK passes the joint limits,
the planner passes the limits intersected with the joint's rate bound over a step.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik._jit.kernel import kernel
from vofabrik.robot.kinematics import compose, frames_into, origins_of, rotation_into

TWO_PI = 2.0 * np.pi
#: Nodes after each joint that pull on it in the forward pass of :func:`vofabrik.solve_ik`, and
#: the extra weight of the tip (tuned on the Float Arm benchmark: ``benchmarks/ik_float_arm.py``).
PULL_WINDOW = 4
TIP_WEIGHT = 4.0
#: Iterations without progress after which a solve stops.
STALL_ITER = 50


@njit(cache=True)
def fabrik_points(points: np.ndarray, target: np.ndarray, tol: float, max_iter: int):
    """Plain FABRIK on positions.

    Args:
        points: Node positions, base first, shape ``(k + 1, 3)`` [m]; not modified.
        target: Goal of the last node, shape ``(3,)`` [m].
        tol: Stop when the last node is this close to ``target`` [m].
        max_iter: Iteration cap (one iteration = a backward and a forward pass).

    Returns:
        ``(points, iterations, residual, reachable)``: the new nodes ``(k + 1, 3)``, the number
        of iterations run, the final distance to the target [m], and whether the target lies within
        the chain's reach.
    """
    p = points.copy()
    k = p.shape[0] - 1
    lengths = np.empty(k)
    for i in range(k):
        lengths[i] = np.sqrt(np.sum((p[i + 1] - p[i]) ** 2))
    base = p[0].copy()
    dist = np.sqrt(np.sum((target - base) ** 2))
    if dist > lengths.sum():
        # Out of reach: the chain points straight at the target.
        for i in range(k):
            lam = lengths[i] / max(np.sqrt(np.sum((target - p[i]) ** 2)), 1e-300)
            p[i + 1] = (1.0 - lam) * p[i] + lam * target
        return p, 1, np.sqrt(np.sum((p[k] - target) ** 2)), False
    residual = np.sqrt(np.sum((p[k] - target) ** 2))
    it = 0
    while residual > tol and it < max_iter:
        it += 1
        p[k] = target
        for i in range(k - 1, -1, -1):  # backward: tip to base
            _place(p, i, i + 1, lengths[i])
        p[0] = base
        for i in range(1, k + 1):  # forward: base to tip
            _place(p, i, i - 1, lengths[i - 1])
        residual = np.sqrt(np.sum((p[k] - target) ** 2))
    return p, it, residual, True


@njit(cache=True, inline="always")
def _place(p: np.ndarray, i: int, anchor: int, length: float) -> None:
    """Move node ``i`` onto the line to node ``anchor``, at ``length`` from it."""
    d = p[i] - p[anchor]
    r = np.sqrt(np.sum(d * d))
    if r > 1e-300:
        p[i] = p[anchor] + d * (length / r)


@njit(cache=True, inline="always")
def best_angle(want: float, lo: float, hi: float, current: float) -> float:
    """The angle in ``[lo, hi]`` closest on the circle to ``want``.

    Among the representatives ``want + 2πk`` inside the interval, the one nearest ``current``;
    when none lies inside, the interval's end with the smaller angular distance to ``want``.
    The result always lies in ``[lo, hi]`` exactly.
    """
    k = np.round((current - want) / TWO_PI)
    cand = want + TWO_PI * k
    best = np.nan
    for s in (-1.0, 0.0, 1.0):
        c = cand + s * TWO_PI
        if lo <= c <= hi and (np.isnan(best) or abs(c - current) < abs(best - current)):
            best = c
    if not np.isnan(best):
        return best
    dlo = 1.0 - np.cos(lo - want)
    dhi = 1.0 - np.cos(hi - want)
    return lo if dlo <= dhi else hi


@njit(cache=True)
def node_lengths(origins: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Distance between consecutive nodes (joint origins, then the tip) [m], shape ``(n,)``."""
    out = np.empty(axes.shape[0])
    _lengths_into(origins, out)
    return out


@kernel
def _lengths_into(origins: np.ndarray, out: np.ndarray) -> None:
    """:func:`node_lengths` into ``out`` ``(n,)`` (summed as ``np.sum`` sums three terms)."""
    for j in range(out.shape[0]):
        acc = 0.0
        for r in range(3):
            t = origins[j + 1, r, 3]
            acc += t * t
        out[j] = np.sqrt(acc)


@njit(cache=True)
def backward_pass(p: np.ndarray, target: np.ndarray, lengths: np.ndarray, b: np.ndarray) -> None:
    """Classic FABRIK backward pass: ``b[n] = target``, then each node towards the old one."""
    n = lengths.shape[0]
    b[n] = target
    for i in range(n - 1, -1, -1):
        d = p[i] - b[i + 1]
        r = np.sqrt(np.sum(d * d))
        if r > 1e-300:
            b[i] = b[i + 1] + d * (lengths[i] / r)
        else:
            b[i] = p[i]


@kernel
def joint_pull(
    T: np.ndarray, axis: np.ndarray, F_old: np.ndarray, x_old: np.ndarray, target: np.ndarray
) -> tuple[float, float]:
    """The pull of one downstream point on a joint: terms of ``α cos θ + β sin θ``.

    The point ``x_old`` [m] (base frame) rides on the joint's child link, whose old frame was
    ``F_old``. With the joint's frame now ``T`` (at angle 0), rotating by ``θ``
    puts the point at distance ``|x(θ) - target|`` with
    ``|x(θ) - target|² = const - 2 (α cos θ + β sin θ)``; this returns ``(α, β)``.
    """
    # scalar arithmetic: no temporary arrays in the innermost loop
    a0 = T[0, 0] * axis[0] + T[0, 1] * axis[1] + T[0, 2] * axis[2]
    a1 = T[1, 0] * axis[0] + T[1, 1] * axis[1] + T[1, 2] * axis[2]
    a2 = T[2, 0] * axis[0] + T[2, 1] * axis[1] + T[2, 2] * axis[2]
    r0 = x_old[0] - F_old[0, 3]
    r1 = x_old[1] - F_old[1, 3]
    r2 = x_old[2] - F_old[2, 3]
    l0 = F_old[0, 0] * r0 + F_old[1, 0] * r1 + F_old[2, 0] * r2  # in the child link's frame
    l1 = F_old[0, 1] * r0 + F_old[1, 1] * r1 + F_old[2, 1] * r2
    l2 = F_old[0, 2] * r0 + F_old[1, 2] * r1 + F_old[2, 2] * r2
    w0 = T[0, 0] * l0 + T[0, 1] * l1 + T[0, 2] * l2  # at angle 0, in the base frame
    w1 = T[1, 0] * l0 + T[1, 1] * l1 + T[1, 2] * l2
    w2 = T[2, 0] * l0 + T[2, 1] * l1 + T[2, 2] * l2
    d0 = target[0] - T[0, 3]
    d1 = target[1] - T[1, 3]
    d2 = target[2] - T[2, 3]
    aw = a0 * w0 + a1 * w1 + a2 * w2
    ad = a0 * d0 + a1 * d1 + a2 * d2
    alpha = d0 * w0 + d1 * w1 + d2 * w2 - aw * ad
    beta = d0 * (a1 * w2 - a2 * w1) + d1 * (a2 * w0 - a0 * w2) + d2 * (a0 * w1 - a1 * w0)
    return alpha, beta


@njit(cache=True, inline="always")
def joint_pulls(
    T: np.ndarray,
    axis: np.ndarray,
    F_child: np.ndarray,
    p: np.ndarray,
    b: np.ndarray,
    j: int,
    window: int,
    tip_weight: float,
) -> tuple[float, float]:
    """Summed pulls ``(Σ wα, Σ wβ)`` of the next ``window`` nodes and the tip on joint ``j``.

    Each node ``k`` has weight 1, the tip ``1 + tip_weight`` (or ``tip_weight`` when it lies
    beyond the window); see :func:`joint_pull`.
    """
    n = p.shape[0] - 1
    sa = 0.0
    sb = 0.0
    last = min(j + window, n)
    for k in range(j + 1, last + 1):
        wk = 1.0 + (tip_weight if k == n else 0.0)
        al, be = joint_pull(T, axis, F_child, p[k], b[k])
        sa += wk * al
        sb += wk * be
    if last < n and tip_weight > 0.0:
        al, be = joint_pull(T, axis, F_child, p[n], b[n])
        sa += tip_weight * al
        sb += tip_weight * be
    return sa, sb


@njit(cache=True, inline="always")
def place_joint_into(
    T: np.ndarray, axis: np.ndarray, angle: float, out: np.ndarray, R: np.ndarray
) -> None:
    """Write the child frame ``T @ Rot(axis, angle)`` into ``out`` (all ``(4, 4)``), with the
    rotation in the caller's scratch ``R`` ``(3, 3)``."""
    rotation_into(axis, angle, R)
    for r in range(3):
        for c in range(3):
            out[r, c] = T[r, 0] * R[0, c] + T[r, 1] * R[1, c] + T[r, 2] * R[2, c]
        out[r, 3] = T[r, 3]
    out[3, :3] = 0.0
    out[3, 3] = 1.0


@njit(cache=True)
def place_joint(T: np.ndarray, axis: np.ndarray, angle: float, out: np.ndarray) -> None:
    """Write the child frame ``T @ Rot(axis, angle)`` into ``out`` (all ``(4, 4)``)."""
    place_joint_into(T, axis, angle, out, np.empty((3, 3)))


@njit(cache=True)
def forward_pass(
    origins: np.ndarray,
    axes: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    q: np.ndarray,
    b: np.ndarray,
    F: np.ndarray,
    p: np.ndarray,
    window: int,
    tip_weight: float,
) -> None:
    """Joint-space forward pass: set each ``q[j]`` towards the backward pass's nodes ``b``.

    Joint ``j`` takes the angle that minimises the weighted sum of squared distances between the
    next ``window`` nodes (and the tip, with extra weight ``tip_weight``) and their places in
    ``b``, the downstream chain held rigid at its current angles: a closed form,
    ``θ = atan2(Σ wβ, Σ wα)``. The angle is then moved into ``[lo[j], hi[j]]`` (the closest
    admissible angle on the circle). Updates ``q`` ``(n,)``, frames ``F`` ``(n + 2, 4, 4)`` and
    nodes ``p`` ``(n + 1, 3)`` in place; on entry ``F`` and ``p`` must hold the current chain.
    """
    n = axes.shape[0]
    T = np.empty((4, 4))
    for j in range(n):
        compose(F[j], origins[j], T)
        sa, sb = joint_pulls(T, axes[j], F[j + 1], p, b, j, window, tip_weight)
        theta = q[j]
        if sa * sa + sb * sb > 1e-30:
            theta = np.arctan2(sb, sa)
        p[j] = T[:3, 3]
        q[j] = best_angle(theta, lo[j], hi[j], q[j])
        place_joint(T, axes[j], q[j], F[j + 1])
    compose(F[n], origins[n], F[n + 1])
    p[n] = F[n + 1, :3, 3]


@njit(cache=True)
def place_chain(origins: np.ndarray, axes: np.ndarray, q: np.ndarray):
    """Frames ``(n + 2, 4, 4)`` and nodes ``(n + 1, 3)`` of the chain at ``q``, for the passes."""
    n = axes.shape[0]
    F = np.empty((n + 2, 4, 4))
    p = np.empty((n + 1, 3))
    frames_into(origins, axes, q, F)
    origins_of(F, p)
    return F, p


@njit(cache=True)
def limited_solve(
    origins: np.ndarray,
    axes: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    q0: np.ndarray,
    target: np.ndarray,
    tol: float,
    max_iter: int,
    stall_iter: int,
    window: int,
    tip_weight: float,
):
    """Joint-limited FABRIK from ``q0`` towards a tip ``target``.

    Args:
        origins, axes: The chain (see :mod:`vofabrik.robot.kinematics`).
        lo, hi: Admissible interval of each joint [rad], ``(n,)``; ``q0`` must lie inside.
        q0: Start configuration [rad], ``(n,)``.
        target: Tip goal in the base frame [m], ``(3,)``.
        tol: Converged when the tip is this close to ``target`` [m].
        max_iter: Iteration cap.
        stall_iter: Stop after this many iterations without improving the best residual by
            ``tol / 100``.
        window, tip_weight: Nodes that pull on each joint in the forward pass (see
            :func:`forward_pass`).

    Returns:
        ``(q, iterations, residual)``: the best configuration found (inside ``[lo, hi]``), the
        iterations run, and its tip distance to the target [m].
    """
    n = axes.shape[0]
    q = q0.copy()
    lengths = node_lengths(origins, axes)
    F, p = place_chain(origins, axes, q)
    b = np.empty((n + 1, 3))
    best_q = q.copy()
    best = np.sqrt(np.sum((p[n] - target) ** 2))
    it = 0
    since = 0
    while best > tol and it < max_iter and since < stall_iter:
        it += 1
        backward_pass(p, target, lengths, b)
        forward_pass(origins, axes, lo, hi, q, b, F, p, window, tip_weight)
        r = np.sqrt(np.sum((p[n] - target) ** 2))
        if r < best - tol * 1e-2:
            since = 0
        else:
            since += 1
        if r < best:
            best = r
            best_q[:] = q
    return best_q, it, best
