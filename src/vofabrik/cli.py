"""The ``vofabrik`` command line: thin wrappers around the library.

Exit codes (stable, for scripts):

* ``0``: success (every IK converged; every goal reached; the check passed).
* ``1``: the command ran, but the outcome is negative: an IK did not converge, a goal was not
  reached (``plan``, ``experiment``), or the check found a violation (``check``); for ``sweep``,
  some run did not reach its goals, failed its check or had a bad input, or runs remain.
* ``2``: bad input or usage: a malformed file, an unknown name, a bad value. The message names
  the field and the value, on one line on stderr. Also ``plot``, ``animate`` and ``view`` without
  the optional extra ``viz`` (the message says what to install).
* ``130``: interrupted (Ctrl-C). ``plan`` stops after the current step and still writes what it
  planned, marked ``partial`` (so does ``plan --timeout``, with exit code ``1``); ``sweep``
  writes the table of the runs finished so far.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from vofabrik.errors import (
    InvalidInputError,
    MissingExtraError,
    UnknownNameError,
    VofabrikError,
)
from vofabrik.ik.solver import solve_ik
from vofabrik.robot import robots
from vofabrik.robot.model import Robot

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


def _robot(spec: str) -> Robot:
    if spec in robots.BUILTIN:
        return robots.BUILTIN[spec]()
    if spec.endswith(".urdf") or "/" in spec:
        return Robot.from_urdf(spec)
    raise UnknownNameError("robot", spec, tuple(robots.BUILTIN))


def _start(robot: Robot, spec: str | None) -> np.ndarray | None:
    if spec is None:
        return None
    if spec in robot.homes:
        return robot.home(spec)
    try:
        values = [float(v) for v in spec.split(",")]
    except ValueError:
        raise UnknownNameError("pose", spec, tuple(robot.homes)) from None
    return robot.validate_q(values, "--start")


def _cmd_ik(args: argparse.Namespace) -> int:
    robot = _robot(args.robot)
    q0 = _start(robot, args.start)
    ok = True
    for text in args.target:
        try:
            target = [float(v) for v in text.split(",")]
        except ValueError:
            raise VofabrikError(f"target={text!r}: expected x,y,z in metres") from None
        extra = {}
        if getattr(args, "direction", None) is not None:
            try:
                extra["direction"] = [float(v) for v in args.direction.split(",")]
            except ValueError:
                raise VofabrikError(f"--direction={args.direction!r}: expected dx,dy,dz") from None
        r = solve_ik(robot, target, q0, **extra)  # type: ignore[arg-type]
        ok &= r.converged
        _print_ik(target, r)
    return EXIT_OK if ok else EXIT_FAILED


def _print_ik(target: Sequence[float], r) -> None:
    t = ", ".join(f"{v:+.3f}" for v in target)
    print(
        f"target [{t}] m: {r.status.value}, {r.iterations} iterations, "
        f"residual {r.residual * 1e3:.3f} mm"
        + ("" if r.angle_error is None else f", angle error {r.angle_error:.4f} rad")
    )
    print("  q [rad] = " + " ".join(f"{v:+.4f}" for v in r.q))


def _cmd_demo(args: argparse.Namespace) -> int:
    arm = robots.float_arm()
    targets = [[1.8, 0.5, 0.4], [1.2, -0.8, -0.3], [0.6, 0.6, 0.9], [2.0, 0.0, -0.6]]
    ok = True
    for home in ("extended", "wrapped"):
        print(f"Float Arm ({arm.n_joints} joints) from the {home} home:")
        for t in targets:
            r = solve_ik(arm, t, arm.home(home))
            ok &= r.converged and arm.within_limits(r.q)
            _print_ik(t, r)
    return EXIT_OK if ok else EXIT_FAILED


def _cmd_plan(args: argparse.Namespace) -> int:
    from vofabrik.planning.planner import plan
    from vofabrik.planning.stopping import StopBetweenSteps
    from vofabrik.scene.file import load_scene

    scene = load_scene(args.scene)
    with StopBetweenSteps(args.timeout) as stop:  # Ctrl-C / --timeout: stop after a step
        traj = plan(scene, on_step=stop, fallback=args.fallback, solver=args.solver)
    traj = stop.finish(traj)
    traj.to_json(args.output)  # atomic; a partial run is written too, marked partial
    for i, g in enumerate(traj.goals):
        angle = "" if g.angle_error is None else f", angle error {g.angle_error:.3f} rad"
        how = {"fallback": " (fallback)", "bridge": " (bridge)", "search": " (search)"}.get(
            g.method.value, ""
        )
        why = f" ({g.reason})" if g.reason else ""
        print(
            f"goal {i} {list(g.position)}: {g.status.value}{how}{why} after {g.steps} steps, "
            f"tip {g.distance * 1e3:.1f} mm away{angle}"
        )
    bridged = [s.compute_time for s in traj.steps if s.status.value == "bridged"]
    searched = [s.compute_time for s in traj.steps if s.status.value == "searched"]
    times = [s.compute_time for s in traj.steps if s.status.value not in ("bridged", "searched")]
    if traj.steps:
        median = f", median {1e3 * float(np.median(times)):.3f} ms per step" if times else ""
        bridge = f" ({len(bridged)} bridged, computed in {sum(bridged):.1f} s)" if bridged else ""
        if searched:
            bridge += f" ({len(searched)} from a stall search of {sum(searched):.2f} s)"
        wall = sum(times) / len(times) if times else 0.0
        mean = f", mean {1e3 * wall:.3f} ms" if times else ""
        print(
            f"{len(traj.steps)} steps{bridge}{median}{mean}; "
            f"wrote {args.output}" + (f" (partial: {stop.reason})" if traj.partial else "")
        )
    if traj.partial:
        print(f"vofabrik: {stop.reason}; wrote the part planned so far", file=sys.stderr)
        return EXIT_INTERRUPTED if stop.reason == "interrupted" else EXIT_FAILED
    return EXIT_OK if traj.all_reached else EXIT_FAILED


def _cmd_check(args: argparse.Namespace) -> int:
    from vofabrik.safety.fcl import check
    from vofabrik.scene.file import load_scene
    from vofabrik.trajectory import Trajectory

    scene = load_scene(args.scene)
    traj = Trajectory.from_json(args.trajectory)
    report = check(scene, traj)
    print(report.summary())
    return EXIT_OK if report.ok else EXIT_FAILED


def _cmd_srdf(args: argparse.Namespace) -> int:
    import warnings

    from vofabrik.robot import contact_sample
    from vofabrik.robot.srdf import srdf_text

    with warnings.catch_warnings():  # the pairs are written to the file instead
        warnings.simplefilter("ignore", contact_sample.AllowedCollisionWarning)
        robot = Robot.from_urdf(
            args.urdf,
            base_link=args.base_link,
            tip_link=args.tip_link,
            package_dirs=args.package_dir or None,
        )
    if args.samples < 1:
        raise InvalidInputError("--samples", args.samples, "must be >= 1")
    links = robot.capsule_links
    frame = dict(robot.link_frames)
    chain = [name for name in robot.link_frames if name in set(links)]
    adjacent = [
        (a, b) for i, a in enumerate(chain) for b in chain[i + 1 :] if abs(frame[a] - frame[b]) <= 1
    ]
    ranges = contact_sample.pair_ranges(
        robot.origins, robot.axes, robot.lower, robot.upper, robot.capsules, args.samples
    )
    always = [p for p, (_, hi) in ranges.items() if hi <= 0.0]
    never = [p for p, (lo, _) in ranges.items() if lo > 0.0]
    sections = [
        ("Adjacent", "links on the same or adjacent frames: never checked by vofabrik", adjacent),
        (
            "Always",
            f"in contact (vofabrik's capsule cover) at every one of {args.samples} seeded "
            "configurations",
            always,
        ),
    ]
    if args.never:
        sections.append(
            (
                "Never",
                f"clear (vofabrik's capsule cover) at every one of {args.samples} seeded "
                "configurations: review before use, a pair disabled here is never checked",
                never,
            )
        )
    with open(args.output, "w", encoding="utf-8") as f:
        f.write(srdf_text(robot.name, sections))
    print(
        f"wrote {args.output}: {len(adjacent)} adjacent, {len(always)} always in contact"
        + (f", {len(never)} never in contact" if args.never else "")
        + f" (of {len(ranges)} link pairs checked, {args.samples} configurations)"
    )
    return EXIT_OK


def _cmd_experiment(args: argparse.Namespace) -> int:
    from pathlib import Path

    from vofabrik import experiment

    out = Path(args.output) if args.output else None
    bars = _Bars.if_installed()
    viz = [out is not None]  # False once the figures cannot be written (no viz extra)
    try:
        runs = experiment.run(
            out,
            independent_check=not args.no_check,
            progress=lambda m: print(m, file=sys.stderr, flush=True),
            counter=bars,
            on_run=lambda r: _home_ready(r, bars, out, viz),
        )
    finally:
        if bars is not None:
            bars.close()
    text = experiment.table(runs)
    print(text)
    if out is not None:
        (out / "table1.md").write_text(text + "\n", encoding="utf-8")
    ok = all(r.figures.success and r.check_ok is not False for r in runs)
    return EXIT_OK if ok else EXIT_FAILED


def _home_ready(run, bars, out, viz: list[bool]) -> None:
    """As soon as a home's plan is checked: its figure, and for the first home its part of
    Table 1 on stderr (the whole table, with the comparison runs, goes to stdout at the end)."""
    from vofabrik import experiment

    if run.home == "wrapped":
        if bars is not None:
            bars.close()
        table = experiment.table([run])
        print(f"Table 1, {run.home} home:\n{table}\n", file=sys.stderr, flush=True)
    if viz[0]:
        viz[0] = _experiment_figures(out, [run])


class _Bars:
    """One tqdm bar on stderr per phase of a long command; a phase's bar closes when the
    next one starts."""

    def __init__(self, tqdm) -> None:
        self.tqdm = tqdm
        self.bar = None

    @classmethod
    def if_installed(cls) -> _Bars | None:
        try:
            from tqdm import tqdm
        except ImportError:
            return None
        return cls(tqdm)

    def __call__(self, what: str, unit: str):
        self.close()
        bar = self.tqdm(desc=what, unit=unit, file=sys.stderr, dynamic_ncols=True)
        self.bar = bar

        def advance(done: int, total: int | None) -> None:
            if total is not None and bar.total != total:
                bar.total = total
            bar.update(done - bar.n)

        return advance

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def missing_viz(module: str) -> MissingExtraError:
    """The error of a command that needs the optional ``viz`` extra (``module`` is missing)."""
    from vofabrik.viz import INSTALL_HINT

    return MissingExtraError(
        f"this command needs the viz extra ({module} is not installed): {INSTALL_HINT}", module
    )


def _viz(module: str):
    """Import ``vofabrik.viz.<module>``, or raise :class:`MissingExtraError` with the fix."""
    import importlib

    from vofabrik.viz import missing_extra

    try:
        return importlib.import_module(f"vofabrik.viz.{module}")
    except ImportError as exc:
        if not missing_extra(exc):
            raise
        raise missing_viz(str(exc.name)) from None


def _experiment_figures(out, runs) -> bool:
    """Write each run's figure into ``out``; False (and a note on stderr) without matplotlib."""
    from vofabrik.scene.builtin import cavity

    try:
        report = _viz("report")
    except MissingExtraError as exc:
        print(
            f"vofabrik: figures not written: {exc.module} is not installed: "
            'pip install "vofabrik[experiment]"',
            file=sys.stderr,
        )
        return False
    for path in report.write_run_figures(
        out, [(f"cavity-{r.home}", cavity(r.home), r.trajectory) for r in runs]
    ):
        print(f"wrote {path}", file=sys.stderr)
    return True


def _scene_and_trajectory(args: argparse.Namespace):
    """The scene and the trajectory (``None`` when not given) named on the command line."""
    from vofabrik.errors import InvalidInputError
    from vofabrik.scene.file import load_scene
    from vofabrik.trajectory import Trajectory

    scene = load_scene(args.scene)
    if getattr(args, "trajectory", None) is None:
        return scene, None
    traj = Trajectory.from_json(args.trajectory)
    if tuple(traj.joint_names) != tuple(scene.robot.joint_names):
        raise InvalidInputError(
            "joint_names",
            [*traj.joint_names[:3], "..."],
            f"{args.trajectory} does not match the robot of {args.scene} "
            f"({scene.robot.n_joints} joints: {scene.robot.joint_names[0]}, ...)",
        )
    return scene, traj


def _cmd_plot(args: argparse.Namespace) -> int:
    figures = _viz("figures")
    scene, traj = _scene_and_trajectory(args)
    if args.step is not None and traj is not None:
        try:
            figures.resolve_step(traj, args.step)
        except IndexError as exc:
            raise VofabrikError(f"--step={args.step}: {exc}") from None
    if args.kind == "steps":
        if traj is None:
            raise VofabrikError("--kind=steps: needs a trajectory file")
        fig = figures.plot_steps(traj, margin=scene.margin, step=args.step, dpi=args.dpi)
    elif args.kind == "scene" or traj is None:
        fig = figures.plot_trajectory(scene, traj, args.step, dpi=args.dpi)
    else:
        fig = figures.plot_overview(scene, traj, args.step, dpi=args.dpi)
    print(f"wrote {figures.save(fig, args.output)}")
    return EXIT_OK


def _cmd_animate(args: argparse.Namespace) -> int:
    animate = _viz("animate")
    scene, traj = _scene_and_trajectory(args)
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise VofabrikError(f"--size={args.size!r}: expected WIDTHxHEIGHT in pixels") from None
    result = animate.animate(
        scene,
        traj,
        args.output,
        fps=args.fps,
        stride=args.stride,
        max_frames=args.max_frames,
        steps=not args.no_steps,
        size=(w, h),
        progress=not args.quiet,
    )
    print(f"wrote {result.path}: {len(result.rows)} frames, {result.size[0]}x{result.size[1]}")
    return EXIT_OK


def _cmd_view(args: argparse.Namespace) -> int:
    viewer = _viz("viewer")
    scene, traj = _scene_and_trajectory(args)

    def ready(v) -> None:
        print(f"vofabrik viewer: open {v.url} in a browser (Ctrl-C stops)", flush=True)

    viewer.serve(scene, traj, host=args.host, port=args.port, light=args.light, ready=ready)
    return EXIT_OK


def _cmd_sweep(args: argparse.Namespace) -> int:
    from vofabrik import sweep

    spec = sweep.load_sweep(args.sweep)
    result = sweep.run(
        spec,
        args.output,
        workers=args.workers,
        ray_address=args.ray,
        resume=not args.no_resume,
        quiet=args.quiet,
        max_runs=args.max_runs,
    )
    counts = ", ".join(f"{n} {s.value}" for s, n in result.counts().items() if n)
    print(
        f"{len(result.rows)}/{result.total} runs finished ({counts or 'none'}); "
        f"{result.ran} planned now, {result.resumed} from earlier; wrote {result.path}"
    )
    for row in result.rows:
        if row.error:
            print(f"run {row.index} ({row.scene}): error: {row.error}", file=sys.stderr)
    return EXIT_OK if result.all_ok else EXIT_FAILED


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="vofabrik", description=__doc__.split("\n")[0])
    p.add_argument("--version", action="version", version=_version())
    sub = p.add_subparsers(dest="command", required=True)
    _add_ik(sub)
    _add_plan(sub)
    _add_srdf(sub)
    ex = sub.add_parser("experiment", help="the paper's cavity experiment and its Table 1")
    ex.add_argument(
        "-o",
        "--output",
        default="out/experiment",
        help="folder for the trajectories and the table (default out/experiment)",
    )
    ex.add_argument("--no-check", action="store_true", help="skip the independent FCL check")
    ex.set_defaults(func=_cmd_experiment)
    _add_viz(sub)
    _add_sweep(sub)
    return p


def _add_ik(sub: Any) -> None:
    """The ``ik`` and ``demo`` commands."""
    ik = sub.add_parser("ik", help="solve joint-limited IK for tip targets")
    ik.add_argument("target", nargs="+", help="tip target x,y,z in metres (base frame)")
    ik.add_argument("--robot", default="float_arm", help="built-in name or URDF path")
    ik.add_argument("--start", help="start pose: a home name or comma-separated angles [rad]")
    ik.add_argument(
        "--direction", help="also the tip's approach direction dx,dy,dz (docs/orientation.md)"
    )
    ik.set_defaults(func=_cmd_ik)
    demo = sub.add_parser("demo", help="IK for the built-in Float Arm to a few targets")
    demo.set_defaults(func=_cmd_demo)


def _add_plan(sub: Any) -> None:
    """The ``plan`` and ``check`` commands."""
    pl = sub.add_parser("plan", help="plan a scene file; write the trajectory (JSON)")
    pl.add_argument("scene", help="scene YAML file, or a built-in scene name (cavity-extended)")
    pl.add_argument("-o", "--output", required=True, help="trajectory file to write")
    pl.add_argument(
        "--timeout",
        type=float,
        help="stop after this many seconds, writing the part planned so far (marked partial)",
    )
    pl.add_argument(
        "--fallback",
        nargs="?",
        const="rrt",
        choices=("rrt", "bridge", "none"),
        default=None,
        help="when the local planner stalls: rrt (the default of a bare --fallback) follows a "
        "global tip path, bridge plans the arm back out of the passage from a home and threads "
        "it the way it came out (see docs/fallback.md); also the scene key fallback",
    )
    pl.add_argument(
        "--solver",
        choices=("auto", "diffik", "vo-fabrik"),
        default="auto",
        help="how each step is solved: auto (the default: differential IK, with VO-FABRIK where "
        "the chain is straight and it falls short), or either one alone (see docs/algorithm.md)",
    )
    pl.set_defaults(func=_cmd_plan)
    ck = sub.add_parser("check", help="check a trajectory independently with FCL")
    ck.add_argument("scene")
    ck.add_argument("trajectory")
    ck.set_defaults(func=_cmd_check)


def _add_srdf(sub: Any) -> None:
    """The ``srdf`` command."""
    sr = sub.add_parser(
        "srdf", help="write an SRDF of the link pairs to leave unchecked, for review (MoveIt's)"
    )
    sr.add_argument("urdf", help="URDF file")
    sr.add_argument("-o", "--output", required=True, help="SRDF file to write")
    sr.add_argument("--base-link", help="root of the chain (default the URDF's root)")
    sr.add_argument("--tip-link", help="end of the chain (default the only leaf)")
    sr.add_argument(
        "--package-dir",
        action="append",
        help="folder holding the packages of package:// mesh paths (repeatable)",
    )
    sr.add_argument(
        "--samples", type=int, default=10000, help="seeded configurations (default 10000)"
    )
    sr.add_argument(
        "--never",
        action="store_true",
        help="also disable the pairs clear in every sample (MoveIt's 'Never'; review them)",
    )
    sr.set_defaults(func=_cmd_srdf)


def _add_viz(sub: Any) -> None:
    """The ``plot`` and ``animate`` commands."""
    pt = sub.add_parser("plot", help="draw a scene and trajectory (PNG/SVG/PDF; extra viz)")
    pt.add_argument("scene", help="scene YAML file, or a built-in scene name")
    pt.add_argument("trajectory", nargs="?", help="trajectory file (default: draw the start)")
    pt.add_argument("-o", "--output", required=True, help="image file to write")
    pt.add_argument("--step", type=int, help="trajectory row to draw the arm at (default last)")
    pt.add_argument(
        "--kind",
        choices=("overview", "scene", "steps"),
        default="overview",
        help="3D view beside the per-step plots (default), the 3D view only, or the plots only",
    )
    pt.add_argument("--dpi", type=float, default=100.0)
    pt.set_defaults(func=_cmd_plot)
    an = sub.add_parser("animate", help="animate a trajectory to GIF or MP4 (extra viz)")
    an.add_argument("scene")
    an.add_argument("trajectory")
    an.add_argument("-o", "--output", required=True, help="animation file: .gif or .mp4")
    an.add_argument("--fps", type=float, default=10.0, help="frames per second (default 10)")
    an.add_argument("--stride", type=int, default=1, help="show every N-th row (default 1)")
    an.add_argument("--max-frames", type=int, help="thin the rows evenly to at most N frames")
    an.add_argument("--size", default="960x480", help="frame size WIDTHxHEIGHT [px]")
    an.add_argument("--no-steps", action="store_true", help="the 3D view only")
    an.add_argument("--quiet", action="store_true", help="no progress bar")
    an.set_defaults(func=_cmd_animate)


def _add_sweep(sub: Any) -> None:
    """The ``sweep`` and ``view`` commands."""
    sw = sub.add_parser("sweep", help="plan many runs (scenes or a grid of goals); one table")
    sw.add_argument("sweep", help="sweep file (YAML), see docs/sweep.md")
    sw.add_argument("-o", "--output", required=True, help="results table: .csv or .parquet")
    sw.add_argument("--workers", type=int, help="local processes (default: all cores)")
    sw.add_argument(
        "--ray",
        nargs="?",
        const="local",
        metavar="ADDRESS",
        help="run on a Ray cluster at ADDRESS, or on a local Ray instance (--ray, --ray local)",
    )
    sw.add_argument(
        "--no-resume", action="store_true", help="plan every run again (replace the table)"
    )
    sw.add_argument("--max-runs", type=int, help="plan at most N runs now; the rest later")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.set_defaults(func=_cmd_sweep)
    vw = sub.add_parser("view", help="serve the interactive 3D viewer (extra viz)")
    vw.add_argument("scene")
    vw.add_argument("trajectory", nargs="?", help="trajectory file (default: plan from the page)")
    vw.add_argument("--port", type=int, default=8080, help="port (default 8080; 0: any free)")
    vw.add_argument("--host", default="127.0.0.1", help="address (default 127.0.0.1)")
    vw.add_argument(
        "--light", action="store_true", help="plain lighting (fast in software-rendered browsers)"
    )
    vw.set_defaults(func=_cmd_view)


def _version() -> str:
    from vofabrik.version import __version__

    return f"vofabrik {__version__}"


def main(argv: Sequence[str] | None = None) -> int:
    from vofabrik._jit import jit

    args = build_parser().parse_args(argv)
    try:
        with jit.progress():  # one line on a terminal while kernels compile
            return int(args.func(args))
    except (VofabrikError, OSError) as exc:  # OSError: e.g. an output file that cannot be written
        message = " ".join(str(exc).split())  # one line, always
        print(f"vofabrik: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("vofabrik: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
