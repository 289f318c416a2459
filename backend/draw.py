"""Pictures of maps and paths (matplotlib, written atomically)."""

from __future__ import annotations

from typing import Sequence

from routekit.segment.atomic_write import atomic_output

from .actions import Move
from .maps import Map, Pose

__all__ = ["draw_map"]


def draw_map(
    floor: Map,
    path,
    *,
    moves: Sequence[Move] = (),
    start: Pose | None = None,
    goal: str | None = None,
    title: str | None = None,
    caption: str | None = None,
    place_ids: bool = False,
) -> None:
    """Draw hallways, doors with their office ids and, optionally, a path coloured by step; save as PNG.

    Parameters
    ----------
    floor : Map
        The map to draw.
    path : str or Path
        Output file (``.png``, or any format matplotlib writes by suffix).
    moves : sequence of Move
        Executed steps to draw, one colour each, with the step's label.
    start : Pose, optional
        Drawn as an arrow.
    goal : str, optional
        Office id to ring.
    place_ids : bool
        Also print the ids of hallway places (handy when writing instructions).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = floor.graph
    xs = [d["x"] for _, d in g.nodes(data=True)]
    ys = [d["y"] for _, d in g.nodes(data=True)]
    width = max(xs) - min(xs) + 8
    height = max(ys) - min(ys) + 8
    scale = min(16 / width, 12 / height)
    fig, ax = plt.subplots(figsize=(max(6, width * scale), max(4, height * scale + (1 if caption else 0))))
    for u, v, kind in g.edges(data="kind"):
        (x0, y0), (x1, y1) = floor.position(u), floor.position(v)
        if kind == "door":
            ax.plot([x0, x1], [y0, y1], color="#999999", lw=1, zorder=1)
        else:
            ax.plot([x0, x1], [y0, y1], color="#cfcfcf", lw=9, solid_capstyle="round", zorder=0)
            ax.plot([x0, x1], [y0, y1], color="#8a8a8a", lw=1, zorder=1)
    for n, d in g.nodes(data=True):
        if d["kind"] == "door":
            ring = d["office"] == goal
            ax.plot(d["x"], d["y"], "s", ms=7, color="#b5651d" if not ring else "#d62728", zorder=3)
            ax.annotate(d["office"], (d["x"], d["y"]), fontsize=7, ha="center", va="bottom",
                        xytext=(0, 4), textcoords="offset points", zorder=4,
                        fontweight="bold" if ring else "normal")
        elif place_ids and d["kind"] != "junction":
            ax.annotate(n, (d["x"], d["y"]), fontsize=7, color="#1f3b99", ha="left", va="top",
                        xytext=(3, -3), textcoords="offset points", zorder=4)
            ax.plot(d["x"], d["y"], "o", ms=3, color="#1f3b99", zorder=3)
    colours = plt.get_cmap("tab10")
    for k, move in enumerate(moves):
        pts = [floor.position(p) for p in move.path]
        c = colours(k % 10)
        ax.plot([p[0] for p in pts], [p[1] for p in pts], color=c, lw=3, zorder=5, label=f"step {k + 1}: {move.label}")
        ax.plot(pts[-1][0], pts[-1][1], "o", color=c, ms=6, zorder=6)
    if start is not None:
        import math

        x, y = floor.position(start.place)
        dx, dy = math.cos(math.radians(start.heading)), math.sin(math.radians(start.heading))
        ax.annotate("", xy=(x + 2.5 * dx, y + 2.5 * dy), xytext=(x, y),
                    arrowprops=dict(arrowstyle="-|>", color="black", lw=2), zorder=7)
        ax.plot(x, y, "o", color="black", ms=6, zorder=7)
    if moves:
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or floor.name, fontsize=10)
    if caption:
        fig.text(0.01, 0.01, caption, fontsize=8, wrap=True, va="bottom")
    fig.tight_layout()
    suffix = str(path).rsplit(".", 1)[-1].lower() if "." in str(path) else "png"
    with atomic_output(path, "wb", encoding=None) as fh:
        fig.savefig(fh, format=suffix, dpi=110)
    plt.close(fig)
