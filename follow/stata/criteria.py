"""The success criteria of a Stata decode or rollout, all from the final place's position.

**Criteria** (:func:`criteria`): ``success`` within 5 m of the goal region's
polygon (distance 0 inside; the imitation-learning paper's radius, the project's Table I criterion),
``success_centroid`` within 5 m of the polygon's centroid, ``inside_region`` the final place inside the polygon
(the original code's criterion), ``within_10m`` and ``within_15m`` of the polygon (Kollar et al. 2010's curve),
and ``mean_error_m``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from shapely.geometry import Point

__all__ = [
    "CRITERIA",
    "KOLLAR_2010_WITHIN_15M",
    "criteria",
    "score_ends",
    "random_destination_criteria",
    "within_fractions",
]


CRITERIA = ("success", "success_centroid", "inside_region", "within_10m", "within_15m")


KOLLAR_2010_WITHIN_15M = 60.0
"""Kollar, Tellex, Roy & Roy (HRI 2010): about 60 % of the Stata directions followed to within 15 m of the
destination with the complete semantic map (the corpus notes; their own split and criterion, not this project's)."""


def criteria(env, goal: str, node: str) -> dict:
    """Every criterion for a final node (module docstring): booleans, and ``error`` in metres to the polygon."""
    x, y = (float(v) for v in env.position(node))
    shape = env.floor.regions[goal].shape
    err = float(shape.distance(Point(x, y)))
    c = shape.centroid
    radius = env.success_radius
    return {
        "success": err <= radius,
        "success_centroid": float(np.hypot(x - c.x, y - c.y)) <= radius,
        "inside_region": bool(shape.covers(Point(x, y))),
        "within_10m": err <= 10.0,
        "within_15m": err <= 15.0,
        "error": err,
    }


def score_ends(env, goals: Sequence[str], nodes: Sequence[str]) -> dict:
    """Shares (%) of the criteria and the mean error over directions with goal regions ``goals`` ending at
    ``nodes``."""
    per = [criteria(env, g, n) for g, n in zip(goals, nodes)]
    out = {k: round(100.0 * float(np.mean([p[k] for p in per])), 2) if per else 0.0 for k in CRITERIA}
    out["mean_error_m"] = round(float(np.mean([p["error"] for p in per])), 2) if per else 0.0
    out["n"] = len(per)
    return out


def random_destination_criteria(env, goals: Sequence[str]) -> dict:
    """The expected :func:`score_ends` of a uniformly random roadmap node as the end of every direction."""
    cache: dict[str, dict] = {}
    acc = {k: [] for k in CRITERIA + ("error",)}
    for g in goals:
        if g not in cache:
            per = [criteria(env, g, n) for n in env.nodes]
            cache[g] = {k: float(np.mean([p[k] for p in per])) for k in CRITERIA + ("error",)}
        for k in acc:
            acc[k].append(cache[g][k])
    out = {k: round(100.0 * float(np.mean(acc[k])), 2) if goals else 0.0 for k in CRITERIA}
    out["mean_error_m"] = round(float(np.mean(acc["error"])), 2) if goals else 0.0
    out["n"] = len(goals)
    return out


def within_fractions(errors: Sequence[float], radii=(10.0, 15.0)) -> dict:
    """Shares of directions ending within each radius (metres) of the goal region."""
    e = np.asarray(errors, dtype=float)
    return {f"within_{r:g}m": round(100.0 * float((e <= r).mean()), 2) if len(e) else 0.0 for r in radii}
