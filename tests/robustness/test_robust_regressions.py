"""Failures found by the property tests, kept: each case lives in regressions/NAME.json.

Every kept case must keep the safety promises (limits, FCL clearance, determinism); the ones that
show a still-open planner bug also have an xfail test for the broken promise.
"""

from __future__ import annotations

import numpy as np
import pytest
import strategies as S
import tally

import vofabrik

pytest.importorskip("coal")
pytest.importorskip("pinocchio")

CASES = sorted(p.stem for p in S.REGRESSIONS.glob("*.json"))


def test_there_are_regression_cases():
    assert "tip-overshoot-moving-sphere" in CASES


@pytest.mark.parametrize("name", CASES)
def test_regression_case_keeps_the_safety_promises(name):
    tally.verify_case(S.regression(name))


def test_regression_case_rebuilds_exactly():
    case = S.regression("tip-overshoot-moving-sphere")
    again = S.case_from_dict(S.case_to_dict(case))
    assert again.scene.robot.urdf == case.scene.robot.urdf
    assert again.scene.start.tobytes() == case.scene.start.tobytes()
    assert again.scene.goals.tobytes() == case.scene.goals.tobytes()


def test_tip_never_outruns_max_speed_with_a_moving_sphere():
    scene = S.regression("tip-overshoot-moving-sphere").scene
    traj = vofabrik.plan(scene)
    tips = scene.robot.forward_kinematics(traj.positions)[:, -1]
    moves = np.linalg.norm(np.diff(tips, axis=0), axis=1)
    assert moves.max() <= scene.max_speed * scene.time_step + scene.tolerance
