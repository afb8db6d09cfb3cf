"""The family benchmark: vofabrik, mink and placo on every cavity scene of a folder, one run.

Run: ``python3 benchmarks/family.py`` (the 21 scenes of ``benchmarks/scenes/family``; rewrites
the "Family of cavity scenes" section of ``docs/benchmarks.md`` and
``benchmarks/results/family.json``), ``--scenes DIR`` for another folder (e.g. scenes written by
``benchmarks/family_gen.py``; the doc is then left alone unless ``--doc``), ``--only NAMES``,
``--solvers vofabrik mink``, ``--jobs 2`` (scenes in parallel processes; the times then share
the cores), or ``--smoke`` (3 small scenes, a few steps each: what CI runs; writes nothing).

vofabrik plans each scene with ``vofabrik.plan(scene)`` and its default settings; its figures
count every step (held and stalled ones too) and the whole call's wall time (global searches
included). mink and placo follow the goals as a straight tip path at the tip speed
(``peers.common.reference_path``), set up as the family's README says: per 0.2 s step up to 20
solver iterations, each joint's change per iteration capped at its speed limit × 0.2 s / 20, a
collision constraint between every link and every sphere and between non-adjacent links at
0.02 m (margin + 0.01 m), detection 0.10 m, mink's gain 0.85. Every trajectory is judged by the
same independent check, :func:`vofabrik.check` (Pinocchio + FCL).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import bench_common  # noqa: E402
import peers_bench  # noqa: E402
from peers.common import Problem, problem_for  # noqa: E402
from peers.mink_peer import Mink  # noqa: E402
from peers.placo_peer import Placo  # noqa: E402

import vofabrik  # noqa: E402
from vofabrik.safety.fcl import ViolationKind  # noqa: E402
from vofabrik.scene.scene import Scene  # noqa: E402
from vofabrik.trajectory import StepStatus, Trajectory  # noqa: E402

FAMILY = HERE / "scenes" / "family"
RESULTS = bench_common.RESULTS / "family.json"
SOLVERS = ("vofabrik", "mink", "placo")
#: The smoke run's scenes (the smallest arms), its step budget per goal and its peers' steps.
SMOKE_SCENES = ("fam_100_straight_n12", "fam_110_coil_n12", "fam_115_straight_n12")
SMOKE_STEPS = 12
#: Iterations per 0.2 s step and the constraint settings of the family's README.
ITERATIONS = 20
EXTRA = 0.01
DETECTION = 0.10


class FamilyMink(Mink):
    """mink as the family's README ran it: 20 iterations a step, gain 0.85, 2 cm clearance."""

    iteration_cap = 2.0 * 0.2 / ITERATIONS
    extra_clearance = EXTRA
    gain = 0.85
    detection = DETECTION


class FamilyPlaco(Placo):
    """placo with the same iterations, caps and clearance as :class:`FamilyMink`."""

    iteration_cap = 2.0 * 0.2 / ITERATIONS
    extra_clearance = EXTRA
    trigger = DETECTION


@dataclass
class Row:
    """One solver on one scene."""

    scene: str
    kind: str
    solver: str
    ran: bool = True
    why_not: str = ""
    goals: int = 0
    reached: int = 0
    in_a_row: int = 0
    goal_hits: list[bool] = field(default_factory=list)
    claimed: int = -1
    passed: bool = False
    violations: int = 0
    violation_kinds: list[str] = field(default_factory=list)
    first_violation: str = ""
    missed: str = ""
    steps: int = 0
    wall_s: float = math.nan
    ms_per_step: float = math.nan
    median_ms: float = math.nan
    p95_ms: float = math.nan
    max_ms: float = math.nan
    global_s: float = 0.0
    global_searches: int = 0
    min_clearance: float = math.nan
    check_s: float = math.nan
    check_samples: int = 0
    check_queries: int = 0
    statuses: dict[str, int] = field(default_factory=dict)
    step_times_ms: list[float] = field(default_factory=list)


def kind_of(name: str) -> str:
    """``coil`` or ``straight`` from the scene's name (``other`` when it says neither)."""
    for k in ("coil", "straight"):
        if k in name:
            return k
    return "other"


def scene_paths(folder: Path, only: list[str] | None) -> list[Path]:
    paths = sorted(folder.glob("*.yaml"))
    if only:
        paths = [p for p in paths if p.stem in only or p.name in only]
        missing = sorted(set(only) - {p.stem for p in paths} - {p.name for p in paths})
        if missing:
            raise SystemExit(f"no such scenes in {folder}: {', '.join(missing)}")
    if not paths:
        raise SystemExit(f"no scene files (*.yaml) in {folder}")
    return paths


def global_search(meta: dict) -> tuple[float, int]:
    """Seconds and count of the global searches a trajectory's ``meta`` records: every record
    with a ``compute_time`` (the RRT's tip paths, the bridge's runs)."""
    total, count = 0.0, 0
    stack: list[Any] = [meta]
    while stack:
        x = stack.pop()
        if isinstance(x, dict):
            t = x.get("compute_time")
            if isinstance(t, (int, float)) and math.isfinite(t):
                total += float(t)
                count += 1
            stack += [v for k, v in x.items() if k != "compute_time"]
        elif isinstance(x, list):
            stack += x
    return total, count


def judge(row: Row, scene: Scene, traj: Trajectory) -> None:
    """The independent check's verdict on ``traj``."""
    t0 = time.perf_counter()
    report = vofabrik.check(scene, traj)
    row.check_s = time.perf_counter() - t0
    row.check_samples, row.check_queries = report.samples, report.distance_queries
    row.goals = len(report.goals_reached)
    row.reached = int(sum(report.goals_reached))
    row.goal_hits = [bool(g) for g in report.goals_reached]
    row.in_a_row = next((i for i, g in enumerate(row.goal_hits) if not g), len(row.goal_hits))
    row.passed = report.ok
    bad = [v for v in report.violations if v.kind is not ViolationKind.GOAL]
    row.violations = len(bad)
    row.violation_kinds = sorted({v.kind.value for v in bad})
    if bad:
        v = min(bad, key=lambda v: v.at)
        row.first_violation = f"{v.kind.value} at {v.at:g}: {v.detail}"
    missed = [v.detail for v in report.violations if v.kind is ViolationKind.GOAL]
    row.missed = missed[0] if missed else ""
    row.min_clearance = float(min(report.min_obstacle_clearance, report.min_self_clearance))


def times_into(row: Row, seconds: np.ndarray) -> None:
    ms = 1e3 * np.asarray(seconds, dtype=np.float64)
    if ms.size:
        row.median_ms = float(np.median(ms))
        row.p95_ms = float(np.percentile(ms, 95))
        row.max_ms = float(ms.max())
    row.step_times_ms = [round(float(x), 4) for x in ms]


def run_vofabrik(scene: Scene, kind: str, smoke: bool) -> Row:
    row = Row(scene.name, kind, "vofabrik")
    s = replace(scene, max_steps=SMOKE_STEPS) if smoke else scene
    t0 = time.perf_counter()
    traj = vofabrik.plan(s)
    row.wall_s = time.perf_counter() - t0
    row.steps = len(traj.steps)
    row.ms_per_step = 1e3 * row.wall_s / max(row.steps, 1)
    row.global_s, row.global_searches = global_search(traj.meta)
    whole = (StepStatus.BRIDGED, StepStatus.SEARCHED)  # a search's time, on its first step
    local = [st.compute_time for st in traj.steps if st.status not in whole]
    times_into(row, np.array(local))
    row.statuses = {}
    for st in traj.steps:
        row.statuses[st.status.value] = row.statuses.get(st.status.value, 0) + 1
    for g in traj.goals:
        key = f"goal {g.status.value}"
        row.statuses[key] = row.statuses.get(key, 0) + 1
    row.claimed = sum(g.status.value == "reached" for g in traj.goals)
    judge(row, s, traj)
    return row


def run_peer(cls: type, scene: Scene, kind: str, problem: Problem, smoke: bool) -> Row:
    row = Row(scene.name, kind, cls.name)
    why = cls.available()
    if why:
        row.ran, row.why_not = False, why
        return row
    peer = cls()
    steps = min(SMOKE_STEPS, len(problem.path)) if smoke else len(problem.path)
    try:
        peer.setup(problem)
        t0 = time.perf_counter()
        Q, secs = peer.run(problem, steps)
        wall = time.perf_counter() - t0
    except Exception as exc:  # a peer that breaks is reported, not fatal
        row.ran, row.why_not = False, f"{type(exc).__name__}: {exc}"
        return row
    finally:
        peer.close()
    row.steps = len(Q) - 1
    # placo times its steps in its own process; the others' are timed here, call by call
    row.wall_s = float(np.sum(secs)) if cls.name == "placo" else wall
    row.ms_per_step = 1e3 * row.wall_s / max(row.steps, 1)
    times_into(row, secs)
    traj = peers_bench.trajectory(scene, Q)
    judge(row, scene, traj)
    return row


PEERS = {"mink": FamilyMink, "placo": FamilyPlaco}


def warm_up() -> None:
    """Load vofabrik's compiled code (numba's cache) before anything is timed: a few steps of a
    straight and a coiled family scene (a code path first taken inside a timed plan would add
    its loading, seconds, to one step), and one FCL check."""
    for name in ("fam_100_straight_n12", "fam_110_coil_n12"):
        scene = vofabrik.load_scene(FAMILY / f"{name}.yaml")
        traj = vofabrik.plan(replace(scene, max_steps=SMOKE_STEPS))
    vofabrik.check(scene, traj)


def run_scene(path: str, solvers: list[str], smoke: bool) -> list[Row]:
    scene = vofabrik.load_scene(path)
    kind = kind_of(scene.name)
    problem = problem_for(scene)
    rows = []
    for solver in solvers:
        t0 = time.perf_counter()
        if solver == "vofabrik":
            row = run_vofabrik(scene, kind, smoke)
        else:
            row = run_peer(PEERS[solver], scene, kind, problem, smoke)
        rows.append(row)
        state = (
            f"not run ({row.why_not})"
            if not row.ran
            else (
                f"{row.reached}/{row.goals} goals, check {'pass' if row.passed else 'fail'} "
                f"({row.violations} violations), {row.steps} steps, "
                f"{row.ms_per_step:.3f} ms/step, median {row.median_ms:.3f} ms, "
                f"max {row.max_ms:.1f} ms"
            )
        )
        took = time.perf_counter() - t0
        print(f"  {scene.name:24s} {solver:9s} {state}  [{took:.1f} s]", flush=True)
    return rows


def _worker_init() -> None:
    warm_up()


# ---- report ------------------------------------------------------------------------------------


def _g(x: float) -> str:
    return peers_bench._g(x)


def _yes(b: bool) -> str:
    return "**yes**" if b else "no"


def _rows(rows: list[Row], solver: str) -> list[Row]:
    return [r for r in rows if r.solver == solver and r.ran]


def overview(rows: list[Row], scenes: list[str], solvers: list[str]) -> str:
    head = (
        "| scene | goals | "
        + " | ".join(f"{s}: reached (in a row) / check" for s in solvers)
        + " |"
    )
    lines = [head, "|---|---|" + "---|" * len(solvers)]
    by = {(r.scene, r.solver): r for r in rows}
    for name in scenes:
        cells = []
        goals = 0
        for s in solvers:
            r = by.get((name, s))
            if r is None or not r.ran:
                cells.append("not run")
                continue
            goals = r.goals
            cells.append(f"{r.reached} ({r.in_a_row}) / {'pass' if r.passed else 'fail'}")
        lines.append(f"| {name} | {goals} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def detail(rows: list[Row], scenes: list[str], solvers: list[str]) -> str:
    mink = {r.scene: r for r in _rows(rows, "mink")}
    head = (
        "| scene | solver | goals reached (in a row) | check | violations (not goals) | steps "
        "| whole plan [s] | ms / step | median step [ms] | p95 [ms] | max [ms] "
        "| global search [s] | ms / step ÷ mink median |"
    )
    lines = [head, "|" + "---|" * 13]
    for name in scenes:
        for s in solvers:
            r = next((x for x in rows if x.scene == name and x.solver == s), None)
            if r is None:
                continue
            if not r.ran:
                lines.append(f"| {name} | {s} | not run: {r.why_not} |" + " |" * 10)
                continue
            m = mink.get(name)
            ratio = r.ms_per_step / m.median_ms if m is not None and m.median_ms > 0 else math.nan
            viol = str(r.violations) + (
                f" ({', '.join(r.violation_kinds)})" if r.violations else ""
            )
            glob = f"{_g(r.global_s)} ({r.global_searches})" if r.global_searches else "—"
            lines.append(
                f"| {name} | {s} | {r.reached}/{r.goals} ({r.in_a_row}) "
                f"| {'pass' if r.passed else 'fail'} "
                f"| {viol} | {r.steps} | {_g(r.wall_s)} | {_g(r.ms_per_step)} "
                f"| {_g(r.median_ms)} | {_g(r.p95_ms)} | {_g(r.max_ms)} | {glob} | {_g(ratio)} |"
            )
    return "\n".join(lines)


def _pooled(rs: list[Row]) -> dict[str, float]:
    ms = np.concatenate([np.asarray(r.step_times_ms) for r in rs]) if rs else np.zeros(0)
    steps = sum(r.steps for r in rs)
    wall = sum(r.wall_s for r in rs)
    return {
        "goals": sum(r.goals for r in rs),
        "reached": sum(r.reached for r in rs),
        "in_a_row": sum(r.in_a_row for r in rs),
        "scenes": len(rs),
        "passed": sum(r.passed for r in rs),
        "violations": sum(r.violations for r in rs),
        "steps": steps,
        "wall_s": wall,
        "ms_per_step": 1e3 * wall / steps if steps else math.nan,
        "median_ms": float(np.median(ms)) if ms.size else math.nan,
        "p95_ms": float(np.percentile(ms, 95)) if ms.size else math.nan,
        "max_ms": float(ms.max()) if ms.size else math.nan,
        "global_s": sum(r.global_s for r in rs),
    }


def summary(rows: list[Row], solvers: list[str]) -> tuple[str, dict[str, Any]]:
    """The totals table: all scenes, then by kind; and its numbers."""
    head = (
        "| solver | scenes | goals reached | in a row | scenes passed | violations (not goals) "
        "| steps "
        "| whole plans [s] | ms / step | median step [ms] | p95 [ms] | max [ms] "
        "| global search [s] | ms / step ÷ mink median |"
    )
    lines = [head, "|" + "---|" * 14]
    numbers: dict[str, Any] = {}
    kinds = sorted({r.kind for r in rows})
    for group in ["all", *kinds]:
        mink_rs = [r for r in _rows(rows, "mink") if group in ("all", r.kind)]
        mink_med = _pooled(mink_rs)["median_ms"] if mink_rs else math.nan
        for s in solvers:
            rs = [r for r in _rows(rows, s) if group in ("all", r.kind)]
            if not rs:
                continue
            p = _pooled(rs)
            numbers[f"{s}/{group}"] = p
            ratio = p["ms_per_step"] / mink_med if mink_med > 0 else math.nan
            label = f"**{s}**" if group == "all" else f"{s} ({group})"
            lines.append(
                f"| {label} | {p['scenes']} | {p['reached']}/{p['goals']} "
                f"| {p['in_a_row']}/{p['goals']} "
                f"| {p['passed']}/{p['scenes']} | {p['violations']} | {p['steps']} "
                f"| {_g(p['wall_s'])} | {_g(p['ms_per_step'])} | {_g(p['median_ms'])} "
                f"| {_g(p['p95_ms'])} | {_g(p['max_ms'])} "
                f"| {_g(p['global_s']) if p['global_s'] else '0'} | {_g(ratio)} |"
            )
    return "\n".join(lines), numbers


def markdown(rows: list[Row], meta: dict[str, Any]) -> str:
    scenes, solvers = meta["scenes"], meta["solvers"]
    table, _ = summary(rows, solvers)
    return "\n".join(
        [
            bench_common.machine_line(meta)
            + f" Scenes: `{meta['folder']}` ({len(scenes)}); {meta['jobs']} process(es); "
            f"the whole run took {meta['run_s']:.0f} s.",
            "",
            "#### Totals",
            "",
            table,
            "",
            "#### By scene",
            "",
            overview(rows, scenes, solvers),
            "",
            "#### Steps and times",
            "",
            detail(rows, scenes, solvers),
        ]
    )


def _plain(x: Any) -> Any:
    return peers_bench._plain(x)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=Path, default=FAMILY, help=f"folder (default {FAMILY})")
    ap.add_argument("--only", nargs="*", default=None, help="scene names (file stems)")
    ap.add_argument("--solvers", nargs="*", default=list(SOLVERS), choices=SOLVERS)
    ap.add_argument("--smoke", action="store_true", help="3 small scenes, a few steps (for CI)")
    ap.add_argument("--jobs", type=int, default=1, help="scenes run in parallel processes")
    ap.add_argument("--json", type=Path, default=None, help=f"raw numbers (default {RESULTS})")
    ap.add_argument("--doc", action="store_true", help="rewrite docs/benchmarks.md's section")
    ap.add_argument("--no-doc", action="store_true", help="leave docs/benchmarks.md alone")
    ap.add_argument(
        "--render", type=Path, default=None, help="rewrite the doc from a results JSON, no runs"
    )
    ap.add_argument(
        "--section",
        default="family",
        help="the docs/benchmarks.md block to write (e.g. heldout, for generated scenes)",
    )
    args = ap.parse_args(argv)
    if args.render:
        saved = json.loads(args.render.read_text(encoding="utf-8"))
        nan = {k for k, f in Row.__dataclass_fields__.items() if f.type == "float"}
        rows_in = [
            Row(**{k: (math.nan if v is None and k in nan else v) for k, v in r.items()})
            for r in saved["rows"]
        ]
        block = markdown(rows_in, saved["meta"])
        print(block)
        if not args.no_doc:
            write_block(args.section, block)
        return 0
    if args.jobs < 1:
        raise SystemExit("--jobs must be at least 1")
    only = args.only if args.only else (list(SMOKE_SCENES) if args.smoke else None)
    paths = scene_paths(args.scenes, only)
    Placo.create = not args.smoke  # the full command makes placo's environment
    load_start, probe_start = bench_common.load(), bench_common.probe_ms()
    t_run = time.perf_counter()
    rows: list[Row] = []
    if args.jobs == 1:
        warm_up()
        for p in paths:
            rows += run_scene(str(p), args.solvers, args.smoke)
    else:
        with ProcessPoolExecutor(args.jobs, initializer=_worker_init) as pool:
            futures = [pool.submit(run_scene, str(p), args.solvers, args.smoke) for p in paths]
            for f in futures:
                rows += f.result()
    command = "python3 benchmarks/family.py" + (
        " " + " ".join(argv if argv is not None else sys.argv[1:])
        if (argv if argv is not None else sys.argv[1:])
        else ""
    )
    meta = bench_common.meta(command, load_start, probe_start)
    meta["versions"] = {k: v for k, v in peers_bench.versions().items() if v != "not installed"}
    meta.update(
        folder=os.path.relpath(args.scenes, bench_common.ROOT)
        if args.scenes.resolve().is_relative_to(bench_common.ROOT)
        else str(args.scenes),
        scenes=[p.stem for p in paths],
        solvers=list(args.solvers),
        jobs=args.jobs,
        smoke=args.smoke,
        run_s=time.perf_counter() - t_run,
    )
    _, numbers = summary(rows, args.solvers)
    out = {"meta": meta, "totals": numbers, "rows": [asdict(r) for r in rows]}
    text = json.dumps(_plain(out), indent=1, allow_nan=False)
    block = markdown(rows, meta)
    print(block)
    if args.smoke:
        if args.json:
            args.json.write_text(text, encoding="utf-8")
        return 0
    target = args.json or (RESULTS if args.scenes.resolve() == FAMILY.resolve() else None)
    if target is not None:
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text, encoding="utf-8")
    default_set = args.scenes.resolve() == FAMILY.resolve() and not args.only
    if (default_set or args.doc) and not args.no_doc:
        write_block(args.section, block)
    return 0


def write_block(section: str, block: str) -> None:
    """Write ``block`` into docs/benchmarks.md's ``section`` (a new one goes at the end)."""
    headings = {"family": "## Family of cavity scenes", "heldout": "## Held-out generated scenes"}
    heading = headings.get(section, f"## Scenes: {section}")
    bench_common.write_section(section, "benchmarks/family.py", heading, block)


if __name__ == "__main__":
    raise SystemExit(main())
