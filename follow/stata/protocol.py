"""The Stata evaluation protocols and their folds.

The protocol is a :class:`StataProtocol` (this module imports nothing heavy: the command line's parser reads it); its
string values (``"start-split"``, ...) are what the command line
takes (``--protocol``) and the JSON outputs write, and are spelled here only.

**(1) The start split** (:func:`start_split`, the paper's "directions starting to the left of a particular point
were in the training set"): directions are ordered by the x coordinate of their start region's centroid and the
threshold is the gap between two distinct start x values whose training share is nearest 16/30 (the paper's 16
training and 14 test directions); ties go to the smaller threshold. A start region's directions all fall on one
side, so the split holds out whole start places; on a floor of 10 routes x 15 subjects the achievable shares are
multiples of 15/150.

**Protocols** (:class:`StataProtocol`, whose :meth:`~StataProtocol.folds` builds each one's folds):

- ``start-split``: the imitation-learning paper's split (:func:`routekit.follow.stata.protocol.start_split`); test
  SDCs come from the tagger cross-validated by subject that Table I's rows read;
- ``leave-one-route-out``: each of the floor's routes (start region -> goal region) in turn is the test set and the
  directions of every other route train; the SDC tagger is trained per fold on the training directions alone, so
  nothing fitted -- tagger, lexicon, weights -- sees a held-out route's words. Figures pool the test directions of
  all folds.
- ``unseen-regions``: the transfer proxy, a floor the decoder has not seen as nearly as one floor allows. Each route
  in turn is the test set, as in leave-one-route-out, and only the routes that share *neither* of its regions train
  (every other route that starts or ends where it does is held out with it), so no training direction begins or
  ends in the test route's start or goal area, or describes the way into them from there. The tagger is trained per
  fold on the training directions, as in leave-one-route-out.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import Enum
from typing import NamedTuple

from routekit.segment.plumbing.errors import ParameterError

__all__ = ["PAPER_SPLIT", "StartSplit", "Fold", "StataProtocol", "start_split", "floor_start_split"]


PAPER_SPLIT = (16, 14)
"""The paper's training and test direction counts (Section IV)."""


def start_split(start_x: Sequence[float], *, ratio: tuple[int, int] = PAPER_SPLIT) -> tuple:
    """``(train indices, test indices, threshold)``: directions starting left of the threshold train.

    The threshold is the midpoint of a gap between consecutive distinct start x values; the one whose training
    share is nearest ``ratio[0] / sum(ratio)`` wins (the smaller threshold on ties).

    Examples
    --------
    >>> tr, te, t = start_split([0, 0, 1, 1, 2, 2, 3, 3, 3, 3])
    >>> len(tr), len(te), t
    (6, 4, 2.5)
    """
    import numpy as np

    x = np.asarray(start_x, dtype=float)
    values = np.unique(x)
    if len(values) < 2:
        raise ParameterError("the start split needs directions from at least two start x positions")
    target = ratio[0] / sum(ratio)
    cuts = (values[:-1] + values[1:]) / 2
    shares = np.array([(x < c).mean() for c in cuts])
    best = int(np.argmin(np.abs(shares - target) + 1e-12 * np.arange(len(cuts))))
    t = float(cuts[best])
    return np.flatnonzero(x < t), np.flatnonzero(x >= t), t


class StartSplit(NamedTuple):
    """A floor's start split (:func:`floor_start_split`): the training and test direction indices and the threshold
    (metres of start-region centroid x)."""

    train: list[int]
    test: list[int]
    threshold: float


class Fold(NamedTuple):
    """One fold of a protocol: its name (the held-out route, or the protocol's own for the start split) and its
    training and test direction indices."""

    name: str
    train: list[int]
    test: list[int]


def floor_start_split(env, floor, indices: Sequence[int]) -> StartSplit:
    """:func:`start_split` of a floor's directions ``indices`` by their start regions' centroid x."""
    tr, te, t = start_split([env.floor.regions[floor.directions[i].start_region].centroid[0] for i in indices])
    return StartSplit([indices[k] for k in tr], [indices[k] for k in te], t)


class StataProtocol(Enum):
    """A Stata evaluation protocol (module docstring). ``StataProtocol(value)`` parses a command line's string, and
    raises a one-line :class:`~routekit.segment.plumbing.errors.ParameterError` naming the bad value and the valid
    ones.

    Examples
    --------
    >>> StataProtocol("leave-one-route-out") is StataProtocol.LEAVE_ONE_ROUTE_OUT
    True
    >>> StataProtocol("leave-one-out")
    Traceback (most recent call last):
    ...
    routekit.segment.plumbing.errors.ParameterError: unknown protocol 'leave-one-out' (valid: start-split, leave-one-route-out, unseen-regions)
    """

    START_SPLIT = "start-split"
    LEAVE_ONE_ROUTE_OUT = "leave-one-route-out"
    UNSEEN_REGIONS = "unseen-regions"

    @classmethod
    def _missing_(cls, value):
        raise ParameterError(f"unknown protocol {value!r} (valid: {', '.join(p.value for p in cls)})")

    @property
    def per_route(self) -> bool:
        """Each route in turn is the test set, with an SDC tagger trained per fold on its training directions (the
        start split has one fold, and the SDCs of the tagger cross-validated by subject)."""
        return self is not StataProtocol.START_SPLIT

    def folds(self, floor, indices: Sequence[int], *, split: StartSplit | None = None) -> tuple[Fold, ...]:
        """The protocol's folds over a floor's directions ``indices`` (the start split's needs ``split``, the
        floor's :func:`floor_start_split`); per-route folds in route-name order (shorter names first)."""
        if not self.per_route:
            if split is None:
                raise ParameterError("the start split's fold needs the floor's start split (split=...)")
            return (Fold(self.value, list(split.train), list(split.test)),)
        from .environment import route_name

        idx = list(indices)
        dirs = floor.directions
        routes = sorted({route_name(dirs[i]) for i in idx}, key=lambda r: (len(r), r))
        regions = {route_name(dirs[i]): {dirs[i].start_region, dirs[i].goal_region} for i in idx}

        def trains(i, r):
            if self is StataProtocol.LEAVE_ONE_ROUTE_OUT:
                return route_name(dirs[i]) != r
            return not ({dirs[i].start_region, dirs[i].goal_region} & regions[r])

        return tuple(
            Fold(r, [i for i in idx if trains(i, r)], [i for i in idx if route_name(dirs[i]) == r]) for r in routes
        )

    def describe(self, folds: Sequence[Fold], *, split: StartSplit | None = None) -> str:
        """The protocol in words, for a result's ``protocol`` text (the start split's names ``split``'s threshold)."""
        if not self.per_route:
            return (
                f"start split: directions whose start region's centroid has x < {split.threshold:.2f} m train "
                f"({len(split.train)} directions), the rest test ({len(split.test)}), the training share "
                "nearest the paper's 16:14; test SDCs from an SDC tagger cross-validated by subject"
            )
        held = (
            "the other routes' directions train"
            if self is StataProtocol.LEAVE_ONE_ROUTE_OUT
            else "only the routes sharing neither its start nor its goal region train"
        )
        return (
            f"{self.value}: each of the {len(folds)} routes in turn tests and {held}; test SDCs from an SDC tagger "
            "trained per fold on the training directions; figures pooled over the folds"
        )
