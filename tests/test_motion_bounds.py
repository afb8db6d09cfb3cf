"""The motion check's per-capsule bounds against sampled motions of random arms."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import vofabrik
from vofabrik import safety
from vofabrik.robot import kinematics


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
        bnd = safety.capsule_motion_bounds(arm.origins, c.frame, c.a, c.b, q0, q1)
        a0, b0 = _ends(arm, q0)
        for u in np.linspace(0.0, 1.0, 21):
            a, b = _ends(arm, q0 + u * (q1 - q0))
            moved = np.maximum(np.linalg.norm(a - a0, axis=1), np.linalg.norm(b - b0, axis=1))
            assert np.all(moved <= bnd + 1e-12)
