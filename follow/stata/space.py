"""The decoder space of a floor: the states ``(place, facing)``, the transitions between them and each transition's
geometry columns (:data:`~routekit.follow.stata.feature_names.GEOMETRY`), whatever the direction.

**States** are ``(place, facing)``: the places of :func:`routekit.backend.stata.places.place_graph`
(intersections, doors, dead ends, region anchors, open areas) and, at each, the headings along its roadmap edges,
either way. **Transitions**: SDC ``k`` either *stays* (keeps or turns to another heading at the same place: "turn
left", "with your back to the windows") or *moves* along the shortest roadmap path to another place, arriving
facing along the path's last edge. The start place is the start region's anchor; the start heading is decoded
jointly (every heading at the start is a start state, scored by what the SDCs say).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import networkx as nx
import numpy as np

from routekit.backend.stata.places import PlaceGraph, place_graph, region_anchor, side_of

from .feature_names import GEOMETRY

__all__ = ["NEAR_M", "wrap_degrees", "edge_heading", "DecoderSpace", "decoder_space"]


_G = {n: k for k, n in enumerate(GEOMETRY)}


NEAR_M = 3.0
"""Metres within which an object counts as *near* a place (``lm_near``)."""


def wrap_degrees(a):
    return (np.asarray(a, dtype=float) + 180.0) % 360.0 - 180.0


def edge_heading(g, a, b) -> float:
    return math.degrees(math.atan2(g.nodes[b]["y"] - g.nodes[a]["y"], g.nodes[b]["x"] - g.nodes[a]["x"])) % 360.0


def _quadrant(rel) -> np.ndarray:
    """One-hot (ahead, left, right, back) of relative angles (degrees), the side rule of the office labels."""
    a = wrap_degrees(rel)
    out = np.zeros((len(a), 4))
    out[np.abs(a) <= 45, 0] = 1
    out[(a > 45) & (a < 135), 1] = 1
    out[(a < -45) & (a > -135), 2] = 1
    out[out.sum(1) == 0, 3] = 1
    return out


@dataclass(frozen=True, eq=False)
class DecoderSpace:
    """What the decoder needs of one floor, whatever the direction (built by :func:`decoder_space`).

    ``states`` are ``(place node, facing)``; transition ``t`` goes from state ``src[t]`` to ``dst[t]`` along
    ``pair[t]`` (an index into ``pair_nodes``, the roadmap path; -1 for a stay) with geometry ``G[t]``.
    ``vis[n, o]`` is how near object ``o`` is when seen from roadmap node ``n`` (``1 - d / (2 * sight)``, 0 unseen),
    ``dist[n, o]`` the metres between them.
    """

    env: object = field(repr=False)
    places: PlaceGraph = field(repr=False)
    place_nodes: tuple
    state_place: np.ndarray = field(repr=False)
    state_heading: np.ndarray = field(repr=False)
    src: np.ndarray = field(repr=False)
    dst: np.ndarray = field(repr=False)
    pair: np.ndarray = field(repr=False)
    G: np.ndarray = field(repr=False)
    pair_src: np.ndarray = field(repr=False)
    pair_dst: np.ndarray = field(repr=False)
    pair_nodes: tuple = field(repr=False)
    interior_ptr: np.ndarray = field(repr=False)
    interior_idx: np.ndarray = field(repr=False)
    vis: np.ndarray = field(repr=False)
    near: np.ndarray = field(repr=False)
    dist: np.ndarray = field(repr=False)
    object_names: tuple = field(repr=False)
    front: np.ndarray = field(repr=False)
    back: np.ndarray = field(repr=False)
    state_node: np.ndarray = field(repr=False)
    dst_counts: np.ndarray = field(repr=False)
    order: np.ndarray = field(repr=False)
    group_start: np.ndarray = field(repr=False)
    sight: float = 10.0
    anchors: dict = field(default_factory=dict, repr=False)
    n_ends: int | None = None

    @property
    def end_states(self) -> np.ndarray:
        """Mask of the states a path can end in: every place's but the start-only places' (:func:`decoder_space`)."""
        n = len(self.place_nodes) if self.n_ends is None else self.n_ends
        return self.state_place < n

    def start_place(self, region: str) -> str:
        """The place a direction from ``region`` starts at: the region's anchor."""
        if region in self.anchors:
            return self.anchors[region]
        return region_anchor(self.env.floor, region)

    @property
    def n_states(self) -> int:
        return len(self.state_place)

    def states_at(self, node: str) -> np.ndarray:
        """State indices at a place."""
        return np.flatnonzero(self.state_place == self.place_nodes.index(node))

    def place_of_state(self, s: int) -> str:
        return self.place_nodes[int(self.state_place[s])]

    def path_of(self, t: int) -> tuple:
        """Roadmap nodes of transition ``t`` (one node for a stay)."""
        p = int(self.pair[t])
        return self.pair_nodes[p] if p >= 0 else (self.place_of_state(int(self.src[t])),)


def decoder_space(
    env,
    *,
    places: PlaceGraph | None = None,
    sight: float = 10.0,
    max_move: float | None = None,
    starts: Sequence[str] | None = None,
) -> DecoderSpace:
    """The :class:`DecoderSpace` of a :class:`~routekit.follow.stata.environment.StataEnvironment`.

    Parameters
    ----------
    env : StataEnvironment
    places : PlaceGraph, optional
        Default :func:`~routekit.backend.stata.places.place_graph` of ``env.floor`` with ``regions=False``: no
        region shapes a place, a candidate end or a feature.
    sight : float, default 10.0
        Metres an object can be seen from (along the line of sight on the grid).
    max_move : float, optional
        Longest move of one SDC (metres; default unlimited).
    starts : sequence of str, optional
        Regions a direction may start in (default: every region of the floor). Each one's anchor
        (:func:`~routekit.backend.stata.places.region_anchor`) that is not already a place becomes a *start-only*
        place, appended after the others: its states have stays and moves out, and no move leads into it, so a
        start region is where a path begins and never where another direction's path can end. Decoding from one
        start is therefore the same whichever other regions the floor lists (their start-only states are
        unreachable, and the transitions keep their relative order).
    """
    floor = env.floor
    pg = places if places is not None else place_graph(floor, regions=False)
    g = env.graph
    anchors = {r: region_anchor(floor, r) for r in (floor.regions if starts is None else starts)}
    nodes = list(pg.places)
    start_only = [a for a in dict.fromkeys(anchors[r] for r in sorted(anchors)) if a not in pg.places]
    n_ends = len(nodes)
    nodes += start_only
    st_place, st_head, heads_of = _states(g, nodes)
    pair_src, pair_dst, pair_nodes = _pairs(g, nodes, n_ends, max_move)
    node_index = {n: i for i, n in enumerate(g)}
    pf = _pair_features(env, pg, pair_nodes, nodes, pair_dst)
    src, dst, pair = _transitions(st_place, heads_of, nodes, pair_src, pair_dst, pf["arrival"])
    G = _geometry(src, dst, pair, st_head, pf)
    ptr, idx = _interiors(pair_nodes, node_index)
    vis, near, dist = _visibility(env, sight)
    state_node = np.array([node_index[nodes[a]] for a in st_place], dtype=np.int64)
    front, back = _front_and_back(env, vis, state_node, st_head)
    order = np.argsort(dst, kind="stable")
    counts = np.bincount(dst, minlength=len(st_place))
    group_start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    return DecoderSpace(
        env,
        pg,
        tuple(nodes),
        st_place,
        st_head,
        src,
        dst,
        pair,
        G,
        np.array(pair_src),
        np.array(pair_dst),
        tuple(pair_nodes),
        np.array(ptr),
        np.array(idx, dtype=np.int64),
        vis,
        near,
        dist,
        tuple(t.name for t in floor.objects),
        front,
        back,
        state_node,
        counts,
        order,
        group_start,
        sight,
        dict(anchors),
        n_ends,
    )


def _interiors(pair_nodes, node_index: dict) -> tuple[list, list]:
    """Interior roadmap nodes of each pair, for the along-the-path landmark terms (the start node stands in for a
    path with no interior node): ``(pointers, node indices)``, pair ``p``'s in ``idx[ptr[p]:ptr[p + 1]]``."""
    ptr, idx = [0], []
    for nodes_p in pair_nodes:
        inner = nodes_p[1:-1] or nodes_p[:1]
        idx += [node_index[n] for n in inner]
        ptr.append(len(idx))
    return ptr, idx


def _states(g, nodes: list) -> tuple[np.ndarray, np.ndarray, dict]:
    """The states: (place, facing) with the facings along the place's edges, both ways, merged within 20 degrees;
    ``(place index, heading, {place: (first state, its headings)})``."""
    st_place, st_head = [], []
    heads_of = {}
    for k, n in enumerate(nodes):
        hs = []
        for v in g.adj[n]:
            for h in (edge_heading(g, n, v), (edge_heading(g, n, v) + 180.0) % 360.0):
                if all(abs(float(wrap_degrees(h - x))) > 20.0 for x in hs):
                    hs.append(h)
        hs = hs or [0.0]
        heads_of[n] = (len(st_place), np.array(hs))
        st_place += [k] * len(hs)
        st_head += hs
    return np.array(st_place), np.array(st_head), heads_of


def _pairs(g, nodes: list, n_ends: int, max_move: float | None) -> tuple[list, list, list]:
    """The shortest roadmap path between every two places (into the first ``n_ends`` only, within ``max_move``):
    ``(source place index, destination place index, path)``."""
    pidx = {n: k for k, n in enumerate(nodes)}
    pair_src, pair_dst, pair_nodes = [], [], []
    for a in nodes:
        lengths, paths = nx.single_source_dijkstra(g, a, weight="length")
        for b in nodes[:n_ends]:
            if b != a and b in paths and (max_move is None or lengths[b] <= max_move):
                pair_src.append(pidx[a])
                pair_dst.append(pidx[b])
                pair_nodes.append(tuple(paths[b]))
    return pair_src, pair_dst, pair_nodes


def _transitions(st_place, heads_of: dict, nodes: list, pair_src, pair_dst, arrival) -> tuple:
    """Every state's stays (every facing at the same place) and moves (every pair from the state's place, arriving
    at the destination's facing nearest the path's last edge): ``(src, dst, pair)``, pair -1 for a stay."""

    def state_of(n, h):
        first, hs = heads_of[n]
        return first + int(np.argmin(np.abs(wrap_degrees(hs - h))))

    by_src_place: dict[int, list[int]] = {}
    for p, a in enumerate(pair_src):
        by_src_place.setdefault(a, []).append(p)
    src, dst, pair = [], [], []
    for s in range(len(st_place)):
        a = int(st_place[s])
        first, hs = heads_of[nodes[a]]
        for j in range(len(hs)):
            src.append(s)
            dst.append(first + j)
            pair.append(-1)
        for p in by_src_place.get(a, []):
            src.append(s)
            dst.append(state_of(nodes[pair_dst[p]], arrival[p]))
            pair.append(p)
    return np.array(src), np.array(dst), np.array(pair)


def _geometry(src, dst, pair, st_head, pf: dict) -> np.ndarray:
    """The :data:`~routekit.follow.stata.feature_names.GEOMETRY` columns of every transition."""
    G = np.zeros((len(src), len(GEOMETRY)))
    G[:, _G["bias"]] = 1.0
    stay = pair < 0
    rel_turn = wrap_degrees(st_head[dst] - st_head[src])
    q = _quadrant(rel_turn)
    G[stay, _G["stay"]] = q[stay, 0]
    G[stay, _G["turn_left"]] = q[stay, 1]
    G[stay, _G["turn_right"]] = q[stay, 2]
    G[stay, _G["turn_back"]] = q[stay, 3]
    mv = ~stay
    pm = pair[mv]
    G[mv, _G["move"]] = 1.0
    dep = wrap_degrees(pf["departure"][pm] - st_head[src[mv]])
    fin = wrap_degrees(pf["arrival"][pm] - st_head[src[mv]])
    G[np.ix_(mv, [_G[c] for c in ("dep_ahead", "dep_left", "dep_right", "dep_back")])] = _quadrant(dep)
    G[np.ix_(mv, [_G[c] for c in ("fin_ahead", "fin_left", "fin_right", "fin_behind")])] = _quadrant(fin)
    G[mv, _G["net_turn"]] = np.clip((dep + pf["net_interior"][pm]) / 90.0, -4, 4) / 4.0
    G[mv, _G["n_turns"]] = np.minimum(pf["n_turns"][pm] + (np.abs(dep) > 45), 6) / 3.0
    for c in _PAIR_GEOMETRY:
        G[mv, _G[c]] = pf[c][pm]
    return G


def _front_and_back(env, vis, state_node, st_head) -> tuple[np.ndarray, np.ndarray]:
    """Per state: the nearness of the objects in front of (within 45 degrees) and behind (135 or more) its
    facing."""
    oxy = np.array([t.centroid for t in env.floor.objects]).reshape(-1, 2)
    bearing = np.degrees(
        np.arctan2(oxy[None, :, 1] - env.xy[state_node][:, None, 1], oxy[None, :, 0] - env.xy[state_node][:, None, 0])
    )
    rel = np.abs(wrap_degrees(bearing - st_head[:, None]))
    return np.where(rel <= 45, vis[state_node], 0.0), np.where(rel >= 135, vis[state_node], 0.0)


_PAIR_GEOMETRY = (
    "length",
    "len_lt5",
    "len_5_15",
    "len_15_30",
    "len_ge30",
    "inter",
    "inter_0",
    "inter_1",
    "inter_2",
    "inter_3p",
    "doors_left",
    "doors_right",
    "doors_through",
    "to_intersection",
    "to_door",
    "to_end",
    "to_open",
    "door_end_left",
    "door_end_right",
    "door_end_ahead",
    "door_nth_1",
    "door_nth_2",
    "door_nth_3p",
)
"""The geometry columns a pair (a path between two places) gives whatever the facing (:func:`_pair_features`)."""


def _pair_features(env, pg: PlaceGraph, pair_nodes, nodes, pair_dst) -> dict:
    """Per pair (path between two places): departure and arrival headings and the geometry columns that do not
    depend on the facing."""
    g = env.graph
    floor = env.floor
    n = len(pair_nodes)
    out = {c: np.zeros(n) for c in ("departure", "arrival", "net_interior", "n_turns", *_PAIR_GEOMETRY)}
    door_xy = {k: floor.objects[k].centroid for k in pg.door_node}
    doors_at: dict[str, list[int]] = {}
    for k, node in pg.door_node.items():
        doors_at.setdefault(node, []).append(k)
    for p, path in enumerate(pair_nodes):
        heads = [edge_heading(g, a, b) for a, b in zip(path, path[1:])]
        _path_shape(g, pg, path, heads, out, p)
        passed = _doors_passed(g, path, doors_at, door_xy)
        out["doors_left"][p] = min(passed["left"], 6) / 3.0
        out["doors_right"][p] = min(passed["right"], 6) / 3.0
        out["doors_through"][p] = min(passed["ahead"], 6) / 3.0
        _path_end(g, pg.places[nodes[pair_dst[p]]], path, heads, passed, door_xy, out, p)
    return out


def _path_shape(g, pg: PlaceGraph, path, heads: list, out: dict, p: int) -> None:
    """Pair ``p``'s headings, turns, length and intersections crossed, into ``out``."""
    out["departure"][p] = heads[0]
    out["arrival"][p] = heads[-1]
    turns = wrap_degrees(np.diff(heads)) if len(heads) > 1 else np.zeros(0)
    out["net_interior"][p] = float(turns.sum())
    out["n_turns"][p] = float((np.abs(turns) > 45).sum())
    length = sum(g.edges[a, b]["length"] for a, b in zip(path, path[1:]))
    out["length"][p] = min(length, 60.0) / 10.0
    out["len_lt5" if length < 5 else "len_5_15" if length < 15 else "len_15_30" if length < 30 else "len_ge30"][p] = 1.0
    ends = {pg.cluster_of.get(path[0], -1), pg.cluster_of.get(path[-1], -1)}
    crossed = {pg.cluster_of[m] for m in path[1:-1] if m in pg.cluster_of} - ends - {-1}
    out["inter"][p] = min(len(crossed), 6) / 3.0
    out[f"inter_{min(len(crossed), 3)}" if len(crossed) < 3 else "inter_3p"][p] = 1.0


def _doors_passed(g, path, doors_at: dict, door_xy: dict) -> dict:
    """How many doors the path's interior nodes pass on the left, on the right and straight through."""
    passed = {"left": 0, "right": 0, "ahead": 0}
    for i in range(1, len(path) - 1):
        h = edge_heading(g, path[i - 1], path[i + 1])
        for k in doors_at.get(path[i], ()):
            x, y = door_xy[k]
            passed[side_of(h, x - g.nodes[path[i]]["x"], y - g.nodes[path[i]]["y"])] += 1
    return passed


def _path_end(g, place, path, heads: list, passed: dict, door_xy: dict, out: dict, p: int) -> None:
    """What pair ``p`` ends at: the kind of place, the side of the door it ends at and the door's ordinal among
    those passed on that side, into ``out``."""
    out["to_intersection"][p] = float(place.intersection)
    out["to_door"][p] = float(bool(place.doors))
    out["to_end"][p] = float(place.end)
    out["to_open"][p] = float(place.open_area)
    if place.doors:
        last = path[-1]
        sides = []
        for k in sorted(
            place.doors, key=lambda k: np.hypot(door_xy[k][0] - g.nodes[last]["x"], door_xy[k][1] - g.nodes[last]["y"])
        ):
            x, y = door_xy[k]
            sides.append(side_of(heads[-1], x - g.nodes[last]["x"], y - g.nodes[last]["y"]))
        for s in set(sides):
            out[f"door_end_{s}"][p] = 1.0
        nth = passed[sides[0]] + 1
        out["door_nth_1" if nth == 1 else "door_nth_2" if nth == 2 else "door_nth_3p"][p] = 1.0


def _visibility(env, sight: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(nearness of each object seen from each roadmap node, near mask, distances)."""
    floor = env.floor
    g = env.graph
    nodes = list(g)
    O = len(floor.objects)
    xy = np.array([[g.nodes[n]["x"], g.nodes[n]["y"]] for n in nodes]).reshape(-1, 2)
    oxy = np.array([t.centroid for t in floor.objects]).reshape(-1, 2)
    dist = (
        np.hypot(xy[:, None, 0] - oxy[None, :, 0], xy[:, None, 1] - oxy[None, :, 1]) if O else np.zeros((len(nodes), 0))
    )
    vis = np.zeros((len(nodes), O))
    for i, n in enumerate(nodes):
        for k in floor.seen_from(n, max_range=sight):
            vis[i, k] = max(0.0, 1.0 - dist[i, k] / (2.0 * sight))
    near = (vis > 0) & (dist <= NEAR_M)
    return vis, near, dist
