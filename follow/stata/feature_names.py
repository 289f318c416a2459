"""The columns of the global decoder's transition features ``phi`` (:mod:`routekit.follow.stata.decoder`):
:data:`GEOMETRY`, the transition's shape, then :data:`LANDMARK`, the landmark against the segment -- defined here
once for every module that fills or reads them (:mod:`routekit.follow.stata.space`,
:mod:`routekit.follow.stata.grounding`, :mod:`routekit.follow.stata.marginal`).
"""

from __future__ import annotations

__all__ = ["GEOMETRY", "LANDMARK", "FEATURES"]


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
