"""phi(s, a): the feature rows of the imitation-learning paper's Section III-C, as numpy arrays.

Every action's features are computed on its *feature path*: the shortest known path from the place where the
current SDC started to the action's end place, entered with the heading the robot had when the SDC started and
ending in the action's final heading -- "a path from the start of the current SDC to the frontier node ... without
taking previous (potentially backtracking) actions into account". Distances are in the environment's feature
unit (``env.scale``: 10 m on the office floors, 5 steps on SAIL) and clipped at 3 units; angles in quarter turns
(90 degrees = 1), counter-clockwise (left) positive.

A row is ``[base | indicators (x) base]``: the *base* columns below, then the Cartesian product of the current
SDC's verb / spatial-relation indicators with every base column. Because an SDC has few active indicators, rows
are stored factorised -- the dense base block ``B`` (actions x base) and the SDC's active indicator ids --
and :func:`full_rows` expands them to the ``scipy.sparse`` rows of phi; the policy computes
``w . phi = B (w_base + sum_i W_i)`` without expanding.

Base groups (``GROUPS``; each Table I ablation zeroes groups, :data:`ABLATIONS`):

``path`` -- path geometry
    ``length``; ``net_turn`` (sum of signed turns at every place, the first from the start heading, the last into
    the final heading); ``total_turn`` (sum of their sizes); ``straightness`` (start-end distance / length, 1 for
    an empty path); ``final_cos``, ``final_sin`` of the final heading relative to the start heading and one-hot
    ``final_ahead`` / ``final_left`` / ``final_right`` / ``final_behind`` (the side rule of
    :func:`routekit.backend.actions.relative_side`); ``intersections`` (interior places with a hallway branching
    off, / 3); ``halls_left``, ``halls_right``, ``doors_left``, ``doors_right`` (branches passed at interior places
    on each side, relative to the heading of travel, / 3; counted on the semantic map: the known edges and the
    perceived door objects, :func:`path_geometry`); ``ends_door`` with the side the door is entered from (``door_left`` / ``door_right`` / ``door_ahead``) and
    ``door_nth_0`` .. ``door_nth_3`` (how many doors on that side were passed first: the office's ordinals);
    ``hall_nth_0`` .. ``hall_nth_2`` (hallways passed on the side of the final turn before it); ``dead_end`` (no
    edge ahead of the final pose); ``empty`` (the path has not moved); one-hot ``edges_1`` .. ``edges_4_or_more``
    (edges on the path: SAIL's "two segments", "walk forward once") and ``inter_1`` .. ``inter_3_or_more``
    (intersections passed: "the second intersection") -- the counts a linear cost cannot pick out of the
    continuous ``length`` and ``intersections``.
``landmark`` -- landmark-path geometry (0 with no landmark; ``no_landmark`` is 1 then)
    ``lm_d_start``, ``lm_d_end``, ``lm_d_min`` (distance from the path's start, end and closest point);
    ``lm_towards`` (``d_start - d_end``); bearing of the landmark at the start relative to the start heading and at
    the end relative to the final heading, each one-hot front / left / right / behind; ``lm_at_end`` (``d_end <=``
    0.1 unit); ``lm_past`` (the closest approach lies strictly inside the path, 0.1 unit closer than either end,
    and the landmark is behind at the end); ``lm_through`` (the path comes within 0.1 unit of it and goes on);
    ``lm_around`` (the bearing from the landmark to the path sweeps more than 135 degrees) -- after the
    original group's definitions (``../shared/data/stata8/NOTES.md``).
``similarity`` -- linguistic similarity of the SDC's landmark words and the landmark's name
    (:data:`routekit.follow.lexical.SIMILARITY_FEATURES`: exact, lemma, WordNet path, Wu-Palmer); 0 with no
    landmark or no landmark words.
``similarity_x_landmark`` -- exact and Wu-Palmer similarity times ``lm_at_end``, ``lm_past``, ``lm_through``,
    ``lm_towards`` and ``lm_d_end``: "turning right *and* seeing the elevator".
``decoder`` -- a known-map planner's advice, where the environment has one (``env.planner``, a Stata floor's
    :class:`routekit.follow.stata.planner.DecoderPlanner`; 0 elsewhere): ``dec_end`` (the action ends -- STOP
    and turns: stays -- at the place where the receding-horizon decode of the remaining SDCs over the perceived
    map ends the current SDC) and ``dec_toward`` (metres along the known graph the action gains towards that
    place, / unit, clipped at 3). Filled by :func:`routekit.follow.rollout.follow_dir`.
``stop`` -- only on STOP: ``stop`` (1; the bare STOP indicator, kept in every ablation), and ``stop_canon`` (RMS
    distance between the completed path's ``path`` features and the *canonical path* of the SDC's verb class, the
    mean of the training demonstrations' completed SDC paths of that class), ``stop_d_length``,
    ``stop_d_turn``, ``stop_d_doors`` (the per-feature distances of length, net turn and doors passed), and
    ``stop_empty`` (stopping without having moved).

Indicators: ``v:WORD`` for each verb word, ``r:WORD`` for each spatial-relation word and ``l:WORD`` for ordinal
and side words in the landmark (first, second, ..., last, end, left, right), plus ``last_sdc`` (the direction's
last SDC) and ``unit_last``: the SDC that completes its *unit* -- the front-end chunk (office) or sentence it came
from -- carries the indicators of all the unit's SDCs and ``unit_last``. The vocabulary is the words seen at least
twice in the training SDCs. A *verb class* is the verb's first word plus its first
spatial-relation word if that is a side word (``turn|right``, ``enter|left``, ``go|``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from routekit.backend.actions import relative_side
from routekit.segment.sdc import Sdc

from .actions import Action

__all__ = [
    "GROUPS",
    "BASE_NAMES",
    "ABLATIONS",
    "SdcWords",
    "sdc_words",
    "FeatureSpace",
    "path_geometry",
    "landmark_geometry",
    "full_rows",
    "verb_class",
]

_PATH = [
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
_LANDMARK = [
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
_SIM = ["sim_exact", "sim_lemma", "sim_path", "sim_wup"]
_SIM_X = [
    f"{s}*{g}"
    for s in ("sim_exact", "sim_wup")
    for g in ("lm_at_end", "lm_past", "lm_through", "lm_towards", "lm_d_end")
]
_STOP = ["stop", "stop_canon", "stop_d_length", "stop_d_turn", "stop_d_doors", "stop_empty"]
_SIM_X_COLS = [_LANDMARK[1:].index(g) for g in ("lm_at_end", "lm_past", "lm_through", "lm_towards", "lm_d_end")]
_DECODER = ["dec_end", "dec_toward"]
GROUPS = {
    "path": _PATH,
    "landmark": _LANDMARK,
    "similarity": _SIM,
    "similarity_x_landmark": _SIM_X,
    "stop": _STOP,
    "decoder": _DECODER,
}
BASE_NAMES = tuple(n for g in GROUPS.values() for n in g)
_COL = {n: i for i, n in enumerate(BASE_NAMES)}
_NPATH = len(_PATH)
ABLATIONS = {
    "complete": {},
    "full-map": {},
    "no-similarity": {"drop": ("similarity", "similarity_x_landmark")},
    "no-stop": {"drop": ("stop",)},
    "no-verbs-relations": {"indicators": False},
    "supervised": {},
    "no-decoder": {"drop": ("decoder",)},
}
"""What each Table I configuration removes from phi (``full-map`` and ``supervised`` change the map and the
learner instead); ``no-decoder`` (not a Table I row) drops the Stata planner's advice."""

_SIDE_WORDS = {"left", "right", "straight", "ahead", "around", "back"}
_CUE_WORDS = {
    "first",
    "second",
    "third",
    "fourth",
    "1st",
    "2nd",
    "3rd",
    "last",
    "end",
    "next",
    "left",
    "right",
    "straight",
    "ahead",
    "far",
    "final",
    "two",
    "three",
    "one",
    "once",
    "twice",
    "four",
    "five",
}
_STOPWORDS = {"the", "a", "an", "your", "to", "of", "on", "at", "in", "you", "that", "this", "it", "its"}


@dataclass(frozen=True)
class SdcWords:
    """The words of one SDC the features read (lower-cased)."""

    verb: tuple[str, ...]
    relation: tuple[str, ...]
    landmark: tuple[str, ...]

    @property
    def verb_class(self) -> str:
        v = self.verb[0] if self.verb else ""
        r = next((w for w in self.relation if w in _SIDE_WORDS), "")
        if not r:
            r = next((w for w in self.verb[1:] if w in _SIDE_WORDS), "")
        return f"{v}|{r}"

    def indicators(self) -> list[str]:
        keys = [f"v:{w}" for w in self.verb if w not in _STOPWORDS]
        keys += [f"r:{w}" for w in self.relation if w not in _STOPWORDS]
        keys += [f"l:{w}" for w in self.landmark if w in _CUE_WORDS]
        return sorted(set(keys))


def sdc_words(sdc: Sdc) -> SdcWords:
    def words(span):
        return tuple(w.lower() for w in span.text.split()) if span is not None and span.text else ()

    return SdcWords(words(sdc.verb), words(sdc.spatial_relation), words(sdc.landmark))


def verb_class(sdc: Sdc) -> str:
    return sdc_words(sdc).verb_class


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
    >>> float(f[BASE_NAMES.index("net_turn")]), int(f[BASE_NAMES.index("final_right")])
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
    f = np.zeros(_NPATH)
    c = {n: i for i, n in enumerate(_PATH)}
    g = env.graph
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
    counts = {"halls_left": 0, "halls_right": 0, "doors_left": 0, "doors_right": 0}
    per_node = []
    inter = 0
    # a floor whose doors are objects, not door edges (a Stata place graph): ``door_xy`` holds the door objects
    # at each door place and ``crossings`` the places where corridors meet -- only their branches count
    for i in range(1, len(path) - 1):
        here, prev, nxt = path[i], path[i - 1], path[i + 1]
        h_in = heads[i - 1]
        got = {"halls_left": 0, "halls_right": 0, "doors_left": 0, "doors_right": 0}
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
        if got["halls_left"] or got["halls_right"]:
            inter += 1
        per_node.append(got)
        for k in counts:
            counts[k] += got[k]
    f[c["intersections"]] = inter / 3.0
    for k, v in counts.items():
        f[c[k]] = v / 3.0
    last_kind = g.edges[path[-2], path[-1]].get("kind") if len(path) > 1 else None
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
    ahead = path[-1] in frontier or any(
        _side(env.heading_to(path[-1], m) - hf) == "ahead" and d.get("kind") != "door" for m, d in adj[path[-1]].items()
    )
    f[c["dead_end"]] = 0.0 if ahead else 1.0
    f[c["empty"]] = 1.0 if len(path) == 1 else 0.0
    if len(path) > 1:
        f[c[("edges_1", "edges_2", "edges_3", "edges_4_or_more")[min(len(path) - 1, 4) - 1]]] = 1.0
    if inter:
        f[c[("inter_1", "inter_2", "inter_3_or_more")[min(inter, 3) - 1]]] = 1.0
    f.flags.writeable = False  # shared by every later hit
    env.cache[key] = f
    if view is not None:
        view[4][(tuple(path), h0, hf)] = f
    return f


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
    >>> names = GROUPS["landmark"][1:]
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
    names = _LANDMARK[1:]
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


_SCORER = None


def _similarity_scorer():
    """One :class:`~routekit.follow.lexical.LexicalSimilarity` per process (its memo serves every policy; the scores
    of earlier runs are read from the user cache, :func:`~routekit.follow.lexical.similarity_memo_file`)."""
    global _SCORER
    if _SCORER is None:
        from .lexical import LexicalSimilarity, similarity_memo_file

        _SCORER = LexicalSimilarity(memo_file=similarity_memo_file())
    return _SCORER


@dataclass(eq=False)
class FeatureSpace:
    """The columns of phi: base names, indicator vocabulary, canonical paths, the ablation's masks.

    Parameters
    ----------
    indicators : sequence of str
        The indicator vocabulary (``v:``, ``r:``, ``l:`` keys and ``last_sdc``).
    canonical : dict
        ``{verb class: mean path-group features}``, with ``"*"`` the mean over all classes.
    drop : sequence of str
        Base groups zeroed (ablations).
    use_indicators : bool
        False drops the indicator products (``no-verbs-relations``).
    """

    indicators: tuple[str, ...] = ()
    canonical: dict = field(default_factory=dict)
    drop: tuple[str, ...] = ()
    use_indicators: bool = True

    def __post_init__(self):
        self.ind_index = {k: i for i, k in enumerate(self.indicators)}
        mask = np.ones(len(BASE_NAMES))
        for g in self.drop:
            for n in GROUPS[g]:
                if n != "stop":
                    mask[_COL[n]] = 0.0
        self.mask = mask
        self._sim = None

    @property
    def n_base(self) -> int:
        return len(BASE_NAMES)

    @property
    def n_features(self) -> int:
        return self.n_base * (1 + len(self.indicators))

    def names(self) -> list[str]:
        return list(BASE_NAMES) + [f"{k}*{n}" for k in self.indicators for n in BASE_NAMES]

    def active(self, sdc: Sdc, *, last: bool, unit: Sequence[Sdc] | None = None) -> np.ndarray:
        """Ids of the SDC's indicators in the vocabulary. ``unit``: when the SDC completes its unit (the chunk or
        sentence it came from), all the unit's SDCs, whose indicators it carries, plus ``unit_last``."""
        if not self.use_indicators:
            return np.zeros(0, dtype=np.int64)
        keys = sdc_words(sdc).indicators() + (["last_sdc"] if last else [])
        if unit is not None:
            keys = sorted({k for s in unit for k in sdc_words(s).indicators()} | set(keys) | {"unit_last"})
        return np.array(sorted(self.ind_index[k] for k in keys if k in self.ind_index), dtype=np.int64)

    def similarity(self, words: tuple[str, ...], name: str) -> np.ndarray:
        if self._sim is None:
            self._sim = _similarity_scorer()
        return self._sim.score(list(words), name)

    def rows(self, env, sdc: Sdc, sdc_start_heading: float, actions: Sequence[Action], smap=None) -> np.ndarray:
        """The base block B (len(actions) x n_base), float64, masked by the ablation; ``smap``, the semantic map
        the path features read (:func:`path_geometry`).

        Built block by block: the path rows of every action, the landmark rows of the actions with a landmark,
        one similarity per distinct landmark, their products, then the STOP columns."""
        words = sdc_words(sdc)
        lm_words = tuple(w for w in words.landmark if w not in _STOPWORDS)
        canon = self.canonical.get(words.verb_class, self.canonical.get("*"))
        n = len(actions)
        B = np.zeros((n, self.n_base))
        if not n:
            return B
        h0 = sdc_start_heading
        geo = {}  # one path row per movement: its landmark variants share it
        for a in actions:
            k = (a.path, a.end.heading)
            if k not in geo:
                geo[k] = path_geometry(env, a.path, h0, a.end.heading, smap)
        B[:, :_NPATH] = [geo[a.path, a.end.heading] for a in actions]
        o = _NPATH
        marks = np.array([a.landmark for a in actions])
        with_mark = np.flatnonzero(marks >= 0)
        B[marks < 0, o] = 1.0
        if len(with_mark):
            lm = np.array(
                [
                    landmark_geometry(env, actions[r].path, h0, actions[r].end.heading, actions[r].landmark)
                    for r in with_mark
                ]
            )
            B[with_mark, o + 1 : o + len(_LANDMARK)] = lm
            if lm_words:
                ids, inverse = np.unique(marks[with_mark], return_inverse=True)
                sim = np.array([self.similarity(lm_words, env.landmarks[i].name) for i in ids])[inverse]
                so = o + len(_LANDMARK)
                B[with_mark, so : so + 4] = sim
                B[with_mark, so + 4 : so + 14] = (sim[:, [0, 3], None] * lm[:, None, _SIM_X_COLS]).reshape(-1, 10)
        so = _COL["stop"]
        for r in (r for r, a in enumerate(actions) if a.is_stop):
            geo = B[r, :_NPATH]
            B[r, so] = 1.0
            if canon is not None:
                diff = geo - canon
                B[r, so + 1] = float(np.sqrt(np.mean(diff**2)))
                B[r, so + 2] = abs(diff[_PATH.index("length")])
                B[r, so + 3] = abs(diff[_PATH.index("net_turn")])
                B[r, so + 4] = abs(diff[_PATH.index("doors_left")]) + abs(diff[_PATH.index("doors_right")])
            B[r, so + 5] = geo[_PATH.index("empty")]
        return B * self.mask

    def to_json(self) -> dict:
        return {
            "indicators": list(self.indicators),
            "canonical": {k: [float(x) for x in v] for k, v in self.canonical.items()},
            "drop": list(self.drop),
            "use_indicators": self.use_indicators,
        }

    @classmethod
    def from_json(cls, doc: dict) -> FeatureSpace:
        return cls(
            indicators=tuple(doc["indicators"]),
            canonical={k: np.asarray(v, dtype=float) for k, v in doc["canonical"].items()},
            drop=tuple(doc["drop"]),
            use_indicators=bool(doc["use_indicators"]),
        )


def full_rows(B: np.ndarray, active: np.ndarray, n_indicators: int) -> sp.csr_matrix:
    """phi as ``scipy.sparse`` rows: ``[B | e_i (x) B for each active indicator i]`` (Section III-C's products).

    Examples
    --------
    >>> B = np.array([[1.0, 2.0]])
    >>> full_rows(B, np.array([1]), 2).toarray().tolist()
    [[1.0, 2.0, 0.0, 0.0, 1.0, 2.0]]
    """
    n, d = B.shape
    ind = np.zeros((1, n_indicators))
    ind[0, active] = 1.0
    return sp.hstack([sp.csr_matrix(B), sp.kron(sp.csr_matrix(ind), sp.csr_matrix(B))], format="csr")


def build_vocabulary(sdcs: Sequence[Sdc], *, min_count: int = 2) -> tuple[str, ...]:
    """Indicator keys seen at least ``min_count`` times in training SDCs, plus ``last_sdc``."""
    counts: dict[str, int] = {}
    for s in sdcs:
        for k in sdc_words(s).indicators():
            counts[k] = counts.get(k, 0) + 1
    return tuple(sorted(k for k, v in counts.items() if v >= min_count)) + ("last_sdc", "unit_last")
