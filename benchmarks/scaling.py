"""Scaling: the planner's step time as the joints and the obstacle spheres grow.

Run ``python3 benchmarks/scaling.py`` (several minutes on two cores): writes
``benchmarks/results/scaling.json``, the plots ``docs/img/scaling-joints.png`` and
``docs/img/scaling-obstacles.png`` (extra ``viz``) and the "Scaling" section of
``docs/benchmarks.md`` (between its markers). ``--smoke``: a tiny version for CI (two snakes, two
cloud sizes, a few steps), ``--json`` only, no doc and no plots.

* **Joints**: snakes of 8, 19, 50, 100 and 200 joints (:func:`vofabrik.robots.snake`: links of
  0.15 m and radius 0.04 m like the Float Arm's, so the arm is 1.2 to 30 m long; limits ±45°,
  1 rad/s), straight along +x. One goal 0.25 m back, 0.25 m to the side and 0.15 m up from the
  tip; the same few obstacles at every size: a sphere of 5 cm 0.15 m beyond the goal and four
  spheres of 8 cm beside the arm along its length. A short plan.
* **Obstacles**: the Float Arm from its ``extended`` home (straight, through where the cavity's
  opening would be), the cavity experiment's four goals, and a seeded random point cloud of N
  points (balls of 1 cm, ``vofabrik.PointCloud``) in the cavity's interior (x 1.44 to 3.04 m,
  |y|, |z| up to 0.5 m) instead of the cavity's walls. Two layouts: *uniform*, points anywhere
  in the interior more than 0.12 m to the side of the arm's vertical plane (so the obstacles
  near the arm grow with N), and *far*, 10 points 0.12 to 0.2 m from that plane (the same for
  every N) plus N - 10 points in
  side slabs 0.4 to 0.5 m from that plane, out of the planner's reach of the arm (so the
  obstacles near the arm stay the same).

Step times are each step's ``compute_time`` (the planner's own figure, every fall-back try
included), pooled over the runs, after a warm-up; numba limited to one thread.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numba
import numpy as np

import vofabrik
from vofabrik.planning.settings import NEAR
from vofabrik.safety import configuration as safety

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_common import (
    IMG,
    RESULTS,
    fmt,
    load,
    machine_line,
    meta,
    probe_ms,
    stats_ms,
    write_section,
)

JOINTS = (8, 19, 50, 100, 200)
CLOUD = (10, 100, 1000, 10000)
LINK = 0.15
RADIUS = 0.04
SEED = 20261213
#: Cavity interior (see ``vofabrik.scene.builtin``) [m].
X0, X1, HALF = 1.44, 3.04, 0.5
#: The arm moves in the plane y = 0: the cloud keeps out of |y| < GAP [m].
GAP = 0.12
#: The far layout's slabs: FAR_Y <= |y| <= HALF [m].
FAR_Y = 0.4
NEAR_POINTS = 10
POINT_RADIUS = 0.01


def snake_scene(n: int, max_steps: int) -> vofabrik.Scene:
    """A straight ``n``-joint snake, one goal 0.25 m back, aside and up, five spheres."""
    # (with a sphere right on the tip's straight path every snake blocked: not a scaling case)
    arm = vofabrik.robots.snake(n, link_length=LINK, link_radius=RADIUS)
    length = n * LINK
    tip = np.array([length, 0.0, 0.0])
    goal = tip + np.array([-0.25, 0.25, 0.15])
    spheres = [vofabrik.Sphere(goal + np.array([0.0, 0.15, 0.0]), 0.05)]  # beyond the goal
    for k, f in enumerate((0.2, 0.4, 0.6, 0.8)):
        side = 0.2 if k % 2 == 0 else -0.2
        spheres.append(vofabrik.Sphere([f * length, side, 0.1 * side], 0.08))
    return vofabrik.Scene(
        robot=arm,
        start=arm.home("extended"),
        goals=goal[None, :],
        obstacles=tuple(spheres),
        max_steps=max_steps,
        name=f"snake-{n}",
    )


def cloud_points(n: int, layout: str) -> np.ndarray:
    """``n`` seeded points ``(n, 3)`` [m] in the cavity's interior, off the arm's plane.

    The far layout's 10 near points are the same for every ``n``; the rest is seeded by ``n``.
    """

    def side(rng: np.random.Generator, k: int, lo: float, hi: float) -> np.ndarray:
        y = rng.uniform(lo, hi, k) * rng.choice([-1.0, 1.0], k)
        return np.column_stack([rng.uniform(X0, X1, k), y, rng.uniform(-HALF, HALF, k)])

    if layout == "uniform":
        return side(np.random.default_rng([SEED, n, 0]), n, GAP, HALF)
    k = min(n, NEAR_POINTS)
    near = side(np.random.default_rng([SEED, 1]), NEAR_POINTS, GAP, 0.2)[:k]
    return np.vstack([near, side(np.random.default_rng([SEED, n, 1]), n - k, FAR_Y, HALF)])


def cloud_scene(n: int, layout: str, max_steps: int, goals: int) -> vofabrik.Scene:
    """The Float Arm, the cavity experiment's goals, ``n`` cloud points (seeded per size)."""
    arm = vofabrik.robots.float_arm()
    pts = cloud_points(n, layout)
    cave = vofabrik.load_scene("cavity-extended")
    return vofabrik.Scene(
        robot=arm,
        start=arm.home("extended"),
        goals=cave.goals[:goals],
        obstacles=(vofabrik.PointCloud(pts, radius=POINT_RADIUS, voxel=1e-4),),
        time_step=cave.time_step,
        max_speed=cave.max_speed,
        tolerance=cave.tolerance,
        margin=cave.margin,
        max_steps=max_steps,
        name=f"cloud-{layout}-{n}",
    )


def near_counts(scene: vofabrik.Scene, positions: np.ndarray) -> np.ndarray:
    """Spheres within the planner's ``NEAR`` of the arm at each configuration, ``(k,)``."""
    r, c, s = scene.robot, scene.robot.capsules, scene.spheres
    out = []
    for q in positions:
        idx = safety.near_spheres(
            r.origins,
            r.axes,
            c.frame,
            c.a,
            c.b,
            c.radius,
            np.ascontiguousarray(q),
            s.centers,
            s.radii,
            s.velocities,
            0.0,
            0.0,
            NEAR,
        )
        out.append(len(idx))
    return np.array(out)


def measure(scene: vofabrik.Scene, repeats: int) -> dict[str, Any]:
    """Plan ``scene`` ``repeats`` times; pooled step times and what the arm had near it."""
    times: list[float] = []
    tr = None
    wall = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        tr = vofabrik.plan(scene)
        wall.append(time.perf_counter() - t0)
        times += [s.compute_time for s in tr.steps]
    assert tr is not None
    near = near_counts(scene, tr.positions)
    reached = sum(g.status.value == "reached" for g in tr.goals)
    return {
        "scene": scene.name,
        "spheres": len(scene.spheres.radii),
        "steps": len(tr.steps),
        "goals": f"{reached}/{len(tr.goals)}",
        "near_median": float(np.median(near)),
        "near_max": int(near.max()),
        "step_ms": stats_ms(times),
        "run_s": float(np.median(wall)),
        "min_clearance": float(min((s.clearance for s in tr.steps), default=np.nan)),
    }


def slope(x: list[float], y: list[float]) -> float:
    """Exponent of a least-squares power law ``y ~ x^k`` (log-log slope)."""
    lx, ly = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    return float(np.polyfit(lx, ly, 1)[0])


def plots(out: dict[str, Any]) -> list[str]:
    """The two PNGs (when matplotlib is installed); their paths relative to docs/."""
    try:
        from vofabrik.viz.benchmark_plots import plot_scaling
    except ImportError:
        return []
    IMG.mkdir(parents=True, exist_ok=True)
    j = [
        {"joints": r["joints"], "median": r["step_ms"]["median"], "p95": r["step_ms"]["p95"]}
        for r in out["joints"]
    ]
    fig = plot_scaling(
        j,
        "joints",
        ["median", "p95"],
        logx=True,
        logy=True,
        xlabel="joints (snake, 0.15 m links)",
        ylabel="planner step time [ms]",
        title="Step time against the number of joints",
    )
    fig.savefig(IMG / "scaling-joints.png")
    o = [
        {
            "spheres": r["spheres"],
            "layout": f"{r['layout']}: median",
            "ms": r["step_ms"]["median"],
        }
        for r in out["obstacles"]
    ] + [
        {"spheres": r["spheres"], "layout": f"{r['layout']}: p95", "ms": r["step_ms"]["p95"]}
        for r in out["obstacles"]
    ]
    fig = plot_scaling(
        o,
        "spheres",
        "ms",
        group="layout",
        logx=True,
        logy=True,
        xlabel="obstacle spheres in the scene (point cloud in the cavity)",
        ylabel="planner step time [ms]",
        title="Float Arm: step time against the obstacles",
    )
    fig.savefig(IMG / "scaling-obstacles.png")
    return ["img/scaling-joints.png", "img/scaling-obstacles.png"]


def markdown(out: dict[str, Any], images: list[str]) -> str:
    """The doc section: both tables, the fitted exponents, the plots."""
    m = out["meta"]
    lines = [
        machine_line(m),
        "",
        "#### Joints",
        "",
        "Snakes of n joints (`vofabrik.robots.snake(n)`: fixed links of 0.15 m and radius 0.04 m, "
        "so the arm is n × 0.15 m long; limits ±45°), straight along +x, one goal 0.25 m back, "
        "aside and up from the tip, a 5 cm sphere 0.15 m beyond the goal and four 8 cm "
        f"spheres beside the arm; at most {out['settings']['snake_steps']} steps, "
        f"{out['settings']['repeats']} runs pooled. Spheres near the arm: within the planner's "
        f"`NEAR` ({NEAR} m) of it, median over the trajectory's configurations.",
        "",
        "| joints | arm length [m] | steps | goal | spheres near the arm | median step [ms] "
        "| p95 [ms] | mean [ms] | median per joint [µs] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in out["joints"]:
        s = r["step_ms"]
        lines.append(
            f"| {r['joints']} | {r['joints'] * LINK:.1f} | {r['steps']} | {r['goals']} "
            f"| {fmt(r['near_median'])} | {fmt(s['median'])} | {fmt(s['p95'])} "
            f"| {fmt(s['mean'])} | {fmt(1e3 * s['median'] / r['joints'])} |"
        )
    lines += [
        "",
        f"Fitted exponent of the median step time against the joints (log-log least squares): "
        f"**{fmt(out['fits']['joints'], 2)}** (1 is linear).",
        "",
        "#### Obstacle spheres",
        "",
        "The Float Arm from `extended` with the cavity experiment's goals and, instead of the "
        "cavity's walls, a seeded random point cloud of N points (balls of 1 cm) in the cavity's "
        "interior; *uniform*: anywhere more than 0.12 m to the side of the arm's plane y = 0 (the "
        "spheres near the arm grow with N); *far*: 10 points 0.12 to 0.2 m to the side (the "
        "same for every N), the other N - 10 in slabs 0.4 to 0.5 m to the side (the spheres "
        "near the arm stay the same). At most "
        f"{out['settings']['cloud_steps']} steps per goal, {out['settings']['repeats']} runs "
        "pooled.",
        "",
        "| layout | spheres | spheres near the arm, median (max) | steps | goals | median step "
        "[ms] | p95 [ms] | mean [ms] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in out["obstacles"]:
        s = r["step_ms"]
        lines.append(
            f"| {r['layout']} | {r['spheres']} | {fmt(r['near_median'])} ({r['near_max']}) "
            f"| {r['steps']} | {r['goals']} | {fmt(s['median'])} | {fmt(s['p95'])} "
            f"| {fmt(s['mean'])} |"
        )
    f = out["fits"]
    lines += [
        "",
        "Fitted exponents of the median step time against the number of spheres in the scene: "
        f"*far* **{fmt(f['far'], 2)}**, *uniform* **{fmt(f['uniform'], 2)}** (0: independent of "
        "the obstacles; the *uniform* layout's spheres near the arm grow about linearly with N).",
    ]
    for layout in ("far", "uniform"):
        rows = [r for r in out["obstacles"] if r["layout"] == layout]
        if len(rows) < 2:
            continue
        a, b = rows[0], rows[-1]
        lines += [
            "",
            f"*{layout}*: from {a['spheres']} to {b['spheres']} spheres "
            f"({b['spheres'] / a['spheres']:.0f}×) the spheres near the arm go from "
            f"{fmt(a['near_median'])} to {fmt(b['near_median'])}, the median step from "
            f"{fmt(a['step_ms']['median'])} to {fmt(b['step_ms']['median'])} ms "
            f"({b['step_ms']['median'] / a['step_ms']['median']:.1f}×) and the p95 from "
            f"{fmt(a['step_ms']['p95'])} to {fmt(b['step_ms']['p95'])} ms "
            f"({b['step_ms']['p95'] / a['step_ms']['p95']:.1f}×).",
        ]
    j = out["joints"]
    if len(j) >= 2:
        a, b = j[0], j[-1]
        grow = b["step_ms"]["median"] / a["step_ms"]["median"]
        lines += [
            "",
            f"Joints: from {a['joints']} to {b['joints']} ({b['joints'] / a['joints']:.0f}×) the "
            f"median step goes from {fmt(a['step_ms']['median'])} to "
            f"{fmt(b['step_ms']['median'])} ms ({grow:.1f}×), the p95 from "
            f"{fmt(a['step_ms']['p95'])} to {fmt(b['step_ms']['p95'])} ms.",
        ]
    for img in images:
        lines += ["", f"![{Path(img).stem}]({img})"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="tiny version for CI (no doc, no plots)")
    ap.add_argument("--repeats", type=int, default=None, help="runs per case (default 3)")
    ap.add_argument("--json", type=Path, default=None, help="raw numbers (default results/)")
    ap.add_argument("--no-doc", action="store_true", help="do not rewrite docs/benchmarks.md")
    args = ap.parse_args(argv)
    smoke = args.smoke
    repeats = args.repeats or (1 if smoke else 3)
    joints = JOINTS[:2] if smoke else JOINTS
    cloud = CLOUD[:2] if smoke else CLOUD
    snake_steps, cloud_steps, goals = (3, 3, 1) if smoke else (40, 60, 4)
    load_start, probe_start = load(), probe_ms()
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    vofabrik.plan(snake_scene(8, 2))  # warm-up: numba cache
    rows_j = []
    for n in joints:
        r = measure(snake_scene(n, snake_steps), repeats)
        r["joints"] = n
        print(f"joints {n}: {r['goals']} steps {r['steps']} {r['step_ms']}", flush=True)
        rows_j.append(r)
    rows_o = []
    for layout in ("far", "uniform"):
        for n in cloud:
            r = measure(cloud_scene(n, layout, cloud_steps, goals), repeats)
            r["layout"] = layout
            print(
                f"{layout} {n}: spheres {r['spheres']} near {r['near_median']} {r['goals']} "
                f"{r['step_ms']}",
                flush=True,
            )
            rows_o.append(r)
    numba.set_num_threads(before)

    def fit(rows: list[dict[str, Any]], x: str) -> float:
        return slope([r[x] for r in rows], [r["step_ms"]["median"] for r in rows])

    command = "python3 benchmarks/scaling.py" + (" --smoke" if smoke else "")
    out = {
        "meta": meta(command, load_start, probe_start),
        "settings": {
            "repeats": repeats,
            "snake_steps": snake_steps,
            "cloud_steps": cloud_steps,
            "link_length": LINK,
            "link_radius": RADIUS,
            "point_radius": POINT_RADIUS,
            "near": NEAR,
            "seed": SEED,
        },
        "joints": rows_j,
        "obstacles": rows_o,
        "fits": {
            "joints": fit(rows_j, "joints"),
            "far": fit([r for r in rows_o if r["layout"] == "far"], "spheres"),
            "uniform": fit([r for r in rows_o if r["layout"] == "uniform"], "spheres"),
        },
    }
    text = json.dumps(out, indent=1)
    if smoke:
        if args.json:
            args.json.write_text(text, encoding="utf-8")
        print(markdown(out, []))
        return 0
    RESULTS.mkdir(parents=True, exist_ok=True)
    (args.json or RESULTS / "scaling.json").write_text(text, encoding="utf-8")
    images = plots(out)
    block = markdown(out, images)
    if not args.no_doc:
        write_section("scaling", "benchmarks/scaling.py", "## Scaling", block)
    print(block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
