"""Counts for docs/reliability.md, and the checks every planned trajectory goes through.

The robustness tests call :func:`verify_plan` (plan, check everything, count) and
:func:`bad_input` / :func:`crash` for the input suites. ``reliability.py`` prints the counts as the
table; a plain ``pytest`` run only collects them.
"""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np

import vofabrik
from vofabrik import Trajectory
from vofabrik.scene import Scene

#: Everything counted in this process (module-global, read by reliability.py).
COUNTS: Counter[str] = Counter()
#: Largest values seen (tip overshoot per step, ...).
PEAKS: dict[str, float] = {}
#: The tip may overshoot the step ``max_speed × time_step`` by the scene's ``tolerance`` [m] (the
#: issue's bound: the IK's landing error, which the planner bounds by that tolerance). Kept for
#: scenes without one.
TIP_TOLERANCE = 1e-3
#: Whether the tip's bound is waived (counted, not failed). It was, while the planner let the tip
#: outrun max_speed (regression ``tip-overshoot-moving-sphere``, fixed in b4b2c02); set it back to
#: True only with an xfail test that shows the bug.
TIP_BOUND_KNOWN_BROKEN = False
#: Where failing generated cases are saved (copy one to regressions/ to keep it).
FAILURES = Path(__file__).resolve().parents[2] / "out" / "robustness" / "failures"


def add(key: str, n: int = 1) -> None:
    COUNTS[key] += n


def peak(key: str, value: float) -> None:
    PEAKS[key] = max(PEAKS.get(key, -np.inf), float(value))


class Violation(AssertionError):
    """A broken promise in a planned trajectory."""


def _steps_equal(a: Trajectory, b: Trajectory) -> bool:
    strip = [replace(s, compute_time=0.0) for s in a.steps]
    strip_b = [replace(s, compute_time=0.0) for s in b.steps]
    return strip == strip_b


def problems(
    scene: Scene, traj: Trajectory, *, count: bool = True, tip_known: bool = True
) -> list[str]:
    """Every broken promise of ``traj`` in ``scene`` (empty when it keeps them all).

    Checks: shape (one point per step plus the start, the start first, a record per goal unless
    partial), the joint limits exactly, the tip's step bound, and the independent FCL check (every
    point and sub-step clear by the margin, velocity limits, timing). An unreached goal is an
    outcome, not a violation. ``tip_known``: let :data:`TIP_BOUND_KNOWN_BROKEN` waive the tip's
    bound.
    """
    out: list[str] = []
    robot = scene.robot
    q = traj.positions
    if len(q) != len(traj.steps) + 1 or len(traj.times) != len(q):
        out.append(f"shape: {len(q)} points, {len(traj.times)} times, {len(traj.steps)} steps")
    if not traj.partial and len(traj.goals) != len(scene.goals):
        out.append(f"{len(traj.goals)} goal records for {len(scene.goals)} goals")
    if not np.array_equal(q[0], scene.start):
        out.append("the first point is not the start")
    low = np.argwhere(q < robot.lower)
    high = np.argwhere(q > robot.upper)
    for k, j in [*low[:3], *high[:3]]:
        out.append(
            f"limit: point {k} joint {robot.joint_names[j]} = {q[k, j]!r} outside "
            f"[{robot.lower[j]!r}, {robot.upper[j]!r}]"
        )
    if len(q) > 1:
        tips = robot.forward_kinematics(q)[:, -1]
        moves = np.linalg.norm(np.diff(tips, axis=0), axis=1)
        bound = scene.max_speed * scene.time_step
        over = moves - bound
        if count:
            add("tip_steps_checked", len(moves))
            peak("tip_overshoot_m", float(over.max()))
        slack = float(getattr(scene, "tolerance", TIP_TOLERANCE))
        bad = np.flatnonzero(over > slack)
        if count:
            add("tip_overshoot_steps", len(bad))
        if not (TIP_BOUND_KNOWN_BROKEN and tip_known):
            for k in bad[:3]:
                out.append(f"tip step {k + 1} moved {moves[k]:.6f} m > {bound} m + {slack}")
    report = vofabrik.check(scene, traj)
    if count:
        add("trajectories_checked")
        add("points_checked", report.points)
        add("substeps_checked", report.samples - report.points)
        add("fcl_distance_queries", report.distance_queries)
    for v in report.violations:
        if v.kind.value != "goal":
            out.append(f"FCL check: {v.kind.value} at {v.at:g}: {v.detail}")
    for g, rec in zip(report.goals_reached, traj.goals):
        if rec.status is vofabrik.GoalStatus.REACHED and not g:
            out.append(f"goal {rec.position} claimed reached, the check disagrees")
    if count:
        add("violations", len(out))
    return out


def verify_plan(scene: Scene, *, twice: bool = True) -> Trajectory:
    """Plan ``scene`` (twice when ``twice``), check everything; raise :class:`Violation`."""
    try:
        traj = vofabrik.plan(scene)
    except Exception as exc:  # a valid scene must plan: any exception here is a crash
        raise crash(f"plan() raised {type(exc).__name__}: {exc}") from exc
    add("scenes_planned")
    found = problems(scene, traj)
    if twice:
        again = vofabrik.plan(scene)
        add("determinism_reruns")
        same = (
            traj.positions.tobytes() == again.positions.tobytes()
            and traj.times.tobytes() == again.times.tobytes()
            and traj.goals == again.goals
            and _steps_equal(traj, again)
            and traj.partial == again.partial
        )
        if not same:
            add("violations")
            found.append("planning twice gave different trajectories")
    if found:
        raise Violation("\n".join(found))
    return traj


def verify_case(case, *, twice: bool = True) -> Trajectory:
    """:func:`verify_plan` of a generated case; a failing case is saved under out/robustness/."""
    add("generated_scenes")
    try:
        return verify_plan(case.scene, twice=twice)
    except Violation as exc:
        path = _save(case)
        raise Violation(f"{exc}\nthe case: {path}") from None


def _save(case) -> Path:
    import strategies

    data = json.dumps(strategies.case_to_dict(case), indent=1)
    FAILURES.mkdir(parents=True, exist_ok=True)
    path = FAILURES / f"case-{hashlib.sha1(data.encode()).hexdigest()[:10]}.json"
    path.write_text(data, encoding="utf-8")
    return path


def bad_input(kind: str) -> None:
    add("bad_inputs")
    add(f"bad_inputs_{kind}")


def crash(detail: str) -> AssertionError:
    """Count a crash (a traceback where a clear error was due) and return the failure."""
    add("crashes")
    return AssertionError(detail)
