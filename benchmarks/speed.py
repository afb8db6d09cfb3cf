"""Speed: the planner's step time on the built-in cavity experiment, cold start, batch IK rate.

Run ``python3 benchmarks/speed.py`` (a few minutes on two cores): writes
``benchmarks/results/speed.json`` and the "Speed" section of ``docs/benchmarks.md`` (between its
markers). ``--smoke`` runs a tiny version (one goal, a few steps, a few queries) for CI, writes
only ``--json`` if given and leaves the doc alone.

* **Step time**: ``vofabrik.plan`` on ``cavity-extended`` and ``cavity-wrapped``, numba limited
  to one thread (the planner is single-threaded anyway); each step's ``compute_time`` (the
  planner's own figure, every fall-back try included), pooled over the runs, after a whole
  warm-up plan that loads the numba cache (or compiles it in a fresh clone).
* **Cold start**: a fresh ``python3`` process (numba cache present) imports vofabrik, loads the
  scene and plans one step; the times inside the process and the whole process's wall time.
* **Batch IK**: :func:`vofabrik.solve_ik_batch` on seeded targets with 1 thread and with every
  thread; the same targets one by one with ``solve_ik`` for comparison; with the cavity scene, the
  obstacle-aware queries.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numba
import numpy as np

import vofabrik

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_common import (
    RESULTS,
    fmt,
    load,
    machine_line,
    meta,
    probe_ms,
    stats_ms,
    write_section,
)

SCENES = ("cavity-extended", "cavity-wrapped")
#: The issue's targets [ms] and the paper's VO-FABRIK figure (mean ± std per step) [ms].
TARGET_MEDIAN_MS = 0.2
TARGET_P95_MS = 1.0
TARGET_COLD_S = 2.0
PAPER_MEAN_MS = 15.0
PAPER_STD_MS = 7.0
SEED = 20261213

COLD_CODE = """
import json, sys, time
t0 = time.perf_counter()
import vofabrik
from dataclasses import replace
t1 = time.perf_counter()
s = vofabrik.load_scene(sys.argv[1])
s = replace(s, goals=s.goals[:1], max_steps=1)
t2 = time.perf_counter()
tr = vofabrik.plan(s)
t3 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "scene": t2 - t1, "plan": t3 - t2, "steps": len(tr.steps)}))
"""


def plan_times(name: str, repeats: int, smoke: bool) -> dict[str, Any]:
    """Step times of planning the built-in scene ``name`` ``repeats`` times (after a warm-up)."""
    scene = vofabrik.load_scene(name)
    if smoke:
        scene = replace(scene, goals=scene.goals[:1], max_steps=3)
    # warm-up: a whole plan, so that every kernel the timed runs call is loaded from the numba
    # cache, or compiled when there is none (a two-step warm-up left kernels first used later,
    # as in the wrapped start's held steps, to compile inside a timed step: 1.9 s, fresh clone)
    vofabrik.plan(scene)
    times: list[float] = []
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        tr = vofabrik.plan(scene)
        wall = time.perf_counter() - t0
        # the bridge fallback's steps are computed all at once (its time is on the first one)
        own = [s.compute_time for s in tr.steps if s.status.value != "bridged"]
        times += own
        runs.append(
            {
                "median_ms": 1e3 * float(np.median(own)) if own else float("nan"),
                "probe_after_ms": probe_ms(),
                "steps": len(tr.steps),
                "bridged": sum(s.status.value == "bridged" for s in tr.steps),
                "goals": [g.status.value for g in tr.goals],
                "wall_s": wall,
                "same_as_first": bool(
                    np.array_equal(tr.positions, runs[0]["positions"]) if runs else True
                ),
                "positions": tr.positions,
            }
        )
    for r in runs:
        r.pop("positions")
    st = stats_ms(times)
    reached = sum(g == "reached" for g in runs[0]["goals"])
    return {
        "scene": name,
        "repeats": repeats,
        "steps_per_run": runs[0]["steps"],
        "goals_reached": f"{reached}/{len(runs[0]['goals'])}",
        "runs": runs,
        "step_ms": st,
        "step_s": times,
    }


def cold_start(name: str, repeats: int) -> dict[str, Any]:
    """Fresh-process timings (the numba cache was loaded by this process already)."""
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = subprocess.run(
            [sys.executable, "-c", COLD_CODE, name], capture_output=True, text=True, check=True
        )
        wall = time.perf_counter() - t0
        inner = json.loads(out.stdout.strip().splitlines()[-1])
        inner["process"] = wall
        samples.append(inner)
    keys = ("import", "scene", "plan", "process")
    return {
        "scene": name,
        "repeats": repeats,
        "samples": samples,
        "median_s": {k: float(np.median([s[k] for s in samples])) for k in keys},
    }


def _timed(fn, repeats: int) -> tuple[float, Any]:  # type: ignore[no-untyped-def]
    """Median wall time of ``repeats`` calls [s] and the last result."""
    out = None
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), out


def batch_rates(n_free: int, n_scene: int, repeats: int, smoke: bool) -> dict[str, Any]:
    """Queries per second of the batch API, free space and in the cavity, 1 and all threads."""
    arm = vofabrik.robots.float_arm()
    rng = np.random.default_rng(SEED)
    qs = rng.uniform(arm.lower, arm.upper, size=(n_free, arm.n_joints))
    free = arm.forward_kinematics(qs)[:, -1]
    q0 = arm.home("extended")
    cavity = vofabrik.load_scene("cavity-extended")
    inside = np.column_stack(
        [
            rng.uniform(1.7, 2.8, n_scene),
            rng.uniform(-0.35, 0.35, n_scene),
            rng.uniform(-0.35, 0.35, n_scene),
        ]
    )
    scene_kw = {"max_iter": 30} if smoke else {}
    # warm-up (compile or load the cache)
    vofabrik.solve_ik_batch(arm, free[:2], q0)
    vofabrik.solve_ik_batch(arm, inside[:1], cavity.start, cavity, max_iter=5)
    threads = sorted({1, int(numba.config.NUMBA_NUM_THREADS)})
    rows = []
    for kind, targets, start, scene, reps in (
        ("free space (solve_ik)", free, q0, None, repeats),
        ("cavity-extended (VO-FABRIK)", inside, cavity.start, cavity, 1),
    ):
        first = None
        for th in threads:
            kw = scene_kw if scene is not None else {}
            dt, res = _timed(
                lambda t=targets, s=start, sc=scene, th=th, kw=kw: vofabrik.solve_ik_batch(
                    arm, t, s, sc, threads=th, **kw
                ),
                reps,
            )
            same = True
            if first is None:
                first = res
            else:
                same = bool(np.array_equal(first.q, res.q)) and bool(
                    np.array_equal(first.iterations, res.iterations)
                )
            rows.append(
                {
                    "kind": kind,
                    "queries": len(targets),
                    "threads": th,
                    "seconds": dt,
                    "qps": len(targets) / dt,
                    "converged": float(np.mean(res.converged)),
                    "identical_to_1_thread": same,
                    "spheres_median": float(np.median(res.spheres)) if scene is not None else 0,
                }
            )
    numba.set_num_threads(1)
    t0 = time.perf_counter()
    for t in free:
        vofabrik.solve_ik(arm, t, q0)
    loop = time.perf_counter() - t0
    numba.set_num_threads(int(numba.config.NUMBA_NUM_THREADS))
    return {
        "rows": rows,
        "solve_ik_loop": {"queries": len(free), "seconds": loop, "qps": len(free) / loop},
        "free_targets": "tips of seeded uniform random configurations within the limits",
        "scene_targets": "seeded uniform in x 1.7-2.8, |y|, |z| <= 0.35 m (inside the cavity)",
        "start": "extended",
    }


def _run_medians(p: dict[str, Any]) -> str:
    """Each run's median step and the probe after it, ``0.18 (2.1), ...``."""
    return ", ".join(
        f"{fmt(r['median_ms'])} ({r['probe_after_ms']:.2f})" for r in p["runs"] if "median_ms" in r
    )


def markdown(out: dict[str, Any]) -> str:
    """The doc section: step times against the targets, cold start, batch rates."""
    m = out["meta"]
    lines = [
        machine_line(m),
        "",
        "#### Planner step time, one core",
        "",
        "The built-in experiment (`vofabrik.load_scene(name)`, Float Arm, 1241 obstacle spheres), "
        f"{out['plans'][0]['repeats']} runs each, every step's own compute time (all fall-back "
        "tries included) pooled. Targets of issue 4: median ≤ "
        f"{TARGET_MEDIAN_MS} ms, p95 ≤ {TARGET_P95_MS} ms; the paper's Python VO-FABRIK: "
        f"{PAPER_MEAN_MS:g} ± {PAPER_STD_MS:g} ms (mean ± std).",
        "",
        "The last column gives each run's own median and the CPU probe right after it: on a "
        "virtual machine whose speed drifts, it shows how far the pooled figures mix states.",
        "",
        "| scene | goals reached | steps per run | median [ms] | p95 [ms] | mean [ms] | max [ms] "
        "| median ≤ 0.2 ms | p95 ≤ 1 ms | paper's 15 ms ÷ our median "
        "| each run's median [ms] (probe after it [ms]) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in out["plans"]:
        s = p["step_ms"]
        ok_m = "yes" if s["median"] <= TARGET_MEDIAN_MS else "**no**"
        ok_p = "yes" if s["p95"] <= TARGET_P95_MS else "**no**"
        ratio = PAPER_MEAN_MS / s["median"] if s["median"] > 0 else float("nan")
        lines.append(
            f"| {p['scene']} | {p['goals_reached']} | {p['steps_per_run']} | {fmt(s['median'])} "
            f"| {fmt(s['p95'])} | {fmt(s['mean'])} | {fmt(s['max'])} | {ok_m} | {ok_p} "
            f"| {fmt(ratio)}× | {_run_medians(p)} |"
        )
    c = out["cold"]["median_s"]
    ok = "yes" if c["process"] < TARGET_COLD_S else "**no**"
    lines += [
        "",
        "#### Cold start",
        "",
        f"A fresh `python3` process with the numba cache present: import vofabrik, load "
        f"`{out['cold']['scene']}`, plan one step (median of {out['cold']['repeats']} processes). "
        f"Target: under {TARGET_COLD_S:g} s.",
        "",
        "| import vofabrik [s] | load the scene [s] | first plan call, one step [s] "
        "| whole process, interpreter start to exit [s] | under 2 s |",
        "|---|---|---|---|---|",
        f"| {fmt(c['import'])} | {fmt(c['scene'])} | {fmt(c['plan'])} | {fmt(c['process'])} "
        f"| {ok} |",
        "",
        "#### Batch IK throughput",
        "",
        "`vofabrik.solve_ik_batch(robot, targets, q0, scene, threads=...)` on the Float Arm from "
        f"its `{out['batch']['start']}` home. Free space: {out['batch']['free_targets']} "
        "(joint-limited FABRIK, bit-identical to `solve_ik` one by one). In the cavity: "
        f"{out['batch']['scene_targets']}, each query a VO-FABRIK IK against the obstacles and "
        "the arm itself (joint limits only, no speed bound; many of these targets cannot be "
        "reached from the straight arm in one query, so the unconverged ones run to the "
        "iteration cap and dominate the time). Each query is independent and writes only its "
        "own row: the column *identical* compares the whole result with the 1-thread run.",
        "",
        "| queries | kind | threads | time [s] | queries / s | converged | identical | spheres "
        "per query (median working set) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in out["batch"]["rows"]:
        sph = fmt(r["spheres_median"]) if r["spheres_median"] else "—"
        lines.append(
            f"| {r['queries']} | {r['kind']} | {r['threads']} | {fmt(r['seconds'])} "
            f"| {fmt(r['qps'])} | {r['converged']:.0%} | {'yes' if r['identical_to_1_thread'] else '**no**'} "  # noqa: E501
            f"| {sph} |"
        )
    loop = out["batch"]["solve_ik_loop"]
    lines += [
        f"| {loop['queries']} | free space, `solve_ik` in a Python loop | 1 | "
        f"{fmt(loop['seconds'])} | {fmt(loop['qps'])} | | | |",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="tiny version for CI (no doc)")
    ap.add_argument("--repeats", type=int, default=None, help="planner runs per scene (default 3)")
    ap.add_argument("--json", type=Path, default=None, help="raw numbers (default results/)")
    ap.add_argument("--no-doc", action="store_true", help="do not rewrite docs/benchmarks.md")
    args = ap.parse_args(argv)
    smoke = args.smoke
    repeats = args.repeats or (1 if smoke else 3)
    load_start, probe_start = load(), probe_ms()
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    plans = []
    for name in SCENES:
        p = plan_times(name, repeats, smoke)
        print(f"{name}: {p['goals_reached']} {p['step_ms']}", flush=True)
        plans.append(p)
    numba.set_num_threads(before)
    cold = cold_start(SCENES[0], 1 if smoke else 3)
    print(f"cold start: {cold['median_s']}", flush=True)
    batch = batch_rates(40 if smoke else 2000, 3 if smoke else 100, 1 if smoke else 3, smoke)
    for r in batch["rows"]:
        print(f"batch: {r}", flush=True)
    command = "python3 benchmarks/speed.py" + (" --smoke" if smoke else "")
    out = {
        "meta": meta(command, load_start, probe_start),
        "plans": plans,
        "cold": cold,
        "batch": batch,
    }
    text = json.dumps(out, indent=1)
    block = markdown(out)
    if smoke:
        if args.json:
            args.json.write_text(text, encoding="utf-8")
        print(block)
        return 0
    RESULTS.mkdir(parents=True, exist_ok=True)
    (args.json or RESULTS / "speed.json").write_text(text, encoding="utf-8")
    if not args.no_doc:
        write_section("speed", "benchmarks/speed.py", "## Speed", block)
    print(block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
