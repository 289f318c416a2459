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

from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

import pycrfsuite
from joblib import delayed

from routekit.segment.cross_validation import run_parallel
from routekit.segment.crf import CrfChunker
from routekit.segment.errors import DataDirError, UsageError
from routekit.segment.labels import chunk_labels, chunks
from routekit.segment.tokenize import sentence_index

from .crf_scores import crf_arrays
from .decoding import LabelStructure, PoseTable, constrained_viterbi, paper_viterbi
from .maps import Map, Pose
from .sail import SAIL_MAPS, SailExample, execute_labels, go, load_sail_maps, read_sail_examples, sail_pose, sail_triple
from .sail_grounded import FEATURES, LEXICON_RULES, GroundedReranker, Lexicon, grounding_features, learn_lexicon

__all__ = ["CRITERIA", "SEGMENTATIONS", "START_HEADINGS", "FRONT_ENDS", "ACTIONS", "PUBLISHED", "PUBLISHED_START_HEADING",
           "SailItem", "succeeds", "start_poses", "single_items", "data_segmentation", "spacy_segmentation",
           "evaluate_sail", "format_sail_table", "sail_markdown"]

CRITERIA = ("pose", "place")
SEGMENTATIONS = ("data", "spacy")
START_HEADINGS = ("unknown", "given")
FRONT_ENDS = ("crf", "crf+paper-viterbi", "crf+constrained", "crf+grounded")
ACTIONS = ("counts", "grounded")
BEAM = None
"""Poses the grounded row keeps between the sentences of a paragraph (:func:`_follow_grounded`); None keeps every
pose reached, which makes the search exact (see there). Was 8 before issue 14's paragraph work."""
_TURN_LABELS = ("TL", "TR", "TA")
_MOVE_LABELS = ("FE",) + tuple(f"F{k}" for k in range(1, 9))
_SAIL_HEADINGS = (0, 90, 180, 270)

PUBLISHED = {
    "Chen & Mooney 2011": (54.40, 16.18), "Chen 2012": (57.28, 19.18), "Kim & Mooney 2012": (57.22, 20.17),
    "Kim & Mooney 2013": (62.81, 26.57), "Artzi & Zettlemoyer 2013": (65.28, 31.93),
    "Artzi et al. 2014": (64.36, 35.44), "Andreas & Klein 2015": (59.6, None), "Mei et al. 2016": (71.05, 30.34),
}
"""Published accuracies (single sentence, paragraph; %) as NOTES.md tabulates them (Mei et al.: test)."""

PUBLISHED_START_HEADING = {
    "Chen & Mooney 2011": "not stated in the notes", "Chen 2012": "not stated in the notes",
    "Kim & Mooney 2012": "not stated in the notes", "Kim & Mooney 2013": "not stated in the notes",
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
        raise UsageError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")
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
        raise UsageError(f"start heading must be one of {', '.join(START_HEADINGS)}, got {start_heading!r}")
    x, y, h = path[0]
    if h == -1 and start_heading == "given":
        h = next((hh for _, _, hh in path if hh != -1), -1)
    if h != -1:
        return [sail_pose(x, y, h)]
    return [sail_pose(x, y, hh) for hh in _SAIL_HEADINGS]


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


def data_segmentation(paragraphs: Sequence[SailExample],
                      sentences: Sequence[SailExample]) -> tuple[list[SailItem], dict]:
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
    report = {"paragraphs": len(paragraphs), "with_gaps": len(gaps), "without_sentences": len(empty),
              "with_gaps_ids": gaps, "without_sentences_ids": empty,
              "handling": "kept in the denominator: gaps run the sentences present in order, "
                          "no sentences run no action (the follower stays at the start)"}
    return items, report


def _tag(model, sentences: Sequence[Sequence[str]]):
    """The front end's tags for each sentence, and (for a CRF) each sentence's CRFsuite attributes."""
    if isinstance(model, CrfChunker):
        feats = [model.features(list(s)) for s in sentences]
        return [model.tagger_.tag(pycrfsuite.ItemSequence(f)) if f else [] for f in feats], feats
    predicted = model.predict([list(s) for s in sentences])
    return [list(t) if s else [] for s, t in zip(sentences, predicted)], None


def _follow(item: SailItem, model, name: str, arrays, floor: Map, table: PoseTable,
            starts: Sequence[Pose]) -> dict[str, tuple[list[str], Pose | None]]:
    """Each row's labels and end pose for one item, decoding sentence by sentence from the start.

    Each sentence is tagged on its own (the chunker was trained on single sentences) and decoded from the pose
    the previous sentence ended in; with several start poses each decoder keeps its best (see the module
    docstring).
    """
    tag_lists, feats = _tag(model, item.sentences)
    labels = [lab for tags in tag_lists for lab in chunk_labels(tags)]
    out = {"stand-still": ([], starts[0])}
    end = None
    for start in starts:
        end = execute_labels(labels, start, floor)
        if end is not None:
            break
    out[name] = (labels, end)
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
                best = (total, got_labels, pose)
        out[row] = (best[1], best[2]) if best is not None else (labels, None)
    return out


def _candidates(tokens: Sequence[str], feats, arrays, floor: Map, table: PoseTable, start: Pose,
                lexicon: Lexicon) -> list[tuple[tuple[str, ...], Pose, np.ndarray]]:
    """Legal labellings of one sentence from ``start``, each with its end pose and features.

    The exact decoder's best legal labelling comes first; then its neighbours: the same chunks with one chunk's
    action replaced by another of its kind (a turn by another turn, a move by another move), kept when they
    execute. Their CRF scores are computed on the same state and transition scores.
    """
    if not tokens:
        return [((), start, grounding_features((), (), 0.0, start, floor, lexicon))]
    bound = lambda label, pose: go(label, pose, floor)  # noqa: E731
    state = arrays.state_scores(feats)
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
            tags[c.start:c.end] = [f"B-{other}"] + [f"I-{other}"] * (c.end - c.start - 1)
            variants.append(tuple(tags))
    out = []
    rows = np.arange(len(tokens))
    for tags in variants:
        y = np.array([index[t] for t in tags])
        score = float(state[rows, y].sum() + arrays.transitions[y[:-1], y[1:]].sum())
        x = grounding_features(tokens, tags, score, start, floor, lexicon)
        if x is not None:
            out.append((tags, execute_labels(chunk_labels(tags), start, floor), x))
    return out


def _grounded_training(train: Sequence[SailExample], maps: dict[str, Map], front_end: Callable, start_heading: str,
                       lexicon: Lexicon, seed: int = 0) -> GroundedReranker:
    """Re-ranker weights from the training maps only: each training map's sentences are decoded by a CRF trained
    on the other training map(s) (cross-fitting), and the perceptron learns which candidate succeeds."""
    groups = []
    for held in sorted({e.map for e in train}):
        fit_on = [e for e in train if e.map != held]
        if not fit_on:
            continue
        model = front_end().fit([e.sequence() for e in fit_on], [list(e.tags) for e in fit_on])
        arrays = crf_arrays(model)
        floor = maps[held]
        table = PoseTable(lambda label, pose: go(label, pose, floor), LabelStructure.of(arrays.labels).actions)
        for e in train:
            if e.map != held:
                continue
            feats = model.features(list(e.tokens))
            xs, ok = [], []
            for start in start_poses(e.path, start_heading):
                for _, end, x in _candidates(e.tokens, feats, arrays, floor, table, start, lexicon):
                    xs.append(x)
                    ok.append(succeeds(end, e.path, "pose"))
            if xs:
                groups.append((np.array(xs), np.array(ok)))
    return GroundedReranker(seed=seed).fit(groups)


def _follow_grounded(item: SailItem, feats, arrays, floor: Map, table: PoseTable, starts: Sequence[Pose],
                     lexicon: Lexicon, reranker: GroundedReranker) -> tuple[list[str], Pose | None]:
    """The grounded row: the item's labels and end pose of highest total re-ranker score over its sentences.

    A search over the sentences keeping one entry per pose reached (at most :data:`BEAM` of them; ``None``, the
    default, keeps them all): each entry is extended by every legal candidate of the next sentence from its pose;
    the start poses are the first entries, so a later sentence's grounding can still decide an unknown start
    heading. A sentence's candidates and their scores depend only on the pose it starts from, so keeping the best
    entry per pose loses nothing: with every pose kept this is Viterbi over poses, and the result is the exact
    maximiser of the paragraph's total score over the candidates of its sentences. Ties keep the earlier start
    and candidate.
    """
    beam = [(0.0, [], start) for start in starts]
    for tokens, f in zip(item.sentences, feats):
        grown = []
        for total, labels, pose in beam:
            cands = _candidates(tokens, f, arrays, floor, table, pose, lexicon)
            if not cands:
                continue
            scores = reranker.score(np.array([x for _, _, x in cands]))
            grown.extend((total + float(sc), labels + chunk_labels(tags), end)
                         for (tags, end, _), sc in zip(cands, scores))
        if not grown:
            return [], None
        grown.sort(key=lambda entry: -entry[0])
        beam, seen = [], set()
        for entry in grown:
            if entry[2] not in seen and (BEAM is None or len(beam) < BEAM):
                seen.add(entry[2])
                beam.append(entry)
    return beam[0][1], beam[0][2]


def _run_map(test_map: str, train: Sequence[SailExample], test: Sequence[SailItem], floor: Map,
             front_end: Callable, start_heading: str, actions: str = "counts",
             maps: dict[str, Map] | None = None, lexicon_rule: str = LEXICON_RULES[0], seed: int = 0) -> dict:
    """Train a fresh front end on ``train`` (never the test map's) and follow every test item.

    With ``actions="grounded"`` (a CRF front end and the training ``maps``) the lexicon and the re-ranker are
    learned from ``train`` too, and the ``crf+grounded`` row is added.
    """
    model = front_end().fit([e.sequence() for e in train], [list(e.tags) for e in train])
    is_crf = isinstance(model, CrfChunker)
    name = "crf" if is_crf else getattr(model, "name", type(model).__name__)
    arrays = crf_arrays(model) if is_crf else None
    actions_of = LabelStructure.of(arrays.labels).actions if is_crf else ()
    table = PoseTable(lambda label, pose: go(label, pose, floor), actions_of)
    grounded = actions == "grounded" and is_crf and maps is not None
    if grounded:
        lexicon = learn_lexicon(train, maps, rule=lexicon_rule)
        reranker = _grounded_training(train, maps, front_end, start_heading, lexicon, seed)
    results: dict[str, list[dict]] = {}
    for item in test:
        starts = start_poses(item.path, start_heading)
        rows = _follow(item, model, name, arrays, floor, table, starts)
        if grounded:
            feats = [model.features(list(s)) for s in item.sentences]
            rows[f"{name}+grounded"] = _follow_grounded(item, feats, arrays, floor, table, starts, lexicon, reranker)
        for row, (labels, end) in rows.items():
            results.setdefault(row, []).append({
                "id": item.id, "ok": {c: succeeds(end, item.path, c) for c in CRITERIA}, "labels": labels,
                "gold": list(item.gold), "start": list(item.path[0]),
                "end": None if end is None else list(sail_triple(end)), "goal": list(item.path[-1]),
                "text": item.text})
    out = {"map": test_map, "results": results}
    if grounded:
        weights = dict(zip(FEATURES, reranker.coef_.round(4).tolist()))
        out["grounding"] = {"lexicon_size": len(lexicon.names), "weights": weights,
                            "training_sentences_with_a_choice": reranker.n_sentences_}
    return out


def _rows(per_map: dict, criterion: str) -> list[dict]:
    """One row per front end: the mean of the per-map accuracies (%) under ``criterion``."""
    rows = []
    for row in per_map[SAIL_MAPS[0]]:
        accs = {m: round(100.0 * sum(r["ok"][criterion] for r in per_map[m][row]) / max(len(per_map[m][row]), 1), 2)
                for m in SAIL_MAPS}
        rows.append({"front_end": row, "accuracy": round(sum(accs.values()) / len(accs), 2), "per_map": accs})
    return rows


def evaluate_sail(data_dir, task: str = "single", *, criterion: str | None = None, segmentation: str = "data",
                  start_heading: str = "unknown", actions: str = "grounded", lexicon: str = LEXICON_RULES[0],
                  front_end: Callable | None = None, seed: int = 0, jobs: int = 1, progress: bool = True,
                  **crf_params) -> dict:
    """Leave-one-map-out accuracy of each row; the ``routekit sail eval --json`` result.

    Parameters
    ----------
    task : {"single", "paragraph"}
    criterion : {"pose", "place"}, optional
        Success measure; default ``pose`` for single sentences and ``place`` for paragraphs, as published.
    segmentation : {"data", "spacy"}
        The sentences an item is executed on (the data's own, or spaCy's split of the item's text).
    start_heading : {"unknown", "given"}
    actions : {"grounded", "counts"}
        ``grounded`` (default) adds the ``crf+grounded`` row (:mod:`routekit.backend.sail_grounded`: the exact
        decoder's legal labellings re-ranked by the CRF plus grounding scores); ``counts`` runs the count labels'
        rows only.
    lexicon : {"names+content", "content", "names", "learned"}
        The grounded row's lexicon rule (:func:`~routekit.backend.sail_grounded.learn_lexicon`).
    front_end : callable, optional
        A factory of an unfitted estimator (``fit(X, y)`` returning itself, ``predict(X)``); default a
        :class:`~routekit.segment.crf.CrfChunker` with ``crf_params``.
    seed : int
        The order in which the grounded row's averaged perceptron visits its training sentences.

    Returns
    -------
    dict
        ``task``, ``protocol``, ``criterion``, ``segmentation``, ``start_heading``, ``rows`` (``front_end``,
        ``accuracy`` in %, ``per_map``), ``examples`` per map, ``gold_heading_unknown`` (items scored on the place
        because their last heading is -1), ``start_heading_not_in_path`` (items whose path records no heading),
        ``data_segmentation`` (paragraphs, data segmentation), plus ``rows_by_criterion`` (the rows under each
        criterion) and ``failures`` (each row's failed items) for the command line to pop.
    """
    if task not in ("single", "paragraph"):
        raise UsageError(f"task must be 'single' or 'paragraph', got {task!r}")
    criterion = criterion or ("pose" if task == "single" else "place")
    for value, allowed, what in ((criterion, CRITERIA, "criterion"), (segmentation, SEGMENTATIONS, "segmentation"),
                                 (start_heading, START_HEADINGS, "start heading"), (actions, ACTIONS, "actions"),
                                 (lexicon, LEXICON_RULES, "lexicon")):
        if value not in allowed:
            raise UsageError(f"{what} must be one of {', '.join(allowed)}, got {value!r}")
    if front_end is not None and crf_params:
        raise UsageError("CRF parameters apply to the default front end only")
    data_dir = Path(data_dir)
    maps = load_sail_maps(data_dir)
    sentences = read_sail_examples(data_dir / "SingleSentence.xml", maps)
    report = None
    if task == "single":
        items = single_items(sentences, segmentation)
    else:
        paragraphs = read_sail_examples(data_dir / "Paragraph.xml", maps)
        if segmentation == "data":
            items, report = data_segmentation(paragraphs, sentences)
        else:
            items = spacy_segmentation(paragraphs)
    factory = front_end or partial(CrfChunker, **crf_params)
    trainable = [e for e in sentences if e.tags]
    tasks = [delayed(_run_map)(m, [e for e in trainable if e.map != m], [it for it in items if it.map == m],
                               maps[m], factory, start_heading, actions, maps, lexicon, seed) for m in SAIL_MAPS]
    done = run_parallel(tasks, jobs=jobs, progress=progress, name="sail: map",
                        describe=lambda r: f"tested on {r['map']}, {len(r['results']['stand-still'])} items")
    per_map = {res["map"]: res["results"] for res in done}
    for m in SAIL_MAPS:
        if not per_map[m]:
            raise DataDirError(f"no {task} examples on map {m!r}: leave-one-map-out needs all three maps",
                               path=data_dir)
    by_criterion = {c: _rows(per_map, c) for c in CRITERIA}
    failures = {row: [r | {"map": m} for m in SAIL_MAPS for r in per_map[m][row] if not r["ok"][criterion]]
                for row in per_map[SAIL_MAPS[0]]}
    result = {"task": task, "protocol": "leave-one-map-out", "criterion": criterion, "segmentation": segmentation,
              "start_heading": start_heading, "actions": actions,
              **({"lexicon": lexicon, "seed": seed} if actions == "grounded" else {}), "rows": by_criterion[criterion],
              "examples": {m: len(per_map[m]["stand-still"]) for m in SAIL_MAPS},
              "gold_heading_unknown": sum(it.path[-1][2] == -1 for it in items),
              "start_heading_not_in_path": sum(all(h == -1 for _, _, h in it.path) for it in items)}
    if report is not None:
        result["data_segmentation"] = report
    grounding = {res["map"]: res["grounding"] for res in done if "grounding" in res}
    if grounding:
        result["grounding_by_test_map"] = grounding
    result["rows_by_criterion"] = by_criterion
    result["failures"] = failures
    return result


def _title(result: dict) -> str:
    given = " (start heading GIVEN: the system is told which way the follower faced)" \
        if result["start_heading"] == "given" else ""
    return (f"SAIL {result['task']} task, leave-one-map-out, success = final {result['criterion']}, "
            f"{result['segmentation']} segmentation, start heading {result['start_heading']}{given}")


def format_sail_table(result: dict) -> str:
    """Plain-text table of one task next to the published numbers."""
    col = 0 if result["task"] == "single" else 1
    lines = [_title(result), "examples per map: " + ", ".join(f"{m} {n}" for m, n in result["examples"].items()), "",
             f"{'':26} {'accuracy':>9} {'grid':>8} {'jelly':>8} {'l':>8}"]
    for r in result["rows"]:
        pm = r["per_map"]
        lines.append(f"{'routekit ' + r['front_end']:26} {r['accuracy']:9.2f} {pm['grid']:8.2f} {pm['jelly']:8.2f} "
                     f"{pm['l']:8.2f}")
    seg = result.get("data_segmentation")
    if seg:
        lines.append(f"\n{seg['paragraphs']} paragraphs: {seg['with_gaps']} with gaps in their sentence numbers, "
                     f"{seg['without_sentences']} without sentences ({seg['handling']})")
    lines.append(f"\npublished ({'single sentence, final pose' if col == 0 else 'paragraph, final place'}):")
    for name, figures in PUBLISHED.items():
        v = figures[col]
        shown = "-" if v is None else f"{v:.2f}"
        lines.append(f"{name:26} {shown:>9}   start heading: {PUBLISHED_START_HEADING[name]}")
    return "\n".join(lines)


def sail_markdown(result: dict) -> str:
    """A markdown table of one task next to the published numbers (for the README).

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
        line = (f"| routekit {r['front_end']} | {result['start_heading']} | **{r['accuracy']:.2f}** | {pm['grid']:.2f} "
                f"| {pm['jelly']:.2f} | {pm['l']:.2f} |")
        lines.append(line + (f" {place[r['front_end']]:.2f} |" if extra else ""))
    for name, figures in PUBLISHED.items():
        v = figures[col]
        if v is not None:
            lines.append(f"| {name} | {PUBLISHED_START_HEADING[name]} | {v:.2f} | | | |" + (" |" if extra else ""))
    return "\n".join(lines)
