"""The geometric base groups of phi (:mod:`routekit.follow.features`): a path's shape, the branches it passes and
how it ends (``path``, :func:`path_geometry`), and where a landmark lies along it (``landmark``,
:func:`landmark_geometry`).

Both are computed on an action's feature path (:mod:`routekit.follow.features` says which path and what each
column is) and cached per environment in ``env.cache``, keyed exactly: a hit is what recomputing would give. With
a semantic map the path group reads only what the map holds (:func:`path_geometry`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from routekit.backend.actions import relative_side

__all__ = ["PATH_GROUP", "LANDMARK_GROUP", "path_geometry", "landmark_geometry"]

PATH_GROUP = [
    "length",
    "net_turn",
    "total_turn",
    "straightness",
    "final_cos",
    "final_sin",
    "final_ahead",
    "final_left",
    "final_right",
    "final_behind",
    "intersections",
    "halls_left",
    "halls_right",
    "doors_left",
    "doors_right",
    "ends_door",
    "door_left",
    "door_right",
    "door_ahead",
    "door_nth_0",
    "door_nth_1",
    "door_nth_2",
    "door_nth_3",
    "hall_nth_0",
    "hall_nth_1",
    "hall_nth_2",
    "dead_end",
    "empty",
    "edges_1",
    "edges_2",
    "edges_3",
    "edges_4_or_more",
    "inter_1",
    "inter_2",
    "inter_3_or_more",
]
"""The ``path`` group's base columns, in order (:mod:`routekit.follow.features` says what each is)."""
LANDMARK_GROUP = [
    "no_landmark",
    "lm_d_start",
    "lm_d_end",
    "lm_d_min",
    "lm_towards",
    "lm_start_front",
    "lm_start_left",
    "lm_start_right",
    "lm_start_behind",
    "lm_end_front",
    "lm_end_left",
    "lm_end_right",
    "lm_end_behind",
    "lm_at_end",
    "lm_past",
    "lm_through",
    "lm_around",
]
"""The ``landmark`` group's base columns, in order; :func:`landmark_geometry` computes all but ``no_landmark``."""


def _wrap(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


_side = relative_side  # ahead / left / right / behind, the side rule of the office labels


def _door_sides(env, node: str, heading: float, door_xy: dict) -> list[str]:
    """Side (``left`` / ``right`` / ``ahead``) of each door object at a door place for a walker facing
    ``heading`` there (:func:`routekit.backend.stata.places.side_of`); empty when the place has no door."""
    from routekit.backend.stata.places import side_of

    x, y = env.position(node)
    return [side_of(heading, dx - x, dy - y) for dx, dy in door_xy.get(node, ())]


def _observed_view(env, smap):
    """What the path features may read of the floor around a path, as the semantic map ``smap`` holds it: the
    known graph's adjacency, the frontier, the places that count as crossings and the perceived door objects
    (None: the full floor). Kept in ``smap.derived`` until M changes."""
    if smap is None:
        return None
    view = smap.derived.get("path_features")
    if view is None:
        view = smap.derived["path_features"] = (
            smap.known_graph().adj,
            frozenset(smap.frontier()),
            env.observed_crossings(smap),
            env.observed_door_xy(smap),
            {},
        )
    return view


def _place_signature(view, place: str) -> tuple:
    """What the path features read of one place under a view: its known neighbours, whether it is a crossing,
    its perceived doors (memoised in the view)."""
    adj, _, crossings, door_xy, memo = view
    sig = memo.get(place)
    if sig is None:
        sig = memo[place] = (
            tuple(sorted(adj[place])),
            crossings is None or place in crossings,
            door_xy.get(place) if door_xy else None,
        )
    return sig


def path_geometry(env, path: Sequence[str], h0: float, hf: float | None, smap=None) -> np.ndarray:
    """The ``path`` group for a path of places entered with heading ``h0`` and ending facing ``hf`` (None: along
    the last edge). Cached per environment.

    With the semantic map ``smap`` (what :func:`routekit.follow.rollout.follow_dir` passes) every count is of what
    ``smap`` holds: side branches are known edges, doors perceived door objects, crossings the places
    :meth:`~routekit.follow.environments.Environment.observed_crossings` names, and ``dead_end`` needs a path end
    with no known edge ahead that is no frontier place (where the corridor may go on unseen). Without it the
    full floor is read (the expert's canonical paths and the documentation's examples).

    Examples
    --------
    A right turn has a negative net turn (counter-clockwise is positive):

    >>> import networkx as nx
    >>> from routekit.backend.maps import Map
    >>> from routekit.follow.environments import OfficeEnvironment
    >>> g = nx.Graph()
    >>> for n, x, y in [("S", 0, 0), ("X", 0, 10), ("R", 10, 10)]:
    ...     g.add_node(n, x=x, y=y, kind="intersection")
    >>> g.add_edge("S", "X", kind="hallway", length=10.0); g.add_edge("X", "R", kind="hallway", length=10.0)
    >>> env = OfficeEnvironment(Map("t", g))
    >>> f = path_geometry(env, ["S", "X", "R"], 90.0, None)
    >>> float(f[PATH_GROUP.index("net_turn")]), int(f[PATH_GROUP.index("final_right")])
    (-1.0, 1)
    """
    view = _observed_view(env, smap)
    if view is not None:  # the same path under the same view: what was computed (most decisions repeat paths)
        hit = view[4].get((tuple(path), h0, hf))
        if hit is not None:
            return hit
    if view is None:
        adj, frontier = env.graph.adj, frozenset()
        door_xy = getattr(env, "door_xy", None)
        crossings = getattr(env, "intersection_nodes", None)
    else:
        adj, frontier, crossings, door_xy, _ = view
    # exact: a hit returns what recomputing would (whatever ran before); with a semantic map, the key holds all
    # of it the path reads (known neighbours, crossings and perceived doors at each place, the end's frontier)
    key = ("geo", tuple(path), h0, hf)
    if view is not None:
        key += tuple(_place_signature(view, p) for p in path) + (path[-1] in frontier,)
    hit = env.cache.get(key)
    if hit is not None:
        if view is not None:
            view[4][(tuple(path), h0, hf)] = hit
        return hit
    f = _path_row(env, path, h0, hf, adj=adj, frontier=frontier, crossings=crossings, door_xy=door_xy)
    f.flags.writeable = False  # shared by every later hit
    env.cache[key] = f
    if view is not None:
        view[4][(tuple(path), h0, hf)] = f
    return f


_PATH_INDEX = {n: i for i, n in enumerate(PATH_GROUP)}
_BRANCHES = ("halls_left", "halls_right", "doors_left", "doors_right")


def _path_row(
    env, path: Sequence[str], h0: float, hf: float | None, *, adj, frontier, crossings, door_xy
) -> np.ndarray:
    """The ``path`` group of a path read on the adjacency ``adj`` (the known graph's or the floor's), with its
    frontier, crossings (None: every place) and door objects (:func:`path_geometry`, uncached)."""
    f = np.zeros(len(PATH_GROUP))
    c = _PATH_INDEX
    P = env.xy[[env.index[p] for p in path]]
    heads = [env.heading_to(a, b) for a, b in zip(path, path[1:])]
    if hf is None:
        hf = heads[-1] if heads else h0
    seq = [h0] + heads + [hf]
    turns = [_wrap(b - a) for a, b in zip(seq, seq[1:])]
    length = float(np.hypot(*np.diff(P, axis=0).T).sum()) if len(P) > 1 else 0.0
    span = float(np.hypot(*(P[-1] - P[0])))
    s = env.scale
    f[c["length"]] = min(length / s, 3.0)
    f[c["net_turn"]] = sum(turns) / 90.0
    f[c["total_turn"]] = sum(abs(t) for t in turns) / 90.0
    f[c["straightness"]] = span / length if length > 0 else 1.0
    rel = _wrap(hf - h0)
    f[c["final_cos"]] = math.cos(math.radians(rel))
    f[c["final_sin"]] = math.sin(math.radians(rel))
    f[c["final_" + _side(rel)]] = 1.0
    per_node = _side_branches(env, path, heads, adj=adj, crossings=crossings, door_xy=door_xy)
    inter = sum(1 for got in per_node if got["halls_left"] or got["halls_right"])
    f[c["intersections"]] = inter / 3.0
    for k in _BRANCHES:
        f[c[k]] = sum(got[k] for got in per_node) / 3.0
    last_kind = env.graph.edges[path[-2], path[-1]].get("kind") if len(path) > 1 else None
    door_end = bool(door_xy) and len(path) > 1 and path[-1] in door_xy
    if last_kind == "door" or door_end:
        f[c["ends_door"]] = 1.0
        if door_end:  # the side the door object lies on, for a walker arriving along the last edge
            side = _door_sides(env, path[-1], heads[-1], door_xy)[0]
        else:
            side = _side(heads[-1] - (heads[-2] if len(heads) > 1 else h0))
        side = "ahead" if side == "behind" else side
        f[c[f"door_{side}"]] = 1.0
        if side in ("left", "right"):
            before = sum(n[f"doors_{side}"] for n in per_node[:-1])
            f[c[f"door_nth_{min(before, 3)}"]] = 1.0
    fs = _side(turns[-1]) if len(path) > 1 else _side(rel)
    if fs in ("left", "right"):
        before = sum(n[f"halls_{fs}"] for n in per_node)
        f[c[f"hall_nth_{min(before, 2)}"]] = 1.0
    f[c["dead_end"]] = 1.0 if _dead_end(env, path, hf, adj=adj, frontier=frontier) else 0.0
    f[c["empty"]] = 1.0 if len(path) == 1 else 0.0
    if len(path) > 1:
        f[c[("edges_1", "edges_2", "edges_3", "edges_4_or_more")[min(len(path) - 1, 4) - 1]]] = 1.0
    if inter:
        f[c[("inter_1", "inter_2", "inter_3_or_more")[min(inter, 3) - 1]]] = 1.0
    return f


def _side_branches(env, path: Sequence[str], heads: Sequence[float], *, adj, crossings, door_xy) -> list[dict]:
    """Per interior place of the path, the branches passed on each side relative to the heading of travel
    (``halls_left``, ``halls_right``, ``doors_left``, ``doors_right``): the edges of ``adj`` off the path (only
    at crossings, when ``crossings`` names them) and the door objects there (``door_xy``)."""
    per_node = []
    # a floor whose doors are objects, not door edges (a Stata place graph): ``door_xy`` holds the door objects
    # at each door place and ``crossings`` the places where corridors meet -- only their branches count
    for i in range(1, len(path) - 1):
        here, prev, nxt = path[i], path[i - 1], path[i + 1]
        h_in = heads[i - 1]
        got = dict.fromkeys(_BRANCHES, 0)
        for m, data in adj[here].items():
            if m in (prev, nxt) or (crossings is not None and here not in crossings):
                continue
            side = _side(env.heading_to(here, m) - h_in)
            if side not in ("left", "right"):
                continue
            kind = "doors" if data.get("kind") == "door" else "halls"
            got[f"{kind}_{side}"] += 1
        if door_xy:
            for side in _door_sides(env, here, h_in, door_xy):
                if side in ("left", "right"):
                    got[f"doors_{side}"] += 1
        per_node.append(got)
    return per_node


def _dead_end(env, path: Sequence[str], hf: float, *, adj, frontier) -> bool:
    """No edge of ``adj`` leads on ahead of the path's final pose (a door does not), and the end is no frontier
    place (where the corridor may go on unseen)."""
    ahead = path[-1] in frontier or any(
        _side(env.heading_to(path[-1], m) - hf) == "ahead" and d.get("kind") != "door" for m, d in adj[path[-1]].items()
    )
    return not ahead


def landmark_geometry(env, path: Sequence[str], h0: float, hf: float, landmark: int) -> np.ndarray:
    """The ``landmark`` group (without ``no_landmark``) of one landmark and a path; see the module docstring.

    Examples
    --------
    >>> import networkx as nx
    >>> from routekit.backend.maps import Map
    >>> from routekit.follow.environments import OfficeEnvironment, Landmark
    >>> g = nx.Graph()
    >>> for n, x in [("A", 0), ("B", 10), ("C", 20)]:
    ...     g.add_node(n, x=x, y=0, kind="intersection")
    >>> g.add_edge("A", "B", length=10.0); g.add_edge("B", "C", length=10.0)
    >>> env = OfficeEnvironment(Map("t", g))
    >>> env.landmarks = (Landmark("sofa", 10, 1),); env.landmark_xy = np.array([[10.0, 1.0]])
    >>> names = LANDMARK_GROUP[1:]
    >>> past = landmark_geometry(env, ["A", "B", "C"], 0.0, 0.0, 0)
    >>> towards = landmark_geometry(env, ["A", "B"], 0.0, 0.0, 0)
    >>> int(past[names.index("lm_past")]), int(towards[names.index("lm_past")])
    (1, 0)
    """
    key = ("lm", tuple(path), h0, hf, landmark)  # exact, as path_geometry's
    hit = env.cache.get(key)
    if hit is not None:
        return hit
    s = env.scale
    L = env.landmark_xy[landmark]
    P = env.xy[[env.index[p] for p in path]]
    names = LANDMARK_GROUP[1:]
    c = {n: i for i, n in enumerate(names)}
    f = np.zeros(len(names))
    d_start = float(np.hypot(*(L - P[0])))
    d_end = float(np.hypot(*(L - P[-1])))
    if len(P) > 1:
        a, b = P[:-1], P[1:]
        d = b - a
        t = np.clip(((L - a) * d).sum(1) / np.maximum((d * d).sum(1), 1e-12), 0, 1)
        proj = a + t[:, None] * d
        dist = np.hypot(*(L - proj).T)
        j = int(dist.argmin())
        d_min = float(dist[j])
        interior = not ((j == 0 and t[j] <= 1e-9) or (j == len(d) - 1 and t[j] >= 1 - 1e-9))
        ang = np.degrees(np.arctan2(P[:, 1] - L[1], P[:, 0] - L[0]))
        sweep = abs(float(sum(_wrap(y - x) for x, y in zip(ang, ang[1:]))))
    else:
        d_min, interior, sweep = d_start, False, 0.0
    f[c["lm_d_start"]] = min(d_start / s, 3.0)
    f[c["lm_d_end"]] = min(d_end / s, 3.0)
    f[c["lm_d_min"]] = min(d_min / s, 3.0)
    f[c["lm_towards"]] = float(np.clip((d_start - d_end) / s, -3.0, 3.0))
    for where, origin, heading in (("start", P[0], h0), ("end", P[-1], hf)):
        v = L - origin
        if np.hypot(*v) < 1e-9:
            side = "ahead"
        else:
            side = _side(math.degrees(math.atan2(v[1], v[0])) - heading)
        f[c[f"lm_{where}_{'front' if side == 'ahead' else side}"]] = 1.0
    near = 0.1 * s
    f[c["lm_at_end"]] = 1.0 if d_end <= near else 0.0
    behind_at_end = f[c["lm_end_behind"]] == 1.0 or f[c["lm_end_left"]] == 1.0 or f[c["lm_end_right"]] == 1.0
    f[c["lm_past"]] = (
        1.0 if interior and d_min + near < min(d_start, d_end) and behind_at_end and f[c["lm_end_front"]] == 0 else 0.0
    )
    f[c["lm_through"]] = 1.0 if d_min <= near and d_end > near else 0.0
    f[c["lm_around"]] = 1.0 if sweep > 135.0 else 0.0
    f.flags.writeable = False  # shared by every later hit
    env.cache[key] = f
    return f
