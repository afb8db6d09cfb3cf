"""The placo run, inside placo's own virtual environment (pin 3.8; the core uses pin 4).

Reads one JSON object on stdin (the :class:`common.Problem` fields, the number of steps and the
solver settings), writes one JSON object on stdout: the positions, the wall time of each step and
the library versions. Imports only the standard library, NumPy and placo: vofabrik is not
installed in that environment.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path

import numpy as np


def arr(d: dict, k: str) -> np.ndarray:
    a = np.array([np.inf if x is None else x for x in d[k]], dtype=np.float64)
    return a.reshape(d[k + "__shape"])


def with_obstacles(urdf: str, base: str, centers: np.ndarray, radii: np.ndarray) -> str:
    """The URDF plus one fixed link per obstacle sphere on the base: placo has no obstacle API,
    so the spheres become bodies of the robot that its self-collision constraint covers."""
    extra = []
    for i, (c, r) in enumerate(zip(centers, radii)):
        x, y, z = (repr(float(v)) for v in c)
        extra.append(
            f'  <link name="obstacle_{i}"><collision><origin xyz="{x} {y} {z}" rpy="0 0 0"/>'
            f'<geometry><sphere radius="{float(r)!r}"/></geometry></collision></link>\n'
            f'  <joint name="obstacle_{i}_fixed" type="fixed"><parent link="{base}"/>'
            f'<child link="obstacle_{i}"/></joint>'
        )
    k = urdf.rindex("</robot>")
    return urdf[:k] + "\n".join(extra) + "\n" + urdf[k:]


def main() -> None:
    import placo

    job = json.loads(sys.stdin.read())
    p = job["problem"]
    cfg = job["settings"]
    names = p["joint_names"]
    velocity = arr(p, "velocity")  # placo reads the joint limits from the URDF
    centers, radii = arr(p, "centers"), arr(p, "radii")
    path, start = arr(p, "path"), arr(p, "start")
    urdf = with_obstacles(p["urdf"], p["base_link"], centers, radii)
    with tempfile.TemporaryDirectory() as tmp:
        robot = placo.RobotWrapper(tmp + "/", placo.Flags.ignore_collisions, urdf)
        geoms = robot.collision_model.geometryObjects
        links = [(k, g.parentJoint) for k, g in enumerate(geoms) if not g.name.startswith("obs")]
        obst = [k for k, g in enumerate(geoms) if g.name.startswith("obstacle_")]
        pairs = [[a, b] for a, ja in links for b, jb in links if a < b and abs(ja - jb) >= 2]
        pairs += [[a, o] for a, _ in links for o in obst]
        pairs_file = Path(tmp) / "collisions.json"
        pairs_file.write_text(json.dumps(pairs))
        robot.load_collision_pairs(str(pairs_file))
    finite = velocity[np.isfinite(velocity)]
    vmax = float(finite.max()) if finite.size else 1.0
    dt = cfg["iteration_cap"] / vmax
    iterations = max(1, round(p["time_step"] / dt))
    solver = placo.KinematicsSolver(robot)
    solver.mask_fbase(True)
    solver.dt = dt
    solver.enable_joint_limits(True)
    solver.enable_velocity_limits(True)
    for n, v in zip(names, velocity):
        if np.isfinite(v):
            robot.set_velocity_limit(n, float(v) * (1 - 1e-6))
    task = solver.add_position_task(p["tip_link"], path[0])
    task.configure("tip", "soft", 1.0)
    avoid = solver.add_avoid_self_collisions_constraint()
    avoid.self_collisions_margin = p["margin"] + cfg["extra_clearance"]
    avoid.self_collisions_trigger = cfg["trigger"]
    avoid.configure("avoid_collisions", "hard", 1.0)
    q = start.copy()
    out, times, failures = [q.copy()], [], 0
    for target in path[: job["steps"]]:
        t0 = time.perf_counter()
        for n, v in zip(names, q):
            robot.set_joint(n, float(v))
        robot.update_kinematics()
        task.target_world = target
        for _ in range(iterations):
            if np.linalg.norm(robot.get_T_world_frame(p["tip_link"])[:3, 3] - target) < cfg["tol"]:
                break
            try:
                solver.solve(True)
            except RuntimeError:
                failures += 1  # an infeasible QP: keep the last iterate
                break
            robot.update_kinematics()
        q = np.array([robot.get_joint(n) for n in names])
        times.append(time.perf_counter() - t0)
        out.append(q.copy())
    versions = {d: metadata.version(d) for d in ["placo", "pin", "eiquadprog", "numpy"]}
    json.dump(
        {
            "q": np.array(out).tolist(),
            "times": times,
            "versions": versions,
            "iterations_per_step": iterations,
            "pairs": len(pairs),
            "qp_failures": failures,
        },
        sys.stdout,
    )


if __name__ == "__main__":
    main()
