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

__all__ = ["draw_rollout"]


def draw_rollout(env, trace, output, *, title: str | None = None, caption: str | None = None) -> Path:
    """Draw a :class:`routekit.follow.rollout.Trace` on its environment; returns the output path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    output = Path(output)
    smap = trace.semantic_map
    fig, ax = plt.subplots(figsize=(9, 7))
    if hasattr(env, "draw_background"):  # e.g. a Stata floor's occupancy grid
        env.draw_background(ax)
    xy = {n: env.position(n) for n in env.graph.nodes}
    for u, v in env.graph.edges:
        ax.plot(*np.array([xy[u], xy[v]]).T, color="#dddddd", lw=1, zorder=1)
    for e in smap.edges:
        u, v = tuple(e)
        ax.plot(*np.array([xy[u], xy[v]]).T, color="#888888", lw=2.5, zorder=2)
    known = np.array([xy[n] for n in smap.places])
    ax.scatter(*known.T, s=8, color="#666666", zorder=3)
    colours = plt.get_cmap("tab10")
    travelled: set = {trace.episode.start.place}
    step_no = 0
    for s in trace.steps:
        move = s.action.move
        if len(move) < 2:
            continue
        step_no += 1
        back = all(p in travelled for p in move[1:])
        pts = np.array([xy[p] for p in move])
        c = colours(s.sdc % 10)
        ax.plot(*pts.T, color=c, lw=3, ls="--" if back else "-", zorder=4, alpha=0.9)
        ax.annotate(str(step_no), pts[-1], color=c, fontsize=9, fontweight="bold", zorder=6,
                    xytext=(4, 4), textcoords="offset points")
        travelled.update(move)
    for i in sorted(smap.objects):
        o = env.landmarks[i]
        ax.scatter([o.x], [o.y], marker="s", s=18, color="#cc7700", zorder=5)
        ax.annotate(o.name, (o.x, o.y), fontsize=6, color="#aa5500", xytext=(3, -8), textcoords="offset points")
    start = env.position(trace.episode.start.place)
    ax.scatter(*start, marker="o", s=90, color="green", zorder=7, label="start")
    goals = env.goal_places(trace.episode)
    if goals:
        g = np.array([env.position(p) for p in goals])
        ax.scatter(*g.T, marker="*", s=160, color="red", zorder=7, label="goal")
    end = env.position(trace.end.place)
    ax.scatter(*end, marker="X", s=90, color="black", zorder=7, label="end")
    for k, sdc in enumerate(trace.episode.sdcs):
        ax.plot([], [], color=colours(k % 10), lw=3,
                label=textwrap.fill(f"SDC {k + 1}: {str(sdc)[4:-1]}", 60, subsequent_indent="    "))
    ax.plot([], [], color="#888888", ls="--", lw=2, label="backtrack")
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.set_aspect("equal")
    ax.set_title(title or trace.episode.id, fontsize=10)
    if caption:  # the whole direction, wrapped under the map
        ax.set_xlabel(textwrap.fill(" ".join(caption.split()), 110), fontsize=7, loc="left", labelpad=10)
    fig.tight_layout()
    fmt = output.suffix.lstrip(".") or "png"
    with atomic_output(output, "wb", encoding=None) as fh:
        fig.savefig(fh, format=fmt, dpi=120, bbox_inches="tight", pad_inches=0.1)
    plt.close(fig)
    return output
