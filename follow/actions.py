"""The action set A_s of Eq. 5: paths in the known graph x {known landmarks, or none}, turns in place, and STOP.

From the robot's pose, with the semantic map M:

* **path actions**: the shortest known path (by length) from the current place to each *target*: every frontier
  place and every other known place the environment allows as a target, judged on M (office: not the junctions
  where a door branches off; SAIL: every place; Stata: a place of the place graph once M shows what makes it one,
  :meth:`routekit.follow.stata.environment.StataEnvironment.is_target`) -- the frontier targets explore, the others backtrack. The robot ends facing
  along the path's last edge.
* **turn actions** (the robot has a heading): turning in place to each other heading the environment allows
  (office: towards each neighbour; SAIL: the three other grid headings). Their move is empty; they enter A_s like
  a path action whose target is the current place with a new final heading, so their features are those of the
  SDC's path to here, ending in the new heading.
* **STOP**: ends the current SDC (Fig. 3, line 13).

Each of these is paired with "no landmark" and with up to ``max_objects`` (default 3) known landmarks nearest to
the action's feature path (the path from the SDC's start, see :mod:`routekit.follow.features`) within
``object_radius`` (default half the environment's feature unit: 5 m on the office floors, 2.5 steps on SAIL):
the product of Eq. 5, restricted to landmarks the path could be about.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from routekit.backend.maps import Pose

__all__ = ["Action", "STOP", "PATH", "TURN", "candidate_moves", "feature_path"]

PATH, TURN, STOP = "path", "turn", "stop"


@dataclass(frozen=True)
class Action:
    """One element of A_s.

    ``kind`` is ``"path"``, ``"turn"`` or ``"stop"``; ``end`` the pose after it; ``move`` the places travelled
    (current place first; one place for turns and STOP); ``path`` the feature path from the SDC's start place to
    ``end.place``; ``landmark`` an index into the environment's landmarks or -1 for none.
    """

    kind: str
    end: Pose
    move: tuple[str, ...]
    path: tuple[str, ...]
    landmark: int = -1
    length: float = 0.0

    @property
    def is_stop(self) -> bool:
        return self.kind == STOP


def feature_path(smap, sdc_start: str, place: str) -> tuple[str, ...]:
    """Shortest known path from the SDC's start place to ``place``."""
    p = smap.shortest_paths(sdc_start).get(place)
    return tuple(p) if p is not None else (place,)


def candidate_moves(env, smap, pose: Pose, sdc_start: Pose) -> list[Action]:
    """The movements of A_s (landmark -1), STOP first, then turns, then paths in target order."""
    here = feature_path(smap, sdc_start.place, pose.place)
    out = [Action(STOP, pose, (pose.place,), here)]
    for h in env.turn_headings(pose):
        out.append(Action(TURN, Pose(pose.place, h), (pose.place,), here))
    moves = smap.shortest_paths(pose.place)
    targets = _targets(env, smap)
    for target in sorted(moves):
        if target == pose.place or target not in targets:
            continue
        move = tuple(moves[target])
        end = Pose(target, env.heading_to(move[-2], move[-1]))
        out.append(
            Action(
                PATH,
                end,
                move,
                feature_path(smap, sdc_start.place, target),
                length=float(sum(env.graph.edges[u, v]["length"] for u, v in zip(move, move[1:]))),
            )
        )
    return out


def _targets(env, smap) -> frozenset:
    """The known places a path action may end at: the frontier and the environment's targets as M shows them
    (kept in ``smap.derived`` until M changes)."""
    hit = smap.derived.get("targets")
    if hit is None:
        frontier = set(smap.frontier())
        hit = smap.derived["targets"] = frozenset(p for p in smap.places if p in frontier or env.is_target(p, smap))
    return hit


def with_landmarks(
    env, smap, moves: list[Action], *, object_radius: float | None = None, max_objects: int = 3
) -> list[Action]:
    """Pair each movement with no landmark and with the nearest known landmarks along its feature path."""
    radius = 0.5 * env.scale if object_radius is None else object_radius
    known = np.array(sorted(smap.objects), dtype=np.int64)
    out = []
    for a in moves:
        out.append(a)
        if not len(known):
            continue
        d = _distance_to_path(env, a.path)[known]
        order = np.argsort(d, kind="stable")[:max_objects]
        for j in order:
            if d[j] <= radius:
                out.append(Action(a.kind, a.end, a.move, a.path, int(known[j]), a.length))
    return out


def _distance_to_path(env, path) -> np.ndarray:
    """Distance of every landmark to the polyline of a path (cached per environment)."""
    key = ("lmdist", path)
    hit = env.cache.get(key)
    if hit is None:
        hit = env.cache[key] = _polyline_distance(env.xy[[env.index[p] for p in path]], env.landmark_xy)
        hit.flags.writeable = False  # shared by every later hit
    return hit


def _polyline_distance(P: np.ndarray, pts: np.ndarray) -> np.ndarray:
    if len(P) == 1:
        return np.hypot(*(pts - P[0]).T)
    a, b = P[:-1], P[1:]
    d = b - a
    dd = np.maximum((d * d).sum(1), 1e-12)
    t = np.clip(((pts[:, None, :] - a[None]) * d[None]).sum(2) / dd[None], 0, 1)
    proj = a[None] + t[..., None] * d[None]
    return np.sqrt(((pts[:, None, :] - proj) ** 2).sum(2)).min(1)
