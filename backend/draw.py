"""Pictures of maps and paths (matplotlib, written atomically)."""

from __future__ import annotations

import math
import textwrap
from typing import Sequence

from routekit.segment.atomic_write import atomic_output
from routekit.segment.labels import describe_label

from .actions import Move
from .maps import Map, Pose

__all__ = ["draw_map", "map_figure", "compass"]


def compass(heading: float) -> str:
    """The compass word for a heading in degrees counter-clockwise from +x (east), e.g. ``90 -> "north"``.

    Examples
    --------
    >>> compass(90), compass(180.0), compass(45)
    ('north', 'west', 'north-east')
    """
    names = ("east", "north-east", "north", "north-west", "west", "south-west", "south", "south-east")
    return names[round((heading % 360) / 45) % 8]


def map_figure(
    floor: Map,
    *,
    moves: Sequence[Move] = (),
    start: Pose | None = None,
    goal: str | None = None,
    title: str | None = None,
    caption: str | None = None,
    place_ids: bool = False,
):
    """The matplotlib figure :func:`draw_map` saves (the caller closes it).

    The legend names the start (place and heading), each step with what its label means ("step 1: GHL1, first
    hallway on the left") and the goal office; ``caption`` (plain text) is wrapped under the map.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = floor.graph
    xs = [d["x"] for _, d in g.nodes(data=True)]
    ys = [d["y"] for _, d in g.nodes(data=True)]
    width = max(xs) - min(xs) + 8
    height = max(ys) - min(ys) + 8
    scale = min(12 / width, 9 / height)
    fig, ax = plt.subplots(figsize=(max(6, width * scale) + 3.5, max(4, height * scale)))
    for u, v, kind in g.edges(data="kind"):
        (x0, y0), (x1, y1) = floor.position(u), floor.position(v)
        if kind == "door":
            ax.plot([x0, x1], [y0, y1], color="#999999", lw=1, zorder=1)
        else:
            ax.plot([x0, x1], [y0, y1], color="#cfcfcf", lw=9, solid_capstyle="round", zorder=0)
            ax.plot([x0, x1], [y0, y1], color="#8a8a8a", lw=1, zorder=1)
    goal_handle = None
    for n, d in g.nodes(data=True):
        if d["kind"] == "door":
            ring = d["office"] == goal
            (marker,) = ax.plot(d["x"], d["y"], "s", ms=7 if not ring else 10,
                                color="#b5651d" if not ring else "#d62728", zorder=3 if not ring else 8)
            if ring:
                goal_handle = marker
            ax.annotate(d["office"], (d["x"], d["y"]), fontsize=7, ha="center", va="bottom",
                        xytext=(0, 4), textcoords="offset points", zorder=4,
                        fontweight="bold" if ring else "normal")
        elif place_ids and d["kind"] != "junction":
            ax.annotate(n, (d["x"], d["y"]), fontsize=7, color="#1f3b99", ha="left", va="top",
                        xytext=(3, -3), textcoords="offset points", zorder=4)
            ax.plot(d["x"], d["y"], "o", ms=3, color="#1f3b99", zorder=3)
    handles = []
    if start is not None:
        x, y = floor.position(start.place)
        dx, dy = math.cos(math.radians(start.heading)), math.sin(math.radians(start.heading))
        ax.annotate("", xy=(x + 2.5 * dx, y + 2.5 * dy), xytext=(x, y),
                    arrowprops=dict(arrowstyle="-|>", color="black", lw=2), zorder=7)
        (dot,) = ax.plot(x, y, "o", color="black", ms=6, zorder=7,
                         label=f"start: {start.place}, facing {compass(start.heading)}")
        handles.append(dot)
    colours = plt.get_cmap("tab10")
    for k, move in enumerate(moves):
        pts = [floor.position(p) for p in move.path]
        c = colours(k % 10)
        (line,) = ax.plot([p[0] for p in pts], [p[1] for p in pts], color=c, lw=3, zorder=5,
                          label=f"step {k + 1}: {move.label}, {describe_label(move.label)}")
        ax.plot(pts[-1][0], pts[-1][1], "o", color=c, ms=6, zorder=6)
        handles.append(line)
    if goal_handle is not None:
        goal_handle.set_label(f"goal: office {goal}")
        handles.append(goal_handle)
    if handles:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False,
                  borderaxespad=0)
    ax.set_aspect("equal")
    ax.margins(0.03)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or floor.name, fontsize=10)
    if caption:
        columns = int(fig.get_figwidth() * 14)  # about 14 characters of 8-point text per inch
        ax.text(0, -0.1, textwrap.fill(" ".join(caption.split()), columns), transform=ax.transAxes,
                fontsize=8, va="top", ha="left")
    return fig


def draw_map(floor: Map, path, **kwargs) -> None:
    """Draw hallways, doors with their office ids and, optionally, a path coloured by step; save the picture.

    Parameters
    ----------
    floor : Map
        The map to draw.
    path : str or Path
        Output file (``.png``, or any format matplotlib writes by suffix).
    **kwargs
        :func:`map_figure`'s: ``moves`` (executed steps, one colour each), ``start`` (a Pose, drawn as an
        arrow), ``goal`` (office id to ring), ``title``, ``caption`` (plain text under the map) and ``place_ids``
        (print the ids of hallway places, handy when writing instructions).
    """
    import matplotlib.pyplot as plt

    fig = map_figure(floor, **kwargs)
    suffix = str(path).rsplit(".", 1)[-1].lower() if "." in str(path) else "png"
    try:
        with atomic_output(path, "wb", encoding=None) as fh:
            fig.savefig(fh, format=suffix, dpi=110, bbox_inches="tight", pad_inches=0.1)
    finally:
        plt.close(fig)
