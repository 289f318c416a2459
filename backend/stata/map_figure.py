"""A picture of a Stata-style floor's map (:class:`~routekit.backend.stata.floor_map.StataMap`): the occupancy grid,
the roadmap, the objects with their names, the regions and, when given, the place graph
(:func:`routekit.backend.stata.places.place_graph`), with a legend of every kind of thing drawn.
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from .floor_map import StataMap

__all__ = ["draw_stata_map", "SAVE_DPI", "stata_map_figure"]


_PLACE_STYLE = {  # place kind: marker, colour, marker size (points); drawn in this order, the last on top
    "region": ("*", "#ffd21f", 12.0),
    "open": ("o", "#17becf", 7.0),
    "intersection": ("^", "#e6007e", 7.5),
    "end": ("X", "#6a3d9a", 6.5),
    "door": ("s", "#a6611a", 4.5),
}


_PLACE_LEGEND = {"region": "region anchor", "open": "open area"}


_SEGMENT_COLOUR = "#ff9f1c"


_LABEL_SIZE = 6.0


_LABEL_GAP = 1.2  # metres: an object's label this close to a drawn label of the same name is left out


def _outline(shape) -> tuple:
    """x and y of a polygon's exterior (the convex hull's for what make_valid split into several parts)."""
    ring = shape.exterior if shape.geom_type == "Polygon" else shape.convex_hull.exterior
    return ring.xy


def _place_kinds(place) -> list[str]:
    """Every kind a place has (an intersection may also anchor a region), not only the one :attr:`Place.kind` shows."""
    flags = {
        "intersection": place.intersection,
        "door": bool(place.doors),
        "end": place.end,
        "region": bool(place.regions),
        "open": place.open_area,
    }
    return [k for k, on in flags.items() if on]


def _halo(width: float = 1.6) -> list:
    """A white outline that keeps a label legible over lines and markers."""
    from matplotlib import patheffects

    return [patheffects.withStroke(linewidth=width, foreground="white")]


def _draw_regions(ax, floor: StataMap) -> list:
    """Region outlines and names; the names' text artists."""
    names = []
    for name, region in floor.regions.items():
        xs, ys = _outline(region.shape)
        ax.fill(xs, ys, color="#2ca02c", alpha=0.18, zorder=1)
        ax.plot(xs, ys, color="#2ca02c", lw=0.8, zorder=1)
        cx, cy = region.centroid
        names.append(
            ax.annotate(
                name,
                (cx, cy),
                fontsize=6.5,
                color="#145a14",
                ha="center",
                va="bottom",
                xytext=(0, 4),
                textcoords="offset points",
                fontweight="bold",
                zorder=9,
                path_effects=_halo(2.0),
            )
        )  # above the region's anchor, near its centroid
    return names


def _draw_roadmap(ax, g: nx.Graph) -> None:
    from matplotlib.collections import LineCollection

    ax.add_collection(
        LineCollection(
            [[(g.nodes[u]["x"], g.nodes[u]["y"]), (g.nodes[v]["x"], g.nodes[v]["y"])] for u, v in g.edges],
            colors="#1f4fbf",
            linewidths=0.6,
            zorder=3,
        )
    )
    xy = np.array([[d["x"], d["y"]] for _, d in g.nodes(data=True)]).reshape(-1, 2)
    ax.plot(xy[:, 0], xy[:, 1], ".", color="#1f4fbf", ms=2, zorder=3)


_LABEL_OFFSETS = (
    ((2, 2), "left", "bottom"),
    ((2, -2), "left", "top"),
    ((-2, 2), "right", "bottom"),
    ((-2, -2), "right", "top"),
)


def _label_objects(ax, floor: StataMap, skip, taken: list) -> None:
    """Name the objects but those ``skip`` holds (doors, drawn as places): at most one label per name within
    :data:`_LABEL_GAP` metres, each beside its object where it overlaps no label drawn before (``taken``: the
    window extents of those, extended here), else left out. Call once the figure's layout is final."""
    renderer = ax.figure.canvas.get_renderer()
    drawn: dict[str, list[tuple[float, float]]] = {}
    for t in floor.objects:
        if skip(t.name):
            continue
        cx, cy = t.centroid
        near = drawn.setdefault(t.name, [])
        if any(np.hypot(cx - x, cy - y) < _LABEL_GAP for x, y in near):
            continue
        for offset, ha, va in _LABEL_OFFSETS:
            text = ax.annotate(
                t.name,
                (cx, cy),
                fontsize=_LABEL_SIZE,
                color="#8b1a1a",
                ha=ha,
                va=va,
                zorder=8.5,
                xytext=offset,
                textcoords="offset points",
                path_effects=_halo(),
            )
            box = text.get_window_extent(renderer)
            if not any(box.overlaps(other) for other in taken):
                taken.append(box)
                near.append((cx, cy))
                break
            text.remove()


def _draw_objects(ax, floor: StataMap) -> None:
    from matplotlib.collections import LineCollection

    points = np.array([[t.shape.x, t.shape.y] for t in floor.objects if t.kind == "point"]).reshape(-1, 2)
    ax.plot(points[:, 0], points[:, 1], "o", color="#d62728", ms=2.5, zorder=4)
    outlines = [np.column_stack(_outline(t.shape)) for t in floor.objects if t.kind == "polygon"]
    ax.add_collection(LineCollection(outlines, colors="#d62728", linewidths=0.6, zorder=4))


def _draw_places(ax, floor: StataMap, places) -> list:
    """Corridor segments under the roadmap and a marker per place kind over it; the legend's handles."""
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    g = floor.roadmap.graph
    runs = [[(g.nodes[n]["x"], g.nodes[n]["y"]) for n in d["nodes"]] for *_, d in places.segments.edges(data=True)]
    ax.add_collection(
        LineCollection(runs, colors=_SEGMENT_COLOUR, linewidths=2.8, alpha=0.65, zorder=2, capstyle="round")
    )
    handles = [
        Line2D(
            [],
            [],
            color=_SEGMENT_COLOUR,
            lw=2.8,
            alpha=0.65,
            label=f"corridor segments ({places.segments.number_of_edges()})",
        )
    ]
    kinds = {n: _place_kinds(p) for n, p in places.places.items()}
    for z, (kind, (marker, colour, size)) in enumerate(_PLACE_STYLE.items()):
        xy = np.array([[places.places[n].x, places.places[n].y] for n, ks in kinds.items() if kind in ks])
        style = {"marker": marker, "color": colour, "ms": size, "mec": "black", "mew": 0.4, "ls": "none"}
        if len(xy):
            ax.plot(xy[:, 0], xy[:, 1], zorder=7 + 0.1 * z, **style)
        handles.append(Line2D([], [], label=f"{_PLACE_LEGEND.get(kind, kind)} ({len(xy)})", **style))
    return handles


def _legend(ax, floor: StataMap, extra: list) -> None:
    """Roadmap, places (``extra``), objects and regions, outside the axes on the right."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    g = floor.roadmap.graph
    handles = [
        Line2D([], [], color="#1f4fbf", lw=0.8, marker=".", ms=4, label=f"roadmap ({g.number_of_nodes()} nodes)"),
        *extra,
        Line2D(
            [], [], color="#d62728", lw=0.8, marker="o", ms=3, label=f"objects ({len(floor.objects)}), names in red"
        ),
        Patch(
            facecolor="#2ca02c",
            alpha=0.35,
            edgecolor="#2ca02c",
            label=f"regions ({len(floor.regions)}), names in green",
        ),
    ]
    ax.legend(
        handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=7, frameon=True
    )


def draw_stata_map(floor: StataMap, output, *, title: str | None = None, labels: bool = True, places=None) -> None:
    """Draw a floor (:func:`stata_map_figure`: occupancy grid, roadmap, objects with names, regions, a legend) and
    save it at 200 dpi, as PNG or by the suffix of ``output`` (``.png``, ``.svg``, ``.pdf``)."""
    import matplotlib.pyplot as plt

    from routekit.segment.plumbing.atomic_write import atomic_output

    fig = stata_map_figure(floor, title=title, labels=labels, places=places)
    try:
        suffix = str(output).rsplit(".", 1)[-1].lower() if "." in str(output) else "png"
        with atomic_output(output, "wb", encoding=None) as fh:
            fig.savefig(fh, format=suffix, dpi=SAVE_DPI, bbox_inches="tight", pad_inches=0.1)
    finally:
        plt.close(fig)


SAVE_DPI = 200
"""Resolution :func:`draw_stata_map` saves at: an object's 6-point label is about 17 pixels tall."""


def stata_map_figure(floor: StataMap, *, title: str | None = None, labels: bool = True, places=None):
    """The figure :func:`draw_stata_map` saves (the caller closes it): axes in metres, a legend of every kind of
    thing drawn with its count.

    Parameters
    ----------
    floor : StataMap
    title : str, optional
        Default: the floor's name and figures.
    labels : bool, default True
        Name the objects (not doors when ``places`` is given: they are drawn as places), one label per name
        within 1.2 m, each beside its object where it overlaps no other label and no place marker (else left out).
    places : PlaceGraph, optional
        :func:`routekit.backend.stata.places.place_graph` of the floor, drawn over the roadmap: its corridor
        segments as thick lines and each place kind with its own marker, counted in the legend.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..draw import point_boxes
    from .places import is_door_name

    grid = floor.grid
    res = grid.resolution
    cells = grid.cells
    shade = np.where(cells < 0, 0.55, np.where(floor.free, 1.0, np.where(floor.blocked & (cells >= 0.5), 0.0, 0.8)))
    width, height = grid.size_x * res, grid.size_y * res
    scale = 14 / max(width, height)
    fig, ax = plt.subplots(figsize=(max(5, width * scale + 1) + 2.2, max(5, height * scale + 0.5)))
    ax.imshow(
        shade.T,
        origin="lower",
        cmap="gray",
        vmin=0,
        vmax=1,
        extent=(0, width, 0, height),
        interpolation="nearest",
        zorder=0,
    )
    region_names = _draw_regions(ax, floor)
    g = floor.roadmap.graph
    _draw_roadmap(ax, g)
    _draw_objects(ax, floor)
    handles = [] if places is None else _draw_places(ax, floor, places)
    _legend(ax, floor, handles)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        title
        or f"{floor.roadmap.name}: roadmap of {g.number_of_nodes()} nodes, {g.number_of_edges()} "
        f"edges; {len(floor.objects)} objects, {len(floor.regions)} regions"
        + ("" if places is None else f"; {len(places.places)} places"),
        fontsize=9,
    )
    fig.tight_layout()
    if labels:
        ax.apply_aspect()
        renderer = fig.canvas.get_renderer()
        taken = [t.get_window_extent(renderer) for t in region_names]
        if places is not None:  # keep the names off the place markers
            taken += point_boxes(ax, [(p.x, p.y) for p in places.places.values()], 6)
        _label_objects(ax, floor, is_door_name if places is not None else lambda name: False, taken)
    return fig
