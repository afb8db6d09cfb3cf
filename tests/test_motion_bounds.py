"""The motion check's per-capsule bounds against sampled motions of random arms."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import vofabrik
from vofabrik.robot import kinematics
from vofabrik.safety import configuration as safety
from vofabrik.safety import motion_bounds


def _arms():
    rng = np.random.default_rng(7)
    yield vofabrik.robots.float_arm()
    yield vofabrik.Robot.from_urdf(Path(__file__).parent / "data" / "tilted.urdf")
    for n in (3, 8, 13):
        yield vofabrik.robots.snake(n, link_length=float(rng.uniform(0.05, 0.3)))


def _ends(arm, q):
    f = arm.frames(q)
    c = arm.capsules
    return kinematics.transform_points(f, c.frame, c.a), kinematics.transform_points(
        f, c.frame, c.b
    )


@pytest.mark.parametrize("arm", list(_arms()), ids=lambda a: a.name)
def test_capsule_bounds_cover_every_sampled_displacement(arm):
    rng = np.random.default_rng(1)
    lo = np.where(np.isfinite(arm.lower), arm.lower, -np.pi)
    hi = np.where(np.isfinite(arm.upper), arm.upper, np.pi)
    c = arm.capsules
    for _ in range(30):
        q0 = rng.uniform(lo, hi)
        q1 = np.clip(q0 + rng.normal(0.0, 0.3, arm.n_joints), lo, hi)
        bnd = motion_bounds.capsule_motion_bounds(arm.origins, c.frame, c.a, c.b, q0, q1)
        a0, b0 = _ends(arm, q0)
        for u in np.linspace(0.0, 1.0, 21):
            a, b = _ends(arm, q0 + u * (q1 - q0))
            moved = np.maximum(np.linalg.norm(a - a0, axis=1), np.linalg.norm(b - b0, axis=1))
            assert np.all(moved <= bnd + 1e-12)


def _clearance_all_pairs(arm, q, centers, radii):
    """Brute-force reference of :func:`safety.clearance`: every pair, no pruning."""
    from vofabrik.geometry.distance import point_segment, segment_segment

    a, b = _ends(arm, q)
    c = arm.capsules
    best = (np.inf, -1, -1, -1)
    for i in range(len(c.radius)):
        for k in range(len(radii)):
            d = point_segment(centers[k], a[i], b[i]) - c.radius[i] - radii[k]
            if d < best[0]:
                best = (d, 0, i, k)
        for k in range(i + 1, len(c.radius)):
            if abs(c.frame[k] - c.frame[i]) > 1:
                d = segment_segment(a[i], b[i], a[k], b[k]) - c.radius[i] - c.radius[k]
                if d < best[0]:
                    best = (d, 1, i, k)
    return best


@pytest.mark.parametrize("arm", list(_arms()), ids=lambda a: a.name)
def test_pruned_clearance_equals_all_pairs(arm):
    """The bounding-sphere pruning of capsule pairs changes neither the value nor the pair,
    also in folded poses where the arm is closest to itself."""
    rng = np.random.default_rng(3)
    lo = np.where(np.isfinite(arm.lower), arm.lower, -np.pi)
    hi = np.where(np.isfinite(arm.upper), arm.upper, np.pi)
    c = arm.capsules
    for _ in range(20):
        q = rng.uniform(lo, hi)
        centers = rng.normal(0.0, 0.5, (30, 3))
        radii = rng.uniform(0.01, 0.1, 30)
        for cs, rs in ((centers, radii), (centers[:0], radii[:0])):
            got = safety.clearance(
                arm.origins,
                arm.axes,
                c.frame,
                c.a,
                c.b,
                c.radius,
                arm.self_check,
                q,
                cs,
                rs,
                np.inf,
            )
            assert tuple(got) == _clearance_all_pairs(arm, q, cs, rs)
