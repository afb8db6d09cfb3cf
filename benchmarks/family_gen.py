"""Write cavity-inspection scenes (YAML + robots/) drawn by :mod:`vofabrik.scene.generate`.

Run: ``python3 benchmarks/family_gen.py --out DIR --kind coil --seeds 200-219`` (``--kind
both`` writes each seed as a coil and a straight scene). Each scene's start is checked twice
before it is written: by vofabrik's own start validation (done by the generator) and by the
independent FCL check (Pinocchio + coal) of the one-point trajectory at the start; ``--no-fcl``
skips the second where ``vofabrik[check]`` is not installed.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from vofabrik.safety.fcl import ViolationKind
from vofabrik.scene.generate import Snake, cavity_scene, write_scene
from vofabrik.scene.scene import Scene
from vofabrik.trajectory import Trajectory


def fcl_start_problems(scene: Scene) -> list[str]:
    """What the independent check finds wrong with the scene's start (empty: clear)."""
    import vofabrik

    q = np.array(scene.start)[None, :]
    traj = Trajectory(scene.robot.joint_names, q, np.zeros(1), meta={"scene": scene.name})
    report = vofabrik.check(scene, traj)
    return [
        f"{v.kind.value}: {v.detail}" for v in report.violations if v.kind is not ViolationKind.GOAL
    ]


def seeds(text: str) -> list[int]:
    """``"200-219"``, ``"5"`` or ``"1,4,9-11"`` as a list of seeds."""
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def snake_arg(text: str) -> Snake:
    """``N,LINK,RADIUS,LIMIT_DEG`` (e.g. ``20,0.11,0.025,50``) as a :class:`Snake`."""
    n, length, radius, limit = text.split(",")
    return Snake(int(n), float(length), float(radius), math.radians(float(limit)))


def pair(text: str) -> float | tuple[float, float]:
    """``"0.8"`` or ``"0.65:0.95"``."""
    a, _, b = text.partition(":")
    return (float(a), float(b)) if b else float(a)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="output folder")
    ap.add_argument("--kind", choices=["coil", "straight", "both"], default="both")
    ap.add_argument("--seeds", type=seeds, required=True, help="e.g. 200-219 or 1,4,9-11")
    ap.add_argument("--snake", type=snake_arg, default=None, help="N,LINK,RADIUS,LIMIT_DEG")
    ap.add_argument("--wall-x", type=pair, default=None, help="x or lo:hi [m]")
    ap.add_argument("--opening", type=pair, default=None, help="width or lo:hi [m]")
    ap.add_argument("--half", type=float, default=None, help="cavity inner half width [m]")
    ap.add_argument("--depth", type=float, default=None, help="back wall behind the front [m]")
    ap.add_argument("--extras", type=pair, default=None, help="count or lo:hi")
    ap.add_argument("--no-fcl", action="store_true", help="skip the independent start check")
    args = ap.parse_args(argv)
    kinds = ["coil", "straight"] if args.kind == "both" else [args.kind]
    opts: dict = {}
    for key in ("snake", "wall_x", "opening", "half", "depth"):
        if getattr(args, key) is not None:
            opts[key] = getattr(args, key)
    if args.extras is not None:
        e = args.extras
        opts["extras"] = (int(e[0]), int(e[1])) if isinstance(e, tuple) else int(e)
    bad = 0
    for seed in args.seeds:
        for kind in kinds:
            t0 = time.perf_counter()
            scene = cavity_scene(kind, seed, **opts)
            problems = [] if args.no_fcl else fcl_start_problems(scene)
            if problems:
                bad += 1
                print(f"{scene.name}: start fails the FCL check: {problems[:3]}", file=sys.stderr)
                continue
            path = write_scene(scene, args.out)
            gen = scene.meta["generator"]
            lay = gen["layout"]
            print(
                f"{path}  {gen['snake'].name}  wall {lay.wall_x:.3f}  opening {lay.opening:.3f} "
                f"at ({lay.opening_center[0]:+.3f}, {lay.opening_center[1]:+.3f})  "
                f"{gen['extras']} extras  {len(scene.obstacles)} spheres  "
                f"[{time.perf_counter() - t0:.1f} s]",
                flush=True,
            )
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
