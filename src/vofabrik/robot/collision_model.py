"""The arm's collision geometry as flat arrays for the compiled solver and checks."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vofabrik.geometry.cover import segment_spheres
from vofabrik.robot.model import Robot

POINT = 0
SEGMENT = 1


@dataclass(frozen=True, eq=False)
class CollisionModel:
    """Link geometry of a robot, grouped by frame (see :mod:`vofabrik.robot.kinematics`).

    Attributes:
        item_start: Offsets ``(n + 3,)``: the interval items of frame ``f`` are
            ``item_start[f]:item_start[f + 1]``.
        item_kind: ``POINT`` (a sphere of the link) or ``SEGMENT`` (a capsule from the joint's
            pivot), ``(k,)``.
        item_vec: Sphere centre, or the segment's unit direction, in the frame ``(k, 3)``.
        item_len: Segment length [m] (0 for points) ``(k,)``.
        item_rho: Radius [m] ``(k,)``.
        cover_start: Offsets ``(n + 3,)`` into the cover spheres, by frame.
        cover_local: Centres of spheres covering each link's capsules, in its frame ``(c, 3)``.
        cover_r: Their radii [m] ``(c,)``.
        reach: Bound on the distance from joint ``j``'s origin to any point of the links it
            moves [m], ``(n,)``.
        extent: Bound on the distance from joint ``j``'s origin to any point of its own child
            link [m], ``(n,)``.
        tip_radius: Radius of the geometry at the tip [m] (the largest capsule of the last
            frame, 0 when it has none).
        link_radius: Largest radius of joint ``j``'s child link geometry [m], ``(n,)``.
        item_capsule: The capsule (of ``Robot.capsules``) each item comes from, ``(k,)``.
        cover_capsule: The capsule each cover sphere comes from, ``(c,)``.
        cover_check: ``cover_check[it, i]``: whether item ``it`` is tested against cover
            sphere ``i`` in the IK's self-avoidance, ``(k, c)`` bool: ``Robot.self_check`` of
            their capsules (the IK tests an item of frame ``f`` against the covers of frames
            ``0 .. f - 2`` only).
    """

    item_start: np.ndarray
    item_kind: np.ndarray
    item_vec: np.ndarray
    item_len: np.ndarray
    item_rho: np.ndarray
    cover_start: np.ndarray
    cover_local: np.ndarray
    cover_r: np.ndarray
    reach: np.ndarray
    extent: np.ndarray
    tip_radius: float
    link_radius: np.ndarray
    item_capsule: np.ndarray
    cover_capsule: np.ndarray
    cover_check: np.ndarray

    @classmethod
    def from_robot(cls, robot: Robot, spacing: float = 0.03) -> CollisionModel:
        """Build the tables; ``spacing`` [m] is the largest gap between cover spheres."""
        n = robot.n_joints
        caps = robot.capsules
        nframes = n + 2
        items: list[list[tuple[int, np.ndarray, float, float]]] = [[] for _ in range(nframes)]
        covers: list[list[tuple[np.ndarray, float]]] = [[] for _ in range(nframes)]
        item_cap: list[list[int]] = [[] for _ in range(nframes)]
        cover_cap: list[list[int]] = [[] for _ in range(nframes)]
        for i in range(len(caps)):
            f = int(caps.frame[i])
            a, b, r = caps.a[i], caps.b[i], float(caps.radius[i])
            centres, radii = segment_spheres(a, b, r, spacing)
            covers[f].extend(zip(centres, radii))
            cover_cap[f].extend([i] * len(radii))
            na, nb = np.linalg.norm(a), np.linalg.norm(b)
            if min(na, nb) < 1e-9 and max(na, nb) > 1e-9:
                end = b if na < 1e-9 else a
                length = float(np.linalg.norm(end))
                items[f].append((SEGMENT, end / length, length, r))
                item_cap[f].append(i)
            else:
                items[f].extend((POINT, c, 0.0, float(rr)) for c, rr in zip(centres, radii))
                item_cap[f].extend([i] * len(radii))
        item_start = np.zeros(nframes + 1, dtype=np.int64)
        cover_start = np.zeros(nframes + 1, dtype=np.int64)
        for f in range(nframes):
            item_start[f + 1] = item_start[f] + len(items[f])
            cover_start[f + 1] = cover_start[f] + len(covers[f])
        flat = [it for group in items for it in group]
        cflat = [c for group in covers for c in group]
        lengths = np.linalg.norm(robot.origins[1:, :3, 3], axis=1)
        far = 0.0
        if len(caps):
            far = float(
                np.max(
                    np.maximum(np.linalg.norm(caps.a, axis=1), np.linalg.norm(caps.b, axis=1))
                    + caps.radius
                )
            )
        reach = np.array([lengths[j:].sum() + far for j in range(n)])
        extent = np.zeros(n)
        link_radius = np.zeros(n)
        for j in range(n):
            f = j + 1
            for kind, vec, length, rho in items[f]:
                d = length if kind == SEGMENT else float(np.linalg.norm(vec))
                extent[j] = max(extent[j], d + rho)
                link_radius[j] = max(link_radius[j], rho)
        last = caps.frame == n
        last |= caps.frame == n + 1
        tip_radius = float(caps.radius[last].max()) if np.any(last) else 0.0
        item_capsule = np.array([c for group in item_cap for c in group], dtype=np.int64)
        cover_capsule = np.array([c for group in cover_cap for c in group], dtype=np.int64)
        cover_check = np.ascontiguousarray(robot.self_check[np.ix_(item_capsule, cover_capsule)])
        return cls(
            item_start=item_start,
            item_kind=np.array([it[0] for it in flat], dtype=np.int64),
            item_vec=np.array([it[1] for it in flat], dtype=np.float64).reshape(-1, 3),
            item_len=np.array([it[2] for it in flat], dtype=np.float64),
            item_rho=np.array([it[3] for it in flat], dtype=np.float64),
            cover_start=cover_start,
            cover_local=np.array([c[0] for c in cflat], dtype=np.float64).reshape(-1, 3),
            cover_r=np.array([c[1] for c in cflat], dtype=np.float64),
            reach=reach,
            extent=extent,
            tip_radius=tip_radius,
            link_radius=link_radius,
            item_capsule=item_capsule,
            cover_capsule=cover_capsule,
            cover_check=cover_check,
        )
