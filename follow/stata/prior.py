"""The global decoder's prior weights (:data:`PRIOR`, set from what the words mean, not fitted) and the columns a
restricted learner may move (:data:`LEARNED`).
"""

from __future__ import annotations

import numpy as np

from .feature_names import FEATURES, LANDMARK

__all__ = ["PRIOR", "prior_weights", "LEARNED"]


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
