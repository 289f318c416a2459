"""The global decoder as the policy's helper: the expert's sub-goals from its goal alignment (:func:`decoder_episodes`)
and the planner whose plan the policy's ``decoder`` features read (:class:`DecoderPlanner`, :func:`with_planner`).
"""

from __future__ import annotations

from collections.abc import Sequence

import networkx as nx
import numpy as np

from routekit.backend.maps import Pose

from .environment import route_name
from .grounding import grounding, object_scores, sdc_inputs, transition_scores
from .receding import decode_remaining, exit_states, perceived_transitions
from .space import DecoderSpace

__all__ = ["decoder_episodes", "PLAN_HORIZON", "DecoderPlanner", "with_planner"]


def decoder_episodes(env, floor, gold: dict, indices: Sequence[int], decoder, space, *, prefix: str = "") -> list:
    """Training episodes whose expert follows the decoder's goal alignment (:func:`goal_alignment`) SDC by SDC:
    SDC ``k``'s sub-goal is the place its aligned segment ends at, the start faces the aligned start heading, and
    every SDC is its own unit. ``decoder`` must have been trained on training directions only (the caller's
    fold); nothing of a test direction is read."""
    from routekit.backend.maps import Pose

    from ..environments import Episode, SubGoal
    from . import decoder as decoder_module

    out = []
    for i in indices:
        d = floor.directions[i]
        sdcs = tuple(gold.get(i, ()))
        if not sdcs:
            continue
        al = decoder_module.goal_alignment(decoder, space, sdcs, d.start_region, d.goal_region)
        subgoals = tuple(SubGoal(space.place_of_state(s)) for s in al.states)
        eid = f"{prefix}{env.name}/{d.index}/{d.subject}/{route_name(d)}"
        out.append(
            Episode(
                eid, env.name, Pose(al.start, al.start_heading), sdcs, subgoals, d.goal_region, d.text, d.subject, ()
            )
        )
    return out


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
        """:func:`~routekit.follow.stata.grounding.object_scores` of one SDC input, once per landmark."""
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
            plan, _ = decode_remaining(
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
        from ..features import BASE_NAMES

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
