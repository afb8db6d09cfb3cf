"""Plots of benchmark and scaling tables.

A *table* is either a mapping of column name to values (``{"joints": [8, 19], "ms": [0.1, 0.2]}``)
or a sequence of rows (``[{"joints": 8, "ms": 0.1}, ...]``), as a benchmark script would collect
it; :func:`columns` turns either into columns.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from vofabrik.viz.figures import new_figure

Table = Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Any]]


def columns(table: Table) -> dict[str, np.ndarray]:
    """The table as columns of equal length; raises ``ValueError`` naming a ragged column."""
    if isinstance(table, Mapping):
        cols = {str(k): np.asarray(list(v)) for k, v in table.items()}
    else:
        rows = list(table)
        keys: list[str] = []
        for r in rows:
            keys += [str(k) for k in r if str(k) not in keys]
        cols = {k: np.asarray([r.get(k, np.nan) for r in rows]) for k in keys}
    lengths = {k: len(v) for k, v in cols.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"table columns differ in length: {lengths}")
    return cols


def plot_scaling(
    table: Table,
    x: str,
    y: str | Sequence[str],
    *,
    group: str | None = None,
    logx: bool = False,
    logy: bool = False,
    xlabel: str | None = None,
    ylabel: str | None = None,
    title: str | None = None,
    figsize: tuple[float, float] = (6.0, 4.0),
    dpi: float = 100.0,
) -> Figure:
    """One line per series of ``y`` against ``x`` (points sorted by ``x``).

    Args:
        table: The numbers (see :func:`columns`).
        x: Column of the horizontal axis (e.g. number of joints, obstacles).
        y: Column (or columns, one line each) of the vertical axis (e.g. milliseconds per step).
        group: Column whose distinct values get a line each (e.g. the method); with one ``y``.
        logx, logy: Logarithmic axes.
        xlabel, ylabel, title: Labels (default: the column names).

    Each line's ``gid`` is ``series:<name>`` and its label the series' name.
    """
    cols = columns(table)
    ys = [y] if isinstance(y, str) else list(y)
    for name in [x, *ys, *([group] if group else [])]:
        if name not in cols:
            raise KeyError(f"column {name!r} not in the table (has {sorted(cols)})")
    fig = new_figure(figsize, dpi)
    ax = fig.add_subplot(111)
    series: list[tuple[str, np.ndarray, np.ndarray]] = []
    xs = cols[x].astype(np.float64)
    if group is not None:
        if len(ys) != 1:
            raise ValueError("group= needs a single y column")
        g = cols[group]
        for value in dict.fromkeys(g.tolist()):
            sel = g == value
            series.append((str(value), xs[sel], cols[ys[0]][sel].astype(np.float64)))
    else:
        series = [(name, xs, cols[name].astype(np.float64)) for name in ys]
    for name, sx, sy in series:
        order = np.argsort(sx, kind="stable")
        (line,) = ax.plot(sx[order], sy[order], marker="o", ms=4, lw=1.3, label=name)
        line.set_gid(f"series:{name}")
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel or x)
    ax.set_ylabel(ylabel or (ys[0] if len(ys) == 1 else "value"))
    if title:
        ax.set_title(title, fontsize=10)
    if len(series) > 1:
        ax.legend(fontsize=8)
    ax.grid(True, lw=0.3)
    fig.tight_layout()
    return fig


def plot_distributions(
    samples: Mapping[str, Sequence[float]],
    *,
    ylabel: str = "",
    logy: bool = False,
    title: str | None = None,
    figsize: tuple[float, float] = (6.0, 4.0),
    dpi: float = 100.0,
) -> Figure:
    """A box plot per method (e.g. step times of several planners): ``{name: values}``.

    Boxes span the quartiles, whiskers the 5th to 95th percentiles; the median is written above
    each box. Each box's ``gid`` is ``box:<name>``.
    """
    names = list(samples)
    data = [np.asarray(samples[n], dtype=np.float64) for n in names]
    fig = new_figure(figsize, dpi)
    ax = fig.add_subplot(111)
    parts = ax.boxplot(data, whis=(5, 95), showfliers=False, patch_artist=True)
    ax.set_xticks(range(1, len(names) + 1), names)
    for box, name in zip(parts["boxes"], names):
        box.set_gid(f"box:{name}")
        box.set_facecolor((0.85, 0.9, 1.0))
    for i, d in enumerate(data):
        if len(d):
            ax.annotate(
                f"{np.median(d):.3g}",
                (i + 1, float(np.percentile(d, 95))),
                textcoords="offset points",
                xytext=(0, 4),
                ha="center",
                fontsize=7,
            )
    if logy:
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(True, axis="y", lw=0.3)
    fig.tight_layout()
    return fig
