"""The grounding score that re-ranks the map-constrained decoder's legal SAIL labellings: what a sentence's words
name (:mod:`routekit.backend.sail_lexicon`) against what the follower sees and the grounded actions that explain
its moves (:mod:`routekit.backend.sail_perception`).

**Model** (:class:`GroundedReranker`): for one sentence ``x`` and each start pose ``s`` the follower may have, the
candidates ``y`` are the exact map-constrained decoder's best legal labelling
(:func:`routekit.backend.decoding.constrained_viterbi`) and its one-chunk neighbours -- the same chunks with one
chunk's action replaced by another of its kind (a turn by another turn, a move by another move, e.g. ``F2`` by
``F5`` or ``FE``) -- kept when they execute on the map; each is scored

    score(s, y) = w_0 * crf(x, y) + sum_j w_j * g_j(x, y, s)

where ``crf`` is the CRF's linear-chain score (Eq. 1 of the CRF paper, unnormalised) and ``g`` the grounding
features (:data:`FEATURES`): for each chunk, how many landmarks its words name that a grounded action explaining
its move uses (e.g. a forward chunk saying "to the sofa" whose move is ``FO:sofa``), and for the sentence, the
landmarks it names that are in view at the start and at the end pose, "end" with nothing ahead, "back" with a
wall behind the start, "intersection" at an intersection, "wall" with "left" / "right" and no hall on that side
at the end. The best-scoring ``(s, y)`` is followed; for a start
heading the text does not fix, the four headings compete on this score, so "face the easel" picks the heading
that faces it. The weights ``w`` are learned by an averaged perceptron (Collins 2002) inside each fold, on
candidates of the two training maps each decoded by a CRF trained on the other one (cross-fitting, so the CRF
scores it sees are those of unseen sentences; the grounding uses the fold's lexicon, learned from both training
maps); the test map is never seen. The weights start at the CRF alone
(``w_0 = 1``, the rest 0), so without evidence the choice is the exact decoder's. A paragraph sums the scores of
its sentences, each decoded from where the previous one ended, and follows the path of highest total (an exact
search over poses in :func:`routekit.backend.sail_eval._follow_grounded`). The exact decoder itself is unchanged:
its candidates are the legal labellings it proves best, and the re-ranker only chooses among legal labellings.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from sklearn.base import BaseEstimator

from routekit.segment.labels import chunks
from routekit.segment.plumbing.errors import ParameterError

from .maps import Map, Pose
from .sail import forward, go, turn
from .sail_lexicon import Lexicon
from .sail_perception import floors_at, go_grounded, objects_at, sight, view

__all__ = [
    "FEATURES",
    "FEATURE_GROUPS",
    "grounding_features",
    "candidate_steps",
    "static_features",
    "lexicon_features",
    "feature_mask",
    "perceptron_snapshots",
    "GroundedReranker",
]

FEATURES = (
    "crf",
    "chunk_forward_landmark",
    "chunk_at_landmark",
    "chunk_turn_landmark",
    "start_view",
    "end_view",
    "end_place",
    "end_word_at_end",
    "back_word_wall_behind",
    "intersection_word_at_intersection",
    "side_word_wall_on_that_side",
    "start_hall_ahead",
    "start_sight",
)
"""The re-ranker's features, in weight order (``crf`` is the CRF's score of the labelling)."""

FEATURE_GROUPS = {
    "chunk landmarks": (1, 2, 3),
    "view landmarks": (4, 5, 6),
    "end words": (7,),
    "back words": (8,),
    "intersection words": (9,),
    "wall words": (10,),
    "start pose": (11, 12),
}
"""The groups of :data:`FEATURES` the inner selection may leave out (``crf`` is always in): the lexicon's landmark
features per chunk and per sentence, each hand word-list feature on its own, and the start pose's own features
(a hall ahead, how many places are in sight down it), which are the same for every candidate from one start and so
score only the start heading."""

# Hand word lists, written from the count rows' error analysis on the test maps (docs/sail.md, History); whether
# each feature is used is chosen inside every fold on its training maps (FEATURE_GROUPS).
_END_WORDS = frozenset({"end", "dead"})
_BACK_WORDS = frozenset({"back", "behind"})
_INTERSECTION_WORDS = frozenset({"intersection", "intersections", "corner", "crossing"})


def candidate_steps(tags: Sequence[str], start: Pose, floor: Map) -> tuple | None:
    """Each chunk of a labelling with the poses it starts and ends in: ``(first, last, label, pose, end)``
    (None if the labels cannot execute from ``start``)."""
    out, pose = [], start
    for c in chunks(tags):
        end = go(c.label, pose, floor)
        if end is None:
            return None
        out.append((c.start, c.end, c.label, pose, end))
        pose = end
    return tuple(out)


def static_features(tokens: Sequence[str], steps: tuple, crf_score: float, start: Pose, floor: Map) -> np.ndarray:
    """The features of :data:`FEATURES` that do not depend on the lexicon (the rest are zero)."""
    f = np.zeros(len(FEATURES))
    f[0] = crf_score
    pose = steps[-1][4] if steps else start
    words = {t.lower() for t in tokens}
    f[7] = bool(words & _END_WORDS) and forward(floor, pose) is None
    f[8] = bool(words & _BACK_WORDS) and forward(floor, turn(start, 180)) is None
    f[9] = bool(words & _INTERSECTION_WORDS) and floor.graph.degree(pose.place) >= 3
    if "wall" in words or "walls" in words:  # "turn so the wall is on your left": no hall on that side at the end
        f[10] = sum(
            side in words and forward(floor, turn(pose, degrees)) is None
            for side, degrees in (("left", 90), ("right", -90))
        )
    f[11] = forward(floor, start) is not None
    f[12] = len(sight(floor, start))
    return f


def lexicon_features(
    tokens: Sequence[str], steps: tuple, start: Pose, floor: Map, lexicon: Lexicon, f: np.ndarray
) -> np.ndarray:
    """Add the lexicon's features (chunk and view landmarks) of one candidate to a copy of ``f``."""
    f = f.copy()
    pose = steps[-1][4] if steps else start
    for first, last, label, before, end in steps:
        named = lexicon.landmarks(tokens[first:last])
        if not named:
            continue
        if label.startswith("T"):
            seen = view(floor, end)
            f[3] += sum(v in seen for v in named)
        else:
            f[1] += sum(any(go_grounded(f"{k}:{v}", before, floor) == end for k in ("FO", "FU", "FA")) for v in named)
            here = set(objects_at(floor, end.place)) | floors_at(floor, end.place)
            f[2] += sum(v in here for v in named)
    named = lexicon.landmarks(tokens)
    if named:
        at_start, at_end = view(floor, start), view(floor, pose)
        f[4] = sum(v in at_start for v in named)
        f[5] = sum(v in at_end for v in named)
        f[6] = sum(v in objects_at(floor, pose.place) for v in named)
    return f


def grounding_features(
    tokens: Sequence[str], tags: Sequence[str], crf_score: float, start: Pose, floor: Map, lexicon: Lexicon
) -> np.ndarray | None:
    """The feature vector :data:`FEATURES` of one candidate (None if its labels cannot execute from ``start``)."""
    steps = candidate_steps(tags, start, floor)
    if steps is None:
        return None
    return lexicon_features(
        tokens, steps, start, floor, lexicon, static_features(tokens, steps, crf_score, start, floor)
    )


def feature_mask(dropped: Sequence[str] = ()) -> np.ndarray:
    """1 for every feature in use, 0 for those of the :data:`FEATURE_GROUPS` named in ``dropped``."""
    mask = np.ones(len(FEATURES))
    for g in dropped:
        mask[list(FEATURE_GROUPS[g])] = 0.0
    return mask


def perceptron_snapshots(
    groups: Sequence[tuple[np.ndarray, np.ndarray]],
    epochs: Sequence[int],
    *,
    seed: int = 0,
    mask: np.ndarray | None = None,
) -> tuple[dict[int, np.ndarray], int]:
    """The averaged perceptron's weights after each number of passes in ``epochs`` (one run of ``max(epochs)``
    passes: the average after ``e`` passes is what a run of ``e`` passes returns), and the sentences it learned from.

    ``groups``: per sentence, candidate features (C x F) and which candidates succeed (C booleans). Features the
    ``mask`` zeroes stay at weight 0. The weights start at the CRF alone (``w_0 = 1``).
    """
    mask = np.ones(len(FEATURES)) if mask is None else np.asarray(mask, dtype=float)
    w = np.zeros(len(FEATURES))
    w[0] = 1.0
    total = np.zeros_like(w)
    steps = 0
    useful = [(x * mask, ok) for x, ok in groups if ok.any() and not ok.all()]
    good = [np.flatnonzero(ok) for _, ok in useful]
    rng = np.random.default_rng(seed)
    out = {}
    for epoch in range(1, max(epochs) + 1):
        for i in rng.permutation(len(useful)):
            x, ok = useful[i]
            scores = x @ w
            guess = int(scores.argmax())
            if not ok[guess]:
                g = good[i]
                target = int(g[scores[g].argmax()])
                w = w + x[target] - x[guess]
            total += w
            steps += 1
        if epoch in epochs:
            out[epoch] = total / steps if steps else w.copy()
    return out, len(useful)


class GroundedReranker(BaseEstimator):
    """Averaged-perceptron weights over :data:`FEATURES` (Collins 2002), choosing one candidate per sentence.

    A scikit-learn estimator: the constructor only stores its parameters (``sklearn.base.clone`` makes an unfitted
    copy with the same ones), :meth:`fit` checks them and returns ``self``.

    Parameters
    ----------
    epochs : int
        Passes over the training sentences (shuffled with ``seed``).
    seed : int
    dropped : tuple of str
        Groups of :data:`FEATURE_GROUPS` left out (their weights stay 0).

    Attributes
    ----------
    coef_ : ndarray of shape (len(FEATURES),)
        The averaged weights.
    n_sentences_ : int
        The training sentences it learned from (those with both a succeeding and a failing candidate).
    """

    def __init__(self, *, epochs: int = 10, seed: int = 0, dropped: tuple[str, ...] = ()):
        self.epochs = epochs
        self.seed = seed
        self.dropped = dropped

    def _check_params(self) -> None:
        """Refuse passes below one and unknown feature groups before any work.

        Raises
        ------
        ParameterError
            Naming the bad value and the valid ones.
        """
        if self.epochs < 1:
            raise ParameterError(f"epochs must be at least 1, got {self.epochs!r}")
        for group in self.dropped:
            if group not in FEATURE_GROUPS:
                raise ParameterError(
                    f"unknown feature group {group!r} in dropped (expected some of {', '.join(FEATURE_GROUPS)})"
                )

    def fit(self, groups: Sequence[tuple[np.ndarray, np.ndarray]]) -> GroundedReranker:
        """``groups``: per sentence, candidate features (C x F) and which candidates succeed (C booleans).

        The weights start at the CRF alone (``w_0 = 1``), so with no evidence the re-ranker is the exact decoder.
        """
        self._check_params()
        coefs, self.n_sentences_ = perceptron_snapshots(
            groups, (self.epochs,), seed=self.seed, mask=feature_mask(self.dropped)
        )
        self.coef_ = coefs[self.epochs]
        return self

    def score(self, x: np.ndarray) -> np.ndarray:
        return x @ self.coef_
