"""The candidate labellings of one SAIL sentence that the grounded row re-ranks.

From a start pose, the exact decoder's (:func:`~routekit.backend.decoding.constrained_viterbi`) best legal
labelling comes first; then its one-chunk neighbours: the same chunks with one chunk's action replaced by another of
its kind (a turn by another turn, a move by another move), kept when they execute. Each candidate carries its end
pose and its features (:mod:`routekit.backend.sail_grounded`): the lexicon-independent ones (with its CRF score, on
the same state and transition scores) and those of the landmark lexicon.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from routekit.segment.labels import chunks

from .decoding import PoseTable, constrained_viterbi
from .maps import Map, Pose
from .sail import go
from .sail_grounded import candidate_steps, lexicon_features, static_features
from .sail_lexicon import Lexicon

__all__ = ["candidates", "candidate_bases", "featurize"]

_TURN_LABELS = ("TL", "TR", "TA")
_MOVE_LABELS = ("FE",) + tuple(f"F{k}" for k in range(1, 9))


def candidate_bases(
    tokens: Sequence[str], feats, arrays, floor: Map, table: PoseTable, start: Pose, state: np.ndarray | None = None
) -> list[tuple]:
    """The lexicon-independent part of :func:`candidates`: ``(tags, end, steps, static features)`` per candidate
    (``state``: the sentence's CRF state scores, if already computed from ``feats``)."""
    if not tokens:
        return [((), start, (), static_features((), (), 0.0, start, floor))]
    bound = lambda label, pose: go(label, pose, floor)  # noqa: E731
    state = arrays.state_scores(feats) if state is None else state
    got = constrained_viterbi(state, arrays.transitions, arrays.labels, start, bound, table=table)
    if not got:
        return []
    index = {t: i for i, t in enumerate(arrays.labels)}
    best = got[0].tags
    variants = [best]
    for c in chunks(best):
        kind = _TURN_LABELS if c.label in _TURN_LABELS else _MOVE_LABELS
        for other in kind:
            if other == c.label or f"B-{other}" not in index or (c.end - c.start > 1 and f"I-{other}" not in index):
                continue
            tags = list(best)
            tags[c.start : c.end] = [f"B-{other}"] + [f"I-{other}"] * (c.end - c.start - 1)
            variants.append(tuple(tags))
    out = []
    rows = np.arange(len(tokens))
    for tags in variants:
        steps = candidate_steps(tags, start, floor)
        if steps is None:
            continue
        y = np.array([index[t] for t in tags])
        score = float(state[rows, y].sum() + arrays.transitions[y[:-1], y[1:]].sum())
        out.append(
            (tuple(tags), steps[-1][4] if steps else start, steps, static_features(tokens, steps, score, start, floor))
        )
    return out


def featurize(
    tokens: Sequence[str], bases: Sequence[tuple], start: Pose, floor: Map, lexicon: Lexicon
) -> list[tuple[tuple[str, ...], Pose, np.ndarray]]:
    """:func:`candidate_bases` completed with the lexicon's features: ``(tags, end, features)``."""
    return [
        (tags, end, lexicon_features(tokens, steps, start, floor, lexicon, static))
        for tags, end, steps, static in bases
    ]


def candidates(
    tokens: Sequence[str],
    feats,
    arrays,
    floor: Map,
    table: PoseTable,
    start: Pose,
    lexicon: Lexicon,
    state: np.ndarray | None = None,
) -> list[tuple[tuple[str, ...], Pose, np.ndarray]]:
    """Legal labellings of one sentence from ``start``, each with its end pose and features.

    The exact decoder's best legal labelling comes first; then its neighbours: the same chunks with one chunk's
    action replaced by another of its kind (a turn by another turn, a move by another move), kept when they
    execute. Their CRF scores are computed on the same state and transition scores.
    """
    return featurize(tokens, candidate_bases(tokens, feats, arrays, floor, table, start, state), start, floor, lexicon)
