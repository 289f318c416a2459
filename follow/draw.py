"""Fig. 6 of the imitation-learning paper: one direction followed by the policy through a partially known map.

The picture shows the environment's background when it has one (a Stata floor's occupancy grid), the rest of the
floor faintly, the part the robot knew at the end (places and edges of M) as a pale sand-coloured band, the
landmarks it had seen, and the route: each SDC's moves in its own colour, numbered in order; a move that returns
over places already travelled (a backtrack) is dashed and drawn a little aside, so that it does not hide the way
out. With ``panels`` the same is drawn as a strip over the decisions, as the paper's Fig. 6 is. The
landmarks an action of the rollout was about are drawn in that SDC's colour and named (labels placed so that they
do not overlap, :func:`routekit.backend.draw.place_labels`). The goal is drawn as its region: a Stata floor's
region polygon, the goal office's box behind its door (:func:`routekit.backend.draw.office_outline`; office maps
have no room outlines), the goal cell of a SAIL grid. The legend lists only what is drawn, in words.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from routekit.backend.draw import compass, office_outline, place_labels, point_boxes
from routekit.segment.plumbing.atomic_write import atomic_output

__all__ = ["draw_rollout", "rollout_figure", "panel_cuts", "draw_decoded", "goal_region", "sdc_text"]

KNOWN = "#e3d49c"  # the known map M: a pale sand band under the route
UNSEEN = "#d4d4d4"  # the rest of the floor
LANDMARK = "#b5651d"  # landmarks seen but not used


def _unit(env) -> str:
    return "steps" if type(env).__name__ == "SailEnvironment" else "m"


def goal_region(env, episode):
    """``(polygon, label)`` the goal is drawn as, or None: a Stata floor's goal region polygon, an office floor's
    goal office as the box behind its door (one per door), a SAIL goal place as its grid cell. ``polygon`` is a
    list of closed ``k x 2`` arrays in the environment's unit."""
    goal = episode.goal
    floor = getattr(env, "floor", None)
    regions = getattr(floor, "regions", None)
    if regions is not None and isinstance(goal, str) and goal in regions:
        shape = regions[goal].shape
        ring = shape.exterior if shape.geom_type == "Polygon" else shape.convex_hull.exterior
        return [np.column_stack(ring.xy)], f"goal region {goal}"
    if floor is not None and hasattr(floor, "doors") and isinstance(goal, str):
        doors = [n for n, office in floor.doors().items() if office == goal]
        if doors:
            return [office_outline(floor, n) for n in doors], f"goal: office {goal}"
    if type(env).__name__ == "SailEnvironment":
        x, y = env.position(goal.place)
        h = 0.45
        cell = np.array([[x - h, y - h], [x + h, y - h], [x + h, y + h], [x - h, y + h], [x - h, y - h]])
        facing = "" if goal.heading is None else f", facing {compass(goal.heading)}"
        return [cell], f"goal: place {goal.place}{facing}"
    return None


def _verdict(env, episode, end) -> str:
    """``reached ...`` / ``missed ...`` with the end's distance from the goal, as the title's second line."""
    err = env.error(episode, end)
    word = "reached" if env.success(episode, end) else "missed"
    unit = _unit(env)
    if getattr(getattr(env, "floor", None), "regions", None) is not None and hasattr(env, "success_radius"):
        return (
            f"{word} goal region {episode.goal}: end {err:.1f} {unit} from it "
            f"(success within {env.success_radius:g} {unit})"
        )
    if type(env).__name__ == "OfficeEnvironment":
        return f"{word} goal office {episode.goal}: end {err:.1f} {unit} from its door"
    return f"{word} the goal: end {err:.1f} {unit} from it"


def draw_rollout(env, trace, output, *, title: str | None = None, caption: str | None = None, panels: int = 0) -> Path:
    """Draw a :class:`routekit.follow.rollout.Trace` on its environment (:func:`rollout_figure`) and save the
    picture (format by suffix); returns the output path."""
    import matplotlib.pyplot as plt

    output = Path(output)
    fig = rollout_figure(env, trace, title=title, caption=caption, panels=panels)
    try:
        fmt = output.suffix.lstrip(".") or "png"
        with atomic_output(output, "wb", encoding=None) as fh:
            fig.savefig(fh, format=fmt, dpi=120, bbox_inches="tight", pad_inches=0.1)
    finally:
        plt.close(fig)
    return output


def rollout_figure(env, trace, *, title: str | None = None, caption: str | None = None, panels: int = 0):
    """The matplotlib figure of a :class:`routekit.follow.rollout.Trace` on its environment (the caller closes it).

    Axes in the environment's unit (metres; grid steps on SAIL); the known map M as a pale sand-coloured band;
    each SDC's moves in the SDC's colour and numbered (dashed and set aside where they return over travelled
    places), with a legend entry, as words ("SDC 3: take the first hallway on the left"), for each SDC drawn; seen
    landmarks as squares, in an SDC's colour and named when an action of that SDC was about them; the goal as its
    region (:func:`goal_region`), under the end marker but larger than it; labels that do not overlap; the title
    says whether the goal was reached and how far the end is from it. See the module docstring.

    ``panels`` > 0 draws a strip of up to that many panels over the decisions instead, as the paper's Fig. 6
    does: each panel the rollout up to the end of one SDC (:func:`panel_cuts`), with the map M as it was known
    then, the last panel the whole rollout; one legend, beside the last panel."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lo, hi, colours = _frame(env, trace)
    w, h = hi - lo
    moved = {s.sdc for s in trace.steps if len(s.action.move) > 1}
    heading = (title or trace.episode.id) + (
        f"\n{_verdict(env, trace.episode, trace.end)}; {len(moved)} of {len(trace.episode.sdcs)} SDCs move"
    )
    if panels > 0:
        cuts = panel_cuts(trace, panels)
        pw = 4.2 if len(cuts) > 1 else 7.5
        ph = float(np.clip(pw * h / max(w, 1e-9), 2.5, 6.5))
        fig, axes = plt.subplots(
            1, len(cuts), figsize=(pw * len(cuts) + 4.2, ph + (1.9 if caption else 1.2)), squeeze=False
        )
        for j, (ax, cut) in enumerate(zip(axes[0], cuts)):
            part = trace if cut == len(trace.steps) else _truncated(env, trace, cut)
            sdc = part.steps[-1].sdc + 1 if part.steps else 1
            ax.set_title(f"({chr(97 + j)}) decisions 1-{cut}, to the end of SDC {sdc}", fontsize=9)
            _draw_trace(
                fig,
                ax,
                env,
                part,
                lo,
                hi,
                colours,
                legend=j == len(cuts) - 1,
                known_label="known map M (places, edges) at that decision",
            )
        fig.suptitle(heading, fontsize=10)
        if caption:
            axes[0][0].annotate(
                textwrap.fill(" ".join(caption.split()), int(28 * len(cuts) + 40)),
                (0, 0),
                xycoords="axes fraction",
                xytext=(0, -36),
                textcoords="offset points",
                fontsize=8,
                va="top",
                ha="left",
            )
        return fig
    ax_w = 7.5
    ax_h = float(np.clip(ax_w * h / max(w, 1e-9), 3.0, 8.0))
    fig, ax = plt.subplots(figsize=(ax_w + 4.2, ax_h + (1.4 if caption else 0.8)))
    ax.set_title(heading, fontsize=10)
    if caption:  # the whole direction, wrapped under the map
        ax.annotate(
            textwrap.fill(" ".join(caption.split()), 140),
            (0, 0),
            xycoords="axes fraction",
            xytext=(0, -36),
            textcoords="offset points",
            fontsize=8,
            va="top",
            ha="left",
        )
    _draw_trace(fig, ax, env, trace, lo, hi, colours, legend=True)
    return fig


def panel_cuts(trace, panels: int) -> list[int]:
    """How many decisions each panel of a strip shows: the end of each SDC that moved (and of the last SDC), at
    most ``panels`` of them spread evenly, always the whole rollout last."""
    steps = trace.steps
    if not steps:
        return [0]
    moved = {s.sdc for s in steps if len(s.action.move) > 1}
    ends = [
        i + 1
        for i, s in enumerate(steps)
        if (i + 1 == len(steps) or steps[i + 1].sdc != s.sdc) and (s.sdc in moved or i + 1 == len(steps))
    ]
    if len(ends) > panels:
        ends = [ends[int(round(j))] for j in np.linspace(0, len(ends) - 1, panels)]
    return ends


def _truncated(env, trace, cut: int):
    """The rollout's first ``cut`` decisions as a trace, with the semantic map replayed from what was perceived
    at each pose up to then (the final map when the rollout had the full map)."""
    from dataclasses import replace

    steps = trace.steps[:cut]
    end = steps[-1].action.end if steps else trace.episode.start
    full = len(trace.semantic_map.places) >= len(env.graph)
    smap = env.new_map(trace.episode.start, full_map=full)
    for pose in [s.pose for s in steps] + [end]:
        smap.observe(env.perceive(pose))
    return replace(trace, end=end, steps=steps, semantic_map=smap)


def _frame(env, trace):
    """Axes limits that hold the whole rollout, its goal and (without a background) its known map; the colour of
    each SDC drawn."""
    xy = {n: env.position(n) for n in env.graph.nodes}
    region = goal_region(env, trace.episode)
    used = {s.action.landmark: s.sdc for s in reversed(trace.steps) if s.action.landmark >= 0}
    moved = {s.sdc for s in trace.steps if len(s.action.move) > 1}
    colours = _colours(sorted(moved | set(used.values())))
    background = hasattr(env, "draw_background")
    pts = [env.position(trace.episode.start.place), env.position(trace.end.place)]
    pts += [xy[p] for s in trace.steps for p in s.action.move]
    pts += [np.array([env.landmarks[i].x, env.landmarks[i].y]) for i in used]
    if region is not None:
        pts += [p for ring in region[0] for p in ring]
    if not background:
        pts += [xy[n] for n in trace.semantic_map.places]
    P = np.array(pts)
    span = P.max(0) - P.min(0)
    pad = 8.0 if background else max(1.5, 0.06 * float(span.max()))
    return P.min(0) - pad, P.max(0) + pad, colours


def _draw_trace(
    fig, ax, env, trace, lo, hi, colours, *, legend: bool, known_label: str = "known map M at the end (places, edges)"
) -> None:
    """Draw one rollout (or its first decisions) on ``ax``, labels last (see :func:`rollout_figure`)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from matplotlib.patches import Polygon as PolygonPatch
    from matplotlib.transforms import offset_copy

    smap = trace.semantic_map
    unit = _unit(env)
    xy = {n: env.position(n) for n in env.graph.nodes}
    start = env.position(trace.episode.start.place)
    end = env.position(trace.end.place)
    region = goal_region(env, trace.episode)
    travelled: set = {trace.episode.start.place}
    moves, moved, used = [], set(), {}
    for s in trace.steps:
        if s.action.landmark >= 0:
            used.setdefault(s.action.landmark, s.sdc)
        if len(s.action.move) < 2:
            continue
        back = all(p in travelled for p in s.action.move[1:])
        moves.append((s.sdc, np.array([xy[p] for p in s.action.move]), back))
        travelled.update(s.action.move)
        moved.add(s.sdc)
    background = hasattr(env, "draw_background")
    handles = []
    if background:  # e.g. a Stata floor's occupancy grid
        env.draw_background(ax)
    for u, v in env.graph.edges:
        ax.plot(*np.array([xy[u], xy[v]]).T, color=UNSEEN, lw=1, zorder=1)
    if env.graph.number_of_edges():
        handles.append(Line2D([], [], color=UNSEEN, lw=1, label="rest of the floor (not perceived)"))
    for e in smap.edges:
        u, v = tuple(e)
        ax.plot(*np.array([xy[u], xy[v]]).T, color=KNOWN, lw=7, solid_capstyle="round", zorder=2)
    known = np.array([xy[n] for n in smap.places]).reshape(-1, 2)
    if len(known):
        ax.scatter(*known.T, s=6, color="#8c7a3c", zorder=3)
        handles.append(Line2D([], [], color=KNOWN, lw=7, marker=".", mfc="#8c7a3c", mec="#8c7a3c", label=known_label))
    if region is not None:
        for ring in region[0]:
            ax.add_patch(
                PolygonPatch(ring, closed=True, facecolor="#e8474b", alpha=0.45, edgecolor="#8b0000", lw=1.6, zorder=4)
            )
        handles.append(Patch(facecolor="#e8474b", alpha=0.55, edgecolor="#8b0000", lw=1.6, label=region[1]))
    aside = offset_copy(ax.transData, fig=fig, x=2.5, y=-2.5, units="points")
    for sdc, m, back in moves:
        ax.plot(
            *m.T,
            color=colours[sdc],
            lw=2.6,
            ls=(0, (3, 2)) if back else "-",
            zorder=5,
            alpha=0.95,
            solid_capstyle="round",
            transform=aside if back else ax.transData,
        )
    seen = sorted(i for i in smap.objects if i not in used)
    if seen:
        L = np.array([[env.landmarks[i].x, env.landmarks[i].y] for i in seen])
        ax.scatter(*L.T, marker="s", s=16, color=LANDMARK, zorder=6)
        handles.append(Line2D([], [], marker="s", ms=4, color=LANDMARK, ls="none", label="landmark seen, not used"))
    for i, sdc in used.items():
        o = env.landmarks[i]
        ax.scatter([o.x], [o.y], marker="s", s=42, color=colours[sdc], edgecolor="black", lw=0.6, zorder=6)
    if used:
        handles.append(
            Line2D(
                [],
                [],
                marker="s",
                ms=6,
                color="#888888",
                mec="black",
                ls="none",
                label="landmark an action was about (named, in its SDC's colour)",
            )
        )
    arrow = 0.45 if unit == "steps" else 2.5  # heading arrows, in the environment's unit
    tips = []
    for (x, y), heading, colour in ((start, trace.episode.start.heading, "#444444"), (end, trace.end.heading, "black")):
        if heading is not None:
            h = np.radians(heading)
            tips += [(x + f * arrow * np.cos(h), y + f * arrow * np.sin(h)) for f in (0.5, 1.0)]
            ax.annotate(
                "",
                xy=(x + arrow * np.cos(h), y + arrow * np.sin(h)),
                xytext=(x, y),
                zorder=10,
                arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 1.8, "shrinkA": 0, "shrinkB": 0},
            )
    ax.scatter(*start, marker="o", s=150, color="white", edgecolor="black", lw=2, zorder=10)
    start_word = compass(trace.episode.start.heading)
    handles.append(
        Line2D(
            [],
            [],
            marker="o",
            ms=9,
            color="white",
            mec="black",
            mew=2,
            ls="none",
            label=f"start, facing {start_word} (arrow)",
        )
    )
    ax.scatter(*end, marker="X", s=70, color="black", edgecolor="white", lw=0.8, zorder=10.5)
    handles.append(
        Line2D(
            [],
            [],
            marker="X",
            ms=8,
            color="black",
            mec="white",
            ls="none",
            label=f"end, facing {compass(trace.end.heading)} (arrow)",
        )
    )
    if region is None:  # no region known: the goal places, above the end marker
        goals = env.goal_places(trace.episode)
        if goals:
            g = np.array([env.position(p) for p in goals])
            ax.scatter(*g.T, marker="*", s=160, facecolor="none", edgecolor="red", lw=1.5, zorder=11)
            handles.append(Line2D([], [], marker="*", ms=10, mfc="none", mec="red", ls="none", label="goal"))
    coloured = set(used.values())
    for k, sdc in enumerate(trace.episode.sdcs):
        if k in moved or k in coloured:  # every SDC whose colour is drawn, no other
            text = textwrap.shorten(sdc_text(sdc), 80, placeholder=" ...") + ("" if k in moved else " (no move)")
            text = textwrap.fill(text, 46, subsequent_indent="    ")
            handles.append(Line2D([], [], color=colours[k], lw=2.6, label=f"SDC {k + 1}: {text}"))
    if any(back for *_, back in moves):
        handles.append(
            Line2D(
                [],
                [],
                color="black",
                lw=2,
                ls=(0, (3, 2)),
                label="dashed, set aside: a move back over travelled places",
            )
        )
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    if legend:
        ax.legend(
            handles=handles, fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False, borderaxespad=0
        )
    ax.apply_aspect()
    # labels last, where they overlap nothing drawn before: step numbers first, then the used landmarks' names
    taken = point_boxes(ax, [start, end], 10) + point_boxes(ax, tips, 7)
    if region is not None and not background:  # a small region (an office, a cell): keep labels off it
        from matplotlib.transforms import Bbox

        taken += [Bbox(ax.transData.transform(np.array([r.min(0), r.max(0)]))) for r in region[0]]
    for i in used:
        taken += point_boxes(ax, [(env.landmarks[i].x, env.landmarks[i].y)], 7)
    for no, (sdc, m, _back) in enumerate(moves, start=1):
        place_labels(
            ax, [(*m[-1], str(no))], taken=taken, fontsize=9, fontweight="bold", color=colours[sdc], keep_all=True
        )
    for i, sdc in used.items():
        o = env.landmarks[i]
        place_labels(ax, [(o.x, o.y, o.name)], taken=taken, fontsize=8, color=colours[sdc])


def _colours(sdcs) -> dict:
    """A colour for each SDC drawn, distinct for up to 15 of them: tab10 without its red (the goal's) and grey (the
    floor's), then seven darker or brighter ones unlike those."""
    import matplotlib.pyplot as plt

    tab = plt.get_cmap("tab10")
    palette = [tab(i) for i in (0, 1, 2, 4, 5, 6, 8, 9)] + [
        "#1b2a80",
        "#e6ab02",
        "#00876c",
        "#e7298a",
        "#a6d854",
        "#6a3d9a",
        "#b15928",
    ]
    return {k: palette[r % len(palette)] for r, k in enumerate(sdcs)}


_SIDE = ("left", "right", "straight ahead")


def sdc_text(sdc) -> str:
    """An SDC as words, in reading order: ``take the first hallway on the left``.

    The verb first, then the spatial relation and the landmark (in the direction's order when both are written);
    a side the action label implied (``on left``, ``into right``) is said after the landmark ("on the left").

    Examples
    --------
    >>> from routekit.segment.sdc import Sdc, Span
    >>> sdc_text(Sdc(verb=Span(0, 1, "take"), spatial_relation=Span(None, None, "on left"),
    ...              landmark=Span(1, 4, "first hallway")))
    'take first hallway on the left'
    >>> sdc_text(Sdc(verb=Span(5, 6, "go"), spatial_relation=Span(None, None, "in left"),
    ...              landmark=Span(0, 3, "the first door")))
    'go in the first door on the left'
    >>> sdc_text(Sdc(verb=Span(0, 1, "turn"), spatial_relation=Span(1, 3, "right to"),
    ...              landmark=Span(3, 5, "the whiteboard")))
    'turn right to the whiteboard'
    """
    verb, rel, mark = sdc.verb, sdc.spatial_relation, sdc.landmark
    side = ""
    rel_text = rel.text if rel is not None else ""
    if rel is not None and rel.start is None:  # implied: split the label's side off
        for word in _SIDE:
            if rel_text == word or rel_text.endswith(" " + word):
                side, rel_text = word, rel_text[: -len(word)].strip()
                break
        if rel_text == "on":
            rel_text = ""
    mark_text = mark.text if mark is not None else ""
    parts = [verb.text if verb is not None else "", rel_text, mark_text]
    if (
        rel is not None
        and mark is not None
        and rel.start is not None
        and mark.start is not None
        and mark.start < rel.start
    ):  # written landmark first ("the door you pass through")
        parts = [parts[0], mark_text, rel_text]
    if side:
        parts.append("straight ahead" if side == "straight ahead" else f"on the {side}")
    return " ".join(" ".join(p for p in parts if p).split()) or "(empty)"


_sdc_text = sdc_text  # the name draw_decoded and older callers use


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
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from matplotlib.patches import Polygon as PolygonPatch

    output = Path(output)
    fig, ax = plt.subplots(figsize=(10, 8))
    env.draw_background(ax)
    xy = {n: env.position(n) for n in env.graph.nodes}
    for u, v in env.graph.edges:
        ax.plot(*np.array([xy[u], xy[v]]).T, color="#c8c8ff", lw=0.8, zorder=1)
    handles = [Line2D([], [], color="#c8c8ff", lw=0.8, label="roadmap")]

    def region(name, face, edge, label):
        """Draw a region's polygon; returns its ring (metres)."""
        shape = env.floor.regions[name].shape
        ring = np.column_stack((shape.exterior if shape.geom_type == "Polygon" else shape.convex_hull.exterior).xy)
        ax.add_patch(PolygonPatch(ring, closed=True, facecolor=face, alpha=0.35, edgecolor=edge, lw=1.5, zorder=2))
        handles.append(Patch(facecolor=face, alpha=0.5, edgecolor=edge, lw=1.5, label=label))
        return ring

    extent = [np.array(xy[decoded.start])]
    if start_region is not None:
        extent += list(region(start_region, "#66c2a5", "#1a7a4c", f"start region {start_region}"))
    if goal is not None:
        region(goal, "#ff4d4d", "#b00000", f"goal region {goal}")
        extent.append(np.array(env.floor.regions[goal].shape.centroid.coords[0]))
    colours = _colours(range(len(sdcs)))
    ends: dict[str, list[int]] = {}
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
    s = xy[decoded.start]
    ax.scatter(*s, marker="o", s=110, color="#1a9641", edgecolor="black", zorder=7)
    h = np.radians(decoded.start_heading)
    tip = (s[0] + 2.5 * np.cos(h), s[1] + 2.5 * np.sin(h))
    ax.annotate("", xy=tip, xytext=tuple(s), arrowprops={"arrowstyle": "->", "color": "#1a9641", "lw": 2}, zorder=7)
    handles.append(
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
    )
    e = xy[decoded.end]
    ax.scatter(*e, marker="X", s=120, color="black", zorder=8)
    handles.append(Line2D([], [], marker="X", ms=9, color="black", ls="none", label="end"))
    extent = np.array(extent)
    lo, hi = extent.min(0) - 8, extent.max(0) + 8
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    lines = [title] if title else []
    if goal is not None:
        err = env.region_distance(goal, decoded.end)
        lines.append(
            f"reached: end {err:.1f} m from the goal region"
            if err <= env.success_radius
            else f"missed: end {err:.1f} m from the goal region (success within {env.success_radius:g} m)"
        )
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
    # labels last, where they overlap nothing drawn: the SDC end numbers first, then the grounded objects' names
    taken = point_boxes(ax, [s, e], 11) + point_boxes(ax, [tip], 7) + point_boxes(ax, [xy[p] for p in ends], 7)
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
    fmt = output.suffix.lstrip(".") or "png"
    with atomic_output(output, "wb", encoding=None) as fh:
        fig.savefig(fh, format=fmt, dpi=120, bbox_inches="tight", pad_inches=0.1)
    plt.close(fig)
    return output
