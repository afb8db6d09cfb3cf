"""Animation of a trajectory: frames drawn with matplotlib, written as GIF (Pillow) or MP4
(the ffmpeg that the ``imageio-ffmpeg`` wheel ships), with a progress bar (tqdm) on stderr."""

from __future__ import annotations

import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from vofabrik.errors import InvalidInputError
from vofabrik.scene.scene import Scene
from vofabrik.trajectory import Trajectory
from vofabrik.viz import figures, shapes

FORMATS = (".gif", ".mp4")


@dataclass(frozen=True)
class Animation:
    """What :func:`animate` wrote.

    Attributes:
        path: The file.
        rows: The trajectory rows shown, one per frame.
        size: Frame size in pixels ``(width, height)``.
        fps: Frames per second.
    """

    path: Path
    rows: tuple[int, ...]
    size: tuple[int, int]
    fps: float


class FrameRenderer:
    """Draws the scene once, then moves the arm, the moving obstacles, the tip path and the
    per-step cursors to any trajectory row.

    Args:
        scene, trajectory: What to show.
        steps: Also show the per-step plots beside the 3D view, with a cursor at the row.
        size: Frame size in pixels ``(width, height)``; multiples of 16 suit MP4 encoders.
        dpi: Resolution (points to pixels).
    """

    def __init__(
        self,
        scene: Scene,
        trajectory: Trajectory,
        *,
        steps: bool = True,
        size: tuple[int, int] = (960, 480),
        dpi: float = 80.0,
    ) -> None:
        self.scene = scene
        self.trajectory = trajectory
        w, h = size
        self.figure = Figure(figsize=(w / dpi, h / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.figure)
        bounds = shapes.scene_bounds(scene, trajectory)
        if steps and trajectory.steps:
            grid = self.figure.add_gridspec(
                3, 2, width_ratios=(1.45, 1.0), left=0.0, right=0.97, wspace=0.25, hspace=0.35
            )
            self.ax = figures.axes_3d(self.figure, grid[:, 0])
            self.step_axes = [self.figure.add_subplot(grid[i, 1]) for i in range(3)]
            for a in self.step_axes[1:]:
                a.sharex(self.step_axes[0])
            figures.draw_steps(self.step_axes, trajectory, margin=scene.margin, step=0, scene=scene)
        else:
            self.ax = figures.axes_3d(self.figure)
            self.step_axes = []
        self.ax.view_init(elev=figures.ELEV, azim=figures.AZIM)
        self.artists = figures.draw_scene(self.ax, scene, trajectory, 0, bounds=bounds, zoom=1.25)
        self.cursors = [
            a for a in figures.find(self.figure, "") if (a.get_gid() or "").endswith(":cursor")
        ]
        self.tip = shapes.tip_path(scene.robot, trajectory.positions)
        self.shapes = shapes.scene_shapes(scene)
        self.title = self.ax.set_title("", fontsize=9)

    def draw(self, row: int) -> np.ndarray:
        """Render row ``row``; returns the frame as RGB ``(height, width, 3)`` uint8."""
        tr = self.trajectory
        s = figures.resolve_step(tr, row)
        pose = shapes.arm_pose(self.scene.robot, tr.positions[s])
        for i, line in enumerate(self.artists.links):
            line.set_data_3d(  # type: ignore[attr-defined]
                [pose.a[i, 0], pose.b[i, 0]],
                [pose.a[i, 1], pose.b[i, 1]],
                [pose.a[i, 2], pose.b[i, 2]],
            )
        if self.artists.joints is not None:
            p = pose.points
            self.artists.joints._offsets3d = (p[:, 0], p[:, 1], p[:, 2])  # type: ignore[attr-defined]
        if self.artists.tip_path is not None:
            t = self.tip[: s + 1]
            self.artists.tip_path.set_data_3d(t[:, 0], t[:, 1], t[:, 2])  # type: ignore[attr-defined]
        time = float(tr.times[s])
        for shape, art in zip(self.shapes, self.artists.obstacles):
            if shape.moving and len(shape.faces):
                art.set_verts(shape.at(time)[shape.faces])  # type: ignore[attr-defined]
        for c in self.cursors:
            c.set_xdata([time, time])  # type: ignore[attr-defined]
        self.title.set_text(
            f"{self.scene.name}: t = {time:.1f} s, row {s} of {len(tr.times) - 1}"
            + (f", goal {tr.steps[s - 1].goal}" if s > 0 and len(tr.steps) >= s else "")
        )
        self.canvas.draw()
        rgba = np.asarray(self.canvas.buffer_rgba())
        return np.array(rgba[:, :, :3])


def frame_rows(trajectory: Trajectory, stride: int = 1, max_frames: int | None = None) -> list[int]:
    """Rows shown: every ``stride``-th, the last always included; thinned to ``max_frames``."""
    if stride < 1:
        raise InvalidInputError("stride", stride, "must be a positive integer")
    k = len(trajectory.positions)
    rows = list(range(0, k, stride))
    if rows[-1] != k - 1:
        rows.append(k - 1)
    if max_frames is not None and len(rows) > max_frames:
        if max_frames < 2:
            raise InvalidInputError("max_frames", max_frames, "must be at least 2")
        pick = np.unique(np.linspace(0, len(rows) - 1, max_frames).round().astype(int))
        rows = [rows[i] for i in pick]
    return rows


def _progress(total: int, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=total, desc="rendering frames", unit="frame", disable=not enabled, file=sys.stderr
    )


def _frames(renderer: FrameRenderer, rows: Sequence[int], bar: Any) -> Iterator[np.ndarray]:
    for r in rows:
        frame = renderer.draw(r)
        bar.update(1)
        yield frame


def animate(
    scene: Scene,
    trajectory: Trajectory,
    path: str | Path,
    *,
    fps: float = 10.0,
    stride: int = 1,
    max_frames: int | None = None,
    steps: bool = True,
    size: tuple[int, int] = (960, 480),
    dpi: float = 80.0,
    progress: bool = True,
) -> Animation:
    """Write an animation of ``trajectory`` to ``path`` (``.gif`` or ``.mp4``).

    Args:
        scene, trajectory: What to show.
        path: Output file; its suffix picks the format.
        fps: Frames per second (the planning step is usually 0.2 s: 10 fps plays twice as fast).
        stride: Show every ``stride``-th trajectory row (the last one always).
        max_frames: Thin the rows evenly to at most this many frames.
        steps: Show the per-step plots beside the 3D view.
        size: Frame size in pixels ``(width, height)``.
        dpi: Resolution of the drawing.
        progress: Show a progress bar on stderr while the frames render.

    Raises:
        InvalidInputError: an unknown suffix, or a bad ``fps`` / ``stride`` / ``max_frames``.
    """
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise InvalidInputError("output", str(out), f"the suffix must be one of {FORMATS}")
    if not np.isfinite(fps) or fps <= 0:
        raise InvalidInputError("fps", fps, "must be a positive number")
    rows = frame_rows(trajectory, stride, max_frames)
    renderer = FrameRenderer(scene, trajectory, steps=steps, size=size, dpi=dpi)
    if out.parent and not out.parent.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
    with _progress(len(rows), progress) as bar:
        frames = _frames(renderer, rows, bar)
        if suffix == ".gif":
            shape = _write_gif(out, frames, fps)
        else:
            shape = _write_mp4(out, frames, fps)
    return Animation(out, tuple(rows), shape, float(fps))


def _write_gif(path: Path, frames: Iterator[np.ndarray], fps: float) -> tuple[int, int]:
    from PIL import Image

    images = [
        Image.fromarray(f).quantize(colors=128, method=Image.Quantize.MEDIANCUT) for f in frames
    ]
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=round(1000.0 / fps),
        loop=0,
        optimize=False,
    )
    return images[0].size


def _write_mp4(path: Path, frames: Iterator[np.ndarray], fps: float) -> tuple[int, int]:
    import imageio_ffmpeg

    first = next(frames)
    h, w = first.shape[:2]
    writer = imageio_ffmpeg.write_frames(
        str(path), (w, h), fps=fps, codec="libx264", pix_fmt_out="yuv420p", macro_block_size=2
    )
    writer.send(None)
    try:
        writer.send(np.ascontiguousarray(first))
        for f in frames:
            writer.send(np.ascontiguousarray(f))
    finally:
        writer.close()
    return (w, h)
