"""Animation: ``vofabrik animate`` on a 200-step cavity trajectory, to GIF and to MP4.

``python3 benchmarks/animate_bench.py`` (about a minute) plans ``cavity-wrapped`` without its
fallback, keeps the first 200 steps (201 rows: the issue's "200-step trajectory"), then runs
``vofabrik animate`` on it in fresh processes, ``--runs`` times per format (default 2), at the
default size (960x480, the per-step plots beside the 3D view). Reports each run's wall and CPU
time (the whole command: start-up, drawing, encoding) and the file's size. Writes
``benchmarks/results/animate.json`` and the "Animation" section of ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import vofabrik

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_common import RESULTS, load, machine_line, meta, probe_ms, write_section

SCENE = "cavity-wrapped"
STEPS = 200


def trajectory(path: Path) -> vofabrik.Trajectory:
    """The first ``STEPS`` steps of the wrapped start planned without its fallback."""
    traj = vofabrik.plan(vofabrik.load_scene(SCENE), fallback="none")
    k = min(STEPS, len(traj.steps))
    cut = dataclasses.replace(
        traj,
        positions=traj.positions[: k + 1],
        times=traj.times[: k + 1],
        steps=traj.steps[:k],
        partial=True,
    )
    cut.to_json(path)
    return cut


def animate(traj: Path, out: Path) -> dict[str, Any]:
    """One ``vofabrik animate`` process: its wall and CPU time and the file."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "vofabrik.cli", "animate", SCENE, str(traj), "-o", str(out)],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu, "bytes": out.stat().st_size}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=2)
    args = ap.parse_args(argv)
    load0, probe0 = load(), probe_ms()
    runs: dict[str, list[dict[str, Any]]] = {".gif": [], ".mp4": []}
    with tempfile.TemporaryDirectory(prefix="vofabrik-animate-") as tmp:
        path = Path(tmp) / "traj.json"
        traj = trajectory(path)
        animate(path, Path(tmp) / "warm-up.gif")  # loads the numba cache, fills the OS caches
        for _ in range(args.runs):
            for fmt in runs:
                r = animate(path, Path(tmp) / f"a{fmt}")
                runs[fmt].append(r)
                print(f"{fmt}: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU", flush=True)
    out = {
        "scene": SCENE,
        "steps": len(traj.steps),
        "frames": len(traj.positions),
        "runs": runs,
        "meta": meta("python3 benchmarks/animate_bench.py", load0, probe0),
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "animate.json").write_text(json.dumps(out, indent=1), encoding="utf-8")
    write_section("animation", "benchmarks/animate_bench.py", "## Animation", block(out))
    return 0


def block(out: dict[str, Any]) -> str:
    lines = [
        f"`vofabrik animate {out['scene']}` on {out['steps']} steps ({out['frames']} frames, "
        "960x480, the per-step plots beside the 3D view), each run a fresh process after a "
        "warm-up run (numba cache loaded):",
        "",
        "| format | wall [s] per run | CPU [s] per run | file [MB] |",
        "|---|---|---|---|",
    ]
    for fmt, rs in out["runs"].items():
        wall = ", ".join(f"{r['wall_s']:.1f}" for r in rs)
        cpu = ", ".join(f"{r['cpu_s']:.1f}" for r in rs)
        lines.append(f"| {fmt[1:].upper()} | {wall} | {cpu} | {rs[-1]['bytes'] / 1e6:.1f} |")
    lines += ["", machine_line(out["meta"])]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
