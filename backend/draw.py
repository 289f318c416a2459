"""Pictures of maps and paths (matplotlib, written atomically)."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence

import numpy as np

from routekit.segment.labels import describe_label
from routekit.segment.plumbing.atomic_write import atomic_output

from .actions import Move
from .maps import Map, Pose

__all__ = ["draw_map", "map_figure", "compass", "place_labels", "point_boxes", "office_outline", "halo"]

OFFICE_WIDTH_M = 3.0
OFFICE_DEPTH_M = 3.0
"""The box an office is drawn as behind its door: office floors give doors, not room outlines, so a goal office is
drawn as this many metres along the hallway by this many metres away from it (a picture's convention only)."""

_OFFSETS = (
    (4, 3, "left", "bottom"),
    (4, -3, "left", "top"),
    (-4, 3, "right", "bottom"),
    (-4, -3, "right", "top"),
    (0, 6, "center", "bottom"),
    (0, -6, "center", "top"),
    (8, 0, "left", "center"),
    (-8, 0, "right", "center"),
    (10, 10, "left", "bottom"),
    (-10, -10, "right", "top"),
    (10, -10, "left", "top"),
    (-10, 10, "right", "bottom"),
)
"""Where :func:`place_labels` tries a label, in points from its anchor, first choice first."""


def halo(width: float = 2.0) -> list:
    """A white outline that keeps a label legible over lines and markers (``path_effects=halo()``)."""
    from matplotlib import patheffects

    return [patheffects.withStroke(linewidth=width, foreground="white")]


def point_boxes(ax, xy, size_pt: float = 6.0) -> list:
    """Window extents of markers of ``size_pt`` points at data points ``xy``: obstacles for :func:`place_labels`."""
    from matplotlib.transforms import Bbox

    half = size_pt / 2 * ax.figure.dpi / 72
    pix = ax.transData.transform(np.asarray(xy, dtype=float).reshape(-1, 2))
    return [Bbox([[x - half, y - half], [x + half, y + half]]) for x, y in pix]


def place_labels(
    ax, items, *, taken: list | None = None, fontsize: float = 7, keep_all: bool = False, **text_kw
) -> list:
    """Greedy label placement: each ``(x, y, text)`` of ``items`` in order (most important first) goes to the first
    spot around its point (:data:`_OFFSETS`) whose box overlaps no label placed before and no box of ``taken``
    (window extents, e.g. :func:`point_boxes`; extended here) and lies inside the axes; a label with no free spot is
    left out (drawn at its first spot when ``keep_all``). Call once the axes' limits and the figure's layout are
    final. Returns the texts drawn (None where one was left out)."""
    renderer = ax.figure.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    taken = [] if taken is None else taken
    style = {"fontsize": fontsize, "zorder": 9, "path_effects": halo(), **text_kw}
    out = []
    for x, y, text in items:
        placed = None
        for dx, dy, ha, va in _OFFSETS:
            t = ax.annotate(text, (x, y), xytext=(dx, dy), textcoords="offset points", ha=ha, va=va, **style)
            box = t.get_window_extent(renderer)
            inside = frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1
            if inside and not any(box.overlaps(other) for other in taken):
                placed = t
                break
            t.remove()
        if placed is None and keep_all:
            dx, dy, ha, va = _OFFSETS[0]
            placed = ax.annotate(text, (x, y), xytext=(dx, dy), textcoords="offset points", ha=ha, va=va, **style)
        if placed is not None:
            taken.append(placed.get_window_extent(renderer))
        out.append(placed)
    return out


def office_outline(floor: Map, door: str, *, width: float = OFFICE_WIDTH_M, depth: float = OFFICE_DEPTH_M):
    """Corners (a closed 5 x 2 array, metres) of the box :data:`OFFICE_WIDTH_M` x :data:`OFFICE_DEPTH_M` behind
    door place ``door``: from the door away from the hallway track it branches off.

    Examples
    --------
    >>> import networkx as nx
    >>> from routekit.backend.maps import Map
    >>> g = nx.Graph()
    >>> g.add_node("J", x=5.0, y=0.0, kind="junction"); g.add_node("D", x=5.0, y=1.0, kind="door", office="101")
    >>> g.add_edge("J", "D", kind="door", length=1.0)
    >>> office_outline(Map("f", g), "D").tolist()
    [[6.5, 1.0], [6.5, 4.0], [3.5, 4.0], [3.5, 1.0], [6.5, 1.0]]
    """
    g = floor.graph
    p = np.array(floor.position(door), dtype=float)
    normal = np.zeros(2)
    for n in g.adj[door]:
        normal += p - np.array(floor.position(n), dtype=float)
    norm = float(np.hypot(*normal))
    normal = normal / norm if norm > 0 else np.array([0.0, 1.0])
    along = np.array([normal[1], -normal[0]]) * width / 2
    out = normal * depth
    return np.array([p + along, p + along + out, p - along + out, p - along, p + along]) + 0.0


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

    Axes in metres. The legend names what is drawn: hallways, doors (each labelled with its office number where
    the label has room, by :func:`place_labels`), the start (place and heading), each step with what its label
    means ("step 1: GHL1, first hallway on the left") and the goal office, drawn as its box behind the door
    (:func:`office_outline`); ``caption`` (plain text) is wrapped under the map.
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
    handles = _draw_hallways(ax, floor)
    doors = {n: d for n, d in g.nodes(data=True) if d["kind"] == "door"}
    handles += _draw_doors(ax, doors)
    goal_doors = [n for n, d in doors.items() if d["office"] == goal]
    goal_handle = _draw_goal_office(ax, floor, goal_doors)
    if start is not None:
        handles.append(_draw_start(ax, floor, start))
    move_handles, ends = _draw_moves(ax, floor, moves)
    handles += move_handles
    if goal_handle is not None:
        goal_handle.set_label(f"goal: office {goal}")
        handles.append(goal_handle)
    if handles:
        ax.legend(
            handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False, borderaxespad=0
        )
    _frame(fig, ax, xs, ys, title or floor.name, caption)
    ax.apply_aspect()
    taken = point_boxes(ax, [d_xy for d_xy in ([d["x"], d["y"]] for d in doors.values())], 5)
    if start is not None:
        taken += point_boxes(ax, [floor.position(start.place)], 8)
    taken += point_boxes(ax, ends, 6)
    _label_places(fig, ax, floor, doors, goal_doors, taken, place_ids)
    return fig


def _draw_hallways(ax, floor: Map) -> list:
    """Hallway edges (a wide pale band under a thin line) and door edges (a thin line); the legend's handles."""
    from matplotlib.lines import Line2D

    g = floor.graph
    for u, v, kind in g.edges(data="kind"):
        (x0, y0), (x1, y1) = floor.position(u), floor.position(v)
        if kind == "door":
            ax.plot([x0, x1], [y0, y1], color="#999999", lw=1, zorder=1)
        else:
            ax.plot([x0, x1], [y0, y1], color="#cfcfcf", lw=9, solid_capstyle="round", zorder=0)
            ax.plot([x0, x1], [y0, y1], color="#8a8a8a", lw=1, zorder=1)
    return [Line2D([], [], color="#8a8a8a", lw=1, label="hallway")] if g.number_of_edges() else []


def _draw_doors(ax, doors: dict) -> list:
    """A square marker at every door (``doors``: place id -> node data); the legend's handles."""
    if not doors:
        return []
    xy = np.array([[d["x"], d["y"]] for d in doors.values()])
    (mark,) = ax.plot(
        xy[:, 0], xy[:, 1], "s", ms=5, color="#b5651d", zorder=3, ls="none", label="door, with its office number"
    )
    return [mark]


def _draw_goal_office(ax, floor: Map, goal_doors: Sequence[str]):
    """The goal office's box behind each of its doors (:func:`office_outline`); the last box drawn, or None."""
    from matplotlib.patches import Polygon as PolygonPatch

    goal_handle = None
    for n in goal_doors:
        goal_handle = ax.add_patch(
            PolygonPatch(
                office_outline(floor, n),
                closed=True,
                facecolor="#d62728",
                alpha=0.45,
                edgecolor="#8b0000",
                lw=1.5,
                zorder=2,
            )
        )
    return goal_handle


def _draw_start(ax, floor: Map, start: Pose):
    """The start: a dot with an arrow along its heading; the legend's handle."""
    x, y = floor.position(start.place)
    dx, dy = math.cos(math.radians(start.heading)), math.sin(math.radians(start.heading))
    ax.annotate(
        "",
        xy=(x + 2.5 * dx, y + 2.5 * dy),
        xytext=(x, y),
        arrowprops=dict(arrowstyle="-|>", color="black", lw=2),
        zorder=7,
    )
    (dot,) = ax.plot(
        x, y, "o", color="black", ms=6, zorder=7, label=f"start: {start.place}, facing {compass(start.heading)}"
    )
    return dot


def _draw_moves(ax, floor: Map, moves: Sequence[Move]) -> tuple[list, list]:
    """Each step's path in its own colour, ending in a dot; the legend's handles and the steps' end points."""
    import matplotlib.pyplot as plt

    colours = plt.get_cmap("tab10")
    handles, ends = [], []
    for k, move in enumerate(moves):
        pts = [floor.position(p) for p in move.path]
        c = colours(k % 10)
        (line,) = ax.plot(
            [p[0] for p in pts],
            [p[1] for p in pts],
            color=c,
            lw=3,
            zorder=5,
            label=f"step {k + 1}: {move.label}, {describe_label(move.label)}",
        )
        ax.plot(pts[-1][0], pts[-1][1], "o", color=c, ms=6, zorder=6)
        ends.append(pts[-1])
        handles.append(line)
    return handles, ends


def _frame(fig, ax, xs: Sequence[float], ys: Sequence[float], title: str, caption: str | None) -> None:
    """Axes in metres round the places, equal aspect, the title and the caption wrapped under the map."""
    ax.set_aspect("equal")
    ax.set_xlim(min(xs) - 2.5, max(xs) + 2.5)
    ax.set_ylim(min(ys) - 2.5, max(ys) + 2.5)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=10)
    if caption:
        columns = int(fig.get_figwidth() * 14)  # about 14 characters of 8-point text per inch
        ax.text(
            0,
            -0.1,
            textwrap.fill(" ".join(caption.split()), columns),
            transform=ax.transAxes,
            fontsize=8,
            va="top",
            ha="left",
        )


def _label_places(fig, ax, floor: Map, doors: dict, goal_doors: Sequence[str], taken: list, place_ids: bool) -> None:
    """The goal office's number inside its box, the other doors' office numbers where they have room
    (:func:`place_labels`, avoiding ``taken``) and, with ``place_ids``, the ids of the hallway places."""
    renderer = fig.canvas.get_renderer()
    for n in goal_doors:  # the goal office's number inside its box
        cx, cy = office_outline(floor, n)[:4].mean(axis=0)
        t = ax.text(
            cx,
            cy,
            doors[n]["office"],
            fontsize=7.5,
            fontweight="bold",
            color="#5c0000",
            ha="center",
            va="center",
            zorder=9,
            path_effects=halo(),
        )
        taken.append(t.get_window_extent(renderer))
    place_labels(
        ax, [(d["x"], d["y"], d["office"]) for n, d in doors.items() if n not in goal_doors], taken=taken, fontsize=7
    )
    if place_ids:
        ids = [(d["x"], d["y"], n) for n, d in floor.graph.nodes(data=True) if d["kind"] not in ("junction", "door")]
        if ids:
            ax.plot([p[0] for p in ids], [p[1] for p in ids], "o", ms=3, color="#1f3b99", zorder=3, ls="none")
            place_labels(ax, ids, taken=taken, fontsize=7, color="#1f3b99")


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
