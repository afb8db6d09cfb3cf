"""Figures checked by what they show: the drawn links, obstacles, goals, paths and plot data."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from matplotlib.backends.backend_agg import FigureCanvasAgg
from mpl_toolkits.mplot3d import proj3d
from PIL import Image

import vofabrik
from viz_helpers import arm_pixels, mixed_scene, snake, sweep
from vofabrik.scene import Scene, Sphere
from vofabrik.trajectory import Trajectory
from vofabrik.viz import benchmark_plots, figures, paper_figures, report, shapes


@pytest.fixture(scope="module")
def scene():
    return mixed_scene()


@pytest.fixture(scope="module")
def traj(scene):
    return sweep(scene)


def test_trajectory_figure_draws_every_link_obstacle_and_goal(scene, traj):
    fig = figures.plot_trajectory(scene, traj, step=7, ghosts=3)
    links = figures.find(fig, "link:")
    assert len(links) == len(scene.robot.capsules) == 8
    assert len(figures.find(fig, "obstacle:")) == len(scene.obstacles) == 5
    assert len(figures.find(fig, "goal:")) == 2
    assert len(figures.find(fig, "tip-path")) == 1
    assert len(figures.find(fig, "ghost:")) == 3 * 8


def test_links_are_drawn_where_the_arm_is_at_the_step(scene, traj):
    fig = figures.plot_trajectory(scene, traj, step=7, ghosts=0)
    a, b, _ = scene.robot.capsules_world(traj.positions[7])
    for line in figures.find(fig, "link:"):
        i = int(line.get_gid().split(":")[1])
        x, y, z = line.get_data_3d()
        np.testing.assert_allclose(np.column_stack([x, y, z]), np.vstack([a[i], b[i]]), atol=1e-12)


def test_tip_path_runs_through_the_tips_up_to_the_step(scene, traj):
    fig = figures.plot_trajectory(scene, traj, step=5)
    (path,) = figures.find(fig, "tip-path")
    pts = np.column_stack(path.get_data_3d())
    tips = scene.robot.forward_kinematics(traj.positions[:6])[:, -1]
    np.testing.assert_allclose(pts, tips, atol=1e-12)


def test_goals_are_coloured_by_status(scene, traj):
    fig = figures.plot_trajectory(scene, traj)
    colours = {
        a.get_gid(): tuple(np.round(a.get_facecolor()[0][:3], 3))
        for a in figures.find(fig, "goal:")
    }
    reached = tuple(np.round(shapes.rgb01(shapes.GOAL_RGB[vofabrik.GoalStatus.REACHED]), 3))
    blocked = tuple(np.round(shapes.rgb01(shapes.GOAL_RGB[vofabrik.GoalStatus.BLOCKED]), 3))
    assert colours == {"goal:0": reached, "goal:1": blocked}


def _projected_triangles(fig, gid):
    """The drawn triangles of artist ``gid`` in the 3D axes' projected coordinates."""
    FigureCanvasAgg(fig).draw()
    (art,) = figures.find(fig, gid)
    return np.array([p.vertices[:3] for p in art.get_paths()])


@pytest.mark.parametrize("step", [0, 10])
def test_moving_obstacle_is_drawn_where_it_is_at_the_step(scene, traj, step):
    fig = figures.plot_trajectory(scene, traj, step=step)
    drawn = _projected_triangles(fig, "obstacle:4")
    shape = shapes.obstacle_shape(scene.obstacles[4], 4)
    tri = shape.at(float(traj.times[step]))[shape.faces]
    x, y, _ = proj3d.proj_transform(*tri.reshape(-1, 3).T, fig.axes[0].get_proj())
    expected = np.column_stack([x, y]).reshape(-1, 3, 2)
    # the same triangles (drawn back to front, so in another order)
    key = lambda a: sorted(map(tuple, np.round(a.mean(axis=1), 9)))  # noqa: E731
    assert key(drawn) == key(expected)


def test_start_only_figure_without_a_trajectory(scene):
    fig = figures.plot_trajectory(scene)
    assert len(figures.find(fig, "link:")) == 8
    assert figures.find(fig, "tip-path") == []


def test_step_plots_show_the_records(scene, traj):
    fig = figures.plot_steps(traj, margin=scene.margin, step=4)
    (clear,) = figures.find(fig, "clearance", exact=True)
    np.testing.assert_allclose(clear.get_ydata(), [s.clearance for s in traj.steps])
    np.testing.assert_allclose(clear.get_xdata(), [s.time for s in traj.steps])
    (ms,) = figures.find(fig, "compute-time", exact=True)
    np.testing.assert_allclose(ms.get_ydata(), [1e3 * s.compute_time for s in traj.steps])
    (disp,) = figures.find(fig, "joint-displacement", exact=True)
    np.testing.assert_allclose(disp.get_ydata(), [s.joint_displacement for s in traj.steps])
    (held,) = figures.find(fig, "clearance:held")
    assert len(held.get_xdata()) == 1  # one held step in the handcrafted trajectory
    lo, hi = clear.axes.get_ylim()
    assert lo <= scene.margin < max(s.clearance for s in traj.steps) <= hi  # margin in view
    cursors = figures.find(fig, "clearance:cursor")
    assert [c.get_xdata()[0] for c in cursors] == [pytest.approx(traj.times[4])]


def test_obstacle_clearance_by_hand():
    arm = snake()  # straight along +x, link radius 0.03 m, 1.2 m long
    scene = Scene(
        arm,
        np.zeros(arm.n_joints),
        [[1.0, 0.0, 0.0]],
        (Sphere([0.5, 0.3, 0.0], 0.05), Sphere([2.0, 0.0, 0.0], 0.1, [-1.0, 0.0, 0.0])),
    )
    traj = Trajectory(arm.joint_names, np.zeros((2, arm.n_joints)), [0.0, 0.5])
    d = shapes.obstacle_clearance(scene, traj)
    # row 0: the first sphere, 0.3 m off the arm's axis; row 1: the moving one, now at x = 1.5 m,
    # 0.3 m beyond the tip
    np.testing.assert_allclose(d, [0.3 - 0.05 - 0.03, 0.3 - 0.1 - 0.03], atol=1e-12)


def test_overview_shows_the_obstacle_clearance(scene, traj):
    fig = figures.plot_overview(scene, traj)
    (line,) = figures.find(fig, "obstacle-clearance")
    np.testing.assert_allclose(line.get_ydata(), shapes.obstacle_clearance(scene, traj))
    np.testing.assert_allclose(line.get_xdata(), traj.times)


def test_overview_png_shows_the_arm(tmp_path, scene, traj):
    path = figures.save(figures.plot_overview(scene, traj), tmp_path / "o.png")
    rgb = np.asarray(Image.open(path).convert("RGB"))
    assert rgb.shape == (600, 1300, 3)
    assert arm_pixels(rgb).sum() > 500  # the orange arm is visible
    assert (rgb.min(axis=2) < 250).mean() > 0.05  # not a blank page


def test_step_out_of_range_is_an_error(scene, traj):
    with pytest.raises(IndexError, match="outside"):
        figures.plot_trajectory(scene, traj, step=len(traj.times))
    fig = figures.plot_trajectory(scene, traj, step=-1)
    assert "row 11 of 11" in fig.axes[0].get_title()


def test_backward_iteration_keeps_link_lengths_and_reaches_the_target():
    before = np.array([[0.0, 0.0], [0.6, 0.15], [1.2, 0.1], [1.8, -0.1]])
    it = paper_figures.backward_iteration(before, np.array([1.0, 1.0]))
    np.testing.assert_allclose(
        np.linalg.norm(np.diff(it.after, axis=0), axis=1),
        np.linalg.norm(np.diff(before, axis=0), axis=1),
    )
    np.testing.assert_allclose(it.after[-1], [1.0, 1.0])
    # each joint lies on the segment from its successor's new place towards its old place
    for i in range(len(before) - 1):
        u = it.after[i] - it.after[i + 1]
        w = before[i] - it.after[i + 1]
        assert abs(u[0] * w[1] - u[1] * w[0]) < 1e-12 and u @ w > 0


def _inside_cone(step, angle):
    phi, delta = step.cone
    return abs((angle - phi + math.pi) % (2 * math.pi) - math.pi) < delta


def test_cone_step_leaves_the_cone_within_the_limits():
    step = paper_figures.cone_step()
    assert step.cone[1] > 0 and _inside_cone(step, step.wish)  # FABRIK's wish collides
    assert not _inside_cone(step, step.chosen)
    assert step.lower <= step.chosen <= step.upper
    # the chosen link really clears the inflated obstacle
    d = step.center[:2]
    u = np.array([math.cos(step.chosen), math.sin(step.chosen)])
    closest = np.clip(d @ u, 0.0, step.length) * u
    assert np.linalg.norm(d - closest) >= step.obstacle_radius + step.margin + step.radius - 1e-6


def test_cone_step_takes_the_wish_when_it_is_free():
    step = paper_figures.cone_step(wish=math.radians(-30.0))
    assert step.chosen == pytest.approx(math.radians(-30.0))
    step = paper_figures.cone_step(wish=math.radians(-80.0))  # beyond the limit
    assert step.chosen == pytest.approx(step.lower)


def test_figure1_has_all_panels():
    fig = paper_figures.figure1()
    assert len(fig.axes) == 4
    assert len(figures.find(fig, "fabrik:construction:")) == 4
    assert len(figures.find(fig, "cone:forbidden")) == 1
    assert len(figures.find(fig, "cone:chosen")) == 1
    assert len(figures.find(fig, "wrapped:link:")) == 19
    assert len(figures.find(fig, "extended:link:")) == 19


def test_scaling_plot_one_line_per_group_sorted_by_x():
    rows = [
        {"joints": 19, "method": "vo-fabrik", "ms": 0.5},
        {"joints": 8, "method": "vo-fabrik", "ms": 0.2},
        {"joints": 8, "method": "bioik", "ms": 9.0},
        {"joints": 19, "method": "bioik", "ms": 30.0},
    ]
    fig = benchmark_plots.plot_scaling(rows, "joints", "ms", group="method", logy=True)
    lines = {a.get_gid(): a for a in figures.find(fig, "series:")}
    assert set(lines) == {"series:vo-fabrik", "series:bioik"}
    np.testing.assert_allclose(lines["series:vo-fabrik"].get_xdata(), [8, 19])
    np.testing.assert_allclose(lines["series:vo-fabrik"].get_ydata(), [0.2, 0.5])
    fig = benchmark_plots.plot_scaling(
        {"n": [1, 2, 3], "a": [1, 2, 3], "b": [3, 2, 1]}, "n", ["a", "b"]
    )
    assert len(figures.find(fig, "series:")) == 2


def test_scaling_plot_rejects_bad_tables():
    with pytest.raises(ValueError, match="differ in length"):
        benchmark_plots.plot_scaling({"n": [1, 2], "t": [1.0]}, "n", "t")
    with pytest.raises(KeyError, match="'missing'"):
        benchmark_plots.plot_scaling({"n": [1, 2], "t": [1.0, 2.0]}, "n", "missing")


def test_distribution_plot_one_box_per_method():
    rng = np.random.default_rng(5)
    fig = benchmark_plots.plot_distributions(
        {"a": rng.random(50), "b": rng.random(50) + 1, "c": rng.random(50) + 2}, ylabel="s"
    )
    assert sorted(a.get_gid() for a in figures.find(fig, "box:")) == ["box:a", "box:b", "box:c"]


def test_run_figures_are_written(tmp_path, scene, traj):
    (path,) = report.write_run_figures(tmp_path / "out", [("mixed", scene, traj)])
    assert path.name == "mixed.png" and Image.open(path).size == (1300, 600)


def test_core_imports_no_plotting_library():
    code = (
        "import sys, vofabrik, vofabrik.cli, vofabrik.experiment, vofabrik.viz\n"
        "bad = [m for m in ('matplotlib', 'viser', 'tqdm', 'PIL') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)
