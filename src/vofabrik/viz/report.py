"""The experiment's figures, written next to its table."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from vofabrik.scene.scene import Scene
from vofabrik.trajectory import Trajectory
from vofabrik.viz import figures


def write_run_figures(
    out_dir: str | Path, runs: Iterable[tuple[str, Scene, Trajectory]], dpi: float = 100.0
) -> list[Path]:
    """For each ``(name, scene, trajectory)``: ``{name}.png``, the 3D view beside the per-step
    plots (:func:`vofabrik.viz.figures.plot_overview`). Returns the files written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, scene, traj in runs:
        fig = figures.plot_overview(scene, traj, dpi=dpi)
        written.append(figures.save(fig, out / f"{name}.png"))
    return written
