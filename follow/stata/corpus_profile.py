"""How long a floor's directions are, beside the paper's corpus.

**Beside the paper's corpus.** ``corpus`` profiles the floor's directions (:func:`corpus_profile`: gold SDCs per
direction, metres of the shortest roadmap route) next to :data:`PAPER_CORPUS`, and ``per_route`` breaks each
trained row of the start split down by route (:func:`route_breakdown`), since a floor's 150 directions are 10
routes written by 15 subjects and its test split holds only a few of those routes.
"""

from __future__ import annotations

from collections.abc import Sequence

import networkx as nx
import numpy as np

from .environment import StataEnvironment

__all__ = ["PAPER_CORPUS", "corpus_profile"]


PAPER_CORPUS = {"directions": 30, "sdcs_per_direction_mean": 2.5, "route_m_mean": 28.8}
"""The paper's corpus (Section V): 30 directions, 2.5 SDCs each and 28.8 m travelled on average."""


def corpus_profile(env: StataEnvironment, episodes, *, routes: Sequence[str] | None = None) -> dict:
    """How long a floor's directions are, to set beside :data:`PAPER_CORPUS`: SDCs per direction (of the given
    episodes, e.g. the gold ones) and metres of the shortest roadmap route from the start node to the expert's
    goal node (episodes without sub-goals are left out of the route figures). With ``routes`` (each episode's
    route name) the profile also has ``route_m_by_route``, each route's length (its directions share their start
    and goal nodes, so the first one's is taken).

    The paper gives the distance its directions travel; no path is recorded here, so the shortest route is the
    nearest comparable figure (a lower bound on what a follower travels)."""

    def stats(x):
        x = np.asarray(x, dtype=float)
        if not len(x):
            return {"mean": 0.0, "median": 0.0, "min": 0.0, "max": 0.0}
        return {
            "mean": round(float(x.mean()), 2),
            "median": round(float(np.median(x)), 2),
            "min": round(float(x.min()), 2),
            "max": round(float(x.max()), 2),
        }

    episodes = list(episodes)
    metres = [
        nx.shortest_path_length(env.graph, e.start.place, e.subgoals[-1].place, weight="length") if e.subgoals else None
        for e in episodes
    ]
    out = {
        "directions": len(episodes),
        "sdcs_per_direction": stats([len(e.sdcs) for e in episodes]),
        "route_m": stats([m for m in metres if m is not None]),
    }
    if routes is not None:
        if len(routes) != len(episodes):
            raise ValueError(f"{len(episodes)} episodes but {len(routes)} route names")
        by: dict[str, float] = {}
        for r, m in zip(routes, metres):
            if m is not None:
                by.setdefault(r, round(float(m), 2))
        out["route_m_by_route"] = dict(sorted(by.items()))
    return out
