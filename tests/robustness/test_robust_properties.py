"""Property-based: random snakes, starts, spheres and goals; every trajectory keeps every promise.

For each generated scene: the joint limits hold exactly; the independent FCL check finds nothing
closer than the margin at any point or sub-step (moving spheres at their time); the tip moves at
most ``max_speed × time_step`` (plus ``tally.TIP_TOLERANCE``) per step; planning twice gives the
same output bit for bit. See ``strategies.py`` for how the scenes are made.
"""

from __future__ import annotations

import numpy as np
import pytest
import strategies as S
import tally
from hypothesis import example, given

pytest.importorskip("coal")
pytest.importorskip("pinocchio")


@S.examples(100)
@given(S.scenes(max_joints=12, max_spheres=4, max_goals=2, max_steps=10))
def test_small_snakes_keep_every_promise(case: S.SceneCase):
    tally.verify_case(case)


@S.examples(30)
@given(S.scenes(min_joints=12, max_joints=24, max_spheres=3, max_goals=1, max_steps=6))
def test_medium_snakes_keep_every_promise(case: S.SceneCase):
    tally.verify_case(case, twice=False)


@S.examples(4 if not S.SOAK else 1)
@given(S.scenes(min_joints=40, max_joints=60, max_spheres=2, max_goals=1, max_steps=3))
def test_long_snakes_keep_every_promise(case: S.SceneCase):
    tally.verify_case(case, twice=False)


@S.examples(50)
@given(S.scenes(max_joints=10, max_spheres=6, max_goals=1, max_steps=10, moving=True))
@example(S.regression("tip-overshoot-moving-sphere"))  # found here; see test_robust_regressions
def test_crowded_scenes_keep_every_promise(case: S.SceneCase):
    tally.verify_case(case, twice=False)


def test_the_generator_makes_valid_varied_scenes():
    """The strategies do what they claim: in-limit starts clear by the margin, varied snakes."""
    from hypothesis import HealthCheck, settings
    from hypothesis import strategies as st

    from vofabrik.scene.scene import start_clearance

    seen: list[S.SceneCase] = []

    @settings(
        max_examples=40,
        derandomize=True,
        database=None,
        deadline=None,
        suppress_health_check=list(HealthCheck),
    )
    @given(S.scenes(max_joints=60), st.none())
    def collect(case: S.SceneCase, _: None) -> None:
        seen.append(case)

    collect()
    assert len(seen) == 40
    sizes = {c.scene.robot.n_joints for c in seen}
    assert min(sizes) <= 6 and max(sizes) >= 30
    assert any(len(c.scene.obstacles) for c in seen)
    assert any(np.any(c.scene.spheres.moving) for c in seen)
    assert any(np.isinf(c.scene.robot.lower).any() for c in seen)  # continuous joints
    for c in seen:
        s = c.scene
        assert s.robot.within_limits(s.start)
        assert start_clearance(s)[0] >= s.margin
        assert 3 <= s.robot.n_joints <= 60
