"""Step times and a trajectory fingerprint of a built-in scene, for A/B checks of the planner.

``python3 benchmarks/step_hash.py [scene] [--runs N] [--solver S] [--fallback F]`` plans the
scene N times (numba one thread, after a warm-up run; ``--solver vo-fabrik --fallback bridge``
for VO-FABRIK's runs of the built-in scenes as earlier versions made them) and prints the
median, p95 and mean step time and a hash of the positions and of every step's status,
clearance, residual and sub-steps. Two versions of the
code that plan the same trajectory print the same hash; run them in alternating processes to
compare their times (this machine's speed drifts over minutes).
"""

from __future__ import annotations

import argparse
import hashlib

import numba
import numpy as np

import vofabrik

#: Steps whose compute time is a whole fallback's or search's, not a step's.
WHOLE = ("bridged", "searched")


def fingerprint(traj: vofabrik.Trajectory) -> str:
    """A hash of the positions and of each step's figures (not its compute time)."""
    h = hashlib.sha256(traj.positions.tobytes())
    for s in traj.steps:
        h.update(repr((s.status.value, s.clearance, s.residual, s.substeps)).encode())
    return h.hexdigest()[:16]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", nargs="?", default="cavity-extended")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--solver", default="auto", choices=("auto", "diffik", "vo-fabrik"))
    ap.add_argument("--fallback", default=None, choices=("rrt", "bridge", "none"))
    args = ap.parse_args(argv)
    numba.set_num_threads(1)
    scene = vofabrik.load_scene(args.scene)
    kw = {"solver": args.solver, "fallback": args.fallback}
    vofabrik.plan(scene, **kw)  # warm-up: loads the numba cache
    times: list[float] = []
    for _ in range(args.runs):
        traj = vofabrik.plan(scene, **kw)
        times += [s.compute_time for s in traj.steps if s.status.value not in WHOLE]
    t = 1e3 * np.array(times)
    print(
        f"{args.scene}: {len(t)} steps, median {np.median(t):.4f} ms, p95 "
        f"{np.percentile(t, 95):.3f} ms, mean {t.mean():.3f} ms, hash {fingerprint(traj)}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
