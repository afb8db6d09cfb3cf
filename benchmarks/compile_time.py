"""First run: what numba compiles from an empty cache, per kernel and in total, and the time.

``python3 benchmarks/compile_time.py`` (about 8 minutes on two cores) runs each workload in a
fresh process whose ``NUMBA_CACHE_DIR`` is a new, empty folder, so numba compiles every kernel
the workload reaches, then once more in a fresh process with that cache (the warm figures).
Workloads: ``plan`` (``vofabrik.plan`` of ``cavity-extended``) and ``experiment`` (``vofabrik
experiment``, the README's first command after the install: both plans, the FCL checks, Table 1,
the figures). For each run: the process's wall and CPU time (its own and its children's), the
time in numba's compiler (:func:`vofabrik._jit.jit.seconds`: compiling, and loading from the cache),
the kernels compiled; for the fresh runs, the ten kernels with the largest own compile time
(a kernel's time less that of the kernels compiled inside it). Writes
``benchmarks/results/compile.json`` and the "First run" section of ``docs/benchmarks.md``.
``--workload plan`` runs one workload; ``--smoke`` a tiny plan, no doc changes.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_common import RESULTS, load, machine_line, meta, probe_ms, write_section

CHILD = """
import json, sys, time
t0 = time.perf_counter()
from vofabrik._jit import jit
import vofabrik
from vofabrik import cli
workload, out, result = sys.argv[1], sys.argv[2], sys.argv[3]
first = {}
shown = cli._home_ready

def timed(*args):  # when the first home's table and figure are out
    shown(*args)
    first.setdefault("s", time.perf_counter() - t0)

cli._home_ready = timed
if workload == "plan":
    vofabrik.plan(vofabrik.load_scene("cavity-extended"))
elif workload == "smoke":
    from dataclasses import replace
    s = vofabrik.load_scene("cavity-extended")
    vofabrik.plan(replace(s, goals=s.goals[:1], max_steps=2))
else:
    cli.main(["experiment", "-o", out])
recs = [r.__dict__ for r in jit.records()]
json.dump({"wall_s": time.perf_counter() - t0, "compiler_s": jit.seconds(), "records": recs,
           "first_s": first.get("s")}, open(result, "w"))
"""

WORKLOADS = ("plan", "experiment")


def run_child(workload: str, cache: Path) -> dict[str, Any]:
    """``workload`` in a fresh process with numba's cache in ``cache``; its figures."""
    with tempfile.TemporaryDirectory(prefix="vofabrik-first-run-") as tmp:
        result = Path(tmp) / "result.json"
        env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-c", CHILD, workload, str(Path(tmp) / "out"), str(result)],
            env=env,
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        data = json.loads(result.read_text(encoding="utf-8"))
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    recs = data["records"]
    ours = [r for r in recs if r["name"].startswith("vofabrik.")]
    by: dict[str, dict[str, Any]] = {}
    for r in recs:
        key = r["name"] if r["name"].startswith("vofabrik.") else "numba's own overloads"
        k = by.setdefault(key, {"name": key, "own_s": 0.0, "compilations": 0})
        k["own_s"] += r["own"]
        k["compilations"] += 1
    top = sorted(by.values(), key=lambda k: -k["own_s"])
    return {
        "workload": workload,
        "wall_s": wall,
        "first_s": data.get("first_s"),
        "cpu_s": cpu,
        "compiler_s": data["compiler_s"],
        "kernels": len({r["name"] for r in ours}),
        "compilations": len(ours),
        "top": top[:11],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workload", choices=WORKLOADS, action="append", help="default: both")
    ap.add_argument("--smoke", action="store_true", help="a tiny plan; the doc is left alone")
    ap.add_argument("--json", type=Path, help="results file (default benchmarks/results/...)")
    args = ap.parse_args(argv)
    workloads = ("smoke",) if args.smoke else tuple(args.workload or WORKLOADS)
    load0, probe0 = load(), probe_ms()
    out: dict[str, Any] = {"runs": []}
    for w in workloads:
        with tempfile.TemporaryDirectory(prefix="vofabrik-numba-cache-") as cache:
            fresh = run_child(w, Path(cache))
            print(_summary("empty cache", fresh), flush=True)
            warm = run_child(w, Path(cache))
            print(_summary("warm cache", warm), flush=True)
        out["runs"].append({"workload": w, "fresh": fresh, "warm": warm})
    out["meta"] = meta("python3 benchmarks/compile_time.py", load0, probe0)
    text = json.dumps(out, indent=1)
    if args.smoke:
        if args.json:
            args.json.write_text(text, encoding="utf-8")
        return 0
    RESULTS.mkdir(parents=True, exist_ok=True)
    (args.json or RESULTS / "compile.json").write_text(text, encoding="utf-8")
    write_section("first-run", "benchmarks/compile_time.py", "## First run", block(out))
    return 0


def _summary(what: str, r: dict[str, Any]) -> str:
    return (
        f"{r['workload']}, {what}: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU, "
        f"{r['compiler_s']:.1f} s in numba's compiler, {r['kernels']} kernels compiled"
    )


def block(out: dict[str, Any]) -> str:
    """The doc section: the runs' table, then each fresh run's ten costliest kernels."""
    lines = [
        "| workload | cache | wall [s] | first table and figure [s] | CPU [s] | "
        "in numba's compiler [s] | kernels compiled |",
        "|---|---|---|---|---|---|---|",
    ]
    for run in out["runs"]:
        for what in ("fresh", "warm"):
            r = run[what]
            label = "empty" if what == "fresh" else "warm"
            first = "—" if r.get("first_s") is None else f"{r['first_s']:.1f}"
            lines.append(
                f"| {r['workload']} | {label} | {r['wall_s']:.1f} | {first} | {r['cpu_s']:.1f} | "
                f"{r['compiler_s']:.1f} | {r['kernels']} ({r['compilations']} compilations) |"
            )
    for run in out["runs"]:
        r = run["fresh"]
        lines += [
            "",
            f"The ten kernels of `{r['workload']}` with the largest own compile time (wall; a "
            "kernel's compilation less the kernels compiled inside it), from an empty cache:",
            "",
            "| kernel | own compile [s] | compilations |",
            "|---|---|---|",
        ]
        for k in [k for k in r["top"] if k["name"] != "numba's own overloads"][:10]:
            lines.append(f"| `{k['name']}` | {k['own_s']:.2f} | {k['compilations']} |")
        rest = [k for k in r["top"] if k["name"] == "numba's own overloads"]
        if rest:
            lines.append(
                f"| numba's own overloads (`np.empty`, sorts, ...) | {rest[0]['own_s']:.2f} | "
                f"{rest[0]['compilations']} |"
            )
    lines += ["", machine_line(out["meta"])]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
