"""The swapped-words control.

**Swapped-words control** (:func:`swapped_pairs`): each test direction whose start region begins more than one
route is decoded from its own start with the words of another direction that leaves from the same start region for
a different goal (the same subject's where there is one), and scored against the *original* goal
(``swapped_words_success``): a follower that grounds the words falls to the random-destination level on it
(``random-destination``: the expectation over a uniformly random roadmap node, under each criterion). The same
decodes scored against the *partner's* goal (``swapped_words_partner_goal``) are the positive half: a follower that
goes where the words lead reaches the partner's goal about as often as it reaches its own with its own words.
Directions from a start region with a single route have no partner (since issue 33; before, the nearest other start
region's direction stood in, which does not share the start).
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["swapped_pairs", "swapped_episodes"]


def swapped_pairs(floor, indices: Sequence[int]) -> dict[int, int]:
    """``{test direction: the direction whose words it is decoded with}``: another direction that leaves from the
    same start region for a different goal, the same subject's where there is one (module docstring). A direction
    whose start region has a single route has no partner."""
    dirs = floor.directions
    out = {}
    for i in indices:
        d = dirs[i]
        same_start = [
            j for j, e in enumerate(dirs) if e.start_region == d.start_region and e.goal_region != d.goal_region
        ]
        if not same_start:
            continue
        mine = [j for j in same_start if dirs[j].subject == d.subject]
        out[i] = (mine or same_start)[0]
    return out


def swapped_episodes(episodes: dict, partner: dict, sdcs_of, units=lambda n: tuple([0] * n)) -> list:
    """Each test episode with its partner direction's SDCs (start and goal kept): the swapped-words control."""
    from dataclasses import replace

    return [
        replace(episodes[i], sdcs=tuple(sdcs_of(partner[i])), units=units(len(sdcs_of(partner[i])))) for i in partner
    ]
