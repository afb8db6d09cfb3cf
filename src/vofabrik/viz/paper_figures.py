"""The paper's Figure 1 panels, drawn by us from our own code.

* (a) One FABRIK backward iteration on a planar chain: the tip is put on the target, then each
  joint is placed on the line to where it was, one link length from its successor.
* (b) One VO-FABRIK joint step: the collision cone of a link against an obstacle (the closed-form
  forbidden interval of :func:`vofabrik.geometry.intervals.segment_interval`), inside the joint's
  limit range; the joint takes the angle nearest FABRIK's wish in the free piece that holds its
  current angle (:func:`vofabrik.geometry.intervals.free_piece`).
* (c), (d) The built-in Float Arm in its ``wrapped`` and ``extended`` homes.

Regenerate the README's picture with ``python3 -m vofabrik.viz.paper_figures docs/img/figure1.png``.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Wedge

from vofabrik.geometry.intervals import free_piece, segment_interval
from vofabrik.robot import robots
from vofabrik.robot.model import Robot
from vofabrik.viz import figures, shapes
from vofabrik.viz.shapes import rgb01

ARM = rgb01(shapes.ARM_RGB)
GREY = (0.6, 0.6, 0.6)


@dataclass(frozen=True)
class BackwardIteration:
    """One FABRIK backward iteration on a chain of ``k`` points (2D or 3D).

    Attributes:
        before: Points before the iteration, base first, ``(k, d)`` [m].
        after: Points after it, ``(k, d)`` [m]; ``after[-1]`` is the target.
        target: The tip target ``(d,)`` [m].
    """

    before: np.ndarray
    after: np.ndarray
    target: np.ndarray


def backward_iteration(points: np.ndarray, target: np.ndarray) -> BackwardIteration:
    """Run one backward pass: tip onto ``target``, each joint pulled along the line to its old
    place, keeping every link's length. ``points`` ``(k, d)`` [m], ``target`` ``(d,)`` [m]."""
    p = np.array(points, dtype=np.float64)
    t = np.array(target, dtype=np.float64)
    lengths = np.linalg.norm(np.diff(p, axis=0), axis=1)
    out = p.copy()
    out[-1] = t
    for i in range(len(p) - 2, -1, -1):
        d = p[i] - out[i + 1]
        out[i] = out[i + 1] + lengths[i] * d / np.linalg.norm(d)
    return BackwardIteration(p, out, t)


def draw_backward_iteration(ax: Axes, it: BackwardIteration | None = None) -> BackwardIteration:
    """Panel (a): the chain before (grey), the construction lines and the chain after (orange)."""
    if it is None:
        before = np.array([[0.0, 0.0], [0.6, 0.15], [1.2, 0.1], [1.8, -0.1], [2.3, -0.4]])
        it = backward_iteration(before, np.array([1.6, 1.4]))
    b, a = it.before, it.after
    line = ax.plot(b[:, 0], b[:, 1], "-o", color=GREY, ms=5, lw=2, label="before")[0]
    line.set_gid("fabrik:before")
    for i in range(len(b) - 1):
        # the line on which joint i is placed: from its successor's new place towards its old one
        ax.plot([a[i + 1, 0], b[i, 0]], [a[i + 1, 1], b[i, 1]], ":", color="0.35", lw=0.9)[
            0
        ].set_gid(f"fabrik:construction:{i}")
    line = ax.plot(a[:, 0], a[:, 1], "-o", color=ARM, ms=5, lw=2.5, label="after backward pass")[0]
    line.set_gid("fabrik:after")
    ax.plot(*it.target, "*", color=rgb01(shapes.GOAL_RGB[None]), ms=14, label="target")[0].set_gid(
        "fabrik:target"
    )
    for i in range(len(b)):
        ax.annotate(f"$p_{i}$", b[i], textcoords="offset points", xytext=(4, -12), fontsize=8)
        ax.annotate(f"$p'_{i}$", a[i], textcoords="offset points", xytext=(4, 5), fontsize=8)
    ax.annotate(
        "",
        xy=b[0],
        xytext=a[0],
        arrowprops={"arrowstyle": "->", "color": "0.3", "lw": 0.8},
    )
    ax.text(b[0][0] + 0.05, b[0][1] - 0.3, "the forward pass puts\nthe base back", fontsize=7)
    ax.set_aspect("equal")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("(a) FABRIK backward iteration", fontsize=10)
    ax.set_xticks([])
    ax.set_yticks([])
    return it


@dataclass(frozen=True)
class ConeStep:
    """One joint's choice against one obstacle, in the joint's plane (angles about +z, [rad]).

    Attributes:
        length, radius: The link's length and capsule radius [m].
        center, obstacle_radius: The obstacle sphere [m], ``center`` ``(3,)``.
        margin: Clearance kept [m] (added to the obstacle's radius).
        lower, upper: The joint's limit range [rad].
        current: The joint's angle at the start of the step [rad].
        wish: The angle FABRIK asks for [rad].
        cone: ``(φ, δ)``: the forbidden open interval ``(φ - δ, φ + δ)`` [rad].
        piece: ``(lo, hi)``: the free piece of the limit range holding ``current`` [rad].
        chosen: The angle taken [rad].
    """

    length: float
    radius: float
    center: np.ndarray
    obstacle_radius: float
    margin: float
    lower: float
    upper: float
    current: float
    wish: float
    cone: tuple[float, float]
    piece: tuple[float, float]
    chosen: float


def cone_step(
    length: float = 1.0,
    radius: float = 0.04,
    center: Sequence[float] = (0.72, 0.38, 0.0),
    obstacle_radius: float = 0.12,
    margin: float = 0.02,
    lower: float = -math.radians(45.0),
    upper: float = math.radians(45.0),
    current: float = math.radians(-10.0),
    wish: float = math.radians(33.0),
) -> ConeStep:
    """Compute one joint step with the library's own interval primitives (lengths [m], angles
    [rad]; the joint turns about +z at the origin, angle 0 along +x)."""
    c = np.array(center, dtype=np.float64)
    phi, delta = segment_interval(
        np.zeros(3),
        np.array([0.0, 0.0, 1.0]),
        np.array([1.0, 0.0, 0.0]),
        float(length),
        float(radius),
        c,
        float(obstacle_radius + margin),
    )
    phis = np.array([phi])
    deltas = np.array([delta])
    lo, hi, _ = free_piece(float(lower), float(upper), float(current), phis, deltas, 1, 1e-9)
    chosen = float(min(max(wish, lo), hi))
    return ConeStep(
        float(length),
        float(radius),
        c,
        float(obstacle_radius),
        float(margin),
        float(lower),
        float(upper),
        float(current),
        float(wish),
        (float(phi), float(delta)),
        (float(lo), float(hi)),
        chosen,
    )


def draw_cone_step(ax: Axes, step: ConeStep | None = None) -> ConeStep:
    """Panel (b): limit range (green), collision cone (red), FABRIK's wish and the angle taken."""
    s = step if step is not None else cone_step()
    reach = 1.1 * s.length
    deg = math.degrees
    limits = Wedge((0, 0), reach, deg(s.lower), deg(s.upper), color=(0.2, 0.7, 0.3), alpha=0.15)
    limits.set_gid("cone:limits")
    limits.set_label("joint-limit range")
    ax.add_patch(limits)
    phi, delta = s.cone
    if delta > 0:
        cone = Wedge((0, 0), reach, deg(phi - delta), deg(phi + delta), color="tab:red", alpha=0.2)
        cone.set_gid("cone:forbidden")
        cone.set_label("collision cone")
        ax.add_patch(cone)
    centre = (float(s.center[0]), float(s.center[1]))
    obstacle = Circle(centre, s.obstacle_radius, color=rgb01(shapes.OBSTACLE_RGB))
    obstacle.set_gid("cone:obstacle")
    ax.add_patch(obstacle)
    inflated = Circle(
        centre, s.obstacle_radius + s.margin + s.radius, fill=False, ls="--", color="0.4"
    )
    inflated.set_gid("cone:inflated")
    ax.add_patch(inflated)

    def link(angle: float, **kw: Any) -> Any:
        end = s.length * np.array([math.cos(angle), math.sin(angle)])
        return ax.plot([0, end[0]], [0, end[1]], solid_capstyle="round", **kw)[0]

    link(s.current, color=GREY, lw=3, label="at the step's start").set_gid("cone:current")
    link(s.wish, color="0.3", lw=1.5, ls="--", label="FABRIK's wish").set_gid("cone:wish")
    link(s.chosen, color=ARM, lw=5, label="taken (VO-FABRIK)").set_gid("cone:chosen")
    ax.plot([0], [0], "ko", ms=5)
    ax.set_xlim(-0.15, reach + 0.1)
    ax.set_ylim(-0.85, 0.95)
    ax.set_aspect("equal")
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title("(b) a link avoids its collision cone within its limits", fontsize=10)
    ax.set_xticks([])
    ax.set_yticks([])
    return s


def draw_home(ax: Any, robot: Robot, home: str, title: str) -> shapes.ArmPose:
    """Panels (c), (d): the arm in one of its homes, in 3D."""
    pose = shapes.arm_pose(robot, robot.home(home))
    lo = pose.points.min(axis=0) - 0.1
    hi = pose.points.max(axis=0) + 0.1
    centre, half = (lo + hi) / 2.0, np.maximum((hi - lo) / 2.0, 0.45)
    figures.set_bounds(ax, centre - half, centre + half, zoom=1.1)
    ax.tick_params(labelsize=7)
    ax.locator_params(nbins=4)
    figures.draw_arm(ax, pose, gid=f"{home}:")
    ax.set_title(title, fontsize=10)
    return pose


def figure1(figsize: tuple[float, float] = (11.0, 8.5), dpi: float = 100.0) -> Figure:
    """All four panels in one figure."""
    fig = figures.new_figure(figsize, dpi)
    grid = fig.add_gridspec(2, 2, left=0.03, right=0.97, top=0.95, bottom=0.03, hspace=0.12)
    draw_backward_iteration(fig.add_subplot(grid[0, 0]))
    draw_cone_step(fig.add_subplot(grid[0, 1]))
    arm = robots.float_arm()
    ax = figures.axes_3d(fig, grid[1, 0])
    ax.view_init(elev=35, azim=-60)
    draw_home(ax, arm, "wrapped", "(c) the Float Arm, wrapped")
    ax = figures.axes_3d(fig, grid[1, 1])
    ax.view_init(elev=25, azim=-75)
    draw_home(ax, arm, "extended", "(d) the Float Arm, extended (2.85 m)")
    return fig


def main(argv: Sequence[str] | None = None) -> int:
    """``python3 -m vofabrik.viz.paper_figures OUT.png``: write Figure 1."""
    p = argparse.ArgumentParser(prog="python3 -m vofabrik.viz.paper_figures")
    p.add_argument("output", help="image file to write (PNG, SVG or PDF)")
    p.add_argument("--dpi", type=float, default=100.0)
    args = p.parse_args(argv)
    figures.save(figure1(dpi=args.dpi), args.output)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
