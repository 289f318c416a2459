"""A direction decoded over the known map of a Stata floor, drawn (``policy decode -o``).

The picture is the global decoder's answer (:class:`routekit.follow.stata.viterbi.Decoded`), not a rollout: the
whole map is known, so there is no known map M and no perception. It shows the occupancy grid, the roadmap, the
start and goal regions as their polygons, each SDC's segment in its own colour (:func:`routekit.follow.draw
.sdc_colours`, as in Fig. 6) and its end numbered, the objects each SDC's landmark grounds on, named, and the start
with its heading. Labels are placed where they overlap nothing drawn (:func:`routekit.backend.draw.place_labels`).
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from routekit.backend.draw import compass, place_labels, point_boxes
from routekit.segment.plumbing.atomic_write import atomic_output

from .draw import sdc_colours, sdc_text

__all__ = ["draw_decoded"]


def draw_decoded(
    env,
    decoded,
    sdcs,
    goal: str | None,
    output,
    *,
    title: str | None = None,
    caption: str | None = None,
    grounded: Sequence[Sequence[int]] | None = None,
    start_region: str | None = None,
) -> Path:
    """Draw a direction decoded over the known map (:class:`routekit.follow.stata.viterbi.Decoded`) on a Stata
    floor: the occupancy grid in metres, the start region (``start_region``) and the goal region (``goal``; None
    for a typed sentence, which has none) as their polygons, each SDC's segment in its own colour, every SDC's end
    marked and numbered (SDCs that stay are listed with "(stays)"; ends at one place share a label, "2, 3"), the
    objects each SDC's landmark grounds on (``grounded``: per SDC, indices into ``env.floor.objects``, as
    :meth:`~routekit.follow.stata.decoder.GlobalDecoder.grounded_objects` gives them) as squares in the SDC's colour
    with their names, and the start with its heading. With a goal the title says whether the end is within the
    success radius of the goal region, and how far it is. Labels are placed where they overlap nothing drawn
    (:func:`routekit.backend.draw.place_labels`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    output = Path(output)
    fig, ax = plt.subplots(figsize=(10, 8))
    env.draw_background(ax)
    xy = {n: env.position(n) for n in env.graph.nodes}
    handles = _draw_roadmap(ax, env, xy)
    extent = [np.array(xy[decoded.start])]
    if start_region is not None:
        ring, handle = _draw_region(ax, env, start_region, "#66c2a5", "#1a7a4c", f"start region {start_region}")
        extent += list(ring)
        handles.append(handle)
    if goal is not None:
        handles.append(_draw_region(ax, env, goal, "#ff4d4d", "#b00000", f"goal region {goal}")[1])
        extent.append(np.array(env.floor.regions[goal].shape.centroid.coords[0]))
    colours = sdc_colours(range(len(sdcs)))
    ends, entries, points = _draw_segments(ax, decoded, sdcs, xy, colours)
    handles += entries
    extent += points
    marked, entries, points = _draw_ends_and_objects(ax, env, ends, grounded, xy, colours)
    handles += entries
    extent += points
    start, end, tip, entries = _draw_start_and_end(ax, decoded, xy)
    handles += entries
    extent = np.array(extent)
    lo, hi = extent.min(0) - 8, extent.max(0) + 8
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    lines = ([title] if title else []) + ([_verdict(env, goal, decoded.end)] if goal is not None else [])
    if lines:
        ax.set_title("\n".join(lines), fontsize=10)
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    fig.tight_layout()
    ax.apply_aspect()
    if caption:  # under the axes' label, wherever the equal aspect left the axes
        ax.annotate(
            textwrap.fill(" ".join(caption.split()), 130),
            (0, 0),
            xycoords="axes fraction",
            xytext=(0, -36),
            textcoords="offset points",
            ha="left",
            va="top",
            fontsize=7,
        )
    _label_decoded(ax, env, [start, end], tip, ends, marked, xy, colours)
    fmt = output.suffix.lstrip(".") or "png"
    with atomic_output(output, "wb", encoding=None) as fh:
        fig.savefig(fh, format=fmt, dpi=120, bbox_inches="tight", pad_inches=0.1)
    plt.close(fig)
    return output


def _draw_roadmap(ax, env, xy: dict) -> list:
    """The roadmap's edges, faintly; returns the legend's first entries."""
    from matplotlib.lines import Line2D

    for u, v in env.graph.edges:
        ax.plot(*np.array([xy[u], xy[v]]).T, color="#c8c8ff", lw=0.8, zorder=1)
    return [Line2D([], [], color="#c8c8ff", lw=0.8, label="roadmap")]


def _draw_region(ax, env, name: str, face: str, edge: str, label: str) -> tuple:
    """Draw a region's polygon (the convex hull of one that is not a polygon); returns its ring (metres) and its
    legend entry."""
    from matplotlib.patches import Patch
    from matplotlib.patches import Polygon as PolygonPatch

    shape = env.floor.regions[name].shape
    ring = np.column_stack((shape.exterior if shape.geom_type == "Polygon" else shape.convex_hull.exterior).xy)
    ax.add_patch(PolygonPatch(ring, closed=True, facecolor=face, alpha=0.35, edgecolor=edge, lw=1.5, zorder=2))
    return ring, Patch(facecolor=face, alpha=0.5, edgecolor=edge, lw=1.5, label=label)


def _draw_segments(ax, decoded, sdcs, xy: dict, colours: dict) -> tuple[dict[str, list[int]], list, list]:
    """Each SDC's segment in its colour. Returns ``{end place: the SDCs ending there}``, each SDC's legend entry
    as words (``(stays)`` when it does not move) and the segments' points."""
    from matplotlib.lines import Line2D

    ends: dict[str, list[int]] = {}
    handles, extent = [], []
    for k, (seg, sdc) in enumerate(zip(decoded.segments, sdcs)):
        c = colours[k]
        text = textwrap.fill(textwrap.shorten(sdc_text(sdc), 80, placeholder=" ..."), 48, subsequent_indent="    ")
        end = seg[-1] if seg else decoded.start
        ends.setdefault(end, []).append(k)
        if len(seg) < 2:
            handles.append(Line2D([], [], color=c, lw=0, marker="o", mec="black", label=f"SDC {k + 1}: {text} (stays)"))
            continue
        pts = np.array([xy[p] for p in seg])
        extent += list(pts)
        ax.plot(*pts.T, color=c, lw=3.2, zorder=4, alpha=0.95, solid_capstyle="round")
        handles.append(Line2D([], [], color=c, lw=3.2, label=f"SDC {k + 1}: {text}"))
    return ends, handles, extent


def _draw_ends_and_objects(ax, env, ends: dict, grounded, xy: dict, colours: dict) -> tuple[dict, list, list]:
    """The SDCs' ends (in the last ending SDC's colour) and the grounded objects, each in the colour of the first
    SDC grounding on it. Returns ``{object index: SDC}``, the legend entries and the objects' centroids."""
    from matplotlib.lines import Line2D

    handles, extent = [], []
    for place, ks in ends.items():
        ax.scatter(*xy[place], s=46, color=colours[ks[-1]], edgecolor="black", lw=0.8, zorder=6)
    marked = {}
    for k, objs in enumerate(grounded or ()):
        for o in objs:
            marked.setdefault(int(o), k)
    for o, k in marked.items():
        x, y = env.floor.objects[o].centroid
        ax.scatter([x], [y], marker="s", s=44, color=colours[k], edgecolor="black", lw=0.7, zorder=6)
        extent.append(np.array([x, y]))
    if marked:
        handles.append(
            Line2D(
                [],
                [],
                marker="s",
                ms=6,
                color="#888888",
                mec="black",
                ls="none",
                label="object a landmark grounds on (named, in its SDC's colour)",
            )
        )
    if ends:
        handles.append(
            Line2D([], [], marker="o", ms=6, color="#888888", mec="black", ls="none", label="end of SDC k (numbered)")
        )
    return marked, handles, extent


def _draw_start_and_end(ax, decoded, xy: dict) -> tuple:
    """The start with its heading arrow and the end; returns the start, the end, the arrow's tip (kept free of
    labels) and their legend entries."""
    from matplotlib.lines import Line2D

    s = xy[decoded.start]
    ax.scatter(*s, marker="o", s=110, color="#1a9641", edgecolor="black", zorder=7)
    h = np.radians(decoded.start_heading)
    tip = (s[0] + 2.5 * np.cos(h), s[1] + 2.5 * np.sin(h))
    ax.annotate("", xy=tip, xytext=tuple(s), arrowprops={"arrowstyle": "->", "color": "#1a9641", "lw": 2}, zorder=7)
    handles = [
        Line2D(
            [],
            [],
            marker="o",
            ms=9,
            color="#1a9641",
            mec="black",
            ls="none",
            label=f"start, facing {compass(decoded.start_heading)} (arrow)",
        )
    ]
    e = xy[decoded.end]
    ax.scatter(*e, marker="X", s=120, color="black", zorder=8)
    handles.append(Line2D([], [], marker="X", ms=9, color="black", ls="none", label="end"))
    return s, e, tip, handles


def _verdict(env, goal: str, end: str) -> str:
    """The title's line on the goal: reached or missed, and the end's distance from the goal region."""
    err = env.region_distance(goal, end)
    return (
        f"reached: end {err:.1f} m from the goal region"
        if err <= env.success_radius
        else f"missed: end {err:.1f} m from the goal region (success within {env.success_radius:g} m)"
    )


def _label_decoded(ax, env, start_end: list, tip, ends: dict, marked: dict, xy: dict, colours: dict) -> None:
    """The labels, last, where they overlap nothing drawn: the SDC end numbers first (``2, 3`` where ends share a
    place, in black), then the grounded objects' names."""
    taken = point_boxes(ax, start_end, 11) + point_boxes(ax, [tip], 7) + point_boxes(ax, [xy[p] for p in ends], 7)
    taken += point_boxes(ax, [env.floor.objects[o].centroid for o in marked], 7)
    for place, ks in ends.items():
        place_labels(
            ax,
            [(*xy[place], ", ".join(str(k + 1) for k in ks))],
            taken=taken,
            fontsize=10,
            fontweight="bold",
            color=colours[ks[0]] if len(ks) == 1 else "black",
            keep_all=True,
        )
    for o, k in marked.items():
        x, y = env.floor.objects[o].centroid
        place_labels(ax, [(x, y, env.floor.objects[o].name)], taken=taken, fontsize=8, color=colours[k])
