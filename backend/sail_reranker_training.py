"""The grounded row's training inside one SAIL fold: its landmark lexicon and re-ranker, from the training maps only.

The re-ranker learns which candidate (:mod:`routekit.backend.sail_candidates`) of a training sentence succeeds, on
sentences decoded by a CRF that never saw them (cross-fitting: each training map's sentences decoded by a CRF
trained on the other training map(s)). With the ``inner`` design the lexicon rule and thresholds, the feature
groups and the passes are first chosen on those maps by leaving one training map out (:func:`inner_selection`).
:mod:`routekit.backend.sail_grounded` documents the features and the perceptron, :mod:`routekit.backend.sail_lexicon`
the lexicon rules.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .crf_scores import crf_arrays
from .decoding import LabelStructure, PoseTable
from .maps import Map
from .sail import SailExample, go
from .sail_candidates import candidate_bases, featurize
from .sail_grounded import FEATURE_GROUPS, FEATURES, GroundedReranker, feature_mask, perceptron_snapshots
from .sail_lexicon import LEXICON_RULES, Lexicon, learn_lexicon
from .sail_protocol import start_order, start_poses, succeeds

__all__ = [
    "INNER_LEXICONS",
    "INNER_DROPPED",
    "INNER_EPOCHS",
    "Decoded",
    "decode_training",
    "half_decode",
    "inner_selection",
    "grounded_training",
]

INNER_LEXICONS = (
    ("names+content", 3, 2.0),
    ("names+content", 5, 3.0),
    ("content", 3, 2.0),
    ("names", 3, 2.0),
    ("learned", 3, 2.0),
)
"""The lexicon rules and content-layer thresholds ``(rule, min_count, min_lift)`` the inner selection tries (the
first is the fixed design's)."""
INNER_DROPPED = ((),) + tuple((g,) for g in FEATURE_GROUPS)
"""The feature sets the inner selection tries: every feature, then every feature but one group."""
INNER_EPOCHS = (10, 5, 20)
"""The re-ranker's passes the inner selection tries (the first is the fixed design's)."""


@dataclass(frozen=True)
class Decoded:
    """Training sentences decoded by a CRF that never saw them: per sentence, per start pose, the candidate
    bases; ``ok`` marks the candidates that end at the sentence's last pose."""

    sentences: tuple
    bases: tuple  # per sentence: tuple of (start, bases)
    ok: tuple  # per sentence: booleans over its candidates, start by start
    fit_ids: frozenset = frozenset()  # the (map, id) of every sentence the decoding CRF was trained on


def decode_training(
    sentences: Sequence[SailExample],
    fit_on: Sequence[SailExample],
    front_end: Callable,
    floor_of: dict[str, Map],
    start_heading: str,
    seed: int,
    model=None,
) -> Decoded:
    """Decode ``sentences`` (one map's) with a front end fitted on ``fit_on`` (none of them; ``model``: that
    front end, already fitted on ``fit_on``)."""
    if model is None:
        model = front_end().fit([e.sequence() for e in fit_on], [list(e.tags) for e in fit_on])
    arrays = crf_arrays(model)
    tables: dict[str, PoseTable] = {}
    bases, oks = [], []
    for e in sentences:
        floor = floor_of[e.map]
        if e.map not in tables:
            tables[e.map] = PoseTable(
                lambda label, pose, f=floor: go(label, pose, f), LabelStructure.of(arrays.labels).actions
            )
        feats = model.features(list(e.tokens))
        state = arrays.state_scores(feats) if e.tokens else None
        per_start, ok = [], []
        for start in start_order(start_poses(e.path, start_heading), e.id, seed):
            b = candidate_bases(e.tokens, feats, arrays, floor, tables[e.map], start, state)
            per_start.append((start, tuple(b)))
            ok.extend(succeeds(end, e.path, "pose") for _, end, _, _ in b)
        bases.append(tuple(per_start))
        oks.append(np.array(ok, dtype=bool))
    return Decoded(tuple(sentences), tuple(bases), tuple(oks), frozenset((e.map, e.id) for e in fit_on))


def _groups(decoded: Decoded, floor_of: dict[str, Map], lexicon: Lexicon) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per decoded sentence, its candidates' features under ``lexicon`` and which succeed."""
    out = []
    for e, per_start, ok in zip(decoded.sentences, decoded.bases, decoded.ok):
        xs = [x for start, b in per_start for _, _, x in featurize(e.tokens, b, start, floor_of[e.map], lexicon)]
        out.append((np.array(xs) if xs else np.zeros((0, len(FEATURES))), ok))
    return out


def _accuracy(groups: Sequence[tuple[np.ndarray, np.ndarray]], coef: np.ndarray) -> float:
    """Share of sentences whose best-scoring candidate (ties: the first) succeeds; no candidate = a failure."""
    return sum(bool(ok[int((x @ coef).argmax())]) for x, ok in groups if len(ok)) / max(len(groups), 1)


def _halves(sentences: Sequence[SailExample]) -> tuple[list, list]:
    """A map's sentences in two halves by paragraph (alternate paragraph ids in sorted order)."""
    ids = sorted({e.id.partition("-")[0] for e in sentences}, key=lambda p: (len(p), p))
    first = set(ids[0::2])
    return (
        [e for e in sentences if e.id.partition("-")[0] in first],
        [e for e in sentences if e.id.partition("-")[0] not in first],
    )


def half_decode(
    sentences: Sequence[SailExample], front_end: Callable, floor_of: dict[str, Map], start_heading: str, seed: int
) -> list[Decoded]:
    """Sentences cross-fitted on their own: each half (:func:`_halves`) decoded by a CRF trained on the other."""
    a, b = _halves(sentences)
    if not a or not b:
        return []
    return [
        decode_training(a, b, front_end, floor_of, start_heading, seed),
        decode_training(b, a, front_end, floor_of, start_heading, seed),
    ]


def _config_key(lex: tuple, dropped: tuple, epochs: int) -> str:
    rule, count, lift = lex
    thresholds = "" if rule == "names" else f" {count}/{lift:g}x"
    return (
        f"{rule}{thresholds} | {'all features' if not dropped else 'without ' + ', '.join(dropped)} | {epochs} epochs"
    )


def inner_selection(
    train: Sequence[SailExample],
    floor_of: dict[str, Map],
    front_end: Callable,
    start_heading: str,
    cross: dict[str, Decoded],
    seed: int,
    halves: dict[str, list[Decoded]] | None = None,
) -> tuple[dict, dict]:
    """Choose the lexicon (rule and thresholds), the feature groups and the passes on the fold's training maps.

    Inner folds: each training map V is validated on by a model learned from the other training map(s) R alone --
    its lexicon from R, its CRF trained on R (``cross[V]``, the same decoding the outer re-ranker trains on), its
    re-ranker trained on R's sentences decoded cross-fitted within R (two halves by paragraph, each decoded by a
    CRF trained on the other; ``halves[R]`` when given, as :func:`half_decode` makes it). The score of a design is
    the mean over the inner folds of V's single-sentence full-pose accuracy; the best wins, ties going to the
    earlier candidate (:data:`INNER_LEXICONS`, :data:`INNER_DROPPED`, :data:`INNER_EPOCHS`, each listing the fixed
    design first).
    """
    train_maps = sorted({e.map for e in train})
    scores: dict[tuple, list[float]] = {}
    folds = []
    for v in train_maps:
        rest = [e for e in train if e.map != v]
        rest_maps = sorted({e.map for e in rest})
        if halves is not None and len(rest_maps) == 1 and rest_maps[0] in halves:
            inner_train = halves[rest_maps[0]]
        else:
            inner_train = half_decode(rest, front_end, floor_of, start_heading, seed)
        folds.append({"validate": v, "train": sorted({e.map for e in rest})})
        for lex in INNER_LEXICONS:
            lexicon = learn_lexicon(rest, floor_of, rule=lex[0], min_count=lex[1], min_lift=lex[2])
            groups = [g for d in inner_train for g in _groups(d, floor_of, lexicon)]
            validation = _groups(cross[v], floor_of, lexicon)
            for dropped in INNER_DROPPED:
                coefs, _ = perceptron_snapshots(groups, INNER_EPOCHS, seed=seed, mask=feature_mask(dropped))
                for epochs in INNER_EPOCHS:
                    scores.setdefault((lex, dropped, epochs), []).append(_accuracy(validation, coefs[epochs]))
    order = [(lex, d, e) for lex in INNER_LEXICONS for d in INNER_DROPPED for e in INNER_EPOCHS]
    means = {k: 100.0 * float(np.mean(scores[k])) for k in order}
    best = max(order, key=lambda k: (round(means[k], 6), -order.index(k)))
    (rule, count, lift), dropped, epochs = best
    chosen = {"lexicon": rule, "min_count": count, "min_lift": lift, "dropped": list(dropped), "epochs": epochs}
    record = {
        "inner_folds": folds,
        "candidates": len(order),
        "chosen": chosen,
        "chosen_inner_accuracy": round(means[best], 2),
        "fixed_design_inner_accuracy": round(means[order[0]], 2),
        "inner_accuracy": {_config_key(*k): round(means[k], 2) for k in order},
    }
    return chosen, record


def grounded_training(
    train: Sequence[SailExample],
    maps: dict[str, Map],
    front_end: Callable,
    start_heading: str,
    lexicon_rule: str = LEXICON_RULES[0],
    seed: int = 0,
    design: str = "inner",
    cross: dict[str, Decoded] | None = None,
    halves: dict[str, list[Decoded]] | None = None,
) -> tuple[Lexicon, GroundedReranker, dict | None]:
    """The fold's lexicon and re-ranker, from the training maps only.

    Each training map's sentences are decoded by a CRF trained on the other training map(s) (cross-fitting); with
    ``design="inner"`` :func:`inner_selection` first chooses the lexicon, feature groups and passes on those maps;
    then the lexicon is learned from every training sentence and the perceptron learns which candidate succeeds.
    ``cross`` (training map -> its sentences so decoded) and ``halves`` (:func:`inner_selection`) may be given
    precomputed (:func:`~routekit.backend.sail_folds._grounded_folds` shares them between the folds that need them).
    """
    train_maps = sorted({e.map for e in train})
    if cross is None:
        cross = {
            m: decode_training(
                [e for e in train if e.map == m], [e for e in train if e.map != m], front_end, maps, start_heading, seed
            )
            for m in train_maps
            if len(train_maps) > 1
        }
    record = None
    if design == "inner" and len(train_maps) > 1:
        chosen, record = inner_selection(train, maps, front_end, start_heading, cross, seed, halves)
    else:
        chosen = {
            "lexicon": lexicon_rule,
            "min_count": INNER_LEXICONS[0][1],
            "min_lift": INNER_LEXICONS[0][2],
            "dropped": [],
            "epochs": INNER_EPOCHS[0],
        }
    lexicon = learn_lexicon(
        train, maps, rule=chosen["lexicon"], min_count=chosen["min_count"], min_lift=chosen["min_lift"]
    )
    groups = [g for m in train_maps if m in cross for g in _groups(cross[m], maps, lexicon)]
    reranker = GroundedReranker(epochs=chosen["epochs"], seed=seed, dropped=tuple(chosen["dropped"])).fit(groups)
    return lexicon, reranker, record
