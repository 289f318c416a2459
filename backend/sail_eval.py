"""SAIL scored as the published systems score it (the corpus notes' "Standard protocol").

**Folds**: leave one map out -- the front end is trained on the single sentences of two maps (labels derived from
their paths, :mod:`routekit.backend.sail`), tested on the third map's items, and the three per-map accuracies are
averaged. Paragraphs are never trained on. Whatever the task, nothing of the test map reaches the training data.

**Success** (``criterion``):

* ``pose`` (the default for single sentences, as align-comp's ``score()``, NeuralWalker's ``check_pos_end`` and
  ozanarkancan/navigation's ``test()`` score them): the final place *and* heading equal the path's last pose. Three
  Grid sentences have a path of one pose whose heading is -1 (not recorded); for them there is no heading to compare
  and the place alone decides.
* ``place`` (the default for paragraphs, as navi's ``SetFinalCoordinatesTestStatistics`` scores them): the final
  place equals the path's last place, heading ignored. For single sentences this is an easier, different metric.

**Segmentation** (``segmentation``): ``data`` (default) executes an item on the data's own sentences -- a single
sentence is one sentence; paragraph ``P``'s sentences are the single-sentence examples ``P-1``, ``P-2``, ... in
order, each decoded from the pose where the previous one ended. A paragraph with gaps in that numbering runs the
sentences it has; a paragraph with none runs nothing (the follower stays at its start). Both stay in the
denominator, scored like every other paragraph (:func:`data_segmentation` lists them). ``spacy`` instead cuts the
item's own text with spaCy's sentencizer.

**Start heading** (``start_heading``): a path's first heading is -1 at every paragraph start (the data collection
randomised it). ``unknown`` (default): the follower gets the path's first place, and its first heading only where
the data records one; at -1 each decoder is run from the four headings and keeps its best-scoring legal result
(ties, and plain Viterbi, whose labels do not depend on the heading, take the first heading that works in SAIL's
order 0, 90, 180, 270). ``given``: the heading of the path's first pose or, where that is -1, the first heading the
path records -- this tells the system which way the follower faced, so such rows are labelled. A path that records
no heading at all (the three one-pose Grid sentences) falls back to the four headings.

**Rows**: ``stand-still`` (no action, the start resolved like any other row), then the front end's map-free labels
(``crf``) and, for a CRF, its two map-constrained decoders (``crf+paper-viterbi``, ``crf+constrained``,
:mod:`routekit.backend.decoding`). With ``actions="grounded"`` (the default) a fourth CRF row, ``crf+grounded``,
re-ranks the exact decoder's legal labellings by the CRF plus grounding scores (:mod:`routekit.backend.sail_grounded`
documents the model): its landmark lexicon and its weights are learned inside the fold from the training maps
only; the candidates of a sentence are the exact decoder's best legal labelling and its one-chunk neighbours (one
chunk's action replaced by another of its kind), from every start pose; a paragraph's path maximises the total
score over its sentences' candidates (an exact search over poses). ``actions="counts"`` leaves that row out. The
front end is injectable (``front_end=``, a factory of an estimator with ``fit(X, y)`` and ``predict(X)``) so that
tests can pass a recording or memorising one.

The rule baseline is not run on SAIL: System 2's rules look for doors, hallways and ordinals of side branches, and
SAIL's directions are about turns, counts of intersections, floor colours and objects; an honest adaptation would
be a new rule system, not the paper's baseline.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
import pycrfsuite
from joblib import delayed

from routekit.segment.crf import CrfChunker
from routekit.segment.labels import chunk_labels, chunks
from routekit.segment.plumbing.errors import DataDirError, ParameterError
from routekit.segment.plumbing.parallel import run_parallel
from routekit.segment.tokenize import sentence_index

from .crf_scores import crf_arrays
from .decoding import LabelStructure, PoseTable, constrained_viterbi, paper_viterbi
from .maps import Map, Pose
from .sail import SAIL_MAPS, SailExample, execute_labels, go, load_sail_maps, read_sail_examples, sail_pose, sail_triple
from .sail_grounded import (
    FEATURE_GROUPS,
    FEATURES,
    GroundedReranker,
    candidate_steps,
    feature_mask,
    lexicon_features,
    perceptron_snapshots,
    static_features,
)
from .sail_lexicon import LEXICON_RULES, Lexicon, learn_lexicon

__all__ = [
    "CRITERIA",
    "SEGMENTATIONS",
    "START_HEADINGS",
    "FRONT_ENDS",
    "ACTIONS",
    "DESIGNS",
    "TASKS",
    "INNER_LEXICONS",
    "INNER_DROPPED",
    "INNER_EPOCHS",
    "PUBLISHED",
    "PUBLISHED_START_HEADING",
    "SailItem",
    "succeeds",
    "start_poses",
    "start_order",
    "single_items",
    "data_segmentation",
    "spacy_segmentation",
    "evaluate_sail",
    "format_sail_table",
    "sail_markdown",
]

CRITERIA = ("pose", "place")
SEGMENTATIONS = ("data", "spacy")
START_HEADINGS = ("unknown", "given")
FRONT_ENDS = ("crf", "crf+paper-viterbi", "crf+constrained", "crf+grounded")
ACTIONS = ("counts", "grounded")
DESIGNS = ("inner", "fixed")
TASKS = ("single", "paragraph", "both")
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
BEAM = None
"""Poses the grounded row keeps between the sentences of a paragraph (:func:`_follow_grounded`); None keeps every
pose reached, which makes the search exact (see there). Was 8 before issue 14's paragraph work."""
_TURN_LABELS = ("TL", "TR", "TA")
_MOVE_LABELS = ("FE",) + tuple(f"F{k}" for k in range(1, 9))
_SAIL_HEADINGS = (0, 90, 180, 270)

PUBLISHED = {
    "Chen & Mooney 2011": (54.40, 16.18),
    "Chen 2012": (57.28, 19.18),
    "Kim & Mooney 2012": (57.22, 20.17),
    "Kim & Mooney 2013": (62.81, 26.57),
    "Artzi & Zettlemoyer 2013": (65.28, 31.93),
    "Artzi et al. 2014": (64.36, 35.44),
    "Andreas & Klein 2015": (59.6, None),
    "Mei et al. 2016": (71.05, 30.34),
}
"""Published accuracies (single sentence, paragraph; %) as NOTES.md tabulates them (Mei et al.: test)."""

PUBLISHED_START_HEADING = {
    "Chen & Mooney 2011": "not stated in the notes",
    "Chen 2012": "not stated in the notes",
    "Kim & Mooney 2012": "not stated in the notes",
    "Kim & Mooney 2013": "not stated in the notes",
    "Artzi & Zettlemoyer 2013": "fixed 0, gold trace includes the first turn (navi): not told",
    "Artzi et al. 2014": "fixed 0, gold trace includes the first turn (navi): not told",
    "Andreas & Klein 2015": "-1 read as 0 (align-comp): not told",
    "Mei et al. 2016": "first known heading - 90 (NeuralWalker): in effect given",
}
"""The start-heading convention of each published system, as the corpus notes describe its public code."""


@dataclass(frozen=True)
class SailItem:
    """One test item: a path to reproduce and the token lists of the sentences it is executed on, in order."""

    id: str
    map: str
    text: str
    path: tuple[tuple[int, int, int], ...]
    sentences: tuple[tuple[str, ...], ...]
    gold: tuple[str, ...] = ()


def succeeds(end: Pose | None, path: Sequence[tuple[int, int, int]], criterion: str = "pose") -> bool:
    """Did a follower that stopped at ``end`` do what the path did (see the module docstring)?

    >>> path = [(1, 1, -1), (1, 1, 90), (2, 1, 90)]
    >>> here, wrong_way = sail_pose(2, 1, 90), sail_pose(2, 1, 0)
    >>> succeeds(here, path), succeeds(wrong_way, path), succeeds(wrong_way, path, "place")
    (True, False, True)
    >>> succeeds(sail_pose(1, 1, 90), path, "place"), succeeds(None, path, "place")
    (False, False)
    """
    if criterion not in CRITERIA:
        raise ParameterError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")
    if end is None:
        return False
    x, y, h = path[-1]
    if end.place != f"{x},{y}":
        return False
    return criterion == "place" or h == -1 or end.heading == sail_pose(x, y, h).heading


def start_poses(path: Sequence[tuple[int, int, int]], start_heading: str = "unknown") -> list[Pose]:
    """The start poses a follower is run from, best-scoring kept (see the module docstring).

    >>> [sail_triple(p) for p in start_poses([(3, 5, -1), (3, 5, 180)])]
    [(3, 5, 0), (3, 5, 90), (3, 5, 180), (3, 5, 270)]
    >>> [sail_triple(p) for p in start_poses([(3, 5, -1), (3, 5, 180)], "given")]
    [(3, 5, 180)]
    >>> [sail_triple(p) for p in start_poses([(3, 5, 90), (3, 5, 180)])]
    [(3, 5, 90)]
    """
    if start_heading not in START_HEADINGS:
        raise ParameterError(f"start heading must be one of {', '.join(START_HEADINGS)}, got {start_heading!r}")
    x, y, h = path[0]
    if h == -1 and start_heading == "given":
        h = next((hh for _, _, hh in path if hh != -1), -1)
    if h != -1:
        return [sail_pose(x, y, h)]
    return [sail_pose(x, y, hh) for hh in _SAIL_HEADINGS]


def start_order(starts: Sequence[Pose], item_id: str, seed: int = 0) -> list[Pose]:
    """The order in which an item's start poses are tried: drawn per item from ``seed`` (and the item's id), so
    that a tie between start headings goes to each of them equally often, never to the first in SAIL's list.

    >>> hs = [sail_triple(p)[2] for p in start_order(start_poses([(3, 5, -1)]), "2-1", seed=0)]
    >>> sorted(hs), hs == [0, 90, 180, 270] or hs != [0, 90, 180, 270]
    ([0, 90, 180, 270], True)
    >>> start_order(start_poses([(3, 5, 90)]), "2-1") == start_poses([(3, 5, 90)])
    True
    """
    if len(starts) < 2:
        return list(starts)
    rng = np.random.default_rng([seed, zlib.crc32(item_id.encode())])
    return [starts[i] for i in rng.permutation(len(starts))]


def _spacy_sentences(tokens: Sequence[str]) -> tuple[tuple[str, ...], ...]:
    """Tokens cut into sentences by spaCy's sentencizer."""
    if not tokens:
        return ((),)
    index = sentence_index(list(tokens))
    return tuple(tuple(t for t, i in zip(tokens, index) if i == k) for k in range(int(index[-1]) + 1))


def single_items(sentences: Sequence[SailExample], segmentation: str = "data") -> list[SailItem]:
    """Single-sentence test items: each sentence whole (``data``) or cut by spaCy (``spacy``)."""
    cut = (lambda e: (e.tokens,)) if segmentation == "data" else (lambda e: _spacy_sentences(e.tokens))
    return [SailItem(e.id, e.map, e.text, e.path, cut(e), e.labels) for e in sentences]


def spacy_segmentation(paragraphs: Sequence[SailExample]) -> list[SailItem]:
    """Paragraph test items cut into sentences by spaCy's sentencizer."""
    return [SailItem(p.id, p.map, p.text, p.path, _spacy_sentences(p.tokens), p.labels) for p in paragraphs]


def data_segmentation(
    paragraphs: Sequence[SailExample], sentences: Sequence[SailExample]
) -> tuple[list[SailItem], dict]:
    """Paragraph test items on the data's own sentences ``P-1``, ``P-2``, ..., and what was irregular.

    The report lists the paragraphs whose sentence numbers are not ``1..n`` (``with_gaps``: they run the
    sentences they have, in order) and those with no sentence at all (``without_sentences``: they run nothing);
    every paragraph stays an item.
    """
    by_paragraph: dict[str, list[tuple[int, SailExample]]] = {}
    for e in sentences:
        p, _, s = e.id.partition("-")
        if s.isdigit():
            by_paragraph.setdefault(p, []).append((int(s), e))
    items, gaps, empty = [], [], []
    for p in paragraphs:
        own = sorted(by_paragraph.get(p.id, []), key=lambda se: se[0])
        numbers = [s for s, _ in own]
        if not own:
            empty.append(p.id)
        elif numbers != list(range(1, len(own) + 1)):
            gaps.append(p.id)
        items.append(SailItem(p.id, p.map, p.text, p.path, tuple(e.tokens for _, e in own), p.labels))
    report = {
        "paragraphs": len(paragraphs),
        "with_gaps": len(gaps),
        "without_sentences": len(empty),
        "with_gaps_ids": gaps,
        "without_sentences_ids": empty,
        "handling": "kept in the denominator: gaps run the sentences present in order, "
        "no sentences run no action (the follower stays at the start)",
    }
    return items, report


def _tag(model, sentences: Sequence[Sequence[str]]):
    """The front end's tags for each sentence, and (for a CRF) each sentence's CRFsuite attributes."""
    if isinstance(model, CrfChunker):
        feats = [model.features(list(s)) for s in sentences]
        return [model.tagger_.tag(pycrfsuite.ItemSequence(f)) if f else [] for f in feats], feats
    predicted = model.predict([list(s) for s in sentences])
    return [list(t) if s else [] for s, t in zip(sentences, predicted)], None


def _follow(
    item: SailItem, model, name: str, arrays, floor: Map, table: PoseTable, starts: Sequence[Pose]
) -> dict[str, tuple[list[str], Pose | None, Pose]]:
    """Each row's labels, end pose and chosen start pose for one item, decoding sentence by sentence.

    Each sentence is tagged on its own (the chunker was trained on single sentences) and decoded from the pose
    the previous sentence ended in; with several start poses each decoder keeps its best, ties and the rows that
    have no score (standing still, plain labels) taking the first in ``starts`` (:func:`start_order`).
    """
    tag_lists, feats = _tag(model, item.sentences)
    labels = [lab for tags in tag_lists for lab in chunk_labels(tags)]
    out = {"stand-still": ([], starts[0], starts[0])}
    end, chosen = None, starts[0]
    for start in starts:
        end = execute_labels(labels, start, floor)
        if end is not None:
            chosen = start
            break
    out[name] = (labels, end, chosen)
    if arrays is None:
        return out
    bound = lambda label, pose: go(label, pose, floor)  # noqa: E731
    states = [arrays.state_scores(f) for f in feats]
    for row, decoder in ((f"{name}+paper-viterbi", paper_viterbi), (f"{name}+constrained", constrained_viterbi)):
        best = None
        for start in starts:
            pose, total, got_labels = start, 0.0, []
            for state in states:
                got = decoder(state, arrays.transitions, arrays.labels, pose, bound, table=table)
                got = (got[0] if got else None) if isinstance(got, list) else got
                if got is None or got.end is None:
                    pose = None
                    break
                pose, total = got.end, total + got.score
                got_labels.extend(chunk_labels(got.tags))
            if pose is not None and (best is None or total > best[0]):
                best = (total, got_labels, pose, start)
        out[row] = (best[1], best[2], best[3]) if best is not None else (labels, None, starts[0])
    return out


def _candidate_bases(
    tokens: Sequence[str], feats, arrays, floor: Map, table: PoseTable, start: Pose, state: np.ndarray | None = None
) -> list[tuple]:
    """The lexicon-independent part of :func:`_candidates`: ``(tags, end, steps, static features)`` per candidate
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


def _featurize(
    tokens: Sequence[str], bases: Sequence[tuple], start: Pose, floor: Map, lexicon: Lexicon
) -> list[tuple[tuple[str, ...], Pose, np.ndarray]]:
    """:func:`_candidate_bases` completed with the lexicon's features: ``(tags, end, features)``."""
    return [
        (tags, end, lexicon_features(tokens, steps, start, floor, lexicon, static))
        for tags, end, steps, static in bases
    ]


def _candidates(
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
    return _featurize(
        tokens, _candidate_bases(tokens, feats, arrays, floor, table, start, state), start, floor, lexicon
    )


@dataclass(frozen=True)
class _Decoded:
    """Training sentences decoded by a CRF that never saw them: per sentence, per start pose, the candidate
    bases; ``ok`` marks the candidates that end at the sentence's last pose."""

    sentences: tuple
    bases: tuple  # per sentence: tuple of (start, bases)
    ok: tuple  # per sentence: booleans over its candidates, start by start
    fit_ids: frozenset = frozenset()  # the (map, id) of every sentence the decoding CRF was trained on


def _decode_training(
    sentences: Sequence[SailExample],
    fit_on: Sequence[SailExample],
    front_end: Callable,
    floor_of: dict[str, Map],
    start_heading: str,
    seed: int,
    model=None,
) -> _Decoded:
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
            b = _candidate_bases(e.tokens, feats, arrays, floor, tables[e.map], start, state)
            per_start.append((start, tuple(b)))
            ok.extend(succeeds(end, e.path, "pose") for _, end, _, _ in b)
        bases.append(tuple(per_start))
        oks.append(np.array(ok, dtype=bool))
    return _Decoded(tuple(sentences), tuple(bases), tuple(oks), frozenset((e.map, e.id) for e in fit_on))


def _groups(decoded: _Decoded, floor_of: dict[str, Map], lexicon: Lexicon) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per decoded sentence, its candidates' features under ``lexicon`` and which succeed."""
    out = []
    for e, per_start, ok in zip(decoded.sentences, decoded.bases, decoded.ok):
        xs = [x for start, b in per_start for _, _, x in _featurize(e.tokens, b, start, floor_of[e.map], lexicon)]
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


def _half_decode(
    sentences: Sequence[SailExample], front_end: Callable, floor_of: dict[str, Map], start_heading: str, seed: int
) -> list[_Decoded]:
    """Sentences cross-fitted on their own: each half (:func:`_halves`) decoded by a CRF trained on the other."""
    a, b = _halves(sentences)
    if not a or not b:
        return []
    return [
        _decode_training(a, b, front_end, floor_of, start_heading, seed),
        _decode_training(b, a, front_end, floor_of, start_heading, seed),
    ]


def _config_key(lex: tuple, dropped: tuple, epochs: int) -> str:
    rule, count, lift = lex
    thresholds = "" if rule == "names" else f" {count}/{lift:g}x"
    return (
        f"{rule}{thresholds} | {'all features' if not dropped else 'without ' + ', '.join(dropped)} | {epochs} epochs"
    )


def _inner_selection(
    train: Sequence[SailExample],
    floor_of: dict[str, Map],
    front_end: Callable,
    start_heading: str,
    cross: dict[str, _Decoded],
    seed: int,
    halves: dict[str, list[_Decoded]] | None = None,
) -> tuple[dict, dict]:
    """Choose the lexicon (rule and thresholds), the feature groups and the passes on the fold's training maps.

    Inner folds: each training map V is validated on by a model learned from the other training map(s) R alone --
    its lexicon from R, its CRF trained on R (``cross[V]``, the same decoding the outer re-ranker trains on), its
    re-ranker trained on R's sentences decoded cross-fitted within R (two halves by paragraph, each decoded by a
    CRF trained on the other; ``halves[R]`` when given, as :func:`_half_decode` makes it). The score of a design is the mean over the inner folds of V's single-sentence
    full-pose accuracy; the best wins, ties going to the earlier candidate (:data:`INNER_LEXICONS`,
    :data:`INNER_DROPPED`, :data:`INNER_EPOCHS`, each listing the fixed design first).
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
            inner_train = _half_decode(rest, front_end, floor_of, start_heading, seed)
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


def _grounded_training(
    train: Sequence[SailExample],
    maps: dict[str, Map],
    front_end: Callable,
    start_heading: str,
    lexicon_rule: str = LEXICON_RULES[0],
    seed: int = 0,
    design: str = "inner",
    cross: dict[str, _Decoded] | None = None,
    halves: dict[str, list[_Decoded]] | None = None,
) -> tuple[Lexicon, GroundedReranker, dict | None]:
    """The fold's lexicon and re-ranker, from the training maps only.

    Each training map's sentences are decoded by a CRF trained on the other training map(s) (cross-fitting); with
    ``design="inner"`` :func:`_inner_selection` first chooses the lexicon, feature groups and passes on those maps;
    then the lexicon is learned from every training sentence and the perceptron learns which candidate succeeds.
    ``cross`` (training map -> its sentences so decoded) and ``halves`` (:func:`_inner_selection`) may be given
    precomputed (:func:`_grounded_folds` shares them between the folds that need them).
    """
    train_maps = sorted({e.map for e in train})
    if cross is None:
        cross = {
            m: _decode_training(
                [e for e in train if e.map == m], [e for e in train if e.map != m], front_end, maps, start_heading, seed
            )
            for m in train_maps
            if len(train_maps) > 1
        }
    record = None
    if design == "inner" and len(train_maps) > 1:
        chosen, record = _inner_selection(train, maps, front_end, start_heading, cross, seed, halves)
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


def _follow_grounded(
    item: SailItem,
    feats,
    arrays,
    floor: Map,
    table: PoseTable,
    starts: Sequence[Pose],
    lexicon: Lexicon,
    reranker: GroundedReranker,
) -> tuple[list[str], Pose | None, Pose]:
    """The grounded row: the item's labels, end pose and start pose of highest total re-ranker score.

    A search over the sentences keeping one entry per pose reached (at most :data:`BEAM` of them; ``None``, the
    default, keeps them all): each entry is extended by every legal candidate of the next sentence from its pose;
    the start poses are the first entries, so a later sentence's grounding can still decide an unknown start
    heading. A sentence's candidates and their scores depend only on the pose it starts from, so keeping the best
    entry per pose loses nothing: with every pose kept this is Viterbi over poses, and the result is the exact
    maximiser of the paragraph's total score over the candidates of its sentences. Ties keep the earlier start
    and candidate.
    """
    beam = [(0.0, [], start, start) for start in starts]
    for tokens, f in zip(item.sentences, feats):
        grown = []
        state = arrays.state_scores(f) if tokens else None
        for total, labels, pose, first in beam:
            cands = _candidates(tokens, f, arrays, floor, table, pose, lexicon, state)
            if not cands:
                continue
            scores = reranker.score(np.array([x for _, _, x in cands]))
            grown.extend(
                (total + float(sc), labels + chunk_labels(tags), end, first)
                for (tags, end, _), sc in zip(cands, scores)
            )
        if not grown:
            return [], None, starts[0]
        grown.sort(key=lambda entry: -entry[0])
        beam, seen = [], set()
        for entry in grown:
            if entry[2] not in seen and (BEAM is None or len(beam) < BEAM):
                seen.add(entry[2])
                beam.append(entry)
    return beam[0][1], beam[0][2], beam[0][3]


def _record(item: SailItem, row: str, labels, end: Pose | None, start: Pose) -> dict:
    return {
        "front_end": row,
        "map": item.map,
        "id": item.id,
        "text": item.text,
        "start": list(item.path[0]),
        "start_heading_known": item.path[0][2] != -1,
        "start_heading": sail_triple(start)[2],
        "labels": list(labels),
        "end": None if end is None else list(sail_triple(end)),
        "gold": list(item.gold),
        "goal": list(item.path[-1]),
        "ok": {c: succeeds(end, item.path, c) for c in CRITERIA},
    }


def _run_fold(
    test_map: str,
    train: Sequence[SailExample],
    tests: dict[str, Sequence[SailItem]],
    floor: Map,
    front_end: Callable,
    start_heading: str,
    actions: str = "counts",
    maps: dict[str, Map] | None = None,
    lexicon_rule: str = LEXICON_RULES[0],
    seed: int = 0,
    design: str = "inner",
    prepared: dict | None = None,
) -> dict:
    """Train a fresh front end on ``train`` (never the test map's) and follow every item of every test set.

    With ``actions="grounded"`` (a CRF front end and the training ``maps``) the lexicon and the re-ranker are
    learned from ``train`` too (their design chosen on it, ``design="inner"``), and the ``crf+grounded`` row is
    added. Start poses are tried in :func:`start_order`. ``prepared`` (``model``, ``lexicon``, ``reranker``,
    ``record``) is that training done already on ``train`` (:func:`_grounded_folds`).
    """
    if prepared is not None:
        model = prepared["model"]
    else:
        model = front_end().fit([e.sequence() for e in train], [list(e.tags) for e in train])
    is_crf = isinstance(model, CrfChunker)
    name = "crf" if is_crf else getattr(model, "name", type(model).__name__)
    arrays = crf_arrays(model) if is_crf else None
    actions_of = LabelStructure.of(arrays.labels).actions if is_crf else ()
    table = PoseTable(lambda label, pose: go(label, pose, floor), actions_of)
    grounded = actions == "grounded" and is_crf and maps is not None
    record = None
    if grounded and prepared is not None:
        lexicon, reranker, record = prepared["lexicon"], prepared["reranker"], prepared["record"]
    elif grounded:
        lexicon, reranker, record = _grounded_training(
            train, maps, front_end, start_heading, lexicon_rule, seed, design
        )
    results: dict[str, dict[str, list[dict]]] = {}
    for task, items in tests.items():
        out = results[task] = {}
        for item in items:
            starts = start_order(start_poses(item.path, start_heading), item.id, seed)
            rows = _follow(item, model, name, arrays, floor, table, starts)
            if grounded:
                feats = [model.features(list(s)) for s in item.sentences]
                rows[f"{name}+grounded"] = _follow_grounded(
                    item, feats, arrays, floor, table, starts, lexicon, reranker
                )
            for row, (labels, end, start) in rows.items():
                out.setdefault(row, []).append(_record(item, row, labels, end, start))
    res = {"map": test_map, "results": results}
    if grounded:
        weights = dict(zip(FEATURES, reranker.coef_.round(4).tolist()))
        res["grounding"] = {
            "lexicon_size": len(lexicon.names),
            "weights": weights,
            "training_sentences_with_a_choice": reranker.n_sentences_,
        }
        if record is not None:
            res["inner_selection"] = record
    return res


def _run_map(
    test_map: str,
    train: Sequence[SailExample],
    test: Sequence[SailItem],
    floor: Map,
    front_end: Callable,
    start_heading: str,
    actions: str = "counts",
    maps: dict[str, Map] | None = None,
    lexicon_rule: str = LEXICON_RULES[0],
    seed: int = 0,
    design: str = "inner",
) -> dict:
    """:func:`_run_fold` with one test set: ``results`` is that set's rows."""
    res = _run_fold(
        test_map, train, {"test": test}, floor, front_end, start_heading, actions, maps, lexicon_rule, seed, design
    )
    return res | {"results": res["results"]["test"]}


def _fit_outer(test_map: str, train: Sequence[SailExample], front_end: Callable):
    return ("outer", test_map), front_end().fit([e.sequence() for e in train], [list(e.tags) for e in train])


def _cross_decode(fit_map: str, by_map: dict, front_end: Callable, floor_of: dict, start_heading: str, seed: int):
    """Every other map's training sentences decoded by one CRF trained on ``fit_map``'s alone."""
    fit_on = by_map[fit_map]
    model = front_end().fit([e.sequence() for e in fit_on], [list(e.tags) for e in fit_on])
    return ("cross", fit_map), {
        m: _decode_training(by_map[m], fit_on, front_end, floor_of, start_heading, seed, model)
        for m in sorted(by_map)
        if m != fit_map
    }


def _halves_task(m: str, by_map: dict, front_end: Callable, floor_of: dict, start_heading: str, seed: int):
    return ("halves", m), _half_decode(by_map[m], front_end, floor_of, start_heading, seed)


def _train_fold(test_map: str, train, maps, front_end, start_heading, lexicon_rule, seed, design, cross, halves):
    return test_map, _grounded_training(
        train, maps, front_end, start_heading, lexicon_rule, seed, design, cross, halves
    )


def _grounded_folds(
    trainable: Sequence[SailExample],
    items_of: dict,
    maps: dict,
    front_end: Callable,
    start_heading: str,
    lexicon_rule: str,
    seed: int,
    design: str,
    jobs: int,
    progress: bool,
) -> list[dict]:
    """The folds of a CRF front end with the grounded row, in three parallel stages that share work.

    1. Fold-independent fits: each fold's CRF (two maps), each map's own CRF with the other maps' sentences
       decoded by it (the cross-fitting: map A decoded by the CRF of map B serves the fold whose training maps are
       A and B), and each map's halves cross-decoded (the inner folds' re-ranker training).
    2. Per fold, on its training maps only: the inner selection, the lexicon and the re-ranker.
    3. Per fold and task: every row followed on the test map.

    The outputs equal :func:`_run_fold`'s for each fold (each piece is trained on the same sentences).
    """
    by_map = {m: [e for e in trainable if e.map == m] for m in SAIL_MAPS}
    train_of = {f: [e for e in trainable if e.map != f] for f in SAIL_MAPS}
    stage = [delayed(_fit_outer)(f, train_of[f], front_end) for f in SAIL_MAPS]
    stage += [delayed(_cross_decode)(m, by_map, front_end, maps, start_heading, seed) for m in SAIL_MAPS]
    if design == "inner":
        stage += [delayed(_halves_task)(m, by_map, front_end, maps, start_heading, seed) for m in SAIL_MAPS]
    fitted = dict(
        run_parallel(
            stage,
            jobs=jobs,
            progress=progress,
            name="sail: fits (fold CRFs, map CRFs, halves)",
            describe=lambda r: f"{r[0][0]} {r[0][1]}",
        )
    )
    halves = {m: fitted[("halves", m)] for m in SAIL_MAPS if ("halves", m) in fitted}
    stage = []
    for f in SAIL_MAPS:
        train_maps = [m for m in SAIL_MAPS if m != f]
        cross = {v: fitted[("cross", r)][v] for v in train_maps for r in train_maps if r != v}
        own = {m: halves[m] for m in train_maps if m in halves}
        stage.append(
            delayed(_train_fold)(f, train_of[f], maps, front_end, start_heading, lexicon_rule, seed, design, cross, own)
        )
    trained = dict(
        run_parallel(
            stage,
            jobs=jobs,
            progress=progress,
            name="sail: fold (inner selection, re-ranker)",
            describe=lambda r: f"fold {r[0]}",
        )
    )
    stage = [
        delayed(_run_fold)(
            f,
            train_of[f],
            {t: [it for it in items if it.map == f]},
            maps[f],
            front_end,
            start_heading,
            "grounded",
            maps,
            lexicon_rule,
            seed,
            design,
            {
                "model": fitted[("outer", f)],
                "lexicon": trained[f][0],
                "reranker": trained[f][1],
                "record": trained[f][2],
            },
        )
        for t, items in items_of.items()
        for f in SAIL_MAPS
    ]
    done = run_parallel(
        stage,
        jobs=jobs,
        progress=progress,
        name="sail: test (map x task)",
        describe=lambda r: (
            f"tested on {r['map']}, " + ", ".join(f"{len(v['stand-still'])} {t} items" for t, v in r["results"].items())
        ),
    )
    merged: dict[str, dict] = {}
    for res in done:
        m = merged.setdefault(res["map"], {k: v for k, v in res.items() if k != "results"} | {"results": {}})
        m["results"].update(res["results"])
    return [merged[f] for f in SAIL_MAPS]


def _rows(per_map: dict, criterion: str) -> list[dict]:
    """One row per front end: the mean of the per-map accuracies (%) under ``criterion``."""
    rows = []
    for row in per_map[SAIL_MAPS[0]]:
        accs = {
            m: round(100.0 * sum(r["ok"][criterion] for r in per_map[m][row]) / max(len(per_map[m][row]), 1), 2)
            for m in SAIL_MAPS
        }
        rows.append({"front_end": row, "accuracy": round(sum(accs.values()) / len(accs), 2), "per_map": accs})
    return rows


def _start_split(per_map: dict, criterion: str) -> dict:
    """Per front end, items and accuracy (%, pooled over the maps) with the start heading known / unknown."""
    out = {}
    for row in per_map[SAIL_MAPS[0]]:
        records = [r for m in SAIL_MAPS for r in per_map[m][row]]
        out[row] = {}
        for part, known in (("known", True), ("unknown", False)):
            mine = [r for r in records if r["start_heading_known"] == known]
            ok = sum(r["ok"][criterion] for r in mine)
            out[row][part] = {
                "items": len(mine),
                "successes": ok,
                "accuracy": round(100.0 * ok / len(mine), 2) if mine else None,
            }
    return out


def evaluate_sail(
    data_dir,
    task: str = "single",
    *,
    criterion: str | None = None,
    segmentation: str = "data",
    start_heading: str = "unknown",
    actions: str = "grounded",
    lexicon: str | None = None,
    design: str = "inner",
    front_end: Callable | None = None,
    seed: int = 0,
    jobs: int = 1,
    progress: bool = True,
    **crf_params,
) -> dict:
    """Leave-one-map-out accuracy of each row; the ``routekit sail eval --json`` result.

    Parameters
    ----------
    task : {"single", "paragraph", "both"}
        ``both`` trains each fold once and tests it on both tasks; the result then has a ``single`` and a
        ``paragraph`` result, each as its own task would return it.
    criterion : {"pose", "place"}, optional
        Success measure; default ``pose`` for single sentences and ``place`` for paragraphs, as published.
    segmentation : {"data", "spacy"}
        The sentences an item is executed on (the data's own, or spaCy's split of the item's text).
    start_heading : {"unknown", "given"}
    actions : {"grounded", "counts"}
        ``grounded`` (default) adds the ``crf+grounded`` row (:mod:`routekit.backend.sail_grounded`: the exact
        decoder's legal labellings re-ranked by the CRF plus grounding scores); ``counts`` runs the count labels'
        rows only.
    design : {"inner", "fixed"}
        ``inner`` (default): the grounded row's lexicon rule and thresholds, feature groups and passes are chosen
        inside each fold on its training maps (:func:`_inner_selection`; the result's ``inner_selection``);
        ``fixed``: the first candidate of each (``lexicon`` may then name another rule).
    lexicon : {"names+content", "content", "names", "learned"}, optional
        With ``design="fixed"``, the grounded row's lexicon rule (:func:`~routekit.backend.sail_grounded.learn_lexicon`).
    front_end : callable, optional
        A factory of an unfitted estimator (``fit(X, y)`` returning itself, ``predict(X)``); default a
        :class:`~routekit.segment.crf.CrfChunker` with ``crf_params``.
    seed : int
        The order in which the grounded row's averaged perceptron visits its training sentences, and the order in
        which an item's unknown start headings are tried (:func:`start_order`).

    Returns
    -------
    dict
        ``task``, ``protocol``, ``criterion``, ``segmentation``, ``start_heading``, ``rows`` (``front_end``,
        ``accuracy`` in %, ``per_map``), ``start_heading_split`` (per row, known / unknown start heading),
        ``examples`` per map, ``gold_heading_unknown`` (items scored on the place because their last heading is
        -1), ``start_heading_not_in_path`` (items whose path records no heading), ``data_segmentation``
        (paragraphs, data segmentation), ``inner_selection`` (per test map, what its fold chose), plus
        ``rows_by_criterion`` (the rows under each criterion), ``failures`` (each row's failed items) and
        ``predictions`` (every row's record of every item) for the command line to pop.
    """
    if task not in TASKS:
        raise ParameterError(f"task must be one of {', '.join(TASKS)}, got {task!r}")
    if task == "both" and criterion is not None:
        raise ParameterError("--criterion applies to one task; with --task both each task uses its published criterion")
    for value, allowed, what in (
        (criterion or "pose", CRITERIA, "criterion"),
        (segmentation, SEGMENTATIONS, "segmentation"),
        (start_heading, START_HEADINGS, "start heading"),
        (actions, ACTIONS, "actions"),
        (lexicon or LEXICON_RULES[0], LEXICON_RULES, "lexicon"),
        (design, DESIGNS, "design"),
    ):
        if value not in allowed:
            raise ParameterError(f"{what} must be one of {', '.join(allowed)}, got {value!r}")
    if lexicon is not None and design == "inner":
        raise ParameterError("the lexicon is chosen inside each fold (design inner); name one with design fixed only")
    lexicon = lexicon or LEXICON_RULES[0]
    if front_end is not None and crf_params:
        raise ParameterError("CRF parameters apply to the default front end only")
    data_dir = Path(data_dir)
    maps = load_sail_maps(data_dir)
    sentences = read_sail_examples(data_dir / "SingleSentence.xml", maps)
    tasks = ("single", "paragraph") if task == "both" else (task,)
    items_of, report = {}, None
    if "single" in tasks:
        items_of["single"] = single_items(sentences, segmentation)
    if "paragraph" in tasks:
        paragraphs = read_sail_examples(data_dir / "Paragraph.xml", maps)
        if segmentation == "data":
            items_of["paragraph"], report = data_segmentation(paragraphs, sentences)
        else:
            items_of["paragraph"] = spacy_segmentation(paragraphs)
    factory = front_end or partial(CrfChunker, **crf_params)
    trainable = [e for e in sentences if e.tags]
    if actions == "grounded" and isinstance(factory(), CrfChunker):
        done = _grounded_folds(trainable, items_of, maps, factory, start_heading, lexicon, seed, design, jobs, progress)
    else:
        jobs_ = [
            delayed(_run_fold)(
                m,
                [e for e in trainable if e.map != m],
                {t: [it for it in items if it.map == m] for t, items in items_of.items()},
                maps[m],
                factory,
                start_heading,
                actions,
                maps,
                lexicon,
                seed,
                design,
            )
            for m in SAIL_MAPS
        ]
        done = run_parallel(
            jobs_,
            jobs=jobs,
            progress=progress,
            name="sail: map",
            describe=lambda r: (
                f"tested on {r['map']}, "
                + ", ".join(f"{len(v['stand-still'])} {t} items" for t, v in r["results"].items())
            ),
        )
    results = {}
    for t in tasks:
        per_map = {res["map"]: res["results"][t] for res in done}
        for m in SAIL_MAPS:
            if not per_map[m]:
                raise DataDirError(
                    f"no {t} examples on map {m!r}: leave-one-map-out needs all three maps", path=data_dir
                )
        results[t] = _result(
            t,
            per_map,
            items_of[t],
            done,
            criterion or ("pose" if t == "single" else "place"),
            segmentation,
            start_heading,
            actions,
            lexicon,
            seed,
            design,
            report if t == "paragraph" else None,
        )
    if task != "both":
        return results[task]
    return {"task": "both", "single": results["single"], "paragraph": results["paragraph"]}


def _result(
    task: str,
    per_map: dict,
    items: Sequence[SailItem],
    done: list,
    criterion: str,
    segmentation: str,
    start_heading: str,
    actions: str,
    lexicon: str,
    seed: int,
    design: str,
    report: dict | None,
) -> dict:
    by_criterion = {c: _rows(per_map, c) for c in CRITERIA}
    failures = {
        row: [r for m in SAIL_MAPS for r in per_map[m][row] if not r["ok"][criterion]] for row in per_map[SAIL_MAPS[0]]
    }
    grounded = actions == "grounded"
    result = {
        "task": task,
        "protocol": "leave-one-map-out",
        "criterion": criterion,
        "segmentation": segmentation,
        "start_heading": start_heading,
        "actions": actions,
        **({"design": design, "seed": seed} if grounded else {}),
        **({"lexicon": lexicon} if grounded and design == "fixed" else {}),
        "rows": by_criterion[criterion],
        "start_heading_split": _start_split(per_map, criterion),
        "examples": {m: len(per_map[m]["stand-still"]) for m in SAIL_MAPS},
        "gold_heading_unknown": sum(it.path[-1][2] == -1 for it in items),
        "start_heading_not_in_path": sum(all(h == -1 for _, _, h in it.path) for it in items),
    }
    if report is not None:
        result["data_segmentation"] = report
    grounding = {res["map"]: res["grounding"] for res in done if "grounding" in res}
    if grounding:
        result["grounding_by_test_map"] = grounding
    inner = {res["map"]: res["inner_selection"] for res in done if "inner_selection" in res}
    if inner:
        result["inner_selection"] = inner
    result["rows_by_criterion"] = by_criterion
    result["failures"] = failures
    result["predictions"] = [dict(r, task=task) for m in SAIL_MAPS for row in per_map[m] for r in per_map[m][row]]
    return result


def _title(result: dict) -> str:
    given = (
        " (start heading GIVEN: the system is told which way the follower faced)"
        if result["start_heading"] == "given"
        else ""
    )
    return (
        f"SAIL {result['task']} task, leave-one-map-out, success = final {result['criterion']}, "
        f"{result['segmentation']} segmentation, start heading {result['start_heading']}{given}"
    )


def format_sail_table(result: dict) -> str:
    """Plain-text table of one task next to the published numbers."""
    col = 0 if result["task"] == "single" else 1
    lines = [
        _title(result),
        "examples per map: " + ", ".join(f"{m} {n}" for m, n in result["examples"].items()),
        "",
        f"{'':26} {'accuracy':>9} {'grid':>8} {'jelly':>8} {'l':>8}",
    ]
    for r in result["rows"]:
        pm = r["per_map"]
        lines.append(
            f"{'routekit ' + r['front_end']:26} {r['accuracy']:9.2f} {pm['grid']:8.2f} {pm['jelly']:8.2f} "
            f"{pm['l']:8.2f}"
        )
    seg = result.get("data_segmentation")
    if seg:
        lines.append(
            f"\n{seg['paragraphs']} paragraphs: {seg['with_gaps']} with gaps in their sentence numbers, "
            f"{seg['without_sentences']} without sentences ({seg['handling']})"
        )
    lines.append(f"\npublished ({'single sentence, final pose' if col == 0 else 'paragraph, final place'}):")
    for name, figures in PUBLISHED.items():
        v = figures[col]
        shown = "-" if v is None else f"{v:.2f}"
        lines.append(f"{name:26} {shown:>9}   start heading: {PUBLISHED_START_HEADING[name]}")
    return "\n".join(lines)


def sail_markdown(result: dict) -> str:
    """A markdown table of one task next to the published numbers (for docs/sail.md).

    For single sentences scored on the pose, the place-only figure of each row is in its own last column.
    """
    col = 0 if result["task"] == "single" else 1
    extra = result["task"] == "single" and result["criterion"] == "pose"
    place = {r["front_end"]: r["accuracy"] for r in result["rows_by_criterion"]["place"]} if extra else {}
    head = f"| {result['task']}: final {result['criterion']} | start heading | accuracy | grid | jelly | l |"
    rule = "|---|---|---|---|---|---|"
    if extra:
        head, rule = head + " place only (heading ignored; not the published metric) |", rule + "---|"
    lines = [head, rule]
    for r in result["rows"]:
        pm = r["per_map"]
        line = (
            f"| routekit {r['front_end']} | {result['start_heading']} | **{r['accuracy']:.2f}** | {pm['grid']:.2f} "
            f"| {pm['jelly']:.2f} | {pm['l']:.2f} |"
        )
        lines.append(line + (f" {place[r['front_end']]:.2f} |" if extra else ""))
    for name, figures in PUBLISHED.items():
        v = figures[col]
        if v is not None:
            lines.append(f"| {name} | {PUBLISHED_START_HEADING[name]} | {v:.2f} | | | |" + (" |" if extra else ""))
    return "\n".join(lines)
