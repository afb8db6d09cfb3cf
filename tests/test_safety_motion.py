"""The motion check (:mod:`vofabrik.safety.motion`): its bounds sampled, its verdicts against FCL.

The property test plans nothing: it draws random arms, motions and spheres (seeded), asks the
check, and for every motion it accepts samples the motion densely with FCL (through Pinocchio's
kinematics, sharing no code with the solver) and asserts the guarantee of ``motion_clearance``:
each pair keeps ``need - resolution / 2`` all along (``margin`` for a pair less than ``need``
clear at the start), and the end is ``need`` clear.
"""

from __future__ import annotations

import numpy as np
import pytest

import vofabrik
from vofabrik.robot import kinematics
from vofabrik.safety import motion as motion_check
from vofabrik.safety import motion_bounds
from vofabrik.scene import Scene, Sphere

coal = pytest.importorskip("coal")
pin = pytest.importorskip("pinocchio")

from vofabrik.safety import fcl_models  # noqa: E402  (needs coal and pinocchio)

RES = 0.002
SAMPLES = 200


def _arms(rng):
    for _ in range(6):
        n = int(rng.integers(3, 8))
        yield vofabrik.robots.snake(
            n,
            link_length=float(rng.uniform(0.06, 0.25)),
            link_radius=float(rng.uniform(0.01, 0.04)),
        )
    yield vofabrik.robots.float_arm()


def _ends(arm, q):
    f = arm.frames(q)
    c = arm.capsules
    return kinematics.transform_points(f, c.frame, c.a), kinematics.transform_points(
        f, c.frame, c.b
    )


def _motions(arm, rng, count):
    lo = np.where(np.isfinite(arm.lower), arm.lower, -np.pi)
    hi = np.where(np.isfinite(arm.upper), arm.upper, np.pi)
    for _ in range(count):
        q0 = rng.uniform(0.6 * lo, 0.6 * hi)
        sigma = float(rng.choice([0.01, 0.05, 0.15, 0.4]))
        q1 = np.clip(q0 + rng.normal(0.0, sigma, arm.n_joints), lo, hi)
        yield q0, q1


def _sphere_near(arm, q, gap, rng, velocity):
    """A sphere ``gap`` [m] from a random capsule's surface at ``q`` (off a point of its axis,
    perpendicular to it: the gap is exact up to rounding)."""
    a, b = _ends(arm, q)
    r = arm.capsules.radius
    i = int(rng.integers(len(r)))
    x = a[i] + rng.uniform() * (b[i] - a[i])
    axis = b[i] - a[i]
    d = rng.normal(size=3)
    if np.linalg.norm(axis) > 0:
        d -= (d @ axis) / (axis @ axis) * axis
    d /= np.linalg.norm(d)
    rad = float(rng.uniform(0.02, 0.12))
    return Sphere(x + d * (r[i] + gap + rad), rad, velocity)


def _spheres(arm, q0, q1, margin, rng):
    """Spheres about the arm: the first at the start's margin (1e-12 m above it) or in the band
    above it, or grazing the arm part way along the motion at about ``need - RES / 2``, the others
    2 mm to 5 cm beyond the margin at the start; some moving."""
    out = []
    for n in range(int(rng.integers(1, 6))):
        v = rng.normal(0.0, 0.08, 3) if rng.uniform() < 0.3 else np.zeros(3)
        kind = rng.uniform() if n == 0 else 1.0
        if kind < 0.25:
            gap = margin + float(rng.choice([1e-12, rng.uniform(0.0, RES)]))
            out.append(_sphere_near(arm, q0, gap, rng, v))
        elif kind < 0.75:
            u = float(rng.uniform(0.25, 0.75))  # where along the motion, at time 0.3 + 0.2 u
            gap = margin + RES / 2 + float(rng.uniform(-0.0005, 0.001))
            sphere = _sphere_near(arm, q0 + u * (q1 - q0), gap, rng, v)
            out.append(Sphere(sphere.center - (0.3 + 0.2 * u) * v, sphere.radius, v))
        else:
            out.append(_sphere_near(arm, q0, margin + float(rng.uniform(RES, 0.05)), rng, v))
    return out


class _Fcl:
    """Per-pair FCL distances of a scene's arm (Pinocchio kinematics) and spheres."""

    def __init__(self, scene: Scene):
        self.arm = fcl_models.FclArm(coal, pin, scene)
        self.frames = np.array(self.arm.frame_of)
        self.geoms = [self.arm.geom.geometryObjects[o].geometry for o in self.arm.objects]
        self.spheres = [
            (coal.Sphere(float(s.radius)), s.center, s.velocity) for s in scene.obstacles
        ]
        g = len(self.geoms)
        self.self_pairs = [
            (i, k)
            for i in range(g)
            for k in range(i + 1, g)
            if abs(self.frames[i] - self.frames[k]) >= 2
        ]

    def distances(self, q: np.ndarray, t: float) -> np.ndarray:
        """Every pair's distance [m]: each link to each sphere, then the link pairs."""
        self.arm.set(q)
        place = self.arm.placements()
        req, out = coal.DistanceRequest(), []
        for gi, (R, p) in enumerate(place):
            for shape, c, v in self.spheres:
                tf = coal.Transform3s(np.eye(3), c + t * v)
                g_tf = coal.Transform3s(R, p)
                out.append(
                    coal.distance(self.geoms[gi], g_tf, shape, tf, req, coal.DistanceResult())
                )
        for i, k in self.self_pairs:
            (Ri, pi), (Rk, pk) = place[i], place[k]
            out.append(
                coal.distance(
                    self.geoms[i],
                    coal.Transform3s(Ri, pi),
                    self.geoms[k],
                    coal.Transform3s(Rk, pk),
                    req,
                    coal.DistanceResult(),
                )
            )
        return np.array(out)


def _check(arm, q0, q1, spheres, margin, t0=0.3, duration=0.2):
    c = arm.capsules
    centres = np.array([s.center for s in spheres]).reshape(-1, 3)
    radii = np.array([s.radius for s in spheres])
    vel = np.array([s.velocity for s in spheres]).reshape(-1, 3)
    return motion_check.motion_clearance(
        arm.origins, arm.axes, c.frame, c.a, c.b, c.radius, arm.self_check, q0, q1, t0,
        t0 + duration,
        centres, radii, vel, RES, margin + RES, margin,
    )  # fmt: skip


def test_accepted_motions_keep_the_floor_under_dense_fcl_sampling():
    rng = np.random.default_rng(20261214)
    tally = {"accepted": 0, "rejected": 0, "band": 0, "close": 0}
    tol = 1e-7  # FCL's and our rounding
    for arm in _arms(rng):
        count = 4 if arm.n_joints > 10 else 16
        for q0, q1 in _motions(arm, rng, count):
            margin = float(rng.choice([0.0, 0.01]))
            spheres = _spheres(arm, q0, q1, margin, rng)
            ok, figure, _ = _check(arm, q0, q1, spheres, margin)
            if not ok:
                tally["rejected"] += 1
                continue
            tally["accepted"] += 1
            need = margin + RES
            scene = Scene(arm, q0, [arm.tip(q0)], tuple(spheres), margin=margin)
            fcl = _Fcl(scene)
            d0 = fcl.distances(q0, 0.3)
            band = d0 < need + tol
            floor = np.where(band, margin, need - RES / 2)
            tally["band"] += int(band.any())
            # the start is one of the checked configurations; the figure is exact below `need`
            assert min(figure, need) <= d0.min() + tol
            assert figure >= (margin if band.any() else need) - tol
            lowest = np.inf
            for u in np.linspace(0.0, 1.0, SAMPLES + 1):
                d = fcl.distances(q0 + u * (q1 - q0), 0.3 + 0.2 * u)
                assert np.all(d >= floor - tol), (arm.name, u, (d - floor).min())
                lowest = min(lowest, float((d - floor).min()))
            assert np.all(fcl.distances(q1, 0.5) >= need - tol)
            tally["close"] += int(lowest < 0.001)
    # the draws exercise the check: accepted and rejected motions, starts in the band, and
    # accepted motions that pass within 1 mm of their floor
    assert tally["accepted"] >= 15 and tally["rejected"] >= 10, tally
    assert tally["band"] >= 3 and tally["close"] >= 5, tally


def test_the_check_rejects_a_motion_through_a_sphere():
    arm = vofabrik.robots.snake(4, link_length=0.15, link_radius=0.02)
    q0, q1 = np.zeros(4), np.array([0.6, 0.0, 0.0, 0.0])
    a, b = _ends(arm, 0.5 * (q0 + q1))
    sphere = Sphere(0.5 * (a[2] + b[2]), 0.01)  # where link 2 passes half way
    ok, figure, _ = _check(arm, q0, q1, [sphere], 0.01)
    assert not ok and figure < 0.012


def test_a_start_exactly_at_the_margin_can_move_straight_away():
    arm = vofabrik.robots.snake(3, link_length=0.125, link_radius=0.03125)
    margin = 0.015625
    # a sphere exactly `margin` above the middle of link 1; joint 0 turns the arm away from it
    sphere = Sphere([0.1875, 0.03125 + margin + 0.0625, 0.0], 0.0625)
    ok, figure, _ = _check(arm, np.zeros(3), np.array([-0.05, 0.0, 0.0]), [sphere], margin)
    assert ok and figure == margin
    ok, _, _ = _check(arm, np.zeros(3), np.array([0.05, 0.0, 0.0]), [sphere], margin)
    assert not ok  # towards it


def _in_frame(arm, q, f):
    """The capsules' end points ``(m, 2, 3)`` in frame ``f``'s coordinates at ``q``."""
    inv = np.linalg.inv(arm.frames(q)[f])
    a, b = _ends(arm, q)
    return np.stack([a @ inv[:3, :3].T + inv[:3, 3], b @ inv[:3, :3].T + inv[:3, 3]], 1)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_second_order_bounds_cover_sampled_motions(seed):
    """Velocities against finite differences; the first-order table, the acceleration table
    and the speed at a point plus the acceleration bound against sampled motions, relative to
    every frame below the capsule's."""
    rng = np.random.default_rng(seed)
    for arm in _arms(rng):
        c = arm.capsules
        lo = np.where(np.isfinite(arm.lower), arm.lower, -np.pi)
        hi = np.where(np.isfinite(arm.upper), arm.upper, np.pi)
        q0 = rng.uniform(lo, hi)
        q1 = np.clip(q0 + rng.normal(0.0, 0.4, arm.n_joints), lo, hi)
        dq = q1 - q0
        tab = motion_bounds.capsule_motion_table(arm.origins, c.frame, c.a, c.b, q0, q1)
        acc = motion_bounds.capsule_accel_table(arm.origins, c.frame, c.a, c.b, q0, q1)

        for u0 in (0.0, 0.37):
            F = arm.frames(q0 + u0 * dq)
            a, b = _ends(arm, q0 + u0 * dq)
            vel, rel = motion_bounds.endpoint_velocities(F, arm.axes, c.frame, a, b, dq)
            eps = 1e-6
            a2, b2 = _ends(arm, q0 + (u0 + eps) * dq)
            a1, b1 = _ends(arm, q0 + (u0 - eps) * dq)
            np.testing.assert_allclose(vel[:, 0], (a2 - a1) / (2 * eps), atol=1e-6)
            np.testing.assert_allclose(vel[:, 1], (b2 - b1) / (2 * eps), atol=1e-6)
            for f in range(arm.n_joints + 1):
                below = c.frame > f  # capsules that joints f.. move relative to frame f
                base = _in_frame(arm, q0 + u0 * dq, f)
                for h in (0.05, 0.3, 1.0 - u0):
                    moved = _in_frame(arm, q0 + (u0 + h) * dq, f) - base
                    moved = np.linalg.norm(moved, axis=2).max(axis=1)
                    first = tab[:, f] * h
                    second = rel[:, f] * h + acc[:, f] * h * h / 2
                    assert np.all(moved[below] <= first[below] + 1e-12)
                    assert np.all(moved[below] <= second[below] + 1e-12)
