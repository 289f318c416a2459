"""Decoding a whole direction over a known floor map: a global, learned chain over (SDC, place, heading).

Kollar et al. (2010)'s *global inference* -- choose the path through the known map and the alignment of SDCs to its
segments that together maximise a score -- with the CRF paper's map-constrained decoding (Algorithm 4.1) lifted
from chunk labels to SDCs, and weights learned instead of set by hand.

**States** are ``(place, facing)``: the places of :func:`routekit.backend.stata_places.place_graph`
(intersections, doors, dead ends, region anchors, open areas) and, at each, the headings along its roadmap edges,
either way. **Transitions**: SDC ``k`` either *stays* (keeps or turns to another heading at the same place: "turn
left", "with your back to the windows") or *moves* along the shortest roadmap path to another place, arriving
facing along the path's last edge. The start place is the start region's anchor; the start heading is decoded
jointly (every heading at the start is a start state, scored by what the SDCs say).

**Score** of a transition for SDC ``k``: ``phi(t, k) . (w_0 + sum_{i in I_k} w_i)`` -- every feature crossed with
the SDC's active indicators ``I_k`` (its verb, spatial-relation and cue words as
:meth:`routekit.follow.features.SdcWords.indicators` gives them, seen at least twice in training, plus ``first``,
``last`` and ``no-landmark``), the shape of the imitation-learning paper's phi (Section III-C). ``phi`` has:

- geometry of the transition (:data:`GEOMETRY`): stay / turn in place left, right or back; length (metres / 10,
  and four bins); the departure turn against the facing and the arrival heading against it (ahead, left, right,
  back); the signed sum of turns and the number of turns over 45 degrees; intersections passed (distinct
  intersection clusters among the path's interior nodes; one-hot 0 / 1 / 2 / 3+); doors passed on the left, on the
  right, walked through; what the segment ends at (intersection, door, dead end, region, open area), the side of
  the door it ends at and its ordinal among the doors on that side ("the second door on the right");
- the landmark against the segment (:data:`LANDMARK`): grounding at the end place (the best object seen from it,
  within ``sight`` metres along the line of sight, by WordNet similarity times nearness), near the end (3 m),
  along the path (past, through), in front of and behind the arrival facing ("towards", "with your back to"), how
  much nearer the segment brings the nearest grounding object, and the same at the end and along the path with
  the learned word -> object-tag lexicon instead of WordNet.

**Decoding** is exact Viterbi over the chain (:func:`viterbi`), or the k best paths by list Viterbi
(:func:`kbest`); ``final`` restricts the last state (the goal region, in training).

**Learning** (:class:`GlobalDecoder`): by default (``learner="marginal"``, issue 33) the alignment is summed over
rather than maximised: stochastic gradient ascent on ``log p(goal | words) = log Z_goal - log Z``
(:mod:`routekit.follow.stata_marginal`), from the prior with an L2 penalty toward it. With ``learner="perceptron"``:
an averaged latent structured perceptron (Collins 2002; the latent
alignment as in Liang et al. 2006's bridging updates): on each training direction the *target* is the
best-scoring path under the current weights that ends in the goal region, the *prediction* the best path with a
margin (a cost of 1 on ending more than ``success_radius`` from the goal: loss-augmented decoding); a difference
updates the weights by ``phi(target) - phi(prediction)``. Two stages: the first learns with WordNet grounding only;
the word -> object-tag lexicon is then counted from the first stage's target alignments (landmark words against the
tags of the objects seen at each aligned segment's end, normalised PMI, as ``backend/sail_grounded.py`` learns
SAIL's), and the second stage learns again with both. Everything it fits reads the training directions only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import networkx as nx
import numpy as np

from routekit.backend.stata_places import PlaceGraph, place_graph, region_anchor, side_of

from .stata_marginal import LANDMARK_ORDER, goal_gradient

__all__ = [
    "goal_alignment",
    "object_scores",
    "GEOMETRY",
    "LANDMARK",
    "FEATURES",
    "DecoderSpace",
    "Decoded",
    "Grounding",
    "decoder_space",
    "viterbi_step",
    "sdc_inputs",
    "grounding",
    "landmark_columns",
    "transition_features",
    "transition_scores",
    "viterbi",
    "kbest",
    "GlobalDecoder",
    "learn_lexicon",
]

GEOMETRY = (
    "bias",
    "stay",
    "turn_left",
    "turn_right",
    "turn_back",
    "move",
    "length",
    "len_lt5",
    "len_5_15",
    "len_15_30",
    "len_ge30",
    "dep_ahead",
    "dep_left",
    "dep_right",
    "dep_back",
    "fin_ahead",
    "fin_left",
    "fin_right",
    "fin_behind",
    "net_turn",
    "n_turns",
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
LANDMARK = ("lm_end", "lm_near", "lm_along", "lm_ahead", "lm_behind", "lm_towards", "lex_end", "lex_along")
FEATURES = GEOMETRY + LANDMARK
assert LANDMARK == LANDMARK_ORDER, "stata_marginal.expected_features fills the landmark block in this order"
_G = {n: k for k, n in enumerate(GEOMETRY)}
NEAR_M = 3.0
"""Metres within which an object counts as *near* a place (``lm_near``)."""


def _wrap(a):
    return (np.asarray(a, dtype=float) + 180.0) % 360.0 - 180.0


def _heading(g, a, b) -> float:
    return math.degrees(math.atan2(g.nodes[b]["y"] - g.nodes[a]["y"], g.nodes[b]["x"] - g.nodes[a]["x"])) % 360.0


def _quadrant(rel) -> np.ndarray:
    """One-hot (ahead, left, right, back) of relative angles (degrees), the side rule of the office labels."""
    a = _wrap(rel)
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
    """The :class:`DecoderSpace` of a :class:`~routekit.follow.stata_environment.StataEnvironment`.

    Parameters
    ----------
    env : StataEnvironment
    places : PlaceGraph, optional
        Default :func:`~routekit.backend.stata_places.place_graph` of ``env.floor`` with ``regions=False``: no
        region shapes a place, a candidate end or a feature.
    sight : float, default 10.0
        Metres an object can be seen from (along the line of sight on the grid).
    max_move : float, optional
        Longest move of one SDC (metres; default unlimited).
    starts : sequence of str, optional
        Regions a direction may start in (default: every region of the floor). Each one's anchor
        (:func:`~routekit.backend.stata_places.region_anchor`) that is not already a place becomes a *start-only*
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
    pidx = {n: k for k, n in enumerate(nodes)}
    # states: (place, facing) with the facings along the place's edges, both ways, merged within 20 degrees
    st_place, st_head = [], []
    heads_of = {}
    for k, n in enumerate(nodes):
        hs = []
        for v in g.adj[n]:
            for h in (_heading(g, n, v), (_heading(g, n, v) + 180.0) % 360.0):
                if all(abs(float(_wrap(h - x))) > 20.0 for x in hs):
                    hs.append(h)
        hs = hs or [0.0]
        heads_of[n] = (len(st_place), np.array(hs))
        st_place += [k] * len(hs)
        st_head += hs
    st_place, st_head = np.array(st_place), np.array(st_head)

    def state_of(n, h):
        first, hs = heads_of[n]
        return first + int(np.argmin(np.abs(_wrap(hs - h))))

    # pairs: the shortest roadmap path between every two places
    pair_src, pair_dst, pair_nodes = [], [], []
    for a in nodes:
        lengths, paths = nx.single_source_dijkstra(g, a, weight="length")
        for b in nodes[:n_ends]:
            if b != a and b in paths and (max_move is None or lengths[b] <= max_move):
                pair_src.append(pidx[a])
                pair_dst.append(pidx[b])
                pair_nodes.append(tuple(paths[b]))
    node_index = {n: i for i, n in enumerate(g)}
    pf = _pair_features(env, pg, pair_nodes, nodes, pair_dst)
    # transitions: stays (every facing at the same place) and moves (every pair from the state's place)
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
            dst.append(state_of(nodes[pair_dst[p]], pf["arrival"][p]))
            pair.append(p)
    src, dst, pair = np.array(src), np.array(dst), np.array(pair)
    G = np.zeros((len(src), len(GEOMETRY)))
    G[:, _G["bias"]] = 1.0
    stay = pair < 0
    rel_turn = _wrap(st_head[dst] - st_head[src])
    q = _quadrant(rel_turn)
    G[stay, _G["stay"]] = q[stay, 0]
    G[stay, _G["turn_left"]] = q[stay, 1]
    G[stay, _G["turn_right"]] = q[stay, 2]
    G[stay, _G["turn_back"]] = q[stay, 3]
    mv = ~stay
    pm = pair[mv]
    G[mv, _G["move"]] = 1.0
    dep = _wrap(pf["departure"][pm] - st_head[src[mv]])
    fin = _wrap(pf["arrival"][pm] - st_head[src[mv]])
    G[np.ix_(mv, [_G[c] for c in ("dep_ahead", "dep_left", "dep_right", "dep_back")])] = _quadrant(dep)
    G[np.ix_(mv, [_G[c] for c in ("fin_ahead", "fin_left", "fin_right", "fin_behind")])] = _quadrant(fin)
    G[mv, _G["net_turn"]] = np.clip((dep + pf["net_interior"][pm]) / 90.0, -4, 4) / 4.0
    G[mv, _G["n_turns"]] = np.minimum(pf["n_turns"][pm] + (np.abs(dep) > 45), 6) / 3.0
    for c in (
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
    ):
        G[mv, _G[c]] = pf[c][pm]
    # interior roadmap nodes of each pair, for the along-the-path landmark terms (the start node stands in for
    # a path with no interior node)
    ptr, idx = [0], []
    for nodes_p in pair_nodes:
        inner = nodes_p[1:-1] or nodes_p[:1]
        idx += [node_index[n] for n in inner]
        ptr.append(len(idx))
    vis, near, dist = _visibility(env, sight)
    # per state: the nearness of the objects in front of (within 45 degrees) and behind (135 or more) its facing
    state_node = np.array([node_index[nodes[a]] for a in st_place], dtype=np.int64)
    oxy = np.array([t.centroid for t in floor.objects]).reshape(-1, 2)
    bearing = np.degrees(
        np.arctan2(oxy[None, :, 1] - env.xy[state_node][:, None, 1], oxy[None, :, 0] - env.xy[state_node][:, None, 0])
    )
    rel = np.abs(_wrap(bearing - st_head[:, None]))
    front = np.where(rel <= 45, vis[state_node], 0.0)
    back = np.where(rel >= 135, vis[state_node], 0.0)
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


def _pair_features(env, pg: PlaceGraph, pair_nodes, nodes, pair_dst) -> dict:
    """Per pair (path between two places): departure and arrival headings and the geometry columns that do not
    depend on the facing."""
    g = env.graph
    floor = env.floor
    n = len(pair_nodes)
    out = {
        c: np.zeros(n)
        for c in (
            "departure",
            "arrival",
            "net_interior",
            "n_turns",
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
    }
    door_xy = {k: floor.objects[k].centroid for k in pg.door_node}
    doors_at: dict[str, list[int]] = {}
    for k, node in pg.door_node.items():
        doors_at.setdefault(node, []).append(k)
    for p, path in enumerate(pair_nodes):
        heads = [_heading(g, a, b) for a, b in zip(path, path[1:])]
        out["departure"][p] = heads[0]
        out["arrival"][p] = heads[-1]
        turns = _wrap(np.diff(heads)) if len(heads) > 1 else np.zeros(0)
        out["net_interior"][p] = float(turns.sum())
        out["n_turns"][p] = float((np.abs(turns) > 45).sum())
        length = sum(g.edges[a, b]["length"] for a, b in zip(path, path[1:]))
        out["length"][p] = min(length, 60.0) / 10.0
        out["len_lt5" if length < 5 else "len_5_15" if length < 15 else "len_15_30" if length < 30 else "len_ge30"][
            p
        ] = 1.0
        ends = {pg.cluster_of.get(path[0], -1), pg.cluster_of.get(path[-1], -1)}
        crossed = {pg.cluster_of[m] for m in path[1:-1] if m in pg.cluster_of} - ends - {-1}
        out["inter"][p] = min(len(crossed), 6) / 3.0
        out[f"inter_{min(len(crossed), 3)}" if len(crossed) < 3 else "inter_3p"][p] = 1.0
        passed = {"left": 0, "right": 0, "ahead": 0}
        for i in range(1, len(path) - 1):
            h = _heading(g, path[i - 1], path[i + 1])
            for k in doors_at.get(path[i], ()):
                x, y = door_xy[k]
                passed[side_of(h, x - g.nodes[path[i]]["x"], y - g.nodes[path[i]]["y"])] += 1
        out["doors_left"][p] = min(passed["left"], 6) / 3.0
        out["doors_right"][p] = min(passed["right"], 6) / 3.0
        out["doors_through"][p] = min(passed["ahead"], 6) / 3.0
        place = pg.places[nodes[pair_dst[p]]]
        out["to_intersection"][p] = float(place.intersection)
        out["to_door"][p] = float(bool(place.doors))
        out["to_end"][p] = float(place.end)
        out["to_open"][p] = float(place.open_area)
        if place.doors:
            last = path[-1]
            sides = []
            for k in sorted(
                place.doors,
                key=lambda k: np.hypot(door_xy[k][0] - g.nodes[last]["x"], door_xy[k][1] - g.nodes[last]["y"]),
            ):
                x, y = door_xy[k]
                sides.append(side_of(heads[-1], x - g.nodes[last]["x"], y - g.nodes[last]["y"]))
            for s in set(sides):
                out[f"door_end_{s}"][p] = 1.0
            nth = passed[sides[0]] + 1
            out["door_nth_1" if nth == 1 else "door_nth_2" if nth == 2 else "door_nth_3p"][p] = 1.0
    return out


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


# ---------------------------------------------------------------------------------------------------------------
# per-direction inputs


@dataclass(frozen=True)
class SdcInput:
    """What the decoder reads of one SDC: its indicator keys and its landmark's content words."""

    indicators: tuple[str, ...]
    landmark: tuple[str, ...]


def sdc_inputs(sdcs) -> list[SdcInput]:
    """:class:`SdcInput` of each SDC (indicators of :meth:`~routekit.follow.features.SdcWords.indicators`, plus
    ``first``, ``last`` and ``nolm``)."""
    from .features import sdc_words
    from .lexical import content_words

    out = []
    for k, s in enumerate(sdcs):
        w = sdc_words(s)
        lm = tuple(content_words(list(w.landmark)))
        keys = list(w.indicators())
        if k == 0:
            keys.append("first")
        if k == len(sdcs) - 1:
            keys.append("last")
        if not lm:
            keys.append("nolm")
        out.append(SdcInput(tuple(sorted(set(keys))), lm))
    return out


def _object_grounding(space: DecoderSpace, words: Sequence[str], similarity) -> np.ndarray:
    """Per object: how well the landmark words name it, in [0, 1]: 1 for a shared lemma, else Wu-Palmer
    similarity rescaled from [0.6, 1] to [0, 1] (unrelated nouns score about 0.3-0.6)."""
    if not words:
        return np.zeros(len(space.object_names))
    out = np.zeros(len(space.object_names))
    for k, name in enumerate(space.object_names):
        s = similarity(tuple(words), name)
        out[k] = max(s[1], min(1.0, max(0.0, (s[3] - 0.6) / 0.4)))
    return out


def _lexicon_grounding(space: DecoderSpace, words: Sequence[str], lexicon: dict | None) -> np.ndarray:
    out = np.zeros(len(space.object_names))
    if not words or not lexicon:
        return out
    for k, name in enumerate(space.object_names):
        out[k] = max((lexicon.get((w, name.lower()), 0.0) for w in words), default=0.0)
    return out


@dataclass(frozen=True, eq=False)
class Grounding:
    """One SDC's landmark against the floor, compactly: per roadmap node the best grounding seen (WordNet, near,
    lexicon), the metres to the nearest strongly grounding object; per state the best in front and behind; per
    pair the best along the path. :func:`landmark_columns` spreads it over the transitions."""

    node_g: np.ndarray
    node_near: np.ndarray
    node_lex: np.ndarray
    d_near: np.ndarray
    front: np.ndarray
    back: np.ndarray
    along: np.ndarray
    along_lex: np.ndarray


def object_scores(space: DecoderSpace, inp: SdcInput, *, similarity, lexicon: dict | None = None):
    """Per object of the floor, how well the SDC's landmark words name it: ``(WordNet grounding, lexicon
    association)``, each in [0, 1] (:func:`grounding` spreads them over the floor)."""
    return _object_grounding(space, inp.landmark, similarity), _lexicon_grounding(space, inp.landmark, lexicon)


def grounding(
    space: DecoderSpace,
    inp: SdcInput,
    *,
    similarity,
    lexicon: dict | None = None,
    objects: np.ndarray | None = None,
    scores: tuple | None = None,
) -> Grounding | None:
    """The :class:`Grounding` of one SDC's landmark words (None without landmark words); with ``objects`` (a
    boolean mask over the floor's objects) only those objects ground -- the ones perceived so far, in an unknown
    map. ``scores`` passes :func:`object_scores`' result when the caller has it."""
    if not inp.landmark:
        return None
    ground, lex = scores if scores is not None else object_scores(space, inp, similarity=similarity, lexicon=lexicon)
    if objects is not None:
        ground, lex = ground * objects, lex * objects
    N = space.vis.shape[0]
    if not ground.size:
        z = np.zeros(N)
        return Grounding(
            z,
            z,
            z,
            np.full(N, 30.0),
            np.zeros(space.n_states),
            np.zeros(space.n_states),
            np.zeros(len(space.pair_nodes)),
            np.zeros(len(space.pair_nodes)),
        )
    node_g = (space.vis * ground[None, :]).max(axis=1)
    node_near = (space.near * ground[None, :]).max(axis=1)
    node_lex = (space.vis * lex[None, :]).max(axis=1)
    strong = ground >= 0.5
    d_near = np.where(strong[None, :], space.dist, np.inf).min(axis=1) if strong.any() else np.full(N, np.inf)
    if space.interior_idx.size:
        along = np.maximum.reduceat(node_g[space.interior_idx], space.interior_ptr[:-1])
        along_lex = np.maximum.reduceat(node_lex[space.interior_idx], space.interior_ptr[:-1])
    else:
        along = along_lex = np.zeros(len(space.pair_nodes))
    return Grounding(
        node_g,
        node_near,
        node_lex,
        np.minimum(d_near, 30.0),
        (space.front * ground[None, :]).max(axis=1),
        (space.back * ground[None, :]).max(axis=1),
        along,
        along_lex,
    )


def landmark_columns(space: DecoderSpace, gr: Grounding | None, t: np.ndarray | None = None) -> np.ndarray:
    """The :data:`LANDMARK` columns of transitions ``t`` (default all): ``(len(t), len(LANDMARK))``."""
    t = np.arange(len(space.src)) if t is None else np.asarray(t, dtype=np.int64)
    L = np.zeros((len(t), len(LANDMARK)))
    if gr is None:
        return L
    src_node = space.state_node[space.src[t]]
    dst_node = space.state_node[space.dst[t]]
    L[:, 0] = gr.node_g[dst_node]
    L[:, 1] = gr.node_near[dst_node]
    L[:, 6] = gr.node_lex[dst_node]
    pair = space.pair[t]
    mv = pair >= 0
    L[mv, 2] = gr.along[pair[mv]]
    L[mv, 7] = gr.along_lex[pair[mv]]
    L[:, 3] = gr.front[space.dst[t]]
    L[:, 4] = gr.back[space.dst[t]]
    L[:, 5] = np.clip((gr.d_near[src_node] - gr.d_near[dst_node]) / 10.0, -1.5, 1.5)
    return L


def transition_features(space: DecoderSpace, inp: SdcInput, *, similarity, lexicon: dict | None = None) -> np.ndarray:
    """``phi`` of every transition for one SDC: ``(T, len(FEATURES))`` (module docstring)."""
    gr = grounding(space, inp, similarity=similarity, lexicon=lexicon)
    return np.hstack([space.G, landmark_columns(space, gr)])


def transition_scores(space: DecoderSpace, gr: Grounding | None, u: np.ndarray) -> np.ndarray:
    """``phi . u`` for every transition without building phi (the same sums as
    ``transition_features(...) @ u``, gathered per state and per pair)."""
    out = space.G @ u[: len(GEOMETRY)]
    if gr is None:
        return out
    lu = u[len(GEOMETRY) :]
    state = (
        (lu[0] * gr.node_g + lu[1] * gr.node_near + lu[6] * gr.node_lex)[space.state_node]
        + lu[3] * gr.front
        + lu[4] * gr.back
    )
    pair = np.append(lu[2] * gr.along + lu[7] * gr.along_lex, 0.0)  # index -1: a stay
    d = gr.d_near[space.state_node]
    return out + state[space.dst] + pair[space.pair] + lu[5] * np.clip((d[space.src] - d[space.dst]) / 10.0, -1.5, 1.5)


# ---------------------------------------------------------------------------------------------------------------
# decoding


@dataclass(frozen=True)
class Decoded:
    """One decoded path: the transitions chosen (one per SDC), their states, the score, and per SDC its segment
    of roadmap nodes."""

    score: float
    start_state: int
    transitions: tuple[int, ...]
    states: tuple[int, ...]
    segments: tuple[tuple[str, ...], ...]
    start: str
    start_heading: float
    end: str


def _decoded(space: DecoderSpace, score: float, transitions: Sequence[int]) -> Decoded:
    transitions = tuple(int(t) for t in transitions)
    states = tuple(int(space.dst[t]) for t in transitions)
    s0 = int(space.src[transitions[0]])
    return Decoded(
        float(score),
        s0,
        transitions,
        states,
        tuple(space.path_of(t) for t in transitions),
        space.place_of_state(s0),
        float(space.state_heading[s0]),
        space.place_of_state(states[-1]),
    )


def _forward(space: DecoderSpace, scores: Sequence[np.ndarray], start_states: Sequence[int]):
    """Viterbi's forward pass: the best score into every state after the last SDC and each step's back-pointers
    (the transition that reached each state; ties to the lower transition index)."""
    V = np.full(space.n_states, -np.inf)
    V[np.asarray(start_states, dtype=np.int64)] = 0.0
    backs = []
    for sc in scores:
        V, arg = viterbi_step(space, V, sc)
        backs.append(arg)
    return V, backs


def viterbi_step(space: DecoderSpace, V: np.ndarray, sc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One SDC of Viterbi's forward pass: from the best score ``V`` into every state, the best score into every
    state after a transition scored ``sc`` and the transition that reached it (-1 for none; ties to the lower
    transition index)."""
    S = space.n_states
    order, starts, counts = space.order, space.group_start, space.dst_counts
    nonempty = counts > 0
    cand = (V[space.src] + sc)[order]
    best = np.full(S, -np.inf)
    best[nonempty] = np.maximum.reduceat(cand, starts[nonempty])
    arg = np.full(S, -1, dtype=np.int64)
    hit = np.flatnonzero(np.isfinite(cand) & (cand == np.repeat(best, counts)))
    grp, first = np.unique(space.dst[order[hit]], return_index=True)
    arg[grp] = order[hit[first]]
    return best, arg


def _backtrack(space: DecoderSpace, V, backs, s: int) -> Decoded:
    path = []
    end = s
    for arg in reversed(backs):
        t = int(arg[s])
        path.append(t)
        s = int(space.src[t])
    path.reverse()
    return _decoded(space, float(V[end]), path)


def _best_end(space: DecoderSpace, scores: Sequence[np.ndarray], start_states) -> int:
    """The end state of the best path (Viterbi's forward pass only)."""
    V = np.full(space.n_states, -np.inf)
    V[np.asarray(start_states, dtype=np.int64)] = 0.0
    for sc in scores:
        V, _ = viterbi_step(space, V, sc)
    return int(np.argmax(V))


def _best(V, final=None, final_bonus=None) -> int:
    total = V if final_bonus is None else V + final_bonus
    if final is not None:
        total = np.where(final, total, -np.inf)
    s = int(np.argmax(total))
    if not np.isfinite(total[s]):
        raise ValueError("no path reaches the final states")
    return s


def viterbi(
    space: DecoderSpace,
    scores: Sequence[np.ndarray],
    start_states: Sequence[int],
    *,
    final: np.ndarray | None = None,
    final_bonus: np.ndarray | None = None,
) -> Decoded:
    """The best path: ``scores[k][t]`` is transition ``t``'s score for SDC ``k``; the path starts in one of
    ``start_states`` (each at no cost) and, with ``final`` (a boolean mask over states), ends in one of those;
    ``final_bonus`` (per state) is added at the end (loss-augmented decoding; the returned score leaves it out).
    Ties go to the lower index."""
    V, backs = _forward(space, scores, start_states)
    return _backtrack(space, V, backs, _best(V, final, final_bonus))


def kbest(
    space: DecoderSpace,
    scores: Sequence[np.ndarray],
    start_states: Sequence[int],
    k: int,
    *,
    final: np.ndarray | None = None,
) -> list[Decoded]:
    """The ``k`` best paths (list Viterbi: the ``k`` best partial paths into every state after every SDC), best
    first; ties go to the lower transition indices."""
    S = space.n_states
    V = np.full((S, k), -np.inf)
    V[np.asarray(start_states, dtype=np.int64), 0] = 0.0
    backs = []
    for sc in scores:
        cand = V[space.src] + sc[:, None]  # (T, k)
        t_idx = np.repeat(np.arange(len(space.src)), k)
        r_idx = np.tile(np.arange(k), len(space.src))
        c = cand.ravel()
        d = space.dst[t_idx]
        keep = np.isfinite(c)
        c, d, t_idx, r_idx = c[keep], d[keep], t_idx[keep], r_idx[keep]
        o = np.lexsort((r_idx, t_idx, -c, d))
        c, d, t_idx, r_idx = c[o], d[o], t_idx[o], r_idx[o]
        first = np.searchsorted(d, np.arange(S))
        rank = np.arange(len(d)) - first[d]
        sel = rank < k
        newV = np.full((S, k), -np.inf)
        bt = np.full((S, k), -1, dtype=np.int64)
        br = np.full((S, k), -1, dtype=np.int64)
        newV[d[sel], rank[sel]] = c[sel]
        bt[d[sel], rank[sel]] = t_idx[sel]
        br[d[sel], rank[sel]] = r_idx[sel]
        backs.append((bt, br))
        V = newV
    flat = V.copy()
    if final is not None:
        flat[~final] = -np.inf
    cells = [(float(flat[s, r]), s, r) for s in range(S) for r in range(k) if np.isfinite(flat[s, r])]
    cells.sort(key=lambda x: (-x[0], x[1], x[2]))
    out = []
    for score, s, r in cells[:k]:
        path = []
        for bt, br in reversed(backs):
            t = int(bt[s, r])
            path.append(t)
            s, r = int(space.src[t]), int(br[s, r])
        path.reverse()
        out.append(_decoded(space, score, path))
    return out


# ---------------------------------------------------------------------------------------------------------------
# learning


def learn_lexicon(pairs: Sequence[tuple[Sequence[str], Sequence[str]]], *, min_count: int = 2) -> dict:
    """Word -> object-tag association from ``(landmark words, tags seen at the aligned segment's end)`` pairs:
    normalised PMI (``log p(w, t) / (p(w) p(t)) / -log p(w, t)``, clipped at 0) over co-occurrences seen at least
    ``min_count`` times; keys ``(word, tag)``.

    >>> lex = learn_lexicon([(["elevators"], ["elevator", "door"]), (["elevators"], ["elevator"]),
    ...                      (["kitchen"], ["door", "sink"]), (["kitchen"], ["sink", "door"])])
    >>> round(lex[("elevators", "elevator")], 2), ("elevators", "door") in lex
    (1.0, False)
    """
    from collections import Counter

    cw, ct, cwt = Counter(), Counter(), Counter()
    n = 0
    for words, tags in pairs:
        words, tags = set(words), set(t.lower() for t in tags)
        if not words or not tags:
            continue
        n += 1
        cw.update(words)
        ct.update(tags)
        cwt.update((w, t) for w in words for t in tags)
    out = {}
    for (w, t), c in cwt.items():
        if c < min_count:
            continue
        pwt, pw, pt = c / n, cw[w] / n, ct[t] / n
        if pwt >= 1.0:
            continue
        npmi = math.log(pwt / (pw * pt)) / -math.log(pwt)
        if npmi > 0:
            out[(w, t)] = round(min(1.0, npmi), 6)
    return out


PRIOR = {
    "": {
        "lm_end": 2.0,
        "lm_near": 1.0,
        "lm_along": 0.5,
        "lex_end": 1.0,
        "lex_along": 0.5,
        "length": -0.5,
        "n_turns": -0.3,
        "stay": 0.2,
        "dep_ahead": 0.5,
        "dep_back": -1.5,
        "fin_behind": -0.5,
        "turn_back": -1.0,
    },
    "v:start": {"stay": 2.0},
    "v:starting": {"stay": 2.0},
    "v:stand": {"stay": 2.0},
    "v:standing": {"stay": 2.0},
    "v:face": {"stay": 1.0, "turn_left": 1.0, "turn_right": 1.0, "turn_back": 1.0, "lm_ahead": 2.0},
    "v:facing": {"stay": 1.0, "turn_left": 1.0, "turn_right": 1.0, "turn_back": 1.0, "lm_ahead": 2.0},
    "r:behind": {"lm_behind": 2.0},
    "r:in": {"lm_near": 1.0},
    "r:into": {"lm_near": 1.0, "to_door": 0.5},
    "v:enter": {"to_door": 1.0},
    "v:turn": {"stay": -1.0, "dep_ahead": -1.0},
    "v:left": {"dep_left": 2.0, "turn_left": 2.0, "fin_left": 1.0},
    "r:left": {"dep_left": 2.0, "turn_left": 2.0, "fin_left": 1.0, "door_end_left": 1.0},
    "v:right": {"dep_right": 2.0, "turn_right": 2.0, "fin_right": 1.0},
    "r:right": {"dep_right": 2.0, "turn_right": 2.0, "fin_right": 1.0, "door_end_right": 1.0},
    "l:left": {"door_end_left": 1.5},
    "l:right": {"door_end_right": 1.5},
    "v:straight": {"dep_ahead": 1.0, "fin_ahead": 1.0},
    "r:straight": {"dep_ahead": 1.0, "fin_ahead": 1.0},
    "v:around": {"turn_back": 3.0, "dep_back": 2.5},
    "r:around": {"turn_back": 2.0, "dep_back": 1.5},
    "r:past": {"lm_along": 2.0, "lm_end": -1.0},
    "r:through": {"lm_along": 1.5, "doors_through": 1.0},
    "r:toward": {"lm_ahead": 2.0, "lm_towards": 2.0},
    "r:towards": {"lm_ahead": 2.0, "lm_towards": 2.0},
    "r:back": {"lm_behind": 3.0, "lm_end": -2.0, "stay": 1.0},
    "r:away": {"lm_behind": 2.0, "lm_towards": -2.0},
    "r:until": {"lm_near": 1.0},
    "r:to": {"lm_near": 1.0},
    "l:end": {"to_end": 2.0},
    "l:first": {"door_nth_1": 1.5, "inter_0": 0.5},
    "l:second": {"door_nth_2": 2.0, "inter_1": 1.0},
    "l:third": {"door_nth_3p": 2.0, "inter_2": 1.0},
    "nolm": {"lm_end": 0.0},
    "last": {"to_door": 0.5},
}
"""Prior weights, set from what the words mean before any figure was computed (not fitted): a landmark is
grounded where the segment ends (along it for *past* / *through*, behind for *with your back to*, in front for
*towards*), *left* / *right* match the turn and the door's side, ordinals count doors or intersections passed,
*end* a dead end, the last SDC ends at a named place, and long or winding segments cost a little. Learning starts
here (``GlobalDecoder(prior=True)``) and moves by ``rate`` per update."""


def prior_weights(vocabulary: dict) -> np.ndarray:
    """:data:`PRIOR` as a weight matrix over ``vocabulary`` (row 0: the base weights)."""
    W = np.zeros((1 + len(vocabulary), len(FEATURES)))
    col = {n: k for k, n in enumerate(FEATURES)}
    for key, row in PRIOR.items():
        r = 0 if key == "" else vocabulary.get(key)
        if r is None:
            continue
        for name, v in row.items():
            W[r, col[name]] += v
    return W


LEARNED = {
    "grounding": frozenset(LANDMARK)
    | {
        "stay",
        "turn_left",
        "turn_right",
        "turn_back",
        "dep_ahead",
        "dep_left",
        "dep_right",
        "dep_back",
        "fin_ahead",
        "fin_left",
        "fin_right",
        "fin_behind",
    },
    "landmark": frozenset(LANDMARK),
}
"""Columns a restricted learner may move (``learn``): ``grounding`` the landmark and turn columns, ``landmark``
the landmark columns alone; the rest keep their prior weights."""


@dataclass
class _Direction:
    inputs: list
    rows: list
    start_states: np.ndarray
    final: np.ndarray
    bonus: np.ndarray


class GlobalDecoder:
    """The learned global decoder (module docstring). ``fit`` returns self; fitted attributes end in ``_``.

    Parameters
    ----------
    epochs : int, default 2
        Passes over the training directions per stage.
    lexicon : bool, default True
        Learn the word -> object-tag lexicon (second stage); False keeps WordNet grounding alone.
    margin : float, default 1.0
        Cost added, in loss-augmented decoding, to ending more than ``success_radius`` from the goal region.
    min_count : int, default 2
        Indicator words seen fewer times in the training SDCs are dropped.
    prior : bool, default True
        Start from :data:`PRIOR` (else from zero).
    rate : float, default 0.1
        Step of each update (the perceptron's, or the marginal learner's gradient step).
    learn : str, default "grounding"
        Which columns learning moves: ``"all"``, or a key of :data:`LEARNED` (the rest keep the prior).
    seed : int, default 0
        Order of the training directions in each pass.
    learner : str, default "marginal"
        ``"marginal"``: stochastic gradient ascent on ``log p(goal | words)`` summed over alignments
        (:mod:`routekit.follow.stata_marginal`), with an L2 penalty toward the prior; ``"perceptron"``: the
        latent structured perceptron (hard EM) of issue 25.
    l2 : float, default 3.0
        The marginal learner's L2 strength toward the prior weights (per pass over the data).
    normalise : str, default "none"
        ``"factor"`` or ``"sdc"``: each factor's (or the whole) score as a log-probability over the transitions
        leaving a state. Tried in issue 33 and not adopted (docs/stata-decoder.md, "What was tried").
    learn_rows : str, default "all"
        ``"base"``: the marginal learner moves only the base row, never an indicator word's (tried, not adopted).

    The perceptron's defaults were chosen on the start split's five *training* routes alone (leave one of them out, train on
    the other four; ``docs/stata-decoder.md``): there, learning every column from the prior fell below the prior
    alone (14.7 against 21.3 % within 5 m), learning the landmark and turn columns rose above it (26.7 %).

    Attributes
    ----------
    vocabulary_ : dict
        Indicator key to row of ``weights_`` (row 0: the base weights).
    weights_ : ndarray of shape (1 + len(vocabulary_), len(FEATURES))
        Averaged weights.
    lexicon_ : dict
        ``(word, tag) -> association`` (empty without the lexicon stage).
    history_ : list of dict
        Per stage and pass: how many training directions the prediction (before the pass's updates) ended in the
        goal region.
    snapshots_ : list of ndarray
        The last stage's averaged weights after 0, 1, ... passes (:meth:`at_epoch`; 0 is the starting point).
    fitted_on_ : tuple of (str, str)
        The (start region, goal region) of every training direction, in order -- what a caller can check a
        fold's decoder against.
    """

    def __init__(
        self,
        *,
        epochs: int = 2,
        lexicon: bool = True,
        margin: float = 1.0,
        min_count: int = 2,
        prior: bool = True,
        rate: float = 0.1,
        learn: str = "grounding",
        seed: int = 0,
        learner: str = "marginal",
        l2: float = 3.0,
        normalise: str = "none",
        learn_rows: str = "all",
    ):
        self.learn_rows = learn_rows
        self.normalise = normalise
        self.learner = learner
        self.l2 = l2
        self.epochs = epochs
        self.learn = learn
        self.prior = prior
        self.rate = rate
        self.lexicon = lexicon
        self.margin = margin
        self.min_count = min_count
        self.seed = seed

    def get_params(self, deep: bool = True) -> dict:
        return {
            "epochs": self.epochs,
            "lexicon": self.lexicon,
            "margin": self.margin,
            "min_count": self.min_count,
            "prior": self.prior,
            "rate": self.rate,
            "learn": self.learn,
            "seed": self.seed,
            "learner": self.learner,
            "l2": self.l2,
            "normalise": self.normalise,
            "learn_rows": self.learn_rows,
        }

    # -- helpers ---------------------------------------------------------------------------------------------
    @staticmethod
    def _similarity():
        from .features import _similarity_scorer

        return _similarity_scorer().score

    @staticmethod
    def start_states(space: DecoderSpace, region: str) -> np.ndarray:
        """Every facing at the start region's anchor (the start heading is decoded)."""
        return space.states_at(space.start_place(region))

    @staticmethod
    def goal_states(space: DecoderSpace, region: str) -> np.ndarray:
        """Mask of the end states (:attr:`DecoderSpace.end_states`) whose place lies in the goal region (the
        nearest places when none does)."""
        d = np.array([space.env.region_distance(region, n) for n in space.place_nodes])
        ends = space.end_states
        d_end = np.where(ends, d[space.state_place], np.inf)
        return ends & (d_end <= d_end.min() + 1e-9)

    def _rows(self, inp: SdcInput) -> list[int]:
        return [0] + [self.vocabulary_[i] for i in inp.indicators if i in self.vocabulary_]

    def _groundings(self, space, inputs, lexicon, memo) -> list:
        sim = self._similarity()
        out = []
        for x in inputs:
            if x.landmark not in memo:
                memo[x.landmark] = grounding(space, x, similarity=sim, lexicon=lexicon)
            out.append(memo[x.landmark])
        return out

    def scores(self, space: DecoderSpace, inputs: Sequence[SdcInput], *, weights=None, groundings=None) -> list:
        """Each SDC's transition scores under the fitted (or the given) weights."""
        W = self.weights_ if weights is None else weights
        grs = groundings if groundings is not None else self._groundings(space, inputs, self.lexicon_, {})
        return [self._score(space, gr, W[self._rows(x)].sum(axis=0)) for x, gr in zip(inputs, grs)]

    def _score(self, space: DecoderSpace, gr, u: np.ndarray) -> np.ndarray:
        """One SDC's transition scores: ``phi . u``, or with ``normalise`` each factor (``"factor"``: the geometry
        and the landmark blocks apart) or the whole score (``"sdc"``) as a log-probability over the transitions
        leaving the same state, so that a factor without evidence among the candidates contributes nothing."""
        mode = getattr(self, "normalise", "none")
        total = transition_scores(space, gr, u)
        if mode == "none":
            return total
        from .stata_marginal import log_normalise_by_source

        if mode == "sdc":
            return log_normalise_by_source(space, total)
        geo = space.G @ u[: len(GEOMETRY)]
        return log_normalise_by_source(space, geo) + log_normalise_by_source(space, total - geo)

    def _phi_sum(self, space, grs, rows, transitions) -> np.ndarray:
        D = np.zeros_like(self._W)
        for gr, r, t in zip(grs, rows, transitions):
            D[r] += np.concatenate([space.G[t], landmark_columns(space, gr, [t])[0]])
        return D

    # -- fitting ---------------------------------------------------------------------------------------------
    def fit(self, space: DecoderSpace, directions: Sequence[tuple[Sequence, str, str]]) -> GlobalDecoder:
        """Learn from ``(sdcs, start region, goal region)`` training directions on one floor's space."""
        from collections import Counter

        inputs = [sdc_inputs(s) for s, _, _ in directions]
        self.fitted_on_ = tuple((a, b) for _, a, b in directions)
        counts = Counter(i for inp in inputs for x in inp for i in x.indicators)
        vocab = sorted(i for i, c in counts.items() if c >= self.min_count)
        self.vocabulary_ = {k: r + 1 for r, k in enumerate(vocab)}
        data = []
        for inp, (_, a, b) in zip(inputs, directions):
            if not inp:
                continue
            err = np.array([space.env.region_distance(b, n) for n in space.place_nodes])[space.state_place]
            data.append(
                _Direction(
                    inp,
                    [self._rows(x) for x in inp],
                    self.start_states(space, a),
                    self.goal_states(space, b),
                    self.margin * (err > space.env.success_radius),
                )
            )
        self.lexicon_ = {}
        self.history_ = []
        stages = 2 if self.lexicon else 1
        mask = np.ones(len(FEATURES))
        if self.learn != "all":
            mask[:] = [f in LEARNED[self.learn] for f in FEATURES]
        for stage in range(stages):
            memo: dict = {}
            if stage + 1 == stages:
                self.snapshots_ = [
                    prior_weights(self.vocabulary_) if self.prior else np.zeros((1 + len(vocab), len(FEATURES)))
                ]
            grs_of = [self._groundings(space, d.inputs, self.lexicon_, memo) for d in data]
            self._W = W = prior_weights(self.vocabulary_) if self.prior else np.zeros((1 + len(vocab), len(FEATURES)))
            total = np.zeros_like(W)
            steps = 0
            rng = np.random.default_rng(self.seed)
            W0 = W.copy()
            for epoch in range(self.epochs):
                reached = 0
                loglik = 0.0
                for j in rng.permutation(len(data)):
                    d, grs = data[j], grs_of[j]
                    sc = [self._score(space, gr, W[r].sum(axis=0)) for gr, r in zip(grs, d.rows)]
                    if self.learner == "marginal":
                        lp, grads = goal_gradient(space, sc, grs, d.start_states, d.final)
                        loglik += lp
                        reached += bool(d.final[_best_end(space, sc, d.start_states)])
                        for r, gk in zip(d.rows, grads):
                            W[r[:1] if self.learn_rows == "base" else r] += self.rate * mask * gk
                        W -= (self.rate * self.l2 / len(data)) * mask * (W - W0)
                        total += W
                        steps += 1
                        continue
                    V, backs = _forward(space, sc, d.start_states)
                    pred = _backtrack(space, V, backs, _best(V, final_bonus=d.bonus))
                    target = _backtrack(space, V, backs, _best(V, final=d.final))
                    reached += bool(d.final[pred.states[-1]])
                    if pred.transitions != target.transitions:
                        W += (
                            self.rate
                            * mask
                            * (
                                self._phi_sum(space, grs, d.rows, target.transitions)
                                - self._phi_sum(space, grs, d.rows, pred.transitions)
                            )
                        )
                    total += W
                    steps += 1
                self.history_.append(
                    {
                        "stage": stage,
                        "epoch": epoch,
                        "reached": reached,
                        "n": len(data),
                        **({"log_likelihood": round(loglik, 4)} if self.learner == "marginal" else {}),
                    }
                )
                if stage + 1 == stages:
                    self.snapshots_.append(total / steps)
            self.weights_ = total / steps if steps else W.copy()
            if stage + 1 < stages:
                self.lexicon_ = learn_lexicon(self._aligned_tags(space, data, grs_of))
        del self._W
        return self

    def _aligned_tags(self, space, data, grs_of) -> list:
        """(landmark words, tags of the objects seen at the segment's end) along each training direction's best
        alignment that ends in the goal region."""
        pairs = []
        for d, grs in zip(data, grs_of):
            sc = [self._score(space, gr, self.weights_[r].sum(axis=0)) for gr, r in zip(grs, d.rows)]
            target = viterbi(space, sc, d.start_states, final=d.final)
            for x, s in zip(d.inputs, target.states):
                if x.landmark:
                    node = int(space.state_node[s])
                    pairs.append((x.landmark, [space.object_names[o] for o in np.flatnonzero(space.vis[node] > 0)]))
        return pairs

    def to_json(self) -> dict:
        """The fitted decoder as plain JSON (parameters, vocabulary, weights, lexicon); :meth:`from_json` reads it.
        Nothing in it names a floor: no region, object instance or coordinate (``fitted_on_`` stays in memory)."""
        return {
            "params": self.get_params(),
            "vocabulary": dict(self.vocabulary_),
            "weights": [[float(x) for x in row] for row in self.weights_],
            "lexicon": [[w, t, float(v)] for (w, t), v in sorted(self.lexicon_.items())],
        }

    @classmethod
    def from_json(cls, doc: dict) -> GlobalDecoder:
        """A fitted decoder from :meth:`to_json`'s output (``KeyError`` / ``ValueError`` on a malformed one)."""
        out = cls(**doc["params"])
        out.vocabulary_ = {str(k): int(v) for k, v in doc["vocabulary"].items()}
        out.weights_ = np.asarray(doc["weights"], dtype=float).reshape(1 + len(out.vocabulary_), len(FEATURES))
        out.lexicon_ = {(str(w), str(t)): float(v) for w, t, v in doc["lexicon"]}
        out.fitted_on_ = tuple(tuple(p) for p in doc.get("fitted_on", ()))
        out.history_, out.snapshots_ = [], [out.weights_]
        return out

    def at_epoch(self, epochs: int) -> GlobalDecoder:
        """A copy whose weights are the last stage's averaged weights after ``epochs`` passes (0: the prior)."""
        import copy

        out = copy.copy(self)
        out.weights_ = self.snapshots_[min(epochs, len(self.snapshots_) - 1)]
        out.epochs = min(epochs, len(self.snapshots_) - 1)
        return out

    def decode_at_epochs(
        self, space: DecoderSpace, sdcs: Sequence, start_region: str, epochs: Sequence[int]
    ) -> list[str]:
        """The end place of the best path after each number of passes in ``epochs`` (as :meth:`at_epoch` then
        :meth:`decode`, grounding the landmarks once)."""
        inputs = sdc_inputs(sdcs)
        starts = self.start_states(space, start_region)
        if not inputs:
            return [space.place_of_state(int(starts[0]))] * len(epochs)
        grs = self._groundings(space, inputs, self.lexicon_, {})
        return [
            viterbi(space, self.scores(space, inputs, weights=self.at_epoch(e).weights_, groundings=grs), starts).end
            for e in epochs
        ]

    def prior_decoder(self) -> GlobalDecoder:
        """A copy that has learned nothing: the prior weights (:data:`PRIOR` over the fitted vocabulary) and no
        lexicon, so WordNet alone grounds the landmarks (the ``global-decoder+prior`` row)."""
        import copy

        out = copy.copy(self)
        out.weights_ = prior_weights(self.vocabulary_)
        out.lexicon_ = {}
        out.snapshots_ = [out.weights_]
        return out

    def grounded_objects(
        self, space: DecoderSpace, sdcs: Sequence, decoded: Decoded, *, threshold: float = 0.5
    ) -> list[tuple[int, ...]]:
        """Per SDC of a decode, the objects (indices into the floor's objects) its landmark words ground on at the
        segment's end or along it: seen from the end place (or a node of the path for a move) and naming the
        landmark at least ``threshold`` (WordNet grounding), best first; ``()`` for an SDC without a landmark."""
        inputs = sdc_inputs(sdcs)
        sim = self._similarity()
        node_index = {n: i for i, n in enumerate(space.env.graph)}
        out = []
        for x, t in zip(inputs, decoded.transitions):
            if not x.landmark:
                out.append(())
                continue
            ground, _ = object_scores(space, x, similarity=sim, lexicon=self.lexicon_)
            nodes = [int(space.state_node[space.dst[t]])]
            nodes += [node_index[n] for n in space.path_of(t)]
            seen = (space.vis[nodes] > 0).any(axis=0)
            score = np.where(seen, ground, 0.0)
            hits = np.flatnonzero(score >= threshold)
            out.append(tuple(int(o) for o in hits[np.argsort(-score[hits], kind="stable")]))
        return out

    # -- decoding --------------------------------------------------------------------------------------------
    def decode(
        self, space: DecoderSpace, sdcs: Sequence, start_region: str, *, k: int = 1, heading: float | None = None
    ):
        """The best path (``k == 1``) or the ``k`` best (a list) for a direction from a start region; with
        ``heading`` (degrees, counter-clockwise from +x) the start facing is the start place's facing nearest it,
        else it is decoded with the rest."""
        inputs = sdc_inputs(sdcs)
        starts = self.start_states(space, start_region)
        if heading is not None:
            starts = starts[[int(np.argmin(np.abs(_wrap(space.state_heading[starts] - heading))))]]
        if not inputs:
            s = int(starts[0])
            node = space.place_of_state(s)
            empty = Decoded(0.0, s, (), (s,), (), node, float(space.state_heading[s]), node)
            return empty if k == 1 else [empty]
        sc = self.scores(space, inputs)
        return viterbi(space, sc, starts) if k == 1 else kbest(space, sc, starts, k)


def goal_alignment(decoder, space, sdcs: Sequence, start_region: str, goal_region: str):
    """The decoder's best-scoring alignment of a direction that ends in the goal region
    (:meth:`~routekit.follow.stata_decoder.GlobalDecoder.goal_states`): a
    :class:`~routekit.follow.stata_decoder.Decoded` whose ``states`` give each SDC's end place and facing."""
    inputs = sdc_inputs(sdcs)
    return viterbi(
        space,
        decoder.scores(space, inputs),
        decoder.start_states(space, start_region),
        final=decoder.goal_states(space, goal_region),
    )
