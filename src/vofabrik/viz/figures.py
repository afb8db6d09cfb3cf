"""Matplotlib figures of a scene and a trajectory: the arm, obstacles and tip path in 3D, and the
per-step plots (clearance, step time, joint displacement).

Figures are built on :class:`matplotlib.figure.Figure` directly (no pyplot, no global state), so
they work in any backend and thread. Every drawn artist carries a ``gid`` naming what it shows
(``link:3``, ``obstacle:0``, ``goal:1``, ``tip-path``, ``ghost:2:link:3``, ...), so that a figure
can be inspected by content.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from vofabrik.scene.scene import Scene
from vofabrik.trajectory import StepStatus, Trajectory
from vofabrik.viz import shapes
from vofabrik.viz.shapes import ArmPose, arm_pose, rgb01

#: Default view: from the front left and above the arm's base.
ELEV, AZIM = 22.0, -58.0


@dataclass(frozen=True)
class SceneArtists:
    """The artists :func:`draw_scene` drew, by what they show.

    Attributes:
        links: One line per link capsule of the arm at the shown step.
        joints: The joint markers (one collection).
        obstacles: One surface (or point set) per obstacle.
        goals: One marker per goal.
        tip_path: The tip's path (``None`` without a trajectory).
        ghosts: Lines of the faded earlier poses.
    """

    links: tuple[Artist, ...]
    joints: Artist | None
    obstacles: tuple[Artist, ...]
    goals: tuple[Artist, ...]
    tip_path: Artist | None
    ghosts: tuple[Artist, ...]


def new_figure(figsize: tuple[float, float] = (8.0, 6.0), dpi: float = 100.0) -> Figure:
    """A figure not tied to pyplot (size in inches, resolution in dots per inch)."""
    return Figure(figsize=figsize, dpi=dpi, layout=None)


def axes_3d(fig: Figure, rect: Any = 111) -> Any:
    """A 3D axes on ``fig`` (``rect``: a subplot spec such as ``111`` or a SubplotSpec)."""
    return fig.add_subplot(rect, projection="3d")


def set_bounds(ax: Any, lo: np.ndarray, hi: np.ndarray, zoom: float = 1.0) -> None:
    """Limits ``lo``/``hi`` ``(3,)`` [m], the same scale on all three axes (the box's sides in
    proportion to the spans)."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    span = np.maximum(hi - lo, 0.25 * float(np.max(hi - lo)))
    centre = (lo + hi) / 2.0
    lo, hi = centre - span / 2.0, centre + span / 2.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(span), zoom=zoom)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")


def _points_per_metre(ax: Any) -> float:
    """Roughly how many typographic points one metre spans on ``ax`` (for line widths)."""
    fig = ax.get_figure()
    width_in = fig.get_figwidth() * ax.get_position().width
    spans = [float(np.diff(lim)[0]) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    # the box's longest side spans about 3/4 of the axes' width in the default views
    return 72.0 * width_in / (max(spans) or 1.0) * 0.75


def draw_arm(
    ax: Any,
    pose: ArmPose,
    *,
    color: tuple[float, float, float] = rgb01(shapes.ARM_RGB),
    alpha: float = 1.0,
    gid: str = "",
    joints: bool = True,
) -> tuple[list[Artist], Artist | None]:
    """Draw the arm: one line per link capsule, as wide as the capsule, and the joints.

    Args:
        ax: A 3D axes whose limits are already set (line widths follow them).
        pose: The arm's points and capsules (:func:`vofabrik.viz.shapes.arm_pose`).
        color, alpha: Link colour (RGB 0-1) and opacity.
        gid: Prefix of the artists' ids (``{gid}link:{i}``).
        joints: Also mark the joint origins and the tip.

    Returns:
        The link lines and the joint marker collection (or ``None``).
    """
    ppm = _points_per_metre(ax)
    links: list[Artist] = []
    for i in range(pose.n_links):
        seg = np.vstack([pose.a[i], pose.b[i]])
        width = max(1.0, 2.0 * float(pose.radius[i]) * ppm)
        (line,) = ax.plot(
            seg[:, 0],
            seg[:, 1],
            seg[:, 2],
            color=color,
            alpha=alpha,
            lw=width,
            solid_capstyle="round",
        )
        line.set_gid(f"{gid}link:{i}")
        links.append(line)
    marks = None
    if joints:
        p = pose.points
        marks = ax.scatter(
            p[:, 0],
            p[:, 1],
            p[:, 2],
            s=6,
            color=rgb01(shapes.JOINT_RGB),
            alpha=alpha,
            depthshade=False,
        )
        marks.set_gid(f"{gid}joints")
    return links, marks


def draw_obstacles(ax: Any, scene: Scene, t: float = 0.0, *, alpha: float = 0.12) -> list[Artist]:
    """Draw each obstacle's surface (translucent) at time ``t`` [s]; one artist per obstacle."""
    out: list[Artist] = []
    face = rgb01(shapes.OBSTACLE_RGB)
    for s in shapes.scene_shapes(scene):
        v = s.at(t)
        art: Artist
        if s.kind == "points" or len(s.faces) == 0:
            art = ax.scatter(v[:, 0], v[:, 1], v[:, 2], s=4, color=face, depthshade=False)
        else:
            art = Poly3DCollection(v[s.faces], facecolor=(*face, alpha), edgecolor="none")
            ax.add_collection3d(art)
            if len(s.edges):
                edges = Line3DCollection(v[s.edges], colors=[(*face, 0.7)], linewidths=0.6)
                edges.set_gid(f"obstacle-edges:{s.index}")
                ax.add_collection3d(edges)
        art.set_gid(f"obstacle:{s.index}")
        out.append(art)
    return out


def draw_goals(ax: Any, scene: Scene, trajectory: Trajectory | None = None) -> list[Artist]:
    """One marker per goal, coloured by its status in ``trajectory`` (blue when not planned)."""
    out: list[Artist] = []
    for i, (g, st) in enumerate(zip(scene.goals, shapes.goal_statuses(scene, trajectory))):
        label = "goal" if st is None else f"goal: {st.value}"
        art = ax.scatter(
            [g[0]], [g[1]], [g[2]], s=40, marker="*", color=rgb01(shapes.GOAL_RGB[st]), label=label
        )
        art.set_gid(f"goal:{i}")
        out.append(art)
    return out


def draw_tip_path(ax: Any, scene: Scene, trajectory: Trajectory, upto: int | None = None) -> Artist:
    """The tip's path over rows ``0..upto`` of ``trajectory`` (all rows by default)."""
    rows = trajectory.positions if upto is None else trajectory.positions[: upto + 1]
    p = shapes.tip_path(scene.robot, rows)
    (line,) = ax.plot(p[:, 0], p[:, 1], p[:, 2], color=rgb01(shapes.TIP_PATH_RGB), lw=1.2)
    line.set_gid("tip-path")
    line.set_label("tip path")
    return line


def resolve_step(trajectory: Trajectory | None, step: int | None) -> int:
    """Row index of ``trajectory`` for ``step`` (negative counts from the end; default last)."""
    if trajectory is None:
        return 0
    k = len(trajectory.positions)
    s = k - 1 if step is None else int(step)
    if s < 0:
        s += k
    if not 0 <= s < k:
        raise IndexError(f"step {step} is outside the trajectory's rows 0..{k - 1}")
    return s


def draw_scene(
    ax: Any,
    scene: Scene,
    trajectory: Trajectory | None = None,
    step: int | None = None,
    *,
    ghosts: int = 0,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
    zoom: float = 1.0,
) -> SceneArtists:
    """Draw the scene on a 3D axes: obstacles, goals, tip path and the arm at row ``step``.

    Args:
        ax: A 3D axes.
        scene: The scene.
        trajectory: Its planned trajectory, or ``None`` to draw the start configuration.
        step: Row of ``trajectory`` to draw the arm at (default: the last).
        ghosts: Number of faded earlier poses: the start, then evenly spaced up to ``step``.
        bounds: Axis limits ``(lo, hi)`` [m]; default :func:`vofabrik.viz.shapes.scene_bounds`.
        zoom: Magnification of the 3D box within the axes.
    """
    s = resolve_step(trajectory, step)
    lo, hi = bounds if bounds is not None else shapes.scene_bounds(scene, trajectory)
    set_bounds(ax, lo, hi, zoom)
    t = float(trajectory.times[s]) if trajectory is not None else 0.0
    obstacles = draw_obstacles(ax, scene, t)
    ghost_lines: list[Artist] = []
    if trajectory is not None and ghosts > 0 and s > 0:
        rows = np.unique(np.linspace(0, s, ghosts + 1).astype(int)[:-1])
        for j, r in enumerate(rows):
            lines, _ = draw_arm(
                ax,
                arm_pose(scene.robot, trajectory.positions[r]),
                color=(0.55, 0.55, 0.55),
                alpha=0.25 + 0.35 * j / max(1, len(rows) - 1),
                gid=f"ghost:{r}:",
                joints=False,
            )
            ghost_lines += lines
    q = trajectory.positions[s] if trajectory is not None else scene.start
    links, joints = draw_arm(ax, arm_pose(scene.robot, q))
    goals = draw_goals(ax, scene, trajectory)
    path = draw_tip_path(ax, scene, trajectory, s) if trajectory is not None else None
    return SceneArtists(
        tuple(links), joints, tuple(obstacles), tuple(goals), path, tuple(ghost_lines)
    )


def _title(scene: Scene, trajectory: Trajectory | None, s: int) -> str:
    if trajectory is None:
        return f"{scene.name}: start"
    reached = sum(g.status.value == "reached" for g in trajectory.goals)
    return (
        f"{scene.name}: t = {trajectory.times[s]:.1f} s (row {s} of {len(trajectory.times) - 1}), "
        f"{reached}/{len(trajectory.goals)} goals reached"
    )


def plot_trajectory(
    scene: Scene,
    trajectory: Trajectory | None = None,
    step: int | None = None,
    *,
    ghosts: int = 4,
    figsize: tuple[float, float] = (8.0, 6.5),
    dpi: float = 100.0,
    elev: float = ELEV,
    azim: float = AZIM,
) -> Figure:
    """A 3D figure: obstacles, goals, the tip path and the arm at row ``step`` (default last)."""
    fig = new_figure(figsize, dpi)
    ax = axes_3d(fig)
    ax.view_init(elev=elev, azim=azim)
    draw_scene(ax, scene, trajectory, step, ghosts=ghosts, zoom=1.15)
    ax.set_title(_title(scene, trajectory, resolve_step(trajectory, step)), fontsize=10)
    return fig


def step_series(trajectory: Trajectory) -> dict[str, np.ndarray]:
    """Per-step arrays ``(k - 1,)``: ``time`` [s], ``goal``, ``clearance`` [m], ``compute_time``
    [s], ``joint_displacement`` [rad] (largest absolute joint change), ``held`` (bool)."""
    st = trajectory.steps
    return {
        "time": np.array([s.time for s in st], dtype=np.float64),
        "goal": np.array([s.goal for s in st], dtype=np.int64),
        "clearance": np.array([s.clearance for s in st], dtype=np.float64),
        "compute_time": np.array([s.compute_time for s in st], dtype=np.float64),
        "joint_displacement": np.array([s.joint_displacement for s in st], dtype=np.float64),
        "held": np.array([s.status is StepStatus.HELD for s in st], dtype=bool),
    }


def draw_steps(
    axes: Sequence[Axes],
    trajectory: Trajectory,
    *,
    margin: float | None = None,
    step: int | None = None,
    scene: Scene | None = None,
) -> None:
    """The per-step plots on three axes: clearance [m], step time [ms], joint displacement [rad].

    Args:
        axes: Three 2D axes, top to bottom.
        trajectory: The trajectory; its ``steps`` are plotted against their end time.
        margin: The scene's margin [m], drawn as a line on the clearance plot.
        step: A row of the trajectory to mark with a vertical line (``None``: no mark).
        scene: When given, the clearance plot also shows each row's distance to the obstacles
            alone (:func:`vofabrik.viz.shapes.obstacle_clearance`); the planner's step clearance
            also counts the arm's distance to its own links.
    """
    d = step_series(trajectory)
    t = d["time"]
    specs = [
        ("clearance", d["clearance"], "clearance [m]"),
        ("compute-time", 1e3 * d["compute_time"], "step time [ms]"),
        ("joint-displacement", d["joint_displacement"], "max |Δq| [rad]"),
    ]
    goal = d["goal"]
    for ax, (gid, y, label) in zip(axes, specs):
        for g in np.unique(goal):
            if g % 2:
                sel = t[goal == g]
                ax.axvspan(sel.min() - 0.5 * _dt(t), sel.max() + 0.5 * _dt(t), color="0.93", lw=0)
        (line,) = ax.plot(t, y, color=rgb01(shapes.TIP_PATH_RGB), lw=1.0, marker=".", ms=2.5)
        line.set_gid(gid)
        if gid == "clearance":
            line.set_label("step clearance")
        if d["held"].any():
            held = ax.plot(t[d["held"]], y[d["held"]], "x", color="tab:red", ms=4, label="held")[0]
            held.set_gid(f"{gid}:held")
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, lw=0.3)
        if step is not None and len(t):
            mark = ax.axvline(
                float(trajectory.times[resolve_step(trajectory, step)]), color="k", lw=0.8
            )
            mark.set_gid(f"{gid}:cursor")
    shown = [d["clearance"]]
    if scene is not None and scene.obstacles:
        oc = shapes.obstacle_clearance(scene, trajectory)
        (line,) = axes[0].plot(
            trajectory.times, oc, color="tab:green", lw=1.0, label="to obstacles alone"
        )
        line.set_gid("obstacle-clearance")
        shown.append(oc)
    if margin is not None:
        axes[0].axhline(margin, color="tab:red", lw=0.8, ls="--", label=f"margin {margin} m")
    if margin is not None or scene is not None:
        axes[0].legend(fontsize=7, loc="upper right")
    for ax, (_, y, _) in zip((axes[0], axes[2]), (specs[0], specs[2])):
        ax.ticklabel_format(axis="y", useOffset=False)
        finite = y[np.isfinite(y)]
        if len(finite) and np.ptp(finite) <= 1e-9 * max(1.0, float(np.max(np.abs(finite)))):
            mid = float(finite[0])  # a flat series: show it mid-axis with readable ticks
            half = max(abs(mid) * 0.5, 1e-3)
            ax.set_ylim(mid - half, mid + half)
    clear = np.concatenate(shown)
    clear = clear[np.isfinite(clear)]
    # clearances from zero up, so that the margin is in view (and any negative one too)
    axes[0].set_ylim(bottom=min(0.0, float(clear.min())) if len(clear) else 0.0)
    if len(t) and np.all(d["compute_time"] > 0):
        axes[1].set_yscale("log")
    axes[-1].set_xlabel("time [s]", fontsize=8)


def _dt(t: np.ndarray) -> float:
    return float(np.median(np.diff(t))) if len(t) > 1 else 0.2


def plot_steps(
    trajectory: Trajectory,
    *,
    margin: float | None = None,
    step: int | None = None,
    scene: Scene | None = None,
    figsize: tuple[float, float] = (7.0, 6.0),
    dpi: float = 100.0,
) -> Figure:
    """Three stacked per-step plots (clearance, step time, joint displacement) against time; with
    ``scene``, also the distance to the obstacles alone (see :func:`draw_steps`)."""
    fig = new_figure(figsize, dpi)
    axes = fig.subplots(3, 1, sharex=True)
    draw_steps(list(axes), trajectory, margin=margin, step=step, scene=scene)
    axes[0].set_title("per step (shaded: alternate goals)", fontsize=9)
    fig.tight_layout()
    return fig


def plot_overview(
    scene: Scene,
    trajectory: Trajectory,
    step: int | None = None,
    *,
    ghosts: int = 4,
    figsize: tuple[float, float] = (13.0, 6.0),
    dpi: float = 100.0,
    elev: float = ELEV,
    azim: float = AZIM,
) -> Figure:
    """The 3D view (left) beside the per-step plots (right), marked at row ``step``."""
    fig = new_figure(figsize, dpi)
    grid = fig.add_gridspec(3, 2, width_ratios=(1.45, 1.0), left=0.0, right=0.97, wspace=0.22)
    ax = axes_3d(fig, grid[:, 0])
    ax.view_init(elev=elev, azim=azim)
    s = resolve_step(trajectory, step)
    draw_scene(ax, scene, trajectory, s, ghosts=ghosts, zoom=1.25)
    ax.set_title(_title(scene, trajectory, s), fontsize=10)
    steps_axes = [fig.add_subplot(grid[i, 1]) for i in range(3)]
    for a in steps_axes[1:]:
        a.sharex(steps_axes[0])
    draw_steps(steps_axes, trajectory, margin=scene.margin, step=s, scene=scene)
    return fig


def find(fig: Figure, prefix: str, *, exact: bool = False) -> list[Artist]:
    """Every artist of ``fig`` whose ``gid`` starts with ``prefix`` (e.g. ``"link:"``), or equals
    it when ``exact``."""
    if exact:
        return [a for a in fig.findobj() if a.get_gid() == prefix]
    return [a for a in fig.findobj() if (a.get_gid() or "").startswith(prefix)]


def save(fig: Figure, path: str | Path, dpi: float | None = None) -> Path:
    """Write ``fig`` (PNG, SVG, PDF by the suffix of ``path``) and return the path."""
    p = Path(path)
    if p.parent and not p.parent.exists():
        p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=dpi)
    return p
