"""FOLLOW_DIR (Fig. 3) and the expert pi*.

:func:`follow_dir` runs Fig. 3 exactly: M = {v_start}, no objects; repeat: perceive (update M), pick
a = pi_cur_sdc(s) from A_s, move; on STOP go to the next SDC; until every SDC is done -- with a step limit
(``max_steps`` decisions in all, default 40, and ``max_sdc_steps`` per SDC, default 8: then the SDC is ended as if
by STOP, so a policy that never stops still ends).

The expert (:func:`expert_choice`) knows the full map and the current SDC's sub-goal pose: at the sub-goal (the
place and, when the sub-goal has one, the heading within 1 degree) it STOPs; elsewhere it takes the movement whose
end is closest *along the full graph* to the sub-goal place, ties broken by a matching final heading at the
sub-goal place, then by the shorter move, then by A_s order. On its own demonstration path this reproduces the
demonstration; off it (after a policy mistake) it is the recovery "back towards the sub-goal". Its landmark is the
candidate landmark most similar to the SDC's landmark words (sum of the four similarity features, > 0), nearest
to the end on ties, or none.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from routekit.backend.maps import Pose

from .actions import Action, candidate_moves, with_landmarks
from .environments import Environment, Episode
from .features import FeatureSpace, sdc_words

__all__ = ["Step", "Trace", "follow_dir", "expert_choice", "reached"]


def reached(pose: Pose, goal) -> bool:
    """At the sub-goal: same place and (when the goal has a heading) the same heading within 1 degree."""
    if pose.place != goal.place:
        return False
    return goal.heading is None or abs((pose.heading - goal.heading + 180) % 360 - 180) < 1.0


def expert_choice(
    env: Environment,
    features: FeatureSpace,
    actions: list[Action],
    pose: Pose,
    subgoal,
    landmark_words: tuple[str, ...],
) -> int:
    """The row of A_s the expert takes (module docstring)."""
    if reached(pose, subgoal):
        movement = [i for i, a in enumerate(actions) if a.is_stop]
    else:
        best, movement = None, []
        for i, a in enumerate(actions):
            if a.is_stop:
                continue
            d = env.distance(a.end.place, subgoal.place)
            heading_off = 0 if a.end.place != subgoal.place or reached(a.end, subgoal) else 1
            key = (round(d, 6), heading_off, round(a.length, 6), a.kind != "turn")
            if best is None or key < best[0]:
                best, movement = (key, (a.kind, a.end, a.move)), [i]
            elif key == best[0] and (a.kind, a.end, a.move) == best[1]:
                movement.append(i)
    choice, score = movement[0], 0.0
    for i in movement:
        a = actions[i]
        if a.landmark < 0 or not landmark_words:
            continue
        s = float(features.similarity(landmark_words, env.landmarks[a.landmark].name).sum())
        if s > score + 1e-12:
            choice, score = i, s
    return choice


@dataclass
class Step:
    """One decision of a rollout."""

    sdc: int
    pose: Pose
    action: Action
    sdc_start: Pose
    n_actions: int
    expert: int | None = None
    chosen: int = 0


@dataclass
class Trace:
    """A finished rollout: the end pose, the decisions, the places travelled and the final semantic map."""

    episode: Episode
    end: Pose
    steps: list = field(default_factory=list)
    route: list = field(default_factory=list)
    semantic_map: object = None


Actor = Callable[[np.ndarray, np.ndarray, list, int | None], int]


def follow_dir(
    env: Environment,
    episode: Episode,
    features: FeatureSpace,
    actor: Actor,
    *,
    full_map: bool = False,
    max_steps: int = 40,
    max_sdc_steps: int = 8,
    label: bool = False,
    record=None,
    object_radius: float | None = None,
    max_objects: int = 3,
) -> Trace:
    """Fig. 3's FOLLOW_DIR with ``actor(B, active, actions, expert_row) -> row`` as pi_cur_sdc.

    With ``label`` the expert's row is computed at every state (needs ``episode.subgoals``) and passed to the
    actor and to ``record(key, B, active, expert_row)`` -- DAgger's "label every visited state".
    """
    smap = env.new_map(episode.start, full_map=full_map)
    pose = episode.start
    trace = Trace(episode, pose, route=[pose.place], semantic_map=smap)
    cur, sdc_start, in_sdc, steps = 0, pose, 0, 0
    n = len(episode.sdcs)
    while cur < n and steps < max_steps:
        smap.observe(env.perceive(pose))
        sdc = episode.sdcs[cur]
        actions = with_landmarks(
            env, smap, candidate_moves(env, smap, pose, sdc_start), object_radius=object_radius, max_objects=max_objects
        )
        B = features.rows(env, sdc, sdc_start.heading, actions, smap)
        planner = getattr(env, "planner", None)
        if planner is not None:  # the decoder group (a Stata floor's receding-horizon plan over M)
            planner.fill(B, env, episode, cur, sdc_start, pose, smap, actions, features.mask)
        unit, unit_last = episode.unit_of(cur)
        last = unit_last if episode.last_per_unit else cur == n - 1
        active = features.active(sdc, last=last, unit=unit if unit_last else None)
        expert = None
        if label:
            words = tuple(w for w in sdc_words(sdc).landmark)
            expert = expert_choice(env, features, actions, pose, episode.subgoals[cur], words)
            if record is not None:
                key = (episode.id, cur, sdc_start, pose, len(smap.places), len(smap.objects))
                record(key, B, active, expert)
        k = actor(B, active, actions, expert)
        a = actions[k]
        trace.steps.append(Step(cur, pose, a, sdc_start, len(actions), expert, k))
        steps += 1
        in_sdc += 1
        if len(a.move) > 1:
            trace.route.extend(a.move[1:])
        pose = a.end
        if a.is_stop or in_sdc >= max_sdc_steps:
            cur += 1
            sdc_start, in_sdc = pose, 0
    trace.end = pose
    return trace
