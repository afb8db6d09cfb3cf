"""The motion check's work and the planner's step times on a built-in scene (one thread).

Run: ``python3 benchmarks/motion_check.py [SCENE] [RUNS]`` (default ``cavity-extended``, 5 runs).
Plans the scene ``RUNS`` times after a warm-up, pools every step's ``compute_time`` and prints its
median, p95 and mean, then the motion check's configurations per step (``substeps``, the same in
every run: the planner has no randomness): their sum, largest, median and the first 30 steps.
Writes nothing. Wall times depend on the machine's load; the sub-step counts do not.
"""

from __future__ import annotations

import sys

import numba
import numpy as np

import vofabrik


def main(argv: list[str]) -> int:
    name = argv[0] if argv else "cavity-extended"
    runs = int(argv[1]) if len(argv) > 1 else 5
    numba.set_num_threads(1)
    scene = vofabrik.load_scene(name)
    vofabrik.plan(scene)  # compile
    times: list[float] = []
    subs: list[int] | None = None
    for _ in range(runs):
        traj = vofabrik.plan(scene)
        times += [s.compute_time for s in traj.steps if s.status is not vofabrik.StepStatus.BRIDGED]
        these = [s.substeps for s in traj.steps]
        if subs is not None and these != subs:
            print("sub-steps differ between runs", file=sys.stderr)
            return 1
        subs = these
    assert subs is not None
    t = np.array(times) * 1e3
    print(f"{name}: {len(subs)} steps, goals {[g.status.value for g in traj.goals]}")
    print(
        f"step time [ms] over {runs} runs: median {np.median(t):.3f}, "
        f"p95 {np.percentile(t, 95):.3f}, mean {t.mean():.3f}"
    )
    print(
        f"configurations checked per step: sum {sum(subs)}, largest {max(subs)}, "
        f"median {np.median(subs):g}; first 30 {subs[:30]}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
