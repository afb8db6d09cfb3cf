"""The built-in cavity scene: the paper's experiment, laid out for our Float Arm model.

A wall with a square opening stands across the arm's axis; behind it is a closed box-shaped
cavity. The straight (``extended``) arm is already threaded through the opening with its tip in
the cavity; the ``wrapped`` arm is coiled by its base, in front of the wall. All dimensions in
metres, base frame (the arm's base at the origin, extended along +x, z up).
"""

from __future__ import annotations

import numpy as np

from vofabrik.robot.robots import float_arm
from vofabrik.scene.obstacles import Box
from vofabrik.scene.scene import Scene

#: Front wall: x from WALL_X to WALL_X + WALL_T.
WALL_X = 1.40
WALL_T = 0.04
#: Half side of the square opening, centred on the arm's axis.
OPENING = 0.15
#: Cavity interior: x up to BACK_X, |y|, |z| up to HALF.
BACK_X = 3.04
HALF = 0.5
#: Cover cells: fine on the wall with the opening, coarse elsewhere.
FINE = 0.05
COARSE = 0.10

#: Goals for each home: retract / enter, then up near the top, down near the bottom, middle.
GOALS = {
    "extended": [[2.30, 0.0, 0.0], [2.30, 0.0, 0.30], [2.30, 0.0, -0.30], [2.30, 0.0, 0.0]],
    "wrapped": [
        [1.10, 0.0, 0.0],
        [2.30, 0.0, 0.0],
        [2.30, 0.0, 0.30],
        [2.30, 0.0, -0.30],
        [2.30, 0.0, 0.0],
    ],
}


def cavity_obstacles() -> tuple[Box, ...]:
    """The wall with its opening and the closed cavity behind it, as boxes."""
    t = WALL_T
    x0 = WALL_X + t / 2.0
    outer = HALF + t
    band = outer - OPENING  # width of the wall pieces around the opening
    mid = (OPENING + outer) / 2.0
    wall = [
        Box(
            np.array([x0, 0.0, mid]), np.array([t, 2 * outer, band]), cell=FINE
        ),  # above the opening
        Box(np.array([x0, 0.0, -mid]), np.array([t, 2 * outer, band]), cell=FINE),  # below
        Box(np.array([x0, mid, 0.0]), np.array([t, band, 2 * OPENING]), cell=FINE),  # beside, +y
        Box(np.array([x0, -mid, 0.0]), np.array([t, band, 2 * OPENING]), cell=FINE),  # beside, -y
    ]
    depth = BACK_X - (WALL_X + t)
    cx = WALL_X + t + depth / 2.0
    shell = [
        Box(
            np.array([BACK_X + t / 2.0, 0.0, 0.0]), np.array([t, 2 * outer, 2 * outer]), cell=COARSE
        ),  # back
        Box(
            np.array([cx, 0.0, HALF + t / 2.0]), np.array([depth, 2 * outer, t]), cell=COARSE
        ),  # top
        Box(
            np.array([cx, 0.0, -HALF - t / 2.0]), np.array([depth, 2 * outer, t]), cell=COARSE
        ),  # bottom
        Box(
            np.array([cx, HALF + t / 2.0, 0.0]), np.array([depth, t, 2 * HALF]), cell=COARSE
        ),  # side +y
        Box(
            np.array([cx, -HALF - t / 2.0, 0.0]), np.array([depth, t, 2 * HALF]), cell=COARSE
        ),  # side -y
    ]
    return tuple(wall + shell)


def cavity(home: str = "extended") -> Scene:
    """The paper's experiment from the ``extended`` or the ``wrapped`` home (time step 0.2 s).

    The default planner reaches every goal from both homes. VO-FABRIK's steps alone
    (``plan(scene, solver="vo-fabrik")``) stall in front of the opening from ``wrapped``; the
    bridge fallback (``fallback="bridge"``, :mod:`vofabrik.planning.bridge`) gets them through.
    """
    arm = float_arm()
    return Scene(
        robot=arm,
        start=arm.home(home),
        goals=np.array(GOALS[home]),
        obstacles=cavity_obstacles(),
        time_step=0.2,
        max_speed=0.1,
        tolerance=0.005,
        margin=0.01,
        name=f"cavity-{home}",
        robot_ref="float_arm",
    )
