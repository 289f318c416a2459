"""A Stata-style floor directory (occupancy grid, tagged objects, regions, directions) as a policy environment.

**Graph**: the floor's skeleton roadmap (:func:`routekit.backend.stata.floor_map.load_stata_map`, nodes ``n0, n1, ...``,
metres). **Landmarks**: the tagged objects of ``map/objects.tag``, in file order, each at its shape's centroid and
attached to its nearest roadmap node. **Perception** (:meth:`StataEnvironment.perceive`) from a node: the roadmap
nodes within ``node_range`` metres (default 10 m) that a ray on the grid reaches without crossing a blocking cell
(:func:`routekit.backend.roadmap.visible_points`; unknown or occupied cells block) and the robot's neighbours,
the roadmap edges at those nodes, and the objects :meth:`~routekit.backend.stata.floor_map.StataMap.visible_objects`
returns within ``max_range`` metres (default 5 m, the original system's object range). The semantic map keeps
an edge once both its ends are known (even from different views). The frontier is the
semantic map's (known nodes with an unknown neighbour). Path actions may end at frontier nodes and at the
*places* of the floor's place graph without its regions (:func:`routekit.backend.stata.places.place_graph`:
intersections, doors, dead ends, open areas -- what the language names), not at the plain waypoints every 1.5 m
along a corridor -- each only once the robot has perceived what makes it a place (:meth:`StataEnvironment.is_target`:
a door place once its door object is seen, an intersection once three of its arms are known, an end once no edge
at it is unknown). The path features count the perceived intersections passed and the perceived doors on each side
(:meth:`~StataEnvironment.observed_door_xy`). The robot has a heading; a turn in place faces any neighbour.

**Measures**: ``error`` is the distance in metres from the final node to the goal region's polygon, 0 inside it;
``success`` is ``error <= success_radius`` (default 5 m, the imitation-learning paper's criterion).

**Episodes** (:func:`stata_episodes`): one per direction, starting at the start region's node nearest its centroid
(or the node nearest the region when none lies inside). No human path is recorded, so the **expert** is the
shortest roadmap path from the start node to the goal (the node of least distance to the goal region, nearest
along the graph among ties), cut into one segment per SDC by :func:`align_sdcs`: a monotone alignment of each
SDC's landmark words to the objects seen along the path (WordNet similarity of
:class:`routekit.follow.lexical.LexicalSimilarity`), proportional cuts (by path length) where nothing grounds.
Training episodes start facing along the expert path's first edge; held-out episodes are flagged
``"heading-unknown"`` (the floors record no start heading), so :func:`routekit.follow.evaluation.follow_all` tries
every heading towards a neighbour of the start node (:meth:`Environment.start_headings`: a training start's kind of
heading) and keeps the lowest-cost rollout.

Nothing here is specific to one floor: regions, objects and routes all come from the directory.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from routekit.backend.maps import Pose
from routekit.backend.roadmap import visible_points
from routekit.backend.stata.floor_map import DEFAULT_MAX_RANGE, StataMap, load_stata_map

from ..environments import Environment, Episode, Landmark, SubGoal
from ..semantic_map import Observation

__all__ = [
    "EXPERTS",
    "check_expert",
    "StataEnvironment",
    "stata_environment",
    "stata_episodes",
    "align_sdcs",
    "expert_path",
    "GROUNDED_SIMILARITY",
    "route_name",
    "follower_ceiling",
    "route_breakdown",
]

GROUNDED_SIMILARITY = 0.9
"""An SDC's landmark grounds on a seen object when the same lemma occurs in both or their Wu-Palmer similarity
reaches this (a property of WordNet, not of a floor)."""


class StataEnvironment(Environment):
    """One floor's :class:`~routekit.backend.stata.floor_map.StataMap` as an environment (see the module docstring).

    Parameters
    ----------
    floor : StataMap
    max_range : float, default 5.0
        Object sight range, metres.
    node_range : float, default 10.0
        Roadmap-node sight range, metres.
    success_radius : float, default 5.0
        Success when the final node lies within this distance (metres) of the goal region.
    """

    scale = 10.0
    heading_step = None

    def __init__(
        self,
        floor: StataMap,
        *,
        max_range: float = DEFAULT_MAX_RANGE,
        node_range: float = 10.0,
        success_radius: float = 5.0,
    ):
        self.floor = floor
        self.name = floor.roadmap.name
        self.graph = floor.roadmap.graph
        self.max_range = max_range
        self.node_range = node_range
        self.success_radius = success_radius
        self.landmarks = tuple(
            Landmark(t.name, *t.centroid, o.place, "object") for t, o in zip(floor.objects, floor.roadmap.objects)
        )
        from routekit.backend.stata.places import place_graph

        # the places the language names (intersections, doors, ends, open areas; not the regions of
        # regions.tag, which a user's map does not have) are the targets a path action may end at besides the
        # frontier, and what the path features count -- each judged on what the robot has perceived
        self.places = place_graph(floor, regions=False)
        self._targets = set(self.places.places)
        self.intersection_nodes = frozenset(n for n, p in self.places.places.items() if p.intersection)
        self.door_objects = {n: p.doors for n, p in self.places.places.items() if p.doors}
        self.door_xy = {
            n: tuple(tuple(floor.objects[k].centroid) for k in p.doors)
            for n, p in self.places.places.items()
            if p.doors
        }
        self._setup()
        self._cells = np.array([self.graph.nodes[n]["cell"] for n in self.nodes], dtype=np.int64).reshape(-1, 2)

    def perceive(self, pose: Pose) -> Observation:
        obs = self._perceived.get(pose.place)
        if obs is None:
            i = self.index[pose.place]
            seen_mask = visible_points(
                self.floor.blocked, self._cells[i], self._cells, max_cells=self.node_range / self.floor.grid.resolution
            )
            seen = {self.nodes[j] for j in np.flatnonzero(seen_mask)} | {pose.place} | set(self.graph.adj[pose.place])
            # every edge at a seen node: the semantic map keeps those whose other end is known (now or before),
            # so a node seen from two places joins them even when no single view held both
            edges = {frozenset((u, v)) for u in seen for v in self.graph.adj[u]}
            objs = frozenset(self.floor.seen_from(pose.place, max_range=self.max_range))
            obs = Observation(frozenset(seen), frozenset(edges), objs)
            self._perceived[pose.place] = obs
        return obs

    def is_target(self, place: str, smap=None) -> bool:
        """A place of the place graph; with ``smap``, only as far as the semantic map shows it: a door place
        once one of its door objects is perceived, an intersection once three of its arms' first edges are
        known, an end once every roadmap edge at it is known (it is no frontier), an open area as soon as it is
        known (its width is the grid's, seen with the place)."""
        p = self.places.places.get(place)
        if p is None:
            return False
        if smap is None:
            return True
        if place not in smap.places:
            return False
        if p.open_area or self._observed_intersection(place, smap):
            return True
        if p.doors and any(k in smap.objects for k in p.doors):
            return True
        return p.end and all(q in smap.places for q in self.graph.adj[place])

    def _observed_intersection(self, place: str, smap) -> bool:
        arms = self.places.arms.get(place)
        return bool(arms) and sum(e in smap.edges for e in arms) >= 3

    def observed_crossings(self, smap) -> frozenset:
        return frozenset(
            n for n in self.intersection_nodes if n in smap.places and self._observed_intersection(n, smap)
        )

    def observed_door_xy(self, smap) -> dict:
        out = {}
        for n, doors in self.door_objects.items():
            if n in smap.places:
                seen = tuple(tuple(self.floor.objects[k].centroid) for k in doors if k in smap.objects)
                if seen:
                    out[n] = seen
        return out

    def region_distance(self, region: str, place: str) -> float:
        """Metres from a node to a region's polygon (0 inside)."""
        x, y = self.position(place)
        return self.floor.distance_to_region(region, float(x), float(y))

    def goal_places(self, episode: Episode) -> list[str]:
        """The nodes that count as success for the episode (within ``success_radius`` of the goal region)."""
        return [n for n in self.nodes if self.region_distance(episode.goal, n) <= self.success_radius]

    def success(self, episode: Episode, pose: Pose) -> bool:
        return self.error(episode, pose) <= self.success_radius

    def error(self, episode: Episode, pose: Pose) -> float:
        return self.region_distance(episode.goal, pose.place)

    def draw_background(self, ax) -> None:
        """Draw the occupancy grid under a picture (:func:`routekit.follow.draw.draw_rollout`): free space white,
        walls dark, unknown grey."""
        grid = self.floor.grid
        cells = grid.cells
        shade = np.where(cells < 0, 0.75, np.where(self.floor.free, 1.0, np.where(cells >= 0.5, 0.35, 0.85)))
        ax.imshow(
            shade.T,
            origin="lower",
            cmap="gray",
            vmin=0,
            vmax=1,
            interpolation="nearest",
            zorder=0,
            extent=(0, grid.size_x * grid.resolution, 0, grid.size_y * grid.resolution),
        )

    # -- start and goal nodes -----------------------------------------------------------------------------------
    def start_node(self, region: str) -> str:
        """The region's node nearest its centroid (the node nearest the region when none lies inside): its anchor,
        :func:`routekit.backend.stata.places.region_anchor`."""
        from routekit.backend.stata.places import region_anchor

        return region_anchor(self.floor, region)

    def goal_node(self, region: str, start: str) -> str:
        """The target node (:meth:`is_target`) of least distance to the region, nearest to ``start`` along the
        graph among ties."""
        cands = [n for n in self.nodes if self.is_target(n)] or list(self.nodes)
        d = np.array([self.region_distance(region, n) for n in cands])
        best = np.flatnonzero(d <= d.min() + 1e-9)
        return min((cands[j] for j in best), key=lambda n: (self.distance(start, n), self.index[n]))


def stata_environment(data_dir, **params) -> StataEnvironment:
    """The environment of a floor directory (the roadmap comes from the disk cache when current)."""
    return StataEnvironment(load_stata_map(data_dir), **params)


def expert_path(env: StataEnvironment, start: str, goal: str) -> list[str]:
    """Shortest roadmap path (by length) between two nodes."""
    import networkx as nx

    return nx.shortest_path(env.graph, start, goal, weight="length")


def _grounding(env: StataEnvironment, path: Sequence[str], words: Sequence[str], similarity) -> np.ndarray:
    """Per path node: how well the landmark words ground on the objects seen there, in [0, 1] (0 when none
    grounds): over the seen objects that ground (same lemma, or Wu-Palmer similarity >= GROUNDED_SIMILARITY),
    the best ``0.5 + 0.5 * (1 - distance / max_range)``, so the node nearest a matching object scores most."""
    out = np.zeros(len(path))
    if not words:
        return out
    for i, node in enumerate(path):
        best = 0.0
        for k in env.perceive(Pose(node, 0.0)).objects:
            s = similarity(tuple(words), env.landmarks[k].name)
            if s[1] >= 1.0 or s[3] >= GROUNDED_SIMILARITY:
                d = float(np.hypot(*(env.landmark_xy[k] - env.position(node))))
                best = max(best, 0.5 + 0.5 * max(0.0, 1.0 - d / env.max_range))
        out[i] = best
    return out


def align_sdcs(
    env: StataEnvironment,
    path: Sequence[str],
    landmark_words: Sequence[Sequence[str]],
    similarity=None,
    *,
    prior_weight: float = 1.0,
) -> list[int]:
    """Cut a path into one segment per SDC: ``cuts[k]`` is the index into ``path`` where SDC ``k`` ends.

    The cuts are monotone (``cuts[k] <= cuts[k + 1]``), the last is the path's end, and every cut is the path's
    start or a node the environment allows as a target (:meth:`StataEnvironment.is_target`, so that the expert's
    path actions can end there). Among such monotone cuts, the
    alignment maximises, by dynamic programming, the sum over SDCs of the grounding score at the SDC's cut
    (:func:`_grounding`: the SDC's landmark words against the objects seen at the node, higher nearer the object)
    less ``prior_weight`` times how far (as a share of the path's length) the cut lies from SDC ``k``'s
    proportional place ``(k + 1) / K`` -- so a landmark seen all along the path ("the door") does not pull every
    cut to one node. SDCs whose cut does not ground are then placed proportionally (by path length) between the
    neighbouring grounded cuts (or the path's start and end).

    Parameters
    ----------
    env : StataEnvironment
    path : sequence of str
        The expert path.
    landmark_words : sequence of sequence of str
        Each SDC's landmark words (content words; empty for an SDC without a landmark).
    similarity : callable, optional
        ``(words, name) -> array of 4`` (default :class:`routekit.follow.lexical.LexicalSimilarity`'s ``score``).
    prior_weight : float, default 1.0
        Weight of the proportional prior against the grounding score.
    """
    if similarity is None:
        from ..features import _similarity_scorer

        similarity = _similarity_scorer().score
    K, L = len(landmark_words), len(path)
    if K == 0:
        return []
    G = np.stack([_grounding(env, path, w, similarity) for w in landmark_words])
    cum = np.concatenate([[0.0], np.cumsum([env.graph.edges[u, v]["length"] for u, v in zip(path, path[1:])])])
    share = cum / cum[-1] if cum[-1] > 0 else np.linspace(0.0, 1.0, L)
    S = G - prior_weight * np.abs(share[None, :] - (np.arange(1, K + 1) / K)[:, None])
    allowed = np.array([i == 0 or i == L - 1 or env.is_target(p) for i, p in enumerate(path)])
    S[:, ~allowed] = -np.inf
    # value[k, i]: best score of SDCs 0..k with SDC k ending at i; the last SDC must end at L - 1
    value = np.zeros((K, L))
    back = np.zeros((K, L), dtype=np.int64)
    value[0] = S[0]
    # SDC 0 may end anywhere; later SDCs end no earlier than the previous one
    for k in range(1, K):
        prefix = np.maximum.accumulate(value[k - 1])
        arg = np.zeros(L, dtype=np.int64)
        for i in range(1, L):  # earliest index reaching the prefix maximum
            arg[i] = arg[i - 1] if value[k - 1][arg[i - 1]] >= value[k - 1][i] else i
        value[k] = prefix + S[k]
        back[k] = arg
    cuts = [0] * K
    cuts[-1] = L - 1
    for k in range(K - 1, 0, -1):
        cuts[k - 1] = int(back[k][cuts[k]])
    grounded = [G[k, cuts[k]] > 0 for k in range(K)]
    grounded[-1] = True  # the last SDC ends at the goal
    anchors = [(-1, 0)] + [(k, cuts[k]) for k in range(K) if grounded[k]]
    for (ka, ia), (kb, ib) in zip(anchors, anchors[1:]):
        gap = kb - ka
        for k in range(ka + 1, kb):
            target = cum[ia] + (cum[ib] - cum[ia]) * (k - ka) / gap
            ok = np.flatnonzero(allowed[ia : ib + 1]) + ia
            cuts[k] = int(ok[np.argmin(np.abs(cum[ok] - target))])
    return cuts


def route_name(direction) -> str:
    """A direction's route name, ``"<start region>-<goal region>"`` (the last part of its episode id)."""
    return f"{direction.start_region}-{direction.goal_region}"


EXPERTS = ("decoder", "goal", "aligned")
"""How the expert's path is cut into SDC sub-goals: ``decoder`` (the default of ``policy eval --env stata``) by the
global decoder's goal alignment (:func:`routekit.follow.stata.planner.decoder_episodes`, per fold), ``goal`` and
``aligned`` by :func:`stata_episodes`."""


def check_expert(cuts: str) -> None:
    """Raise a one-line :class:`~routekit.segment.plumbing.errors.ParameterError` naming ``cuts`` and the valid ones
    when it is not one of :data:`EXPERTS`."""
    if cuts not in EXPERTS:
        from routekit.segment.plumbing.errors import ParameterError

        raise ParameterError(f"unknown expert cuts {cuts!r} (valid: {', '.join(EXPERTS)})")


def stata_episodes(
    env: StataEnvironment,
    floor,
    sdcs_of: dict,
    *,
    indices: Sequence[int] | None = None,
    expert: bool = True,
    heading_unknown: bool = False,
    prefix: str = "",
    cuts: str = "goal",
) -> list[Episode]:
    """Episodes of a floor's directions.

    ``cuts="aligned"`` gives SDC k the sub-goal :func:`align_sdcs` cuts the expert path at; each SDC is its own
    unit. ``cuts="goal"`` (the default) treats the direction as one unit, as SAIL treats a sentence: every SDC but
    the last ends where it starts and the last, which carries the indicators of all the direction's SDCs, ends at
    the goal -- the policy is not taught cut points that nothing in the words or the map fixes (with the aligned
    cuts a policy fitted 22.5 % of its own training directions on floor 8, with the goal alone 40 %:
    ``tests/benchmarks/stata_expert_fit.py``).

    Parameters
    ----------
    env : StataEnvironment
    floor : routekit.segment.stata.StataFloor
    sdcs_of : dict
        Direction index to its SDCs (tagger output or gold annotations).
    indices : sequence of int, optional
        Which directions (default all).
    expert : bool
        Give the episodes expert sub-goals (:func:`align_sdcs` on :func:`expert_path`).
    heading_unknown : bool
        Flag the episodes ``"heading-unknown"`` (evaluation tries the headings towards the start's neighbours).
    prefix : str
        Prepended to the episode ids (ids are ``<floor>/<direction index>/<subject>/R<a>-R<b>``).
    """
    from ..features import sdc_words
    from ..lexical import content_words

    check_expert(cuts)
    if cuts == "decoder" and expert:
        raise ValueError(
            "the decoder's sub-goals come from a fitted decoder: routekit.follow.stata.planner.decoder_episodes"
        )
    out = []
    for i in range(len(floor.directions)) if indices is None else indices:
        d = floor.directions[i]
        sdcs = tuple(sdcs_of.get(i, ()))
        start = env.start_node(d.start_region)
        goal = env.goal_node(d.goal_region, start)
        path = expert_path(env, start, goal)
        heading = env.heading_to(path[0], path[1]) if len(path) > 1 else 0.0
        subgoals = None
        if expert and sdcs and cuts == "aligned":
            ends = align_sdcs(env, path, [content_words(list(sdc_words(s).landmark)) for s in sdcs])
            subgoals = tuple(SubGoal(path[c]) for c in ends)
        elif expert and sdcs:
            subgoals = tuple([SubGoal(path[0])] * (len(sdcs) - 1) + [SubGoal(path[-1])])
        eid = f"{prefix}{env.name}/{d.index}/{d.subject}/{route_name(d)}"
        out.append(
            Episode(
                eid,
                env.name,
                Pose(start, heading),
                sdcs,
                subgoals,
                d.goal_region,
                d.text,
                "heading-unknown" if heading_unknown else d.subject,
                tuple([0] * len(sdcs)) if cuts == "goal" else (),
            )
        )
    return out


def follower_ceiling(floor) -> dict[int, bool] | None:
    """``{direction index: reached}`` from ``follower_check.csv`` (None when the file is absent): the row whose
    first cell names the subject (case and spacing ignored), the k-th value for the k-th route column."""
    path = Path(floor.path) / "follower_check.csv"
    if not path.is_file():
        return None
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))

    def key(s):
        return " ".join(s.lower().split())

    by_subject = {key(r[0]): r[1:] for r in rows[1:] if r}
    out = {}
    for d in floor.directions:
        cells = by_subject.get(key(d.subject))
        if cells is None or d.route >= len(cells):
            continue
        out[d.index] = cells[d.route].strip() == "1"
    return out


def route_breakdown(
    floor, indices: Sequence[int], successes: Sequence[bool], errors: Sequence[float] | None = None
) -> dict:
    """Success (%) and, given ``errors``, mean error (m) per route ``"<start region>-<goal region>"`` of the
    directions ``indices`` (whose outcomes ``successes`` and ``errors`` are in the same order), routes in name
    order.

    >>> from types import SimpleNamespace as NS
    >>> f = NS(directions=[NS(start_region="R1", goal_region="R2"), NS(start_region="R3", goal_region="R2")])
    >>> route_breakdown(f, [0, 1, 0], [True, False, False], [1.0, 9.0, 7.0])["R1-R2"]
    {'n': 2, 'success': 50.0, 'mean_error_m': 4.0}
    >>> route_breakdown(f, [1], [True])
    {'R3-R2': {'n': 1, 'success': 100.0}}
    """
    if len(indices) != len(successes) or (errors is not None and len(errors) != len(indices)):
        raise ValueError(
            f"{len(indices)} directions, {len(successes)} successes and "
            f"{'no' if errors is None else len(errors)} errors"
        )
    by: dict[str, list] = {}
    for k, i in enumerate(indices):
        by.setdefault(route_name(floor.directions[i]), []).append(k)
    out = {}
    for r, ks in sorted(by.items()):
        out[r] = {"n": len(ks), "success": round(100.0 * float(np.mean([bool(successes[k]) for k in ks])), 2)}
        if errors is not None:
            out[r]["mean_error_m"] = round(float(np.mean([errors[k] for k in ks])), 2)
    return out
