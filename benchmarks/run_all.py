"""Every benchmark in one command: speed, scaling, (when its extra is there) the peers, the family.

``python3 benchmarks/run_all.py`` regenerates ``docs/benchmarks.md``'s "Speed" and "Scaling"
sections (each between its own markers; nothing else in the file is touched), the plots in
``docs/img/`` and the raw numbers in ``benchmarks/results/``, then runs
``benchmarks/peers_bench.py`` (which rewrites the peers tables between *its* markers) and
``benchmarks/family.py`` (the family of cavity scenes, between its own markers). Each
benchmark runs in its own process, one after the other. ``--smoke`` runs each one's tiny CI
version (no doc changes); ``--skip peers`` (or ``speed``, ``scaling``, ``family``) leaves one
out.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
BENCHMARKS = ("speed", "scaling", "peers", "family")
SCRIPTS = {
    "speed": "speed.py",
    "scaling": "scaling.py",
    "peers": "peers_bench.py",
    "family": "family.py",
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="each benchmark's tiny CI version")
    ap.add_argument("--skip", nargs="*", default=[], choices=BENCHMARKS, help="leave these out")
    args = ap.parse_args(argv)
    failed = []
    for name in BENCHMARKS:
        script = HERE / SCRIPTS[name]
        if name in args.skip:
            continue
        if not script.exists():
            print(f"== {name}: {script.name} not found, skipped", flush=True)
            continue
        cmd = [sys.executable, str(script), *(["--smoke"] if args.smoke else [])]
        print(f"== {name}: {' '.join(cmd[1:])}", flush=True)
        t0 = time.perf_counter()
        rc = subprocess.call(cmd)
        print(f"== {name}: exit {rc} after {time.perf_counter() - t0:.0f} s", flush=True)
        if rc != 0:
            failed.append(name)
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
