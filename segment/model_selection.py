"""Nested cross-validation: choose a front end's settings without looking at the folds that are reported.

Tuning hyper-parameters on the same folds whose scores are then reported makes the reported figure the best of
several tries on those folds, an optimistic estimate. Nested cross-validation (Varma & Simon 2006; Cawley & Talbot
2010) removes that bias: for each *outer* fold, the setting is chosen by an *inner* k-fold cross-validation over the
outer training part only, a model with that setting is trained on the whole outer training part, and it tags the
outer test fold, which no choice has seen. The pooled outer predictions give the nested figure; the setting each
outer fold picked shows how stable the choice is.

The outer folds are :func:`routekit.segment.cross_validation.fold_indices` of the whole corpus (the same folds as
``routekit segment cv`` with the same seed), the inner folds are ``fold_indices`` of each outer training part; every
fit is a :func:`sklearn.base.clone` of the given estimator with one grid point's parameters, and all fits run through
:func:`routekit.segment.plumbing.parallel.run_parallel`. The untuned estimator is scored on the same outer folds, so the
two figures differ only by the choice of setting.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from joblib import delayed
from sklearn.base import clone

from .corpus import Instruction
from .cross_validation import complement, fold_indices
from .metrics import exact_match, overlap_match
from .plumbing.errors import ParameterError
from .plumbing.parallel import run_parallel

__all__ = ["nested_cross_validate", "SELECTION_MEASURES", "CRF_SWEEP"]

SELECTION_MEASURES = ("exact", "overlap")
CRF_SWEEP = (
    {"c1": 0.0, "c2": 1.0, "max_iterations": 100},
    {"c1": 0.1, "c2": 0.1, "max_iterations": 100},
    {"c1": 0.1, "c2": 0.1, "max_iterations": 200},
)
"""The three CRF settings of the sweep that chose :class:`routekit.segment.crf.CrfChunker`'s defaults
(docs/front-end.md): ``routekit segment tune``'s default grid."""


def _fit_predict(
    estimator, params: Mapping, instructions: Sequence[Instruction], train: np.ndarray, test: np.ndarray
) -> list[list[str]]:
    model = clone(estimator).set_params(**params)
    model.fit([instructions[i].sequence() for i in train], [list(instructions[i].labels) for i in train])
    return model.predict([instructions[i].sequence() for i in test])


def _pooled(instructions: Sequence[Instruction], parts: Sequence[np.ndarray], predicted: Sequence[list]) -> dict:
    gold = [list(instructions[i].labels) for part in parts for i in part]
    pred = [tags for tags_of_part in predicted for tags in tags_of_part]
    return {"exact": exact_match(gold, pred), "overlap": overlap_match(gold, pred)}


def nested_cross_validate(
    instructions: Sequence[Instruction],
    estimator,
    grid: Sequence[Mapping],
    *,
    folds: int = 6,
    inner_folds: int = 3,
    seed: int = 0,
    select_by: str = "exact",
    jobs: int = 1,
    progress: bool = True,
) -> dict:
    """Nested cross-validation of ``estimator`` over the parameter settings ``grid``; the ``segment tune --json`` result.

    Parameters
    ----------
    instructions
        The corpus.
    estimator
        An unfitted scikit-learn-style chunker (``get_params``/``set_params``, ``fit(X, y)``, ``predict(X)`` over
        :meth:`Instruction.sequence` inputs and BIO tags), e.g. :class:`routekit.segment.crf.CrfChunker`. Its own
        parameters are the untuned default.
    grid
        Parameter settings to choose from, each a mapping of ``estimator`` parameters.
    folds, inner_folds
        Outer and inner fold counts.
    seed
        Shuffling seed of the outer folds and of every inner split.
    select_by : {"exact", "overlap"}
        The inner measure that chooses: pooled F1 over the inner test folds; ties go to the earlier grid point.

    Returns
    -------
    dict
        ``{"folds", "inner_folds", "seed", "select_by", "grid", "nested": {"exact", "overlap"},
        "default": {"params", "exact", "overlap"}, "outer_folds": [{"fold", "test_size", "chosen", "inner"}]}``;
        scores are ``{"precision", "recall", "f1"}`` percentages.
    """
    grid = [dict(point) for point in grid]
    known = estimator.get_params()
    _check_grid(grid, known, select_by)
    n = len(instructions)
    outer = fold_indices(n, folds, seed=seed)
    outer_train = [complement(n, test) for test in outer]
    inner = []  # inner[k]: (train, test) index arrays into the corpus, inside outer_train[k] only
    for train in outer_train:
        parts = fold_indices(len(train), inner_folds, seed=seed)
        inner.append([(train[complement(len(train), part)], train[part]) for part in parts])
    inner_scores = _inner_scores(instructions, estimator, grid, inner, jobs=jobs, progress=progress)
    chosen = [max(range(len(grid)), key=lambda g: (scores[g][select_by].f1, -g)) for scores in inner_scores]

    # final fits on each outer training part: the chosen point and the untuned default (one fit when they agree)
    def overrides(point: Mapping) -> tuple:
        return tuple(sorted((p, v) for p, v in point.items() if known[p] != v))

    final_keys = list(dict.fromkeys((k, key) for k, g in enumerate(chosen) for key in (overrides(grid[g]), ())))
    tasks = (
        delayed(_fit_predict)(estimator, dict(key), instructions, outer_train[k], outer[k]) for k, key in final_keys
    )
    final_tags = dict(zip(final_keys, run_parallel(tasks, jobs=jobs, progress=progress, name="tune: outer fit")))

    nested = _pooled(instructions, outer, [final_tags[k, overrides(grid[g])] for k, g in enumerate(chosen)])
    untuned = _pooled(instructions, outer, [final_tags[k, ()] for k in range(len(outer))])
    return {
        "folds": len(outer),
        "inner_folds": inner_folds,
        "seed": seed,
        "select_by": select_by,
        "grid": grid,
        "nested": {m: s.to_json() for m, s in nested.items()},
        "default": {
            "params": {p: known[p] for p in sorted({p for point in grid for p in point})},
            **{m: s.to_json() for m, s in untuned.items()},
        },
        "outer_folds": [
            {"fold": k, "test_size": len(outer[k]), "chosen": grid[best], "inner": _inner_table(grid, scores)}
            for k, (scores, best) in enumerate(zip(inner_scores, chosen))
        ],
    }


def _check_grid(grid: Sequence[dict], known: Mapping, select_by: str) -> None:
    """Raise :class:`~routekit.segment.plumbing.errors.ParameterError` for an empty grid, an unknown selection
    measure or a grid parameter the estimator does not have (``known``: its parameters), before any fit."""
    if not grid:
        raise ParameterError("the parameter grid is empty")
    if select_by not in SELECTION_MEASURES:
        raise ParameterError(
            f"unknown selection measure {select_by!r} (expected one of {', '.join(SELECTION_MEASURES)})"
        )
    for point in grid:
        unknown = sorted(set(point) - set(known))
        if unknown:
            raise ParameterError(f"grid parameter(s) {', '.join(unknown)} not among {', '.join(sorted(known))}")


def _inner_scores(instructions, estimator, grid: Sequence[dict], inner: Sequence, *, jobs: int, progress: bool):
    """``scores[k][g]``: grid point g's pooled ``{"exact", "overlap"}`` scores over outer fold k's inner test
    folds (``inner[k]``: its ``(train, test)`` splits), every inner fit run through ``run_parallel``."""
    inner_keys = [(k, g, j) for k in range(len(inner)) for g in range(len(grid)) for j in range(len(inner[k]))]
    tasks = (delayed(_fit_predict)(estimator, grid[g], instructions, *inner[k][j]) for k, g, j in inner_keys)
    inner_tags = dict(zip(inner_keys, run_parallel(tasks, jobs=jobs, progress=progress, name="tune: inner fit")))
    return [
        [
            _pooled(instructions, [test for _, test in inner[k]], [inner_tags[k, g, j] for j in range(len(inner[k]))])
            for g in range(len(grid))
        ]
        for k in range(len(inner))
    ]


def _inner_table(grid: Sequence[dict], scores: Sequence[dict]) -> list[dict]:
    """One outer fold's inner scores as the JSON lists them: each grid point with its exact and overlap F1."""
    return [
        {"params": grid[g], "exact_f1": round(s["exact"].f1, 2), "overlap_f1": round(s["overlap"].f1, 2)}
        for g, s in enumerate(scores)
    ]
