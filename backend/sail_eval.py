"""SAIL scored as the published systems score it (the corpus notes' "Standard protocol").

**Folds**: leave one map out -- the front end is trained on the single sentences of two maps (labels derived from
their paths, :mod:`routekit.backend.sail`), tested on the third map's items, and the three per-map accuracies are
averaged (:mod:`routekit.backend.sail_folds`). Paragraphs are never trained on. Whatever the task, nothing of the
test map reaches the training data. What counts as success, the sentences an item is executed on and its start
poses are the published protocol's (:mod:`routekit.backend.sail_protocol`: ``criterion``, ``segmentation``,
``start_heading``).

**Rows**: ``stand-still`` (no action, the start resolved like any other row), then the front end's map-free labels
(``crf``) and, for a CRF, its two map-constrained decoders (``crf+paper-viterbi``, ``crf+constrained``,
:mod:`routekit.backend.decoding`). With ``actions="grounded"`` (the default) a fourth CRF row, ``crf+grounded``,
re-ranks the exact decoder's legal labellings by the CRF plus grounding scores (:mod:`routekit.backend.sail_grounded`
documents the model): its landmark lexicon and its weights are learned inside the fold from the training maps
only (:mod:`routekit.backend.sail_reranker_training`); the candidates of a sentence are the exact decoder's best
legal labelling and its one-chunk neighbours (one chunk's action replaced by another of its kind), from every start
pose (:mod:`routekit.backend.sail_candidates`); a paragraph's path maximises the total score over its sentences'
candidates (an exact search over poses, :mod:`routekit.backend.sail_following`). ``actions="counts"`` leaves that
row out. The front end is injectable (``front_end=``, a factory of an estimator with ``fit(X, y)`` and
``predict(X)``) so that tests can pass a recording or memorising one. :mod:`routekit.backend.sail_tables` prints
the result next to the published numbers.

The rule baseline is not run on SAIL: System 2's rules look for doors, hallways and ordinals of side branches, and
SAIL's directions are about turns, counts of intersections, floor colours and objects; an honest adaptation would
be a new rule system, not the paper's baseline.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path

from routekit.segment.crf import CrfChunker
from routekit.segment.plumbing.errors import DataDirError, ParameterError

from .maps import Map
from .sail import SAIL_MAPS, SailExample, load_sail_maps, read_sail_examples
from .sail_folds import FoldSettings, run_folds
from .sail_lexicon import LEXICON_RULES
from .sail_protocol import (
    CRITERIA,
    SEGMENTATIONS,
    START_HEADINGS,
    SailItem,
    data_segmentation,
    single_items,
    spacy_segmentation,
)

__all__ = ["FRONT_ENDS", "ACTIONS", "DESIGNS", "TASKS", "evaluate_sail"]

FRONT_ENDS = ("crf", "crf+paper-viterbi", "crf+constrained", "crf+grounded")
ACTIONS = ("counts", "grounded")
DESIGNS = ("inner", "fixed")
TASKS = ("single", "paragraph", "both")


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
        inside each fold on its training maps (:func:`~routekit.backend.sail_reranker_training.inner_selection`;
        the result's ``inner_selection``); ``fixed``: the first candidate of each (``lexicon`` may then name another
        rule).
    lexicon : {"names+content", "content", "names", "learned"}, optional
        With ``design="fixed"``, the grounded row's lexicon rule (:func:`~routekit.backend.sail_lexicon.learn_lexicon`).
    front_end : callable, optional
        A factory of an unfitted estimator (``fit(X, y)`` returning itself, ``predict(X)``); default a
        :class:`~routekit.segment.crf.CrfChunker` with ``crf_params``.
    seed : int
        The order in which the grounded row's averaged perceptron visits its training sentences, and the order in
        which an item's unknown start headings are tried (:func:`~routekit.backend.sail_protocol.start_order`).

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
    _check_options(task, criterion, segmentation, start_heading, actions, lexicon, design, front_end, crf_params)
    lexicon_rule = lexicon or LEXICON_RULES[0]
    settings = FoldSettings(
        start_heading=start_heading, actions=actions, lexicon_rule=lexicon_rule, seed=seed, design=design
    )
    data_dir = Path(data_dir)
    maps = load_sail_maps(data_dir)
    sentences = read_sail_examples(data_dir / "SingleSentence.xml", maps)
    tasks = ("single", "paragraph") if task == "both" else (task,)
    items_of, report = _test_items(data_dir, maps, sentences, tasks, segmentation)
    factory = front_end or partial(CrfChunker, **crf_params)
    done = run_folds([e for e in sentences if e.tags], items_of, maps, factory, settings, jobs=jobs, progress=progress)
    results = {}
    for t in tasks:
        per_map, scored_by = _per_map(done, t, data_dir), criterion or ("pose" if t == "single" else "place")
        results[t] = _result(
            t, per_map, items_of[t], done, scored_by, segmentation, settings, report if t == "paragraph" else None
        )
    if task != "both":
        return results[task]
    return {"task": "both", "single": results["single"], "paragraph": results["paragraph"]}


def _check_options(
    task: str,
    criterion: str | None,
    segmentation: str,
    start_heading: str,
    actions: str,
    lexicon: str | None,
    design: str,
    front_end: Callable | None,
    crf_params: dict,
) -> None:
    """Raise :class:`~routekit.segment.plumbing.errors.ParameterError` for an option of :func:`evaluate_sail` that
    is not one of its values or does not go with the others."""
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
    if front_end is not None and crf_params:
        raise ParameterError("CRF parameters apply to the default front end only")


def _test_items(
    data_dir: Path, maps: dict[str, Map], sentences: Sequence[SailExample], tasks: Sequence[str], segmentation: str
) -> tuple[dict[str, list[SailItem]], dict | None]:
    """Each task's test items (task -> items) and, for paragraphs on the data's own sentences, the report of
    :func:`~routekit.backend.sail_protocol.data_segmentation`."""
    items_of, report = {}, None
    if "single" in tasks:
        items_of["single"] = single_items(sentences, segmentation)
    if "paragraph" in tasks:
        paragraphs = read_sail_examples(data_dir / "Paragraph.xml", maps)
        if segmentation == "data":
            items_of["paragraph"], report = data_segmentation(paragraphs, sentences)
        else:
            items_of["paragraph"] = spacy_segmentation(paragraphs)
    return items_of, report


def _per_map(done: list[dict], task: str, data_dir: Path) -> dict:
    """Test map -> the task's rows (row -> records), from the folds' results; every map must have items."""
    per_map = {res["map"]: res["results"][task] for res in done}
    for m in SAIL_MAPS:
        if not per_map[m]:
            raise DataDirError(
                f"no {task} examples on map {m!r}: leave-one-map-out needs all three maps", path=data_dir
            )
    return per_map


def _result(
    task: str,
    per_map: dict,
    items: Sequence[SailItem],
    done: list,
    criterion: str,
    segmentation: str,
    settings: FoldSettings,
    report: dict | None,
) -> dict:
    """One task's result (:func:`evaluate_sail`'s Returns), from the test maps' rows (``per_map``) and the folds'
    results (``done``)."""
    actions, design, seed, lexicon = settings.actions, settings.design, settings.seed, settings.lexicon_rule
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
        "start_heading": settings.start_heading,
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
