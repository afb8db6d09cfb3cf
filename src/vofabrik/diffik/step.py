"""One differential-IK step: the tip towards a target, every joint at once (compiled).

Each iteration linearises the arm at its current configuration and solves a small QP in the
joint change ``Δq`` (:mod:`vofabrik.diffik.qp`):

* the tip's position error in the least-squares sense, damped, plus a weak pull of every joint
  towards its rest angle (the middle of its range), which uncoils a wound arm as the tip leads;
* the joint limits and the joint speed over the step, and a per-iteration cap on ``|Δq|``;
* for every pair closer than ``detect`` (a link capsule and an obstacle sphere, or two
  non-adjacent link capsules) the linearised distance may shrink by at most ``gain`` times its
  excess over ``dmin`` in one iteration (a velocity damper): ``−nᵀ J Δq ≤ gain (d − dmin)``; a
  pair already closer than ``dmin`` must open by that share of its shortfall.

The configuration returned is inside the joint limits and the step's speed range exactly; its
clearance is the caller's to check (the planner's exact motion check).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik.diffik import qp
from vofabrik.geometry.distance import segment_params
from vofabrik.robot import kinematics

#: Parameter vector layout of :func:`solve_step` (``params``).
ITERS, CAP, DAMPING, POSTURE, DETECT, DMIN, GAIN, TOL, QP_ITER, QP_TOL, GAIN_MIN = range(11)


@njit(cache=True, inline="always")
def _closest_on_segment(
    a0: float, a1: float, a2: float, b0: float, b1: float, b2: float, c: np.ndarray
) -> tuple[float, float, float]:
    u0, u1, u2 = b0 - a0, b1 - a1, b2 - a2
    den = u0 * u0 + u1 * u1 + u2 * u2
    t = 0.0
    if den > 0.0:
        t = ((c[0] - a0) * u0 + (c[1] - a1) * u1 + (c[2] - a2) * u2) / den
        t = min(1.0, max(0.0, t))
    return a0 + t * u0, a1 + t * u1, a2 + t * u2


@njit(cache=True, inline="always")
def _row(g, m, lo, hi, x0, x1, x2, n0, n1, n2, pts, ax) -> None:
    """Row ``m`` of ``g``: ``−n · (a_j × (x − p_j))`` for joints ``lo ≤ j < hi``, 0 elsewhere
    (the rate at which joint ``j`` closes the pair, written ``a_j · ((x − p_j) × n)``)."""
    for j in range(g.shape[1]):
        if lo <= j < hi:
            w0, w1, w2 = x0 - pts[j, 0], x1 - pts[j, 1], x2 - pts[j, 2]
            c0 = w1 * n2 - w2 * n1
            c1 = w2 * n0 - w0 * n2
            c2 = w0 * n1 - w1 * n0
            g[m, j] = -(ax[j, 0] * c0 + ax[j, 1] * c1 + ax[j, 2] * c2)
        else:
            g[m, j] = 0.0


@njit(cache=True)
def _rows(
    pts: np.ndarray,
    ax: np.ndarray,
    wa: np.ndarray,
    wb: np.ndarray,
    cap_frame: np.ndarray,
    cap_r: np.ndarray,
    pairs: np.ndarray,
    obs_c: np.ndarray,
    obs_r: np.ndarray,
    detect: float,
    dmin: float,
    gain: float,
    g: np.ndarray,
    h: np.ndarray,
) -> int:
    """Write the distance rows into ``g`` and ``h``; their count (at most ``g``'s rows)."""
    n = ax.shape[0]
    cap = g.shape[0]
    m = 0
    for i in range(cap_frame.shape[0]):
        fi = cap_frame[i]
        if fi == 0:
            continue
        k = min(fi, n)
        # a bounding sphere of the capsule rejects most spheres before the closest point
        m0 = 0.5 * (wa[i, 0] + wb[i, 0])
        m1 = 0.5 * (wa[i, 1] + wb[i, 1])
        m2 = 0.5 * (wa[i, 2] + wb[i, 2])
        u0, u1, u2 = wb[i, 0] - wa[i, 0], wb[i, 1] - wa[i, 1], wb[i, 2] - wa[i, 2]
        bound = 0.5 * np.sqrt(u0 * u0 + u1 * u1 + u2 * u2) + cap_r[i] + detect
        for s in range(obs_r.shape[0]):
            e0, e1, e2 = obs_c[s, 0] - m0, obs_c[s, 1] - m1, obs_c[s, 2] - m2
            reach = bound + obs_r[s]
            if e0 * e0 + e1 * e1 + e2 * e2 >= reach * reach:
                continue
            x0, x1, x2 = _closest_on_segment(
                wa[i, 0], wa[i, 1], wa[i, 2], wb[i, 0], wb[i, 1], wb[i, 2], obs_c[s]
            )
            v0, v1, v2 = x0 - obs_c[s, 0], x1 - obs_c[s, 1], x2 - obs_c[s, 2]
            dd = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
            d = dd - cap_r[i] - obs_r[s]
            if d >= detect or dd <= 1e-12 or m >= cap:
                continue
            _row(g, m, 0, k, x0, x1, x2, v0 / dd, v1 / dd, v2 / dd, pts, ax)
            h[m] = gain * (d - dmin)
            m += 1
    for p in range(pairs.shape[0]):
        i, k2 = pairs[p, 0], pairs[p, 1]
        s, t = segment_params(wa[i], wb[i], wa[k2], wb[k2])
        y0 = wa[i, 0] + s * (wb[i, 0] - wa[i, 0])
        y1 = wa[i, 1] + s * (wb[i, 1] - wa[i, 1])
        y2 = wa[i, 2] + s * (wb[i, 2] - wa[i, 2])
        z0 = wa[k2, 0] + t * (wb[k2, 0] - wa[k2, 0])
        z1 = wa[k2, 1] + t * (wb[k2, 1] - wa[k2, 1])
        z2 = wa[k2, 2] + t * (wb[k2, 2] - wa[k2, 2])
        v0, v1, v2 = z0 - y0, z1 - y1, z2 - y2  # from the inner capsule to the outer
        dd = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        d = dd - cap_r[i] - cap_r[k2]
        if d >= detect or dd <= 1e-12 or m >= cap:
            continue
        n0, n1, n2 = v0 / dd, v1 / dd, v2 / dd
        lo_f, hi_f = min(cap_frame[i], cap_frame[k2]), max(cap_frame[i], cap_frame[k2])
        if cap_frame[i] > cap_frame[k2]:  # the normal points from the inner to the outer
            n0, n1, n2 = -n0, -n1, -n2
            z0, z1, z2 = y0, y1, y2
        # joints below the inner frame move both points alike: only lo_f .. hi_f-1 count
        _row(g, m, lo_f, hi_f, z0, z1, z2, n0, n1, n2, pts, ax)
        h[m] = gain * (d - dmin)
        m += 1
    return m


@njit(cache=True)
def _kin(origins, axes, cap_frame, cap_a, cap_b, q, fr, pts, ax, wa, wb) -> None:
    n = axes.shape[0]
    kinematics.frames_into(origins, axes, q, fr)
    for j in range(n):
        for r in range(3):
            pts[j, r] = fr[j + 1, r, 3]
            ax[j, r] = (
                fr[j + 1, r, 0] * axes[j, 0]
                + fr[j + 1, r, 1] * axes[j, 1]
                + (fr[j + 1, r, 2] * axes[j, 2])
            )
    for r in range(3):
        pts[n, r] = fr[n + 1, r, 3]
    for i in range(cap_frame.shape[0]):
        f = cap_frame[i]
        for r in range(3):
            wa[i, r] = fr[f, r, 3] + (
                fr[f, r, 0] * cap_a[i, 0] + fr[f, r, 1] * cap_a[i, 1] + fr[f, r, 2] * cap_a[i, 2]
            )
            wb[i, r] = fr[f, r, 3] + (
                fr[f, r, 0] * cap_b[i, 0] + fr[f, r, 1] * cap_b[i, 1] + fr[f, r, 2] * cap_b[i, 2]
            )


# Kept whole: one loop of linearisations (rows, QP, clamp), each stage a helper already.
@njit(cache=True)
def solve_step(
    origins: np.ndarray,
    axes: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    rate: np.ndarray,
    rest: np.ndarray,
    cap_frame: np.ndarray,
    cap_a: np.ndarray,
    cap_b: np.ndarray,
    cap_r: np.ndarray,
    pairs: np.ndarray,
    obs_c: np.ndarray,
    obs_r: np.ndarray,
    q0: np.ndarray,
    target: np.ndarray,
    params: np.ndarray,
) -> tuple[np.ndarray, int, float, int]:
    """Iterate towards ``target`` ``(3,)`` from ``q0`` ``(n,)``: ``(q, iterations, residual,
    active-set changes)``.

    ``rate`` ``(n,)``: the most each joint may move over the step [rad]; ``rest`` ``(n,)``: the
    angles the posture term pulls towards; ``pairs`` ``(p, 2)``: the capsule pairs checked for
    self-collision; ``obs_c``, ``obs_r``: the obstacle spheres that can matter this step;
    ``params``: see :data:`ITERS` and the names after it (the module's docstring).
    """
    n = axes.shape[0]
    iters = int(params[ITERS])
    cap = params[CAP]
    nc = cap_frame.shape[0]
    fr = np.empty((n + 2, 4, 4))
    pts = np.empty((n + 1, 3))
    ax = np.empty((n, 3))
    wa = np.empty((nc, 3))
    wb = np.empty((nc, 3))
    rows = nc * obs_r.shape[0] + pairs.shape[0]
    g = np.empty((rows, n))
    h = np.empty(rows)
    jac = np.empty((3, n))
    d = np.empty(n)
    f = np.empty(n)
    lo = np.empty(n)
    hi = np.empty(n)
    q = q0.copy()
    done = 0
    resid = 0.0
    changes = 0
    for it in range(iters):
        _kin(origins, axes, cap_frame, cap_a, cap_b, q, fr, pts, ax, wa, wb)
        e0 = target[0] - pts[n, 0]
        e1 = target[1] - pts[n, 1]
        e2 = target[2] - pts[n, 2]
        last = resid
        resid = np.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        # done at the target, or when an iteration no longer brings the tip closer
        if resid <= params[TOL] or (it > 1 and last - resid < params[GAIN_MIN]):
            break
        for j in range(n):
            w0, w1, w2 = pts[n, 0] - pts[j, 0], pts[n, 1] - pts[j, 1], pts[n, 2] - pts[j, 2]
            jac[0, j] = ax[j, 1] * w2 - ax[j, 2] * w1
            jac[1, j] = ax[j, 2] * w0 - ax[j, 0] * w2
            jac[2, j] = ax[j, 0] * w1 - ax[j, 1] * w0
            # the damping pulls Δq towards a share of the way to the rest angle, not to 0
            d[j] = params[DAMPING]
            f[j] = -(jac[0, j] * e0 + jac[1, j] * e1 + jac[2, j] * e2) - params[DAMPING] * (
                params[POSTURE] * (rest[j] - q[j])
            )
            lo[j] = min(0.0, max(max(lower[j], q0[j] - rate[j]) - q[j], -cap * rate[j]))
            hi[j] = max(0.0, min(min(upper[j], q0[j] + rate[j]) - q[j], cap * rate[j]))
        m = _rows(
            pts, ax, wa, wb, cap_frame, cap_r, pairs, obs_c, obs_r,
            params[DETECT], params[DMIN], params[GAIN], g, h,
        )  # fmt: skip
        dq, ch = qp.solve(d, jac, f, lo, hi, g, h, m, int(params[QP_ITER]), params[QP_TOL])
        changes += ch
        for j in range(n):
            q[j] = min(upper[j], max(lower[j], q[j] + dq[j]))
        done = it + 1
    _kin(origins, axes, cap_frame, cap_a, cap_b, q, fr, pts, ax, wa, wb)
    e0 = target[0] - pts[n, 0]
    e1 = target[1] - pts[n, 1]
    e2 = target[2] - pts[n, 2]
    resid = np.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    return q, done, resid, changes
