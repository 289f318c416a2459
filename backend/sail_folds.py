"""SAIL's leave-one-map-out folds: a front end trained on two maps' single sentences follows the third map's items.

:func:`run_fold` is one fold on its own: it trains a fresh front end (and, with ``actions="grounded"``, the
grounded row's lexicon and re-ranker, :mod:`routekit.backend.sail_reranker_training`) on the training maps only and
records every row on every test item. :func:`run_folds` runs the three folds in parallel; for a CRF with the
grounded row it runs them in stages that share the fits several folds need, with the same outputs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from joblib import delayed

from routekit.segment.crf import CrfChunker
from routekit.segment.plumbing.parallel import run_parallel

from .crf_scores import crf_arrays
from .decoding import LabelStructure, PoseTable
from .maps import Map, Pose
from .sail import SAIL_MAPS, SailExample, go, sail_triple
from .sail_following import follow_grounded, follow_item
from .sail_grounded import FEATURES
from .sail_lexicon import LEXICON_RULES
from .sail_protocol import CRITERIA, SailItem, start_order, start_poses, succeeds
from .sail_reranker_training import decode_training, grounded_training, half_decode

__all__ = ["FoldSettings", "run_fold", "run_map", "run_folds"]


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


def run_fold(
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
    added. Start poses are tried in :func:`~routekit.backend.sail_protocol.start_order`. ``prepared`` (``model``,
    ``lexicon``, ``reranker``, ``record``) is that training done already on ``train`` (:func:`_grounded_folds`).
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
        lexicon, reranker, record = grounded_training(train, maps, front_end, start_heading, lexicon_rule, seed, design)
    results: dict[str, dict[str, list[dict]]] = {}
    for task, items in tests.items():
        out = results[task] = {}
        for item in items:
            starts = start_order(start_poses(item.path, start_heading), item.id, seed)
            rows = follow_item(item, model, name, arrays, floor, table, starts)
            if grounded:
                feats = [model.features(list(s)) for s in item.sentences]
                rows[f"{name}+grounded"] = follow_grounded(item, feats, arrays, floor, table, starts, lexicon, reranker)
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


def run_map(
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
    """:func:`run_fold` with one test set: ``results`` is that set's rows."""
    res = run_fold(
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
        m: decode_training(by_map[m], fit_on, front_end, floor_of, start_heading, seed, model)
        for m in sorted(by_map)
        if m != fit_map
    }


def _halves_task(m: str, by_map: dict, front_end: Callable, floor_of: dict, start_heading: str, seed: int):
    return ("halves", m), half_decode(by_map[m], front_end, floor_of, start_heading, seed)


def _train_fold(test_map: str, train, maps, front_end, start_heading, lexicon_rule, seed, design, cross, halves):
    return test_map, grounded_training(train, maps, front_end, start_heading, lexicon_rule, seed, design, cross, halves)


@dataclass(frozen=True)
class FoldSettings:
    """How every fold follows its items and trains the grounded row: the options of
    :func:`~routekit.backend.sail_eval.evaluate_sail` of the same names (``lexicon_rule``: its ``lexicon``)."""

    start_heading: str = "unknown"
    actions: str = "grounded"
    lexicon_rule: str = LEXICON_RULES[0]
    seed: int = 0
    design: str = "inner"


@dataclass(frozen=True)
class _Setup:
    """What the stages of :func:`_grounded_folds` share: the maps, the front end's factory, the settings and how
    the stages run."""

    maps: dict[str, Map]
    front_end: Callable
    settings: FoldSettings
    jobs: int
    progress: bool


def _describe_test(r: dict) -> str:
    return f"tested on {r['map']}, " + ", ".join(f"{len(v['stand-still'])} {t} items" for t, v in r["results"].items())


def _fit_stage(by_map: dict, train_of: dict, setup: _Setup) -> dict:
    """Stage 1 of :func:`_grounded_folds`: ``("outer", fold)`` -> the fold's CRF, ``("cross", map)`` -> the other
    maps' sentences decoded by the map's own CRF, ``("halves", map)`` -> the map's halves cross-decoded."""
    maps, front_end, start_heading, seed = (
        setup.maps,
        setup.front_end,
        setup.settings.start_heading,
        setup.settings.seed,
    )
    stage = [delayed(_fit_outer)(f, train_of[f], front_end) for f in SAIL_MAPS]
    stage += [delayed(_cross_decode)(m, by_map, front_end, maps, start_heading, seed) for m in SAIL_MAPS]
    if setup.settings.design == "inner":
        stage += [delayed(_halves_task)(m, by_map, front_end, maps, start_heading, seed) for m in SAIL_MAPS]
    return dict(
        run_parallel(
            stage,
            jobs=setup.jobs,
            progress=setup.progress,
            name="sail: fits (fold CRFs, map CRFs, halves)",
            describe=lambda r: f"{r[0][0]} {r[0][1]}",
        )
    )


def _train_stage(fitted: dict, train_of: dict, setup: _Setup) -> dict:
    """Stage 2 of :func:`_grounded_folds`: per fold, its lexicon, re-ranker and inner-selection record, each fold
    given the stage-1 decodings of its own training maps only."""
    s = setup.settings
    halves = {m: fitted[("halves", m)] for m in SAIL_MAPS if ("halves", m) in fitted}
    stage = []
    for f in SAIL_MAPS:
        train_maps = [m for m in SAIL_MAPS if m != f]
        cross = {v: fitted[("cross", r)][v] for v in train_maps for r in train_maps if r != v}
        own = {m: halves[m] for m in train_maps if m in halves}
        stage.append(
            delayed(_train_fold)(
                f,
                train_of[f],
                setup.maps,
                setup.front_end,
                s.start_heading,
                s.lexicon_rule,
                s.seed,
                s.design,
                cross,
                own,
            )
        )
    return dict(
        run_parallel(
            stage,
            jobs=setup.jobs,
            progress=setup.progress,
            name="sail: fold (inner selection, re-ranker)",
            describe=lambda r: f"fold {r[0]}",
        )
    )


def _test_stage(fitted: dict, trained: dict, train_of: dict, items_of: dict, setup: _Setup) -> list[dict]:
    """Stage 3 of :func:`_grounded_folds`: per task and fold, :func:`run_fold` on the test map with that fold's
    training done."""
    s = setup.settings
    stage = [
        delayed(run_fold)(
            f,
            train_of[f],
            {t: [it for it in items if it.map == f]},
            setup.maps[f],
            setup.front_end,
            s.start_heading,
            "grounded",
            setup.maps,
            s.lexicon_rule,
            s.seed,
            s.design,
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
    return run_parallel(
        stage, jobs=setup.jobs, progress=setup.progress, name="sail: test (map x task)", describe=_describe_test
    )


def _grounded_folds(
    trainable: Sequence[SailExample],
    items_of: dict,
    maps: dict,
    front_end: Callable,
    settings: FoldSettings,
    jobs: int,
    progress: bool,
) -> list[dict]:
    """The folds of a CRF front end with the grounded row, in three parallel stages that share work.

    1. Fold-independent fits: each fold's CRF (two maps), each map's own CRF with the other maps' sentences
       decoded by it (the cross-fitting: map A decoded by the CRF of map B serves the fold whose training maps are
       A and B), and each map's halves cross-decoded (the inner folds' re-ranker training).
    2. Per fold, on its training maps only: the inner selection, the lexicon and the re-ranker.
    3. Per fold and task: every row followed on the test map.

    The outputs equal :func:`run_fold`'s for each fold (each piece is trained on the same sentences).
    """
    setup = _Setup(maps, front_end, settings, jobs, progress)
    by_map = {m: [e for e in trainable if e.map == m] for m in SAIL_MAPS}
    train_of = {f: [e for e in trainable if e.map != f] for f in SAIL_MAPS}
    fitted = _fit_stage(by_map, train_of, setup)
    trained = _train_stage(fitted, train_of, setup)
    done = _test_stage(fitted, trained, train_of, items_of, setup)
    merged: dict[str, dict] = {}
    for res in done:
        m = merged.setdefault(res["map"], {k: v for k, v in res.items() if k != "results"} | {"results": {}})
        m["results"].update(res["results"])
    return [merged[f] for f in SAIL_MAPS]


def run_folds(
    trainable: Sequence[SailExample],
    items_of: dict[str, Sequence[SailItem]],
    maps: dict[str, Map],
    front_end: Callable,
    settings: FoldSettings,
    *,
    jobs: int = 1,
    progress: bool = True,
) -> list[dict]:
    """The three leave-one-map-out folds: one result per test map, in :data:`~routekit.backend.sail.SAIL_MAPS`
    order (a CRF with the grounded row: the staged :func:`_grounded_folds`; else :func:`run_fold` per map).

    Each fold trains ``front_end()`` on ``trainable``'s sentences of the other two maps and follows every item of
    ``items_of`` (task -> items) on its own map; its ``results`` hold, per task, each row's records.
    """
    if settings.actions == "grounded" and isinstance(front_end(), CrfChunker):
        return _grounded_folds(trainable, items_of, maps, front_end, settings, jobs, progress)
    s = settings
    stage = [
        delayed(run_fold)(
            m,
            [e for e in trainable if e.map != m],
            {t: [it for it in items if it.map == m] for t, items in items_of.items()},
            maps[m],
            front_end,
            s.start_heading,
            s.actions,
            maps,
            s.lexicon_rule,
            s.seed,
            s.design,
        )
        for m in SAIL_MAPS
    ]
    return run_parallel(stage, jobs=jobs, progress=progress, name="sail: map", describe=_describe_test)
