"""Fig. 6 of the imitation-learning paper: one direction followed by the policy through a partially known map.

The picture shows the environment's background when it has one (a Stata floor's occupancy grid), the full map
faintly, the part the robot knew at the end (places and edges of M) in grey, the
landmarks it had seen (labelled), and the route: each SDC's actions in its own colour, numbered in order;
a move that returns over places already travelled (a backtrack) is dashed. Start and goal are marked.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from routekit.segment.atomic_write import atomic_output

__all__ = ["draw_rollout", "draw_decoded"]


def draw_rollout(env, trace, output, *, title: str | None = None, caption: str | None = None) -> Path:
    """Draw a :class:`routekit.follow.rollout.Trace` on its environment; returns the output path.

    Axes in the environment's unit (metres; grid steps on SAIL); the known map M in blue-grey; each SDC's moves in
    the SDC's colour and numbered (dashed where they return over travelled places), with a legend entry, as
    words, for each SDC that moved; seen landmarks as squares, labelled only when an action of the rollout was
    about them; the goal as its region's polygon on a Stata floor (the goal places as stars elsewhere), drawn
    above the end marker; the title says whether the goal was reached and how far the end is from it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    output = Path(output)
    smap = trace.semantic_map
    fig, ax = plt.subplots(figsize=(10, 8))
    if hasattr(env, "draw_background"):  # e.g. a Stata floor's occupancy grid
        env.draw_background(ax)
    xy = {n: env.position(n) for n in env.graph.nodes}
    for u, v in env.graph.edges:
        ax.plot(*np.array([xy[u], xy[v]]).T, color="#dddddd", lw=1, zorder=1)
    for e in smap.edges:
        u, v = tuple(e)
        ax.plot(*np.array([xy[u], xy[v]]).T, color="#7b93b0", lw=2.5, zorder=2)
    ax.plot([], [], color="#7b93b0", lw=2.5, label="known map M")
    known = np.array([xy[n] for n in smap.places])
    ax.scatter(*known.T, s=8, color="#56708f", zorder=3)
    colours = plt.get_cmap("tab10")
    travelled: set = {trace.episode.start.place}
    step_no = 0
    moved: set = set()
    used = {s.action.landmark for s in trace.steps if s.action.landmark >= 0}
    pts_all = [env.position(trace.episode.start.place)]
    for s in trace.steps:
        move = s.action.move
        if len(move) < 2:
            continue
        step_no += 1
        back = all(p in travelled for p in move[1:])
        pts = np.array([xy[p] for p in move])
        pts_all += list(pts)
        c = colours(s.sdc % 10)
        ax.plot(*pts.T, color=c, lw=3, ls="--" if back else "-", zorder=4, alpha=0.9)
        ax.annotate(str(step_no), pts[-1], color=c, fontsize=9, fontweight="bold", zorder=6,
                    xytext=(4, 4), textcoords="offset points")
        travelled.update(move)
        moved.add(s.sdc)
    for i in sorted(smap.objects):
        o = env.landmarks[i]
        ax.scatter([o.x], [o.y], marker="s", s=18, color="#cc7700", zorder=5)
        if i in used:
            ax.annotate(o.name, (o.x, o.y), fontsize=7, color="#aa5500", xytext=(3, -9), textcoords="offset points")
    ax.scatter([], [], marker="s", s=18, color="#cc7700", label="landmark seen (named if used)")
    start = env.position(trace.episode.start.place)
    ax.scatter(*start, marker="o", s=90, color="#1a9641", edgecolor="black", zorder=7, label="start")
    end = env.position(trace.end.place)
    ax.scatter(*end, marker="X", s=90, color="black", zorder=7, label="end")
    regions = getattr(getattr(env, "floor", None), "regions", None)
    goal = trace.episode.goal
    if regions is not None and isinstance(goal, str) and goal in regions:
        from matplotlib.patches import Polygon as PolygonPatch

        shape = regions[goal].shape
        ring = shape.exterior if shape.geom_type == "Polygon" else shape.convex_hull.exterior
        ax.add_patch(PolygonPatch(np.column_stack(ring.xy), closed=True, facecolor="#ff4d4d", alpha=0.4,
                                  edgecolor="#b00000", lw=1.5, zorder=8, label=f"goal region {goal}"))
        pts_all.append(np.array(shape.centroid.coords[0]))
    else:
        goals = env.goal_places(trace.episode)
        if goals:
            g = np.array([env.position(p) for p in goals])
            ax.scatter(*g.T, marker="*", s=160, color="red", edgecolor="black", zorder=8, label="goal")
            pts_all += list(g)
    for k, sdc in enumerate(trace.episode.sdcs):
        if k in moved:
            ax.plot([], [], color=colours(k % 10), lw=3,
                    label=f"SDC {k + 1}: " + textwrap.shorten(_sdc_text(sdc), 60, placeholder=" ..."))
    if step_no:
        ax.plot([], [], color="#555555", ls="--", lw=2, label="dashed: a move back over travelled places")
    if getattr(env, "floor", None) is not None:   # a big floor: show the part the rollout is about
        P = np.array(pts_all)
        lo, hi = P.min(0) - 8, P.max(0) + 8
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_aspect("equal")
    unit = "steps" if type(env).__name__ == "SailEnvironment" else "m"
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    err = env.error(trace.episode, trace.end)
    verdict = (f"reached: end {err:.1f} {unit} from the goal" if env.success(trace.episode, trace.end)
               else f"missed: end {err:.1f} {unit} from the goal")
    moved_n = f"{len(moved)} of {len(trace.episode.sdcs)} SDCs move"
    ax.set_title((title or trace.episode.id) + f"\n{verdict}; {moved_n}", fontsize=10)
    if caption:  # the whole direction, wrapped under the map
        fig.text(0.01, 0.01, textwrap.fill(" ".join(caption.split()), 150), fontsize=7, va="bottom")
    fig.tight_layout(rect=(0, 0.08 if caption else 0, 1, 1))
    fmt = output.suffix.lstrip(".") or "png"
    with atomic_output(output, "wb", encoding=None) as fh:
        fig.savefig(fh, format=fmt, dpi=120, bbox_inches="tight", pad_inches=0.1)
    plt.close(fig)
    return output


def _sdc_text(sdc) -> str:
    """An SDC as words: ``turn left at the doors`` (its fields in reading order)."""
    parts = [s.text for s in (sdc.verb, sdc.spatial_relation, sdc.landmark) if s is not None and s.text]
    return " ".join(" ".join(parts).split()) or "(empty)"


def draw_decoded(env, decoded, sdcs, goal: str, output, *, title: str | None = None,
                 caption: str | None = None) -> Path:
    """Draw a direction decoded over the known map (:class:`routekit.follow.stata_decoder.Decoded`) on a Stata
    floor: the occupancy grid in metres, the goal region as its polygon, each SDC's segment in its own colour and
    numbered (SDCs that stay are listed with "(stays)"), start and end marked; the title says whether the end is
    within the success radius of the goal region, and how far it is."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon as PolygonPatch

    output = Path(output)
    fig, ax = plt.subplots(figsize=(10, 8))
    env.draw_background(ax)
    xy = {n: env.position(n) for n in env.graph.nodes}
    for u, v in env.graph.edges:
        ax.plot(*np.array([xy[u], xy[v]]).T, color="#c8c8ff", lw=0.8, zorder=1)
    shape = env.floor.regions[goal].shape
    ring = shape.exterior if shape.geom_type == "Polygon" else shape.convex_hull.exterior
    ax.add_patch(PolygonPatch(np.column_stack(ring.xy), closed=True, facecolor="#ff4d4d", alpha=0.35,
                              edgecolor="#b00000", lw=1.5, zorder=2, label=f"goal region {goal}"))
    colours = plt.get_cmap("tab10")
    pts_all = [xy[decoded.start]]
    for k, (seg, sdc) in enumerate(zip(decoded.segments, sdcs)):
        c = colours(k % 10)
        text = textwrap.shorten(_sdc_text(sdc), 70, placeholder=" ...")
        if len(seg) < 2:
            ax.plot([], [], color=c, lw=0, marker="o", label=f"SDC {k + 1}: {text} (stays)")
            continue
        pts = np.array([xy[p] for p in seg])
        pts_all += list(pts)
        ax.plot(*pts.T, color=c, lw=3.2, zorder=4, alpha=0.95, solid_capstyle="round",
                label=f"SDC {k + 1}: {text}")
        ax.annotate(str(k + 1), pts[-1], color=c, fontsize=10, fontweight="bold", zorder=6,
                    xytext=(5, 5), textcoords="offset points")
    s = xy[decoded.start]
    ax.scatter(*s, marker="o", s=110, color="#1a9641", edgecolor="black", zorder=7, label="start")
    h = np.radians(decoded.start_heading)
    ax.annotate("", xy=(s[0] + 2.5 * np.cos(h), s[1] + 2.5 * np.sin(h)), xytext=tuple(s),
                arrowprops={"arrowstyle": "->", "color": "#1a9641", "lw": 2}, zorder=7)
    e = xy[decoded.end]
    ax.scatter(*e, marker="X", s=120, color="black", zorder=8, label="end")
    err = env.region_distance(goal, decoded.end)
    reached = err <= env.success_radius
    pts_all = np.array(pts_all + [np.array(shape.centroid.coords[0])])
    lo, hi = pts_all.min(0) - 8, pts_all.max(0) + 8
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    verdict = (f"reached: end {err:.1f} m from the goal region" if reached
               else f"missed: end {err:.1f} m from the goal region (success within {env.success_radius:g} m)")
    ax.set_title((title + "\n" if title else "") + verdict, fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    if caption:
        fig.text(0.01, 0.01, textwrap.fill(" ".join(caption.split()), 150), fontsize=7, va="bottom")
    fig.tight_layout(rect=(0, 0.08 if caption else 0, 1, 1))
    fmt = output.suffix.lstrip(".") or "png"
    with atomic_output(output, "wb", encoding=None) as fh:
        fig.savefig(fh, format=fmt, dpi=120, bbox_inches="tight", pad_inches=0.1)
    plt.close(fig)
    return output
