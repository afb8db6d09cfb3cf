"""Draw a reachability map from a sweep's table: one panel per x, the targets in (y, z).

    vofabrik sweep examples/cavity_reach.yaml -o out/cavity_reach.csv
    python3 examples/04_reachability_map.py out/cavity_reach.csv -o docs/img/cavity-reach.png

Needs the viz extra (matplotlib). Green: reached; red: not reached (the label is the goal's status
and the tip's final distance to it); grey: an error row. The opening in the wall (|y|, |z| <
0.15 m) is drawn dashed.
"""

from __future__ import annotations

import argparse

from vofabrik import sweep

COLOURS = {"ok": "tab:green", "not_reached": "tab:red", "check_failed": "black", "error": "grey"}


def plot(rows: list[sweep.RunRow], title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xs = sorted({r.goal_x for r in rows})
    fig, axes = plt.subplots(1, len(xs), figsize=(3.2 * len(xs), 3.4), squeeze=False, dpi=100)
    for ax, x in zip(axes[0], xs):
        for r in (r for r in rows if r.goal_x == x):
            ax.scatter(r.goal_y, r.goal_z, s=260, color=COLOURS[r.status], alpha=0.8)
            last = r.goal_status.split(";")[-1] if r.goal_status else r.status
            label = "" if r.status == "ok" else f"{last}\n{r.tip_distance_m:.2f} m"
            ax.annotate(label, (r.goal_y, r.goal_z), ha="center", va="center", fontsize=6)
        ax.plot([-0.15, 0.15, 0.15, -0.15, -0.15], [-0.15, -0.15, 0.15, 0.15, -0.15], "k--", lw=0.7)
        ax.set_title(f"x = {x:.2f} m")
        ax.set_xlabel("y [m]")
        ax.set_xlim(-0.5, 0.5)
        ax.set_ylim(-0.5, 0.5)
        ax.set_aspect("equal")
    axes[0][0].set_ylabel("z [m]")
    n_ok = sum(r.ok for r in rows)
    fig.suptitle(f"{title}: {n_ok}/{len(rows)} targets reached", fontsize=10)
    fig.tight_layout()
    return fig


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("table", help="a sweep's table (.csv or .parquet)")
    p.add_argument("-o", "--output", required=True, help="image file (.png, .svg, .pdf)")
    p.add_argument("--title", default="reachability map")
    args = p.parse_args()
    fig = plot(sweep.read_table(args.table), args.title)
    fig.savefig(args.output)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
