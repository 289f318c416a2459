"""Receding-horizon decoding in an unknown map: the global decoder over what the robot has perceived.

The known-map decoder (:mod:`routekit.follow.stata.decoder`) aligns a whole direction with the floor. Here the
robot knows only what it has perceived (:meth:`~routekit.follow.stata.environment.StataEnvironment.perceive`:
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

from .grounding import grounding, object_scores, sdc_inputs, transition_scores
from .space import DecoderSpace
from .viterbi import viterbi_step

__all__ = [
    "MAX_CONTINUE",
    "RecedingTrace",
    "perceived_transitions",
    "exit_states",
    "alignment_scores",
    "learned_unknown_cost",
    "COST_QUANTILES",
    "INNER_LIMIT",
    "select_unknown_cost",
    "decode_remaining",
    "follow_receding",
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
    (:func:`routekit.follow.stata.decoder.goal_alignment`) -- what an SDC that the map will explain is worth."""
    from . import decoder as decoder_module

    per = []
    for i in directions:
        d = floor.directions[i]
        if not gold.get(i):
            continue
        al = decoder_module.goal_alignment(decoder, space, gold[i], d.start_region, d.goal_region)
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
    (``(decoder, fitted-on, held)``, from :func:`routekit.follow.stata.training.select_epochs`) prices with each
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


def decode_remaining(space, scores, mask, starts, exits, unknown_cost, tail: int = 0):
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
    walker = _Walker(env, space, space.place_of_state(int(starts[0])))
    sim = decoder._similarity()
    memo = [object_scores(space, x, similarity=sim, lexicon=decoder.lexicon_) if x.landmark else None for x in inputs]
    plan = _Planning(space, decoder, inputs, memo, sim, unknown_cost)
    sdc_ends, segments = [], []
    decodes = 0
    walker.look(walker.here)
    state_starts = np.asarray(starts)
    start_heading = None
    for k in range(len(inputs)):
        seg, end_state, heading, n = _follow_sdc(plan, k, walker, state_starts, max_continue)
        decodes += n
        if k == 0:
            start_heading = heading
        sdc_ends.append(walker.here)
        segments.append(tuple(seg))
        here = walker.here
        state_starts = np.array([end_state]) if space.place_of_state(end_state) == here else space.states_at(here)
    return RecedingTrace(
        walker.here,
        tuple(walker.route),
        tuple(sdc_ends),
        tuple(segments),
        float(start_heading if start_heading is not None else 0.0),
        decodes,
        frozenset(walker.smap.places),
        frozenset(np.flatnonzero(walker.objects).tolist()),
    )


class _Walker:
    """The robot's side of a receding-horizon rollout: where it is, the route walked, the semantic map, and the
    roadmap nodes and objects perceived so far."""

    def __init__(self, env, space: DecoderSpace, start: str):
        self.env = env
        self.smap = env.new_map(Pose(start, 0.0))
        self.node_index = {n: i for i, n in enumerate(env.graph)}
        self.known = np.zeros(len(self.node_index), dtype=bool)
        self.objects = np.zeros(len(space.object_names), dtype=bool)
        self.here = start
        self.route = [start]

    def look(self, node) -> None:
        obs = self.env.perceive(Pose(node, 0.0))
        self.smap.observe(obs)
        self.known[[self.node_index[n] for n in obs.places]] = True
        self.objects[list(obs.objects)] = True

    def walk(self, target) -> list:
        """Walk the known graph's shortest path to ``target``, looking at every node; the path walked."""
        if target == self.here:
            return [self.here]
        path = nx.shortest_path(self.smap.known_graph(), self.here, target, weight="length")
        for n in path[1:]:
            self.route.append(n)
            self.look(n)
        self.here = target
        return path


@dataclass(frozen=True)
class _Planning:
    """What every decode of one rollout shares: the space, the decoder, the SDC inputs and their object scores."""

    space: DecoderSpace
    decoder: object
    inputs: list
    memo: list
    similarity: object
    unknown_cost: float

    def plan(self, k: int, walker: _Walker, state_starts) -> tuple:
        """:func:`decode_remaining` of SDCs ``k ..`` over what ``walker`` has perceived."""
        space, decoder = self.space, self.decoder
        mask = perceived_transitions(space, walker.known)
        grs = [
            grounding(
                space,
                x,
                similarity=self.similarity,
                lexicon=decoder.lexicon_,
                objects=walker.objects,
                scores=self.memo[j],
            )
            for j, x in enumerate(self.inputs[k:], start=k)
        ]
        W = decoder.weights_
        scores = [transition_scores(space, gr, W[decoder._rows(x)].sum(axis=0)) for x, gr in zip(self.inputs[k:], grs)]
        exits = exit_states(space, walker.smap)
        return decode_remaining(space, scores, mask, state_starts, exits, self.unknown_cost)


def _follow_sdc(plan: _Planning, k: int, walker: _Walker, state_starts, max_continue: int):
    """Decode and walk SDC ``k`` (continued at most ``max_continue`` times): ``(segment walked, end state, start
    heading of its last plan, decodes)``."""
    space = plan.space
    seg = [walker.here]
    last_end = None
    decodes = 0
    for attempt in range(max_continue + 1):
        steps, exit_after = plan.plan(k, walker, state_starts)
        decodes += 1
        if steps is None:  # nothing known to plan with: stay
            return seg, int(state_starts[0]), float(space.state_heading[int(state_starts[0])]), decodes
        t = steps[0]
        end_state = int(space.dst[t])
        heading = float(space.state_heading[int(space.src[t])])
        t_end = space.place_of_state(end_state)
        seg += walker.walk(t_end)[1:]
        if exit_after != 0 or t_end == last_end or attempt == max_continue:
            break
        last_end = t_end  # continued: SDC k decoded again from where it started, with more perceived
    return seg, end_state, heading, decodes
