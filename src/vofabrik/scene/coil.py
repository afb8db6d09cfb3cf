"""The coiled start of a generated scene (:mod:`vofabrik.scene.generate`): the snake arm wound
into a compact coil in front of the wall, its tip foremost and aimed at the opening.
"""

from __future__ import annotations

import math

import numpy as np

from vofabrik.errors import InvalidInputError
from vofabrik.robot.model import Robot
from vofabrik.scene.scene import Scene, start_clearance

#: Smallest distance between non-adjacent links of a coiled start [m].
COIL_SELF_CLEARANCE = 0.03


#: A coiled start lies within this distance of the x axis in y and in z [m] (a compact coil,
#: in front of the wall's 0.6 m half width).
COIL_SPAN = 0.5


#: How close a coiled start's joints come to their limits [rad].
LIMIT_GAP = 0.08


def _self_clearance(robot: Robot, q: np.ndarray) -> float:
    """Smallest distance between the arm's non-adjacent links at ``q`` [m]."""
    probe = Scene(robot=robot, start=q, goals=np.zeros((1, 3)))
    return start_clearance(probe)[0]


def _rotations(axis: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Homogeneous rotations about unit ``axis`` by each angle of ``theta`` ``(...)``,
    ``(..., 4, 4)`` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    c, s = np.cos(theta)[..., None, None], np.sin(theta)[..., None, None]
    r = np.zeros((*np.shape(theta), 4, 4))
    r[..., :3, :3] = np.eye(3) + s * k + (1.0 - c) * (k @ k)
    r[..., 3, 3] = 1.0
    return r


def _frames(robot: Robot, qs: np.ndarray, start: int = 0, frame: np.ndarray | None = None):
    """Link frames of configurations ``qs`` ``(..., n)``: ``(..., n + 2 - start, 4, 4)``.

    Frame ``j + 1`` is joint ``j``'s child link, the last one the tip; from joint ``start`` on,
    given the frame before it (``frame``, default the base's identity). Plain numpy: a batch in
    one thread costs less here than the compiled, parallel forward kinematics.
    """
    t = np.broadcast_to(np.eye(4) if frame is None else frame, (*qs.shape[:-1], 4, 4))
    out = [t]
    for j in range(start, robot.n_joints):
        t = t @ robot.origins[j] @ _rotations(robot.axes[j], qs[..., j])
        out.append(t)
    out.append(t @ robot.origins[-1])
    return np.stack(out, axis=-3)


def _aim_tail(robot: Robot, qs: np.ndarray, top: np.ndarray, tail: int) -> np.ndarray:
    """``qs`` ``(m, n)`` with the last ``tail`` joints turned, one at a time, to point the last
    link along +x: each joint takes the best of 21 values in ``[-top, top]``; two passes."""
    qs = qs.copy()
    n = robot.n_joints
    for _ in range(2):
        for j in range(n - tail, n):
            before = _frames(robot, qs)[:, j]
            cand = np.linspace(-top[j], top[j], 21)
            trial = np.repeat(qs[:, None, :], len(cand), axis=1)
            trial[:, :, j] = cand
            f = _frames(robot, trial, j, before[:, None])
            d = f[..., -1, :3, 3] - f[..., -2, :3, 3]
            best = np.argmax(d[..., 0] / np.linalg.norm(d, axis=-1), axis=1)
            qs[:, j] = cand[best]
    return qs


def coil_start(
    robot: Robot,
    rng: np.random.Generator,
    tip_x: tuple[float, float],
    off_centre: float,
    tries: int,
) -> np.ndarray:
    """A compact coil with its tip foremost, pointing along +x, at ``x`` within ``tip_x``.

    Most joints sit :data:`LIMIT_GAP` from a limit, most of them turning the same way (a coil);
    the last four aim the tip. Accepted when: no joint behind the base plane, none farther than
    :data:`COIL_SPAN` from the axis in y or z, the tip ahead of every joint by 3 cm, the last
    link within 14° of +x, the tip within ``off_centre`` of the axis, and non-adjacent links
    :data:`COIL_SELF_CLEARANCE` apart. Candidates are drawn in
    batches of 256 and the first that passes, in drawing order, is taken.
    """
    n = robot.n_joints
    top = np.maximum(robot.upper - LIMIT_GAP, 0.0)
    tail = min(4, n - 2)
    body = n - tail
    batch = 256
    for _ in range(max(1, math.ceil(tries / batch))):
        sign = np.where(rng.random((batch, 1)) < 0.5, 1.0, -1.0)
        full = rng.random((batch, body)) < 0.7
        flip = np.where(rng.random((batch, body)) < 0.15, -1.0, 1.0)
        qs = rng.uniform(-1.0, 1.0, (batch, n)) * top
        qs[:, :body] = np.where(full, sign * flip * top[:body], qs[:, :body])
        qs[:, body:] = 0.0
        p = _frames(robot, qs)[:, 1:, :3, 3]
        keep = p[:, : body + 1, 0].min(axis=1) >= 0.0
        qs = _aim_tail(robot, qs[keep], top, tail)
        p = _frames(robot, qs)[:, 1:, :3, 3]
        d = p[:, -1] - p[:, -2]
        ok = (
            (p[:, :, 0].min(axis=1) >= 0.0)
            & (p[:, -1, 0] >= tip_x[0])
            & (p[:, -1, 0] <= tip_x[1])
            & (p[:, :-1, 0].max(axis=1) <= p[:, -1, 0] - 0.03)
            & (d[:, 0] >= math.cos(math.radians(14.0)) * np.linalg.norm(d, axis=1))
            & (np.abs(p[:, -1, 1:]).max(axis=1) <= off_centre)
            & (np.abs(p[:, :, 1:]).max(axis=(1, 2)) <= COIL_SPAN)
        )
        for q in qs[ok]:
            q = np.round(q, 10)
            if _self_clearance(robot, q) >= COIL_SELF_CLEARANCE:
                return q
    raise InvalidInputError(
        "tries", tries, "no coiled start found in this many tries; try another seed or snake"
    )


def coil_self_clearance(scene: Scene) -> float:
    """Smallest distance between non-adjacent links at the scene's start [m]."""
    return _self_clearance(scene.robot, scene.start)
