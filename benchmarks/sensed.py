"""Sensed scenes: the cost of a 10 000-point cloud updated before every planning step.

Run ``python3 benchmarks/sensed.py`` (about 10 s once compiled): plans the built-in
``cavity-extended`` experiment without a sensor and with one in two cases, prints a Markdown table
(step time with and without updates, the update's own cost, their sum), writes
``benchmarks/results/sensed.json`` and the generated block of ``docs/sensed.md`` ("Cost per
step"). ``--smoke`` runs a few steps for CI and writes only ``--json`` if given.

The sensor gives 5 frames a second, so with the 0.2 s step every step gets a new frame of 10 000
points, voxel 5 cm, with fresh seeded noise each frame (so the occupied voxels change):

* ``camera``: the scene keeps its modelled walls; the cloud adds 9 000 points on the cavity's inner
  walls as a depth camera at the opening would see them (a regular pixel grid, 2 mm of depth
  noise) and a 1 000-point ball of 5 cm radius moving along the side wall (y = 0.35 m) at 0.1 m/s.
  The walls are known twice (model and cloud).
* ``cloud only``: the scene's modelled obstacles are removed; the cloud is the only source of
  obstacles, as a perception pipeline's fused map would be: points on a regular grid (spacing
  under the voxel) on every surface of the wall and the cavity (both faces of the wall with the
  opening, its rims, the cavity's inner faces), 2 mm of noise along each surface's normal, plus
  the same moving ball, 10 000 points in all.

The frames are made before planning (their making is not timed); the update timed is what the
planner does on a new frame: the voxel cover of the 10 000 points and the rebuild of the sphere
arrays and of the grid over the static spheres.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numba
import numpy as np

import vofabrik
from vofabrik.geometry.cover import voxel_spheres
from vofabrik.scene.builtin import BACK_X, HALF, OPENING, WALL_T, WALL_X
from vofabrik.scene.sensed import Sensor

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_common import RESULTS, ROOT, load, machine_line, meta, probe_ms, stats_ms, write_section

RATE = 5.0
VOXEL = 0.05
POINTS = 10_000
WALL_POINTS = 9_000
BALL_POINTS = 1_000
SEED = 20261214
DOC = ROOT / "docs" / "sensed.md"


def wall_pixels(n: int) -> np.ndarray:
    """``n`` points on the cavity's inner back, top, bottom and side walls, on a regular grid of
    rays from a camera at the opening (x = WALL_X + WALL_T, on the axis), ``(n, 3)`` [m]."""
    side = int(np.ceil(np.sqrt(n)))
    u, v = np.meshgrid(np.linspace(-1, 1, side), np.linspace(-1, 1, side), indexing="ij")
    cam = np.array([WALL_X + WALL_T, 0.0, 0.0])
    depth = BACK_X - cam[0]
    ray = np.stack([np.ones(u.size), 0.9 * u.ravel(), 0.9 * v.ravel()], axis=1)
    # the first wall each ray meets: back (x = BACK_X) or a side (|y| or |z| = HALF)
    s_back = depth / ray[:, 0]
    with np.errstate(divide="ignore"):
        s_y = np.where(ray[:, 1] != 0, HALF / np.abs(ray[:, 1]), np.inf)
        s_z = np.where(ray[:, 2] != 0, HALF / np.abs(ray[:, 2]), np.inf)
    s = np.minimum(s_back, np.minimum(s_y, s_z))
    return (cam + s[:, None] * ray)[:n]


def ball(n: int, radius: float, rng: np.random.Generator) -> np.ndarray:
    u = rng.normal(size=(n, 3))
    return u / np.linalg.norm(u, axis=1)[:, None] * radius * rng.uniform(0, 1, (n, 1)) ** (1 / 3)


def _face(axis: int, value: float, lo, hi, spacing: float, hole: float | None = None):
    """Points on a regular grid (spacing at most ``spacing`` [m], both edges included) on the
    axis-aligned rectangle where coordinate ``axis`` is ``value``, the other two coordinates (in
    increasing axis order) from ``lo`` to ``hi`` [m], less the open square ``|u|, |v| < hole``;
    ``(k, 3)``, and the face's unit normal ``(3,)``."""
    g = [np.linspace(lo[k], hi[k], int(np.ceil((hi[k] - lo[k]) / spacing)) + 1) for k in range(2)]
    u, v = (a.ravel() for a in np.meshgrid(*g, indexing="ij"))
    if hole is not None:
        keep = ~((np.abs(u) < hole) & (np.abs(v) < hole))
        u, v = u[keep], v[keep]
    p = np.empty((len(u), 3))
    p[:, axis] = value
    p[:, [r for r in range(3) if r != axis]] = np.stack([u, v], axis=1)
    return p, np.eye(3)[axis]


def wall_surfaces(spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Points on every surface of the modelled wall and cavity (the wall's front and back faces
    around the opening, the opening's four rims, the cavity's back, top, bottom and sides), on
    regular grids at most ``spacing`` [m] apart: points ``(k, 3)`` [m], their faces' normals."""
    x0, x1, out = WALL_X, WALL_X + WALL_T, HALF + WALL_T
    faces = [
        _face(0, BACK_X, (-HALF, -HALF), (HALF, HALF), spacing),
        _face(2, HALF, (x1, -HALF), (BACK_X, HALF), spacing),
        _face(2, -HALF, (x1, -HALF), (BACK_X, HALF), spacing),
        _face(1, HALF, (x1, -HALF), (BACK_X, HALF), spacing),
        _face(1, -HALF, (x1, -HALF), (BACK_X, HALF), spacing),
        _face(0, x1, (-HALF, -HALF), (HALF, HALF), spacing, OPENING),
        _face(0, x0, (-out, -out), (out, out), spacing, OPENING),
        _face(1, OPENING, (x0, -OPENING), (x1, OPENING), spacing),
        _face(1, -OPENING, (x0, -OPENING), (x1, OPENING), spacing),
        _face(2, OPENING, (x0, -OPENING), (x1, OPENING), spacing),
        _face(2, -OPENING, (x0, -OPENING), (x1, OPENING), spacing),
    ]
    pts = np.concatenate([f[0] for f in faces])
    normals = np.concatenate([np.broadcast_to(f[1], f[0].shape) for f in faces])
    return pts, normals


def surface_spacing(n: int) -> float:
    """The smallest grid spacing [m] (to 0.1 mm) at which :func:`wall_surfaces` has <= ``n``
    points."""
    lo, hi = 0.005, 0.2
    while hi - lo > 1e-4:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if len(wall_surfaces(mid)[0]) > n else (lo, mid)
    return hi


def _ball_centre(t: float) -> np.ndarray:
    """The moving ball's centre at ``t`` [s]: back and forth between x = 2.0 and 2.8 at 0.1 m/s."""
    return np.array([2.0 + 0.8 * abs(((0.1 * t / 0.8) % 2.0) - 1.0), 0.35, 0.0])


def frames(count: int) -> list[tuple[float, np.ndarray]]:
    """``camera`` case: ``count`` frames at :data:`RATE`, walls seen from the opening with fresh
    depth noise, and the moving ball."""
    walls = wall_pixels(WALL_POINTS)
    rng = np.random.default_rng(SEED)
    shape = ball(BALL_POINTS, 0.05, rng)
    out = []
    for k in range(count):
        t = k / RATE
        noisy = walls + rng.normal(0.0, 0.002, walls.shape)
        out.append((t, np.concatenate([noisy, shape + _ball_centre(t)])))
    return out


def cloud_only_frames(count: int) -> tuple[list[tuple[float, np.ndarray]], float]:
    """``cloud only`` case: ``count`` frames of :data:`POINTS` points, every wall surface on a
    regular grid (about 9 000 points, fresh 2 mm noise along the normals) and the moving ball
    (the rest); and the grid spacing [m]."""
    spacing = surface_spacing(WALL_POINTS)
    walls, normals = wall_surfaces(spacing)
    rng = np.random.default_rng(SEED + 1)
    shape = ball(POINTS - len(walls), 0.05, rng)
    out = []
    for k in range(count):
        t = k / RATE
        noisy = walls + normals * rng.normal(0.0, 0.002, (len(walls), 1))
        out.append((t, np.concatenate([noisy, shape + _ball_centre(t)])))
    return out, spacing


def run(scene: vofabrik.Scene, sensor: Sensor | None) -> dict[str, list]:
    """One planning run: each step's planning time and, with a sensor, its update time [s]."""
    tr = vofabrik.plan(scene, sensor=sensor)
    return {
        "steps": [s.compute_time for s in tr.steps],
        "updates": tr.meta["sensor"]["update_times"] if sensor is not None else [],
        "goals": [g.status.value for g in tr.goals],
    }


def summary(runs: list[dict[str, list]], sensed: bool) -> dict[str, Any]:
    """Statistics over pooled runs [ms], and the last run's goal statuses."""
    steps = [x for r in runs for x in r["steps"]]
    out: dict[str, Any] = {"step_ms": stats_ms(steps), "goals": runs[-1]["goals"]}
    # each run's own median (steps, or steps + updates): a slow spell of the machine shows as a
    # run slower in every case, the runs being interleaved
    each = [np.add(r["steps"], r["updates"]) if sensed else r["steps"] for r in runs]
    out["run_medians_ms"] = [1e3 * float(np.median(x)) for x in each]
    if sensed:
        updates = [x for r in runs for x in r["updates"]]
        out["update_ms"] = stats_ms(updates)
        out["total_ms"] = stats_ms(np.add(steps, updates))
    return out


def cover_ms(sensor: Sensor, count: int) -> dict[str, float]:
    """The voxel cover of frames ``1 .. count`` in turn, each frame fresh from memory as in a
    run (not the same frame again and again, which the cache and branch predictor learn) [ms]."""
    out = []
    for k in range(1, count + 1):
        pts = sensor.frame(k).cloud.points
        t0 = time.perf_counter()
        voxel_spheres(pts, 0.0, VOXEL)
        out.append(time.perf_counter() - t0)
    return stats_ms(out)


def placements() -> str:
    """The planning test's dropping ball at 18 places along and beside the Float Arm tip's
    straight path (``--placements``): which runs reach the goal and whether each passes the FCL
    check against its frames (needs ``vofabrik[check]``); each run planned without and with the
    global fallback (``fallback=True``: an RRT tip path when the steps stall)."""
    from vofabrik.safety.fcl import ViolationKind

    rng = np.random.default_rng(7)
    u = rng.normal(size=(40, 3))
    blob = 0.02 * u / np.linalg.norm(u, axis=1)[:, None] * rng.uniform(0, 1, (40, 1)) ** (1 / 3)
    scene = vofabrik.Scene(
        vofabrik.robots.float_arm(), np.zeros(19), [[2.4, 0.6, 0.0]], (), max_steps=150
    )
    tip, goal, side = np.array([2.85, 0, 0]), np.array([2.4, 0.6, 0]), np.array([0.8, 0.6, 0])
    rows = [
        "| along | beside [m] | goal | steps | FCL violations | min clearance [m] "
        "| with the fallback: goal (method) | steps | FCL violations | min clearance [m] |"
    ]
    rows.append("|---|---|---|---|---|---|---|---|---|---|")
    for frac in (0.3, 0.5, 0.7):
        for d in (-0.1, -0.07, -0.04, 0.04, 0.07, 0.1):
            spot = tip + frac * (goal - tip) + d * side

            def cloud(t: float, spot: np.ndarray = spot) -> np.ndarray:
                return blob + spot + np.array([0.0, 0.0, max(0.0, 0.3 - 0.5 * t)])

            sensor = Sensor.from_callable(cloud, 10.0, voxel=0.02)
            cells = [f"{frac}", f"{d:+.2f}"]
            for fallback in (False, True):
                tr = vofabrik.plan(scene, sensor=sensor, fallback=fallback)
                rep = vofabrik.check(scene, tr, sensor=sensor)
                bad = [v for v in rep.violations if v.kind is not ViolationKind.GOAL]
                g = tr.goals[0]
                label = f"{g.status.value} ({g.method.value})" if fallback else g.status.value
                cells += [label, f"{len(tr.steps)}", f"{len(bad)}"]
                cells.append(f"{rep.min_obstacle_clearance:.4f}")
            rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--smoke", action="store_true", help="a few steps, for CI")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--placements", action="store_true", help="the test ball at 18 places instead")
    args = ap.parse_args(argv)
    if args.placements:
        print(placements())
        return 0
    la, probe_start = load(), probe_ms()
    numba.set_num_threads(1)
    scene = vofabrik.load_scene("cavity-extended")
    if args.smoke:
        scene = replace(scene, goals=scene.goals[:1], max_steps=3)
    n_frames = 4 if args.smoke else int(RATE * scene.time_step * scene.max_steps * 4) + 1
    n_frames = min(n_frames, 400)
    bare = replace(scene, obstacles=())
    fused, spacing = cloud_only_frames(n_frames)
    cases = {
        "camera": (scene, Sensor.from_frames(frames(n_frames), voxel=VOXEL)),
        "cloud only": (bare, Sensor.from_frames(fused, voxel=VOXEL)),
    }
    wall_points = {"camera": WALL_POINTS, "cloud only": len(wall_surfaces(spacing)[0])}
    for sc, sensor in cases.values():  # warm-up (compilation)
        vofabrik.plan(replace(sc, goals=sc.goals[:1], max_steps=2), sensor=sensor)
    repeats = 1 if args.smoke else args.repeats
    runs: dict[str, list] = {"base": [], **{name: [] for name in cases}}
    for _ in range(repeats):  # interleaved, so that changes in the machine's load hit all alike
        runs["base"].append(run(scene, None))
        for name, (sc, sensor) in cases.items():
            runs[name].append(run(sc, sensor))
    out_cases = []
    for name, (sc, sensor) in cases.items():
        f0 = sensor.frame(1)
        c, _ = voxel_spheres(f0.cloud.points, 0.0, VOXEL)
        out_cases.append(
            {
                "name": name,
                "points_per_frame": len(f0.cloud.points),
                "wall_points": wall_points[name],
                "spheres_per_frame": len(c),
                "scene_spheres": len(sc.spheres.radii),
                **summary(runs[name], True),
                "voxel_cover_ms": cover_ms(sensor, n_frames - 1),
            }
        )
    data = {
        "meta": meta(
            "python3 benchmarks/sensed.py" + (" --smoke" if args.smoke else ""), la, probe_start
        ),
        "voxel": VOXEL,
        "rate_hz": RATE,
        "repeats": repeats,
        "surface_spacing": spacing,
        "without_sensor": summary(runs["base"], False)
        | {"scene_spheres": len(scene.spheres.radii)},
        "cases": out_cases,
    }
    print(table(data))
    out = args.json if args.json else (None if args.smoke else RESULTS / "sensed.json")
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(data, indent=1), encoding="utf-8")
    if not args.smoke and args.json is None:
        write_section("sensed", "benchmarks/sensed.py", "## Cost per step", table(data), doc=DOC)
    return 0


def table(d: dict[str, Any]) -> str:
    """The doc's generated block: what was run, the table, the machine line."""
    b = d["without_sensor"]

    def row(name: str, st: dict[str, float]) -> str:
        return f"| {name} | {st['median']:.3f} | {st['p95']:.3f} | {st['max']:.3f} | {st['n']} |"

    lines = [
        f"`cavity-extended`, a new frame of 10 000 points every step ({d['rate_hz']:g} Hz, 0.2 s "
        f"steps), voxel {d['voxel']} m, {d['repeats']} run{'s' if d['repeats'] != 1 else ''} of "
        "each pooled, interleaved. Without "
        f"a sensor (the scene's {b['scene_spheres']} modelled spheres) the goals were "
        f"{', '.join(b['goals'])}.",
        "",
    ]
    for c in d["cases"]:
        what = (
            f"the scene's {c['scene_spheres']} modelled spheres and"
            if c["scene_spheres"]
            else "no modelled obstacle, only"
        )
        walls = (
            f"{c['wall_points']} on the walls seen from the opening"
            if c["scene_spheres"]
            else f"{c['wall_points']} on every wall surface, {100 * d['surface_spacing']:.1f} cm "
            "apart"
        )
        lines.append(
            f"* **{c['name']}**: {what} {c['points_per_frame']} points a frame ({walls}, "
            f"{c['points_per_frame'] - c['wall_points']} on the ball; {c['spheres_per_frame']} "
            f"voxel spheres); goals {', '.join(c['goals'])}."
        )
    lines += ["", "| per step [ms] | median | p95 | max | steps |", "|---|---|---|---|---|"]
    lines.append(row("step, no sensor (modelled walls)", b["step_ms"]))
    for c in d["cases"]:
        n = c["name"]
        lines += [
            row(f"{n}: step, with sensor (planning only)", c["step_ms"]),
            row(f"{n}: update on a new frame (cover + arrays + grid)", c["update_ms"]),
            row(f"{n}: step + update", c["total_ms"]),
            row(f"{n}: of which voxel cover, successive frames", c["voxel_cover_ms"]),
        ]
    names = ["no sensor (step)"] + [f"{c['name']} (step + update)" for c in d["cases"]]
    per_run = zip(b["run_medians_ms"], *(c["run_medians_ms"] for c in d["cases"]))
    lines += [
        "",
        f"Each run's median [ms], {' / '.join(names)}, in the order run: "
        + ", ".join(" / ".join(f"{x:.3f}" for x in r) for r in per_run)
        + ".",
        "",
        machine_line(d["meta"]),
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
