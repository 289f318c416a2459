"""Receding-horizon decoding in an unknown map: the global decoder over what the robot has perceived.

The known-map decoder (:mod:`routekit.follow.stata_decoder`) aligns a whole direction with the floor. Here the
robot knows only what it has perceived (:meth:`~routekit.follow.stata_environment.StataEnvironment.perceive`:
roadmap nodes in line of sight, the objects in view) and, for the SDC ``k`` it is on:

1. decodes SDCs ``k .. K-1`` by Viterbi over the *perceived* part of the decoder space
   (:func:`perceived_transitions`: a stay at a perceived place, or a move whose whole roadmap path is perceived;
   landmarks ground only on perceived objects);
2. lets the plan leave the known map at an *exit*: the perceived place nearest (along the known graph) to each
   frontier node (a perceived node with an unperceived neighbour). A plan that exits after SDC ``j`` scores the
   remaining ``K - 1 - j`` SDCs at ``unknown_cost`` each -- the unknown beyond the frontier priced by a *learned*
   cost, a quantile of the per-SDC scores of the training directions' goal alignments
   (:func:`learned_unknown_cost`), the quantile chosen on an inner split of the training routes
   (:func:`select_unknown_cost`);
3. executes SDC ``k``'s segment (the robot walks the known path to its end), perceives, and decodes again. When
   the best plan runs SDC ``k`` itself to an exit and leaves the rest to the unknown, SDC ``k`` is *continued*:
   after the walk and a new look, it is decoded again from where it started (at most ``max_continue`` times, or
   until its end stops changing).

The start heading is decoded with the first SDC, as the known-map decoder does. Nothing but the perceived part of
the map is read while following: :func:`follow_receding` reads the decoder space only through the masks built
from the semantic map (``tests/test_stata_policy.py`` checks this with a recording environment).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import networkx as nx
import numpy as np

from routekit.backend.maps import Pose

from .stata_decoder import DecoderSpace, grounding, object_scores, sdc_inputs, transition_scores, viterbi_step

__all__ = [
    "DecoderPlanner",
    "with_planner",
    "RecedingTrace",
    "perceived_transitions",
    "exit_states",
    "alignment_scores",
    "learned_unknown_cost",
    "select_unknown_cost",
    "follow_receding",
    "MAX_CONTINUE",
    "COST_QUANTILES",
]

MAX_CONTINUE = 3
"""How many times one SDC may be continued past the frontier before it ends where its last decode put it."""


@dataclass(frozen=True)
class RecedingTrace:
    """A receding-horizon rollout: the end node, the roadmap nodes walked, per SDC its end place and the nodes
    walked for it, the decoded start heading, how many decodes ran, and every node and object perceived."""

    end: str
    route: tuple
    sdc_ends: tuple
    segments: tuple
    start_heading: float
    decodes: int
    perceived: frozenset
    objects: frozenset


def _pair_all(space: DecoderSpace) -> tuple[np.ndarray, np.ndarray]:
    """Every roadmap node of every pair path (ends included), as CSR (pointer, node index); cached on the space."""
    hit = space.env.cache.get(("receding-pairs", id(space)))
    if hit is None:
        index = {n: i for i, n in enumerate(space.env.graph)}
        ptr, idx = [0], []
        for nodes in space.pair_nodes:
            idx += [index[n] for n in nodes]
            ptr.append(len(idx))
        hit = space.env.cache[("receding-pairs", id(space))] = (np.array(ptr), np.array(idx, dtype=np.int64))
    return hit


def perceived_transitions(space: DecoderSpace, known: np.ndarray) -> np.ndarray:
    """Mask over the space's transitions the robot may plan with, given ``known`` (a boolean mask over the
    roadmap's nodes, in graph order): a stay at a known place, or a move whose every roadmap node is known."""
    ptr, idx = _pair_all(space)
    pair_ok = np.minimum.reduceat(known[idx].astype(np.int8), ptr[:-1]).astype(bool) if len(idx) else np.zeros(0, bool)
    src_known = known[space.state_node[space.src]]
    return np.where(space.pair >= 0, np.append(pair_ok, False)[space.pair], src_known)


def exit_states(space: DecoderSpace, smap) -> np.ndarray:
    """Mask over states: those at the known place nearest (along the known graph) to each frontier node of the
    semantic map ``smap`` -- where a plan may leave the known map."""
    frontier = smap.frontier()
    out = np.zeros(space.n_states, dtype=bool)
    if not frontier:
        return out
    g = smap.known_graph()
    places = [p for p in space.place_nodes if p in g]
    if not places:
        return out
    _, paths = nx.multi_source_dijkstra(g, places, weight="length")
    pidx = {p: k for k, p in enumerate(space.place_nodes)}
    exits = {pidx[paths[f][0]] for f in frontier if f in paths}
    return np.isin(space.state_place, sorted(exits))


def alignment_scores(decoder, space: DecoderSpace, floor, gold: dict, directions: Sequence[int]) -> np.ndarray:
    """Per SDC of the given (training) directions, the score its transition has on the decoder's goal alignment
    (:func:`routekit.follow.stata_global.goal_alignment`) -- what an SDC that the map will explain is worth."""
    from . import stata_decoder

    per = []
    for i in directions:
        d = floor.directions[i]
        if not gold.get(i):
            continue
        al = stata_decoder.goal_alignment(decoder, space, gold[i], d.start_region, d.goal_region)
        sc = decoder.scores(space, sdc_inputs(gold[i]))
        per += [float(s[t]) for s, t in zip(sc, al.transitions)]
    return np.array(per)


def learned_unknown_cost(
    decoder, space: DecoderSpace, floor, gold: dict, train: Sequence[int], *, quantile: float = 0.5
) -> float:
    """The price of one SDC beyond the frontier: a quantile (default the median) of :func:`alignment_scores`
    over the training directions. Reads training directions only."""
    per = alignment_scores(decoder, space, floor, gold, train)
    return float(np.quantile(per, quantile)) if len(per) else 0.0


COST_QUANTILES = (0.25, 0.5, 0.75)
"""The unknown-SDC prices :func:`select_unknown_cost` chooses among: these quantiles of the per-SDC alignment
scores (a lower quantile prefers the known map, a higher one the frontier)."""
INNER_LIMIT = 30
"""Held-out directions per inner group :func:`select_unknown_cost` follows (every k-th, to bound its time)."""


def select_unknown_cost(
    space: DecoderSpace,
    floor,
    gold: dict,
    train: Sequence[int],
    decoder,
    inner_decoders: Sequence,
    *,
    quantiles=COST_QUANTILES,
) -> dict:
    """Choose the unknown-SDC price on the training directions alone: each inner group's decoder
    (``(decoder, fitted-on, held)``, from :func:`routekit.follow.stata_global.select_epochs`) prices with each
    quantile of its own fitted-on directions' alignment scores and follows (receding-horizon, gold SDCs) up to
    :data:`INNER_LIMIT` of its held directions; the quantile with the most successes wins (ties: the median, then
    the lower). The price is then that quantile of ``decoder``'s scores over all of ``train``. Returns
    ``{"quantile", "cost", "inner_success": {quantile: %}}``; without inner decoders, the median."""
    env = space.env
    dirs = floor.directions
    hits = {q: 0 for q in quantiles}
    n = 0
    for dec, fit_on, held in inner_decoders:
        per = alignment_scores(dec, space, floor, gold, fit_on)
        if not len(per):
            continue
        held = [i for i in held if gold.get(i)]
        held = held[:: max(1, -(-len(held) // INNER_LIMIT))]
        for q in quantiles:
            c = float(np.quantile(per, q))
            for i in held:
                end = follow_receding(env, space, dec, gold[i], dirs[i].start_region, unknown_cost=c).end
                hits[q] += env.region_distance(dirs[i].goal_region, end) <= env.success_radius
        n += len(held)
    chosen = max(quantiles, key=lambda q: (hits[q], q == 0.5, -q)) if n else 0.5
    return {
        "quantile": chosen,
        "cost": round(learned_unknown_cost(decoder, space, floor, gold, train, quantile=chosen), 4),
        "inner_success": {str(q): round(100.0 * hits[q] / n, 2) for q in quantiles} if n else {},
    }


def _decode_remaining(space, scores, mask, starts, exits, unknown_cost, tail: int = 0):
    """Viterbi over the remaining SDCs with the transitions outside ``mask`` forbidden and an exit after any SDC
    but the last; ``tail`` more SDCs beyond the decoded ones are priced at ``unknown_cost`` each. Returns
    ``(transitions, exit_after)`` of the best plan (``exit_after`` None: no exit)."""
    V = np.full(space.n_states, -np.inf)
    V[np.asarray(starts, dtype=np.int64)] = 0.0
    backs, best = [], (-np.inf, None, None)
    R = len(scores) + tail
    for j, sc in enumerate(scores):
        V, arg = viterbi_step(space, V, np.where(mask, sc, -np.inf))
        backs.append(arg)
        if j < R - 1 and exits.any() and j < len(scores) - 1 + (tail > 0):
            tot = np.where(exits, V + (R - 1 - j) * unknown_cost, -np.inf)
            s = int(np.argmax(tot))
            if np.isfinite(tot[s]) and tot[s] > best[0] + 1e-12:
                best = (float(tot[s]), s, j)
    s_full = int(np.argmax(V))
    if np.isfinite(V[s_full]) and V[s_full] + tail * unknown_cost >= best[0] - 1e-12:
        best = (float(V[s_full]) + tail * unknown_cost, s_full, None)
    if best[1] is None:
        return None, None
    _, s, j = best
    steps = len(backs) if j is None else j + 1
    path = []
    for arg in reversed(backs[:steps]):
        t = int(arg[s])
        path.append(t)
        s = int(space.src[t])
    path.reverse()
    return path, j


def follow_receding(
    env,
    space: DecoderSpace,
    decoder,
    sdcs: Sequence,
    start_region: str,
    *,
    unknown_cost: float,
    max_continue: int = MAX_CONTINUE,
    sight_objects: bool = True,
) -> RecedingTrace:
    """Follow a direction in an unknown map by receding-horizon decoding (module docstring).

    Parameters
    ----------
    env : StataEnvironment
        Read only through ``perceive``, ``new_map`` and the known part of its graph.
    space : DecoderSpace
        The decoder space of ``env`` (its transitions are masked to the perceived part).
    decoder : GlobalDecoder
        Fitted on training directions.
    sdcs : sequence of Sdc
    start_region : str
    unknown_cost : float
        Score of one SDC left to the unknown (:func:`learned_unknown_cost`).
    max_continue : int, default MAX_CONTINUE
    """
    inputs = sdc_inputs(sdcs)
    starts = decoder.start_states(space, start_region)
    start = space.place_of_state(int(starts[0]))
    smap = env.new_map(Pose(start, 0.0))
    node_index = {n: i for i, n in enumerate(env.graph)}
    known = np.zeros(len(node_index), dtype=bool)
    objects = np.zeros(len(space.object_names), dtype=bool)
    here = start
    route, sdc_ends, segments = [start], [], []
    decodes = 0
    sim = decoder._similarity()
    memo = [object_scores(space, x, similarity=sim, lexicon=decoder.lexicon_) if x.landmark else None for x in inputs]

    def look(node):
        obs = env.perceive(Pose(node, 0.0))
        smap.observe(obs)
        known[[node_index[n] for n in obs.places]] = True
        objects[list(obs.objects)] = True

    def walk(target):
        nonlocal here
        if target == here:
            return [here]
        path = nx.shortest_path(smap.known_graph(), here, target, weight="length")
        for n in path[1:]:
            route.append(n)
            look(n)
        here = target
        return path

    look(here)
    state_starts = np.asarray(starts)
    start_heading = None
    for k in range(len(inputs)):
        seg = [here]
        last_end = None
        for attempt in range(max_continue + 1):
            mask = perceived_transitions(space, known)
            grs = [
                grounding(space, x, similarity=sim, lexicon=decoder.lexicon_, objects=objects, scores=memo[j])
                for j, x in enumerate(inputs[k:], start=k)
            ]
            W = decoder.weights_
            scores = [transition_scores(space, gr, W[decoder._rows(x)].sum(axis=0)) for x, gr in zip(inputs[k:], grs)]
            exits = exit_states(space, smap)
            plan, exit_after = _decode_remaining(space, scores, mask, state_starts, exits, unknown_cost)
            decodes += 1
            if plan is None:  # nothing known to plan with: stay
                t_end = here
                end_state = int(state_starts[0])
                break
            t = plan[0]
            end_state = int(space.dst[t])
            if start_heading is None and k == 0:
                first_heading = float(space.state_heading[int(space.src[t])])
            t_end = space.place_of_state(end_state)
            seg += walk(t_end)[1:]
            if exit_after != 0 or t_end == last_end or attempt == max_continue:
                break
            last_end = t_end  # continued: SDC k decoded again from where it started, with more perceived
        if k == 0:
            start_heading = first_heading if plan is not None else float(space.state_heading[int(state_starts[0])])
        sdc_ends.append(here)
        segments.append(tuple(seg))
        state_starts = np.array([end_state]) if space.place_of_state(end_state) == here else space.states_at(here)
    return RecedingTrace(
        here,
        tuple(route),
        tuple(sdc_ends),
        tuple(segments),
        float(start_heading if start_heading is not None else 0.0),
        decodes,
        frozenset(smap.places),
        frozenset(np.flatnonzero(objects).tolist()),
    )


PLAN_HORIZON = 5
"""SDCs :class:`DecoderPlanner` decodes ahead (the rest priced at the unknown-SDC cost)."""


class DecoderPlanner:
    """The receding-horizon plan as features of the DAgger policy (the ``decoder`` group of
    :mod:`routekit.follow.features`): at each decision, the remaining SDCs (up to ``horizon``; the rest priced at
    ``unknown_cost`` each) are decoded over the policy's semantic map M from the current SDC's start, exactly as
    :func:`follow_receding` decodes (perceived transitions, perceived objects, exits at the frontier); the place
    where that plan ends the current SDC is the policy's advice.

    Parameters
    ----------
    space : DecoderSpace
    decoder : GlobalDecoder
        Fitted on training directions only.
    unknown_cost : float
    horizon : int, default PLAN_HORIZON
    """

    def __init__(self, space: DecoderSpace, decoder, unknown_cost: float, *, horizon: int = PLAN_HORIZON):
        self.space = space
        self.decoder = decoder
        self.unknown_cost = float(unknown_cost)
        self.horizon = horizon
        self._index = {n: i for i, n in enumerate(space.env.graph)}
        self._pidx = {p: k for k, p in enumerate(space.place_nodes)}
        self._inputs: dict = {}
        self._objects: dict = {}
        self._plans: dict = {}
        self._scored: dict = {}
        self._sim = None

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_plans"], state["_inputs"], state["_objects"], state["_sim"] = {}, {}, {}, None
        state["_scored"] = {}
        return state

    def _scores(self, x):
        """:func:`~routekit.follow.stata_decoder.object_scores` of one SDC input, once per landmark."""
        hit = self._objects.get(x.landmark)
        if hit is None:
            hit = self._objects[x.landmark] = object_scores(
                self.space, x, similarity=self._sim, lexicon=self.decoder.lexicon_
            )
        return hit

    def _transition_scores(self, x, objects: np.ndarray) -> np.ndarray:
        """One SDC's transition scores grounded on the perceived objects ``objects`` (a mask), memoised: a plan
        scores the same SDCs over the same objects at every SDC start that sees nothing new."""
        key = (x, objects.tobytes())
        hit = self._scored.get(key)
        if hit is None:
            if len(self._scored) > 500:
                self._scored.clear()
            dec = self.decoder
            hit = self._scored[key] = transition_scores(
                self.space,
                grounding(
                    self.space, x, similarity=self._sim, lexicon=dec.lexicon_, objects=objects, scores=self._scores(x)
                ),
                dec.weights_[dec._rows(x)].sum(axis=0),
            )
        return hit

    def _start_states(self, smap, place: str, heading: float) -> np.ndarray:
        space = self.space
        if place not in self._pidx:  # a frontier node: the nearest perceived place along M
            g = smap.known_graph()
            places = [p for p in space.place_nodes if p in g]
            if not places:
                return np.zeros(0, dtype=np.int64)
            dist = nx.single_source_dijkstra_path_length(g, place, weight="length")
            near = [p for p in places if p in dist]
            if not near:
                return np.zeros(0, dtype=np.int64)
            return space.states_at(min(near, key=lambda p: (dist[p], self._pidx[p])))
        states = space.states_at(place)
        off = np.abs((space.state_heading[states] - heading + 180.0) % 360.0 - 180.0)
        return states[[int(np.argmin(off))]]

    def plan_end(self, episode, k: int, sdc_start: Pose, smap) -> str | None:
        """Where the plan over M ends SDC ``k`` of ``episode`` (None when nothing perceived can be planned).

        The plan is made at the SDC's first decision, over what is perceived then, and kept for the SDC's
        later decisions (one decode per SDC, as :func:`follow_receding` decodes once per executed SDC)."""
        key = (id(episode), episode.sdcs, k, sdc_start.place, round(float(sdc_start.heading), 3))
        if self._plans.get("key") == key:
            return self._plans["end"]
        space, dec = self.space, self.decoder
        inputs = self._inputs.get(episode.sdcs)
        if inputs is None:
            inputs = self._inputs[episode.sdcs] = sdc_inputs(episode.sdcs)
        if self._sim is None:
            self._sim = dec._similarity()
        if len(self._inputs) > 5000:
            self._inputs.clear()
        known = np.zeros(len(self._index), dtype=bool)
        known[[self._index[n] for n in smap.places]] = True
        objects = np.zeros(len(space.object_names), dtype=bool)
        objects[list(smap.objects)] = True
        ahead = inputs[k : k + self.horizon]
        starts = self._start_states(smap, sdc_start.place, sdc_start.heading)
        end = None
        if len(starts) and ahead:
            scores = [self._transition_scores(x, objects) for x in ahead]
            plan, _ = _decode_remaining(
                space,
                scores,
                perceived_transitions(space, known),
                starts,
                exit_states(space, smap),
                self.unknown_cost,
                tail=len(inputs) - k - len(ahead),
            )
            if plan is not None:
                end = space.place_of_state(int(space.dst[plan[0]]))
        self._plans = {"key": key, "end": end}
        return end

    def fill(
        self,
        B: np.ndarray,
        env,
        episode,
        k: int,
        sdc_start: Pose,
        pose: Pose,
        smap,
        actions,
        mask: np.ndarray | None = None,
    ) -> None:
        """Write the ``decoder`` columns of the base block ``B`` (rows = ``actions``) in place."""
        from .features import BASE_NAMES

        end = self.plan_end(episode, k, sdc_start, smap)
        if end is None or not len(actions):
            return
        c_end, c_toward = BASE_NAMES.index("dec_end"), BASE_NAMES.index("dec_toward")
        dist = (
            nx.single_source_dijkstra_path_length(smap.known_graph(), end, weight="length")
            if end in smap.places
            else {}
        )
        here = dist.get(pose.place)
        for r, a in enumerate(actions):  # scalars: Python's min/max, not np.clip (a call per action)
            B[r, c_end] = float(a.end.place == end)
            if here is not None and a.end.place in dist:
                B[r, c_toward] = min(max((here - dist[a.end.place]) / env.scale, -3.0), 3.0)
        if mask is not None:
            B[:, c_end] *= mask[c_end]
            B[:, c_toward] *= mask[c_toward]


def with_planner(env, planner: DecoderPlanner | None):
    """A shallow copy of a Stata environment whose policy features include ``planner``'s advice (its own token,
    so parallel workers keep it apart from the original)."""
    import copy
    import uuid

    out = copy.copy(env)
    out.planner = planner
    out.token = uuid.uuid4().hex
    return out
