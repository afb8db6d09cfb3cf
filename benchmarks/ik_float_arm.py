"""Joint-limited FABRIK on the Float Arm: 1000 seeded reachable targets from the extended home.

Run: ``python benchmarks/ik_float_arm.py`` (prints success rate, iterations and solve times).
"""

from __future__ import annotations

import platform
import time

import numpy as np

import vofabrik


def main(n_targets: int = 1000, seed: int = 12345) -> None:
    arm = vofabrik.robots.float_arm()
    rng = np.random.default_rng(seed)
    qs = rng.uniform(arm.lower, arm.upper, size=(n_targets, arm.n_joints))
    targets = arm.forward_kinematics(qs)[:, -1]
    q0 = arm.home("extended")
    vofabrik.solve_ik(arm, targets[0], q0)  # warm-up: compile or load the cache
    times, its, errs = [], [], []
    for t in targets:
        t0 = time.perf_counter()
        r = vofabrik.solve_ik(arm, t, q0)
        times.append(time.perf_counter() - t0)
        its.append(r.iterations)
        errs.append(np.linalg.norm(arm.tip(r.q) - t))
        assert arm.within_limits(r.q)
    ms = 1e3 * np.array(times)
    errs_a = np.array(errs)
    print(
        f"vofabrik {vofabrik.__version__}, numpy {np.__version__}, python "
        f"{platform.python_version()}, {platform.processor() or platform.machine()}"
    )
    print(f"targets: {n_targets} (seed {seed}), start: extended, tol 1e-4 m")
    print(f"reached within 1 mm: {np.mean(errs_a < 1e-3):.1%}")
    print(f"iterations: median {np.median(its):.0f}, p95 {np.percentile(its, 95):.0f}")
    print(
        f"solve time [ms]: median {np.median(ms):.3f}, p95 {np.percentile(ms, 95):.3f}, "
        f"mean {ms.mean():.3f}"
    )


if __name__ == "__main__":
    main()
